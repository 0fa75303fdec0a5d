// TUM RGB-D layout: rgb.txt / depth.txt ("stamp file"), a ground-truth trajectory ("stamp tx ty tz qx qy qz qw"),
// depth PNGs at 5000 per metre; intrinsics from a flag, an OpenCV/ORB-SLAM YAML, or the freiburg defaults.
#include <fstream>
#include <optional>

#include <opencv2/core.hpp>

#include "datasets/Associate.hpp"
#include "datasets/Error.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Text.hpp"
#include "datasets/Yaml.hpp"
#include "datasets/internal/ImportFormats.hpp"

namespace keyshape::internal {
namespace fs = std::filesystem;
namespace {

struct StampedFile {
  double stamp;
  fs::path file;
};

std::vector<StampedFile> ReadFileList(const fs::path& folder, const fs::path& list) {
  std::ifstream in(list);
  if (!in) throw InputError(list, fs::exists(list) ? "cannot open" : "file list not found");
  std::vector<StampedFile> files;
  std::string line;
  for (int line_number = 1; std::getline(in, line); ++line_number) {
    const auto tokens = SplitWhitespace(line);
    if (tokens.empty() || tokens.front().front() == '#') continue;
    const auto stamp = ParseDouble(tokens.front());
    if (tokens.size() < 2 || !stamp) {
      throw InputError(list, "line " + std::to_string(line_number) + ": expected \"timestamp filename\"");
    }
    files.push_back({*stamp, folder / std::string(tokens[1])});
  }
  return files;
}

/// The published calibration of the three TUM Kinects (vision.in.tum.de, "File Formats"), by folder name.
std::optional<CameraIntrinsics> FreiburgDefaults(const fs::path& input) {
  const std::string name = fs::absolute(input).lexically_normal().string();
  CameraIntrinsics camera;
  if (name.find("freiburg1") != std::string::npos) {
    camera.fx_px = 517.3, camera.fy_px = 516.5, camera.cx_px = 318.6, camera.cy_px = 255.3;
    camera.distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};
  } else if (name.find("freiburg2") != std::string::npos) {
    camera.fx_px = 520.9, camera.fy_px = 521.0, camera.cx_px = 325.1, camera.cy_px = 249.7;
    camera.distortion = {0.2312, -0.7849, -0.0033, -0.0001, 0.9172};
  } else if (name.find("freiburg3") != std::string::npos) {
    camera.fx_px = 535.4, camera.fy_px = 539.2, camera.cx_px = 320.1, camera.cy_px = 247.6;
  } else {
    return std::nullopt;
  }
  return camera;
}

/// The single *.yaml / *.yml in the folder, when there is exactly one.
std::optional<fs::path> FindSettingsFile(const fs::path& input) {
  std::vector<fs::path> found;
  for (const auto& entry : fs::directory_iterator(input)) {
    const auto extension = entry.path().extension();
    if (entry.is_regular_file() && (extension == ".yaml" || extension == ".yml")) found.push_back(entry.path());
  }
  if (found.size() == 1) return found.front();
  return std::nullopt;
}

/// Camera.fx/fy/cx/cy (+ k1 k2 p1 p2 k3, width, height) and DepthMapFactor of an ORB-SLAM style settings file.
CameraIntrinsics ReadSettings(const fs::path& path, std::optional<double>& depth_scale) {
  CameraIntrinsics camera;
  if (!fs::is_regular_file(path)) throw InputError(path, "file not found");  // before OpenCV logs its own complaint
  const cv::FileStorage settings = ReadYaml(path);
  try {
    auto number = [&](const char* key, std::optional<double> fallback) {
      const cv::FileNode node = settings[key];
      if (node.isNone()) {
        if (fallback) return *fallback;
        throw InputError(path, std::string("missing ") + key);
      }
      if (!node.isReal() && !node.isInt()) throw InputError(path, std::string(key) + " is not a number");
      return static_cast<double>(node.real());
    };
    camera.fx_px = number("Camera.fx", std::nullopt);
    camera.fy_px = number("Camera.fy", std::nullopt);
    camera.cx_px = number("Camera.cx", std::nullopt);
    camera.cy_px = number("Camera.cy", std::nullopt);
    camera.distortion = {number("Camera.k1", 0.0), number("Camera.k2", 0.0), number("Camera.p1", 0.0),
                         number("Camera.p2", 0.0), number("Camera.k3", 0.0)};
    if (!depth_scale && !settings["DepthMapFactor"].isNone()) {
      depth_scale = number("DepthMapFactor", std::nullopt);
      if (!(*depth_scale > 0)) throw InputError(path, "DepthMapFactor must be positive, got " + FormatDouble(*depth_scale));
    }
  } catch (const cv::Exception& error) {
    throw InputError(path, "cannot parse settings file: " + error.err);
  }
  return camera;
}

CameraIntrinsics TumCamera(const ImportConfig& config, std::optional<double>& depth_scale) {
  if (!config.camera_file.empty()) return ReadSettings(Resolve(config.input, config.camera_file), depth_scale);
  if (config.intrinsics) return CameraIntrinsics{};  // filled from the flag by FinishCamera
  if (const auto settings = FindSettingsFile(config.input)) return ReadSettings(*settings, depth_scale);
  if (const auto defaults = FreiburgDefaults(config.input)) return *defaults;
  throw InputError(config.input, "no intrinsics: pass --intrinsics fx,fy,cx,cy or --camera SETTINGS.yaml");
}

std::vector<double> Stamps(const std::vector<StampedFile>& files) {
  std::vector<double> stamps;
  for (const auto& f : files) stamps.push_back(f.stamp);
  return stamps;
}

}  // namespace

ImportPlan PlanTumImport(const ImportConfig& config) {
  const fs::path poses_path = Resolve(config.input, config.poses_file.empty() ? "groundtruth.txt" : config.poses_file);
  const auto colors = ReadFileList(config.input, config.input / "rgb.txt");
  const auto depths = ReadFileList(config.input, config.input / "depth.txt");
  const auto truth = ReadTumTrajectory(poses_path);
  if (truth.empty()) throw InputError(poses_path, "trajectory is empty");

  std::optional<double> depth_scale = config.depth_scale;  // a settings file's DepthMapFactor fills it
  const CameraIntrinsics camera = TumCamera(config, depth_scale);
  ImportPlan plan = StartPlan(config, depth_scale.value_or(5000.0), "mocap");
  plan.info.camera = camera;

  if (config.associate == "index") {
    if (colors.size() != depths.size() || truth.size() != depths.size()) {
      throw InputError(poses_path, "--associate index needs as many lines in each list: " +
                                       std::to_string(colors.size()) + " colour, " + std::to_string(depths.size()) +
                                       " depth, " + std::to_string(truth.size()) + " poses");
    }
    for (size_t i = 0; i < depths.size(); ++i) plan.frames.push_back({colors[i].file, depths[i].file, truth[i].T_world_camera});
  } else {
    // As associate.py: depth to colour, then the associated depth stamps to the ground truth.
    const auto color_pairs = AssociateByTimestamp(Stamps(depths), Stamps(colors), config.max_time_difference_s);
    std::vector<double> paired_stamps;
    for (const auto& [d, c] : color_pairs) paired_stamps.push_back(depths[d].stamp);
    std::vector<double> truth_stamps;
    for (const auto& pose : truth) truth_stamps.push_back(pose.stamp);
    const auto pose_pairs = AssociateByTimestamp(paired_stamps, truth_stamps, config.max_time_difference_s);
    if (pose_pairs.empty()) {
      throw InputError(poses_path, "no depth frame has a pose within " + FormatDouble(config.max_time_difference_s) +
                                       " s (depth stamps " + FormatDouble(depths.empty() ? 0 : depths.front().stamp) +
                                       "..., poses " + FormatDouble(truth.front().stamp) +
                                       "...); if the lists are in the same order, pass --associate index");
    }
    for (const auto& [p, t] : pose_pairs) {
      const auto [d, c] = color_pairs[p];
      plan.frames.push_back({colors[c].file, depths[d].file, truth[t].T_world_camera});
    }
    const size_t skipped = depths.size() - plan.frames.size();
    if (skipped > 0) plan.notes.push_back(std::to_string(skipped) + " depth frames had no colour or pose within " +
                                          FormatDouble(config.max_time_difference_s) + " s and were left out");
  }
  FinishCamera(config, plan);
  plan.info.source = DescribeSource(config, "poses " + poses_path.filename().string() + ", associate " + config.associate);
  return plan;
}

}  // namespace keyshape::internal
