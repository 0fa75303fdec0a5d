#pragma once
/// `keyshape plan`'s outputs: plan.json and the picture of the plan (the arm, the scene, the path, the completed
/// shape where it is placed, and the true shape on the same path when the scan has truth), also drawn for the demo.

#include <filesystem>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "tools/plan/Plan.hpp"

namespace keyshape::report {

struct PlanCommandConfig {
  plan::PlanConfig plan;
  std::filesystem::path out;         ///< empty: BUNDLE/plan
  std::filesystem::path truth_scan;  ///< a simulated scan whose truth/ holds the object: checked on the same path
  int picture_px = 420;              ///< the side of each of the picture's three views
};

struct PlanCommandResult {
  plan::PlanResult plan;
  std::optional<plan::PathContact> truth_contact;  ///< the true shape's first collision on the path (with truth)
  bool has_truth = false;
  std::filesystem::path json, picture;
};

/// Plans the bundle's placement and writes OUT/plan.json and OUT/plan.png atomically. Throws InputError for a bad
/// bundle, scene or truth.
PlanCommandResult RunPlan(const PlanCommandConfig& config);

/// Three views side by side: the whole scene with the arm at the place, the object at the pick and the gripper's path;
/// the place close up with the completed shape (blue); the same with the true shape (green; the completed again
/// when there is no truth).
cv::Mat DrawPlan(const plan::Arm& arm, const plan::Scene& scene, const plan::PlanObject& object,
                 const plan::PlanResult& result, const TriangleMesh* truth_world, int size_px);

}  // namespace keyshape::report
