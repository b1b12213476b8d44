// SPDX-License-Identifier: MIT
// Unit tests of the geometry basics: TriangleMesh, PointCloud, surface
// sampling, the PLY / OBJ writers and the PLY / OFF mesh readers.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "afford/core/random.hpp"
#include "afford/geometry/io.hpp"
#include "afford/geometry/off_reader.hpp"
#include "afford/geometry/ply_reader.hpp"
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

// ---- read_mesh_ply / read_mesh_off ---------------------------------------

namespace {

namespace fs = std::filesystem;

enum class Enc { ascii, le, be };

/// Appends @p value as the PLY scalar type @p type (host little-endian;
/// byte-swapped for big-endian files), or as text.
void put(std::string& out, const std::string& type, double value, Enc enc) {
  if (enc == Enc::ascii) {
    char buf[64];
    if (type == "double") {
      std::snprintf(buf, sizeof buf, "%.17g ", value);
    } else {  // %.9g names a float uniquely
      std::snprintf(buf, sizeof buf, "%.9g ", static_cast<double>(static_cast<float>(value)));
    }
    out += buf;
    return;
  }
  char b[8];
  std::size_t n = 0;
  auto raw = [&](auto v) {
    n = sizeof v;
    std::memcpy(b, &v, n);
  };
  if (type == "char") raw(static_cast<std::int8_t>(value));
  if (type == "uchar") raw(static_cast<std::uint8_t>(value));
  if (type == "short") raw(static_cast<std::int16_t>(value));
  if (type == "ushort") raw(static_cast<std::uint16_t>(value));
  if (type == "int") raw(static_cast<std::int32_t>(value));
  if (type == "uint") raw(static_cast<std::uint32_t>(value));
  if (type == "float") raw(static_cast<float>(value));
  if (type == "double") raw(value);
  REQUIRE(n > 0);
  if (enc == Enc::be) std::reverse(b, b + n);
  out.append(b, n);
}

/// The layout of a PLY mesh file written by mesh_ply().
struct PlyLayout {
  std::string xyz = "float";  ///< the coordinates' type
  std::string count = "uchar";
  std::string index = "int";
  bool extras = false;  ///< normals, colour, face flags, texcoords, an edge element
};

using Polygons = std::vector<std::vector<std::uint32_t>>;

std::string mesh_ply(const std::vector<Eigen::Vector3d>& v, const Polygons& faces, Enc enc,
                     const PlyLayout& l = {}) {
  const char* format = enc == Enc::ascii ? "ascii"
                       : enc == Enc::le  ? "binary_little_endian"
                                         : "binary_big_endian";
  std::string s = std::string("ply\nformat ") + format + " 1.0\ncomment made by a test\n";
  s += "element vertex " + std::to_string(v.size()) + "\n";
  for (const char* c : {"x", "y", "z"}) s += "property " + l.xyz + " " + c + "\n";
  if (l.extras) {
    s += "property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n";
  }
  s += "element face " + std::to_string(faces.size()) + "\n";
  if (l.extras) s += "property uchar flags\n";
  s += "property list " + l.count + " " + l.index + " vertex_indices\n";
  if (l.extras) s += "property list uchar float texcoord\nelement edge 1\nproperty int v1\n";
  s += "obj_info anything\nend_header\n";
  const auto eol = [&] {
    if (enc == Enc::ascii) s += "\n";
  };
  for (const auto& p : v) {
    for (int k = 0; k < 3; ++k) put(s, l.xyz, p[k], enc);
    if (l.extras) {
      for (const double x : {0.0, 0.6, 0.8, 200.0}) put(s, x == 200.0 ? "uchar" : "float", x, enc);
    }
    eol();
  }
  for (const auto& f : faces) {
    if (l.extras) put(s, "uchar", 7, enc);
    put(s, l.count, static_cast<double>(f.size()), enc);
    for (const auto i : f) put(s, l.index, i, enc);
    if (l.extras) {
      put(s, "uchar", 2, enc);
      put(s, "float", 0.25, enc);
      put(s, "float", 0.5, enc);
    }
    eol();
  }
  if (l.extras) {
    put(s, "int", 3, enc);
    eol();
  }
  return s;
}

/// The fan of each polygon, as the readers promise.
std::vector<std::array<std::uint32_t, 3>> fans(const Polygons& faces) {
  std::vector<std::array<std::uint32_t, 3>> t;
  for (const auto& f : faces) {
    for (std::size_t k = 1; k + 1 < f.size(); ++k) t.push_back({f[0], f[k], f[k + 1]});
  }
  return t;
}

fs::path put_file(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / "afford_test_mesh_readers";
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

/// The cube's corners and its six faces as counter-clockwise quads.
std::vector<Eigen::Vector3d> cube_corners() {
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back(i & 1 ? 0.5 : -0.5, i & 2 ? 0.25 : -0.25, i & 4 ? 0.125 : -0.125);
  return v;
}
const Polygons cube_quads{{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                          {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const afford::io_error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("read_mesh_ply: ASCII, binary LE and BE, any types, quads and extras",
          "[geometry][io][ply]") {
  const auto v = cube_corners();
  const afford::TriangleMesh expected{v, fans(cube_quads)};
  REQUIRE(expected.faces.size() == 12);
  for (const Enc enc : {Enc::ascii, Enc::le, Enc::be}) {
    for (const PlyLayout& l :
         {PlyLayout{}, PlyLayout{"double", "ushort", "uint", true},
          PlyLayout{"float", "int", "short", true}, PlyLayout{"double", "char", "ushort", false}}) {
      INFO("encoding " << static_cast<int>(enc) << ", " << l.xyz << " / " << l.count << " "
                       << l.index << (l.extras ? " with extras" : ""));
      const fs::path p = put_file("cube.ply", mesh_ply(v, cube_quads, enc, l));
      const afford::TriangleMesh m = afford::read_mesh_ply(p);
      CHECK(m.vertices == expected.vertices);  // exactly representable in float
      CHECK(m.faces == expected.faces);
      CHECK(afford::validate(m).closed());
      CHECK(m.volume() == Approx(1.0 * 0.5 * 0.25));
    }
  }
  // A triangle mesh of non-representable doubles: a double file keeps them
  // exactly, a float file as floats; points and lines add nothing.
  afford::RandomStream rng(3);
  std::vector<Eigen::Vector3d> w;
  for (int i = 0; i < 20; ++i)
    w.emplace_back(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
  Polygons tris{{0, 1, 2}, {3, 4, 5, 6, 7}, {8}, {9, 10}, {11, 12, 13}, {19, 0, 5}};
  for (const Enc enc : {Enc::ascii, Enc::le, Enc::be}) {
    const afford::TriangleMesh d =
        afford::read_mesh_ply(put_file("d.ply", mesh_ply(w, tris, enc, {"double"})));
    CHECK(d.vertices == w);
    CHECK(d.faces == fans(tris));
    CHECK(d.faces.size() == 1 + 3 + 1 + 1);
    const afford::TriangleMesh f = afford::read_mesh_ply(put_file("f.ply", mesh_ply(w, tris, enc)));
    for (std::size_t i = 0; i < w.size(); ++i) {
      CHECK(f.vertices[i] == w[i].cast<float>().cast<double>());
    }
  }
}

TEST_CASE("read_mesh_ply: hostile files give io_error naming file, line or record, and field",
          "[geometry][io][ply]") {
  const auto v = cube_corners();
  auto expect = [](const std::string& name, const std::string& text,
                   const std::vector<std::string>& parts) {
    const fs::path p = put_file(name, text);
    const std::string msg = error_of([&] { (void)afford::read_mesh_ply(p); });
    INFO(name);
    INFO(msg);
    CHECK(msg.find(p.string()) == 0);
    for (const auto& part : parts) CHECK(msg.find(part) != std::string::npos);
  };
  const std::string ascii = mesh_ply(v, cube_quads, Enc::ascii);
  const std::string le = mesh_ply(v, cube_quads, Enc::le);
  const std::string be = mesh_ply(v, cube_quads, Enc::be);
  const std::size_t body = le.find("end_header\n") + 11;
  const std::size_t header_lines = static_cast<std::size_t>(
      std::count(ascii.begin(), ascii.begin() + static_cast<long>(body), '\n'));
  expect("empty.ply", "", {"expected 'ply'"});
  expect("cloud.ply",
         "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0 0 0\n",
         {"no 'face' element"});
  expect(
      "noindices.ply",
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int corners\nend_header\n0 0 0\n0\n",
      {":7", "vertex_indices"});
  expect("scalarindex.ply",
         "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty int vertex_index\nend_header\n0 0 0\n0\n",
         {"vertex_index", "expected a list"});
  expect("noz.ply",
         "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "element face 0\nproperty list uchar int vertex_indices\nend_header\n0 0\n",
         {":3", "'z'"});
  expect("middle.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n",
         {":2", "unsupported format", "binary_big_endian"});
  // An index out of range: ASCII names the line, binary the face.
  std::string bad = ascii;
  const std::size_t last_face = bad.rfind("4 1 3 7 5");
  bad.replace(last_face, 9, "4 1 3 8 5");
  expect("range.ply", bad, {":" + std::to_string(header_lines + 8 + 6), "face 5", "index 8"});
  bad = ascii;
  bad.replace(last_face, 9, "4 1 3 7.5 5");
  expect("fraction.ply", bad, {"face 5", "7.5"});
  bad = ascii;
  bad.replace(last_face, 9, "4 1 3 x 5");
  expect("word.ply", bad, {"vertex_indices", "'x' is not a number"});
  {
    std::string b = le;  // the last face's third index (int) → −1
    const std::int32_t minus = -1;
    std::memcpy(b.data() + b.size() - 8, &minus, 4);
    expect("negative.ply", b, {"face 5", "index -1", "out of range"});
    std::string n = be;  // vertex 2's y (float, big-endian) → NaN
    const std::string nan_be("\x7f\xc0\x00\x00", 4);
    n.replace(be.find("end_header\n") + 11 + 2 * 12 + 4, 4, nan_be);
    expect("nan.ply", n, {"vertex 2", "'y'", "not finite"});
  }
  expect("truncated.ply", le.substr(0, le.size() - 3), {"element 'face' record 5", "truncated"});
  expect("trailing.ply", le + "xyz", {"3 bytes after the last element"});
  expect("extra.ply", ascii + "0 0 0\n", {"more data than the header declares"});
  expect("short.ply", ascii.substr(0, last_face), {"element 'face'", "file ends after 5 of 6"});
  {
    std::string huge = le;  // a billion faces in a few bytes: refused before allocating
    huge.replace(huge.find("element face 6"), 14, "element face 1000000000");
    expect("huge.ply", huge, {"1000000000 faces", "bytes after the header"});
  }
  {
    std::string b = le;  // a list length of 250 in the last face runs past the end
    b[b.size() - 17] = static_cast<char>(250);
    expect("longlist.ply", b, {"record 5", "vertex_indices", "truncated"});
  }
}

TEST_CASE("read_mesh_off: OFF, COFF, NOFF, comments, quads, same mesh as PLY",
          "[geometry][io][off]") {
  const auto v = cube_corners();
  const afford::TriangleMesh ply =
      afford::read_mesh_ply(put_file("cube.ply", mesh_ply(v, cube_quads, Enc::ascii)));
  const auto off_text = [&](const std::string& keyword, const std::string& vertex_extra,
                            const std::string& face_extra, bool counts_inline) {
    std::string s = "# a cube\n" + keyword + (counts_inline ? " 8 6 0\n" : "\n\n8 6  # no edges\n");
    char buf[128];
    for (const auto& p : v) {
      std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g", p.x(), p.y(), p.z());
      s += std::string(buf) + vertex_extra + "\n";
    }
    for (const auto& f : cube_quads) {
      s += std::to_string(f.size());
      for (const auto i : f) s += " " + std::to_string(i);
      s += face_extra + "  # a quad\n";
    }
    return s + "\n# end\n";
  };
  for (const auto& [kw, vx, fx, inline_counts] :
       {std::tuple{"OFF", "", "", false}, std::tuple{"COFF", " 0.5 0.5 0.5 1", " 255 0 0", true},
        std::tuple{"NOFF", " 0 0 1", "", false},
        std::tuple{"STCNOFF", " 0 0 1 1 1 1 1 0.5 0.5", "", true},
        std::tuple{"off", "", " 0.1 0.2 0.3 1", false}}) {
    INFO(kw);
    const afford::TriangleMesh m =
        afford::read_mesh_off(put_file("cube.off", off_text(kw, vx, fx, inline_counts)));
    CHECK(m.vertices == ply.vertices);
    CHECK(m.faces == ply.faces);
  }
}

TEST_CASE("read_mesh_off: hostile files give io_error naming file, line and field",
          "[geometry][io][off]") {
  auto expect = [](const std::string& name, const std::string& text,
                   const std::vector<std::string>& parts) {
    const fs::path p = put_file(name, text);
    const std::string msg = error_of([&] { (void)afford::read_mesh_off(p); });
    INFO(name);
    INFO(msg);
    CHECK(msg.find(p.string()) == 0);
    for (const auto& part : parts) CHECK(msg.find(part) != std::string::npos);
  };
  const std::string tri = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  CHECK(afford::read_mesh_off(put_file("tri.off", tri)).faces.size() == 1);
  expect("empty.off", "# nothing\n", {"empty file"});
  expect("ply.off", "ply\n", {":1", "not an OFF file"});
  expect("4d.off", "4OFF\n", {":1", "not supported"});
  expect("nd.off", "nOFF\n4\n", {":1", "n-D", "not supported"});
  expect("binary.off", "OFF BINARY\n", {"binary OFF"});
  expect("nocounts.off", "OFF\n", {"no counts"});
  expect("badcounts.off", "OFF\n3 x 0\n", {":2", "counts"});
  expect("toomany.off", "OFF\n3 1 0 7\n", {":2", "counts"});
  expect("huge.off", "OFF\n4000000000 4000000000 0\n0 0 0\n",
         {":2", "4000000000 vertices", "can hold"});
  expect("truncated.off", "OFF\n3 1 0\n0 0 0\n1.00000 0.00000 0.0000\n", {":5", "2 of 3 vertices"});
  expect("nofaces.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0.00\n", {":6", "0 of 1 faces"});
  expect("short.off", "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n",
         {":4", "vertex 1", "'z'", "missing"});
  expect("word.off", "OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n", {":4", "'y'", "'zero'"});
  expect("nan.off", "OFF\n3 1 0\n0 0 0\n1 0 inf\n0 1 0\n3 0 1 2\n", {":4", "'z'", "not finite"});
  expect("range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
         {":6", "face 0", "'3'", "0..2"});
  expect("negative.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", {":6", "'-1'"});
  expect("longface.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", {":6", "declares 4"});
  expect("extra.off", tri + "3 0 1 2\n", {":7", "more data"});
}
