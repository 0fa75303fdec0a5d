#pragma once
/// A keyshape dataset (docs/datasets.md): dataset.json, its index, is read (ReadDatasetInfo), written and merged
/// here alone; the per-scan sample files are checked as they are read, for the stages that consume datasets (train,
/// eval, inspect). voxelize encodes the sample files and adds them through AddSampleFile.
///
/// DS/dataset.json   {"format": "keyshape-dataset", "version": 3, "grid": {"resolution", "extent_m", "front_margin",
///                    "distance_band_m", "distance_truncation_m", "point_samples", "encoding", "axes"}, "category",
///                    "keypoint_names", "keypoint_mirror", "splits": {"train": [instances], "val", "test"}, "samples",
///                    "files": [{"path", "scan", "instance", "split", "samples", "crc32"}], "failed": [{"scan", "reason"}]}
/// DS/samples/NAME.npz  one file per scan, leading frame axis N: partial uint8 [N,R,R,R], occupancy uint8 [N,R,R,R],
///                    distance float16 [N,R,R,R] (metres: the hybrid distance target of voxelize/Occupancy.hpp),
///                    points float16 [N,P,3] (the point decoder's training points, metres in the grid frame),
///                    point_distance float16 [N,P] (the same target at each point, metres),
///                    T_camera_grid float32 [N,4,4], keypoints_grid float32 [N,K,3], keypoints_valid uint8 [N,K],
///                    frame int32 [N]

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace keyshape {

inline constexpr const char* kDatasetFormat = "keyshape-dataset";
/// 2: the distance array and the grid's distance_band_m and distance_truncation_m.
/// 3: the points and point_distance arrays, and the grid's point_samples.
inline constexpr int kDatasetVersion = 3;

/// Why a dataset.json of `version` cannot be read (how to rebuild it), or empty when it can.
std::string DatasetVersionProblem(int version);

/// One sample file of dataset.json's "files": a scan's frames.
struct DatasetFile {
  std::string path;  ///< relative to the dataset folder, e.g. "samples/mug_0003.npz"
  std::string scan, instance, split, crc32;
  int samples = 0;
};

struct DatasetInfo {
  std::filesystem::path root;
  int resolution = 0;
  double extent_m = 0, front_margin = 0;
  double distance_band_m = 0, distance_truncation_m = 0;  ///< the distance target's (voxelize/Occupancy.hpp)
  int point_samples = 0;  ///< P: the point decoder's training points per sample
  std::string category;
  std::vector<std::string> keypoint_names;
  /// For each keypoint, its image under the grid's x mirror (datasets/Category.hpp); from the names when the file
  /// has none.
  std::vector<int> keypoint_mirror;
  std::vector<DatasetFile> files;
  std::vector<std::pair<std::string, std::string>> failed;  ///< scan, why
  int samples = 0;

  double Voxel() const { return extent_m / resolution; }
  int64_t GridCount() const { return int64_t(resolution) * resolution * resolution; }
  /// The files of split `name` ("train", "val", "test"), in dataset.json's order.
  std::vector<DatasetFile> Split(const std::string& name) const;
  int SplitSamples(const std::string& name) const;
  /// Identifies the data: the CRC-32 of the files' paths and checksums, 8 hexadecimal digits.
  std::string Checksum() const;
};

/// dataset.json of `dataset`. Throws InputError naming the file on a missing or malformed index, an unknown format
/// or version, or a file entry without its fields.
DatasetInfo ReadDatasetInfo(const std::filesystem::path& dataset);

/// The grid as dataset.json records it: R voxels a side, the cube's edge, the share of it in front of the object,
/// the distance target's thin-wall band and truncation, and the training points per sample.
struct DatasetGrid {
  int resolution = 0;
  double extent_m = 0, front_margin = 0;
  double distance_band_m = 0, distance_truncation_m = 0;
  int point_samples = 0;
};

/// A scan's sample file, as its entry in dataset.json names it.
struct SampleFileEntry {
  std::string scan;      ///< the scan folder's name: the file is samples/SCAN.npz
  std::string instance;  ///< the object instance, whose split the scan takes; empty: the scan
  std::string category;
  std::vector<std::string> keypoint_names;
  int samples = 0;
};

/// The split of an object instance: a hash of its name, so an instance never changes split as scans are added
/// (80 % train, 10 % val, 10 % test).
std::string SplitOf(const std::string& instance);

/// Adds a scan's sample file to the dataset at `dataset` (created when absent; a scan already there is replaced):
/// `encode` gives the .npz bytes once the index has accepted the scan; the samples file is written first, then
/// dataset.json, both atomically. A dataset made with another grid, category or keypoints is an InputError. Not
/// safe to call for one dataset from several threads at once.
void AddSampleFile(const std::filesystem::path& dataset, const DatasetGrid& grid, const SampleFileEntry& entry,
                   const std::function<std::string()>& encode);

/// Records a scan that could not be made into samples (replacing its earlier files or failure).
void RecordFailure(const std::filesystem::path& dataset, const std::string& scan, const std::string& reason,
                   const DatasetGrid& grid);

/// Joins datasets of the same grid, category and keypoints (shards of one build) into `out`: sample files copied,
/// files and failures united (a scan in several: the last one given wins), splits and counts recomputed.
void MergeDatasets(const std::vector<std::filesystem::path>& datasets, const std::filesystem::path& out);

/// The arrays of one sample file, shapes checked against the dataset: n samples of the grid's R^3 voxels and K
/// keypoints, C order.
struct SampleBlock {
  int count = 0;
  std::vector<uint8_t> partial;          ///< [n, R, R, R]: 0 unknown, 1 free, 2 occupied
  std::vector<uint8_t> occupancy;        ///< [n, R, R, R]: 0 empty, 1 occupied
  std::vector<float> distance;           ///< [n, R, R, R]: metres, within +-distance_truncation_m
  std::vector<float> points;             ///< [n, P, 3]: metres in the grid frame, inside the grid
  std::vector<float> point_distance;     ///< [n, P]: metres, within +-distance_truncation_m
  std::vector<float> T_camera_grid;      ///< [n, 4, 4]
  std::vector<float> keypoints_grid;     ///< [n, K, 3], metres in the grid frame
  std::vector<uint8_t> keypoints_valid;  ///< [n, K]: 1 where the keypoint lies inside the grid
  std::vector<int32_t> frames;           ///< [n]: the scan's frame of each sample

  /// Sample `n`'s T_camera_grid.
  Eigen::Matrix4f CameraFromGrid(int64_t n) const {
    return Eigen::Map<const Eigen::Matrix<float, 4, 4, Eigen::RowMajor>>(T_camera_grid.data() + 16 * n);
  }
};

/// Reads `file` of `info`. Throws InputError naming the file on a checksum that differs from dataset.json, a
/// truncated or corrupt archive, a missing array, or a shape, dtype or value that does not fit the dataset.
SampleBlock ReadSampleFile(const DatasetInfo& info, const DatasetFile& file);

}  // namespace keyshape
