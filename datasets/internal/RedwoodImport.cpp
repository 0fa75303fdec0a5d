// Redwood / Open3D layout: color/*.jpg|png and depth/*.png (mm) paired by rgbd.match or by file stem,
// a .log trajectory ("i j n" then 4 rows of a 4x4 camera-to-world matrix per frame), an Open3D camera JSON.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Text.hpp"
#include "datasets/internal/ImportFormats.hpp"

namespace keyshape::internal {
namespace fs = std::filesystem;
namespace {

/// Open3D's PinholeCameraIntrinsic JSON: width, height, intrinsic_matrix (3x3, column-major).
CameraIntrinsics ReadOpen3dCamera(const fs::path& path) {
  nlohmann::json camera;
  try {
    camera = nlohmann::json::parse(ReadFileBytes(path));
    const auto k = camera.at("intrinsic_matrix").get<std::vector<double>>();
    if (k.size() != 9) throw InputError(path, "intrinsic_matrix needs 9 numbers, got " + std::to_string(k.size()));
    CameraIntrinsics intrinsics;
    intrinsics.fx_px = k[0], intrinsics.fy_px = k[4], intrinsics.cx_px = k[6], intrinsics.cy_px = k[7];
    return intrinsics;
  } catch (const nlohmann::json::exception& error) {
    throw InputError(path, std::string("not an Open3D camera JSON: ") + error.what());
  }
}

fs::path FindCameraFile(const ImportConfig& config) {
  if (!config.camera_file.empty()) return Resolve(config.input, config.camera_file);
  std::vector<fs::path> found;
  for (const auto& entry : fs::directory_iterator(config.input)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("camera", 0) == 0 && entry.path().extension() == ".json") found.push_back(entry.path());
  }
  if (found.size() != 1) {
    throw InputError(config.input, "no single camera*.json: pass --camera FILE or --intrinsics fx,fy,cx,cy");
  }
  return found.front();
}

/// Frame id -> pose from a .log trajectory.
std::map<long, Eigen::Isometry3d> ReadLogTrajectory(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, fs::exists(path) ? "cannot open" : "trajectory not found");
  std::map<long, Eigen::Isometry3d> poses;
  std::string line;
  int line_number = 0;
  auto next_numbers = [&](size_t count) -> std::optional<std::vector<double>> {
    while (std::getline(in, line)) {
      ++line_number;
      const auto tokens = SplitWhitespace(line);
      if (tokens.empty()) continue;
      std::vector<double> numbers;
      for (auto token : tokens) {
        const auto value = ParseDouble(token);
        if (!value) throw InputError(path, "line " + std::to_string(line_number) + ": cannot parse '" + std::string(token) + "'");
        numbers.push_back(*value);
      }
      if (numbers.size() != count) {
        throw InputError(path, "line " + std::to_string(line_number) + ": expected " + std::to_string(count) +
                                   " numbers, got " + std::to_string(numbers.size()));
      }
      return numbers;
    }
    return std::nullopt;
  };
  while (const auto header = next_numbers(3)) {
    std::vector<double> matrix;
    for (int row = 0; row < 4; ++row) {
      const auto numbers = next_numbers(4);
      if (!numbers) throw InputError(path, "truncated: the matrix of frame " + FormatDouble((*header)[0]) + " is incomplete");
      matrix.insert(matrix.end(), numbers->begin(), numbers->end());
    }
    const double id_value = (*header)[0];
    if (!(id_value >= 0 && id_value < 1e9 && id_value == std::floor(id_value))) {
      throw InputError(path, "line " + std::to_string(line_number - 4) + ": frame id " + FormatDouble(id_value) +
                                 " is not a non-negative integer");
    }
    const long id = static_cast<long>(id_value);
    if (poses.count(id) > 0) throw InputError(path, id, "frame id appears twice in the trajectory");
    try {
      poses[id] = RigidFromRowMajor(matrix);
    } catch (const std::invalid_argument& error) {
      throw InputError(path, id, error.what());
    }
  }
  if (poses.empty()) throw InputError(path, "trajectory is empty");
  return poses;
}

/// (colour, depth) pairs in frame order: from rgbd.match when present, else colour and depth files of equal stem.
std::vector<std::pair<fs::path, fs::path>> PairFrames(const fs::path& input) {
  std::vector<std::pair<fs::path, fs::path>> pairs;
  const fs::path match = input / "rgbd.match";
  if (fs::exists(match)) {
    std::ifstream in(match);
    std::string line;
    while (std::getline(in, line)) {
      const auto tokens = SplitWhitespace(line);
      if (tokens.empty()) continue;
      if (tokens.size() != 2) throw InputError(match, "expected \"depth/FILE color/FILE\" per line");
      pairs.emplace_back(input / std::string(tokens[1]), input / std::string(tokens[0]));
    }
    return pairs;
  }
  std::map<std::string, fs::path> colors;
  if (fs::is_directory(input / "color")) {
    for (const auto& entry : fs::directory_iterator(input / "color")) colors[entry.path().stem().string()] = entry.path();
  }
  std::vector<fs::path> depths;
  if (fs::is_directory(input / "depth")) {
    for (const auto& entry : fs::directory_iterator(input / "depth")) depths.push_back(entry.path());
  }
  std::sort(depths.begin(), depths.end());
  for (const auto& depth : depths) {
    if (const auto it = colors.find(depth.stem().string()); it != colors.end()) pairs.emplace_back(it->second, depth);
  }
  return pairs;
}

}  // namespace

ImportPlan PlanRedwoodImport(const ImportConfig& config) {
  ImportPlan plan = StartPlan(config, 1000.0, "odometry");
  if (!config.intrinsics) plan.info.camera = ReadOpen3dCamera(FindCameraFile(config));
  const fs::path log_path = Resolve(config.input, config.poses_file.empty() ? "trajectory.log" : config.poses_file);
  const auto poses = ReadLogTrajectory(log_path);
  const auto pairs = PairFrames(config.input);
  if (pairs.empty()) throw InputError(config.input, "no colour/depth pairs in color/ and depth/");
  if (poses.size() < pairs.size()) {
    throw InputError(log_path, "has " + std::to_string(poses.size()) + " poses for " + std::to_string(pairs.size()) + " frames");
  }
  for (size_t i = 0; i < pairs.size(); ++i) {
    const auto pose = poses.find(static_cast<long>(i));
    if (pose == poses.end()) throw InputError(log_path, static_cast<int64_t>(i), "no pose for this frame");
    plan.frames.push_back({pairs[i].first, pairs[i].second, pose->second});
  }
  FinishCamera(config, plan);
  plan.info.source = DescribeSource(config, "poses " + log_path.filename().string());
  return plan;
}

}  // namespace keyshape::internal
