// `keyshape reconstruct SCAN`: flags -> ReconstructConfig -> Reconstruct -> SCAN/recon/.
#include <cstdio>
#include <iostream>
#include <memory>

#include "reconstruct/Reconstruct.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

struct ReconstructFlags {
  std::string scan;
  reconstruct::ReconstructConfig config;
};

void RunReconstruct(ReconstructFlags& flags) {
  ValidateFlags(flags.config);
  const ScanReader scan(flags.scan);
  reconstruct::Reconstruction result;
  {
    Progress progress("reconstruct");
    result = reconstruct::Reconstruct(scan, flags.config, std::ref(progress));
  }
  if (result.coarsenings > 0) {
    std::fprintf(stderr, "keyshape: note: the volume did not fit --max-memory %.0f MB at %.1f mm voxels: reconstructed at "
                         "%.1f mm\n", flags.config.max_memory_bytes / 1e6, flags.config.tsdf.voxel_size_m * 1e3,
                 result.volume.config().voxel_size_m * 1e3);
  }
  reconstruct::WriteReconstruction(flags.scan, result, flags.config);
  int failed = 0;
  for (const auto& frame : result.frames) failed += frame.aligned ? 0 : 1;
  std::printf("reconstructed %d frames (%d failed to align) into %s/recon: %zu triangles, %zu voxels, %.1f B/voxel\n",
              scan.size(), failed, flags.scan.c_str(), result.mesh.triangles.size(), result.volume.VoxelCount(),
              result.volume.BytesPerVoxel());
  std::printf("time: integrate %.2f s, track %.2f s, mesh %.2f s; volume %.1f MB\n", result.integrate_s, result.track_s,
              result.mesh_s, result.volume.AllocatedBytes() / 1e6);
}

}  // namespace

void AddReconstructCommand(CLI::App& app) {
  auto flags = std::make_shared<ReconstructFlags>();
  CLI::App* sub = app.add_subcommand("reconstruct", "Refine a scan's poses and fuse it into a TSDF and a mesh (SCAN/recon/)");
  sub->add_option("SCAN", flags->scan, "Scan folder")->required();
  AddSettings(sub, flags->config);
  sub->callback([flags] { RunReconstruct(*flags); });
}

}  // namespace keyshape::cli
