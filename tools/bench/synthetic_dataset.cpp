// Writes the tests' analytic dataset (tests/common/SyntheticDataset.hpp: upright cylinders seen along +z, with the
// mug category's handles when asked) at any size, for benchmarks that need a keyshape dataset without scans.
//   build/bench/synthetic_dataset OUT [--resolution R] [--files N] [--samples S] [--handles] [--seed K]

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "tests/common/SyntheticDataset.hpp"

int main(int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') {
    std::fprintf(stderr, "usage: %s OUT [--resolution R] [--files N] [--samples S] [--handles] [--seed K]\n", argv[0]);
    return 2;
  }
  keyshape::testing::SyntheticDatasetConfig config;
  for (int i = 2; i < argc; ++i) {
    const std::string flag = argv[i];
    const bool has_value = i + 1 < argc;
    if (flag == "--handles") {
      config.handles = true;
    } else if (flag == "--resolution" && has_value) {
      config.resolution = std::atoi(argv[++i]);
    } else if (flag == "--files" && has_value) {
      config.files = std::atoi(argv[++i]);
    } else if (flag == "--samples" && has_value) {
      config.samples_per_file = std::atoi(argv[++i]);
    } else if (flag == "--seed" && has_value) {
      config.seed = static_cast<unsigned>(std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "%s: unknown or incomplete flag %s\n", argv[0], flag.c_str());
      return 2;
    }
  }
  keyshape::testing::WriteSyntheticDataset(argv[1], config);
  std::printf("wrote %s: %d files of %d samples at R=%d\n", argv[1], config.files, config.samples_per_file,
              config.resolution);
  return 0;
}
