// Perception latency: frames of a scan through Perceiver::Perceive (mask from the scan's truth or label, or
// segmented), median and breakdown per frame.
//   build/bench/bench_infer MODEL SCAN [--frames N] [--segment] [--threads T]

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "datasets/Image.hpp"
#include "datasets/Scan.hpp"
#include "infer/Perceive.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_infer MODEL SCAN [--frames N] [--segment] [--threads T]\n");
    return 2;
  }
  int frames = 20, threads = 0;
  bool segment = false;
  for (int i = 3; i < argc; ++i) {
    if (std::strcmp(argv[i], "--frames") == 0 && i + 1 < argc) frames = std::stoi(argv[++i]);
    else if (std::strcmp(argv[i], "--threads") == 0 && i + 1 < argc) threads = std::stoi(argv[++i]);
    else if (std::strcmp(argv[i], "--segment") == 0) segment = true;
  }
  const keyshape::infer::Perceiver perceiver(argv[1], {.threads = threads});
  const keyshape::ScanReader scan(argv[2]);
  const std::filesystem::path masks = std::filesystem::exists(scan.path() / "label" / "masks")
                                          ? scan.path() / "label" / "masks" : scan.path() / "truth" / "masks";
  std::vector<double> total, segment_ms, grid, network, mesh;
  frames = std::min(frames, scan.size());
  for (int f = 0; f < frames; ++f) {
    const cv::Mat depth = scan.ReadDepth(f);
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", f);
    const cv::Mat mask = segment ? cv::Mat() : keyshape::ReadMaskImage(masks / name, f);
    try {
      const auto p = perceiver.Perceive(depth, mask, scan.info().camera, scan.poses()[f]);
      if (f == 0) continue;  // the first call builds oneDNN's primitives
      total.push_back(p.timings.total_ms), segment_ms.push_back(p.timings.segment_ms), grid.push_back(p.timings.grid_ms);
      network.push_back(p.timings.network_ms), mesh.push_back(p.timings.mesh_ms);
    } catch (const std::exception& error) {
      std::fprintf(stderr, "frame %d: %s\n", f, error.what());
    }
  }
  const auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  std::printf("%zu frames of %s (%dx%d), R=%d: median %.1f ms = segment %.1f + grid %.1f + network %.1f + mesh %.1f\n",
              total.size(), argv[2], scan.info().camera.width, scan.info().camera.height, perceiver.info().resolution,
              median(total), median(segment_ms), median(grid), median(network), median(mesh));
  return 0;
}
