// SPDX-License-Identifier: MIT
/// @file
/// `afford reproduce`: one run of the experiment matrix, as data: its
/// settings (fixed before it starts) and what each phase produced. The
/// phases are free functions over it: jobs.hpp (the cells), cells.hpp (the
/// phases), tables.hpp (the CSV tables), report.hpp (REPORT.md).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "../cli_pipeline.hpp"
#include "../experiment.hpp"
#include "../plot.hpp"
#include "../progress.hpp"
#include "afford/evaluation/support_sweep.hpp"
#include "afford/pipeline/stage_times.hpp"
#include "matrix.hpp"
#include "scorer_choice.hpp"

namespace afford::cli::reproduce {

/// A run of the experiment matrix: its settings (fixed before it starts,
/// reproduce::configure()) and what each phase produced (the phases:
/// cells.hpp; its tables and REPORT.md read it: tables.hpp, report.hpp).
struct Reproduction {
  std::filesystem::path out;
  bool quick = false;
  std::chrono::steady_clock::time_point t_start = std::chrono::steady_clock::now();
  CliPipeline config = make_pipeline();
  StageTimes times;
  LearnConfig learn;
  SelectionGrid grid;        ///< M_m and voting particles searched per outer split
  SelectionGrid scott_grid;  ///< M_s and voting particles for Fig. 29
  Matrix matrix;
  Progress* progress = nullptr;

  std::vector<std::pair<std::string, double>> phases;  ///< wall time per phase
  std::map<std::string, std::vector<PipelineObject>> objects;
  std::vector<CellResult> cells;
  std::vector<std::string> plot_notes;
  std::vector<std::pair<std::string, TrainingChoice>> choices;
  /// Per set (the order of choices): the scorer and its selection chosen
  /// per split on training, as `learn` chooses them (scorer_choice.hpp).
  std::vector<std::pair<std::string, ScorerChoiceResult>> scorer_choices;
  std::map<std::string, SetBaselines> baselines;  ///< per set
  std::vector<AgnosticRow> agnostic;              ///< per set, when several sets run
  std::vector<std::pair<std::string, std::vector<SupportSweepEntry>>> sweeps;
  std::vector<ThresholdRow> threshold_rows;
  /// Under mpirun: the cells computed over the ranks (spread_cells()), by
  /// CellJob::key, taken by the phases (take_cell()).
  std::map<std::string, CellResult> precomputed;

  /// Runs @p fn and records its wall time as phase @p name.
  template <class Fn>
  void phase_time(const std::string& name, Fn&& fn) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    phases.emplace_back(
        name, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  /// Keeps the message of a plot that was not made (REPORT.md lists them).
  void note_plot(const PlotResult& r) {
    if (!r.made) plot_notes.push_back(r.message);
  }
  /// Cells of the voting + direct matrix.
  [[nodiscard]] std::size_t matrix_cells() const {
    std::size_t n = 0;
    for (const auto& set : matrix.sets) n += Matrix::relations(set).size() * matrix.sigmas.size();
    return n;
  }
  /// Seconds since the run started.
  [[nodiscard]] double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  }
  /// Whether the run has the set @p set.
  [[nodiscard]] bool runs_set(const std::string& set) const {
    return std::find(matrix.sets.begin(), matrix.sets.end(), set) != matrix.sets.end();
  }
  /// The σ of the class-agnostic database, fixed in advance: 5 when the run
  /// has it, else the run's first.
  [[nodiscard]] std::size_t agnostic_sigma() const {
    const bool has5 =
        std::find(matrix.sigmas.begin(), matrix.sigmas.end(), 5) != matrix.sigmas.end();
    return has5 ? std::size_t{5} : matrix.sigmas.front();
  }
};

}  // namespace afford::cli::reproduce
