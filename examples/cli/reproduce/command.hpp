// SPDX-License-Identifier: MIT
/// @file
/// `afford reproduce`: the paper's experiment matrix on the built-in object
/// sets with 2-fold cross-validation — voting curves (Figs. 22–24), direct
/// proposition (Table 1), support × probability histograms (Fig. 20), the
/// relative-action map (Fig. 25), the support-filter sweep (Figs. 27–28)
/// and Scott vs manual thresholds (Fig. 29) — as CSV, PNG, REPORT.md and
/// summary.csv. The command: its help, its flags parsed into a Reproduction,
/// and the phases run in order.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "../args.hpp"
#include "../hand_flag.hpp"
#include "../mpi/ranks.hpp"
#include "../pipeline_flags.hpp"
#include "../progress.hpp"
#include "afford/core/output_check.hpp"
#include "cells.hpp"
#include "jobs.hpp"
#include "report.hpp"
#include "run.hpp"
#include "tables.hpp"

namespace afford::cli {

namespace reproduce {

inline constexpr const char* help_text =
    R"(usage: afford reproduce --out DIR [--quick] [--cache DIR] [--no-cache]
                        [--sets box,round,open] [--sigmas LIST] [--seed N]
                        [--hand parallel|sdh2]
                        [--threads N] [--multipliers LIST] [--voting-particles LIST]
                        [--paper-scale] [--test-frames N] [--train-frames N]
                        [--particles N] [--sweep-levels LIST]

Runs the paper's experiment matrix on the built-in object sets with 2-fold
cross-validation (learn on fold 0, test on fold 1, and back; every object is
predicted by a database that never saw it):
  box, round: U1 and U2;  open: U1, U1_bhat, U1_beta, U2, U2_bhat, U2_beta;
  sigma in {5, 15, 30} (--quick: sigma = 5, 8 objects per set, fewer
  candidates and particles; about 100 s on 2 cores; the full matrix about
  25 min).
Outputs, under DIR:
  curves/<set>_<relation>_s<sigma>.csv   voting curves (tau,avg1,avg2,random,coverage,...)
  plots/*.png                            Figs. 20, 22-25, 27-29 (gnuplot)
  table1_direct.csv                      direct action proposition (Table 1)
  histograms/*.csv                       support x probability (Fig. 20)
  relative_actions/*.csv                 Fig. 25 scatter and grid
  support_sweep/*.csv                    Figs. 27-28
  thresholds/*.csv                       Fig. 29 (Scott vs manual)
  objects.csv                            per object: candidates, random chance
  selection.csv                          M and voting particles chosen per split
  curves/<set>_rule_baseline.csv         the geometric rule scored as a predictor
  curves/<set>_agnostic_<rel>_s5.csv     one DB learned on every set (several sets), per
                                         relation that votes on every object (U1, U2)
  curves/<set>_agnostic_chosen_s5.csv    that DB with the relation chosen per split
  chosen_on_training.csv                 best relation, sigma, tau and rank levels per
                                         set, chosen per split on its training fold;
                                         then the scorer, selection (rank|tau) and
                                         level chosen on it and the inner Avg-1 that
                                         decided them
  summary.csv                            set,relation,sigma,method,top_avg1,top_avg2,
                                         tau_at_top,random,coverage_at_top,
                                         rule_baseline,template_prior,db_particles,
                                         candidates_per_object; methods voting, direct,
                                         chosen (everything, the selection included,
                                         chosen on training: the headline; each test
                                         object keeps its top 1-rho of candidates by P,
                                         tau_at_top = rho), rule_baseline,
                                         template_prior, template (each one alone),
                                         chosen_tau / chosen_rank / chosen_pooled (the
                                         chosen cells at an absolute tau, a per-object
                                         and a pooled rank level), rule_then_learned /
                                         rule_then_learned_rank (the rule's gate, then
                                         the learned P), agnostic / agnostic_rank
                                         (one DB for every set, its relation chosen
                                         on training, at tau / rho),
                                         rule_baseline_rank (the rule at a per-object
                                         rank), rule_times_learned /
                                         rule_times_learned_rank (the fused predictor
                                         P x s of the learned P and the rule's score,
                                         tau / rho chosen on training),
                                         agnostic_relation / agnostic_relation_rank
                                         (each relation the agnostic DB tried),
                                         chosen_scorer (one per set, last: the scorer
                                         learned P, rule s or learning x rule F = P x s
                                         and its selection rho or tau chosen per split
                                         on training as learn chooses them; relation =
                                         the scorer, learned / rule / fused, fold 0's
                                         first where the splits differ; tau_at_top =
                                         the level, nan where the splits differ)
  REPORT.md                              our numbers next to the paper's
Parameters are fixed in advance or chosen per split by an inner
cross-validation on its training fold (M, voting particles, relation, sigma
and the selection threshold tau of the headline; see REPORT.md), never on a
test fold; the best cell on the test folds is the paper's protocol.
Simulated grasps and learned databases are cached under --cache
(default $XDG_CACHE_HOME/afford, else ~/.cache/afford), keyed by their inputs.

flags:
  --out DIR        output directory (required; created)
  --quick          the reduced matrix (default: full)
  --sets LIST      comma-separated subset of box,round,open (default all three)
  --objects K      objects per set (default all; --quick: 8), for small trial runs
  --sigmas LIST    comma-separated subset of 5,15,30 (default all three;
                   --quick: 5)
  --multipliers LIST
                   the M_m grid of the inner selection (default 2,1.5,3;
                   the first value wins a tie)
  --voting-particles LIST
                   the voting-particle grid of the inner selection
                   (default 16,48,96; --quick: 12,36,72)
  --paper-scale    the paper's scale (full run only): 45000 particles per
                   training object (>= 250k particles in every DB when a
                   training fold has >= 6 objects) and training candidates
                   on every sigma = 3 surfling (--train-frames 0); test
                   objects keep 24 frames (docs/benchmarks.md)
  --test-frames N  sigma = 3 surflings carrying a test object's candidates
                   (voted, scored, the baselines), 0 = every one (default
                   24; --quick: 10); --candidate-frames N is a synonym
  --train-frames N sigma = 3 surflings carrying a training object's
                   candidates (its particles, Alg. 1), 0 = every one
                   (default: the test frames; --paper-scale: 0); the
                   candidates are simulated once for both roles
  --particles N    particles per training object, Alg. 1 (default 10000;
                   --quick: 5000; --paper-scale: 45000)
  --sweep-levels LIST
                   the support levels of the sweep (Figs. 27-28; default the
                   deciles 0,0.1,...,1; --quick: 0,0.5,0.9)
  --hand H         parallel (the two-finger jaw, default) or sdh2 (the
                   three-finger Schunk SDH-2, docs/sdh2.md): the hand that
                   executes every candidate, its geometric rule among the
                   baselines; named in REPORT.md and summary.csv
  --cache DIR      cache directory (default $XDG_CACHE_HOME/afford, else
                   ~/.cache/afford)
  --no-cache       neither read nor write the cache
  --seed N         base seed (default 1)
  --threads N      worker threads, 0 = all cores (default 0)
  --help           this text

example:
  afford reproduce --quick --out results/quick
)";

/// The learning, voting and selection settings of @p run from the flags:
/// fixed in advance (manual thresholds, the learning and voting sizes), or
/// the grids from which M_m and the voting particles are chosen per outer
/// split by an inner cross-validation on its training fold
/// (select_parameters(); the first grid value is the one a tie keeps,
/// docs/results.md).
/// @throws usage_error for a value out of range.
inline void learning_settings(const Args& args, Reproduction& run, bool paper_scale) {
  LearnConfig& learn = run.learn;
  learn.particles_per_object = static_cast<std::size_t>(args.get_int("--particles",
                                                                     run.quick     ? 5000
                                                                     : paper_scale ? 45000
                                                                                   : 10000,
                                                                     1, 10000000));
  learn.voting_particles = run.quick ? 12 : 16;
  learn.direct.min_probability = 0.7;
  learn.direct.min_support_quantile = 0.5;
  learn.direct.max_proposals = run.quick ? 32 : 64;
  SelectionGrid& grid = run.grid;
  grid.multipliers = args.get_double_list("--multipliers", {2.0, 1.5, 3.0}, 0.01, 100.0);
  for (const auto v : args.get_int_list("--voting-particles",
                                        {static_cast<std::int64_t>(learn.voting_particles),
                                         static_cast<std::int64_t>(3 * learn.voting_particles),
                                         static_cast<std::int64_t>(6 * learn.voting_particles)},
                                        1, 100000)) {
    grid.voting_particles.push_back(static_cast<std::size_t>(v));
  }
  learn.multiplier = grid.multipliers.front();
  learn.voting_particles = grid.voting_particles.front();
  run.scott_grid.multipliers = {1.0, 0.5, 2.0};
  run.scott_grid.voting_particles = grid.voting_particles;
}

/// The sets, σ, objects and sweep of @p run's matrix from the flags.
/// @throws usage_error for an unknown set or σ, or a value out of range.
inline void matrix_settings(const Args& args, Reproduction& run) {
  Matrix& matrix = run.matrix;
  if (run.quick) {
    matrix.sigmas = {5};
    matrix.objects_per_set = 8;
    matrix.sweep_levels = {0.0, 0.5, 0.9};
    matrix.sweep_relations = {"U1", "U2_beta"};
  } else {
    matrix.sweep_levels = support_levels(0.1);
    matrix.sweep_relations = Matrix::relations("open");
  }
  if (args.has("--objects")) {
    matrix.objects_per_set = static_cast<std::size_t>(args.get_int("--objects", 8, 2, 100000));
  }
  if (args.has("--sweep-levels")) {
    matrix.sweep_levels = args.get_double_list("--sweep-levels", {}, 0.0, 1.0);
    std::sort(matrix.sweep_levels.begin(), matrix.sweep_levels.end());
  }
  if (args.has("--sigmas")) {
    matrix.sigmas.clear();
    for (const auto v : args.get_int_list("--sigmas", {}, 1, 1000)) {
      if (v != 5 && v != 15 && v != 30) {
        throw usage_error("reproduce: --sigmas: unknown sigma " + std::to_string(v) +
                          " (expected 5, 15, 30)");
      }
      matrix.sigmas.push_back(static_cast<std::size_t>(v));
    }
  }
  if (args.has("--sets")) {
    matrix.sets.clear();
    for (const auto& s : split_list(args.get("--sets"))) {
      if (s != "box" && s != "round" && s != "open") {
        throw usage_error("reproduce: --sets: unknown set '" + s + "' (expected box, round, open)");
      }
      matrix.sets.push_back(s);
    }
  }
}

/// Validates the flags into @p run before any work: the output folder, the
/// scale (--quick, --paper-scale), the pipeline, learning and matrix
/// settings; progress goes to @p progress.
/// @throws usage_error for conflicting or bad flags; afford::io_error for an
///         output folder that cannot be made.
inline void configure(const Args& args, Reproduction& run, Progress& progress) {
  run.out = args.required("--out");
  check_output_directory(run.out);
  run.quick = args.has("--quick");
  const bool paper_scale = args.has("--paper-scale");
  if (run.quick && paper_scale) {
    throw usage_error("reproduce: --quick and --paper-scale exclude each other");
  }
  run.config = make_pipeline(run.quick ? PipelineOptions::quick() : PipelineOptions{});
  apply_hand_flag(args, run.config, "reproduce");
  // --paper-scale: every frame for the training objects, the test objects
  // keep the full run's frames (what the voting costs).
  apply_pipeline_flags(args, run.config, progress, run.config.options.candidate_frames, 0);
  run.config.options.training_frames =
      train_frames_flag(args, paper_scale ? std::optional<std::size_t>(0) : std::nullopt);
  run.config.times = &run.times;
  run.progress = &progress;
  learning_settings(args, run, paper_scale);
  matrix_settings(args, run);
}

/// Runs the phases of @p run in order and writes every output. Under
/// mpirun, ranks other than 0 only take their share of the preparation's
/// simulation and of the cells (docs/distributed.md); rank 0 does the rest
/// and every write. A rank-0 step between collectives that fails (the
/// folder, objects.csv, the baselines) ends every rank (mpi::on_root()), so
/// none waits for ever.
inline int run_reproduction(Reproduction& run) {
  const mpi::Ranks& ranks = mpi::world();
  make_output_folders(run.out, {"curves", "plots", "histograms", "relative_actions",
                                "support_sweep", "thresholds"});
  prepare_sets(run);
  mpi::on_root(ranks, [&] {
    write_objects_csv(run);
    compute_baselines(run);
  });
  if (!ranks.root()) {
    spread_cells(run);
    return 0;
  }
  run_matrix(run);
  choose_on_training(run);
  class_agnostic(run);
  support_sweep(run);
  scott_vs_manual(run);
  write_tables(run);
  const double total = run.elapsed();
  write_report(run, total);
  std::printf("reproduce: %zu cells, %.1f s; wrote %s and %s\n", run.cells.size(), total,
              (run.out / "REPORT.md").string().c_str(), (run.out / "summary.csv").string().c_str());
  for (const auto& n : run.plot_notes) std::fprintf(stderr, "reproduce: %s\n", n.c_str());
  return 0;
}

}  // namespace reproduce

/// `afford reproduce` (see the help text): parse, validate, run.
inline int cmd_reproduce(const std::vector<std::string>& words) {
  const auto args = parse_subcommand(
      "reproduce", words,
      {{"--out", "--cache", "--sets", "--sigmas", "--seed", "--threads", "--multipliers",
        "--voting-particles", "--objects", "--candidate-frames", "--particles", "--sweep-levels",
        "--hand", "--test-frames", "--train-frames"},
       {"--quick", "--no-cache", "--quiet", "--paper-scale"}},
      reproduce::help_text);
  if (!args) return 0;
  Progress progress = subcommand_progress(*args);
  reproduce::Reproduction run;
  reproduce::configure(*args, run, progress);
  return reproduce::run_reproduction(run);
}

}  // namespace afford::cli
