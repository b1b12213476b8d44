// SPDX-License-Identifier: MIT
/// @file
/// The `afford` CLI's MPI session (docs/distributed.md): who this process is
/// among the ranks of an `mpirun`/`srun` job, and the few collectives the
/// CLI needs (gather byte blobs to rank 0 or to every rank, broadcast from
/// rank 0, abort the job).
///
/// Built without AFFORD_WITH_MPI, or started outside an MPI launcher, the
/// process is one rank (rank 0 of 1) and every collective is the identity,
/// so the subcommands run one code path either way. `<mpi.h>` is included
/// only behind AFFORD_WITH_MPI (only the afford CLI target defines it and
/// links MPI; the header-only library never sees MPI).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "afford/core/error.hpp"

#if defined(AFFORD_WITH_MPI) && AFFORD_WITH_MPI
#include <mpi.h>
#define AFFORD_CLI_MPI 1
#endif

namespace afford::cli::mpi {

/// Whether this binary was built with the MPI driver.
inline constexpr bool built_with_mpi =
#ifdef AFFORD_CLI_MPI
    true;
#else
    false;
#endif

/// Whether an MPI launcher (OpenMPI's mpirun, MPICH/Hydra, Slurm's srun
/// with PMI or PMIx) started this process: only then is MPI initialised,
/// so a plain `afford …` never pays for (or depends on) MPI start-up.
inline bool launched_by_mpi() {
  for (const char* v :
       {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK", "MPI_LOCALNRANKS"}) {
    if (std::getenv(v) != nullptr) return true;
  }
  return false;
}

/// The MPI session of the process (RAII: MPI_Init_thread in the
/// constructor, MPI_Finalize in the destructor, funneled threading: only the
/// main thread calls MPI). One per process, made in main(); world() finds
/// it. Invariant: 0 <= rank() < size(); size() == 1 without MPI.
class Ranks {
 public:
  Ranks(int& argc, char**& argv) {
#ifdef AFFORD_CLI_MPI
    if (launched_by_mpi()) {
      int provided = 0;
      if (MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
        std::fprintf(stderr, "afford: MPI_Init_thread failed\n");
        std::exit(1);
      }
      active_ = true;
      MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
      MPI_Comm_size(MPI_COMM_WORLD, &size_);
    }
#else
    (void)argc;
    (void)argv;
#endif
    current() = this;
  }
  ~Ranks() {
    if (current() == this) current() = nullptr;
#ifdef AFFORD_CLI_MPI
    if (active_) {
      wait_for_all();  // ranks done early sleep here, not in MPI_Finalize's spin
      MPI_Finalize();
    }
#endif
  }
  Ranks(const Ranks&) = delete;
  Ranks& operator=(const Ranks&) = delete;

  [[nodiscard]] int rank() const { return rank_; }
  [[nodiscard]] int size() const { return size_; }
  /// Rank 0: the one that writes files and prints figure lines.
  [[nodiscard]] bool root() const { return rank_ == 0; }
  /// More than one rank (work is spread, results gathered).
  [[nodiscard]] bool distributed() const { return size_ > 1; }

  /// Returns once every rank has called it. A rank that waits sleeps
  /// between polls (1 ms at most) instead of spinning in MPI as a blocking
  /// collective does, so on a shared machine it leaves its core to the
  /// ranks still working. Every collective below starts with it.
  void wait_for_all() const {
#ifdef AFFORD_CLI_MPI
    if (!distributed()) return;
    MPI_Request request{};
    MPI_Ibarrier(MPI_COMM_WORLD, &request);
    auto pause = std::chrono::microseconds(20);
    for (int arrived = 0;;) {
      MPI_Test(&request, &arrived, MPI_STATUS_IGNORE);
      if (arrived != 0) return;
      std::this_thread::sleep_for(pause);
      pause = std::min(2 * pause, std::chrono::microseconds(1000));
    }
#endif
  }

  /// Every rank's @p mine, in rank order, on rank 0 (empty elsewhere).
  [[nodiscard]] std::vector<std::string> gather(const std::string& mine) const {
    return collect(mine, false);
  }
  /// Every rank's @p mine, in rank order, on every rank.
  [[nodiscard]] std::vector<std::string> all_gather(const std::string& mine) const {
    return collect(mine, true);
  }
  /// Rank 0's @p bytes on every rank (in place).
  void broadcast(std::string& bytes) const {
#ifdef AFFORD_CLI_MPI
    if (!distributed()) return;
    wait_for_all();
    auto n = static_cast<unsigned long long>(bytes.size());
    MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
    bytes.resize(static_cast<std::size_t>(n));
    broadcast_chunks(bytes.data(), bytes.size());
#else
    (void)bytes;
#endif
  }
  /// Ends the whole job at once (every rank) after printing @p message on
  /// stderr: for a failure the other ranks cannot be told about in order.
  [[noreturn]] void abort(const std::string& message, int code = 1) const {
    std::fprintf(stderr, "afford: rank %d: %s\n", rank_, message.c_str());
    std::fflush(stderr);
#ifdef AFFORD_CLI_MPI
    if (active_) MPI_Abort(MPI_COMM_WORLD, code);
#endif
    std::exit(code);
  }

  /// The ranks main() made, or nullptr.
  static Ranks*& current() {
    static Ranks* made = nullptr;
    return made;
  }

 private:
  Ranks(int rank, int size) : rank_(rank), size_(size) {}
  friend const Ranks& world();

  [[nodiscard]] std::vector<std::string> collect(const std::string& mine, bool everyone) const {
    if (!distributed()) return {mine};
#ifdef AFFORD_CLI_MPI
    wait_for_all();
    // Sizes first (64-bit), then the bytes as counted chunks of at most
    // 1 GiB per rank and round, since MPI counts are int.
    auto n = static_cast<unsigned long long>(mine.size());
    std::vector<unsigned long long> sizes(static_cast<std::size_t>(size_));
    MPI_Allgather(&n, 1, MPI_UNSIGNED_LONG_LONG, sizes.data(), 1, MPI_UNSIGNED_LONG_LONG,
                  MPI_COMM_WORLD);
    std::vector<std::string> out;
    if (everyone || root()) {
      out.resize(sizes.size());
      for (std::size_t r = 0; r < sizes.size(); ++r) out[r].resize(sizes[r]);
    }
    constexpr unsigned long long chunk = 1ULL << 30;
    unsigned long long longest = 0;
    for (const auto s : sizes) longest = s > longest ? s : longest;
    std::vector<int> counts(sizes.size()), offsets(sizes.size());
    for (unsigned long long at = 0; at < longest || at == 0; at += chunk) {
      std::string round;  // this round's bytes of every rank, concatenated
      int total = 0;
      for (std::size_t r = 0; r < sizes.size(); ++r) {
        const unsigned long long left = sizes[r] > at ? sizes[r] - at : 0;
        counts[r] = static_cast<int>(left < chunk ? left : chunk);
        offsets[r] = total;
        total += counts[r];
      }
      if (everyone || root()) round.resize(static_cast<std::size_t>(total));
      const int my = counts[static_cast<std::size_t>(rank_)];
      const char* send = mine.data() + (my > 0 ? at : 0);
      if (everyone) {
        MPI_Allgatherv(send, my, MPI_CHAR, round.data(), counts.data(), offsets.data(), MPI_CHAR,
                       MPI_COMM_WORLD);
      } else {
        MPI_Gatherv(send, my, MPI_CHAR, round.data(), counts.data(), offsets.data(), MPI_CHAR, 0,
                    MPI_COMM_WORLD);
      }
      if (everyone || root()) {
        for (std::size_t r = 0; r < sizes.size(); ++r) {
          if (counts[r] > 0) {
            out[r].replace(at, static_cast<std::size_t>(counts[r]), round,
                           static_cast<std::size_t>(offsets[r]),
                           static_cast<std::size_t>(counts[r]));
          }
        }
      }
      if (longest == 0) break;
    }
    return out;
#else
    (void)everyone;
    return {mine};
#endif
  }

#ifdef AFFORD_CLI_MPI
  static void broadcast_chunks(char* data, std::size_t n) {
    constexpr std::size_t chunk = std::size_t{1} << 30;
    for (std::size_t at = 0; at < n; at += chunk) {
      const std::size_t m = n - at < chunk ? n - at : chunk;
      MPI_Bcast(data + at, static_cast<int>(m), MPI_CHAR, 0, MPI_COMM_WORLD);
    }
  }
#endif

  int rank_ = 0;
  int size_ = 1;
  [[maybe_unused]] bool active_ = false;  // read only with AFFORD_CLI_MPI
};

/// Whether the subcommand @p command spreads its work over MPI ranks
/// (simulate, learn, evaluate, reproduce); any other runs on rank 0 alone
/// under mpirun.
[[nodiscard]] inline bool spreads_over_ranks(std::string_view command) {
  return command == "simulate" || command == "learn" || command == "evaluate" ||
         command == "reproduce";
}

/// The process's ranks: those main() made, else a single rank (tests
/// and programs that call a subcommand directly).
inline const Ranks& world() {
  if (Ranks::current() != nullptr) return *Ranks::current();
  static const Ranks single(0, 1);
  return single;
}

}  // namespace afford::cli::mpi
