// SPDX-License-Identifier: MIT
// libFuzzer target for the point-cloud PLY reader (read_point_cloud_ply's
// parser, detail::ply::parse_cloud, on the bytes as a file's content):
// any input must either load or throw afford::io_error, never crash, hang or
// allocate beyond what the file's size allows.
// Build and run: tests/fuzz/run_fuzz.sh SECONDS
//
// The first input byte picks a mode: 0 = the raw bytes are the file;
// 1 = an ASCII header of 3 vertices (x y z nx ny nz), then the bytes;
// 2 = a binary_little_endian header of 2 vertices (float x y z, uchar
// sensor) and a face list, then the bytes.
#include <cstddef>
#include <cstdint>
#include <string>

#include "afford/geometry/ply_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t mode = data[0] % 3;
  std::string text;
  if (mode == 1) {
    text =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
        "end_header\n";
  }
  if (mode == 2) {
    text =
        "ply\nformat binary_little_endian 1.0\ncomment sensor_origin 0 1 2 3\n"
        "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar sensor\nelement face 1\nproperty list uchar int vertex_indices\n"
        "end_header\n";
  }
  text.append(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    // The parser behind read_point_cloud_ply(), on the bytes as the file's content.
    const afford::PointCloud c = afford::detail::ply::parse_cloud(text, "fuzz");
    for (const auto& p : c.points) {
      if (!p.allFinite()) __builtin_trap();  // the reader promises finite points
    }
  } catch (const afford::io_error&) {
  }
  return 0;
}
