#include "voxelize/Occupancy.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "datasets/Error.hpp"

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

/// The squared distance from `p` to the triangle (a, b, c): Ericson's closest point by Voronoi regions.
double SquaredDistanceToTriangle(const Vec& p, const Vec& a, const Vec& b, const Vec& c) {
  const Vec ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
  const Vec bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (ap - (d1 / (d1 - d3)) * ab).squaredNorm();
  const Vec cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (ap - (d2 / (d2 - d6)) * ac).squaredNorm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return (bp - ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)).squaredNorm();
  const double denominator = 1 / (va + vb + vc);
  return (ap - ab * (vb * denominator) - ac * (vc * denominator)).squaredNorm();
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

namespace keyshape::voxelize {

std::vector<float> HybridDistance(const TriangleMesh& mesh_grid, const GridSpec& spec, double band_m, double truncation_m) {
  KS_THROW_UNLESS(band_m >= 0 && truncation_m > band_m, band_m, truncation_m);
  const int R = spec.resolution;
  const double voxel = spec.Voxel(), reach = truncation_m + band_m;
  // The nearest triangle's distance at every voxel centre within reach of one; beyond, reach. A triangle whose
  // bounding sphere lies farther than the nearest so far is skipped without the exact test: most are.
  std::vector<double> nearest(spec.Count(), reach);
  for (const auto& t : mesh_grid.triangles) {
    const Vec a = mesh_grid.vertices[t[0]].cast<double>(), b = mesh_grid.vertices[t[1]].cast<double>(),
              c = mesh_grid.vertices[t[2]].cast<double>();
    const Vec centre = (a + b + c) / 3;
    const double radius = std::sqrt(std::max({(a - centre).squaredNorm(), (b - centre).squaredNorm(), (c - centre).squaredNorm()}));
    int lo[3], hi[3];
    for (int axis = 0; axis < 3; ++axis) {
      const double min = std::min({a[axis], b[axis], c[axis]}) - reach, max = std::max({a[axis], b[axis], c[axis]}) + reach;
      lo[axis] = std::max(0, static_cast<int>(std::ceil(min / voxel - 0.5)));
      hi[axis] = std::min(R - 1, static_cast<int>(std::floor(max / voxel - 0.5)));
    }
    for (int i = lo[0]; i <= hi[0]; ++i)
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int k = lo[2]; k <= hi[2]; ++k) {
          const Vec p = (Vec(i, j, k) + Vec::Constant(0.5)) * voxel;
          double& best = nearest[spec.Index(i, j, k)];
          const double bound = best + radius;
          if ((p - centre).squaredNorm() >= bound * bound) continue;
          const double d2 = SquaredDistanceToTriangle(p, a, b, c);
          if (d2 < best * best) best = std::sqrt(d2);
        }
  }
  const std::vector<uint8_t> inside = InsideCentres(mesh_grid, spec);
  std::vector<float> out(spec.Count());
  for (int64_t v = 0; v < spec.Count(); ++v) {
    out[v] = HybridValue(inside[v] ? nearest[v] : -nearest[v], band_m, truncation_m);
  }
  return out;
}

namespace {

/// `points` sorted into cells of `cells_per_axis`^`dims` (the first `dims` coordinates, cells of `voxel`, clamped):
/// start[c] .. start[c + 1] index `order`.
struct PointBins {
  std::vector<int> start, order;
  PointBins(const std::vector<Eigen::Vector3f>& points, int R, double voxel, int dims) {
    int64_t cells = 1;
    for (int d = 0; d < dims; ++d) cells *= R;
    std::vector<int64_t> cell(points.size());
    for (size_t p = 0; p < points.size(); ++p) {
      int64_t c = 0;
      for (int d = 0; d < dims; ++d) c = c * R + std::clamp(static_cast<int>(std::floor(points[p][d] / voxel)), 0, R - 1);
      cell[p] = c;
    }
    start.assign(cells + 1, 0);
    for (const int64_t c : cell) ++start[c + 1];
    for (int64_t c = 0; c < cells; ++c) start[c + 1] += start[c];
    order.resize(points.size());
    std::vector<int> next(start.begin(), start.end() - 1);
    for (size_t p = 0; p < points.size(); ++p) order[next[cell[p]]++] = static_cast<int>(p);
  }
};

}  // namespace

std::vector<float> HybridDistanceAt(const TriangleMesh& mesh_grid, const GridSpec& spec,
                                    const std::vector<Eigen::Vector3f>& points, double band_m, double truncation_m) {
  KS_THROW_UNLESS(band_m >= 0 && truncation_m > band_m, band_m, truncation_m);
  spec.Validate();
  const int R = spec.resolution;
  const double voxel = spec.Voxel(), reach = truncation_m + band_m;
  const PointBins cells(points, R, voxel, 3), columns(points, R, voxel, 2);
  const auto cell = [&](double v) { return std::clamp(static_cast<int>(std::floor(v / voxel)), 0, R - 1); };
  std::vector<double> nearest(points.size(), reach);
  std::vector<int> below(points.size(), 0);
  for (const auto& t : mesh_grid.triangles) {
    Vec a = mesh_grid.vertices[t[0]].cast<double>(), b = mesh_grid.vertices[t[1]].cast<double>(),
        c = mesh_grid.vertices[t[2]].cast<double>();
    const Vec lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    // The unsigned distance, for the points of the cells within reach (the bounding-sphere skip of HybridDistance).
    const Vec centre = (a + b + c) / 3;
    const double radius = std::sqrt(std::max({(a - centre).squaredNorm(), (b - centre).squaredNorm(), (c - centre).squaredNorm()}));
    for (int i = cell(lo.x() - reach); i <= cell(hi.x() + reach); ++i)
      for (int j = cell(lo.y() - reach); j <= cell(hi.y() + reach); ++j)
        for (int k = cell(lo.z() - reach); k <= cell(hi.z() + reach); ++k) {
          const int64_t bin = (int64_t(i) * R + j) * R + k;
          for (int q = cells.start[bin]; q < cells.start[bin + 1]; ++q) {
            const int n = cells.order[q];
            const Vec p = points[n].cast<double>();
            double& best = nearest[n];
            const double bound = best + radius;
            if ((p - centre).squaredNorm() >= bound * bound) continue;
            const double d2 = SquaredDistanceToTriangle(p, a, b, c);
            if (d2 < best * best) best = std::sqrt(d2);
          }
        }
    // The crossings below each point of the columns under the triangle, with InsideCentres' edge rule.
    double area = Edge(a, b, c.x(), c.y());
    if (area == 0) continue;
    if (area < 0) std::swap(b, c), area = -area;
    for (int i = cell(lo.x()); i <= cell(hi.x()); ++i)
      for (int j = cell(lo.y()); j <= cell(hi.y()); ++j) {
        const int64_t bin = int64_t(i) * R + j;
        for (int q = columns.start[bin]; q < columns.start[bin + 1]; ++q) {
          const int n = columns.order[q];
          const double x = points[n].x(), y = points[n].y();
          const double wa = Edge(b, c, x, y), wb = Edge(c, a, x, y), wc = Edge(a, b, x, y);
          if (!Owns(wa, b, c) || !Owns(wb, c, a) || !Owns(wc, a, b)) continue;
          below[n] += (wa * a.z() + wb * b.z() + wc * c.z()) / area < points[n].z();
        }
      }
  }
  std::vector<float> out(points.size());
  for (size_t n = 0; n < points.size(); ++n) {
    out[n] = HybridValue(below[n] % 2 ? nearest[n] : -nearest[n], band_m, truncation_m);
  }
  return out;
}

std::vector<Eigen::Vector3f> SampleTrainingPoints(const TriangleMesh& mesh_grid, const GridSpec& spec, int count,
                                                  uint64_t seed) {
  KS_THROW_UNLESS(count >= 0, count);
  spec.Validate();
  const double voxel = spec.Voxel(), extent = spec.extent_m;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> area_below;  // cumulative triangle areas
  double area = 0;
  for (const auto& t : mesh_grid.triangles) {
    const Vec a = mesh_grid.vertices[t[0]].cast<double>(), b = mesh_grid.vertices[t[1]].cast<double>(),
              c = mesh_grid.vertices[t[2]].cast<double>();
    area += 0.5 * (b - a).cross(c - a).norm();
    area_below.push_back(area);
  }
  const auto draw = [&](auto& distribution) {  // three draws in a fixed order (arguments' order is unspecified)
    Vec v;
    for (int axis = 0; axis < 3; ++axis) v[axis] = distribution(rng);
    return v;
  };
  const auto uniform = [&] { return Vec(draw(unit) * extent); };
  const auto inside = [&](const Vec& p) { return (p.array() >= 0).all() && (p.array() < extent).all(); };
  std::vector<Eigen::Vector3f> points;
  points.reserve(count);
  for (int n = 0; n < count; ++n) {
    const double sigma = n < count / 2 ? kPointNearSigmaVoxels * voxel : kPointFarSigmaVoxels * voxel;
    Vec p = uniform();
    if (area > 0 && n < count * 3 / 4) {
      const size_t t = std::min(area_below.size() - 1, static_cast<size_t>(std::lower_bound(area_below.begin(),
                                                       area_below.end(), unit(rng) * area) - area_below.begin()));
      const auto& tri = mesh_grid.triangles[t];
      double u = unit(rng);
      double v = unit(rng);
      if (u + v > 1) u = 1 - u, v = 1 - v;
      std::normal_distribution<double> noise(0.0, sigma);
      const Vec a = mesh_grid.vertices[tri[0]].cast<double>();
      const Vec on = a + u * (mesh_grid.vertices[tri[1]].cast<double>() - a) +
                     v * (mesh_grid.vertices[tri[2]].cast<double>() - a);
      const Vec near = on + draw(noise);
      if (inside(near)) p = near;
    }
    points.push_back(p.cast<float>());
  }
  return points;
}

}  // namespace keyshape::voxelize
