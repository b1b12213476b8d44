// SPDX-License-Identifier: MIT
/// @file
/// The `afford` CLI's pipeline: the library's facade (afford/pipeline/)
/// instantiated with the Fig. 16 four-camera rig (examples/scene), the ODE
/// grasp simulator (examples/ode) and a directory cache, plus what only the
/// programs need (progress lines, the database metadata text).
#pragma once

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>

#include "afford/core/error.hpp"
#include "afford/learning/database.hpp"
#include "afford/pipeline/cache.hpp"
#include "afford/pipeline/object.hpp"
#include "afford/pipeline/pipeline.hpp"
#include "afford/pipeline/relation_dispatch.hpp"
#include "afford/pipeline/stage_times.hpp"
#include "ode/describe.hpp"
#include "ode/grasp_simulator.hpp"
#include "scene/depth_camera.hpp"

namespace afford::cli {

/// Whether progress may be printed (stderr is a terminal).
inline bool show_progress() { return ::isatty(STDERR_FILENO) != 0; }

/// Prints a progress line to stderr when it is a terminal.
inline void progress(const std::string& line) {
  if (show_progress()) std::fprintf(stderr, "%s\n", line.c_str());
}

/// The pipeline every subcommand runs: four depth cameras, the ODE simulator,
/// grasp outcomes and databases cached in a directory.
using CliPipeline = Pipeline<scene::DepthCameraRig, ode::OdeGraspSimulator, DirectoryCache>;

/// Learning parameters, as the subcommands name them.
using LearnConfig = LearnOptions;

/// The CLI's pipeline with @p options, caching under @p cache_dir (empty =
/// no cache); cache notes (an ignored entry, an unwritable one) go to stderr.
inline CliPipeline make_pipeline(const PipelineOptions& options = {},
                                 const std::filesystem::path& cache_dir = {}) {
  CliPipeline p(scene::make_fig16_rig(), ode::OdeGraspSimulator{}, DirectoryCache{}, options);
  p.cache.directory = cache_dir;
  p.cache.note = [](const std::string& line) {
    std::fprintf(stderr, "afford: %s\n", line.c_str());
  };
  return p;
}

// ------------------------------------------------------------- DB files --

/// The relation name a database file was saved with (its header).
/// @throws afford::io_error when @p path is not a readable database.
inline std::string database_relation(const std::filesystem::path& path) {
  return read_database_header(path).relation;
}

/// What a database was learned with: `learn` stores it in the database's
/// metadata (ActionPerceptionDB::metadata(), "key=value" lines), so
/// predict and evaluate rebuild relations at the same σ. Databases of
/// format version 1 kept it beside them in DB.meta, which is still read.
struct DatabaseMeta {
  std::string relation;
  std::size_t sigma = 5;
  double locality_radius = 0.12;
  std::string note;  ///< free text (sets, objects, thresholds)
};

/// The "key=value" lines of @p m (the metadata text learn saves).
inline std::string format_database_meta(const DatabaseMeta& m) {
  std::ostringstream out;
  out.precision(17);
  out << "relation=" << m.relation << "\nsigma=" << m.sigma
      << "\nlocality_radius=" << m.locality_radius << "\nnote=" << m.note << "\n";
  return out.str();
}

/// Parses format_database_meta() text; unknown keys are ignored.
/// @param source names the text in messages (file, line, field).
/// @throws afford::io_error naming the line of a malformed entry, or a σ
///         outside [1, 1000].
inline DatabaseMeta parse_database_meta(const std::string& text, const std::string& source) {
  DatabaseMeta m;
  std::istringstream in(text);
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) throw io_error(where(source, n) + ": expected key=value");
    const std::string key = line.substr(0, eq);
    const std::string value = line.substr(eq + 1);
    try {
      if (key == "relation") m.relation = value;
      if (key == "sigma") m.sigma = static_cast<std::size_t>(std::stoul(value));
      if (key == "locality_radius") m.locality_radius = std::stod(value);
      if (key == "note") m.note = value;
    } catch (const std::exception&) {
      throw io_error(where(source, n, key) + ": bad value '" + value + "'");
    }
  }
  if (m.sigma == 0 || m.sigma > 1000) {
    throw io_error(source + ": field 'sigma' must be in [1, 1000]");
  }
  return m;
}

/// The legacy side file of a version-1 database: DB.meta.
inline std::filesystem::path meta_path(const std::filesystem::path& db) {
  return std::filesystem::path(db.string() + ".meta");
}

/// What the database at @p db, whose header is @p header, was learned with:
/// its own metadata, else (a version-1 file) DB.meta beside it; std::nullopt
/// when neither exists.
/// @throws afford::io_error for malformed metadata.
inline std::optional<DatabaseMeta> read_database_meta(const std::filesystem::path& db,
                                                      const DatabaseHeader& header) {
  if (!header.metadata.empty()) {
    return parse_database_meta(header.metadata, db.string() + " (metadata)");
  }
  std::ifstream in(meta_path(db));
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  return parse_database_meta(text.str(), meta_path(db).string());
}

/// read_database_meta() reading the header of @p db itself.
/// @throws afford::io_error for an unreadable database or malformed metadata.
inline std::optional<DatabaseMeta> read_database_meta(const std::filesystem::path& db) {
  return read_database_meta(db, read_database_header(db));
}

}  // namespace afford::cli
