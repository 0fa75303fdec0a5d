#include "tools/sim/Truth.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/Pose.hpp"
#include "tools/sim/Simulate.hpp"

namespace keyshape::sim {
namespace fs = std::filesystem;
namespace {

nlohmann::json RowMajor(const Eigen::Isometry3d& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
  return rows;
}

nlohmann::json Vector(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }


/// The object's pixels if nothing hid it, as a box and a pixel count.
std::pair<cv::Rect, int> UnoccludedExtent(const TriangleMesh& object_world, const CameraIntrinsics& camera,
                                          const Eigen::Isometry3d& T_world_camera) {
  const CroppedView alone = RenderCropped(object_world, camera, T_world_camera);
  auto [box, count] = MaskExtent(alone.view.instance != 0);
  if (count > 0) box += alone.roi.tl();
  return {box, count};
}

}  // namespace

void WriteSceneTruth(const fs::path& truth, const Scene& scene, bool with_object,
                     const std::vector<Eigen::Isometry3d>& truth_poses, const SimulateConfig& config) {
  fs::create_directories(truth / "masks");
  std::vector<StampedPose> stamped;
  for (size_t i = 0; i < truth_poses.size(); ++i) stamped.push_back({static_cast<double>(i), truth_poses[i]});
  WriteTumTrajectory(truth / "poses.txt", stamped);
  nlohmann::json keypoints = nlohmann::json::array();
  for (const auto& keypoint : scene.KeypointsWorld()) {
    keypoints.push_back({{"name", keypoint.name}, {"world", Vector(keypoint.position)}});
  }
  const nlohmann::json description = {
      {"format", "keyshape-sim-truth"},
      {"version", 1},
      {"category", scene.object.category},
      {"object_in_scene", with_object},
      {"seed", config.seed},
      {"noise", NoiseModelName(config.noise)},
      {"pose_noise", {{"translation_mm", config.pose_noise.translation_mm}, {"rotation_deg", config.pose_noise.rotation_deg}}},
      {"parameters", scene.object.parameters},
      {"T_world_object", RowMajor(scene.T_world_object)},
      {"distractors", scene.distractors_world.size()},
      {"trajectory", {{"viewpoints", config.viewpoints},
                      {"frames", config.frames},
                      {"elevation_deg", {config.trajectory.min_elevation_deg, config.trajectory.max_elevation_deg}},
                      {"distance_m", {config.trajectory.min_distance_m, config.trajectory.max_distance_m}},
                      {"sweep_deg", config.trajectory.azimuth_span_deg}}},
      {"camera", {{"fx", SimulatedCamera(config.width, config.height).fx_px}, {"width", config.width}, {"height", config.height}}}};
  WriteFileAtomic(truth / "scene.json", description.dump(2) + "\n");
  if (!with_object) return;
  WriteFileAtomic(truth / "keypoints.json", nlohmann::json{{"frame", "world"}, {"keypoints", keypoints}}.dump(2) + "\n");
  WriteMesh(truth / "object.ply", BakeTextureColors(scene.object_world));
}

FrameLabel RecordFrameTruth(const fs::path& truth, int index, const RenderedView& view, const Scene& scene,
                            const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera) {
  FrameLabel record;
  record.index = index;
  const cv::Mat visible = view.instance == kObjectInstance;
  WriteFileAtomic(truth / "masks" / MaskFileName(index), EncodeMaskPng(visible));
  std::tie(record.bbox_visib, record.px_count_visib) = MaskExtent(visible);
  std::tie(record.bbox_obj, record.px_count_all) = UnoccludedExtent(scene.object_world, camera, T_world_camera);
  for (const auto& keypoint : scene.KeypointsWorld()) {
    record.keypoints.push_back(ProjectKeypoint(keypoint.name, keypoint.position, camera, T_world_camera));
  }
  return record;
}

void WriteFramesTruth(const fs::path& truth, const std::vector<FrameLabel>& frames) {
  WriteFrameLabels(truth / "frames.json", frames);
}

bool HasObjectTruth(const fs::path& scan) { return fs::exists(scan / "truth" / "object.ply"); }

ObjectTruth ReadObjectTruth(const fs::path& scan) {
  ObjectTruth t;
  const fs::path truth = scan / "truth";
  t.object_world = ReadMesh(truth / "object.ply");
  if (t.object_world.triangles.empty()) throw InputError(truth / "object.ply", "no triangles");
  const fs::path keypoints = truth / "keypoints.json";
  const auto json = nlohmann::json::parse(ReadFileBytes(keypoints), nullptr, false);
  if (!json.is_object() || !json.contains("keypoints") || !json["keypoints"].is_array()) {
    throw InputError(keypoints, "not a truth keypoints file (no \"keypoints\" list)");
  }
  for (const auto& k : json["keypoints"]) {
    const auto& world = k.contains("world") ? k["world"] : nlohmann::json();
    if (!k.contains("name") || !k["name"].is_string() || !world.is_array() || world.size() != 3 ||
        !world[0].is_number() || !world[1].is_number() || !world[2].is_number()) {
      throw InputError(keypoints, "a keypoint needs a \"name\" and a \"world\" position of 3 numbers");
    }
    t.keypoint_names.push_back(k["name"]);
    t.keypoints_world.emplace_back(world[0].get<double>(), world[1].get<double>(), world[2].get<double>());
    if (!t.keypoints_world.back().allFinite()) throw InputError(keypoints, "keypoint " + t.keypoint_names.back() + " is not finite");
  }
  for (const auto& pose : ReadTumTrajectory(truth / "poses.txt")) t.T_world_camera.push_back(pose.T_world_camera);
  return t;
}

}  // namespace keyshape::sim
