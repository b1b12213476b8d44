// SPDX-License-Identifier: MIT
/// @file
/// The three procedural object sets of the paper's experiments (§5.1, Fig. 14;
/// docs/architecture.md §9.2): box-like, round and open (container) objects, hand-sized,
/// seeded, split into two folds for 2-fold cross-validation (§6).
///
/// The paper's sets come from the KIT database and archive3D; those meshes are
/// not redistributable, so these sets are generated from the primitives in
/// shapes.hpp with the same categories and realistic dimensions. Real scans
/// (KIT, YCB) load through examples/scene/mesh_loader.hpp.
///
/// Usage:
/// @code
///   for (const afford::Object& obj : afford::make_object_set(afford::ObjectSet::open)) {
///     if (obj.info.fold == 0) train_on(obj.mesh);  // the other fold tests
///   }
/// @endcode
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/core/random.hpp"
#include "afford/geometry/shapes.hpp"
#include "afford/geometry/triangle_mesh.hpp"

namespace afford {

/// The paper's three object categories (§5.1).
enum class ObjectSet : std::uint8_t {
  box,    ///< box-like: cubes, cartons, flat and tall boxes, rounded and chamfered boxes
  round,  ///< curved/cylindrical: cans, cylinders, spheres, ellipsoids, bottles, frustums
  open,   ///< open/container: cups, mugs, bowls, pitchers, pots, open boxes, plates, trays
};

/// The CLI/CSV name of a set: "box", "round" or "open".
constexpr std::string_view format_object_set(ObjectSet set) {
  switch (set) {
    case ObjectSet::box:
      return "box";
    case ObjectSet::round:
      return "round";
    case ObjectSet::open:
      return "open";
  }
  return "?";
}

/// Parses "box", "round" or "open". @throws afford::invalid_argument naming the
/// bad name and the valid ones.
inline ObjectSet parse_object_set(std::string_view name) {
  for (const ObjectSet s : {ObjectSet::box, ObjectSet::round, ObjectSet::open}) {
    if (name == format_object_set(s)) return s;
  }
  throw invalid_argument("unknown object set '" + std::string(name) +
                         "' (expected box, round or open)");
}

/// What describes one object of a set. Invariant: id is the object's index in
/// make_object_set()'s result; fold ∈ {0, 1}; size is the mesh's bounding-box
/// extent (metres); mass_hint = volume × a density typical of the category (kg).
struct ObjectInfo {
  std::string name;  ///< unique within the set, e.g. "mug_1"
  ObjectSet set = ObjectSet::box;
  int id = 0;            ///< index within the set
  int fold = 0;          ///< 0 or 1 (2-fold cross-validation, §6)
  std::string category;  ///< e.g. "cube", "bottle", "mug"
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  double mass_hint = 0.0;
};

/// An object: its description and its closed, outward-oriented mesh in the
/// object frame (volume centroid at the origin, containers open towards +z).
struct Object {
  ObjectInfo info;
  TriangleMesh mesh;
};

namespace detail {

/// One entry of a set's recipe: category, density (kg/m³) and the builder,
/// which gets a jitter function j(x) = x·(1 + δ), δ uniform in ±6 %, drawn
/// from (seed, set, id, x).
struct ObjectRecipe {
  std::string_view category;
  double density;
  std::function<TriangleMesh(const std::function<double(double)>&)> build;
};

/// A container (cup, mug, pot ...) of revolution from an outer side profile.
inline TriangleMesh container(const shapes::Profile& outer, double wall, int segments = 40) {
  return shapes::revolve(shapes::container_profile(outer, wall, 0.012), segments, 0.012);
}

/// A vertical D-handle on the +x side of a container revolved from @p profile,
/// attached between heights z_low and z_high, sticking out @p reach beyond the
/// widest outer radius in that range; an elliptic tube of the given semi-axes.
inline TriangleMesh side_handle(const shapes::Profile& profile, double z_low, double z_high,
                                double reach, double half_width, double half_depth) {
  const shapes::WallRadii top = shapes::wall_radii_at(profile, z_high);
  const shapes::WallRadii bottom = shapes::wall_radii_at(profile, z_low);
  const double half_span = (z_high - z_low) / 2;
  const double widest = std::max(top.outer, bottom.outer);
  const double u_bend = std::max(widest + reach - half_span, widest + 0.002);
  const auto path = shapes::loop_handle_path((top.outer + top.inner) / 2,
                                             (bottom.outer + bottom.inner) / 2, u_bend, half_span);
  return shapes::sweep_planar(path, Eigen::Vector3d(0, 0, (z_low + z_high) / 2),
                              Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ(), half_width,
                              half_depth);
}

/// A horizontal loop handle (a pot's ear) at height z on the side given by
/// the azimuth @p phi, spanning ±half_span along the wall.
inline TriangleMesh ear_handle(const shapes::Profile& profile, double z, double phi,
                               double half_span, double reach, double tube) {
  const shapes::WallRadii w = shapes::wall_radii_at(profile, z);
  const double mid = (w.outer + w.inner) / 2;
  const double u_att = std::sqrt(std::max(mid * mid - half_span * half_span, 0.0));
  const auto path = shapes::loop_handle_path(u_att, u_att, w.outer + reach - half_span, half_span);
  const Eigen::Vector3d e_u(std::cos(phi), std::sin(phi), 0);
  const Eigen::Vector3d e_v(-std::sin(phi), std::cos(phi), 0);
  return shapes::sweep_planar(path, Eigen::Vector3d(0, 0, z), e_u, e_v, tube, tube * 0.7);
}

/// A straight stick handle (a saucepan's) leaving the wall at height z along +x.
inline TriangleMesh stick_handle(const shapes::Profile& profile, double z, double length,
                                 double half_width, double half_depth) {
  const shapes::WallRadii w = shapes::wall_radii_at(profile, z);
  std::vector<Eigen::Vector2d> path;
  const double u0 = (w.outer + w.inner) / 2;
  const int n = std::max(2, static_cast<int>(std::ceil(length / 0.01)));
  for (int i = 0; i <= n; ++i) {
    const double u = u0 + (length + w.outer - u0) * i / n;
    path.emplace_back(u, 0.15 * (u - u0));  // rising slightly, as pan handles do
  }
  // The section's in-plane semi-axis is vertical-ish: the handle is flat and wide.
  return shapes::sweep_planar(path, Eigen::Vector3d(0, 0, z), Eigen::Vector3d::UnitX(),
                              Eigen::Vector3d::UnitZ(), half_depth, half_width);
}

/// Pushes the rim region of a container outward around azimuth π (a
/// pitcher's spout): both walls move together, so the wall keeps its thickness.
inline void add_spout(TriangleMesh& mesh, double z_start, double z_rim, double amount) {
  for (auto& p : mesh.vertices) {
    const double r = std::hypot(p.x(), p.y());
    if (r < 1e-9 || p.z() <= z_start) continue;
    const double s = std::pow((p.z() - z_start) / (z_rim - z_start), 2.0);
    const double c = std::max(0.0, -p.x() / r);  // cos of the angle to azimuth π
    const double dr = amount * s * std::pow(c, 6.0);
    p.x() += dr * p.x() / r;
    p.y() += dr * p.y() / r;
    p.z() += 0.25 * dr;  // the spout lifts a little
  }
}

/// A closed solid of revolution (bottle, can) from its outer profile points
/// (r > 0) from bottom to top; the axis points are added.
inline TriangleMesh solid(const shapes::Profile& outer, int segments = 40) {
  if (outer.empty()) throw invalid_argument("solid: empty profile");
  const double z0 = outer.front().y(), z1 = outer.back().y();
  shapes::Profile p{Eigen::Vector2d(0.0, z0)};
  for (const auto& q : outer) p.emplace_back(q.x(), q.y());
  p.emplace_back(0.0, z1);
  return shapes::revolve(p, segments, 0.012);
}

/// A bottle: body radius r, height h; shoulder, neck and cap.
/// The profile: a slightly indented base, a straight body, a cosine shoulder of
/// height 1.2·r, a straight neck and a cap 15 % wider than the neck.
inline TriangleMesh bottle(double r, double h, double neck_r, double neck_h) {
  shapes::Profile p{{r * 0.85, 0.0}, {r * 0.97, 0.002}, {r, 0.008}};
  const double body = h - neck_h - 1.2 * r;
  p.emplace_back(r, body);
  for (int i = 1; i <= 8; ++i) {  // a smooth shoulder from the body to the neck
    const double t = i / 8.0;
    const double s = 0.5 - 0.5 * std::cos(3.14159265358979323846 * t);
    p.emplace_back(r + (neck_r - r) * s, body + 1.2 * r * t);
  }
  p.emplace_back(neck_r, h - 0.018);
  p.emplace_back(neck_r * 1.15, h - 0.018);  // cap
  p.emplace_back(neck_r * 1.15, h - 0.001);
  p.emplace_back(neck_r * 1.10, h);
  return solid(p);
}

/// A disc (a jar lid, a polish tin): radius r, height h, its rims rounded
/// over @p rim of height to @p inset_factor · r at the bottom and the top.
inline TriangleMesh disc(double r, double h, double inset_factor, double rim) {
  return solid({{r * inset_factor, 0}, {r, rim}, {r, h - rim}, {r * inset_factor, h}});
}

/// The recipes of the box set, in order (id = index).
inline std::vector<ObjectRecipe> box_recipes() {
  using V3 = Eigen::Vector3d;
  using J = const std::function<double(double)>&;
  std::vector<ObjectRecipe> r;
  // Box-like (KIT's packages): cubes of 4, 6 and 8 cm; cartons like a juice or
  // a milk pack and a cracker box (16 × 5.5 × 22 cm); flat boxes like a tea
  // box or a phone box, up to 14 cm across (the Top template's opening);
  // tall boxes like a toothpaste or spaghetti box; rounded boxes like a soap
  // bar or a rounded cube (edge radii 6–12 mm); chamfered boxes (bevelled
  // edges, like a tin or a jewellery box); slim boxes like a cassette case or a
  // chocolate box (17–18 mm thick). Densities are those of filled packages.
  r = {
      {"cube", 250, [](J j) { return shapes::box(V3::Constant(j(0.04))); }},
      {"cube", 250, [](J j) { return shapes::box(V3::Constant(j(0.06))); }},
      {"cube", 250, [](J j) { return shapes::box(V3::Constant(j(0.08))); }},
      {"carton", 400, [](J j) { return shapes::box(V3(j(0.065), j(0.042), j(0.105))); }},
      {"carton", 400, [](J j) { return shapes::box(V3(j(0.07), j(0.07), j(0.14))); }},
      {"flat_box", 300, [](J j) { return shapes::box(V3(j(0.12), j(0.08), j(0.025))); }},
      {"flat_box", 300, [](J j) { return shapes::box(V3(j(0.10), j(0.10), j(0.03))); }},
      {"tall_box", 300, [](J j) { return shapes::box(V3(j(0.05), j(0.05), j(0.18))); }},
      {"tall_box", 300, [](J j) { return shapes::box(V3(j(0.06), j(0.035), j(0.16))); }},
      {"rounded_box", 500,
       [](J j) { return shapes::rounded_box(V3(j(0.09), j(0.06), j(0.03)), 0.01); }},
      {"rounded_box", 500, [](J j) { return shapes::rounded_box(V3::Constant(j(0.06)), 0.008); }},
      {"rounded_box", 500,
       [](J j) { return shapes::rounded_box(V3(j(0.10), j(0.065), j(0.045)), 0.006); }},
      {"rounded_box", 500,
       [](J j) { return shapes::rounded_box(V3(j(0.045), j(0.045), j(0.12)), 0.012); }},
      {"flat_box", 300, [](J j) { return shapes::box(V3(j(0.14), j(0.06), j(0.02))); }},
      {"carton", 300, [](J j) { return shapes::box(V3(j(0.16), j(0.055), j(0.22))); }},
      {"chamfered_box", 400,
       [](J j) { return shapes::chamfered_box(V3(j(0.08), j(0.08), j(0.05)), 0.008); }},
      {"chamfered_box", 400,
       [](J j) { return shapes::chamfered_box(V3(j(0.11), j(0.045), j(0.035)), 0.005); }},
      // Appended (a new category keeps every earlier object's name and fold): slim
      // boxes, a cassette case and a chocolate box, thinner than any box above.
      {"slim_box", 350, [](J j) { return shapes::box(V3(j(0.11), j(0.07), j(0.017))); }},
      {"slim_box", 350, [](J j) { return shapes::box(V3(j(0.155), j(0.08), j(0.018))); }},
  };
  return r;
}

/// The recipes of the round set, in order (id = index).
inline std::vector<ObjectRecipe> round_recipes() {
  using V3 = Eigen::Vector3d;
  using J = const std::function<double(double)>&;
  std::vector<ObjectRecipe> r;
  // Round (curved/cylindrical): a soda can, a food can and a flat tuna can
  // with bevelled rims, a rod and a squat cylinder, balls of 4.4, 7 and
  // 10 cm, an egg-like and a flat ellipsoid, four bottles (body, smooth
  // shoulder, neck, cap; one a slim wine bottle) and frustums standing on the
  // wide and on the narrow end; thin rods like a marker and a candle (18 and
  // 22 mm across) and discs like a jar lid and a polish tin (16 and 20 mm
  // high). All are closed solids.
  r = {
      {"can", 900,
       [](J j) {
         const double rr = j(0.033), h = j(0.122);
         return solid({{rr * 0.8, 0}, {rr, 0.006}, {rr, h - 0.008}, {rr * 0.85, h}});
       }},
      {"can", 900,
       [](J j) {
         const double rr = j(0.042), h = j(0.11);
         return solid({{rr * 0.9, 0}, {rr, 0.004}, {rr, h - 0.004}, {rr * 0.92, h}});
       }},
      {"cylinder", 700, [](J j) { return shapes::cylinder(j(0.02), j(0.15)); }},
      {"cylinder", 700, [](J j) { return shapes::cylinder(j(0.035), j(0.07)); }},
      {"sphere", 400, [](J j) { return shapes::sphere(j(0.035)); }},
      {"sphere", 400, [](J j) { return shapes::sphere(j(0.05)); }},
      {"ellipsoid", 500, [](J j) { return shapes::ellipsoid(V3(j(0.025), j(0.025), j(0.035))); }},
      {"ellipsoid", 500, [](J j) { return shapes::ellipsoid(V3(j(0.045), j(0.032), j(0.025))); }},
      {"bottle", 600, [](J j) { return bottle(j(0.033), j(0.20), 0.013, 0.035); }},
      {"bottle", 600, [](J j) { return bottle(j(0.025), j(0.15), 0.011, 0.03); }},
      {"bottle", 600, [](J j) { return bottle(j(0.038), j(0.22), 0.015, 0.05); }},
      {"frustum", 600, [](J j) { return shapes::frustum(j(0.04), j(0.025), j(0.10)); }},
      {"frustum", 600, [](J j) { return shapes::frustum(j(0.024), j(0.04), j(0.08)); }},
      {"can", 900,
       [](J j) {
         const double rr = j(0.043), h = j(0.04);
         return solid({{rr * 0.93, 0}, {rr, 0.003}, {rr, h - 0.003}, {rr * 0.93, h}});
       }},
      {"sphere", 400, [](J j) { return shapes::sphere(j(0.022)); }},
      {"bottle", 700, [](J j) { return bottle(j(0.037), j(0.23), 0.0125, 0.08); }},
      // Appended (new categories keep every earlier object's name and fold): round
      // objects thinner than any above, rods like a marker and a candle, discs
      // like a jar lid and a polish tin with rounded rims.
      {"thin_rod", 700, [](J j) { return shapes::cylinder(j(0.009), j(0.13)); }},
      {"thin_rod", 700, [](J j) { return shapes::cylinder(j(0.011), j(0.16)); }},
      {"disc", 500, [](J j) { return disc(j(0.04), j(0.016), 0.95, 0.002); }},
      {"disc", 500, [](J j) { return disc(j(0.036), j(0.02), 0.94, 0.003); }},
  };
  return r;
}

/// The open set's cups, mugs and the first two bowls, in order.
inline std::vector<ObjectRecipe> open_vessel_recipes() {
  using shapes::Profile;
  using J = const std::function<double(double)>&;
  return {
      {"cup", 1000,
       [](J j) {
         return container({{j(0.028), 0}, {j(0.04), j(0.09)}}, 0.002);
       }},
      {"cup", 1000,
       [](J j) {
         return container({{j(0.033), 0}, {j(0.036), j(0.10)}}, 0.0025);
       }},
      {"cup", 1000,
       [](J j) {
         return container({{j(0.025), 0}, {j(0.031), j(0.06)}}, 0.004);
       }},
      {"mug", 1000,
       [](J j) {
         const Profile outer{{j(0.036), 0}, {j(0.04), 0.003}, {j(0.042), j(0.095)}};
         const Profile p = shapes::container_profile(outer, 0.007, 0.012);
         const double h = outer.back().y();
         TriangleMesh m = shapes::revolve(p, 40, 0.012);
         m.append(side_handle(p, 0.22 * h, 0.8 * h, 0.03, 0.006, 0.005));
         return m;
       }},
      {"mug", 1000,
       [](J j) {
         const Profile outer{{j(0.03), 0}, {j(0.035), 0.003}, {j(0.04), j(0.085)}};
         const Profile p = shapes::container_profile(outer, 0.004, 0.012);
         const double h = outer.back().y();
         TriangleMesh m = shapes::revolve(p, 40, 0.012);
         m.append(side_handle(p, 0.3 * h, 0.85 * h, 0.028, 0.005, 0.006));
         return m;
       }},
      {"bowl", 1000,
       [](J j) {
         const double rr = j(0.07), h = j(0.05);
         Profile outer;
         for (int i = 0; i <= 10; ++i) {
           const double th = 0.45 + (1.5707963267948966 - 0.45) * i / 10.0;
           outer.emplace_back(rr * std::sin(th), h * (1.0 - std::cos(th)));
         }
         const double z0 = outer.front().y();
         for (auto& q : outer) q.y() -= z0;
         return container(outer, 0.004);
       }},
      {"bowl", 1000,
       [](J j) {
         const double rr = j(0.055), h = j(0.045);
         Profile outer;
         for (int i = 0; i <= 10; ++i) {
           const double th = 0.6 + (1.5707963267948966 - 0.6) * i / 10.0;
           outer.emplace_back(rr * std::sin(th), h * (1.0 - std::cos(th)));
         }
         const double z0 = outer.front().y();
         for (auto& q : outer) q.y() -= z0;
         return container(outer, 0.005);
       }},
  };
}

/// The rest of the open set, in order: pitchers, pots, open boxes, a bowl, plates and trays.
inline std::vector<ObjectRecipe> open_other_recipes() {
  using shapes::Profile;
  using V3 = Eigen::Vector3d;
  using J = const std::function<double(double)>&;
  return {
      {"pitcher", 1000,
       [](J j) {
         const double rr = j(0.05), h = j(0.16);
         const Profile outer{{rr * 0.9, 0}, {rr, 0.01}, {rr * 1.02, h * 0.5}, {rr * 0.85, h}};
         const Profile p = shapes::container_profile(outer, 0.004, 0.012);
         TriangleMesh m = shapes::revolve(p, 40, 0.012);
         add_spout(m, 0.7 * h, h, 0.025);
         m.append(side_handle(p, 0.3 * h, 0.85 * h, 0.035, 0.007, 0.006));
         return m;
       }},
      {"pitcher", 1000,
       [](J j) {
         const double rr = j(0.042), h = j(0.13);
         const Profile outer{{rr, 0}, {rr, h * 0.7}, {rr * 0.9, h}};
         const Profile p = shapes::container_profile(outer, 0.004, 0.012);
         TriangleMesh m = shapes::revolve(p, 40, 0.012);
         add_spout(m, 0.7 * h, h, 0.02);
         m.append(side_handle(p, 0.35 * h, 0.85 * h, 0.03, 0.006, 0.005));
         return m;
       }},
      {"pot", 1000,
       [](J j) {
         const double rr = j(0.075), h = j(0.09);
         const Profile outer{{rr - 0.004, 0}, {rr, 0.004}, {rr, h}};
         const Profile p = shapes::container_profile(outer, 0.004, 0.012);
         TriangleMesh m = shapes::revolve(p, 40, 0.014);
         m.append(ear_handle(p, 0.85 * h, 0.0, 0.022, 0.025, 0.005));
         m.append(ear_handle(p, 0.85 * h, 3.14159265358979323846, 0.022, 0.025, 0.005));
         return m;
       }},
      {"pot", 1000,
       [](J j) {
         const double rr = j(0.06), h = j(0.07);
         const Profile outer{{rr - 0.003, 0}, {rr, 0.003}, {rr, h}};
         const Profile p = shapes::container_profile(outer, 0.004, 0.012);
         TriangleMesh m = shapes::revolve(p, 40, 0.014);
         m.append(stick_handle(p, 0.8 * h, 0.11, 0.012, 0.005));
         return m;
       }},
      {"open_box", 500, [](J j) { return shapes::open_box(V3(j(0.10), j(0.08), j(0.06)), 0.004); }},
      {"open_box", 500, [](J j) { return shapes::open_box(V3(j(0.07), j(0.07), j(0.05)), 0.005); }},
      {"bowl", 1000,
       [](J j) {  // shallow: a soup plate / serving dish
         const double rr = j(0.065), h = j(0.03);
         return container({{0.5 * rr, 0}, {0.8 * rr, 0.4 * h}, {0.95 * rr, 0.8 * h}, {rr, h}},
                          0.004);
       }},
      {"plate", 1000,
       [](J j) {
         const double rr = j(0.1), h = j(0.022);
         return container({{0.55 * rr, 0}, {0.62 * rr, 0.25 * h}, {0.75 * rr, 0.6 * h}, {rr, h}},
                          0.004);
       }},
      {"plate", 1000,
       [](J j) {
         const double rr = j(0.075), h = j(0.018);
         return container({{0.55 * rr, 0}, {0.65 * rr, 0.3 * h}, {0.8 * rr, 0.7 * h}, {rr, h}},
                          0.003);
       }},
      {"tray", 700, [](J j) { return shapes::open_box(V3(j(0.18), j(0.12), j(0.025)), 0.003); }},
      {"tray", 700, [](J j) { return shapes::open_box(V3(j(0.15), j(0.11), j(0.03)), 0.003); }},
  };
}

/// The recipes of the open set, in order (id = index).
inline std::vector<ObjectRecipe> open_recipes() {
  // Open (containers), with walls of 2–7 mm: a paper cup (2 mm), a tumbler
  // (2.5 mm) and an espresso cup; two mugs with D handles (one thick-walled,
  // 7 mm, like a diner mug); a wide, a deep and a shallow bowl; two
  // pitchers with spout and handle; a cooking pot with two ears and a
  // saucepan with a stick handle; two open boxes; a dinner and a dessert
  // plate (shallow, 3–4 mm, 15–20 cm across); two small trays (shallow
  // open boxes, 3 mm walls, 12 cm wide or less, within the Top opening). Handles are separate closed shells whose ends sit
  // inside the wall. Densities are those of ceramic/plastic shells.
  std::vector<ObjectRecipe> r = open_vessel_recipes();
  const std::vector<ObjectRecipe> rest = open_other_recipes();
  r.insert(r.end(), rest.begin(), rest.end());
  return r;
}

/// The recipes of a set, in order (id = index).
inline std::vector<ObjectRecipe> recipes(ObjectSet set) {
  switch (set) {
    case ObjectSet::box:
      return box_recipes();
    case ObjectSet::round:
      return round_recipes();
    case ObjectSet::open:
      return open_recipes();
  }
  return {};
}

}  // namespace detail

/// Builds one of the three object sets (§5.1).
///
/// Each set has at least 12 objects in a fixed order (id = index), named
/// "<category>_<k>". Dimensions are jittered by up to ±6 % from a stream
/// derived from (@p seed, set, id), so a seed always gives the same meshes.
/// Folds: objects are grouped by category and numbered in that order; even
/// positions go to fold 0 and odd to fold 1, so both folds hold every
/// category that has two or more objects, and the folds differ in size by at
/// most one.
/// Each mesh is closed and outward-oriented, centred on its volume centroid,
/// with a few hundred to a few thousand triangles (ODE trimesh collision is
/// the consumer).
/// Thread-safe (no shared state).
inline std::vector<Object> make_object_set(ObjectSet set, std::uint64_t seed = 1) {
  const std::vector<detail::ObjectRecipe> recipe = detail::recipes(set);
  std::vector<Object> objects(recipe.size());
  std::vector<std::string_view> categories;
  for (const auto& r : recipe) {
    if (std::find(categories.begin(), categories.end(), r.category) == categories.end()) {
      categories.push_back(r.category);
    }
  }
  int position = 0;
  for (const std::string_view cat : categories) {
    int k = 0;
    for (std::size_t i = 0; i < recipe.size(); ++i) {
      if (recipe[i].category != cat) continue;
      // The jitter of a dimension depends on its nominal value, not on call order (argument
      // evaluation order is unspecified), and equal dimensions (a cube's) stay equal.
      const auto jitter = [seed, set, i](double x) {
        RandomStream rng(seed,
                         {static_cast<std::uint64_t>(set), i, std::bit_cast<std::uint64_t>(x)});
        return x * (1.0 + rng.uniform(-0.06, 0.06));
      };
      Object& obj = objects[i];
      obj.mesh = recipe[i].build(jitter);
      shapes::center_on_centroid(obj.mesh);
      obj.info.name = std::string(cat) + "_" + std::to_string(k++);
      obj.info.set = set;
      obj.info.id = static_cast<int>(i);
      obj.info.fold = position++ % 2;
      obj.info.category = std::string(cat);
      obj.info.size = obj.mesh.bounding_box().sizes();
      obj.info.mass_hint = recipe[i].density * obj.mesh.volume();
    }
  }
  return objects;
}

/// The object of @p set with the given id or name ("3" or "mug_1").
/// @throws afford::invalid_argument when there is none.
inline Object find_object(ObjectSet set, std::string_view id_or_name, std::uint64_t seed = 1) {
  std::vector<Object> objects = make_object_set(set, seed);
  for (auto& o : objects) {
    if (o.info.name == id_or_name || std::to_string(o.info.id) == id_or_name) return std::move(o);
  }
  throw invalid_argument("object set '" + std::string(format_object_set(set)) +
                         "' has no object '" + std::string(id_or_name) + "' (ids 0.." +
                         std::to_string(objects.size() - 1) + ")");
}

}  // namespace afford
