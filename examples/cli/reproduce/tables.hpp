// SPDX-License-Identifier: MIT
/// @file
/// `afford reproduce`: the tables of a run — summary.csv (per cell, then per
/// set the headline, baselines and selection policies), table1_direct.csv,
/// selection.csv and chosen_on_training.csv.
#pragma once

#include <cmath>
#include <cstddef>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "../experiment.hpp"
#include "../hand_flag.hpp"
#include "../scored_selection.hpp"
#include "afford/core/csv.hpp"
#include "matrix.hpp"
#include "run.hpp"

namespace afford::cli::reproduce {

/// The DB particles of the cells a set's TrainingChoice chose, mean over
/// the outer splits.
[[nodiscard]] inline double chosen_db_particles(const Reproduction& run, const std::string& set,
                                                const TrainingChoice& tc) {
  double sum = 0.0;
  for (const auto& ch : tc.chosen) {
    for (const auto& c : run.cells) {
      if (c.set == set && c.relation == ch.relation && c.sigma == ch.sigma) {
        sum += static_cast<double>(c.db_particles[ch.test_fold == 0 ? 0 : 1]);
      }
    }
  }
  return tc.chosen.empty() ? std::nan("") : sum / static_cast<double>(tc.chosen.size());
}

/// One summary.csv row (summary_header + summary_extra_header).
[[nodiscard]] inline std::string summary_row(const Reproduction& run, const std::string& set,
                                             const std::string& relation, const std::string& sigma,
                                             const char* method, const CurvePoint& p, double random,
                                             double db_particles) {
  return set + "," + relation + "," + sigma + "," + method + "," + csv_number(p.avg1) + "," +
         csv_number(p.avg2) + "," + csv_number(p.tau) + "," + csv_number(random) + "," +
         csv_number(p.coverage) + summary_extra(run.baselines.at(set), db_particles) + "\n";
}

/// The relation and σ fields of a set's chosen rows (σ nan when the splits
/// chose different ones).
inline std::pair<std::string, std::string> chosen_fields(const TrainingChoice& tc) {
  std::vector<std::string> rels;
  double sigma = tc.chosen.empty() ? std::nan("") : static_cast<double>(tc.chosen[0].sigma);
  for (const auto& c : tc.chosen) {
    rels.push_back(c.relation);
    if (static_cast<double>(c.sigma) != sigma) sigma = std::nan("");
  }
  return {joined_field(rels), csv_number(sigma)};
}

/// The selection-policy rows of summary.csv (docs/cli.md), per set: the
/// chosen cells under each selection policy (chosen_tau: absolute τ;
/// chosen_rank: per-object rank ρ; chosen_pooled:
/// pooled rank), the rule's gate then the learned P (rule_then_learned:
/// τ; rule_then_learned_rank: ρ), all chosen on training, and the
/// class-agnostic DB at its ρ (agnostic_rank), then the geometric rule at a
/// per-object ρ chosen on training (rule_baseline_rank). tau_at_top holds the τ or ρ
/// applied (nan when the splits differ).
[[nodiscard]] inline std::string selection_policy_rows(const Reproduction& run) {
  std::string s;
  for (const auto& [set, tc] : run.choices) {
    const double db = chosen_db_particles(run, set, tc);
    const auto [rel, sg] = chosen_fields(tc);
    s += summary_row(run, set, rel, sg, "chosen_tau", tc.point, tc.curve.random, db);
    s += summary_row(run, set, rel, sg, "chosen_rank", tc.rank_point, tc.curve.random, db);
    s += summary_row(run, set, rel, sg, "chosen_pooled", tc.pooled_point, tc.curve.random, db);
    s += summary_row(run, set, rel, sg, "rule_then_learned", tc.gated_point, tc.curve.random, db);
    s += summary_row(run, set, rel, sg, "rule_then_learned_rank", tc.gated_rank_point,
                     tc.curve.random, db);
  }
  for (const auto& a : run.agnostic) {
    s += summary_row(run, a.set, a.relation, std::to_string(a.sigma), "agnostic_rank", a.rank_point,
                     a.curve.random, a.db_particles);
  }
  for (const auto& set : run.matrix.sets) {
    const SetBaselines& b = run.baselines.at(set);
    s += summary_row(run, set, "rule", "nan", "rule_baseline_rank", b.rule_rank.point,
                     b.rule.curve.random, std::nan(""));
  }
  return s;
}

/// The learning × rule rows of summary.csv (docs/cli.md), per set: the
/// chosen cells' P fused with the geometric rule's score (F = P · s,
/// afford::rule_times_learned(), fixed a priori) at the τ
/// (rule_times_learned) and the per-object ρ (rule_times_learned_rank)
/// chosen on training by the same inner cross-validation as the chosen
/// rows: does learning add to the rule's ranking?
[[nodiscard]] inline std::string fusion_rows(const Reproduction& run) {
  std::string s;
  for (const auto& [set, tc] : run.choices) {
    const double db = chosen_db_particles(run, set, tc);
    const auto [rel, sg] = chosen_fields(tc);
    s += summary_row(run, set, rel, sg, "rule_times_learned", tc.fused_point, tc.curve.random, db);
    s += summary_row(run, set, rel, sg, "rule_times_learned_rank", tc.fused_rank_point,
                     tc.curve.random, db);
  }
  return s;
}

/// The summary rows of each relation the class-agnostic database tried
/// (docs/cli.md): per set and relation, that
/// relation's database at its τ (agnostic_relation) and its ρ
/// (agnostic_relation_rank), both chosen on training.
[[nodiscard]] inline std::string agnostic_relation_rows(const Reproduction& run) {
  std::string s;
  for (const auto& a : run.agnostic) {
    for (const auto& e : a.each) {
      s += summary_row(run, a.set, e.relation, std::to_string(a.sigma), "agnostic_relation",
                       e.point, a.curve.random, e.db_particles);
      s += summary_row(run, a.set, e.relation, std::to_string(a.sigma), "agnostic_relation_rank",
                       e.rank_point, a.curve.random, e.db_particles);
    }
  }
  return s;
}

/// The set's entry of run.scorer_choices (nullptr when it has none).
[[nodiscard]] inline const ScorerChoiceResult* scorer_choice_of(const Reproduction& run,
                                                                const std::string& set) {
  for (const auto& [s, sc] : run.scorer_choices) {
    if (s == set) return &sc;
  }
  return nullptr;
}

/// The scorers of @p sc's splits as a summary field (joined_field():
/// `learned`, `rule` or `fused`, or fold 0's/fold 1's).
[[nodiscard]] inline std::string scorer_field(const ScorerChoiceResult& sc) {
  std::vector<std::string> names;
  for (const auto& split : sc.splits) names.emplace_back(format_scorer_kind(split.choice.scorer));
  return joined_field(names);
}

/// The `chosen_scorer` rows of summary.csv (docs/cli.md), per set: every
/// test object under the scorer and the selection chosen per split on its
/// training fold (choose_scorers_on_training()); the relation field names
/// the scorer, tau_at_top holds the level applied (τ or ρ; nan when the
/// splits differ), σ and db_particles are the chosen cells'.
[[nodiscard]] inline std::string scorer_choice_rows(const Reproduction& run) {
  std::string s;
  for (const auto& [set, tc] : run.choices) {
    const ScorerChoiceResult* sc = scorer_choice_of(run, set);
    if (sc == nullptr) continue;
    s += summary_row(run, set, scorer_field(*sc), chosen_fields(tc).second, "chosen_scorer",
                     sc->point, tc.curve.random, chosen_db_particles(run, set, tc));
  }
  return s;
}

/// summary.csv: per cell its voting and direct rows, then per set the
/// headline (chosen), the rule baseline, the template prior and each
/// template alone. A field that differs between the two splits (relation,
/// template) lists both, fold 0's first, joined by '/'; a number that
/// differs (σ, τ) or does not apply is nan.
inline void write_summary(const Reproduction& run) {
  std::string s = std::string(summary_header) + "," + summary_extra_header + "\n";
  for (const auto& c : run.cells) s += summary_rows(c, true, &run.baselines.at(c.set));
  for (const auto& [set, tc] : run.choices) {
    const auto [rel, sigma] = chosen_fields(tc);
    s += summary_row(run, set, rel, sigma, "chosen", headline_point(tc), tc.curve.random,
                     chosen_db_particles(run, set, tc));
  }
  for (const auto& a : run.agnostic) {
    s += summary_row(run, a.set, a.relation, std::to_string(a.sigma), "agnostic", a.point,
                     a.curve.random, a.db_particles);
  }
  for (const auto& set : run.matrix.sets) {
    const SetBaselines& b = run.baselines.at(set);
    const double random = b.rule.curve.random;
    s += summary_row(run, set, "rule", "nan", "rule_baseline", b.rule.point, random, std::nan(""));
    std::vector<std::string> templates;
    for (const int k : b.prior.chosen) {
      if (k >= 0) templates.emplace_back(name(static_cast<GripperTemplate>(k)));
    }
    s += summary_row(run, set, joined_field(templates), "nan", "template_prior", b.prior.point,
                     random, std::nan(""));
    for (std::size_t k = 0; k < b.prior.kinds.size(); ++k) {
      CurvePoint p;
      p.avg1 = b.prior.rate[k];
      p.avg2 = p.coverage = p.tau = std::nan("");
      s += summary_row(run, set, std::string(name(static_cast<GripperTemplate>(b.prior.kinds[k]))),
                       "nan", "template", p, random, std::nan(""));
    }
  }
  s += selection_policy_rows(run);
  s += fusion_rows(run);
  s += agnostic_relation_rows(run);
  s += scorer_choice_rows(run);
  std::map<std::string, double> ceilings;  // the appended column: each row's set
  for (const auto& set : run.matrix.sets) ceilings[set] = objects_ceiling(run.objects.at(set));
  write_text(run.out / "summary.csv",
             with_hand_column(with_ceiling_column(s, ceilings), run.config.hand));
}

/// The columns chosen_on_training.csv appends for split @p k of @p sc
/// (with a leading comma; nan without a choice): the scorer, the selection
/// (rank or tau) and its level chosen on the training fold, the inner
/// Avg-1 that won, the best inner Avg-1 of each scorer over the rank
/// levels, the winner's inner top τ and its inner Avg-1 (the alternative
/// to ρ), then the set's Avg-1, Avg-2 and coverage under these choices.
[[nodiscard]] inline std::string scorer_split_fields(const ScorerChoiceResult* sc, std::size_t k) {
  if (sc == nullptr || k >= sc->splits.size()) {
    std::string s = ",nan,nan";
    for (int i = 0; i < 10; ++i) s += ",nan";
    return s;
  }
  const ScorerSplit& p = sc->splits[k];
  std::string s = "," + std::string(format_scorer_kind(p.choice.scorer)) + "," +
                  std::string(format_selection_kind(p.choice.selection)) + "," +
                  csv_number(p.choice.selection_value) + "," + csv_number(p.choice.inner_avg1);
  for (const double v : p.inner_best) s += "," + csv_number(v);
  return s + "," + csv_number(p.inner_tau) + "," + csv_number(p.inner_tau_avg1) + "," +
         csv_number(sc->point.avg1) + "," + csv_number(sc->point.avg2) + "," +
         csv_number(sc->point.coverage);
}

/// 5. summary.csv, table1_direct.csv, selection.csv, chosen_on_training.csv.
inline void write_tables(const Reproduction& run) {
  {
    write_summary(run);
    std::ostringstream t;
    t << "set,relation,sigma,direct_avg1,direct_avg2,direct_pooled,coverage,proposals,paper\n";
    for (const auto& c : run.cells) {
      t << c.set << ',' << c.relation << ',' << c.sigma << ',' << csv_number(c.direct_avg1) << ','
        << csv_number(c.direct_avg2) << ',' << csv_number(c.direct_pooled) << ','
        << csv_number(c.direct_coverage) << ',' << c.direct_proposals << ','
        << csv_number(c.sigma == 5 ? PaperNumbers::table1(c.set, c.relation) : std::nan(""))
        << '\n';
    }
    write_text(run.out / "table1_direct.csv", t.str());
    std::ostringstream sel;
    sel << "set,relation,sigma,policy,test_fold,multiplier,voting_particles,inner_avg1\n";
    auto sel_rows = [&](const std::string& set, const std::string& rel, std::size_t sigma,
                        const char* policy, const std::vector<SelectedParameters>& v) {
      for (const auto& p : v) {
        sel << set << ',' << rel << ',' << sigma << ',' << policy << ',' << p.test_fold << ','
            << csv_number(p.multiplier) << ',' << p.voting_particles << ','
            << csv_number(p.inner_avg1) << '\n';
      }
    };
    for (const auto& c : run.cells) sel_rows(c.set, c.relation, c.sigma, "manual", c.selected);
    for (const auto& row : run.threshold_rows)
      sel_rows(row.set, row.relation, 5, "scott", row.scott_selected);
    write_text(run.out / "selection.csv", sel.str());
    std::ostringstream ch;
    ch << "set,test_fold,relation,sigma,inner_avg1,top_avg1,top_avg2,tau_at_top,random,"
          "coverage_at_top,tau_chosen,chosen_avg1,chosen_avg2,chosen_coverage,rank_level,"
          "rank_avg1,rank_coverage,pooled_level,pooled_avg1,pooled_coverage,gated_tau,"
          "gated_avg1,gated_coverage,gated_rank_level,gated_rank_avg1,gated_rank_coverage,"
          "fused_tau,fused_avg1,fused_coverage,fused_rank_level,fused_rank_avg1,"
          "fused_rank_coverage,scorer,selection,selection_level,scorer_inner_avg1,"
          "inner_learned_avg1,inner_fused_avg1,inner_rule_avg1,inner_tau,inner_tau_avg1,"
          "scorer_avg1,scorer_avg2,scorer_coverage\n";
    for (const auto& [set, tc] : run.choices) {
      const TopPoint top = top_point(tc.curve);
      const ScorerChoiceResult* sc = scorer_choice_of(run, set);
      for (std::size_t k = 0; k < tc.chosen.size(); ++k) {
        const ChosenCell& c = tc.chosen[k];
        ch << set << ',' << c.test_fold << ',' << c.relation << ',' << c.sigma << ','
           << csv_number(c.inner_avg1) << ',' << csv_number(top.avg1) << ',' << csv_number(top.avg2)
           << ',' << csv_number(top.tau) << ',' << csv_number(tc.curve.random) << ','
           << csv_number(top.coverage) << ',' << csv_number(c.tau) << ','
           << csv_number(tc.point.avg1) << ',' << csv_number(tc.point.avg2) << ','
           << csv_number(tc.point.coverage) << ',' << csv_number(c.rank_level) << ','
           << csv_number(tc.rank_point.avg1) << ',' << csv_number(tc.rank_point.coverage) << ','
           << csv_number(c.pooled_level) << ',' << csv_number(tc.pooled_point.avg1) << ','
           << csv_number(tc.pooled_point.coverage) << ',' << csv_number(c.gated_tau) << ','
           << csv_number(tc.gated_point.avg1) << ',' << csv_number(tc.gated_point.coverage) << ','
           << csv_number(c.gated_rank_level) << ',' << csv_number(tc.gated_rank_point.avg1) << ','
           << csv_number(tc.gated_rank_point.coverage) << ',' << csv_number(c.fused_tau) << ','
           << csv_number(tc.fused_point.avg1) << ',' << csv_number(tc.fused_point.coverage) << ','
           << csv_number(c.fused_rank_level) << ',' << csv_number(tc.fused_rank_point.avg1) << ','
           << csv_number(tc.fused_rank_point.coverage) << scorer_split_fields(sc, k) << '\n';
      }
    }
    write_text(run.out / "chosen_on_training.csv", ch.str());
  }
}

}  // namespace afford::cli::reproduce
