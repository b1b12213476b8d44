// SPDX-License-Identifier: MIT
/// @file
/// `afford reproduce`: REPORT.md, section by section, from a finished run
/// (reads the run, computes nothing but the text): the headline, objects,
/// baselines, voting, the choice on training, the class-agnostic database,
/// direct proposition, the sweep, the thresholds, the parameters and the
/// wall time.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "../experiment.hpp"
#include "../hand_flag.hpp"
#include "../scored_selection.hpp"
#include "afford/version.hpp"
#include "matrix.hpp"
#include "run.hpp"
#include "tables.hpp"

namespace afford::cli::reproduce {

/// The pairing of Alg. 3 the pipeline votes with, in words.
[[nodiscard]] inline std::string pairing_text(const Reproduction& run) {
  PipelineObject probe;
  const VotePairing p = run.config.voting_params(probe, run.learn, 1).pairing;
  return p == VotePairing::fixed_local
             ? "fixed-K voting (`VotePairing::fixed_local`: each candidate combined with K of "
               "its local relations, drawn without replacement)"
             : "Alg. 1 rejection pairing (`VotePairing::alg1_rejection`)";
}

/// "; with N objects per set one object moves Avg-1 by 1/N" for the sets
/// of this run (N the smallest set when they differ: the largest step).
[[nodiscard]] inline std::string one_object_text(const Reproduction& run) {
  std::size_t lo = 0, hi = 0;
  for (const auto& set : run.matrix.sets) {
    const std::size_t n = run.objects.at(set).size();
    lo = lo == 0 ? n : std::min(lo, n);
    hi = std::max(hi, n);
  }
  if (lo == 0) return {};
  const std::string count =
      lo == hi ? std::to_string(lo) : std::to_string(lo) + " to " + std::to_string(hi);
  return "; with " + count + " objects per set one object moves Avg-1 by " +
         (lo == hi ? "" : "up to ") + fmt(1.0 / static_cast<double>(lo), 3);
}

/// The lift line's "learning × rule vs the rule": the better of the fused
/// predictor's two policies (τ, ρ, each chosen on training) against the
/// better of the rule's, both read off the test folds (the choice of
/// policy is the only test-fold look, made alike for both).
inline std::string fusion_lift(const TrainingChoice& tc, const SetBaselines& b,
                               double clear_margin) {
  const auto better = [](double x, double y) {
    if (!std::isfinite(x)) return y;
    return std::isfinite(y) ? std::max(x, y) : x;
  };
  const double fused = better(tc.fused_point.avg1, tc.fused_rank_point.avg1);
  const double rule = better(b.rule.point.avg1, b.rule_rank.point.avg1);
  const double lift = fused - rule;
  return " Learning × rule (P·s; τ / ρ on training: " + fmt(tc.fused_point.avg1) + " / " +
         fmt(tc.fused_rank_point.avg1) + ") vs the rule (τ / ρ: " + fmt(b.rule.point.avg1) + " / " +
         fmt(b.rule_rank.point.avg1) +
         "); learning × rule − rule, the better policy of each = " + fmt(lift) + " → " +
         (std::isfinite(lift) && lift >= clear_margin
              ? "learning adds clearly to the rule's ranking."
              : "learning adds nothing clear to the rule's ranking.");
}

/// The lift line's "everything chosen, the scorer included, vs the rule":
/// the figure the headline leads with against the rule at each of its
/// policies (τ, ρ, each chosen on training); clear only against both.
inline std::string scorer_choice_lift(const Reproduction& run, const std::string& set,
                                      const SetBaselines& b, double clear_margin) {
  const ScorerChoiceResult* sc = scorer_choice_of(run, set);
  if (sc == nullptr) return {};
  const double over_tau = sc->point.avg1 - b.rule.point.avg1;
  const double over_rank = sc->point.avg1 - b.rule_rank.point.avg1;
  const bool clear = std::isfinite(over_tau) && std::isfinite(over_rank) &&
                     std::min(over_tau, over_rank) >= clear_margin;
  return " Chosen with the scorer (" + fmt(sc->point.avg1) + ") − rule τ / ρ = " + fmt(over_tau) +
         " / " + fmt(over_rank) + " → " +
         (clear ? "the scorer chosen on training beats the rule clearly."
                : "the scorer chosen on training does not beat the rule clearly.");
}

/// REPORT.md: whether learning beats the rule baseline clearly, per set.
inline void report_lift(const Reproduction& run, std::ostringstream& r) {
  constexpr double clear_margin = 0.05;  // fixed before any run
  r << "\nLearning beats the rule baseline *clearly* when the chosen Avg-1 exceeds the "
       "rule's by at least "
    << fmt(clear_margin) << " (a margin fixed in advance" << one_object_text(run) << "):\n\n";
  for (const auto& [set, tc] : run.choices) {
    const SetBaselines& b = run.baselines.at(set);
    const double lift = headline_point(tc).avg1 - b.rule.point.avg1;
    const double over_prior = headline_point(tc).avg1 - b.prior.prior;
    const double on_top = tc.gated_rank_point.avg1 - b.rule.point.avg1;
    r << "- " << set << ": chosen − rule = " << fmt(lift)
      << ", chosen − template prior = " << fmt(over_prior) << " → "
      << (std::isfinite(lift) && lift >= clear_margin
              ? "learning beats the rule clearly."
              : "**learning does not beat the rule baseline clearly on this set.**")
      << " Rule then learned (ρ) − rule = " << fmt(on_top) << " → "
      << (std::isfinite(on_top) && on_top >= clear_margin
              ? "learning adds clearly to the rule's gate."
              : "learning adds nothing clear on top of the rule.")
      << fusion_lift(tc, b, clear_margin) << scorer_choice_lift(run, set, b, clear_margin) << "\n";
  }
  r << "\n";
}

/// The headline's first two cells of @p set: the Avg-1 (coverage) of
/// everything chosen on training, the scorer included, and each split's
/// scorer and selection ("fused, ρ 0.5 / learned, τ 0.4").
[[nodiscard]] inline std::string scorer_choice_cells(const Reproduction& run,
                                                     const std::string& set) {
  const ScorerChoiceResult* sc = scorer_choice_of(run, set);
  if (sc == nullptr) return "– | –";
  std::vector<std::string> chosen;
  for (const auto& p : sc->splits) {
    chosen.push_back(std::string(format_scorer_kind(p.choice.scorer)) +
                     (p.choice.selection == SelectionKind::tau ? ", τ " : ", ρ ") +
                     fmt(p.choice.selection_value));
  }
  return "**" + fmt(sc->point.avg1) + "** (" + fmt(sc->point.coverage) + ") | " + per_split(chosen);
}

/// 6. REPORT.md.
/// REPORT.md: the headline, everything chosen on the training folds, next
/// to the baselines and the paper's protocol.
inline void report_headline(const Reproduction& run, std::ostringstream& r) {
  r << "## Headline: everything chosen on the training folds\n\n"
       "**Everything chosen on training, the scorer included** (the first columns): per set "
       "and outer split, on the cell chosen below, the scorer — the learned P, the geometric "
       "rule's s or learning × rule F = P · s — and its selection (a per-object rank level ρ, "
       "or an absolute τ where its inner Avg-1 is strictly higher) are chosen on the split's "
       "training fold as `afford learn` chooses them (the same inner folds, criterion and "
       "ties: learned, then learning × rule, then the rule; the lower level) and applied "
       "unchanged to its test fold; the ceiling is the share of objects with a successful "
       "candidate (no selection does better). "
       "The learned P alone: per set and outer split, the relation, σ, M, voting particles "
       "**and the selection level ρ** are chosen by the inner cross-validation on the split's "
       "training fold and "
       "applied unchanged to its test fold: each test object keeps its top 1 − ρ fraction of "
       "candidates by P (at least one; ties by candidate index), ρ = the level of the chosen "
       "cell's inner top point of the same rank curve (ties: the smaller ρ). Avg-1 is "
       "measured over all test objects of both splits. No outcome of a test object enters any "
       "choice. 'abs. τ' is the same choice with an absolute threshold P ≥ τ chosen the same "
       "way, which transfers badly from the inner, half-size "
       "databases; 'rule then learned' keeps only the candidates that pass the geometric "
       "rule's gate ("
    << gate_in_words(run.config.hand)
    << ") and ranks them by the learned P, ρ chosen on training. Beside them: the "
       "geometric rule ("
    << rule_in_words(run.config.hand)
    << ", from the sensed sub-features; parameters fixed a "
       "priori, τ chosen on the training fold the same way), the template prior (every "
       "candidate of the template that succeeds more often on the training fold) and random "
       "chance. The last columns are the paper's protocol: the best cell and its top τ read "
       "off the test folds (optimistic). Voting: "
    << pairing_text(run)
    << ".\n\n"
       "| set | **everything chosen on training, the scorer included: Avg-1** (coverage) | "
       "scorer, selection (fold 0 / 1) | ceiling | learned P: chosen Avg-1 | Avg-2 | coverage | "
       "chosen (fold 0 / 1) | ρ (fold 0 / 1) | "
       "abs. τ: Avg-1 (coverage; τ) | rule then learned (ρ) | "
       "rule Avg-1 (τ) | template prior | random | best cell on test folds (τ) | paper "
       "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [set, tc] : run.choices) {
    std::vector<std::string> rels, taus, levels, gated_levels;
    for (const auto& c : tc.chosen) {
      rels.push_back(c.relation + " σ" + std::to_string(c.sigma));
      taus.push_back(fmt(c.tau));
      levels.push_back(fmt(c.rank_level));
      gated_levels.push_back(fmt(c.gated_rank_level));
    }
    const CurvePoint& h = headline_point(tc);
    const SetBaselines& b = run.baselines.at(set);
    std::vector<std::string> rule_taus;
    for (const double t : b.rule.tau) rule_taus.push_back(fmt(t));
    const CellResult* best = nullptr;
    for (const auto& c : run.cells) {
      if (c.set == set && (!best || top_point(c.curve).avg1 > top_point(best->curve).avg1))
        best = &c;
    }
    r << "| " << set << " | " << scorer_choice_cells(run, set) << " | "
      << fmt(objects_ceiling(run.objects.at(set))) << " | " << fmt(h.avg1) << " | " << fmt(h.avg2)
      << " | " << fmt(h.coverage) << " | " << per_split(rels) << " | " << per_split(levels) << " | "
      << fmt(tc.point.avg1) << " (" << fmt(tc.point.coverage) << "; " << per_split(taus) << ") | "
      << fmt(tc.gated_rank_point.avg1) << " (" << per_split(gated_levels) << ") | "
      << fmt(b.rule.point.avg1) << " (" << per_split(rule_taus) << ") | " << fmt(b.prior.prior)
      << " | " << fmt(tc.curve.random) << " | ";
    if (best) {
      const TopPoint t = top_point(best->curve);
      r << best->relation << " σ" << best->sigma << ": " << fmt(t.avg1) << " (" << fmt(t.tau)
        << ")";
    }
    r << " | " << fmt(PaperNumbers::top(set)) << " |\n";
  }
  report_lift(run, r);
}

/// REPORT.md: Objects and random chance.
inline void report_objects(const Reproduction& run, std::ostringstream& r) {
  r << "## Objects and random chance\n\n| set | objects (fold 0 / 1) | candidates | random "
       "chance "
       "(ours) | ceiling (objects with a successful candidate) | paper |\n"
       "|---|---|---|---|---|---|\n";
  for (const auto& set : run.matrix.sets) {
    std::size_t f0 = 0, f1 = 0, cand = 0;
    for (const auto& o : run.objects.at(set)) {
      (o.fold == 0 ? f0 : f1) += 1;
      cand += o.grasps.size();
    }
    r << "| " << set << " | " << run.objects.at(set).size() << " (" << f0 << " / " << f1 << ") | "
      << cand << " | " << fmt(set_random_chance(run.objects.at(set))) << " | "
      << fmt(objects_ceiling(run.objects.at(set))) << " | 0.10–0.50 |\n";
  }
}

/// REPORT.md: the baselines per set (the rule's choices, each template alone).
inline void report_baselines(const Reproduction& run, std::ostringstream& r) {
  r << "\n## Baselines\n\n"
       "Template alone = mean over objects of the success rate of all its candidates of that "
       "template (an object without any counts 0). Template prior = per split the template "
       "with the higher rate on the training fold, measured on the test fold. Rule: its score "
       "s ∈ [0, 1] is the prediction; curve in `curves/<set>_rule_baseline.csv`, drawn "
       "(grey, dash-dotted) with the template prior (grey, dotted) on the curve plots; its "
       "top point on the test folds is the paper's protocol applied to the rule.\n\n"
       "| set | SidePinch alone | Top alone | template chosen (fold 0 / 1) | template prior | "
       "rule Avg-1 at τ chosen on training (τ) | rule coverage | rule Avg-1 at ρ chosen on "
       "training (ρ) | rule top on test folds (τ) | "
       "random |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& set : run.matrix.sets) {
    const SetBaselines& b = run.baselines.at(set);
    std::vector<std::string> chosen, taus;
    for (const int k : b.prior.chosen) {
      chosen.emplace_back(k >= 0 ? name(static_cast<GripperTemplate>(k)) : "–");
    }
    for (const double t : b.rule.tau) taus.push_back(fmt(t));
    std::vector<std::string> levels;
    for (const double t : b.rule_rank.tau) levels.push_back(fmt(t));
    double rate[2] = {std::nan(""), std::nan("")};
    for (std::size_t k = 0; k < b.prior.kinds.size() && k < 2; ++k) {
      rate[b.prior.kinds[k] == static_cast<int>(GripperTemplate::top) ? 1 : 0] = b.prior.rate[k];
    }
    const TopPoint t = top_point(b.rule.curve);
    r << "| " << set << " | " << fmt(rate[0]) << " | " << fmt(rate[1]) << " | " << per_split(chosen)
      << " | " << fmt(b.prior.prior) << " | " << fmt(b.rule.point.avg1) << " (" << per_split(taus)
      << ") | " << fmt(b.rule.point.coverage) << " | " << fmt(b.rule_rank.point.avg1) << " ("
      << per_split(levels) << ") | " << fmt(t.avg1) << " (" << fmt(t.tau) << ") | "
      << fmt(b.rule.curve.random) << " |\n";
  }
}

/// REPORT.md: Voting top points (Figs. 22–24).
inline void report_voting(const Reproduction& run, std::ostringstream& r) {
  r << "\n## Voting (Alg. 3): top points (Figs. 22–24), the paper's protocol\n\n"
       "Top point = the selection threshold τ with the highest Avg-1 (objects without a selected "
       "candidate count 0); Avg-2 and coverage at that τ. max Avg-2 is the highest Avg-2 over "
       "all τ (often resting on few objects). τ is read off the test folds here, as in the "
       "paper: the headline above chooses it on the training folds instead. Voting: "
    << pairing_text(run)
    << "; rule baseline and template prior: see Baselines.\n\n"
       "| set | relation | σ | top Avg-1 | Avg-2 at top | τ | coverage | max Avg-2 (τ) | random "
       "| "
       "paper best (set) |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& c : run.cells) {
    const TopPoint t = top_point(c.curve);
    r << "| " << c.set << " | " << c.relation << " | " << c.sigma << " | " << fmt(t.avg1) << " | "
      << fmt(t.avg2) << " | " << fmt(t.tau) << " | " << fmt(t.coverage) << " | " << fmt(t.max_avg2)
      << " (" << fmt(t.tau_max_avg2) << ") | " << fmt(c.curve.random) << " | "
      << fmt(PaperNumbers::top(c.set)) << " |\n";
  }
}

/// REPORT.md: The best relation chosen on the training fold.
inline void report_training_choice(const Reproduction& run, std::ostringstream& r) {
  r << "\n## Best relation chosen on the training fold\n\n"
       "For each outer split, the (relation, σ) with the best inner top Avg-1 on that split's "
       "training fold is chosen, with the τ of that inner top point; its predictions of the "
       "split's test objects make one curve (`curves/<set>_chosen_on_training.csv`). "
       "**Chosen Avg-1** is the headline: each test object at its split's rank level ρ "
       "(chosen on training); abs. τ is that curve at the chosen τ; top Avg-1 is the "
       "curve's own top, its τ read off the test folds (shown for comparison only).\n\n"
       "| set | test fold 0: chosen (inner Avg-1, τ, ρ) | test fold 1: chosen (inner Avg-1, τ, "
       "ρ) | **chosen Avg-1** | coverage | abs. τ Avg-1 (coverage) | pooled rank Avg-1 "
       "(coverage) | top Avg-1 (τ, test folds) | random | paper best "
       "|\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [set, tc] : run.choices) {
    const TopPoint t = top_point(tc.curve);
    r << "| " << set;
    for (const auto& c : tc.chosen) {
      r << " | " << c.relation << " σ" << c.sigma << " (" << fmt(c.inner_avg1) << ", " << fmt(c.tau)
        << ", " << fmt(c.rank_level) << ")";
    }
    const CurvePoint& h = headline_point(tc);
    r << " | **" << fmt(h.avg1) << "** | " << fmt(h.coverage) << " | " << fmt(tc.point.avg1) << " ("
      << fmt(tc.point.coverage) << ") | " << fmt(tc.pooled_point.avg1) << " ("
      << fmt(tc.pooled_point.coverage) << ") | " << fmt(t.avg1) << " (" << fmt(t.tau) << ") | "
      << fmt(tc.curve.random) << " | " << fmt(PaperNumbers::top(set)) << " |\n";
  }
}

/// REPORT.md: the class-agnostic database beside the per-class ones.
inline void report_agnostic(const Reproduction& run, std::ostringstream& r) {
  if (run.agnostic.empty()) return;
  const std::size_t sigma = run.agnostic_sigma();
  std::string tried;
  for (const auto& rel : agnostic_relations()) tried += (tried.empty() ? "" : ", ") + rel;
  r << "\n## One database for every object (class-agnostic)\n\n"
       "Per outer split, one σ "
    << sigma << " database per relation in {" << tried
    << "} (the relations that vote on every object: β and β̂ relations need boundary "
       "surflings, which smooth closed objects lack) is learned on the training objects of "
       "every set together; M, voting particles, τ and ρ are chosen by the inner "
       "cross-validation on those objects (inner folds alternating within each set, so each "
       "holds half of every set), and the relation with the best inner top Avg-1 is chosen "
       "per split, as the per-class headline chooses. Measured on each set's test fold beside "
       "the per-class headline. Curves: `curves/<set>_agnostic_<relation>_s"
    << sigma << ".csv` (each relation), `curves/<set>_agnostic_chosen_s" << sigma
    << ".csv` (the chosen ones).\n\n| set | chosen (fold 0 / 1) | ρ (fold 0 / 1) | "
       "**agnostic Avg-1 at ρ** (coverage) | agnostic Avg-1 at τ (τ) | agnostic top Avg-1 on "
       "test folds (τ) | each relation at its ρ (inner Avg-1 fold 0 / 1) | DB particles "
       "(mean) | per-class chosen Avg-1 | random |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& a : run.agnostic) {
    std::vector<std::string> taus, levels;
    std::string each;
    for (const double t : a.tau) taus.push_back(fmt(t));
    for (const double t : a.rank) levels.push_back(fmt(t));
    for (const auto& e : a.each) {
      std::vector<std::string> inner;
      for (const double v : e.inner_avg1) inner.push_back(fmt(v));
      each += (each.empty() ? "" : "; ") + e.relation + " " + fmt(e.rank_point.avg1) + " (" +
              per_split(inner) + ")";
    }
    double per_class = std::nan("");
    for (const auto& [set, tc] : run.choices) {
      if (set == a.set) per_class = headline_point(tc).avg1;
    }
    const TopPoint t = top_point(a.curve);
    r << "| " << a.set << " | " << per_split(a.chosen) << " | " << per_split(levels) << " | **"
      << fmt(a.rank_point.avg1) << "** (" << fmt(a.rank_point.coverage) << ") | "
      << fmt(a.point.avg1) << " (" << per_split(taus) << ") | " << fmt(t.avg1) << " (" << fmt(t.tau)
      << ") | " << each << " | " << fmt(a.db_particles, 0) << " | " << fmt(per_class) << " | "
      << fmt(a.curve.random) << " |\n";
  }
}

/// REPORT.md: Direct action proposition (Table 1).
inline void report_direct(const Reproduction& run, std::ostringstream& r) {
  r << "\n## Direct action proposition (Table 1)\n\n"
       "Proposals from DB particles with P ≥ "
    << fmt(run.learn.direct.min_probability) << " and support ≥ the DB's median, at most "
    << run.learn.direct.max_proposals
    << " per object, each simulated. Avg-2 = mean over objects with proposals of their "
       "success rate (the paper's single measure); Avg-1 counts objects without proposals as "
       "0.\n\n"
       "| set | relation | σ | Avg-2 | Avg-1 | coverage | proposals | paper (σ=5) |\n"
       "|---|---|---|---|---|---|---|---|\n";
  for (const auto& c : run.cells) {
    r << "| " << c.set << " | " << c.relation << " | " << c.sigma << " | " << fmt(c.direct_avg2)
      << " | " << fmt(c.direct_avg1) << " | " << fmt(c.direct_coverage) << " | "
      << c.direct_proposals << " | "
      << fmt(c.sigma == 5 ? PaperNumbers::table1(c.set, c.relation) : std::nan("")) << " |\n";
  }
}

/// REPORT.md: Support-filter sweep (Figs. 27–28).
inline void report_sweep(const Reproduction& run, std::ostringstream& r) {
  if (run.sweeps.empty()) return;
  {
    r << "\n## Support-filter sweep, open, σ = 5 (Figs. 27–28)\n\n"
         "Level q keeps each training object's top 1 − q fraction of stage-1 particles by "
         "support (ties by particle index), so every level is a different database. ";
    for (const auto& [rel, sweep] : run.sweeps) {
      r << rel << ": the DB " << (strictly_shrinking(sweep) ? "shrinks" : "does **not** shrink")
        << " strictly with the level. ";
    }
    r << "\n\n| relation | level | DB particles (both folds) | top Avg-1 | τ | max Avg-2 |\n"
         "|---|---|---|---|---|---|\n";
    for (const auto& [rel, sweep] : run.sweeps) {
      for (const auto& e : sweep) {
        const TopPoint t = top_point(e.curve);
        r << "| " << rel << " | " << fmt(e.level, 1) << " | " << e.db_particles << " | "
          << fmt(t.avg1) << " | " << fmt(t.tau) << " | " << fmt(t.max_avg2) << " |\n";
      }
    }
  }
}

/// REPORT.md: Manual vs Scott thresholds (Fig. 29).
inline void report_thresholds(const Reproduction& run, std::ostringstream& r) {
  if (run.threshold_rows.empty()) return;
  {
    r << "\n## Manual vs Scott thresholds, σ = 5 (Fig. 29)\n\n"
         "| set | relation | manual top Avg-1 (τ) | Scott top Avg-1 (τ) | manual max Avg-2 | "
         "Scott max Avg-2 |\n|---|---|---|---|---|---|\n";
    for (const auto& t : run.threshold_rows) {
      r << "| " << t.set << " | " << t.relation << " | " << fmt(t.manual.avg1) << " ("
        << fmt(t.manual.tau) << ") | " << fmt(t.scott.avg1) << " (" << fmt(t.scott.tau) << ") | "
        << fmt(t.manual.max_avg2) << " | " << fmt(t.scott.max_avg2) << " |\n";
    }
  }
}

/// REPORT.md: Parameters chosen on the training fold.
inline void report_selection(const Reproduction& run, std::ostringstream& r) {
  const auto list = [](const auto& values) {
    std::ostringstream o;
    for (std::size_t i = 0; i < values.size(); ++i) {
      o << (i ? ", " : "");
      if constexpr (std::is_floating_point_v<std::decay_t<decltype(values[i])>>) {
        o << fmt(values[i], 1);
      } else {
        o << values[i];
      }
    }
    return o.str();
  };
  r << "\n## Parameters chosen on the training fold\n\n"
       "Per outer split, the training objects are split in two (alternating within each "
       "category); a database learned on each half votes on the other, for every multiplier "
       "M_m ∈ {"
    << list(run.grid.multipliers) << "} (Scott, Fig. 29: M_s ∈ {"
    << list(run.scott_grid.multipliers) << "}) and voting particles per candidate ∈ {"
    << list(run.grid.voting_particles)
    << "}; the highest inner top Avg-1 wins (ties: the first value). The test fold is never "
       "seen. All choices are in `selection.csv`.\n\n"
       "| set | relation | σ | test fold 0: M, vp (inner Avg-1) | test fold 1: M, vp (inner "
       "Avg-1) |\n|---|---|---|---|---|\n";
  for (const auto& c : run.cells) {
    r << "| " << c.set << " | " << c.relation << " | " << c.sigma;
    for (const auto& p : c.selected) {
      r << " | " << fmt(p.multiplier, 1) << ", " << p.voting_particles << " (" << fmt(p.inner_avg1)
        << ")";
    }
    r << " |\n";
  }
}

/// The parameter line's training frames: nothing when they are the test
/// frames (PipelineOptions::training_frames unset), else what the training
/// objects' particles come from.
inline std::string training_frames_text(const PipelineOptions& options) {
  if (!options.training_frames) return {};
  const std::size_t f = *options.training_frames;
  return "; training objects: candidates on " +
         (f == 0 ? std::string("every σ=3 surfling") : std::to_string(f) + " σ=3 surflings") +
         " per object (test objects: the " + std::to_string(options.candidate_frames) + " above)";
}

/// REPORT.md: Parameters fixed before the run.
inline void report_parameters(const Reproduction& run, std::ostringstream& r) {
  r << "\n## Parameters (fixed before the run, the same for every set and fold)\n\n";
  r << "- objects per set: "
    << (run.matrix.objects_per_set == 0 ? std::string("all")
                                        : std::to_string(run.matrix.objects_per_set))
    << "; candidates: " << run.config.options.candidate_frames
    << " σ=3 surflings per object × 2 templates × " << run.config.options.candidates.rotations
    << " rotations" << training_frames_text(run.config.options) << "\n";
  r << "- particles per training object (Alg. 1): " << run.learn.particles_per_object
    << ", locality r_loc = " << run.learn.locality_radius << " m; order-2 pairs per object ≤ "
    << run.config.options.relations.max_pairs
    << ", d_max = " << run.config.options.relations.max_distance << " m\n";
  r << "- thresholds: manual (eq. 14), base 1 cm (x, y, z), 0.35 rad (rotation), 0.2 rad "
       "(α1, α2), 0.35 rad (α3, α4), 1 cm (d1), multiplier M_m chosen per split (above; the "
       "support sweep keeps M_m = "
    << fmt(run.learn.multiplier, 1)
    << "); per stage (stage 1 per object, stage 2 on the pooled survivors)\n";
  r << "- support filter: level " << fmt(run.learn.support_level, 1)
    << " (keep everything) except in the sweep\n";
  r << "- voting: particles per candidate chosen per split (the support sweep keeps "
    << run.learn.voting_particles << "), " << pairing_text(run)
    << ", P_k = mean E of the DB neighbours; every table (voting, chosen, sweep, Scott) "
       "uses this pairing\n";
  r << "- stage-2 thresholds of the fold-1 tests:\n";
  for (const auto& c : run.cells) {
    if (c.sigma == 5) r << "  - " << c.set << " " << c.relation << ": " << c.thresholds << "\n";
  }
}

/// REPORT.md: Wall time per phase and stage, plots not made.
inline void report_wall_time(const Reproduction& run, std::ostringstream& r, double total) {
  r << "\n## Wall time\n\n| phase | seconds |\n|---|---|\n";
  for (const auto& [name, sec] : run.phases) r << "| " << name << " | " << fmt(sec, 1) << " |\n";
  r << "| **total** | " << fmt(total, 1) << " |\n\n";
  r << "Per stage, summed over threads (a stage running on several threads counts each):\n\n"
       "| stage | seconds | calls |\n|---|---|---|\n";
  for (const auto& [name, e] : run.times.entries()) {
    r << "| " << name << " | " << fmt(e.first, 1) << " | " << e.second << " |\n";
  }
  r << "\nCells: ";
  for (const auto& c : run.cells)
    r << c.set << "/" << c.relation << "/σ" << c.sigma << " " << fmt(c.seconds, 1) << " s; ";
  r << "\n";
  if (!run.plot_notes.empty()) {
    r << "\n## Plots not made\n\n";
    for (const auto& n : run.plot_notes) r << "- " << n << "\n";
  }
}

/// 6. REPORT.md, section by section.
inline void write_report(const Reproduction& run, double total) {
  std::ostringstream r;
  r << "# afford reproduce" << (run.quick ? " --quick" : "")
    << (run.config.hand != Hand::parallel ? " --hand " + std::string(name(run.config.hand))
                                          : std::string())
    << "\n\n";
  r << "Generated " << now_utc() << " by afford " << afford::version_string << " (seed "
    << run.config.options.seed << ", " << resolve_threads(run.config.options.threads)
    << " threads, " << std::thread::hardware_concurrency() << " hardware threads), total wall time "
    << fmt(total, 1) << " s.\n\n";
  r << "Paper: Thomsen, Kraft, Krüger, *Identifying relevant feature-action associations for "
       "grasping unknown objects*. Every number below is measured on procedural object sets "
       "and an ODE simulator, not on the paper's KIT/archive3D objects and RobWork, so only "
       "the trends are comparable.\n\n";
  r << "Hand: " << hand_in_words(run.config.hand) << ".\n\n";

  report_headline(run, r);
  report_objects(run, r);
  report_baselines(run, r);
  report_voting(run, r);
  report_training_choice(run, r);
  report_agnostic(run, r);
  report_direct(run, r);
  report_sweep(run, r);
  report_thresholds(run, r);
  report_selection(run, r);
  report_parameters(run, r);
  report_wall_time(run, r, total);
  write_text(run.out / "REPORT.md", r.str());
}

}  // namespace afford::cli::reproduce
