#pragma once
/// `keyshape voxelize`: a labelled scan's frames as (partial observation, complete occupancy) pairs in viewer-centred
/// grids, with the keypoints in each grid, and the dataset folder they are appended to.
///
/// DS/dataset.json   {"format": "keyshape-dataset", "version": 1, "grid": {"resolution", "extent_m", "front_margin",
///                    "encoding": "partial: 0 unknown, 1 free, 2 occupied; occupancy: 0/1"}, "category",
///                    "keypoint_names", "splits": {"train": [instances], "val", "test"}, "samples",
///                    "files": [{"path", "scan", "instance", "split", "samples", "crc32"}], "failed": [{"scan", "reason"}]}
/// DS/samples/NAME.npz  one file per scan, leading frame axis N: partial uint8 [N,R,R,R], occupancy uint8 [N,R,R,R],
///                    T_camera_grid float32 [N,4,4], keypoints_grid float32 [N,K,3], keypoints_valid uint8 [N,K],
///                    frame int32 [N]

#include <filesystem>
#include <string>
#include <vector>

#include "datasets/Dataset.hpp"
#include "datasets/Progress.hpp"
#include "voxelize/Grid.hpp"
#include "voxelize/Partial.hpp"

namespace keyshape::voxelize {

struct VoxelizeConfig {
  GridSpec grid;
  PartialConfig partial;
  int min_visible_px = 200;  ///< frames that see less of the object are left out
  /// A masked reading farther than this behind the object mesh's surface saw the background: not object surface.
  double surface_tolerance_m = 0.01;
  int threads = 0;           ///< frames at once; 0: one per core
  void Validate() const;
};

/// The samples of one scan, in frame order; arrays flattened in C order.
struct ScanSamples {
  std::string scan;                      ///< the scan folder's name
  std::string category;
  std::vector<std::string> keypoint_names;
  std::vector<int> frames;               ///< the frames that became samples
  std::vector<uint8_t> partial, occupancy;
  std::vector<float> T_camera_grid, keypoints_grid;
  std::vector<uint8_t> keypoints_valid;
  int Count() const { return static_cast<int>(frames.size()); }
};

/// Reads SCAN/label/ and SCAN/recon/poses_refined.txt. Throws InputError naming the file and frame on bad input
/// (no label/, a missing mask, a frame count that differs).
ScanSamples VoxelizeScan(const std::filesystem::path& scan, const VoxelizeConfig& config,
                         const ProgressCallback& progress = {});

/// The .npz bytes of `samples`.
std::string EncodeSamples(const ScanSamples& samples, const GridSpec& grid);

/// The split of an object instance: a hash of its name, so an instance never changes split as scans are added
/// (80 % train, 10 % val, 10 % test).
std::string SplitOf(const std::string& instance);

/// Adds a scan's samples to the dataset at `dataset` (created when absent; a scan already there is replaced): the
/// samples file first, then dataset.json, both atomically. A dataset made with another grid, category or keypoints
/// is an InputError. Not safe to call for one dataset from several threads at once.
void AddToDataset(const std::filesystem::path& dataset, const ScanSamples& samples, const GridSpec& grid);

/// Records a scan that could not be made into samples (replacing its earlier files or failure).
void RecordFailure(const std::filesystem::path& dataset, const std::string& scan, const std::string& reason,
                   const GridSpec& grid);

/// VoxelizeScan, then AddToDataset. Returns the samples added.
int AppendToDataset(const std::filesystem::path& dataset, const std::filesystem::path& scan, const VoxelizeConfig& config,
                    const ProgressCallback& progress = {});

/// Joins datasets of the same grid, category and keypoints (shards of one build) into `out`: sample files copied,
/// files and failures united (a scan in several: the last one given wins), splits and counts recomputed.
void MergeDatasets(const std::vector<std::filesystem::path>& datasets, const std::filesystem::path& out);

}  // namespace keyshape::voxelize
