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
