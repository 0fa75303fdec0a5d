// `keyshape simulate`: flags -> SimulateConfig -> Simulate (scans), or an instance sheet, or the parameter table.
#include <cstdio>
#include <iostream>
#include <memory>

#include "datasets/AtomicFile.hpp"
#include "datasets/Image.hpp"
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
  std::string export_meshes;  ///< --export-meshes DIR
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
  if (!flags.export_meshes.empty()) {
    if (!procedural) throw UsageError("--export-meshes needs --category mug or shoe");
    ValidateFlags(c);
    const auto meshes = sim::ExportMeshes(c, flags.export_meshes);
    std::cout << "wrote " << meshes.size() << " meshes with their keypoints into " << flags.export_meshes << "\n";
    return;
  }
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
  sub->add_option("--out", flags->out, "Folder to write the scans into (one sub-folder per scene)");
  sub->add_option("--noise", flags->noise, "Depth sensor model (--robot: realsense unless given)")
      ->check(CLI::IsMember({"none", "kinect", "realsense"}))
      ->capture_default_str();
  AddSettings(sub, c);
  sub->add_flag("--overwrite", flags->overwrite, "Replace scans simulated with other settings");
  sub->add_option("--sheet", flags->sheet, "Instead of scanning: write a PNG of 16 random instances with keypoints");
  sub->add_flag("--list-parameters", flags->list_parameters, "Instead of scanning: print the category's parameter ranges");
  sub->add_option("--export-meshes", flags->export_meshes,
                  "Instead of scanning: each scene's object as DIR/NAME.ply with NAME.keypoints.yaml (for mesh:DIR)");
  flags->sub = sub;
  sub->callback([flags] { RunSimulate(*flags); });
}

}  // namespace keyshape::cli
