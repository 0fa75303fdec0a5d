// Robot scans: joints.txt + hand_eye.json + scan.json "robot" give the camera poses by forward kinematics, and each
// bad robot file is one InputError naming the file (and the frame).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "datasets/Error.hpp"
#include "datasets/Robot.hpp"
#include "datasets/RobotScan.hpp"
#include "datasets/Scan.hpp"
#include "tests/common/Fixtures.hpp"

namespace keyshape {
namespace {
namespace fs = std::filesystem;

constexpr double kDeg = std::numbers::pi / 180;

Eigen::Isometry3d Mount() {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(0.5 * std::numbers::pi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.06, 0.01, 0.04);
  return X;
}

/// A robot scan of `frames` synthetic frames on the iiwa14 at random joint angles within 80 % of the limits.
fs::path WriteRobotScan(const fs::path& path, int frames, std::vector<JointSample>& joints) {
  ScanInfo info;
  info.camera = test::SmallCamera();
  info.depth_scale = 5000;
  info.pose_source = "kinematics";
  RobotInfo robot;
  robot.model = "iiwa14";
  robot.T_world_base.topRightCorner<3, 1>() = Eigen::Vector3d(-0.4, 0.1, 0.0);
  info.robot = robot;
  const KinematicChain chain = LoadRobot(path, robot);
  std::mt19937 rng(7);
  joints.clear();
  for (int i = 0; i < frames; ++i) {
    Eigen::VectorXd q(chain.dof());
    for (int j = 0; j < chain.dof(); ++j) {
      q[j] = 0.8 * std::uniform_real_distribution<double>(chain.joints()[j].lower, chain.joints()[j].upper)(rng);
    }
    joints.push_back({i, 0.1 * i, q});
  }
  RobotScan kinematics{chain, Eigen::Isometry3d(robot.T_world_base), joints, {Mount(), {}, "test"}};
  ScanWriter writer(path, info, kinematics.CameraPoses());
  for (int i = 0; i < frames; ++i) {
    RgbdFrame frame;
    frame.color_bgr = test::SyntheticColor(info.camera, i);
    test::SyntheticDepthRaw(info.camera, i).convertTo(frame.depth_m, CV_32F, 1.0 / info.depth_scale);
    writer.WriteFrame(i, frame);
  }
  WriteJointLog(JointsPath(writer.staging_path()), joints);
  WriteHandEye(HandEyePath(writer.staging_path()), kinematics.hand_eye);
  writer.Finish();
  return path;
}

TEST(RobotScan, TheJointLogGivesThePosesByForwardKinematics) {
  std::vector<JointSample> joints;
  const fs::path scan = WriteRobotScan(test::TempDir() / "scan", 4, joints);
  const ScanReader reader(scan);
  ASSERT_TRUE(reader.info().robot.has_value());
  EXPECT_EQ(reader.info().robot->model, "iiwa14");
  const KinematicChain chain = LoadRobot(scan, *reader.info().robot);
  EXPECT_EQ(chain.tip_link(), "iiwa_link_ee_kuka");
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  T_world_base.translation() = Eigen::Vector3d(-0.4, 0.1, 0.0);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Isometry3d expected = T_world_base * chain.Forward(joints[i].q) * Mount();
    EXPECT_LT((reader.poses()[i].matrix() - expected.matrix()).cwiseAbs().maxCoeff(), 1e-12) << i;
  }
  // Poses follow hand_eye.json, not poses.txt: a new calibration moves every camera by it.
  HandEye moved{Mount(), {}, "moved"};
  moved.T_flange_camera.translation().x() += 0.01;
  WriteHandEye(HandEyePath(scan), moved);
  const ScanReader again(scan);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Isometry3d expected = T_world_base * chain.Forward(joints[i].q) * moved.T_flange_camera;
    EXPECT_LT((again.poses()[i].matrix() - expected.matrix()).cwiseAbs().maxCoeff(), 1e-12) << i;
  }
  // Joint offsets are added to every logged angle.
  moved.joint_offsets_rad = Eigen::VectorXd::Constant(7, 0.1 * kDeg);
  WriteHandEye(HandEyePath(scan), moved);
  const HandEye read = ReadHandEye(HandEyePath(scan), 7);
  EXPECT_EQ(read.joint_offsets_rad, moved.joint_offsets_rad);
  const ScanReader offset(scan);
  const Eigen::Isometry3d expected = T_world_base * chain.Forward(joints[2].q + moved.joint_offsets_rad) * moved.T_flange_camera;
  EXPECT_LT((offset.poses()[2].matrix() - expected.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RobotScan, BadRobotFilesNameTheFileAndTheFrame) {
  struct Case {
    std::string name;
    std::function<void(const fs::path&)> damage;
    std::string file, message;
    std::optional<int64_t> frame;
  };
  const auto replace_line = [](const fs::path& file, int line, const std::string& text) {
    std::string all = test::ReadText(file);
    size_t begin = 0;
    for (int k = 0; k < line; ++k) begin = all.find('\n', begin) + 1;
    all.replace(begin, all.find('\n', begin) - begin, text);
    test::WriteText(file, all);
  };
  const auto edit = [](const fs::path& file, const std::string& from, const std::string& to) {
    std::string text = test::ReadText(file);
    ASSERT_NE(text.find(from), std::string::npos) << from;
    text.replace(text.find(from), from.size(), to);
    test::WriteText(file, text);
  };
  const std::vector<Case> cases = {
      {"six angles", [&](const fs::path& scan) { replace_line(scan / "joints.txt", 3, "2 0.2 0 0 0 0 0 0"); },
       "joints.txt", "6 joint angles, the robot has 7", 2},
      {"angle beyond a limit", [&](const fs::path& scan) { replace_line(scan / "joints.txt", 2, "1 0.1 0 0 0 2.5 0 0 0"); },
       "joints.txt", "joint iiwa_joint_4 at 143.239 degrees is outside its limits [-120, 120]", 1},
      {"missing frame", [&](const fs::path& scan) { replace_line(scan / "joints.txt", 4, "# gone"); },
       "joints.txt", "has 3 joint samples for 4 frames", std::nullopt},
      {"NaN angle", [&](const fs::path& scan) { replace_line(scan / "joints.txt", 1, "0 0 0 nan 0 0 0 0 0"); },
       "joints.txt", "'nan' is not a finite number", 0},
      {"no joint log", [](const fs::path& scan) { fs::remove(scan / "joints.txt"); }, "joints.txt", "file not found",
       std::nullopt},
      {"scaled hand-eye", [&](const fs::path& scan) {
         HandEye bad = ReadHandEye(HandEyePath(scan), 7);
         bad.T_flange_camera.linear() *= 2;
         WriteHandEye(HandEyePath(scan), bad);
       }, "hand_eye.json", "field 'T_flange_camera' is not a rigid motion", std::nullopt},
      {"offsets of 6 joints", [&](const fs::path& scan) {
         HandEye bad = ReadHandEye(HandEyePath(scan), 7);
         bad.joint_offsets_rad = Eigen::VectorXd::Zero(6);
         WriteHandEye(HandEyePath(scan), bad);
       }, "hand_eye.json", "must hold 7 numbers", std::nullopt},
      {"unknown robot", [&](const fs::path& scan) { edit(scan / "scan.json", "\"iiwa14\"", "\"ur5\""); }, "scan.json",
       "robot.model 'ur5' is neither a built-in robot (iiwa14)", std::nullopt},
      {"URDF without the flange link", [&](const fs::path& scan) {
         test::WriteText(scan / "arm.urdf", R"(<robot name="arm"><link name="base"/><link name="upper"/>
           <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
           <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>)");
         edit(scan / "scan.json", "\"iiwa14\"", "\"arm.urdf\"");
         edit(scan / "scan.json", "\"flange_link\": \"\"", "\"flange_link\": \"tool0\"");
       }, "arm.urdf", "no link \"tool0\"", std::nullopt},
      {"robot with mocap poses", [&](const fs::path& scan) { edit(scan / "scan.json", "\"kinematics\"", "\"mocap\""); },
       "scan.json", "pose_source kinematics, not mocap", std::nullopt},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    std::vector<JointSample> joints;
    const fs::path scan = WriteRobotScan(test::TempDir() / "scan", 4, joints);
    c.damage(scan);
    try {
      ScanReader reader(scan);
      ADD_FAILURE() << "read";
    } catch (const InputError& error) {
      EXPECT_EQ(error.file().filename(), c.file) << error.what();
      EXPECT_NE(std::string(error.what()).find(c.message), std::string::npos) << error.what();
      EXPECT_EQ(error.frame(), c.frame) << error.what();
    }
    fs::remove_all(scan);
  }
}

}  // namespace
}  // namespace keyshape
