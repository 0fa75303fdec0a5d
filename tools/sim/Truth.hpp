#pragma once
/// SCAN/truth/: what the simulator knows and the pipeline must find out. Never read by the pipeline; tests and
/// `keyshape eval` compare against it.
///   truth/poses.txt       true T_world_camera per frame (poses.txt holds what the arm reported)
///   truth/scene.json      category, instance parameters, T_world_object, seed, noise settings, distractors
///   truth/object.ply      the object mesh in the world frame, with vertex colours
///   truth/keypoints.json  keypoint names (in order) and world positions
///   truth/masks/NNNNNN.png  the object's visible pixels (255) in frame N
///   truth/frames.json     per frame, as BOP: bbox_obj, bbox_visib, px_count_all, px_count_visib, visib_fract,
///                         and each keypoint in the camera frame with its pixel and whether it is inside the image

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Camera.hpp"
#include "datasets/FrameLabels.hpp"
#include "datasets/Rasterizer.hpp"
#include "tools/sim/Scene.hpp"

namespace keyshape::sim {

struct SimulateConfig;

/// Writes the frame-independent truth files (all but masks/ and frames.json). Without the object (a background scan)
/// only poses.txt and scene.json.
void WriteSceneTruth(const std::filesystem::path& truth, const Scene& scene, bool with_object,
                     const std::vector<Eigen::Isometry3d>& truth_poses, const SimulateConfig& config);

/// Writes truth/masks/NNNNNN.png of frame `index` from its noise-free view and returns the frame's record.
FrameLabel RecordFrameTruth(const std::filesystem::path& truth, int index, const RenderedView& view, const Scene& scene,
                            const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera);

/// Writes truth/frames.json.
void WriteFramesTruth(const std::filesystem::path& truth, const std::vector<FrameLabel>& frames);

/// What SCAN/truth/ says about the object, for scoring against it (`keyshape eval`, the demo): the true mesh and
/// keypoints in the world frame, and the true camera pose of each frame.
struct ObjectTruth {
  TriangleMesh object_world;
  std::vector<std::string> keypoint_names;
  std::vector<Eigen::Vector3d> keypoints_world;   ///< in keypoint_names' order
  std::vector<Eigen::Isometry3d> T_world_camera;  ///< per frame
};

/// Whether `scan` has an object's truth (a simulated scan of a scene with the object).
bool HasObjectTruth(const std::filesystem::path& scan);

/// Reads SCAN/truth/object.ply, keypoints.json and poses.txt. Throws InputError naming the file on a missing or
/// malformed one.
ObjectTruth ReadObjectTruth(const std::filesystem::path& scan);

}  // namespace keyshape::sim
