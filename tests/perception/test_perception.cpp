// SPDX-License-Identifier: MIT
// Perception tests with known answers: KD-tree against brute force, the PLY
// reader on good and hostile files, sub-feature normals, boundaries on a
// plane / cube / cup / sphere (clean, noisy, cut), thin walls seen by the
// Fig. 16 depth-camera rig (2, 4, 8 mm), surflings, the six
// relation types (hand-built pairs with known α1…α4, d1) and invariance of
// every parameter under a rigid motion of the input.
#include <unistd.h>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "../../examples/scene/depth_camera.hpp"
#include "afford/core/angles.hpp"
#include "afford/core/concepts.hpp"
#include "afford/core/random.hpp"
#include "afford/geometry/io.hpp"
#include "afford/geometry/kdtree.hpp"
#include "afford/geometry/ply_reader.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/perception/boundary.hpp"
#include "afford/perception/features_csv.hpp"
#include "afford/perception/pair_sampling.hpp"
#include "afford/perception/relations.hpp"
#include "afford/perception/subfeatures.hpp"
#include "afford/perception/surflings.hpp"
#include "afford/perception/visualise.hpp"
#include "shapes.hpp"

using afford::pi;
namespace shapes = afford::test_shapes;

namespace {

afford::PointCloud add_noise(afford::PointCloud c, double sd, afford::RandomStream& rng) {
  for (auto& p : c.points) p += sd * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
  return c;
}

afford::PointCloud sampled(const afford::TriangleMesh& m, std::size_t n, double noise,
                           std::uint64_t seed) {
  afford::RandomStream rng(seed);
  return add_noise(afford::sample_surface(m, n, rng), noise, rng);
}

afford::SubFeatureSet features_of(const afford::PointCloud& c,
                                  const afford::SubFeatureParams& sp = {},
                                  const afford::BoundaryParams& bp = {}) {
  afford::SubFeatureSet set = afford::extract_subfeatures(c, sp);
  afford::detect_boundaries(set, bp);
  return set;
}

// Distance from p to the nearest edge of the cube [-h, h]³, and the in-face
// unit vector from p towards that edge (p on a face).
std::pair<double, Eigen::Vector3d> nearest_cube_edge(const Eigen::Vector3d& p, double h,
                                                     double* second = nullptr) {
  // The face p lies on: its largest |coordinate|.
  int face = 0;
  for (int k = 1; k < 3; ++k) {
    if (std::fabs(p[k]) > std::fabs(p[face])) face = k;
  }
  std::vector<std::pair<double, Eigen::Vector3d>> c;
  for (int k = 0; k < 3; ++k) {
    if (k == face) continue;
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[k] = p[k] >= 0 ? 1.0 : -1.0;
    c.emplace_back(h - std::fabs(p[k]), d);
  }
  if (c[1].first < c[0].first) std::swap(c[0], c[1]);
  if (second) *second = c[1].first;
  return c[0];
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::filesystem::path temp_dir() {
  // One folder per process: ctest -j runs this binary's cases concurrently.
  auto d = std::filesystem::temp_directory_path() /
           ("afford_test_perception_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

void write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

Eigen::Isometry3d some_motion() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.8, 0.5).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.4, -1.3, 0.25);
  return T;
}

// The mesh seen by the four depth cameras of Fig. 16 (examples/scene), as
// the pipeline senses an object: the rig looks at the origin, the mesh is
// shifted down by @p lift (a cup standing on z = 0 is centred with h / 2).
afford::PointCloud rig_sensed(afford::TriangleMesh m, double lift, double noise,
                              std::uint64_t seed) {
  for (auto& v : m.vertices) v.z() -= lift;
  afford::scene::RigOptions opt;
  opt.noise_sigma = noise;
  afford::RandomStream rng(seed);
  return afford::scene::make_fig16_rig(opt).sense(m, rng);
}

}  // namespace

// ---------------------------------------------------------------- KD-tree
TEST_CASE("KdTree3: knn and radius agree with brute force", "[perception][kdtree]") {
  afford::RandomStream rng(3);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 2000; ++i) pts.emplace_back(rng.uniform(), rng.uniform(), rng.uniform());
  // Exact duplicates and a point exactly on a query sphere.
  pts.push_back(pts[5]);
  pts.emplace_back(0.5, 0.5, 0.75);
  const afford::KdTree3 tree(pts);
  REQUIRE(tree.size() == pts.size());
  for (int q = 0; q < 40; ++q) {
    const Eigen::Vector3d query =
        q == 0 ? Eigen::Vector3d(0.5, 0.5, 0.5)
               : Eigen::Vector3d(rng.uniform(), rng.uniform(), rng.uniform());
    const double r = q == 0 ? 0.25 : 0.12;
    std::vector<std::pair<double, std::uint32_t>> brute;
    for (std::uint32_t i = 0; i < pts.size(); ++i)
      brute.emplace_back((pts[i] - query).squaredNorm(), i);
    std::sort(brute.begin(), brute.end());
    const auto knn = tree.knn(query, 17);
    REQUIRE(knn.size() == 17);
    for (std::size_t k = 0; k < knn.size(); ++k) {
      CHECK(knn[k].distance_sq == Approx(brute[k].first));
    }
    const auto in = tree.radius(query, r);
    std::size_t expected = 0;
    for (const auto& b : brute) expected += (b.first <= r * r) ? 1 : 0;
    CHECK(in.size() == expected);
    for (std::size_t k = 1; k < in.size(); ++k) CHECK(in[k - 1].distance_sq <= in[k].distance_sq);
  }
  // Inclusive radius: the point at distance exactly 0.25 is found.
  const auto on = tree.radius(Eigen::Vector3d(0.5, 0.5, 0.5), 0.25);
  CHECK(std::any_of(on.begin(), on.end(),
                    [&](const afford::Neighbour& n) { return n.index == pts.size() - 1; }));
  // Copy and move keep working; empty trees answer nothing.
  afford::KdTree3 copy = tree;
  afford::KdTree3 moved = std::move(copy);
  CHECK(moved.nearest(pts[10]).distance_sq == 0.0);
  const afford::KdTree3 empty;
  CHECK(empty.knn(Eigen::Vector3d::Zero(), 3).empty());
  CHECK(empty.radius(Eigen::Vector3d::Zero(), 1.0).empty());
  CHECK_THROWS_AS(empty.nearest(Eigen::Vector3d::Zero()), afford::invalid_argument);
  std::vector<Eigen::Vector3d> bad{Eigen::Vector3d(0, std::nan(""), 0)};
  CHECK_THROWS_AS(afford::KdTree3(bad), afford::invalid_argument);
}

// ------------------------------------------------------------- PLY reader
TEST_CASE("read_point_cloud_ply: round trip of binary and ASCII files", "[perception][ply]") {
  afford::PointCloud c = sampled(shapes::box({0.02, 0.03, 0.04}), 500, 0.0, 1);
  const auto dir = temp_dir();
  for (const auto fmt : {afford::PlyFormat::binary, afford::PlyFormat::ascii}) {
    const auto path = dir / (fmt == afford::PlyFormat::binary ? "rt_bin.ply" : "rt_ascii.ply");
    afford::write_ply(path, c, fmt);
    const afford::PointCloud r = afford::read_point_cloud_ply(path);
    REQUIRE(r.size() == c.size());
    REQUIRE(r.has_normals());
    for (std::size_t i = 0; i < c.size(); ++i) {
      CHECK((r.points[i] - c.points[i]).norm() < 1e-6);  // float precision
      CHECK((r.normals[i] - c.normals[i]).norm() < 1e-6);
    }
  }
  // A feature PLY (vertices + faces + edges) reads as its vertices.
  std::vector<afford::Surfling> none;
  afford::PlyScene scene;
  scene.add_box(Eigen::Isometry3d::Identity(), {0.1, 0.1, 0.1}, {});
  scene.add_segment({0, 0, 0}, {1, 1, 1}, {});
  afford::write_ply(dir / "scene.ply", scene, afford::PlyFormat::binary);
  CHECK(afford::read_point_cloud_ply(dir / "scene.ply").size() == 10);
  afford::write_ply(dir / "scene_a.ply", scene, afford::PlyFormat::ascii);
  CHECK(afford::read_point_cloud_ply(dir / "scene_a.ply").size() == 10);
  // Doubles, comments, other properties, no normals.
  write_text(dir / "doubles.ply",
             "ply\nformat ascii 1.0\ncomment hi\nelement vertex 2\nproperty double x\n"
             "property uchar red\nproperty double y\nproperty double z\nend_header\n"
             "1.5 7 -2 3e-3\n0 0 0 0\n");
  const auto d = afford::read_point_cloud_ply(dir / "doubles.ply");
  REQUIRE(d.size() == 2);
  CHECK(!d.has_normals());
  CHECK(d.points[0].isApprox(Eigen::Vector3d(1.5, -2, 3e-3)));
  // Sensor ids and origins (the format of examples/scene write_sensed_ply).
  {
    std::string bin =
        "ply\nformat binary_little_endian 1.0\ncomment sensor_origin 0 0 0 1\n"
        "comment sensor_origin 1 0.5 0 -2e-1\nelement vertex 2\nproperty float x\n"
        "property float y\nproperty float z\nproperty uchar red\nproperty ushort sensor\n"
        "end_header\n";
    for (const std::uint16_t id : {std::uint16_t{1}, std::uint16_t{0}}) {
      const float p[3] = {0.1F, 0.2F, 0.3F};
      bin += std::string(reinterpret_cast<const char*>(p), 12) + "r";
      bin += std::string(reinterpret_cast<const char*>(&id), 2);
    }
    write_text(dir / "sensed.ply", bin);
    const auto sensed = afford::read_point_cloud_ply(dir / "sensed.ply");
    REQUIRE(sensed.sensor_ids == std::vector<std::uint16_t>{1, 0});
    REQUIRE(sensed.sensor_origins.size() == 2);
    CHECK(sensed.sensor_origins[1].isApprox(Eigen::Vector3d(0.5, 0, -0.2)));
    afford::validate(sensed);
  }
}

TEST_CASE("read_point_cloud_ply: hostile files give io_error naming the problem",
          "[perception][ply]") {
  const auto dir = temp_dir();
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  auto expect_error = [&](const std::string& name, const std::string& text,
                          const std::string& what) {
    const auto path = dir / name;
    write_text(path, text);
    try {
      (void)afford::read_point_cloud_ply(path);
      FAIL("no error for " << name);
    } catch (const afford::io_error& e) {
      const std::string msg = e.what();
      INFO(msg);
      CHECK(msg.find(name) != std::string::npos);
      CHECK(msg.find(what) != std::string::npos);
    }
  };
  expect_error("empty.ply", "", "expected 'ply'");
  expect_error("notply.ply", "solid x\n", "not a PLY");
  expect_error("noend.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
               "end_header");
  expect_error("truncated.ply", head + "1 2 3\n", "");
  expect_error("fewvalues.ply", head + "1 2 3\n44444 5\n", ":9");  // line 9 named
  expect_error("manyvalues.ply", head + "1 2 3\n4 5 6 7\n", ":9");
  expect_error("extra.ply", head + "1 2 3\n4 5 6\n7 8 9\n", "more data");
  expect_error("nan.ply", head + "1 2 3\n4 nan 6\n", "'y'");
  expect_error("word.ply", head + "1 2 3\n4 five 6\n", "'y'");
  expect_error("noy.ply",
               "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float z\n"
               "end_header\n1 2\n",
               "'y'");
  expect_error("partialnormal.ply",
               "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
               "property float z\nproperty float nx\nend_header\n1 2 3 4\n",
               "nx");
  expect_error("badtype.ply",
               "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n",
               "unknown type");
  expect_error("bigendian.ply", "ply\nformat binary_big_endian 1.0\nend_header\n", "unsupported");
  // Billions of vertices in a tiny binary file: refused before allocating.
  expect_error("absurd.ply",
               "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
               "property float x\nproperty float y\nproperty float z\nend_header\n0123456789ab",
               "4000000000");
  expect_error("absurd_bytes.ply",
               "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
               "property float x\nproperty float y\nproperty float z\nend_header\n0123456789ab",
               "needing at least 48000000000 bytes");
  // A byte count beyond every integer type is printed, never converted.
  expect_error("absurd_ascii.ply",
               "ply\nformat ascii 1.0\nelement vertex 18446744073709551615\n"
               "property float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n",
               "needing at least 1.107e+20 bytes");
  expect_error("hugecount.ply",
               "ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nend_header\n",
               "element");
  // Binary truncated mid-record, and a NaN in binary.
  {
    std::string bin =
        "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n";
    const float good[3] = {1.0F, 2.0F, 3.0F};
    const float nan3[3] = {1.0F, std::nanf(""), 3.0F};
    std::string rec(reinterpret_cast<const char*>(good), 12);
    std::string recnan(reinterpret_cast<const char*>(nan3), 12);
    expect_error("bintrunc.ply", bin + rec + rec.substr(0, 8), "");
    expect_error("binnan.ply", bin + rec + recnan, "'y'");
    expect_error("bintrail.ply", bin + rec + rec + "xx", "after the last element");
  }
  // A list element with an absurd length in binary.
  {
    std::string bin =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
        "property float y\nproperty float z\nelement face 1\n"
        "property list int int vertex_indices\nend_header\n";
    const float p[3] = {1.0F, 2.0F, 3.0F};
    const std::int32_t n = 2000000000;
    std::string body(reinterpret_cast<const char*>(p), 12);
    body += std::string(reinterpret_cast<const char*>(&n), 4) + "abcd";
    expect_error("binlist.ply", bin + body, "vertex_indices");
  }
  expect_error("badsensor.ply",
               "ply\nformat ascii 1.0\ncomment sensor_origin 0 0 0 1\nelement vertex 1\n"
               "property float x\nproperty float y\nproperty float z\nproperty int sensor\n"
               "end_header\n1 2 3 4\n",
               "'sensor'");
  expect_error("badorigin.ply",
               "ply\nformat ascii 1.0\ncomment sensor_origin 0 0 nan 1\nelement vertex 0\n"
               "property float x\nproperty float y\nproperty float z\nend_header\n",
               "sensor_origin");
  CHECK_THROWS_AS(afford::read_point_cloud_ply(dir / "does_not_exist.ply"), afford::io_error);
}

// ------------------------------------------------------------ sub-features
TEST_CASE("Sub-features of a plane: exact normals, voxel grid", "[perception][subfeatures]") {
  const afford::PointCloud c = sampled(shapes::plane(0.1), 20000, 0.0, 11);
  const afford::SubFeatureSet set = afford::extract_subfeatures(c, {});
  // 5 mm voxels on a 10 cm square: 20 × 20 voxels (the plane lies in z = 0).
  CHECK(set.size() == 400);
  CHECK(set.spacing == Approx(0.005));
  for (const auto& f : set.features) {
    CHECK((f.normal - Eigen::Vector3d::UnitZ()).norm() < 1e-9);  // exact, oriented by input normals
    if (std::max(std::fabs(f.position.x()), std::fabs(f.position.y())) < 0.04)
      CHECK(f.planarity > 0.5);
    CHECK(f.surface_variation < 1e-12);
  }
  // Sensor orientation: a sensor below the plane flips every normal.
  afford::PointCloud s = c;
  s.normals.clear();
  s.sensor_ids.assign(s.size(), 0);
  s.sensor_origins = {Eigen::Vector3d(0.01, 0.02, -0.5)};
  const auto below = afford::extract_subfeatures(s);
  for (const auto& f : below.features) CHECK((f.normal + Eigen::Vector3d::UnitZ()).norm() < 1e-9);
  // Deterministic, and independent of the thread count.
  afford::SubFeatureParams one;
  one.threads = 1;
  const auto a = afford::extract_subfeatures(s, one);
  REQUIRE(a.size() == below.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a.features[i].position == below.features[i].position);
    CHECK(a.features[i].normal == below.features[i].normal);
  }
  // Bad input.
  afford::PointCloud nan = c;
  nan.points[3].y() = std::nan("");
  CHECK_THROWS_AS(afford::extract_subfeatures(nan), afford::invalid_argument);
  afford::SubFeatureParams neg;
  neg.voxel_size = -1.0;
  CHECK_THROWS_AS(afford::extract_subfeatures(c, neg), afford::invalid_argument);
  afford::SubFeatureParams need_sensor;
  need_sensor.orientation = afford::NormalOrientation::sensor;
  CHECK_THROWS_AS(afford::extract_subfeatures(c, need_sensor), afford::invalid_argument);
  CHECK(afford::extract_subfeatures(afford::PointCloud{}).empty());
}

TEST_CASE("Sub-features of a noisy plane: normals within a few degrees",
          "[perception][subfeatures]") {
  const afford::PointCloud c = sampled(shapes::plane(0.1), 20000, 0.001, 12);
  const auto set = afford::extract_subfeatures(c);
  double worst = 0.0;
  for (const auto& f : set.features) {
    if (std::max(std::fabs(f.position.x()), std::fabs(f.position.y())) > 0.04) continue;
    worst = std::max(worst, afford::unsigned_angle(f.normal, Eigen::Vector3d::UnitZ()));
  }
  CHECK(worst < 0.35);  // 20°, single worst sub-feature of ~700
}

// -------------------------------------------------------------- boundaries
TEST_CASE("Boundaries of a plane: none inside, all along the border, pointing out",
          "[perception][boundary]") {
  for (const double noise : {0.0, 0.001}) {
    INFO("noise " << noise);
    const afford::PointCloud c = sampled(shapes::plane(0.1), 20000, noise, 21);
    const auto set = features_of(c);
    std::size_t border_checked = 0;
    double dot_sum = 0.0;
    // Noise tilts single sub-features (by how much differs from compiler to
    // compiler): each within 37° of the side's normal without noise, 45°
    // with it, and on average within 25°.
    const double min_dot = noise == 0.0 ? 0.8 : 0.7;
    for (const auto& f : set.features) {
      const double ex = 0.05 - std::fabs(f.position.x());
      const double ey = 0.05 - std::fabs(f.position.y());
      const double e = std::min(ex, ey);
      if (e > 0.012) CHECK_FALSE(f.boundary);
      if (f.boundary) {
        CHECK(f.open_boundary);
        CHECK(std::fabs(f.boundary_direction.norm() - 1.0) < 1e-9);
        CHECK(std::fabs(f.boundary_direction.dot(f.normal)) < 1e-9);
        // Away from corners the direction points out through the nearest side.
        if (std::max(ex, ey) > 0.01 && e < 0.004) {
          const Eigen::Vector3d out = ex < ey ? Eigen::Vector3d(f.position.x() > 0 ? 1 : -1, 0, 0)
                                              : Eigen::Vector3d(0, f.position.y() > 0 ? 1 : -1, 0);
          CHECK(f.boundary_direction.dot(out) > min_dot);
          dot_sum += f.boundary_direction.dot(out);
          ++border_checked;
        }
      }
    }
    CHECK(border_checked > 40);
    CHECK(dot_sum / static_cast<double>(border_checked) > 0.9);
    // Every point of the border has a boundary sub-feature near it.
    for (int k = -9; k <= 9; ++k) {
      for (const Eigen::Vector3d& q :
           {Eigen::Vector3d(0.005 * k, 0.05, 0), Eigen::Vector3d(0.005 * k, -0.05, 0),
            Eigen::Vector3d(0.05, 0.005 * k, 0), Eigen::Vector3d(-0.05, 0.005 * k, 0)}) {
        bool found = false;
        for (const auto& f : set.features)
          found = found || (f.boundary && (f.position - q).norm() < 0.0065);
        CHECK(found);
      }
    }
  }
}

TEST_CASE("Boundaries of a cube: creases on all 12 edges pointing at the edge, faces clear",
          "[perception][boundary]") {
  const double h = 0.04;
  for (const double noise : {0.0, 0.001}) {
    INFO("noise " << noise);
    const auto set = features_of(sampled(shapes::box({h, h, h}), 50000, noise, 31));
    std::size_t checked = 0;
    for (const auto& f : set.features) {
      double second = 0.0;
      const auto [dist, towards] = nearest_cube_edge(f.position, h, &second);
      if (dist > 0.011) CHECK_FALSE(f.boundary);
      // On a face near one edge (not a sub-feature straddling the edge,
      // whose tangent plane is diagonal and whose "towards" is ambiguous).
      const bool on_face = f.normal.cwiseAbs().maxCoeff() > std::cos(pi / 6);
      if (f.boundary && on_face && dist > 0.003 && dist < 0.009 && second > 0.015) {
        CHECK(f.crease);
        CHECK(f.boundary_direction.dot(towards) > 0.7);
        ++checked;
      }
    }
    CHECK(checked > 200);
    // Every edge is covered all along.
    for (int axis = 0; axis < 3; ++axis) {
      for (const int s1 : {-1, 1}) {
        for (const int s2 : {-1, 1}) {
          for (int k = -7; k <= 7; ++k) {
            Eigen::Vector3d q;
            q[axis] = 0.005 * k;
            q[(axis + 1) % 3] = s1 * h;
            q[(axis + 2) % 3] = s2 * h;
            bool found = false;
            for (const auto& f : set.features)
              found = found || (f.crease && (f.position - q).norm() < 0.008);
            CHECK(found);
          }
        }
      }
    }
  }
}

TEST_CASE("Boundaries of a sphere: none", "[perception][boundary]") {
  for (const double noise : {0.0, 0.001}) {
    const auto set = features_of(sampled(shapes::sphere(0.05), 40000, noise, 41));
    std::size_t b = 0;
    for (const auto& f : set.features) b += f.boundary ? 1 : 0;
    CHECK(b == 0);
  }
}

TEST_CASE("Boundaries of a cup with wall thickness: rim found all round, pointing up/out",
          "[perception][boundary]") {
  const double r = 0.04, height = 0.1, wall = 0.004;
  for (const bool cut : {false, true}) {
    for (const double noise : {0.0, 0.001}) {
      INFO("noise " << noise << " cut " << cut);
      afford::PointCloud c = sampled(shapes::cup(r, height, wall, 0.005), 60000, noise, 51);
      if (cut) {
        // Cut away a slice of the cup (as an occluded sensor view would).
        afford::PointCloud kept;
        for (std::size_t i = 0; i < c.size(); ++i) {
          if (c.points[i].x() > 0.025) continue;
          kept.points.push_back(c.points[i]);
          kept.normals.push_back(c.normals[i]);
        }
        c = kept;
      }
      const auto set = features_of(c);
      std::vector<int> bins(24, 0);
      for (const auto& f : set.features) {
        const Eigen::Vector3d p = f.position;
        const double rho = std::hypot(p.x(), p.y());
        const Eigen::Vector3d radial(p.x() / rho, p.y() / rho, 0.0);
        if (f.boundary && p.z() > height - 0.008 && (!cut || p.x() < 0.02)) {
          const double az = std::atan2(p.y(), p.x());
          ++bins[static_cast<std::size_t>(std::floor((az + pi) / afford::two_pi * 24.0)) % 24];
          // The direction points out of the wall: up on the wall faces, radially
          // on the rim's top (up/down would be into the material).
          const bool on_wall = std::fabs(f.normal.z()) < 0.5;
          if (on_wall && p.z() < height - 0.003) {
            CHECK(f.boundary_direction.z() > 0.5);
          } else if (f.normal.z() > 0.8) {
            CHECK(std::fabs(f.boundary_direction.dot(radial)) > 0.5);
          }
        }
        // Mid-wall: no boundaries (the two wall faces are one sheet each).
        if (p.z() > 0.03 && p.z() < height - 0.015 && p.x() < 0.015) CHECK_FALSE(f.boundary);
      }
      for (std::size_t b = 0; b < bins.size(); ++b) {
        const double az = -pi + (static_cast<double>(b) + 0.5) * afford::two_pi / 24.0;
        const double half = 0.5 * afford::two_pi / 24.0;
        if (cut && r * std::max(std::cos(az - half), std::cos(az + half)) > 0.018)
          continue;  // cut away
        INFO("azimuth bin " << b);
        CHECK(bins[b] > 0);
      }
    }
  }
}

TEST_CASE("Sensor-like cup cloud: no normals, sensor orientation, thin wall kept apart",
          "[perception][boundary]") {
  // Four viewpoints as in the paper's Fig. 16 (three around, one below); each
  // point is kept only if a sensor faces it, and is given the sensor that
  // faces it most (a crude visibility model, no occlusion), plus noise.
  const double r = 0.04, height = 0.1;
  afford::RandomStream rng(52);
  const afford::PointCloud s =
      afford::sample_surface(shapes::cup(r, height, 0.004, 0.005), 60000, rng);
  afford::PointCloud c;
  c.sensor_origins = {
      {0.45, 0.0, 0.3}, {-0.225, 0.39, 0.3}, {-0.225, -0.39, 0.3}, {0.0, 0.0, -0.5}};
  for (std::size_t i = 0; i < s.size(); ++i) {
    double best = 0.05;
    int id = -1;
    for (std::size_t k = 0; k < c.sensor_origins.size(); ++k) {
      const double f = s.normals[i].dot((c.sensor_origins[k] - s.points[i]).normalized());
      if (f > best) {
        best = f;
        id = static_cast<int>(k);
      }
    }
    if (id < 0) continue;
    c.points.push_back(s.points[i] +
                       0.001 * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()));
    c.sensor_ids.push_back(static_cast<std::uint16_t>(id));
  }
  const auto set = features_of(c);
  std::size_t wrong_side = 0, mid_wall = 0, mid_boundary = 0;
  std::vector<int> bins(12, 0);
  for (const auto& f : set.features) {
    const Eigen::Vector3d p = f.position;
    const double rho = std::hypot(p.x(), p.y());
    const Eigen::Vector3d radial(p.x() / rho, p.y() / rho, 0.0);
    if (p.z() > 0.02 && p.z() < height - 0.015) {
      // Outer wall normals point out, inner wall normals in.
      ++mid_wall;
      if (rho > r - 0.001 && f.normal.dot(radial) < 0.5) ++wrong_side;
      if (rho < r - 0.003 && f.normal.dot(radial) > -0.5) ++wrong_side;
      mid_boundary += f.boundary ? 1 : 0;
    }
    if (f.boundary && p.z() > height - 0.008) {
      ++bins[static_cast<std::size_t>(
                 std::floor((std::atan2(p.y(), p.x()) + pi) / afford::two_pi * 12.0)) %
             12];
    }
  }
  CHECK(mid_wall > 300);
  CHECK(wrong_side <= mid_wall / 100);
  CHECK(mid_boundary <= mid_wall / 50);
  for (const int b : bins) CHECK(b > 0);
}

TEST_CASE("Thin walls seen by the Fig. 16 rig: plain mid-wall, rim boundary pointing up",
          "[perception][boundary][thin]") {
  // Cups with 2, 4 and 8 mm walls (a tall one and a wide shallow one, where
  // two cameras see the outer and the inner face of a wall from only ~110°
  // apart), sensed by the four cameras with and without 1 mm depth noise.
  // Sub-features must never mix the faces: no centroid inside the wall, the
  // outer mid-wall plain, the rim boundary all round, pointing up out of the
  // wall on both faces and across the rim on its top.
  for (const auto& [r, height] : {std::pair{0.04, 0.10}, std::pair{0.07, 0.05}}) {
    for (const double wall : {0.002, 0.004, 0.008}) {
      for (const double noise : {0.0, 0.001}) {
        INFO("r " << r << " height " << height << " wall " << wall << " noise " << noise);
        const double top = height / 2;
        const afford::PointCloud c = rig_sensed(shapes::cup(r, height, wall, 0.005), top, noise, 7);
        const auto set = features_of(c);
        std::vector<int> bins(12, 0);
        std::size_t mid = 0, mid_boundary = 0, inside = 0;
        for (const auto& f : set.features) {
          const Eigen::Vector3d p = f.position;
          const double rho = std::hypot(p.x(), p.y());
          const Eigen::Vector3d radial(p.x() / rho, p.y() / rho, 0.0);
          const bool mid_height = p.z() > -top + 0.015 && p.z() < top - 0.015;
          if (mid_height && noise == 0.0 && rho > r - wall + 0.001 && rho < r - 0.001) ++inside;
          if (mid_height && rho > r - std::min(0.0015, wall / 2) && f.normal.dot(radial) > 0.7) {
            ++mid;
            mid_boundary += f.boundary ? 1 : 0;
          }
          if (!f.boundary || p.z() < top - 0.008) continue;
          ++bins[static_cast<std::size_t>(
                     std::floor((std::atan2(p.y(), p.x()) + pi) / afford::two_pi * 12.0)) %
                 12];
          if (std::fabs(f.normal.z()) < 0.5 && p.z() < top - 0.003) {
            CHECK(f.boundary_direction.z() > 0.5);  // a wall face: up, out of the wall
          } else if (f.normal.z() > 0.8) {
            CHECK(std::fabs(f.boundary_direction.dot(radial)) > 0.5);  // the rim's top: across
          }
        }
        CHECK(inside == 0);
        CHECK(mid > 200);
        CHECK(mid_boundary * 20 <= mid);  // ≥ 95 % of the outer mid-wall sub-features plain
        for (const int b : bins) CHECK(b > 0);
        for (const std::size_t sigma : {std::size_t{3}, std::size_t{5}}) {
          INFO("sigma " << sigma);
          afford::SurflingParams sp;
          sp.granularity = sigma;
          std::size_t plain = 0, outer = 0, rim = 0, up = 0;
          for (const auto& s : afford::extract_surflings(set, sp)) {
            const Eigen::Vector3d p = s.centre();
            const double rho = std::hypot(p.x(), p.y());
            const Eigen::Vector3d radial(p.x() / rho, p.y() / rho, 0.0);
            if (p.z() > -top + 0.015 && p.z() < top - 0.015 && s.normal().dot(radial) > 0.7) {
              ++outer;
              plain += s.boundary ? 0U : 1U;
            }
            if (s.boundary && p.z() > top - 0.006 && std::fabs(s.normal().z()) < 0.5) {
              ++rim;
              up += s.boundary_direction.z() > 0.5 ? 1U : 0U;
            }
          }
          CHECK(outer > 15);
          CHECK(plain * 10 >= outer * 9);  // ≥ 90 % plain on the outer mid-wall
          if (sigma == 3) CHECK(rim > 0);
          CHECK(up * 4 >= rim * 3);  // the rim's boundary surflings point up
        }
      }
    }
  }
}

TEST_CASE("Thick solids seen by the rig: a ball is never split, a box keeps its edges",
          "[perception][boundary][thin]") {
  // A ball seen by two cameras in one voxel has one side: the thin-wall rules
  // change nothing (the same sub-features as the plain algorithm).
  const afford::PointCloud ball = rig_sensed(shapes::sphere(0.04), 0.0, 0.0, 8);
  afford::SubFeatureParams plain;
  plain.split_voxel_sides = false;
  const auto a = features_of(ball);
  const auto b = features_of(ball, plain);
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a.features[i].position == b.features[i].position);
    CHECK(a.features[i].normal == b.features[i].normal);
    CHECK_FALSE(a.features[i].boundary);
  }
  // Boxes: creases only near the edges, every edge found, no sub-feature in
  // the material.
  for (const Eigen::Vector3d& h :
       {Eigen::Vector3d(0.03, 0.03, 0.03), Eigen::Vector3d(0.06, 0.04, 0.0125)}) {
    INFO("half extents " << h.transpose());
    const auto set = features_of(rig_sensed(shapes::box(h), 0.0, 0.0, 9));
    for (const auto& f : set.features) {
      const Eigen::Vector3d q = f.position.cwiseAbs();
      CHECK((h - q).minCoeff() < 0.003);  // on a face (a corner voxel: near it)
      int face = 0;
      for (int k = 1; k < 3; ++k) {
        if (q[k] - h[k] > q[face] - h[face]) face = k;
      }
      double edge = 1.0;
      for (int k = 0; k < 3; ++k) {
        if (k != face) edge = std::min(edge, h[k] - q[k]);
      }
      if (f.boundary) CHECK(edge < 0.011);
    }
    std::size_t samples = 0, found = 0;
    for (int axis = 0; axis < 3; ++axis) {
      for (const double s1 : {-1.0, 1.0}) {
        for (const double s2 : {-1.0, 1.0}) {
          for (double t = -0.8; t <= 0.81; t += 0.2) {
            Eigen::Vector3d p;
            p[axis] = t * h[axis];
            p[(axis + 1) % 3] = s1 * h[(axis + 1) % 3];
            p[(axis + 2) % 3] = s2 * h[(axis + 2) % 3];
            ++samples;
            bool near = false;
            for (const auto& nb : set.tree.radius(p, 0.008))
              near |= set.features[nb.index].boundary;
            found += near ? 1U : 0U;
          }
        }
      }
    }
    CHECK(found * 20 >= samples * 19);
  }
}

TEST_CASE("Sensor clouds: thin-wall grouping is deterministic and independent of threads",
          "[perception][subfeatures][thin]") {
  const afford::PointCloud c = rig_sensed(shapes::cup(0.07, 0.05, 0.003, 0.005), 0.025, 0.001, 10);
  afford::SubFeatureParams one, many;
  one.threads = 1;
  many.threads = 3;
  const auto a = afford::extract_subfeatures(c, one);
  const auto b = afford::extract_subfeatures(c, many);
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a.features[i].position == b.features[i].position);
    CHECK(a.features[i].normal == b.features[i].normal);
    CHECK(a.features[i].point_count == b.features[i].point_count);
  }
  afford::SubFeatureParams bad;
  bad.split_angle = 0.0;
  CHECK_THROWS_AS(afford::extract_subfeatures(c, bad), afford::invalid_argument);
  bad = {};
  bad.side_neighbours = 2;
  CHECK_THROWS_AS(afford::extract_subfeatures(c, bad), afford::invalid_argument);
  afford::SubFeatureSet set = a;
  afford::BoundaryParams bp;
  bp.across_margin = -1.0;
  CHECK_THROWS_AS(afford::detect_boundaries(set, bp), afford::invalid_argument);
}

TEST_CASE("FarSide: the other face of a wall, not a fold of the same sheet",
          "[perception][boundary][thin]") {
  const afford::detail::FarSide far{std::cos(0.8 * pi), std::cos(0.6 * pi), std::cos(pi / 4), 0.25};
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), z = Eigen::Vector3d::UnitZ();
  auto check = [&](const Eigen::Vector3d& d, const Eigen::Vector3d& ni, const Eigen::Vector3d& nj) {
    return far(d, ni, nj.normalized(), ni.dot(nj.normalized()));
  };
  // Outer wall (normal +x) and the inner face 4 mm behind it (−x): far.
  CHECK(check(Eigen::Vector3d(-0.004, 0, 0.002), x, -x));
  // The inner floor (+z) 8 mm behind and below the outer wall: far, both ways.
  CHECK(check(Eigen::Vector3d(-0.006, 0, -0.007), x, z));
  CHECK(check(Eigen::Vector3d(0.006, 0, 0.007), z, x));
  // The inner wall bending into the floor (normal −x + z), below and behind.
  CHECK(check(Eigen::Vector3d(-0.004, 0, -0.005), x, Eigen::Vector3d(-1, 0, 1)));
  // A convex box edge (each behind the other), a concave fold (each in
  // front), a rim's top and its inner face (convex, 123°), a flat neighbour.
  CHECK_FALSE(check(Eigen::Vector3d(0.004, 0, -0.004), z, x));
  CHECK_FALSE(check(Eigen::Vector3d(0.004, 0, 0.004), z, -x));
  CHECK_FALSE(check(Eigen::Vector3d(-0.004, 0, -0.003), Eigen::Vector3d(0.56, 0, 0.82), -x));
  CHECK_FALSE(check(Eigen::Vector3d(0.005, 0.002, 0.0004), z, Eigen::Vector3d(0.1, 0, 1)));
}

// --------------------------------------------------------------- surflings
TEST_CASE("Surflings: poses, coverage, boundary poses, determinism", "[perception][surflings]") {
  const afford::PointCloud c = sampled(shapes::box({0.04, 0.03, 0.05}), 40000, 0.0005, 61);
  const auto set = features_of(c);
  for (const std::size_t sigma : {3U, 5U, 15U, 30U}) {
    INFO("sigma " << sigma);
    afford::SurflingParams sp;
    sp.granularity = sigma;
    const auto surf = afford::extract_surflings(set, sp);
    REQUIRE(!surf.empty());
    std::size_t boundary = 0;
    for (const auto& s : surf) {
      const Eigen::Matrix3d R = s.T_world_surfling.linear();
      CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-9);
      CHECK(R.determinant() == Approx(1.0));
      CHECK(s.member_count == sigma);
      CHECK(s.members.front() == s.seed);
      CHECK(s.normal().dot(set.features[s.seed].normal) > 0.0);
      CHECK(s.T_world_boundary.translation() == s.T_world_surfling.translation());
      CHECK((s.T_world_boundary.linear().col(2) - s.normal()).norm() < 1e-12);
      CHECK(s.boundary == set.features[s.seed].boundary);
      if (s.boundary) {
        ++boundary;
        CHECK((s.T_world_boundary.linear().col(0) - s.boundary_direction).norm() < 1e-12);
        CHECK(std::fabs(s.boundary_direction.dot(s.normal())) < 1e-12);
      } else {
        CHECK(s.boundary_direction.norm() == 0.0);
      }
      CHECK(s.extent.x() >= s.extent.y() - 1e-12);
      CHECK(s.radius > 0.0);
    }
    CHECK(boundary > 0);
    CHECK(boundary < surf.size());
    // Seeds cover the surface: every sub-feature is within the spacing of a seed.
    const double spacing = std::sqrt(static_cast<double>(sigma)) * set.spacing;
    std::vector<Eigen::Vector3d> seeds;
    for (const auto& s : surf) seeds.push_back(set.features[s.seed].position);
    const afford::KdTree3 tree(seeds);
    for (const auto& f : set.features) {
      CHECK(std::sqrt(tree.nearest(f.position).distance_sq) < spacing + 1e-12);
    }
    // Seeds keep their distance.
    for (std::size_t i = 0; i < seeds.size(); ++i) {
      CHECK(std::sqrt(tree.knn(seeds[i], 2)[1].distance_sq) >= spacing * (1 - 1e-12));
    }
    // Same on one thread.
    sp.threads = 1;
    const auto again = afford::extract_surflings(set, sp);
    REQUIRE(again.size() == surf.size());
    for (std::size_t i = 0; i < surf.size(); ++i) {
      CHECK(again[i].T_world_surfling.matrix() == surf[i].T_world_surfling.matrix());
      CHECK(again[i].members == surf[i].members);
    }
  }
  afford::SurflingParams zero;
  zero.granularity = 0;
  CHECK_THROWS_AS(afford::extract_surflings(set, zero), afford::invalid_argument);
}

TEST_CASE("Surflings on a plane: normal +z, x in the plane", "[perception][surflings]") {
  afford::PerceptionParams p;
  p.surflings.granularity = 15;
  const auto f = afford::extract_features(sampled(shapes::plane(0.1), 20000, 0.0, 62), p);
  for (const auto& s : f.surflings) {
    CHECK((s.normal() - Eigen::Vector3d::UnitZ()).norm() < 1e-9);
    CHECK(std::fabs(s.x_axis().z()) < 1e-9);
    CHECK(std::fabs(s.centre().z()) < 1e-12);
  }
}

// --------------------------------------------------------------- relations
namespace {
afford::Surfling hand_surfling(const Eigen::Vector3d& c, const Eigen::Vector3d& n,
                               const Eigen::Vector3d& x, const Eigen::Vector3d& bdir) {
  afford::Surfling s;
  s.T_world_surfling = afford::make_pose(c, n, x);
  s.T_world_boundary = s.T_world_surfling;
  if (bdir.norm() > 0) {
    s.boundary = true;
    s.T_world_boundary = afford::make_pose(c, n, bdir);
    s.boundary_direction = s.T_world_boundary.linear().col(0);
  }
  return s;
}

afford::Surfling moved(const afford::Surfling& s, const Eigen::Isometry3d& T) {
  afford::Surfling m = s;
  m.T_world_surfling = T * s.T_world_surfling;
  m.T_world_boundary = T * s.T_world_boundary;
  m.boundary_direction = T.linear() * s.boundary_direction;
  return m;
}

struct KnownPair {
  double a1, a2, a3, a4, d1;
};

// Two surflings whose relation has the given parameters, in the Π1 frame
// rotated by phi about n1 (phi is the x of the relation frame) and then moved by T.
std::vector<afford::Surfling> known_pair(const KnownPair& k, double phi,
                                         const Eigen::Isometry3d& T) {
  const Eigen::Vector3d xr(std::cos(phi), std::sin(phi), 0.0);
  const Eigen::Vector3d yr(-std::sin(phi), std::cos(phi), 0.0);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d c2 = k.d1 * (std::sin(k.a1) * xr + std::cos(k.a1) * z);
  const Eigen::Vector3d n2 =
      std::sin(k.a2) * (std::cos(k.a3) * xr + std::sin(k.a3) * yr) + std::cos(k.a2) * z;
  const Eigen::Vector3d b1 = std::cos(k.a4) * xr + std::sin(k.a4) * yr;
  std::vector<afford::Surfling> s{
      hand_surfling(Eigen::Vector3d::Zero(), z, Eigen::Vector3d::UnitX(), b1),
      hand_surfling(c2, n2, Eigen::Vector3d::UnitY(), Eigen::Vector3d::Zero())};
  for (auto& x : s) x = moved(x, T);
  return s;
}
}  // namespace

TEST_CASE("Relation types model FeatureRelation with the agreed traits",
          "[perception][relations]") {
  STATIC_REQUIRE(afford::FeatureRelation<afford::U1>);
  STATIC_REQUIRE(afford::FeatureRelation<afford::U1BoundaryKnown>);
  STATIC_REQUIRE(afford::FeatureRelation<afford::U1Boundary>);
  STATIC_REQUIRE(afford::FeatureRelation<afford::U2>);
  STATIC_REQUIRE(afford::FeatureRelation<afford::U2BoundaryKnown>);
  STATIC_REQUIRE(afford::FeatureRelation<afford::U2Boundary>);
  STATIC_REQUIRE(afford::relation_traits<afford::U2Boundary>::parameter_count == 5);
  STATIC_REQUIRE(afford::relation_traits<afford::U2>::parameter_kinds[2] ==
                 afford::ParameterKind::azimuth);
  STATIC_REQUIRE(afford::relation_traits<afford::U2Boundary>::parameter_names[3] == "a4");
  STATIC_REQUIRE(afford::U1Boundary::name == "U1_beta");
  STATIC_REQUIRE(afford::U2BoundaryKnown::name == "U2_bhat");
  STATIC_REQUIRE_FALSE(afford::FeatureRelation<int>);
}

TEST_CASE("Order-2 parameters of hand-built pairs (incl. α3/α4 near ±π), moved anywhere",
          "[perception][relations]") {
  const std::vector<KnownPair> cases{
      {0.3, 0.2, 0.5, -1.0, 0.07},
      {pi / 2, pi / 2, pi - 1e-7, -pi + 1e-7, 0.1},
      {pi / 2, pi / 2, -pi + 1e-7, pi - 1e-7, 0.1},
      {2.5, 3.0, pi, pi, 0.02},
      {1.2, 0.0, 0.0, 0.7, 0.15},  // n2 ∥ n1: α3 = 0 by convention
      {pi / 2, 1.0, -2.0, 2.0, 0.05},
  };
  for (const auto& T : {Eigen::Isometry3d::Identity(), some_motion()}) {
    for (const double phi : {0.0, 1.3, -2.9}) {
      for (const auto& k : cases) {
        INFO("case a1=" << k.a1 << " a2=" << k.a2 << " a3=" << k.a3 << " a4=" << k.a4
                        << " phi=" << phi);
        const auto s = known_pair(k, phi, T);
        const auto u2 = afford::make_relation<afford::U2>(s, 0, 1);
        const auto ub = afford::make_relation<afford::U2Boundary>(s, 0, 1);
        const auto uh = afford::make_relation<afford::U2BoundaryKnown>(s, 0, 1);
        CHECK(u2.parameters(0) == Approx(k.a1).margin(1e-9));
        CHECK(u2.parameters(1) == Approx(k.a2).margin(1e-7));
        CHECK(afford::azimuth_distance(u2.parameters(2), afford::wrap_angle(k.a3)) < 1e-6);
        CHECK(u2.parameters(3) == Approx(k.d1).epsilon(1e-12));
        CHECK(ub.parameters(0) == u2.parameters(0));
        CHECK(ub.parameters(2) == u2.parameters(2));
        CHECK(afford::azimuth_distance(ub.parameters(3), afford::wrap_angle(k.a4)) < 1e-6);
        CHECK(ub.parameters(4) == u2.parameters(3));
        CHECK(uh.parameters == u2.parameters);
        // Ranges.
        CHECK(u2.parameters(2) > -pi);
        CHECK(u2.parameters(2) <= pi);
        CHECK(ub.parameters(3) > -pi);
        CHECK(ub.parameters(3) <= pi);
        // Frame: origin c1, z = n1, x = (c2 − c1) projected.
        const Eigen::Isometry3d& F = u2.T_world_relation;
        CHECK((F.translation() - s[0].centre()).norm() < 1e-12);
        CHECK((F.linear().col(2) - s[0].normal()).norm() < 1e-12);
        const Eigen::Vector3d d = s[1].centre() - s[0].centre();
        const Eigen::Vector3d dt = d - d.dot(s[0].normal()) * s[0].normal();
        if (dt.norm() > 1e-6) CHECK((F.linear().col(0) - dt.normalized()).norm() < 1e-9);
        CHECK(F.linear().determinant() == Approx(1.0));
      }
    }
  }
  // Degenerate: Π2 straight above Π1 — still a proper frame, α1 = 0.
  const auto s = known_pair({0.0, 0.4, 0.3, 0.2, 0.05}, 0.0, some_motion());
  const auto u = afford::make_relation<afford::U2>(s, 0, 1);
  CHECK(u.parameters(0) == Approx(0.0).margin(1e-9));
  CHECK(u.T_world_relation.linear().determinant() == Approx(1.0));
  CHECK(u.T_world_relation.linear().allFinite());
  // Misuse.
  CHECK_THROWS_AS(afford::make_relation<afford::U2>(s, 0, 0), afford::invalid_argument);
  CHECK_THROWS_AS(afford::make_relation<afford::U2>(s, 0, 2), afford::invalid_argument);
  CHECK_THROWS_AS(afford::make_relation<afford::U2Boundary>(s, 1, 0), afford::invalid_argument);
}

TEMPLATE_TEST_CASE("make_relations: eligibility, d_max, cap, determinism",
                   "[perception][relations]", afford::U1, afford::U1BoundaryKnown,
                   afford::U1Boundary, afford::U2, afford::U2BoundaryKnown, afford::U2Boundary) {
  using R = TestType;
  using Traits = afford::relation_traits<R>;
  afford::PerceptionParams pp;
  pp.surflings.granularity = 5;
  const auto f =
      afford::extract_features(sampled(shapes::box({0.1, 0.06, 0.04}), 40000, 0.0, 71), pp);
  const auto& s = f.surflings;
  std::size_t n_boundary = 0;
  for (const auto& x : s) n_boundary += x.boundary ? 1 : 0;
  REQUIRE(n_boundary > 10);
  afford::RelationParams rp;
  rp.max_distance = 0.1;
  rp.max_pairs = 3000;
  afford::RandomStream rng(5, {1, 2});
  const auto rel = afford::make_relations<R>(s, rp, rng);
  afford::RandomStream rng2(5, {1, 2});
  const auto rel2 = afford::make_relations<R>(s, rp, rng2);
  REQUIRE(rel.size() == rel2.size());
  std::set<std::pair<std::uint32_t, std::uint32_t>> seen;
  for (std::size_t k = 0; k < rel.size(); ++k) {
    const R& r = rel[k];
    CHECK(r.first == rel2[k].first);
    CHECK(r.second == rel2[k].second);
    CHECK(r.parameters == rel2[k].parameters);
    if (Traits::has_boundary) CHECK(s[r.first].boundary);
    CHECK(seen.insert({r.first, r.second}).second);  // no duplicates
    const Eigen::Matrix3d Rm = r.T_world_relation.linear();
    CHECK((Rm.transpose() * Rm - Eigen::Matrix3d::Identity()).norm() < 1e-9);
    if constexpr (Traits::order == 1) {
      CHECK(r.first == r.second);
      const auto& expected = Traits::has_boundary_direction ? s[r.first].T_world_boundary
                                                            : s[r.first].T_world_surfling;
      CHECK(r.T_world_relation.matrix() == expected.matrix());
    } else {
      CHECK(r.first != r.second);
      const double d1 = r.parameters(Traits::parameter_count - 1);
      CHECK(d1 <= rp.max_distance);
      CHECK(d1 == Approx((s[r.second].centre() - s[r.first].centre()).norm()));
      CHECK(r.parameters(0) >= 0.0);
      CHECK(r.parameters(0) <= pi);
      CHECK(r.parameters(1) >= 0.0);
      CHECK(r.parameters(1) <= pi);
      CHECK(r.parameters(2) > -pi);
      CHECK(r.parameters(2) <= pi);
    }
  }
  if constexpr (Traits::order == 1) {
    CHECK(rel.size() == (Traits::has_boundary ? n_boundary : s.size()));
  } else {
    CHECK(rel.size() == rp.max_pairs);
    // Few eligible pairs: all of them, none beyond d_max.
    afford::RelationParams small;
    small.max_distance = 0.02;
    small.max_pairs = 1000000;
    afford::RandomStream r3(9);
    const auto all = afford::make_relations<R>(s, small, r3);
    std::size_t expected = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (Traits::has_boundary && !s[i].boundary) continue;
      for (std::size_t j = 0; j < s.size(); ++j) {
        if (i != j && (s[i].centre() - s[j].centre()).norm() <= small.max_distance) ++expected;
      }
    }
    CHECK(all.size() == expected);
  }
  afford::RelationParams bad;
  bad.max_distance = -1.0;
  CHECK_THROWS_AS(afford::make_relations<R>(s, bad, rng), afford::invalid_argument);
}

TEST_CASE("Invariance: a rigid motion of the input leaves every parameter unchanged",
          "[perception][relations][invariance]") {
  // Relation level: hand-moved surflings of a real object.
  afford::PerceptionParams pp;
  pp.surflings.granularity = 5;
  const auto f =
      afford::extract_features(sampled(shapes::cup(0.04, 0.09, 0.004, 0.005), 30000, 0.0, 81), pp);
  const Eigen::Isometry3d T = some_motion();
  std::vector<afford::Surfling> m;
  for (const auto& s : f.surflings) m.push_back(moved(s, T));
  afford::RelationParams rp;
  rp.max_pairs = 2000;
  {
    afford::RandomStream a(3), b(3);
    const auto ra = afford::make_relations<afford::U2Boundary>(f.surflings, rp, a);
    const auto rb = afford::make_relations<afford::U2Boundary>(m, rp, b);
    REQUIRE(ra.size() == rb.size());
    REQUIRE(!ra.empty());
    for (std::size_t k = 0; k < ra.size(); ++k) {
      REQUIRE(ra[k].first == rb[k].first);
      CHECK((ra[k].parameters - rb[k].parameters).cwiseAbs().maxCoeff() < 1e-9);
      CHECK(((T * ra[k].T_world_relation).matrix() - rb[k].T_world_relation.matrix()).norm() <
            1e-9);
    }
  }
  // Pipeline level: the moved cloud (no voxel grid, which is axis-aligned)
  // gives the moved features and the same relation parameters.
  const afford::PointCloud c = sampled(shapes::box({0.03, 0.02, 0.025}), 6000, 0.0, 82);
  afford::PointCloud mc = c;
  for (auto& p : mc.points) p = T * p;
  for (auto& n : mc.normals) n = T.linear() * n;
  afford::PerceptionParams np;
  np.subfeatures.voxel_size = 0.0;
  np.surflings.granularity = 5;
  const auto fa = afford::extract_features(c, np);
  const auto fb = afford::extract_features(mc, np);
  REQUIRE(fa.surflings.size() == fb.surflings.size());
  std::size_t same_boundary = 0;
  for (std::size_t i = 0; i < fa.surflings.size(); ++i) {
    const auto& a = fa.surflings[i];
    const auto& b = fb.surflings[i];
    REQUIRE(a.seed == b.seed);
    CHECK(((T * a.T_world_surfling).matrix() - b.T_world_surfling.matrix()).norm() < 1e-6);
    same_boundary += a.boundary == b.boundary ? 1 : 0;
  }
  CHECK(same_boundary == fa.surflings.size());
  afford::RandomStream a(4), b(4);
  const auto ra = afford::make_relations<afford::U2BoundaryKnown>(fa.surflings, rp, a);
  const auto rb = afford::make_relations<afford::U2BoundaryKnown>(fb.surflings, rp, b);
  REQUIRE(ra.size() == rb.size());
  for (std::size_t k = 0; k < ra.size(); ++k) {
    REQUIRE(ra[k].second == rb[k].second);
    CHECK((ra[k].parameters - rb[k].parameters).cwiseAbs().maxCoeff() < 1e-6);
  }
}

// ------------------------------------------------------------ output files
TEST_CASE("Feature CSV and PLY writers", "[perception][io]") {
  afford::PerceptionParams pp;
  pp.surflings.granularity = 15;
  const auto f =
      afford::extract_features(sampled(shapes::box({0.03, 0.03, 0.03}), 20000, 0.0, 91), pp);
  const auto dir = temp_dir();
  afford::write_features_csv(dir / "f.csv", f.surflings);
  const std::string csv = slurp(dir / "f.csv");
  CHECK(csv.rfind("x,y,z,nx,ny,nz,ax,ay,az,boundary,bx,by,bz,size\n", 0) == 0);
  CHECK(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')) ==
        f.surflings.size() + 1);
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  std::size_t k = 0;
  while (std::getline(lines, line)) {
    CHECK(std::count(line.begin(), line.end(), ',') == 13);
    double v[14];
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ls(line);
    for (double& x : v) ls >> x;
    REQUIRE(ls);
    const auto& s = f.surflings[k++];
    CHECK(v[9] == (s.boundary ? 1.0 : 0.0));
    CHECK(v[13] == Approx(s.radius));
    if (!s.boundary) CHECK(v[10] == 0.0);
  }
  afford::write_features_ply(dir / "f.ply", f.surflings);
  const auto back = afford::read_point_cloud_ply(dir / "f.ply");
  afford::PlyScene scene;
  afford::add_surflings(scene, f.surflings);
  CHECK(back.size() == scene.vertices.size());
  CHECK_THROWS_AS(afford::write_features_csv(dir / "no_such_dir" / "f.csv", f.surflings),
                  afford::io_error);
}
