#include "tools/eval/Seen.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

namespace keyshape::eval {
namespace {

// As label/ModelFit.cpp's and the ceiling bench's: CGAL stays out of keyshape_datasets (docs/architecture.md), so
// the libraries that use it each spell the tree out.
using Kernel = CGAL::Simple_cartesian<double>;
using Triangles = std::vector<Kernel::Triangle_3>;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

constexpr double kSightStartM = 1e-4;

std::vector<Eigen::Vector3d> SightDirections() {
  std::vector<Eigen::Vector3d> out;
  const double z_min = std::sin(kSightMinElevationDeg * std::numbers::pi / 180.0);
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < kSightDirections; ++i) {
    // Even in area over the cap z in [z_min, 1]: z uniform, the azimuth turned by the golden angle.
    const double z = z_min + (1.0 - z_min) * (i + 0.5) / kSightDirections, r = std::sqrt(1.0 - z * z);
    out.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return out;
}

}  // namespace

std::vector<bool> SeenFromAbove(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& points) {
  Triangles triangles;
  const auto point = [&](int v) {
    const Eigen::Vector3f& p = mesh.vertices[v];
    return Kernel::Point_3(p.x(), p.y(), p.z());
  };
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Kernel::Triangle_3 triangle(point(t[0]), point(t[1]), point(t[2]));
    if (!triangle.is_degenerate()) triangles.push_back(triangle);
  }
  std::vector<bool> seen(points.size(), true);
  if (triangles.empty()) return seen;
  Tree tree(triangles.begin(), triangles.end());
  tree.build();
  const std::vector<Eigen::Vector3d> directions = SightDirections();
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d p = points[i].cast<double>();
    seen[i] = std::any_of(directions.begin(), directions.end(), [&](const Eigen::Vector3d& d) {
      const Eigen::Vector3d start = p + kSightStartM * d;
      return !tree.do_intersect(
          Kernel::Ray_3(Kernel::Point_3(start.x(), start.y(), start.z()), Kernel::Vector_3(d.x(), d.y(), d.z())));
    });
  }
  return seen;
}

std::vector<Eigen::Vector3f> SeenPoints(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& points) {
  const std::vector<bool> seen = SeenFromAbove(mesh, points);
  std::vector<Eigen::Vector3f> out;
  for (size_t i = 0; i < points.size(); ++i)
    if (seen[i]) out.push_back(points[i]);
  return out;
}

}  // namespace keyshape::eval
