#pragma once
/// Distances between a mesh and a true surface for accuracy tests: area-uniform surface samples and nearest-point
/// queries over them.

#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "datasets/Mesh.hpp"

namespace keyshape::test {

/// Nearest-point queries over a point set through a hash grid of `cell_m` cells (exact within one cell).
class PointGrid {
 public:
  PointGrid(std::vector<Eigen::Vector3f> points, float cell_m) : points_(std::move(points)), cell_(cell_m) {
    for (size_t i = 0; i < points_.size(); ++i) cells_[Key(Cell(points_[i]))].push_back(static_cast<int>(i));
  }
  /// Distance to the nearest point, or `cell_m` when none is within a cell.
  float Distance(const Eigen::Vector3f& p) const {
    float best = cell_;
    const Eigen::Vector3i c = Cell(p);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (const int i : it->second) best = std::min(best, (points_[i] - p).norm());
        }
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3f& p) const { return (p / cell_).array().floor().cast<int>(); }
  static int64_t Key(const Eigen::Vector3i& c) {
    return (int64_t(c.x()) & 0x1fffff) | ((int64_t(c.y()) & 0x1fffff) << 21) | ((int64_t(c.z()) & 0x1fffff) << 42);
  }
  std::vector<Eigen::Vector3f> points_;
  float cell_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

/// About `count` points spread uniformly over the mesh's area (fixed seed).
std::vector<Eigen::Vector3f> SampleSurface(const TriangleMesh& mesh, int count);

/// Mean distance from samples of `from` to the surface of `to` (approximated by `to`'s dense samples), metres;
/// distances are capped at `cap_m`.
double MeanSurfaceDistance(const TriangleMesh& from, const TriangleMesh& to, float cap_m = 0.02f);

}  // namespace keyshape::test
