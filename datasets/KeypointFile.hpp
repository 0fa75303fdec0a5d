#pragma once
/// A user keypoint file, as annotated once per scene (mankey-style) or once per mesh (a category's meshes, each with
/// its `NAME.keypoints.yaml`). JSON (.json) or YAML (.yaml/.yml, read with cv::FileStorage). Accepts
/// {"frame": "world", "keypoints": [{"name": n, "world": [x,y,z]}, ...]} (the simulator's truth/keypoints.json), a map
/// {"frame": ..., "keypoints": {name: [x,y,z]}}, and frame "object": positions in the object's (a mesh's) own frame
/// and units, with an optional "T_world_object" 4x4 row-major matrix (nested or 16 numbers) that maps them to the
/// world; list entries may then name their position "object" or "position". A mesh's file (frame "object") may also
/// say the mesh's units, "scale" (metres per unit), and "up", the mesh axis that points up (x, y, z, -x, -y, -z):
/// `simulate --category mesh:DIR` reads them for that mesh instead of --mesh-scale and --mesh-up.

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

namespace keyshape {

struct KeypointAnnotation {
  std::string frame;  ///< "world" or "object"
  std::vector<std::pair<std::string, Eigen::Vector3d>> points;  ///< in file order, in `frame`
  std::optional<Eigen::Isometry3d> T_world_object;              ///< frame "object": when the file gives it
  std::optional<double> scale;                                  ///< frame "object": metres per unit, when given
  std::optional<std::string> up_axis;                           ///< frame "object": the mesh's up axis, when given
  std::vector<std::string> Names() const;
};

/// The keypoint file of a category's mesh: NAME.keypoints.yaml beside MESH/NAME.EXT.
std::filesystem::path MeshKeypointFile(const std::filesystem::path& mesh);

/// Whether `axis` names an axis as a keypoint file's "up" and simulate's --mesh-up give it: x, y, z, -x, -y or -z.
bool IsAxisName(const std::string& axis);

/// The unit vector of an axis name (IsAxisName). Throws std::invalid_argument for another name.
Eigen::Vector3d AxisDirection(const std::string& axis);

/// Throws InputError naming the file and what is wrong (unreadable, missing or unknown frame, non-finite value, wrong
/// length, duplicate name, no keypoints, T_world_object not rigid).
KeypointAnnotation ReadKeypointAnnotation(const std::filesystem::path& path);

}  // namespace keyshape
