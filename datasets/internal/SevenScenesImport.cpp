// 7-Scenes layout (one sequence folder): frame-NNNNNN.color.{png,jpg}, frame-NNNNNN.depth.png (mm, 0 invalid),
// frame-NNNNNN.pose.txt (4x4 row-major camera-to-world), camera-intrinsics.txt (3x3 K).
#include <algorithm>
#include <regex>

#include "datasets/Error.hpp"
#include "datasets/Pose.hpp"
#include "datasets/internal/ImportFormats.hpp"

namespace keyshape::internal {
namespace fs = std::filesystem;
namespace {

CameraIntrinsics ReadIntrinsicsMatrix(const fs::path& path) {
  const auto k = ReadNumbers(path);
  if (k.size() != 9) throw InputError(path, "expected the 9 numbers of a 3x3 camera matrix, got " + std::to_string(k.size()));
  CameraIntrinsics camera;
  camera.fx_px = k[0], camera.cx_px = k[2], camera.fy_px = k[4], camera.cy_px = k[5];
  if (k[1] != 0 || k[3] != 0 || k[6] != 0 || k[7] != 0 || k[8] != 1) {
    throw InputError(path, "not a pinhole camera matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  return camera;
}

}  // namespace

ImportPlan PlanSevenScenesImport(const ImportConfig& config) {
  ImportPlan plan = StartPlan(config, 1000.0, "odometry");
  plan.max_depth_is_invalid = true;
  const fs::path camera_path = Resolve(config.input, config.camera_file.empty() ? "camera-intrinsics.txt" : config.camera_file);
  if (!config.intrinsics) plan.info.camera = ReadIntrinsicsMatrix(camera_path);

  const std::regex depth_name(R"(frame-(\d+)\.depth\.png)");
  std::vector<std::pair<long, fs::path>> depths;
  for (const auto& entry : fs::directory_iterator(config.input)) {
    std::smatch match;
    const std::string name = entry.path().filename().string();
    if (!std::regex_match(name, match, depth_name)) continue;
    if (match[1].length() > 9) throw InputError(entry.path(), "frame number has more than 9 digits");
    depths.emplace_back(std::stol(match[1]), entry.path());
  }
  std::sort(depths.begin(), depths.end());
  for (const auto& [number, depth] : depths) {
    const std::string stem = depth.filename().string().substr(0, depth.filename().string().size() - 10);  // "frame-N"
    fs::path color = config.input / (stem + ".color.png");
    if (!fs::exists(color)) color = config.input / (stem + ".color.jpg");
    if (!fs::exists(color)) throw InputError(config.input / (stem + ".color.png"), number, "colour image not found");
    const fs::path pose_path = config.input / (stem + ".pose.txt");
    try {
      plan.frames.push_back({color, depth, RigidFromRowMajor(ReadNumbers(pose_path))});
    } catch (const std::invalid_argument& error) {
      throw InputError(pose_path, number, error.what());
    }
  }
  FinishCamera(config, plan);
  plan.info.source = DescribeSource(config, "");
  return plan;
}

}  // namespace keyshape::internal
