#include "datasets/RobotScan.hpp"

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Text.hpp"
#include "datasets/internal/JsonRigid.hpp"

namespace keyshape {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string Degrees(double radians) { return FormatDouble(std::round(radians * 180 / std::numbers::pi * 1000) / 1000); }

}  // namespace

fs::path JointsPath(const fs::path& scan) { return scan / "joints.txt"; }
fs::path HandEyePath(const fs::path& scan) { return scan / "hand_eye.json"; }

KinematicChain LoadRobot(const fs::path& scan, const RobotInfo& robot) {
  const bool is_file = fs::path(robot.model).extension() == ".urdf";
  if (is_file) {
    const fs::path urdf = scan / robot.model;
    if (robot.flange_link.empty()) throw InputError(scan / "scan.json", "robot.flange_link is needed with a URDF file");
    return KinematicChain::FromUrdfFile(urdf, robot.base_link, robot.flange_link);
  }
  const auto names = KinematicChain::BuiltinNames();
  if (std::find(names.begin(), names.end(), robot.model) == names.end()) {
    std::string known;
    for (const auto& name : names) known += (known.empty() ? "" : ", ") + name;
    throw InputError(scan / "scan.json", "robot.model '" + robot.model + "' is neither a built-in robot (" + known +
                                             ") nor a .urdf file in the scan folder");
  }
  const std::string base = robot.base_link.empty() ? KinematicChain::BuiltinBaseLink(robot.model) : robot.base_link;
  const std::string flange = robot.flange_link.empty() ? KinematicChain::BuiltinFlangeLink(robot.model) : robot.flange_link;
  return KinematicChain::FromUrdfText(KinematicChain::BuiltinUrdf(robot.model), "built-in robot " + robot.model, base,
                                      flange);
}

std::vector<JointSample> ReadJointLog(const fs::path& path, const KinematicChain& chain, int frames) {
  std::ifstream in(path);
  if (!in) throw InputError(path, fs::exists(path) ? "cannot open" : "file not found (a robot scan needs its joint log)");
  std::vector<JointSample> samples;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const auto tokens = SplitWhitespace(line);
    if (tokens.empty() || tokens.front().front() == '#') continue;
    const int frame = static_cast<int>(samples.size());
    const auto where = [&] { return "line " + std::to_string(line_number) + ": "; };
    if (frame >= frames) throw InputError(path, frame, where() + "more joint samples than the scan's " + std::to_string(frames) + " frames");
    if (static_cast<int>(tokens.size()) != 2 + chain.dof()) {
      throw InputError(path, frame, where() + std::to_string(tokens.size() - std::min<size_t>(tokens.size(), 2)) +
                                        " joint angles, the robot has " + std::to_string(chain.dof()) +
                                        " (\"index time q1 ... q" + std::to_string(chain.dof()) + "\")");
    }
    std::vector<double> numbers;
    for (const auto token : tokens) {
      const auto value = ParseDouble(token);
      if (!value || !std::isfinite(*value)) throw InputError(path, frame, where() + "'" + std::string(token) + "' is not a finite number");
      numbers.push_back(*value);
    }
    if (numbers[0] != frame) {
      throw InputError(path, frame, where() + "frame index " + FormatDouble(numbers[0]) + ", expected " + std::to_string(frame));
    }
    JointSample sample{frame, numbers[1], Eigen::Map<const Eigen::VectorXd>(numbers.data() + 2, chain.dof())};
    if (const int j = chain.FirstOutOfLimits(sample.q); j >= 0) {
      const auto& joint = chain.joints()[j];
      throw InputError(path, frame, where() + "joint " + joint.name + " at " + Degrees(sample.q[j]) +
                                        " degrees is outside its limits [" + Degrees(joint.lower) + ", " +
                                        Degrees(joint.upper) + "]");
    }
    samples.push_back(std::move(sample));
  }
  if (static_cast<int>(samples.size()) != frames) {
    throw InputError(path, "has " + std::to_string(samples.size()) + " joint samples for " + std::to_string(frames) + " frames");
  }
  return samples;
}

void WriteJointLog(const fs::path& path, const std::vector<JointSample>& samples) {
  std::ostringstream out;
  out << "# index time_s q1 ... qN (radians)\n";
  for (const auto& sample : samples) {
    out << sample.index << ' ' << FormatDouble(sample.time_s);
    for (const double q : sample.q) out << ' ' << FormatDouble(q);
    out << '\n';
  }
  WriteFileAtomic(path, out.str());
}

HandEye ReadHandEye(const fs::path& path, int dof) {
  if (!fs::is_regular_file(path)) throw InputError(path, "file not found (a robot scan needs its hand-eye calibration)");
  json file;
  try {
    file = json::parse(ReadFileBytes(path));
  } catch (const json::exception& error) {
    throw InputError(path, std::string("not valid JSON: ") + error.what());
  }
  if (!file.is_object()) throw InputError(path, "expected a JSON object");
  if (file.value("format", json()) != kHandEyeFormat) {
    throw InputError(path, std::string("format is not '") + kHandEyeFormat + "'");
  }
  if (!file.contains("T_flange_camera")) throw InputError(path, "missing field 'T_flange_camera'");
  HandEye hand_eye;
  hand_eye.T_flange_camera = internal::ParseRigid(file["T_flange_camera"], "T_flange_camera", path);
  if (file.contains("joint_offsets_rad")) {
    const auto& offsets = file["joint_offsets_rad"];
    if (!offsets.is_array() || static_cast<int>(offsets.size()) != dof) {
      throw InputError(path, "field 'joint_offsets_rad' must hold " + std::to_string(dof) + " numbers, one per joint");
    }
    hand_eye.joint_offsets_rad.resize(dof);
    for (int j = 0; j < dof; ++j) {
      if (!offsets[j].is_number() || !std::isfinite(offsets[j].get<double>())) {
        throw InputError(path, "field 'joint_offsets_rad' holds a non-finite or non-number entry");
      }
      hand_eye.joint_offsets_rad[j] = offsets[j].get<double>();
    }
  }
  if (file.contains("source") && file["source"].is_string()) hand_eye.source = file["source"].get<std::string>();
  return hand_eye;
}

void WriteHandEye(const fs::path& path, const HandEye& hand_eye) {
  json file = {{"format", kHandEyeFormat}, {"version", 1}, {"T_flange_camera", internal::RigidJson(hand_eye.T_flange_camera)}};
  if (hand_eye.joint_offsets_rad.size() > 0) {
    file["joint_offsets_rad"] = std::vector<double>(hand_eye.joint_offsets_rad.begin(), hand_eye.joint_offsets_rad.end());
  }
  if (!hand_eye.source.empty()) file["source"] = hand_eye.source;
  if (!hand_eye.calibration.empty()) file["calibration"] = hand_eye.calibration;
  WriteFileAtomic(path, file.dump(2) + "\n");
}

std::vector<Eigen::Isometry3d> RobotScan::FlangePoses(const Eigen::VectorXd& joint_offsets_rad) const {
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(joints.size());
  for (const auto& sample : joints) {
    poses.push_back(T_world_base * chain.Forward(joint_offsets_rad.size() ? Eigen::VectorXd(sample.q + joint_offsets_rad) : sample.q));
  }
  return poses;
}

std::vector<Eigen::Isometry3d> RobotScan::CameraPoses(const HandEye& calibration) const {
  auto poses = FlangePoses(calibration.joint_offsets_rad);
  for (auto& pose : poses) pose = pose * calibration.T_flange_camera;
  return poses;
}

RobotScan ReadRobotScan(const fs::path& scan, const ScanInfo& info) {
  KS_THROW_UNLESS(info.robot.has_value());
  RobotScan robot{LoadRobot(scan, *info.robot), Eigen::Isometry3d(info.robot->T_world_base), {}, {}};
  robot.joints = ReadJointLog(JointsPath(scan), robot.chain, info.frames);
  robot.hand_eye = ReadHandEye(HandEyePath(scan), robot.chain.dof());
  return robot;
}

}  // namespace keyshape
