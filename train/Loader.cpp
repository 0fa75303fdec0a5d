#include "train/internal/Loader.hpp"

#include <algorithm>
#include <numeric>
#include <random>

namespace keyshape::train {
namespace {

uint64_t Mix(uint64_t x) {  // SplitMix64's finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

uint64_t Seed(uint64_t seed, int64_t a, int64_t b = 0) {
  return Mix(Mix(Mix(seed) ^ static_cast<uint64_t>(a)) ^ static_cast<uint64_t>(b));
}

}  // namespace

std::vector<SampleRef> EpochOrder(const std::vector<DatasetFile>& files, uint64_t seed, int epoch, int shuffle_files,
                                  bool shuffle) {
  std::vector<int> file_order(files.size());
  std::iota(file_order.begin(), file_order.end(), 0);
  std::mt19937_64 rng(Seed(seed, epoch, -1));
  if (shuffle) std::shuffle(file_order.begin(), file_order.end(), rng);
  std::vector<SampleRef> order;
  const size_t window = std::max(1, shuffle_files);
  for (size_t start = 0; start < file_order.size(); start += window) {
    const size_t first = order.size();
    for (size_t f = start; f < std::min(file_order.size(), start + window); ++f) {
      for (int i = 0; i < files[file_order[f]].samples; ++i) order.push_back({file_order[f], i});
    }
    if (shuffle) std::shuffle(order.begin() + static_cast<std::ptrdiff_t>(first), order.end(), rng);
  }
  return order;
}

SampleReader::SampleReader(const DatasetInfo& info, std::vector<DatasetFile> files, int capacity)
    : info_(info), files_(std::move(files)), capacity_(std::max(1, capacity)) {}

const SampleBlock& SampleReader::Block(int file) {
  for (auto it = cache_.begin(); it != cache_.end(); ++it) {
    if (it->first == file) {
      cache_.splice(cache_.begin(), cache_, it);
      return cache_.front().second;
    }
  }
  cache_.emplace_front(file, ReadSampleFile(info_, files_[file]));
  while (static_cast<int>(cache_.size()) > capacity_) cache_.pop_back();
  return cache_.front().second;
}

Batch SampleReader::Read(const std::vector<SampleRef>& refs, const Augment& augment, uint64_t seed, int epoch,
                         int64_t first) {
  const int B = static_cast<int>(refs.size()), R = info_.resolution;
  const int K = static_cast<int>(info_.keypoint_names.size());
  const int64_t count = info_.GridCount();
  const float voxel = static_cast<float>(info_.Voxel()), extent = static_cast<float>(info_.extent_m);
  Batch batch;
  batch.partial = torch::zeros({B, R, R, R}, torch::kUInt8);
  batch.occupancy = torch::zeros({B, R, R, R}, torch::kFloat32);
  batch.distance = torch::full({B, R, R, R}, -1.f, torch::kFloat32);  // cells shifted in from outside: far outside
  const int P = info_.point_samples;
  batch.points = torch::zeros({B, P, 3}, torch::kFloat32);
  batch.point_distance = torch::zeros({B, P}, torch::kFloat32);
  batch.point_valid = torch::zeros({B, P}, torch::kFloat32);
  batch.keypoints = torch::zeros({B, K, 3}, torch::kFloat32);
  batch.valid = torch::zeros({B, K}, torch::kFloat32);
  uint8_t* partial = batch.partial.data_ptr<uint8_t>();
  float* occupancy = batch.occupancy.data_ptr<float>();
  float* distance = batch.distance.data_ptr<float>();
  const float per_truncation = 1.f / static_cast<float>(info_.distance_truncation_m);
  float* keypoints = batch.keypoints.data_ptr<float>();
  float* valid = batch.valid.data_ptr<float>();
  for (int n = 0; n < B; ++n) {
    const SampleBlock& block = Block(refs[n].file);
    const int s = refs[n].index;
    bool flip = false;
    int shift[3] = {0, 0, 0};
    if (augment.flip || augment.shift > 0) {
      std::mt19937_64 rng(Seed(seed, epoch, first + n));
      flip = augment.flip && (rng() & 1);
      std::uniform_int_distribution<int> draw(-augment.shift, augment.shift);
      for (int& d : shift) d = augment.shift > 0 ? draw(rng) : 0;
    }
    const uint8_t* in_partial = block.partial.data() + s * count;
    const uint8_t* in_occupancy = block.occupancy.data() + s * count;
    const float* in_distance = block.distance.data() + s * count;
    // out[i, j, k] = in[flip(i - shift_i), j - shift_j, k - shift_k]; cells shifted in from outside are unknown/empty.
    for (int i = 0; i < R; ++i) {
      const int si = i - shift[0];
      if (si < 0 || si >= R) continue;
      const int from_i = flip ? R - 1 - si : si;
      for (int j = 0; j < R; ++j) {
        const int sj = j - shift[1];
        if (sj < 0 || sj >= R) continue;
        const int k0 = std::max(0, shift[2]), k1 = std::min(R, R + shift[2]);
        const int64_t out_row = n * count + (int64_t(i) * R + j) * R, in_row = (int64_t(from_i) * R + sj) * R;
        for (int k = k0; k < k1; ++k) {
          partial[out_row + k] = in_partial[in_row + k - shift[2]];
          occupancy[out_row + k] = in_occupancy[in_row + k - shift[2]];
          distance[out_row + k] = std::clamp(in_distance[in_row + k - shift[2]] * per_truncation, -1.f, 1.f);
        }
      }
    }
    // Points move as the grid's contents do: a flip mirrors x to extent - x, a shift of a voxel moves them a voxel.
    const auto move = [&](const float* p, float* out) {
      out[0] = (flip ? extent - p[0] : p[0]) + shift[0] * voxel;
      out[1] = p[1] + shift[1] * voxel;
      out[2] = p[2] + shift[2] * voxel;
      bool inside = true;
      for (int a = 0; a < 3; ++a) inside = inside && out[a] >= 0 && out[a] < extent;
      return inside;
    };
    float* points = batch.points.data_ptr<float>() + int64_t(n) * P * 3;
    float* point_distance = batch.point_distance.data_ptr<float>() + int64_t(n) * P;
    float* point_valid = batch.point_valid.data_ptr<float>() + int64_t(n) * P;
    for (int q = 0; q < P; ++q) {
      const bool inside = move(block.points.data() + (int64_t(s) * P + q) * 3, points + 3 * q);
      point_distance[q] = std::clamp(block.point_distance[int64_t(s) * P + q] * per_truncation, -1.f, 1.f);
      point_valid[q] = inside ? 1.f : 0.f;
      if (!inside) points[3 * q] = points[3 * q + 1] = points[3 * q + 2] = 0.f;
    }
    // A mirrored object's left keypoint is the original's right one (datasets/Category.hpp).
    for (int q = 0; q < K; ++q) {
      const int from = flip ? info_.keypoint_mirror[q] : q;
      const float* p = block.keypoints_grid.data() + (int64_t(s) * K + from) * 3;
      float* out = keypoints + (int64_t(n) * K + q) * 3;
      const bool inside = move(p, out) && block.keypoints_valid[int64_t(s) * K + from] != 0;
      valid[int64_t(n) * K + q] = inside ? 1.f : 0.f;
      if (!inside) out[0] = out[1] = out[2] = 0.f;
    }
  }
  return batch;
}

}  // namespace keyshape::train
