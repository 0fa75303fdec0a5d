#include "tools/sim/Truth.hpp"

#include <algorithm>
#include <cmath>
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

/// The object's pixels if nothing hid it: the object rendered alone into the crop of the image its vertices project
/// into (a whole-image render costs more than the rest of a frame's truth), as a box and a pixel count.
std::pair<cv::Rect, int> UnoccludedExtent(const TriangleMesh& object_world, const CameraIntrinsics& camera,
                                          const Eigen::Isometry3d& T_world_camera) {
  const Eigen::Isometry3f T_camera_world = T_world_camera.inverse().cast<float>();
  float u0 = camera.width, v0 = camera.height, u1 = -1, v1 = -1;
  for (const auto& vertex : object_world.vertices) {
    const Eigen::Vector3f p = T_camera_world * vertex;
    if (p.z() < 0.02f) return MaskExtent(Render({{&object_world, 1}}, camera, T_world_camera, {.color = false}).instance != 0);
    const float u = static_cast<float>(camera.fx_px * p.x() / p.z() + camera.cx_px);
    const float v = static_cast<float>(camera.fy_px * p.y() / p.z() + camera.cy_px);
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
  }
  const int x0 = std::max(0, static_cast<int>(std::floor(u0))), y0 = std::max(0, static_cast<int>(std::floor(v0)));
  const int x1 = std::min(camera.width - 1, static_cast<int>(std::ceil(u1)));
  const int y1 = std::min(camera.height - 1, static_cast<int>(std::ceil(v1)));
  if (x1 < x0 || y1 < y0) return {cv::Rect(), 0};
  CameraIntrinsics crop = camera;
  crop.width = x1 - x0 + 1, crop.height = y1 - y0 + 1, crop.cx_px -= x0, crop.cy_px -= y0;
  auto [box, count] = MaskExtent(Render({{&object_world, 1}}, crop, T_world_camera, {.color = false}).instance != 0);
  if (count > 0) box += cv::Point(x0, y0);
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
  std::tie(record.bbox_visib, record.px_count_visib) = MaskExtent(visible);
  std::tie(record.bbox_obj, record.px_count_all) = UnoccludedExtent(scene.object_world, camera, T_world_camera);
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
