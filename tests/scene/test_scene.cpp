// SPDX-License-Identifier: MIT
// The mesh loader's own STL reader: the same mesh as
// assimp for binary STL, the same as binary for ASCII STL, assimp as the
// fallback for ASCII it does not understand.
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "afford/geometry/io.hpp"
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

TEST_CASE("native ASCII STL equals the binary file, odd ASCII goes to assimp",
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
  CHECK(scene.edges.size() == 3 + 3);    // the frame's three axes, then the actions
  CHECK(scene.colours.back().g == 255);  // P = 0.7 → green channel saturated
  CHECK(scene.colours.back().r < 255);
}

// ---- PLY and OFF read natively ---------------------------------------------

namespace {

enum class PlyEnc { ascii, le, be };

/// The mesh as PLY: float coordinates, a colour byte, "list uchar int
/// vertex_indices"; written by hand so the test does not trust a writer.
void write_ply_mesh(const fs::path& p, const TriangleMesh& m, PlyEnc enc) {
  std::ofstream out(p, std::ios::binary);
  out << "ply\nformat "
      << (enc == PlyEnc::ascii ? "ascii"
          : enc == PlyEnc::le  ? "binary_little_endian"
                               : "binary_big_endian")
      << " 1.0\nelement vertex " << m.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
         "element face "
      << m.faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  auto raw = [&](const void* v, std::size_t n) {
    char b[4];
    std::memcpy(b, v, n);
    if (enc == PlyEnc::be) std::reverse(b, b + n);
    out.write(b, static_cast<std::streamsize>(n));
  };
  char buf[128];
  for (const auto& v : m.vertices) {
    const float f[3] = {static_cast<float>(v.x()), static_cast<float>(v.y()),
                        static_cast<float>(v.z())};
    if (enc == PlyEnc::ascii) {
      std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g 7\n", static_cast<double>(f[0]),
                    static_cast<double>(f[1]), static_cast<double>(f[2]));
      out << buf;
      continue;
    }
    for (const float c : f) raw(&c, 4);
    const std::uint8_t red = 7;
    raw(&red, 1);
  }
  for (const auto& t : m.faces) {
    if (enc == PlyEnc::ascii) {
      out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
      continue;
    }
    const std::uint8_t three = 3;
    raw(&three, 1);
    for (const auto i : t) {
      const auto s = static_cast<std::int32_t>(i);
      raw(&s, 4);
    }
  }
}

/// The mesh as OFF, each coordinate's float printed with %.9g (the
/// shortest that names every float) or, when @p exact, %.17g (its value).
void write_off_mesh(const fs::path& p, const TriangleMesh& m, bool exact = false) {
  std::ofstream out(p, std::ios::binary);
  out << "OFF\n# a test mesh\n" << m.vertices.size() << " " << m.faces.size() << " 0\n";
  char buf[128];
  for (const auto& v : m.vertices) {
    const auto as_float = [](double c) { return static_cast<double>(static_cast<float>(c)); };
    const double x = as_float(v.x()), y = as_float(v.y()), z = as_float(v.z());
    if (exact) {
      std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", x, y, z);
    } else {
      std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g\n", x, y, z);
    }
    out << buf;
  }
  for (const auto& t : m.faces) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
}

std::string load_error(const fs::path& p, const afford::scene::MeshLoadOptions& opt = {}) {
  try {
    (void)afford::scene::load_mesh(p, opt);
  } catch (const afford::io_error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("native PLY (ASCII, LE, BE) and OFF give the STL path's mesh, vertex for vertex",
          "[mesh_loader][ply][off]") {
  const fs::path d = scratch("ply_off");
  const TriangleMesh sphere = afford::shapes::sphere(0.04, 24);
  write_binary_stl(d / "s.stl", sphere);
  write_ply_mesh(d / "ascii.ply", sphere, PlyEnc::ascii);
  write_ply_mesh(d / "le.ply", sphere, PlyEnc::le);
  write_ply_mesh(d / "be.ply", sphere, PlyEnc::be);
  write_off_mesh(d / "s.off", sphere);
  write_off_mesh(d / "exact.off", sphere, true);
  {
    // The sphere's own doubles, as a double PLY: rounded to float like assimp.
    std::ofstream out(d / "double.ply", std::ios::binary);
    out << "ply\nformat ascii 1.0\nelement vertex " << sphere.vertices.size()
        << "\nproperty double x\nproperty double y\nproperty double z\nelement face "
        << sphere.faces.size() << "\nproperty list uchar uint vertex_indices\nend_header\n";
    char buf[128];
    for (const auto& v : sphere.vertices) {
      std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", v.x(), v.y(), v.z());
      out << buf;
    }
    for (const auto& t : sphere.faces) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
  afford::scene::MeshLoadOptions assimp;
  assimp.native_ply_off = false;
  assimp.isolate = false;
  for (const double scale : {1.0, 0.001}) {
    afford::scene::MeshLoadOptions native;
    native.scale = assimp.scale = scale;
    const TriangleMesh ref = afford::scene::load_mesh(d / "s.stl", native);
    REQUIRE(ref.faces.size() == sphere.faces.size());
    for (const char* name : {"ascii.ply", "le.ply", "be.ply", "s.off", "exact.off", "double.ply"}) {
      INFO(name << ", scale " << scale);
      const TriangleMesh m = afford::scene::load_mesh(d / name, native);
      CHECK(m.vertices == ref.vertices);
      CHECK(m.faces == ref.faces);
      // assimp reads the same files to the same mesh (le.ply may start with a
      // byte assimp misreads, and big-endian assimp 5.2 is not trusted here;
      // the text files it reads as written).
      if (std::string(name) != "le.ply" && std::string(name) != "be.ply") {
        const TriangleMesh a = afford::scene::load_mesh(d / name, assimp);
        CHECK(a.vertices == ref.vertices);
        CHECK(a.faces == ref.faces);
      }
    }
  }
  fs::remove_all(d);
}

TEST_CASE("native PLY and OFF: quads fanned, assimp's bug avoided, errors name the file",
          "[mesh_loader][ply][off]") {
  const fs::path d = scratch("ply_off_cases");
  // A cube of quads in OFF and PLY: 12 triangles, closed, the right volume.
  std::string corners;
  for (int i = 0; i < 8; ++i) {
    corners += std::string(i & 1 ? "0.02 " : "-0.02 ") + (i & 2 ? "0.02 " : "-0.02 ") +
               (i & 4 ? "0.02\n" : "-0.02\n");
  }
  const std::string quads = "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";
  std::ofstream(d / "cube.off") << "OFF\n8 6 0\n" << corners << quads;
  std::ofstream(d / "cube.ply")
      << "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
         "property float z\nelement face 6\nproperty list uchar int vertex_indices\nend_header\n"
      << corners << quads;
  for (const char* name : {"cube.off", "cube.ply"}) {
    INFO(name);
    const TriangleMesh m = afford::scene::load_mesh(d / name);
    CHECK(m.faces.size() == 12);
    CHECK(m.vertices.size() == 8);
    CHECK(afford::validate(m).closed());
    CHECK(m.volume() == Catch::Detail::Approx(0.04 * 0.04 * 0.04));
  }
  // Binary PLY whose first byte is 0x0A (−0.02f): assimp 5.2 would misread
  // it, so its path refuses it; the native reader reads it as written.
  const TriangleMesh cube = afford::scene::load_mesh(d / "cube.ply");
  REQUIRE(static_cast<float>(cube.vertices[0].x()) == -0.02F);
  write_ply_mesh(d / "ws.ply", cube, PlyEnc::le);
  const TriangleMesh ws = afford::scene::load_mesh(d / "ws.ply");
  CHECK(ws.vertices == cube.vertices);
  CHECK(ws.faces == cube.faces);
  afford::scene::MeshLoadOptions assimp;
  assimp.native_ply_off = false;
  CHECK_THAT(load_error(d / "ws.ply", assimp), Catch::Contains("whitespace byte"));
  // Errors: the file, and where in it.
  std::ofstream(d / "range.off") << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n";
  CHECK_THAT(load_error(d / "range.off"),
             Catch::StartsWith((d / "range.off").string() + ":6: face 0"));
  std::ofstream(d / "nan.ply")
      << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
         "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n";
  CHECK_THAT(load_error(d / "nan.ply"),
             Catch::StartsWith((d / "nan.ply").string() + ":11: vertex 1: field 'y'"));
  std::ofstream(d / "range.ply")
      << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
         "0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n";
  CHECK_THAT(load_error(d / "range.ply"), Catch::Contains(":13: face 0: vertex index 5"));
  // The pre-checks still refuse a header the file cannot hold, before reading.
  std::ofstream(d / "huge.off") << "OFF\n100000 1 0\n0 0 0\n";
  CHECK_THAT(load_error(d / "huge.off"), Catch::Contains("can hold"));
  // Only degenerate faces: the loader's post-processing, as for every format.
  std::ofstream(d / "flat.off") << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 0 0\n3 0 1 2\n";
  CHECK_THAT(load_error(d / "flat.off"), Catch::Contains("degenerate"));
  fs::remove_all(d);
}

TEST_CASE("native OBJ gives assimp's mesh, with polygons, relative and forward indices",
          "[mesh_loader][obj]") {
  const fs::path d = scratch("obj");
  afford::scene::MeshLoadOptions assimp;
  assimp.native_obj = false;
  assimp.isolate = false;
  // A sphere as write_obj writes it (9 digits): the same mesh, vertex for vertex.
  afford::write_obj(d / "sphere.obj", afford::shapes::sphere(0.04, 24));
  const TriangleMesh a = afford::scene::load_mesh(d / "sphere.obj");
  const TriangleMesh b = afford::scene::load_mesh(d / "sphere.obj", assimp);
  CHECK(a.vertices == b.vertices);
  CHECK(a.faces == b.faces);
  // Corners as i, i/t, i//n, i/t/n; negative (relative) and forward indices;
  // a comment, a continued line, groups, materials, normals and texture
  // coordinates skipped. The unit square twice and an L-shaped hexagon.
  std::ofstream(d / "forms.obj")
      << "# corner forms\nmtllib none.mtl\no a\nf 1/1 2/1/1 3//1 4\n"  // forward reference
         "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\ng b\nusemtl m\ns 1\n"
         "v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nf -4 -3 \\\n -2 -1\n"
         "v 3 0 0\nv 5 0 0\nv 5 1 0\nv 4 1 0\nv 4 2 0\nv 3 2 0\nf 9 10 11 12 13 14\n"
         "l 1 2\np 3\n";
  const TriangleMesh m = afford::scene::load_mesh(d / "forms.obj");
  CHECK(m.faces.size() == 2 + 2 + 4);
  CHECK(m.area() == Catch::Detail::Approx(1.0 + 1.0 + 3.0));  // the reflex corner handled
  // A quad with one reflex corner (a dart) is cut through that corner, as assimp does.
  std::ofstream(d / "dart.obj") << "v 0 0 0\nv 2 1 0\nv 0 2 0\nv 0.5 1 0\nf 1 2 3 4\n";
  const TriangleMesh dart = afford::scene::load_mesh(d / "dart.obj");
  const TriangleMesh dart_assimp = afford::scene::load_mesh(d / "dart.obj", assimp);
  CHECK(dart.area() == Catch::Detail::Approx(1.5));
  CHECK(dart_assimp.area() == Catch::Detail::Approx(1.5));
  fs::remove_all(d);
}

TEST_CASE("native OBJ: errors name the file, the line and the field", "[mesh_loader][obj]") {
  const fs::path d = scratch("obj_errors");
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  auto error_of = [&](const std::string& name, const std::string& text) {
    std::ofstream(d / name) << text;
    return load_error(d / name);
  };
  CHECK_THAT(error_of("zero.obj", tri + "f 0 1 2\n"),
             Catch::StartsWith((d / "zero.obj").string() + ":4: face: vertex index 0"));
  CHECK_THAT(error_of("range.obj", tri + "f 1 2 9\n"),
             Catch::Contains(":4: face: vertex index 9 is not in 1..3"));
  CHECK_THAT(error_of("back.obj", tri + "f -1 -2 -4\n"),
             Catch::Contains(":4: face: vertex index -4"));
  CHECK_THAT(error_of("corner.obj", tri + "f 1 2 x/3\n"), Catch::Contains("'x/3' is not a vertex"));
  CHECK_THAT(error_of("nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n"),
             Catch::Contains(":2: vertex 2: field 'y': is not finite"));
  CHECK_THAT(error_of("word.obj", "v 0 0 0\nv 1 0 zero\nv 0 1 0\nf 1 2 3\n"),
             Catch::Contains(":2: vertex 2: field 'z': 'zero' is not a number"));
  CHECK_THAT(error_of("short.obj", "v 0 0\n"), Catch::Contains(":1: vertex 1: field 'z': missing"));
  CHECK_THAT(error_of("lines.obj", tri + "l 1 2 3\n"), Catch::Contains("no triangles"));
  fs::remove_all(d);
}

TEST_CASE("native OBJ on assimp's test corpus: assimp's surface or a located error",
          "[mesh_loader][obj]") {
  const fs::path corpus = "/usr/share/assimp/models/OBJ";
  if (!fs::is_directory(corpus)) {
    WARN("assimp-testmodels is not installed (apt-get install assimp-testmodels); skipped");
    return;
  }
  afford::scene::MeshLoadOptions assimp;
  assimp.native_obj = false;
  assimp.isolate = false;
  int same = 0;
  for (const auto& e : fs::directory_iterator(corpus)) {
    if (e.path().extension() != ".obj") continue;
    // One face there winds round the same square a hundred times: no
    // triangulation of it is right, assimp's or ours.
    if (e.path().filename() == "box_longline.obj") continue;
    INFO(e.path().string());
    TriangleMesh theirs;
    try {
      theirs = afford::scene::load_mesh(e.path(), assimp);
    } catch (const afford::io_error&) {
      continue;  // assimp refuses it too (or it has no triangles)
    }
    const std::string native_error = load_error(e.path());
    if (native_error != "no error") {
      // Refused natively where assimp guessed (a malformed number, UTF-16):
      // the message names the file.
      CHECK_THAT(native_error, Catch::StartsWith(e.path().string()));
      continue;
    }
    const TriangleMesh ours = afford::scene::load_mesh(e.path());
    CHECK(ours.faces.size() == theirs.faces.size());
    CHECK(ours.vertices.size() == theirs.vertices.size());
    CHECK(ours.area() == Catch::Detail::Approx(theirs.area()).epsilon(1e-6));
    ++same;
  }
  CHECK(same >= 10);
}
