#include "label/Close.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <unordered_map>
#include <vector>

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

}  // namespace

void CloseConfig::Validate() const {
  KS_THROW_UNLESS(cap_band_m > 0 && bottom_share > 0 && bottom_share <= 1, cap_band_m, bottom_share);
}

ClosedObject CloseObject(const TriangleMesh& part_world, const Plane& table, const CloseConfig& config) {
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
    }
    for (const Vertex v : added) colors[v] = mean;
    for (const auto f : patch) filled[f] = 1;
  }
  result.closed = CGAL::is_closed(mesh);
  if (result.closed && !PMP::is_outward_oriented(mesh)) PMP::reverse_face_orientations(mesh);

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
