#pragma once
/// The kPAM-SC action: the rigid motion of the object, from where it was seen to where the task wants it, that
/// brings its semantic keypoints to the task's targets and its axes to the task's directions, while its completed
/// geometry stays out of the scene. Solved with Ceres: squared keypoint distances, squared axis misalignments (scaled
/// to metres), and a penalty on the signed distance of the geometry's points to the scene's shapes wherever they
/// come nearer than a margin (kPAM-SC's collision constraint as a penalty; FCL verifies the result afterwards).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "tools/plan/Collision.hpp"

namespace keyshape::plan {

/// A keypoint's target position, in the task frame.
struct PointTarget {
  std::string keypoint;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
};

/// The direction from keypoint `from` to keypoint `to` (the secondary axis: its part orthogonal to the primary)
/// should point along `direction` (task frame). weight 0: used for the first guess only (a free turn about the
/// primary axis, as a mug's handle in a round container).
struct AxisTarget {
  std::string from, to;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  double weight = 1;
};

/// A task of the paper: where in the scene (a frame of the scene's SDFormat file), what the keypoints must reach,
/// and how the held object arrives (its last motion, along `approach` in the task frame, over approach_m).
struct Task {
  std::string name, category, frame;
  std::vector<PointTarget> points;
  AxisTarget primary, secondary;
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();
  double approach_m = 0.12;
  /// The grasp: the rim point's keypoint (the line of the wall the fingers pinch runs from it along the wall
  /// normal), and the range searched along that line for the wall (metres).
  std::string grasp_keypoint;
  double grasp_from_m = 0, grasp_to_m = 0.08;
  /// The wall normals tried, as turns (degrees, about up) from the horizontal direction `grasp_reference` (from, to
  /// keypoints): for a mug, away from its handle.
  std::pair<std::string, std::string> grasp_reference;
  std::vector<double> grasp_turns_deg;
  double grasp_default_m = 0.04;  ///< the wall's distance along the line when the geometry shows none
};

/// The built-in task `name` (TaskNames()); `clearance_m` lifts the placed keypoint off its surface.
Task BuiltinTask(const std::string& name, double clearance_m = 0.005);

struct ActionConfig {
  double axis_length_m = 0.1;   ///< an axis residual is this times the difference of unit vectors
  double penalty_weight = 1e3;  ///< per point, on the squared depth within the margin
  double margin_m = 0.001;      ///< points nearer the scene than this are pushed away
  int max_iterations = 60;
  void Validate() const;
};

/// The geometry the penalty keeps out of the scene: points on the object's surface (radius 0) or spheres about
/// keypoints (a keypoint-only planner's geometry), in the world frame where the object was seen.
struct PenaltyPoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> radii;
};

/// Up to `count` points spread over `mesh` (world frame), for the penalty. Deterministic.
PenaltyPoints SurfacePoints(const TriangleMesh& mesh, int count = 300);

struct ActionResult {
  Eigen::Isometry3d action = Eigen::Isometry3d::Identity();  ///< placed = action * seen, world frame
  double keypoint_error_m = 0;                               ///< root mean square over the point targets
  double axis_error_deg = 0;                                 ///< of the primary axis
  double penetration_m = 0;  ///< the deepest penalty point within the scene's shapes (0 when none)
  int iterations = 0;
  double milliseconds = 0;
};

/// Solves the action of `task` for keypoints `keypoints` (name, world position where seen) in `scene` (its task
/// frame must exist: InputError otherwise, naming the scene file). Supports do not enter the penalty (the object is
/// set down on them). Throws std::invalid_argument when a keypoint the task names is missing.
ActionResult SolveAction(const Task& task, const std::vector<std::pair<std::string, Eigen::Vector3d>>& keypoints,
                         const PenaltyPoints& geometry, const CollisionScene& scene, const ActionConfig& config = {});

}  // namespace keyshape::plan
