// SPDX-License-Identifier: MIT
// Unit tests of the geometry basics: TriangleMesh, PointCloud, surface
// sampling and the PLY / OBJ writers.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "afford/core/random.hpp"
#include "afford/geometry/io.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/geometry/triangle_mesh.hpp"

using Catch::Detail::Approx;

namespace {
// Axis-aligned box with half extents h, outward-oriented, closed.
afford::TriangleMesh box(const Eigen::Vector3d& h) {
  afford::TriangleMesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                            (i & 4) ? h.z() : -h.z());
  }
  m.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
             {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}
std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

TEST_CASE("TriangleMesh: area, volume, bounding box of a box", "[geometry][mesh]") {
  const afford::TriangleMesh m = box({0.03, 0.02, 0.01});
  CHECK(m.area() == Approx(2 * (0.06 * 0.04 + 0.06 * 0.02 + 0.04 * 0.02)));
  CHECK(m.volume() == Approx(0.06 * 0.04 * 0.02));
  CHECK(m.volume_centroid().norm() < 1e-12);
  const Eigen::AlignedBox3d bb = m.bounding_box();
  CHECK((bb.min() - Eigen::Vector3d(-0.03, -0.02, -0.01)).norm() < 1e-15);
  CHECK((bb.max() - Eigen::Vector3d(0.03, 0.02, 0.01)).norm() < 1e-15);
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    // Outward normals: the face centre and normal point the same way.
    const auto& t = m.faces[f];
    const Eigen::Vector3d c = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0;
    REQUIRE(c.dot(m.face_normal(f)) > 0.0);
  }
  const afford::MeshReport r = afford::validate(m, "box");
  CHECK(r.closed());
  CHECK(r.degenerate_faces == 0);
  CHECK(r.unused_vertices == 0);
}

TEST_CASE("TriangleMesh: transform and append", "[geometry][mesh]") {
  afford::TriangleMesh m = box({0.01, 0.01, 0.01});
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(1, 2, 3));
  T.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()));
  m.transform(T);
  CHECK(m.volume() == Approx(8e-6));
  CHECK((m.volume_centroid() - Eigen::Vector3d(1, 2, 3)).norm() < 1e-9);
  afford::TriangleMesh two = box({0.01, 0.01, 0.01});
  two.append(box({0.02, 0.02, 0.02}));
  CHECK(two.vertices.size() == 16);
  CHECK(two.faces.size() == 24);
  CHECK(afford::validate(two).closed());
}

TEST_CASE("validate rejects NaN, empty and out-of-range input with clear messages",
          "[geometry][mesh]") {
  afford::TriangleMesh m = box({0.01, 0.01, 0.01});
  SECTION("NaN vertex") {
    m.vertices[3].y() = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_WITH(afford::validate(m, "cup.obj"), Catch::Contains("cup.obj") &&
                                                          Catch::Contains("vertex 3") &&
                                                          Catch::Contains("not finite"));
  }
  SECTION("infinite vertex") {
    m.vertices[0].x() = std::numeric_limits<double>::infinity();
    CHECK_THROWS_AS(afford::validate(m), afford::invalid_argument);
  }
  SECTION("index out of range") {
    m.faces[5][1] = 8;
    CHECK_THROWS_WITH(afford::validate(m, "m"),
                      Catch::Contains("face 5") && Catch::Contains("out of range"));
  }
  SECTION("empty mesh") {
    CHECK_THROWS_WITH(afford::validate(afford::TriangleMesh{}, "e"), Catch::Contains("empty"));
  }
  SECTION("defects are reported, not thrown") {
    m.faces.pop_back();                      // opens the mesh
    m.faces.push_back({0, 0, 1});            // degenerate
    m.vertices.emplace_back(1.0, 1.0, 1.0);  // unused
    const afford::MeshReport r = afford::validate(m);
    CHECK_FALSE(r.closed());
    CHECK(r.boundary_edges > 0);
    CHECK(r.degenerate_faces == 1);
    CHECK(r.unused_vertices == 1);
  }
}

TEST_CASE("PointCloud: append and validate", "[geometry][cloud]") {
  afford::PointCloud a;
  a.points = {{0, 0, 0}, {1, 0, 0}};
  a.sensor_ids = {0, 1};
  a.sensor_origins = {{0, 0, 1}, {0, 0, -1}};
  afford::validate(a);
  afford::PointCloud b;
  b.points = {{2, 0, 0}};
  b.sensor_ids = {1};
  a.append(b);
  CHECK(a.size() == 3);
  CHECK(a.sensor_ids.back() == 1);
  afford::PointCloud c;
  c.points = {{0, 0, 0}};
  CHECK_THROWS_AS(a.append(c), afford::invalid_argument);  // attributes differ
  a.normals = {{0, 0, 1}};
  CHECK_THROWS_WITH(afford::validate(a, "scan"), Catch::Contains("1 normals for 3 points"));
  a.normals.clear();
  a.sensor_ids[0] = 7;
  CHECK_THROWS_WITH(afford::validate(a), Catch::Contains("sensor id 7"));
}

TEST_CASE("sample_surface is area-weighted and on the surface", "[geometry][sampling]") {
  // A flat box: the two large faces hold most of the area.
  const Eigen::Vector3d h(0.05, 0.05, 0.005);
  const afford::TriangleMesh m = box(h);
  afford::RandomStream rng(1);
  const afford::PointCloud cloud = afford::sample_surface(m, 20000, rng);
  REQUIRE(cloud.size() == 20000);
  REQUIRE(cloud.normals.size() == 20000);
  std::size_t on_large = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d& p = cloud.points[i];
    const Eigen::Vector3d d = (p.cwiseAbs() - h);
    REQUIRE(d.maxCoeff() < 1e-12);            // inside or on the box
    REQUIRE(std::abs(d.maxCoeff()) < 1e-12);  // on a face
    if (std::abs(cloud.normals[i].z()) > 0.99) ++on_large;
  }
  const double large_area = 2 * 0.1 * 0.1;
  const double expected = large_area / m.area();
  CHECK(static_cast<double>(on_large) / 20000.0 == Approx(expected).margin(0.01));
  afford::RandomStream same(1);
  CHECK(afford::sample_surface(m, 10, same).points[9] == cloud.points[9]);
  afford::TriangleMesh flat = m;
  for (auto& v : flat.vertices) v.z() = 0.0;
  for (auto& f : flat.faces) f = {0, 0, 0};
  CHECK_THROWS_AS(afford::sample_surface(flat, 10, rng), afford::invalid_argument);
}

TEST_CASE("PLY writer: ASCII and binary headers and sizes", "[geometry][io]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "afford_test_ply";
  fs::create_directories(dir);
  afford::PlyScene scene;
  scene.add_mesh(box({0.01, 0.01, 0.01}), {10, 20, 30});
  scene.add_frame(Eigen::Isometry3d::Identity(), 0.05);
  scene.add_box(Eigen::Isometry3d::Identity(), {0.01, 0.02, 0.03}, afford::red_to_green(1.0));
  REQUIRE(scene.vertices.size() == 8 + 6 + 8);
  REQUIRE(scene.faces.size() == 24);
  REQUIRE(scene.edges.size() == 3);

  afford::write_ply(dir / "a.ply", scene, afford::PlyFormat::ascii);
  const std::string ascii = slurp(dir / "a.ply");
  CHECK(ascii.rfind("ply\nformat ascii 1.0\n", 0) == 0);
  CHECK(ascii.find("element vertex 22\n") != std::string::npos);
  CHECK(ascii.find("element face 24\n") != std::string::npos);
  CHECK(ascii.find("element edge 3\n") != std::string::npos);
  CHECK(ascii.find(" 10 20 30\n") != std::string::npos);

  afford::write_ply(dir / "b.ply", scene, afford::PlyFormat::binary);
  const std::string bin = slurp(dir / "b.ply");
  const std::size_t header_end = bin.find("end_header\n") + 11;
  // vertex: 3 floats + 3 bytes; face: 1 byte + 3 ints; edge: 2 ints.
  CHECK(bin.size() - header_end == 22 * 15 + 24 * 13 + 3 * 8);

  CHECK(afford::red_to_green(0.0).r == 255);
  CHECK(afford::red_to_green(0.0).g == 0);
  CHECK(afford::red_to_green(1.0).g == 255);
  CHECK(afford::red_to_green(1.0).r == 0);
  CHECK(afford::red_to_green(7.0).g == 255);  // clamped
  fs::remove_all(dir);
}

TEST_CASE("OBJ writer writes 1-based faces", "[geometry][io]") {
  namespace fs = std::filesystem;
  const fs::path p = fs::temp_directory_path() / "afford_test_box.obj";
  afford::write_obj(p, box({0.01, 0.01, 0.01}));
  const std::string s = slurp(p);
  std::size_t v = 0, f = 0;
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) == 0) ++v;
    if (line.rfind("f ", 0) == 0) ++f;
  }
  CHECK(v == 8);
  CHECK(f == 12);
  CHECK(s.find("f 1 3 2\n") != std::string::npos);
  fs::remove(p);
}
