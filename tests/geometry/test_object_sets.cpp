// SPDX-License-Identifier: MIT
// Object sets (paper §5.1), shape primitives and the triangle BVH.
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <set>
#include <string>

#include "afford/core/random.hpp"
#include "afford/geometry/bvh.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/geometry/shapes.hpp"

using afford::ObjectSet;
using afford::TriangleMesh;
using Eigen::Vector3d;

namespace {
const std::array<ObjectSet, 3> all_sets{ObjectSet::box, ObjectSet::round, ObjectSet::open};

void require_closed_outward(const TriangleMesh& m, const std::string& name) {
  INFO(name);
  const afford::MeshReport r = afford::validate(m, name);
  CHECK(r.closed());
  CHECK(r.boundary_edges == 0);
  CHECK(r.nonmanifold_edges == 0);
  CHECK(r.degenerate_faces == 0);
  CHECK(r.unused_vertices == 0);
  CHECK(m.volume() > 0.0);
}
}  // namespace

TEST_CASE("object set names parse and format", "[object_sets]") {
  for (const ObjectSet s : all_sets)
    CHECK(afford::parse_object_set(afford::format_object_set(s)) == s);
  CHECK_THROWS_AS(afford::parse_object_set("boxes"), afford::invalid_argument);
  CHECK_THROWS_WITH(afford::parse_object_set(""), Catch::Contains("expected box, round or open"));
}

TEST_CASE("primitives are closed and outward with the expected volume", "[shapes]") {
  namespace sh = afford::shapes;
  const double pi = 3.14159265358979323846;
  struct Case {
    std::string name;
    TriangleMesh mesh;
    double volume;
    double tolerance;  // relative
  };
  const std::vector<Case> cases{
      {"box", sh::box({0.05, 0.03, 0.02}), 0.05 * 0.03 * 0.02, 1e-12},
      {"rounded_box", sh::rounded_box({0.06, 0.06, 0.06}, 0.01),
       // cube minus the edge and corner material a radius-r rounding removes
       std::pow(0.06, 3) - (12 * 0.04 * (1 - pi / 4) + 8 * (1 - pi / 6) * 0.01) * 0.01 * 0.01,
       0.01},
      {"chamfered_box", sh::chamfered_box({0.08, 0.06, 0.04}, 0.008),
       // box minus 4 edge prisms c²/2 × 2(h − c) per axis and 8 corners of 5c³/6
       0.08 * 0.06 * 0.04 - 4 * 0.008 * 0.008 * (0.032 + 0.022 + 0.012) -
           8 * 5.0 / 6.0 * std::pow(0.008, 3),
       1e-9},
      {"sphere", sh::sphere(0.05), 4.0 / 3.0 * pi * std::pow(0.05, 3), 0.02},
      {"ellipsoid", sh::ellipsoid({0.03, 0.02, 0.01}), 4.0 / 3.0 * pi * 0.03 * 0.02 * 0.01, 0.02},
      {"cylinder", sh::cylinder(0.03, 0.1), pi * 0.03 * 0.03 * 0.1, 0.01},
      {"frustum", sh::frustum(0.04, 0.02, 0.1), pi * 0.1 / 3 * (0.0016 + 0.0008 + 0.0004), 0.01},
      {"open_box", sh::open_box({0.1, 0.08, 0.06}, 0.005), 0.1 * 0.08 * 0.06 - 0.09 * 0.07 * 0.055,
       1e-9},
      {"cup", sh::revolve(sh::container_profile({{0.03, 0.0}, {0.03, 0.1}}, 0.004), 64),
       pi * (0.03 * 0.03 * 0.1 - 0.026 * 0.026 * 0.096), 0.01},
  };
  for (const auto& c : cases) {
    require_closed_outward(c.mesh, c.name);
    INFO(c.name);
    CHECK(c.mesh.volume() == Approx(c.volume).epsilon(c.tolerance));
  }
  CHECK_THROWS_AS(sh::rounded_box({0.02, 0.02, 0.02}, 0.02), afford::invalid_argument);
  CHECK_THROWS_AS(sh::chamfered_box({0.02, 0.02, 0.02}, 0.011), afford::invalid_argument);
  CHECK_THROWS_AS(sh::chamfered_box({0.02, 0.02, 0.02}, 0.0), afford::invalid_argument);
  CHECK_THROWS_AS(sh::revolve({{0.01, 0}, {0.02, 0}, {0, 0.1}}), afford::invalid_argument);
  CHECK_THROWS_AS(sh::open_box({0.02, 0.02, 0.02}, 0.011), afford::invalid_argument);
}

TEST_CASE("container profile has a wall of the requested thickness", "[shapes]") {
  namespace sh = afford::shapes;
  const sh::Profile p = sh::container_profile({{0.028, 0.0}, {0.04, 0.09}}, 0.003);
  const auto w = sh::wall_radii_at(p, 0.045);
  // The wall is tilted, so the horizontal thickness is wall / cos(tilt).
  const double tilt = std::atan2(0.012, 0.09);
  CHECK(w.outer - w.inner == Approx(0.003 / std::cos(tilt)).epsilon(0.02));
  CHECK(p.front().x() == 0.0);
  CHECK(p.back().x() == 0.0);
  CHECK(p.back().y() == Approx(0.003));  // inner bottom one wall above the outer bottom
}

TEST_CASE("object sets are well-formed", "[object_sets]") {
  for (const ObjectSet set : all_sets) {
    const auto objects = afford::make_object_set(set);
    INFO(afford::format_object_set(set));
    REQUIRE(objects.size() >= 12);
    std::set<std::string> names;
    std::map<std::string, std::set<int>> folds_of_category;
    std::array<int, 2> fold_size{0, 0};
    for (std::size_t i = 0; i < objects.size(); ++i) {
      const afford::Object& o = objects[i];
      INFO(o.info.name);
      CHECK(o.info.id == static_cast<int>(i));
      CHECK(o.info.set == set);
      CHECK(names.insert(o.info.name).second);
      REQUIRE((o.info.fold == 0 || o.info.fold == 1));
      ++fold_size[static_cast<std::size_t>(o.info.fold)];
      folds_of_category[o.info.category].insert(o.info.fold);
      require_closed_outward(o.mesh, o.info.name);
      // Hand-sized: every extent between 1.5 cm and 25 cm.
      CHECK(o.info.size.minCoeff() > 0.015);
      CHECK(o.info.size.maxCoeff() < 0.25);
      CHECK((o.info.size - o.mesh.bounding_box().sizes()).norm() < 1e-12);
      // Centred on the volume centroid.
      CHECK(o.mesh.volume_centroid().norm() < 1e-9);
      // Moderate triangle counts for ODE trimesh collision.
      CHECK(o.mesh.faces.size() >= 100);
      CHECK(o.mesh.faces.size() <= 4500);
      CHECK(o.info.mass_hint > 0.005);
      CHECK(o.info.mass_hint < 2.0);
    }
    CHECK(std::abs(fold_size[0] - fold_size[1]) <= 1);
    for (const auto& [category, folds] : folds_of_category) {
      INFO(category);
      CHECK(folds.size() == 2);  // every category is in both folds
    }
  }
}

TEST_CASE("object sets have the expected categories and dimensions", "[object_sets]") {
  const auto count = [](ObjectSet s, const std::string& cat) {
    int n = 0;
    for (const auto& o : afford::make_object_set(s)) n += o.info.category == cat ? 1 : 0;
    return n;
  };
  for (const char* c :
       {"cube", "carton", "flat_box", "tall_box", "rounded_box", "chamfered_box", "slim_box"}) {
    CHECK(count(ObjectSet::box, c) >= 2);
  }
  for (const char* c :
       {"can", "cylinder", "sphere", "ellipsoid", "bottle", "frustum", "thin_rod", "disc"}) {
    CHECK(count(ObjectSet::round, c) >= 2);
  }
  for (const char* c : {"cup", "mug", "bowl", "pitcher", "pot", "open_box", "plate", "tray"}) {
    CHECK(count(ObjectSet::open, c) >= 2);
  }
  // Cubes stay cubes under jitter and span 4–8 cm.
  for (const auto& o : afford::make_object_set(ObjectSet::box, 7)) {
    if (o.info.category != "cube") continue;
    CHECK(o.info.size.x() == Approx(o.info.size.y()));
    CHECK(o.info.size.x() == Approx(o.info.size.z()));
    CHECK(o.info.size.x() > 0.037);
    CHECK(o.info.size.x() < 0.085);
  }
}

namespace {
// Wall thickness of a container of revolution at height fraction f: a ray
// from outside towards the axis enters the outer wall and leaves at the inner
// one; the distance between (horizontal, so the true thickness / cos tilt).
double wall_at(const afford::Object& o, double f, double azimuth) {
  const afford::TriangleBvh bvh(o.mesh);
  const Eigen::AlignedBox3d box = o.mesh.bounding_box();
  Vector3d pole = Vector3d::Zero();
  double lowest = 1e9;
  for (const auto& v : o.mesh.vertices) {
    if (v.z() < lowest) {
      lowest = v.z();
      pole = v;
    }
  }
  const Vector3d dir(-std::cos(azimuth), -std::sin(azimuth), 0.0);
  const Vector3d from = Vector3d(pole.x(), pole.y(), lowest + f * box.sizes().z()) - 0.5 * dir;
  const auto in = bvh.raycast(from, dir);
  if (!in) return 0.0;
  const auto out = bvh.raycast(from, dir, in->distance + 1e-7);
  return out ? out->distance - in->distance : 0.0;
}
}  // namespace

TEST_CASE("object sets span the shapes and sizes of real household objects", "[object_sets]") {
  const auto box_set = afford::make_object_set(ObjectSet::box);
  const auto round_set = afford::make_object_set(ObjectSet::round);
  const auto open_set = afford::make_object_set(ObjectSet::open);
  // Box: flat boxes up to the Top template's 14 cm opening, tall ones, a
  // cracker-box carton; chamfered boxes have their corners cut.
  double widest = 0.0, tallest = 0.0;
  for (const auto& o : box_set) {
    widest = std::max(widest, std::max(o.info.size.x(), o.info.size.y()));
    tallest = std::max(tallest, o.info.size.z());
    if (o.info.category != "chamfered_box") continue;
    const Eigen::AlignedBox3d b = o.mesh.bounding_box();
    double nearest = 1.0;
    for (const auto& v : o.mesh.vertices) nearest = std::min(nearest, (v - b.max()).norm());
    CHECK(nearest > 0.004);  // the (+,+,+) corner is bevelled away
  }
  CHECK(widest > 0.13);
  CHECK(widest < 0.17);
  CHECK(tallest > 0.18);
  // Round: bottles have a neck well under half the body's radius.
  int bottles = 0;
  for (const auto& o : round_set) {
    if (o.info.category != "bottle") continue;
    ++bottles;
    const Eigen::AlignedBox3d b = o.mesh.bounding_box();
    double body = 0.0, neck = 0.0;
    for (const auto& v : o.mesh.vertices) {
      const double r = std::hypot(v.x(), v.y());
      body = std::max(body, r);
      if (v.z() > b.max().z() - 0.15 * b.sizes().z() && v.z() < b.max().z() - 0.02)
        neck = std::max(neck, r);
    }
    INFO(o.info.name);
    CHECK(neck < 0.55 * body);
  }
  CHECK(bottles >= 3);
  // Open: thin (2–3 mm) and thick (≥ 6 mm) walls, shallow plates and trays.
  double thinnest = 1.0, thickest = 0.0;
  int shallow = 0;
  for (const auto& o : open_set) {
    INFO(o.info.name);
    const double w = o.info.size.x(), h = o.info.size.z();
    if (h < 0.25 * std::min(w, o.info.size.y())) ++shallow;
    if (o.info.category == "tray" || o.info.category == "open_box") continue;
    const double t = wall_at(o, 0.6, 2.0);  // away from handles (+x) and spouts (π)
    CHECK(t > 0.0015);
    CHECK(t < 0.02);
    thinnest = std::min(thinnest, t);
    thickest = std::max(thickest, t);
  }
  CHECK(thinnest < 0.0026);
  CHECK(thickest > 0.006);
  CHECK(shallow >= 4);  // two plates, two trays
}

TEST_CASE("open objects are hollow: a vertical ray through the opening hits the inner bottom",
          "[object_sets]") {
  for (const auto& o : afford::make_object_set(ObjectSet::open)) {
    INFO(o.info.name);
    const afford::TriangleBvh bvh(o.mesh);
    const Eigen::AlignedBox3d box = o.mesh.bounding_box();
    // Straight down the axis: above the outer bottom's centre (the bottom pole, the first of
    // the lowest vertices; the centroid shift moves the axis off the origin for handled objects).
    Vector3d pole = Vector3d::Zero();
    double lowest = 1e9;
    for (const auto& v : o.mesh.vertices) {
      if (v.z() < lowest) {
        lowest = v.z();
        pole = v;
      }
    }
    const Vector3d axis_point(pole.x(), pole.y(), box.max().z() + 0.05);
    const auto hit = bvh.raycast(axis_point, -Vector3d::UnitZ());
    REQUIRE(hit);
    const double depth = hit->distance - 0.05;
    // The inner bottom lies near the outer bottom: the cavity is deep.
    CHECK(depth > 0.5 * box.sizes().z());
    CHECK(hit->normal.z() > 0.9);  // the inner bottom faces up
  }
}

TEST_CASE("handles do not poke into the cavity", "[object_sets]") {
  // From the axis inside the cavity, horizontal rays in every direction hit the
  // inner wall at the same distance (the wall is a surface of revolution); a
  // handle whose end came through the wall would give a shorter hit.
  for (const auto& o : afford::make_object_set(ObjectSet::open)) {
    if (o.info.category == "open_box" || o.info.category == "tray") continue;
    INFO(o.info.name);
    const afford::TriangleBvh bvh(o.mesh);
    Vector3d pole = Vector3d::Zero();
    double lowest = 1e9;
    for (const auto& v : o.mesh.vertices) {
      if (v.z() < lowest) {
        lowest = v.z();
        pole = v;
      }
    }
    const double height = o.mesh.bounding_box().sizes().z();
    for (const double f : {0.2, 0.35, 0.5, 0.65}) {
      const Vector3d c(pole.x(), pole.y(), lowest + f * height);
      double lo = 1e9, hi = 0.0;
      for (int k = 0; k < 64; ++k) {
        const double a = 2 * 3.14159265358979 * (k + 0.5) / 64;
        const auto hit = bvh.raycast(c, Vector3d(std::cos(a), std::sin(a), 0.0));
        REQUIRE(hit);
        lo = std::min(lo, hit->distance);
        hi = std::max(hi, hit->distance);
      }
      CHECK(hi - lo < 0.0008);
    }
  }
}

TEST_CASE("appended objects keep every earlier object's name and fold", "[object_sets]") {
  // The sets as first published (id order, "name,fold"); new objects go after them.
  const std::map<ObjectSet, std::string> earlier{
      {ObjectSet::box,
       "cube_0,0 cube_1,1 cube_2,0 carton_0,1 carton_1,0 flat_box_0,0 flat_box_1,1 tall_box_0,1 "
       "tall_box_1,0 rounded_box_0,1 rounded_box_1,0 rounded_box_2,1 rounded_box_3,0 "
       "flat_box_2,0 carton_2,1 chamfered_box_0,1 chamfered_box_1,0 "},
      {ObjectSet::round,
       "can_0,0 can_1,1 cylinder_0,1 cylinder_1,0 sphere_0,1 sphere_1,0 ellipsoid_0,0 "
       "ellipsoid_1,1 bottle_0,0 bottle_1,1 bottle_2,0 frustum_0,0 frustum_1,1 can_2,0 "
       "sphere_2,1 bottle_3,1 "},
      {ObjectSet::open,
       "cup_0,0 cup_1,1 cup_2,0 mug_0,1 mug_1,0 bowl_0,1 bowl_1,0 pitcher_0,0 pitcher_1,1 "
       "pot_0,0 pot_1,1 open_box_0,0 open_box_1,1 bowl_2,1 plate_0,0 plate_1,1 tray_0,0 "
       "tray_1,1 "}};
  for (const auto& [set, expected] : earlier) {
    const auto objects = afford::make_object_set(set);
    std::string got;
    for (const auto& o : objects) {
      got += o.info.name + "," + std::to_string(o.info.fold) + " ";
      if (got.size() >= expected.size()) break;
    }
    INFO(afford::format_object_set(set));
    CHECK(got == expected);
  }
}

TEST_CASE("object sets are deterministic and seeded", "[object_sets]") {
  for (const ObjectSet set : all_sets) {
    const auto a = afford::make_object_set(set, 3);
    const auto b = afford::make_object_set(set, 3);
    const auto c = afford::make_object_set(set, 4);
    REQUIRE(a.size() == b.size());
    bool any_different = false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(a[i].info.name == b[i].info.name);
      CHECK(a[i].info.fold == c[i].info.fold);  // folds do not depend on the seed
      REQUIRE(a[i].mesh.vertices.size() == b[i].mesh.vertices.size());
      for (std::size_t v = 0; v < a[i].mesh.vertices.size(); ++v) {
        REQUIRE(a[i].mesh.vertices[v] == b[i].mesh.vertices[v]);
      }
      if ((a[i].info.size - c[i].info.size).norm() > 1e-6) any_different = true;
    }
    CHECK(any_different);
  }
  const afford::Object mug = afford::find_object(ObjectSet::open, "mug_1");
  CHECK(mug.info.category == "mug");
  CHECK(afford::find_object(ObjectSet::open, std::to_string(mug.info.id)).info.name == "mug_1");
  CHECK_THROWS_AS(afford::find_object(ObjectSet::open, "99"), afford::invalid_argument);
}

TEST_CASE("BVH ray casts agree with brute force", "[bvh]") {
  afford::RandomStream rng(42);
  std::vector<TriangleMesh> meshes;
  for (const ObjectSet set : all_sets) {
    const auto objects = afford::make_object_set(set);
    meshes.push_back(objects[0].mesh);
    meshes.push_back(objects[objects.size() / 2].mesh);
    meshes.push_back(objects.back().mesh);
  }
  int hits = 0, rays = 0;
  for (const auto& mesh : meshes) {
    for (const std::size_t leaf : {std::size_t{1}, std::size_t{4}, std::size_t{16}}) {
      const afford::TriangleBvh bvh(mesh, leaf);
      CHECK(bvh.triangle_count() == mesh.faces.size());
      CHECK(bvh.bounds().isApprox(mesh.bounding_box()));
      CHECK(bvh.depth() < 60);
      for (int r = 0; r < 300; ++r) {
        // Rays from a sphere around the object towards a random point near it, plus some
        // from inside (containers' cavities, the solid's interior).
        Vector3d o(rng.normal(), rng.normal(), rng.normal());
        o = o.normalized() * (r % 5 == 0 ? 0.01 : 0.3);
        const Vector3d target(rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06),
                              rng.uniform(-0.06, 0.06));
        const Vector3d d = target - o;
        const auto a = bvh.raycast(o, d);
        const auto b = afford::raycast_brute_force(mesh, o, d);
        ++rays;
        REQUIRE(a.has_value() == b.has_value());
        if (!a) continue;
        ++hits;
        CHECK(a->distance == Approx(b->distance).margin(1e-12));
        CHECK(a->normal.dot(b->normal) > 1.0 - 1e-9);
        // The hit point lies on the reported face.
        const auto& f = mesh.faces[a->face];
        const Vector3d p = o + a->distance * d.normalized();
        CHECK(std::abs((p - mesh.vertices[f[0]]).dot(mesh.face_normal(a->face))) < 1e-9);
      }
    }
  }
  CHECK(hits > rays / 4);
  CHECK(hits < rays);
}

TEST_CASE("BVH: axis-aligned rays, t range and misses", "[bvh]") {
  const TriangleMesh cube = afford::shapes::box({0.1, 0.1, 0.1});
  const afford::TriangleBvh bvh(cube);
  // Along an axis (direction components exactly zero) onto a face.
  auto hit = bvh.raycast({0, 0, 1}, {0, 0, -1});
  REQUIRE(hit);
  CHECK(hit->distance == Approx(0.95));
  CHECK(hit->normal.isApprox(Vector3d::UnitZ()));
  // Direction need not be unit.
  hit = bvh.raycast({1, 0.01, 0.02}, {-5, 0, 0});
  REQUIRE(hit);
  CHECK(hit->distance == Approx(0.95));
  CHECK(hit->normal.isApprox(Vector3d::UnitX()));
  // From inside: the far face.
  hit = bvh.raycast({0, 0, 0}, {0, 1, 0});
  REQUIRE(hit);
  CHECK(hit->distance == Approx(0.05));
  // t_max before the face, t_min past the first face.
  CHECK_FALSE(bvh.raycast({0, 0, 1}, {0, 0, -1}, 0.0, 0.9));
  hit = bvh.raycast({0, 0, 1}, {0, 0, -1}, 0.96);
  REQUIRE(hit);
  CHECK(hit->distance == Approx(1.05));
  CHECK(hit->normal.isApprox(-Vector3d::UnitZ()));
  // Misses, zero and NaN directions.
  CHECK_FALSE(bvh.raycast({0, 0, 1}, {0, 0, 1}));
  CHECK_FALSE(bvh.raycast({0.2, 0, 1}, {0, 0, -1}));
  CHECK_FALSE(bvh.raycast({0, 0, 1}, {0, 0, 0}));
  CHECK_FALSE(bvh.raycast({0, 0, 1}, {std::nan(""), 0, -1}));
  CHECK_FALSE(afford::TriangleBvh().raycast({0, 0, 1}, {0, 0, -1}));
  CHECK_THROWS_AS(afford::TriangleBvh(TriangleMesh{}), afford::invalid_argument);
}
