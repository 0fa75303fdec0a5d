#include "datasets/Scan.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdint>
#include <set>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Json.hpp"
#include "datasets/Image.hpp"
#include "datasets/Pose.hpp"
#include "datasets/RobotScan.hpp"
#include "datasets/Text.hpp"
#include "datasets/internal/JsonRigid.hpp"

namespace keyshape {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::set<std::string> kPoseSources = {"kinematics", "mocap", "odometry", "truth"};

std::string FrameName(int index, const char* extension) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d%s", index, extension);
  return name;
}

template <typename T>
T Field(const json& object, const std::string& key, const std::string& prefix, const fs::path& path) {
  const auto it = object.find(key);
  if (it == object.end()) throw InputError(path, "missing field '" + prefix + key + "'");
  if constexpr (std::is_same_v<T, int>) {
    try {
      return JsonInt(*it);
    } catch (const json::exception&) {
      throw InputError(path, "field '" + prefix + key + "' must be an integer, got " + it->dump());
    }
  }
  try {
    return it->get<T>();
  } catch (const json::exception&) {
    throw InputError(path, "field '" + prefix + key + "' has the wrong type: " + it->dump());
  }
}

CameraIntrinsics ParseCamera(const json& camera, const fs::path& path) {
  if (!camera.is_object()) throw InputError(path, "field 'camera' must be an object");
  CameraIntrinsics intrinsics;
  intrinsics.width = Field<int>(camera, "width", "camera.", path);
  intrinsics.height = Field<int>(camera, "height", "camera.", path);
  intrinsics.fx_px = Field<double>(camera, "fx", "camera.", path);
  intrinsics.fy_px = Field<double>(camera, "fy", "camera.", path);
  intrinsics.cx_px = Field<double>(camera, "cx", "camera.", path);
  intrinsics.cy_px = Field<double>(camera, "cy", "camera.", path);
  if (camera.contains("distortion")) {
    const auto distortion = Field<std::vector<double>>(camera, "distortion", "camera.", path);
    if (distortion.size() != 5) {
      throw InputError(path, "field 'camera.distortion' needs 5 numbers [k1,k2,p1,p2,k3], got " +
                                 std::to_string(distortion.size()));
    }
    std::copy(distortion.begin(), distortion.end(), intrinsics.distortion.begin());
  }
  try {
    intrinsics.Validate();
  } catch (const std::invalid_argument& error) {
    throw InputError(path, std::string("invalid camera: ") + error.what());
  }
  return intrinsics;
}

RobotInfo ParseRobot(const json& robot, const fs::path& path) {
  if (!robot.is_object()) throw InputError(path, "field 'robot' must be an object");
  RobotInfo info;
  info.model = Field<std::string>(robot, "model", "robot.", path);
  if (info.model.empty()) throw InputError(path, "field 'robot.model' is empty (a built-in robot or a .urdf file)");
  if (robot.contains("base_link")) info.base_link = Field<std::string>(robot, "base_link", "robot.", path);
  if (robot.contains("flange_link")) info.flange_link = Field<std::string>(robot, "flange_link", "robot.", path);
  if (robot.contains("T_world_base")) {
    info.T_world_base = internal::ParseRigid(robot["T_world_base"], "robot.T_world_base", path).matrix();
  }
  return info;
}

}  // namespace

void ScanInfo::Validate() const {
  camera.Validate();
  KS_THROW_UNLESS(std::isfinite(depth_scale) && depth_scale > 0, depth_scale);
  KS_THROW_UNLESS(frames >= 0, frames);
  KS_THROW_UNLESS(grid_extent_m == 0 || (grid_extent_m > 0 && grid_extent_m < 10), grid_extent_m);
  KS_THROW_UNLESS(kPoseSources.count(pose_source) == 1, pose_source);
  KS_THROW_UNLESS(!robot || (pose_source == "kinematics" && !robot->model.empty()), pose_source);
}

std::string FormatScanJson(const ScanInfo& info) {
  info.Validate();
  const auto& c = info.camera;
  json camera = {{"width", c.width}, {"height", c.height}, {"fx", c.fx_px}, {"fy", c.fy_px},
                 {"cx", c.cx_px},    {"cy", c.cy_px},       {"distortion", c.distortion},
                 {"depth_scale", info.depth_scale}};
  json scan = {{"format", kScanFormat}, {"version", kScanVersion}, {"camera", camera},
               {"frames", info.frames}, {"pose_source", info.pose_source}};
  if (!info.category.empty()) scan["category"] = info.category;
  if (!info.source.empty()) scan["source"] = info.source;
  if (!info.instance.empty()) scan["instance"] = info.instance;
  if (!info.object_model.empty()) scan["object_model"] = info.object_model;
  if (info.grid_extent_m > 0) scan["grid_extent_m"] = info.grid_extent_m;
  if (info.robot) {
    const auto& robot = *info.robot;
    scan["robot"] = {{"model", robot.model}, {"base_link", robot.base_link}, {"flange_link", robot.flange_link},
                     {"T_world_base", internal::RigidJson(Eigen::Isometry3d(robot.T_world_base))}};
  }
  return scan.dump(2) + "\n";
}

ScanInfo ParseScanJson(const std::string& text, const fs::path& path) {
  json scan;
  try {
    scan = json::parse(text);
  } catch (const json::exception& error) {
    throw InputError(path, std::string("not valid JSON: ") + error.what());
  }
  if (!scan.is_object()) throw InputError(path, "expected a JSON object");
  const auto format = Field<std::string>(scan, "format", "", path);
  if (format != kScanFormat) throw InputError(path, "format is '" + format + "', expected '" + kScanFormat + "'");
  const int version = Field<int>(scan, "version", "", path);
  if (version != kScanVersion) {
    throw InputError(path, "unsupported scan version " + std::to_string(version) + " (this keyshape reads version " +
                               std::to_string(kScanVersion) + ")");
  }
  ScanInfo info;
  info.camera = ParseCamera(Field<json>(scan, "camera", "", path), path);
  info.depth_scale = Field<double>(scan["camera"], "depth_scale", "camera.", path);
  if (!(std::isfinite(info.depth_scale) && info.depth_scale > 0)) {
    throw InputError(path, "camera.depth_scale must be positive, got " + FormatDouble(info.depth_scale));
  }
  info.frames = Field<int>(scan, "frames", "", path);
  if (info.frames < 0) throw InputError(path, "frames must not be negative, got " + std::to_string(info.frames));
  info.pose_source = Field<std::string>(scan, "pose_source", "", path);
  if (kPoseSources.count(info.pose_source) == 0) {
    throw InputError(path, "pose_source '" + info.pose_source + "' is not kinematics, mocap, odometry or truth");
  }
  if (scan.contains("category")) info.category = Field<std::string>(scan, "category", "", path);
  if (scan.contains("source")) info.source = Field<std::string>(scan, "source", "", path);
  if (scan.contains("instance")) info.instance = Field<std::string>(scan, "instance", "", path);
  if (scan.contains("object_model")) info.object_model = Field<std::string>(scan, "object_model", "", path);
  if (scan.contains("grid_extent_m")) {
    info.grid_extent_m = Field<double>(scan, "grid_extent_m", "", path);
    if (!(info.grid_extent_m > 0 && info.grid_extent_m < 10)) {
      throw InputError(path, "grid_extent_m must be positive metres under 10, got " + FormatDouble(info.grid_extent_m));
    }
  }
  if (scan.contains("robot")) info.robot = ParseRobot(Field<json>(scan, "robot", "", path), path);
  if (info.robot && info.pose_source != "kinematics") {
    throw InputError(path, "a scan with a \"robot\" has pose_source kinematics, not " + info.pose_source);
  }
  return info;
}

fs::path ColorPath(const fs::path& scan, int index) { return scan / "rgb" / FrameName(index, ".png"); }
fs::path DepthPath(const fs::path& scan, int index) { return scan / "depth" / FrameName(index, ".png"); }

ScanReader::ScanReader(const fs::path& scan) : path_(scan) {
  std::error_code error;
  if (!fs::is_directory(scan, error)) throw InputError(scan, "scan folder not found");
  const fs::path json_path = scan / "scan.json";
  info_ = ParseScanJson(ReadFileBytes(json_path), json_path);
  if (info_.robot) {
    poses_ = ReadRobotScan(scan, info_).CameraPoses();
    CheckFrameFiles();
    return;
  }
  const fs::path poses_path = scan / "poses.txt";
  const auto poses = ReadTumTrajectory(poses_path);
  if (static_cast<int>(poses.size()) != info_.frames) {
    throw InputError(poses_path, "has " + std::to_string(poses.size()) + " poses for " +
                                     std::to_string(info_.frames) + " frames");
  }
  for (int i = 0; i < info_.frames; ++i) {
    if (poses[i].stamp != i) {
      throw InputError(poses_path, i, "pose line " + std::to_string(i + 1) + " has frame index " +
                                          FormatDouble(poses[i].stamp) + ", expected " + std::to_string(i));
    }
    poses_.push_back(poses[i].T_world_camera);
  }
  CheckFrameFiles();
}

void ScanReader::CheckFrameFiles() const {
  std::error_code error;
  for (int i = 0; i < info_.frames; ++i) {
    for (const fs::path& file : {ColorPath(path_, i), DepthPath(path_, i)}) {
      if (!fs::is_regular_file(file, error)) throw InputError(file, i, "frame file is missing");
    }
  }
}

ScanReader ScanReader::WithPoses(std::vector<Eigen::Isometry3d> poses) const {
  KS_THROW_UNLESS(static_cast<int>(poses.size()) == size(), poses.size(), size());
  ScanReader copy = *this;
  copy.poses_ = std::move(poses);
  return copy;
}

namespace {
void CheckSize(const cv::Mat& image, const CameraIntrinsics& camera, const fs::path& file, int index) {
  const cv::Size camera_size(camera.width, camera.height);
  if (image.size() != camera_size) {
    throw InputError(file, index, "image is " + SizeText(image.size()) + ", the camera is " + SizeText(camera_size));
  }
}
}  // namespace

cv::Mat ScanReader::ReadDepth(int index) const {
  KS_THROW_UNLESS(index >= 0 && index < size(), index, size());
  const fs::path depth_path = DepthPath(path_, index);
  cv::Mat depth_m = ReadDepthImage(depth_path, info_.depth_scale, index);
  CheckSize(depth_m, info_.camera, depth_path, index);
  return depth_m;
}

RgbdFrame ScanReader::ReadFrame(int index) const {
  KS_THROW_UNLESS(index >= 0 && index < size(), index, size());
  RgbdFrame frame;
  const fs::path color_path = ColorPath(path_, index);
  frame.color_bgr = ReadColorImage(color_path, index);
  CheckSize(frame.color_bgr, info_.camera, color_path, index);
  frame.depth_m = ReadDepth(index);
  return frame;
}

bool ScanIsUpToDate(const fs::path& scan, const ScanInfo& info) {
  try {
    return ScanReader(scan).info() == info;
  } catch (const InputError&) {
    return false;
  }
}

ScanWriter::ScanWriter(const fs::path& scan, ScanInfo info, std::vector<Eigen::Isometry3d> poses, bool overwrite)
    : scan_(scan), staging_(scan.string() + ".partial"), info_(std::move(info)), poses_(std::move(poses)),
      overwrite_(overwrite) {
  info_.frames = static_cast<int>(poses_.size());
  info_.Validate();
  std::error_code error;
  if (fs::exists(scan_, error) && !overwrite_) throw InputError(scan_, "output already exists");
  const std::string header = FormatScanJson(info_);
  if (fs::exists(staging_, error)) {
    std::string staged;
    try {
      staged = ReadFileBytes(staging_ / "scan.json");
    } catch (const InputError&) {
    }
    if (staged != header) fs::remove_all(staging_);
  }
  // Temporary files of a write that a kill cut short are never valid frames.
  if (fs::is_directory(staging_, error)) {
    std::vector<fs::path> temporary;
    for (const auto& entry : fs::recursive_directory_iterator(staging_)) {
      if (entry.path().filename().string().find(kTemporaryMarker) != std::string::npos) temporary.push_back(entry.path());
    }
    for (const auto& path : temporary) fs::remove(path, error);
  }
  fs::create_directories(staging_ / "rgb");
  fs::create_directories(staging_ / "depth");
  std::vector<StampedPose> stamped;
  for (size_t i = 0; i < poses_.size(); ++i) stamped.push_back({static_cast<double>(i), poses_[i]});
  WriteTumTrajectory(staging_ / "poses.txt", stamped);
  WriteFileAtomic(staging_ / "scan.json", header);
}

ScanWriter::~ScanWriter() = default;

bool ScanWriter::HasFrame(int index) const {
  std::error_code error;
  return fs::is_regular_file(ColorPath(staging_, index), error) && fs::is_regular_file(DepthPath(staging_, index), error);
}

void ScanWriter::WriteFrame(int index, const RgbdFrame& frame) {
  KS_THROW_UNLESS(!done_);
  KS_THROW_UNLESS(index >= 0 && index < info_.frames, index, info_.frames);
  const cv::Size camera_size(info_.camera.width, info_.camera.height);
  KS_THROW_UNLESS(frame.color_bgr.size() == camera_size && frame.depth_m.size() == camera_size,
                  frame.color_bgr.cols, frame.color_bgr.rows, frame.depth_m.cols, frame.depth_m.rows,
                  camera_size.width, camera_size.height);
  // Colour first, depth last: HasFrame() tests both, so a frame cut off between the two is written again.
  WriteFileAtomic(ColorPath(staging_, index), EncodeColorPng(frame.color_bgr));
  WriteFileAtomic(DepthPath(staging_, index), EncodeDepthPng(frame.depth_m, info_.depth_scale));
}

void ScanWriter::Finish() {
  KS_THROW_UNLESS(!done_);
  for (int i = 0; i < info_.frames; ++i) KS_THROW_UNLESS(HasFrame(i), i);
  std::error_code error;
  if (fs::exists(scan_, error)) {
    KS_THROW_UNLESS(overwrite_, scan_.string());
    const fs::path old = scan_.string() + ".old-" + std::to_string(::getpid());
    fs::rename(scan_, old);
    fs::rename(staging_, scan_);
    fs::remove_all(old);
  } else {
    fs::rename(staging_, scan_);
  }
  done_ = true;
}

void ScanWriter::Abandon() {
  std::error_code error;
  fs::remove_all(staging_, error);
  done_ = true;
}

}  // namespace keyshape
