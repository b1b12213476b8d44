// SPDX-License-Identifier: MIT
/// @file
/// The flags every pipeline subcommand shares, parsed once: the cache
/// (`--cache DIR`, `--no-cache`, one default location), the threshold policy
/// (`manual:M` / `scott:M`), folders of user meshes (`--meshes DIR
/// --scale S`), progress (`--quiet`), and the preamble of the long
/// subcommands (--seed, --threads, --test-frames / --candidate-frames, the
/// cache and progress on the pipeline: apply_pipeline_flags(); the training
/// frames: train_frames_flag(); output folders made on rank 0:
/// make_output_folders()).
#pragma once

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/core/output_check.hpp"
#include "afford/pipeline/object.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "mesh_folder.hpp"
#include "mpi/ranks.hpp"
#include "mpi/spread.hpp"
#include "progress.hpp"
#include "scene/mesh_loader.hpp"
#include "threshold_flag.hpp"
#include "user_mesh.hpp"

namespace afford::cli {

/// The cache directory every subcommand uses by default:
/// $XDG_CACHE_HOME/afford, else ~/.cache/afford, else ./.cache/afford.
inline std::filesystem::path default_cache_dir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x != '\0') {
    return std::filesystem::path(x) / "afford";
  }
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0') {
    return std::filesystem::path(h) / ".cache" / "afford";
  }
  return std::filesystem::path(".cache") / "afford";
}

/// The cache directory named by `--cache DIR` (default default_cache_dir()),
/// or empty with `--no-cache`. The directory is created; one that cannot be
/// is reported on stderr and the run goes on without a cache.
inline std::filesystem::path cache_dir_flag(const Args& args) {
  if (args.has("--no-cache")) {
    if (args.has("--cache"))
      throw usage_error(args.command() + ": --cache and --no-cache conflict");
    return {};
  }
  std::filesystem::path dir =
      args.has("--cache") ? std::filesystem::path(args.get("--cache")) : default_cache_dir();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir, ec)) {
    std::fprintf(stderr,
                 "afford %s: cache directory %s is not usable (%s); running without cache\n",
                 args.command().c_str(), dir.string().c_str(),
                 ec ? ec.message().c_str() : "not a directory");
    return {};
  }
  return dir;
}

/// Parses a threshold policy `manual:M` (eq. 14) or `scott:M` (eqs. 15–16)
/// into @p learn. @throws usage_error naming the flag.
inline void parse_threshold_flag(const std::string& spec, LearnOptions& learn,
                                 const std::string& command) {
  const ThresholdSpec t = parse_threshold_spec(spec, command);
  learn.scott = t.scott;
  learn.multiplier = t.multiplier;
}

/// `--threshold-scope per-stage|global` (default per-stage): which
/// thresholds the two-stage analysis uses (ThresholdScope).
/// @throws usage_error naming @p command and the bad value.
inline ThresholdScope threshold_scope_flag(const Args& args, const std::string& command) {
  if (!args.has("--threshold-scope")) return ThresholdScope::per_stage;
  const std::string v = args.get("--threshold-scope");
  if (v == "per-stage") return ThresholdScope::per_stage;
  if (v == "global") return ThresholdScope::global;
  throw usage_error(command + ": --threshold-scope expects per-stage or global, got '" + v + "'");
}

/// Every mesh of @p files (mesh_files() of a folder; × @p scale, metres
/// after it) as a pipeline object of set @p set, centred (user_object());
/// folds alternate in file-name order.
inline std::vector<PipelineObject> folder_objects(const std::vector<std::filesystem::path>& files,
                                                  double scale, const std::string& set) {
  std::vector<PipelineObject> objects;
  objects.reserve(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    const TriangleMesh mesh = load_user_mesh(files[i], scale);
    objects.push_back(user_object(mesh, files[i].stem().string(), set, static_cast<int>(i)));
  }
  return objects;
}

/// folder_objects() of every mesh in @p dir (mesh_files()).
inline std::vector<PipelineObject> folder_objects(const std::filesystem::path& dir, double scale,
                                                  const std::string& set) {
  return folder_objects(mesh_files(dir), scale, set);
}

/// `--density D` of user meshes: every object of @p objects weighs D kg/m³.
/// Without the flag they keep 0 (the simulator's default, @p fallback; their
/// grasp cache keys stay those of runs without it). Returns the density the
/// meshes are weighed with.
/// @throws usage_error for a value outside [1e-3, 1e6].
inline double apply_density_flag(const Args& args, std::vector<PipelineObject>& objects,
                                 double fallback) {
  if (!args.has("--density")) return fallback;
  const double density = args.get_double("--density", fallback, 1e-3, 1e6);
  for (auto& o : objects) o.density = density;
  return density;
}

/// Routes the pipeline's progress reports to @p progress (the grasps
/// simulated within an object to Progress::grasps()).
inline void report_progress(CliPipeline& pipeline, Progress& progress) {
  pipeline.progress = [&progress](const PipelineProgress& p) {
    if (p.task == "grasps") {
      progress.grasps(p.item, p.done, p.total);
    } else {
      progress.update(p.task, p.done, p.total, p.item);
    }
  };
}

/// The progress of a long subcommand, from its start: silent with
/// `--quiet` and on every MPI rank but 0.
inline Progress subcommand_progress(const Args& args) {
  return Progress(args.command(), args.has("--quiet") || !mpi::world().root());
}

/// `--test-frames F`, or its synonym `--candidate-frames F`: the σ = 3
/// surflings that carry a test object's candidates (default @p frames, at
/// least @p min_frames; 0 = every one where @p min_frames allows it).
/// @throws usage_error for a value out of range, or both flags with
///         different values.
inline std::size_t test_frames_flag(const Args& args, std::size_t frames = 24,
                                    std::int64_t min_frames = 1) {
  const auto read = [&](const char* flag) {
    return static_cast<std::size_t>(
        args.get_int(flag, static_cast<std::int64_t>(frames), min_frames, 100000));
  };
  const std::size_t test = read("--test-frames");
  if (args.has("--test-frames") && args.has("--candidate-frames") &&
      read("--candidate-frames") != test) {
    throw usage_error(args.command() +
                      ": --test-frames and --candidate-frames name one setting (the test "
                      "objects' candidate frames); give one, or the same value");
  }
  return args.has("--test-frames") ? test : read("--candidate-frames");
}

/// `--train-frames N`: the σ = 3 surflings that carry a training object's
/// candidates (PipelineOptions::training_frames), 0 = every one; without
/// the flag @p fallback (nullopt: the test frames).
/// @throws usage_error for a value out of range.
inline std::optional<std::size_t> train_frames_flag(const Args& args,
                                                    std::optional<std::size_t> fallback = {}) {
  if (!args.has("--train-frames")) return fallback;
  return static_cast<std::size_t>(args.get_int("--train-frames", 0, 0, 100000));
}

/// The suffix of a `key=value` figure line that names the training frames
/// of @p options: empty when unset (the test frames), else
/// " train_frames=N" (0 = every σ = 3 surfling).
inline std::string train_frames_suffix(const PipelineOptions& options) {
  if (!options.training_frames) return {};
  return " train_frames=" + std::to_string(*options.training_frames);
}

/// The pipeline flags the long subcommands share, on @p config: `--seed N`
/// (default 1), `--threads N` (0 = all cores, the default),
/// `--test-frames F` / `--candidate-frames F` (test_frames_flag(), default
/// @p frames, at least @p min_frames) and the cache (`--cache DIR`,
/// `--no-cache`); the pipeline's progress goes to @p progress.
/// @throws usage_error for a value out of range.
inline void apply_pipeline_flags(const Args& args, CliPipeline& config, Progress& progress,
                                 std::size_t frames = 24, std::int64_t min_frames = 1) {
  config.options.seed = static_cast<std::uint64_t>(args.get_int("--seed", 1, 0));
  config.options.threads = static_cast<unsigned>(args.get_int("--threads", 0, 0, 1024));
  config.options.candidate_frames = test_frames_flag(args, frames, min_frames);
  config.cache.directory = cache_dir_flag(args);
  report_progress(config, progress);
}

/// Makes the output folder @p out and its @p subfolders as `mkdir -p` does,
/// on rank 0; its failure ends every rank (no one waits for ever).
/// @throws afford::io_error naming the folder that cannot be made.
inline void make_output_folders(const std::filesystem::path& out,
                                std::initializer_list<const char*> subfolders = {}) {
  mpi::on_root(mpi::world(), [&] {
    make_output_directory(out);
    for (const char* sub : subfolders) make_output_directory(out / sub);
  });
}

}  // namespace afford::cli
