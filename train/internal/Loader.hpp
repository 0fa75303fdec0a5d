#pragma once
/// The training loader: an epoch's sample order, bounded-memory reading of the sample files, augmentation, batches.
///
/// Order: the split's files are shuffled, cut into windows of `shuffle_files` files, and the samples of each window
/// shuffled together, all from (seed, epoch) alone: the order needs no state, a resumed run sees the same batches,
/// and at most a window of decoded files is held at once. Augmentation draws from (seed, epoch, position) likewise.

#include <cstdint>
#include <list>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "datasets/Dataset.hpp"

namespace keyshape::train {

struct SampleRef {
  int file = 0;   ///< into the split's files
  int index = 0;  ///< sample within the file
};

/// The epoch's order of every sample of `files`; unshuffled (file order) when `shuffle` is false.
std::vector<SampleRef> EpochOrder(const std::vector<DatasetFile>& files, uint64_t seed, int epoch, int shuffle_files,
                                  bool shuffle);

struct Augment {
  bool flip = false;
  int shift = 0;  ///< up to this many voxels per axis
};

struct Batch {
  torch::Tensor partial;    ///< uint8 [B, R, R, R]
  torch::Tensor occupancy;  ///< float [B, R, R, R]
  torch::Tensor distance;   ///< float [B, R, R, R]: the distance target over its truncation, in [-1, 1]
  torch::Tensor points;          ///< float [B, P, 3]: the training points, grid frame, metres
  torch::Tensor point_distance;  ///< float [B, P]: the distance target at them over its truncation, in [-1, 1]
  torch::Tensor point_valid;     ///< float [B, P]: 0 where a shift took the point out of the grid
  torch::Tensor keypoints;  ///< float [B, K, 3], grid frame, metres
  torch::Tensor valid;      ///< float [B, K]
};

/// Decoded sample files of one split, the most recently used `capacity` kept.
class SampleReader {
 public:
  SampleReader(const DatasetInfo& info, std::vector<DatasetFile> files, int capacity);
  const std::vector<DatasetFile>& files() const { return files_; }
  /// The batch of `refs`; with `augment`, sample n is flipped and shifted by draws from (seed, epoch, first + n).
  Batch Read(const std::vector<SampleRef>& refs, const Augment& augment, uint64_t seed, int epoch, int64_t first);

 private:
  const SampleBlock& Block(int file);

  const DatasetInfo& info_;
  std::vector<DatasetFile> files_;
  int capacity_;
  std::list<std::pair<int, SampleBlock>> cache_;  // most recent first
};

}  // namespace keyshape::train
