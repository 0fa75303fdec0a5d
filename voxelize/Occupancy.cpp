#include "voxelize/Occupancy.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace keyshape::voxelize {
namespace {

using Vec = Eigen::Vector3d;

/// Akenine-Möller's triangle-box overlap test (separating axes: the box's 3, the triangle's normal, 9 cross products),
/// the box centred at the origin with half-size `h`.
bool TriangleOverlapsBox(const Vec& a, const Vec& b, const Vec& c, double h) {
  const std::array<Vec, 3> v{a, b, c};
  const std::array<Vec, 3> e{b - a, c - b, a - c};
  for (int axis = 0; axis < 3; ++axis) {
    const double lo = std::min({a[axis], b[axis], c[axis]}), hi = std::max({a[axis], b[axis], c[axis]});
    if (lo > h || hi < -h) return false;
  }
  const Vec n = e[0].cross(e[1]);
  const double r = h * (std::abs(n.x()) + std::abs(n.y()) + std::abs(n.z()));
  if (std::abs(n.dot(a)) > r) return false;
  for (const Vec& edge : e) {
    for (int axis = 0; axis < 3; ++axis) {
      const Vec u = Vec::Unit(axis).cross(edge);
      const double p0 = u.dot(v[0]), p1 = u.dot(v[1]), p2 = u.dot(v[2]);
      const double radius = h * (std::abs(u.x()) + std::abs(u.y()) + std::abs(u.z()));
      if (std::min({p0, p1, p2}) > radius || std::max({p0, p1, p2}) < -radius) return false;
    }
  }
  return true;
}

/// Edge function of (p - a) against edge a->b in the xy plane.
double Edge(const Vec& a, const Vec& b, double x, double y) {
  return (b.x() - a.x()) * (y - a.y()) - (b.y() - a.y()) * (x - a.x());
}

/// A point exactly on an edge belongs to the triangle on one side only: top-left rule for counter-clockwise triangles.
bool Owns(double w, const Vec& a, const Vec& b) {
  if (w != 0) return w > 0;
  const double dx = b.x() - a.x(), dy = b.y() - a.y();
  return dy < 0 || (dy == 0 && dx > 0);
}

}  // namespace

std::vector<uint8_t> InsideCentres(const TriangleMesh& mesh_grid, const GridSpec& spec) {
  spec.Validate();
  const int R = spec.resolution;
  const double voxel = spec.Voxel();
  std::vector<std::vector<double>> crossings(static_cast<size_t>(R) * R);
  for (const auto& t : mesh_grid.triangles) {
    Vec a = mesh_grid.vertices[t[0]].cast<double>(), b = mesh_grid.vertices[t[1]].cast<double>(),
        c = mesh_grid.vertices[t[2]].cast<double>();
    double area = Edge(a, b, c.x(), c.y());
    if (area == 0) continue;  // seen edge-on from the columns: no crossing
    if (area < 0) std::swap(b, c), area = -area;
    // Columns (i, j) whose centre ((i + 0.5) voxel, (j + 0.5) voxel) may lie in the triangle's shadow.
    const int i0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}) / voxel - 0.5)));
    const int i1 = std::min(R - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}) / voxel - 0.5)));
    const int j0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}) / voxel - 0.5)));
    const int j1 = std::min(R - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}) / voxel - 0.5)));
    for (int i = i0; i <= i1; ++i) {
      const double x = (i + 0.5) * voxel;
      for (int j = j0; j <= j1; ++j) {
        const double y = (j + 0.5) * voxel;
        const double wa = Edge(b, c, x, y), wb = Edge(c, a, x, y), wc = Edge(a, b, x, y);
        if (!Owns(wa, b, c) || !Owns(wb, c, a) || !Owns(wc, a, b)) continue;
        crossings[static_cast<size_t>(i) * R + j].push_back((wa * a.z() + wb * b.z() + wc * c.z()) / area);
      }
    }
  }
  std::vector<uint8_t> inside(static_cast<size_t>(spec.Count()), 0);
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < R; ++j) {
      auto& z = crossings[static_cast<size_t>(i) * R + j];
      std::sort(z.begin(), z.end());
      size_t below = 0;
      for (int k = 0; k < R; ++k) {
        const double centre = (k + 0.5) * voxel;
        while (below < z.size() && z[below] < centre) ++below;
        inside[spec.Index(i, j, k)] = below % 2;
      }
    }
  }
  return inside;
}

std::vector<uint8_t> SolidOccupancy(const TriangleMesh& mesh_grid, const GridSpec& spec) {
  std::vector<uint8_t> occupied = InsideCentres(mesh_grid, spec);
  const int R = spec.resolution;
  const double voxel = spec.Voxel(), h = 0.5 * voxel;
  auto cell = [&](double v) { return static_cast<int>(std::floor(v / voxel)); };
  for (const auto& t : mesh_grid.triangles) {
    const Vec a = mesh_grid.vertices[t[0]].cast<double>(), b = mesh_grid.vertices[t[1]].cast<double>(),
              c = mesh_grid.vertices[t[2]].cast<double>();
    const Vec lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    const int i0 = std::max(0, cell(lo.x())), i1 = std::min(R - 1, cell(hi.x()));
    const int j0 = std::max(0, cell(lo.y())), j1 = std::min(R - 1, cell(hi.y()));
    const int k0 = std::max(0, cell(lo.z())), k1 = std::min(R - 1, cell(hi.z()));
    for (int i = i0; i <= i1; ++i) {
      for (int j = j0; j <= j1; ++j) {
        for (int k = k0; k <= k1; ++k) {
          uint8_t& voxel_value = occupied[spec.Index(i, j, k)];
          if (voxel_value) continue;
          const Vec centre((i + 0.5) * voxel, (j + 0.5) * voxel, (k + 0.5) * voxel);
          if (TriangleOverlapsBox(a - centre, b - centre, c - centre, h)) voxel_value = 1;
        }
      }
    }
  }
  return occupied;
}

}  // namespace keyshape::voxelize
