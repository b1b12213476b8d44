// SPDX-License-Identifier: MIT
/// @file
/// The pipeline's cache hook: where simulated grasp outcomes and learned
/// databases may be kept between runs. A cache maps (kind, 64-bit key) to
/// opaque bytes; the pipeline makes the keys (hashes of every input that
/// changes the result) and the bytes. NoCache (the default) keeps nothing;
/// DirectoryCache keeps one file per entry.
#pragma once

#include <concepts>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

#include "afford/core/atomic_file.hpp"
#include "afford/core/error.hpp"
#include "afford/core/hash.hpp"

namespace afford {

/// A cache for the pipeline's expensive results.
///
/// Requirements on C:
///  - `cache.load(kind, key)` returns the bytes last stored under (kind, key),
///    or std::nullopt when there are none or they cannot be trusted (a
///    damaged entry must never be returned);
///  - `cache.store(kind, key, bytes)` keeps them; failing to store is not an
///    error (it only costs time later), so it must not throw for that.
///  - both may be called from several threads at once, and several processes
///    may share one cache.
///
/// Example:
/// @code
///   afford::DirectoryCache cache{".cache/afford"};      // models PipelineCache
///   static_assert(afford::PipelineCache<afford::DirectoryCache>);
///   cache.store("grasps", key, bytes);
///   if (auto b = cache.load("grasps", key)) use(*b);
/// @endcode
template <class C>
concept PipelineCache = requires(const C& cache, std::string_view kind, std::uint64_t key,
                                 std::string_view bytes) {
  { cache.load(kind, key) } -> std::same_as<std::optional<std::string>>;
  cache.store(kind, key, bytes);
};

/// The cache that keeps nothing (every result is recomputed).
struct NoCache {
  [[nodiscard]] std::optional<std::string> load(std::string_view /*kind*/,
                                                std::uint64_t /*key*/) const {
    return std::nullopt;
  }
  void store(std::string_view /*kind*/, std::uint64_t /*key*/, std::string_view /*bytes*/) const {}
};

/// A cache of one file per entry: `directory/kind/<16 hex digits of key>.bin`.
///
/// Each entry records its kind and key and a checksum of its bytes, so an
/// entry copied onto another key's file, a truncated or damaged one, or a
/// slot that is not a regular file is detected and ignored (load() returns
/// std::nullopt and calls `note` with one line saying why); entries are
/// written atomically (write to a temporary file, then rename), so
/// concurrent runs and processes sharing the directory see either the old
/// entry or the new one. An empty directory disables the cache.
struct DirectoryCache {
  std::filesystem::path directory;  ///< empty = keep nothing
  /// Receives a one-line note when an entry is ignored or cannot be written
  /// (the library never prints; programs may). May be called from any thread.
  std::function<void(const std::string&)> note;

  /// The file of (kind, key).
  [[nodiscard]] std::filesystem::path entry_path(std::string_view kind, std::uint64_t key) const {
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(key));
    return directory / std::string(kind) / (std::string(hex) + ".bin");
  }

  [[nodiscard]] std::optional<std::string> load(std::string_view kind, std::uint64_t key) const {
    if (directory.empty()) return std::nullopt;
    const std::filesystem::path path = entry_path(kind, key);
    std::error_code ec;
    const auto status = std::filesystem::status(path, ec);
    if (ec || !std::filesystem::exists(status)) return std::nullopt;
    if (!std::filesystem::is_regular_file(status)) {
      tell(path, "is not a regular file; recomputing");
      return std::nullopt;
    }
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    const std::streamoff size = in ? static_cast<std::streamoff>(in.tellg()) : -1;
    std::string raw(size > 0 ? static_cast<std::size_t>(size) : 0, '\0');
    in.seekg(0);
    if (size < 0 || !in.read(raw.data(), static_cast<std::streamsize>(raw.size()))) {
      tell(path, "cannot be read; recomputing");
      return std::nullopt;
    }
    auto bytes = unwrap(raw, kind, key);
    if (!bytes) tell(path, "is damaged or belongs to another key; recomputing");
    return bytes;
  }

  void store(std::string_view kind, std::uint64_t key, std::string_view bytes) const {
    if (directory.empty()) return;
    const std::filesystem::path path = entry_path(kind, key);
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    try {
      const std::string entry = wrap(kind, key, bytes);
      write_file_atomically(path, [&](std::ostream& out) {
        out.write(entry.data(), static_cast<std::streamsize>(entry.size()));
      });
    } catch (const std::exception& e) {
      tell(path, std::string("cannot be written (") + e.what() + "); not cached");
    }
  }

  /// The bytes of an entry file: magic, kind, key, length, bytes, checksum.
  [[nodiscard]] static std::string wrap(std::string_view kind, std::uint64_t key,
                                        std::string_view bytes) {
    std::string out(magic);
    append_u64(out, kind.size());
    out.append(kind);
    append_u64(out, key);
    append_u64(out, bytes.size());
    out.append(bytes);
    append_u64(out, Fnv1a().bytes(out.data(), out.size()).value());
    return out;
  }

  /// The bytes of an entry file made by wrap(), or std::nullopt when it is
  /// damaged or was made for another (kind, key).
  [[nodiscard]] static std::optional<std::string> unwrap(std::string_view raw,
                                                         std::string_view kind, std::uint64_t key) {
    std::size_t at = magic.size();
    if (raw.size() < at + 8 || raw.substr(0, at) != magic) return std::nullopt;
    const auto read_u64 = [&](std::uint64_t& v) {
      if (raw.size() - at < 8) return false;
      v = 0;
      for (std::size_t i = 8; i-- > 0;) v = (v << 8) | static_cast<unsigned char>(raw[at + i]);
      at += 8;
      return true;
    };
    std::uint64_t n = 0, k = 0, len = 0, check = 0;
    if (!read_u64(n) || n != kind.size() || raw.size() - at < n) return std::nullopt;
    if (raw.substr(at, n) != kind) return std::nullopt;
    at += n;
    if (!read_u64(k) || k != key || !read_u64(len) || raw.size() - at < len) return std::nullopt;
    const std::size_t body = at;
    at += len;
    const std::size_t end = at;
    if (!read_u64(check) || at != raw.size()) return std::nullopt;
    if (Fnv1a().bytes(raw.data(), end).value() != check) return std::nullopt;
    return std::string(raw.substr(body, len));
  }

 private:
  static constexpr std::string_view magic = "AFCACHE2";

  static void append_u64(std::string& out, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffU));
  }
  void tell(const std::filesystem::path& path, const std::string& what) const {
    if (note) note("cache entry " + path.string() + " " + what);
  }
};

}  // namespace afford
