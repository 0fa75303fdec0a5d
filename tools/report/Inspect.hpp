#pragma once
/// `keyshape inspect DS|SCAN|RUN`: what a dataset, a scan or a training run holds, whether every file of it is
/// sound (--check), and contact sheets of it as PNG (--render).

#include <filesystem>
#include <string>
#include <vector>

#include "datasets/Progress.hpp"

namespace keyshape::report {

enum class InspectKind { kDataset, kScan, kRun };

/// What `path` is: a folder with dataset.json, scan.json or run.json. Throws InputError otherwise.
InspectKind KindOf(const std::filesystem::path& path);

struct InspectResult {
  std::string summary;                ///< several lines for a person
  std::vector<std::string> problems;  ///< one line per damaged or missing file, naming it (and the frame)
  std::vector<std::filesystem::path> rendered;  ///< PNGs written under --render
};

struct InspectConfig {
  bool check = false;                ///< read and verify everything; problems make the command fail
  std::filesystem::path render;      ///< non-empty: write contact sheets here
  int render_items = 8;              ///< samples or frames per sheet
  std::filesystem::path scans;       ///< a dataset's scan folders, for the cross-references; empty: DS/../scans
};

/// Every file is read once: a damaged one is listed in `problems` and the rest still summarised. Without `check`,
/// a scan's frames are sampled for the summary instead of all read.
InspectResult Inspect(const std::filesystem::path& path, const InspectConfig& config,
                      const ProgressCallback& progress = {});

}  // namespace keyshape::report
