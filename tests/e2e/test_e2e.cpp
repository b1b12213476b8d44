// SPDX-License-Identifier: MIT
// End-to-end: a tiny configuration of the whole pipeline — sense, features,
// candidates, ODE simulation, particles, two-stage learning, DB save/load,
// voting, curves — with checks of real properties of the result.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "afford/evaluation/curves.hpp"
#include "afford/geometry/io.hpp"
#include "afford/geometry/shapes.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "cmd_evaluate.hpp"
#include "cmd_features.hpp"
#include "cmd_learn.hpp"
#include "cmd_neighbourhood.hpp"
#include "cmd_objects.hpp"
#include "cmd_predict.hpp"
#include "cmd_sense.hpp"
#include "cmd_simulate.hpp"
#include "db_options.hpp"
#include "experiment.hpp"
#include "reproduce/command.hpp"

namespace {

struct Tiny {
  afford::cli::CliPipeline config = afford::cli::make_pipeline();
  afford::cli::LearnConfig learn;
  std::vector<afford::PipelineObject> objects;

  Tiny() {
    config.options.candidate_frames = 4;  // 4 frames × 2 templates × 32 rotations per object
    config.options.relations.max_pairs = 500;
    config.options.threads = 2;
    learn.particles_per_object = 3000;
    learn.voting_particles = 8;
    objects = afford::builtin_objects(afford::ObjectSet::box, 4, 1);
    config.prepare(objects);
  }
};

Tiny& tiny() {
  static Tiny t;  // prepared once for every test case of this file
  return t;
}

}  // namespace

TEST_CASE("e2e: objects are sensed and their candidates simulated", "[e2e]") {
  Tiny& t = tiny();
  REQUIRE(t.objects.size() == 4);
  int folds[2] = {0, 0};
  for (const auto& o : t.objects) {
    ++folds[o.fold];
    CHECK(o.cloud.points.size() > 100);
    CHECK(o.subfeatures.size() > 20);
    CHECK(o.grasps.size() + o.dropped_grasps == 4 * 2 * 32);
    CHECK(o.grasps.size() > 200);
    for (const auto& g : o.grasps) CHECK(afford::usable_for_training(g.outcome));
  }
  CHECK(folds[0] == 2);
  CHECK(folds[1] == 2);
  double r = 0.0;
  for (const auto& o : t.objects) r += o.random_chance();
  r /= 4.0;
  CHECK(r > 0.02);  // some grasps succeed ...
  CHECK(r < 0.9);   // ... and some fail: something to learn
}

TEST_CASE("e2e: learn, save/load, vote, curves", "[e2e]") {
  Tiny& t = tiny();
  std::vector<afford::PipelineObject*> train;
  for (auto& o : t.objects) train.push_back(&o);
  const auto model = t.config.learn<afford::U1>(train, 5, t.learn);
  REQUIRE(model.db.size() > 1000);
  CHECK(model.stage1_particles == model.db.size());  // support level 0 keeps everything

  // Save and load: the same database answers the same.
  const auto dir =
      std::filesystem::temp_directory_path() / ("afford_e2e_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "box_u1.afdb";
  model.db.save(path);
  CHECK(afford::cli::database_relation(path) == "U1");
  const auto loaded = afford::ActionPerceptionDB<afford::U1, afford::Grasp>::load(path);
  REQUIRE(loaded.size() == model.db.size());
  CHECK_THROWS_AS((afford::ActionPerceptionDB<afford::U2, afford::Grasp>::load(path)),
                  afford::io_error);

  // What it was learned with travels inside the file (format 3 header fields),
  // and learn() records it itself.
  CHECK(model.db.record().granularity == 5);
  CHECK(model.db.record().voting_particles == t.learn.voting_particles);
  CHECK(model.db.record().training_objects.find("box/") != std::string::npos);
  auto with_meta = model.db;
  afford::LearnOptions recorded = t.learn;
  recorded.locality_radius = 0.1;
  recorded.voting_particles = 24;
  with_meta.set_record(afford::learning_record(15, recorded, "set=box objects=4"));
  const auto meta_db = dir / "box_u1_meta.afdb";
  with_meta.save(meta_db);
  const auto header = afford::read_database_header(meta_db);
  CHECK(header.relation == "U1");
  CHECK(header.record.granularity == 15);
  CHECK(header.record.locality_radius == 0.1);
  CHECK(header.record.training_objects == "set=box objects=4");
  afford::cli::Args no_flags(
      "predict", {"--sigma", "--seed", "--threads", "--candidate-frames", "--voting-particles"},
      {"--db-probability"});
  no_flags.parse({});
  CHECK(afford::cli::read_database_run(no_flags, meta_db).sigma == 15);
  CHECK(afford::cli::read_database_run(no_flags, meta_db).learn.locality_radius == 0.1);
  CHECK(afford::cli::read_database_run(no_flags, meta_db).learn.voting_particles == 24);
  afford::cli::Args vp(
      "predict", {"--sigma", "--seed", "--threads", "--candidate-frames", "--voting-particles"},
      {"--db-probability"});
  vp.parse({"--voting-particles", "7"});
  CHECK(afford::cli::read_database_run(vp, meta_db).learn.voting_particles == 7);
  afford::cli::Args sigma5("predict", {"--sigma", "--seed", "--threads", "--candidate-frames"},
                           {"--db-probability"});
  sigma5.parse({"--sigma", "5"});
  CHECK(afford::cli::read_database_run(sigma5, meta_db).sigma == 5);

  // Vote on the training objects themselves with the loaded DB.
  const afford::DatabaseVoter<afford::U1> voter(loaded, false);
  std::vector<afford::ObjectPredictions> preds;
  for (auto& o : t.objects) {
    preds.push_back(t.config.predict<afford::U1>(voter, o, 5, t.learn, 2));
  }
  std::size_t with = 0;
  for (const auto& o : preds) {
    for (const auto& p : o.predicted) {
      if (!p) continue;
      ++with;
      CHECK(*p >= 0.0);
      CHECK(*p <= 1.0);
    }
  }
  CHECK(with > 100);
  const afford::SelectionCurve curve = afford::selection_curve(preds);
  double last_cov = 2.0;
  for (const auto& p : curve.points) {
    if (p.objects_selected > 0) CHECK(p.avg2 >= p.avg1 - 1e-12);
    CHECK(p.coverage <= last_cov);
    last_cov = p.coverage;
  }
  // The learned DB beats random on its own training objects.
  const afford::TopPoint top = afford::top_point(curve);
  CHECK(top.avg1 > curve.random + 0.05);

  // Determinism: the same again with one thread gives the same predictions.
  auto config1 = t.config;
  config1.options.threads = 1;
  const auto again = config1.predict<afford::U1>(voter, t.objects[0], 5, t.learn, 1);
  CHECK(again.predicted == preds[0].predicted);
  std::filesystem::remove_all(dir);
}

template <class V>
std::size_t particles_total(const std::vector<V>& objects) {
  std::size_t n = 0;
  for (const auto& o : objects) n += o.size();
  return n;
}

TEST_CASE("e2e: learn's threshold scope: global thresholds in both stages, per-stage by default",
          "[e2e][cli]") {
  Tiny& t = tiny();
  std::vector<afford::PipelineObject*> train;
  for (auto& o : t.objects) train.push_back(&o);
  auto config = t.config;
  config.cache.directory.clear();  // learned here, never read from a cache
  const auto particles = config.training_particles<afford::U1>(train, 5, t.learn);
  // Scott's thresholds depend on the particles they are taken over (the
  // manual ones of eq. 14 do not, so the scope changes nothing for them),
  // and only a support filter makes the stage-2 set differ from all
  // particles pooled (at level 0 both scopes give the same database).
  afford::cli::LearnConfig per_stage = t.learn;
  per_stage.scott = true;
  per_stage.multiplier = 1.0;
  per_stage.support_level = 0.5;
  afford::cli::LearnConfig global = per_stage;
  global.scope = afford::ThresholdScope::global;
  const auto per_stage_model = config.learn_from_particles<afford::U1>(particles, per_stage);
  const auto global_model = config.learn_from_particles<afford::U1>(particles, global);
  // The same database as the library's global-scope analysis, bit for bit.
  const afford::TwoStageOptions options = config.two_stage_options(global);
  CHECK(options.scope == afford::ThresholdScope::global);
  afford::Scott scott;
  scott.multiplier = global.multiplier;
  const auto span =
      std::span<const std::vector<afford::Particle<afford::U1, afford::Grasp>>>(particles);
  const auto reference =
      afford::two_stage_analysis<afford::U1, afford::Grasp>(span, scott, options);
  CHECK((global_model.db.to_bytes() == reference.database.to_bytes()));
  const auto pooled = afford::global_thresholds<afford::U1, afford::Grasp>(span, scott);
  CHECK((global_model.stage1_thresholds == pooled));
  CHECK((global_model.db.thresholds() == pooled));
  // Not the per-stage database: its stage-2 thresholds are the survivors'.
  CHECK(per_stage_model.db.size() < particles_total(particles));
  CHECK_FALSE((per_stage_model.db.thresholds() == pooled));
  CHECK_FALSE((per_stage_model.db.to_bytes() == global_model.db.to_bytes()));
  // The scope is part of the learning key (per-stage adds nothing to the
  // earlier keys, so cached databases stay valid).
  CHECK(global.key() != per_stage.key());
  CHECK(per_stage.key().find("global") == std::string::npos);
  // A bad value names the flag and the value.
  CHECK_THROWS_WITH(afford::cli::cmd_learn({"--set", "box", "--relation", "U1", "--sigma", "5",
                                            "--db", "x.afdb", "--threshold-scope", "pooled"}),
                    Catch::Contains("--threshold-scope") && Catch::Contains("pooled"));
}

TEST_CASE("e2e: the grasp cache returns the simulated outcomes and ignores damage", "[e2e]") {
  Tiny& t = tiny();
  auto config = t.config;
  const auto dir =
      std::filesystem::temp_directory_path() / ("afford_e2e_cache_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  config.cache.directory = dir;
  auto& object = t.objects[1];
  std::vector<afford::Grasp> grasps(object.grasps.begin(), object.grasps.begin() + 40);
  for (auto& g : grasps) g.outcome = afford::GraspOutcome::unevaluated;
  CHECK_FALSE(config.simulate(object.mesh, grasps, 1));  // computed
  auto again = grasps;
  for (auto& g : again) g.outcome = afford::GraspOutcome::unevaluated;
  CHECK(config.simulate(object.mesh, again, 1));  // from the cache
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    CHECK(again[i].outcome == grasps[i].outcome);
    CHECK(grasps[i].outcome == object.grasps[i].outcome);  // same as the uncached run
  }
  // Any simulator parameter is part of the key (ode::describe()), including
  // the contact softness and the mirror drive.
  for (int field = 0; field < 2; ++field) {
    auto other = config;
    afford::ode::SimulatorParams params = other.simulator.params();
    if (field == 0) params.contact_cfm *= 2.0;
    if (field == 1) params.mirror_gain *= 0.5;
    other.simulator = afford::ode::OdeGraspSimulator(params);
    auto fresh = grasps;
    for (auto& g : fresh) g.outcome = afford::GraspOutcome::unevaluated;
    CHECK_FALSE(other.simulate(object.mesh, fresh, 1));
  }
  // The hand is part of the key: the SDH-2's outcomes are its own, and
  // use_hand(parallel) keeps the default pipeline's key.
  {
    auto jaw = config;
    afford::cli::use_hand(jaw, afford::Hand::parallel);
    CHECK(jaw.grasp_key(object.mesh, grasps) == config.grasp_key(object.mesh, grasps));
    auto sdh2 = config;
    afford::cli::use_hand(sdh2, afford::Hand::sdh2);
    CHECK(sdh2.hand == afford::Hand::sdh2);
    CHECK(sdh2.simulator.params().hand == afford::Hand::sdh2);
    CHECK(sdh2.grasp_key(object.mesh, grasps) != config.grasp_key(object.mesh, grasps));
    auto fresh = grasps;
    for (auto& g : fresh) g.outcome = afford::GraspOutcome::unevaluated;
    CHECK_FALSE(sdh2.simulate(object.mesh, fresh, 1));  // not the jaw's cached outcomes
    CHECK(sdh2.simulate(object.mesh, fresh, 1));        // its own, cached
  }
  // Damage every cache file: the next call recomputes instead of trusting it.
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) std::filesystem::resize_file(e.path(), 10);
  }
  CHECK_FALSE(config.simulate(object.mesh, again, 1));
  std::filesystem::remove_all(dir);
}

TEST_CASE("e2e: parameters are chosen on the training fold, never on the test fold", "[e2e]") {
  Tiny& t = tiny();
  afford::cli::CellOptions co;
  co.direct = false;
  co.grid.multipliers = {2.0, 3.0};
  co.grid.voting_particles = {8, 16};
  auto objects = t.objects;  // a copy: its outcomes are changed below
  const auto a = afford::cli::run_cell<afford::U1>(objects, "box", 5, t.config, t.learn, co);
  REQUIRE(a.selected.size() == 2);
  for (const auto& s : a.selected) {
    CHECK((s.multiplier == 2.0 || s.multiplier == 3.0));
    CHECK((s.voting_particles == 8 || s.voting_particles == 16));
    CHECK(s.inner_avg1 >= 0.0);
    CHECK(s.inner_avg1 <= 1.0);
    CHECK(s.inner_tau >= 0.0);  // the τ of the inner top point, on the 0.05 grid
    CHECK(s.inner_tau <= 1.0);
    for (const double level :
         {s.inner_rank_level, s.inner_pooled_level, s.inner_gated_tau, s.inner_gated_rank_level,
          s.inner_fused_tau, s.inner_fused_rank_level}) {
      CHECK(level >= 0.0);  // rank levels and the gated τ, on the 0.05 grid
      CHECK(level <= 1.0);
    }
    CHECK(std::count(s.scores.begin(), s.scores.end(), ';') == 3);  // 4 grid points scored
  }
  CHECK(a.predictions.size() == objects.size());

  // Turn every outcome of the fold-1 objects upside down: the split that tests
  // fold 1 must choose exactly as before (it never sees those outcomes); the
  // split that trains on them may change.
  for (auto& o : objects) {
    if (o.fold != 1) continue;
    for (auto& g : o.grasps) {
      g.outcome = g.outcome == afford::GraspOutcome::success ? afford::GraspOutcome::missed
                                                             : afford::GraspOutcome::success;
    }
  }
  const auto b = afford::cli::run_cell<afford::U1>(objects, "box", 5, t.config, t.learn, co);
  REQUIRE(b.selected.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    if (a.selected[k].test_fold != 1) continue;
    CHECK(b.selected[k].test_fold == 1);
    CHECK(b.selected[k].multiplier == a.selected[k].multiplier);
    CHECK(b.selected[k].voting_particles == a.selected[k].voting_particles);
    CHECK(b.selected[k].scores == a.selected[k].scores);
    // ... and the selection threshold of the headline with it.
    CHECK(b.selected[k].inner_tau == a.selected[k].inner_tau);
    CHECK(b.selected[k].inner_rank_level == a.selected[k].inner_rank_level);
    CHECK(b.selected[k].inner_pooled_level == a.selected[k].inner_pooled_level);
    CHECK(b.selected[k].inner_gated_tau == a.selected[k].inner_gated_tau);
    CHECK(b.selected[k].inner_gated_rank_level == a.selected[k].inner_gated_rank_level);
    CHECK(b.selected[k].inner_fused_tau == a.selected[k].inner_fused_tau);
    CHECK(b.selected[k].inner_fused_rank_level == a.selected[k].inner_fused_rank_level);
  }

  // The choice is cached by its inputs and read back unchanged.
  auto config = t.config;
  config.cache.directory =
      std::filesystem::temp_directory_path() / ("afford_e2e_select_" + std::to_string(getpid()));
  std::filesystem::remove_all(config.cache.directory);
  const auto c1 = afford::cli::run_cell<afford::U1>(t.objects, "box", 5, config, t.learn, co);
  const auto c2 = afford::cli::run_cell<afford::U1>(t.objects, "box", 5, config, t.learn, co);
  REQUIRE(c1.selected.size() == 2);
  REQUIRE(c2.selected.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    CHECK_FALSE(c1.selected[k].from_cache);
    CHECK(c2.selected[k].from_cache);
    CHECK(c2.selected[k].multiplier == c1.selected[k].multiplier);
    CHECK(c2.selected[k].voting_particles == c1.selected[k].voting_particles);
    CHECK(c2.selected[k].inner_tau == c1.selected[k].inner_tau);
    CHECK(c2.selected[k].inner_rank_level == c1.selected[k].inner_rank_level);
    CHECK(c2.selected[k].inner_gated_rank_level == c1.selected[k].inner_gated_rank_level);
    CHECK(c2.selected[k].inner_fused_tau == c1.selected[k].inner_fused_tau);
    CHECK(c2.selected[k].inner_fused_rank_level == c1.selected[k].inner_fused_rank_level);
    CHECK(c2.selected[k].scores == a.selected[k].scores);
  }
  CHECK(c2.curve.points.size() == c1.curve.points.size());
  for (std::size_t i = 0; i < c1.curve.points.size(); ++i) {
    CHECK(c2.curve.points[i].avg1 == c1.curve.points[i].avg1);
  }
  std::filesystem::remove_all(config.cache.directory);
}

TEST_CASE("e2e: reproduce chooses the scorer on the training fold as learn does", "[e2e]") {
  using afford::cli::ChoiceGrid;
  using afford::cli::InnerStrata;
  using afford::cli::TrainingChoices;
  Tiny& t = tiny();
  auto objects = t.objects;
  auto config = t.config;
  config.cache.directory.clear();  // computed here, not read back
  const int test_fold = 1;
  const auto choose = [&](std::vector<afford::PipelineObject>& objs) {
    return afford::cli::split_scorer_choice(objs, test_fold, "U2", 5, config, t.learn);
  };
  const TrainingChoices got = choose(objects);
  // learn's functions on the inner scores of the same training objects.
  const auto train = afford::cli::training_of(objects, test_fold);
  REQUIRE(train.size() == 2);
  for (const auto* o : train) CHECK(o->fold != test_fold);
  const auto particles = config.training_particles<afford::U2>(train, 5, t.learn);
  const auto folds = afford::cli::inner_fold_scores<afford::U2>(train, particles, 5, config,
                                                                t.learn, InnerStrata::set);
  ChoiceGrid grid;
  grid.strata = InnerStrata::set;
  TrainingChoices expected;
  afford::cli::choose_scorer_and_selection(folds, grid, expected);
  CHECK(got.scorer == expected.scorer);
  CHECK(got.selection == expected.selection);
  CHECK(got.selection_value == expected.selection_value);
  CHECK(got.inner_avg1 == expected.inner_avg1);
  CHECK(got.lines == expected.lines);
  // choose_scorer() on those scores picks the scorer; tau replaces its rho
  // only when strictly better on the same inner objects.
  const afford::ScorerChoice sc = afford::choose_scorer(folds);
  CHECK(got.scorer == sc.scorer);
  if (got.selection == afford::SelectionKind::rank) {
    CHECK(got.selection_value == sc.rank_level);
    CHECK(got.inner_avg1 == sc.inner_avg1);
  } else {
    CHECK(got.inner_avg1 > sc.inner_avg1);
  }
  const auto flip = [&](std::vector<afford::PipelineObject>& objs, bool test) {
    for (auto& o : objs) {
      if ((o.fold == test_fold) != test) continue;
      for (auto& g : o.grasps) {
        g.outcome = g.outcome == afford::GraspOutcome::success ? afford::GraspOutcome::missed
                                                               : afford::GraspOutcome::success;
      }
    }
  };
  // Every test-fold outcome flipped: the same choice, to the last inner score.
  auto test_flipped = objects;
  flip(test_flipped, true);
  const TrainingChoices same = choose(test_flipped);
  CHECK(same.scorer == got.scorer);
  CHECK(same.selection == got.selection);
  CHECK(same.selection_value == got.selection_value);
  CHECK(same.lines == got.lines);
  // Every training outcome flipped: the inner scores move (the check above
  // would see a choice that read them).
  auto train_flipped = objects;
  flip(train_flipped, false);
  CHECK(choose(train_flipped).lines != got.lines);
}

TEST_CASE("e2e: the best relation is chosen per split from its training fold", "[e2e]") {
  using afford::cli::CellResult;
  auto object = [](const std::string& name, double p, double e) {
    afford::ObjectPredictions o;
    o.name = name;
    o.predicted = {p};
    o.evaluated = {e};
    return o;
  };
  auto selected = [](int fold, double inner, double tau = 0.5) {
    afford::cli::SelectedParameters s;
    s.test_fold = fold;
    s.inner_avg1 = inner;
    s.inner_tau = tau;
    s.inner_rank_level = s.inner_pooled_level = 0.5;
    return s;
  };
  // Objects a, b in fold 0; c in fold 1. Cell U1 predicts all perfectly on the
  // test fold but scores low on the training folds; U2 the other way round.
  CellResult u1;
  u1.relation = "U1";
  u1.sigma = 5;
  u1.predictions = {object("a", 0.9, 1.0), object("b", 0.9, 1.0), object("c", 0.9, 1.0)};
  u1.selected = {selected(0, 0.40), selected(1, 0.80)};
  CellResult u2;
  u2.relation = "U2";
  u2.sigma = 15;
  u2.predictions = {object("a", 0.9, 0.0), object("b", 0.9, 0.0), object("c", 0.9, 0.0)};
  u2.selected = {selected(0, 0.60), selected(1, 0.80)};  // fold 1: a tie, the earlier cell wins
  const std::map<std::string, int> folds{{"a", 0}, {"b", 0}, {"c", 1}};
  const auto tc = afford::cli::choose_cells_on_training({&u1, &u2}, folds);
  REQUIRE(tc.chosen.size() == 2);
  CHECK(tc.chosen[0].test_fold == 0);
  CHECK(tc.chosen[0].relation == "U2");  // best on fold 0's training objects ...
  CHECK(tc.chosen[0].sigma == 15);
  CHECK(tc.chosen[0].inner_avg1 == 0.60);
  CHECK(tc.chosen[1].relation == "U1");
  // ... so its (bad) test predictions of a and b are what counts, not U1's.
  CHECK(tc.curve.objects == 3);
  const auto top = afford::top_point(tc.curve);
  CHECK(top.avg1 == Approx(1.0 / 3.0));
  // The headline point uses the τ chosen on training (0.5 for both splits here).
  CHECK(tc.chosen[0].tau == 0.5);
  CHECK(tc.point.avg1 == Approx(1.0 / 3.0));
  CHECK(tc.point.tau == 0.5);
  // A τ chosen on training above every test prediction selects nothing: Avg-1
  // 0 at that τ, although the test curve's own top (read off the test folds)
  // is higher. Changing test outcomes changes the Avg-1, never the τ.
  CellResult high = u1;
  high.selected = {selected(0, 0.9, 0.95), selected(1, 0.9, 0.95)};
  const auto th = afford::cli::choose_cells_on_training({&high, &u2}, folds);
  CHECK(th.chosen[0].tau == 0.95);
  CHECK(th.point.avg1 == 0.0);
  // A rank level chosen on training selects on every test object whatever
  // the scale of its P: each keeps its best candidate here.
  CHECK(th.chosen[0].rank_level == 0.5);
  CHECK(th.rank_point.coverage == 1.0);
  CHECK(th.rank_point.avg1 == Approx(1.0));  // U1 on both splits: a, b, c succeed
  CHECK(std::isnan(th.gated_point.avg1));    // no gates given
  // With gates: a gate that shuts c leaves fold 1 nothing; gated τ, ρ per split.
  CellResult gh = high;
  for (auto& s : gh.selected) s.inner_gated_tau = s.inner_gated_rank_level = 0.0;
  const auto tg = afford::cli::choose_cells_on_training({&gh, &u2}, folds,
                                                        {{"a", {1}}, {"b", {1}}, {"c", {0}}});
  CHECK(tg.gated_point.coverage == Approx(2.0 / 3.0));
  CHECK(tg.gated_rank_point.avg1 == Approx(2.0 / 3.0));
  CHECK_THROWS_AS(afford::cli::choose_cells_on_training({&gh, &u2}, folds, {{"a", {1}}}),
                  afford::invalid_argument);
  // Learning x rule: F = P * s with the rule's scores (a: 1, b: 0.4, c: 0),
  // at the fused tau (0.5) and rho (0) chosen on training.
  CHECK(std::isnan(tg.fused_point.avg1));  // no rule scores given
  CellResult fh = high;
  for (auto& s : fh.selected) {
    s.inner_fused_tau = 0.5;
    s.inner_fused_rank_level = 0.0;
  }
  const std::map<std::string, afford::ObjectPredictions> rule_of{
      {"a", object("a", 1.0, 1.0)}, {"b", object("b", 0.4, 1.0)}, {"c", object("c", 0.0, 1.0)}};
  const auto tr = afford::cli::choose_cells_on_training({&fh, &u2}, folds, {}, rule_of);
  CHECK(tr.chosen[0].fused_tau == 0.5);
  CHECK(tr.fused_point.coverage == Approx(1.0 / 3.0));  // only a: 0.9 * 1 >= 0.5
  CHECK(tr.fused_point.avg1 == Approx(1.0 / 3.0));
  CHECK(tr.fused_rank_point.coverage == 1.0);  // s = 0 is a prediction (0), kept at rho = 0
  CHECK(tr.fused_rank_point.avg1 == Approx(1.0));
  CHECK(std::isnan(tr.gated_point.avg1));  // the gated points are unaffected
  CHECK_THROWS_WITH(
      afford::cli::choose_cells_on_training({&fh, &u2}, folds, {}, {{"a", object("a", 1.0, 1.0)}}),
      Catch::Contains("'b' has no rule scores"));
  CHECK(afford::top_point(th.curve).avg1 == Approx(1.0));
  CellResult flipped = u1;
  for (auto& o : flipped.predictions) o.evaluated = {0.0};
  flipped.selected = u1.selected;
  const auto tf = afford::cli::choose_cells_on_training({&flipped, &u2}, folds);
  CHECK(tf.chosen[1].tau == tc.chosen[1].tau);
  CHECK(tf.chosen[1].relation == tc.chosen[1].relation);
  CHECK(tf.point.avg1 == Approx(0.0));
  CHECK_THROWS_AS(afford::cli::choose_cells_on_training({&u1}, {{"a", 0}}),
                  afford::invalid_argument);
  // A single fixed cell (no grid searched) is the only choice there is ...
  CellResult fixed = u1;
  fixed.selected.clear();
  const auto only = afford::cli::choose_cells_on_training({&fixed}, folds);
  REQUIRE(only.chosen.size() == 2);
  CHECK(only.chosen[0].relation == "U1");
  CHECK(std::isnan(only.chosen[0].inner_avg1));
  CHECK(only.curve.objects == 3);
  CHECK(std::isnan(only.chosen[0].tau));  // no τ was chosen on training: no headline
  CHECK(std::isnan(only.point.avg1));
  // ... but among several cells without inner scores nothing can be chosen.
  CellResult none;
  CHECK_THROWS_AS(afford::cli::choose_cells_on_training({&none, &fixed}, folds),
                  afford::invalid_argument);
}

TEST_CASE("e2e: baselines are scored on the test folds with choices made on training", "[e2e]") {
  Tiny& t = tiny();
  const afford::GripperSet& grippers = t.config.simulator.params().grippers;
  const auto b = afford::cli::set_baselines(t.objects, grippers);
  // The rule: a score per candidate, τ chosen per split on its training fold.
  REQUIRE(b.rule.tau.size() == 2);
  for (const double tau : b.rule.tau) {
    CHECK(tau >= 0.0);
    CHECK(tau <= 1.0);
  }
  CHECK(b.rule.point.avg1 >= 0.0);
  CHECK(b.rule.point.avg1 <= 1.0);
  CHECK(b.rule.curve.random == Approx(afford::cli::set_random_chance(t.objects)));
  // The rule reads only the sensed sub-features: a candidate's score does not
  // change when its outcome does, and no score is outside [0, 1].
  const auto r0 = afford::cli::rule_predictions(t.objects.front(), grippers);
  auto changed = t.objects.front();
  for (auto& g : changed.grasps) g.outcome = afford::GraspOutcome::success;
  const auto r1 = afford::cli::rule_predictions(changed, grippers);
  REQUIRE(r0.predicted.size() == t.objects.front().grasps.size());
  std::size_t positive = 0;
  for (std::size_t i = 0; i < r0.predicted.size(); ++i) {
    REQUIRE(r0.predicted[i].has_value());
    CHECK(*r0.predicted[i] == *r1.predicted[i]);
    CHECK(*r0.predicted[i] >= 0.0);
    CHECK(*r0.predicted[i] <= 1.0);
    if (*r0.predicted[i] > 0.0) ++positive;
  }
  CHECK(positive > 0);  // some candidates fit and close on something
  // The template prior is the rate, on each test object, of the template its
  // split chose on the training fold: recomputed here by hand.
  double sum = 0.0;
  for (const auto& o : t.objects) {
    const int chosen = b.prior.chosen[static_cast<std::size_t>(o.fold)];
    double s = 0.0;
    std::size_t n = 0;
    for (const auto& g : o.grasps) {
      if (g.kind() != chosen) continue;
      s += g.evaluation();
      ++n;
    }
    sum += n ? s / static_cast<double>(n) : 0.0;
  }
  CHECK(b.prior.prior == Approx(sum / static_cast<double>(t.objects.size())));
  std::size_t candidates = 0;
  for (const auto& o : t.objects) candidates += o.grasps.size();
  CHECK(b.candidates_per_object ==
        Approx(static_cast<double>(candidates) / static_cast<double>(t.objects.size())));
  CHECK(b.candidates_per_object <= 4.0 * 2 * 32);  // 4 frames × 2 templates × 32 rotations
  // Turning the fold-1 outcomes upside down changes neither the rule's τ nor
  // the template of the split that tests fold 1.
  auto objects = t.objects;
  for (auto& o : objects) {
    if (o.fold != 1) continue;
    for (auto& g : o.grasps) {
      g.outcome = g.outcome == afford::GraspOutcome::success ? afford::GraspOutcome::missed
                                                             : afford::GraspOutcome::success;
    }
  }
  const auto f = afford::cli::set_baselines(objects, grippers);
  CHECK(f.rule.tau[1] == b.rule.tau[1]);
  CHECK(f.prior.chosen[1] == b.prior.chosen[1]);
  // summary.csv rows carry the appended columns, in order.
  afford::cli::CellResult cell;
  cell.set = "box";
  cell.relation = "U1";
  cell.sigma = 5;
  cell.db_particles[0] = 100;
  cell.db_particles[1] = 300;
  const std::string header =
      std::string(afford::cli::summary_header) + "," + afford::cli::summary_extra_header;
  CHECK(header ==
        "set,relation,sigma,method,top_avg1,top_avg2,tau_at_top,random,coverage_at_top,"
        "rule_baseline,template_prior,db_particles,candidates_per_object");
  const std::string rows = afford::cli::summary_rows(cell, true, &b);
  std::istringstream in(rows);
  std::string line;
  int n_rows = 0;
  while (std::getline(in, line)) {
    ++n_rows;
    CHECK(std::count(line.begin(), line.end(), ',') == 12);
    CHECK(line.find("," + afford::csv_number(b.rule.point.avg1) + "," +
                    afford::csv_number(b.prior.prior) + ",200," +
                    afford::csv_number(b.candidates_per_object)) != std::string::npos);
  }
  CHECK(n_rows == 2);
}

TEST_CASE("e2e: list flags parse every field and name the bad one", "[e2e][cli]") {
  using afford::cli::Args;
  Args a("reproduce", {"--multipliers", "--voting-particles"}, {});
  a.parse({"--multipliers", "2,1.5,3", "--voting-particles", "16,48,96"});
  CHECK(a.get_double_list("--multipliers", {}, 0.01, 100.0) == std::vector<double>{2.0, 1.5, 3.0});
  CHECK(a.get_int_list("--voting-particles", {}, 1, 1000) == std::vector<std::int64_t>{16, 48, 96});
  Args absent("reproduce", {"--multipliers"}, {});
  absent.parse({});
  CHECK(absent.get_double_list("--multipliers", {4.0}, 0.01, 100.0) == std::vector<double>{4.0});

  auto message = [](const std::vector<std::string>& words, bool integers) -> std::string {
    Args b("reproduce", {"--list"}, {});
    b.parse(words);
    try {
      if (integers) {
        (void)b.get_int_list("--list", {}, 1, 1000);
      } else {
        (void)b.get_double_list("--list", {}, 0.01, 100.0);
      }
    } catch (const afford::cli::usage_error& e) {
      return e.what();
    }
    return "no error";
  };
  CHECK(message({"--list", "2,x"}, false) ==
        "reproduce: --list: field 'x' is not a number in [0.01, 100]");
  CHECK(message({"--list", "2,,3"}, false) ==
        "reproduce: --list: field '' is not a number in [0.01, 100]");
  CHECK(message({"--list", "1e9"}, false) ==
        "reproduce: --list: field '1e9' is not a number in [0.01, 100]");
  CHECK(message({"--list", "16,0"}, true) ==
        "reproduce: --list: field '0' is not an integer in [1, 1000]");
  CHECK(message({"--list", "16,4.5"}, true) ==
        "reproduce: --list: field '4.5' is not an integer in [1, 1000]");
}

namespace {

/// Runs @p fn with @p stream (file descriptor @p fd) sent to a file; returns
/// what it printed there.
template <class Fn>
std::string captured(std::FILE* stream, int fd, Fn&& fn) {
  const auto path =
      std::filesystem::temp_directory_path() /
      ("afford_e2e_fd" + std::to_string(fd) + "_" + std::to_string(getpid()) + ".txt");
  std::fflush(stream);
  const int saved = ::dup(fd);
  std::FILE* f = std::fopen(path.c_str(), "w");
  REQUIRE(f != nullptr);
  ::dup2(::fileno(f), fd);
  fn();
  std::fflush(stream);
  ::dup2(saved, fd);
  ::close(saved);
  std::fclose(f);
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  in.close();
  std::error_code ec;
  std::filesystem::remove(path, ec);  // one file per process id: do not leave it behind
  return text.str();
}

/// Runs @p fn with stderr sent to a file; returns what it printed there.
template <class Fn>
std::string captured_stderr(Fn&& fn) {
  return captured(stderr, STDERR_FILENO, std::forward<Fn>(fn));
}

/// Runs @p fn with stdout sent to a file; returns what it printed there.
template <class Fn>
std::string captured_stdout(Fn&& fn) {
  return captured(stdout, STDOUT_FILENO, std::forward<Fn>(fn));
}

}  // namespace

TEST_CASE("e2e: learn --meshes and evaluate on folders of the user's own meshes (mm)",
          "[e2e][cli]") {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("afford_e2e_folders_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "train");
  fs::create_directories(root / "test");
  // Meshes in millimetres, as scanners write them: a carton, a flat box, a can.
  auto mm = [](afford::TriangleMesh m) {
    for (auto& v : m.vertices) v *= 1000.0;
    return m;
  };
  afford::write_obj(root / "train" / "carton.obj", mm(afford::shapes::box({0.06, 0.09, 0.14})));
  afford::write_obj(root / "train" / "flat.obj", mm(afford::shapes::box({0.10, 0.07, 0.03})));
  afford::write_obj(root / "test" / "can.obj", mm(afford::shapes::cylinder(0.033, 0.12)));
  const std::string db = (root / "u2.afdb").string();
  const std::vector<std::string> learn{"--meshes",
                                       (root / "train").string(),
                                       "--scale",
                                       "0.001",
                                       "--relation",
                                       "U2",
                                       "--sigma",
                                       "5",
                                       "--db",
                                       db,
                                       "--candidate-frames",
                                       "3",
                                       "--particles",
                                       "1500",
                                       "--no-cache",
                                       "--threads",
                                       "2"};
  std::vector<std::string> quiet = learn;
  quiet.push_back("--quiet");
  const std::string silent = captured_stderr([&] { CHECK(afford::cli::cmd_learn(quiet) == 0); });
  CHECK(silent.empty());
  const auto loaded = afford::ActionPerceptionDB<afford::U2, afford::Grasp>::load(db);
  CHECK(loaded.size() > 100);
  // Not a terminal: plain progress lines, one per finished task at least.
  const std::string loud = captured_stderr([&] { CHECK(afford::cli::cmd_learn(learn) == 0); });
  CHECK(loud.find("learn: prepare 2/2") != std::string::npos);
  CHECK(afford::ActionPerceptionDB<afford::U2, afford::Grasp>::load(db).size() == loaded.size());
  // learn --density weighs the user meshes (stated in the database's record);
  // built-in objects carry their category's density.
  CHECK(loaded.record().training_objects.find(" density=500") != std::string::npos);
  std::vector<std::string> heavy = quiet;
  heavy[9] = (root / "heavy.afdb").string();
  heavy.insert(heavy.end(), {"--density", "2000"});
  CHECK(afford::cli::cmd_learn(heavy) == 0);
  CHECK(afford::ActionPerceptionDB<afford::U2, afford::Grasp>::load(heavy[9])
            .record()
            .training_objects.find(" density=2000") != std::string::npos);
  CHECK_THROWS_AS(afford::cli::cmd_learn({"--set", "box", "--density", "800", "--relation", "U2",
                                          "--sigma", "5", "--db", heavy[9], "--no-cache"}),
                  afford::cli::usage_error);

  const std::vector<std::string> evaluate{"--db",
                                          db,
                                          "--meshes",
                                          (root / "test").string(),
                                          "--scale",
                                          "0.001",
                                          "--out",
                                          (root / "eval").string(),
                                          "--candidate-frames",
                                          "3",
                                          "--no-cache",
                                          "--threads",
                                          "2"};
  const std::string eval_log =
      captured_stderr([&] { CHECK(afford::cli::cmd_evaluate(evaluate) == 0); });
  CHECK(eval_log.find("evaluate: vote 1/1 (can)") != std::string::npos);
  std::ifstream summary(root / "eval" / "summary.csv");
  std::string header, row;
  std::getline(summary, header);
  std::getline(summary, row);
  CHECK(header.rfind("set,relation,sigma,method,top_avg1", 0) == 0);
  CHECK(row.rfind("test,U2,5,voting,", 0) == 0);
  std::getline(summary, row);
  CHECK(row.rfind("test,rule,nan,rule_baseline,", 0) == 0);  // the rule beside random
  const auto random_of = [](const fs::path& summary_csv) {   // the voting row's random chance
    std::ifstream in(summary_csv);
    std::string line;
    std::getline(in, line);
    std::getline(in, line);
    std::stringstream fields(line);
    std::string field;
    for (int k = 0; k < 8; ++k) std::getline(fields, field, ',');
    return std::stod(field);
  };
  // A selection fixed in advance is scored too (a `selected` row with its level).
  std::vector<std::string> fixed = evaluate;
  fixed.insert(fixed.end(), {"--select-level", "0.5", "--quiet"});
  fixed[7] = (root / "eval_fixed").string();
  fixed.insert(fixed.end(), {"--density", "5000"});  // a 2 kg can: heavier than the grip holds
  CHECK(afford::cli::cmd_evaluate(fixed) == 0);
  const double light = random_of(root / "eval" / "summary.csv");
  CHECK(light > 0.0);
  CHECK(random_of(root / "eval_fixed" / "summary.csv") < light);
  const auto report_of = [](const fs::path& report) {
    std::ifstream in(report);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  };
  CHECK(report_of(root / "eval" / "REPORT.md").find("weighed at 500 kg/m³") != std::string::npos);
  CHECK(report_of(root / "eval_fixed" / "REPORT.md").find("weighed at 5000 kg/m³") !=
        std::string::npos);
  std::ifstream fixed_summary(root / "eval_fixed" / "summary.csv");
  bool selected_row = false;
  for (std::string line; std::getline(fixed_summary, line);) {
    selected_row = selected_row || line.rfind("test,U2,5,selected,", 0) == 0;
  }
  CHECK(selected_row);
  std::vector<std::string> both = fixed;
  both.insert(both.end(), {"--select-tau", "0.5"});
  CHECK_THROWS_WITH(afford::cli::cmd_evaluate(both), Catch::Contains("not both"));
  // A folder without meshes is refused by name.
  fs::create_directories(root / "empty");
  std::vector<std::string> bad = learn;
  bad[1] = (root / "empty").string();
  CHECK_THROWS_WITH(afford::cli::cmd_learn(bad), Catch::Contains("no .obj, .stl, .ply or .off"));
  fs::remove_all(root);
}

TEST_CASE("e2e: commands refuse bad outputs and unbounded work before they start",
          "[e2e][cli][reliability]") {
  namespace fs = std::filesystem;
  using afford::cli::usage_error;
  const fs::path root =
      fs::temp_directory_path() / ("afford_e2e_refusals_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  const std::string db = (root / "box.afdb").string();
  // An output in a folder that does not exist: refused at once, naming it.
  CHECK_THROWS_WITH(
      afford::cli::cmd_learn({"--set", "box", "--relation", "U1", "--sigma", "5", "--db",
                              (root / "missing" / "x.afdb").string(), "--no-cache"}),
      Catch::Contains("missing"));
  // A dump that would overwrite the database being written.
  CHECK_THROWS_WITH(afford::cli::cmd_learn({"--set", "box", "--relation", "U1", "--sigma", "5",
                                            "--db", db, "--dump-particles", db, "--no-cache"}),
                    Catch::Contains(db));
  // Costs announced: paper-busting particle counts need --force; nothing is written.
  CHECK_THROWS_AS(
      afford::cli::cmd_learn({"--set", "box", "--relation", "U1", "--sigma", "5", "--db", db,
                              "--particles", "2000000", "--no-cache", "--quiet"}),
      usage_error);
  CHECK_THROWS_WITH(
      afford::cli::cmd_learn({"--set", "box", "--relation", "U1", "--sigma", "5", "--db", db,
                              "--particles", "2000000", "--no-cache", "--quiet"}),
      Catch::Contains("--force"));
  CHECK_FALSE(fs::exists(db));
  // predict: the output may not be one of its inputs.
  const fs::path mesh = root / "cube.obj";
  afford::write_obj(mesh, afford::shapes::box({0.05, 0.05, 0.05}));
  std::ofstream(db) << "not a database";
  CHECK_THROWS_WITH(
      afford::cli::cmd_predict({"--db", db, "--mesh", mesh.string(), "--out", mesh.string()}),
      Catch::Contains(mesh.string()));
  // No flag is accepted and ignored.
  CHECK_THROWS_AS(afford::cli::cmd_simulate(
                      {"--set", "box", "--scale", "0.001", "--out", (root / "s.csv").string()}),
                  usage_error);
  CHECK_THROWS_AS(afford::cli::cmd_simulate({"--mesh", mesh.string(), "--objects", "2", "--out",
                                             (root / "s.csv").string()}),
                  usage_error);
  // simulate announces its cost too: 17 objects x 400 frames x 64 grasps x 10001 trials.
  CHECK_THROWS_WITH(afford::cli::cmd_simulate({"--set", "box", "--candidate-frames", "400",
                                               "--pose-noise", "0.000001,0.001", "--trials",
                                               "10000", "--out", (root / "s.csv").string()}),
                    Catch::Contains("pass --force"));
  CHECK_FALSE(fs::exists(root / "s.csv"));
  // simulate's second output, GRASPS.csv.meta.txt, is checked before the work too.
  fs::create_directories(root / "m.csv.meta.txt");
  CHECK_THROWS_WITH(afford::cli::cmd_simulate({"--mesh", mesh.string(), "--out",
                                               (root / "m.csv").string(), "--no-cache", "--quiet"}),
                    Catch::Contains("m.csv.meta.txt"));
  CHECK_FALSE(fs::exists(root / "m.csv"));
  // --density weighs user meshes (built-in objects carry their category's) ...
  CHECK_THROWS_AS(afford::cli::cmd_simulate(
                      {"--set", "box", "--density", "800", "--out", (root / "s.csv").string()}),
                  usage_error);
  const std::string dense = (root / "d.csv").string();
  captured_stderr([&] {
    CHECK(afford::cli::cmd_simulate({"--mesh", mesh.string(), "--density", "800",
                                     "--candidate-frames", "1", "--threads", "1", "--out", dense,
                                     "--no-cache", "--quiet"}) == 0);
  });
  // ... and the meta file states the density each object was weighed with.
  std::ifstream meta(dense + ".meta.txt");
  std::stringstream meta_text;
  meta_text << meta.rdbuf();
  CHECK(meta_text.str().find("\ndensity.cube=800\n") != std::string::npos);
  CHECK_THROWS_AS(
      afford::cli::cmd_objects({"--set", "box", "--out", (root / "o").string(), "--threads", "2"}),
      usage_error);
  const fs::path particles = root / "p.csv";
  {
    std::ofstream p(particles);
    p.precision(17);
    p << "object,gripper,x,y,z,qw,qx,qy,qz,E\n";
    for (int i = 0; i < 8; ++i) {
      p << i % 2 << ",1," << 0.01 * i << ',' << 0.003 * (i % 3) << ',' << -0.002 * i << ','
        << std::cos(0.05 * i) << ",0,0," << std::sin(0.05 * i) << ',' << i % 2 << '\n';
    }
  }
  const std::string nb_out = (root / "n.csv").string();
  CHECK_THROWS_AS(afford::cli::cmd_neighbourhood({"--particles", particles.string(), "--out",
                                                  nb_out, "--threshold", "scott:1", "--seed", "3"}),
                  usage_error);
  CHECK_THROWS_WITH(
      afford::cli::cmd_neighbourhood({"--particles", particles.string(), "--out", nb_out,
                                      "--threshold", "scott:1", "--base", "0.01"}),
      Catch::Contains("--base goes with --threshold manual:M"));
  CHECK_THROWS_WITH(afford::cli::cmd_neighbourhood({"--particles", particles.string(), "--out",
                                                    nb_out, "--threshold", "scot:1"}),
                    Catch::Contains("manual:M or scott:M"));
  CHECK(afford::cli::cmd_neighbourhood(
            {"--particles", particles.string(), "--out", nb_out, "--threshold", "scott"}) == 0);
  CHECK(fs::exists(nb_out));
  // A mesh in millimetres read as metres is named, with the --scale to use.
  afford::write_obj(root / "mm.obj", afford::shapes::box({50.0, 50.0, 80.0}, 20.0));
  const std::string warned =
      captured_stderr([&] { (void)afford::cli::load_user_mesh(root / "mm.obj", 1.0); });
  CHECK_THAT(warned, Catch::Contains("mm.obj is 80 m across") && Catch::Contains("--scale 0.001"));
  CHECK(
      captured_stderr([&] { (void)afford::cli::load_user_mesh(root / "mm.obj", 0.001); }).empty());
  // An open mesh (a box without its lid) is named as simulated as a shell.
  afford::TriangleMesh lidless = afford::shapes::box({0.05, 0.05, 0.08}, 0.02);
  lidless.faces.pop_back();
  lidless.faces.pop_back();
  afford::write_obj(root / "open.obj", lidless);
  const std::string noted =
      captured_stderr([&] { (void)afford::cli::load_user_mesh(root / "open.obj", 1.0); });
  CHECK_THAT(noted, Catch::Contains("open.obj is not a closed mesh") &&
                        Catch::Contains("simulated as a shell"));
  fs::remove_all(root);
}

TEST_CASE("e2e: the inner selection's cache key names every input that changes the choice",
          "[e2e][cache]") {
  using afford::U2;
  Tiny& t = tiny();
  auto objects = t.objects;  // copies: changed below
  std::vector<afford::PipelineObject*> train;
  for (auto& o : objects) train.push_back(&o);
  auto config = t.config;
  const auto particles = config.training_particles<U2>(train, 5, t.learn);
  const std::vector<double> ms{2.0, 3.0};
  const std::vector<std::size_t> vps{8, 16};
  const auto key = [&](const afford::cli::CliPipeline& c, const afford::cli::LearnConfig& l,
                       const afford::GeometricRuleParams& rule = {},
                       const afford::CurveOptions& curve = {}) {
    return afford::cli::select_key<U2>(train, particles, 5, c, l, ms, vps, rule, curve);
  };
  const std::uint64_t base = key(config, t.learn);
  CHECK(key(config, t.learn) == base);  // deterministic
  {
    auto c = config;
    c.options.threads = 1;  // the choice does not depend on the thread count
    CHECK(key(c, t.learn) == base);
  }
  // Learning and voting parameters, to the last digit.
  const auto learn_changed = [&](auto change) {
    auto l = t.learn;
    change(l);
    return key(config, l) != base;
  };
  CHECK(learn_changed([](auto& l) { l.multiplier += 1e-7; }));
  CHECK(learn_changed([](auto& l) { l.locality_radius += 1e-7; }));
  CHECK(learn_changed([](auto& l) { l.support_level = 1e-6; }));
  CHECK(learn_changed([](auto& l) { l.particles_per_object += 1; }));
  CHECK(learn_changed([](auto& l) { l.scott = true; }));
  CHECK(learn_changed([](auto& l) { l.database_probability = true; }));
  // The grid.
  CHECK(afford::cli::select_key<U2>(train, particles, 5, config, t.learn, {2.0}, vps) != base);
  CHECK(afford::cli::select_key<U2>(train, particles, 5, config, t.learn, ms, {8, 48}) != base);
  CHECK(afford::cli::select_key<U2>(train, particles, 15, config, t.learn, ms, vps) != base);
  // The inner folds' strata (the class-agnostic cell's by set).
  CHECK(afford::cli::select_key<U2>(train, particles, 5, config, t.learn, ms, vps, {}, {},
                                    afford::cli::InnerStrata::set) != base);
  // The geometric rule's parameters, the hand it sees and the τ sweep.
  afford::GeometricRuleParams rule;
  rule.contact_band = 0.006;
  CHECK(key(config, t.learn, rule) != base);
  afford::CurveOptions curve;
  curve.step = 0.1;
  CHECK(key(config, t.learn, {}, curve) != base);
  {
    auto params = config.simulator.params();
    params.grippers[afford::GripperTemplate::top].opening += 0.001;
    auto c = config;
    c.simulator = afford::ode::OdeGraspSimulator(params);
    CHECK(key(c, t.learn) != base);
    params = config.simulator.params();
    params.friction += 0.01;  // the simulator's parameters and version
    c.simulator = afford::ode::OdeGraspSimulator(params);
    CHECK(key(c, t.learn) != base);
  }
  // Seed and relation sampling.
  {
    auto c = config;
    c.options.seed = 2;
    CHECK(key(c, t.learn) != base);
    c = config;
    c.options.relations.max_pairs = 400;
    CHECK(key(c, t.learn) != base);
  }
  // Each training object: identity, density, candidates, outcomes, sub-features.
  const auto object_changed = [&](auto change) {
    auto& o = objects[1];
    const auto saved = o;
    change(o);
    const bool changed = key(config, t.learn) != base;
    o = saved;
    return changed;
  };
  CHECK(object_changed([](auto& o) { o.category += "x"; }));
  CHECK(object_changed([](auto& o) { o.id += 100; }));
  CHECK(object_changed([](auto& o) { o.density += 1.0; }));
  CHECK(object_changed([](auto& o) {
    o.grasps[3].outcome = o.grasps[3].outcome == afford::GraspOutcome::success
                              ? afford::GraspOutcome::missed
                              : afford::GraspOutcome::success;
  }));
  CHECK(object_changed([](auto& o) { o.grasps[5].T_world_gripper.translation().x() += 1e-6; }));
  CHECK(object_changed([](auto& o) { o.grasps.pop_back(); }));
  CHECK(object_changed([](auto& o) { o.subfeatures.features[0].normal.x() += 1e-6; }));
  CHECK(key(config, t.learn) == base);  // every change undone
  // The training particles, every stored field.
  auto other = particles;
  other[0][0].object += 1;
  CHECK(afford::cli::select_key<U2>(train, other, 5, config, t.learn, ms, vps) != base);

  // The database cache: a multiplier that a rounded key confused, and a
  // stored field outside the distance, both miss.
  namespace fs = std::filesystem;
  config.cache.directory =
      fs::temp_directory_path() / ("afford_e2e_dbkey_" + std::to_string(getpid()));
  fs::remove_all(config.cache.directory);
  const auto m1 = config.learn_from_particles<U2>(particles, t.learn);
  CHECK_FALSE(m1.from_cache);
  CHECK(config.learn_from_particles<U2>(particles, t.learn).from_cache);
  auto near = t.learn;
  near.multiplier += 1e-5;
  CHECK_FALSE(config.learn_from_particles<U2>(particles, near).from_cache);
  CHECK_FALSE(config.learn_from_particles<U2>(other, t.learn).from_cache);
  fs::remove_all(config.cache.directory);
}

TEST_CASE("e2e: the selection travels with the database to predict and evaluate", "[e2e][cli]") {
  namespace fs = std::filesystem;
  using afford::SelectionKind;
  const fs::path root =
      fs::temp_directory_path() / ("afford_e2e_selection_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "train");
  fs::create_directories(root / "test");
  afford::write_obj(root / "train" / "carton.obj", afford::shapes::box({0.06, 0.09, 0.14}));
  afford::write_obj(root / "train" / "can.obj", afford::shapes::cylinder(0.033, 0.12));
  afford::write_obj(root / "test" / "flat.obj", afford::shapes::box({0.10, 0.07, 0.03}));
  const std::string cache = (root / "cache").string();
  const auto learn_args = [&](const std::string& db, std::vector<std::string> extra) {
    std::vector<std::string> a{"--meshes",
                               (root / "train").string(),
                               "--relation",
                               "U2",
                               "--sigma",
                               "5",
                               "--db",
                               (root / db).string(),
                               "--candidate-frames",
                               "3",
                               "--particles",
                               "1500",
                               "--cache",
                               cache,
                               "--threads",
                               "2",
                               "--quiet",
                               "--no-choice"};  // as given: selection by P
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  using DB = afford::ActionPerceptionDB<afford::U2, afford::Grasp>;

  // --select-level: stored as given, printed.
  std::string out = captured_stdout([&] {
    CHECK(afford::cli::cmd_learn(learn_args("rank.afdb", {"--select-level", "0.7"})) == 0);
  });
  CHECK_THAT(out, Catch::Contains(" selection=rank:0.7 selection_source=given"));
  afford::LearningRecord rec = DB::load(root / "rank.afdb").record();
  CHECK(rec.selection == SelectionKind::rank);
  CHECK(rec.selection_value == 0.7);
  CHECK(rec.selection_source == afford::SelectionSource::given);

  // predict applies it: the top 1 - 0.7 of the predicted candidates by P.
  const auto predict = [&](const std::string& db) {
    const fs::path csv = root / (db + ".csv");
    const std::string line = captured_stdout([&] {
      CHECK(afford::cli::cmd_predict({"--db", (root / db).string(), "--mesh",
                                      (root / "test" / "flat.obj").string(), "--out",
                                      (root / (db + ".ply")).string(), "--csv", csv.string(),
                                      "--candidate-frames", "3", "--threads", "2"}) == 0);
    });
    std::ifstream in(csv);
    std::string header;
    std::getline(in, header);
    CHECK(header == "candidate,gripper,x,y,z,qw,qx,qy,qz,P,votes,selected,rule_score");
    std::vector<std::pair<double, int>> rows;  // P (NaN: none), selected
    for (std::string row; std::getline(in, row);) {
      const auto f = afford::cli::split_list(row, ',');
      rows.emplace_back(std::stod(f.at(9)), std::stoi(f.at(11)));
    }
    return std::make_pair(line, rows);
  };
  auto [line, rows] = predict("rank.afdb");
  std::size_t predicted = 0, selected = 0;
  double lowest_selected = 2.0, highest_unselected = -1.0;
  for (const auto& [p, sel] : rows) {
    if (std::isnan(p)) {
      CHECK(sel == 0);  // no prediction: never selected
      continue;
    }
    ++predicted;
    selected += static_cast<std::size_t>(sel);
    if (sel) lowest_selected = std::min(lowest_selected, p);
    if (!sel) highest_unselected = std::max(highest_unselected, p);
  }
  REQUIRE(predicted > 10);
  CHECK(selected == afford::rank_kept(predicted, 0.7));
  CHECK(lowest_selected >= highest_unselected);
  CHECK_THAT(line, Catch::Contains(" selected=" + std::to_string(selected) +
                                   " selection=rank:0.7 selection_source=given"));

  // --select-tau: P >= T.
  captured_stdout([&] {
    CHECK(afford::cli::cmd_learn(learn_args("tau.afdb", {"--select-tau", "0.4"})) == 0);
  });
  CHECK(DB::load(root / "tau.afdb").record().selection == SelectionKind::tau);
  auto [tau_line, tau_rows] = predict("tau.afdb");
  std::size_t tau_selected = 0;
  for (const auto& [p, sel] : tau_rows) {
    CHECK(sel == (!std::isnan(p) && p >= 0.4 - 1e-12 ? 1 : 0));
    tau_selected += static_cast<std::size_t>(sel);
  }
  CHECK_THAT(tau_line, Catch::Contains(" selected=" + std::to_string(tau_selected) +
                                       " selection=tau:0.4 selection_source=given"));

  // evaluate scores the stored selection unless a flag overrides it.
  const auto evaluate_selected_row = [&](const std::string& db, std::vector<std::string> extra) {
    const fs::path dir = root / ("eval_" + db + std::to_string(extra.size()));
    std::vector<std::string> a{"--db",
                               (root / db).string(),
                               "--meshes",
                               (root / "test").string(),
                               "--out",
                               dir.string(),
                               "--candidate-frames",
                               "3",
                               "--cache",
                               cache,
                               "--threads",
                               "2",
                               "--quiet"};
    a.insert(a.end(), extra.begin(), extra.end());
    const std::string printed = captured_stdout([&] { CHECK(afford::cli::cmd_evaluate(a) == 0); });
    std::ifstream summary(dir / "summary.csv");
    std::string found;
    for (std::string row; std::getline(summary, row);) {
      if (row.rfind("test,U2,5,selected,", 0) == 0) found = row;
    }
    return std::make_pair(found, printed);
  };
  auto [row, printed] = evaluate_selected_row("rank.afdb", {});
  CHECK(afford::cli::split_list(row, ',').at(6) == "0.7");
  CHECK_THAT(printed,
             Catch::Contains("select_level=0.7 ") && Catch::Contains("selection_source=given"));
  auto [over, over_printed] = evaluate_selected_row("rank.afdb", {"--select-tau", "0.5"});
  CHECK(afford::cli::split_list(over, ',').at(6) == "0.5");
  CHECK_THAT(over_printed,
             Catch::Contains("select_tau=0.5 ") && Catch::Contains("selection_source=flag"));

  // --choose-selection: ρ chosen on the training objects by the inner
  // cross-validation of reproduce's chosen rows (select_parameters()).
  out = captured_stdout([&] {
    CHECK(afford::cli::cmd_learn(learn_args("chosen.afdb", {"--choose-selection"})) == 0);
  });
  rec = DB::load(root / "chosen.afdb").record();
  CHECK(rec.selection == SelectionKind::rank);
  CHECK(rec.selection_source == afford::SelectionSource::chosen_on_training);
  {
    auto config = afford::cli::make_pipeline();
    config.options.threads = 2;
    config.options.candidate_frames = 3;
    config.cache.directory = cache;
    afford::cli::LearnConfig learn;
    learn.particles_per_object = 1500;
    auto objects = afford::cli::folder_objects(root / "train", 1.0, "train");
    config.prepare(objects);
    std::vector<afford::PipelineObject*> train;
    for (auto& o : objects) train.push_back(&o);
    const auto particles = config.training_particles<afford::U2>(train, 5, learn);
    // learn's inner folds alternate within the set, as reproduce's cells'.
    const auto sel = afford::cli::select_parameters<afford::U2>(train, particles, 5, config, learn,
                                                                afford::cli::SelectionGrid{},
                                                                afford::cli::InnerStrata::set);
    CHECK(sel.from_cache);  // the command stored its choice under the same key
    CHECK(rec.selection_value == sel.inner_rank_level);
    config.cache.directory.clear();
    const auto fresh = afford::cli::select_parameters<afford::U2>(
        train, particles, 5, config, learn, afford::cli::SelectionGrid{},
        afford::cli::InnerStrata::set);
    CHECK_FALSE(fresh.from_cache);
    CHECK(fresh.inner_rank_level == sel.inner_rank_level);  // and recomputed, the same
  }
  CHECK_THAT(out, Catch::Contains(" selection=rank:" + afford::csv_number(rec.selection_value) +
                                  " selection_source=chosen_on_training"));
  auto [chosen_row, chosen_printed] = evaluate_selected_row("chosen.afdb", {});
  CHECK(afford::cli::split_list(chosen_row, ',').at(6) == afford::csv_number(rec.selection_value));
  CHECK_THAT(chosen_printed, Catch::Contains("selection_source=chosen_on_training"));
  // objects.csv's appended columns are each object's part of the printed
  // chosen_avg1 and ceiling: their means over the rows are those figures.
  const std::string chosen_lines = chosen_printed;  // clang 14 captures no structured binding
  const auto printed_figure = [&chosen_lines](const std::string& key) {
    const auto at = chosen_lines.find(" " + key + "=");
    REQUIRE(at != std::string::npos);
    return std::stod(chosen_lines.substr(at + key.size() + 2));
  };
  std::ifstream objects_csv(root / "eval_chosen.afdb0" / "objects.csv");
  std::string header;
  std::getline(objects_csv, header);
  CHECK(header == "object,candidates,predicted,random,success_at_top,success_at_chosen,ceiling");
  double chosen_sum = 0.0;
  double ceiling_sum = 0.0;
  std::size_t object_rows = 0;
  for (std::string object_row; std::getline(objects_csv, object_row); ++object_rows) {
    const auto f = afford::cli::split_list(object_row, ',');
    REQUIRE(f.size() == 7);
    chosen_sum += std::stod(f[5]);
    ceiling_sum += std::stod(f[6]);
  }
  REQUIRE(object_rows > 0);
  CHECK(chosen_sum / static_cast<double>(object_rows) ==
        Approx(printed_figure("chosen_avg1")).margin(1e-6));
  CHECK(ceiling_sum / static_cast<double>(object_rows) ==
        Approx(printed_figure("ceiling")).margin(1e-6));

  // Refusals, before any work.
  using afford::cli::usage_error;
  CHECK_THROWS_WITH(
      afford::cli::cmd_learn(learn_args("x.afdb", {"--choose-selection", "--select-level", "0.5"})),
      Catch::Contains("--choose-selection"));
  CHECK_THROWS_WITH(afford::cli::cmd_learn(
                        learn_args("x.afdb", {"--select-level", "0.5", "--select-tau", "0.5"})),
                    Catch::Contains("not both"));
  CHECK_THROWS_AS(afford::cli::cmd_learn(learn_args("x.afdb", {"--select-level", "1.5"})),
                  usage_error);
  fs::create_directories(root / "one");
  afford::write_obj(root / "one" / "carton.obj", afford::shapes::box({0.06, 0.09, 0.14}));
  auto one = learn_args("x.afdb", {"--choose-selection"});
  one[1] = (root / "one").string();
  CHECK_THROWS_WITH(afford::cli::cmd_learn(one), Catch::Contains("at least 2 training objects"));
  CHECK_FALSE(fs::exists(root / "x.afdb"));
  fs::remove_all(root);
}

TEST_CASE("e2e: learning x rule beside the rule in predict and evaluate", "[e2e][cli]") {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("afford_e2e_fusion_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "train");
  fs::create_directories(root / "test");
  afford::write_obj(root / "train" / "carton.obj", afford::shapes::box({0.06, 0.09, 0.14}));
  afford::write_obj(root / "train" / "can.obj", afford::shapes::cylinder(0.033, 0.12));
  afford::write_obj(root / "test" / "flat.obj", afford::shapes::box({0.10, 0.07, 0.03}));
  afford::write_obj(root / "test" / "tin.obj", afford::shapes::cylinder(0.04, 0.08));
  const std::string cache = (root / "cache").string();
  const fs::path db = root / "u2.afdb";
  captured_stdout([&] {
    CHECK(afford::cli::cmd_learn({"--meshes",
                                  (root / "train").string(),
                                  "--relation",
                                  "U2",
                                  "--sigma",
                                  "5",
                                  "--db",
                                  db.string(),
                                  "--candidate-frames",
                                  "3",
                                  "--particles",
                                  "1500",
                                  "--cache",
                                  cache,
                                  "--threads",
                                  "2",
                                  "--quiet",
                                  "--select-level",
                                  "0.5",
                                  "--no-choice"}) == 0);
  });
  // What predict and evaluate see: the database's settings and the flags below.
  afford::cli::Args flags(
      "predict", {"--sigma", "--seed", "--threads", "--candidate-frames", "--voting-particles"},
      {"--db-probability"});
  flags.parse({"--candidate-frames", "3", "--threads", "2"});
  afford::cli::DatabaseRun run = afford::cli::read_database_run(flags, db);
  const afford::GripperSet& grippers = run.config.simulator.params().grippers;

  // predict --csv: rule_score is the rule's score of reproduce, from the sensed surface.
  const fs::path mesh = root / "test" / "flat.obj";
  const fs::path csv = root / "flat.csv";
  captured_stdout([&] {
    CHECK(afford::cli::cmd_predict({"--db", db.string(), "--mesh", mesh.string(), "--out",
                                    (root / "flat.ply").string(), "--csv", csv.string(),
                                    "--candidate-frames", "3", "--threads", "2"}) == 0);
  });
  afford::PipelineObject object =
      afford::user_object(afford::cli::load_user_mesh(mesh, 1.0), "flat", "user", 0);
  run.config.sense_and_extract(object);
  object.grasps = run.config.candidates(object);
  const std::vector<double> expected = afford::cli::rule_scores(object, grippers);
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  CHECK(header == "candidate,gripper,x,y,z,qw,qx,qy,qz,P,votes,selected,rule_score");
  std::size_t n = 0, positive = 0;
  for (std::string row; std::getline(in, row); ++n) {
    const auto f = afford::cli::split_list(row, ',');
    REQUIRE(f.size() == 13);
    REQUIRE(n < expected.size());
    CHECK(f[12] == afford::csv_number(expected[n]));
    const double s = std::stod(f[12]);
    CHECK(s >= 0.0);
    CHECK(s <= 1.0);
    if (s > 0.0) ++positive;
  }
  CHECK(n == expected.size());
  CHECK(positive > 0);  // a flat box has antipodal candidates
  CHECK(positive < n);  // and candidates the open hand does not fit

  // evaluate: learning x rule (F = P * s) at its top and at the stored
  // selection (rho = 0.5), with the rule at the same selection, recomputed
  // here from the same votes and rule scores.
  const fs::path out = root / "eval";
  const std::string printed = captured_stdout([&] {
    CHECK(afford::cli::cmd_evaluate({"--db", db.string(), "--meshes", (root / "test").string(),
                                     "--out", out.string(), "--candidate-frames", "3", "--cache",
                                     cache, "--threads", "2", "--quiet"}) == 0);
  });
  auto objects = afford::cli::folder_objects(root / "test", 1.0, "test");
  run.config.cache.directory = cache;
  run.config.prepare(objects);
  const auto loaded = afford::ActionPerceptionDB<afford::U2, afford::Grasp>::load(db);
  const afford::DatabaseVoter<afford::U2> voter(loaded, false);
  std::vector<afford::ObjectPredictions> votes, rule;
  for (auto& o : objects) {
    votes.push_back(run.config.predict<afford::U2>(voter, o, run.sigma, run.learn, 2));
    rule.push_back(afford::cli::rule_predictions(o, grippers));
  }
  const auto fused = afford::rule_times_learned(votes, rule);
  const afford::TopPoint top = afford::top_point(afford::selection_curve(fused));
  const auto fused_fixed = afford::rank_point(fused, 0.5, afford::RankScope::per_object);
  const auto rule_fixed = afford::rank_point(rule, 0.5, afford::RankScope::per_object);
  std::map<std::string, std::vector<std::string>> rows;
  std::ifstream summary(out / "summary.csv");
  for (std::string row; std::getline(summary, row);) {
    const auto f = afford::cli::split_list(row, ',');
    REQUIRE(f.size() == 11);  // the nine of reproduce's summary, the ceiling, the hand
    rows[f[3]] = f;
  }
  REQUIRE(rows.count("rule_times_learned"));
  REQUIRE(rows.count("rule_times_learned_selected"));
  REQUIRE(rows.count("rule_selected"));
  using afford::csv_number;
  CHECK(rows["rule_times_learned"][4] == csv_number(top.avg1));
  CHECK(rows["rule_times_learned"][6] == csv_number(top.tau));
  CHECK(rows["rule_times_learned"][8] == csv_number(top.coverage));
  CHECK(rows["rule_times_learned_selected"][4] == csv_number(fused_fixed.avg1));
  CHECK(rows["rule_times_learned_selected"][6] == "0.5");
  CHECK(rows["rule_selected"][1] == "rule");
  CHECK(rows["rule_selected"][4] == csv_number(rule_fixed.avg1));
  CHECK(rows["rule_selected"][8] == csv_number(rule_fixed.coverage));
  CHECK(fs::exists(out / "fused_curve.csv"));
  CHECK_THAT(printed, Catch::Contains("evaluate: fused_top_avg1=" + csv_number(top.avg1) +
                                      " fused_tau=" + csv_number(top.tau)));
  CHECK_THAT(printed, Catch::Contains(" fused_selected_avg1=" + csv_number(fused_fixed.avg1)) &&
                          Catch::Contains(" rule_selected_avg1=" + csv_number(rule_fixed.avg1)));
  // The earlier rows and keys are unchanged in name and order.
  std::ifstream again(out / "summary.csv");
  std::vector<std::string> methods;
  for (std::string row; std::getline(again, row);) {
    methods.push_back(afford::cli::split_list(row, ',').at(3));
  }
  CHECK(methods == std::vector<std::string>{"method", "voting", "rule_baseline", "selected",
                                            "rule_times_learned", "rule_times_learned_selected",
                                            "rule_selected", "chosen"});
  CHECK_THAT(printed, Catch::Contains("evaluate: rule_top_avg1="));
  fs::remove_all(root);
}

TEST_CASE("e2e: the class-agnostic cell's inner folds hold every set", "[e2e]") {
  using afford::cli::InnerStrata;
  // The quick run's pool: 8 objects of each set, named "set/name".
  std::vector<afford::PipelineObject> all;
  for (const auto set :
       {afford::ObjectSet::box, afford::ObjectSet::round, afford::ObjectSet::open}) {
    for (auto& o : afford::builtin_objects(set, 8, 1)) {
      o.name = o.set + "/" + o.name;
      all.push_back(std::move(o));
    }
  }
  bool category_rule_missed_a_set = false;
  for (int test_fold = 0; test_fold < 2; ++test_fold) {
    std::vector<afford::PipelineObject*> train;
    for (auto& o : all) {
      if (o.fold != test_fold) train.push_back(&o);
    }
    REQUIRE(train.size() == 12);
    const auto by_set = afford::cli::inner_fold_labels(train, InnerStrata::set);
    const auto by_category = afford::cli::inner_fold_labels(train, InnerStrata::category);
    REQUIRE(by_set.size() == train.size());
    std::map<std::string, std::array<int, 2>> per_set, per_category, per_set_old;
    for (std::size_t i = 0; i < train.size(); ++i) {
      REQUIRE((by_set[i] == 0 || by_set[i] == 1));
      ++per_set[train[i]->set][static_cast<std::size_t>(by_set[i])];
      ++per_category[train[i]->category][static_cast<std::size_t>(by_set[i])];
      ++per_set_old[train[i]->set][static_cast<std::size_t>(by_category[i])];
    }
    REQUIRE(per_set.size() == 3);
    for (const auto& [set, n] : per_set) {
      CAPTURE(test_fold, set);
      CHECK(n[0] == 2);  // each inner fold holds half of every set's 4 training objects
      CHECK(n[1] == 2);
    }
    for (const auto& [category, n] : per_category) {
      CAPTURE(test_fold, category);
      if (n[0] + n[1] >= 2) CHECK(std::abs(n[0] - n[1]) <= 1);  // and both halves of a category
    }
    // The per-class rule (alternate within each category) on this pool left a
    // set out of an inner fold: the reason for the set strata.
    for (const auto& [set, n] : per_set_old) {
      if (n[0] == 0 || n[1] == 0) category_rule_missed_a_set = true;
    }
    // Deterministic: the same labels again.
    CHECK(afford::cli::inner_fold_labels(train, InnerStrata::set) == by_set);
  }
  CHECK(category_rule_missed_a_set);
}

TEST_CASE("e2e: the class-agnostic relation is chosen per split on training", "[e2e]") {
  using afford::cli::CellResult;
  using afford::cli::reproduce::Reproduction;
  // Only relations that vote on every object: no boundary semantics.
  CHECK(afford::cli::reproduce::agnostic_relations() == std::vector<std::string>{"U1", "U2"});
  Tiny& t = tiny();
  Reproduction run;
  run.config = t.config;
  run.objects["box"] = t.objects;
  // U1 predicts each candidate's outcome, U2 its opposite; split 0 (test fold
  // 0) chooses U2 by its inner score, split 1 U1.
  const auto cell = [&](const std::string& rel, double inner0, double inner1, bool right) {
    CellResult c;
    c.set = "all";
    c.relation = rel;
    c.sigma = 5;
    c.db_particles[0] = 100;
    c.db_particles[1] = 300;
    for (const auto& o : t.objects) {
      afford::ObjectPredictions p;
      p.name = "box/" + o.name;
      for (const auto& g : o.grasps) {
        p.evaluated.push_back(g.evaluation());
        p.predicted.emplace_back(right ? g.evaluation() : 1.0 - g.evaluation());
      }
      c.predictions.push_back(std::move(p));
    }
    afford::ObjectPredictions other;  // another set's object: not box's
    other.name = "round/sphere_0";
    other.predicted = {0.5};
    other.evaluated = {1.0};
    c.predictions.push_back(other);
    for (int fold = 0; fold < 2; ++fold) {
      afford::cli::SelectedParameters s;
      s.test_fold = fold;
      s.inner_avg1 = fold == 0 ? inner0 : inner1;
      s.inner_tau = 0.5;
      s.inner_rank_level = s.inner_pooled_level = fold == 0 ? 0.9 : 0.5;
      s.inner_gated_tau = s.inner_gated_rank_level = 0.0;
      c.selected.push_back(s);
    }
    return c;
  };
  const CellResult u1 = cell("U1", 0.3, 0.9, true);
  const CellResult u2 = cell("U2", 0.6, 0.5, false);
  const std::vector<CellResult> parts{afford::cli::reproduce::agnostic_part(u1, "box"),
                                      afford::cli::reproduce::agnostic_part(u2, "box")};
  CHECK(parts[0].predictions.size() == t.objects.size());  // round's object left out
  const auto row = afford::cli::reproduce::agnostic_row(run, "box", parts);
  CHECK(row.chosen == std::vector<std::string>{"U2", "U1"});
  CHECK(row.relation == "U2/U1");
  CHECK(row.sigma == 5);
  CHECK(row.rank == std::vector<double>{0.9, 0.5});
  CHECK(row.db_particles == Approx(0.5 * (100 + 300)));  // U2's fold-0 DB, U1's fold-1 DB
  // The row's ρ point, recomputed by hand: fold-0 objects from U2 at its
  // fold-0 ρ, fold-1 objects from U1 at its fold-1 ρ.
  std::vector<afford::ObjectPredictions> preds;
  std::vector<std::size_t> group;
  for (int fold = 0; fold < 2; ++fold) {
    const CellResult& chosen = fold == 0 ? parts[1] : parts[0];
    for (std::size_t k = 0; k < t.objects.size(); ++k) {
      if (t.objects[k].fold != fold) continue;
      preds.push_back(chosen.predictions[k]);
      group.push_back(static_cast<std::size_t>(fold));
    }
  }
  const auto expected =
      afford::grouped_rank_point(preds, group, {0.9, 0.5}, afford::RankScope::per_object);
  CHECK(row.rank_point.avg1 == Approx(expected.avg1));
  CHECK(row.rank_point.coverage == Approx(expected.coverage));
  // Every relation alone, at its own levels: U1 (right) is never below U2.
  REQUIRE(row.each.size() == 2);
  CHECK(row.each[0].relation == "U1");
  CHECK(row.each[1].relation == "U2");
  CHECK(row.each[0].inner_avg1 == std::vector<double>{0.3, 0.9});
  CHECK(row.each[0].rank_point.avg1 >= row.each[1].rank_point.avg1);
  CHECK(row.each[0].rank_point.avg1 >= row.rank_point.avg1);
}

TEST_CASE("e2e: no output may be an input: each overwrite is refused, the input intact",
          "[e2e][cli][reliability]") {
  namespace fs = std::filesystem;
  using afford::cli::usage_error;
  const fs::path root =
      fs::temp_directory_path() / ("afford_e2e_overwrite_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "d");
  const fs::path mug = root / "d" / "mug.obj";
  afford::write_obj(mug, afford::shapes::cylinder(0.04, 0.1));
  afford::write_obj(root / "d" / "box.obj", afford::shapes::box({0.05, 0.05, 0.05}));
  const auto read = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  };
  const std::string before = read(mug);
  const std::string d = (root / "d").string();
  const auto refused = [&](const std::function<int()>& run, const std::string& output) {
    try {
      run();
      FAIL("not refused: " + output);
    } catch (const usage_error& e) {  // exit status 2
      CHECK_THAT(e.what(), Catch::Contains(output) && Catch::Contains(mug.string()));
    }
    CHECK(read(mug) == before);
  };
  const std::vector<std::string> learn{"--meshes", d,   "--relation", "U2",
                                       "--sigma",  "5", "--no-cache", "--quiet"};
  // The three of the report: learn's DB, learn's particle dump, simulate's CSV.
  auto a = learn;
  a.insert(a.end(), {"--db", mug.string()});
  refused([&] { return afford::cli::cmd_learn(a); }, mug.string());
  auto b = learn;
  b.insert(b.end(), {"--db", (root / "x.afdb").string(), "--dump-particles", mug.string()});
  refused([&] { return afford::cli::cmd_learn(b); }, mug.string());
  refused(
      [&] {
        return afford::cli::cmd_simulate({"--meshes", d, "--out", mug.string(), "--no-cache"});
      },
      mug.string());
  // The same file by another name: a relative path, a symbolic link, a hard link.
  fs::create_symlink(mug, root / "link.obj");
  refused(
      [&] {
        return afford::cli::cmd_simulate(
            {"--meshes", d, "--out", (root / "link.obj").string(), "--no-cache"});
      },
      "link.obj");
  fs::create_hard_link(mug, root / "hard.obj");
  refused(
      [&] {
        return afford::cli::cmd_learn({"--meshes", d, "--relation", "U2", "--sigma", "5", "--db",
                                       (root / "hard.obj").string(), "--no-cache"});
      },
      "hard.obj");
  const fs::path back = fs::current_path();
  fs::current_path(root);
  try {
    refused(
        [&] {
          return afford::cli::cmd_simulate(
              {"--mesh", mug.string(), "--out", "d/./mug.obj", "--no-cache"});
        },
        "d/./mug.obj");
  } catch (...) {
    fs::current_path(back);
    throw;
  }
  fs::current_path(back);
  // predict, sense and evaluate (an output inside its folder naming the DB).
  refused(
      [&] {
        return afford::cli::cmd_predict({"--db", (root / "x.afdb").string(), "--mesh", mug.string(),
                                         "--out", (root / "p.ply").string(), "--csv",
                                         mug.string()});
      },
      mug.string());
  refused(
      [&] {
        return afford::cli::cmd_sense({"--mesh", mug.string(), "--out", mug.string()});
      },
      mug.string());
  fs::create_directories(root / "eval");
  fs::copy_file(mug, root / "eval" / "summary.csv");
  try {
    afford::cli::cmd_evaluate({"--db", (root / "eval" / "summary.csv").string(), "--meshes", d,
                               "--out", (root / "eval").string(), "--no-cache"});
    FAIL("evaluate wrote over its database");
  } catch (const usage_error& e) {
    CHECK_THAT(e.what(), Catch::Contains("summary.csv' is the input"));
  }
  CHECK(read(root / "eval" / "summary.csv") == before);
  fs::remove_all(root);
}

TEST_CASE("e2e: repeated flags, empty paths and flags that do nothing are refused before work",
          "[e2e][cli]") {
  namespace fs = std::filesystem;
  using afford::cli::usage_error;
  const fs::path root =
      fs::temp_directory_path() / ("afford_e2e_flags_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  const std::string csv = (root / "s.csv").string();
  CHECK_THROWS_WITH(afford::cli::cmd_learn({"--set", "box", "--set", "open", "--relation", "U2",
                                            "--sigma", "5", "--db", (root / "x.afdb").string()}),
                    Catch::Contains("--set is given twice"));
  CHECK_THROWS_AS(afford::cli::cmd_simulate({"--set", "box", "--out", ""}), usage_error);
  CHECK_THROWS_WITH(afford::cli::cmd_simulate({"--set", "box", "--out=", "--no-cache"}),
                    Catch::Contains("--out needs a value, got an empty one"));
  CHECK_THROWS_AS(afford::cli::cmd_reproduce({"--quick", "--out", ""}), usage_error);
  CHECK_THROWS_AS(afford::cli::cmd_evaluate({"--db", "", "--meshes", root.string(), "--out", csv}),
                  usage_error);
  CHECK_THROWS_WITH(afford::cli::cmd_sense({"--object", "box:0", "--out", csv, "--threads", "2"}),
                    Catch::Contains("--threads does not apply"));
  CHECK_THROWS_WITH(afford::cli::cmd_features(
                        {"--cloud", csv, "--sigma", "5", "--out", csv + "2", "--seed", "2"}),
                    Catch::Contains("--seed does not apply: feature extraction is not random"));
  CHECK_FALSE(fs::exists(csv));
  // sense checks its outputs before the work too.
  CHECK_THROWS_WITH(
      afford::cli::cmd_sense({"--object", "box:0", "--out", (root / "missing" / "c.ply").string()}),
      Catch::Contains("does not exist"));
  // Output folders are made as mkdir -p makes them, relative ones too (the
  // README's results/quick and eval/ on a clean clone).
  const fs::path back = fs::current_path();
  fs::current_path(root);
  int rc = -1;
  try {
    rc = afford::cli::cmd_objects({"--set", "box", "--out", "results/quick/objects/"});
  } catch (...) {
    fs::current_path(back);
    throw;
  }
  fs::current_path(back);
  CHECK(rc == 0);
  CHECK(fs::exists(root / "results" / "quick" / "objects" / "manifest.csv"));
  fs::remove_all(root);
}

TEST_CASE("e2e: messages a newcomer meets say what is true", "[e2e][cli]") {
  namespace fs = std::filesystem;
  // The --scale suggested is the one that makes the mesh hand-sized: a mesh
  // in metres given --scale 0.001 is told --scale 1, not --scale 0.001.
  CHECK(afford::cli::suggested_scale(80.0, 1.0) == Approx(0.001));
  CHECK(afford::cli::suggested_scale(0.0002, 0.001) == Approx(1.0));
  CHECK(afford::cli::suggested_scale(8.0, 1.0) == Approx(0.01));
  CHECK(afford::cli::suggested_scale(0.15, 1.0) == Approx(1.0));
  const fs::path root = fs::temp_directory_path() / ("afford_e2e_msgs_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "open");
  afford::write_obj(root / "m.obj", afford::shapes::box({0.2, 0.1, 0.1}));
  const std::string warned =
      captured_stderr([&] { (void)afford::cli::load_user_mesh(root / "m.obj", 0.001); });
  CHECK_THAT(warned, Catch::Contains("m.obj is 0.0002 m across (after --scale 0.001)") &&
                         Catch::Contains("--scale 1 makes it 0.2 m across"));
  // predict and evaluate warn when sigma or the class differs from the DB's record.
  afford::cli::DatabaseRun run;
  run.record.granularity = 5;
  run.record.training_objects = "set=box objects=8 support_level=0";
  run.sigma = 5;
  CHECK(afford::cli::unlike_training("evaluate", run, "box").empty());
  CHECK(afford::cli::unlike_training("evaluate", run, "test").empty());  // a folder's name
  run.sigma = 15;
  auto lines = afford::cli::unlike_training("predict", run, "box");
  REQUIRE(lines.size() == 1);
  CHECK_THAT(lines[0], Catch::Contains("--sigma 15 differs from the sigma 5"));
  run.sigma = 5;
  lines = afford::cli::unlike_training("evaluate", run, "open");
  REQUIRE(lines.size() == 1);
  CHECK_THAT(lines[0], Catch::Contains("learned on box objects, these meshes are open objects"));
  run.record.training_objects = "set=all objects=51";
  CHECK(afford::cli::unlike_training("evaluate", run, "open").empty());
  CHECK(afford::cli::database_class(run.record) == "all");
  // REPORT.md's margin sentence uses the run's real object count.
  afford::cli::reproduce::Reproduction rep;
  rep.matrix.sets = {"box", "round"};
  rep.objects["box"].resize(4);
  rep.objects["round"].resize(4);
  CHECK(afford::cli::reproduce::one_object_text(rep) ==
        "; with 4 objects per set one object moves Avg-1 by 0.250");
  rep.objects["round"].resize(8);
  CHECK(afford::cli::reproduce::one_object_text(rep) ==
        "; with 4 to 8 objects per set one object moves Avg-1 by up to 0.250");
  fs::remove_all(root);
}

TEST_CASE("e2e: docs/cli.md covers every subcommand and every flag of its help",
          "[e2e][cli][docs]") {
  namespace fs = std::filesystem;
  const fs::path doc =
      fs::path(AFFORD_TEST_DATA_DIR).parent_path().parent_path() / "docs" / "cli.md";
  std::ifstream in(doc);
  REQUIRE(in);
  std::stringstream text;
  text << in.rdbuf();
  const std::string md = text.str();
  const auto section = [&](const std::string& name) {
    const std::size_t a = md.find("\n## " + name + "\n");
    if (a == std::string::npos) return std::string();
    const std::size_t b = md.find("\n## ", a + 4);
    return md.substr(a, b == std::string::npos ? std::string::npos : b - a);
  };
  const std::string conventions = section("Conventions (every command)");
  REQUIRE_FALSE(conventions.empty());
  const std::vector<std::pair<std::string, const char*>> helps{
      {"objects", afford::cli::detail_objects::help_text},
      {"sense", afford::cli::detail_sense::help_text},
      {"features", afford::cli::detail_features::help_text},
      {"simulate", afford::cli::detail_simulate::help_text},
      {"learn", afford::cli::detail_learn::help_text},
      {"neighbourhood", afford::cli::detail_neighbourhood::help_text},
      {"predict", afford::cli::detail_predict::help_text},
      {"evaluate", afford::cli::detail_evaluate::help_text},
      {"reproduce", afford::cli::reproduce::help_text}};
  for (const auto& [name, help] : helps) {
    INFO("afford " << name);
    const std::string s = section(name);
    CHECK_FALSE(s.empty());
    const std::string h = help;
    // No citation of a design document the repository lacks.
    CHECK(h.find(std::string("DESIGN") + ".md") == std::string::npos);
    for (std::size_t at = h.find("--"); at != std::string::npos; at = h.find("--", at + 2)) {
      std::size_t end = at + 2;
      while (end < h.size() && (std::islower(static_cast<unsigned char>(h[end])) || h[end] == '-'))
        ++end;
      const std::string flag = h.substr(at, end - at);
      if (flag.size() < 4 || flag == "--help") continue;
      INFO(flag);
      CHECK((s.find(flag) != std::string::npos || conventions.find(flag) != std::string::npos));
    }
  }
}
