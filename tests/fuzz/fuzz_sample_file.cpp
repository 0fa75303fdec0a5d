// A dataset's sample file (ReadSampleFile: the .npz reader and the shape, dtype and value checks). The harness lists
// the file in dataset.json with its true checksum, so the bytes reach the parser; the first byte is the sample count
// dataset.json claims.
#include <cmath>

#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/Npz.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(sample_file) {
  if (size == 0) return false;
  keyshape::DatasetInfo info;
  info.root = keyshape::fuzz::Scratch() / "samples";
  info.resolution = 4;
  info.extent_m = 0.2;
  info.distance_truncation_m = 0.1;
  info.point_samples = 5;
  info.keypoint_names = {"bottom_center", "top_center", "handle_center"};
  const std::string_view bytes = keyshape::fuzz::View(data + 1, size - 1);
  const keyshape::DatasetFile file{.path = "s.npz", .scan = "s", .instance = "i", .split = "train",
                                   .crc32 = keyshape::Crc32Hex(bytes), .samples = data[0] % 4};
  std::filesystem::create_directories(info.root);
  keyshape::fuzz::WriteBytes(info.root / file.path, bytes);
  try {
    const keyshape::SampleBlock block = keyshape::ReadSampleFile(info, file);
    const size_t n = block.count, voxels = n * 64;
    if (block.partial.size() != voxels || block.occupancy.size() != voxels || block.distance.size() != voxels ||
        block.points.size() != n * 15 || block.point_distance.size() != n * 5 ||
        block.T_camera_grid.size() != n * 16 ||
        block.keypoints_grid.size() != n * 9 || block.keypoints_valid.size() != n * 3 || block.frames.size() != n) {
      __builtin_trap();
    }
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
