// SPDX-License-Identifier: MIT
/// @file
/// The options shared by the subcommands that apply a saved ActionPerceptionDB
/// (`predict`, `evaluate`): pipeline settings from the flags, and the
/// relation, σ, learning settings and selection the DB was learned with (its
/// LearningRecord; σ and the voting particles overridable by flags).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>

#include "afford/evaluation/curves.hpp"
#include "args.hpp"
#include "pipeline.hpp"

namespace afford::cli {

/// What a command needs to predict with a saved database.
struct DatabaseRun {
  CliPipeline config = make_pipeline();  ///< --seed, --threads, --candidate-frames
  std::string relation;                  ///< the DB's relation name (U1 … U2_beta)
  std::size_t sigma = 5;                 ///< --sigma, else the DB's
  LearnConfig
      learn;  ///< the DB's record (r_loc, voting particles); --voting-particles, --db-probability
  LearningRecord record;  ///< the DB's record as stored (its selection among others)
};

/// A recorded selection as printed in `key=value` lines: "none", "rank:ρ" or "tau:τ".
inline std::string selection_text(SelectionKind kind, double value) {
  if (kind == SelectionKind::none) return "none";
  return std::string(format_selection_kind(kind)) + ":" + csv_number(value);
}

/// Where a recorded selection came from, as printed in `key=value` lines:
/// "none" without one, else "given" or "chosen_on_training".
inline std::string selection_source_text(const LearningRecord& record) {
  if (record.selection == SelectionKind::none) return "none";
  return std::string(format_selection_source(record.selection_source));
}

/// `--select-level RHO` (per-object rank) or `--select-tau T` (absolute
/// threshold) of @p command, at most one; SelectionKind::none without either.
/// @throws usage_error for both or a value outside [0, 1].
inline std::pair<SelectionKind, double> selection_flags(const Args& args,
                                                        const std::string& command) {
  if (args.has("--select-level") && args.has("--select-tau")) {
    throw usage_error(command + ": give --select-level or --select-tau, not both");
  }
  if (args.has("--select-level")) {
    return {SelectionKind::rank, args.get_double("--select-level", 0.0, 0.0, 1.0)};
  }
  if (args.has("--select-tau")) {
    return {SelectionKind::tau, args.get_double("--select-tau", 0.0, 0.0, 1.0)};
  }
  return {SelectionKind::none, 0.0};
}

/// Reads the shared flags and the database's own settings (its
/// LearningRecord); --sigma and --voting-particles override the DB's.
/// @throws afford::io_error when @p db_path is not a readable database.
inline DatabaseRun read_database_run(const Args& args, const std::filesystem::path& db_path) {
  DatabaseRun run;
  run.config.options.seed = static_cast<std::uint64_t>(args.get_int("--seed", 1, 0));
  run.config.options.threads = static_cast<unsigned>(args.get_int("--threads", 0, 0, 1024));
  run.config.options.candidate_frames =
      static_cast<std::size_t>(args.get_int("--candidate-frames", 24, 1, 100000));
  const DatabaseHeader header = read_database_header(db_path);
  run.relation = header.relation;
  run.sigma = args.has("--sigma") ? static_cast<std::size_t>(args.get_int("--sigma", 5, 1, 1000))
                                  : header.record.granularity;
  run.record = header.record;
  run.learn = learn_options_of(header.record);
  run.learn.database_probability = args.has("--db-probability");
  if (args.has("--voting-particles")) {
    run.learn.voting_particles =
        static_cast<std::size_t>(args.get_int("--voting-particles", 16, 1, 100000));
  }
  return run;
}

}  // namespace afford::cli
