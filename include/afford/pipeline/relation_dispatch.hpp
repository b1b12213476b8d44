// SPDX-License-Identifier: MIT
/// @file
/// The six built-in relation types (Υ1 … Υ2β, paper eqs. 17–22) by name, for
/// programs that pick the relation at run time.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "afford/core/error.hpp"
#include "afford/perception/relations.hpp"

namespace afford {

/// The names of the six relation types, in the paper's order
/// (relation_traits<R>::name of U1 … U2Boundary).
inline constexpr std::array<std::string_view, 6> relation_names{"U1", "U1_bhat", "U1_beta",
                                                                "U2", "U2_bhat", "U2_beta"};

/// Calls `fn.template operator()<R>()` with the relation type named @p name
/// and returns what it returns.
/// @throws afford::invalid_argument for an unknown name (listing the valid ones).
template <class Fn>
decltype(auto) with_relation(std::string_view name, Fn&& fn) {
  if (name == "U1") return fn.template operator()<U1>();
  if (name == "U1_bhat") return fn.template operator()<U1BoundaryKnown>();
  if (name == "U1_beta") return fn.template operator()<U1Boundary>();
  if (name == "U2") return fn.template operator()<U2>();
  if (name == "U2_bhat") return fn.template operator()<U2BoundaryKnown>();
  if (name == "U2_beta") return fn.template operator()<U2Boundary>();
  throw invalid_argument("unknown relation '" + std::string(name) +
                         "' (expected U1, U1_bhat, U1_beta, U2, U2_bhat or U2_beta)");
}

}  // namespace afford
