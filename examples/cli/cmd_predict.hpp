// SPDX-License-Identifier: MIT
/// @file
/// `afford predict`: the voting scheme (Alg. 3) on one mesh with a learned
/// database; writes the object and its candidate grasps coloured from red
/// (P = 0) to green (P = 1), as in the paper's Fig. 26.
#pragma once

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/core/output_check.hpp"
#include "afford/evaluation/baselines/fusion.hpp"
#include "afford/evaluation/rank_selection.hpp"
#include "afford/geometry/io.hpp"
#include "afford/learning/database.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "db_options.hpp"
#include "experiment.hpp"
#include "io_checks.hpp"
#include "mesh_folder.hpp"
#include "scene/mesh_loader.hpp"
#include "user_mesh.hpp"

namespace afford::cli {

namespace detail_predict {

inline constexpr const char* help_text =
    R"(usage: afford predict --db DB --mesh FILE --out PRED.ply [--scale S] [--sigma S]
                      [--csv PRED.csv] [--test-frames F] [--voting-particles K]
                      [--db-probability] [--seed N] [--threads N]
                      [--hand parallel|sdh2]

Senses the mesh with the four simulated depth sensors, builds its candidate
grasps (sigma=3 surflings x 2 templates x 32 rotations) and its relations of
the database's type (at the sigma recorded in the database, or --sigma), and
predicts every candidate by voting (Alg. 3): the mean over its particles of
the mean E of their database neighbours. Writes PRED.ply: the mesh (grey)
and each candidate as a 2 cm segment along its approach ending at the grasp
centre, red (P = 0) to green (P = 1), dark grey when no particle voted.
Coordinates are the mesh's own. The selection recorded in the database
(`afford learn --select-level`, `--select-tau` or `--choose-selection`) is
applied: the CSV's `selected` column marks the candidates it keeps (1) —
the top 1 - RHO fraction of the predicted ones by P (at least one, ties by
candidate index), or those with P >= T; without a recorded selection every
predicted candidate — and the printed line says how many and how the level
was set.

flags:
  --db DB                a database written by `afford learn` (required)
  --mesh FILE            OBJ, STL, PLY or OFF, metres after --scale (required)
  --out PRED.ply         output PLY (required)
  --scale S              multiplies the mesh coordinates (default 1; mm -> m: 0.001)
  --sigma S              relation granularity (default: the database's)
  --csv PRED.csv         also write candidate,gripper,x,y,z,qw,qx,qy,qz,P,votes,selected,
                         rule_score (the geometric rule's score s in [0, 1] of each
                         candidate from the sensed surface, as `afford reproduce`
                         scores it: 0 unless the open hand fits and something lies
                         between the fingers, 1 = antipodal; no learning)
  --test-frames F        sigma=3 surflings that carry candidates (default 24;
                         --candidate-frames F is the same flag)
  --voting-particles K   voting particles per candidate (default: the database's)
  --db-probability       voting: P_k = mean learned P of the DB neighbours
                         (default: their mean E, Alg. 3)
  --hand H               parallel (default) or sdh2: the hand the database was
                         learned for (a database of another hand is refused, exit
                         2); rule_score is that hand's rule (docs/sdh2.md for the
                         SDH-2's); with sdh2 the line ends with hand=sdh2
  --seed N               base seed (default 1)
  --threads N            worker threads, 0 = all cores (default 0)
  --help                 this text

example:
  afford predict --db open_u2b.afdb --mesh pitcher.obj --out pitcher_pred.ply
)";

}  // namespace detail_predict

namespace detail_predict {

/// What `afford predict` was asked, checked before any work.
struct PredictRequest {
  std::filesystem::path db_path, mesh_path, out;
  std::string csv;  ///< --csv, empty without
  double scale = 1.0;
  DatabaseRun run;  ///< the database's settings, --sigma and --voting-particles
};

/// Validates every flag of `afford predict` before any work: no output is
/// an input or cannot be written, the database is readable (and unlike its
/// training record only with a warning).
/// @throws usage_error or afford::io_error naming the flag or file.
inline PredictRequest validate(const Args& args) {
  PredictRequest req;
  req.db_path = args.required("--db");
  req.mesh_path = args.required("--mesh");
  req.out = args.required("--out");
  req.csv = args.get("--csv");
  std::vector<std::filesystem::path> outputs{req.out};
  if (!req.csv.empty()) outputs.emplace_back(req.csv);
  refuse_outputs_that_are_inputs("predict", outputs, {req.db_path, req.mesh_path});
  check_output(req.out, {req.db_path, req.mesh_path});
  if (!req.csv.empty()) {
    check_output(req.csv, {req.db_path, req.mesh_path});
    check_distinct_outputs({req.out, req.csv});
  }
  req.scale = args.get_double("--scale", 1.0, 1e-9, 1e9);
  req.run = read_database_run(args, req.db_path);
  warn_unlike_training("predict", req.run, folder_set_name(req.mesh_path.parent_path()));
  return req;
}

/// Votes on @p object's candidates with the database (relation R), writes
/// PRED.ply and --csv, and prints the figure line; @p shift takes the
/// object back to the mesh's own coordinates.
template <FeatureRelation R>
int predict_relation(const PredictRequest& req, PipelineObject& object,
                     const Eigen::Vector3d& shift) {
  const CliPipeline& config = req.run.config;
  const std::string& relation = req.run.relation;
  const std::size_t sigma = req.run.sigma;
  const LearnConfig& learn = req.run.learn;
  const std::filesystem::path& out = req.out;
  const auto db = ActionPerceptionDB<R, Grasp>::load(req.db_path);
  const DatabaseVoter<R> voter(db, learn.database_probability);
  std::vector<CandidatePrediction> details;
  const ObjectPredictions votes =
      config.predict<R>(voter, object, sigma, learn, config.options.threads, &details);
  const LearningRecord& record = req.run.record;
  // The geometric rule beside the learned P, from the same sensed
  // sub-features (a user may combine them, e.g. P * rule_score).
  const ObjectPredictions rule_pred = rule_predictions(object, config);
  std::vector<double> rule;
  for (const auto& v : rule_pred.predicted) rule.push_back(v.value_or(0.0));
  // The database's scorer (P, s or F = P · s) ranks for its selection.
  const std::vector<ObjectPredictions> scored{record.scorer == ScorerKind::learned ? votes
                                              : record.scorer == ScorerKind::rule
                                                  ? rule_pred
                                                  : rule_times_learned(votes, rule_pred)};
  const std::vector<unsigned char> selected =
      selection_masks(scored, record.selection, record.selection_value).front();
  std::size_t n_selected = 0;
  for (const auto s : selected) n_selected += s;
  // Back to the mesh's own coordinates.
  Eigen::Isometry3d back = Eigen::Isometry3d::Identity();
  back.translation() = -shift;
  PlyScene scene;
  TriangleMesh original = object.mesh;
  for (auto& v : original.vertices) v = back * v;
  scene.add_mesh(original, {170, 170, 170});
  std::size_t predicted = 0;
  double sum = 0.0;
  std::ostringstream csv;
  csv << "candidate,gripper,x,y,z,qw,qx,qy,qz,P,votes,selected,rule_score\n";
  for (std::size_t i = 0; i < object.grasps.size(); ++i) {
    const Eigen::Isometry3d T = back * object.grasps[i].T_world_gripper;
    const Eigen::Vector3d p = T.translation();
    const Eigen::Vector3d z = T.linear().col(2);
    const auto& d = details[i];
    const Rgb c = d.probability ? red_to_green(*d.probability) : Rgb{60, 60, 60};
    scene.add_segment(p - 0.02 * z, p, c);
    if (d.probability) {
      ++predicted;
      sum += *d.probability;
    }
    const PoseXyzq f = to_xyzq(T);
    csv << i << ',' << name(object.grasps[i].gripper) << ',' << csv_number(p.x()) << ','
        << csv_number(p.y()) << ',' << csv_number(p.z()) << ',' << csv_number(f.rotation.w()) << ','
        << csv_number(f.rotation.x()) << ',' << csv_number(f.rotation.y()) << ','
        << csv_number(f.rotation.z()) << ','
        << (d.probability ? csv_number(*d.probability) : std::string("nan")) << ',' << d.votes
        << ',' << (selected[i] ? 1 : 0) << ',' << csv_number(rule[i]) << '\n';
  }
  write_ply(out, scene);
  if (!req.csv.empty()) {
    write_file_atomically(req.csv, [&](std::ostream& o) { o << csv.str(); });
  }
  std::printf(
      "predict: %s relation=%s sigma=%zu candidates=%zu predicted=%zu mean_P=%s -> %s "
      "selected=%zu selection=%s selection_source=%s scorer=%s scorer_source=%s%s\n",
      req.mesh_path.string().c_str(), relation.c_str(), sigma, object.grasps.size(), predicted,
      predicted ? csv_number(sum / static_cast<double>(predicted)).c_str() : "nan",
      out.string().c_str(), n_selected,
      selection_text(record.selection, record.selection_value).c_str(),
      selection_source_text(record).c_str(), std::string(format_scorer_kind(record.scorer)).c_str(),
      std::string(format_selection_source(record.scorer_source)).c_str(),
      hand_suffix(config.hand).c_str());
  return 0;
}

/// Runs what @p req asks: the mesh sensed, its candidates made, then
/// predict_relation() with the database's relation.
inline int run(const PredictRequest& req) {
  const TriangleMesh mesh = load_user_mesh(req.mesh_path, req.scale);
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  PipelineObject object = user_object(mesh, req.mesh_path.stem().string(), "user", 0, &shift);
  req.run.config.sense_and_extract(object);
  object.grasps = req.run.config.candidates(object);
  return with_relation(req.run.relation,
                       [&]<class R>() { return predict_relation<R>(req, object, shift); });
}

}  // namespace detail_predict

/// `afford predict` (see the help text): parse, validate, run.
inline int cmd_predict(const std::vector<std::string>& words) {
  const auto args = parse_subcommand(
      "predict", words,
      {{"--db", "--mesh", "--out", "--scale", "--sigma", "--csv", "--candidate-frames",
        "--test-frames", "--seed", "--threads", "--voting-particles", "--hand"},
       {"--db-probability"}},
      detail_predict::help_text);
  if (!args) return 0;
  return detail_predict::run(detail_predict::validate(*args));
}

}  // namespace afford::cli
