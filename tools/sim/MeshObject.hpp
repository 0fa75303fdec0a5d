#pragma once
/// Objects from mesh files (`--category mesh:PATH`): any mesh assimp reads, stood upright on the table. PATH is one
/// mesh, or a folder of a category's meshes, each with its keypoints beside it (NAME.keypoints.yaml).

#include <filesystem>
#include <string>
#include <vector>

#include "tools/sim/ObjectModel.hpp"
#include "tools/sim/Random.hpp"

namespace keyshape::sim {

struct MeshObjectConfig {
  std::filesystem::path path;  ///< a mesh file, or a folder of them
  double scale = 1.0;          ///< multiplies positions: 0.01 for a mesh in centimetres (YCB)
  double scale_jitter = 0;     ///< each scene's object is scaled by U[1 - j, 1 + j] (0: as the mesh is)
  std::string up_axis = "z";   ///< the mesh axis that points up: x, y, z, -x, -y or -z
  std::string category = "object";

  void Validate() const;
};

/// One mesh of mesh:PATH: the file, its keypoints file (empty: none) and their names, the mesh's units and up axis
/// (its keypoints file's `scale` and `up`, or the config's).
struct MeshSource {
  std::filesystem::path mesh, keypoints;
  std::vector<std::string> keypoint_names;
  double scale = 1.0;
  std::string up_axis = "z";
  std::string Name() const { return mesh.stem().string(); }
};

/// The mesh files an assimp build reads that a category folder may hold (lower case, with the dot).
const std::vector<std::string>& MeshExtensions();

/// mesh:PATH's meshes: the file itself (with NAME.keypoints.yaml when one lies beside it), or every mesh file of the
/// folder (MeshExtensions()), by name, each with its NAME.keypoints.yaml, all naming the same keypoints. Throws
/// InputError naming the folder or file: no meshes, a mesh without keypoints, keypoints that differ.
std::vector<MeshSource> ListMeshSources(const MeshObjectConfig& config);

/// Reads the mesh, turns its up axis to +z, rests it on z = 0 centred over the origin, keeps its texture (or vertex
/// colours; grey when it has neither), and moves its keypoints (from its keypoints file, in the mesh's units and
/// frame) with it. Throws InputError naming the file when it cannot be read or its size is implausible for a
/// tabletop object (hinting at --mesh-scale).
ObjectModel LoadMeshObject(const MeshObjectConfig& config, const MeshSource& source);
/// The single mesh of mesh:PATH (a file).
ObjectModel LoadMeshObject(const MeshObjectConfig& config);

/// `object` scaled about its origin (below its centre, on the table) by a factor drawn from U[1 - jitter, 1 + jitter].
ObjectModel JitterScale(ObjectModel object, double jitter, Rng& rng);

}  // namespace keyshape::sim
