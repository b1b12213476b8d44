// SPDX-License-Identifier: MIT
/// @file
/// What `afford learn` chooses on its training objects alone when the flags
/// leave it open (docs/cli.md, "learn"): the relation (among those that vote
/// on every object) and σ, then the multiplier M and the voting particles —
/// the inner cross-validation of select_parameters(), the best inner top
/// Avg-1 winning — then, on the inner predictions of the winner, the scorer (the learned P, the geometric rule's s or learning ×
/// rule F = P · s; choose_scorer()) and its selection (a per-object rank
/// level ρ, or an absolute τ when its inner Avg-1 is higher). Every choice
/// and the inner scores that decided it are written as `name=value` lines
/// for LearningRecord::choices. No object outside the training set is seen.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "afford/evaluation/baselines/fusion.hpp"
#include "afford/evaluation/held_out.hpp"
#include "afford/evaluation/rank_selection.hpp"
#include "afford/evaluation/scorer_selection.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "experiment.hpp"
#include "progress.hpp"

namespace afford::cli {

/// `--scorer learned|rule|fused`.
/// @throws usage_error naming the flag and the valid names.
inline ScorerKind parse_scorer_flag(const Args& args) {
  try {
    return parse_scorer_kind(args.get("--scorer"));
  } catch (const invalid_argument& e) {
    throw usage_error(args.command() + ": --scorer: " + e.what());
  }
}

/// What learn's inner cross-validation may choose (each list: the values
/// tried, in the order ties prefer; one value = fixed by a flag).
struct ChoiceGrid {
  std::vector<std::string> relations;  ///< relation names (with_relation())
  std::vector<std::size_t> sigmas;     ///< σ of the relations
  SelectionGrid parameters;            ///< M and voting particles (select_parameters())
  std::optional<ScorerKind> scorer;    ///< fixed by --scorer, else chosen
  /// Fixed by --select-level / --select-tau (kind, value), else chosen.
  std::optional<std::pair<SelectionKind, double>> selection;
  bool rank_only = false;                 ///< --choose-selection: a rank level ρ, never τ
  InnerStrata strata = InnerStrata::set;  ///< how the training objects split in two
};

/// What choose_on_training() chose.
struct TrainingChoices {
  std::string relation;
  std::size_t sigma = 5;
  double multiplier = 2.0;
  std::size_t voting_particles = 16;
  ScorerKind scorer = ScorerKind::learned;
  bool scorer_chosen = false;  ///< false: fixed by --scorer
  SelectionKind selection = SelectionKind::rank;
  double selection_value = 0.0;
  bool selection_chosen = false;  ///< false: fixed by a flag
  /// Inner Avg-1 of the chosen scorer at the chosen selection.
  double inner_avg1 = std::numeric_limits<double>::quiet_NaN();
  std::string lines;  ///< every choice and inner score, for LearningRecord::choices
};

namespace detail_choice {

/// @p v with the digits that read back as the same double.
inline std::string number(double v) { return afford::detail::round_trip_number(v); }

/// Every inner test object of @p folds under @p scorer, fold after fold.
inline std::vector<ObjectPredictions> pooled(const std::vector<InnerFoldScores>& folds,
                                             ScorerKind scorer) {
  std::vector<ObjectPredictions> v;
  for (const auto& f : folds) {
    const auto& x = afford::detail::scored_by(f, scorer);
    v.insert(v.end(), x.begin(), x.end());
  }
  return v;
}

/// The inner point of @p objects at a fixed selection (@p kind, @p value).
inline CurvePoint at_selection(const std::vector<ObjectPredictions>& objects, SelectionKind kind,
                               double value) {
  if (kind == SelectionKind::rank) return rank_point(objects, value, RankScope::per_object);
  return held_out_point(objects, std::vector<double>(objects.size(), value));
}

}  // namespace detail_choice

/// The inner predictions of @p train at one grid point (M =
/// learn.multiplier, K = learn.voting_particles) under the three scorers,
/// one entry per inner fold: what select_parameters() scores at that point
/// (the same folds, databases and votes).
/// @param particles per training object, aligned with @p train
template <FeatureRelation R>
std::vector<InnerFoldScores> inner_fold_scores(
    const std::vector<PipelineObject*>& train,
    const std::vector<std::vector<Particle<R, Grasp>>>& particles, std::size_t sigma,
    const CliPipeline& config, const LearnConfig& learn, InnerStrata strata) {
  CliPipeline inner = config;
  inner.cache.directory.clear();
  inner.times = nullptr;
  inner.progress = nullptr;
  const ode::HandRules rules(config.simulator.params());  // the rule of the pipeline's hand
  std::vector<InnerFoldScores> folds;
  for (const FoldSplit& split : fold_splits(inner_fold_labels(train, strata))) {
    std::vector<std::vector<Particle<R, Grasp>>> sub;
    for (const auto i : split.train) sub.push_back(particles[i]);
    std::optional<LearnedModel<R>> model;
    try {
      model = inner.learn_from_particles<R>(sub, learn);
    } catch (const invalid_argument&) {
      model.reset();  // no particles: the inner test objects get no prediction
    }
    std::optional<DatabaseVoter<R>> voter;
    if (model) voter.emplace(model->db, learn.database_probability);
    InnerFoldScores& f = folds.emplace_back();
    for (const auto i : split.test) {
      const std::size_t k[] = {learn.voting_particles};
      ObjectPredictions p =
          voter ? std::move(inner.predict_counts<R>(*voter, *train[i], sigma, learn,
                                                    config.options.threads, std::span(k))[0])
                : unpredicted(*train[i]);
      ObjectPredictions s = rule_predictions(*train[i], rule_verdicts(*train[i], rules));
      f.fused.push_back(rule_times_learned(p, s));
      f.learned.push_back(std::move(p));
      f.rule.push_back(std::move(s));
    }
  }
  return folds;
}

/// Chooses the scorer and its selection on @p folds (inner_fold_scores())
/// into @p out, with their inner scores appended to out.lines.
///
/// - Selection fixed (@p grid.selection): each scorer allowed (the fixed
///   one, else all three) is scored at it; the best inner Avg-1 wins (ties:
///   scorer_preference).
/// - Else choose_scorer() picks the scorer (or takes the fixed one) and its
///   rank level ρ; unless grid.rank_only, the absolute τ of that scorer's
///   inner top point replaces ρ when its inner Avg-1 is strictly higher
///   (a rank level transfers between databases of different sizes, so ties
///   keep ρ).
inline void choose_scorer_and_selection(const std::vector<InnerFoldScores>& folds,
                                        const ChoiceGrid& grid, TrainingChoices& out) {
  using detail_choice::number;
  const ScorerChoice sc = choose_scorer(folds);
  out.scorer_chosen = !grid.scorer.has_value();
  out.selection_chosen = !grid.selection.has_value();
  std::string& lines = out.lines;
  if (grid.selection) {
    const auto [kind, value] = *grid.selection;
    bool first = true;
    for (const ScorerKind s : scorer_preference) {
      if (grid.scorer && *grid.scorer != s) continue;
      const double a =
          detail_choice::at_selection(detail_choice::pooled(folds, s), kind, value).avg1;
      lines += "inner_avg1." + std::string(format_scorer_kind(s)) + ".given=" + number(a) + "\n";
      if (first || a > out.inner_avg1) {
        out.scorer = s;
        out.inner_avg1 = a;
        first = false;
      }
    }
    out.selection = kind;
    out.selection_value = value;
  } else {
    out.scorer = sc.scorer;
    out.selection = SelectionKind::rank;
    out.selection_value = sc.rank_level;
    out.inner_avg1 = sc.inner_avg1;
    if (grid.scorer) {  // the best ρ of the fixed scorer (scores: ascending ρ, first max wins)
      bool first = true;
      for (const ScorerScore& s : sc.scores) {
        if (s.scorer != *grid.scorer) continue;
        if (first || s.inner_avg1 > out.inner_avg1) {
          out.scorer = s.scorer;
          out.selection_value = s.rank_level;
          out.inner_avg1 = s.inner_avg1;
          first = false;
        }
      }
    }
    if (!grid.rank_only) {
      const TopPoint top = top_point(selection_curve(detail_choice::pooled(folds, out.scorer)));
      lines += "inner_avg1." + std::string(format_scorer_kind(out.scorer)) + ".tau." +
               number(top.tau) + "=" + number(top.avg1) + "\n";
      if (top.avg1 > out.inner_avg1) {
        out.selection = SelectionKind::tau;
        out.selection_value = top.tau;
        out.inner_avg1 = top.avg1;
      }
    }
  }
  std::istringstream in(scorer_choice_lines(sc));
  for (std::string line; std::getline(in, line);) lines += "scorer_choice." + line + "\n";
}

/// The cache key of the scorer and selection choice at one grid point: the
/// inner cross-validation's own key (select_key() at M = learn.multiplier,
/// K = learn.voting_particles) and what @p grid fixes of the scorer and the
/// selection.
template <FeatureRelation R>
std::uint64_t scorer_choice_key(const std::vector<PipelineObject*>& train,
                                const std::vector<std::vector<Particle<R, Grasp>>>& particles,
                                std::size_t sigma, const CliPipeline& config,
                                const LearnConfig& learn, const ChoiceGrid& grid) {
  Fnv1a h;
  h.str("afford-scorer-v1")
      .u64(select_key<R>(train, particles, sigma, config, learn, {learn.multiplier},
                         {learn.voting_particles}, {}, {}, grid.strata));
  h.u64(grid.scorer ? 1 + static_cast<std::uint64_t>(*grid.scorer) : 0);
  h.u64(grid.selection ? 1 + static_cast<std::uint64_t>(grid.selection->first) : 0);
  h.f64(grid.selection ? grid.selection->second : 0.0);
  h.u64(grid.rank_only ? 1 : 0);
  for (const double rho : scorer_rank_levels()) h.f64(rho);
  return h.value();
}

/// The cache text of a scorer and selection choice: one line of numbers
/// (scorer, selection kind, value, inner Avg-1, 17 digits), then the lines.
inline std::string scorer_choice_text(const TrainingChoices& c) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%u %u %.17g %.17g\n", static_cast<unsigned>(c.scorer),
                static_cast<unsigned>(c.selection), c.selection_value, c.inner_avg1);
  return buf + c.lines;
}

/// Reads scorer_choice_text() into @p c (scorer, selection, lines); false
/// when @p text is not such a text (the entry is recomputed).
inline bool read_scorer_choice(const std::string& text, TrainingChoices& c) {
  std::istringstream in(text);
  unsigned scorer = 0, selection = 0;
  double value = 0.0, avg1 = 0.0;
  std::string first;
  if (!std::getline(in, first)) return false;
  std::istringstream head(first);
  // NaN is written "nan": read the numbers as words.
  std::string v, a;
  if (!(head >> scorer >> selection >> v >> a) || scorer > 2 || selection < 1 || selection > 2) {
    return false;
  }
  value = std::strtod(v.c_str(), nullptr);
  avg1 = std::strtod(a.c_str(), nullptr);
  if (!(value >= 0.0 && value <= 1.0)) return false;
  c.scorer = static_cast<ScorerKind>(scorer);
  c.selection = static_cast<SelectionKind>(selection);
  c.selection_value = value;
  c.inner_avg1 = avg1;
  c.lines.clear();
  for (std::string line; std::getline(in, line);) c.lines += line + "\n";
  return true;
}

/// The scorer and its selection of @p training at one grid point (M =
/// learn.multiplier, K = learn.voting_particles): choose_scorer_and_selection()
/// on inner_fold_scores() under @p grid (its strata, what it fixes), read
/// from or stored in the cache under `select/` by scorer_choice_key(). Sets
/// out's scorer, selection, selection value, inner Avg-1 and lines (those
/// of the choice alone); the rest of @p out is left as it is. What `learn`
/// and `reproduce` both choose the scorer with.
/// @param particles per training object, aligned with @p training
template <FeatureRelation R>
void choose_scorer_cached(const std::vector<PipelineObject*>& training,
                          const std::vector<std::vector<Particle<R, Grasp>>>& particles,
                          std::size_t sigma, const CliPipeline& config, const LearnConfig& learn,
                          const ChoiceGrid& grid, TrainingChoices& out) {
  const std::uint64_t key = scorer_choice_key<R>(training, particles, sigma, config, learn, grid);
  if (const auto text = config.cache.load("select", key); text && read_scorer_choice(*text, out)) {
    return;
  }
  out.lines.clear();
  choose_scorer_and_selection(
      inner_fold_scores<R>(training, particles, sigma, config, learn, grid.strata), grid, out);
  config.cache.store("select", key, scorer_choice_text(out));
}

/// One inner cross-validation (select_parameters()) of @p relation at
/// @p sigma over @p parameters, its scores appended to @p lines under
/// @p stage.
inline SelectedParameters inner_cell(const std::vector<PipelineObject*>& training,
                                     const CliPipeline& config, const LearnConfig& learn,
                                     const std::string& relation, std::size_t sigma,
                                     const SelectionGrid& parameters, InnerStrata strata,
                                     const std::string& stage, std::string& lines) {
  return with_relation(relation, [&]<class R>() {
    const auto particles = config.training_particles<R>(training, sigma, learn);
    const SelectedParameters sel =
        select_parameters<R>(training, particles, sigma, config, learn, parameters, strata);
    const std::string at = stage + "." + relation + ".sigma" + std::to_string(sigma);
    lines += at + ".inner_top_avg1=" + detail_choice::number(sel.inner_avg1) + "\n";
    lines += at + ".grid=" + sel.scores + "\n";
    return sel;
  });
}

/// Chooses on the prepared @p training objects alone everything @p grid
/// leaves open (see the file comment), one coordinate after the other, so
/// that the cost grows with the sum of the lists' lengths rather than their
/// product:
///  1. relation and σ: for each (grid order) the training particles and
///     select_parameters() at the first M and the first voting-particle
///     count of grid.parameters; the highest inner top Avg-1 of P wins
///     (ties: the earlier). Skipped when one relation and one σ are given.
///  2. M and the voting particles: select_parameters() of the winner over
///     the whole of grid.parameters (ties: the earlier grid point). Skipped
///     when both are given.
///  3. the scorer and its selection: choose_scorer_and_selection() on the
///     winner's inner predictions at its M and voting particles.
/// Inner choices are cached as select_parameters() caches its own.
/// @param note called with a short text before each inner cross-validation
/// @throws usage_error with fewer than 2 training objects;
///         afford::invalid_argument when no inner database votes on any object.
template <class Note>
TrainingChoices choose_on_training(const std::vector<PipelineObject*>& training,
                                   const CliPipeline& config, const LearnConfig& learn,
                                   const ChoiceGrid& grid, Note&& note) {
  using detail_choice::number;
  if (training.size() < 2) {
    throw usage_error("learn: choosing on the training objects needs at least 2 of them, got " +
                      std::to_string(training.size()));
  }
  const SelectionGrid& params = grid.parameters;
  const auto first_of = [](const auto& list, auto fallback) {
    return list.empty() ? fallback : list.front();
  };
  TrainingChoices out;
  out.relation = grid.relations.front();
  out.sigma = grid.sigmas.front();
  out.multiplier = first_of(params.multipliers, learn.multiplier);
  out.voting_particles = first_of(params.voting_particles, learn.voting_particles);
  std::string lines;
  if (grid.relations.size() * grid.sigmas.size() > 1) {  // 1. relation and σ
    const SelectionGrid at_first{{out.multiplier}, {out.voting_particles}};
    double best = -1.0;
    for (const std::string& relation : grid.relations) {
      for (const std::size_t sigma : grid.sigmas) {
        note("inner cross-validation: " + relation + " sigma " + std::to_string(sigma));
        const SelectedParameters sel = inner_cell(training, config, learn, relation, sigma,
                                                  at_first, grid.strata, "cell", lines);
        if (sel.inner_avg1 > best) {
          best = sel.inner_avg1;
          out.relation = relation;
          out.sigma = sigma;
        }
      }
    }
    if (!(best >= 0.0)) {
      throw invalid_argument("learn: no inner database voted on any training object");
    }
  }
  if (!params.trivial()) {  // 2. M and the voting particles
    note("inner cross-validation: " + out.relation + " sigma " + std::to_string(out.sigma) +
         ", M and voting particles");
    const SelectedParameters sel = inner_cell(training, config, learn, out.relation, out.sigma,
                                              params, grid.strata, "parameters", lines);
    out.multiplier = sel.multiplier;
    out.voting_particles = sel.voting_particles;
  }
  LearnConfig chosen = learn;
  chosen.multiplier = out.multiplier;
  chosen.voting_particles = out.voting_particles;
  note("choosing the scorer and the selection (" + out.relation + " sigma " +
       std::to_string(out.sigma) + ")");
  with_relation(out.relation, [&]<class R>() {
    const auto particles = config.training_particles<R>(training, out.sigma, chosen);
    choose_scorer_cached<R>(training, particles, out.sigma, config, chosen, grid, out);
  });
  out.scorer_chosen = !grid.scorer.has_value();
  out.selection_chosen = !grid.selection.has_value();
  out.lines = "chosen.relation=" + out.relation + "\nchosen.sigma=" + std::to_string(out.sigma) +
              "\nchosen.multiplier=" + number(out.multiplier) +
              "\nchosen.voting_particles=" + std::to_string(out.voting_particles) +
              "\nchosen.scorer=" + std::string(format_scorer_kind(out.scorer)) +
              "\nchosen.selection=" + std::string(format_selection_kind(out.selection)) + ":" +
              number(out.selection_value) + "\nchosen.inner_avg1=" + number(out.inner_avg1) + "\n" +
              lines + out.lines;
  return out;
}

/// The relations a database meant for every object chooses among: those
/// that vote on every object (no boundary semantics: U1, U2; a β or β̂
/// relation needs boundary surflings, which smooth objects lack), in
/// relation_names order.
inline std::vector<std::string> relations_voting_on_every_object() {
  std::vector<std::string> out;
  for (const auto name : relation_names) {
    if (with_relation(name, []<class R>() { return !relation_traits<R>::has_boundary; })) {
      out.emplace_back(name);
    }
  }
  return out;
}

/// learn's ChoiceGrid from its flags: each of --relation, --sigma,
/// --threshold (its M), --voting-particles, --select-level / --select-tau
/// and --scorer fixes its item; what is left open is chosen among
/// relations_voting_on_every_object(), σ ∈ {5, 15, 30}, M ∈ {2, 1.5, 3}
/// (manual; Scott: {1, 0.5, 2}), voting particles ∈ {16, 48, 96}, the three
/// scorers, and ρ or τ (only ρ with --choose-selection). The first value of
/// each list is the one a tie keeps. The inner folds alternate within each
/// set (InnerStrata::set).
inline ChoiceGrid learn_choice_grid(const Args& args, const LearnConfig& learn,
                                    std::pair<SelectionKind, double> given_selection) {
  ChoiceGrid g;
  g.relations = args.has("--relation") ? std::vector<std::string>{args.get("--relation")}
                                       : relations_voting_on_every_object();
  g.sigmas =
      args.has("--sigma")
          ? std::vector<std::size_t>{static_cast<std::size_t>(args.get_int("--sigma", 5, 1, 1000))}
          : std::vector<std::size_t>{5, 15, 30};
  g.parameters.multipliers = args.has("--threshold") ? std::vector<double>{learn.multiplier}
                             : learn.scott           ? std::vector<double>{1.0, 0.5, 2.0}
                                                     : std::vector<double>{2.0, 1.5, 3.0};
  g.parameters.voting_particles = args.has("--voting-particles")
                                      ? std::vector<std::size_t>{learn.voting_particles}
                                      : std::vector<std::size_t>{16, 48, 96};
  if (args.has("--scorer")) g.scorer = parse_scorer_flag(args);
  if (given_selection.first != SelectionKind::none) g.selection = given_selection;
  g.rank_only = args.has("--choose-selection");
  g.strata = InnerStrata::set;
  return g;
}

/// Keeps the objects of @p objects in fold @p fold (0 or 1) of the 2-fold
/// protocol, so that a database learned on one fold can be evaluated on
/// the other (`learn --fold`, `evaluate --fold`).
/// @throws usage_error when no object is left.
inline void keep_fold(std::vector<PipelineObject>& objects, int fold) {
  std::erase_if(objects, [fold](const PipelineObject& o) { return o.fold != fold; });
  if (objects.empty()) throw usage_error("no object in fold " + std::to_string(fold));
}

/// Says on stderr (through @p progress) how many inner cross-validations
/// @p grid asks of @p objects training objects.
inline void announce_choice_cost(const ChoiceGrid& grid, std::size_t objects, Progress& progress) {
  const std::size_t cells = grid.relations.size() * grid.sigmas.size();
  const std::size_t m = grid.parameters.trivial() ? 0 : grid.parameters.multipliers.size();
  progress.note("choosing on the " + std::to_string(objects) +
                " training objects: " + std::to_string(cells > 1 ? cells : 0) +
                " relation/sigma cells, then " + std::to_string(m) +
                " multipliers, then the scorer; each two inner databases voting on every "
                "training object");
}

/// Writes @p c into @p record: the selection, the scorer (each with its
/// source: chosen on training or given by a flag) and the choices text.
inline void record_choices(const TrainingChoices& c, LearningRecord& record) {
  record.selection = c.selection;
  record.selection_value = c.selection_value;
  record.selection_source =
      c.selection_chosen ? SelectionSource::chosen_on_training : SelectionSource::given;
  record.scorer = c.scorer;
  record.scorer_source =
      c.scorer_chosen ? SelectionSource::chosen_on_training : SelectionSource::given;
  record.choices = c.lines.size() <= LearningRecord::max_choices
                       ? c.lines
                       : c.lines.substr(0, LearningRecord::max_choices);
}

/// Prints @p c: one `learn: chosen ...` line, then every line of its
/// choices as `choice: name=value`.
inline void print_choices(const TrainingChoices& c) {
  std::printf(
      "learn: chosen relation=%s sigma=%zu multiplier=%s voting_particles=%zu scorer=%s "
      "selection=%s inner_avg1=%s\n",
      c.relation.c_str(), c.sigma, csv_number(c.multiplier).c_str(), c.voting_particles,
      std::string(format_scorer_kind(c.scorer)).c_str(),
      (std::string(format_selection_kind(c.selection)) + ":" + csv_number(c.selection_value))
          .c_str(),
      csv_number(c.inner_avg1).c_str());
  std::istringstream in(c.lines);
  for (std::string line; std::getline(in, line);) std::printf("choice: %s\n", line.c_str());
}

/// evaluate's `--set S [--fold K]` (the built-in objects of S, or of every
/// set for `all`, in fold K only when given) against `--meshes DIR`.
/// @return true for --set.
/// @throws usage_error for both or neither, or a flag that only applies
///         to user meshes (--scale, --density) beside --set.
inline bool check_builtin_test_flags(const Args& args) {
  if (args.has("--set") == args.has("--meshes")) {
    throw usage_error(args.command() + ": give exactly one of --meshes and --set");
  }
  if (!args.has("--set")) {
    if (args.has("--fold")) throw usage_error(args.command() + ": --fold needs --set");
    return false;
  }
  for (const char* f : {"--scale", "--density"}) {
    if (args.has(f)) {
      throw usage_error(args.command() + ": " + f + " applies to --meshes only");
    }
  }
  return true;
}

/// The built-in objects `--set S [--fold K]` names (check_builtin_test_flags()).
/// @throws usage_error for an unknown set or an empty fold.
inline std::vector<PipelineObject> builtin_test_objects(const Args& args, std::uint64_t seed) {
  const std::string name = args.get("--set");
  std::vector<ObjectSet> sets;
  if (name == "all") {
    sets = {ObjectSet::box, ObjectSet::round, ObjectSet::open};
  } else if (name == "box" || name == "round" || name == "open") {
    sets = {parse_object_set(name)};
  } else {
    throw usage_error(args.command() + ": --set must be box, round, open or all, got '" + name +
                      "'");
  }
  std::vector<PipelineObject> objects;
  for (const ObjectSet s : sets) {
    auto o = builtin_objects(s, 0, seed);
    objects.insert(objects.end(), std::make_move_iterator(o.begin()),
                   std::make_move_iterator(o.end()));
  }
  if (args.has("--fold")) keep_fold(objects, static_cast<int>(args.get_int("--fold", 0, 0, 1)));
  return objects;
}

/// Where a database's scorer came from: "given" or "chosen_on_training".
inline std::string scorer_source_text(const LearningRecord& record) {
  return std::string(format_selection_source(record.scorer_source));
}

}  // namespace afford::cli
