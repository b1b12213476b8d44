// SPDX-License-Identifier: MIT
// afford: the command-line tool that runs every stage of the pipeline and
// reproduces the paper's experiments. Each subcommand lives in its own
// header cmd_<name>.hpp (reproduce in the folder reproduce/); this file only
// dispatches and maps errors to exit codes (usage error 2, bad input or I/O
// error 1, success 0).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/version.hpp"
#include "args.hpp"
#include "cmd_evaluate.hpp"
#include "cmd_features.hpp"
#include "cmd_hand.hpp"
#include "cmd_learn.hpp"
#include "cmd_neighbourhood.hpp"
#include "cmd_objects.hpp"
#include "cmd_predict.hpp"
#include "cmd_sense.hpp"
#include "cmd_simulate.hpp"
#include "mpi/ranks.hpp"
#include "mpi/spread.hpp"
#include "reproduce/command.hpp"

namespace {

using Handler = int (*)(const std::vector<std::string>&);

struct Command {
  const char* name;
  const char* summary;
  Handler handler;
};

// The table, in pipeline order (this is what `afford --help` lists).
const std::vector<Command>& commands() {
  static const std::vector<Command> table{
      {"objects", "write the procedural object sets (box, round, open) as meshes",
       &afford::cli::cmd_objects},
      {"sense", "render an object with the four simulated depth sensors -> point cloud",
       &afford::cli::cmd_sense},
      {"features", "sub-features, surflings and feature relations of a point cloud",
       &afford::cli::cmd_features},
      {"simulate", "make candidate grasps on an object and simulate them (E per grasp)",
       &afford::cli::cmd_simulate},
      {"hand", "pictures (PNG + PLY) of a hand: pre-shapes, an object's grasp, a CSV row",
       &afford::cli::cmd_hand},
      {"learn", "learn an ActionPerceptionDB from a built-in set or a folder of meshes",
       &afford::cli::cmd_learn},
      {"neighbourhood", "neighbourhood analysis (Alg. 2) of a particle file",
       &afford::cli::cmd_neighbourhood},
      {"predict", "predict success of candidate grasps on a mesh with a DB (PLY)",
       &afford::cli::cmd_predict},
      {"evaluate", "evaluate a DB on your own meshes: curves, summary, report",
       &afford::cli::cmd_evaluate},
      {"reproduce", "run the paper's experiment matrix and write REPORT.md",
       &afford::cli::cmd_reproduce},
  };
  return table;
}

void print_help(std::FILE* out) {
  std::fprintf(out,
               "afford %s - learn which visual feature constellations afford which grasps\n"
               "(Thomsen, Kraft, Krueger: identifying relevant feature-action associations)\n\n"
               "usage: afford <command> [options]      afford <command> --help\n"
               "       afford --help | --version\n\ncommands:\n",
               afford::version_string);
  for (const auto& c : commands()) {
    std::fprintf(out, "  %-14s %s\n", c.name, c.summary);
  }
  std::fprintf(out,
               "\nEvery command accepts --seed N (default 1) and --threads N (0 = all cores)\n"
               "where meaningful. Exit status: 0 ok, 1 bad input or I/O error, 2 usage error.\n"
               "Start with:  afford reproduce --quick --out results/quick\n");
}

}  // namespace

int main(int argc, char** argv) {
  // Under mpirun/srun: this process's rank (docs/distributed.md); else one rank.
  const afford::cli::mpi::Ranks ranks(argc, argv);
  std::vector<std::string> words(argv + 1, argv + argc);
  // Help, version and usage errors are said once under mpirun: by rank 0.
  const bool speak = ranks.root();
  if (words.empty()) {
    if (speak) print_help(stderr);
    return 2;
  }
  const std::string name = words.front();
  if (name == "--help" || name == "-h" || name == "help") {
    if (name == "help" && words.size() > 1) {
      words = {words[1], "--help"};  // `afford help learn` = `afford learn --help`
    } else {
      if (speak) print_help(stdout);
      return 0;
    }
  } else if (name == "--version" || name == "-V") {
    if (speak) std::printf("afford %s\n", afford::version_string);
    return 0;
  }
  const std::string cmd = words.front();
  const Command* found = nullptr;
  for (const auto& c : commands()) {
    if (cmd == c.name) found = &c;
  }
  if (found == nullptr) {
    if (speak)
      std::fprintf(stderr, "afford: unknown command '%s' (see afford --help)\n", cmd.c_str());
    return 2;
  }
  const std::vector<std::string> rest(words.begin() + 1, words.end());
  if (!speak && std::find(rest.begin(), rest.end(), "--help") != rest.end()) {
    return 0;  // the command's help text, from rank 0 alone
  }
  if (ranks.distributed() && !afford::cli::mpi::spreads_over_ranks(cmd)) {
    // Not spread over ranks (yet): rank 0 runs it alone, as one process would.
    if (!ranks.root()) return 0;
    std::fprintf(stderr, "afford: %s is not spread over MPI ranks; rank 0 runs it alone\n",
                 cmd.c_str());
  }
  // Under several ranks, rank 0 reports; another rank's own error names it.
  const std::string who =
      ranks.distributed() ? "rank " + std::to_string(ranks.rank()) + ": " : std::string();
  try {
    return found->handler(rest);
  } catch (const afford::cli::mpi::rank_failure& e) {
    // Every rank knows; rank 0 says it once.
    if (speak) std::fprintf(stderr, "error: %s\n", e.what());
    return e.exit_code();
  } catch (const afford::cli::usage_error& e) {
    // Args already prefixes its messages with the command; print it once
    // (every rank parses the same words).
    std::string message = e.what();
    if (message.rfind(cmd + ": ", 0) == 0) message = message.substr(cmd.size() + 2);
    if (speak) std::fprintf(stderr, "afford %s: %s\n", cmd.c_str(), message.c_str());
    return 2;
  } catch (const afford::invalid_argument& e) {
    std::fprintf(stderr, "error: %s%s\n", who.c_str(), e.what());
    return 1;
  } catch (const afford::io_error& e) {
    std::fprintf(stderr, "error: %s%s\n", who.c_str(), e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "error: %sout of memory (try fewer objects or particles)\n", who.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s%s\n", who.c_str(), e.what());
    return 1;
  }
}
