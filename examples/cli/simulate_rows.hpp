// SPDX-License-Identifier: MIT
/// @file
/// The objects of `afford simulate` and their rows: the objects named by
/// --set, --mesh or --meshes, the announced cost, and one object's
/// candidates simulated (with pose noise when asked) as CSV rows and
/// verdicts that travel between MPI ranks as bytes (ObjectRows), per
/// object or, under several ranks, in chunks of one candidate frame.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/action/hand.hpp"
#include "afford/core/atomic_file.hpp"
#include "afford/core/csv.hpp"
#include "afford/core/error.hpp"
#include "afford/core/output_check.hpp"
#include "afford/core/pose.hpp"
#include "afford/core/row_pose.hpp"
#include "afford/geometry/object_sets.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "io_checks.hpp"
#include "mpi/bytes.hpp"
#include "mpi/ranks.hpp"
#include "mpi/simulation.hpp"
#include "mpi/spread.hpp"
#include "ode/pose_noise.hpp"
#include "pipeline_flags.hpp"
#include "progress.hpp"
#include "scene/mesh_loader.hpp"

namespace afford::cli::detail_simulate {

/// Per-template tallies of verdicts.
struct Tally {
  std::size_t usable = 0;
  std::size_t successes = 0;
  [[nodiscard]] double rate() const {
    return usable > 0 ? static_cast<double>(successes) / static_cast<double>(usable) : 0.0;
  }
};

/// One CSV row: the grasp in the mesh's own frame (@p back undoes the
/// centring), the pose as row_xyzq() (@p csv prints 17 significant digits:
/// from_xyzq() of a row, moved back by the centring, is the simulated pose
/// bit for bit). @p robust_e (if not null) is appended as the robust_e column.
inline void write_row(std::ostream& csv, const std::string& object, const Grasp& g,
                      const Eigen::Isometry3d& back, const std::string& reason,
                      const double* robust_e = nullptr) {
  const PoseXyzq p = row_xyzq(back * g.T_world_gripper);
  // "+ 0.0" turns a negative zero into "0".
  csv << csv_field(object) << ',' << name(g.gripper) << ',' << p.position.x() + 0.0 << ','
      << p.position.y() + 0.0 << ',' << p.position.z() + 0.0 << ',' << p.rotation.w() + 0.0 << ','
      << p.rotation.x() + 0.0 << ',' << p.rotation.y() + 0.0 << ',' << p.rotation.z() + 0.0 << ','
      << name(g.outcome) << ',' << csv_field(reason);
  if (robust_e != nullptr) csv << ',' << *robust_e;
  csv << '\n';
}

/// CPU seconds per simulated grasp of @p hand on the 2-core VM with the
/// sustained hold test, the slower of its measured hosts
/// (docs/simulator.md, Throughput: `BM_box_set/1` 4.84 ms, `BM_sdh2_box_set/1`
/// 9.47 ms):
/// the cost model of announce_cost().
[[nodiscard]] constexpr double seconds_per_grasp(Hand hand) {
  return hand == Hand::sdh2 ? 0.0095 : 0.005;
}
/// A hand-sized object has at most a few hundred σ = 3 surflings, so larger
/// --candidate-frames (meaning "all") count as this many.
inline constexpr std::size_t typical_max_frames = 400;

/// Costs announced: estimates the run from its inputs (objects × frames ×
/// grasps per frame, × (1 + trials) with pose noise), warns on stderr past
/// 2 min and refuses past 4 h without --force. Debian's ODE serialises
/// collision, so extra threads count 0.7 each; ranks count fully.
inline void announce_cost(const Args& args, std::size_t objects, std::size_t frames,
                          std::size_t per_frame, std::size_t cap,
                          const std::optional<ode::PoseNoise>& noise, unsigned threads,
                          const mpi::Ranks& ranks, Hand hand) {
  const std::size_t grasps_per_object = std::min(frames, typical_max_frames) * per_frame;
  const double per_object =
      static_cast<double>(cap > 0 ? std::min(cap, grasps_per_object) : grasps_per_object);
  const double trials = noise ? 1.0 + static_cast<double>(noise->trials) : 1.0;
  const double grasps = static_cast<double>(objects) * per_object * trials;
  const double workers = (1.0 + 0.7 * (static_cast<double>(resolve_threads(threads)) - 1.0)) *
                         static_cast<double>(ranks.size());
  const double per_grasp = seconds_per_grasp(hand);
  const double estimate = grasps * per_grasp / workers;
  if (estimate > 4.0 * 3600.0 && !args.has("--force")) {
    throw usage_error("simulate: about " + format_number(grasps) + " grasps would take about " +
                      format_number(std::round(estimate / 3600.0)) + " h (" +
                      format_number(per_grasp * 1000.0) +
                      " ms each); pass --force to run it, or lower --candidate-frames");
  }
  if (estimate > 120.0 && !args.has("--quiet") && ranks.root()) {
    std::fprintf(stderr, "simulate: about %.0f grasps, estimated %.0f min\n", grasps,
                 estimate / 60.0);
  }
}

/// The objects named by --set/--objects, --mesh or --meshes (whose mesh
/// files are @p files), with the translation that takes each back to its
/// mesh's own frame.
inline std::vector<PipelineObject> simulate_objects(const Args& args, std::uint64_t seed,
                                                    const std::vector<std::filesystem::path>& files,
                                                    std::vector<Eigen::Vector3d>& shifts) {
  std::vector<PipelineObject> objects;
  const double scale = args.get_double("--scale", 1.0, 1e-9, 1e9);
  if (args.has("--set")) {
    ObjectSet set{};
    try {
      set = parse_object_set(args.get("--set"));
    } catch (const invalid_argument& e) {
      throw usage_error(std::string("simulate: --set: ") + e.what());
    }
    objects = builtin_objects(set, 0, seed);
    const auto k = static_cast<std::size_t>(
        args.get_int("--objects", static_cast<std::int64_t>(objects.size()), 1,
                     static_cast<std::int64_t>(objects.size())));
    objects.resize(k);
  } else if (args.has("--mesh")) {
    const std::filesystem::path file = args.get("--mesh");
    Eigen::Vector3d shift = Eigen::Vector3d::Zero();
    objects.push_back(
        user_object(load_user_mesh(file, scale), file.stem().string(), "user", 0, &shift));
    shifts.push_back(shift);
  } else {
    const std::filesystem::path dir = args.get("--meshes");
    for (const auto& file : files) {
      Eigen::Vector3d shift = Eigen::Vector3d::Zero();
      objects.push_back(user_object(load_user_mesh(file, scale), file.stem().string(),
                                    folder_set_name(dir), static_cast<int>(objects.size()),
                                    &shift));
      shifts.push_back(shift);
    }
  }
  shifts.resize(objects.size(), Eigen::Vector3d::Zero());
  return objects;
}

/// One candidate's verdict as the tallies need it.
struct Verdict {
  std::size_t gripper = 0;  ///< GripperTemplate as an index
  bool usable = false;      ///< usable_for_training(outcome)
  bool success = false;     ///< outcome == success
  double robust_e = 0.0;    ///< with --pose-noise, else 0
};

/// The result of one object: its CSV rows, its verdicts in row order and
/// its pose-noise counts; as bytes it travels between MPI ranks unchanged
/// (doubles bit for bit).
struct ObjectRows {
  std::string csv;
  std::vector<Verdict> verdicts;
  ode::RobustResult flips;  ///< counts only (robust_e is in verdicts)
  /// ODE's silent LCP failures while simulating the verdicts (not the
  /// perturbed poses): failed solves and grasps with any; `counted` false
  /// when the verdicts came from the cache (no count exists).
  std::uint64_t lcp_steps = 0;
  std::uint64_t lcp_grasps = 0;
  bool counted = true;

  [[nodiscard]] std::string to_bytes() const {
    mpi::ByteWriter w;
    w.str(csv).u64(verdicts.size());
    for (const auto& v : verdicts) {
      w.u64(v.gripper).u64(v.usable ? 1U : 0U).u64(v.success ? 1U : 0U).f64(v.robust_e);
    }
    w.u64(flips.compared).u64(flips.flips).u64(flips.compared_noncolliding);
    w.u64(flips.flips_noncolliding);
    w.u64(lcp_steps).u64(lcp_grasps).u64(counted ? 1U : 0U);
    return w.take();
  }
  [[nodiscard]] static ObjectRows from_bytes(std::string_view bytes) {
    mpi::ByteReader r(bytes);
    ObjectRows o;
    o.csv = r.str();
    o.verdicts.resize(static_cast<std::size_t>(r.u64()));
    for (auto& v : o.verdicts) {
      v.gripper = static_cast<std::size_t>(r.u64());
      if (v.gripper > 1) throw io_error("MPI result blob: bad gripper template");
      v.usable = r.u64() != 0;
      v.success = r.u64() != 0;
      v.robust_e = r.f64();
    }
    o.flips.compared = static_cast<std::size_t>(r.u64());
    o.flips.flips = static_cast<std::size_t>(r.u64());
    o.flips.compared_noncolliding = static_cast<std::size_t>(r.u64());
    o.flips.flips_noncolliding = static_cast<std::size_t>(r.u64());
    o.lcp_steps = r.u64();
    o.lcp_grasps = r.u64();
    o.counted = r.u64() != 0;
    return o;
  }
};

/// The rows and verdicts of @p grasps (simulated; @p reasons their
/// GraspResult::reason) on the object @p name, in the mesh's own frame
/// (@p shift undone); @p robust_e (when not null) the robust E per grasp.
inline ObjectRows object_rows(const std::string& name, std::span<const Grasp> grasps,
                              std::span<const std::string> reasons, const Eigen::Vector3d& shift,
                              const std::vector<double>* robust_e) {
  ObjectRows rows;
  Eigen::Isometry3d back = Eigen::Isometry3d::Identity();
  back.translation() = -shift;
  std::ostringstream csv;
  csv.precision(17);  // every double reads back exactly
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    const double* e = robust_e != nullptr ? &(*robust_e)[i] : nullptr;
    write_row(csv, name, grasps[i], back, reasons[i], e);
    Verdict v;
    v.gripper = static_cast<std::size_t>(grasps[i].gripper);
    v.usable = usable_for_training(grasps[i].outcome);
    v.success = grasps[i].outcome == GraspOutcome::success;
    v.robust_e = e != nullptr ? *e : 0.0;
    rows.verdicts.push_back(v);
  }
  rows.csv = csv.str();
  return rows;
}

/// Senses @p object and returns its candidates (at most @p cap when > 0).
inline std::vector<Grasp> object_candidates(const CliPipeline& config, PipelineObject& object,
                                            std::size_t cap) {
  config.sense_and_extract(object);
  std::vector<Grasp> grasps = config.candidates(object);
  if (cap > 0 && grasps.size() > cap) grasps.resize(cap);
  return grasps;
}

/// Senses @p object, makes its candidates (at most @p cap when > 0) and
/// simulates them over @p threads threads (and at the perturbed poses of
/// @p noise, keyed by the object's index @p oi): its rows, in the mesh's own
/// frame (@p shift undone).
inline ObjectRows simulate_object(const CliPipeline& config, PipelineObject& object,
                                  const Eigen::Vector3d& shift, std::size_t oi, std::size_t cap,
                                  const std::optional<ode::PoseNoise>& noise, unsigned threads) {
  std::vector<Grasp> grasps = object_candidates(config, object, cap);
  std::vector<std::string> reasons;
  // The object's grasps run in this process alone, so the tally's change
  // is theirs (ode::LcpFailureTally).
  const std::uint64_t steps0 = ode::lcp_failure_tally().steps.load();
  const std::uint64_t grasps0 = ode::lcp_failure_tally().grasps.load();
  const bool cached =
      config.simulate(object.mesh, grasps, threads, &reasons, object.density, object.name);
  const std::uint64_t lcp_steps = ode::lcp_failure_tally().steps.load() - steps0;
  const std::uint64_t lcp_grasps = ode::lcp_failure_tally().grasps.load() - grasps0;
  const auto count = [&](ObjectRows rows) {
    rows.lcp_steps = lcp_steps;
    rows.lcp_grasps = lcp_grasps;
    rows.counted = !cached;
    return rows;
  };
  if (!noise || grasps.empty()) {
    return count(object_rows(object.name, grasps, reasons, shift, nullptr));
  }
  std::vector<GraspOutcome> base(grasps.size());
  for (std::size_t i = 0; i < grasps.size(); ++i) base[i] = grasps[i].outcome;
  ode::RobustResult rr =
      ode::evaluate_robust(config.simulator, config.prepare_object(object.mesh, object.density),
                           std::span<const Grasp>(grasps), std::span<const GraspOutcome>(base),
                           *noise, config.options.seed, oi, threads);
  const std::vector<double> robust_e = std::move(rr.robust_e);
  ObjectRows rows = count(object_rows(object.name, grasps, reasons, shift, &robust_e));
  rows.flips = std::move(rr);
  return rows;
}

/// The object rows of spread() under several ranks, the simulation spread
/// in chunks of 2 x 32 candidates (one frame) over the ranks
/// (mpi::spread_simulation): the same bytes, on rank 0, as the per-object
/// tasks give; empty elsewhere.
template <class Done>
std::vector<std::string> spread_rows(const mpi::Ranks& ranks, const CliPipeline& config,
                                     std::vector<PipelineObject>& objects,
                                     const std::vector<Eigen::Vector3d>& shifts, std::size_t cap,
                                     unsigned threads, Done&& done) {
  const mpi::SimulatedCandidates sim = mpi::spread_simulation(
      ranks, config, objects, [&](PipelineObject& o) { return object_candidates(config, o, cap); },
      done, threads, 2 * config.options.candidates.rotations);
  std::vector<std::string> blobs;
  if (!ranks.root()) return blobs;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    ObjectRows rows =
        object_rows(objects[i].name, sim.grasps[i], sim.reasons[i], shifts[i], nullptr);
    rows.lcp_steps = sim.lcp_steps[i];  // summed over the object's chunks
    rows.lcp_grasps = sim.lcp_grasps[i];
    rows.counted = !sim.from_cache[i];
    blobs.push_back(rows.to_bytes());
  }
  return blobs;
}

}  // namespace afford::cli::detail_simulate
