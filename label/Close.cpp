#include "label/Close.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <unordered_map>
#include <vector>

#include <Eigen/Eigenvalues>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Random.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>

#include "datasets/Error.hpp"

namespace keyshape::label {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using Vertex = SurfaceMesh::Vertex_index;
using Halfedge = SurfaceMesh::Halfedge_index;
namespace PMP = CGAL::Polygon_mesh_processing;
using Color = std::array<uint8_t, 3>;

/// Colours by exact position: soup repair and orientation copy or drop points, never move them.
struct ColorByPosition {
  std::unordered_map<uint64_t, Color> colors;
  static uint64_t Key(const Point& p) {
    const float xyz[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    uint32_t bits[3];
    std::memcpy(bits, xyz, sizeof(bits));
    return (uint64_t{bits[0]} * 0x9e3779b97f4a7c15ull) ^ (uint64_t{bits[1]} * 0xc2b2ae3d27d4eb4full) ^ bits[2];
  }
};

Eigen::Vector3d Position(const Point& p) { return {p.x(), p.y(), p.z()}; }

std::vector<Vertex> CycleVertices(const SurfaceMesh& mesh, Halfedge border) {
  std::vector<Vertex> cycle;
  for (const Halfedge h : CGAL::halfedges_around_face(border, mesh)) cycle.push_back(mesh.target(h));
  return cycle;
}

/// One hole's fill: its edge (the scan's surface) and the vertices refinement added inside it.
struct Fill {
  std::vector<Vertex> edge, inside;
};

constexpr double kCarveStep = 0.001, kCarveReach = 0.06;  // m

/// Moves the fill's vertices that a camera saw through into the solid until no ray passes them, then pulls the
/// rest of the fill after them (Laplacian steps with the moved vertices and the edge fixed: a mean of neighbours
/// never overshoots, where fairing's biharmonic solve does), so that the triangles between them stay out of that
/// space too; again while that brings vertices into it. Into the solid is against the normal of the edge's plane,
/// turned away from the cameras that saw through: one direction for the whole fill, because the fairing may have
/// folded it and its own normals point anywhere. Returns how many vertices were carved.
int CarveFill(SurfaceMesh& mesh, const Fill& fill, const SeenFreeSpace& free_space) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Vertex v : fill.edge) centre += Position(mesh.point(v)) / static_cast<double>(fill.edge.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Vertex v : fill.edge) {
    const Eigen::Vector3d d = Position(mesh.point(v)) - centre;
    scatter += d * d.transpose();
  }
  Eigen::Vector3d inward = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors().col(0);
  double facing = 0;  // > 0: the cameras that saw through lie on the side `inward` points away from
  for (const Vertex v : fill.inside) {
    const Eigen::Vector3d p = Position(mesh.point(v));
    if (const auto frame = free_space.PassingFrame(p)) facing += inward.dot(p - free_space.CameraCentre(*frame));
  }
  if (facing == 0) return 0;
  if (facing < 0) inward = -inward;

  std::vector<uint8_t> pinned(fill.inside.size(), 0);
  int carved = 0;
  for (int round = 0;; ++round) {
    int moved = 0;
    for (size_t k = 0; k < fill.inside.size(); ++k) {
      const Eigen::Vector3d from = Position(mesh.point(fill.inside[k]));
      if (!free_space.Contains(from)) continue;
      Eigen::Vector3d to = from;
      for (double depth = kCarveStep; depth <= kCarveReach && free_space.Contains(to); depth += kCarveStep) {
        to = from + depth * inward;
      }
      if (free_space.Contains(to)) continue;  // out of reach: left as it is
      // Out of the space a ray passed by the tolerance; on to where the readings lie (the floor seen below a lid).
      for (double more = kCarveStep; more <= free_space.tolerance_m() && free_space.PassingFrame(to, 0);
           more += kCarveStep) {
        to += kCarveStep * inward;
      }
      mesh.point(fill.inside[k]) = Point(to.x(), to.y(), to.z());
      carved += !pinned[k];
      pinned[k] = 1;
      ++moved;
    }
    if (moved == 0 || round == 8) break;  // the last round carves, so no vertex in reach stays where a ray passed
    for (int step = 0; step < 10; ++step) {
      for (size_t k = 0; k < fill.inside.size(); ++k) {
        if (pinned[k]) continue;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int count = 0;
        for (const Vertex w : CGAL::vertices_around_target(mesh.halfedge(fill.inside[k]), mesh)) {
          sum += Position(mesh.point(w)), ++count;
        }
        if (count > 0) sum /= count, mesh.point(fill.inside[k]) = Point(sum.x(), sum.y(), sum.z());
      }
    }
  }
  return carved;
}

}  // namespace

void CloseConfig::Validate() const {
  KS_THROW_UNLESS(cap_band_m > 0 && bottom_share > 0 && bottom_share <= 1, cap_band_m, bottom_share);
  KS_THROW_UNLESS(free_space.tolerance_m >= 0 && free_space.margin_px >= 0, free_space.tolerance_m,
                  free_space.margin_px);
}

ClosedObject CloseObject(const TriangleMesh& part_world, const Plane& table, const CloseConfig& config,
                         const SeenFreeSpace* free_space) {
  config.Validate();
  if (part_world.triangles.empty()) throw std::runtime_error("the object's part of the scene has no triangles");
  // Hole filling draws from CGAL's per-thread default random generator: reseeded, the same part always closes the
  // same way, whatever the thread closed before (a dataset build must not depend on which scans shared a thread).
  CGAL::get_default_random() = CGAL::Random(0);
  const bool colored = part_world.vertex_colors.size() == part_world.vertices.size();
  ColorByPosition by_position;
  std::vector<Point> points;
  points.reserve(part_world.vertices.size());
  for (size_t i = 0; i < part_world.vertices.size(); ++i) {
    const auto& v = part_world.vertices[i];
    points.emplace_back(v.x(), v.y(), v.z());
    if (colored) by_position.colors.emplace(ColorByPosition::Key(points.back()), part_world.vertex_colors[i]);
  }
  std::vector<std::array<size_t, 3>> faces;
  faces.reserve(part_world.triangles.size());
  for (const auto& t : part_world.triangles) {
    // A triangle with two corners at one position has no area; CGAL's repair requires distinct points per polygon
    // (a precondition its checked builds enforce) and would drop it anyway.
    const auto &a = part_world.vertices[t.x()], &b = part_world.vertices[t.y()], &c = part_world.vertices[t.z()];
    if (a == b || b == c || a == c) continue;
    faces.push_back({size_t(t.x()), size_t(t.y()), size_t(t.z())});
  }
  PMP::repair_polygon_soup(points, faces);
  PMP::orient_polygon_soup(points, faces);  // splits non-manifold vertices, so the soup becomes a mesh
  SurfaceMesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, faces, mesh);
  if (mesh.number_of_faces() == 0) throw std::runtime_error("the object's part of the scene has no valid triangles");

  ClosedObject result;
  const size_t pieces = PMP::keep_largest_connected_components(mesh, 1);
  result.pieces_dropped = static_cast<int>(pieces);
  mesh.collect_garbage();

  auto colors = mesh.add_property_map<Vertex, Color>("v:color", Color{128, 128, 128}).first;
  auto filled = mesh.add_property_map<SurfaceMesh::Face_index, uint8_t>("f:filled", 0).first;
  for (const Vertex v : mesh.vertices()) {
    const auto found = by_position.colors.find(ColorByPosition::Key(mesh.point(v)));
    if (found != by_position.colors.end()) colors[v] = found->second;
  }

  std::vector<Halfedge> holes;
  std::vector<Fill> fills;  // the new vertices of each hole filled other than the bottom
  PMP::extract_boundary_cycles(mesh, std::back_inserter(holes));
  for (const Halfedge border : holes) {
    const std::vector<Vertex> cycle = CycleVertices(mesh, border);
    std::array<double, 3> sum{0, 0, 0};
    int low = 0;
    for (const Vertex v : cycle) {
      low += std::abs(table.SignedDistance(Position(mesh.point(v)))) <= config.cap_band_m;
      for (int c = 0; c < 3; ++c) sum[c] += colors[v][c];
    }
    Color mean;
    for (int c = 0; c < 3; ++c) mean[c] = static_cast<uint8_t>(std::lround(sum[c] / cycle.size()));
    std::vector<Vertex> added;
    std::vector<SurfaceMesh::Face_index> patch;
    if (cycle.size() >= 8 && low >= config.bottom_share * cycle.size()) {
      // The bottom the table hid: a flat cap on the table, triangulated and refined with the whole edge moved onto
      // the table; then the stretches of edge that stand off the table (a shoe's toe, a handle's foot) go back up,
      // so they keep their shape and only the cap's outermost triangles slope up to them (a cap triangulated with
      // them in place tilts as a whole).
      std::vector<std::pair<Vertex, Point>> raised;
      for (const Vertex v : cycle) {
        const Eigen::Vector3d p = Position(mesh.point(v));
        if (std::abs(table.SignedDistance(p)) > config.cap_band_m) raised.emplace_back(v, mesh.point(v));
        const Eigen::Vector3d on = table.Project(p);
        mesh.point(v) = Point(on.x(), on.y(), on.z());
      }
      PMP::triangulate_and_refine_hole(mesh, border, std::back_inserter(patch), std::back_inserter(added),
                                      CGAL::parameters::use_delaunay_triangulation(false));
      for (const auto& [v, p] : raised) mesh.point(v) = p;
      ++result.bottom_caps;
    } else {
      PMP::triangulate_refine_and_fair_hole(mesh, border, std::back_inserter(patch), std::back_inserter(added),
                                           CGAL::parameters::use_delaunay_triangulation(false));
      ++result.holes_filled;
      fills.push_back({cycle, added});
    }
    for (const Vertex v : added) colors[v] = mean;
    for (const auto f : patch) filled[f] = 1;
  }
  result.closed = CGAL::is_closed(mesh);
  if (result.closed && !PMP::is_outward_oriented(mesh)) PMP::reverse_face_orientations(mesh);
  // Fairing spans a hole with the smoothest surface, which may cross space the cameras saw empty: a lid across a
  // mug's cavity whose inner wall broke off, above the floor the cameras saw below it.
  if (result.closed && free_space != nullptr) {
    for (const auto& fill : fills) result.carved_vertices += CarveFill(mesh, fill, *free_space);
  }

  // Back to an indexed mesh, vertices renumbered densely.
  std::vector<int> number(mesh.num_vertices(), -1);  // num_vertices counts removed slots too: indices stay in range
  for (const Vertex v : mesh.vertices()) {
    const Point& p = mesh.point(v);
    number[static_cast<uint32_t>(v)] = static_cast<int>(result.mesh.vertices.size());
    result.mesh.vertices.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    result.mesh.vertex_colors.push_back(colors[v]);
  }
  for (const auto f : mesh.faces()) {
    std::array<int, 3> corner{};
    int k = 0;
    for (const Vertex v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) corner[k] = number[static_cast<uint32_t>(v)];
      ++k;
    }
    if (k != 3) continue;
    result.mesh.triangles.emplace_back(corner[0], corner[1], corner[2]);
    result.filled.push_back(filled[f]);
  }
  result.mesh.vertex_normals = ComputeVertexNormals(result.mesh);
  return result;
}

TriangleMesh ClosedObject::Observed() const {
  TriangleMesh seen;
  seen.vertices = mesh.vertices;
  seen.vertex_colors = mesh.vertex_colors;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (!filled[t]) seen.triangles.push_back(mesh.triangles[t]);
  }
  return seen;
}

}  // namespace keyshape::label
