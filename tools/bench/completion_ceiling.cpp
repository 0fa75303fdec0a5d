// The ceiling of a shape target: true meshes encoded exactly in the grid, decoded as inference decodes (marching cubes
// at the target's level), scored against the same meshes (F-score at 5 mm, Chamfer). No network can beat its target's
// ceiling, so run this before training on a target. Targets, each at its voxel centres:
//   occupancy  as voxelize writes it (centre inside, or a triangle crosses the voxel), level 0.5;
//   signed     signed distance (positive inside), level 0;
//   unsigned   unsigned distance, level a quarter voxel (a thin wall keeps both faces);
//   hybrid     inside, or within a quarter voxel of the surface: max(signed, quarter voxel - unsigned), level 0.
// Meshes: simulated mugs and shoes (the simulator's parameter ranges), and optionally a mesh of the user's (a scan):
//   build/bench/completion_ceiling [--mugs N] [--shoes N] [--placements K] [--mesh PATH --mesh-scale S --mesh-extent E]
//                                  [--render PNG]   (the first mesh of each set and its decoded targets, as a picture)
// Each mesh is placed K times, turned about z and shifted by a fraction of a voxel, its bounding box centred in the grid,
// at R = 32 and 64 and two extents per set. Prints the medians (and the worst F@5mm) per set, extent, R and target.
// F@5mm does not see a decoded surface's holes when they are smaller than about a centimetre; F@2mm does.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <numbers>
#include <string>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include "datasets/MarchingCubes.hpp"
#include "datasets/Mesh.hpp"
#include "datasets/Parallel.hpp"
#include "datasets/ShapeMetrics.hpp"
#include "tools/report/Figures.hpp"
#include "tools/sim/Mug.hpp"
#include "tools/sim/Random.hpp"
#include "tools/sim/Shoe.hpp"
#include "voxelize/Grid.hpp"
#include "voxelize/Occupancy.hpp"

namespace {

using keyshape::TriangleMesh;
using keyshape::voxelize::GridSpec;

using Kernel = CGAL::Simple_cartesian<double>;
using Triangles = std::vector<Kernel::Triangle_3>;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

constexpr int kTargets = 4;
constexpr const char* kTargetNames[kTargets] = {"occupancy 0.5", "signed 0", "unsigned 1/4 voxel", "hybrid"};
constexpr double kThresholdM = 0.005, kFineThresholdM = 0.002;  // F@5mm, and F@2mm, which sees holes
constexpr int kSurfaceSamples = 30000;

struct Score {
  double fscore = 0, fine_fscore = 0, chamfer_m = 0;
};

/// Unsigned distance from every voxel centre of `spec` to `mesh` (grid frame), exact point-to-triangle.
std::vector<float> CentreDistances(const TriangleMesh& mesh, const GridSpec& spec) {
  Triangles triangles;
  triangles.reserve(mesh.triangles.size());
  const auto point = [&](int v) {
    const Eigen::Vector3f& p = mesh.vertices[v];
    return Kernel::Point_3(p.x(), p.y(), p.z());
  };
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Kernel::Triangle_3 triangle(point(t[0]), point(t[1]), point(t[2]));
    if (!triangle.is_degenerate()) triangles.push_back(triangle);
  }
  Tree tree(triangles.begin(), triangles.end());
  tree.accelerate_distance_queries();
  const int R = spec.resolution;
  const double voxel = spec.Voxel();
  std::vector<float> distances(spec.Count());
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < R; ++j)
      for (int k = 0; k < R; ++k) {
        const Kernel::Point_3 centre((i + 0.5) * voxel, (j + 0.5) * voxel, (k + 0.5) * voxel);
        distances[spec.Index(i, j, k)] = static_cast<float>(std::sqrt(tree.squared_distance(centre)));
      }
  return distances;
}

/// The four targets of `mesh` (grid frame) in `spec`, each decoded as inference decodes (marching cubes at its level).
std::array<TriangleMesh, kTargets> DecodeTargets(const TriangleMesh& mesh, const GridSpec& spec) {
  const int64_t n = spec.Count();
  const float voxel = static_cast<float>(spec.Voxel()), band = voxel / 4;
  const std::vector<uint8_t> occupancy = keyshape::voxelize::SolidOccupancy(mesh, spec);
  const std::vector<uint8_t> inside = keyshape::voxelize::InsideCentres(mesh, spec);
  const std::vector<float> distance = CentreDistances(mesh, spec);
  std::array<std::vector<float>, kTargets> fields;
  for (auto& field : fields) field.resize(n);
  for (int64_t at = 0; at < n; ++at) {
    const float signed_distance = inside[at] ? distance[at] : -distance[at];  // positive inside
    fields[0][at] = occupancy[at];
    fields[1][at] = signed_distance;
    fields[2][at] = band - distance[at];
    fields[3][at] = std::max(signed_distance, band - distance[at]);
  }
  const std::array<float, kTargets> levels = {0.5f, 0.f, 0.f, 0.f};
  const std::array<float, kTargets> outside = {0.f, -1.f, -1.f, -1.f};
  std::array<TriangleMesh, kTargets> decoded;
  const int R = spec.resolution;
  for (int t = 0; t < kTargets; ++t) {
    decoded[t] = keyshape::MarchingCubesGrid(fields[t], {R, R, R}, voxel, levels[t], outside[t]);
  }
  return decoded;
}

/// Each decoded target scored against `truth` (points on the true mesh).
std::array<Score, kTargets> ScoreTargets(const std::array<TriangleMesh, kTargets>& decoded,
                                         const std::vector<Eigen::Vector3f>& truth) {
  std::array<Score, kTargets> scores;
  for (int t = 0; t < kTargets; ++t) {
    const std::vector<Eigen::Vector3f> points = keyshape::SampleSurface(decoded[t], kSurfaceSamples, 1);
    const auto comparison = keyshape::CompareSurfaces(points, truth, kThresholdM);
    scores[t] = {comparison.fscore, keyshape::CompareSurfaces(points, truth, kFineThresholdM).fscore,
                 comparison.chamfer_m};
  }
  return scores;
}

/// `mesh` (object frame, metres) turned by `yaw` about z and its bounding box centred in the grid, then shifted by
/// `shift` voxels.
TriangleMesh Place(const TriangleMesh& mesh, const GridSpec& spec, double yaw, const Eigen::Vector3d& shift) {
  const Eigen::AlignedBox3f box = mesh.Bounds();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d::Constant(spec.extent_m / 2) + shift * spec.Voxel());
  T.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  T.translate(-box.center().cast<double>());
  TriangleMesh placed = mesh;
  placed.Transform(T.cast<float>());
  return placed;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values.empty() ? std::nan("") : values[values.size() / 2];
}

/// A row of the picture: the set's first mesh, unturned, and its four decoded targets at `spec`.
std::vector<cv::Mat> RenderRow(const TriangleMesh& mesh, const GridSpec& spec) {
  const TriangleMesh placed = Place(mesh, spec, 0, Eigen::Vector3d::Zero());
  const std::array<TriangleMesh, kTargets> decoded = DecodeTargets(placed, spec);
  const Eigen::Vector3d centre = Eigen::Vector3d::Constant(spec.extent_m / 2);
  const Eigen::Vector3d eye = centre + Eigen::Vector3d(0.5, -0.8, 0.6);
  const double radius = 0.6 * (placed.Bounds().max() - placed.Bounds().min()).norm();
  std::vector<cv::Mat> tiles;
  for (int t = -1; t < kTargets; ++t) {
    keyshape::report::Scene3d scene;
    scene.meshes.push_back({t < 0 ? &placed : &decoded[t], t < 0 ? cv::Scalar(90, 170, 90) : cv::Scalar(200, 160, 90)});
    tiles.push_back(keyshape::report::RenderScene(scene, eye, centre, radius, 240));
  }
  return tiles;
}

struct MeshSet {
  std::string name;
  std::vector<TriangleMesh> meshes;
  std::array<double, 2> extents_m;
};

void Run(const MeshSet& set, int placements, keyshape::report::Sheet* sheet) {
  for (const double extent_m : set.extents_m) {
    for (const int resolution : {32, 64}) {
      const GridSpec spec{.resolution = resolution, .extent_m = extent_m};
      const int cases = static_cast<int>(set.meshes.size()) * placements;
      std::vector<std::array<Score, kTargets>> scores(cases);
      keyshape::ParallelForEach(cases, keyshape::ThreadCount(0), [&](int c) {
        keyshape::sim::Rng rng(1000 + c);
        const double yaw = rng.Uniform(0, 2 * std::numbers::pi);
        const Eigen::Vector3d shift(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5));
        const TriangleMesh placed = Place(set.meshes[c / placements], spec, yaw, shift);
        scores[c] = ScoreTargets(DecodeTargets(placed, spec), keyshape::SampleSurface(placed, kSurfaceSamples, 2));
      });
      for (int t = 0; t < kTargets; ++t) {
        std::vector<double> fscores, fine, chamfers;
        for (const auto& s : scores) {
          fscores.push_back(s[t].fscore), fine.push_back(s[t].fine_fscore), chamfers.push_back(s[t].chamfer_m);
        }
        std::printf("| %s | %.2f m | %d (%.2f mm) | %s | %.3f | %.3f | %.3f | %.2f |\n", set.name.c_str(), extent_m,
                    resolution, 1e3 * spec.Voxel(), kTargetNames[t], Median(fscores),
                    *std::min_element(fscores.begin(), fscores.end()), Median(fine), 1e3 * Median(chamfers));
      }
      std::fflush(stdout);
      if (sheet != nullptr && extent_m == set.extents_m[0]) {
        sheet->rows.push_back({set.name.substr(set.name.find_last_of('/') + 1) + ", R=" + std::to_string(resolution),
                               RenderRow(set.meshes.front(), spec)});
      }
    }
  }
}

}  // namespace

static int Main(int argc, char** argv) {
  int mugs = 5, shoes = 3, placements = 3;
  std::string mesh_path, render_path;
  double mesh_scale = 1, mesh_extent = 0.24;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--mugs") && has_value) {
      mugs = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--shoes") && has_value) {
      shoes = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--placements") && has_value) {
      placements = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--mesh") && has_value) {
      mesh_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--mesh-scale") && has_value) {
      mesh_scale = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--mesh-extent") && has_value) {
      mesh_extent = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--render") && has_value) {
      render_path = argv[++i];
    } else {
      std::fprintf(stderr, "usage: completion_ceiling [--mugs N] [--shoes N] [--placements K] "
                           "[--mesh PATH --mesh-scale S --mesh-extent E] [--render PNG]\n");
      return 2;
    }
  }
  std::vector<MeshSet> sets;
  if (!mesh_path.empty()) {
    // A scanned mesh's vertices are often split at texture seams: welded, so that its inside is defined.
    TriangleMesh mesh = keyshape::WeldVertices(keyshape::ReadMesh(mesh_path, {.scale = mesh_scale}), 1e-6f);
    sets.push_back({mesh_path, {mesh}, {mesh_extent, 0.75 * mesh_extent}});
  }
  keyshape::sim::Rng rng(7);
  MeshSet mug_set{"simulated mugs", {}, {0.24, 0.18}}, shoe_set{"simulated shoes", {}, {0.40, 0.32}};
  for (int m = 0; m < mugs; ++m) mug_set.meshes.push_back(keyshape::sim::BuildMug(keyshape::sim::SampleMugParams(rng)).mesh);
  for (int s = 0; s < shoes; ++s) {
    shoe_set.meshes.push_back(keyshape::sim::BuildShoe(keyshape::sim::SampleShoeParams(rng)).mesh);
  }
  if (mugs > 0) sets.push_back(mug_set);
  if (shoes > 0) sets.push_back(shoe_set);
  std::printf("Ceilings: each target encoded exactly from the true mesh, decoded by marching cubes at its level, scored "
              "against the mesh (%d placements a mesh; medians, and the worst F@5mm). F@5mm does not see holes smaller than "
              "about a centimetre; F@2mm does, and --render shows them\n\n", placements);
  std::printf("| meshes | extent | R (voxel) | target, level | F@5mm | worst F@5mm | F@2mm | Chamfer mm |\n"
              "|---|---|---|---|---|---|---|---|\n");
  keyshape::report::Sheet sheet{.title = "The true mesh and each target decoded (first mesh of each set, first extent)",
                                .columns = {"true mesh"}};
  for (const char* name : kTargetNames) sheet.columns.push_back(name);
  for (const MeshSet& set : sets) Run(set, placements, render_path.empty() ? nullptr : &sheet);
  if (!render_path.empty()) {
    keyshape::report::WritePng(render_path, sheet.Compose());
    std::printf("\nwrote %s\n", render_path.c_str());
  }
  return 0;
}

int main(int argc, char** argv) {
  try {
    return Main(argc, argv);
  } catch (const std::exception& error) {  // a mesh that cannot be read, a picture that cannot be written
    std::fprintf(stderr, "completion_ceiling: %s\n", error.what());
    return 1;
  }
}
