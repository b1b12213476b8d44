// SPDX-License-Identifier: MIT
/// @file
/// The options shared by the subcommands that apply a saved ActionPerceptionDB
/// (`predict`, `evaluate`): pipeline settings from the flags, and the
/// relation, σ, learning settings and selection the DB was learned with (its
/// LearningRecord; σ and the voting particles overridable by flags).
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "afford/evaluation/curves.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "hand_flag.hpp"
#include "mpi/ranks.hpp"
#include "pipeline_flags.hpp"

namespace afford::cli {

/// What a command needs to predict with a saved database.
struct DatabaseRun {
  CliPipeline config = make_pipeline();  ///< --seed, --threads, --candidate-frames
  std::string relation;                  ///< the DB's relation name (U1 … U2_beta)
  std::size_t sigma = 5;                 ///< --sigma, else the DB's
  LearnConfig
      learn;  ///< the DB's record (r_loc, voting particles); --voting-particles, --db-probability
  LearningRecord record;       ///< the DB's record as stored (its selection among others)
  Hand hand = Hand::parallel;  ///< --hand: the hand of config, the one the DB was learned for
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
/// LearningRecord); --sigma and --voting-particles override the DB's;
/// --hand sets the pipeline's hand, which must be the database's.
/// @throws afford::io_error when @p db_path is not a readable database;
///         usage_error for an unknown hand or a database of another hand.
inline DatabaseRun read_database_run(const Args& args, const std::filesystem::path& db_path) {
  DatabaseRun run;
  run.hand = apply_hand_flag(args, run.config, args.command());
  run.config.options.seed = static_cast<std::uint64_t>(args.get_int("--seed", 1, 0));
  run.config.options.threads = static_cast<unsigned>(args.get_int("--threads", 0, 0, 1024));
  run.config.options.candidate_frames = test_frames_flag(args);
  const DatabaseHeader header = read_database_header(db_path);
  run.relation = header.relation;
  run.sigma = args.has("--sigma") ? static_cast<std::size_t>(args.get_int("--sigma", 5, 1, 1000))
                                  : header.record.granularity;
  run.record = header.record;
  require_database_hand(run.record, run.hand, db_path, args.command());
  run.learn = learn_options_of(header.record);
  run.learn.database_probability = args.has("--db-probability");
  if (args.has("--voting-particles")) {
    run.learn.voting_particles =
        static_cast<std::size_t>(args.get_int("--voting-particles", 16, 1, 100000));
  }
  return run;
}

/// The object class a database was learned on: the set of its training
/// record ("set=box …" as `afford learn` writes it: box, round, open, all or
/// a folder's name); empty when the record names none.
inline std::string database_class(const LearningRecord& record) {
  const std::string& t = record.training_objects;
  if (t.rfind("set=", 0) != 0) return {};
  return t.substr(4, t.find(' ') == std::string::npos ? std::string::npos : t.find(' ') - 4);
}

/// Whether @p name is one of the built-in object classes (box, round, open).
inline bool builtin_class(const std::string& name) {
  return name == "box" || name == "round" || name == "open";
}

/// The warnings of @p command when it uses a database unlike its training
/// record: --sigma other than the σ it was learned with, or meshes of a
/// built-in class (@p meshes_class: the folder's name) other than the
/// built-in class it was learned on. A folder's name says nothing about
/// the class otherwise, so only built-in class names are compared; a
/// database of every class ("all") fits any. One line per warning.
inline std::vector<std::string> unlike_training(const std::string& command, const DatabaseRun& run,
                                                const std::string& meshes_class) {
  std::vector<std::string> lines;
  if (run.sigma != run.record.granularity) {
    lines.push_back("afford " + command + ": warning: --sigma " + std::to_string(run.sigma) +
                    " differs from the sigma " + std::to_string(run.record.granularity) +
                    " the database was learned with: relations built at another granularity "
                    "match its particles poorly");
  }
  const std::string learned = database_class(run.record);
  if (builtin_class(learned) && builtin_class(meshes_class) && learned != meshes_class) {
    lines.push_back("afford " + command + ": warning: the database was learned on " + learned +
                    " objects, these meshes are " + meshes_class +
                    " objects (their folder's name): it predicts objects like those it was "
                    "learned on");
  }
  return lines;
}

/// Prints unlike_training() on stderr (rank 0 alone under mpirun).
inline void warn_unlike_training(const std::string& command, const DatabaseRun& run,
                                 const std::string& meshes_class) {
  if (!mpi::world().root()) return;
  for (const auto& line : unlike_training(command, run, meshes_class)) {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
}

}  // namespace afford::cli
