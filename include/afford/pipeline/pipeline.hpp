// SPDX-License-Identifier: MIT
/// @file
/// The pipeline facade: the library's whole job composed from its stages,
/// generic over the sensor, the simulator and the cache (docs/architecture.md §1, §11):
///
///   mesh → sensed cloud (DepthSensor) → sub-features with boundaries →
///   surflings at σ → relations of type R;
///   σ = 3 surflings → candidate grasps (test and training frames:
///   docs/architecture.md §5.2) →
///   simulated outcomes (GraspSimulator, cached through a PipelineCache);
///   relations × training grasps → particles (Alg. 1) → two-stage analysis (§4.2.2) →
///   ActionPerceptionDB;
///   novel object → voting (Alg. 3) or direct proposition (§4.3.1).
///
/// Every stage is a member function of Pipeline, and every stage's
/// parameters are public members, so a user can call one stage, tune one, or
/// swap the sensor, simulator or cache type (small_gicp's Registration is the
/// model). learn_database() and predict_grasps() (pipeline/one_call.hpp) do
/// the whole job in one call.
///
/// Determinism: every random choice draws from a stream keyed by (seed,
/// object key, stage), never from the thread count, so results are the same
/// for any `threads`.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "afford/action/candidates.hpp"
#include "afford/action/grasp.hpp"
#include "afford/action/hand.hpp"
#include "afford/core/error.hpp"
#include "afford/core/hash.hpp"
#include "afford/core/parallel.hpp"
#include "afford/core/random.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/learning/combine.hpp"
#include "afford/learning/database.hpp"
#include "afford/learning/particle.hpp"
#include "afford/learning/thresholds.hpp"
#include "afford/learning/two_stage.hpp"
#include "afford/perception/pair_sampling.hpp"
#include "afford/perception/relations.hpp"
#include "afford/perception/subfeatures.hpp"
#include "afford/perception/surflings.hpp"
#include "afford/pipeline/cache.hpp"
#include "afford/pipeline/candidate_frames.hpp"
#include "afford/pipeline/detail/cache_bytes.hpp"
#include "afford/pipeline/object.hpp"
#include "afford/pipeline/options.hpp"
#include "afford/pipeline/stage_times.hpp"
#include "afford/prediction/direct.hpp"
#include "afford/prediction/voting.hpp"
#include "afford/simulation/depth_sensor.hpp"
#include "afford/simulation/described_simulator.hpp"
#include "afford/simulation/grasp_simulator.hpp"

namespace afford {

// --------------------------------------------------------------- results --

/// A learned ActionPerceptionDB with what reports need about how it was made.
template <FeatureRelation R>
struct LearnedModel {
  ActionPerceptionDB<R, Grasp> db;  ///< stage-2 particles with {s, P} and the thresholds
  /// Stage-1 thresholds: the mean over objects (ThresholdScope::per_stage), or
  /// the one pooled vector both stages use (ThresholdScope::global).
  threshold_vector<R> stage1_thresholds = threshold_vector<R>::Zero();
  std::size_t stage1_particles = 0;  ///< particles before the support filter
  std::size_t training_objects = 0;
  bool from_cache = false;
};

/// Result of the direct proposition on one object.
struct DirectOutcome {
  std::size_t proposals = 0;  ///< grasps proposed (and simulated)
  double success = 0.0;       ///< mean E of those with a verdict (0 when none)
  std::size_t evaluated = 0;  ///< proposals with a verdict
};

/// A database as voting sees it (models BatchVotingDatabase): P_k = mean E of
/// the DB neighbours (Alg. 3, line 6) or, with database_probability, the
/// mean of their learned P. Holds a pointer: the database must outlive it.
template <FeatureRelation R>
class DatabaseVoter {
 public:
  DatabaseVoter(const ActionPerceptionDB<R, Grasp>& db, bool database_probability)
      : db_(&db), value_(database_probability ? QueryValue::probability : QueryValue::evaluation) {}
  [[nodiscard]] Neighbourhood query(const Particle<R, Grasp>& q) const {
    return db_->query(q, value_);
  }
  [[nodiscard]] std::vector<Neighbourhood> query_batch(std::span<const Particle<R, Grasp>> q,
                                                       unsigned threads) const {
    return db_->query_batch(q, threads, value_);
  }

 private:
  const ActionPerceptionDB<R, Grasp>* db_;
  QueryValue value_;
};

/// @p predictions of @p object's candidates next to their simulated outcomes.
inline ObjectPredictions object_predictions(const PipelineObject& object,
                                            const std::vector<CandidatePrediction>& predictions) {
  ObjectPredictions o;
  o.name = object.name;
  o.predicted = predicted_probabilities(predictions);
  o.evaluated.reserve(object.grasps.size());
  for (const auto& g : object.grasps) o.evaluated.push_back(g.evaluation());
  return o;
}

namespace detail::pipeline {

/// The one lock of a pipeline's progress reports (prepare()'s per object,
/// simulate()'s per grasp), so the callback runs one call at a time.
inline std::mutex& progress_mutex() {
  static std::mutex m;
  return m;
}

/// @p S that reports each grasp it finishes as {"grasps", done, total,
/// item} (simulate() with a progress callback); its verdicts are S's.
template <GraspSimulator S>
struct ReportingSimulator {
  using object_type = typename S::object_type;
  S simulator;
  const std::function<void(const PipelineProgress&)>* progress = nullptr;
  std::atomic<std::size_t>* done = nullptr;
  std::size_t total = 0;
  std::string_view item;

  object_type prepare(const TriangleMesh& mesh) const { return simulator.prepare(mesh); }
  GraspResult evaluate(const object_type& object, const Grasp& grasp) {
    GraspResult result = simulator.evaluate(object, grasp);
    const std::size_t d = done->fetch_add(1) + 1;
    const std::lock_guard<std::mutex> lock(progress_mutex());
    (*progress)({"grasps", d, total, item});
    return result;
  }
};

}  // namespace detail::pipeline

// -------------------------------------------------------------- pipeline --

/// The pipeline: sensing, features, candidates, simulation, particles,
/// learning and prediction, each a member function, each configured by a
/// public member.
///
/// @tparam Sensor a DepthSensor (e.g. examples/scene's DepthCameraRig)
/// @tparam Simulator a GraspSimulator (e.g. examples/ode's OdeGraspSimulator);
///         its outcomes are cached only when it is a DescribedSimulator
/// @tparam Cache a PipelineCache (NoCache by default; DirectoryCache keeps files)
///
/// Thread-safety: the member functions are const and may run in parallel
/// on different objects; one PipelineObject is worked on by one thread.
///
/// Example:
/// @code
///   afford::Pipeline<afford::scene::DepthCameraRig, afford::ode::OdeGraspSimulator> p(
///       afford::scene::make_fig16_rig(), afford::ode::OdeGraspSimulator{});
///   auto objects = afford::builtin_objects(afford::ObjectSet::box, 4, 1);
///   p.prepare(objects);                                  // sense, features, simulate
///   std::vector<afford::PipelineObject*> training;
///   for (auto& o : objects) training.push_back(&o);
///   auto model = p.learn<afford::U2>(training, /*sigma=*/5, {});
/// @endcode
template <DepthSensor Sensor, GraspSimulator Simulator, PipelineCache Cache = NoCache>
struct Pipeline {
  Sensor sensor;              ///< sees each object (docs/architecture.md §4.1)
  Simulator simulator;        ///< judges each candidate grasp (§8)
  Cache cache{};              ///< keeps grasp outcomes and databases between runs
  PipelineOptions options{};  ///< perception, candidates, relations, seed, threads
  /// The hand that executes the candidates (action/hand.hpp): recorded in
  /// every database learn() makes and part of every cache key. The parallel
  /// jaw adds nothing to a key, so its keys are those of pipelines before
  /// the hand was a field. A simulator with params().hand must execute
  /// this hand (simulate() checks).
  Hand hand = Hand::parallel;
  StageTimes* times = nullptr;  ///< where stage wall times go (optional)
  /// Called after each object of prepare(objects) and, as task "grasps"
  /// with the object's name as item, after each grasp simulate() simulates
  /// (from worker threads, one call at a time); empty = no progress reports.
  std::function<void(const PipelineProgress&)> progress;

  Pipeline() = default;
  /// A pipeline of these stages (every other member keeps its default).
  explicit Pipeline(Sensor sensor_, Simulator simulator_, Cache cache_ = Cache{},
                    PipelineOptions options_ = {}, Hand hand_ = Hand::parallel)
      : sensor(std::move(sensor_)),
        simulator(std::move(simulator_)),
        cache(std::move(cache_)),
        options(std::move(options_)),
        hand(hand_) {}

  /// Adds the hand to a cache key's hash @p h: nothing for the parallel jaw
  /// (its keys stay those of every earlier run), its name for another hand.
  void hash_hand(Fnv1a& h) const {
    if (hand != Hand::parallel) h.str("hand").str(name(hand));
  }

  // ----------------------------------------------------------- perception --

  /// Senses @p object's mesh and extracts its sub-features and boundaries
  /// (single-threaded: objects run in parallel).
  /// @throws afford::invalid_argument when the sensors see fewer than 10 points.
  void sense_and_extract(PipelineObject& object) const {
    {
      ScopedStage stage(times, "sense");
      RandomStream rng(options.seed, {0x73656e7365ULL /* sense */, object.key()});
      object.cloud = sensor.sense(object.mesh, rng);
    }
    ScopedStage stage(times, "features");
    if (object.cloud.points.size() < 10) {
      throw invalid_argument("object '" + object.name + "': the sensors saw only " +
                             std::to_string(object.cloud.points.size()) +
                             " points (is the mesh in metres and near the origin? try --scale)");
    }
    SubFeatureParams sp = options.perception.subfeatures;
    sp.threads = 1;
    object.subfeatures = extract_subfeatures(object.cloud, sp);
    BoundaryParams bp = options.perception.boundary;
    bp.threads = 1;
    detect_boundaries(object.subfeatures, bp);
  }

  /// The surflings at σ of @p object (built on first use from its sub-features).
  const std::vector<Surfling>& surflings(PipelineObject& object, std::size_t sigma) const {
    auto it = object.surflings.find(sigma);
    if (it != object.surflings.end()) return it->second;
    ScopedStage stage(times, "features");
    SurflingParams p = options.perception.surflings;
    p.granularity = sigma;
    p.threads = 1;
    return object.surflings.emplace(sigma, extract_surflings(object.subfeatures, p)).first->second;
  }

  /// The relations of type R of @p object from its surflings at σ, drawn
  /// from the stream (seed, object, σ, R).
  template <FeatureRelation R>
  std::vector<R> relations(PipelineObject& object, std::size_t sigma) const {
    const std::vector<Surfling>& s = surflings(object, sigma);
    ScopedStage stage(times, "relations");
    const std::uint64_t r = Fnv1a().str(relation_traits<R>::name).value();
    RandomStream rng(options.seed, {0x72656cULL /* rel */, object.key(), sigma, r});
    return make_relations<R>(s, options.relations, rng);
  }

  // ---------------------------------------------------- candidates, outcomes --

  /// The σ = candidate_sigma surflings (indices) that carry @p object's
  /// candidates when @p frames are drawn: draw_candidate_frames() from the
  /// stream (seed, "cand", object), so a smaller draw is part of a larger.
  std::vector<std::uint32_t> candidate_surflings(PipelineObject& object, std::size_t frames) const {
    const std::size_t count = surflings(object, options.candidate_sigma).size();
    RandomStream rng(options.seed, {0x63616e64ULL /* cand */, object.key()});
    return draw_candidate_frames(count, frames, rng);
  }

  /// The candidate grasps of @p object (§5.4) on @p frames of its σ =
  /// candidate_sigma surflings (candidate_surflings(); every one when 0 or
  /// when it has fewer), each carrying both templates × the rotations.
  /// Outcomes are unevaluated; Grasp::source is the surfling's index.
  std::vector<Grasp> candidates(PipelineObject& object, std::size_t frames) const {
    const std::vector<Surfling>& s = surflings(object, options.candidate_sigma);
    const std::vector<std::uint32_t> order = candidate_surflings(object, frames);
    std::vector<Eigen::Isometry3d> poses;
    poses.reserve(order.size());
    for (const auto i : order) poses.push_back(s[i].T_world_surfling);
    auto grasps = make_candidates(std::span<const Eigen::Isometry3d>(poses), options.candidates);
    for (auto& g : grasps) g.source = order[g.source];
    return grasps;
  }

  /// The candidates of @p object as a test object: options.candidate_frames.
  std::vector<Grasp> candidates(PipelineObject& object) const {
    return candidates(object, options.candidate_frames);
  }

  /// The candidates prepare() simulates: those of options.simulated_frames(),
  /// which hold the test and the training candidates.
  std::vector<Grasp> simulated_candidates(PipelineObject& object) const {
    return candidates(object, options.simulated_frames());
  }

  /// Takes @p simulated (simulated_candidates() with their outcomes) as
  /// @p object's test and training candidates (PipelineObject's
  /// invariants): one set when options.training_frames is unset or both
  /// draws are the same frames, else the test frames' and the training
  /// frames' parts. With training frames, @p object must be sensed (its
  /// surflings name the frames).
  /// @throws afford::invalid_argument when a candidate of @p simulated is on
  ///         neither draw's frames (not simulated_candidates() of this object).
  void keep_candidates(PipelineObject& object, std::vector<Grasp> simulated,
                       bool from_cache) const {
    if (options.training_frames) {
      const auto test = candidate_surflings(object, options.candidate_frames);
      const auto train = candidate_surflings(object, options.train_frames());
      const auto& larger = test.size() >= train.size() ? test : train;
      for (const auto& g : simulated) {
        if (on_frames(g, larger)) continue;
        throw invalid_argument("object '" + object.name + "': candidate on surfling " +
                               std::to_string(g.source) +
                               ", which neither the test nor the training frames hold (are "
                               "these the object's simulated_candidates(), on its sensed cloud?)");
      }
      if (test != train) {
        object.keep_simulated(std::move(simulated), from_cache, test, train);
        return;
      }
    }
    object.keep_simulated(simulated, from_cache);
  }

  /// The cache key of simulating @p grasps on @p mesh; nullopt when the
  /// simulator cannot name its parameters (then nothing is cached).
  std::optional<std::uint64_t> grasp_key(const TriangleMesh& mesh, std::span<const Grasp> grasps,
                                         double density = 0.0) const {
    if constexpr (DescribedSimulator<Simulator>) {
      Fnv1a h;
      h.str("grasps-v2").str(describe_simulator(simulator));
      hash_hand(h);
      if (density > 0.0) h.str("density").f64(density);
      detail::pipeline::hash_mesh(h, mesh);
      detail::pipeline::hash_grasps(h, grasps);
      return h.value();
    } else {
      return std::nullopt;
    }
  }

  /// The simulator's object for @p mesh, weighed with @p density (kg/m³)
  /// where the simulator takes one and @p density > 0.
  [[nodiscard]] auto prepare_object(const TriangleMesh& mesh, double density = 0.0) const {
    if constexpr (requires { simulator.prepare(mesh, density); }) {
      if (density > 0.0) return simulator.prepare(mesh, density);
    }
    return simulator.prepare(mesh);
  }

  /// Simulates @p grasps on @p mesh (outcomes written in place) over
  /// @p threads threads, through the cache.
  /// @param reasons when given, receives each grasp's GraspResult::reason
  /// @param density kg/m³ of the object (0: the simulator's default), for a
  ///        simulator with prepare(mesh, density)
  /// @param item the object's name in progress reports
  /// @return true when the outcomes came from the cache.
  bool simulate(const TriangleMesh& mesh, std::vector<Grasp>& grasps, unsigned threads,
                std::vector<std::string>* reasons = nullptr, double density = 0.0,
                std::string_view item = {}) const {
    check_simulator_hand();
    const auto key = grasp_key(mesh, grasps, density);
    std::vector<std::string> why;
    if (key) {
      if (auto bytes = cache.load("grasps", *key)) {
        if (detail::pipeline::read_verdicts(*bytes, grasps, why)) {
          if (reasons != nullptr) *reasons = std::move(why);
          return true;
        }
      }
    }
    ScopedStage stage(times, "simulate");
    if (!grasps.empty()) {
      const auto prepared = prepare_object(mesh, density);
      std::vector<GraspResult> results;
      if (progress) {
        std::atomic<std::size_t> done{0};
        const detail::pipeline::ReportingSimulator<Simulator> reporting{simulator, &progress, &done,
                                                                        grasps.size(), item};
        {
          const std::lock_guard<std::mutex> lock(detail::pipeline::progress_mutex());
          progress({"grasps", 0, grasps.size(), item});
        }
        results = evaluate_in_place(reporting, prepared, std::span<Grasp>(grasps), threads);
      } else {
        results = evaluate_in_place(simulator, prepared, std::span<Grasp>(grasps), threads);
      }
      why.reserve(results.size());
      for (const auto& r : results) why.push_back(r.reason);
    }
    if (key) cache.store("grasps", *key, detail::pipeline::verdict_bytes(grasps, why));
    if (reasons != nullptr) *reasons = std::move(why);
    return false;
  }

  /// Sense, extract, make candidates and (unless @p simulate_grasps is
  /// false) simulate them, keeping those with a verdict: the test and the
  /// training candidates simulated once (keep_candidates()). Unsimulated,
  /// the object gets its test candidates alone (a novel object).
  void prepare(PipelineObject& object, unsigned threads = 1, bool simulate_grasps = true) const {
    sense_and_extract(object);
    if (!simulate_grasps) {
      object.grasps = candidates(object);
      object.training_grasps.reset();
      object.dropped_grasps = 0;
      return;
    }
    std::vector<Grasp> grasps = simulated_candidates(object);
    const bool from_cache =
        simulate(object.mesh, grasps, threads, nullptr, object.density, object.name);
    keep_candidates(object, std::move(grasps), from_cache);
  }

  /// prepare() on every object, in parallel over objects (one thread each),
  /// reporting progress after each.
  void prepare(std::vector<PipelineObject>& objects, bool simulate_grasps = true) const {
    std::atomic<std::size_t> done{0};
    parallel_for(
        objects.size(),
        [&](std::size_t i) {
          prepare(objects[i], 1, simulate_grasps);
          const std::size_t d = done.fetch_add(1) + 1;
          if (progress) {
            const std::lock_guard<std::mutex> lock(detail::pipeline::progress_mutex());
            progress({"prepare", d, objects.size(), objects[i].name});
          }
        },
        options.threads, 1);
  }

  // ------------------------------------------------------------- learning --

  /// The particles of one training object at σ (relations of type R × its
  /// simulated training candidates, PipelineObject::training_candidates();
  /// Alg. 1 with locality), single-threaded.
  template <FeatureRelation R>
  std::vector<Particle<R, Grasp>> particles(PipelineObject& object, std::size_t sigma,
                                            const LearnOptions& learn) const {
    const std::vector<R> rel = relations<R>(object, sigma);
    ScopedStage stage(times, "particles");
    Fnv1a h;
    h.str(relation_traits<R>::name).u64(sigma).u64(object.key());
    CombineOptions co;
    co.particles = learn.particles_per_object;
    co.locality_radius = learn.locality_radius;
    co.seed = derive_seed(options.seed, {0x636f6dULL /* com */, h.value()});
    co.threads = 1;
    return combine<R, Grasp>(std::span<const R>(rel), object.training_candidates(), co,
                             static_cast<std::int32_t>(object.id));
  }

  /// particles() of every training object, in parallel over objects.
  template <FeatureRelation R>
  std::vector<std::vector<Particle<R, Grasp>>> training_particles(
      const std::vector<PipelineObject*>& training, std::size_t sigma,
      const LearnOptions& learn) const {
    std::vector<std::vector<Particle<R, Grasp>>> objects(training.size());
    parallel_for(
        training.size(),
        [&](std::size_t i) { objects[i] = particles<R>(*training[i], sigma, learn); },
        options.threads, 1);
    return objects;
  }

  /// The two-stage analysis of §4.2.2 on the particles of the training
  /// objects: stage 1 per object, the support filter at the
  /// learn.support_level quantile, stage 2 on the pooled survivors; the
  /// database goes through the cache, keyed by the particles and @p learn.
  /// @throws afford::invalid_argument when fewer than 2 particles exist or
  ///         none survives the filter.
  template <FeatureRelation R>
  LearnedModel<R> learn_from_particles(const std::vector<std::vector<Particle<R, Grasp>>>& objects,
                                       const LearnOptions& learn) const {
    LearnedModel<R> model = learn_from_cache<R>(objects, learn);
    if (model.from_cache) return model;
    ScopedStage stage(times, "learn");
    const auto span = std::span<const std::vector<Particle<R, Grasp>>>(objects);
    return with_policy(learn, [&](const auto& policy) {
      return store_learned<R>(
          std::move(model),
          two_stage_analysis<R, Grasp>(span, policy, two_stage_options(learn)).database, objects,
          learn);
    });
  }

  // learn_from_particles() in its steps, for a driver that runs stage 1
  // where each object's particles are (the CLI's MPI ranks): the same
  // database, bit for bit (tests/mpi, tests/learning/test_two_stage.cpp).

  /// learn_from_particles() before the analysis: the checks, the stage-1
  /// counts and the database from the cache (model.from_cache: found, and
  /// the model is complete; else the analysis is still to run).
  /// @throws afford::invalid_argument as learn_from_particles().
  template <FeatureRelation R>
  LearnedModel<R> learn_from_cache(const std::vector<std::vector<Particle<R, Grasp>>>& objects,
                                   const LearnOptions& learn) const {
    if (!(learn.support_level >= 0.0 && learn.support_level <= 1.0)) {
      throw invalid_argument("support level must be in [0, 1], got " +
                             format_number(learn.support_level));
    }
    LearnedModel<R> model = stage1_summary<R>(objects, learn);
    if (auto bytes = cache.load("db", database_key<R>(objects, learn))) {
      try {
        model.db = ActionPerceptionDB<R, Grasp>::from_bytes(*bytes, "cached database");
        model.from_cache = true;
      } catch (const io_error&) {
        // A stale or damaged entry is recomputed and overwritten.
      }
    }
    return model;
  }

  /// The options of learn_from_particles()'s two-stage analysis: the rank
  /// filter at learn.support_level, per-stage thresholds, options.threads.
  [[nodiscard]] TwoStageOptions two_stage_options(const LearnOptions& learn) const {
    TwoStageOptions two_stage;
    two_stage.filter = SupportFilter{SupportFilterKind::rank, learn.support_level};
    two_stage.scope = learn.scope;
    two_stage.threads = options.threads;  // the result does not depend on it
    return two_stage;
  }

  /// Stage 1 of one training object's @p particles as learn_from_particles()
  /// runs it (two_stage_options(), one thread).
  /// @throws afford::invalid_argument from the policy or the filter.
  template <FeatureRelation R>
  StageOneResult<R> stage_one(std::span<const Particle<R, Grasp>> particles,
                              const LearnOptions& learn) const {
    TwoStageOptions one = two_stage_options(learn);
    one.threads = 1;
    return with_policy(learn, [&](const auto& policy) {
      return afford::stage_one<R, Grasp>(particles, policy, one);
    });
  }

  /// learn_from_particles() after stage 1: stage 2 over @p first (stage_one()
  /// of each object of @p objects), the checks and the cache entry, from
  /// @p model as learn_from_cache() left it on a miss.
  /// @throws afford::invalid_argument as learn_from_particles().
  template <FeatureRelation R>
  LearnedModel<R> learn_from_stage_one(LearnedModel<R> model,
                                       const std::vector<std::vector<Particle<R, Grasp>>>& objects,
                                       std::vector<StageOneResult<R>> first,
                                       const LearnOptions& learn) const {
    ScopedStage stage(times, "learn");
    const auto span = std::span<const std::vector<Particle<R, Grasp>>>(objects);
    return with_policy(learn, [&](const auto& policy) {
      return store_learned<R>(
          std::move(model),
          stage_two<R, Grasp>(span, std::move(first), policy, two_stage_options(learn)).database,
          objects, learn);
    });
  }

  /// training_particles() then learn_from_particles(); the database records
  /// how it was learned (learning_record(), the training objects by name).
  template <FeatureRelation R>
  LearnedModel<R> learn(const std::vector<PipelineObject*>& training, std::size_t sigma,
                        const LearnOptions& learn) const {
    LearnedModel<R> model =
        learn_from_particles<R>(training_particles<R>(training, sigma, learn), learn);
    std::string names = std::to_string(training.size()) + " objects:";
    for (const auto* o : training) names += " " + o->set + "/" + o->name;
    model.db.set_record(learning_record(sigma, learn, std::move(names), hand));
    return model;
  }

  // ----------------------------------------------------------- prediction --

  /// The VotingParams of @p object (locality, seed, its stream, K).
  VotingParams voting_params(const PipelineObject& object, const LearnOptions& learn,
                             unsigned threads) const {
    VotingParams vp;
    vp.particles_per_candidate = learn.voting_particles;
    vp.locality_radius = learn.locality_radius;
    vp.seed = options.seed;
    vp.object_id = object.key();
    vp.threads = threads;
    return vp;
  }

  /// Alg. 3 on one prepared object: a prediction per candidate in
  /// object.grasps (written to @p details when given), next to the
  /// candidates' simulated outcomes.
  template <FeatureRelation R>
  ObjectPredictions predict(const DatabaseVoter<R>& db, PipelineObject& object, std::size_t sigma,
                            const LearnOptions& learn, unsigned threads,
                            std::vector<CandidatePrediction>* details = nullptr) const {
    const std::vector<R> rel = relations<R>(object, sigma);
    ScopedStage stage(times, "vote");
    auto pred = vote<R, Grasp>(db, std::span<const R>(rel), std::span<const Grasp>(object.grasps),
                               voting_params(object, learn, threads));
    ObjectPredictions o = object_predictions(object, pred);
    if (details != nullptr) *details = std::move(pred);
    return o;
  }

  /// predict() for several voting-particle counts at once (vote_counts: the
  /// same predictions as one predict() per count, drawn and queried once).
  /// Result i belongs to @p counts[i].
  template <FeatureRelation R>
  std::vector<ObjectPredictions> predict_counts(const DatabaseVoter<R>& db, PipelineObject& object,
                                                std::size_t sigma, const LearnOptions& learn,
                                                unsigned threads,
                                                std::span<const std::size_t> counts) const {
    const std::vector<R> rel = relations<R>(object, sigma);
    ScopedStage stage(times, "vote");
    const auto per_count =
        vote_counts<R, Grasp>(db, std::span<const R>(rel), std::span<const Grasp>(object.grasps),
                              voting_params(object, learn, threads), counts);
    std::vector<ObjectPredictions> out;
    out.reserve(per_count.size());
    for (const auto& pred : per_count) out.push_back(object_predictions(object, pred));
    return out;
  }

  /// §4.3.1 on one object: grasps proposed from @p model, then simulated.
  template <FeatureRelation R>
  DirectOutcome direct(const LearnedModel<R>& model, PipelineObject& object, std::size_t sigma,
                       const LearnOptions& learn, unsigned threads) const {
    const std::vector<R> rel = relations<R>(object, sigma);
    std::vector<ProposedAction> proposals;
    {
      ScopedStage stage(times, "direct");
      DirectParams dp = learn.direct;
      dp.seed = options.seed;
      dp.object_id = object.key();
      dp.threads = threads;
      proposals = propose_actions<R, Grasp>(model.db.particles(), model.db.neighbourhoods(),
                                            model.db.thresholds(), std::span<const R>(rel), dp);
    }
    std::vector<Grasp> grasps;
    grasps.reserve(proposals.size());
    for (const auto& p : proposals) {
      Grasp g;
      g.T_world_gripper = p.T_world_action;
      g.gripper = static_cast<GripperTemplate>(p.kind);
      g.source = p.relation_index;
      grasps.push_back(g);
    }
    simulate(object.mesh, grasps, threads);
    DirectOutcome d;
    d.proposals = grasps.size();
    double s = 0.0;
    for (const auto& g : grasps) {
      if (!usable_for_training(g.outcome)) continue;
      ++d.evaluated;
      s += g.evaluation();
    }
    d.success = d.evaluated > 0 ? s / static_cast<double>(d.evaluated) : 0.0;
    return d;
  }

 private:
  /// Refuses a simulator that names its hand (params().hand) when it is not
  /// the pipeline's: outcomes of one hand must never be keyed or recorded
  /// as another's.
  void check_simulator_hand() const {
    if constexpr (requires { simulator.params().hand; }) {
      if (simulator.params().hand != hand) {
        throw invalid_argument("pipeline: the simulator executes the hand '" +
                               std::string(name(simulator.params().hand)) +
                               "' but the pipeline's hand is '" + std::string(name(hand)) + "'");
      }
    }
  }

  static Manual manual_policy(const LearnOptions& learn) {
    Manual m;
    m.multiplier = learn.multiplier;
    return m;
  }
  static Scott scott_policy(const LearnOptions& learn) {
    Scott s;
    s.multiplier = learn.multiplier;
    return s;
  }

  /// @p fn(policy) with the threshold policy @p learn names (Scott or Manual).
  template <class Fn>
  static decltype(auto) with_policy(const LearnOptions& learn, Fn&& fn) {
    return learn.scott ? fn(scott_policy(learn)) : fn(manual_policy(learn));
  }

  /// The cache key of the database learned from @p objects with @p learn:
  /// every input of the analysis (the filter and the threshold scope of
  /// two_stage_options(); not the threads, on which it does not depend).
  template <FeatureRelation R>
  std::uint64_t database_key(const std::vector<std::vector<Particle<R, Grasp>>>& objects,
                             const LearnOptions& learn) const {
    const TwoStageOptions two_stage = two_stage_options(learn);
    Fnv1a h;
    h.str("afford-db-v3").str(relation_traits<R>::name).str(learn.key());
    hash_hand(h);
    h.u64(static_cast<std::uint64_t>(two_stage.filter.kind)).f64(two_stage.filter.value);
    h.u64(static_cast<std::uint64_t>(two_stage.scope));
    detail::pipeline::hash_particles<R>(h, objects);
    return h.value();
  }

  /// @p model with the database @p db, checked and stored in the cache.
  template <FeatureRelation R>
  LearnedModel<R> store_learned(LearnedModel<R> model, ActionPerceptionDB<R, Grasp> db,
                                const std::vector<std::vector<Particle<R, Grasp>>>& objects,
                                const LearnOptions& learn) const {
    model.db = std::move(db);
    if (model.db.size() < 1) {
      throw invalid_argument("learning " + std::string(relation_traits<R>::name) +
                             ": no particle survived the support filter");
    }
    cache.store("db", database_key<R>(objects, learn), model.db.to_bytes());
    return model;
  }

  /// The LearnedModel fields known before the analysis (stage-1 counts and
  /// the mean stage-1 thresholds of the configured policy).
  template <FeatureRelation R>
  static LearnedModel<R> stage1_summary(const std::vector<std::vector<Particle<R, Grasp>>>& objects,
                                        const LearnOptions& learn) {
    LearnedModel<R> model;
    model.training_objects = objects.size();
    std::size_t with_t = 0;
    for (const auto& o : objects) {
      model.stage1_particles += o.size();
      if (o.size() < 2) continue;
      const auto span = std::span<const Particle<R, Grasp>>(o);
      model.stage1_thresholds += learn.scott
                                     ? scott_policy(learn).template thresholds<R, Grasp>(span)
                                     : manual_policy(learn).template thresholds<R, Grasp>(span);
      ++with_t;
    }
    if (with_t > 0) model.stage1_thresholds /= static_cast<double>(with_t);
    if (learn.scope == ThresholdScope::global && model.stage1_particles >= 2) {
      // Both stages use the one vector of every particle pooled.
      const auto all = std::span<const std::vector<Particle<R, Grasp>>>(objects);
      model.stage1_thresholds = with_policy(
          learn, [&](const auto& policy) { return global_thresholds<R, Grasp>(all, policy); });
    }
    if (model.stage1_particles < 2) {
      throw invalid_argument("learning " + std::string(relation_traits<R>::name) +
                             ": fewer than 2 particles (no relations near the grasps?)");
    }
    return model;
  }
};

}  // namespace afford
