// SPDX-License-Identifier: MIT
/// @file
/// FNV-1a (64 bit): the one hash of the project, for file checksums and the
/// cache keys of simulated grasps and learned databases. Not cryptographic;
/// stable across platforms and versions (changing it invalidates caches).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace afford {

/// FNV-1a 64-bit over @p n bytes, continuing from @p h (the offset basis by default).
inline std::uint64_t fnv1a64(const unsigned char* data, std::size_t n,
                             std::uint64_t h = 0xcbf29ce484222325ULL) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= data[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

/// Chainable FNV-1a hasher: `Fnv1a().str(name).u64(id).f64(x).value()`.
/// Numbers are hashed as their in-memory bytes (little-endian on every
/// supported platform); strings with their length first, so "ab","c" and
/// "a","bc" differ.
class Fnv1a {
 public:
  Fnv1a& bytes(const void* data, std::size_t n) {
    h_ = fnv1a64(static_cast<const unsigned char*>(data), n, h_);
    return *this;
  }
  Fnv1a& f64(double v) { return bytes(&v, sizeof v); }
  Fnv1a& u64(std::uint64_t v) { return bytes(&v, sizeof v); }
  Fnv1a& str(std::string_view s) { return u64(s.size()).bytes(s.data(), s.size()); }
  [[nodiscard]] std::uint64_t value() const { return h_; }
  /// The hash as 16 lower-case hex digits (a file-name-safe cache key).
  [[nodiscard]] std::string hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

}  // namespace afford
