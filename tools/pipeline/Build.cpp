#include "tools/pipeline/Build.hpp"

#include <algorithm>
#include <atomic>
#include <mutex>

#include "datasets/AtomicFile.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/Parallel.hpp"
#include "datasets/Scan.hpp"
#include "datasets/Settings.hpp"
#include "datasets/Text.hpp"

namespace keyshape::pipeline {
namespace fs = std::filesystem;
std::string ScanStamp(const BuildConfig& config) {
  Fingerprint fingerprint;
  fingerprint.Add(FingerprintText(config));
  return fingerprint.Hex();
}

void BuildConfig::Validate() const {
  reconstruct.Validate();
  label.Validate();
  voxelize.Validate();
  KS_THROW_UNLESS(jobs >= 0 && shards >= 1 && shard >= 0 && shard < shards, "--shard i/n needs 0 <= i < n", jobs, shard,
                  shards);
}

std::vector<fs::path> ListScans(const fs::path& folder) {
  std::error_code error;
  if (!fs::is_directory(folder, error)) throw InputError(folder, std::nullopt, "scans folder not found");
  std::vector<fs::path> scans;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || !fs::exists(entry.path() / "scan.json")) continue;
    if (name.ends_with("_background") && fs::exists(folder / name.substr(0, name.size() - 11) / "scan.json")) continue;
    scans.push_back(entry.path());
  }
  std::sort(scans.begin(), scans.end());
  return scans;
}

namespace {

/// `grid` with its extent resolved when it is 0: the category's of the first scan whose scan.json reads (a scan that
/// does not read fails on its own, recorded like any other).
voxelize::GridSpec BuildGrid(const voxelize::GridSpec& grid, const std::vector<fs::path>& scans) {
  if (grid.extent_m > 0 || scans.empty()) return grid;
  std::string first_error;
  for (const fs::path& scan : scans) {
    const fs::path scan_json = scan / "scan.json";
    ScanInfo info;
    try {
      info = ParseScanJson(ReadFileBytes(scan_json), scan_json);
    } catch (const std::exception& error) {
      if (first_error.empty()) first_error = error.what();
      continue;
    }
    return voxelize::GridForCategory(grid, info.category, scan_json, info.grid_extent_m);
  }
  throw InputError(scans.front().parent_path(), std::nullopt,
                   "no scan's scan.json reads, so the grid has no category (first: " + first_error + ")");
}

}  // namespace

BuildResult BuildDataset(const fs::path& folder, const fs::path& out, const BuildConfig& config,
                         const ProgressCallback& progress) {
  config.Validate();
  if (fs::exists(out / "dataset.json")) ReadDatasetInfo(out);  // an older dataset is refused before any work
  const std::vector<fs::path> all = ListScans(folder);
  std::vector<fs::path> mine;
  for (size_t i = 0; i < all.size(); ++i) {
    if (static_cast<int>(i % config.shards) == config.shard) mine.push_back(all[i]);
  }
  BuildResult result;
  result.scans = static_cast<int>(mine.size());
  // Without --extent, the grid is the category's: the first scan's, which a scan of another category cannot join.
  BuildConfig per_scan = config;
  per_scan.voxelize.grid = BuildGrid(config.voxelize.grid, mine);
  const voxelize::GridSpec& grid = per_scan.voxelize.grid;
  const std::string stamp = ScanStamp(per_scan);
  fs::create_directories(out / "build");
  const int jobs = std::max(1, std::min(ThreadCount(config.jobs), static_cast<int>(mine.size())));
  // With several scans at once each stage runs single-threaded: scans are the coarser, better-balanced unit.
  const int threads = jobs > 1 ? 1 : 0;
  per_scan.reconstruct.tsdf.threads = threads;
  per_scan.reconstruct.meshing.threads = threads;
  per_scan.label.threads = threads;
  per_scan.voxelize.threads = threads;
  std::mutex index;  // dataset.json is read, changed and written by one scan at a time
  std::atomic<int> built{0}, skipped{0}, failed{0};
  // Progress comes from the calling thread only: the callback (a terminal bar) is not made for several threads.
  ParallelForEach(
      static_cast<int>(mine.size()), jobs,
      [&](int k) {
        const fs::path& scan = mine[k];
        const std::string name = scan.filename().string();
        const fs::path stamp_file = out / "build" / (name + ".done");
        if (fs::exists(stamp_file) && ReadFileBytes(stamp_file) == stamp && fs::exists(out / "samples" / (name + ".npz"))) {
          ++skipped;
          return;
        }
        try {
          std::error_code error;
          fs::remove(stamp_file, error);
          const ScanReader reader(scan);
          reconstruct::WriteReconstruction(scan, reconstruct::Reconstruct(reader, per_scan.reconstruct),
                                           per_scan.reconstruct);
          label::LabelScan(scan, per_scan.label);
          const voxelize::ScanSamples samples = voxelize::VoxelizeScan(scan, per_scan.voxelize);
          {
            const std::lock_guard lock(index);
            voxelize::AddToDataset(out, samples);
          }
          WriteFileAtomic(stamp_file, stamp);
          ++built;
        } catch (const std::exception& error) {
          const std::lock_guard lock(index);
          RecordFailure(out, name, error.what(), voxelize::DatasetGridOf(grid));
          ++failed;
        }
      },
      progress);
  result.built = built, result.up_to_date = skipped, result.failed = failed;
  if (fs::exists(out / "dataset.json")) result.samples = ReadDatasetInfo(out).samples;
  return result;
}

}  // namespace keyshape::pipeline
