#pragma once
/// `keyshape voxelize`: a labelled scan's frames as (partial observation, complete occupancy) pairs in viewer-centred
/// grids, with the keypoints in each grid, and the dataset folder they are appended to.
///
/// The dataset's format (dataset.json and DS/samples/NAME.npz) is datasets/Dataset.hpp's; voxelize encodes a scan's
/// samples file and adds it through AddSampleFile.

#include <filesystem>
#include <string>
#include <vector>

#include "datasets/Dataset.hpp"
#include "datasets/Progress.hpp"
#include "voxelize/Grid.hpp"
#include "voxelize/Partial.hpp"

namespace keyshape::voxelize {

struct VoxelizeConfig {
  GridSpec grid{.extent_m = 0};  ///< extent 0: the scan's category's (GridForCategory)
  PartialConfig partial;
  int min_visible_px = 200;  ///< frames that see less of the object are left out
  int threads = 0;           ///< frames at once; 0: one per core

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    c.grid.Visit(v);
    v(Setting{.key = "min_visible_px",
              .flag = "--min-visible",
              .help = "Frames seeing fewer object pixels with depth are left out",
              .check = SettingCheck::kPositive},
      c.min_visible_px);
    c.partial.Visit(v);
    v(ThreadsSetting("voxelize.threads"), c.threads);
  }
};

/// The samples of one scan, in frame order; arrays flattened in C order.
struct ScanSamples {
  std::string scan;                      ///< the scan folder's name
  std::string instance;                  ///< scan.json's instance (empty: the scan), which decides the split
  std::string category;
  GridSpec grid;                         ///< the grid the samples are in (its extent resolved)
  std::vector<std::string> keypoint_names;
  std::vector<int> frames;               ///< the frames that became samples
  std::vector<uint8_t> partial, occupancy;
  std::vector<float> distance;           ///< the hybrid distance target, metres (voxelize/Occupancy.hpp)
  std::vector<float> points;             ///< [N, kPointSamples, 3] the point decoder's training points, grid frame
  std::vector<float> point_distance;     ///< [N, kPointSamples] the hybrid distance target at each point, metres
  std::vector<float> T_camera_grid, keypoints_grid;
  std::vector<uint8_t> keypoints_valid;
  int Count() const { return static_cast<int>(frames.size()); }
};

/// Reads SCAN/label/ and SCAN/recon/poses_refined.txt. Throws InputError naming the file and frame on bad input
/// (no label/, a missing mask, a frame count that differs).
ScanSamples VoxelizeScan(const std::filesystem::path& scan, const VoxelizeConfig& config,
                         const ProgressCallback& progress = {});

/// `grid` with its extent resolved: as given, or when 0 the scan's own (scan.json's grid_extent_m, `scan_extent_m`)
/// or the built-in extent of `category` (datasets/Category.hpp). Throws InputError naming `scan_json` when there is
/// none.
GridSpec GridForCategory(GridSpec grid, const std::string& category, const std::filesystem::path& scan_json,
                         double scan_extent_m = 0);

/// The grid as dataset.json records it, with the distance target's band and truncation for this grid's voxels.
DatasetGrid DatasetGridOf(const GridSpec& grid);

/// The .npz bytes of `samples`.
std::string EncodeSamples(const ScanSamples& samples);

/// Adds a scan's samples to the dataset at `dataset`, in their grid: EncodeSamples, then AddSampleFile
/// (datasets/Dataset.hpp).
void AddToDataset(const std::filesystem::path& dataset, const ScanSamples& samples);

/// VoxelizeScan, then AddToDataset. Returns the samples added.
int AppendToDataset(const std::filesystem::path& dataset, const std::filesystem::path& scan, const VoxelizeConfig& config,
                    const ProgressCallback& progress = {});

}  // namespace keyshape::voxelize
