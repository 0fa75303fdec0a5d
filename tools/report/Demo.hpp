#pragma once
/// `keyshape demo`: the whole pipeline on a built-in category (mugs, or shoes), end to end, into one folder with a
/// report.
///
///   OUT/scans/      simulate: scenes scanned by the simulated arm camera (reported poses 5 mm / 1 degree off)
///   OUT/dataset/    dataset build: reconstruct + label + voxelize every scan (splits by instance)
///   OUT/run/        train;  OUT/model.pt  export
///   OUT/metrics.json eval of the test split against the baselines
///   OUT/infer/SCAN/ infer: the planner bundle of one frame of each never-seen (val and test) instance, and its plan
///                   (the category's task: mug_in_container, shoe_on_shelf)
///   OUT/summary.png, OUT/training.png, OUT/index.html  the report
///
/// Every step resumes: run it again after an interruption and it continues where it stopped.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "datasets/Progress.hpp"

namespace keyshape::report {

struct DemoConfig {
  std::filesystem::path out = "keyshape-demo";
  std::string category = "mug";  ///< mug or shoe: the simulator's category, its grid and its planning task
  int scenes = 20;   ///< instances; by the instance hash, 20 gives 16 train, 1 val and 3 test
  int frames = 40;   ///< per scan
  int width = 640, height = 480;  ///< the simulated camera's image
  int epochs = 12;
  uint64_t seed = 0;
  int threads = 0;   ///< 0: one per core
  void Validate() const;
};

struct DemoStep {
  std::string name, command;  ///< the keyshape command line the step amounts to
  double seconds = 0;
};

struct DemoResult {
  std::vector<DemoStep> steps;
  std::filesystem::path report;  ///< OUT/index.html
};

/// Runs (or resumes) the demo. `stage(name)` is called as each step starts and returns its progress callback.
DemoResult RunDemo(const DemoConfig& config, const std::function<ProgressCallback(const std::string&)>& stage = {});

}  // namespace keyshape::report
