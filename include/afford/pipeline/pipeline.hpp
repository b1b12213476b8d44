// SPDX-License-Identifier: MIT
/// @file
/// The pipeline facade: the library's whole job composed from its stages,
/// generic over the sensor, the simulator and the cache (docs/architecture.md §1, §11):
///
///   mesh → sensed cloud (DepthSensor) → sub-features with boundaries →
///   surflings at σ → relations of type R;
///   σ = 3 surflings → candidate grasps → simulated outcomes (GraspSimulator,
///   cached through a PipelineCache);
///   relations × grasps → particles (Alg. 1) → two-stage analysis (§4.2.2) →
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
#include "afford/pipeline/object.hpp"
#include "afford/pipeline/stage_times.hpp"
#include "afford/prediction/direct.hpp"
#include "afford/prediction/voting.hpp"
#include "afford/simulation/depth_sensor.hpp"
#include "afford/simulation/described_simulator.hpp"
#include "afford/simulation/grasp_simulator.hpp"

namespace afford {

// --------------------------------------------------------------- options --

/// Parameters of the perception, candidate and relation stages.
struct PipelineOptions {
  PerceptionParams perception{};      ///< sub-features, boundaries, surflings (σ set per use)
  std::size_t candidate_sigma = 3;    ///< σ of the surflings that carry candidates (§5.4)
  std::size_t candidate_frames = 24;  ///< σ = 3 surflings drawn per object; 0 = every one
  CandidateParams candidates{};       ///< 32 rotations, template depths
  RelationParams relations{};         ///< d_max, caps on relations per object
  std::uint64_t seed = 1;             ///< base seed of every stream
  unsigned threads = 0;               ///< 0 = all cores

  /// The reduced scale of `afford reproduce --quick`.
  [[nodiscard]] static PipelineOptions quick() {
    PipelineOptions o;
    o.candidate_frames = 10;
    o.relations.max_pairs = 3000;
    return o;
  }
};

/// Parameters of learning (Alg. 1, two-stage analysis) and of prediction.
struct LearnOptions {
  std::size_t particles_per_object = 10000;  ///< N of Alg. 1 per training object
  double locality_radius = 0.12;             ///< r_loc (m): the action within r_loc of the relation
  bool scott = false;                 ///< threshold policy: Scott (eq. 15–16) or Manual (eq. 14)
  double multiplier = 2.0;            ///< M_m or M_s
  double support_level = 0.0;         ///< stage-1 support filter by rank: keep the top 1 − level
  bool database_probability = false;  ///< voting: P_k = mean stored P instead of mean E
  std::size_t voting_particles = 16;  ///< particles combined per candidate (Alg. 3)
  DirectParams direct{};              ///< direct proposition (§4.3.1)
  /// Which thresholds the two stages use (§4.2.2): per_stage (the policy on
  /// each object, then on the pooled survivors) or global (the policy once on
  /// every particle pooled, used in both stages).
  ThresholdScope scope = ThresholdScope::per_stage;

  /// A short text key of everything that changes a learned database, every
  /// number to 17 significant digits (a rounded key let M = 2.00001 reuse
  /// the database of M = 2).
  [[nodiscard]] std::string key() const {
    char buf[160];
    std::snprintf(buf, sizeof buf, "n%zu_r%.17g_%s%.17g_s%.17g%s", particles_per_object,
                  locality_radius, scott ? "scott" : "manual", multiplier, support_level,
                  // per_stage adds nothing, so that earlier keys stay valid
                  scope == ThresholdScope::global ? "_global" : "");
    return buf;
  }
};

/// The LearningRecord (database header) of a database learned at
/// granularity @p sigma with @p learn from the objects @p training describes,
/// from grasps the hand @p hand executed: what prediction needs to rebuild
/// relations and votes as learning did.
inline LearningRecord learning_record(std::size_t sigma, const LearnOptions& learn,
                                      std::string training, Hand hand = Hand::parallel) {
  LearningRecord r;
  r.hand = std::string(name(hand));
  r.granularity = static_cast<std::uint32_t>(sigma);
  r.locality_radius = learn.locality_radius;
  r.policy = learn.scott ? ThresholdPolicyKind::scott : ThresholdPolicyKind::manual;
  r.multiplier = learn.multiplier;
  r.voting_particles = static_cast<std::uint32_t>(learn.voting_particles);
  r.training_objects = std::move(training);
  if (r.training_objects.size() > 60000) r.training_objects.resize(60000);
  return r;
}

/// @p learn as a database recorded it: locality, policy, multiplier and the
/// voting particles chosen at learning (the rest of @p base is kept).
inline LearnOptions learn_options_of(const LearningRecord& record, LearnOptions base = {}) {
  base.locality_radius = record.locality_radius;
  base.scott = record.policy == ThresholdPolicyKind::scott;
  base.multiplier = record.multiplier;
  base.voting_particles = record.voting_particles;
  return base;
}

/// Whether the database whose header is @p record was learned for @p hand
/// (LearningRecord::hand names it; a database is only meaningful for the
/// hand whose grasps it learned).
[[nodiscard]] inline bool learned_for(const LearningRecord& record, Hand hand) {
  return record.hand == name(hand);
}

/// Refuses a database learned for another hand than @p hand.
/// @param source names the database in the message (e.g. its file)
/// @throws afford::invalid_argument naming both hands unless learned_for().
inline void require_learned_for(const LearningRecord& record, Hand hand,
                                const std::string& source) {
  if (learned_for(record, hand)) return;
  throw invalid_argument(source + ": the database was learned for the hand '" + record.hand +
                         "', not for the hand '" + std::string(name(hand)) +
                         "' this run uses; its associations do not carry over to another hand");
}

/// What a long stage reports: @p done of @p total items of @p task
/// ("prepare", …) are finished, the last one being @p item.
struct PipelineProgress {
  std::string_view task;
  std::size_t done = 0;
  std::size_t total = 0;
  std::string_view item;
};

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

inline void hash_mesh(Fnv1a& h, const TriangleMesh& mesh) {
  h.u64(mesh.vertices.size());
  for (const auto& v : mesh.vertices) h.f64(v.x()).f64(v.y()).f64(v.z());
  h.u64(mesh.faces.size());
  for (const auto& f : mesh.faces) h.u64(f[0]).u64(f[1]).u64(f[2]);
}

inline void hash_grasps(Fnv1a& h, std::span<const Grasp> grasps) {
  h.u64(grasps.size());
  for (const auto& g : grasps) {
    const Eigen::Matrix4d& m = g.T_world_gripper.matrix();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) h.f64(m(r, c));
    }
    h.u64(static_cast<std::uint64_t>(g.gripper));
  }
}

template <FeatureRelation R>
void hash_particles(Fnv1a& h, const std::vector<std::vector<Particle<R, Grasp>>>& objects) {
  h.u64(objects.size());
  for (const auto& o : objects) {
    h.u64(o.size());
    for (const auto& p : o) {
      for (Eigen::Index j = 0; j < p.parameters.size(); ++j) h.f64(p.parameters[j]);
      h.f64(p.position.x()).f64(p.position.y()).f64(p.position.z());
      h.f64(p.rotation.w()).f64(p.rotation.x()).f64(p.rotation.y()).f64(p.rotation.z());
      h.u64(static_cast<std::uint64_t>(p.kind)).f64(p.evaluation);
      // Stored in the database (and used by voting's back-projection).
      h.u64(p.relation_index).u64(p.action_index).u64(static_cast<std::uint64_t>(p.object));
    }
  }
}

/// Verdicts as cache bytes: per grasp, its outcome (one byte) and its
/// reason (GraspResult::reason) up to a newline.
inline std::string verdict_bytes(std::span<const Grasp> grasps,
                                 std::span<const std::string> reasons) {
  std::string out;
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    out.push_back(static_cast<char>(grasps[i].outcome));
    out += reasons[i];
    out.push_back('\n');
  }
  return out;
}

/// Reads verdict_bytes() into @p grasps and @p reasons; false (nothing
/// written) unless the bytes hold exactly one valid verdict per grasp.
inline bool read_verdicts(std::string_view bytes, std::span<Grasp> grasps,
                          std::vector<std::string>& reasons) {
  std::vector<GraspOutcome> outcomes;
  std::vector<std::string> why;
  std::size_t at = 0;
  while (at < bytes.size() && outcomes.size() < grasps.size()) {
    const auto b = static_cast<unsigned char>(bytes[at]);
    const std::size_t nl = bytes.find('\n', at + 1);
    if (b > static_cast<unsigned char>(GraspOutcome::unevaluated) || nl == std::string_view::npos) {
      return false;
    }
    outcomes.push_back(static_cast<GraspOutcome>(b));
    why.emplace_back(bytes.substr(at + 1, nl - at - 1));
    at = nl + 1;
  }
  if (outcomes.size() != grasps.size() || at != bytes.size()) return false;
  for (std::size_t i = 0; i < grasps.size(); ++i) grasps[i].outcome = outcomes[i];
  reasons = std::move(why);
  return true;
}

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

  /// The candidate grasps of @p object (§5.4): options.candidate_frames of
  /// its σ = candidate_sigma surflings drawn at random (every one when 0 or
  /// when it has fewer), each carrying both templates × the rotations.
  /// Outcomes are unevaluated; Grasp::source is the surfling's index.
  std::vector<Grasp> candidates(PipelineObject& object) const {
    const std::vector<Surfling>& s = surflings(object, options.candidate_sigma);
    std::vector<std::uint32_t> order(s.size());
    for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
    RandomStream rng(options.seed, {0x63616e64ULL /* cand */, object.key()});
    const std::size_t take = options.candidate_frames == 0
                                 ? order.size()
                                 : std::min(options.candidate_frames, order.size());
    for (std::size_t k = 0; k < take && take < order.size(); ++k) {
      const std::size_t j = k + static_cast<std::size_t>(rng.below(order.size() - k));
      std::swap(order[k], order[j]);
    }
    order.resize(take);
    std::sort(order.begin(), order.end());
    std::vector<Eigen::Isometry3d> frames;
    frames.reserve(take);
    for (const auto i : order) frames.push_back(s[i].T_world_surfling);
    auto grasps = make_candidates(std::span<const Eigen::Isometry3d>(frames), options.candidates);
    for (auto& g : grasps) g.source = order[g.source];
    return grasps;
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
  /// false) simulate them, keeping those with a verdict.
  void prepare(PipelineObject& object, unsigned threads = 1, bool simulate_grasps = true) const {
    sense_and_extract(object);
    std::vector<Grasp> grasps = candidates(object);
    if (!simulate_grasps) {
      object.grasps = std::move(grasps);
      object.dropped_grasps = 0;
      return;
    }
    const bool from_cache =
        simulate(object.mesh, grasps, threads, nullptr, object.density, object.name);
    object.keep_simulated(grasps, from_cache);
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
  /// simulated grasps, Alg. 1 with locality), single-threaded.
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
    return combine<R, Grasp>(std::span<const R>(rel), std::span<const Grasp>(object.grasps), co,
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
