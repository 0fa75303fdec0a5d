#pragma once
/// A small dataset of analytic objects, written through voxelize's dataset writer: solid upright cylinders of
/// random size and place in R^3 grids, seen along +z (the camera's axis): free up to the first occupied voxel of each
/// column, that voxel occupied, unknown behind. Keypoints: the centres of the bottom and top faces. Learning to
/// complete the unseen back from the front is the task the shape completer learns on real scans.

#include <filesystem>

namespace keyshape::testing {

struct SyntheticDatasetConfig {
  int resolution = 16;
  double extent_m = 0.24;
  int files = 12;            ///< instances (one file each); splits come from their names' hashes
  int samples_per_file = 16;
  unsigned seed = 0;
  /// Mugs of a kind: a box handle on the +x side (or -x, at random), keypoints bottom_center, top_center and
  /// handle_center as the mug category's.
  bool handles = false;
};

/// Writes the dataset into `dataset` (replacing one there). Guarantees at least one val instance.
void WriteSyntheticDataset(const std::filesystem::path& dataset, const SyntheticDatasetConfig& config = {});

}  // namespace keyshape::testing
