// The ceiling of a shape target: true meshes encoded exactly in the grid, decoded as inference decodes (marching cubes
// at the target's level), scored against the same meshes (F-score at 5 mm, Chamfer). No network can beat its target's
// ceiling, so run this before training on a target. Targets, each at its voxel centres:
//   occupancy  as voxelize writes it (centre inside, or a triangle crosses the voxel), level 0.5;
//   signed     signed distance (positive inside), level 0;
//   unsigned   unsigned distance, level a quarter voxel (a thin wall keeps both faces);
//   hybrid     inside, or within a quarter voxel of the surface: max(signed, quarter voxel - unsigned), level 0.
// Meshes: simulated mugs and shoes (the simulator's parameter ranges), and optionally a mesh of the user's (a scan):
//   build/bench/completion_ceiling [--mugs N] [--shoes N] [--placements K] [--mesh PATH --mesh-scale S --mesh-extent E]
// Each mesh is placed K times, turned about z and shifted by a fraction of a voxel, its bounding box centred in the grid,
// at R = 32 and 64 and two extents per set. Prints the medians (and the worst F-score) per set, extent, R and target.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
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
constexpr double kThresholdM = 0.005;
constexpr int kSurfaceSamples = 30000;

struct Score {
  double fscore = 0, chamfer_m = 0;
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

/// The four targets of `mesh` (grid frame) in `spec`, each decoded and scored against `truth` (points on the mesh).
std::array<Score, kTargets> ScoreTargets(const TriangleMesh& mesh, const GridSpec& spec,
                                         const std::vector<Eigen::Vector3f>& truth) {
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
  std::array<Score, kTargets> scores;
  const int R = spec.resolution;
  for (int t = 0; t < kTargets; ++t) {
    const TriangleMesh decoded = keyshape::MarchingCubesGrid(fields[t], {R, R, R}, voxel, levels[t], outside[t]);
    const auto comparison = keyshape::CompareSurfaces(keyshape::SampleSurface(decoded, kSurfaceSamples, 1), truth,
                                                      kThresholdM);
    scores[t] = {comparison.fscore, comparison.chamfer_m};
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

struct MeshSet {
  std::string name;
  std::vector<TriangleMesh> meshes;
  std::array<double, 2> extents_m;
};

void Run(const MeshSet& set, int placements) {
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
        scores[c] = ScoreTargets(placed, spec, keyshape::SampleSurface(placed, kSurfaceSamples, 2));
      });
      for (int t = 0; t < kTargets; ++t) {
        std::vector<double> fscores, chamfers;
        for (const auto& s : scores) fscores.push_back(s[t].fscore), chamfers.push_back(s[t].chamfer_m);
        std::printf("| %s | %.2f m | %d (%.2f mm) | %s | %.3f | %.3f | %.2f |\n", set.name.c_str(), extent_m, resolution,
                    1e3 * spec.Voxel(), kTargetNames[t], Median(fscores),
                    *std::min_element(fscores.begin(), fscores.end()), 1e3 * Median(chamfers));
      }
      std::fflush(stdout);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  int mugs = 5, shoes = 3, placements = 3;
  std::string mesh_path;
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
    } else {
      std::fprintf(stderr, "usage: completion_ceiling [--mugs N] [--shoes N] [--placements K] "
                           "[--mesh PATH --mesh-scale S --mesh-extent E]\n");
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
              "against the mesh (%d placements a mesh; medians, and the worst F-score)\n\n", placements);
  std::printf("| meshes | extent | R (voxel) | target, level | F@5mm | worst F | Chamfer mm |\n|---|---|---|---|---|---|---|\n");
  for (const MeshSet& set : sets) Run(set, placements);
  return 0;
}
