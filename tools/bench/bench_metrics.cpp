// The surface comparison behind every F@5mm and Chamfer figure (CompareSurfaces: nearest distances both ways, exact
// k-d trees) on two point sets, one point per line "x y z" in metres, as tools/bench/metrics_vs_open3d.py writes them:
//   build/bench/bench_metrics A.xyz B.xyz [--repeat N]
// Prints the median milliseconds of one comparison (one thread), F@5mm and the Chamfer distance.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "datasets/ShapeMetrics.hpp"

namespace {

std::vector<Eigen::Vector3f> ReadPoints(const char* path) {
  std::ifstream in(path);
  std::vector<Eigen::Vector3f> out;
  for (float x, y, z; in >> x >> y >> z;) out.emplace_back(x, y, z);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_metrics A.xyz B.xyz [--repeat N]\n");
    return 2;
  }
  int repeat = 5;
  for (int i = 3; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--repeat") == 0) repeat = std::max(1, std::stoi(argv[i + 1]));
  }
  const auto a = ReadPoints(argv[1]), b = ReadPoints(argv[2]);
  if (a.empty() || b.empty()) {
    std::fprintf(stderr, "bench_metrics: %s or %s holds no points\n", argv[1], argv[2]);
    return 1;
  }
  std::vector<double> ms;
  keyshape::SurfaceComparison compared;
  for (int r = 0; r < repeat; ++r) {
    const auto start = std::chrono::steady_clock::now();
    compared = keyshape::CompareSurfaces(a, b, 0.005);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
  std::printf("{\"points\": [%zu, %zu], \"ms\": %.3f, \"fscore\": %.6f, \"chamfer_m\": %.9f}\n", a.size(), b.size(),
              ms[ms.size() / 2], compared.fscore, compared.chamfer_m);
  return 0;
}
