// SPDX-License-Identifier: MIT
// The pipeline's cache hook: DirectoryCache entries are bound to their kind
// and key, checksummed, and anything else in a slot is ignored with a note.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "afford/pipeline/cache.hpp"

static_assert(afford::PipelineCache<afford::NoCache>);
static_assert(afford::PipelineCache<afford::DirectoryCache>);
static_assert(!afford::PipelineCache<int>);

TEST_CASE("DirectoryCache: round trip, binding to the key, damage and odd slots", "[pipeline]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "afford_test_cache";
  fs::remove_all(dir);
  std::vector<std::string> notes;
  afford::DirectoryCache cache{dir, [&](const std::string& n) { notes.push_back(n); }};
  CHECK_FALSE(cache.load("grasps", 1));  // absent: no note
  CHECK(notes.empty());
  const std::string bytes("\x01\x02 held\n\x00 x\n", 12);
  cache.store("grasps", 1, bytes);
  REQUIRE(cache.load("grasps", 1));
  CHECK(*cache.load("grasps", 1) == bytes);
  CHECK_FALSE(cache.load("db", 1));  // another kind

  // A valid entry copied onto another key's file is not used.
  fs::copy_file(cache.entry_path("grasps", 1), cache.entry_path("grasps", 2));
  CHECK_FALSE(cache.load("grasps", 2));
  REQUIRE(notes.size() == 1);
  CHECK(notes[0].find("another key") != std::string::npos);

  // A flipped byte, a truncation, an empty file: ignored.
  const fs::path p = cache.entry_path("grasps", 1);
  std::string raw;
  {
    std::ifstream in(p, std::ios::binary | std::ios::ate);
    raw.resize(static_cast<std::size_t>(in.tellg()));
    in.seekg(0);
    in.read(raw.data(), static_cast<std::streamsize>(raw.size()));
    REQUIRE(in);
  }
  for (const std::size_t at : {std::size_t{9}, raw.size() / 2, raw.size() - 1}) {
    std::string bad = raw;
    bad[at] = static_cast<char>(bad[at] ^ 0x40);
    std::ofstream(p, std::ios::binary | std::ios::trunc) << bad;
    CHECK_FALSE(cache.load("grasps", 1));
  }
  std::ofstream(p, std::ios::binary | std::ios::trunc) << raw.substr(0, raw.size() - 3);
  CHECK_FALSE(cache.load("grasps", 1));
  std::ofstream(p, std::ios::binary | std::ios::trunc);
  CHECK_FALSE(cache.load("grasps", 1));

  // A slot that is a directory: ignored with a note, never a false error.
  fs::create_directories(cache.entry_path("db", 7));
  notes.clear();
  CHECK_FALSE(cache.load("db", 7));
  REQUIRE(notes.size() == 1);
  CHECK(notes[0].find("not a regular file") != std::string::npos);
  // ... and storing there reports instead of throwing.
  CHECK_NOTHROW(cache.store("db", 7, "x"));

  // Recomputed entries overwrite damaged ones.
  cache.store("grasps", 1, bytes);
  CHECK(*cache.load("grasps", 1) == bytes);

  // An empty directory keeps nothing.
  const afford::DirectoryCache off{};
  off.store("grasps", 1, bytes);
  CHECK_FALSE(off.load("grasps", 1));
  fs::remove_all(dir);
}
