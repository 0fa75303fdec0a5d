// `keyshape simulate`: flags -> SimulateConfig -> Simulate (scans), or an instance sheet, or the parameter table.
#include <cstdio>
#include <iostream>
#include <memory>

#include "datasets/AtomicFile.hpp"
#include "datasets/Image.hpp"
#include "datasets/Robot.hpp"
#include "tools/cli/Cli.hpp"
#include "tools/sim/Mug.hpp"
#include "tools/sim/Sheet.hpp"
#include "tools/sim/Shoe.hpp"
#include "tools/sim/Simulate.hpp"

namespace keyshape::cli {
namespace {

struct SimulateFlags {
  sim::SimulateConfig config;
  std::string out;
  std::string noise = "kinect";
  std::string sheet;
  bool list_parameters = false;
  bool overwrite = false;
  const CLI::App* sub = nullptr;  ///< to tell flags given from defaults
};

/// --robot: the arm's reachable path, scan spot and sensor (sim::WithArm), with the elevations and noise given, and no
/// free-camera pose noise (the error comes from the joints and the hand-eye calibration).
void ApplyRobotFlags(SimulateFlags& flags) {
  auto& c = flags.config;
  const auto given = [&](const char* name) { return flags.sub->count(name) > 0; };
  if (!c.arm.enabled()) {
    for (const char* name : {"--hand-eye-error-mm", "--hand-eye-error-deg", "--joint-noise-deg"}) {
      if (given(name)) throw UsageError(std::string(name) + " needs --robot");
    }
    return;
  }
  if (given("--pose-noise-mm") || given("--pose-noise-deg")) {
    throw UsageError("--pose-noise-mm/--pose-noise-deg are for a free camera; with --robot use --hand-eye-error-mm, "
                     "--hand-eye-error-deg and --joint-noise-deg");
  }
  const sim::TrajectoryConfig given_trajectory = c.trajectory;
  const sim::NoiseModel given_noise = c.noise;
  c = sim::WithArm(c, c.arm.robot);
  if (given("--noise")) c.noise = given_noise;
  if (given("--min-elevation")) c.trajectory.min_elevation_deg = given_trajectory.min_elevation_deg;
  if (given("--max-elevation")) c.trajectory.max_elevation_deg = given_trajectory.max_elevation_deg;
}

void PrintParameters(const std::string& category) {
  const auto ranges = category == "mug" ? sim::MugParameterRanges() : sim::ShoeParameterRanges();
  std::printf("| parameter | min | max | unit | meaning |\n|---|---|---|---|---|\n");
  for (const auto& r : ranges) {
    std::printf("| `%s` | %g | %g | %s | %s |\n", r.name.c_str(), r.min, r.max, r.unit.c_str(), r.description.c_str());
  }
}

void WriteSheet(const sim::SimulateConfig& config, const std::string& path) {
  const sim::Rng root(config.seed);
  const cv::Mat sheet = sim::RenderInstanceSheet(
      config.category + ": 16 random instances (seed " + std::to_string(config.seed) + ")",
      [&](int i) {
        sim::Rng rng = root.Fork(static_cast<uint64_t>(i)).Fork(1);  // the object draw of scene i
        return sim::MakeObject(config, rng);
      },
      4, 4);
  WriteFileAtomic(path, EncodeColorPng(sheet));
  std::cout << "wrote " << path << "\n";
}

void RunSimulate(SimulateFlags& flags) {
  auto& c = flags.config;
  const bool procedural = c.category == "mug" || c.category == "shoe";
  if (flags.list_parameters || !flags.sheet.empty()) {
    if (!procedural) throw UsageError("--list-parameters and --sheet need --category mug or shoe");
    if (flags.list_parameters) return PrintParameters(c.category);
    return WriteSheet(c, flags.sheet);
  }
  if (flags.out.empty()) throw UsageError("--out is required");
  try {
    c.noise = sim::ParseNoiseModel(flags.noise);
  } catch (const std::invalid_argument& error) {
    throw UsageError(error.what());
  }
  ApplyRobotFlags(flags);
  ValidateFlags(c);
  sim::SimulateResult result;
  {
    Progress progress("simulate");
    result = sim::Simulate(c, flags.out, flags.overwrite, std::ref(progress));
  }
  const int written = static_cast<int>(result.scans.size()) - result.scans_up_to_date;
  std::cout << "simulated " << written << " scan" << (written == 1 ? "" : "s") << " of " << c.frames
            << " frames into " << flags.out;
  if (result.scans_up_to_date > 0) std::cout << " (" << result.scans_up_to_date << " already up to date)";
  if (result.frames_resumed > 0) std::cout << " (" << result.frames_resumed << " frames resumed)";
  std::cout << "\n";
}

}  // namespace

void AddSimulateCommand(CLI::App& app) {
  auto flags = std::make_shared<SimulateFlags>();
  auto& c = flags->config;
  CLI::App* sub = app.add_subcommand(
      "simulate", "Scan random tabletop scenes with a simulated wrist RGBD camera (scans + truth/)");
  sub->add_option("--category", c.category, "mug, shoe, or mesh:PATH (any mesh assimp reads)")->capture_default_str();
  sub->add_option("--scenes", c.scenes, "Scenes (one scan each)")->check(CLI::Range(1, 100000))->capture_default_str();
  sub->add_option("--frames", c.frames, "Frames per scan")->check(CLI::Range(1, 100000))->capture_default_str();
  sub->add_option("--out", flags->out, "Folder to write the scans into (one sub-folder per scene)");
  sub->add_option("--seed", c.seed, "Random seed: the same seed gives the same bytes")->capture_default_str();
  sub->add_option("--width", c.width, "Image width in pixels")->check(CLI::Range(16, 4096))->capture_default_str();
  sub->add_option("--height", c.height, "Image height in pixels")->check(CLI::Range(16, 4096))->capture_default_str();
  sub->add_option("--noise", flags->noise, "Depth sensor model (--robot: realsense unless given)")
      ->check(CLI::IsMember({"none", "kinect", "realsense"}))
      ->capture_default_str();
  sub->add_option("--pose-noise-mm", c.pose_noise.translation_mm, "RMS translation error of the reported poses")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--pose-noise-deg", c.pose_noise.rotation_deg, "RMS rotation error of the reported poses")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--min-elevation", c.trajectory.min_elevation_deg, "Lowest view above the table plane, degrees")
      ->check(CLI::Range(1.0, 88.0))
      ->capture_default_str();
  sub->add_option("--max-elevation", c.trajectory.max_elevation_deg,
                  "Highest view above the table plane, degrees (high views see into a mug's cavity)")
      ->check(CLI::Range(1.0, 88.0))
      ->capture_default_str();
  sub->add_option("--robot", c.arm.robot,
                  "Carry the camera on this arm's wrist (iiwa14): scans log joints.txt + hand_eye.json, poses by "
                  "forward kinematics; each view reached by inverse kinematics")
      ->check(CLI::IsMember(KinematicChain::BuiltinNames()));
  sub->add_option("--hand-eye-error-mm", c.arm.hand_eye_error_mm, "--robot: translation error of the recorded hand-eye")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  sub->add_option("--hand-eye-error-deg", c.arm.hand_eye_error_deg, "--robot: rotation error of the recorded hand-eye")
      ->check(CLI::Range(0.0, 30.0))
      ->capture_default_str();
  sub->add_option("--joint-noise-deg", c.arm.joint_noise_deg, "--robot: encoder noise (std. dev.) of each joint angle")
      ->check(CLI::Range(0.0, 5.0))
      ->capture_default_str();
  sub->add_flag("--background-scan", c.background_scan, "Also scan each scene without its object (<scan>_background)");
  sub->add_option("--distractors", c.scene.distractors, "Boxes and cylinders around the object")
      ->check(CLI::Range(0, 20))
      ->capture_default_str();
  sub->add_option("--mesh-scale", c.mesh.scale, "mesh:PATH: multiplies positions (0.01 for centimetres)")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--mesh-up", c.mesh.up_axis, "mesh:PATH: the mesh axis that points up")
      ->check(CLI::IsMember({"x", "y", "z", "-x", "-y", "-z"}))
      ->capture_default_str();
  sub->add_option("--mesh-category", c.mesh.category, "mesh:PATH: category written to scan.json")->capture_default_str();
  sub->add_option("--threads", c.threads, "Frames rendered at once (0: one per core)")->check(CLI::NonNegativeNumber);
  sub->add_flag("--overwrite", flags->overwrite, "Replace scans simulated with other settings");
  sub->add_option("--sheet", flags->sheet, "Instead of scanning: write a PNG of 16 random instances with keypoints");
  sub->add_flag("--list-parameters", flags->list_parameters, "Instead of scanning: print the category's parameter ranges");
  flags->sub = sub;
  sub->callback([flags] { RunSimulate(*flags); });
}

}  // namespace keyshape::cli
