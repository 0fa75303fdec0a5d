// Voxelization throughput on labelled scans: samples per second (partial + complete occupancy, frames decoded from
// disk as voxelize does) at R=32, 64 and 128.
//   build/bench/bench_voxelize SCAN... [--repeat N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "voxelize/Voxelize.hpp"

int main(int argc, char** argv) {
  std::vector<std::string> scans;
  int repeat = 3;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) {
      repeat = std::stoi(argv[++i]);
    } else {
      scans.emplace_back(argv[i]);
    }
  }
  if (scans.empty()) {
    std::fprintf(stderr, "usage: bench_voxelize SCAN... [--repeat N]\n");
    return 2;
  }
  for (const int resolution : {32, 64, 128}) {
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
  return 0;
}
