// `keyshape voxelize SCAN... --dataset DS`: flags -> VoxelizeConfig -> VoxelizeScan and AddToDataset per scan.
#include <cstdio>
#include <memory>

#include "datasets/Npz.hpp"
#include "datasets/Scan.hpp"
#include "voxelize/Voxelize.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

struct VoxelizeFlags {
  std::vector<std::string> scans;
  std::string dataset;
  int octomap_frame = -1;
  voxelize::VoxelizeConfig config;
};

/// --octomap-frame: the frame's two grids as OctoMap files beside the dataset, for octovis.
void WriteOctomaps(const VoxelizeFlags& flags, const std::string& scan) {
  const voxelize::ScanSamples samples = voxelize::VoxelizeScan(scan, flags.config);
  const auto at = std::find(samples.frames.begin(), samples.frames.end(), flags.octomap_frame);
  if (at == samples.frames.end()) {
    throw UsageError("--octomap-frame " + std::to_string(flags.octomap_frame) + " is not a sample of " + scan +
                     " (too little of the object seen, or no such frame)");
  }
  const int64_t n = at - samples.frames.begin(), count = samples.grid.Count();
  const std::filesystem::path out = std::filesystem::path(flags.dataset) / "octomap";
  std::filesystem::create_directories(out);
  const std::string stem = samples.scan + "_" + std::to_string(flags.octomap_frame);
  voxelize::WriteOctomap(out / (stem + "_partial.bt"),
                         {samples.partial.begin() + n * count, samples.partial.begin() + (n + 1) * count},
                         samples.grid, true);
  voxelize::WriteOctomap(out / (stem + "_occupancy.bt"),
                         {samples.occupancy.begin() + n * count, samples.occupancy.begin() + (n + 1) * count},
                         samples.grid, false);
  std::printf("wrote %s/%s_{partial,occupancy}.bt (grid frame, %.4f m voxels)\n", out.c_str(), stem.c_str(),
              samples.grid.Voxel());
}

void RunVoxelize(VoxelizeFlags& flags) {
  ValidateFlags(flags.config);
  for (const std::string& scan : flags.scans) {
    if (flags.octomap_frame >= 0) {
      WriteOctomaps(flags, scan);
      continue;
    }
    voxelize::ScanSamples samples;
    {
      Progress progress("voxelize");
      samples = voxelize::VoxelizeScan(scan, flags.config, std::ref(progress));
    }
    voxelize::AddToDataset(flags.dataset, samples);
    std::printf("%s: %d samples into %s (R=%d, %.3f m)\n", scan.c_str(), samples.Count(), flags.dataset.c_str(),
                samples.grid.resolution, samples.grid.extent_m);
  }
}

}  // namespace

void AddVoxelizeCommand(CLI::App& app) {
  auto flags = std::make_shared<VoxelizeFlags>();
  CLI::App* sub = app.add_subcommand(
      "voxelize", "Labelled scans to (partial, complete occupancy) pairs in viewer-centred grids, appended to a dataset");
  sub->add_option("SCAN", flags->scans, "Scan folders, after `keyshape label`")->required();
  sub->add_option("--dataset", flags->dataset, "Dataset folder (created when absent)")->required();
  AddSettings(sub, flags->config);
  sub->add_option("--octomap-frame", flags->octomap_frame,
                  "Instead of appending: write this frame's partial and complete grids as OctoMap .bt files into "
                  "DATASET/octomap/ (view them with octovis)")
      ->check(kNonNegative);
  sub->callback([flags] { RunVoxelize(*flags); });
}

}  // namespace keyshape::cli
