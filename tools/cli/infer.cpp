// `keyshape infer --model model.pt --scan SCAN --frame I [--mask PNG] --out BUNDLE`: one frame through the inference
// library into the planner bundle.
#include <cstdio>
#include <memory>

#include "infer/Bundle.hpp"
#include "infer/Perceive.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

struct InferFlags {
  std::string model, scan, mask, out;
  int frame = 0;
  infer::PerceiveConfig config;
};

void RunInfer(const InferFlags& f) {
  const infer::Perceiver perceiver(f.model, f.config);
  const infer::Perception p = infer::PerceiveScanFrame(perceiver, f.scan, f.frame, f.mask);
  infer::WriteBundle(f.out, p, perceiver.info(), f.scan + " frame " + std::to_string(f.frame));
  std::printf("%s frame %d: %d object pixels (%s), %zu occupied voxels, mesh of %zu triangles\n", f.scan.c_str(),
              f.frame, p.visible_px, f.mask.empty() ? "segmented" : "mask given", p.occupied_world.size(),
              p.mesh_world.triangles.size());
  for (const auto& k : p.keypoints) {
    std::printf("  %-16s %8.4f %8.4f %8.4f  (inside the grid: %.2f)\n", k.name.c_str(), k.world.x(), k.world.y(),
                k.world.z(), k.valid_probability);
  }
  std::printf("  %.1f ms: segment %.1f, grid %.1f, network %.1f, mesh %.1f; bundle in %s\n", p.timings.total_ms,
              p.timings.segment_ms, p.timings.grid_ms, p.timings.network_ms, p.timings.mesh_ms, f.out.c_str());
}

}  // namespace

void AddInferCommand(CLI::App& app) {
  auto flags = std::make_shared<InferFlags>();
  CLI::App* sub = app.add_subcommand(
      "infer", "One frame of an object -> completed mesh, points and keypoints in the world frame (the planner bundle)");
  sub->add_option("--model", flags->model, "model.pt (keyshape export)")->required();
  sub->add_option("--scan", flags->scan, "Scan folder holding the frame (its poses.txt gives T_world_camera)")->required();
  sub->add_option("--frame", flags->frame, "Frame index")->required()->check(kNonNegative);
  sub->add_option("--mask", flags->mask, "PNG of the object's pixels (non-zero); without it the object is segmented "
                                         "(table plane + clusters, the one nearest the optical axis)");
  sub->add_option("--out", flags->out, "Bundle folder")->required();
  sub->add_option("--threshold", flags->config.threshold,
                  "Occupancy probability of the object's surface [default: the model's decode level, chosen on its "
                  "val split; 0.5 for models without one]")
      ->check(CLI::Range(0.01, 0.99));
  sub->add_option("--threads", flags->config.threads, "LibTorch threads (0: one per core)")->check(kNonNegative);
  sub->add_flag("--keep-observed", flags->config.keep_observed,
                "Decode every voxel the frame saw occupied as the object's, whatever the network says");
  sub->callback([flags] { RunInfer(*flags); });
}

}  // namespace keyshape::cli
