#include "tests/common/MeshChecks.hpp"

#include <stdexcept>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

namespace keyshape::test {

bool SelfIntersects(const TriangleMesh& mesh) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Surface = CGAL::Surface_mesh<Kernel::Point_3>;
  Surface surface;
  std::vector<Surface::Vertex_index> vertices;
  for (const auto& v : mesh.vertices) vertices.push_back(surface.add_vertex({v.x(), v.y(), v.z()}));
  for (const auto& t : mesh.triangles) {
    if (surface.add_face(vertices[t[0]], vertices[t[1]], vertices[t[2]]) == Surface::null_face()) {
      throw std::invalid_argument("SelfIntersects: the mesh is not an oriented 2-manifold");
    }
  }
  return CGAL::Polygon_mesh_processing::does_self_intersect(surface);
}

}  // namespace keyshape::test
