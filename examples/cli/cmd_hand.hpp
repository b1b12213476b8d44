// SPDX-License-Identifier: MIT
/// @file
/// `afford hand`: a hand as PNG and PLY pictures — open in a template's
/// pre-shape alone, in the first successful grasp of an object's candidates
/// (as `afford simulate` makes them), or in one row of a grasp CSV
/// simulated again (its label checked). The pictures are those of
/// examples/sdh2_scene (ode/grasp_scene.hpp draws both).
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/action/gripper.hpp"
#include "afford/action/hand.hpp"
#include "afford/core/error.hpp"
#include "afford/core/output_check.hpp"
#include "afford/core/pose.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/pipeline/object.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "grasp_csv_row.hpp"
#include "hand_flag.hpp"
#include "io_checks.hpp"
#include "ode/describe.hpp"
#include "ode/grasp_scene.hpp"
#include "user_mesh.hpp"

namespace afford::cli {

namespace detail_hand {

inline constexpr const char* help_text =
    R"(usage: afford hand --out DIR [--hand parallel|sdh2] [--template SidePinch|Top|all]
                   [--object NAME [--set S] | --mesh FILE [--scale S] [--density D]]
                   [--grasps GRASPS.csv --row N [--mesh FILE]]
                   [--candidate-frames F] [--seed N]
                   [--azimuth RAD] [--elevation RAD] [--size PIXELS]

Draws a hand as pictures: DIR/<stem>.png (an orthographic rendering) and
DIR/<stem>.ply (the same scene for MeshLab & co.), seen in the grasp frame
turned so that the hand approaches from above.

Without an object, the open hand of each template alone (the SDH-2 in the
template's pre-shape, paper Fig. 18):
  <hand>_<Template>_preshape
With --object (a built-in object, `afford objects` lists them) or --mesh (a
user mesh, loaded and centred as `afford simulate --mesh` does): the
object's candidates of each template, made as `afford simulate` makes them
(sigma=3 surflings of the sensed object, --seed, --candidate-frames), are
simulated in order until the first success:
  <hand>_<Template>_<object>_open    the open hand at the start pose
  <hand>_<Template>_<object>_grasp   hand and object where they ended
                                     (hand green: held; contacts yellow)
With --grasps and --row: row N (1 = the first after the header) of a grasp
CSV of `afford simulate` (object,template,x,y,z,qw,qx,qy,qz,outcome,reason)
or of `afford predict --csv` (gripper for template, no object: give --mesh)
is simulated again at its pose (simulate's poses are exact: the same
verdict) and drawn as <hand>_<Template>_<object>_row<N>_{open,grasp}. The
hand, the seed and a user mesh's density come from GRASPS.csv.meta.txt when
it exists (a --hand that differs from it is refused).

Prints one line per picture pair, key=value:
  hand=<h> template=<T> object=<o> candidate=<i> tried=<n> outcome=<o>
  reason=<r> slip_distance=<m> slip_angle=<rad> steps=<n>
  finger_contacts=<a,b[,c]> open=<png> grasp=<png>
(candidate: the grasp's index among the object's candidates, its row - 1
in simulate's CSV of that object alone with the same --seed and
--candidate-frames; tried: candidates of the template simulated.) With
--grasps, row=<N> replaces candidate and tried, and the line ends with
  label=<outcome in the CSV> label_reproduced=yes|no
(label=none for a CSV without an outcome column).

flags:
  --out DIR              the folder of the pictures (made if missing; required)
  --hand H               parallel (the two-finger jaw, default) or sdh2 (the
                         three-finger Schunk SDH-2, docs/sdh2.md)
  --template T           SidePinch, Top or all (default all)
  --object NAME          a built-in object by name ("cup_0") or id within --set
  --set S                box, round or open: where --object is looked up
                         (needed only when the name is in several sets)
  --mesh FILE            a user mesh (OBJ, STL, PLY, OFF), metres after --scale
  --scale S              multiplies the mesh coordinates (default 1)
  --density D            kg/m^3 of the --mesh object (default 500)
  --grasps FILE          a grasp CSV of afford simulate or predict
  --row N                its row to draw (1 = the first after the header)
  --candidate-frames F   sigma=3 surflings that carry candidates (default 24)
  --seed N               base seed (default 1; with --grasps, the meta file's)
  --azimuth RAD          view azimuth (default per hand and template: SDH-2
                         SidePinch 0.35, Top -1.1; parallel jaw 1.2)
  --elevation RAD        view elevation in [-1.5, 1.5] (default 0.3)
  --size PIXELS          the PNG's width and height, 64..4096 (default 560)
  --help                 this text

examples:
  afford hand --hand sdh2 --out pictures
  afford hand --hand sdh2 --template Top --object cube_1 --out pictures
  afford hand --grasps box_sdh2.csv --row 7 --out pictures
)";

/// Where the pictured hand comes from.
enum class HandSource : std::uint8_t {
  preshape,  ///< the open hand alone
  object,    ///< the first success among an object's candidates
  row,       ///< one row of a grasp CSV
};

/// What `afford hand` was asked, checked before any work.
struct HandRequest {
  std::filesystem::path out;
  Hand hand = Hand::parallel;
  std::vector<GripperTemplate> templates;
  HandSource source = HandSource::preshape;
  std::string object;                         ///< --object, or the row's object
  std::optional<ObjectSet> set;               ///< --set
  std::filesystem::path mesh;                 ///< --mesh (empty: a built-in object)
  double scale = 1.0;                         ///< --scale
  double density = 0.0;                       ///< a user mesh's kg/m³ (0: the simulator's default)
  std::filesystem::path grasps;               ///< --grasps
  std::size_t row = 0;                        ///< --row
  GraspCsvRow csv_row;                        ///< the row read
  std::uint64_t seed = 1;                     ///< --seed (or the meta file's)
  std::size_t frames = 24;                    ///< --candidate-frames
  std::optional<double> azimuth;              ///< --azimuth (else default_view())
  double elevation = 0.3;                     ///< --elevation
  int size = 560;                             ///< --size
  std::vector<std::filesystem::path> inputs;  ///< --mesh, --grasps and its meta file
};

/// The view of template @p t's pictures: default_view() of the hand and
/// template, with --azimuth, --elevation and --size applied.
inline ode::PictureView view_of(const HandRequest& req, GripperTemplate t) {
  ode::PictureView v = ode::default_view(req.hand, t);
  if (req.azimuth) v.azimuth = *req.azimuth;
  v.elevation = req.elevation;
  v.size = req.size;
  return v;
}

/// The stem of template @p t's pictures ("sdh2_Top_cube_1"; "_preshape",
/// "_open", "_grasp" follow).
inline std::string stem_of(const HandRequest& req, GripperTemplate t) {
  std::string s = std::string(name(req.hand)) + "_" + std::string(name(t));
  if (req.source == HandSource::preshape) return s;
  s += "_" + req.object;
  if (req.source == HandSource::row) s += "_row" + std::to_string(req.row);
  return s;
}

/// Every file `afford hand` will write for @p req.
inline std::vector<std::filesystem::path> outputs_of(const HandRequest& req) {
  std::vector<std::filesystem::path> out;
  for (const GripperTemplate t : req.templates) {
    const std::string stem = stem_of(req, t);
    const std::vector<std::string> kinds = req.source == HandSource::preshape
                                               ? std::vector<std::string>{"_preshape"}
                                               : std::vector<std::string>{"_open", "_grasp"};
    for (const std::string& k : kinds) {
      for (const char* ext : {".png", ".ply"}) out.push_back(req.out / (stem + k + ext));
    }
  }
  return out;
}

/// --template: SidePinch, Top or all (default all).
/// @throws usage_error for another name.
inline std::vector<GripperTemplate> template_flag(const Args& args) {
  const std::string t = args.get("--template", "all");
  if (t == "all") return {all_gripper_templates.begin(), all_gripper_templates.end()};
  if (const auto g = gripper_template_from_name(t)) return {*g};
  throw usage_error("hand: --template: expected SidePinch, Top or all, got '" + t + "'");
}

/// The flags that go together: one source, and each flag with its partner.
/// @throws usage_error naming the flags.
inline void check_combinations(const Args& args) {
  const auto refuse = [&](bool bad, const std::string& why) {
    if (bad) throw usage_error("hand: " + why);
  };
  const bool grasps = args.has("--grasps");
  refuse(grasps != args.has("--row"), "--grasps and --row go together");
  refuse(args.has("--object") && args.has("--mesh"), "give --object or --mesh, not both");
  refuse(grasps && args.has("--object"),
         "--grasps names its objects (a user mesh's: give --mesh), not --object");
  refuse(grasps && args.has("--template"), "--grasps names its template, not --template");
  refuse(grasps && args.has("--candidate-frames"),
         "--candidate-frames does not apply to --grasps (its row holds the pose)");
  refuse(args.has("--set") && !args.has("--object") && !grasps,
         "--set needs --object (or --grasps)");
  refuse((args.has("--scale") || args.has("--density")) && !args.has("--mesh"),
         "--scale and --density apply to --mesh");
  refuse(args.has("--candidate-frames") && !args.has("--object") && !args.has("--mesh"),
         "--candidate-frames needs --object or --mesh");
}

/// The view flags and the simple values of @p args.
/// @throws usage_error for a value out of range.
inline void value_flags(const Args& args, HandRequest& req) {
  if (args.has("--azimuth")) req.azimuth = args.get_double("--azimuth", 0.0, -10.0, 10.0);
  req.elevation = args.get_double("--elevation", 0.3, -1.5, 1.5);
  req.size = static_cast<int>(args.get_int("--size", 560, 64, 4096));
  req.seed = static_cast<std::uint64_t>(args.get_int("--seed", 1, 0));
  req.frames = static_cast<std::size_t>(args.get_int("--candidate-frames", 24, 1, 100000));
  req.scale = args.get_double("--scale", 1.0, 1e-9, 1e9);
  if (args.has("--density")) req.density = args.get_double("--density", 0.0, 1e-3, 1e6);
  if (args.has("--set")) {
    try {
      req.set = parse_object_set(args.get("--set"));
    } catch (const invalid_argument& e) {
      throw usage_error(std::string("hand: --set: ") + e.what());
    }
  }
}

/// The row of --grasps and what its meta file says: the template, the
/// object, the hand (a --hand that differs is refused), the seed and a user
/// mesh's density.
/// @throws usage_error or afford::io_error naming the file, row or column.
inline void row_source(const Args& args, HandRequest& req) {
  req.grasps = args.get("--grasps");
  req.row = static_cast<std::size_t>(args.get_int("--row", 1, 1));
  req.csv_row = read_grasp_csv_row(req.grasps, req.row);
  req.templates = {req.csv_row.gripper};
  const std::filesystem::path meta_path = std::filesystem::path(req.grasps) += ".meta.txt";
  if (std::filesystem::exists(meta_path)) req.inputs.push_back(meta_path);
  const GraspCsvMeta meta = read_grasp_csv_meta(meta_path);
  if (meta.hand) {
    if (args.has("--hand") && *meta.hand != req.hand) {
      throw usage_error("hand: --hand " + std::string(name(req.hand)) + ": " + meta_path.string() +
                        " says its grasps are of the hand '" + std::string(name(*meta.hand)) +
                        "'; drop --hand or pass --hand " + std::string(name(*meta.hand)));
    }
    req.hand = *meta.hand;
  }
  if (meta.seed && !args.has("--seed")) req.seed = *meta.seed;
  if (!meta.simulator.empty() && meta.simulator != ode::simulator_version) {
    std::fprintf(stderr,
                 "afford hand: note: %s was simulated by %s, this is %s: its label may differ\n",
                 req.grasps.string().c_str(), meta.simulator.c_str(),
                 std::string(ode::simulator_version).c_str());
  }
  const std::string stem = req.mesh.empty() ? std::string() : req.mesh.stem().string();
  req.object = req.csv_row.object.empty() ? stem : req.csv_row.object;
  if (req.object.empty()) {
    throw usage_error("hand: " + req.grasps.string() +
                      " has no object column (a CSV of afford predict): give the mesh it was "
                      "predicted on with --mesh");
  }
  if (!req.mesh.empty() && req.density == 0.0) {
    if (const auto d = meta.densities.find(req.object); d != meta.densities.end()) {
      req.density = d->second;
    }
  }
}

/// Validates every flag of `afford hand` before any work: the source, the
/// row of --grasps, and the outputs (no output is an input; the folder can
/// be made).
/// @throws usage_error or afford::io_error naming the flag, file or row.
inline HandRequest validate(const Args& args) {
  check_combinations(args);
  HandRequest req;
  req.out = args.required("--out");
  req.hand = hand_flag(args, "hand");
  req.templates = template_flag(args);
  value_flags(args, req);
  if (args.has("--mesh")) {
    req.mesh = args.get("--mesh");
    req.inputs.push_back(req.mesh);
  }
  if (args.has("--grasps")) {
    req.source = HandSource::row;
    req.inputs.emplace_back(args.get("--grasps"));
    row_source(args, req);
  } else if (args.has("--object") || args.has("--mesh")) {
    req.source = HandSource::object;
    req.object = args.has("--object") ? args.get("--object") : req.mesh.stem().string();
  }
  if (const auto clash = find_output_input_clash({req.out}, req.inputs)) {
    throw usage_error("hand: --out '" + req.out.string() + "' is the input '" +
                      clash->input.string() + "': --out names a folder for the pictures");
  }
  check_output_directory(req.out);
  refuse_outputs_that_are_inputs("hand", outputs_of(req), req.inputs);
  return req;
}

/// The built-in object @p wanted (a name or an id within --set), with the
/// meshes of seed @p seed; @p what names it in messages.
/// @throws usage_error when no set (or several: --set chooses) has it.
inline PipelineObject builtin_object(const HandRequest& req, const std::string& wanted,
                                     const std::string& what) {
  std::vector<PipelineObject> found;
  std::vector<std::string> sets;
  for (const ObjectSet s : {ObjectSet::box, ObjectSet::round, ObjectSet::open}) {
    if (req.set && *req.set != s) continue;
    for (PipelineObject& o : builtin_objects(s, 0, req.seed)) {
      if (o.name == wanted || (req.set && std::to_string(o.id) == wanted)) {
        found.push_back(std::move(o));
        sets.emplace_back(format_object_set(s));
      }
    }
  }
  if (found.size() == 1) return std::move(found.front());
  if (found.empty()) {
    throw usage_error("hand: " + what + " '" + wanted + "' is no built-in object" +
                      (req.set ? " of the set '" + std::string(format_object_set(*req.set)) + "'"
                               : std::string()) +
                      " (afford objects --set box|round|open --out DIR names them in "
                      "DIR/manifest.csv; a user mesh: --mesh FILE)");
  }
  throw usage_error("hand: " + what + " '" + wanted + "' is in the sets " + sets[0] + " and " +
                    sets[1] + ": pass --set");
}

/// The object of @p req (built-in or --mesh, centred; @p shift receives the
/// centring, original = centred - shift).
/// @throws usage_error or afford::io_error.
inline PipelineObject object_of(const HandRequest& req, Eigen::Vector3d& shift) {
  shift = Eigen::Vector3d::Zero();
  if (req.mesh.empty()) {
    const std::string what =
        req.source == HandSource::row
            ? "row " + std::to_string(req.row) + " of " + req.grasps.string() + " names the object"
            : std::string("--object");
    return builtin_object(req, req.object, what);
  }
  PipelineObject o =
      user_object(load_user_mesh(req.mesh, req.scale), req.object, "user", 0, &shift);
  o.density = req.density;
  return o;
}

/// The pipeline of @p req: its hand, seed and candidate frames, no cache.
inline CliPipeline pipeline_of(const HandRequest& req) {
  CliPipeline config = make_pipeline();
  use_hand(config, req.hand);
  config.options.seed = req.seed;
  config.options.candidate_frames = req.frames;
  return config;
}

/// A simulated grasp and how it went, for the pictures and the line.
struct Pictured {
  Grasp grasp;
  GraspResult result;
  ode::GraspTrace trace;
};

/// Writes the open and final pictures of @p p and returns the line's tail
/// from outcome on (the caller prints the head).
inline std::string write_pair(const HandRequest& req, const CliPipeline& config,
                              const PipelineObject& object, const Pictured& p) {
  const GripperTemplate t = p.grasp.gripper;
  const std::string stem = stem_of(req, t);
  const ode::PictureView view = view_of(req, t);
  const ode::GraspTrace open = ode::open_trace(config.simulator.params(), p.grasp);
  ode::write_picture(req.out, stem + "_open",
                     ode::grasp_scene(object.mesh, p.grasp, open, GraspOutcome::unevaluated),
                     p.grasp, view);
  ode::write_picture(req.out, stem + "_grasp",
                     ode::grasp_scene(object.mesh, p.grasp, p.trace, p.result.outcome), p.grasp,
                     view);
  std::string contacts;
  for (const int c : p.result.finger_contacts) {
    contacts += (contacts.empty() ? "" : ",") + std::to_string(c);
  }
  const GraspResult& r = p.result;
  return "outcome=" + std::string(name(r.outcome)) + " reason=" + r.reason +
         " slip_distance=" + format_number(r.slip_distance) +
         " slip_angle=" + format_number(r.slip_angle) + " steps=" + std::to_string(r.steps) +
         " finger_contacts=" + (contacts.empty() ? std::string("none") : contacts) +
         " open=" + (req.out / (stem + "_open.png")).string() +
         " grasp=" + (req.out / (stem + "_grasp.png")).string();
}

/// The open hand of each template alone.
inline int run_preshapes(const HandRequest& req) {
  make_output_directory(req.out);
  const ode::SimulatorParams params = ode::simulator_params(req.hand);
  for (const GripperTemplate t : req.templates) {
    const std::string stem = stem_of(req, t) + "_preshape";
    ode::write_picture(req.out, stem, ode::preshape_scene(params, t), Grasp{}, view_of(req, t));
    std::printf("hand=%s template=%s preshape=%s\n", std::string(name(req.hand)).c_str(),
                std::string(name(t)).c_str(), (req.out / (stem + ".png")).string().c_str());
  }
  return 0;
}

/// Each template's candidates on the object, simulated in order until the
/// first success, drawn; exit 1 when a template has none.
inline int run_object(const HandRequest& req) {
  Eigen::Vector3d shift;
  PipelineObject object = object_of(req, shift);
  make_output_directory(req.out);  // once the object is read
  CliPipeline config = pipeline_of(req);
  config.sense_and_extract(object);
  const std::vector<Grasp> grasps = config.candidates(object);
  const auto prepared = config.prepare_object(object.mesh, object.density);
  ode::OdeGraspSimulator sim = config.simulator;
  int rc = 0;
  for (const GripperTemplate t : req.templates) {
    std::size_t tried = 0;
    bool found = false;
    for (std::size_t i = 0; i < grasps.size() && !found; ++i) {
      if (grasps[i].gripper != t) continue;
      ++tried;
      Pictured p{grasps[i], {}, {}};
      p.result = sim.evaluate(prepared, p.grasp, &p.trace);
      if (p.result.outcome != GraspOutcome::success) continue;
      found = true;
      const std::string tail = write_pair(req, config, object, p);
      std::printf("hand=%s template=%s object=%s candidate=%zu tried=%zu %s\n",
                  std::string(name(req.hand)).c_str(), std::string(name(t)).c_str(),
                  object.name.c_str(), i, tried, tail.c_str());
    }
    if (!found) {
      std::fprintf(stderr,
                   "error: hand: none of the %zu %s candidates of %s held with the hand '%s' "
                   "(try more --candidate-frames or another --seed); no %s pictures written\n",
                   tried, std::string(name(t)).c_str(), object.name.c_str(),
                   std::string(name(req.hand)).c_str(), std::string(name(t)).c_str());
      rc = 1;
    }
  }
  return rc;
}

/// The row of --grasps simulated again at its pose and drawn, its label
/// checked against the CSV's.
inline int run_row(const HandRequest& req) {
  Eigen::Vector3d shift;
  PipelineObject object = object_of(req, shift);
  make_output_directory(req.out);  // once the object is read
  if (!req.mesh.empty() && !req.csv_row.object.empty() &&
      req.csv_row.object != req.mesh.stem().string()) {
    std::fprintf(stderr, "afford hand: note: row %zu names the object '%s', drawn on --mesh %s\n",
                 req.row, req.csv_row.object.c_str(), req.mesh.string().c_str());
  }
  const CliPipeline config = pipeline_of(req);
  Pictured p;
  p.grasp.gripper = req.csv_row.gripper;
  p.grasp.T_world_gripper = req.csv_row.T_object_gripper;
  p.grasp.T_world_gripper.translation() += shift;  // the mesh's frame -> the centred one
  const auto prepared = config.prepare_object(object.mesh, object.density);
  ode::OdeGraspSimulator sim = config.simulator;
  p.result = sim.evaluate(prepared, p.grasp, &p.trace);
  const std::string tail = write_pair(req, config, object, p);
  const std::string& label = req.csv_row.outcome;
  const bool same = label == name(p.result.outcome) &&
                    (req.csv_row.reason.empty() || req.csv_row.reason == p.result.reason);
  std::printf("hand=%s template=%s object=%s row=%zu %s label=%s",
              std::string(name(req.hand)).c_str(), std::string(name(p.grasp.gripper)).c_str(),
              object.name.c_str(), req.row, tail.c_str(), label.empty() ? "none" : label.c_str());
  if (!label.empty()) std::printf(" label_reproduced=%s", same ? "yes" : "no");
  std::printf("\n");
  if (!label.empty() && !same) {
    std::fprintf(stderr,
                 "afford hand: note: row %zu of %s says %s (%s), simulated again: %s (%s); was it "
                 "written by another simulator version, seed or hand? (its meta file says)\n",
                 req.row, req.grasps.string().c_str(), label.c_str(), req.csv_row.reason.c_str(),
                 std::string(name(p.result.outcome)).c_str(), p.result.reason.c_str());
  }
  return 0;
}

}  // namespace detail_hand

/// `afford hand` (see the help text): parse, validate, draw.
inline int cmd_hand(const std::vector<std::string>& words) {
  const auto args = parse_subcommand(
      "hand", words,
      {{"--out", "--hand", "--template", "--object", "--set", "--mesh", "--scale", "--density",
        "--grasps", "--row", "--candidate-frames", "--seed", "--azimuth", "--elevation", "--size"},
       {}},
      detail_hand::help_text);
  if (!args) return 0;
  const detail_hand::HandRequest req = detail_hand::validate(*args);
  switch (req.source) {
    case detail_hand::HandSource::preshape:
      return detail_hand::run_preshapes(req);
    case detail_hand::HandSource::object:
      return detail_hand::run_object(req);
    case detail_hand::HandSource::row:
      return detail_hand::run_row(req);
  }
  return 2;
}

}  // namespace afford::cli
