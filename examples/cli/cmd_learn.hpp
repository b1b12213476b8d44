// SPDX-License-Identifier: MIT
/// @file
/// `afford learn`: learns an ActionPerceptionDB from every object of a
/// built-in set (or all three), or from every mesh in a folder: sense →
/// features → candidates → simulated grasps (cached) → particles (Alg. 1) →
/// two-stage analysis (§4.2.2) → DB.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include "afford/core/output_check.hpp"
#include "afford/learning/particle_csv.hpp"
#include "args.hpp"
#include "cli_pipeline.hpp"
#include "db_options.hpp"
#include "depth_noise_flag.hpp"
#include "experiment.hpp"
#include "hand_flag.hpp"
#include "io_checks.hpp"
#include "learn_choice.hpp"
#include "mpi/learn.hpp"
#include "mpi/ranks.hpp"
#include "pipeline_flags.hpp"
#include "progress.hpp"

namespace afford::cli {

namespace detail_learn {

inline constexpr const char* help_text =
    R"(usage: afford learn (--set box|round|open|all [--objects K] [--fold K] |
                     --meshes DIR [--scale S]) [--density D] --db DB
                    [--relation R] [--sigma S] [--scorer learned|rule|fused]
                    [--no-choice] [--depth-noise none|kinect]
                    [--dump-particles P.csv] [--threshold manual:M|scott:M]
                    [--threshold-scope per-stage|global]
                    [--support-level Q] [--particles N] [--test-frames F]
                    [--train-frames F]
                    [--voting-particles K] [--cache DIR] [--no-cache] [--seed N]
                    [--threads N] [--quiet] [--force]
                    [--select-level RHO | --select-tau T | --choose-selection]
                    [--hand parallel|sdh2]

Learns from every object of the built-in set(s), or from every mesh (OBJ,
STL, PLY, OFF; metres after --scale) in the folder DIR (no fold is held out; use
`afford reproduce` or `afford evaluate` for held-out numbers): the four depth
sensors, sub-features, surflings at sigma, relations of type R; candidate
grasps on sigma=3 surflings simulated with the ODE simulator (cached);
particles (Alg. 1, locality 0.12 m); two-stage neighbourhood analysis
(stage 1 per object, support filter, stage 2 pooled). Whatever the flags
leave open is chosen on the training objects alone by an inner 2-fold
cross-validation, one coordinate after the other: the relation (U1 or U2,
those that vote on every object) and sigma (5, 15, 30), then M and the
voting particles, then the scorer (the learned P, the geometric rule's s,
or learning x rule F = P s) and its selection (a rank level rho, or tau when
better); every choice and its inner scores are stored in the database and
printed (learn: chosen ..., choice: name=value). Saves the database to
DB (versioned, checksummed), with sigma, the locality radius and the training
set in its header, so predict and evaluate rebuild relations the same way.

flags:
  --set NAME             box, round, open or all (or --meshes)
  --objects K            only the first K objects of each set, balanced over
                         the folds (default all)
  --meshes DIR           learn from every mesh file directly in DIR (or --set)
  --scale S              multiplies mesh coordinates (default 1; mm -> m: 0.001)
  --density D            kg/m^3 of the --meshes objects in the simulated hold test (default
                         500; a built-in object weighs its category's density, docs/objects.md)
  --relation R           U1, U1_bhat, U1_beta, U2, U2_bhat or U2_beta (default: chosen
                         among U1 and U2 on the training objects)
  --sigma S              surfling granularity of the relations (default: chosen among
                         5, 15, 30; paper: 5, 15, 30)
  --scorer S             learned, rule or fused: what ranks the candidates for the
                         selection (default: chosen on the training objects)
  --no-choice            choose nothing on the training objects: --relation and --sigma
                         required, M from --threshold, the voting particles given, no
                         selection unless asked, the learned scorer unless --scorer
  --fold K               only the objects of fold K (0 or 1) of the built-in set(s), so
                         that evaluate --set S --fold 1-K scores held-out objects
  --depth-noise N        none (default: exact depths) or kinect: sense the training
                         objects through a Kinect-class depth noise model
                         (docs/perception.md)
  --hand H               parallel (the two-finger jaw, default) or sdh2 (the
                         three-finger Schunk SDH-2, docs/sdh2.md): the hand that
                         executes the candidates; recorded in the DB (predict and
                         evaluate refuse it for another hand); with sdh2 the line
                         ends with hand=sdh2
  --db DB                the database file to write (required)
  --dump-particles P.csv also write the particles before the analysis:
                         object,gripper,x,y,z,qw,qx,qy,qz,[a1,a2,a3,[a4,]d1,]E
  --threshold POLICY     manual:M (eq. 14) or scott:M (eq. 15-16) (default: manual with
                         M chosen among 2, 1.5, 3; with --no-choice manual:2)
  --threshold-scope S    per-stage (default: the policy on each object's particles in
                         stage 1, on the pooled survivors in stage 2) or global (the
                         policy once on every particle of every object, pooled, used in
                         both stages; section 4.2.2's "the same thresholds")
  --support-level Q      stage-1 support filter by rank: keep the best-supported 1 - Q of
                         each object's particles, Q in [0, 1] (default 0 = keep all)
  --particles N          particles per object (default 10000)
  --test-frames F        sigma=3 surflings per object that carry the candidates the
                         inner cross-validation votes on and scores (default 24; each
                         gives 2 templates x 32 rotations); --candidate-frames F is a
                         synonym
  --train-frames F       sigma=3 surflings per object that carry the candidates its
                         particles come from, 0 = every one (default: the test frames);
                         simulated once with the test candidates; recorded in the DB's
                         training objects; the line ends with train_frames=F
                         train_candidates=N
  --voting-particles K   voting particles per candidate recorded in the DB as the
                         default of predict and evaluate (default: chosen among 16, 48,
                         96; with --no-choice 16)
  --select-level RHO     record a selection in the DB: each object keeps its top
                         1 - RHO fraction of candidates by P (at least one, ties by
                         candidate index); RHO in [0, 1]. predict marks the selected
                         candidates, evaluate scores it
  --select-tau T         record the absolute selection P >= T instead, T in [0, 1]
  --choose-selection     keep the chosen selection a rank level (never tau); with
                         --no-choice: record a rank level RHO chosen on the training objects
                         themselves: they are split in two (alternating within
                         each set in (category, id) order), a DB learned on each
                         half votes on the other, and
                         the RHO with the highest Avg-1 of the per-object rank curve
                         over both halves wins (ties: the smaller), the inner
                         cross-validation of reproduce's `chosen` rows; needs at
                         least 2 objects
  --cache DIR            cache of simulated grasps and databases (default
                         $XDG_CACHE_HOME/afford, else ~/.cache/afford)
  --no-cache             neither read nor write the cache
  --quiet                no progress lines on stderr
  --force                run even when the estimated analysis time exceeds 30 min
  --seed N               base seed (default 1)
  --threads N            worker threads, 0 = all cores (default 0)
  --help                 this text

example:
  afford learn --set all --db all.afdb
  afford learn --set open --relation U2_beta --sigma 5 --db open_u2b.afdb
  afford learn --meshes ycb/ --scale 0.001 --relation U2 --sigma 5 --db ycb_u2.afdb
)";

}  // namespace detail_learn

/// The per-object rank level ρ chosen on the @p training objects alone by
/// the inner cross-validation of reproduce's `chosen` rows
/// (select_parameters() with the given M and voting particles:
/// SelectedParameters::inner_rank_level).
/// @throws usage_error with fewer than 2 objects; afford::invalid_argument
///         when no inner database votes on any object.
template <FeatureRelation R>
double chosen_rank_level(const std::vector<PipelineObject*>& training,
                         const std::vector<std::vector<Particle<R, Grasp>>>& particles,
                         std::size_t sigma, const CliPipeline& config, const LearnConfig& learn) {
  if (training.size() < 2) {
    throw usage_error("learn: --choose-selection needs at least 2 training objects, got " +
                      std::to_string(training.size()));
  }
  const SelectedParameters sel = select_parameters<R>(training, particles, sigma, config, learn,
                                                      SelectionGrid{}, InnerStrata::set);
  if (!std::isfinite(sel.inner_rank_level)) {
    throw invalid_argument("learn: --choose-selection: no inner database voted on any object");
  }
  return sel.inner_rank_level;
}

namespace detail_learn {

/// What `afford learn` was asked, checked before any work.
struct LearnRequest {
  std::string set_name;                           ///< built-in set, "all" or the folder's name
  std::vector<ObjectSet> sets;                    ///< the built-in sets (none with --meshes)
  std::vector<std::filesystem::path> mesh_files;  ///< the meshes of --meshes
  std::size_t max_objects = 0;                    ///< --objects (0: all)
  std::string relation;
  std::size_t sigma = 5;
  SelectionKind select_kind = SelectionKind::none;
  double select_value = 0.0;
  bool choose_selection = false;
  bool no_choice = false;                 ///< --no-choice: nothing chosen on the training objects
  std::string depth_noise = "none";       ///< --depth-noise of the training objects' sensors
  std::optional<TrainingChoices> chosen;  ///< what the choice chose (learn_choice.hpp)
  std::filesystem::path db_path;
  std::string dump;  ///< --dump-particles, empty without
  CliPipeline config = make_pipeline();
  LearnConfig learn;
};

/// The objects and their source: exactly one of --set and --meshes, and
/// the flags that go with each.
/// @throws usage_error naming the conflict.
inline void object_flags(const Args& args, LearnRequest& req) {
  if (args.has("--set") == args.has("--meshes")) {
    throw usage_error("learn: give exactly one of --set and --meshes");
  }
  if (args.has("--objects") && !args.has("--set"))
    throw usage_error("learn: --objects needs --set");
  if (args.has("--scale") && !args.has("--meshes"))
    throw usage_error("learn: --scale needs --meshes");
  if (args.has("--density") && !args.has("--meshes"))
    throw usage_error("learn: --density applies to --meshes only");
  req.set_name = args.has("--set") ? args.get("--set") : folder_set_name(args.get("--meshes"));
  if (!args.has("--set")) {
    // --meshes: no built-in set.
  } else if (req.set_name == "all") {
    req.sets = {ObjectSet::box, ObjectSet::round, ObjectSet::open};
  } else if (req.set_name == "box" || req.set_name == "round" || req.set_name == "open") {
    req.sets = {parse_object_set(req.set_name)};
  } else {
    throw usage_error("learn: --set must be box, round, open or all, got '" + req.set_name + "'");
  }
}

/// The relation, σ and the selection to record.
/// @throws usage_error for a missing or unknown one, or conflicting flags.
inline void model_flags(const Args& args, LearnRequest& req) {
  // Everything the flags leave open is chosen on the training objects
  // (learn_choice.hpp); --no-choice learns exactly what they say.
  req.no_choice = args.has("--no-choice");
  if (req.no_choice && !(args.has("--relation") && args.has("--sigma"))) {
    throw usage_error("learn: --no-choice needs --relation and --sigma (nothing is chosen)");
  }
  if (args.has("--fold") && !args.has("--set")) throw usage_error("learn: --fold needs --set");
  if (args.has("--scorer")) (void)parse_scorer_flag(args);  // before the work
  req.relation = args.has("--relation") ? args.get("--relation") : "U2";
  req.sigma = static_cast<std::size_t>(args.get_int("--sigma", 5, 1, 1000));
  std::tie(req.select_kind, req.select_value) = selection_flags(args, "learn");
  req.choose_selection = args.has("--choose-selection");
  if (req.choose_selection && req.select_kind != SelectionKind::none) {
    throw usage_error(
        "learn: --choose-selection chooses the level; drop --select-level/--select-tau");
  }
  bool known = false;
  for (const auto n : relation_names) known = known || n == req.relation;
  if (!known) {
    throw usage_error(
        "learn: --relation must be one of U1, U1_bhat, U1_beta, U2, U2_bhat, "
        "U2_beta, got '" +
        req.relation + "'");
  }
}

/// The outputs, before the work: an output that is an input mesh, an
/// unwritable DB or two outputs that are one file are found in a second.
/// @throws usage_error for an output that is an input; afford::io_error for
///         one that cannot be written.
inline void output_flags(const Args& args, LearnRequest& req) {
  req.db_path = args.required("--db");
  req.dump = args.get("--dump-particles");
  req.mesh_files = args.has("--meshes") ? mesh_files(args.get("--meshes"))
                                        : std::vector<std::filesystem::path>{};
  std::vector<std::filesystem::path> outputs{req.db_path};
  if (!req.dump.empty()) outputs.emplace_back(req.dump);
  refuse_outputs_that_are_inputs("learn", outputs, req.mesh_files);
  check_output(req.db_path);
  if (!req.dump.empty()) {
    check_output(req.dump);
    check_distinct_outputs({req.db_path, req.dump});
  }
}

/// Validates every flag of `afford learn` before any work (the pipeline's
/// progress goes to @p progress).
/// @throws usage_error or afford::io_error naming the flag or file.
inline LearnRequest validate(const Args& args, Progress& progress) {
  LearnRequest req;
  object_flags(args, req);
  model_flags(args, req);
  output_flags(args, req);
  CliPipeline& config = req.config;
  apply_hand_flag(args, config, "learn");
  req.depth_noise = apply_depth_noise_flag(args, config);
  config.options.seed = static_cast<std::uint64_t>(args.get_int("--seed", 1, 0));
  config.options.threads = static_cast<unsigned>(args.get_int("--threads", 0, 0, 1024));
  config.options.candidate_frames = test_frames_flag(args);
  config.options.training_frames = train_frames_flag(args);
  LearnConfig& learn = req.learn;
  if (args.has("--threshold")) parse_threshold_flag(args.get("--threshold"), learn, "learn");
  learn.support_level = args.get_double("--support-level", 0.0, 0.0, 1.0);
  learn.scope = threshold_scope_flag(args, "learn");
  learn.particles_per_object =
      static_cast<std::size_t>(args.get_int("--particles", 10000, 1, 100000000));
  learn.voting_particles =
      static_cast<std::size_t>(args.get_int("--voting-particles", 16, 1, 100000));
  req.max_objects = static_cast<std::size_t>(args.get_int("--objects", 0, 1, 100000));
  config.cache.directory = cache_dir_flag(args);
  report_progress(config, progress);
  return req;
}

/// The training objects of @p req: every built-in object of its sets, or
/// every mesh of the folder (× --scale, weighed at --density).
/// @return the objects; @p density receives the user meshes' density.
inline std::vector<PipelineObject> load_objects(const Args& args, const LearnRequest& req,
                                                double& density) {
  std::vector<PipelineObject> objects;
  for (const ObjectSet s : req.sets) {
    auto o = builtin_objects(s, req.max_objects, req.config.options.seed);
    objects.insert(objects.end(), std::make_move_iterator(o.begin()),
                   std::make_move_iterator(o.end()));
  }
  if (args.has("--meshes")) {
    objects =
        folder_objects(req.mesh_files, args.get_double("--scale", 1.0, 1e-9, 1e9), req.set_name);
  }
  if (args.has("--fold")) keep_fold(objects, static_cast<int>(args.get_int("--fold", 0, 0, 1)));
  density = apply_density_flag(args, objects, req.config.simulator.params().density);
  if (req.choose_selection && objects.size() < 2) {
    throw usage_error("learn: --choose-selection needs at least 2 training objects, got " +
                      std::to_string(objects.size()));
  }
  return objects;
}

/// Costs announced: the stage-1 analysis of one object grows up to
/// quadratically with its particles when neighbourhoods are dense (measured:
/// 100k particles ≈ 6.5 s per object on a 2-core VM; 1M did not finish in
/// 10 min), so a long run is refused without --force.
/// @throws usage_error for an estimate over 30 min without --force.
inline void announce_cost(const Args& args, const LearnConfig& learn, std::size_t objects) {
  const double per_object =
      6.5 * std::pow(static_cast<double>(learn.particles_per_object) / 1e5, 2);
  const double estimate = per_object * static_cast<double>(std::max<std::size_t>(objects, 1));
  if (estimate > 1800.0 && !args.has("--force")) {
    throw usage_error(
        "learn: --particles " + std::to_string(learn.particles_per_object) + " on " +
        std::to_string(objects) +
        " objects may take hours (the analysis grows up to quadratically: about " +
        std::to_string(static_cast<long>(estimate / 60.0)) +
        " min estimated from 6.5 s per 100k-particle object); pass --force to run it");
  }
  if (estimate > 60.0 && !args.has("--quiet") && mpi::world().root()) {
    std::fprintf(stderr, "learn: the analysis may take up to %.0f min (%zu particles per object)\n",
                 estimate / 60.0, learn.particles_per_object);
  }
}

/// The training record's frames: nothing when the training frames are the
/// test frames (PipelineOptions::training_frames unset), else
/// " train_frames=N test_frames=M" (0 = every σ = 3 surfling).
inline std::string frames_record(const PipelineOptions& options) {
  if (!options.training_frames) return {};
  return train_frames_suffix(options) + " test_frames=" + std::to_string(options.candidate_frames);
}

/// The database's record: σ, the learning settings, the training objects
/// (set, count, support level, scope, the meshes' density, the training
/// frames when given) and the selection.
inline LearningRecord record_of(const Args& args, const LearnRequest& req, std::size_t objects,
                                double density) {
  const LearnConfig& learn = req.learn;
  LearningRecord record =
      learning_record(req.sigma, learn,
                      "set=" + req.set_name + " objects=" + std::to_string(objects) +
                          " support_level=" + csv_number(learn.support_level) +
                          (learn.scope == ThresholdScope::global ? " threshold_scope=global" : "") +
                          (args.has("--meshes") ? " density=" + csv_number(density) : "") +
                          (args.has("--fold") ? " fold=" + args.get("--fold") : "") +
                          (req.depth_noise != "none" ? " depth_noise=" + req.depth_noise : "") +
                          frames_record(req.config.options),
                      req.config.hand);
  record.selection = req.select_kind;
  record.selection_value = req.select_value;
  if (args.has("--scorer")) record.scorer = parse_scorer_flag(args);
  if (req.chosen) record_choices(*req.chosen, record);
  return record;
}

/// The end of the figure line with training frames given (nothing
/// without): " train_frames=F train_candidates=N", N the training
/// candidates of @p objects (PipelineObject::training_candidates()).
inline std::string training_suffix(const PipelineOptions& options,
                                   const std::vector<PipelineObject>& objects) {
  if (!options.training_frames) return {};
  std::size_t n = 0;
  for (const auto& o : objects) n += o.training_candidates().size();
  return train_frames_suffix(options) + " train_candidates=" + std::to_string(n);
}

/// The figure line of a saved database.
template <FeatureRelation R>
void print_learned(const LearnRequest& req, const std::vector<PipelineObject>& objects,
                   const LearnedModel<R>& model, const LearningRecord& record) {
  std::size_t candidates = 0;
  double random = 0.0;
  for (const auto& o : objects) {
    candidates += o.grasps.size();
    random += o.random_chance();
  }
  std::string thresholds;
  for (Eigen::Index d = 0; d < model.db.thresholds().size(); ++d) {
    thresholds += (d ? "," : "") + csv_number(model.db.thresholds()[d]);
  }
  std::printf(
      "db=%s relation=%s sigma=%zu objects=%zu candidates=%zu random=%.3f "
      "particles=%zu db_particles=%zu thresholds=%s selection=%s selection_source=%s "
      "threshold_scope=%s scorer=%s scorer_source=%s%s%s\n",
      req.db_path.string().c_str(), req.relation.c_str(), req.sigma, objects.size(), candidates,
      objects.empty() ? 0.0 : random / static_cast<double>(objects.size()), model.stage1_particles,
      model.db.size(), thresholds.c_str(),
      selection_text(record.selection, record.selection_value).c_str(),
      selection_source_text(record).c_str(),
      req.learn.scope == ThresholdScope::global ? "global" : "per-stage",
      std::string(format_scorer_kind(record.scorer)).c_str(),
      std::string(format_selection_source(record.scorer_source)).c_str(),
      hand_suffix(req.config.hand).c_str(), training_suffix(req.config.options, objects).c_str());
  if (req.chosen) print_choices(*req.chosen);
}

/// Senses the objects whose perception another rank made (those without
/// sub-features), so that rank 0 can predict on every training object as
/// one process does (the same streams: the same clouds).
inline void sense_missing(const CliPipeline& config, std::vector<PipelineObject>& objects) {
  parallel_for(
      objects.size(),
      [&](std::size_t i) {
        if (objects[i].subfeatures.empty()) config.sense_and_extract(objects[i]);
      },
      config.options.threads, 1);
}

/// Learns the relation R from the prepared @p objects: particles, the
/// two-stage analysis (under mpirun stage 1 on the ranks that own the
/// objects, the pooled stage 2 on rank 0, which alone goes on), the
/// selection, the saved database and its line.
template <FeatureRelation R>
int learn_relation(const Args& args, LearnRequest& req, std::vector<PipelineObject>& objects,
                   double density, Progress& progress) {
  const mpi::Ranks& ranks = mpi::world();
  const CliPipeline& config = req.config;
  const LearnConfig& learn = req.learn;
  std::vector<PipelineObject*> training;
  for (auto& o : objects) training.push_back(&o);
  auto particles =
      ranks.distributed()
          ? mpi::spread_particles<R>(ranks, config, objects, req.sigma, learn,
                                     [&](std::size_t i, std::size_t done, std::size_t of) {
                                       progress.update("prepare", done, of, objects[i].name);
                                     })
          : config.training_particles<R>(training, req.sigma, learn);
  const auto dump_and_note = [&] {
    if (!req.dump.empty()) {
      std::vector<Particle<R, Grasp>> flat;
      for (const auto& v : particles) flat.insert(flat.end(), v.begin(), v.end());
      write_particles_csv<R, Grasp>(req.dump, std::span<const Particle<R, Grasp>>(flat));
    }
    progress.note("two-stage analysis of " + std::to_string(objects.size()) + " objects");
  };
  std::optional<LearnedModel<R>> learned;
  if (ranks.distributed()) {
    learned = mpi::spread_learning<R>(ranks, config, objects, particles, learn, dump_and_note);
  } else {
    dump_and_note();
    learned = config.learn_from_particles<R>(particles, learn);
  }
  if (!learned) return 0;
  LearningRecord record = record_of(args, req, objects.size(), density);
  if (req.choose_selection && req.no_choice) {
    progress.note("choosing the selection on the training objects");
    if (ranks.distributed()) sense_missing(config, objects);
    record.selection_value = chosen_rank_level<R>(training, particles, req.sigma, config, learn);
    record.selection = SelectionKind::rank;
    record.selection_source = SelectionSource::chosen_on_training;
  }
  learned->db.set_record(record);
  learned->db.save(req.db_path);
  print_learned<R>(req, objects, *learned, record);
  return 0;
}

/// Applies @p c to @p req: the relation, σ, M and the voting particles to
/// learn with, and the choice to record.
inline void apply_choice(LearnRequest& req, TrainingChoices c) {
  req.relation = c.relation;
  req.sigma = c.sigma;
  req.learn.multiplier = c.multiplier;
  req.learn.voting_particles = c.voting_particles;
  req.chosen = std::move(c);
}

/// Chooses on the prepared @p objects what the flags leave open
/// (learn_choice.hpp) and learns with it (apply_choice()).
inline void choose_for_request(const Args& args, LearnRequest& req,
                               std::vector<PipelineObject>& objects, Progress& progress) {
  std::vector<PipelineObject*> training;
  for (auto& o : objects) training.push_back(&o);
  const ChoiceGrid grid = learn_choice_grid(args, req.learn, {req.select_kind, req.select_value});
  announce_choice_cost(grid, objects.size(), progress);
  apply_choice(req, choose_on_training(training, req.config, req.learn, grid,
                                       [&](const std::string& what) { progress.note(what); }));
}

/// @p c bit for bit, for the ranks (read_choice()).
inline std::string choice_bytes(const TrainingChoices& c) {
  mpi::ByteWriter w;
  w.str(c.relation).u64(c.sigma).f64(c.multiplier).u64(c.voting_particles);
  w.u64(static_cast<std::uint64_t>(c.scorer)).u64(c.scorer_chosen ? 1 : 0);
  w.u64(static_cast<std::uint64_t>(c.selection)).f64(c.selection_value);
  w.u64(c.selection_chosen ? 1 : 0).f64(c.inner_avg1).str(c.lines);
  return w.take();
}

/// Reads what choice_bytes() wrote.
/// @throws afford::io_error when the blob is damaged.
inline TrainingChoices read_choice(const std::string& bytes) {
  mpi::ByteReader r(bytes);
  TrainingChoices c;
  c.relation = r.str();
  c.sigma = static_cast<std::size_t>(r.u64());
  c.multiplier = r.f64();
  c.voting_particles = static_cast<std::size_t>(r.u64());
  c.scorer = static_cast<ScorerKind>(r.u64());
  c.scorer_chosen = r.u64() != 0;
  c.selection = static_cast<SelectionKind>(r.u64());
  c.selection_value = r.f64();
  c.selection_chosen = r.u64() != 0;
  c.inner_avg1 = r.f64();
  c.lines = r.str();
  if (!r.done()) throw io_error("MPI result blob: trailing bytes in learn's choice");
  return c;
}

/// Under mpirun: the choice on rank 0 alone, on its own prepared copy of
/// @p objects (the simulation read from the shared cache, or made there),
/// every rank then learning with what it chose (docs/distributed.md). A
/// failure on rank 0 ends every rank (mpi::on_root()).
inline void choose_on_rank_zero(const Args& args, LearnRequest& req,
                                const std::vector<PipelineObject>& objects, Progress& progress) {
  const std::string bytes = mpi::on_root(mpi::world(), [&] {
    std::vector<PipelineObject> local = objects;
    req.config.prepare(local);
    choose_for_request(args, req, local, progress);
    return choice_bytes(*req.chosen);
  });
  if (!mpi::world().root()) apply_choice(req, read_choice(bytes));
}

/// Runs what @p req asks: the objects loaded, the cost announced, the
/// objects prepared (under mpirun over the ranks, with the particles:
/// docs/distributed.md), then learn_relation().
inline int run(const Args& args, LearnRequest& req, Progress& progress) {
  double density = 0.0;
  std::vector<PipelineObject> objects = load_objects(args, req, density);
  announce_cost(args, req.learn, objects.size());
  const bool distributed = mpi::world().distributed();
  if (!distributed) req.config.prepare(objects);
  if (!req.no_choice && distributed) choose_on_rank_zero(args, req, objects, progress);
  if (!req.no_choice && !distributed) choose_for_request(args, req, objects, progress);
  return with_relation(req.relation, [&]<class R>() {
    return learn_relation<R>(args, req, objects, density, progress);
  });
}

}  // namespace detail_learn

/// `afford learn` (see the help text): parse, validate, run.
inline int cmd_learn(const std::vector<std::string>& words) {
  const auto args =
      parse_subcommand("learn", words,
                       {{"--set",          "--objects",
                         "--relation",     "--sigma",
                         "--db",           "--dump-particles",
                         "--threshold",    "--support-level",
                         "--particles",    "--candidate-frames",
                         "--cache",        "--seed",
                         "--threads",      "--meshes",
                         "--scale",        "--voting-particles",
                         "--select-level", "--select-tau",
                         "--density",      "--threshold-scope",
                         "--scorer",       "--fold",
                         "--depth-noise",  "--hand",
                         "--test-frames",  "--train-frames"},
                        {"--no-cache", "--quiet", "--force", "--choose-selection", "--no-choice"}},
                       detail_learn::help_text);
  if (!args) return 0;
  Progress progress = subcommand_progress(*args);
  detail_learn::LearnRequest req = detail_learn::validate(*args, progress);
  return detail_learn::run(*args, req, progress);
}

}  // namespace afford::cli
