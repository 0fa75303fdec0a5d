// keyshape calibrate against the simulator's truth: three arm scans (RealSense noise) whose recorded hand-eye
// calibration is 5 mm and 1 degree off and whose joints carry 0.02 degree of encoder noise (issue 11's setting, at
// 320 x 240 and 24 frames; tools/bench/calibrate_iiwa.py measures 640 x 480 and 40).
#include <gtest/gtest.h>

#include <numbers>

#include "datasets/Error.hpp"
#include "datasets/Pose.hpp"
#include "datasets/RobotScan.hpp"
#include "reconstruct/Calibrate.hpp"
#include "tests/common/Fixtures.hpp"
#include "tools/sim/Simulate.hpp"

namespace keyshape::reconstruct {
namespace {
namespace fs = std::filesystem;

double AngleDeg(const Eigen::Isometry3d& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180 / std::numbers::pi; }

/// `scenes` IIWA scans of `frames` frames at 320 x 240 in `dir` (mug_0000, ...), with the default errors.
std::vector<fs::path> ArmScans(const fs::path& dir, int scenes, int frames, uint64_t seed) {
  sim::SimulateConfig simulate = sim::WithArm({}, "iiwa14");
  simulate.frames = frames;
  simulate.scenes = scenes;
  simulate.width = 320;
  simulate.height = 240;
  simulate.seed = seed;
  Simulate(simulate, dir);
  std::vector<fs::path> scans;
  for (int i = 0; i < scenes; ++i) scans.push_back(dir / sim::SceneName(simulate, i));
  return scans;
}

TEST(Calibrate, ThreeArmScansRecoverTheHandEyeAndReconstructAsWithTheTrueOne) {
  const std::vector<fs::path> scans = ArmScans(test::TempDir(), 3, 24, test::TestSeed(21));
  const HandEye truth = ReadHandEye(HandEyePath(scans[0] / "truth"), 7);

  const CalibrationResult result = Calibrate(scans, CalibrateConfig{});
  const Eigen::Isometry3d before = truth.T_flange_camera.inverse() * result.initial.T_flange_camera;
  const Eigen::Isometry3d after = truth.T_flange_camera.inverse() * result.estimate.T_flange_camera;
  EXPECT_NEAR(1e3 * before.translation().norm(), 5.0, 1e-9);
  EXPECT_NEAR(AngleDeg(before), 1.0, 1e-9);
  const double error_mm = 1e3 * after.translation().norm(), error_deg = AngleDeg(after);
  std::printf("hand-eye after calibration: %.3f mm, %.4f deg; stated sigma %.3f mm, %.4f deg\n", error_mm, error_deg,
              result.sigma_translation_mm.norm(), result.sigma_rotation_deg.norm());
  // Seeds 1-5 and 21: at most 0.95 mm and 0.060 degrees (docs/development.md, Test bounds); 640 x 480 and 40 frames
  // a scan reach 1 mm (docs/robots.md).
  EXPECT_LT(error_mm, 1.4);
  EXPECT_LT(error_deg, 0.09);
  // The stated uncertainty is of the right order (it leaves out ICP's bias along the optical axis: README).
  EXPECT_GT(result.sigma_translation_mm.norm(), 0.05);
  EXPECT_LT(result.sigma_translation_mm.norm(), 0.5);  // seeds 1-5 and 21: 0.26-0.33 mm
  EXPECT_LT(result.sigma_rotation_deg.norm(), 0.045);   // 0.023-0.029 degrees
  for (const ScanFit& fit : result.scans) {
    EXPECT_GE(fit.frames, 22);
    EXPECT_LT(fit.rms_after_mm, 0.5 * fit.rms_before_mm) << fit.scan;
    EXPECT_LT(fit.rms_after_deg, 0.5 * fit.rms_before_deg) << fit.scan;
  }
  EXPECT_EQ(result.estimate.calibration.at("scans"), 3);

  // Reconstruction from the calibrated poses is as good as from the true calibration.
  const ScanReader reader(scans[1]);
  const RobotScan robot = ReadRobotScan(scans[1], reader.info());
  std::vector<Eigen::Isometry3d> truth_poses;
  for (const auto& pose : ReadTumTrajectory(scans[1] / "truth/poses.txt")) truth_poses.push_back(pose.T_world_camera);
  const auto ate = [&](const HandEye& calibration) {
    const Reconstruction reconstruction = Reconstruct(reader.WithPoses(robot.CameraPoses(calibration)), ReconstructConfig{});
    return CompareTrajectories(reconstruction.poses, truth_poses).ate_rmse_m;
  };
  HandEye true_calibration = robot.hand_eye;
  true_calibration.T_flange_camera = truth.T_flange_camera;
  const double with_truth = ate(true_calibration), with_estimate = ate(result.estimate);
  EXPECT_LT(with_estimate, 1.1 * with_truth + 1e-4) << with_truth;  // 10 %, and 0.1 mm for ICP's own scatter
}

// --joint-offsets: the offsets are estimated with the mount; the encoders have no zero error here, so they stay within
// a fraction of their 0.5 degree prior and the mount within the accuracy of the plain solve.
TEST(Calibrate, JointOffsetsAreEstimatedWithTheMount) {
  const std::vector<fs::path> scans = ArmScans(test::TempDir(), 2, 24, 4);
  CalibrateConfig config;
  config.joint_offsets = true;
  config.rounds = 1;
  const CalibrationResult result = Calibrate(scans, config);
  ASSERT_EQ(result.estimate.joint_offsets_rad.size(), 7);
  ASSERT_EQ(result.sigma_joint_offsets_deg.size(), 7);
  for (int j = 0; j < 7; ++j) {
    EXPECT_LT(std::abs(result.estimate.joint_offsets_rad[j]) * 180 / std::numbers::pi, 0.25) << j;
    EXPECT_GT(result.sigma_joint_offsets_deg[j], 0) << j;
    EXPECT_LT(result.sigma_joint_offsets_deg[j], 0.5) << j;  // the data say more than the prior alone
  }
  const Eigen::Isometry3d truth = ReadHandEye(HandEyePath(scans[0] / "truth"), 7).T_flange_camera;
  const Eigen::Isometry3d after = truth.inverse() * result.estimate.T_flange_camera;
  EXPECT_LT(1e3 * after.translation().norm(), 3.0);
  EXPECT_LT(AngleDeg(after), 0.2);
  // The offsets go into the scans' poses.
  const ScanReader reader(scans[0]);
  const RobotScan robot = ReadRobotScan(scans[0], reader.info());
  const Eigen::Isometry3d pose = robot.CameraPoses(result.estimate)[3];
  const Eigen::Isometry3d expected = Eigen::Isometry3d(reader.info().robot->T_world_base) *
                                     robot.chain.Forward(robot.joints[3].q + result.estimate.joint_offsets_rad) *
                                     result.estimate.T_flange_camera;
  EXPECT_LT((pose.matrix() - expected.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Calibrate, RefusesScansThatAreNotRobotScans) {
  const fs::path dir = test::TempDir();
  sim::SimulateConfig simulate;
  simulate.frames = 3;
  simulate.width = 80;
  simulate.height = 60;
  Simulate(simulate, dir);
  try {
    Calibrate({dir / "mug_0000"}, CalibrateConfig{});
    ADD_FAILURE() << "calibrated";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("not a robot scan"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace keyshape::reconstruct
