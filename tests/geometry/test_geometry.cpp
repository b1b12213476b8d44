// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include "afford/afford.hpp"
TEST_CASE("placeholder core", "[core]") { REQUIRE(afford::wrap_angle(4.0) < 3.2); }
