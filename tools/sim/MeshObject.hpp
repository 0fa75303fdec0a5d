#pragma once
/// Objects from mesh files (`--category mesh:PATH`): any mesh assimp reads, stood upright on the table.

#include <filesystem>
#include <string>

#include "tools/sim/ObjectModel.hpp"

namespace keyshape::sim {

struct MeshObjectConfig {
  std::filesystem::path path;
  double scale = 1.0;          ///< multiplies positions: 0.01 for a mesh in centimetres (YCB)
  std::string up_axis = "z";   ///< the mesh axis that points up: x, y, z, -x, -y or -z
  std::string category = "object";

  void Validate() const;
};

/// Reads the mesh, turns `up_axis` to +z, rests it on z = 0 centred over the origin, keeps its texture (or vertex
/// colours; grey when it has neither). No keypoints: a mesh file does not say where they are. Throws InputError
/// naming the file when it cannot be read or its size is implausible for a tabletop object (hinting at --mesh-scale).
ObjectModel LoadMeshObject(const MeshObjectConfig& config);

}  // namespace keyshape::sim
