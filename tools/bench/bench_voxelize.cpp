// Voxelization throughput on labelled scans: samples per second (partial, complete occupancy and the distance
// target, frames decoded from disk as voxelize does) at R=32, 64 and 128; then, on the first scan's label mesh
// centred in the grid, the milliseconds of one frame's occupancy and of its distance target (one thread).
//   build/bench/bench_voxelize SCAN... [--repeat N] [--targets-only (the per-frame times alone)]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "datasets/Mesh.hpp"
#include "voxelize/Occupancy.hpp"
#include "voxelize/Voxelize.hpp"

int main(int argc, char** argv) {
  std::vector<std::string> scans;
  int repeat = 3;
  bool targets_only = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--targets-only") == 0) {
      targets_only = true;
    } else if (std::strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) {
      repeat = std::stoi(argv[++i]);
    } else {
      scans.emplace_back(argv[i]);
    }
  }
  if (scans.empty()) {
    std::fprintf(stderr, "usage: bench_voxelize SCAN... [--repeat N] [--targets-only]\n");
    return 2;
  }
  for (const int resolution : {32, 64, 128}) {
    if (targets_only) break;
    keyshape::voxelize::VoxelizeConfig config;
    config.grid.resolution = resolution;
    std::vector<double> rates;
    for (int r = 0; r < repeat; ++r) {
      int samples = 0;
      const auto start = std::chrono::steady_clock::now();
      for (const auto& scan : scans) samples += keyshape::voxelize::VoxelizeScan(scan, config).Count();
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      rates.push_back(samples / seconds);
    }
    std::sort(rates.begin(), rates.end());
    std::printf("{\"resolution\": %d, \"samples_per_s_median\": %.1f, \"runs\": %d}\n", resolution, rates[rates.size() / 2],
                repeat);
  }
  using keyshape::voxelize::GridSpec;
  keyshape::TriangleMesh mesh = keyshape::ReadMesh(scans.front() + "/label/object.ply");
  for (const int resolution : {32, 64}) {
    const GridSpec spec{.resolution = resolution};
    keyshape::TriangleMesh centred = mesh;
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.translation() = Eigen::Vector3f::Constant(static_cast<float>(spec.extent_m / 2)) - mesh.Bounds().center();
    centred.Transform(T);
    const auto ms = [&](const auto& body) {
      std::vector<double> times;
      for (int r = 0; r < std::max(3, repeat); ++r) {
        const auto start = std::chrono::steady_clock::now();
        body();
        times.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
      }
      std::sort(times.begin(), times.end());
      return times[times.size() / 2];
    };
    const double occupancy = ms([&] { keyshape::voxelize::SolidOccupancy(centred, spec); });
    const double distance = ms([&] {
      keyshape::voxelize::HybridDistance(centred, spec, keyshape::voxelize::kDistanceBandVoxels * spec.Voxel(),
                                         keyshape::voxelize::kDistanceTruncationVoxels * spec.Voxel());
    });
    std::printf("{\"resolution\": %d, \"triangles\": %zu, \"occupancy_ms\": %.1f, \"distance_ms\": %.1f}\n", resolution,
                mesh.triangles.size(), occupancy, distance);
  }
  return 0;
}
