// SPDX-License-Identifier: MIT
/// @file
/// Internal: two doubles (or four floats) at a time for the hot comparison
/// loops (the query index's leaf tests, the voting draw's locality test). SSE2 where the
/// compiler targets it (every x86-64), two scalars otherwise; both give the
/// IEEE results of the scalar expressions they replace (no fused
/// operations), so a comparison decides exactly as the reference does.
/// No stability promise.
///
/// The wide paths: on x86-64 with GCC or Clang, a few loops also have an
/// AVX2 version (eight floats at a time), compiled for that target alone
/// (`AFFORD_SIMD_AVX2` on the function, never -march) and chosen at run
/// time by wide(): the CPU runs AVX2 and use_wide(false) was not called.
/// Each does lane by lane the IEEE operations of the four-float loop it
/// replaces, in the same order and unfused, so it decides the same bits.
#pragma once

#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#include <xmmintrin.h>
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
/// The wide paths exist in this build (x86-64, GCC or Clang).
#define AFFORD_SIMD_HAS_AVX2 1
/// Compiles one function for AVX2 (its callers choose it by wide()).
#define AFFORD_SIMD_AVX2 __attribute__((target("avx2")))
#else
#define AFFORD_SIMD_HAS_AVX2 0
#endif

namespace afford::detail::simd {

#if defined(__SSE2__)

/// Two doubles.
struct D2 {
  __m128d v;
};
/// Two lane predicates (all bits set or clear per lane).
struct M2 {
  __m128d v;
};

inline D2 load(const double* p) { return {_mm_loadu_pd(p)}; }
inline D2 splat(double x) { return {_mm_set1_pd(x)}; }
inline D2 operator-(D2 a, D2 b) { return {_mm_sub_pd(a.v, b.v)}; }
inline D2 operator+(D2 a, D2 b) { return {_mm_add_pd(a.v, b.v)}; }
inline D2 operator*(D2 a, D2 b) { return {_mm_mul_pd(a.v, b.v)}; }
/// |a| (clears the sign bit, as std::fabs).
inline D2 abs(D2 a) { return {_mm_andnot_pd(_mm_set1_pd(-0.0), a.v)}; }
/// a < b per lane (false for NaN, as the scalar <).
inline M2 operator<(D2 a, D2 b) { return {_mm_cmplt_pd(a.v, b.v)}; }
/// a <= b per lane (false for NaN, as the scalar <=).
inline M2 operator<=(D2 a, D2 b) { return {_mm_cmple_pd(a.v, b.v)}; }
inline M2 operator&(M2 a, M2 b) { return {_mm_and_pd(a.v, b.v)}; }
inline M2 operator|(M2 a, M2 b) { return {_mm_or_pd(a.v, b.v)}; }
inline M2 all_true() { return {_mm_castsi128_pd(_mm_set1_epi32(-1))}; }
/// Bit k set iff lane k is true.
inline unsigned bits(M2 m) { return static_cast<unsigned>(_mm_movemask_pd(m.v)); }

/// Four floats (the voting draw's conservative pre-test).
struct F4 {
  __m128 v;
};
/// Four lane predicates.
struct M4 {
  __m128 v;
};

inline F4 load(const float* p) { return {_mm_loadu_ps(p)}; }
inline F4 splat(float x) { return {_mm_set1_ps(x)}; }
inline F4 operator-(F4 a, F4 b) { return {_mm_sub_ps(a.v, b.v)}; }
inline F4 operator+(F4 a, F4 b) { return {_mm_add_ps(a.v, b.v)}; }
inline F4 operator*(F4 a, F4 b) { return {_mm_mul_ps(a.v, b.v)}; }
/// a < b per lane (false for NaN).
inline M4 operator<(F4 a, F4 b) { return {_mm_cmplt_ps(a.v, b.v)}; }
/// a <= b per lane (false for NaN).
inline M4 operator<=(F4 a, F4 b) { return {_mm_cmple_ps(a.v, b.v)}; }
/// |a| (clears the sign bit, as std::fabs).
inline F4 abs(F4 a) { return {_mm_andnot_ps(_mm_set1_ps(-0.0F), a.v)}; }
inline M4 operator&(M4 a, M4 b) { return {_mm_and_ps(a.v, b.v)}; }
inline M4 operator|(M4 a, M4 b) { return {_mm_or_ps(a.v, b.v)}; }
inline M4 all_true4() { return {_mm_castsi128_ps(_mm_set1_epi32(-1))}; }
/// Bit k set iff lane k is true.
inline unsigned bits(M4 m) { return static_cast<unsigned>(_mm_movemask_ps(m.v)); }

#else

struct F4 {
  float a, b, c, d;
};
struct M4 {
  bool a, b, c, d;
};

inline F4 load(const float* p) { return {p[0], p[1], p[2], p[3]}; }
inline F4 splat(float x) { return {x, x, x, x}; }
inline F4 operator-(F4 x, F4 y) { return {x.a - y.a, x.b - y.b, x.c - y.c, x.d - y.d}; }
inline F4 operator+(F4 x, F4 y) { return {x.a + y.a, x.b + y.b, x.c + y.c, x.d + y.d}; }
inline F4 operator*(F4 x, F4 y) { return {x.a * y.a, x.b * y.b, x.c * y.c, x.d * y.d}; }
inline M4 operator<(F4 x, F4 y) { return {x.a < y.a, x.b < y.b, x.c < y.c, x.d < y.d}; }
inline M4 operator<=(F4 x, F4 y) { return {x.a <= y.a, x.b <= y.b, x.c <= y.c, x.d <= y.d}; }
inline F4 abs(F4 x) { return {std::fabs(x.a), std::fabs(x.b), std::fabs(x.c), std::fabs(x.d)}; }
inline M4 operator&(M4 x, M4 y) { return {x.a && y.a, x.b && y.b, x.c && y.c, x.d && y.d}; }
inline M4 operator|(M4 x, M4 y) { return {x.a || y.a, x.b || y.b, x.c || y.c, x.d || y.d}; }
inline M4 all_true4() { return {true, true, true, true}; }
inline unsigned bits(M4 m) {
  return (m.a ? 1U : 0U) | (m.b ? 2U : 0U) | (m.c ? 4U : 0U) | (m.d ? 8U : 0U);
}

struct D2 {
  double a, b;
};
struct M2 {
  bool a, b;
};

inline D2 load(const double* p) { return {p[0], p[1]}; }
inline D2 splat(double x) { return {x, x}; }
inline D2 operator-(D2 x, D2 y) { return {x.a - y.a, x.b - y.b}; }
inline D2 operator+(D2 x, D2 y) { return {x.a + y.a, x.b + y.b}; }
inline D2 operator*(D2 x, D2 y) { return {x.a * y.a, x.b * y.b}; }
inline D2 abs(D2 x) { return {std::fabs(x.a), std::fabs(x.b)}; }
inline M2 operator<(D2 x, D2 y) { return {x.a < y.a, x.b < y.b}; }
inline M2 operator<=(D2 x, D2 y) { return {x.a <= y.a, x.b <= y.b}; }
inline M2 operator&(M2 x, M2 y) { return {x.a && y.a, x.b && y.b}; }
inline M2 operator|(M2 x, M2 y) { return {x.a || y.a, x.b || y.b}; }
inline M2 all_true() { return {true, true}; }
inline unsigned bits(M2 m) { return (m.a ? 1U : 0U) | (m.b ? 2U : 0U); }

#endif

/// True when this CPU (and its OS) runs AVX2 and this build has the wide paths.
inline bool cpu_has_avx2() {
#if AFFORD_SIMD_HAS_AVX2
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") != 0;
#else
  return false;
#endif
}

/// The switch behind wide(); starts as cpu_has_avx2().
inline std::atomic<bool>& wide_switch() {
  static std::atomic<bool> on{cpu_has_avx2()};
  return on;
}

/// Whether the AVX2 loops run (the same decisions either way; see the file comment).
inline bool wide() { return wide_switch().load(std::memory_order_relaxed); }

/// Turns the AVX2 loops off, or back on where the CPU runs them (tests
/// compare both paths); returns the previous wide().
inline bool use_wide(bool on) {
  return wide_switch().exchange(on && cpu_has_avx2(), std::memory_order_relaxed);
}

/// std::max(a, b), i.e. (a < b) ? b : a, NaN operands and signed zeros
/// included, without a branch (MAXSD returns its second operand unless the
/// first is greater).
inline double max_of(double a, double b) {
#if defined(__SSE2__)
  return _mm_cvtsd_f64(_mm_max_sd(_mm_set_sd(b), _mm_set_sd(a)));
#else
  return (a < b) ? b : a;
#endif
}

/// std::min(a, b), i.e. (b < a) ? b : a, without a branch (MINSD).
inline double min_of(double a, double b) {
#if defined(__SSE2__)
  return _mm_cvtsd_f64(_mm_min_sd(_mm_set_sd(b), _mm_set_sd(a)));
#else
  return (b < a) ? b : a;
#endif
}

/// (b < a || a != a) ? b : a (std::fmin's choice of operand where at most
/// one is NaN), without a branch.
inline double fmin_of(double a, double b) {
#if defined(__SSE2__)
  const __m128d va = _mm_set_sd(a);
  const __m128d vb = _mm_set_sd(b);
  const __m128d nan_a = _mm_cmpunord_sd(va, va);
  const __m128d m = _mm_min_sd(vb, va);  // (b < a) ? b : a
  return _mm_cvtsd_f64(_mm_or_pd(_mm_and_pd(nan_a, vb), _mm_andnot_pd(nan_a, m)));
#else
  return (b < a || a != a) ? b : a;
#endif
}

/// @p c ? @p a : @p b on the bits, without a branch.
inline double pick(bool c, double a, double b) {
  const std::uint64_t m = 0U - static_cast<std::uint64_t>(c);
  return std::bit_cast<double>((std::bit_cast<std::uint64_t>(a) & m) |
                               (std::bit_cast<std::uint64_t>(b) & ~m));
}

/// Index of the lowest set bit of @p w (w != 0).
inline unsigned lowest_bit(std::uint64_t w) { return static_cast<unsigned>(std::countr_zero(w)); }

}  // namespace afford::detail::simd
