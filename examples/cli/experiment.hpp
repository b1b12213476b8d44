// SPDX-License-Identifier: MIT
/// @file
/// One cell of the paper's experiment matrix (set × relation × σ), run with
/// 2-fold cross-validation: learn on one fold, predict the other (voting,
/// Alg. 3, and direct proposition, §4.3.1), and back. Shared by
/// `afford reproduce` and `afford evaluate`.
#pragma once

#include <chrono>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "afford/evaluation/curves.hpp"
#include "afford/evaluation/folds.hpp"
#include "afford/evaluation/histogram.hpp"
#include "afford/evaluation/relative_action_map.hpp"
#include "pipeline.hpp"

namespace afford::cli {

/// What one cell produced.
struct CellResult {
  std::string set;
  std::string relation;
  std::size_t sigma = 0;
  SelectionCurve curve;                        ///< voting, over every object of the set
  std::vector<ObjectPredictions> predictions;  ///< per object (test fold of its split)
  double direct_avg1 = 0.0;  ///< direct: mean over objects of their success (0 if none)
  double direct_avg2 = std::numeric_limits<double>::quiet_NaN();  ///< over objects with proposals
  double direct_coverage = 0.0;                                   ///< objects with ≥ 1 proposal
  std::size_t direct_proposals = 0;                               ///< over all objects
  double direct_tau = 0.0;  ///< the P a DB particle needs to propose (DirectParams)
  double direct_pooled = std::numeric_limits<double>::quiet_NaN();  ///< mean E over all proposals
  std::size_t db_particles[2] = {0, 0};  ///< DB size per split (test fold 0, 1)
  std::string thresholds;                ///< stage-2 thresholds of the split testing fold 1
  double seconds = 0.0;                  ///< wall time of the cell
  /// Support and probability of the DB learned on fold 0 (tested on fold 1).
  std::vector<double> supports;
  std::vector<double> probabilities;
  /// Relative actions of that DB (Fig. 25; order-1 relations only).
  std::vector<RelativeAction> relative_actions;
};

/// Options of run_cell().
struct CellOptions {
  bool direct = true;          ///< also run the direct proposition
  bool keep_database = false;  ///< fill CellResult::supports/probabilities/relative_actions
  std::size_t max_relative_actions = 20000;  ///< cap on the Fig. 25 scatter
};

namespace detail {
template <FeatureRelation R>
std::string format_thresholds(const threshold_vector<R>& t) {
  const auto names = threshold_names<R>();
  std::string s;
  for (std::size_t d = 0; d < names.size(); ++d) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%s%s=%.4g", d ? " " : "", std::string(names[d]).c_str(),
                  t[static_cast<Eigen::Index>(d)]);
    s += buf;
  }
  return s;
}
}  // namespace detail

/// Runs one cell on prepared @p objects (their folds decide the splits).
/// Every object is predicted by the DB learned on the other fold. Objects of
/// a fold with no training counterpart are skipped.
template <FeatureRelation R>
CellResult run_cell(std::vector<PipelineObject>& objects, const std::string& set, std::size_t sigma,
                    const PipelineConfig& config, const LearnConfig& learn,
                    const CellOptions& options = {}) {
  const auto t0 = std::chrono::steady_clock::now();
  CellResult cell;
  cell.set = set;
  cell.relation = std::string(relation_traits<R>::name);
  cell.sigma = sigma;
  cell.direct_tau = learn.direct.min_probability;
  std::vector<int> folds;
  for (const auto& o : objects) folds.push_back(o.fold);
  std::size_t with_proposals = 0;
  double direct_sum = 0.0;
  double pooled_sum = 0.0;
  std::size_t pooled_n = 0;
  std::size_t direct_objects = 0;
  for (const FoldSplit& split : fold_splits(folds)) {
    std::vector<PipelineObject*> train;
    for (const auto i : split.train) train.push_back(&objects[i]);
    if (train.empty()) continue;
    LearnedModel<R> model;
    try {
      model = learn_model<R>(train, sigma, config, learn);
    } catch (const invalid_argument&) {
      // No particle could be made (e.g. no boundary on any training object
      // for a β relation): every test object of this split gets no prediction.
      for (const auto i : split.test) {
        ObjectPredictions o;
        o.name = objects[i].name;
        o.predicted.assign(objects[i].grasps.size(), std::nullopt);
        for (const auto& g : objects[i].grasps) o.evaluated.push_back(g.evaluation());
        cell.predictions.push_back(std::move(o));
        ++direct_objects;
      }
      continue;
    }
    cell.db_particles[split.test_fold == 0 ? 0 : 1] = model.db.size();
    if (split.test_fold == 1) {
      cell.thresholds = detail::format_thresholds<R>(model.db.thresholds());
      if (options.keep_database) {
        for (const auto& n : model.db.evaluations()) {
          cell.supports.push_back(static_cast<double>(n.support));
          cell.probabilities.push_back(std::isnan(n.probability) ? 0.0 : n.probability);
        }
        const auto ps = model.db.particles();
        const std::size_t step = std::max<std::size_t>(
            1, ps.size() / std::max<std::size_t>(1, options.max_relative_actions));
        for (std::size_t k = 0; k < ps.size(); k += step) {
          RelativeAction a;
          a.T_relation_action = ps[k].relative_pose();
          a.kind = ps[k].kind;
          a.probability = cell.probabilities[k];
          a.support = cell.supports[k];
          cell.relative_actions.push_back(a);
        }
      }
    }
    const DatabaseVoter<R> voter(model.db, learn.database_probability);
    for (const auto i : split.test) {
      cell.predictions.push_back(
          predict_object<R>(voter, objects[i], sigma, config, learn, config.threads));
      if (options.direct) {
        const DirectOutcome d =
            direct_object<R>(model, objects[i], sigma, config, learn, config.threads);
        ++direct_objects;
        cell.direct_proposals += d.proposals;
        if (d.evaluated > 0) {
          ++with_proposals;
          direct_sum += d.success;
          pooled_sum += d.success * static_cast<double>(d.evaluated);
          pooled_n += d.evaluated;
        }
      }
    }
  }
  cell.curve = selection_curve(cell.predictions);
  if (options.direct && direct_objects > 0) {
    cell.direct_avg1 = direct_sum / static_cast<double>(direct_objects);
    cell.direct_coverage =
        static_cast<double>(with_proposals) / static_cast<double>(direct_objects);
    if (with_proposals > 0) cell.direct_avg2 = direct_sum / static_cast<double>(with_proposals);
    if (pooled_n > 0) cell.direct_pooled = pooled_sum / static_cast<double>(pooled_n);
  }
  cell.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return cell;
}

/// run_cell() for a relation named at run time (see with_relation()).
inline CellResult run_cell_named(const std::string& relation, std::vector<PipelineObject>& objects,
                                 const std::string& set, std::size_t sigma,
                                 const PipelineConfig& config, const LearnConfig& learn,
                                 const CellOptions& options = {}) {
  return with_relation(relation, [&]<class R>() {
    return run_cell<R>(objects, set, sigma, config, learn, options);
  });
}

/// The random chance of a set: mean over objects of their mean E.
inline double set_random_chance(const std::vector<PipelineObject>& objects) {
  double s = 0.0;
  std::size_t n = 0;
  for (const auto& o : objects) {
    if (o.grasps.empty()) continue;
    s += o.random_chance();
    ++n;
  }
  return n > 0 ? s / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN();
}

/// The summary.csv header shared by reproduce and evaluate.
inline constexpr const char* summary_header =
    "set,relation,sigma,method,top_avg1,top_avg2,tau_at_top,random,coverage_at_top";

/// The two summary rows (voting, direct) of a cell.
inline std::string summary_rows(const CellResult& c, bool with_direct = true) {
  const TopPoint top = top_point(c.curve);
  std::string s = c.set + "," + c.relation + "," + std::to_string(c.sigma) + ",voting," +
                  csv_number(top.avg1) + "," + csv_number(top.avg2) + "," + csv_number(top.tau) +
                  "," + csv_number(c.curve.random) + "," + csv_number(top.coverage) + "\n";
  if (with_direct) {
    s += c.set + "," + c.relation + "," + std::to_string(c.sigma) + ",direct," +
         csv_number(c.direct_avg1) + "," + csv_number(c.direct_avg2) + "," +
         csv_number(c.direct_tau) + "," + csv_number(c.curve.random) + "," +
         csv_number(c.direct_coverage) + "\n";
  }
  return s;
}

}  // namespace afford::cli
