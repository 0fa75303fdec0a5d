#pragma once
/// Semantic keypoints of a labelled object (kPAM): category heuristics on the object's closed mesh, or a user's
/// keypoint file. Names and definitions follow the simulator's (tools/sim/Mug.cpp, tools/sim/Shoe.cpp).

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "datasets/Mesh.hpp"
#include "label/Plane.hpp"

namespace keyshape::label {

/// A named keypoint, world frame, metres.
struct NamedPoint {
  std::string name;
  Eigen::Vector3d world;
};

/// Keypoints found on an object mesh, or why the heuristic is unsure (then `keypoints` is empty).
struct KeypointEstimate {
  std::vector<NamedPoint> keypoints;
  std::string problem;
  bool ok() const { return problem.empty(); }
};

/// Category heuristics on the object's closed mesh (world frame) resting on `table`. "mug" and "shoe"; any other
/// category: problem "no keypoint heuristic for category X (pass --keypoints FILE)".
/// Throws std::invalid_argument when `table.normal` is zero or non-finite.
KeypointEstimate CategoryKeypoints(const std::string& category, const TriangleMesh& object_world, const Plane& table);

/// bottom_center (axis at the table), top_center (axis at the rim's height), handle_center (the handle tube's
/// centre at the middle height of the handle, on its outer branch). Unsure when no handle stands out of the body,
/// the body is not round, or the mesh is too small.
KeypointEstimate MugKeypoints(const TriangleMesh& object_world, const Plane& table);

/// toe_top, toe_bottom, heel_bottom, heel_top, tongue, sole_center. The long axis from the footprint, the heel as
/// the higher end. Unsure when the footprint is not elongated, the two ends are not clearly different in height, or
/// no drop behind the tongue shows where the collar opening ends (an opening filled by a patch).
KeypointEstimate ShoeKeypoints(const TriangleMesh& object_world, const Plane& table);

/// A user keypoint file (datasets/KeypointFile.hpp) in the world frame: frame "world", or frame "object" with its
/// T_world_object. Returns the points in file order. Throws keyshape::InputError naming the file and what is wrong
/// (ReadKeypointAnnotation's reasons, or an object frame without T_world_object).
std::vector<NamedPoint> ReadKeypointFile(const std::filesystem::path& path);

}  // namespace keyshape::label
