// `keyshape scan import` and `keyshape scan info`: flags -> ImportConfig -> PlanImport + ImportScan.
#include <iostream>
#include <memory>

#include "datasets/Import.hpp"
#include "datasets/ScanSummary.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

struct ImportFlags {
  ImportConfig config;
  std::string out;
  std::vector<double> intrinsics;
  double depth_scale = 0;
  bool overwrite = false;
};

void RunImport(ImportFlags& flags) {
  if (!flags.intrinsics.empty()) {
    if (flags.intrinsics.size() != 4) throw UsageError("--intrinsics needs 4 numbers fx,fy,cx,cy");
    flags.config.intrinsics = {flags.intrinsics[0], flags.intrinsics[1], flags.intrinsics[2], flags.intrinsics[3]};
  }
  if (flags.depth_scale != 0) flags.config.depth_scale = flags.depth_scale;
  ValidateFlags(flags.config);
  const ImportPlan plan = PlanImport(flags.config);
  for (const auto& note : plan.notes) std::cerr << "note: " << note << "\n";
  ImportResult result;
  {
    Progress progress("import");
    result = ImportScan(plan, flags.out, flags.overwrite, std::ref(progress));
  }
  if (result.up_to_date) {
    std::cout << flags.out << " is up to date (" << plan.info.frames << " frames)\n";
    return;
  }
  std::cout << "imported " << plan.info.frames << " frames into " << flags.out;
  if (result.frames_resumed > 0) std::cout << " (" << result.frames_resumed << " resumed from an interrupted run)";
  std::cout << "\n";
}

void AddImport(CLI::App& scan) {
  auto flags = std::make_shared<ImportFlags>();
  CLI::App* sub = scan.add_subcommand("import", "Convert a TUM, 7-Scenes or Redwood sequence into a keyshape scan");
  auto& c = flags->config;
  sub->add_option("--format", c.format, "Source layout")->required()->check(CLI::IsMember({"tum", "7scenes", "redwood"}));
  sub->add_option("--in", c.input, "Source sequence folder")->required();
  sub->add_option("--out", flags->out, "Scan folder to write")->required();
  sub->add_option("--intrinsics", flags->intrinsics, "fx,fy,cx,cy in pixels (overrides camera files)")->delimiter(',');
  sub->add_option("--camera", c.camera_file,
                  "Camera file: TUM settings YAML, 7-Scenes camera-intrinsics.txt, Open3D camera JSON");
  sub->add_option("--depth-scale", flags->depth_scale, "Source depth PNG value per metre (TUM 5000, others 1000)")
      ->check(kPositive);
  sub->add_option("--poses", c.poses_file, "Trajectory file (TUM: groundtruth.txt, Redwood: trajectory.log)");
  sub->add_option("--associate", c.associate, "TUM: pair frames by timestamp (associate.py) or by line index")
      ->check(CLI::IsMember({"timestamp", "index"}))
      ->capture_default_str();
  sub->add_option("--max-dt", c.max_time_difference_s, "TUM: association tolerance in seconds")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--pose-source", c.pose_source, "Override scan.json pose_source")
      ->check(CLI::IsMember({"kinematics", "mocap", "odometry", "truth"}));
  sub->add_option("--category", c.category, "Object category recorded in scan.json");
  sub->add_flag("--overwrite", flags->overwrite, "Replace an existing scan at --out");
  sub->callback([flags] { RunImport(*flags); });
}

void AddInfo(CLI::App& scan) {
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  CLI::App* sub = scan.add_subcommand("info", "Summarise a scan: frames, camera, depth statistics, trajectory");
  sub->add_option("SCAN", *path, "Scan folder")->required();
  sub->add_flag("--json", *json, "Print JSON instead of text");
  sub->callback([path, json] {
    const ScanReader reader(*path);
    ScanSummary summary;
    {
      Progress progress("info");
      summary = SummarizeScan(reader, std::ref(progress));
    }
    std::cout << (*json ? FormatSummaryJson(summary) : FormatSummaryText(summary));
  });
}

}  // namespace

void AddScanCommands(CLI::App& app) {
  CLI::App* scan = app.add_subcommand("scan", "Import and summarise RGBD scans");
  scan->require_subcommand(1);
  AddImport(*scan);
  AddInfo(*scan);
}

}  // namespace keyshape::cli
