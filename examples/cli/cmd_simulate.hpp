// SPDX-License-Identifier: MIT
/// @file
/// `afford simulate`: the candidate grasps `learn` makes (σ = 3 surflings of
/// the sensed object × both templates × 32 rotations) simulated with the ODE
/// grasp simulator, written as one CSV row per candidate. It runs the
/// pipeline's own stages with the same cache as learn, so simulating first
/// makes a later `learn` with the same flags reuse every verdict.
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
#include "afford/core/atomic_file.hpp"
#include "afford/core/csv.hpp"
#include "afford/core/error.hpp"
#include "afford/core/output_check.hpp"
#include "afford/core/pose.hpp"
#include "afford/geometry/object_sets.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "io_checks.hpp"
#include "mpi/bytes.hpp"
#include "mpi/ranks.hpp"
#include "mpi/simulation.hpp"
#include "mpi/spread.hpp"
#include "ode/hands.hpp"
#include "ode/pose_noise.hpp"
#include "pipeline_flags.hpp"
#include "progress.hpp"
#include "scene/mesh_loader.hpp"
#include "simulate_rows.hpp"

namespace afford::cli {

namespace detail_simulate {

inline constexpr const char* help_text =
    R"(usage: afford simulate (--set box|round|open [--objects K] | --mesh FILE | --meshes DIR)
                       [--scale S] --out GRASPS.csv [--candidate-frames F]
                       [--candidates-per-object N] [--seed S] [--threads T]
                       [--cache DIR] [--no-cache] [--quiet] [--force]
                       [--pose-noise T,R [--trials K]] [--density D]
                       [--hand parallel|sdh2]

Makes the candidate grasps of `afford learn` on every object (paper §5.4):
the object is sensed by the four depth cameras, and on F of its sigma=3
surflings (drawn with the seed) both gripper templates are placed (Top
along the surfling's normal, SidePinch across the surface, approaching
along it) and rotated in 32 steps about the normal.
Each is simulated with the ODE grasp simulator (free-floating, no gravity;
close until the fingers stall, then the hold test of docs/simulator.md).
Verdicts go through the same cache as learn (keyed by the mesh, the poses
and every simulator parameter), so a later `afford learn` with the same
--seed and --candidate-frames reuses them.

Writes GRASPS.csv with one row per candidate:
  object,template,x,y,z,qw,qx,qy,qz,outcome,reason
(pose = T_world_gripper in the mesh's own frame, the grasp frame of
docs/architecture.md, 3.2 Grasp frame: origin between the fingertips,
z = approach, x = closing axis; 17 significant digits, so that a row read
back gives the simulated pose bit for bit and simulating it again gives
its outcome and reason; outcome one
of success, missed, collision, slipped, dropped, timeout,
simulation_failure; E = 1 iff success) and GRASPS.csv.meta.txt with the
gripper geometry, every simulator parameter and each object's density. Prints
  grasps=<n> seconds=<s> grasps_per_second=<r> success_rate=<p>
  success_rate_SidePinch=<p> success_rate_Top=<p>
(success rates = mean E over candidates with a verdict; seconds include
sensing and features; one line). With --pose-noise, every candidate is
also simulated at K poses perturbed in the gripper frame by Gaussian noise
(T metres per axis, R radians per axis of the rotation vector, seeded by
--seed, the same for any --threads); GRASPS.csv gains the column robust_e
(mean success over the perturbed poses) and the line gains
  robust_success_rate=<p> flip_rate=<f> flip_rate_noncolliding=<f>
(flip_rate: share of perturbed verdicts whose E differs from the
unperturbed one; _noncolliding: over candidates not rejected as collision).
Last on the line (and in the meta file):
  lcp_failures=<n> lcp_failure_grasps=<n>
the steps whose LCP solve ODE silently gave up on (forces zeroed for that
step) while simulating the verdicts, and the grasps with any (the same
for any --threads and MPI ranks); nan when verdicts came from the cache.

flags:
  --set NAME                  box, round or open (or --mesh, --meshes)
  --objects K                 only the first K objects of the set (default all)
  --mesh FILE                 one mesh (OBJ, STL, PLY, OFF), metres after --scale
  --meshes DIR                every mesh file directly in DIR
  --scale S                   multiplies mesh coordinates (default 1; mm -> m: 0.001)
  --out FILE                  the CSV to write (required)
  --candidate-frames F        sigma=3 surflings per object that carry candidates
                              (default 24, as learn; each gives 2 x 32 grasps)
  --candidates-per-object N   at most N candidates per object (frames = ceil(N / 64))
  --seed S                    base seed (default 1, as learn)
  --threads T                 simulation threads, 0 = all cores (default 0)
  --top-depth D               Top: fingertip centre D metres beyond the surface point
  --side-pinch-depth D        SidePinch: the same
  --cache DIR                 cache directory (default $XDG_CACHE_HOME/afford, else
                              ~/.cache/afford; --cache-dir DIR is the same flag)
  --no-cache                  neither read nor write the cache
  --quiet                     no progress lines on stderr
  --force                     run even when the estimated time exceeds 4 h
  --pose-noise T,R            robust E under pose noise (see above; e.g. 1e-6,1e-3)
  --trials K                  perturbed poses per candidate (default 8; needs --pose-noise)
  --density D                 kg/m^3 of --mesh/--meshes objects (default 500; a built-in
                              object weighs its category's density, see docs/objects.md)
  --hand H                    parallel (the two-finger jaw, default) or sdh2 (the
                              three-finger Schunk SDH-2, docs/sdh2.md); with sdh2 the
                              line ends with hand=sdh2 and the meta file names it
  --help                      this text

example:
  afford simulate --set open --objects 4 --out open_grasps.csv
)";

/// What `afford simulate` was asked, checked before any work.
struct SimulateRequest {
  std::filesystem::path out, meta_out;
  std::vector<std::filesystem::path> inputs;  ///< the mesh files (--mesh or --meshes)
  CliPipeline config = make_pipeline();
  unsigned threads = 0;
  std::size_t cap = 0;  ///< --candidates-per-object (0: none)
  std::optional<ode::PoseNoise> noise;
  Hand hand = Hand::parallel;  ///< --hand: the hand that executes the templates
};

/// The objects and outputs: exactly one source, the flags that go with it,
/// and no output that is an input or cannot be written.
/// @throws usage_error or afford::io_error naming the flag or file.
inline void source_and_outputs(const Args& args, SimulateRequest& req) {
  const int sources =
      (args.has("--set") ? 1 : 0) + (args.has("--mesh") ? 1 : 0) + (args.has("--meshes") ? 1 : 0);
  if (sources != 1) throw usage_error("simulate: give exactly one of --set, --mesh and --meshes");
  if (args.has("--objects") && !args.has("--set")) {
    throw usage_error("simulate: --objects needs --set");
  }
  if (args.has("--scale") && args.has("--set")) {
    throw usage_error("simulate: --scale applies to --mesh and --meshes only");
  }
  req.out = args.required("--out");
  req.inputs = args.has("--mesh")     ? std::vector<std::filesystem::path>{args.get("--mesh")}
               : args.has("--meshes") ? mesh_files(args.get("--meshes"))
                                      : std::vector<std::filesystem::path>{};
  req.meta_out = std::filesystem::path(req.out) += ".meta.txt";
  refuse_outputs_that_are_inputs("simulate", {req.out, req.meta_out}, req.inputs);
  check_output(req.out, req.inputs);
  check_output(req.meta_out, req.inputs);  // written after the work
  if (args.has("--density") && args.has("--set")) {
    throw usage_error("simulate: --density applies to --mesh and --meshes only");
  }
}

/// The candidates (frames, the cap, the templates' depths) and pose noise.
/// @throws usage_error for a value out of range or a flag without its partner.
inline void candidate_flags(const Args& args, SimulateRequest& req) {
  CliPipeline& config = req.config;
  if (args.has("--candidates-per-object")) {
    req.cap =
        static_cast<std::size_t>(args.get_int("--candidates-per-object", 6400, 1, 10'000'000));
    const std::size_t per_frame = 2 * config.options.candidates.rotations;
    if (!args.has("--candidate-frames")) {
      config.options.candidate_frames = (req.cap + per_frame - 1) / per_frame;
    }
  }
  CandidateParams& cp = config.options.candidates;
  cp.top_depth = args.get_double("--top-depth", cp.top_depth, -0.2, 0.2);
  cp.side_pinch_depth = args.get_double("--side-pinch-depth", cp.side_pinch_depth, -0.2, 0.2);
  if (args.has("--pose-noise")) {
    const auto tr = args.get_double_list("--pose-noise", {}, 0.0, 10.0);
    if (tr.size() != 2) throw usage_error("simulate: --pose-noise: expected T,R (two numbers)");
    req.noise = ode::PoseNoise{tr[0], tr[1],
                               static_cast<std::size_t>(args.get_int("--trials", 8, 1, 10000))};
  } else if (args.has("--trials")) {
    throw usage_error("simulate: --trials needs --pose-noise");
  }
}

/// Validates every flag of `afford simulate` before any work (the
/// pipeline's progress goes to @p progress).
/// @throws usage_error or afford::io_error naming the flag or file.
inline SimulateRequest validate(const Args& args, Progress& progress) {
  SimulateRequest req;
  source_and_outputs(args, req);
  const std::optional<Hand> hand_named = hand_from_name(args.get("--hand", "parallel"));
  if (!hand_named) throw usage_error("simulate: --hand: expected parallel or sdh2");
  req.hand = *hand_named;
  use_hand(req.config, req.hand);
  apply_pipeline_flags(args, req.config, progress);
  req.threads = req.config.options.threads;
  candidate_flags(args, req);
  return req;
}

/// The tallies of every object's rows, in object order.
struct Totals {
  std::string csv;  ///< GRASPS.csv
  std::size_t total = 0;
  double robust_sum = 0.0;
  ode::RobustResult flips;
  std::uint64_t lcp_steps = 0;  ///< ODE's silent LCP failures (ode::LcpFailureTally)
  std::uint64_t lcp_grasps = 0;
  bool lcp_counted = true;
  Tally all;
  std::array<Tally, 2> per_template{};
};

/// Tallies the objects' rows (ObjectRows bytes, in object order).
inline Totals tally(const std::vector<std::string>& blobs, bool noise) {
  Totals t;
  std::ostringstream csv;
  csv << "object,template,x,y,z,qw,qx,qy,qz,outcome,reason" << (noise ? ",robust_e" : "") << '\n';
  for (const std::string& blob : blobs) {
    const ObjectRows rows = ObjectRows::from_bytes(blob);
    csv << rows.csv;
    t.flips.compared += rows.flips.compared;
    t.flips.flips += rows.flips.flips;
    t.flips.compared_noncolliding += rows.flips.compared_noncolliding;
    t.flips.flips_noncolliding += rows.flips.flips_noncolliding;
    t.lcp_steps += rows.lcp_steps;
    t.lcp_grasps += rows.lcp_grasps;
    t.lcp_counted = t.lcp_counted && rows.counted;
    for (const Verdict& v : rows.verdicts) {
      ++t.total;
      if (!v.usable) continue;
      if (noise) t.robust_sum += v.robust_e;
      for (Tally* each : {&t.all, &t.per_template[v.gripper]}) {
        ++each->usable;
        each->successes += v.success ? 1U : 0U;
      }
    }
  }
  t.csv = csv.str();
  return t;
}

/// GRASPS.csv.meta.txt: the gripper geometry, every simulator parameter,
/// the candidates, each object's density and mass model, the LCP counts
/// and the pose noise.
inline void write_meta(const SimulateRequest& req, const std::vector<PipelineObject>& objects,
                       const Totals& t) {
  const CliPipeline& config = req.config;
  const CandidateParams& cp = config.options.candidates;
  write_file_atomically(req.meta_out, [&](std::ostream& o) {
    o << "# afford simulate: gripper geometry and simulator parameters of "
      << req.out.filename().string() << "\n"
      << ode::describe(config.simulator.params()) << "candidate_rotations=" << cp.rotations
      << "\ncandidate_sigma=" << config.options.candidate_sigma
      << "\ncandidate_frames=" << config.options.candidate_frames
      << "\nSidePinch.depth=" << cp.side_pinch_depth << "\nSidePinch.inset=" << cp.side_pinch_inset
      << "\nTop.depth=" << cp.top_depth << "\nseed=" << config.options.seed << "\n"
      << ode::describe_in_words(config.simulator.params());
    for (const PipelineObject& obj : objects) {  // the mass model's density, per object
      o << "density." << obj.name << "="
        << (obj.density > 0.0 ? obj.density : config.simulator.params().density) << "\n";
    }
    for (const PipelineObject& obj : objects) {  // closed: a solid; else a shell
      o << "model." << obj.name << "="
        << (afford::validate(obj.mesh, obj.name).closed() ? "solid" : "shell") << "\n";
    }
    // Steps whose LCP solve ODE gave up on (forces zeroed for that step),
    // and grasps with any; nan where verdicts came from the cache.
    if (t.lcp_counted) {
      o << "lcp_failures=" << t.lcp_steps << "\nlcp_failure_grasps=" << t.lcp_grasps << "\n";
    } else {
      o << "lcp_failures=nan\nlcp_failure_grasps=nan\n";
    }
    if (req.noise) {
      o << "pose_noise_translation=" << req.noise->translation
        << "\npose_noise_rotation=" << req.noise->rotation
        << "\npose_noise_trials=" << req.noise->trials << "\n";
    }
  });
}

/// The figure line (see the help text).
inline void print_line(const Totals& t, bool noise, Hand hand, double seconds) {
  std::printf(
      "grasps=%zu seconds=%.3f grasps_per_second=%.1f success_rate=%.4f "
      "success_rate_SidePinch=%.4f success_rate_Top=%.4f",
      t.total, seconds, seconds > 0.0 ? static_cast<double>(t.total) / seconds : 0.0, t.all.rate(),
      t.per_template[static_cast<std::size_t>(GripperTemplate::side_pinch)].rate(),
      t.per_template[static_cast<std::size_t>(GripperTemplate::top)].rate());
  if (noise) {
    const auto rate = [](std::size_t k, std::size_t n) {
      return n > 0 ? static_cast<double>(k) / static_cast<double>(n) : 0.0;
    };
    std::printf(" robust_success_rate=%.4f flip_rate=%.4f flip_rate_noncolliding=%.4f",
                t.all.usable > 0 ? t.robust_sum / static_cast<double>(t.all.usable) : 0.0,
                rate(t.flips.flips, t.flips.compared),
                rate(t.flips.flips_noncolliding, t.flips.compared_noncolliding));
  }
  if (t.lcp_counted) {
    std::printf(" lcp_failures=%llu lcp_failure_grasps=%llu",
                static_cast<unsigned long long>(t.lcp_steps),
                static_cast<unsigned long long>(t.lcp_grasps));
  } else {
    std::printf(" lcp_failures=nan lcp_failure_grasps=nan");
  }
  if (hand != Hand::parallel) std::printf(" hand=%s", std::string(name(hand)).c_str());
  std::printf("\n");
}

/// Runs what @p req asks. Each object is one task (on rank i mod N under
/// mpirun): its CSV rows and verdicts travel as bytes to rank 0, which
/// tallies them in object order. Under several ranks without --pose-noise
/// the simulation is spread finer, in chunks of one candidate frame
/// (mpi/simulation.hpp), for balance.
inline int run(const Args& args, SimulateRequest& req, Progress& progress) {
  const mpi::Ranks& ranks = mpi::world();
  CliPipeline& config = req.config;
  std::vector<Eigen::Vector3d> shifts;
  std::vector<PipelineObject> objects =
      simulate_objects(args, config.options.seed, req.inputs, shifts);
  // User meshes; built-in objects carry their category's (--density with --set is refused).
  apply_density_flag(args, objects, config.simulator.params().density);
  announce_cost(args, objects.size(), config.options.candidate_frames,
                2 * config.options.candidates.rotations, req.cap, req.noise, req.threads, ranks,
                req.hand);
  const auto t_work = std::chrono::steady_clock::now();  // the figure line's seconds
  const bool chunks = ranks.distributed() && !req.noise;
  if (!chunks) progress.update("objects", 0, objects.size());
  const auto done = [&](std::size_t oi, std::size_t d, std::size_t of) {
    progress.update(chunks ? "chunks" : "objects", d, of, objects[oi].name);
  };
  const std::vector<std::string> blobs =
      chunks ? spread_rows(ranks, config, objects, shifts, req.cap, req.threads, done)
             : mpi::spread(
                   ranks, objects.size(),
                   [&](std::size_t oi) { return "object '" + objects[oi].name + "'"; },
                   [&](std::size_t oi) {
                     return simulate_object(config, objects[oi], shifts[oi], oi, req.cap, req.noise,
                                            req.threads)
                         .to_bytes();
                   },
                   done);
  if (!ranks.root()) return 0;
  const Totals t = tally(blobs, req.noise.has_value());
  write_file_atomically(req.out, [&](std::ostream& o) { o << t.csv; });
  write_meta(req, objects, t);
  print_line(t, req.noise.has_value(), req.hand,
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t_work).count());
  return 0;
}

}  // namespace detail_simulate

/// `afford simulate` (see the help text): parse, validate, run.
inline int cmd_simulate(const std::vector<std::string>& words) {
  std::vector<std::string> w = words;
  for (auto& word : w) {
    if (word == "--cache-dir") word = "--cache";  // the older spelling of the same flag
    if (word.rfind("--cache-dir=", 0) == 0) word = "--cache=" + word.substr(12);
  }
  const auto args = parse_subcommand(
      "simulate", w,
      {{"--set", "--objects", "--mesh", "--meshes", "--scale", "--out", "--candidates-per-object",
        "--candidate-frames", "--seed", "--threads", "--cache", "--top-depth", "--side-pinch-depth",
        "--pose-noise", "--trials", "--density", "--hand"},
       {"--no-cache", "--quiet", "--force"}},
      detail_simulate::help_text);
  if (!args) return 0;
  Progress progress = subcommand_progress(*args);
  detail_simulate::SimulateRequest req = detail_simulate::validate(*args, progress);
  return detail_simulate::run(*args, req, progress);
}

}  // namespace afford::cli
