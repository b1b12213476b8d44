// SPDX-License-Identifier: MIT
/// @file
/// The voting scheme of the paper's §4.3.2 (Alg. 3): the candidate actions
/// of a novel object are combined with its feature relations as in Alg. 1,
/// but each particle remembers its origin candidate; each particle's
/// neighbourhood in the learned database gives P_k (eq. 9), and each
/// candidate receives the mean P_k of its particles that found neighbours.
/// A candidate none of whose particles found a neighbour has no prediction.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "afford/core/concepts.hpp"
#include "afford/core/error.hpp"
#include "afford/core/parallel.hpp"
#include "afford/core/pose.hpp"
#include "afford/core/random.hpp"
#include "afford/learning/combine.hpp"
#include "afford/learning/detail/simd.hpp"
#include "afford/learning/particle.hpp"

namespace afford {

/// What voting needs of a database: the neighbourhood A_k of a query
/// particle (eq. 7) as {s_k, P_k} (eq. 8–9), with P_k NaN when s_k = 0.
/// The ActionPerceptionDB of learning/database.hpp models it.
template <class DB, class R, class A>
concept VotingDatabase = FeatureRelation<R> && Action<A> &&
    requires(const DB& db, const Particle<R, A>& p) {
  { db.query(p) } -> std::convertible_to<Neighbourhood>;
};

/// How vote() turns the neighbourhoods {s_k, P_k} of a candidate's particles
/// into the candidate's P.
enum class VoteAggregation {
  /// Alg. 3, line 12: the mean of P_k over the particles that found
  /// neighbours (each particle one vote, whatever its support).
  mean,
  /// Σ_k s_k·P_k / Σ_k s_k: every database neighbour of every particle counts
  /// once, so a particle whose neighbourhood holds one DB particle weighs less
  /// than one whose neighbourhood holds twenty. With P_k the mean E of the
  /// neighbours (Alg. 3, line 6) this is the success rate of all neighbours
  /// pooled.
  pooled,
  /// Naive-Bayes combination of the votes: each particle's neighbourhood is
  /// shrunk towards the prior (P̃_k = (s_k·P_k + a·p0) / (s_k + a), with
  /// a = VotingParams::prior_weight, p0 = VotingParams::prior) and the
  /// candidate's log-odds are logit(p0) + Σ_k (logit P̃_k − logit p0). A vote
  /// that agrees with the prior changes nothing; a confident, well-supported
  /// one moves the candidate far. The result ranks candidates; it is not a
  /// calibrated probability (votes of one candidate are not independent).
  log_odds,
};

/// How vote() pairs a candidate with the novel object's relations (Alg. 3,
/// line 3: "combine feature relations with candidate actions as in Alg. 1").
enum class VotePairing {
  /// K = particles_per_candidate of the candidate's local relations (origin
  /// within locality_radius), drawn without replacement: every candidate
  /// gets min(K, #local) distinct relations. The default (existing results
  /// were made with it).
  fixed_local,
  /// Alg. 1's draw: each of the K particles draws a relation uniformly from
  /// all relations, with replacement, and keeps it when the candidate lies
  /// within locality_radius of it (the test of combine()), redrawing up to
  /// max_attempts times; a particle whose draws all miss is given up, so a
  /// candidate with few local relations gets fewer (and repeated) votes.
  alg1_rejection,
};

/// Parameters of vote().
///
/// Combination (Alg. 3, line 3): for each candidate, up to
/// @ref particles_per_candidate relations, near the candidate by the
/// locality rule of Alg. 1 (docs/architecture.md §6.1), drawn as @ref pairing says.
/// Drawing per candidate rather than N particles over all pairs gives every
/// candidate the same number of chances to be voted for, and makes the draw
/// for candidate l depend on (seed, object, l) only.
struct VotingParams {
  std::size_t particles_per_candidate = 16;             ///< particles combined per candidate
  double locality_radius = 0.12;                        ///< r_loc, m (same as learning)
  std::uint64_t seed = 1;                               ///< base seed
  std::uint64_t object_id = 0;                          ///< key of the per-object random stream
  unsigned threads = 0;                                 ///< 0 = all cores
  VoteAggregation aggregation = VoteAggregation::mean;  ///< how the votes combine
  double prior = 0.5;         ///< p0 of VoteAggregation::log_odds, in (0, 1)
  double prior_weight = 1.0;  ///< a of VoteAggregation::log_odds (pseudo-count), > 0
  VotePairing pairing = VotePairing::fixed_local;  ///< how relations are drawn
  std::size_t max_attempts = 64;  ///< draws per particle of VotePairing::alg1_rejection, >= 1

  /// @throws afford::invalid_argument naming the bad field.
  void validate() const {
    if (particles_per_candidate == 0) {
      throw invalid_argument("VotingParams: field 'particles_per_candidate' must be >= 1");
    }
    if (!(locality_radius > 0.0) || !std::isfinite(locality_radius)) {
      throw invalid_argument("VotingParams: field 'locality_radius' must be positive and finite");
    }
    if (!(prior > 0.0 && prior < 1.0)) {
      throw invalid_argument("VotingParams: field 'prior' must be in (0, 1), got " +
                             format_number(prior));
    }
    if (!(prior_weight > 0.0) || !std::isfinite(prior_weight)) {
      throw invalid_argument("VotingParams: field 'prior_weight' must be positive and finite");
    }
    if (pairing != VotePairing::fixed_local && pairing != VotePairing::alg1_rejection) {
      throw invalid_argument("VotingParams: field 'pairing' is not a VotePairing");
    }
    if (max_attempts == 0) {
      throw invalid_argument("VotingParams: field 'max_attempts' must be >= 1");
    }
  }
};

/// The prediction of one candidate (Alg. 3, lines 10–14).
/// Invariant: probability is set iff votes > 0, and then lies in [0, 1].
struct CandidatePrediction {
  std::optional<double> probability;  ///< P_avg, mean P_k over particles that found neighbours
  std::uint32_t particles = 0;        ///< particles combined with this candidate
  std::uint32_t votes = 0;            ///< of which found ≥ 1 neighbour in the database
  double mean_support = 0.0;          ///< mean s_k over the voting particles (0 without votes)
};

namespace detail {

/// Indices of the relations within @p radius of @p position (origin distance).
template <FeatureRelation R>
std::vector<std::uint32_t> local_relations(std::span<const R> relations,
                                           const Eigen::Vector3d& position, double radius) {
  std::vector<std::uint32_t> out;
  const double r2 = radius * radius;
  for (std::size_t i = 0; i < relations.size(); ++i) {
    const Eigen::Vector3d o = relation_traits<R>::frame(relations[i]).translation();
    if ((o - position).squaredNorm() <= r2) out.push_back(static_cast<std::uint32_t>(i));
  }
  return out;
}

/// What the draws of one object share: the relations' origins as structure
/// of arrays (the fixed scheme's locality test), also as floats relative to
/// their centre (its conservative pre-test, four at a time), or their
/// inverse frames (Alg. 1's test), computed once per object.
struct PairingContext {
  std::array<std::vector<double>, 3> origin;  ///< x, y, z of each relation's origin
  /// float(origin − centre) per axis, padded with NaN to a multiple of 8.
  std::array<std::vector<float>, 3> offset;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< middle of the finite origins' box
  double extent = 0.0;  ///< max |origin_d − centre_d| over finite coordinates
  std::vector<Eigen::Isometry3d> T_relation_world;
};

template <FeatureRelation R>
PairingContext pairing_context(std::span<const R> relations, VotePairing pairing) {
  PairingContext c;
  if (pairing == VotePairing::fixed_local) {
    const std::size_t n = relations.size();
    for (auto& v : c.origin) v.resize(n);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d o = relation_traits<R>::frame(relations[i]).translation();
      for (Eigen::Index d = 0; d < 3; ++d) {
        c.origin[static_cast<std::size_t>(d)][i] = o[d];
        if (std::isfinite(o[d])) {
          lo[d] = std::min(lo[d], o[d]);
          hi[d] = std::max(hi[d], o[d]);
        }
      }
    }
    for (Eigen::Index d = 0; d < 3; ++d) {
      c.centre[d] = lo[d] <= hi[d] ? 0.5 * lo[d] + 0.5 * hi[d] : 0.0;
    }
    const std::size_t padded = (n + 7) / 8 * 8;
    for (std::size_t d = 0; d < 3; ++d) {
      c.offset[d].assign(padded, std::numeric_limits<float>::quiet_NaN());
      for (std::size_t i = 0; i < n; ++i) {
        const double v = c.origin[d][i] - c.centre[static_cast<Eigen::Index>(d)];
        if (std::isfinite(v)) c.extent = std::max(c.extent, std::fabs(v));
        c.offset[d][i] = static_cast<float>(v);
      }
    }
  } else {
    c.T_relation_world.resize(relations.size());
    for (std::size_t i = 0; i < relations.size(); ++i) {
      c.T_relation_world[i] = rigid_inverse(relation_traits<R>::frame(relations[i]));
    }
  }
  return c;
}

/// Per-thread buffers of the draw (reused from candidate to candidate).
struct DrawScratch {
  std::vector<std::uint32_t> local;  ///< the local relations, ascending
  /// Per 64 origins: bit i of in[w] set iff origin 64·w + i is surely
  /// local by the float pre-test, of maybe[w] iff it is not surely far.
  std::vector<std::uint64_t> in, maybe;
};

/// The float pre-test of local_relations_into(): the candidate's offset
/// from the centre (b) and the float bounds below which a squared distance
/// is surely within r² (sure_in) and at or below which it may be (sure_out).
struct LocalityBounds {
  float bx, by, bz, sure_in, sure_out;
};

/// The pre-test's words (DrawScratch::in, maybe) of the @p n origins whose
/// float offsets are @p fx, @p fy, @p fz (padded with NaN to a multiple of
/// 8), four at a time: d² = (dx·dx + dy·dy) + dz·dz in float.
inline void locality_words(const float* fx, const float* fy, const float* fz, std::size_t n,
                           const LocalityBounds& c, std::uint64_t* in, std::uint64_t* maybe) {
  const simd::F4 sure_in = simd::splat(c.sure_in);
  const simd::F4 sure_out = simd::splat(c.sure_out);
  const simd::F4 bx = simd::splat(c.bx);
  const simd::F4 by = simd::splat(c.by);
  const simd::F4 bz = simd::splat(c.bz);
  for (std::size_t w0 = 0; w0 < n; w0 += 64) {
    const std::size_t e4 = std::min((n + 3) / 4 * 4, w0 + 64);  // the NaN padding: never local
    std::uint64_t a = 0;
    std::uint64_t m = 0;
    for (std::size_t i = w0; i < e4; i += 4) {
      const simd::F4 dx = simd::load(fx + i) - bx;
      const simd::F4 dy = simd::load(fy + i) - by;
      const simd::F4 dz = simd::load(fz + i) - bz;
      const simd::F4 d2 = (dx * dx + dy * dy) + dz * dz;
      a |= static_cast<std::uint64_t>(simd::bits(d2 < sure_in)) << (i - w0);
      m |= static_cast<std::uint64_t>(simd::bits(d2 <= sure_out)) << (i - w0);
    }
    in[w0 / 64] = a;
    maybe[w0 / 64] = m;
  }
}

#if AFFORD_SIMD_HAS_AVX2
/// locality_words() eight origins at a time (AVX2; the same float
/// operations per lane, in the same order, unfused: the same words).
AFFORD_SIMD_AVX2 inline void locality_words_avx2(const float* fx, const float* fy, const float* fz,
                                                 std::size_t n, const LocalityBounds& c,
                                                 std::uint64_t* in, std::uint64_t* maybe) {
  const __m256 sure_in = _mm256_set1_ps(c.sure_in);
  const __m256 sure_out = _mm256_set1_ps(c.sure_out);
  const __m256 bx = _mm256_set1_ps(c.bx);
  const __m256 by = _mm256_set1_ps(c.by);
  const __m256 bz = _mm256_set1_ps(c.bz);
  for (std::size_t w0 = 0; w0 < n; w0 += 64) {
    const std::size_t e8 = std::min((n + 7) / 8 * 8, w0 + 64);
    std::uint64_t a = 0;
    std::uint64_t m = 0;
    for (std::size_t i = w0; i < e8; i += 8) {
      const __m256 dx = _mm256_sub_ps(_mm256_loadu_ps(fx + i), bx);
      const __m256 dy = _mm256_sub_ps(_mm256_loadu_ps(fy + i), by);
      const __m256 dz = _mm256_sub_ps(_mm256_loadu_ps(fz + i), bz);
      const __m256 d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                                      _mm256_mul_ps(dz, dz));
      const auto lt =
          static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(d2, sure_in, _CMP_LT_OQ)));
      const auto le =
          static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(d2, sure_out, _CMP_LE_OQ)));
      a |= static_cast<std::uint64_t>(lt) << (i - w0);
      m |= static_cast<std::uint64_t>(le) << (i - w0);
    }
    in[w0 / 64] = a;
    maybe[w0 / 64] = m;
  }
}
#endif

/// local_relations() from the context's origins into the first m entries
/// of s.local, returned as a span over them (s.local keeps its size: no
/// refill per candidate; the span is taken after any growth). The same
/// list: four origins at a time in float (eight where simd::wide()),
/// relative to the centre, every origin whose float squared
/// distance is clear of r² by M = 64·2⁻²⁴·(E + r)² (E bounds every
/// coordinate's distance from the centre; M exceeds the error of the float
/// rounding of the offsets and of the float arithmetic, fused or not,
/// several times) is decided at once, and the reference test, Eigen's
/// squaredNorm() <= r², decides the rest (all of them where E is not below
/// 1e30).
inline std::span<std::uint32_t> local_relations_into(const PairingContext& context,
                                                     const Eigen::Vector3d& position, double radius,
                                                     DrawScratch& s) {
  const std::size_t n = context.origin[0].size();
  const double r2 = radius * radius;
  const double* ox = context.origin[0].data();
  const double* oy = context.origin[1].data();
  const double* oz = context.origin[2].data();
  if (s.local.size() < n) s.local.resize(n);
  const std::size_t words = (n + 63) / 64;
  if (s.in.size() < words) {
    s.in.resize(words);
    s.maybe.resize(words);
  }
  const Eigen::Vector3d b = position - context.centre;
  const double e = std::max(context.extent, b.cwiseAbs().maxCoeff());
  if (!(e < 1e30)) {  // NaN, infinite or huge: the reference test for every origin
    for (std::size_t w = 0; w < words; ++w) {
      s.in[w] = 0;
      s.maybe[w] = ~std::uint64_t{0} >> (64 - std::min<std::size_t>(64, n - 64 * w));
    }
  } else {
    const double margin = 64.0 * 0x1p-24 * (e + radius) * (e + radius);
    const LocalityBounds c{
        static_cast<float>(b.x()), static_cast<float>(b.y()), static_cast<float>(b.z()),
        std::nextafter(static_cast<float>(r2 - margin), -1.0F),
        std::nextafter(static_cast<float>(r2 + margin), std::numeric_limits<float>::infinity())};
    const float* fx = context.offset[0].data();
    const float* fy = context.offset[1].data();
    const float* fz = context.offset[2].data();
#if AFFORD_SIMD_HAS_AVX2
    if (simd::wide()) {
      locality_words_avx2(fx, fy, fz, n, c, s.in.data(), s.maybe.data());
    } else {
      locality_words(fx, fy, fz, n, c, s.in.data(), s.maybe.data());
    }
#else
    locality_words(fx, fy, fz, n, c, s.in.data(), s.maybe.data());
#endif
  }
  std::uint32_t* local = s.local.data();
  std::size_t m = 0;
  for (std::size_t w = 0; w < words; ++w) {
    std::uint64_t in = s.in[w];
    const std::size_t w0 = 64 * w;
    for (std::uint64_t u = s.maybe[w] & ~in; u != 0; u &= u - 1) {
      const unsigned bit = simd::lowest_bit(u);
      const std::size_t i = w0 + bit;
      if ((Eigen::Vector3d(ox[i], oy[i], oz[i]) - position).squaredNorm() <= r2) {
        in |= std::uint64_t{1} << bit;
      }
    }
    for (; in != 0; in &= in - 1)
      local[m++] = static_cast<std::uint32_t>(w0 + simd::lowest_bit(in));
  }
  return {local, m};
}

/// voting_particles() into @p out with the shared @p context and reused
/// buffers @p scratch; @p slots (when not null) receives, per particle, the
/// draw slot k < particles_per_candidate it filled (vote_counts() needs
/// them: the draw for K' < K is the particles of slots < K').
template <FeatureRelation R, Action A>
void voting_particles_into(std::span<const R> relations, const PairingContext& context,
                           const A& candidate, std::uint32_t l, const VotingParams& params,
                           DrawScratch& scratch, std::vector<Particle<R, A>>& out,
                           std::vector<std::uint32_t>* slots = nullptr) {
  const Eigen::Vector3d position = action_traits<A>::pose(candidate).translation();
  // The particle's object field is informational only; the stream key is object_id.
  const auto object = static_cast<std::int32_t>(params.object_id & 0x7fffffffU);
  if (params.pairing == VotePairing::alg1_rejection) {
    if (relations.empty()) return;
    RandomStream rng(params.seed, {0x616c6731ULL /* "alg1" */, params.object_id, l});
    const double r2 = params.locality_radius * params.locality_radius;
    for (std::size_t k = 0; k < params.particles_per_candidate; ++k) {
      for (std::size_t attempt = 0; attempt < params.max_attempts; ++attempt) {
        const auto j = static_cast<std::uint32_t>(rng.below(relations.size()));
        if (!((context.T_relation_world[j] * position).squaredNorm() <= r2)) continue;
        out.push_back(make_particle(relations[j], candidate, j, l, object));
        if (slots != nullptr) slots->push_back(static_cast<std::uint32_t>(k));
        break;
      }
    }
    return;
  }
  const std::span<std::uint32_t> local =
      local_relations_into(context, position, params.locality_radius, scratch);
  RandomStream rng(params.seed, {0x766f7465ULL /* "vote" */, params.object_id, l});
  const std::size_t take = std::min(params.particles_per_candidate, local.size());
  for (std::size_t k = 0; k < take; ++k) {
    const std::size_t j = k + static_cast<std::size_t>(rng.below(local.size() - k));
    std::swap(local[k], local[j]);
    out.push_back(make_particle(relations[local[k]], candidate, local[k], l, object));
    if (slots != nullptr) slots->push_back(static_cast<std::uint32_t>(k));
  }
}

}  // namespace detail

/// The particles of Alg. 3, line 3, for candidate @p l, each a relation
/// combined with candidate l (Particle::action_index = l, relation_index =
/// the relation). VotePairing::fixed_local: up to
/// params.particles_per_candidate local relations drawn without replacement
/// (partial Fisher–Yates on the stream (seed, {"vote", object_id, l}));
/// VotePairing::alg1_rejection: as many particles, each drawn with rejection
/// on the stream (seed, {"alg1", object_id, l}), in slot order.
template <FeatureRelation R, Action A>
std::vector<Particle<R, A>> voting_particles(std::span<const R> relations, const A& candidate,
                                             std::uint32_t l, const VotingParams& params) {
  const detail::PairingContext context = detail::pairing_context<R>(relations, params.pairing);
  detail::DrawScratch scratch;
  std::vector<Particle<R, A>> out;
  out.reserve(params.particles_per_candidate);
  detail::voting_particles_into<R, A>(relations, context, candidate, l, params, scratch, out);
  return out;
}

/// A database that also answers many queries at once (faster: nearby
/// queries travel through its index together). vote() uses it when present.
template <class DB, class R, class A>
concept BatchVotingDatabase = VotingDatabase<DB, R, A> &&
    requires(const DB& db, std::span<const Particle<R, A>> q, unsigned threads) {
  { db.query_batch(q, threads) } -> std::convertible_to<std::vector<Neighbourhood>>;
};

namespace detail {

/// Lines 10–14 of Alg. 3 for one candidate: combines the database answers
/// @p answers (its particles, in draw order) into its prediction.
inline CandidatePrediction aggregate_votes(std::span<const Neighbourhood> answers,
                                           const VotingParams& params) {
  CandidatePrediction c;
  c.particles = static_cast<std::uint32_t>(answers.size());
  const double logit_prior = std::log(params.prior / (1.0 - params.prior));
  double sum_p = 0.0;
  double sum_s = 0.0;
  double sum_sp = 0.0;
  double sum_logit = 0.0;
  for (const Neighbourhood& n : answers) {
    if (n.support == 0) continue;
    if (!(n.probability >= 0.0 && n.probability <= 1.0)) {
      throw invalid_argument("vote: database answered P = " + format_number(n.probability) +
                             " for a query with support " + std::to_string(n.support));
    }
    const double s_k = static_cast<double>(n.support);
    sum_p += n.probability;
    sum_s += s_k;
    sum_sp += s_k * n.probability;
    if (params.aggregation == VoteAggregation::log_odds) {
      const double shrunk =
          (s_k * n.probability + params.prior_weight * params.prior) / (s_k + params.prior_weight);
      sum_logit += std::log(shrunk / (1.0 - shrunk)) - logit_prior;
    }
    ++c.votes;
  }
  if (c.votes > 0) {
    switch (params.aggregation) {
      case VoteAggregation::mean:
        c.probability = sum_p / static_cast<double>(c.votes);
        break;
      case VoteAggregation::pooled:
        c.probability = std::clamp(sum_sp / sum_s, 0.0, 1.0);
        break;
      case VoteAggregation::log_odds:
        c.probability = 1.0 / (1.0 + std::exp(-(logit_prior + sum_logit)));
        break;
    }
    c.mean_support = sum_s / static_cast<double>(c.votes);
  }
  return c;
}

}  // namespace detail

/// vote() for several particle counts at once: result i equals
/// vote() with particles_per_candidate = @p counts[i], bit for bit, but the
/// particles are drawn and the database is asked once, for the largest
/// count. (Both pairings fill draw slots in order from one stream, so the
/// particles of the first c slots of a larger draw are the draw of c.) Used to compare voting
/// particle counts, e.g. in a parameter search. params.particles_per_candidate
/// is ignored.
/// @throws afford::invalid_argument on bad params, an empty @p counts or a
///         zero count, or a database answer outside [0, 1].
template <FeatureRelation R, Action A, class DB>
  requires VotingDatabase<DB, R, A> std::vector<std::vector<CandidatePrediction>> vote_counts(
      const DB& db, std::span<const R> relations, std::span<const A> candidates,
      const VotingParams& params, std::span<const std::size_t> counts) {
    if (counts.empty()) throw invalid_argument("vote_counts: no particle count given");
    VotingParams p = params;
    p.particles_per_candidate = 0;
    for (const std::size_t c : counts) {
      if (c == 0) throw invalid_argument("vote_counts: a particle count must be >= 1");
      p.particles_per_candidate = std::max(p.particles_per_candidate, c);
    }
    p.validate();
    // Line 3: the particles of every candidate (each candidate's draw is
    // independent), in chunks of candidates, each chunk into one buffer
    // (with each particle's draw slot and each candidate's count), joined
    // in candidate order.
    const detail::PairingContext context = detail::pairing_context<R>(relations, p.pairing);
    const std::size_t chunk = 32;
    const std::size_t chunks = (candidates.size() + chunk - 1) / chunk;
    std::vector<std::vector<Particle<R, A>>> drawn(chunks);
    std::vector<std::vector<std::uint32_t>> drawn_slots(chunks);
    std::vector<std::size_t> first(candidates.size() + 1, 0);
    // A fixed draw takes at most min(K, #relations) per candidate (Alg. 1's
    // may repeat relations and grows the buffer past it).
    const std::size_t per = std::min(p.particles_per_candidate, relations.size());
    parallel_for(
        chunks,
        [&](std::size_t ci) {
          detail::DrawScratch scratch;
          const std::size_t l1 = std::min(candidates.size(), (ci + 1) * chunk);
          drawn[ci].reserve((l1 - ci * chunk) * per);
          drawn_slots[ci].reserve((l1 - ci * chunk) * per);
          for (std::size_t l = ci * chunk; l < l1; ++l) {
            detail::voting_particles_into<R, A>(relations, context, candidates[l],
                                                static_cast<std::uint32_t>(l), p, scratch,
                                                drawn[ci], &drawn_slots[ci]);
            first[l + 1] = drawn[ci].size();  // within the chunk, for now
          }
        },
        p.threads, 1);
    std::vector<Particle<R, A>> all;
    std::vector<std::uint32_t> slots;
    {
      std::size_t total = 0;
      for (const auto& v : drawn) total += v.size();
      all.reserve(total);
      slots.reserve(total);
    }
    for (std::size_t ci = 0; ci < chunks; ++ci) {
      const std::size_t base = all.size();
      for (std::size_t l = ci * chunk; l < std::min(candidates.size(), (ci + 1) * chunk); ++l) {
        first[l + 1] += base;
      }
      all.insert(all.end(), drawn[ci].begin(), drawn[ci].end());
      slots.insert(slots.end(), drawn_slots[ci].begin(), drawn_slots[ci].end());
      std::vector<Particle<R, A>>().swap(drawn[ci]);
    }
    // Lines 4–8: the neighbourhood of every particle in the database.
    std::vector<Neighbourhood> answers;
    if constexpr (BatchVotingDatabase<DB, R, A>) {
      answers = db.query_batch(std::span<const Particle<R, A>>(all), p.threads);
    } else {
      answers.resize(all.size());
      parallel_for(
          all.size(), [&](std::size_t k) { answers[k] = db.query(all[k]); }, p.threads, 64);
    }
    if (answers.size() != all.size()) {
      throw invalid_argument("vote: the database answered " + std::to_string(answers.size()) +
                             " of " + std::to_string(all.size()) + " queries");
    }
    // Lines 10–14: back-project to the origin candidates, per count.
    std::vector<std::vector<CandidatePrediction>> out(counts.size());
    for (std::size_t i = 0; i < counts.size(); ++i) {
      out[i].resize(candidates.size());
      for (std::size_t l = 0; l < candidates.size(); ++l) {
        // The particles of the draw for counts[i]: those of slots < counts[i].
        const auto b = slots.begin() + static_cast<std::ptrdiff_t>(first[l]);
        const auto e = slots.begin() + static_cast<std::ptrdiff_t>(first[l + 1]);
        const std::size_t n = static_cast<std::size_t>(std::lower_bound(b, e, counts[i]) - b);
        out[i][l] = detail::aggregate_votes(
            std::span<const Neighbourhood>(answers.data() + first[l], n), p);
      }
    }
    return out;
  }

/// Alg. 3: predicts the success probability of every candidate of a novel
/// object from its relations and a learned database.
///
/// For each particle ρ_C,k of candidate l, the database query gives
/// {s_k, P_k}; particles with s_k = 0 do not vote; the candidate's
/// prediction is the mean P_k over the voting particles (line 12).
/// Whether P_k is the mean E of the neighbours (Alg. 3, line 6) or the mean
/// of their stored P is the database's choice (see the CLI's IndexDatabase).
/// Deterministic: the result depends on (db, relations, candidates, params)
/// only, not on the thread count. Thread-safety: db.query must be callable
/// concurrently (const).
/// @tparam DB a VotingDatabase for (R, A); a BatchVotingDatabase is asked
///         all queries in one call
/// @return one CandidatePrediction per candidate, in candidate order
/// @throws afford::invalid_argument on bad params or a database answer
///         outside [0, 1].
template <FeatureRelation R, Action A, class DB>
  requires VotingDatabase<DB, R, A> std::vector<CandidatePrediction> vote(
      const DB& db, std::span<const R> relations, std::span<const A> candidates,
      const VotingParams& params = {}) {
    params.validate();
    const std::size_t count = params.particles_per_candidate;
    return std::move(vote_counts<R, A>(db, relations, candidates, params,
                                       std::span<const std::size_t>(&count, 1))
                         .front());
  }

/// The predictions as the evaluation layer wants them (nullopt = no vote).
inline std::vector<std::optional<double>> predicted_probabilities(
    const std::vector<CandidatePrediction>& predictions) {
  std::vector<std::optional<double>> p;
  p.reserve(predictions.size());
  for (const auto& c : predictions) p.push_back(c.probability);
  return p;
}

}  // namespace afford
