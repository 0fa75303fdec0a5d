#pragma once
/// `keyshape plan`: a kPAM-SC placement for the IIWA from what `keyshape infer` hands a planner. The bundle's
/// object.sdf is read with libsdformat (its collision mesh: the completed shape moved out by the model's collision
/// margin), the task's scene likewise; then the action (Ceres), the grasp, the motion (IK, a straight joint line or
/// RRT-Connect) and FCL's checks along it. Eval's safety experiment plans every case with the same PlanPlacement.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tools/plan/Action.hpp"
#include "tools/plan/Arm.hpp"
#include "tools/plan/Collision.hpp"
#include "tools/plan/Motion.hpp"
#include "tools/plan/Scene.hpp"

namespace keyshape::plan {

/// What the planner knows of the object, in the world frame where it was seen.
struct PlanObject {
  std::string category;
  std::vector<std::pair<std::string, Eigen::Vector3d>> keypoints;
  TriangleMesh mesh_world;          ///< its collision geometry; empty: keypoints only
  double keypoint_radius_m = 0.01;  ///< without a mesh: spheres of this radius about the keypoints stand for it
  /// The body FCL checks and the points the action's penalty keeps out of the scene.
  Body CollisionBody() const;
  PenaltyPoints Penalty() const;
};

/// A PlanObject with what planning it builds: its FCL body (a mesh's bounding-volume tree) and its penalty points.
/// Prepared once, it is planned in several scenes without rebuilding them (eval's holders).
struct PreparedObject {
  explicit PreparedObject(PlanObject plan_object);
  PlanObject object;
  Body body;
  PenaltyPoints penalty;
};

struct PlanOptions {
  ActionConfig action;
  MotionConfig motion;
};

struct PlanResult {
  Task task;
  ActionResult action;
  Grasp grasp;
  Motion motion;
  /// The first of: "ik_failure", "object_collision", "arm_collision", "gripper_collision"; "success" when none.
  std::string outcome;
  std::vector<std::pair<std::string, Eigen::Vector3d>> placed_keypoints;  ///< world frame, at the place
  double total_ms = 0;
  bool success() const { return outcome == "success"; }
};

/// Plans the placement of `object` for `task` in `scene` with `arm`. Throws std::invalid_argument when the object
/// lacks a keypoint the task needs, InputError when the scene lacks the task's frame.
PlanResult PlanPlacement(const Arm& arm, const CollisionScene& scene, const Task& task, const PreparedObject& object,
                         const PlanOptions& options = {});
inline PlanResult PlanPlacement(const Arm& arm, const CollisionScene& scene, const Task& task,
                                const PlanObject& object, const PlanOptions& options = {}) {
  return PlanPlacement(arm, scene, task, PreparedObject(object), options);
}

/// plan.json: the task, the action and its residuals, the grasp, the outcome, the first contact of each kind (body,
/// shape, point, segment, path index), IK failures, the clearance, the joint path and the timings.
std::string PlanJson(const PlanResult& result, const Arm& arm);

struct PlanConfig {
  std::filesystem::path bundle;  ///< a folder `keyshape infer` wrote
  std::string task = "mug_in_container";
  std::filesystem::path scene;  ///< an SDFormat scene; empty: the task's built-in one (TaskSceneSdf)
  TaskSceneConfig builtin;      ///< the built-in scene's dimensions (its task is `task`)
  double clearance_m = 0.005;
  ArmConfig arm;
  PlanOptions options;
  void Validate() const;
};

/// The bundle's object as the planner reads it: keypoints and category from result.json (infer's ReadBundle), the
/// collision mesh from object.sdf through libsdformat.
PlanObject ReadBundleObject(const std::filesystem::path& bundle);

/// The scene of `config`: its SDFormat file, or the built-in one of its task.
Scene ConfigScene(const PlanConfig& config);

}  // namespace keyshape::plan
