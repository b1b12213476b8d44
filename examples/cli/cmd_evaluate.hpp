// SPDX-License-Identifier: MIT
/// @file
/// `afford evaluate`: a learned database on the user's own meshes. Each
/// mesh's candidate grasps are simulated (the ground truth E) and predicted
/// by voting (Alg. 3); the selection-threshold curves (§6.2), a per-object
/// table, summary.csv and a short report are written, with the geometric
/// rule scored beside random chance, the learned P fused with the rule's
/// score (learning × rule, F = P · s, evaluation/baselines/fusion.hpp) and, when
/// asked, the result at a selection fixed in advance (a rank level ρ or a
/// threshold τ).
#pragma once

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/core/csv.hpp"
#include "afford/core/output_check.hpp"
#include "afford/evaluation/baselines/fusion.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/evaluation/rank_selection.hpp"
#include "afford/learning/database.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "db_options.hpp"
#include "experiment.hpp"
#include "io_checks.hpp"
#include "learn_choice.hpp"
#include "mpi/evaluate.hpp"
#include "mpi/ranks.hpp"
#include "pipeline_flags.hpp"
#include "plot.hpp"
#include "progress.hpp"
#include "scene/mesh_loader.hpp"
#include "scored_selection.hpp"

namespace afford::cli {

namespace detail_evaluate {

inline constexpr const char* help_text =
    R"(usage: afford evaluate --db DB (--meshes DIR | --set S [--fold K]) --out DIR2
                       [--scale S] [--sigma S]
                       [--test-frames F] [--voting-particles K] [--cache DIR]
                       [--no-cache] [--seed N] [--threads N] [--quiet]
                       [--select-level RHO | --select-tau T] [--density D]
                       [--hand parallel|sdh2]

For each mesh in DIR (*.obj, *.stl, *.ply, *.off, sorted by name; metres after
--scale): the four simulated depth sensors, sub-features, candidate grasps
on sigma=3 surflings (2 templates x 32 rotations), each simulated with the
ODE simulator as ground truth (cached), and predicted with the database by
voting (Alg. 3). Writes
  DIR2/curve.csv     tau,avg1,avg2,random,coverage,objects_selected,candidates_selected
  DIR2/curve.png     Avg-1 (full), Avg-2 (dashed), random (dashed black),
                     the geometric rule's Avg-1 (grey, dash-dotted)
  DIR2/objects.csv   object,candidates,predicted,random,success_at_top,
                     success_at_chosen,ceiling
  DIR2/summary.csv   set,relation,sigma,method,top_avg1,top_avg2,tau_at_top,random,coverage_at_top
                     (set = the name of DIR); methods voting, rule_baseline (the
                     geometric rule's top point on these meshes, no learning), and
                     selected (the selection recorded in the database, or the one of
                     --select-level / --select-tau: Avg-1, Avg-2 and coverage at that
                     fixed selection; tau_at_top = RHO or T), then appended
                     rule_times_learned (the top point of F = P x s, the learned P
                     times the rule's score, no parameter fitted) and, with a
                     selection, rule_times_learned_selected and rule_selected
                     (F and the rule's score at that same selection)
  DIR2/rule_curve.csv the geometric rule's curve (its score as the prediction)
  DIR2/fused_curve.csv the curve of F = P x s (learning x rule)
  DIR2/REPORT.md     a short report
A second line prints the rule and the fixed selection as key=value, a third
learning x rule (fused_top_avg1= fused_tau= fused_coverage=, and with a
selection fused_selected_avg1= fused_selected_coverage= rule_selected_avg1=
rule_selected_coverage=), a fourth the database's own scorer at its
selection and the ceiling (chosen_avg1= chosen_avg2= chosen_coverage=
chosen_scorer= chosen_selection= chosen_source= ceiling=: the share of
meshes with a successful candidate), also summary.csv's row `chosen` and
its last column `ceiling`.

flags:
  --db DB                a database written by `afford learn` (required)
  --meshes DIR           folder of meshes (or --set)
  --set S                box, round, open or all: the built-in objects instead
  --fold K               with --set: only the objects of fold K (0 or 1)
  --out DIR2             output folder (required; created)
  --scale S              multiplies mesh coordinates (default 1; mm -> m: 0.001)
  --density D            kg/m^3 of the meshes in the simulated hold test (default 500;
                         stated in REPORT.md)
  --sigma S              relation granularity (default: the database's)
  --test-frames F        sigma=3 surflings per object that carry candidates (default 24;
                         --candidate-frames F is the same flag)
  --voting-particles K   voting particles per candidate (default: the database's)
  --cache DIR            cache of simulated grasps (default $XDG_CACHE_HOME/afford,
                         else ~/.cache/afford)
  --no-cache             neither read nor write the cache
  --quiet                no progress lines on stderr
  --db-probability       voting: P_k = mean learned P of the DB neighbours
                         (default: their mean E, Alg. 3)
  --select-level RHO     score this selection fixed in advance instead of the one
                         recorded in the database (afford learn --select-level,
                         --select-tau, --choose-selection): each mesh keeps its top
                         1 - RHO fraction of candidates by P (at least one, ties by
                         candidate index); RHO in [0, 1], e.g. the rank level
                         `afford reproduce` chose on training (chosen_on_training.csv)
  --select-tau T         the same with the absolute threshold P >= T, T in [0, 1]
  --hand H               parallel (default) or sdh2: the hand that executes the
                         candidates, the one the database was learned for (a
                         database of another hand is refused, exit 2); the rule is
                         that hand's (docs/sdh2.md for the SDH-2's); summary.csv's
                         last column `hand` and REPORT.md name it, and with sdh2
                         the fourth line ends with hand=sdh2
  --seed N               base seed (default 1)
  --threads N            worker threads, 0 = all cores (default 0)
  --help                 this text

example:
  afford evaluate --db open_u2b.afdb --meshes ycb_containers/ --out eval_ycb --scale 1
)";

/// @p votes with @p rule's predictions appended as further candidates (the
/// same outcomes): one blob carries both from the rank that prepared the
/// object under mpirun; split_rule() takes them apart again.
inline ObjectPredictions with_rule(ObjectPredictions votes, const ObjectPredictions& rule) {
  votes.predicted.insert(votes.predicted.end(), rule.predicted.begin(), rule.predicted.end());
  votes.evaluated.insert(votes.evaluated.end(), rule.evaluated.begin(), rule.evaluated.end());
  return votes;
}

/// Undoes with_rule(): leaves the votes in @p packed and returns the rule's.
/// @throws afford::io_error when the halves cannot match.
inline ObjectPredictions split_rule(ObjectPredictions& packed) {
  const std::size_t n = packed.predicted.size() / 2;
  if (packed.predicted.size() != 2 * n || packed.evaluated.size() != 2 * n) {
    throw io_error("evaluate: object '" + packed.name + "': rule scores missing from the blob");
  }
  ObjectPredictions rule;
  rule.name = packed.name;
  rule.predicted.assign(packed.predicted.begin() + static_cast<std::ptrdiff_t>(n),
                        packed.predicted.end());
  rule.evaluated.assign(packed.evaluated.begin() + static_cast<std::ptrdiff_t>(n),
                        packed.evaluated.end());
  packed.predicted.resize(n);
  packed.evaluated.resize(n);
  return rule;
}

/// A selection fixed before the meshes are seen (--select-level ρ: per-mesh
/// rank, RankScope::per_object; --select-tau T: P ≥ T; else the one recorded
/// in the database), or none.
struct FixedSelection {
  bool rank = false;                                        ///< ρ (true) or τ (false)
  double value = std::numeric_limits<double>::quiet_NaN();  ///< NaN: no selection asked
  /// Where it comes from: "flag", or the record's source ("given",
  /// "chosen_on_training").
  std::string source = "none";

  [[nodiscard]] bool active() const { return !std::isnan(value); }
  /// The point of @p preds at this selection (NaN figures when inactive).
  [[nodiscard]] CurvePoint apply(const std::vector<ObjectPredictions>& preds) const {
    if (!active()) return nan_point();
    if (rank) return rank_point(preds, value, RankScope::per_object);
    return held_out_point(preds, std::vector<double>(preds.size(), value));
  }
  [[nodiscard]] std::string describe() const {
    const std::string how = source == "flag"                 ? "given on the command line"
                            : source == "chosen_on_training" ? "stored in the database, chosen "
                                                               "on its training objects"
                                                             : "stored in the database";
    return (rank ? "rank level ρ = " : "τ = ") + csv_number(value) + ", " + how;
  }
};

/// --select-level / --select-tau (at most one of them), else the selection
/// recorded in the database (@p record), else none.
/// @throws usage_error for both flags or a value outside [0, 1].
inline FixedSelection fixed_selection(const Args& args, const LearningRecord& record) {
  const auto [kind, value] = selection_flags(args, "evaluate");
  FixedSelection f;
  if (kind != SelectionKind::none) {
    f.rank = kind == SelectionKind::rank;
    f.value = value;
    f.source = "flag";
  } else if (record.selection != SelectionKind::none) {
    f.rank = record.selection == SelectionKind::rank;
    f.value = record.selection_value;
    f.source = selection_source_text(record);
  }
  return f;
}

/// summary.csv's rows after the rule's and the fixed selection's: learning × rule's top
/// point (rule_times_learned) and, with a fixed selection, learning × rule
/// and the rule at it (rule_times_learned_selected, rule_selected;
/// tau_at_top = the selection's ρ or τ).
inline std::string fusion_summary_rows(const std::string& set, const std::string& relation,
                                       std::size_t sigma, const TopPoint& fused_top, double random,
                                       const FixedSelection& fixed, const CurvePoint& fused_fixed,
                                       const CurvePoint& rule_fixed) {
  const std::string head = set + "," + relation + "," + std::to_string(sigma) + ",";
  std::string s = head + "rule_times_learned," + csv_number(fused_top.avg1) + "," +
                  csv_number(fused_top.avg2) + "," + csv_number(fused_top.tau) + "," +
                  csv_number(random) + "," + csv_number(fused_top.coverage) + "\n";
  if (!fixed.active()) return s;
  s += head + "rule_times_learned_selected," + csv_number(fused_fixed.avg1) + "," +
       csv_number(fused_fixed.avg2) + "," + csv_number(fixed.value) + "," + csv_number(random) +
       "," + csv_number(fused_fixed.coverage) + "\n";
  s += set + ",rule,nan,rule_selected," + csv_number(rule_fixed.avg1) + "," +
       csv_number(rule_fixed.avg2) + "," + csv_number(fixed.value) + "," + csv_number(random) +
       "," + csv_number(rule_fixed.coverage) + "\n";
  return s;
}

}  // namespace detail_evaluate

namespace detail_evaluate {

/// What `afford evaluate` was asked, checked before any work.
struct EvaluateRequest {
  std::filesystem::path db_path, dir, out;
  std::vector<std::filesystem::path> mesh_files;  ///< of --meshes
  std::string set;                                ///< the folder's name (or --set's)
  bool builtin = false;                           ///< --set: the built-in objects
  std::string fold;                               ///< --fold with --set (empty: both)
  double scale = 1.0;
  DatabaseRun run;       ///< the database's settings, --sigma and --voting-particles
  FixedSelection fixed;  ///< --select-level / --select-tau, else the database's
  CliPipeline config = make_pipeline();
};

/// Validates every flag of `afford evaluate` before any work: no output in
/// DIR2 is an input, DIR2 can be made, the database is readable (and
/// unlike its training record only with a warning).
/// @throws usage_error or afford::io_error naming the flag or file.
inline EvaluateRequest validate(const Args& args, Progress& progress) {
  namespace fs = std::filesystem;
  EvaluateRequest req;
  req.db_path = args.required("--db");
  // --set S [--fold K]: the built-in objects instead of a folder of meshes.
  req.builtin = check_builtin_test_flags(args);
  req.dir = req.builtin ? fs::path(args.get("--set")) : fs::path(args.required("--meshes"));
  req.out = args.required("--out");
  if (!req.builtin) req.mesh_files = mesh_files(req.dir);
  req.fold = args.get("--fold");
  std::vector<fs::path> inputs = req.mesh_files;
  inputs.push_back(req.db_path);
  refuse_outputs_that_are_inputs(
      "evaluate",
      files_in(req.out, {"curve.csv", "rule_curve.csv", "fused_curve.csv", "objects.csv",
                         "summary.csv", "REPORT.md", "curve.png", "curve.gp", "curve.gnuplot.log"}),
      inputs);
  check_output_directory(req.out);
  req.scale = args.get_double("--scale", 1.0, 1e-9, 1e9);
  req.run = read_database_run(args, req.db_path);
  req.set = folder_set_name(req.dir);
  warn_unlike_training("evaluate", req.run, req.set);
  req.fixed = fixed_selection(args, req.run.record);
  req.config = req.run.config;
  apply_pipeline_flags(args, req.config, progress);
  return req;
}

/// The predictions of every object, in object order.
struct Votes {
  std::vector<ObjectPredictions> preds;  ///< by the database
  std::vector<ObjectPredictions> rule;   ///< by the geometric rule (its score)
  std::size_t db_particles = 0;          ///< the database's size
};

/// The predictions of every object by the database and by the geometric
/// rule; under mpirun object i prepared and voted on by rank i mod N, the
/// result on rank 0 (empty elsewhere).
template <FeatureRelation R>
Votes vote(const EvaluateRequest& req, std::vector<PipelineObject>& objects, Progress& progress) {
  const mpi::Ranks& ranks = mpi::world();
  const CliPipeline& config = req.config;
  const LearnConfig& learn = req.run.learn;
  const std::size_t sigma = req.run.sigma;
  const auto db = ActionPerceptionDB<R, Grasp>::load(req.db_path);
  const DatabaseVoter<R> voter(db, learn.database_probability);
  Votes v;
  v.db_particles = db.size();
  if (ranks.distributed()) {
    v.preds = mpi::spread_predictions(
        ranks, objects,
        [&](std::size_t i) {
          config.prepare(objects[i], 1, true);
          // The rule needs the prepared object, which only this rank has:
          // its scores travel behind the votes (with_rule()).
          return with_rule(
              config.predict<R>(voter, objects[i], sigma, learn, config.options.threads),
              rule_predictions(objects[i], config));
        },
        [&](std::size_t i, std::size_t done, std::size_t of) {
          progress.update("vote", done, of, objects[i].name);
        });
    for (auto& p : v.preds) v.rule.push_back(split_rule(p));
    return v;
  }
  for (std::size_t i = 0; i < objects.size(); ++i) {
    v.preds.push_back(config.predict<R>(voter, objects[i], sigma, learn, config.options.threads));
    progress.update("vote", i + 1, objects.size(), objects[i].name);
  }
  for (const auto& o : objects) {
    v.rule.push_back(rule_predictions(o, config));
  }
  return v;
}

/// The figures of an evaluation: the database's, the rule's and learning ×
/// rule's (F = P · s) curves, their top points and their points at the
/// fixed selection.
struct Scores {
  SelectionCurve curve, rule_curve, fused_curve;
  TopPoint top, rule_top, fused_top;
  CurvePoint at_fixed, fused_fixed, rule_fixed;
  CurvePoint chosen;                      ///< the database's scorer at the fixed selection
  double ceiling = 0;                     ///< share of objects with a successful candidate
  std::vector<double> chosen_per_object;  ///< each object's Avg-1 in `chosen`
};

/// Scores @p preds and @p rule and writes curve.csv, rule_curve.csv and
/// fused_curve.csv.
inline Scores score(const EvaluateRequest& req, const std::vector<ObjectPredictions>& preds,
                    const std::vector<ObjectPredictions>& rule) {
  Scores s;
  s.curve = selection_curve(preds);
  s.top = top_point(s.curve);
  write_curve_csv(req.out / "curve.csv", s.curve);
  s.rule_curve = selection_curve(rule);
  s.rule_top = top_point(s.rule_curve);
  write_curve_csv(req.out / "rule_curve.csv", s.rule_curve);
  s.at_fixed = req.fixed.apply(preds);
  // Learning × rule (F = P · s), at its top and at the fixed selection,
  // with the rule's score at that selection beside it.
  const std::vector<ObjectPredictions> fused = rule_times_learned(preds, rule);
  s.fused_curve = selection_curve(fused);
  s.fused_top = top_point(s.fused_curve);
  write_curve_csv(req.out / "fused_curve.csv", s.fused_curve);
  s.fused_fixed = req.fixed.apply(fused);
  s.rule_fixed = req.fixed.apply(rule);
  // The database's own scorer at its selection, and the ceiling beside it.
  const auto& chosen_by = by_scorer(req.run.record.scorer, preds, rule, fused);
  s.chosen = req.fixed.apply(chosen_by);
  for (const ObjectPredictions& o : chosen_by)
    s.chosen_per_object.push_back(req.fixed.apply({o}).avg1);
  s.ceiling = success_ceiling(preds);
  return s;
}

/// objects.csv: per object its candidates, the predicted ones, random
/// chance and the success rate of those selected at the top point's τ;
/// appended: the object's part of chosen_avg1 (@p chosen_per_object: its
/// Avg-1 under the database's scorer at its selection, nan without one) and
/// its part of the ceiling (its best E), so that each column's mean over the
/// rows is the printed figure.
inline void write_objects_table(const std::filesystem::path& out,
                                const std::vector<ObjectPredictions>& preds, const TopPoint& top,
                                std::span<const double> chosen_per_object) {
  std::ostringstream objs;
  objs << "object,candidates,predicted,random,success_at_top,success_at_chosen,ceiling\n";
  for (std::size_t j = 0; j < preds.size(); ++j) {
    const ObjectPredictions& p = preds[j];
    std::size_t n_pred = 0;
    double sel = 0.0;
    std::size_t n_sel = 0;
    for (std::size_t k = 0; k < p.predicted.size(); ++k) {
      if (!p.predicted[k]) continue;
      ++n_pred;
      if (*p.predicted[k] >= top.tau - 1e-12) {
        sel += p.evaluated[k];
        ++n_sel;
      }
    }
    objs << csv_field(p.name) << ',' << p.predicted.size() << ',' << n_pred << ','
         << csv_number(random_chance(p)) << ','
         << (n_sel ? csv_number(sel / static_cast<double>(n_sel)) : std::string("nan")) << ','
         << csv_number(chosen_per_object[j]) << ',' << csv_number(success_ceiling({p})) << '\n';
  }
  write_file_atomically(out / "objects.csv", [&](std::ostream& o) { o << objs.str(); });
}

/// summary.csv: the voting and rule_baseline rows, the selected row with a
/// fixed selection, then the learning × rule rows.
inline void write_summary(const EvaluateRequest& req, const Scores& s) {
  const std::string& set = req.set;
  const std::string& relation = req.run.relation;
  const std::size_t sigma = req.run.sigma;
  std::ostringstream summary;
  [&](std::ostream& o) {
    o << summary_header << '\n'
      << set << ',' << relation << ',' << sigma << ",voting," << csv_number(s.top.avg1) << ','
      << csv_number(s.top.avg2) << ',' << csv_number(s.top.tau) << ',' << csv_number(s.curve.random)
      << ',' << csv_number(s.top.coverage) << '\n'
      << set << ",rule,nan,rule_baseline," << csv_number(s.rule_top.avg1) << ','
      << csv_number(s.rule_top.avg2) << ',' << csv_number(s.rule_top.tau) << ','
      << csv_number(s.rule_curve.random) << ',' << csv_number(s.rule_top.coverage) << '\n';
    if (req.fixed.active()) {
      o << set << ',' << relation << ',' << sigma << ",selected," << csv_number(s.at_fixed.avg1)
        << ',' << csv_number(s.at_fixed.avg2) << ',' << csv_number(req.fixed.value) << ','
        << csv_number(s.curve.random) << ',' << csv_number(s.at_fixed.coverage) << '\n';
    }
    o << fusion_summary_rows(set, relation, sigma, s.fused_top, s.fused_curve.random, req.fixed,
                             s.fused_fixed, s.rule_fixed);
    o << chosen_summary_row(set, relation, sigma, s.chosen, req.fixed.value, s.curve.random);
  }(summary);
  write_file_atomically(req.out / "summary.csv", [&](std::ostream& o) {
    o << with_hand_column(with_ceiling_column(summary.str(), s.ceiling), req.run.hand);
  });
}

/// REPORT.md's words for the evaluated objects (after their count).
inline std::string objects_text(const EvaluateRequest& req, double density) {
  std::ostringstream t;
  if (req.builtin) {
    t << " built-in objects of the set `" << req.dir.string() << "`";
    if (!req.fold.empty()) t << ", fold " << req.fold;
    t << " (each weighed at its category's density)";
  } else {
    t << " meshes from `" << req.dir.string() << "` (scale " << req.scale << ", weighed at "
      << csv_number(density) << " kg/m³)";
  }
  return t.str();
}

/// REPORT.md: the database, the meshes and every figure in one table.
inline void write_report(const EvaluateRequest& req, const Scores& s, std::size_t db_particles,
                         std::size_t objects, double density, const PlotResult& plot) {
  const FixedSelection& fixed = req.fixed;
  std::ostringstream r;
  r << "# afford evaluate: " << req.set << "\n\n"
    << "Database `" << req.db_path.string() << "` (" << req.run.relation
    << ", σ = " << req.run.sigma << ", " << db_particles << " particles) on " << objects
    << objects_text(req, density) << ".\n\n"
    << "Hand: " << hand_in_words(req.run.hand)
    << "; its geometric rule: " << rule_in_words(req.run.hand)
    << ", from the sensed sub-features, fixed a priori.\n\n"
    << "| measure | value |\n|---|---|\n"
    << chosen_report_rows(req.run.record, fixed.active() ? fixed.describe() : std::string(),
                          s.chosen, s.ceiling)
    << "| random chance (mean E of all candidates, per object) | " << csv_number(s.curve.random)
    << " |\n| top Avg-1 | " << csv_number(s.top.avg1) << " |\n| Avg-2 at top | "
    << csv_number(s.top.avg2) << " |\n| τ at top | " << csv_number(s.top.tau)
    << " |\n| coverage at top | " << csv_number(s.top.coverage) << " |\n| max Avg-2 (τ) | "
    << csv_number(s.top.max_avg2) << " (" << csv_number(s.top.tau_max_avg2) << ") |\n"
    << "| geometric rule, top Avg-1 (τ) — no learning, τ read off these meshes | "
    << csv_number(s.rule_top.avg1) << " (" << csv_number(s.rule_top.tau) << ") |\n";
  if (fixed.active()) {
    r << "| Avg-1 / Avg-2 / coverage at " << fixed.describe() << " (fixed in advance) | "
      << csv_number(s.at_fixed.avg1) << " / " << csv_number(s.at_fixed.avg2) << " / "
      << csv_number(s.at_fixed.coverage) << " |\n";
  }
  r << "| learning × rule (F = P · s, no parameter fitted), top Avg-1 (τ) — τ read off these "
       "meshes | "
    << csv_number(s.fused_top.avg1) << " (" << csv_number(s.fused_top.tau) << ") |\n";
  if (fixed.active()) {
    r << "| Avg-1 / coverage at the same fixed selection: learning × rule; the rule alone | "
      << csv_number(s.fused_fixed.avg1) << " / " << csv_number(s.fused_fixed.coverage) << "; "
      << csv_number(s.rule_fixed.avg1) << " / " << csv_number(s.rule_fixed.coverage) << " |\n";
  }
  r << "\n"
    << "The top points read τ off these meshes (optimistic); a selection fixed in advance "
       "(--select-level, --select-tau) is the honest figure.\n\n"
    << "Per object: objects.csv; curve: curve.csv"
    << (plot.made ? ", curve.png" : " (no PNG: " + plot.message + ")") << ".\n";
  write_file_atomically(req.out / "REPORT.md", [&](std::ostream& o) { o << r.str(); });
}

/// The four figure lines (voting; the rule and the fixed selection;
/// learning × rule; the database's scorer at its selection and the ceiling).
inline void print_lines(const EvaluateRequest& req, const Scores& s, std::size_t objects) {
  const FixedSelection& fixed = req.fixed;
  std::printf("evaluate: %zu meshes, random=%s top_avg1=%s top_avg2=%s tau=%s coverage=%s -> %s\n",
              objects, csv_number(s.curve.random).c_str(), csv_number(s.top.avg1).c_str(),
              csv_number(s.top.avg2).c_str(), csv_number(s.top.tau).c_str(),
              csv_number(s.top.coverage).c_str(), req.out.string().c_str());
  std::printf("evaluate: rule_top_avg1=%s rule_tau=%s rule_coverage=%s",
              csv_number(s.rule_top.avg1).c_str(), csv_number(s.rule_top.tau).c_str(),
              csv_number(s.rule_top.coverage).c_str());
  if (fixed.active()) {
    std::printf(" %s=%s selected_avg1=%s selected_avg2=%s selected_coverage=%s selection_source=%s",
                fixed.rank ? "select_level" : "select_tau", csv_number(fixed.value).c_str(),
                csv_number(s.at_fixed.avg1).c_str(), csv_number(s.at_fixed.avg2).c_str(),
                csv_number(s.at_fixed.coverage).c_str(), fixed.source.c_str());
  }
  std::printf("\n");
  std::printf("evaluate: fused_top_avg1=%s fused_tau=%s fused_coverage=%s",
              csv_number(s.fused_top.avg1).c_str(), csv_number(s.fused_top.tau).c_str(),
              csv_number(s.fused_top.coverage).c_str());
  if (fixed.active()) {
    std::printf(
        " fused_selected_avg1=%s fused_selected_coverage=%s rule_selected_avg1=%s "
        "rule_selected_coverage=%s",
        csv_number(s.fused_fixed.avg1).c_str(), csv_number(s.fused_fixed.coverage).c_str(),
        csv_number(s.rule_fixed.avg1).c_str(), csv_number(s.rule_fixed.coverage).c_str());
  }
  std::printf("\n");
  std::printf(
      "evaluate: chosen_avg1=%s chosen_avg2=%s chosen_coverage=%s chosen_scorer=%s "
      "chosen_selection=%s chosen_source=%s ceiling=%s%s\n",
      csv_number(s.chosen.avg1).c_str(), csv_number(s.chosen.avg2).c_str(),
      csv_number(s.chosen.coverage).c_str(),
      std::string(format_scorer_kind(req.run.record.scorer)).c_str(),
      fixed.active() ? ((fixed.rank ? "rank:" : "tau:") + csv_number(fixed.value)).c_str() : "none",
      fixed.source.c_str(), csv_number(s.ceiling).c_str(), hand_suffix(req.run.hand).c_str());
}

/// Runs what @p req asks: the meshes loaded and weighed, DIR2 made (rank 0
/// alone makes it and writes: mpi/evaluate.hpp), the objects prepared and
/// voted on, every output written and the figure lines printed.
inline int run(const Args& args, EvaluateRequest& req, Progress& progress) {
  std::vector<PipelineObject> objects = req.builtin
                                            ? builtin_test_objects(args, req.config.options.seed)
                                            : folder_objects(req.mesh_files, req.scale, req.set);
  const double density = apply_density_flag(args, objects, req.config.simulator.params().density);
  make_output_folders(req.out);
  if (!mpi::world().distributed()) req.config.prepare(objects);
  return with_relation(req.run.relation, [&]<class R>() {
    const Votes v = vote<R>(req, objects, progress);
    if (!mpi::world().root()) return 0;
    const Scores s = score(req, v.preds, v.rule);
    const PlotResult plot = plot_curves(req.out / "curve.png",
                                        req.set + ": " + req.run.relation + ", sigma " +
                                            std::to_string(req.run.sigma) + " (voting)",
                                        {{req.run.relation, req.out / "curve.csv"}},
                                        CurveExtras{{}, {{"rule", req.out / "rule_curve.csv"}}});
    write_objects_table(req.out, v.preds, s.top, s.chosen_per_object);
    write_summary(req, s);
    write_report(req, s, v.db_particles, objects.size(), density, plot);
    print_lines(req, s, objects.size());
    if (!plot.made) std::fprintf(stderr, "evaluate: %s\n", plot.message.c_str());
    return 0;
  });
}

}  // namespace detail_evaluate

/// `afford evaluate` (see the help text): parse, validate, run.
inline int cmd_evaluate(const std::vector<std::string>& words) {
  const auto args = parse_subcommand(
      "evaluate", words,
      {{"--db", "--meshes", "--out", "--scale", "--sigma", "--candidate-frames", "--test-frames",
        "--cache", "--seed", "--threads", "--voting-particles", "--select-level", "--select-tau",
        "--density", "--set", "--fold", "--hand"},
       {"--no-cache", "--db-probability", "--quiet"}},
      detail_evaluate::help_text);
  if (!args) return 0;
  Progress progress = subcommand_progress(*args);
  detail_evaluate::EvaluateRequest req = detail_evaluate::validate(*args, progress);
  return detail_evaluate::run(*args, req, progress);
}

}  // namespace afford::cli
