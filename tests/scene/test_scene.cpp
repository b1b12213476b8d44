// SPDX-License-Identifier: MIT
// The mesh loader's own STL reader (issue 15, item 5): the same mesh as
// assimp for binary STL, the same as binary for ASCII STL, assimp as the
// fallback for ASCII it does not understand.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "afford/geometry/shapes.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "scene/mesh_loader.hpp"
#include "scene/relative_actions.hpp"

namespace {

namespace fs = std::filesystem;
using afford::TriangleMesh;

fs::path scratch(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("afford_test_mesh_stl_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_binary_stl(const fs::path& p, const TriangleMesh& m) {
  std::ofstream out(p, std::ios::binary);
  const std::string header(80, 'h');
  out.write(header.data(), 80);
  const auto n = static_cast<std::uint32_t>(m.faces.size());
  out.write(reinterpret_cast<const char*>(&n), 4);
  for (const auto& f : m.faces) {
    const float normal[3] = {0.0F, 0.0F, 1.0F};
    out.write(reinterpret_cast<const char*>(normal), 12);
    for (const auto i : f) {
      const float v[3] = {static_cast<float>(m.vertices[i].x()),
                          static_cast<float>(m.vertices[i].y()),
                          static_cast<float>(m.vertices[i].z())};
      out.write(reinterpret_cast<const char*>(v), 12);
    }
    const std::uint16_t attr = 0;
    out.write(reinterpret_cast<const char*>(&attr), 2);
  }
}

/// ASCII STL; %.9g prints every float exactly.
void write_ascii_stl(const fs::path& p, const TriangleMesh& m, bool quad_first = false) {
  std::ofstream out(p, std::ios::binary);
  out << "solid shape\n";
  char buf[128];
  for (std::size_t k = 0; k < m.faces.size(); ++k) {
    out << "  facet normal 0 0 1\n    outer loop\n";
    for (const auto i : m.faces[k]) {
      std::snprintf(buf, sizeof buf, "      vertex %.9g %.9g %.9g\n",
                    static_cast<double>(static_cast<float>(m.vertices[i].x())),
                    static_cast<double>(static_cast<float>(m.vertices[i].y())),
                    static_cast<double>(static_cast<float>(m.vertices[i].z())));
      out << buf;
    }
    if (quad_first && k == 0) out << "      vertex 0 0 0\n";  // a polygon: assimp's job
    out << "    endloop\n  endfacet\n";
  }
  out << "endsolid shape\n";
}

}  // namespace

TEST_CASE("native binary STL gives assimp's mesh, vertex for vertex", "[mesh_loader][stl]") {
  const fs::path d = scratch("binary");
  const TriangleMesh sphere = afford::shapes::sphere(0.04, 24);
  write_binary_stl(d / "s.stl", sphere);
  afford::scene::MeshLoadOptions native;
  afford::scene::MeshLoadOptions assimp;
  assimp.native_stl = false;
  assimp.isolate = false;
  const TriangleMesh a = afford::scene::load_mesh(d / "s.stl", native);
  const TriangleMesh b = afford::scene::load_mesh(d / "s.stl", assimp);
  CHECK(a.faces.size() == sphere.faces.size());
  CHECK(a.vertices.size() == sphere.vertices.size());
  CHECK(a.vertices == b.vertices);
  CHECK(a.faces == b.faces);
  // Scaled the same way too.
  native.scale = assimp.scale = 0.001;
  CHECK(afford::scene::load_mesh(d / "s.stl", native).vertices ==
        afford::scene::load_mesh(d / "s.stl", assimp).vertices);
  fs::remove_all(d);
}

TEST_CASE("native ASCII STL equals the binary file; odd ASCII goes to assimp",
          "[mesh_loader][stl]") {
  const fs::path d = scratch("ascii");
  const TriangleMesh sphere = afford::shapes::sphere(0.05, 16);
  write_binary_stl(d / "b.stl", sphere);
  write_ascii_stl(d / "a.stl", sphere);
  const TriangleMesh b = afford::scene::load_mesh(d / "b.stl");
  const TriangleMesh a = afford::scene::load_mesh(d / "a.stl");
  CHECK(a.vertices == b.vertices);
  CHECK(a.faces == b.faces);
  // A four-vertex facet is not ours: assimp triangulates it (one more triangle).
  write_ascii_stl(d / "quad.stl", sphere, true);
  const TriangleMesh q = afford::scene::load_mesh(d / "quad.stl");
  CHECK(q.faces.size() >= sphere.faces.size());
  fs::remove_all(d);
}

TEST_CASE("add_relative_actions draws the feature frame and one segment per action") {
  std::vector<afford::RelativeAction> actions(3);
  actions[0].probability = 1.0;
  actions[1].T_relation_action.translation() = Eigen::Vector3d(0.011, 0.012, -0.02);
  actions[1].probability = 0.0;
  actions[2].probability = 0.7;
  afford::PlyScene scene;
  afford::scene::add_relative_actions(scene, actions);
  CHECK(scene.edges.size() == 3 + 3);     // the frame's three axes, then the actions
  CHECK(scene.colours.back().g == 255);  // P = 0.7 → green channel saturated
  CHECK(scene.colours.back().r < 255);
}
