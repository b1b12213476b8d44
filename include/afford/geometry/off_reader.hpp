// SPDX-License-Identifier: MIT
/// @file
/// read_mesh_off(): reads a triangle mesh from an OFF file (Geomview's
/// Object File Format, ASCII), without assimp.
///
/// Usage:
/// @code
///   const afford::TriangleMesh mesh = afford::read_mesh_off("cube.off");
/// @endcode
#pragma once

#include <filesystem>

#include "afford/geometry/detail/off_parse.hpp"
#include "afford/geometry/triangle_mesh.hpp"

namespace afford {

/// Reads a triangle mesh from an ASCII OFF file.
///
/// Accepted: the keyword `OFF`, optionally prefixed by `ST`, `C` and `N`
/// (texture coordinates, colours and normals after a vertex's x y z are
/// ignored), then `<vertices> <faces> [<edges>]` on the same or the next
/// line, one vertex `x y z …` a line, then one face `n i0 … i(n−1) [colour]`
/// a line; `#` starts a comment, blank lines are skipped. A polygon becomes
/// the fan (i0, ik, ik+1), k = 1 … n−2; a face of fewer than three indices
/// adds nothing. Refused by name: 4OFF / nOFF (not 3-D) and binary OFF.
/// Vertices are returned as read, in file order: nothing is welded or dropped.
///
/// Memory: the file (held once) plus the mesh; the counts are checked against
/// the bytes that follow them before anything is reserved. Thread-safe.
/// @param path the file
/// @return the mesh: every index in range, every vertex finite
/// @throws afford::io_error naming the file, the line, the vertex or face and
///         the field, for a missing header, bad counts, a non-number or
///         non-finite coordinate, an index out of range, too few or too many lines.
inline TriangleMesh read_mesh_off(const std::filesystem::path& path) {
  return detail::off::read_mesh(path);
}

}  // namespace afford
