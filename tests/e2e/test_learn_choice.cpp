// SPDX-License-Identifier: MIT
// learn's choices on its training objects (examples/cli/learn_choice.hpp):
// the scorer and the selection on hand-made inner predictions whose best
// choice is known, reproduce's use of them on the test folds
// (examples/cli/reproduce/scorer_choice.hpp), and the default learn ->
// evaluate path end to end.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "afford/pipeline/relation_dispatch.hpp"
#include "cmd_evaluate.hpp"
#include "cmd_learn.hpp"
#include "cmd_predict.hpp"
#include "learn_choice.hpp"
#include "reproduce/scorer_choice.hpp"

using afford::InnerFoldScores;
using afford::ObjectPredictions;
using afford::ScorerKind;
using afford::SelectionKind;
using afford::cli::ChoiceGrid;
using afford::cli::TrainingChoices;

namespace {

/// An object of 10 candidates, candidate i succeeding when @p good(i), with
/// scores @p score(i) (nullopt: unpredicted).
template <class Good, class Score>
ObjectPredictions object(const std::string& name, Good good, Score score) {
  ObjectPredictions o;
  o.name = name;
  for (int i = 0; i < 10; ++i) {
    o.evaluated.push_back(good(i) ? 1.0 : 0.0);
    o.predicted.push_back(score(i));
  }
  return o;
}

/// Two inner folds of two objects each. The rule ranks the successes first
/// on every object; the learned P ranks them last, strongly enough that
/// F = P · s does too (0.05 · 0.9 < 0.8 · 0.1).
std::vector<InnerFoldScores> rule_knows_best() {
  std::vector<InnerFoldScores> folds(2);
  for (int f = 0; f < 2; ++f) {
    for (int j = 0; j < 2; ++j) {
      const std::string name = "o" + std::to_string(2 * f + j);
      const auto good = [j](int i) { return i < 3 + j; };
      const auto rule = [&](int i) -> std::optional<double> { return good(i) ? 0.9 : 0.1; };
      const auto learned = [&](int i) -> std::optional<double> { return good(i) ? 0.05 : 0.8; };
      folds[static_cast<std::size_t>(f)].rule.push_back(object(name, good, rule));
      folds[static_cast<std::size_t>(f)].learned.push_back(object(name, good, learned));
      folds[static_cast<std::size_t>(f)].fused.push_back(
          afford::rule_times_learned(folds[static_cast<std::size_t>(f)].learned.back(),
                                     folds[static_cast<std::size_t>(f)].rule.back()));
    }
  }
  return folds;
}

}  // namespace

TEST_CASE("learn's scorer choice: the scorer that ranks the inner successes first wins",
          "[training_choice]") {
  const auto folds = rule_knows_best();
  SECTION("everything open: the rule at a rank level, tau only if strictly better") {
    TrainingChoices out;
    afford::cli::choose_scorer_and_selection(folds, ChoiceGrid{}, out);
    CHECK(out.scorer == ScorerKind::rule);
    CHECK(out.scorer_chosen);
    CHECK(out.selection_chosen);
    CHECK(out.inner_avg1 == Approx(1.0));
    // Rank and τ both reach 1.0 on these folds: the tie keeps the rank level.
    CHECK(out.selection == SelectionKind::rank);
    CHECK(out.selection_value >= 0.6);  // keeps at most the top 3 of 10 candidates
    CHECK(out.lines.find("scorer_choice.inner_avg1.rule.") != std::string::npos);
    CHECK(out.lines.find("inner_avg1.rule.tau.") != std::string::npos);
  }
  SECTION("the scorer fixed: its best level, whatever the others score") {
    ChoiceGrid grid;
    grid.scorer = ScorerKind::learned;
    TrainingChoices out;
    afford::cli::choose_scorer_and_selection(folds, grid, out);
    CHECK(out.scorer == ScorerKind::learned);
    CHECK_FALSE(out.scorer_chosen);
    CHECK(out.inner_avg1 < 1.0);
  }
  SECTION("the selection fixed: the best scorer at it") {
    ChoiceGrid grid;
    grid.selection = std::make_pair(SelectionKind::tau, 0.5);
    TrainingChoices out;
    afford::cli::choose_scorer_and_selection(folds, grid, out);
    CHECK(out.scorer == ScorerKind::rule);
    CHECK(out.selection == SelectionKind::tau);
    CHECK(out.selection_value == 0.5);
    CHECK_FALSE(out.selection_chosen);
    CHECK(out.inner_avg1 == Approx(1.0));
    CHECK(out.lines.find("inner_avg1.learned.given=0") != std::string::npos);
  }
}

TEST_CASE("learn's selection choice: tau replaces rho only when strictly better",
          "[training_choice]") {
  // P's scale says more than its order: on object a only the top candidate
  // (P 0.9) is sure, on object b the four at P 0.95 succeed and the one at
  // 0.99 fails. One rank level keeps as many candidates on both (at best
  // Avg-1 (1 + 2/3) / 2 = 0.83, the top 3); tau = 0.9 keeps one on a and
  // five on b (Avg-1 (1 + 0.8) / 2 = 0.9). The rule's score rises with the
  // candidate index and knows nothing.
  std::vector<InnerFoldScores> folds(2);
  const auto good_a = [](int i) { return i <= 2; };
  const auto good_b = [](int i) { return i >= 1 && i <= 4; };
  const auto p_a = [](int i) -> std::optional<double> { return i == 0 ? 0.9 : i <= 4 ? 0.5 : 0.1; };
  const auto p_b = [](int i) -> std::optional<double> {
    return i == 0 ? 0.99 : i <= 4 ? 0.95 : 0.1;
  };
  const auto s = [](int i) -> std::optional<double> { return 0.1 + 0.08 * i; };
  folds[0].learned.push_back(object("a", good_a, p_a));
  folds[0].rule.push_back(object("a", good_a, s));
  folds[1].learned.push_back(object("b", good_b, p_b));
  folds[1].rule.push_back(object("b", good_b, s));
  for (auto& f : folds) f.fused = afford::rule_times_learned(f.learned, f.rule);
  TrainingChoices out;
  afford::cli::choose_scorer_and_selection(folds, ChoiceGrid{}, out);
  CHECK(out.scorer == ScorerKind::learned);
  CHECK(out.selection == SelectionKind::tau);
  CHECK(out.selection_value > 0.5);
  CHECK(out.selection_value <= 0.9);
  CHECK(out.inner_avg1 == Approx(0.9));
  ChoiceGrid rank_only;
  rank_only.rank_only = true;  // --choose-selection
  TrainingChoices r;
  afford::cli::choose_scorer_and_selection(folds, rank_only, r);
  CHECK(r.scorer == ScorerKind::learned);
  CHECK(r.selection == SelectionKind::rank);
  CHECK(r.inner_avg1 == Approx(5.0 / 6.0));
  CHECK(r.lines.find(".tau.") == std::string::npos);
}

TEST_CASE("reproduce applies each split's scorer and selection to its test objects",
          "[training_choice]") {
  // rule_knows_best(): object j has 3 + j successes first (s 0.9, P 0.05),
  // then failures (s 0.1, P 0.8). Split 0 (objects o0, o1) under the rule at
  // rho 0.5 keeps its top 5 by s, ties by index: 3/5 and 4/5. Split 1 (o2,
  // o3) under P at tau 0.04 keeps every candidate: 3/10 and 4/10.
  const auto folds = rule_knows_best();
  std::map<std::string, ObjectPredictions> rule_of;
  for (const auto& f : folds) {
    for (const auto& o : f.rule) rule_of[o.name] = o;
  }
  std::vector<afford::cli::ScorerSplit> splits(2);
  splits[0].choice.scorer = ScorerKind::rule;
  splits[0].choice.selection = SelectionKind::rank;
  splits[0].choice.selection_value = 0.5;
  splits[1].test_fold = 1;
  splits[1].choice.scorer = ScorerKind::learned;
  splits[1].choice.selection = SelectionKind::tau;
  splits[1].choice.selection_value = 0.04;
  const std::vector<std::vector<ObjectPredictions>> test{folds[0].learned, folds[1].learned};
  const afford::CurvePoint p = afford::cli::apply_scorer_choices(splits, test, rule_of);
  CHECK(p.avg1 == Approx((0.6 + 0.8 + 0.3 + 0.4) / 4.0));
  CHECK(p.coverage == Approx(1.0));
  CHECK(std::isnan(p.tau));  // the splits' levels differ
  // Learning x rule at one level on both splits: F = P * s ranks the
  // failures (0.08) above the successes (0.045); rho 0.9 keeps one failure.
  for (auto& sp : splits) {
    sp.choice.scorer = ScorerKind::fused;
    sp.choice.selection = SelectionKind::rank;
    sp.choice.selection_value = 0.9;
  }
  const afford::CurvePoint f = afford::cli::apply_scorer_choices(splits, test, rule_of);
  CHECK(f.avg1 == Approx(0.0));
  CHECK(f.tau == 0.9);
  // A test object without rule scores is an error, not a silent P.
  rule_of.erase("o3");
  CHECK_THROWS_WITH(afford::cli::apply_scorer_choices(splits, test, rule_of),
                    Catch::Contains("'o3' has no rule scores"));
  // The inner scores recorded beside the choice are read back from its lines.
  afford::cli::ScorerSplit read;
  afford::cli::choose_scorer_and_selection(folds, ChoiceGrid{}, read.choice);
  afford::cli::read_inner_scores(read);
  const afford::ScorerChoice sc = afford::choose_scorer(folds);
  CHECK(read.inner_best[2] == sc.inner_avg1);  // the rule's best rho won
  CHECK(read.inner_best[0] <= sc.inner_avg1);
  CHECK(read.inner_best[1] <= sc.inner_avg1);
  CHECK(std::isfinite(read.inner_tau_avg1));
  CHECK(read.inner_tau >= 0.0);
}

TEST_CASE("learn's scorer choice: the cache text reads back", "[training_choice]") {
  TrainingChoices a;
  a.scorer = ScorerKind::fused;
  a.selection = SelectionKind::tau;
  a.selection_value = 0.55;
  a.inner_avg1 = 0.8125;
  a.lines = "x=1\ny=2\n";
  TrainingChoices b;
  REQUIRE(afford::cli::read_scorer_choice(afford::cli::scorer_choice_text(a), b));
  CHECK(b.scorer == a.scorer);
  CHECK(b.selection == a.selection);
  CHECK(b.selection_value == a.selection_value);
  CHECK(b.inner_avg1 == a.inner_avg1);
  CHECK(b.lines == a.lines);
  CHECK_FALSE(afford::cli::read_scorer_choice("7 1 0.5 0.5\n", b));
  CHECK_FALSE(afford::cli::read_scorer_choice("2 1 1.5 0.5\n", b));
  CHECK_FALSE(afford::cli::read_scorer_choice("", b));
}

TEST_CASE("select/ cache entries with NaN levels read back", "[training_choice]") {
  // A choice whose inner databases reached no gated or fused point: those
  // levels are NaN, written "nan", which `istream >> double` refuses (the
  // entry was recomputed on every run).
  afford::cli::SelectedParameters a;
  a.multiplier = 1.5;
  a.voting_particles = 48;
  a.inner_avg1 = 0.71875;
  a.inner_tau = 0.65;
  a.inner_rank_level = 0.95;
  a.inner_pooled_level = std::nan("");
  a.inner_gated_tau = std::nan("");
  a.inner_gated_rank_level = -std::nan("");
  a.inner_fused_tau = 0.1 + 0.2;  // 17 digits keep it
  a.inner_fused_rank_level = std::nan("");
  a.scores = "M=2 vp=16: 0.5; M=1.5 vp=48: 0.71875";
  const std::string text = afford::cli::select_entry_text(a);
  REQUIRE(text.find("nan") != std::string::npos);
  afford::cli::SelectedParameters b;
  REQUIRE(afford::cli::read_select_entry(text, b));
  CHECK(b.from_cache);
  CHECK(b.multiplier == a.multiplier);
  CHECK(b.voting_particles == a.voting_particles);
  CHECK(b.inner_avg1 == a.inner_avg1);
  CHECK(b.inner_tau == a.inner_tau);
  CHECK(b.inner_rank_level == a.inner_rank_level);
  CHECK(std::isnan(b.inner_pooled_level));
  CHECK(std::isnan(b.inner_gated_tau));
  CHECK(std::isnan(b.inner_gated_rank_level));
  CHECK(b.inner_fused_tau == a.inner_fused_tau);
  CHECK(std::isnan(b.inner_fused_rank_level));
  CHECK(b.scores == a.scores);
  CHECK(afford::cli::select_entry_text(b) == text);
  // Damaged entries are refused (recomputed), never half read.
  afford::cli::SelectedParameters c;
  CHECK_FALSE(afford::cli::read_select_entry("", c));
  CHECK_FALSE(afford::cli::read_select_entry("1.5 48 0.7\n", c));
  CHECK_FALSE(afford::cli::read_select_entry("1.5 4x8 0.7 0 0 0 0 0 0 0\nM=2\n", c));
  CHECK_FALSE(afford::cli::read_select_entry("1.5 0 0.7 0 0 0 0 0 0 0\nM=2\n", c));
  CHECK_FALSE(afford::cli::read_select_entry("1.5 48 0.7 0 0 0 0 0 0 0\n", c));
  CHECK_FALSE(c.from_cache);
}

namespace {

/// What @p fn printed on stdout.
template <class Fn>
std::string stdout_of(Fn&& fn) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("afford_choice_stdout_" + std::to_string(getpid()) + ".txt");
  std::fflush(stdout);
  const int saved = ::dup(STDOUT_FILENO);
  std::FILE* f = std::fopen(path.c_str(), "w");
  REQUIRE(f != nullptr);
  ::dup2(::fileno(f), STDOUT_FILENO);
  fn();
  std::fflush(stdout);
  ::dup2(saved, STDOUT_FILENO);
  ::close(saved);
  std::fclose(f);
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  in.close();
  std::filesystem::remove(path);
  return text.str();
}

/// The text of file @p p.
std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("learn chooses what its flags leave open, evaluate applies it", "[e2e][cli][choice]") {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("afford_choice_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  const std::string db = (root / "box.afdb").string();
  // Fold 0 of four box objects; the relation and sigma fixed to keep it
  // small, the multiplier, voting particles, scorer and selection chosen.
  const std::vector<std::string> small{"--set",
                                       "box",
                                       "--objects",
                                       "4",
                                       "--fold",
                                       "0",
                                       "--particles",
                                       "300",
                                       "--candidate-frames",
                                       "2",
                                       "--relation",
                                       "U2",
                                       "--sigma",
                                       "5",
                                       "--cache",
                                       (root / "cache").string(),
                                       "--threads",
                                       "2",
                                       "--quiet"};
  std::vector<std::string> learn = small;
  learn.insert(learn.end(), {"--db", db});
  const std::string printed = stdout_of([&] { CHECK(afford::cli::cmd_learn(learn) == 0); });
  CHECK(printed.find("selection_source=chosen_on_training") != std::string::npos);
  CHECK(printed.find("scorer_source=chosen_on_training") != std::string::npos);
  CHECK(printed.find("learn: chosen relation=U2 sigma=5 multiplier=") != std::string::npos);
  CHECK(printed.find("choice: parameters.U2.sigma5.grid=M=2 vp=16: ") != std::string::npos);
  CHECK(printed.find("choice: scorer_choice.inner_avg1.rule.0.99=") != std::string::npos);
  const afford::LearningRecord record = afford::read_database_header(db).record;
  CHECK(record.selection_source == afford::SelectionSource::chosen_on_training);
  CHECK(record.scorer_source == afford::SelectionSource::chosen_on_training);
  CHECK(record.selection != afford::SelectionKind::none);
  CHECK(record.choices.find(
            "chosen.scorer=" + std::string(afford::format_scorer_kind(record.scorer)) + "\n") !=
        std::string::npos);
  CHECK(record.choices.find("chosen.relation=U2\nchosen.sigma=5\n") == 0);
  // A second run reads every inner choice from the cache: the same file.
  const std::string first = text_of(db);
  learn.back() = (root / "again.afdb").string();
  stdout_of([&] { CHECK(afford::cli::cmd_learn(learn) == 0); });
  CHECK(text_of(root / "again.afdb") == first);

  // evaluate on the other built-in box objects' fold 1 applies the stored
  // scorer and selection; the ceiling beside them.
  const std::vector<std::string> evaluate{"--db",
                                          db,
                                          "--set",
                                          "box",
                                          "--fold",
                                          "1",
                                          "--candidate-frames",
                                          "2",
                                          "--out",
                                          (root / "ev").string(),
                                          "--cache",
                                          (root / "cache").string(),
                                          "--threads",
                                          "2",
                                          "--quiet"};
  const std::string ev = stdout_of([&] { CHECK(afford::cli::cmd_evaluate(evaluate) == 0); });
  CHECK(ev.find("evaluate: chosen_avg1=") != std::string::npos);
  CHECK(ev.find("chosen_scorer=" + std::string(afford::format_scorer_kind(record.scorer))) !=
        std::string::npos);
  CHECK(ev.find("chosen_source=chosen_on_training ceiling=") != std::string::npos);
  const std::string summary = text_of(root / "ev" / "summary.csv");
  CHECK(summary.rfind("set,relation,sigma,method,top_avg1,top_avg2,tau_at_top,random,"
                      "coverage_at_top,ceiling,hand\n",
                      0) == 0);
  CHECK(summary.find(",chosen,") != std::string::npos);
  // The chosen row equals the row of its scorer at the same selection.
  const char* same_row = record.scorer == afford::ScorerKind::learned ? ",selected,"
                         : record.scorer == afford::ScorerKind::rule
                             ? ",rule_selected,"
                             : ",rule_times_learned_selected,";
  const auto row_after = [&](const std::string& method) {
    const auto at = summary.find(method);
    REQUIRE(at != std::string::npos);
    const auto start = at + method.size();
    return summary.substr(start, summary.find('\n', start) - start);
  };
  CHECK(row_after(same_row) == row_after(",chosen,"));
  CHECK(text_of(root / "ev" / "REPORT.md").find("ceiling (share of objects") != std::string::npos);

  // predict marks the candidates the stored scorer's selection keeps.
  afford::write_obj(root / "can.obj", afford::shapes::cylinder(0.033, 0.12));
  const std::string pr = stdout_of([&] {
    CHECK(afford::cli::cmd_predict({"--db", db, "--mesh", (root / "can.obj").string(), "--out",
                                    (root / "can.ply").string(), "--candidate-frames", "2",
                                    "--threads", "2"}) == 0);
  });
  CHECK(pr.find(" scorer=" + std::string(afford::format_scorer_kind(record.scorer)) +
                " scorer_source=chosen_on_training") != std::string::npos);

  // --no-choice learns what the flags say, and nothing more.
  std::vector<std::string> fixed = small;
  fixed.insert(fixed.end(), {"--db", (root / "fixed.afdb").string(), "--no-choice"});
  const std::string plain = stdout_of([&] { CHECK(afford::cli::cmd_learn(fixed) == 0); });
  CHECK(plain.find("selection=none selection_source=none") != std::string::npos);
  CHECK(plain.find("scorer=learned scorer_source=given") != std::string::npos);
  CHECK(plain.find("learn: chosen") == std::string::npos);
  CHECK(afford::read_database_header(root / "fixed.afdb").record.choices.empty());
  fs::remove_all(root);
}

TEST_CASE("learn's and evaluate's choice flags: usage errors", "[e2e][cli][choice]") {
  using afford::cli::usage_error;
  const std::string db = (std::filesystem::temp_directory_path() / "afford_choice_x.afdb").string();
  CHECK_THROWS_AS(afford::cli::cmd_learn({"--set", "box", "--db", db, "--no-choice"}), usage_error);
  CHECK_THROWS_AS(
      afford::cli::cmd_learn({"--set", "box", "--db", db, "--relation", "U2", "--no-choice"}),
      usage_error);
  CHECK_THROWS_AS(afford::cli::cmd_learn({"--meshes", "/nonexistent", "--db", db, "--fold", "0"}),
                  usage_error);
  CHECK_THROWS_AS(afford::cli::cmd_learn({"--set", "box", "--db", db, "--scorer", "magic"}),
                  usage_error);
  CHECK_THROWS_AS(afford::cli::cmd_learn({"--set", "box", "--db", db, "--depth-noise", "loud"}),
                  usage_error);
  CHECK_THROWS_AS(afford::cli::cmd_evaluate({"--db", db, "--set", "box", "--meshes", "/tmp",
                                             "--out", "/tmp/afford_choice_ev"}),
                  usage_error);
  CHECK_THROWS_AS(afford::cli::cmd_evaluate({"--db", db, "--set", "box", "--scale", "2", "--out",
                                             "/tmp/afford_choice_ev"}),
                  usage_error);
  CHECK(afford::cli::relations_voting_on_every_object() == std::vector<std::string>{"U1", "U2"});
}
