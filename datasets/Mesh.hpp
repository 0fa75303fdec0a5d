#pragma once
/// Indexed triangle mesh and its files (PLY, OBJ, STL and whatever else assimp reads).

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace keyshape {

/// Triangle mesh: vertex positions in metres (frame given by the owner's name, e.g. mesh_world),
/// triangles as vertex indices, counter-clockwise seen from outside. Colours and normals are empty or per vertex.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<std::array<uint8_t, 3>> vertex_colors;  ///< RGB
  std::vector<Eigen::Vector3f> vertex_normals;

  /// Throws std::invalid_argument when an index is out of range, a value is non-finite or attribute sizes differ.
  void Validate() const;
  /// Axis-aligned bounds of the vertices; empty box for an empty mesh.
  Eigen::AlignedBox3f Bounds() const;
  /// Applies `T` to positions and rotates normals.
  void Transform(const Eigen::Isometry3f& T);
};

/// Topology and size of a mesh, as `keyshape mesh info` prints them.
struct MeshStats {
  int boundary_edges = 0;      ///< edges used by one triangle: 0 for a closed mesh
  int non_manifold_edges = 0;  ///< edges used by more than two triangles
  int components = 0;          ///< connected pieces (through shared vertices)
  double signed_volume_m3 = 0; ///< divergence theorem; positive when triangles face outward
  bool Closed() const { return boundary_edges == 0 && non_manifold_edges == 0; }
};

/// Edge and component counts and the enclosed volume of `mesh`.
MeshStats ComputeMeshStats(const TriangleMesh& mesh);

/// Merges vertices closer than about `tolerance_m` (same cell of a grid of that size), dropping triangles that
/// collapse; normals are dropped. Scanned meshes split vertices at texture seams: weld before judging closedness.
TriangleMesh WeldVertices(const TriangleMesh& mesh, float tolerance_m);

/// How to read a mesh file.
struct MeshReadOptions {
  double scale = 1.0;  ///< multiplies positions: 0.01 for a mesh in centimetres (YCB)
};

/// Reads any mesh assimp can read; all sub-meshes are merged with their node transforms applied,
/// polygons triangulated, identical vertices joined. Throws InputError naming the file when it cannot be
/// parsed or holds no triangles.
TriangleMesh ReadMesh(const std::filesystem::path& path, const MeshReadOptions& options = {});

/// Writes a mesh atomically; the format follows the extension: .ply (binary), .obj, .stl (binary).
void WriteMesh(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace keyshape
