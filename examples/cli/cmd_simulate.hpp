// SPDX-License-Identifier: MIT
/// @file
/// `afford simulate`: candidate grasps on the objects of a set (or a mesh
/// file) simulated with the ODE grasp simulator, written as one CSV row per
/// candidate, with a cache keyed by every input so reruns are instant.
#pragma once

#include <unistd.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "afford/action/candidates.hpp"
#include "afford/action/grasp.hpp"
#include "afford/core/atomic_file.hpp"
#include "afford/core/error.hpp"
#include "afford/core/hash.hpp"
#include "afford/core/pose.hpp"
#include "afford/core/random.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/simulation/grasp_simulator.hpp"
#include "args.hpp"
#include "ode/grasp_simulator.hpp"
#include "scene/mesh_loader.hpp"

namespace afford::cli {

namespace detail_simulate {

inline constexpr const char* help_text =
    R"(usage: afford simulate (--set box|round|open [--objects K] | --mesh FILE [--scale S])
                       --out GRASPS.csv [--candidates-per-object N] [--seed S]
                       [--threads T] [--no-cache] [--cache-dir DIR]

Makes candidate grasps on every object (paper §5.4: both gripper templates,
SidePinch and Top, placed along the outward normal of surface frames and
rotated in 32 steps about it) and simulates each with the ODE grasp
simulator (free-floating, no gravity; close until the fingers stall, then
pull the object along ±x, ±y, ±z of the hand; success iff it stays between
both fingers within 1 cm and 20 degrees). Surface frames are seeded surface
samples of the mesh (ceil(N / 64) per object).

Writes GRASPS.csv with one row per candidate:
  object,template,x,y,z,qw,qx,qy,qz,outcome,reason
(pose = T_world_gripper in the object's frame, grasp frame of DESIGN.md §2:
origin between the fingertips, z = approach, x = closing axis; outcome one
of success, missed, collision, slipped, dropped, timeout,
simulation_failure; E = 1 iff success) and GRASPS.csv.meta.txt with the
gripper geometry and every simulator parameter. Prints
  grasps=<n> seconds=<s> grasps_per_second=<r> success_rate=<p>
(success_rate = mean E over candidates with a verdict).

flags:
  --set NAME                  box, round or open (or --mesh)
  --objects K                 only the first K objects of the set (default all)
  --mesh FILE                 one mesh (OBJ, STL, PLY, OFF), metres after --scale
  --scale S                   multiplies mesh coordinates (default 1; mm -> m: 0.001)
  --out FILE                  the CSV to write (required)
  --candidates-per-object N   candidates per object (default 6400 = 100 frames x 2 x 32)
  --seed S                    seed of the surface samples (default 1)
  --threads T                 simulation threads, 0 = all cores (default 0)
  --top-depth D               Top: fingertip centre D metres beyond the surface point
                              (default 0.045)
  --side-pinch-depth D        SidePinch: the same (default 0.012)
  --no-cache                  neither read nor write the cache
  --cache-dir DIR             cache directory (default $XDG_CACHE_HOME/afford or
                              ~/.cache/afford)
  --help                      this text

example:
  afford simulate --set open --objects 4 --out open_grasps.csv
)";

/// The cache key hash (core/hash.hpp).
using Fnv = afford::Fnv1a;

/// One object to simulate.
struct Item {
  std::string name;
  std::uint64_t key = 0;  ///< stream key (set and id, or the file name)
  TriangleMesh mesh;
};

}  // namespace detail_simulate

/// Surface frames for candidate grasps: @p count area-uniform surface
/// samples of @p mesh, z = the face's outward normal, x = any_orthogonal(z)
/// (rotation 0 is arbitrary: the 32 rotations cover all). Deterministic for
/// (seed, object_key). This is the seam where σ = 3 surflings replace raw
/// samples (the full pipeline uses the surflings' poses).
inline std::vector<Eigen::Isometry3d> surface_sample_frames(const TriangleMesh& mesh,
                                                            std::size_t count, std::uint64_t seed,
                                                            std::uint64_t object_key) {
  RandomStream rng(seed, {0x73616d706c65ULL /* "sample" */, object_key});
  const PointCloud samples = sample_surface(mesh, count, rng);
  std::vector<Eigen::Isometry3d> frames;
  frames.reserve(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Vector3d& n = samples.normals[i];
    if (!(n.squaredNorm() > 0.5)) continue;  // degenerate face: no normal
    frames.push_back(make_pose(samples.points[i], n, any_orthogonal(n)));
  }
  return frames;
}

/// The default cache directory: $XDG_CACHE_HOME/afford, else ~/.cache/afford,
/// else empty (no cache).
inline std::filesystem::path default_cache_dir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x != '\0') {
    return std::filesystem::path(x) / "afford";
  }
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0') {
    return std::filesystem::path(h) / ".cache" / "afford";
  }
  return {};
}

namespace detail_simulate {

/// Reads a cache file of "outcome,reason" lines; nullopt when absent,
/// damaged or of another length.
inline std::optional<std::vector<std::pair<GraspOutcome, std::string>>> read_cache(
    const std::filesystem::path& path, std::size_t expected) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::string line;
  if (!std::getline(in, line) || line != "afford-simulate-cache-1") return std::nullopt;
  std::vector<std::pair<GraspOutcome, std::string>> out;
  out.reserve(expected);
  while (std::getline(in, line)) {
    const auto comma = line.find(',');
    if (comma == std::string::npos) return std::nullopt;
    const auto o = grasp_outcome_from_name(std::string_view(line).substr(0, comma));
    if (!o) return std::nullopt;
    out.emplace_back(*o, line.substr(comma + 1));
  }
  if (out.size() != expected) return std::nullopt;
  return out;
}

}  // namespace detail_simulate

/// Entry point of `afford simulate` (see the help text).
inline int cmd_simulate(const std::vector<std::string>& words) {
  namespace ds = detail_simulate;
  Args args("simulate",
            {"--set", "--objects", "--mesh", "--scale", "--out", "--candidates-per-object",
             "--seed", "--threads", "--cache-dir", "--top-depth", "--side-pinch-depth"},
            {"--no-cache"});
  args.parse(words);
  if (args.help()) {
    std::cout << ds::help_text;
    return 0;
  }
  if (args.has("--set") == args.has("--mesh")) {
    throw usage_error("simulate: give exactly one of --set and --mesh");
  }
  const std::filesystem::path out = args.required("--out");
  const auto per_object =
      static_cast<std::size_t>(args.get_int("--candidates-per-object", 6400, 1, 10'000'000));
  const auto seed = static_cast<std::uint64_t>(args.get_int("--seed", 1, 0));
  const auto threads = static_cast<unsigned>(args.get_int("--threads", 0, 0, 1024));

  std::vector<ds::Item> items;
  if (args.has("--set")) {
    ObjectSet set{};
    try {
      set = parse_object_set(args.get("--set"));
    } catch (const invalid_argument& e) {
      throw usage_error(std::string("simulate: --set: ") + e.what());
    }
    std::vector<Object> objects = make_object_set(set);
    const auto k = static_cast<std::size_t>(
        args.get_int("--objects", static_cast<std::int64_t>(objects.size()), 1,
                     static_cast<std::int64_t>(objects.size())));
    for (std::size_t i = 0; i < k; ++i) {
      ds::Item it;
      it.name = objects[i].info.name;
      it.key = ds::Fnv().str(format_object_set(set)).u64(static_cast<std::uint64_t>(i)).value();
      it.mesh = std::move(objects[i].mesh);
      items.push_back(std::move(it));
    }
  } else {
    if (args.has("--objects")) throw usage_error("simulate: --objects needs --set");
    const std::filesystem::path file = args.get("--mesh");
    ds::Item it;
    it.mesh = scene::load_mesh(file, args.get_double("--scale", 1.0, 1e-9, 1e9));
    it.name = file.stem().string();
    it.key = ds::Fnv().str(it.name).value();
    items.push_back(std::move(it));
  }
  std::filesystem::path cache_dir;
  if (!args.has("--no-cache")) {
    cache_dir = args.has("--cache-dir") ? std::filesystem::path(args.get("--cache-dir"))
                                        : default_cache_dir();
  }

  const ode::SimulatorParams params;
  CandidateParams candidate_params;
  candidate_params.top_depth =
      args.get_double("--top-depth", candidate_params.top_depth, -0.2, 0.2);
  candidate_params.side_pinch_depth =
      args.get_double("--side-pinch-depth", candidate_params.side_pinch_depth, -0.2, 0.2);
  const ode::OdeGraspSimulator sim(params);
  const std::string description = ode::describe(params);
  const bool progress = ::isatty(STDERR_FILENO) != 0;
  const auto t0 = std::chrono::steady_clock::now();

  std::ostringstream csv;
  csv.precision(9);
  csv << "object,template,x,y,z,qw,qx,qy,qz,outcome,reason\n";
  std::size_t total = 0, usable = 0, successes = 0, simulated = 0;
  for (std::size_t oi = 0; oi < items.size(); ++oi) {
    const ds::Item& item = items[oi];
    const std::size_t frame_count = (per_object + 63) / 64;
    const auto frames = surface_sample_frames(item.mesh, frame_count, seed, item.key);
    std::vector<Grasp> grasps =
        make_candidates(std::span<const Eigen::Isometry3d>(frames), candidate_params);
    if (grasps.size() > per_object) grasps.resize(per_object);

    ds::Fnv h;
    h.str(description).str("candidates-1");
    h.u64(item.mesh.vertices.size());
    for (const auto& v : item.mesh.vertices) h.f64(v.x()).f64(v.y()).f64(v.z());
    h.u64(item.mesh.faces.size());
    for (const auto& f : item.mesh.faces) h.u64(f[0]).u64(f[1]).u64(f[2]);
    h.u64(grasps.size());
    for (const auto& g : grasps) {
      const Eigen::Matrix4d& m = g.T_world_gripper.matrix();
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) h.f64(m(r, c));
      }
      h.u64(static_cast<std::uint64_t>(g.gripper));
    }
    const std::filesystem::path cache_file =
        cache_dir.empty() ? std::filesystem::path{} : cache_dir / "simulate" / (h.hex() + ".csv");

    std::vector<std::pair<GraspOutcome, std::string>> verdicts;
    if (!cache_file.empty()) {
      if (auto cached = ds::read_cache(cache_file, grasps.size())) verdicts = std::move(*cached);
    }
    if (verdicts.empty() && !grasps.empty()) {
      const ode::OdeObject object = sim.prepare(item.mesh);
      verdicts.reserve(grasps.size());
      const std::size_t chunk = 1024;
      for (std::size_t begin = 0; begin < grasps.size(); begin += chunk) {
        const std::size_t n = std::min(chunk, grasps.size() - begin);
        const auto results =
            evaluate_batch(sim, object, std::span<const Grasp>(grasps.data() + begin, n), threads);
        for (const auto& r : results) verdicts.emplace_back(r.outcome, r.reason);
        simulated += n;
        if (progress) {
          const double s =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          std::fprintf(stderr, "\rsimulate: object %zu/%zu (%s) %zu/%zu grasps, %.0f grasps/s   ",
                       oi + 1, items.size(), item.name.c_str(), begin + n, grasps.size(),
                       s > 0.0 ? static_cast<double>(simulated) / s : 0.0);
        }
      }
      if (!cache_file.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(cache_file.parent_path(), ec);
        try {
          write_file_atomically(cache_file, [&](std::ostream& o) {
            o << "afford-simulate-cache-1\n";
            for (const auto& [outcome, reason] : verdicts)
              o << name(outcome) << ',' << reason << '\n';
          });
        } catch (const io_error&) {
          // An unwritable cache only costs time on the next run.
        }
      }
    }
    for (std::size_t i = 0; i < grasps.size(); ++i) {
      grasps[i].outcome = verdicts[i].first;
      const PoseXyzq p = to_xyzq(grasps[i].T_world_gripper);
      // "+ 0.0" turns a negative zero into "0".
      csv << item.name << ',' << name(grasps[i].gripper) << ',' << p.position.x() + 0.0 << ','
          << p.position.y() + 0.0 << ',' << p.position.z() + 0.0 << ',' << p.rotation.w() + 0.0
          << ',' << p.rotation.x() + 0.0 << ',' << p.rotation.y() + 0.0 << ','
          << p.rotation.z() + 0.0 << ',' << name(verdicts[i].first) << ',' << verdicts[i].second
          << '\n';
      ++total;
      if (usable_for_training(verdicts[i].first)) {
        ++usable;
        successes += verdicts[i].first == GraspOutcome::success ? 1U : 0U;
      }
    }
  }
  if (progress) std::fprintf(stderr, "\n");
  const std::string text = csv.str();
  write_file_atomically(out, [&](std::ostream& o) { o << text; });
  std::filesystem::path meta = out;
  meta += ".meta.txt";
  write_file_atomically(meta, [&](std::ostream& o) {
    o << "# afford simulate: gripper geometry and simulator parameters of "
      << out.filename().string() << "\n"
      << description << "candidate_rotations=" << candidate_params.rotations
      << "\nSidePinch.depth=" << candidate_params.side_pinch_depth
      << "\nTop.depth=" << candidate_params.top_depth << "\nseed=" << seed << "\n";
  });
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("grasps=%zu seconds=%.3f grasps_per_second=%.1f success_rate=%.4f\n", total, seconds,
              seconds > 0.0 ? static_cast<double>(total) / seconds : 0.0,
              usable > 0 ? static_cast<double>(successes) / static_cast<double>(usable) : 0.0);
  return 0;
}

}  // namespace afford::cli
