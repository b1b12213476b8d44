// SPDX-License-Identifier: MIT
// Learning: particles, metrics, threshold policies, the exact neighbourhood
// analysis against brute force, combination and the two-stage analysis.
#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "afford/core/angles.hpp"
#include "afford/core/pose.hpp"
#include "afford/core/random.hpp"
#include "afford/learning/combine.hpp"
#include "afford/learning/database.hpp"
#include "afford/learning/detail/synthetic.hpp"
#include "afford/learning/metric.hpp"
#include "afford/learning/neighbourhood.hpp"
#include "afford/learning/particle.hpp"
#include "afford/learning/thresholds.hpp"
#include "afford/learning/two_stage.hpp"
#include "afford/perception/relations.hpp"

namespace {

using afford::Neighbourhood;
using afford::Particle;
using afford::PoseAction;

// A user relation: one curvature parameter (a length kind, 1/m).
struct CurvatureRelation {
  static constexpr int order = 1;
  static constexpr std::string_view name = "curvature";
  static constexpr bool has_boundary = false;
  static constexpr bool has_boundary_direction = false;
  static constexpr std::array<afford::ParameterKind, 1> parameter_kinds{
      afford::ParameterKind::length};
  static constexpr std::array<std::string_view, 1> parameter_names{"kappa"};
  Eigen::Isometry3d T_world_relation = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 1, 1> parameters = Eigen::Matrix<double, 1, 1>::Zero();
};

// A user action.
struct Push {
  Eigen::Isometry3d T;
  int tool = 0;
  double moved = 0.0;
  [[nodiscard]] Eigen::Isometry3d pose() const { return T; }
  [[nodiscard]] int kind() const { return tool; }
  [[nodiscard]] double evaluation() const { return moved; }
};

// Negative concept checks.
struct NoParameterNames {
  static constexpr int order = 1;
  static constexpr std::string_view name = "bad";
  static constexpr bool has_boundary = false;
  static constexpr bool has_boundary_direction = false;
  static constexpr std::array<afford::ParameterKind, 1> parameter_kinds{
      afford::ParameterKind::length};
  Eigen::Isometry3d T_world_relation = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 1, 1> parameters;
};
struct WrongParameterSize {
  static constexpr int order = 2;
  static constexpr std::string_view name = "bad2";
  static constexpr bool has_boundary = false;
  static constexpr bool has_boundary_direction = false;
  static constexpr std::array<afford::ParameterKind, 2> parameter_kinds{
      afford::ParameterKind::length, afford::ParameterKind::angle};
  static constexpr std::array<std::string_view, 1> parameter_names{"a"};
  Eigen::Isometry3d T_world_relation = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 2, 1> parameters;
};
struct NoKind {
  [[nodiscard]] Eigen::Isometry3d pose() const { return Eigen::Isometry3d::Identity(); }
  [[nodiscard]] double evaluation() const { return 0.0; }
};
struct NotAPolicy {
  double multiplier = 1.0;
};

static_assert(afford::FeatureRelation<CurvatureRelation>);
static_assert(afford::Action<Push>);
static_assert(!afford::FeatureRelation<NoParameterNames>);
static_assert(!afford::FeatureRelation<WrongParameterSize>);
static_assert(!afford::FeatureRelation<int>);
static_assert(!afford::Action<NoKind>);
static_assert(!afford::Action<double>);
static_assert(afford::ThresholdPolicy<afford::Scott, afford::U2Boundary, PoseAction>);
static_assert(afford::ThresholdPolicy<afford::Manual, CurvatureRelation, Push>);
static_assert(!afford::ThresholdPolicy<NotAPolicy, afford::U2, PoseAction>);
static_assert(afford::distance_dimension<afford::U2Boundary> == 9);
static_assert(afford::ParticleMetric<afford::U2>::is_wrapped(6));
static_assert(!afford::ParticleMetric<afford::U2>::is_wrapped(5));

template <class R>
std::vector<Particle<R, PoseAction>> random_particles(std::size_t n, std::uint64_t seed) {
  return afford::detail::synthetic_particles<R, PoseAction>(n, seed);
}

template <class R>
afford::threshold_vector<R> test_thresholds(double scale) {
  afford::threshold_vector<R> t;
  t[0] = t[1] = t[2] = 0.03 * scale;
  t[3] = 1.2 * scale;
  for (std::size_t j = 0; j < afford::relation_traits<R>::parameter_count; ++j) {
    const auto k = afford::relation_traits<R>::parameter_kinds[j];
    t[static_cast<Eigen::Index>(4 + j)] = k == afford::ParameterKind::length  ? 0.03 * scale
                                          : k == afford::ParameterKind::angle ? 0.4 * scale
                                                                              : 1.3 * scale;
  }
  return t;
}

template <class R>
void require_same(const std::vector<Neighbourhood>& a, const std::vector<Neighbourhood>& b) {
  REQUIRE(a.size() == b.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].support != b[i].support) ++bad;
    if (!(a[i].probability == b[i].probability) &&
        !(std::isnan(a[i].probability) && std::isnan(b[i].probability))) {
      ++bad;
    }
  }
  CHECK(bad == 0);
}

}  // namespace

TEMPLATE_TEST_CASE("metric laws: d(x,x)=0, symmetry, sign flip, wrap", "[learning][metric]",
                   afford::U1, afford::U2, afford::U2Boundary, CurvatureRelation) {
  using R = TestType;
  using M = afford::ParticleMetric<R>;
  const auto ps = random_particles<R>(200, 3);
  const auto t = test_thresholds<R>(1.0);
  for (std::size_t i = 0; i + 1 < ps.size(); ++i) {
    const auto dii = M::distance(ps[i], ps[i]);
    for (Eigen::Index d = 0; d < dii.size(); ++d) CHECK(dii[d] < 1e-4);
    CHECK(M::neighbours(ps[i], ps[i], t));
    const auto dij = M::distance(ps[i], ps[i + 1]);
    const auto dji = M::distance(ps[i + 1], ps[i]);
    CHECK((dij - dji).cwiseAbs().maxCoeff() == 0.0);
    CHECK(M::neighbours(ps[i], ps[i + 1], t) == M::neighbours(ps[i + 1], ps[i], t));
    // q and −q are the same rotation.
    auto flipped = ps[i];
    flipped.rotation.coeffs() = -flipped.rotation.coeffs();
    CHECK(M::distance(ps[i], flipped)[3] == M::distance(ps[i], ps[i])[3]);
  }
}

TEST_CASE("azimuth wrap and strict thresholds", "[learning][metric]") {
  using R = afford::U2;
  Particle<R, PoseAction> a;
  Particle<R, PoseAction> b;
  a.parameters << 1.0, 1.0, afford::pi - 0.05, 0.05;
  b.parameters << 1.0, 1.0, -afford::pi + 0.05, 0.05;
  const auto d = afford::ParticleMetric<R>::distance(a, b);
  CHECK(d[6] == Approx(0.1).margin(1e-12));
  auto t = test_thresholds<R>(1.0);
  t[6] = 0.2;
  CHECK(afford::ParticleMetric<R>::neighbours(a, b, t));
  // Exactly at the threshold is outside (strict <).
  b = a;
  b.position.x() = a.position.x() + 0.25;
  t[0] = 0.25;
  CHECK(std::fabs(a.position.x() - b.position.x()) == 0.25);
  CHECK_FALSE(afford::ParticleMetric<R>::neighbours(a, b, t));
  b.kind = 1;
  b.position = a.position;
  CHECK_FALSE(afford::ParticleMetric<R>::neighbours(a, b, t));  // other kind
}

TEMPLATE_TEST_CASE("analysis equals brute force, any threads and index sizes",
                   "[learning][analysis]", afford::U1, afford::U2, afford::U2Boundary,
                   CurvatureRelation) {
  using R = TestType;
  const auto ps = random_particles<R>(1500, 11);
  const std::span<const Particle<R, PoseAction>> span(ps);
  for (const double scale : {0.5, 1.0, 2.0}) {
    const auto t = test_thresholds<R>(scale);
    const auto brute = afford::analyse_brute_force<R, PoseAction>(span, t, 2);
    for (const unsigned threads : {1U, 2U, 3U}) {
      for (const std::size_t leaf : {1U, 8U, 33U}) {
        afford::AnalysisOptions opt;
        opt.threads = threads;
        opt.index.leaf_size = leaf;
        opt.index.block_size = leaf == 1 ? 1 : 16;
        opt.index.symmetric = leaf != 33;  // both walks: symmetric and per block
        require_same<R>(afford::analyse<R, PoseAction>(span, t, opt), brute);
      }
    }
    for (const auto& n : brute) CHECK(n.support >= 1);
  }
}

TEST_CASE("analysis exact at ties, wrap, sign flips and huge thresholds", "[learning][analysis]") {
  using R = afford::U2Boundary;
  // Grid values: many differences land exactly on the thresholds.
  afford::RandomStream rng(5);
  std::vector<Particle<R, PoseAction>> ps(1200);
  for (auto& p : ps) {
    p.position = Eigen::Vector3d(0.25 * static_cast<double>(rng.below(5)),
                                 0.5 * static_cast<double>(rng.below(3)),
                                 0.125 * static_cast<double>(rng.below(4)));
    const double ang = 0.25 * static_cast<double>(rng.below(12));
    Eigen::Quaterniond q(Eigen::AngleAxisd(ang, Eigen::Vector3d::UnitZ()));
    if (rng.uniform() < 0.5) q.coeffs() = -q.coeffs();
    p.rotation = q;
    p.parameters << 0.5 * static_cast<double>(rng.below(6)),
        0.25 * static_cast<double>(rng.below(4)),
        afford::wrap_angle(afford::pi - 0.5 * static_cast<double>(rng.below(13))),
        rng.uniform() < 0.3 ? afford::pi : -afford::pi + 1e-9 * static_cast<double>(rng.below(3)),
        0.25 * static_cast<double>(rng.below(3));
    p.kind = static_cast<int>(rng.below(2));
    p.evaluation = rng.uniform() < 0.3 ? 1.0 : 0.0;
  }
  const std::span<const Particle<R, PoseAction>> span(ps);
  std::vector<afford::threshold_vector<R>> ts;
  afford::threshold_vector<R> t;
  t << 0.25, 0.5, 0.125, 0.5, 0.5, 0.25, 0.5, 0.5, 0.25;  // ties everywhere
  ts.push_back(t);
  t << 0.26, 0.51, 0.13, 1.0, 1.1, 0.3, 3.2, 4.0, 0.3;  // wrapped t ≥ π
  ts.push_back(t);
  const double inf = std::numeric_limits<double>::infinity();
  t << inf, inf, inf, 4.0, inf, inf, inf, inf, inf;  // everything of a kind
  ts.push_back(t);
  for (const auto& th : ts) {
    const auto brute = afford::analyse_brute_force<R, PoseAction>(span, th, 2);
    afford::AnalysisOptions opt;
    opt.threads = 2;
    require_same<R>(afford::analyse<R, PoseAction>(span, th, opt), brute);
  }
  // Non-integral E takes the per-block walk: same supports, P within rounding,
  // identical for any thread count.
  for (auto& p : ps) p.evaluation = p.evaluation > 0.5 ? 0.7 : 0.1;
  const auto brute = afford::analyse_brute_force<R, PoseAction>(span, ts[1], 1);
  afford::AnalysisOptions o1;
  o1.threads = 1;
  const auto r1 = afford::analyse<R, PoseAction>(span, ts[1], o1);
  o1.threads = 3;
  const auto r3 = afford::analyse<R, PoseAction>(span, ts[1], o1);
  require_same<R>(r1, r3);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    CHECK(r1[i].support == brute[i].support);
    CHECK(r1[i].probability == Approx(brute[i].probability).margin(1e-12));
  }
}

TEST_CASE("threshold policies", "[learning][thresholds]") {
  using R = afford::U2;
  const auto small = random_particles<R>(500, 1);
  const auto big = random_particles<R>(8000, 1);
  const auto ts = afford::Scott{1.0}.thresholds<R, PoseAction>(small);
  const auto tb = afford::Scott{1.0}.thresholds<R, PoseAction>(big);
  for (Eigen::Index d = 0; d < ts.size(); ++d) {
    CHECK(ts[d] > 0.0);
    CHECK(tb[d] < ts[d] * 1.2);  // Scott shrinks with n (same distribution)
  }
  const auto t2 = afford::Scott{2.0}.thresholds<R, PoseAction>(small);
  CHECK((t2 - 2.0 * ts).cwiseAbs().maxCoeff() < 1e-15);
  // Sample std (ddof = 1) of x = 0, 1, 2, 3 is 1.2909944; n^(-1/(8+4)).
  std::vector<Particle<R, PoseAction>> four(4);
  for (int i = 0; i < 4; ++i) {
    four[static_cast<std::size_t>(i)].position.x() = i;
    four[static_cast<std::size_t>(i)].position.y() = i % 2;
    four[static_cast<std::size_t>(i)].position.z() = i / 2;
    four[static_cast<std::size_t>(i)].rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitX()));
    four[static_cast<std::size_t>(i)].parameters << 0.1 * i, 0.2 * i, 3.0 - 0.1 * i, 0.01 * i;
  }
  const auto t4 = afford::Scott{1.0}.thresholds<R, PoseAction>(four);
  CHECK(t4[0] == Approx(1.2909944487358056 * std::pow(4.0, -1.0 / 12.0)));
  // Manual: M_m · t, defaults when empty, size checked.
  const auto tm = afford::Manual{{}, 2.0}.thresholds<R, PoseAction>(small);
  CHECK(tm[0] == Approx(0.02));
  CHECK(tm[3] == Approx(0.7));
  CHECK_THROWS_AS((afford::Manual{{1.0, 2.0}, 1.0}.thresholds<R, PoseAction>(small)),
                  afford::invalid_argument);
  CHECK_THROWS_AS((afford::Manual{{}, -1.0}.thresholds<R, PoseAction>(small)),
                  afford::invalid_argument);
  CHECK_THROWS_AS((afford::Scott{1.0}.thresholds<R, PoseAction>(
                      std::span<const Particle<R, PoseAction>>(small.data(), 1))),
                  afford::invalid_argument);
}

TEST_CASE("combine: locality, relative pose, determinism", "[learning][combine]") {
  using R = CurvatureRelation;
  afford::RandomStream rng(9);
  std::vector<R> rel(40);
  for (auto& r : rel) {
    r.T_world_relation = afford::make_pose(
        Eigen::Vector3d(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)),
        Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()), Eigen::Vector3d::UnitX());
    r.parameters[0] = rng.uniform(0.0, 50.0);
  }
  std::vector<Push> act(60);
  for (auto& a : act) {
    a.T = afford::make_pose(
        Eigen::Vector3d(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)),
        Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()), Eigen::Vector3d::UnitY());
    a.tool = static_cast<int>(rng.below(2));
    a.moved = rng.uniform() < 0.4 ? 1.0 : 0.0;
  }
  afford::CombineOptions opt;
  opt.particles = 3000;
  opt.seed = 42;
  opt.threads = 1;
  const auto p1 = afford::combine<R, Push>(rel, act, opt, 3);
  opt.threads = 3;
  const auto p3 = afford::combine<R, Push>(rel, act, opt, 3);
  REQUIRE(p1.size() == p3.size());
  REQUIRE(p1.size() > 2500);
  for (std::size_t i = 0; i < p1.size(); ++i) {
    CHECK(p1[i].relation_index == p3[i].relation_index);
    CHECK(p1[i].action_index == p3[i].action_index);
    CHECK(p1[i].position.norm() <= 0.12);
    CHECK(p1[i].object == 3);
    CHECK(p1[i].rotation.w() >= 0.0);
    const Eigen::Isometry3d back =
        rel[p1[i].relation_index].T_world_relation * p1[i].relative_pose();
    CHECK((back.matrix() - act[p1[i].action_index].T.matrix()).cwiseAbs().maxCoeff() < 1e-9);
    CHECK(p1[i].kind == act[p1[i].action_index].tool);
    CHECK(p1[i].parameters[0] == rel[p1[i].relation_index].parameters[0]);
  }
  opt.seed = 43;
  const auto other = afford::combine<R, Push>(rel, act, opt, 3);
  std::size_t same = 0;
  for (std::size_t i = 0; i < std::min(other.size(), p1.size()); ++i) {
    same += other[i].action_index == p1[i].action_index ? 1U : 0U;
  }
  CHECK(same < p1.size() / 4);
  CHECK(afford::combine<R, Push>({}, act, opt).empty());
  opt.locality_radius = -1.0;
  CHECK_THROWS_AS((afford::combine<R, Push>(rel, act, opt)), afford::invalid_argument);
}

TEST_CASE("two-stage analysis: filters and thread independence", "[learning][two_stage]") {
  using R = afford::U2;
  std::vector<std::vector<Particle<R, PoseAction>>> objects;
  for (std::uint64_t o = 0; o < 5; ++o)
    objects.push_back(random_particles<R>(700 + 50 * o, 100 + o));
  const std::span<const std::vector<Particle<R, PoseAction>>> span(objects);
  std::size_t last = 1U << 30;
  for (int d = 0; d <= 10; d += 5) {
    afford::TwoStageOptions opt;
    opt.filter = afford::SupportFilter::decile(d);
    std::vector<afford::TwoStageResult<R, PoseAction>> runs;
    for (const unsigned th : {1U, 2U, 3U}) {
      opt.threads = th;
      runs.push_back(afford::two_stage_analysis<R, PoseAction>(span, afford::Scott{1.5}, opt));
    }
    const auto& a = runs[0].database;
    for (std::size_t r = 1; r < runs.size(); ++r) {
      const auto& b = runs[r].database;
      REQUIRE(a.size() == b.size());
      for (std::size_t i = 0; i < a.size(); ++i) {
        CHECK(a.neighbourhoods()[i].support == b.neighbourhoods()[i].support);
        CHECK(a.neighbourhoods()[i].probability == b.neighbourhoods()[i].probability);
        CHECK(a.particles()[i].relation_index == b.particles()[i].relation_index);
      }
    }
    std::size_t kept = 0;
    for (std::size_t o = 0; o < objects.size(); ++o) {
      kept += runs[0].survivors[o];
      for (std::size_t i = 0; i < objects[o].size(); ++i) {
        (void)i;
      }
    }
    CHECK(kept == a.size());
    CHECK(kept <= last);  // higher deciles keep fewer
    if (d == 0) {
      std::size_t all = 0;
      for (const auto& o : objects) all += o.size();
      CHECK(kept == all);
    }
    last = kept;
    // Stage 2 equals a plain analysis of the pooled survivors.
    const auto direct = afford::analyse<R, PoseAction>(a.particles(), a.thresholds());
    for (std::size_t i = 0; i < a.size(); ++i)
      CHECK(direct[i].support == a.neighbourhoods()[i].support);
  }
  afford::TwoStageOptions g;
  g.scope = afford::ThresholdScope::global;
  g.filter = {afford::SupportFilterKind::median, 1.0};
  const auto res = afford::two_stage_analysis<R, PoseAction>(span, afford::Scott{1.5}, g);
  for (const auto& t : res.stage_one_thresholds) CHECK(t == res.stage_two_thresholds);
  // Filter rules.
  const std::vector<Neighbourhood> s{{1, 0}, {2, 0}, {3, 0}, {10, 0}};
  CHECK(afford::SupportFilter{afford::SupportFilterKind::mean, 1.0}.minimum(s) == 4.0);
  CHECK(afford::SupportFilter{afford::SupportFilterKind::median, 1.0}.minimum(s) == 2.0);
  CHECK(afford::SupportFilter{afford::SupportFilterKind::absolute, 3.0}.minimum(s) == 3.0);
  CHECK(afford::SupportFilter::decile(10).minimum(s) == 10.0);
  CHECK_THROWS_AS(afford::SupportFilter::decile(11), afford::invalid_argument);
}

TEST_CASE("database queries equal brute force", "[learning][database]") {
  using R = afford::U2Boundary;
  auto all = random_particles<R>(2900, 21);
  const std::vector<Particle<R, PoseAction>> queries(all.begin() + 2500, all.end());
  all.resize(2500);
  const auto& train = all;
  const auto t = test_thresholds<R>(1.0);
  const auto ev = afford::analyse<R, PoseAction>(train, t);
  const afford::ActionPerceptionDB<R, PoseAction> db(train, ev, t);
  const auto batch = db.query_batch(queries, 2);
  const auto batch_p = db.query_batch(queries, 3, afford::QueryValue::probability);
  std::size_t found = 0;
  for (std::size_t k = 0; k < queries.size(); ++k) {
    std::uint32_t s = 0;
    double e = 0.0;
    double p = 0.0;
    for (std::size_t i = 0; i < train.size(); ++i) {
      if (afford::ParticleMetric<R>::neighbours(train[i], queries[k], t)) {
        ++s;
        e += train[i].evaluation;
        p += ev[i].probability;
      }
    }
    const Neighbourhood one = db.query(queries[k]);
    CHECK(one.support == s);
    CHECK(batch[k].support == s);
    CHECK(batch_p[k].support == s);
    if (s > 0) {
      ++found;
      CHECK(one.probability == Approx(e / s).margin(1e-12));
      CHECK(batch[k].probability == one.probability);
      CHECK(batch_p[k].probability == Approx(p / s).margin(1e-12));
    } else {
      CHECK(std::isnan(one.probability));
    }
  }
  CHECK(found > 40);
  // Perception-only search.
  for (std::size_t k = 0; k < 50; ++k) {
    const auto m = db.perception_matches(queries[k].parameters, 0.0, 2);
    std::vector<std::uint32_t> want;
    for (std::size_t i = 0; i < train.size(); ++i) {
      if (afford::ParticleMetric<R>::perception_neighbours<PoseAction>(train[i].parameters,
                                                                       queries[k].parameters, t) &&
          ev[i].support >= 2) {
        want.push_back(static_cast<std::uint32_t>(i));
      }
    }
    REQUIRE(m.size() == want.size());
    for (std::size_t i = 0; i < m.size(); ++i) {
      CHECK(m[i].index == want[i]);
      CHECK(m[i].support == ev[want[i]].support);
    }
  }
  const afford::ActionPerceptionDB<R, PoseAction> empty;
  CHECK(empty.query(queries[0]).support == 0);
}

namespace {

// Particles on a binary lattice, so that component distances hit the
// thresholds exactly (strict: a tie is not a neighbour): positions and
// lengths in steps of 0.25, rotations about x, y or z in steps of 0.25 rad
// (pairs at the rotation threshold up to rounding) with q or −q at random,
// azimuths near ±π (wrap-around), kinds 0 and 1, E ∈ {0, 1}.
template <class R>
std::vector<Particle<R, PoseAction>> lattice_particles(std::size_t n, std::uint64_t seed) {
  afford::RandomStream rng(seed, {0x6c617474ULL});
  std::vector<Particle<R, PoseAction>> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto& p = out[i];
    auto step = [&](std::uint64_t k) { return 0.25 * static_cast<double>(rng.below(k)); };
    p.position = Eigen::Vector3d(step(6), step(6), step(6));
    const Eigen::Vector3d axis =
        Eigen::Matrix3d::Identity().col(static_cast<Eigen::Index>(rng.below(3)));
    p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(step(8), axis));
    if (rng.below(2) == 1) p.rotation.coeffs() = -p.rotation.coeffs();
    for (std::size_t j = 0; j < afford::relation_traits<R>::parameter_count; ++j) {
      const auto jj = static_cast<Eigen::Index>(j);
      switch (afford::relation_traits<R>::parameter_kinds[j]) {
        case afford::ParameterKind::length:
          p.parameters[jj] = step(6);
          break;
        case afford::ParameterKind::angle:
          p.parameters[jj] = std::min(afford::pi, step(14));
          break;
        case afford::ParameterKind::azimuth:
          p.parameters[jj] = rng.below(2) == 0 ? afford::pi - step(4) : -afford::pi + step(4);
          break;
      }
    }
    p.kind = static_cast<int>(rng.below(2));
    p.evaluation = static_cast<double>(rng.below(2));
  }
  return out;
}

template <class R>
afford::threshold_vector<R> lattice_thresholds() {
  afford::threshold_vector<R> t = afford::threshold_vector<R>::Constant(0.5);
  return t;
}

// Queries for a database: its own particles, the same with −q, other lattice
// or synthetic points, groups sharing one parameter vector (as voting
// particles of one relation do), a kind the database lacks and a NaN.
template <class R>
std::vector<Particle<R, PoseAction>> oracle_queries(const std::vector<Particle<R, PoseAction>>& db,
                                                    std::vector<Particle<R, PoseAction>> other) {
  std::vector<Particle<R, PoseAction>> q = std::move(other);
  for (std::size_t i = 0; i < db.size(); i += 7) {
    q.push_back(db[i]);
    auto flipped = db[i];
    flipped.rotation.coeffs() = -flipped.rotation.coeffs();
    q.push_back(flipped);
  }
  const std::size_t base = q.size();
  for (std::size_t g = 0; g < 12 && g < base; ++g) {
    for (std::size_t k = 1; k <= 9; ++k) {
      auto p = q[(g * 37 + k * 11) % base];
      p.parameters = q[g].parameters;
      q.push_back(p);
    }
  }
  auto foreign = q.front();
  foreign.kind = 7;
  q.push_back(foreign);
  auto nan = q.front();
  nan.position.x() = std::numeric_limits<double>::quiet_NaN();
  q.push_back(nan);
  return q;
}

}  // namespace

TEMPLATE_TEST_CASE("database queries by the query index equal brute force and the counting tree",
                   "[learning][database][query]", afford::U1, afford::U2, afford::U2Boundary,
                   CurvatureRelation) {
  using R = TestType;
  using P = Particle<R, PoseAction>;
  for (int scenario = 0; scenario < 3; ++scenario) {
    std::vector<P> train;
    std::vector<P> others;
    afford::threshold_vector<R> t;
    if (scenario != 1) {
      train = lattice_particles<R>(900, 3);
      others = lattice_particles<R>(300, 4);
      t = lattice_thresholds<R>();
    }
    if (scenario == 2) {
      // Lengths far from 0 and off the lattice by < 1e-3 (differences a
      // float could not resolve: its spacing at 65536 is 0.0078): the
      // answers stay exact at any magnitude.
      afford::RandomStream jitter(11);
      for (auto* set : {&train, &others}) {
        for (auto& p : *set) {
          for (std::size_t j = 0; j < afford::relation_traits<R>::parameter_count; ++j) {
            if (afford::relation_traits<R>::parameter_kinds[j] == afford::ParameterKind::length) {
              p.parameters[static_cast<Eigen::Index>(j)] += 65536.0 + jitter.uniform(0.0, 1e-3);
            }
          }
        }
      }
    }
    if (scenario == 1) {
      auto all = random_particles<R>(2400, 5);
      others.assign(all.begin() + 2000, all.end());
      all.resize(2000);
      train = all;
      t = test_thresholds<R>(1.0);
    }
    const auto queries = oracle_queries<R>(train, others);
    const auto ev = afford::analyse_brute_force<R, PoseAction>(train, t);
    const afford::ActionPerceptionDB<R, PoseAction> db(train, ev, t);
    afford::IndexOptions tree_only;
    tree_only.query_index = false;
    const afford::ActionPerceptionDB<R, PoseAction> old(train, ev, t, tree_only);
    const auto e1 = db.query_batch(queries, 1);
    const auto e3 = db.query_batch(queries, 3);
    const auto p2 = db.query_batch(queries, 2, afford::QueryValue::probability);
    const auto old_e = old.query_batch(queries, 2);
    const auto old_p = old.query_batch(queries, 2, afford::QueryValue::probability);
    std::size_t bad = 0;
    std::size_t bad_old = 0;
    std::size_t found = 0;
    std::size_t ties = 0;
    std::size_t rotation_edge = 0;
    auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
    for (std::size_t k = 0; k < queries.size(); ++k) {
      std::uint32_t s = 0;
      double e = 0.0;
      double p = 0.0;
      for (std::size_t i = 0; i < train.size(); ++i) {
        if (train[i].kind == queries[k].kind) {
          const auto d = afford::ParticleMetric<R>::distance(train[i], queries[k]);
          for (Eigen::Index c = 0; c < d.size(); ++c) ties += d[c] == t[c] ? 1U : 0U;
          rotation_edge += std::fabs(d[3] - t[3]) < 1e-9 ? 1U : 0U;
        }
        if (afford::ParticleMetric<R>::neighbours(train[i], queries[k], t)) {
          ++s;
          e += train[i].evaluation;
          p += ev[i].probability;
        }
      }
      const double nan = std::numeric_limits<double>::quiet_NaN();
      const double mean_e = s > 0 ? e / s : nan;
      const double mean_p = s > 0 ? p / s : nan;
      found += s > 0 ? 1U : 0U;
      const Neighbourhood one = db.query(queries[k]);
      const Neighbourhood one_p = db.query(queries[k], afford::QueryValue::probability);
      const bool exact_p = afford::relation_traits<R>::parameter_count > 0;
      if (one.support != s || !same(one.probability, mean_e) || e1[k].support != s ||
          !same(e1[k].probability, mean_e) || e3[k].support != s ||
          !same(e3[k].probability, mean_e) || p2[k].support != s || one_p.support != s ||
          (exact_p && (!same(p2[k].probability, mean_p) || !same(one_p.probability, mean_p)))) {
        ++bad;
      }
      // The counting tree: same supports and E means; P means up to rounding.
      if (old_e[k].support != s || !same(old_e[k].probability, mean_e) || old_p[k].support != s ||
          (s > 0 && !(std::fabs(old_p[k].probability - mean_p) <= 1e-12))) {
        ++bad_old;
      }
    }
    INFO("scenario " << scenario << ", " << queries.size() << " queries");
    CHECK(bad == 0);
    CHECK(bad_old == 0);
    CHECK(found > queries.size() / 10);
    if (scenario == 0) {
      CHECK(ties > 1000);
      CHECK(rotation_edge > 100);
    }
  }
}

TEST_CASE("rank support filter: every decile a different, strictly smaller DB",
          "[learning][two_stage]") {
  using R = afford::U2;
  // Many ties: supports from a small range.
  std::vector<Neighbourhood> s(237);
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = {static_cast<std::uint32_t>(1 + i % 4), 0.5};
  std::size_t last = s.size() + 1;
  for (int d = 0; d <= 10; ++d) {
    const auto f = afford::SupportFilter::decile(d);
    CHECK(f.kind == afford::SupportFilterKind::rank);
    const auto keep = f.keep(s);
    const auto kept = static_cast<std::size_t>(std::count(keep.begin(), keep.end(), 1));
    const std::size_t want =
        std::max<std::size_t>(1, s.size() - static_cast<std::size_t>(d) * s.size() / 10);
    CHECK(kept == want);
    CHECK(kept < last);
    last = kept;
    // The kept set is the top by support, ties by lower index.
    std::uint32_t lowest_kept = 1U << 30;
    std::uint32_t highest_dropped = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (keep[i] != 0) lowest_kept = std::min(lowest_kept, s[i].support);
      if (keep[i] == 0) highest_dropped = std::max(highest_dropped, s[i].support);
    }
    CHECK(lowest_kept >= highest_dropped);
    CHECK(f.minimum(s) == static_cast<double>(lowest_kept));
    for (std::size_t i = 0; i < s.size(); ++i) {
      for (std::size_t j = i + 1; j < s.size(); ++j) {
        if (s[i].support == s[j].support && keep[j] != 0) CHECK(keep[i] != 0);
      }
    }
  }
  // The value quantile keeps ties: levels 0 and 0.1 give the same set here.
  const afford::SupportFilter q0{afford::SupportFilterKind::quantile, 0.0};
  const afford::SupportFilter q1{afford::SupportFilterKind::quantile, 0.1};
  CHECK(q0.keep(s) == q1.keep(s));
  CHECK_THROWS_AS((afford::SupportFilter{afford::SupportFilterKind::rank, 1.5}.keep(s)),
                  afford::invalid_argument);
  // In the two-stage analysis: per object n − ⌊q·n⌋ survivors.
  std::vector<std::vector<Particle<R, PoseAction>>> objects;
  for (std::uint64_t o = 0; o < 3; ++o) objects.push_back(random_particles<R>(300 + 40 * o, 7 + o));
  const std::span<const std::vector<Particle<R, PoseAction>>> span(objects);
  std::size_t prev = 1U << 30;
  for (int d = 0; d <= 10; ++d) {
    afford::TwoStageOptions opt;
    opt.filter = afford::SupportFilter::decile(d);
    opt.threads = 2;
    const auto res = afford::two_stage_analysis<R, PoseAction>(span, afford::Scott{1.5}, opt);
    std::size_t total = 0;
    for (std::size_t o = 0; o < objects.size(); ++o) {
      CHECK(res.survivors[o] == opt.filter.rank_kept(objects[o].size()));
      total += res.survivors[o];
    }
    CHECK(res.database.size() == total);
    CHECK(total < prev);
    prev = total;
  }
}
