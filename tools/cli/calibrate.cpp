// `keyshape calibrate SCAN...`: flags -> CalibrateConfig -> Calibrate -> hand_eye.json (and the scans' poses.txt).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numbers>

#include "datasets/AtomicFile.hpp"
#include "datasets/Pose.hpp"
#include "datasets/RobotScan.hpp"
#include "reconstruct/Calibrate.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {
namespace fs = std::filesystem;

struct CalibrateFlags {
  std::vector<std::string> scans;
  std::string out;
  reconstruct::CalibrateConfig config;
};

/// Writes the calibration into a scan: the recorded one is kept once as hand_eye.recorded.json, and poses.txt is
/// derived again, so that tools outside keyshape see the calibrated poses too.
void UpdateScan(const fs::path& scan, const HandEye& calibration) {
  const fs::path recorded = scan / "hand_eye.recorded.json";
  if (!fs::exists(recorded)) fs::copy_file(HandEyePath(scan), recorded);
  const ScanInfo info = ParseScanJson(ReadFileBytes(scan / "scan.json"), scan / "scan.json");
  const auto poses = ReadRobotScan(scan, info).CameraPoses(calibration);
  std::vector<StampedPose> stamped;
  for (size_t i = 0; i < poses.size(); ++i) stamped.push_back({static_cast<double>(i), poses[i]});
  WriteHandEye(HandEyePath(scan), calibration);
  WriteTumTrajectory(scan / "poses.txt", stamped);
}

void PrintMatrix(const char* name, const Eigen::Isometry3d& T) {
  std::printf("%s\n", name);
  for (int r = 0; r < 3; ++r) std::printf("  %10.6f %10.6f %10.6f  %9.6f\n", T(r, 0), T(r, 1), T(r, 2), T(r, 3));
}

void RunCalibrate(CalibrateFlags& flags) {
  ValidateFlags(flags.config);
  std::vector<fs::path> scans(flags.scans.begin(), flags.scans.end());
  reconstruct::CalibrationResult result;
  {
    Progress progress("calibrate");
    result = reconstruct::Calibrate(scans, flags.config, std::ref(progress));
  }
  PrintMatrix("T_flange_camera (recorded):", result.initial.T_flange_camera);
  PrintMatrix("T_flange_camera (calibrated):", result.estimate.T_flange_camera);
  std::printf("change: %.2f mm, %.3f deg; 1-sigma: %.2f mm, %.3f deg (translation x y z %.2f %.2f %.2f mm, "
              "rotation %.3f %.3f %.3f deg)\n",
              result.change_mm, result.change_deg, result.sigma_translation_mm.norm(), result.sigma_rotation_deg.norm(),
              result.sigma_translation_mm.x(), result.sigma_translation_mm.y(), result.sigma_translation_mm.z(),
              result.sigma_rotation_deg.x(), result.sigma_rotation_deg.y(), result.sigma_rotation_deg.z());
  if (result.estimate.joint_offsets_rad.size()) {
    std::printf("joint offsets (deg):");
    for (int j = 0; j < result.estimate.joint_offsets_rad.size(); ++j) {
      std::printf(" %.3f+-%.3f", result.estimate.joint_offsets_rad[j] * 180 / std::numbers::pi, result.sigma_joint_offsets_deg[j]);
    }
    std::printf("\n");
  }
  std::printf("ICP vs kinematics, RMS per frame:\n  %-40s %6s %18s %18s\n", "scan", "frames", "before mm / deg",
              "after mm / deg");
  for (const auto& fit : result.scans) {
    std::printf("  %-40s %6d %9.2f / %6.3f %9.2f / %6.3f\n", fit.scan.filename().c_str(), fit.frames, fit.rms_before_mm,
                fit.rms_before_deg, fit.rms_after_mm, fit.rms_after_deg);
  }
  if (!flags.out.empty()) {
    WriteHandEye(flags.out, result.estimate);
    std::printf("wrote %s (%d rounds, %.1f s)\n", flags.out.c_str(), result.rounds, result.seconds);
    return;
  }
  for (const auto& scan : scans) UpdateScan(scan, result.estimate);
  std::printf("updated hand_eye.json and poses.txt of %zu scans (the recorded calibration is kept as "
              "hand_eye.recorded.json; %d rounds, %.1f s)\n", scans.size(), result.rounds, result.seconds);
}

}  // namespace

void AddCalibrateCommand(CLI::App& app) {
  auto flags = std::make_shared<CalibrateFlags>();
  auto& c = flags->config;
  CLI::App* sub = app.add_subcommand(
      "calibrate", "Refine the hand-eye calibration (T_flange_camera) of robot scans from their own geometry");
  sub->add_option("SCAN", flags->scans, "Robot scans of one rig (joints.txt + hand_eye.json)")->required();
  sub->add_option("--out", flags->out,
                  "Write the calibration here; without it every scan's hand_eye.json and poses.txt are updated");
  sub->add_option("--rounds", c.rounds, "Fuse + align + solve at most this often")->check(CLI::Range(1, 10))->capture_default_str();
  sub->add_flag("--joint-offsets", c.joint_offsets, "Also estimate a constant offset per joint (encoder zero error)");
  AddSettings(sub, c.reconstruct, {"tsdf.voxel_size_m", "tsdf.threads"});
  sub->callback([flags] { RunCalibrate(*flags); });
}

}  // namespace keyshape::cli
