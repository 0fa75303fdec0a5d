#include "datasets/ShapeMetrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <unordered_map>

#include "datasets/MarchingCubes.hpp"

namespace keyshape {

double OccupancyIoU(const uint8_t* a, const uint8_t* b, int64_t n) {
  int64_t both = 0, either = 0;
  for (int64_t i = 0; i < n; ++i) {
    const bool x = a[i] != 0, y = b[i] != 0;
    both += x && y, either += x || y;
  }
  return either ? static_cast<double>(both) / static_cast<double>(either) : 1.0;
}

std::vector<Eigen::Vector3f> SampleSurface(const TriangleMesh& mesh, int count, uint64_t seed) {
  std::vector<double> cumulative;
  double total = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    total += 0.5 * static_cast<double>((b - a).cross(c - a).norm());
    cumulative.push_back(total);
  }
  std::vector<Eigen::Vector3f> out;
  if (!(total > 0) || count <= 0) return out;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  out.reserve(count);
  for (int n = 0; n < count; ++n) {
    const size_t i = std::min(cumulative.size() - 1, static_cast<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(),
                                                                                         uniform(rng) * total) -
                                                                        cumulative.begin()));
    const auto& t = mesh.triangles[i];
    double u = uniform(rng), v = uniform(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3f &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    out.push_back(a + static_cast<float>(u) * (b - a) + static_cast<float>(v) * (c - a));
  }
  return out;
}

std::vector<Eigen::Vector3f> GridSurfacePoints(const float* values, int R, float voxel_m, float level, float outside) {
  const std::vector<float> grid(values, values + int64_t(R) * R * R);
  return SampleSurface(MarchingCubesGrid(grid, {R, R, R}, voxel_m, level, outside), kGridSurfacePoints, 0);
}

namespace {

/// The nearest of `points` to each query: distances, and indices when `indices` is given.
std::vector<float> Nearest(const std::vector<Eigen::Vector3f>& queries, const std::vector<Eigen::Vector3f>& points,
                           std::vector<int>* indices) {
  std::vector<float> out(queries.size(), std::numeric_limits<float>::infinity());
  if (indices) indices->assign(queries.size(), -1);
  if (points.empty()) return out;
  // A hash grid of cells holding a few points each; a query searches growing shells of cells until the nearest
  // point found is nearer than any unsearched cell can be.
  Eigen::AlignedBox3f bounds;
  for (const auto& p : points) bounds.extend(p);
  const float span = std::max(bounds.sizes().maxCoeff(), 1e-6f);
  const float cell = std::max(span / std::cbrt(static_cast<float>(points.size()) / 4.f), 1e-6f);
  const auto key = [](int x, int y, int z) {
    return (static_cast<int64_t>(x) * 73856093) ^ (static_cast<int64_t>(y) * 19349663) ^ (static_cast<int64_t>(z) * 83492791);
  };
  const auto cell_of = [&](const Eigen::Vector3f& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor((p.x() - bounds.min().x()) / cell)),
                           static_cast<int>(std::floor((p.y() - bounds.min().y()) / cell)),
                           static_cast<int>(std::floor((p.z() - bounds.min().z()) / cell)));
  };
  std::unordered_multimap<int64_t, int> grid;
  grid.reserve(points.size());
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    const Eigen::Vector3i c = cell_of(points[i]);
    grid.emplace(key(c.x(), c.y(), c.z()), i);
  }
  const int last_cell = static_cast<int>(std::floor(span / cell));  // points' cells lie in [0, last_cell]^3
  for (size_t q = 0; q < queries.size(); ++q) {
    const Eigen::Vector3i c = cell_of(queries[q]);
    // Shells nearer than the points' cells are empty: start at the first that reaches them.
    int first = 0;
    for (int k = 0; k < 3; ++k) first = std::max({first, -c[k], c[k] - last_cell});
    float best = std::numeric_limits<float>::infinity();
    int best_index = -1;
    if (first > 1) {  // outside the points' box: its shells would be mostly empty cells, so look at every point
      for (int i = 0; i < static_cast<int>(points.size()); ++i) {
        const float d = (points[i] - queries[q]).norm();
        if (d < best) best = d, best_index = i;
      }
    }
    for (int r = first; first <= 1 && r <= first + last_cell + 1; ++r) {
      if (best < (static_cast<float>(r) - 1.f) * cell) break;
      for (int dx = -r; dx <= r; ++dx)
        for (int dy = -r; dy <= r; ++dy)
          for (int dz = -r; dz <= r; ++dz) {
            if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;  // the shell only
            const auto range = grid.equal_range(key(c.x() + dx, c.y() + dy, c.z() + dz));
            for (auto it = range.first; it != range.second; ++it) {
              const float d = (points[it->second] - queries[q]).norm();
              if (d < best || (d == best && it->second < best_index)) best = d, best_index = it->second;
            }
          }
    }
    out[q] = best;
    if (indices) (*indices)[q] = best_index;
  }
  return out;
}

}  // namespace

std::vector<float> NearestDistances(const std::vector<Eigen::Vector3f>& queries,
                                    const std::vector<Eigen::Vector3f>& points) {
  return Nearest(queries, points, nullptr);
}

std::vector<int> NearestIndices(const std::vector<Eigen::Vector3f>& queries, const std::vector<Eigen::Vector3f>& points) {
  std::vector<int> indices;
  Nearest(queries, points, &indices);
  return indices;
}

SurfaceComparison CompareSurfaces(const std::vector<Eigen::Vector3f>& predicted,
                                  const std::vector<Eigen::Vector3f>& truth, double threshold_m) {
  SurfaceComparison out;
  if (predicted.empty() || truth.empty()) {
    out.chamfer_m = predicted.empty() && truth.empty() ? 0.0 : std::numeric_limits<double>::infinity();
    out.precision = out.recall = out.fscore = predicted.empty() && truth.empty() ? 1.0 : 0.0;
    return out;
  }
  const auto to_truth = NearestDistances(predicted, truth), to_predicted = NearestDistances(truth, predicted);
  double sum_a = 0, sum_b = 0;
  int near_a = 0, near_b = 0;
  for (const float d : to_truth) sum_a += d, near_a += d <= threshold_m;
  for (const float d : to_predicted) sum_b += d, near_b += d <= threshold_m;
  out.chamfer_m = 0.5 * (sum_a / static_cast<double>(to_truth.size()) + sum_b / static_cast<double>(to_predicted.size()));
  out.precision = static_cast<double>(near_a) / static_cast<double>(to_truth.size());
  out.recall = static_cast<double>(near_b) / static_cast<double>(to_predicted.size());
  out.fscore = out.precision + out.recall > 0 ? 2 * out.precision * out.recall / (out.precision + out.recall) : 0.0;
  return out;
}

}  // namespace keyshape
