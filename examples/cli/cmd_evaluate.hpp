// SPDX-License-Identifier: MIT
/// @file
/// `afford evaluate`: a learned database on the user's own meshes. Each
/// mesh's candidate grasps are simulated (the ground truth E) and predicted
/// by voting (Alg. 3); the selection-threshold curves (§6.2), a per-object
/// table, summary.csv and a short report are written.
#pragma once

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/learning/database.hpp"
#include "args.hpp"
#include "db_options.hpp"
#include "experiment.hpp"
#include "pipeline.hpp"
#include "plot.hpp"
#include "scene/mesh_loader.hpp"

namespace afford::cli {

namespace detail_evaluate {

inline constexpr const char* help_text =
    R"(usage: afford evaluate --db DB --meshes DIR --out DIR2 [--scale S] [--sigma S]
                       [--candidate-frames F] [--cache DIR] [--no-cache]
                       [--seed N] [--threads N]

For each mesh in DIR (*.obj, *.stl, *.ply, sorted by name; metres after
--scale): the four simulated depth sensors, sub-features, candidate grasps
on sigma=3 surflings (2 templates x 32 rotations), each simulated with the
ODE simulator as ground truth (cached), and predicted with the database by
voting (Alg. 3). Writes
  DIR2/curve.csv     tau,avg1,avg2,random,coverage,objects_selected,candidates_selected
  DIR2/curve.png     Avg-1 (full), Avg-2 (dashed), random (dashed black)
  DIR2/objects.csv   object,candidates,predicted,random,success_at_top
  DIR2/summary.csv   set,relation,sigma,method,top_avg1,top_avg2,tau_at_top,random,coverage_at_top
                     (set = the name of DIR)
  DIR2/REPORT.md     a short report

flags:
  --db DB                a database written by `afford learn` (required)
  --meshes DIR           folder of meshes (required)
  --out DIR2             output folder (required; created)
  --scale S              multiplies mesh coordinates (default 1; mm -> m: 0.001)
  --sigma S              relation granularity (default: the database's)
  --candidate-frames F   sigma=3 surflings per object that carry candidates (default 24)
  --cache DIR            cache of simulated grasps (default DIR2/.cache)
  --no-cache             neither read nor write the cache
  --db-probability       voting: P_k = mean learned P of the DB neighbours
                         (default: their mean E, Alg. 3)
  --seed N               base seed (default 1)
  --threads N            worker threads, 0 = all cores (default 0)
  --help                 this text

example:
  afford evaluate --db open_u2b.afdb --meshes ycb_containers/ --out eval_ycb --scale 1
)";

inline bool is_mesh_file(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e == ".obj" || e == ".stl" || e == ".ply";
}

}  // namespace detail_evaluate

/// `afford evaluate` (see the help text).
inline int cmd_evaluate(const std::vector<std::string>& words) {
  using namespace detail_evaluate;
  namespace fs = std::filesystem;
  Args args("evaluate",
            {"--db", "--meshes", "--out", "--scale", "--sigma", "--candidate-frames", "--cache",
             "--seed", "--threads"},
            {"--no-cache", "--db-probability"});
  args.parse(words);
  if (args.help()) {
    std::fputs(help_text, stdout);
    return 0;
  }
  const fs::path db_path = args.required("--db");
  const fs::path dir = args.required("--meshes");
  const fs::path out = args.required("--out");
  const double scale = args.get_double("--scale", 1.0, 1e-9, 1e9);
  const DatabaseRun run = read_database_run(args, db_path);
  CliPipeline config = run.config;
  const std::string& relation = run.relation;
  const std::size_t sigma = run.sigma;
  const LearnConfig& learn = run.learn;

  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw io_error(dir.string() + ": not a directory");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file() && is_mesh_file(e.path())) files.push_back(e.path());
  }
  if (ec) throw io_error(dir.string() + ": cannot list: " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw io_error(dir.string() + ": no .obj, .stl or .ply mesh in it");
  fs::create_directories(out, ec);
  if (ec) throw io_error(out.string() + ": cannot create directory: " + ec.message());
  if (!args.has("--no-cache")) {
    config.cache.directory = args.has("--cache") ? fs::path(args.get("--cache")) : out / ".cache";
    fs::create_directories(config.cache.directory, ec);
  }
  std::string set = fs::absolute(dir).lexically_normal().filename().string();
  if (set.empty()) set = fs::absolute(dir).lexically_normal().parent_path().filename().string();
  if (set.empty()) set = "user";
  for (char& c : set) {
    if (c == ',' || c == '\n' || c == '\r') c = '_';
  }

  std::vector<PipelineObject> objects;
  for (std::size_t i = 0; i < files.size(); ++i) {
    const TriangleMesh mesh = scene::load_mesh(files[i], scale);
    objects.push_back(
        user_object(mesh, files[i].stem().string(), set, static_cast<int>(i), nullptr));
  }
  progress("evaluate: preparing " + std::to_string(objects.size()) + " meshes");
  config.prepare(objects);

  return with_relation(relation, [&]<class R>() {
    const auto db = ActionPerceptionDB<R, Grasp>::load(db_path);
    const DatabaseVoter<R> voter(db, learn.database_probability);
    std::vector<ObjectPredictions> preds;
    for (auto& o : objects) {
      preds.push_back(config.predict<R>(voter, o, sigma, learn, config.options.threads));
    }
    const SelectionCurve curve = selection_curve(preds);
    const TopPoint top = top_point(curve);
    write_curve_csv(out / "curve.csv", curve);
    const PlotResult plot = plot_curves(
        out / "curve.png", set + ": " + relation + ", sigma " + std::to_string(sigma) + " (voting)",
        {{relation, out / "curve.csv"}});
    std::ostringstream objs;
    objs << "object,candidates,predicted,random,success_at_top\n";
    for (std::size_t i = 0; i < preds.size(); ++i) {
      std::size_t n_pred = 0;
      double sel = 0.0;
      std::size_t n_sel = 0;
      for (std::size_t k = 0; k < preds[i].predicted.size(); ++k) {
        if (!preds[i].predicted[k]) continue;
        ++n_pred;
        if (*preds[i].predicted[k] >= top.tau - 1e-12) {
          sel += preds[i].evaluated[k];
          ++n_sel;
        }
      }
      objs << preds[i].name << ',' << preds[i].predicted.size() << ',' << n_pred << ','
           << csv_number(random_chance(preds[i])) << ','
           << (n_sel ? csv_number(sel / static_cast<double>(n_sel)) : std::string("nan")) << '\n';
    }
    write_file_atomically(out / "objects.csv", [&](std::ostream& o) { o << objs.str(); });
    write_file_atomically(out / "summary.csv", [&](std::ostream& o) {
      o << summary_header << '\n'
        << set << ',' << relation << ',' << sigma << ",voting," << csv_number(top.avg1) << ','
        << csv_number(top.avg2) << ',' << csv_number(top.tau) << ',' << csv_number(curve.random)
        << ',' << csv_number(top.coverage) << '\n';
    });
    std::ostringstream r;
    r << "# afford evaluate: " << set << "\n\n"
      << "Database `" << db_path.string() << "` (" << relation << ", σ = " << sigma << ", "
      << db.size() << " particles) on " << objects.size() << " meshes from `" << dir.string()
      << "` (scale " << scale << ").\n\n"
      << "| measure | value |\n|---|---|\n"
      << "| random chance (mean E of all candidates, per object) | " << csv_number(curve.random)
      << " |\n| top Avg-1 | " << csv_number(top.avg1) << " |\n| Avg-2 at top | "
      << csv_number(top.avg2) << " |\n| τ at top | " << csv_number(top.tau)
      << " |\n| coverage at top | " << csv_number(top.coverage) << " |\n| max Avg-2 (τ) | "
      << csv_number(top.max_avg2) << " (" << csv_number(top.tau_max_avg2) << ") |\n\n"
      << "Per object: objects.csv; curve: curve.csv"
      << (plot.made ? ", curve.png" : " (no PNG: " + plot.message + ")") << ".\n";
    write_file_atomically(out / "REPORT.md", [&](std::ostream& o) { o << r.str(); });
    std::printf(
        "evaluate: %zu meshes, random=%s top_avg1=%s top_avg2=%s tau=%s coverage=%s -> %s\n",
        objects.size(), csv_number(curve.random).c_str(), csv_number(top.avg1).c_str(),
        csv_number(top.avg2).c_str(), csv_number(top.tau).c_str(), csv_number(top.coverage).c_str(),
        out.string().c_str());
    if (!plot.made) std::fprintf(stderr, "evaluate: %s\n", plot.message.c_str());
    return 0;
  });
}

}  // namespace afford::cli
