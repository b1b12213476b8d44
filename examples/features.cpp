// SPDX-License-Identifier: MIT
// features: extract 3D surflings from a mesh or a point cloud and write the
// Fig. 17-style feature PLY (discs sized by extent, boundary surflings blue
// with their boundary direction in red, normals as dark lines).
//
//   features MESH_OR_CLOUD --sigma N --out FEATURES.ply [options]
//
// MESH_OR_CLOUD is a point-cloud PLY (no faces), a mesh file (OBJ, STL, PLY
// with faces, OFF; loaded with examples/scene/mesh_loader.hpp), or an
// object of the procedural sets written SET:NAME (e.g. open:mug_0, box:cube_0).
// A mesh is seen by the four simulated depth cameras of Fig. 16 (default) or
// sampled uniformly (--sample N).
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "afford/core/random.hpp"
#include "afford/geometry/io.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/geometry/ply_reader.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/perception/features_csv.hpp"
#include "afford/perception/relations.hpp"
#include "afford/perception/surflings.hpp"
#include "afford/perception/visualise.hpp"
#include "cli/args.hpp"
#include "scene/depth_camera.hpp"
#include "scene/mesh_loader.hpp"

static_assert(afford::FeatureRelation<afford::U1> && afford::FeatureRelation<afford::U2Boundary>,
              "the relation types must model FeatureRelation");

namespace {

constexpr const char* help_text =
    R"(usage: features MESH_OR_CLOUD --sigma N --out FEATURES.ply [options]

Extracts 3D surflings (paper §3.1, §5.3) and writes their glyphs as PLY.
MESH_OR_CLOUD: a point-cloud PLY, a mesh (OBJ/STL/PLY/OFF), or SET:NAME of
the procedural object sets (box, round, open; e.g. open:mug_0).

options:
  --sigma N        sub-features per surfling (default 5)
  --out F.ply      feature PLY (required)
  --csv F.csv      also the surfling CSV (x,y,z,nx,ny,nz,ax,ay,az,boundary,bx,by,bz,size)
  --cloud-out F    also the cloud that was used, as PLY
  --with-cloud     put the sub-features (grey; boundary ones blue) into the feature PLY
  --sample N       sample N points on the mesh instead of simulating the cameras
  --noise SD       depth / position noise in metres (default 0.001)
  --scale S        mesh unit scale, e.g. 0.001 for millimetres (default 1)
  --voxel M        voxel size, metres (default 0.005)
  --seed S         random seed (default 1)
  --threads N      worker threads, 0 = all cores (default 0)
  --help           this text

example:
  features open:mug_0 --sigma 5 --out mug_s5.ply --with-cloud
)";

bool ply_has_faces(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  for (int k = 0; k < 200 && std::getline(in, line); ++k) {
    if (line.rfind("end_header", 0) == 0) break;
    if (line.rfind("element face ", 0) == 0) return line != "element face 0";
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> words(argv + 1, argv + argc);
  std::string input;
  if (!words.empty() && words.front().rfind("--", 0) != 0) {
    input = words.front();
    words.erase(words.begin());
  }
  try {
    afford::cli::Args args("features",
                           {"--sigma", "--out", "--csv", "--cloud-out", "--sample", "--noise",
                            "--scale", "--voxel", "--seed", "--threads"},
                           {"--with-cloud"});
    args.parse(words);
    if (args.help()) {
      std::cout << help_text;
      return 0;
    }
    if (input.empty()) throw afford::cli::usage_error("features: MESH_OR_CLOUD is required");
    const std::string out = args.required("--out");
    const auto seed = static_cast<std::uint64_t>(args.get_int("--seed", 1, 0));
    const double noise = args.get_double("--noise", 0.001, 0.0, 0.1);
    const auto threads = static_cast<unsigned>(args.get_int("--threads", 0, 0, 1024));

    afford::PointCloud cloud;
    const auto colon = input.find(':');
    const bool named = colon != std::string::npos && !std::filesystem::exists(input);
    const std::string ext = std::filesystem::path(input).extension().string();
    if (!named && (ext == ".ply" || ext == ".PLY") && !ply_has_faces(input)) {
      cloud = afford::read_point_cloud_ply(input);
    } else {
      afford::TriangleMesh mesh;
      if (named) {
        const auto set = afford::parse_object_set(input.substr(0, colon));
        mesh = afford::find_object(set, input.substr(colon + 1), seed).mesh;
      } else {
        afford::scene::MeshLoadOptions opt;
        opt.scale = args.get_double("--scale", 1.0, 1e-9, 1e9);
        mesh = afford::scene::load_mesh(input, opt);
      }
      afford::RandomStream rng(seed, {0x5E45ULL});
      if (args.has("--sample")) {
        const auto n = static_cast<std::size_t>(args.get_int("--sample", 50000, 1, 100000000));
        cloud = afford::sample_surface(mesh, n, rng);
        for (auto& p : cloud.points) {
          p += noise * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
        }
      } else {
        afford::scene::RigOptions ro;
        ro.noise_sigma = noise;
        cloud = afford::scene::make_fig16_rig(ro).sense(mesh, rng);
      }
    }
    if (args.has("--cloud-out")) {
      // Keep sensor ids and origins (readable by read_point_cloud_ply).
      if (cloud.has_sensor_ids()) {
        afford::scene::write_sensed_ply(args.get("--cloud-out"), cloud);
      } else {
        afford::write_ply(args.get("--cloud-out"), cloud);
      }
    }

    afford::PerceptionParams params;
    params.surflings.granularity = static_cast<std::size_t>(args.get_int("--sigma", 5, 1, 1000));
    params.subfeatures.voxel_size = args.get_double("--voxel", 0.005, 0.0, 10.0);
    params.subfeatures.threads = params.boundary.threads = params.surflings.threads = threads;
    const afford::Features f = afford::extract_features(cloud, params);

    afford::PlyScene scene;
    if (args.has("--with-cloud")) afford::add_subfeatures(scene, f.subfeatures);
    afford::add_surflings(scene, f.surflings);
    afford::write_ply(out, scene);
    if (args.has("--csv")) afford::write_features_csv(args.get("--csv"), f.surflings);
    std::size_t boundary = 0;
    for (const auto& s : f.surflings) boundary += s.boundary ? 1 : 0;
    std::cout << "points=" << cloud.size() << " subfeatures=" << f.subfeatures.size()
              << " surflings=" << f.surflings.size() << " boundary=" << boundary << "\n";
    return 0;
  } catch (const afford::cli::usage_error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
