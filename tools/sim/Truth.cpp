#include "tools/sim/Truth.hpp"

#include <cstdio>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/AtomicFile.hpp"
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

nlohmann::json Box(const cv::Rect& box) { return {box.x, box.y, box.width, box.height}; }

/// Bounding box and pixel count of the non-zero pixels of `mask`.
std::pair<cv::Rect, int> MaskExtent(const cv::Mat& mask) {
  const int count = cv::countNonZero(mask);
  return {count > 0 ? cv::boundingRect(mask) : cv::Rect(), count};
}

std::string MaskName(int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", index);
  return name;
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
      {"camera", {{"fx", SimulatedCamera(config.width, config.height).fx_px}, {"width", config.width}, {"height", config.height}}}};
  WriteFileAtomic(truth / "scene.json", description.dump(2) + "\n");
  if (!with_object) return;
  WriteFileAtomic(truth / "keypoints.json", nlohmann::json{{"frame", "world"}, {"keypoints", keypoints}}.dump(2) + "\n");
  WriteMesh(truth / "object.ply", BakeTextureColors(scene.object_world));
}

FrameTruth RecordFrameTruth(const fs::path& truth, int index, const RenderedView& view, const Scene& scene,
                            const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera) {
  FrameTruth record;
  record.index = index;
  const cv::Mat visible = view.instance == kObjectInstance;
  WriteFileAtomic(truth / "masks" / MaskName(index), EncodeMaskPng(visible));
  const RenderedView alone = Render({{&scene.object_world, kObjectInstance}}, camera, T_world_camera,
                                    {.color = false, .normals = false});
  std::tie(record.bbox_visib, record.px_count_visib) = MaskExtent(visible);
  std::tie(record.bbox_obj, record.px_count_all) = MaskExtent(alone.instance == kObjectInstance);
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  for (const auto& keypoint : scene.KeypointsWorld()) {
    FrameTruth::KeypointView seen{keypoint.name, T_camera_world * keypoint.position, {0, 0}, false};
    if (const auto pixel = camera.Project(seen.camera)) {
      seen.pixel = *pixel;
      seen.in_image = pixel->x() >= -0.5 && pixel->y() >= -0.5 && pixel->x() < camera.width - 0.5 &&
                      pixel->y() < camera.height - 0.5;
    }
    record.keypoints.push_back(seen);
  }
  return record;
}

void WriteFramesTruth(const fs::path& truth, const std::vector<FrameTruth>& frames) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& frame : frames) {
    nlohmann::json keypoints = nlohmann::json::array();
    for (const auto& k : frame.keypoints) {
      keypoints.push_back({{"name", k.name}, {"camera", Vector(k.camera)}, {"pixel", {k.pixel.x(), k.pixel.y()}},
                           {"in_image", k.in_image}});
    }
    const double fraction = frame.px_count_all > 0 ? double(frame.px_count_visib) / frame.px_count_all : 0.0;
    list.push_back({{"index", frame.index},
                    {"bbox_obj", Box(frame.bbox_obj)},
                    {"bbox_visib", Box(frame.bbox_visib)},
                    {"px_count_all", frame.px_count_all},
                    {"px_count_visib", frame.px_count_visib},
                    {"visib_fract", fraction},
                    {"keypoints", keypoints}});
  }
  WriteFileAtomic(truth / "frames.json", nlohmann::json{{"frames", list}}.dump(1) + "\n");
}

}  // namespace keyshape::sim
