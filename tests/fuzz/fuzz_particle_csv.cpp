// SPDX-License-Identifier: MIT
// libFuzzer target for the particle CSV reader (read_particles_csv and the
// neighbourhood CSV reader): any input must either load or throw
// afford::io_error, never crash, hang or grow without bound.
// Build and run: tests/fuzz/run_fuzz.sh SECONDS
//
// The first input byte picks a mode, so that the fuzzer reaches row parsing
// without a corpus: 0 = the raw bytes are the file (read as U1); 1 = a valid
// U1 header, then the bytes; 2 = a valid U2 header and one good row, then
// the bytes; 3 = the bytes as a support,probability file (written to a
// temporary file: that reader takes a path). Modes 0-2 parse from memory.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "afford/learning/particle_csv.hpp"
#include "afford/perception/relations.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t mode = data[0] % 4;
  std::string text;
  if (mode == 1) text = "object,gripper,x,y,z,qw,qx,qy,qz,E\n";
  if (mode == 2) {
    text = "object,gripper,x,y,z,qw,qx,qy,qz,a1,a2,a3,d1,E\n0,1,0.01,0,0,1,0,0,0,1,2,3,0.05,1\n";
  }
  if (mode == 3) text = "support,probability\n";
  text.append(reinterpret_cast<const char*>(data + 1), size - 1);
  afford::InputLimits limits;
  limits.max_line = 4096;
  limits.max_bytes = 1U << 20;
  try {
    if (mode == 3) {
      // The neighbourhood reader takes a path only: one file per process.
      static const std::filesystem::path file =
          std::filesystem::temp_directory_path() /
          ("afford_fuzz_csv_" + std::to_string(::getpid()) + ".csv");
      {
        std::ofstream out(file, std::ios::binary | std::ios::trunc);
        out << text;
      }
      (void)afford::read_neighbourhoods_csv(file);
    } else if (mode == 2) {
      std::istringstream in(text);
      (void)afford::read_particles_csv<afford::U2, afford::PoseAction>(in, "fuzz", limits);
    } else {
      std::istringstream in(text);
      const auto ps =
          afford::read_particles_csv<afford::U1, afford::PoseAction>(in, "fuzz", limits);
      // What was accepted means something.
      for (const auto& p : ps) {
        if (!afford::particle_defect(p).field.empty()) __builtin_trap();
      }
    }
  } catch (const afford::io_error&) {
  }
  return 0;
}
