#pragma once
/// Indexed triangle mesh and its files (PLY, OBJ, STL and whatever else assimp reads).

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

namespace keyshape {

/// Triangle mesh: vertex positions in metres (frame given by the owner's name, e.g. mesh_world),
/// triangles as vertex indices, counter-clockwise seen from outside. Colours and normals are empty or per vertex.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<std::array<uint8_t, 3>> vertex_colors;  ///< RGB
  std::vector<Eigen::Vector3f> vertex_normals;
  std::vector<Eigen::Vector2f> texcoords;  ///< per vertex (u right, v up, as OBJ and OpenGL), or empty
  cv::Mat texture;                         ///< CV_8UC3 BGR image sampled at texcoords, or empty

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
  int misoriented_edges = 0;   ///< edges two triangles traverse in the same direction (inconsistent winding)
  int components = 0;          ///< connected pieces (through shared vertices)
  double signed_volume_m3 = 0; ///< divergence theorem; positive when triangles face outward
  bool Closed() const { return boundary_edges == 0 && non_manifold_edges == 0; }
  /// Closed, consistently wound and facing outward.
  bool ClosedOutward() const { return Closed() && misoriented_edges == 0 && signed_volume_m3 > 0; }
};

/// Edge and component counts and the enclosed volume of `mesh`.
MeshStats ComputeMeshStats(const TriangleMesh& mesh);

/// Area-weighted per-vertex normals of `mesh` (outward for a mesh wound counter-clockwise seen from outside).
std::vector<Eigen::Vector3f> ComputeVertexNormals(const TriangleMesh& mesh);

/// Each vertex's neighbours along the triangles' edges (an edge of two triangles is listed twice).
std::vector<std::vector<int>> VertexNeighbours(const TriangleMesh& mesh);

/// Colour of `texture` (CV_8UC3 BGR) at texture coordinate (u, v), bilinear, wrapping as OpenGL's GL_REPEAT;
/// RGB in 0..1.
Eigen::Vector3f SampleTexture(const cv::Mat& texture, float u, float v);

/// A copy whose vertex colours are the texture sampled at each vertex (for PLY, which has no texture).
TriangleMesh BakeTextureColors(const TriangleMesh& mesh);

/// Merges vertices closer than about `tolerance_m` (same cell of a grid of that size), dropping triangles that
/// collapse; normals and texture coordinates are dropped (bake the texture first). Scanned meshes split vertices at texture seams: weld before judging closedness.
TriangleMesh WeldVertices(const TriangleMesh& mesh, float tolerance_m);

/// How to read a mesh file.
struct MeshReadOptions {
  double scale = 1.0;  ///< multiplies positions: 0.01 for a mesh in centimetres (YCB)
};

/// Reads any mesh assimp can read; all sub-meshes are merged with their node transforms applied,
/// polygons triangulated, identical vertices joined. The diffuse texture of the first textured material is read
/// with its texture coordinates (meshes whose parts use different textures keep the first part's only). Throws InputError naming the file when it cannot be
/// parsed or holds no triangles.
TriangleMesh ReadMesh(const std::filesystem::path& path, const MeshReadOptions& options = {});

/// The vertices of a PLY file (a point cloud: faces, if any, are ignored). Throws InputError naming the file when it
/// is missing or not a readable PLY.
std::vector<Eigen::Vector3f> ReadPlyPoints(const std::filesystem::path& path);

/// Writes a mesh atomically; the format follows the extension: .ply (binary), .obj, .stl (binary).
void WriteMesh(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace keyshape
