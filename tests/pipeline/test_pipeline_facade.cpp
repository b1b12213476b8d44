// SPDX-License-Identifier: MIT
// The pipeline facade (include/afford/pipeline/) driven directly: Pipeline,
// learn_database and predict_grasps with a sensor and a simulator written
// for the test (no ODE, no assimp) on two built-in boxes and one novel one.
// Shows learning -> database -> prediction, the cache's hits and misses,
// and that the one-call results equal the stages composed one by one.
#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "afford/evaluation/rank_selection.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/learning/two_stage.hpp"
#include "afford/perception/boundary.hpp"
#include "afford/perception/relations.hpp"
#include "afford/pipeline/cache.hpp"
#include "afford/pipeline/object.hpp"
#include "afford/pipeline/one_call.hpp"
#include "afford/pipeline/pipeline.hpp"
#include "afford/prediction/voting.hpp"
#include "afford/simulation/described_simulator.hpp"
#include "pipeline_fixture.hpp"

namespace facade_other {
/// The same rule without a description (no describe_simulator() in this
/// namespace, and no base class that would bring one by ADL): a
/// GraspSimulator that is never cached.
struct UndescribedSimulator {
  using object_type = facade_test::PoseRuleSimulator::object_type;
  facade_test::PoseRuleSimulator rule;
  [[nodiscard]] object_type prepare(const afford::TriangleMesh& mesh) const {
    return rule.prepare(mesh);
  }
  afford::GraspResult evaluate(const object_type& box, const afford::Grasp& g) {
    return rule.evaluate(box, g);
  }
};
}  // namespace facade_other

namespace facade_test {

template <class Cache = afford::NoCache>
using TestPipeline = afford::Pipeline<SampleSensor, PoseRuleSimulator, Cache>;

/// Candidate frames per object: 6 frames x 2 templates x 32 rotations.
inline constexpr std::size_t frames = 6;
inline constexpr std::size_t candidates_per_object = frames * 2 * 32;

/// The small scale of every test here: 6 candidate frames, 600 order-2
/// pairs, 4000 particles per training object, 2 threads.
inline afford::PipelineOptions small_options() {
  afford::PipelineOptions o;
  o.candidate_frames = frames;
  o.relations.max_pairs = 600;
  o.threads = 2;
  return o;
}

inline afford::LearnOptions small_learn() {
  afford::LearnOptions l;
  l.particles_per_object = 4000;
  l.voting_particles = 16;
  return l;
}

/// The scene: two training boxes (one per fold) and a novel third box.
struct Scene {
  std::vector<afford::PipelineObject> training;
  afford::PipelineObject novel;
};
inline Scene make_scene() {
  Scene s;
  s.training = afford::builtin_objects(afford::ObjectSet::box, 3, 1);
  s.novel = std::move(s.training.back());
  s.training.pop_back();
  return s;
}

inline std::vector<afford::PipelineObject*> pointers(std::vector<afford::PipelineObject>& v) {
  std::vector<afford::PipelineObject*> p;
  for (auto& o : v) p.push_back(&o);
  return p;
}

/// Field-by-field equality of two particle sets.
inline bool same_particles(const std::vector<afford::Particle<afford::U2, afford::Grasp>>& a,
                           const std::vector<afford::Particle<afford::U2, afford::Grasp>>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].parameters != b[i].parameters || a[i].position != b[i].position ||
        a[i].rotation.coeffs() != b[i].rotation.coeffs() || a[i].kind != b[i].kind ||
        a[i].evaluation != b[i].evaluation || a[i].relation_index != b[i].relation_index ||
        a[i].action_index != b[i].action_index || a[i].object != b[i].object) {
      return false;
    }
  }
  return true;
}

inline bool same_predictions(const std::vector<afford::CandidatePrediction>& a,
                             const std::vector<afford::CandidatePrediction>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].probability != b[i].probability || a[i].particles != b[i].particles ||
        a[i].votes != b[i].votes || a[i].mean_support != b[i].mean_support) {
      return false;
    }
  }
  return true;
}

}  // namespace facade_test

using facade_test::PoseRuleSimulator;
using facade_test::SampleSensor;

static_assert(afford::DepthSensor<SampleSensor>);
static_assert(afford::GraspSimulator<PoseRuleSimulator>);
static_assert(afford::DescribedSimulator<PoseRuleSimulator>);
static_assert(afford::GraspSimulator<facade_other::UndescribedSimulator>);
static_assert(!afford::DescribedSimulator<facade_other::UndescribedSimulator>,
              "a simulator without describe_simulator() is not described");
static_assert(!afford::DescribedSimulator<int>, "a described simulator is a simulator first");

TEST_CASE("Facade: learn_database -> database -> predict_grasps on a tiny scene", "[pipeline]") {
  facade_test::TestPipeline<> pipeline(SampleSensor{}, PoseRuleSimulator{}, afford::NoCache{},
                                       facade_test::small_options());
  facade_test::Scene scene = facade_test::make_scene();
  const afford::LearnOptions learn = facade_test::small_learn();

  const auto model = afford::learn_database<afford::U2>(pipeline, scene.training, 5, learn);
  // The simulated labels carry both outcomes, so the database has something to learn.
  std::size_t successes = 0, grasps = 0;
  for (const auto& o : scene.training) {
    CHECK(o.grasps.size() == facade_test::candidates_per_object);
    for (const auto& g : o.grasps) successes += g.outcome == afford::GraspOutcome::success;
    grasps += o.grasps.size();
  }
  CHECK(successes > 0);
  CHECK(successes < grasps);
  CHECK(model.training_objects == 2);
  CHECK(model.stage1_particles > 0);
  CHECK(model.db.size() > 0);
  CHECK_FALSE(model.from_cache);
  // The database records how it was learned, and survives its file format.
  CHECK(model.db.record().granularity == 5);
  CHECK(model.db.record().voting_particles == 16);
  CHECK(model.db.record().training_objects.find("2 objects: box/") == 0);
  const auto reloaded =
      afford::ActionPerceptionDB<afford::U2, afford::Grasp>::from_bytes(model.db.to_bytes());
  CHECK(reloaded.to_bytes() == model.db.to_bytes());
  CHECK(reloaded.record() == model.db.record());

  // Prediction on the novel box: one prediction per (unsimulated) candidate.
  const auto predictions =
      afford::predict_grasps<afford::U2>(pipeline, reloaded, scene.novel, 5, learn);
  REQUIRE(predictions.size() == scene.novel.grasps.size());
  CHECK(predictions.size() == facade_test::candidates_per_object);
  std::size_t voted = 0;
  for (std::size_t i = 0; i < predictions.size(); ++i) {
    CHECK(scene.novel.grasps[i].outcome == afford::GraspOutcome::unevaluated);
    if (!predictions[i].probability) continue;
    ++voted;
    CHECK(*predictions[i].probability >= 0.0);
    CHECK(*predictions[i].probability <= 1.0);
    CHECK(predictions[i].votes >= 1);
  }
  CHECK(voted > 0);
  // The labels reach the predictions: simulated afterwards, the novel box's
  // top quarter of candidates by P (a level fixed here, not read off the
  // result) succeeds more often than its candidates at random.
  std::vector<afford::Grasp> truth = scene.novel.grasps;
  pipeline.simulate(scene.novel.mesh, truth, 1);
  afford::ObjectPredictions scored;
  scored.name = scene.novel.name;
  scored.predicted = afford::predicted_probabilities(predictions);
  for (const auto& g : truth) scored.evaluated.push_back(g.evaluation());
  const double random = afford::random_chance(scored);
  const afford::CurvePoint best_quarter =
      afford::rank_point({scored}, 0.75, afford::RankScope::per_object);
  CHECK(random > 0.0);
  CHECK(best_quarter.avg1 > 1.5 * random);  // measured: 0.125 against 0.057
}

TEST_CASE("Facade: a DirectoryCache hits on a second run and misses when a parameter changes",
          "[pipeline]") {
  const facade_test::TempDir dir("afford_test_facade_cache");
  const afford::LearnOptions learn = facade_test::small_learn();
  struct Run {
    std::size_t calls = 0;           // evaluate() calls: 0 when every outcome was cached
    std::size_t cached_objects = 0;  // objects whose outcomes came from the cache
    bool db_from_cache = false;
    std::string db;
  };
  const auto run = [&](const PoseRuleSimulator& sim, const afford::LearnOptions& l) {
    facade_test::TestPipeline<afford::DirectoryCache> p(
        SampleSensor{}, sim, afford::DirectoryCache{dir.path, {}}, facade_test::small_options());
    facade_test::Scene scene = facade_test::make_scene();
    sim.calls->store(0);
    const auto model = afford::learn_database<afford::U2>(p, scene.training, 5, l);
    Run r;
    r.calls = sim.calls->load();
    for (const auto& o : scene.training) r.cached_objects += o.grasps_from_cache ? 1 : 0;
    r.db_from_cache = model.from_cache;
    r.db = model.db.to_bytes();
    return r;
  };

  const PoseRuleSimulator sim;
  const Run first = run(sim, learn);
  CHECK(first.calls ==
        2 * facade_test::candidates_per_object);  // every candidate of both objects simulated
  CHECK(first.cached_objects == 0);
  CHECK_FALSE(first.db_from_cache);

  const Run second = run(sim, learn);  // a fresh pipeline on the same cache
  CHECK(second.calls == 0);
  CHECK(second.cached_objects == 2);
  CHECK(second.db_from_cache);
  CHECK(second.db == first.db);

  // Another simulator parameter: its outcomes are not the cached ones.
  PoseRuleSimulator stricter;
  stricter.max_tilt_sin = 0.2;
  const Run third = run(stricter, learn);
  CHECK(third.calls == 2 * facade_test::candidates_per_object);
  CHECK(third.cached_objects == 0);
  CHECK_FALSE(third.db_from_cache);  // other outcomes, other particles
  CHECK(third.db != first.db);

  // Another learning parameter: the outcomes hit, the database misses.
  afford::LearnOptions other = learn;
  other.multiplier = 2.5;
  const Run fourth = run(sim, other);
  CHECK(fourth.calls == 0);
  CHECK(fourth.cached_objects == 2);
  CHECK_FALSE(fourth.db_from_cache);
  CHECK(fourth.db != first.db);
  // ... and that database is now cached too.
  CHECK(run(sim, other).db_from_cache);

  // A simulator that cannot name its parameters is never cached.
  facade_test::TestPipeline<afford::DirectoryCache> undescribed(
      SampleSensor{}, PoseRuleSimulator{}, afford::DirectoryCache{dir.path, {}},
      facade_test::small_options());
  afford::Pipeline<SampleSensor, facade_other::UndescribedSimulator, afford::DirectoryCache> plain;
  plain.cache = afford::DirectoryCache{dir.path, {}};
  plain.options = facade_test::small_options();
  facade_test::Scene scene = facade_test::make_scene();
  CHECK_FALSE(plain.grasp_key(scene.training[0].mesh, {}).has_value());
  CHECK(undescribed.grasp_key(scene.training[0].mesh, {}).has_value());
  plain.simulator.rule.calls->store(0);
  plain.prepare(scene.training);
  CHECK(plain.simulator.rule.calls->load() == 2 * facade_test::candidates_per_object);
}

TEST_CASE("Facade: the one-call results equal the stages composed one by one", "[pipeline]") {
  facade_test::TestPipeline<> pipeline(SampleSensor{}, PoseRuleSimulator{}, afford::NoCache{},
                                       facade_test::small_options());
  const afford::LearnOptions learn = facade_test::small_learn();
  constexpr std::size_t sigma = 5;

  // The facade.
  facade_test::Scene facade = facade_test::make_scene();
  const auto model = afford::learn_database<afford::U2>(pipeline, facade.training, sigma, learn);
  const auto predictions =
      afford::predict_grasps<afford::U2>(pipeline, model.db, facade.novel, sigma, learn);

  // The stages, one call each.
  facade_test::Scene staged = facade_test::make_scene();
  for (auto& o : staged.training) {
    pipeline.sense_and_extract(o);
    // Perception as the free functions give it, from the sensed cloud.
    afford::SubFeatureParams sp = pipeline.options.perception.subfeatures;
    afford::SubFeatureSet features = afford::extract_subfeatures(o.cloud, sp);
    afford::detect_boundaries(features, pipeline.options.perception.boundary);
    REQUIRE(features.size() == o.subfeatures.size());
    for (std::size_t i = 0; i < features.size(); ++i) {
      CHECK(features.features[i].position == o.subfeatures.features[i].position);
      CHECK(features.features[i].normal == o.subfeatures.features[i].normal);
      CHECK(features.features[i].boundary == o.subfeatures.features[i].boundary);
    }
    std::vector<afford::Grasp> candidates = pipeline.candidates(o);
    std::vector<afford::Grasp> simulated = candidates;
    afford::evaluate_in_place(pipeline.simulator, pipeline.simulator.prepare(o.mesh),
                              std::span<afford::Grasp>(simulated), 1);
    CHECK_FALSE(pipeline.simulate(o.mesh, candidates, 1));  // NoCache: simulated
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      CHECK(candidates[i].outcome == simulated[i].outcome);
    }
    o.keep_simulated(candidates, false);
  }
  const std::vector<afford::PipelineObject*> staged_training =
      facade_test::pointers(staged.training);
  const auto particles = pipeline.training_particles<afford::U2>(staged_training, sigma, learn);
  const std::vector<afford::PipelineObject*> facade_training =
      facade_test::pointers(facade.training);
  const auto facade_particles =
      pipeline.training_particles<afford::U2>(facade_training, sigma, learn);
  REQUIRE(particles.size() == 2);
  for (std::size_t j = 0; j < particles.size(); ++j) {
    CHECK(facade_test::same_particles(particles[j], facade_particles[j]));  // same particles
  }
  // Learning: the pipeline's stage and the two-stage analysis called directly.
  auto learned = pipeline.learn_from_particles<afford::U2>(particles, learn);
  afford::Manual policy;
  policy.multiplier = learn.multiplier;
  auto direct =
      afford::two_stage_analysis<afford::U2, afford::Grasp>(
          std::span<const std::vector<afford::Particle<afford::U2, afford::Grasp>>>(particles),
          policy, pipeline.two_stage_options(learn))
          .database;
  std::string names = "2 objects:";
  for (const auto* o : staged_training) names += " " + o->set + "/" + o->name;
  learned.db.set_record(afford::learning_record(sigma, learn, names));
  direct.set_record(afford::learning_record(sigma, learn, names));
  CHECK(learned.db.to_bytes() == model.db.to_bytes());  // same DB bytes
  CHECK(direct.to_bytes() == model.db.to_bytes());

  // Prediction: the novel object's stages, then Alg. 3 called directly.
  pipeline.sense_and_extract(staged.novel);
  staged.novel.grasps = pipeline.candidates(staged.novel);
  const std::vector<afford::U2> relations = pipeline.relations<afford::U2>(staged.novel, sigma);
  const afford::DatabaseVoter<afford::U2> voter(direct, learn.database_probability);
  const auto voted =
      afford::vote<afford::U2, afford::Grasp>(voter, std::span<const afford::U2>(relations),
                                              std::span<const afford::Grasp>(staged.novel.grasps),
                                              pipeline.voting_params(staged.novel, learn, 2));
  CHECK(facade_test::same_predictions(voted, predictions));  // same predictions
  std::vector<afford::CandidatePrediction> via_stage;
  pipeline.predict<afford::U2>(voter, staged.novel, sigma, learn, 1, &via_stage);
  CHECK(facade_test::same_predictions(via_stage, predictions));  // for any thread count
}

namespace facade_test {
/// PoseRuleSimulator that names the hand it executes (as the ODE
/// simulator's params().hand does), so the pipeline can check it.
struct HandedSimulator {
  struct Params {
    afford::Hand hand = afford::Hand::parallel;
  };
  using object_type = PoseRuleSimulator::object_type;
  PoseRuleSimulator rule;
  Params p;
  [[nodiscard]] const Params& params() const { return p; }
  [[nodiscard]] object_type prepare(const afford::TriangleMesh& mesh) const {
    return rule.prepare(mesh);
  }
  afford::GraspResult evaluate(const object_type& box, const afford::Grasp& g) {
    return rule.evaluate(box, g);
  }
};
inline std::string describe_simulator(const HandedSimulator& s) {
  return describe_simulator(s.rule);
}
}  // namespace facade_test

TEST_CASE("Facade: the hand is recorded in the database and keys the cache only when not parallel",
          "[pipeline][hand]") {
  const facade_test::TempDir dir("afford_test_facade_hand");
  const afford::LearnOptions learn = facade_test::small_learn();
  const PoseRuleSimulator sim;
  const auto pipeline = [&](afford::Hand hand) {
    return facade_test::TestPipeline<afford::DirectoryCache>(SampleSensor{}, sim,
                                                             afford::DirectoryCache{dir.path, {}},
                                                             facade_test::small_options(), hand);
  };

  // The parallel jaw adds nothing to a key: the grasp key is the recipe of
  // every pipeline before the hand was a field.
  const auto parallel = pipeline(afford::Hand::parallel);
  CHECK(parallel.hand == afford::Hand::parallel);
  CHECK(facade_test::TestPipeline<>{}.hand == afford::Hand::parallel);  // the default
  afford::Fnv1a none;
  parallel.hash_hand(none);
  CHECK(none.value() == afford::Fnv1a().value());
  facade_test::Scene scene = facade_test::make_scene();
  auto& object = scene.training[0];
  parallel.sense_and_extract(object);
  const std::vector<afford::Grasp> grasps = parallel.candidates(object);
  afford::Fnv1a recipe;
  recipe.str("grasps-v2").str(describe_simulator(sim));
  afford::detail::pipeline::hash_mesh(recipe, object.mesh);
  afford::detail::pipeline::hash_grasps(recipe, grasps);
  CHECK(parallel.grasp_key(object.mesh, grasps) == recipe.value());
  // Another hand: another key for the same mesh and grasps.
  const auto sdh2 = pipeline(afford::Hand::sdh2);
  CHECK(sdh2.grasp_key(object.mesh, grasps) != recipe.value());

  // Learning: the record names the hand, and neither the outcomes nor the
  // database of one hand are served to the other.
  sim.calls->store(0);
  facade_test::Scene a = facade_test::make_scene();
  const auto jaw = afford::learn_database<afford::U2>(parallel, a.training, 5, learn);
  CHECK(jaw.db.record().hand == "parallel");
  CHECK(afford::learned_for(jaw.db.record(), afford::Hand::parallel));
  CHECK_FALSE(afford::learned_for(jaw.db.record(), afford::Hand::sdh2));
  facade_test::Scene b = facade_test::make_scene();
  sim.calls->store(0);
  const auto hand = afford::learn_database<afford::U2>(sdh2, b.training, 5, learn);
  CHECK(sim.calls->load() == 2 * facade_test::candidates_per_object);  // no outcome from the cache
  CHECK_FALSE(hand.from_cache);
  CHECK(hand.db.record().hand == "sdh2");
  facade_test::Scene c = facade_test::make_scene();
  CHECK(afford::learn_database<afford::U2>(sdh2, c.training, 5, learn).from_cache);  // its own

  // A database of another hand is refused, naming both hands.
  CHECK_NOTHROW(afford::require_learned_for(jaw.db.record(), afford::Hand::parallel, "jaw.afdb"));
  try {
    afford::require_learned_for(hand.db.record(), afford::Hand::parallel, "hand.afdb");
    FAIL("a database of another hand was accepted");
  } catch (const afford::invalid_argument& e) {
    const std::string what = e.what();
    CHECK(what.find("hand.afdb") != std::string::npos);
    CHECK(what.find("'sdh2'") != std::string::npos);
    CHECK(what.find("'parallel'") != std::string::npos);
  }

  // A simulator that names its hand must execute the pipeline's.
  afford::Pipeline<SampleSensor, facade_test::HandedSimulator> handed;
  handed.options = facade_test::small_options();
  handed.hand = afford::Hand::sdh2;
  facade_test::Scene d = facade_test::make_scene();
  handed.sense_and_extract(d.training[0]);
  std::vector<afford::Grasp> some = handed.candidates(d.training[0]);
  some.resize(4);
  CHECK_THROWS_AS(handed.simulate(d.training[0].mesh, some, 1), afford::invalid_argument);
  handed.simulator.p.hand = afford::Hand::sdh2;
  CHECK_NOTHROW(handed.simulate(d.training[0].mesh, some, 1));
}
