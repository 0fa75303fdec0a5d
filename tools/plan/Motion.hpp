#pragma once
/// The IIWA's motion for a placement, from pre-grasp to place: a grasp chosen on the completed shape, inverse
/// kinematics at every waypoint and every step of the straight segments, a straight line in joint space for the
/// transfer (RRT-Connect within a time budget when the line collides), and FCL checks of the arm's capsules, the
/// gripper and the held object along the whole path.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Robot.hpp"
#include "tools/plan/Action.hpp"
#include "tools/plan/Arm.hpp"
#include "tools/plan/Collision.hpp"

namespace keyshape::plan {

/// Where the gripper holds the object, fixed from grasp to place.
struct Grasp {
  Eigen::Isometry3d T_world_gripper = Eigen::Isometry3d::Identity();  ///< at the grasp, where the object was seen
  double opening_m = 0.04;                                            ///< the fingers' opening as they close in
  double wall_m = 0;           ///< the wall's thickness between the pads, as the geometry shows it (0: not seen)
  bool from_geometry = false;  ///< false: the geometry shows no wall there; placed by the keypoints alone
};

/// Top-down antipodal grasps of the wall or rim below `task.grasp_keypoint`: the pads close along the wall's normal
/// (the mug's radius away from its handle, the shoe's length at the heel), 12 mm below the rim, opened by the wall's
/// thickness plus 15 mm a side. One per turn of task.grasp_turns_deg about the up axis; first those where the
/// geometry shows the wall and the open gripper clears the object (`mesh_body`: `mesh_world` for FCL, identity pose)
/// and the scene, in the task's order.
std::vector<Grasp> ChooseGrasps(const Task& task, const std::vector<std::pair<std::string, Eigen::Vector3d>>& keypoints,
                                const TriangleMesh& mesh_world, const Body& mesh_body, const CollisionScene& scene);

struct MotionConfig {
  double pregrasp_m = 0.10;         ///< the gripper comes down onto the grasp over this distance
  double lift_m = 0.10;             ///< and lifts the object straight up by this much
  double cartesian_step_m = 0.005;  ///< IK step along the straight segments
  double joint_step_rad = 0.02;     ///< collision-check step of joint-space segments
  double tolerance_m = 0.002;       ///< overlaps up to this depth are not collisions
  double rrt_budget_s = 1.0;        ///< RRT-Connect's time for the transfer when its straight line collides
  double rrt_step_rad = 0.15;
  uint32_t seed = 1;
  IkConfig ik;
  void Validate() const;
};

/// The first contact of one kind along a path: which body, where, and when (the segment and the path index).
struct PathContact {
  Contact contact;
  std::string body;  ///< "object", "gripper", "iiwa_link_N"
  std::string segment;
  int index = 0;  ///< into Motion::path
};

struct Motion {
  std::vector<Eigen::VectorXd> path;  ///< joint positions, pre-grasp first, place last
  std::vector<std::string> segment;   ///< per path point: approach, lift, transfer, place
  std::vector<bool> holding;          ///< per path point: the object is in the gripper
  std::string ik_failure;             ///< the waypoint IK could not reach ("" when none)
  std::optional<PathContact> object_contact, arm_contact, gripper_contact;
  double object_clearance_m = 0;  ///< the held object's least distance to the non-support shapes
  bool rrt_used = false, rrt_solved = false;
  double rrt_ms = 0, ik_ms = 0, check_ms = 0;
  bool ok() const { return ik_failure.empty() && !object_contact && !arm_contact && !gripper_contact; }
};

/// Plans the motion that carries the object (`object` in its frame where it was seen) from `grasp` to `action`'s
/// place, arriving along the task's approach. The object stands in the scene as an obstacle until it is grasped.
Motion PlanMotion(const Arm& arm, const CollisionScene& scene, const Task& task, const Body& object, const Grasp& grasp,
                  const Eigen::Isometry3d& action, const MotionConfig& config = {});

/// The first contact deeper than `tolerance_m` of `body` (held as the plan holds the object, at the pose it had
/// when seen) with the scene's non-support shapes along `motion`: how the truth fares on the same path.
std::optional<PathContact> HeldContact(const Arm& arm, const CollisionScene& scene, const Motion& motion,
                                       const Grasp& grasp, const Body& body, double tolerance_m);

}  // namespace keyshape::plan
