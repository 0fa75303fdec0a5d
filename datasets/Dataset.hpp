#pragma once
/// Reading a keyshape dataset (DESIGN.md): dataset.json and the per-scan sample files, checked as they are read,
/// for the stages that consume datasets (train, infer's eval, inspect). voxelize writes them.

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace keyshape {

inline constexpr const char* kDatasetFormat = "keyshape-dataset";
inline constexpr int kDatasetVersion = 1;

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
  std::string category;
  std::vector<std::string> keypoint_names;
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

/// The arrays of one sample file, shapes checked against the dataset: n samples of the grid's R^3 voxels and K
/// keypoints, C order.
struct SampleBlock {
  int count = 0;
  std::vector<uint8_t> partial;          ///< [n, R, R, R]: 0 unknown, 1 free, 2 occupied
  std::vector<uint8_t> occupancy;        ///< [n, R, R, R]: 0 empty, 1 occupied
  std::vector<float> T_camera_grid;      ///< [n, 4, 4]
  std::vector<float> keypoints_grid;     ///< [n, K, 3], metres in the grid frame
  std::vector<uint8_t> keypoints_valid;  ///< [n, K]: 1 where the keypoint lies inside the grid
  std::vector<int32_t> frames;           ///< [n]: the scan's frame of each sample
};

/// Reads `file` of `info`. Throws InputError naming the file on a checksum that differs from dataset.json, a
/// truncated or corrupt archive, a missing array, or a shape, dtype or value that does not fit the dataset.
SampleBlock ReadSampleFile(const DatasetInfo& info, const DatasetFile& file);

}  // namespace keyshape
