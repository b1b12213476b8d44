// SPDX-License-Identifier: MIT
/// @file
/// `afford reproduce`: the phases that compute results — the objects and
/// their baselines, the voting + direct matrix (Figs. 20, 22–25), the choice
/// on the training folds, the class-agnostic database, the support sweep
/// (Figs. 27–28) and Scott vs manual thresholds (Fig. 29) — each writing its
/// curves, histograms and plots.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "../experiment.hpp"
#include "../mpi/prepare.hpp"
#include "../mpi/ranks.hpp"
#include "../plot.hpp"
#include "afford/core/csv.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/evaluation/histogram.hpp"
#include "afford/evaluation/relative_action_map.hpp"
#include "afford/evaluation/support_sweep.hpp"
#include "jobs.hpp"
#include "run.hpp"

namespace afford::cli::reproduce {

/// 1a. Objects: sense, features, candidates, simulation (under mpirun on
/// every rank, the simulation spread over the ranks: mpi/prepare.hpp).
inline void prepare_sets(Reproduction& run) {
  const mpi::Ranks& ranks = mpi::world();
  for (const auto& set : run.matrix.sets) {
    run.phase_time("prepare " + set, [&] {
      run.objects[set] = builtin_objects(parse_object_set(set), run.matrix.objects_per_set,
                                         run.config.options.seed);
      run.progress->note("preparing " + std::to_string(run.objects[set].size()) + " " + set +
                         " objects");
      if (!ranks.distributed()) {
        run.config.prepare(run.objects[set]);
        return;
      }
      mpi::prepare_everywhere(ranks, run.config, run.objects[set],
                              [&](std::size_t i, std::size_t done, std::size_t of) {
                                run.progress->update("chunks", done, of, run.objects[set][i].name);
                              });
    });
  }
}

/// 1b. objects.csv (after prepare_sets()).
inline void write_objects_csv(const Reproduction& run) {
  {
    std::ostringstream s;
    s << "set,object,category,fold,candidates,dropped,random,cloud_points,subfeatures,from_"
         "cache\n";
    for (const auto& set : run.matrix.sets) {
      for (const auto& o : run.objects.at(set)) {
        s << set << ',' << csv_field(o.name) << ',' << csv_field(o.category) << ',' << o.fold << ','
          << o.grasps.size() << ',' << o.dropped_grasps << ',' << csv_number(o.random_chance())
          << ',' << o.cloud.points.size() << ',' << o.subfeatures.size() << ','
          << (o.grasps_from_cache ? 1 : 0) << '\n';
      }
    }
    write_text(run.out / "objects.csv", s.str());
  }
}

/// 1c. The baselines of every set (geometric rule, template prior), from
/// what the sensors saw and the simulated candidates; the rule's curve.
inline void compute_baselines(Reproduction& run) {
  run.phase_time("baselines", [&] {
    for (const auto& set : run.matrix.sets) {
      SetBaselines b = set_baselines(run.objects.at(set), run.config);
      write_curve_csv(run.out / "curves" / (set + "_rule_baseline.csv"), b.rule.curve);
      run.baselines.emplace(set, std::move(b));
    }
  });
}

/// What a set's curve plots show beside the cells: the rule's curve and
/// the template prior.
[[nodiscard]] inline CurveExtras plot_extras(const Reproduction& run, const std::string& set) {
  CurveExtras e;
  const auto it = run.baselines.find(set);
  if (it == run.baselines.end()) return e;
  e.baselines.push_back({"rule", run.out / "curves" / (set + "_rule_baseline.csv")});
  e.lines.push_back({"template prior", it->second.prior.prior});
  return e;
}

/// 2. The matrix: voting curves and direct proposition per cell
/// (Figs. 20, 22–25).
inline void run_matrix(Reproduction& run) {
  namespace fs = std::filesystem;
  run.phase_time("voting + direct matrix", [&] {
    spread_cells(run);
    for (const auto& set : run.matrix.sets) {
      for (const std::size_t sigma : run.matrix.sigmas) {
        std::vector<CurveSeries> series;
        for (const auto& rel : Matrix::relations(set)) {
          run.progress->update("cells", run.cells.size(), run.matrix_cells(),
                               set + " " + rel + " sigma " + std::to_string(sigma));
          const CellJob job = matrix_job(run, set, rel, sigma);
          const CellOptions& co = job.options;
          CellResult c = take_cell(run, job);
          const fs::path csv =
              run.out / "curves" / (set + "_" + rel + "_s" + std::to_string(sigma) + ".csv");
          write_curve_csv(csv, c.curve);
          series.push_back({rel, csv});
          if (co.keep_database) {
            const auto h = support_probability_histogram(c.supports, c.probabilities);
            const fs::path hcsv = run.out / "histograms" / ("open_" + rel + "_s5.csv");
            write_histogram_csv(hcsv, h);
            run.note_plot(plot_histogram(run.out / "plots" / ("fig20_open_" + rel + "_s5.png"),
                                         "Fig. 20: open, " + rel + ", sigma 5 (fold-0 DB, " +
                                             std::to_string(c.supports.size()) + " particles)",
                                         hcsv));
            if (rel == "U1" || rel == "U1_bhat" || rel == "U1_beta") {
              const fs::path rcsv = run.out / "relative_actions" / ("open_" + rel + "_s5.csv");
              write_relative_actions_csv(rcsv, c.relative_actions);
              write_relative_action_map_csv(
                  run.out / "relative_actions" / ("open_" + rel + "_s5_grid.csv"),
                  relative_action_map(c.relative_actions));
              run.note_plot(plot_relative_actions(
                  run.out / "plots" / ("fig25_open_" + rel + "_s5.png"),
                  "Fig. 25: open, " + rel + ", sigma 5: DB actions around the feature", rcsv,
                  0.12));
            }
            c.supports.clear();
            c.probabilities.clear();
            c.relative_actions.clear();
          }
          run.cells.push_back(std::move(c));
        }
        run.progress->update("cells", run.cells.size(), run.matrix_cells(),
                             set + " sigma " + std::to_string(sigma));
        const std::string fig = set == "box" ? "22" : set == "round" ? "23" : "24";
        run.note_plot(plot_curves(
            run.out / "plots" / ("fig" + fig + "_" + set + "_s" + std::to_string(sigma) + ".png"),
            "Fig. " + fig + ": " + set + " objects, sigma " + std::to_string(sigma) +
                " (voting, 2-fold)",
            series, plot_extras(run, set)));
      }
    }
  });
}

/// 2b. The best relation and σ of each set, chosen per split on its
/// training fold, then on the chosen cell the scorer and its selection
/// (choose_scorers_on_training()).
inline void choose_on_training(Reproduction& run) {
  for (const auto& set : run.matrix.sets) {
    std::vector<const CellResult*> of_set;
    for (const auto& c : run.cells) {
      if (c.set == set) of_set.push_back(&c);
    }
    std::map<std::string, int> fold_of;
    std::map<std::string, std::vector<unsigned char>> gate_of;
    std::map<std::string, ObjectPredictions> rule_of;  // learning × rule (fusion.hpp)
    for (const auto& o : run.objects[set]) {
      fold_of[o.name] = o.fold;
      const auto verdicts = rule_verdicts(o, run.config);
      gate_of[o.name] = rule_gate(verdicts);
      rule_of[o.name] = rule_predictions(o, verdicts);
    }
    TrainingChoice tc = choose_cells_on_training(of_set, fold_of, gate_of, rule_of);
    write_curve_csv(run.out / "curves" / (set + "_chosen_on_training.csv"), tc.curve);
    run.progress->note("choosing the scorer of " + set + " on each training fold");
    run.scorer_choices.emplace_back(
        set,
        choose_scorers_on_training(tc, of_set, run.objects[set], rule_of, run.config, run.learn));
    run.choices.emplace_back(set, std::move(tc));
  }
}

/// @p c restricted to the objects of @p set (named "set/name").
inline CellResult agnostic_part(const CellResult& c, const std::string& set) {
  CellResult part;
  part.set = set;
  part.relation = c.relation;
  part.sigma = c.sigma;
  part.selected = c.selected;
  part.db_particles[0] = c.db_particles[0];
  part.db_particles[1] = c.db_particles[1];
  for (const auto& p : c.predictions) {
    if (p.name.rfind(set + "/", 0) == 0) part.predictions.push_back(p);
  }
  return part;
}

/// The mean DB particles of @p tc's chosen cells among @p parts.
inline double chosen_particles(const TrainingChoice& tc, const std::vector<CellResult>& parts) {
  double sum = 0.0;
  for (const auto& ch : tc.chosen) {
    for (const auto& p : parts) {
      if (p.relation == ch.relation) {
        sum += static_cast<double>(p.db_particles[ch.test_fold == 0 ? 0 : 1]);
      }
    }
  }
  return tc.chosen.empty() ? std::nan("") : sum / static_cast<double>(tc.chosen.size());
}

/// One set's AgnosticRow from the agnostic cells restricted to it
/// (@p parts): the relation chosen per split, and every relation alone.
inline AgnosticRow agnostic_row(const Reproduction& run, const std::string& set,
                                const std::vector<CellResult>& parts) {
  std::map<std::string, int> fold_of;
  std::map<std::string, std::vector<unsigned char>> gate_of;
  for (const auto& o : run.objects.at(set)) {
    fold_of[set + "/" + o.name] = o.fold;
    gate_of[set + "/" + o.name] = rule_gate(o, run.config);
  }
  std::vector<const CellResult*> ptrs;
  for (const auto& p : parts) ptrs.push_back(&p);
  const TrainingChoice tc = choose_cells_on_training(ptrs, fold_of, gate_of);
  AgnosticRow row;
  row.set = set;
  row.sigma = run.agnostic_sigma();
  row.curve = tc.curve;
  row.point = tc.point;
  row.rank_point = tc.rank_point;
  for (const auto& ch : tc.chosen) {
    row.chosen.push_back(ch.relation);
    row.tau.push_back(ch.tau);
    row.rank.push_back(ch.rank_level);
  }
  row.relation = joined_field(row.chosen);
  row.db_particles = chosen_particles(tc, parts);
  for (const auto& p : parts) {
    const TrainingChoice one = choose_cells_on_training({&p}, fold_of, gate_of);
    AgnosticRelation a{p.relation, one.point, one.rank_point, {}, {}, mean_db_particles(p)};
    for (const auto& ch : one.chosen) {
      a.inner_avg1.push_back(ch.inner_avg1);
      a.rank.push_back(ch.rank_level);
    }
    row.each.push_back(std::move(a));
  }
  return row;
}

/// 2c. One database learned per outer split on the training objects of
/// every set (class-agnostic) for each of
/// agnostic_relations(), its parameters, τ and ρ chosen by the inner
/// cross-validation on those objects (inner folds stratified by set), the
/// relation chosen per split by the best inner top Avg-1 as the per-class
/// `chosen` rows are; measured on each set's test fold beside the per-class
/// databases. Needs at least two sets.
inline void class_agnostic(Reproduction& run) {
  if (run.matrix.sets.size() < 2) return;
  run.phase_time("class-agnostic DB", [&] {
    const std::size_t sigma = run.agnostic_sigma();
    std::vector<CellResult> cs;
    for (const auto& rel : agnostic_relations()) {
      run.progress->note("class-agnostic DB " + rel + " sigma " + std::to_string(sigma));
      cs.push_back(take_cell(run, agnostic_job(run, rel)));
    }
    for (const auto& set : run.matrix.sets) {
      std::vector<CellResult> parts;
      for (const auto& c : cs) {
        parts.push_back(agnostic_part(c, set));
        write_curve_csv(
            run.out / "curves" /
                (set + "_agnostic_" + c.relation + "_s" + std::to_string(sigma) + ".csv"),
            selection_curve(parts.back().predictions));
      }
      AgnosticRow row = agnostic_row(run, set, parts);
      write_curve_csv(
          run.out / "curves" / (set + "_agnostic_chosen_s" + std::to_string(sigma) + ".csv"),
          row.curve);
      run.agnostic.push_back(std::move(row));
    }
  });
}

/// 3. Support-filter sweep on the open objects (Figs. 27–28).
inline void support_sweep(Reproduction& run) {
  namespace fs = std::filesystem;
  if (std::find(run.matrix.sets.begin(), run.matrix.sets.end(), "open") != run.matrix.sets.end()) {
    run.phase_time("support sweep (open)", [&] {
      for (const auto& rel : run.matrix.sweep_relations) {
        std::vector<SupportSweepEntry> sweep;
        for (const double level : run.matrix.sweep_levels) {
          run.progress->note("support sweep " + rel + " level " + fmt(level, 1));
          const CellResult c = take_cell(run, sweep_job(run, rel, level));
          SupportSweepEntry e;
          e.level = level;
          e.db_particles = c.db_particles[0] + c.db_particles[1];
          e.curve = c.curve;
          sweep.push_back(std::move(e));
        }
        const fs::path csv = run.out / "support_sweep" / ("open_" + rel + "_s5.csv");
        write_support_sweep_csv(csv, sweep);
        run.note_plot(
            plot_support_sweep(run.out / "plots" / ("fig27_open_" + rel + "_avg1.png"),
                               "Fig. 27: open, " + rel + ", sigma 5, Avg-1 by support level", csv,
                               run.matrix.sweep_levels, 4));
        run.note_plot(
            plot_support_sweep(run.out / "plots" / ("fig28_open_" + rel + "_avg2.png"),
                               "Fig. 28: open, " + rel + ", sigma 5, Avg-2 by support level", csv,
                               run.matrix.sweep_levels, 5));
        run.sweeps.emplace_back(rel, std::move(sweep));
      }
    });
  }
}

/// 4. Scott vs manual thresholds (Fig. 29), σ = 5, the best relation per set.
inline void scott_vs_manual(Reproduction& run) {
  namespace fs = std::filesystem;
  run.phase_time("scott vs manual", [&] {
    for (const auto& set : run.matrix.sets) {
      const std::string rel = Matrix::best_relation(set);
      const CellResult* manual = nullptr;
      for (const auto& c : run.cells) {
        if (c.set == set && c.relation == rel && c.sigma == 5) manual = &c;
      }
      if (manual == nullptr) continue;
      run.progress->note("Scott thresholds " + set + " " + rel);
      const CellResult sc = take_cell(run, scott_job(run, set));
      const fs::path mcsv = run.out / "thresholds" / (set + "_" + rel + "_manual.csv");
      const fs::path scsv = run.out / "thresholds" / (set + "_" + rel + "_scott.csv");
      write_curve_csv(mcsv, manual->curve);
      write_curve_csv(scsv, sc.curve);
      run.note_plot(plot_curves(run.out / "plots" / ("fig29_" + set + "_" + rel + ".png"),
                                "Fig. 29: " + set + ", " + rel + ", sigma 5: manual vs Scott",
                                {{"manual", mcsv}, {"Scott", scsv}}, plot_extras(run, set)));
      run.threshold_rows.push_back({set, rel, top_point(manual->curve), top_point(sc.curve),
                                    manual->curve.random, sc.thresholds, sc.selected});
    }
  });
}

}  // namespace afford::cli::reproduce
