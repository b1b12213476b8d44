// SPDX-License-Identifier: MIT
// Tests of the evaluation headers: selection curves (Avg-1, Avg-2, random,
// coverage), the 2-fold split, the support × probability histogram, the
// support sweep levels, the relative-action map, thresholds chosen on
// training folds, the template prior and the geometric-rule baseline.
#include <catch2/catch.hpp>
#include <cmath>
#include <sstream>

#include "afford/core/angles.hpp"
#include "afford/core/random.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/evaluation/folds.hpp"
#include "afford/evaluation/geometric_rule.hpp"
#include "afford/evaluation/held_out.hpp"
#include "afford/evaluation/histogram.hpp"
#include "afford/evaluation/relative_action_map.hpp"
#include "afford/evaluation/support_sweep.hpp"
#include "afford/evaluation/template_prior.hpp"

using afford::ObjectPredictions;

namespace {
ObjectPredictions make_object(std::string name, std::vector<std::optional<double>> p,
                              std::vector<double> e) {
  ObjectPredictions o;
  o.name = std::move(name);
  o.predicted = std::move(p);
  o.evaluated = std::move(e);
  return o;
}
const afford::CurvePoint& at(const afford::SelectionCurve& c, double tau) {
  for (const auto& p : c.points) {
    if (std::fabs(p.tau - tau) < 1e-9) return p;
  }
  FAIL("no point at tau " << tau);
  return c.points.front();
}
}  // namespace

TEST_CASE("selection curve: hand-computed Avg-1, Avg-2, random, coverage", "[evaluation]") {
  // Object a: P = 0.9 (E 1), 0.4 (E 0), none (E 1). Object b: P = 0.2 (E 0), 0.15 (E 1).
  // Object c: no predictions at all, E = 0, 0.
  const std::vector<ObjectPredictions> objects{
      make_object("a", {0.9, 0.4, std::nullopt}, {1, 0, 1}),
      make_object("b", {0.2, 0.15}, {0, 1}),
      make_object("c", {std::nullopt, std::nullopt}, {0, 0}),
  };
  const auto curve = afford::selection_curve(objects);
  REQUIRE(curve.points.size() == 21);
  CHECK(curve.objects == 3);
  CHECK(curve.candidates == 7);
  // random = mean over objects of mean E: (2/3 + 1/2 + 0) / 3.
  CHECK(curve.random == Approx((2.0 / 3.0 + 0.5 + 0.0) / 3.0));

  // τ = 0: a selects {0.9, 0.4} → 0.5; b selects both → 0.5; c none.
  const auto& p0 = at(curve, 0.0);
  CHECK(p0.avg1 == Approx(1.0 / 3.0));
  CHECK(p0.avg2 == Approx(0.5));
  CHECK(p0.coverage == Approx(2.0 / 3.0));
  CHECK(p0.candidates_selected == 4);
  // τ = 0.15 exactly: the 0.15 prediction is still selected (tolerance of the k/steps grid).
  const auto& p15 = at(curve, 0.15);
  CHECK(p15.objects_selected == 2);
  CHECK(p15.candidates_selected == 4);
  // τ = 0.2: b keeps only 0.2 (E 0) → 0; a → 0.5.
  const auto& p20 = at(curve, 0.2);
  CHECK(p20.avg1 == Approx(0.5 / 3.0));
  CHECK(p20.avg2 == Approx(0.25));
  // τ = 0.5: only a's 0.9 (E 1).
  const auto& p50 = at(curve, 0.5);
  CHECK(p50.avg1 == Approx(1.0 / 3.0));
  CHECK(p50.avg2 == Approx(1.0));
  CHECK(p50.coverage == Approx(1.0 / 3.0));
  // τ = 0.95: nothing selected → Avg-1 0, Avg-2 NaN.
  const auto& p95 = at(curve, 0.95);
  CHECK(p95.avg1 == 0.0);
  CHECK(std::isnan(p95.avg2));
  CHECK(p95.coverage == 0.0);

  const auto top = afford::top_point(curve);
  CHECK(top.avg1 == Approx(1.0 / 3.0));
  CHECK(top.tau == Approx(0.0));  // ties go to the smaller τ
  CHECK(top.max_avg2 == Approx(1.0));
  CHECK(top.tau_max_avg2 == Approx(0.45));
}

TEST_CASE("selection curve: laws on random data", "[evaluation]") {
  afford::RandomStream rng(7);
  std::vector<ObjectPredictions> objects;
  for (int k = 0; k < 12; ++k) {
    ObjectPredictions o;
    o.name = "o" + std::to_string(k);
    const auto n = 1 + rng.below(40);
    for (std::uint64_t i = 0; i < n; ++i) {
      if (rng.uniform() < 0.2) {
        o.predicted.emplace_back(std::nullopt);
      } else {
        o.predicted.emplace_back(rng.uniform());
      }
      o.evaluated.push_back(rng.uniform() < 0.4 ? 1.0 : 0.0);
    }
    objects.push_back(std::move(o));
  }
  const auto curve = afford::selection_curve(objects);
  double last_cov = 2.0;
  std::size_t last_sel = SIZE_MAX;
  for (const auto& p : curve.points) {
    CHECK(p.avg1 >= 0.0);
    CHECK(p.avg1 <= 1.0);
    if (p.objects_selected > 0) {
      CHECK(p.avg2 >= p.avg1 - 1e-12);
      CHECK(p.avg2 <= 1.0);
    }
    CHECK(p.coverage <= last_cov);
    CHECK(p.candidates_selected <= last_sel);
    last_cov = p.coverage;
    last_sel = p.candidates_selected;
  }
  // Perfect predictions (P = E) beat random at τ > 0.
  for (auto& o : objects) {
    for (std::size_t i = 0; i < o.predicted.size(); ++i) o.predicted[i] = o.evaluated[i];
  }
  const auto perfect = afford::selection_curve(objects);
  CHECK(at(perfect, 0.5).avg2 == Approx(1.0));
  CHECK(afford::top_point(perfect).avg1 > perfect.random);
}

TEST_CASE("selection curve: bad input is rejected with a message", "[evaluation]") {
  std::vector<ObjectPredictions> bad{make_object("x", {0.5}, {1, 0})};
  CHECK_THROWS_AS(afford::selection_curve(bad), afford::invalid_argument);
  bad = {make_object("x", {1.5}, {1})};
  CHECK_THROWS_WITH(afford::selection_curve(bad), Catch::Contains("'x'"));
  bad = {make_object("x", {0.5}, {std::nan("")})};
  CHECK_THROWS_AS(afford::selection_curve(bad), afford::invalid_argument);
  afford::CurveOptions opt;
  opt.step = 0.3;
  CHECK_THROWS_AS(afford::selection_curve({}, opt), afford::invalid_argument);
  opt.step = 0.1;
  const auto c = afford::selection_curve({}, opt);
  CHECK(c.points.size() == 11);
  CHECK(std::isnan(c.random));
}

TEST_CASE("curve CSV has the documented header and nan for empty Avg-2", "[evaluation]") {
  const auto curve = afford::selection_curve({make_object("a", {0.3}, {1})});
  std::ostringstream s;
  afford::write_curve_csv(s, curve);
  const std::string text = s.str();
  CHECK(text.rfind("tau,avg1,avg2,random,coverage,objects_selected,candidates_selected\n", 0) == 0);
  CHECK(text.find("nan") != std::string::npos);
  CHECK(std::count(text.begin(), text.end(), '\n') == 22);
}

TEST_CASE("fold splits cover every object once as test", "[evaluation]") {
  const auto folds = afford::alternating_folds(7);
  CHECK(folds == std::vector<int>{0, 1, 0, 1, 0, 1, 0});
  const auto splits = afford::fold_splits(folds);
  REQUIRE(splits.size() == 2);
  std::vector<int> tested(7, 0);
  for (const auto& s : splits) {
    for (const auto i : s.test) ++tested[i];
    for (const auto i : s.train) CHECK(folds[i] != s.test_fold);
    CHECK(s.train.size() + s.test.size() == 7);
  }
  CHECK(tested == std::vector<int>(7, 1));
  CHECK_THROWS_AS(afford::fold_splits({0, 2}), afford::invalid_argument);
  CHECK_THROWS_AS(afford::fold_splits({0, 1}, 1), afford::invalid_argument);
  CHECK(afford::fold_splits({0, 0}).size() == 1);
}

TEST_CASE("support x probability histogram counts every particle once", "[evaluation]") {
  const std::vector<double> s{1, 1, 2, 10, 10, 10};
  const std::vector<double> p{0.0, 1.0, 0.5, 0.5, 0.52, 0.99};
  afford::HistogramOptions opt;
  opt.support_bins = 5;
  opt.probability_bins = 4;
  const auto h = afford::support_probability_histogram(s, p, opt);
  CHECK(h.total == 6);
  std::size_t sum = 0;
  for (const auto c : h.counts) sum += c;
  CHECK(sum == 6);
  CHECK(h.support_edges.back() == Approx(10.0));
  CHECK(h.count(0, 0) == 1);  // s 1, P 0
  CHECK(h.count(0, 3) == 1);  // s 1, P 1 (closed last bin)
  CHECK(h.count(1, 2) == 1);  // s 2 → [2, 4), P 0.5 → [0.5, 0.75)
  CHECK(h.count(4, 2) == 2);  // s 10 (last bin), P 0.5 and 0.52
  CHECK(h.count(4, 3) == 1);
  CHECK(h.log10_count(4, 2) == Approx(std::log10(2.0)));
  CHECK(std::isnan(h.log10_count(2, 2)));
  CHECK_THROWS_AS(afford::support_probability_histogram({1}, {1.2}), afford::invalid_argument);
  CHECK_THROWS_AS(afford::support_probability_histogram({1, 2}, {0.5}), afford::invalid_argument);
  std::ostringstream out;
  afford::write_histogram_csv(out, h);
  const std::string text = out.str();
  CHECK(std::count(text.begin(), text.end(), '\n') == 1 + 20);
}

TEST_CASE("support levels are the deciles", "[evaluation]") {
  const auto levels = afford::support_levels();
  REQUIRE(levels.size() == 11);
  CHECK(levels.front() == 0.0);
  CHECK(levels[3] == Approx(0.3));
  CHECK(levels.back() == 1.0);
  CHECK_THROWS_AS(afford::support_levels(0.0), afford::invalid_argument);
  CHECK_THROWS_AS(afford::support_levels(0.3), afford::invalid_argument);
  std::vector<afford::SupportSweepEntry> sweep(2);
  sweep[0].curve = afford::selection_curve({make_object("a", {0.3}, {1})});
  sweep[1].level = 0.5;
  sweep[1].curve = sweep[0].curve;
  std::ostringstream out;
  afford::write_support_sweep_csv(out, sweep);
  const std::string text = out.str();
  CHECK(std::count(text.begin(), text.end(), '\n') == 1 + 42);
}

TEST_CASE("relative action map averages P per tangent-plane cell", "[evaluation]") {
  std::vector<afford::RelativeAction> actions(3);
  actions[0].T_relation_action.translation() = Eigen::Vector3d(0.01, 0.01, 0.05);
  actions[0].probability = 1.0;
  actions[1].T_relation_action.translation() = Eigen::Vector3d(0.011, 0.012, -0.02);
  actions[1].probability = 0.0;
  actions[2].T_relation_action.translation() = Eigen::Vector3d(0.5, 0.0, 0.0);  // outside
  actions[2].probability = 0.7;
  afford::RelativeActionMapOptions opt;
  opt.half_extent = 0.1;
  opt.bins = 10;
  const auto map = afford::relative_action_map(actions, opt);
  std::size_t total = 0;
  for (const auto c : map.counts) total += c;
  CHECK(total == 2);
  const std::size_t cell = 5 * 10 + 5;  // x, y in [0, 0.02)
  CHECK(map.counts[cell] == 2);
  CHECK(map.mean_probability[cell] == Approx(0.5));
  CHECK(std::isnan(map.mean_probability[0]));
  CHECK(map.centre(5) == Approx(0.01));
  opt.kind = 1;
  CHECK(afford::relative_action_map(actions, opt).counts[cell] == 0);
}

TEST_CASE("held-out point: a common tau gives the curve's point; per-object taus", "[evaluation]") {
  afford::RandomStream rng(11);
  std::vector<ObjectPredictions> objects;
  for (int k = 0; k < 9; ++k) {
    ObjectPredictions o;
    o.name = "o" + std::to_string(k);
    for (int i = 0; i < 30; ++i) {
      o.predicted.emplace_back(rng.uniform() < 0.1 ? std::optional<double>()
                                                   : std::optional<double>(rng.uniform()));
      o.evaluated.push_back(rng.uniform() < 0.4 ? 1.0 : 0.0);
    }
    objects.push_back(std::move(o));
  }
  const auto curve = afford::selection_curve(objects);
  for (const auto& p : curve.points) {
    const auto h = afford::held_out_point(objects, std::vector<double>(objects.size(), p.tau));
    CHECK(h.tau == p.tau);
    CHECK(h.avg1 == Approx(p.avg1).margin(1e-15));
    CHECK(h.coverage == p.coverage);
    CHECK(h.candidates_selected == p.candidates_selected);
  }
  // Hand-computed, two thresholds: a at 0.5 keeps {0.9 (E 1)}; b at 0.1 keeps both → 0.5.
  const std::vector<ObjectPredictions> two{make_object("a", {0.9, 0.4}, {1, 0}),
                                           make_object("b", {0.2, 0.15}, {0, 1})};
  const auto h = afford::held_out_point(two, {0.5, 0.1});
  CHECK(std::isnan(h.tau));
  CHECK(h.avg1 == Approx(0.75));
  CHECK(h.coverage == 1.0);
  CHECK_THROWS_AS(afford::held_out_point(two, {0.5}), afford::invalid_argument);
  CHECK_THROWS_AS(afford::held_out_point(two, {0.5, std::nan("")}), afford::invalid_argument);
  CHECK_THROWS_AS(afford::choose_threshold(afford::SelectionCurve{}), afford::invalid_argument);
}

TEST_CASE("held out by folds: tau comes from the training fold only", "[evaluation]") {
  // Fold 0 (a): P 0.3 → E 1, P 0.8 → E 0: its own best τ would be 0 (or ≤ 0.3).
  // Fold 1 (b): P 0.3 → E 0, P 0.8 → E 1: best at τ ∈ (0.3, 0.8].
  std::vector<ObjectPredictions> objects{make_object("a", {0.3, 0.8}, {1, 0}),
                                         make_object("b", {0.3, 0.8}, {0, 1})};
  const std::vector<int> folds{0, 1};
  const auto r = afford::held_out_by_folds(objects, folds);
  REQUIRE(r.tau.size() == 2);
  CHECK(r.tau[0] == Approx(0.35));  // chosen on b: the smallest τ that drops 0.3
  CHECK(r.tau[1] == Approx(0.0));   // chosen on a: every τ ≤ 0.3 ties at 0.5; the smallest
  // a at 0.35 keeps only 0.8 (E 0) → 0; b at 0 keeps both → 0.5.
  CHECK(r.point.avg1 == Approx(0.25));
  // Changing a test object's outcomes changes its score, never its split's τ.
  objects[1].evaluated = {1, 0};
  const auto s = afford::held_out_by_folds(objects, folds);
  CHECK(s.tau[1] == r.tau[1]);
  CHECK(s.tau[0] != r.tau[0]);  // fold 1 trains the split that tests fold 0
  CHECK_THROWS_AS(afford::held_out_by_folds(objects, {0, 0}), afford::invalid_argument);
  CHECK_THROWS_AS(afford::held_out_by_folds(objects, {0}), afford::invalid_argument);
}

TEST_CASE("template prior: per kind rates and the kind chosen on the training fold",
          "[evaluation]") {
  // Kind 0 succeeds on a (fold 0) only, kind 1 on b and c (fold 1) only.
  const std::vector<afford::KindedObject> objects{
      {"a", {0, 0, 1, 1}, {1, 1, 0, 0}},
      {"b", {0, 1, 1}, {0, 1, 0}},
      {"c", {0, 1}, {0, 1}},
  };
  const auto p = afford::kind_prior(objects, {0, 1, 1}, {0, 1});
  REQUIRE(p.rate.size() == 2);
  CHECK(p.rate[0] == Approx(1.0 / 3.0));            // (1 + 0 + 0) / 3
  CHECK(p.rate[1] == Approx((0.0 + 0.5 + 1) / 3));  // (0 + 1/2 + 1) / 3
  // Split testing fold 0 trains on b, c → kind 1, which fails on a; split
  // testing fold 1 trains on a → kind 0, which fails on b and c.
  CHECK(p.chosen[0] == 1);
  CHECK(p.chosen[1] == 0);
  CHECK(p.prior == Approx(0.0));
  // A kind an object lacks counts 0 for it; a tie keeps the earlier kind.
  const auto q = afford::kind_prior({{"a", {1}, {1}}, {"b", {1}, {1}}}, {0, 1}, {0, 1});
  CHECK(q.chosen[0] == 1);
  CHECK(q.prior == Approx(1.0));
  const auto t = afford::kind_prior({{"a", {0, 1}, {1, 1}}, {"b", {0, 1}, {1, 1}}}, {0, 1}, {1, 0});
  CHECK(t.chosen[0] == 1);
  CHECK_THROWS_AS(afford::kind_prior(objects, {0, 1, 1}, {}), afford::invalid_argument);
  CHECK_THROWS_AS(afford::kind_prior({{"x", {0}, {1, 0}}, {"y", {0}, {1}}}, {0, 1}, {0}),
                  afford::invalid_argument);
}

namespace {
afford::RuleHand test_hand() {
  afford::RuleHand h;  // the default Top hand (gripper.hpp)
  h.opening = 0.14;
  h.finger_length = 0.07;
  h.finger_width = 0.02;
  h.finger_thickness = 0.01;
  h.palm_width = 0.164;
  h.palm_depth = 0.03;
  h.palm_thickness = 0.01;
  return h;
}
/// The two faces x = ±half of a slab, sampled at 5 mm in y, z ∈ [−4, 4] cm, outward normals.
void add_faces(std::vector<Eigen::Vector3d>& p, std::vector<Eigen::Vector3d>& n, double half,
               double tilt = 0.0) {
  for (int sign : {-1, 1}) {
    for (int iy = -8; iy <= 8; ++iy) {
      for (int iz = -8; iz <= 8; ++iz) {
        p.emplace_back(sign * half, 0.005 * iy, 0.005 * iz);
        n.push_back(Eigen::Vector3d(sign * std::cos(tilt), std::sin(tilt), 0.0));
      }
    }
  }
}
Eigen::Isometry3d grasp_at(double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // x closing, z approach (world −z → up)
  T.translation() = Eigen::Vector3d(0, 0, z);
  return T;
}
}  // namespace

TEST_CASE("geometric rule: fits and antipodal scores high, collisions and misses 0",
          "[evaluation]") {
  const auto hand = test_hand();
  std::vector<Eigen::Vector3d> p, n;
  add_faces(p, n, 0.03);  // a 6 cm slab, z ∈ [−4, 4] cm, between the 14 cm fingers
  // Approach along +z: at origin z = 2 cm the fingers cover z ∈ [−5, 2] cm and
  // the palm [−6, −5] cm, below the slab.
  const double s = afford::geometric_rule_score(grasp_at(0.02), hand, p, n);
  CHECK(s == Approx(1.0));
  // Tilted normals: s = cos(tilt).
  std::vector<Eigen::Vector3d> pt, nt;
  add_faces(pt, nt, 0.03, 0.5);
  CHECK(afford::geometric_rule_score(grasp_at(0.02), hand, pt, nt) == Approx(std::cos(0.5)));
  // Deeper, the palm (z ∈ [−3, −2] cm) lands on the slab: collision.
  CHECK(afford::geometric_rule_score(grasp_at(0.05), hand, p, n) == 0.0);
  // A slab wider than the opening: the fingers sit in it.
  std::vector<Eigen::Vector3d> pw, nw;
  add_faces(pw, nw, 0.075);
  CHECK(afford::geometric_rule_score(grasp_at(0.02), hand, pw, nw) == 0.0);
  // Nothing between the fingers: a miss.
  CHECK(afford::geometric_rule_score(grasp_at(-0.2), hand, p, n) == 0.0);
  // One face only (the other unseen): nothing to oppose it.
  std::vector<Eigen::Vector3d> p1(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(p.size() / 2));
  std::vector<Eigen::Vector3d> n1(n.begin(), n.begin() + static_cast<std::ptrdiff_t>(n.size() / 2));
  CHECK(afford::geometric_rule_score(grasp_at(0.02), hand, p1, n1) == 0.0);
  // Rotated 90° about z the hand closes along y, beside the faces: nothing to close on.
  Eigen::Isometry3d R = grasp_at(0.02);
  R.linear() = Eigen::AngleAxisd(afford::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  CHECK(afford::geometric_rule_score(R, hand, p, n) == 0.0);
  CHECK_THROWS_AS(afford::geometric_rule_score(grasp_at(0.0), hand, p, n1),
                  afford::invalid_argument);
}
