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
  double motion_sigma_mm = reconstruct::IcpConfig{}.prior_sigma_m * 1e3;
};

void RunReconstruct(ReconstructFlags& flags) {
  flags.config.icp.prior_sigma_m = flags.motion_sigma_mm * 1e-3;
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
  auto& c = flags->config;
  CLI::App* sub = app.add_subcommand("reconstruct", "Refine a scan's poses and fuse it into a TSDF and a mesh (SCAN/recon/)");
  sub->add_option("SCAN", flags->scan, "Scan folder")->required();
  sub->add_option("--voxel-size", c.tsdf.voxel_size_m, "Voxel edge in metres (tabletop objects: 0.002-0.004)")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--truncation", c.tsdf.truncation_m, "Half-width of the TSDF band in metres (about 3 voxels)")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--max-depth", c.tsdf.max_depth_m, "Ignore depth beyond this many metres")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--refine", c.refine,
                  "Pose refinement: none (fuse at the scan's poses), icp (frame-to-model), full (icp, then a pose graph "
                  "with loop closures)")
      ->check(CLI::IsMember({"none", "icp", "full"}))
      ->capture_default_str();
  sub->add_option("--motion-sigma-mm", flags->motion_sigma_mm,
                  "How far the scan's poses may be off per frame, mm: the prior ICP keeps where geometry is "
                  "ambiguous (a plane, a body of revolution); 0: no prior")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--motion-sigma-deg", c.icp.prior_sigma_deg, "The same for rotation, degrees")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--photometric-sigma", c.icp.photometric_sigma,
                  "Noise of one intensity difference (0..1) in ICP's photometric term, which holds the motions geometry "
                  "leaves free on a textured table; 0: geometry only")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--max-memory", c.max_memory_bytes,
                  "Budget of the TSDF volume (500M, 2G; 0: none): a scan that needs more is reconstructed again at "
                  "twice the voxel size, at most --max-coarsenings times, then refused")
      ->transform(CLI::AsSizeValue(false));
  sub->add_option("--max-coarsenings", c.max_coarsenings, "How often --max-memory may double the voxel size")
      ->check(CLI::Range(0, 4))
      ->capture_default_str();
  sub->add_option("--threads", c.tsdf.threads, "Threads (0: one per core)")->check(CLI::NonNegativeNumber);
  sub->callback([flags] { RunReconstruct(*flags); });
}

}  // namespace keyshape::cli
