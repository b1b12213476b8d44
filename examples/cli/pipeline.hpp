// SPDX-License-Identifier: MIT
/// @file
/// The shared stages of the `afford` CLI, from a mesh to curves:
///
///   object mesh → sensed cloud (four depth cameras) → sub-features with
///   boundaries → surflings at σ → relations of type R;
///   σ = 3 surflings → candidate grasps → simulated outcomes (cached);
///   relations × grasps → particles (Alg. 1) → two-stage analysis → DB;
///   novel object → voting (Alg. 3) / direct proposition → curves.
///
/// Every stage is deterministic for a seed: random choices come from
/// streams keyed by (seed, object key, stage), never from the thread count.
/// Objects are processed in parallel, one object per thread.
#pragma once

#include <unistd.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "afford/action/candidates.hpp"
#include "afford/action/grasp.hpp"
#include "afford/core/atomic_file.hpp"
#include "afford/core/error.hpp"
#include "afford/core/hash.hpp"
#include "afford/core/parallel.hpp"
#include "afford/core/random.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "afford/learning/combine.hpp"
#include "afford/learning/database.hpp"
#include "afford/learning/metric.hpp"
#include "afford/learning/neighbourhood.hpp"
#include "afford/learning/particle.hpp"
#include "afford/learning/thresholds.hpp"
#include "afford/learning/two_stage.hpp"
#include "afford/perception/pair_sampling.hpp"
#include "afford/perception/relations.hpp"
#include "afford/perception/surflings.hpp"
#include "afford/prediction/direct.hpp"
#include "afford/prediction/voting.hpp"
#include "afford/simulation/grasp_simulator.hpp"
#include "scene/depth_camera.hpp"
#include "ode/grasp_simulator.hpp"

namespace afford::cli {

// ---------------------------------------------------------------- timing --

/// Wall time per named stage, summed over calls (thread-safe).
class StageTimes {
 public:
  void add(const std::string& stage, double seconds) {
    const std::lock_guard<std::mutex> lock(mutex_);
    auto& e = entries_[stage];
    e.first += seconds;
    e.second += 1;
  }
  /// stage → (seconds, calls), sorted by name.
  [[nodiscard]] std::map<std::string, std::pair<double, std::size_t>> entries() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return entries_;
  }

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::pair<double, std::size_t>> entries_;
};

/// Adds the lifetime of the object to a stage of a StageTimes (if any).
class ScopedStage {
 public:
  ScopedStage(StageTimes* times, std::string stage)
      : times_(times), stage_(std::move(stage)), t0_(std::chrono::steady_clock::now()) {}
  ScopedStage(const ScopedStage&) = delete;
  ScopedStage& operator=(const ScopedStage&) = delete;
  ~ScopedStage() {
    if (times_ != nullptr) {
      times_->add(stage_,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count());
    }
  }

 private:
  StageTimes* times_;
  std::string stage_;
  std::chrono::steady_clock::time_point t0_;
};

/// Whether progress may be printed (stderr is a terminal).
inline bool show_progress() { return ::isatty(STDERR_FILENO) != 0; }

/// Prints a progress line to stderr when it is a terminal.
inline void progress(const std::string& line) {
  if (show_progress()) std::fprintf(stderr, "%s\n", line.c_str());
}

// ---------------------------------------------------------------- config --

/// Every parameter of the perception and simulation stages. The defaults are
/// the full reproduction's; PipelineConfig::quick() shrinks the expensive ones.
struct PipelineConfig {
  scene::RigOptions rig{};              ///< the four depth sensors (Fig. 16)
  PerceptionParams perception{};      ///< sub-features, boundaries, surflings (σ set per use)
  std::size_t candidate_sigma = 3;    ///< σ of the surflings that carry candidates (§5.4)
  std::size_t candidate_frames = 24;  ///< σ = 3 surflings drawn per object for candidates
  CandidateParams candidates{};       ///< 32 rotations, template depths
  ode::SimulatorParams simulator{};   ///< the ODE grasp simulator
  RelationParams relations{};         ///< d_max, caps on relations per object
  std::uint64_t seed = 1;             ///< base seed of every stream
  unsigned threads = 0;               ///< 0 = all cores
  std::filesystem::path cache_dir;    ///< empty = no caching
  StageTimes* times = nullptr;        ///< where stage wall times go (optional)

  /// The reduced configuration of `reproduce --quick`.
  static PipelineConfig quick() {
    PipelineConfig c;
    c.candidate_frames = 10;
    c.relations.max_pairs = 3000;
    return c;
  }
};

// ----------------------------------------------------------------- cache --

namespace detail {

/// The cache key hash (core/hash.hpp).
using Hasher = afford::Fnv1a;

inline void hash_mesh(Hasher& h, const TriangleMesh& mesh) {
  h.u64(mesh.vertices.size());
  for (const auto& v : mesh.vertices) h.f64(v.x()).f64(v.y()).f64(v.z());
  h.u64(mesh.faces.size());
  for (const auto& f : mesh.faces) h.u64(f[0]).u64(f[1]).u64(f[2]);
}

inline void hash_simulator(Hasher& h, const ode::SimulatorParams& p) {
  // ode::describe() lists every parameter that changes an outcome, prefixed
  // by ode::simulator_version (bumped when the code changes a verdict): the
  // same text `afford simulate` keys its cache with and records.
  h.str(ode::describe(p));
}

inline void hash_grasps(Hasher& h, std::span<const Grasp> grasps) {
  h.u64(grasps.size());
  for (const auto& g : grasps) {
    const Eigen::Matrix4d& m = g.T_world_gripper.matrix();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) h.f64(m(r, c));
    }
    h.u64(static_cast<std::uint64_t>(g.gripper));
  }
}

constexpr char grasp_cache_magic[8] = {'A', 'F', 'G', 'C', 'A', 'C', 'H', '1'};

/// Reads cached outcomes; std::nullopt when absent, damaged or of another size.
inline std::optional<std::vector<GraspOutcome>> read_grasp_cache(const std::filesystem::path& p,
                                                                 std::size_t expected) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  char magic[8];
  std::uint64_t n = 0;
  in.read(magic, 8);
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  if (!in || !std::equal(magic, magic + 8, grasp_cache_magic) || n != expected) return std::nullopt;
  std::vector<std::uint8_t> raw(static_cast<std::size_t>(n));
  in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size()));
  std::uint64_t check = 0;
  in.read(reinterpret_cast<char*>(&check), sizeof check);
  if (!in) return std::nullopt;
  Hasher h;
  h.bytes(raw.data(), raw.size());
  if (h.value() != check) return std::nullopt;
  std::vector<GraspOutcome> out;
  out.reserve(raw.size());
  for (const auto b : raw) {
    if (b > static_cast<std::uint8_t>(GraspOutcome::unevaluated)) return std::nullopt;
    out.push_back(static_cast<GraspOutcome>(b));
  }
  return out;
}

inline void write_grasp_cache(const std::filesystem::path& p,
                              const std::vector<GraspOutcome>& outcomes) {
  std::vector<std::uint8_t> raw;
  raw.reserve(outcomes.size());
  for (const auto o : outcomes) raw.push_back(static_cast<std::uint8_t>(o));
  Hasher h;
  h.bytes(raw.data(), raw.size());
  const std::uint64_t n = raw.size();
  const std::uint64_t check = h.value();
  write_file_atomically(p, [&](std::ostream& out) {
    out.write(grasp_cache_magic, 8);
    out.write(reinterpret_cast<const char*>(&n), sizeof n);
    out.write(reinterpret_cast<const char*>(raw.data()), static_cast<std::streamsize>(raw.size()));
    out.write(reinterpret_cast<const char*>(&check), sizeof check);
  });
}

}  // namespace detail

// ---------------------------------------------------------------- object --

/// One object carried through the pipeline: its mesh, what the sensors saw,
/// its sub-features and surflings, and its candidate grasps with outcomes.
struct PipelineObject {
  std::string name;           ///< unique within its set
  std::string set;            ///< "box", "round", "open" or a user folder's name
  std::string category;       ///< e.g. "mug" (user meshes: the file's stem)
  int id = 0;                 ///< index within its set (the key of its random streams)
  int fold = 0;               ///< 0 or 1
  TriangleMesh mesh;          ///< in the object frame (centred)
  PointCloud cloud;           ///< fused cloud of the four sensors
  SubFeatureSet subfeatures;  ///< with boundaries detected
  std::map<std::size_t, std::vector<Surfling>> surflings;  ///< by σ
  /// Candidate grasps with simulated outcomes; grasps the simulator gave no
  /// verdict on (timeout, failure) are dropped, so every E is ground truth.
  std::vector<Grasp> grasps;
  std::size_t dropped_grasps = 0;  ///< candidates without a verdict
  bool grasps_from_cache = false;

  /// Stream key of this object (set and id), for every random choice about it.
  [[nodiscard]] std::uint64_t key() const {
    detail::Hasher h;
    h.str(set).u64(static_cast<std::uint64_t>(id));
    return h.value();
  }
  /// Mean E of the candidates (the object's random chance).
  [[nodiscard]] double random_chance() const {
    if (grasps.empty()) return 0.0;
    double s = 0.0;
    for (const auto& g : grasps) s += g.evaluation();
    return s / static_cast<double>(grasps.size());
  }
};

/// The surflings at σ of @p object (built on first use from its sub-features).
/// Not thread-safe on one object.
inline const std::vector<Surfling>& surflings_at(PipelineObject& object, std::size_t sigma,
                                                 const PipelineConfig& config) {
  auto it = object.surflings.find(sigma);
  if (it != object.surflings.end()) return it->second;
  ScopedStage stage(config.times, "features");
  SurflingParams p = config.perception.surflings;
  p.granularity = sigma;
  p.threads = 1;
  return object.surflings.emplace(sigma, extract_surflings(object.subfeatures, p)).first->second;
}

/// Senses @p object's mesh with the four-camera rig and extracts its
/// sub-features and boundaries (single-threaded: objects run in parallel).
inline void sense_and_extract(PipelineObject& object, const PipelineConfig& config) {
  {
    ScopedStage stage(config.times, "sense");
    const scene::DepthCameraRig rig = scene::make_fig16_rig(config.rig);
    RandomStream rng(config.seed, {0x73656e7365ULL /* sense */, object.key()});
    object.cloud = rig.sense(object.mesh, rng);
  }
  ScopedStage stage(config.times, "features");
  if (object.cloud.points.size() < 10) {
    throw invalid_argument("object '" + object.name + "': the sensors saw only " +
                           std::to_string(object.cloud.points.size()) +
                           " points (is the mesh in metres and near the origin? try --scale)");
  }
  SubFeatureParams sp = config.perception.subfeatures;
  sp.threads = 1;
  object.subfeatures = extract_subfeatures(object.cloud, sp);
  BoundaryParams bp = config.perception.boundary;
  bp.threads = 1;
  detect_boundaries(object.subfeatures, bp);
}

/// The candidate grasps of @p object (§5.4): config.candidate_frames of its
/// σ = candidate_sigma surflings drawn at random (all when fewer), each
/// carrying both templates × 32 rotations. Outcomes are unevaluated.
inline std::vector<Grasp> candidate_grasps(PipelineObject& object, const PipelineConfig& config) {
  const std::vector<Surfling>& s = surflings_at(object, config.candidate_sigma, config);
  std::vector<std::uint32_t> order(s.size());
  for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  RandomStream rng(config.seed, {0x63616e64ULL /* cand */, object.key()});
  const std::size_t take = std::min(config.candidate_frames, order.size());
  for (std::size_t k = 0; k < take; ++k) {
    const std::size_t j = k + static_cast<std::size_t>(rng.below(order.size() - k));
    std::swap(order[k], order[j]);
  }
  order.resize(take);
  std::sort(order.begin(), order.end());
  std::vector<Eigen::Isometry3d> frames;
  frames.reserve(take);
  for (const auto i : order) frames.push_back(s[i].T_world_surfling);
  auto grasps = make_candidates(std::span<const Eigen::Isometry3d>(frames), config.candidates);
  for (auto& g : grasps) g.source = order[g.source];
  return grasps;
}

/// Simulates @p grasps on @p mesh (outcomes written in place), reading and
/// writing the cache keyed by (mesh, grasps, simulator parameters).
/// @return true when the outcomes came from the cache.
inline bool simulate_grasps(const TriangleMesh& mesh, std::vector<Grasp>& grasps,
                            const PipelineConfig& config, unsigned threads) {
  std::filesystem::path cache_file;
  if (!config.cache_dir.empty()) {
    detail::Hasher h;
    detail::hash_mesh(h, mesh);
    detail::hash_grasps(h, grasps);
    detail::hash_simulator(h, config.simulator);
    cache_file = config.cache_dir / "grasps" / (h.hex() + ".bin");
    if (auto cached = detail::read_grasp_cache(cache_file, grasps.size())) {
      for (std::size_t i = 0; i < grasps.size(); ++i) grasps[i].outcome = (*cached)[i];
      return true;
    }
  }
  ScopedStage stage(config.times, "simulate");
  if (!grasps.empty()) {
    const ode::OdeGraspSimulator sim(config.simulator);
    const ode::OdeObject prepared = sim.prepare(mesh);
    evaluate_in_place(sim, prepared, std::span<Grasp>(grasps), threads);
  }
  if (!cache_file.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(cache_file.parent_path(), ec);
    std::vector<GraspOutcome> outcomes;
    outcomes.reserve(grasps.size());
    for (const auto& g : grasps) outcomes.push_back(g.outcome);
    try {
      detail::write_grasp_cache(cache_file, outcomes);
    } catch (const io_error&) {
      // A cache that cannot be written only costs time next run.
    }
  }
  return false;
}

/// Full preparation of one object: sense, extract, make and simulate its
/// candidates (drops those without a verdict).
inline void prepare_object(PipelineObject& object, const PipelineConfig& config,
                           unsigned threads = 1) {
  sense_and_extract(object, config);
  std::vector<Grasp> grasps = candidate_grasps(object, config);
  object.grasps_from_cache = simulate_grasps(object.mesh, grasps, config, threads);
  object.grasps.clear();
  object.dropped_grasps = 0;
  for (const auto& g : grasps) {
    if (usable_for_training(g.outcome)) {
      object.grasps.push_back(g);
    } else {
      ++object.dropped_grasps;
    }
  }
}

/// The objects of a built-in set as pipeline objects (mesh and labels only).
/// @param max_objects 0 = all; else the first objects of each fold, balanced
///        (half from fold 0, half from fold 1), so both folds stay populated.
inline std::vector<PipelineObject> builtin_objects(ObjectSet set, std::size_t max_objects,
                                                   std::uint64_t seed) {
  std::vector<Object> all = make_object_set(set, seed);
  std::vector<PipelineObject> out;
  std::array<std::size_t, 2> per_fold{0, 0};
  const std::size_t cap = max_objects == 0 ? all.size() : (max_objects + 1) / 2;
  std::size_t taken = 0;
  for (auto& o : all) {
    const auto f = static_cast<std::size_t>(o.info.fold == 0 ? 0 : 1);
    if (max_objects != 0 && (per_fold[f] >= cap || taken >= max_objects)) continue;
    ++per_fold[f];
    ++taken;
    PipelineObject p;
    p.name = o.info.name;
    p.set = std::string(format_object_set(set));
    p.category = o.info.category;
    p.id = o.info.id;
    p.fold = o.info.fold;
    p.mesh = std::move(o.mesh);
    out.push_back(std::move(p));
  }
  return out;
}

/// Prepares every object, in parallel over objects (one thread each).
inline void prepare_objects(std::vector<PipelineObject>& objects, const PipelineConfig& config) {
  parallel_for(
      objects.size(), [&](std::size_t i) { prepare_object(objects[i], config, 1); }, config.threads,
      1);
}

// ------------------------------------------------------------- relations --

/// The relations of type R of @p object from its surflings at σ, drawn from
/// the stream (seed, object, σ, R).
template <FeatureRelation R>
std::vector<R> relations_of(PipelineObject& object, std::size_t sigma,
                            const PipelineConfig& config) {
  const std::vector<Surfling>& s = surflings_at(object, sigma, config);
  ScopedStage stage(config.times, "relations");
  detail::Hasher h;
  h.str(relation_traits<R>::name);
  RandomStream rng(config.seed, {0x72656cULL /* rel */, object.key(), sigma, h.value()});
  return make_relations<R>(s, config.relations, rng);
}

/// The CLI names of the six relation types, in the paper's order.
inline constexpr std::array<std::string_view, 6> relation_names{"U1", "U1_bhat", "U1_beta",
                                                                "U2", "U2_bhat", "U2_beta"};

/// Calls fn.template operator()<R>() with the relation type named @p name.
/// @throws afford::invalid_argument for an unknown name (listing the valid ones).
template <class Fn>
decltype(auto) with_relation(std::string_view name, Fn&& fn) {
  if (name == "U1") return fn.template operator()<U1>();
  if (name == "U1_bhat") return fn.template operator()<U1BoundaryKnown>();
  if (name == "U1_beta") return fn.template operator()<U1Boundary>();
  if (name == "U2") return fn.template operator()<U2>();
  if (name == "U2_bhat") return fn.template operator()<U2BoundaryKnown>();
  if (name == "U2_beta") return fn.template operator()<U2Boundary>();
  throw invalid_argument("unknown relation '" + std::string(name) +
                         "' (expected U1, U1_bhat, U1_beta, U2, U2_bhat or U2_beta)");
}

// -------------------------------------------------------------- learning --

/// Parameters of learning (two-stage analysis) and of prediction.
struct LearnConfig {
  std::size_t particles_per_object = 10000;  ///< N of Alg. 1 per training object
  double locality_radius = 0.12;             ///< r_loc (m): the action within r_loc of the relation
  bool scott = false;                 ///< threshold policy: Scott (eq. 15–16) or Manual (eq. 14)
  double multiplier = 2.0;            ///< M_m or M_s (see docs/results.md)
  double support_level = 0.0;         ///< stage-1 support filter quantile in [0, 1]
  bool database_probability = false;  ///< voting: P_k = mean stored P instead of mean E
  std::size_t voting_particles = 16;  ///< particles combined per candidate (Alg. 3)
  DirectParams direct{};              ///< direct proposition

  /// A short text key of everything that changes a learned database.
  [[nodiscard]] std::string key() const {
    char buf[160];
    std::snprintf(buf, sizeof buf, "n%zu_r%.4f_%s%.4f_s%.3f", particles_per_object, locality_radius,
                  scott ? "scott" : "manual", multiplier, support_level);
    return buf;
  }
};

/// A learned ActionPerceptionDB (learning/database.hpp) with what the
/// reports need about how it was made.
template <FeatureRelation R>
struct LearnedModel {
  ActionPerceptionDB<R, Grasp> db;  ///< stage-2 particles with {s, P} and the thresholds
  threshold_vector<R> stage1_thresholds = threshold_vector<R>::Zero();  ///< mean over objects
  std::size_t stage1_particles = 0;  ///< particles before the support filter
  std::size_t training_objects = 0;
  bool from_cache = false;
};

/// The particles of one training object at σ (relations of type R × its
/// simulated grasps, Alg. 1 with locality), single-threaded.
template <FeatureRelation R>
std::vector<Particle<R, Grasp>> object_particles(PipelineObject& object, std::size_t sigma,
                                                 const PipelineConfig& config,
                                                 const LearnConfig& learn) {
  const std::vector<R> rel = relations_of<R>(object, sigma, config);
  ScopedStage stage(config.times, "particles");
  detail::Hasher h;
  h.str(relation_traits<R>::name).u64(sigma).u64(object.key());
  CombineOptions co;
  co.particles = learn.particles_per_object;
  co.locality_radius = learn.locality_radius;
  co.seed = derive_seed(config.seed, {0x636f6dULL /* com */, h.value()});
  co.threads = 1;
  return combine<R, Grasp>(std::span<const R>(rel), std::span<const Grasp>(object.grasps), co,
                           static_cast<std::int32_t>(object.id));
}

/// The threshold vector of the configured policy for @p particles.
template <FeatureRelation R>
threshold_vector<R> policy_thresholds(std::span<const Particle<R, Grasp>> particles,
                                      const LearnConfig& learn) {
  if (learn.scott) {
    Scott policy;
    policy.multiplier = learn.multiplier;
    return policy.template thresholds<R, Grasp>(particles);
  }
  Manual policy;
  policy.multiplier = learn.multiplier;
  return policy.template thresholds<R, Grasp>(particles);
}

namespace detail {
template <FeatureRelation R>
void hash_particles(Hasher& h, const std::vector<std::vector<Particle<R, Grasp>>>& objects) {
  h.u64(objects.size());
  for (const auto& o : objects) {
    h.u64(o.size());
    for (const auto& p : o) {
      for (Eigen::Index j = 0; j < p.parameters.size(); ++j) h.f64(p.parameters[j]);
      h.f64(p.position.x()).f64(p.position.y()).f64(p.position.z());
      h.f64(p.rotation.w()).f64(p.rotation.x()).f64(p.rotation.y()).f64(p.rotation.z());
      h.u64(static_cast<std::uint64_t>(p.kind)).f64(p.evaluation);
    }
  }
}
}  // namespace detail

/// The particles of every training object at σ, in parallel over objects.
template <FeatureRelation R>
std::vector<std::vector<Particle<R, Grasp>>> training_particles(
    const std::vector<PipelineObject*>& training, std::size_t sigma, const PipelineConfig& config,
    const LearnConfig& learn) {
  std::vector<std::vector<Particle<R, Grasp>>> objects(training.size());
  parallel_for(
      training.size(),
      [&](std::size_t i) { objects[i] = object_particles<R>(*training[i], sigma, config, learn); },
      config.threads, 1);
  return objects;
}

/// The two-stage analysis of §4.2.2 (learning/two_stage.hpp) on particles of
/// the training objects: stage 1 per object, the support filter at the
/// learn.support_level quantile, stage 2 on the pooled survivors. The
/// database is cached under config.cache_dir keyed by the particles and the
/// learning parameters.
/// @throws afford::invalid_argument when fewer than 2 particles exist or none survives.
template <FeatureRelation R>
LearnedModel<R> learn_from_particles(const std::vector<std::vector<Particle<R, Grasp>>>& objects,
                                     const PipelineConfig& config, const LearnConfig& learn) {
  if (!(learn.support_level >= 0.0 && learn.support_level <= 1.0)) {
    throw invalid_argument("support level must be in [0, 1], got " +
                           std::to_string(learn.support_level));
  }
  LearnedModel<R> model;
  model.training_objects = objects.size();
  std::size_t with_t = 0;
  for (const auto& o : objects) {
    model.stage1_particles += o.size();
    if (o.size() >= 2) {
      model.stage1_thresholds +=
          policy_thresholds<R>(std::span<const Particle<R, Grasp>>(o), learn);
      ++with_t;
    }
  }
  if (with_t > 0) model.stage1_thresholds /= static_cast<double>(with_t);
  if (model.stage1_particles < 2) {
    throw invalid_argument("learning " + std::string(relation_traits<R>::name) +
                           ": fewer than 2 particles (no relations near the grasps?)");
  }
  std::filesystem::path cache_file;
  if (!config.cache_dir.empty()) {
    detail::Hasher h;
    h.str("afford-db-v1").str(relation_traits<R>::name).str(learn.key());
    detail::hash_particles<R>(h, objects);
    cache_file = config.cache_dir / "db" / (h.hex() + ".afdb");
    std::error_code ec;
    if (std::filesystem::exists(cache_file, ec)) {
      try {
        model.db = ActionPerceptionDB<R, Grasp>::load(cache_file);
        model.from_cache = true;
        return model;
      } catch (const io_error&) {
        // A damaged cache entry is recomputed and overwritten.
      }
    }
  }
  ScopedStage stage(config.times, "learn");
  TwoStageOptions options;
  options.filter = SupportFilter{SupportFilterKind::quantile, learn.support_level};
  options.threads = config.threads;
  const auto span = std::span<const std::vector<Particle<R, Grasp>>>(objects);
  if (learn.scott) {
    Scott policy;
    policy.multiplier = learn.multiplier;
    model.db = two_stage_analysis<R, Grasp>(span, policy, options).database;
  } else {
    Manual policy;
    policy.multiplier = learn.multiplier;
    model.db = two_stage_analysis<R, Grasp>(span, policy, options).database;
  }
  if (model.db.size() < 1) {
    throw invalid_argument("learning " + std::string(relation_traits<R>::name) +
                           ": no particle survived the support filter");
  }
  if (!cache_file.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(cache_file.parent_path(), ec);
    try {
      model.db.save(cache_file);
    } catch (const io_error&) {
      // Not cached: only costs time next run.
    }
  }
  return model;
}

/// training_particles() then learn_from_particles().
template <FeatureRelation R>
LearnedModel<R> learn_model(const std::vector<PipelineObject*>& training, std::size_t sigma,
                            const PipelineConfig& config, const LearnConfig& learn) {
  return learn_from_particles<R>(training_particles<R>(training, sigma, config, learn), config,
                                 learn);
}

/// The database as voting sees it: P_k = mean E of the DB neighbours
/// (Alg. 3, line 6) or, with database_probability, the mean of their learned P.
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

/// The VotingParams of @p object under @p config and @p learn (locality,
/// seed, the object's random stream, learn.voting_particles per candidate).
inline VotingParams voting_params(const PipelineObject& object, const PipelineConfig& config,
                                  const LearnConfig& learn, unsigned threads) {
  VotingParams vp;
  vp.particles_per_candidate = learn.voting_particles;
  vp.locality_radius = learn.locality_radius;
  vp.seed = config.seed;
  vp.object_id = object.key();
  vp.threads = threads;
  return vp;
}

/// Alg. 3 on one (prepared) test object: its predictions next to its
/// simulated outcomes, ready for the curves.
template <FeatureRelation R>
ObjectPredictions predict_object(const DatabaseVoter<R>& db, PipelineObject& object,
                                 std::size_t sigma, const PipelineConfig& config,
                                 const LearnConfig& learn, unsigned threads,
                                 std::vector<CandidatePrediction>* details = nullptr) {
  const std::vector<R> rel = relations_of<R>(object, sigma, config);
  ScopedStage stage(config.times, "vote");
  auto pred = vote<R, Grasp>(db, std::span<const R>(rel), std::span<const Grasp>(object.grasps),
                             voting_params(object, config, learn, threads));
  ObjectPredictions o = object_predictions(object, pred);
  if (details != nullptr) *details = std::move(pred);
  return o;
}

/// predict_object() for several voting-particle counts at once (vote_counts:
/// the same predictions as one predict_object() per count, drawn and
/// queried once). Result i belongs to @p counts[i].
template <FeatureRelation R>
std::vector<ObjectPredictions> predict_object_counts(const DatabaseVoter<R>& db,
                                                     PipelineObject& object, std::size_t sigma,
                                                     const PipelineConfig& config,
                                                     const LearnConfig& learn, unsigned threads,
                                                     std::span<const std::size_t> counts) {
  const std::vector<R> rel = relations_of<R>(object, sigma, config);
  ScopedStage stage(config.times, "vote");
  const auto per_count =
      vote_counts<R, Grasp>(db, std::span<const R>(rel), std::span<const Grasp>(object.grasps),
                            voting_params(object, config, learn, threads), counts);
  std::vector<ObjectPredictions> out;
  for (const auto& pred : per_count) out.push_back(object_predictions(object, pred));
  return out;
}

/// Result of the direct proposition on one object.
struct DirectOutcome {
  std::size_t proposals = 0;  ///< grasps proposed (and simulated)
  double success = 0.0;       ///< mean E of those with a verdict (0 when none)
  std::size_t evaluated = 0;  ///< proposals with a verdict
};

/// §4.3.1 on one object: propose grasps from the model, simulate them (cached).
template <FeatureRelation R>
DirectOutcome direct_object(const LearnedModel<R>& model, PipelineObject& object, std::size_t sigma,
                            const PipelineConfig& config, const LearnConfig& learn,
                            unsigned threads) {
  const std::vector<R> rel = relations_of<R>(object, sigma, config);
  std::vector<ProposedAction> proposals;
  {
    ScopedStage stage(config.times, "direct");
    DirectParams dp = learn.direct;
    dp.seed = config.seed;
    dp.object_id = object.key();
    dp.threads = threads;
    proposals = propose_actions<R, Grasp>(model.db.particles(), model.db.evaluations(),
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
  simulate_grasps(object.mesh, grasps, config, threads);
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

// ------------------------------------------------------------- DB files --

/// The relation name a database file was saved with (its header).
/// @throws afford::io_error when @p path is not a readable database.
inline std::string database_relation(const std::filesystem::path& path) {
  return read_database_header(path).relation;
}

/// What a database was learned with: `learn` stores it in the database's
/// metadata (ActionPerceptionDB::metadata(), "key=value" lines), so
/// predict and evaluate rebuild relations at the same σ. Databases of
/// format version 1 kept it beside them in DB.meta, which is still read.
struct DatabaseMeta {
  std::string relation;
  std::size_t sigma = 5;
  double locality_radius = 0.12;
  std::string note;  ///< free text (sets, objects, thresholds)
};

/// The "key=value" lines of @p m (the metadata text learn saves).
inline std::string format_database_meta(const DatabaseMeta& m) {
  std::ostringstream out;
  out.precision(17);
  out << "relation=" << m.relation << "\nsigma=" << m.sigma
      << "\nlocality_radius=" << m.locality_radius << "\nnote=" << m.note << "\n";
  return out.str();
}

/// Parses format_database_meta() text; unknown keys are ignored.
/// @param source names the text in messages (file, line, field).
/// @throws afford::io_error naming the line of a malformed entry, or a σ
///         outside [1, 1000].
inline DatabaseMeta parse_database_meta(const std::string& text, const std::string& source) {
  DatabaseMeta m;
  std::istringstream in(text);
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) throw io_error(where(source, n) + ": expected key=value");
    const std::string key = line.substr(0, eq);
    const std::string value = line.substr(eq + 1);
    try {
      if (key == "relation") m.relation = value;
      if (key == "sigma") m.sigma = static_cast<std::size_t>(std::stoul(value));
      if (key == "locality_radius") m.locality_radius = std::stod(value);
      if (key == "note") m.note = value;
    } catch (const std::exception&) {
      throw io_error(where(source, n, key) + ": bad value '" + value + "'");
    }
  }
  if (m.sigma == 0 || m.sigma > 1000) {
    throw io_error(source + ": field 'sigma' must be in [1, 1000]");
  }
  return m;
}

/// The legacy side file of a version-1 database: DB.meta.
inline std::filesystem::path meta_path(const std::filesystem::path& db) {
  return std::filesystem::path(db.string() + ".meta");
}

/// What the database at @p db, whose header is @p header, was learned with:
/// its own metadata, else (a version-1 file) DB.meta beside it; std::nullopt
/// when neither exists.
/// @throws afford::io_error for malformed metadata.
inline std::optional<DatabaseMeta> read_database_meta(const std::filesystem::path& db,
                                                      const DatabaseHeader& header) {
  if (!header.metadata.empty()) {
    return parse_database_meta(header.metadata, db.string() + " (metadata)");
  }
  std::ifstream in(meta_path(db));
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  return parse_database_meta(text.str(), meta_path(db).string());
}

/// read_database_meta() reading the header of @p db itself.
/// @throws afford::io_error for an unreadable database or malformed metadata.
inline std::optional<DatabaseMeta> read_database_meta(const std::filesystem::path& db) {
  return read_database_meta(db, read_database_header(db));
}

/// A user mesh as a pipeline object: loaded (OBJ/STL/PLY, × scale) and
/// centred on its volume centroid (the sensors look at the origin).
/// @param shift receives the translation applied (mesh_original = mesh + (−shift)).
inline PipelineObject user_object(const TriangleMesh& mesh, const std::string& name,
                                  const std::string& set, int id, Eigen::Vector3d* shift) {
  PipelineObject p;
  p.name = name;
  p.set = set;
  p.category = name;
  p.id = id;
  p.fold = id % 2;
  p.mesh = mesh;
  const MeshReport report = validate(p.mesh, name);
  Eigen::Vector3d c = report.closed() ? p.mesh.volume_centroid() : Eigen::Vector3d::Zero();
  if (!report.closed() || !c.allFinite()) {
    const auto box = p.mesh.bounding_box();
    c = box.center();
  }
  for (auto& v : p.mesh.vertices) v -= c;
  if (shift != nullptr) *shift = -c;
  return p;
}

}  // namespace afford::cli
