// SPDX-License-Identifier: MIT
/// @file
/// Byte blobs for results that travel between MPI ranks: little-endian
/// integers, doubles by their bit pattern (so a value arrives bit for bit,
/// the base of the byte-identical outputs of docs/distributed.md) and
/// length-prefixed strings.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "afford/core/error.hpp"

namespace afford::cli::mpi {

/// Appends values to a byte string. Invariant: ByteReader reads back, in
/// the same order, exactly the values written.
class ByteWriter {
 public:
  ByteWriter& u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xffU));
    return *this;
  }
  ByteWriter& i64(std::int64_t v) { return u64(static_cast<std::uint64_t>(v)); }
  ByteWriter& f64(double v) { return u64(std::bit_cast<std::uint64_t>(v)); }
  ByteWriter& str(std::string_view s) {
    u64(s.size());
    out_.append(s);
    return *this;
  }
  [[nodiscard]] const std::string& bytes() const { return out_; }
  [[nodiscard]] std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

/// Reads what a ByteWriter wrote.
/// @throws afford::io_error when the bytes end early (a damaged blob).
class ByteReader {
 public:
  explicit ByteReader(std::string_view bytes) : in_(bytes) {}
  std::uint64_t u64() {
    need(8);
    std::uint64_t v = 0;
    for (std::size_t i = 8; i-- > 0;) v = (v << 8) | static_cast<unsigned char>(in_[at_ + i]);
    at_ += 8;
    return v;
  }
  std::int64_t i64() { return static_cast<std::int64_t>(u64()); }
  double f64() { return std::bit_cast<double>(u64()); }
  std::string str() {
    const std::uint64_t n = u64();
    need(n);
    std::string s(in_.substr(at_, static_cast<std::size_t>(n)));
    at_ += static_cast<std::size_t>(n);
    return s;
  }
  [[nodiscard]] bool done() const { return at_ == in_.size(); }

 private:
  void need(std::uint64_t n) const {
    if (in_.size() - at_ < n) throw io_error("MPI result blob: ends early (damaged message)");
  }
  std::string_view in_;
  std::size_t at_ = 0;
};

}  // namespace afford::cli::mpi
