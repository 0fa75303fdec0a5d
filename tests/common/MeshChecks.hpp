#pragma once
/// Independent checks of generated meshes, by CGAL (a reference the generators do not use).

#include "datasets/Mesh.hpp"

namespace keyshape::test {

/// True when two triangles of `mesh` that share no vertex intersect, or two that share one cross
/// (CGAL::Polygon_mesh_processing::does_self_intersect, exact predicates). The mesh must be a closed 2-manifold.
bool SelfIntersects(const TriangleMesh& mesh);

}  // namespace keyshape::test
