#include "reconstruct/TsdfVolume.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "datasets/Error.hpp"
#include "reconstruct/internal/Parallel.hpp"

namespace keyshape::reconstruct {
namespace fs = std::filesystem;
namespace {

constexpr float kTsdfScale = 32767.f;
constexpr int kAllocationStride = 4;

/// Round to nearest for |x| <= 32767 without a libm call (std::lround is one, per voxel).
int16_t RoundToInt16(float x) { return static_cast<int16_t>(x + (x >= 0 ? 0.5f : -0.5f)); }

/// The block index packed in a BlockKey (sign-extending each 21-bit field).
BlockIndex KeyBlock(uint64_t key) {
  auto field = [key](int shift) {
    const int value = static_cast<int>((key >> shift) & ((1u << 21) - 1));
    return value >= (1 << 20) ? value - (1 << 21) : value;
  };
  return {field(0), field(21), field(42)};
}
constexpr float kWeightScale = 256.f;

/// Depth with unusable readings zeroed: out of range, or on a discontinuity (a 4-neighbour jumps by more than
/// edge_jump of the depth), where a reading mixes foreground and background.
cv::Mat UsableDepth(const cv::Mat& depth_m, const TsdfConfig& config) {
  cv::Mat out(depth_m.size(), CV_32FC1, cv::Scalar(0));
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* row = depth_m.ptr<float>(v);
    const float* up = depth_m.ptr<float>(std::max(0, v - 1));
    const float* down = depth_m.ptr<float>(std::min(depth_m.rows - 1, v + 1));
    float* o = out.ptr<float>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const float d = row[u];
      if (!(d >= config.min_depth_m && d <= config.max_depth_m)) continue;
      const float limit = config.edge_jump * d;
      const float neighbours[4] = {row[std::max(0, u - 1)], row[std::min(depth_m.cols - 1, u + 1)], up[u], down[u]};
      bool edge = false;
      for (const float n : neighbours) edge = edge || n <= 0 || std::abs(n - d) > limit;
      if (!edge) o[u] = d;
    }
  }
  return out;
}

/// Inverse-variance weight of a reading at depth z under the Kinect v1 noise model (Nguyen et al. 2012),
/// relative to a reading at 0.5 m: farther readings count less.
float NoiseWeight(float z) {
  auto sigma = [](float d) { return 0.0012f + 0.0019f * (d - 0.4f) * (d - 0.4f); };
  const float ratio = sigma(0.5f) / sigma(z);
  // At least 1/64: a far reading still counts (and survives the weight's 1/256 steps).
  return std::clamp(ratio * ratio, 1.f / 64, 1.f);
}

}  // namespace

BlockIndex BlockOf(const Eigen::Vector3i& voxel) {
  // Arithmetic shift: floor division by 8 for negative indices too.
  return {voxel.x() >> 3, voxel.y() >> 3, voxel.z() >> 3};
}

int VoxelOffset(const Eigen::Vector3i& voxel) {
  return ((voxel.z() & 7) * kBlockSide + (voxel.y() & 7)) * kBlockSide + (voxel.x() & 7);
}

const Voxel* TsdfVolume::FindVoxel(const Eigen::Vector3i& voxel) const {
  const Block* block = FindBlock(BlockOf(voxel));
  return block == nullptr ? nullptr : &block->voxels[VoxelOffset(voxel)];
}

uint64_t BlockKey(const BlockIndex& index) {
  const uint64_t mask = (1u << 21) - 1;
  return (static_cast<uint64_t>(index.x()) & mask) | ((static_cast<uint64_t>(index.y()) & mask) << 21) |
         ((static_cast<uint64_t>(index.z()) & mask) << 42);
}

void TsdfConfig::Validate() const {
  KS_THROW_UNLESS(std::isfinite(voxel_size_m) && voxel_size_m > 0, voxel_size_m);
  KS_THROW_UNLESS(std::isfinite(truncation_m) && truncation_m >= voxel_size_m, "truncation must be at least a voxel",
                  truncation_m, voxel_size_m);
  KS_THROW_UNLESS(min_depth_m >= 0 && max_depth_m > min_depth_m, min_depth_m, max_depth_m);
  KS_THROW_UNLESS(max_weight >= 1 && max_weight < 255, max_weight);
  KS_THROW_UNLESS(edge_jump > 0, edge_jump);
  KS_THROW_UNLESS(threads >= 0, threads);
}

TsdfVolume::TsdfVolume(const TsdfConfig& config) : config_(config) { config_.Validate(); }

int TsdfVolume::AllocateBlock(const BlockIndex& index) {
  const auto [it, inserted] = lookup_.try_emplace(BlockKey(index), static_cast<int32_t>(blocks_.size()));
  if (inserted) blocks_.Append().index = index;
  return it->second;
}

const Block* TsdfVolume::FindBlock(const BlockIndex& index) const {
  const int number = FindBlockNumber(index);
  return number < 0 ? nullptr : &blocks_[number];
}

int TsdfVolume::FindBlockNumber(const BlockIndex& index) const {
  const auto it = lookup_.find(BlockKey(index));
  return it == lookup_.end() ? -1 : it->second;
}

double TsdfVolume::BytesPerVoxel() const {
  if (blocks_.empty()) return 0;
  // A hash node holds key, value and next pointer; each bucket a pointer.
  const double table = lookup_.size() * (sizeof(uint64_t) + sizeof(int32_t) + 2 * sizeof(void*)) +
                       lookup_.bucket_count() * sizeof(void*);
  return (blocks_.AllocatedBytes() + table) / static_cast<double>(VoxelCount());
}

void TsdfVolume::Integrate(const RgbdFrame& frame, const CameraIntrinsics& camera,
                           const Eigen::Isometry3d& T_world_camera) {
  camera.Validate();
  KS_THROW_UNLESS(!camera.HasDistortion(), "integrate undistorted frames (UndistortImage)");
  KS_THROW_UNLESS(frame.depth_m.type() == CV_32FC1 && frame.depth_m.cols == camera.width &&
                      frame.depth_m.rows == camera.height, frame.depth_m.cols, frame.depth_m.rows);
  KS_THROW_UNLESS(frame.color_bgr.empty() || (frame.color_bgr.type() == CV_8UC3 &&
                                              frame.color_bgr.size() == frame.depth_m.size()));
  KS_THROW_UNLESS(T_world_camera.matrix().allFinite(), T_world_camera.matrix());
  const cv::Mat depth = UsableDepth(frame.depth_m, config_);
  const int threads = internal::ThreadCount(config_.threads);
  const float block_m = config_.voxel_size_m * kBlockSide, trunc = config_.truncation_m;
  const Eigen::Matrix3f R = T_world_camera.linear().cast<float>();
  const Eigen::Vector3f t = T_world_camera.translation().cast<float>();

  // 1. Blocks the truncation band of every fourth pixel passes through (a block spans 7 pixels or more up to 3 m at
  //    5 mm voxels, so none is missed), deduplicated per thread, then looked up and allocated serially.
  std::vector<std::vector<uint64_t>> keys(threads);
  internal::ParallelFor(threads, threads, [&](int, int begin, int end) {
    for (int part = begin; part < end; ++part) {
      for (int v = part * depth.rows / threads; v < (part + 1) * depth.rows / threads; v += kAllocationStride) {
        const float* row = depth.ptr<float>(v);
        uint64_t last = ~0ull;
        for (int u = 0; u < depth.cols; u += kAllocationStride) {
          if (row[u] == 0) continue;
          const Eigen::Vector3f ray(static_cast<float>((u - camera.cx_px) / camera.fx_px),
                                    static_cast<float>((v - camera.cy_px) / camera.fy_px), 1.f);
          const int steps = static_cast<int>(std::ceil(2 * trunc / (0.5f * block_m)));
          for (int s = 0; s <= steps; ++s) {
            const float z = row[u] - trunc + 2 * trunc * s / steps;
            const Eigen::Vector3f p = R * (ray * z) + t;
            const uint64_t key = BlockKey(BlockIndex((p / block_m).array().floor().cast<int>()));
            if (key == last) continue;
            last = key;
            keys[part].push_back(key);
          }
        }
      }
      std::sort(keys[part].begin(), keys[part].end());
      keys[part].erase(std::unique(keys[part].begin(), keys[part].end()), keys[part].end());
    }
  });
  std::vector<uint64_t> all = std::move(keys[0]);
  for (int part = 1; part < threads; ++part) all.insert(all.end(), keys[part].begin(), keys[part].end());
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  std::vector<int> active;
  active.reserve(all.size());
  for (const uint64_t key : all) active.push_back(AllocateBlock(KeyBlock(key)));

  // 2. Every voxel of those blocks: projective signed distance, running weighted average.
  const Eigen::Isometry3f T_camera_world = T_world_camera.inverse().cast<float>();
  const Eigen::Matrix3f Rc = T_camera_world.linear();
  const Eigen::Vector3f tc = T_camera_world.translation();
  const float vs = config_.voxel_size_m, fx = static_cast<float>(camera.fx_px), fy = static_cast<float>(camera.fy_px),
              cx = static_cast<float>(camera.cx_px), cy = static_cast<float>(camera.cy_px);
  const bool colour = !frame.color_bgr.empty();
  internal::ParallelFor(static_cast<int>(active.size()), threads, [&](int, int begin, int end) {
    for (int a = begin; a < end; ++a) {
      Block& block = blocks_[active[a]];
      const Eigen::Vector3f origin = (block.index * kBlockSide).cast<float>() * vs + Eigen::Vector3f::Constant(0.5f * vs);
      const Eigen::Vector3f step_x = Rc.col(0) * vs;
      for (int z = 0; z < kBlockSide; ++z) {
        for (int y = 0; y < kBlockSide; ++y) {
          // Along a row of voxels the camera-frame position moves by a constant step.
          Eigen::Vector3f p = Rc * (origin + Eigen::Vector3f(0, y * vs, z * vs)) + tc;
          Voxel* voxel = &block.voxels[(z * kBlockSide + y) * kBlockSide];
          for (int x = 0; x < kBlockSide; ++x, p += step_x, ++voxel) {
            if (p.z() <= config_.min_depth_m) continue;
            const float inv_z = 1.f / p.z();
            const int u = static_cast<int>(fx * p.x() * inv_z + cx + 0.5f);
            const int v = static_cast<int>(fy * p.y() * inv_z + cy + 0.5f);
            if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
            const float d = depth.ptr<float>(v)[u];
            if (d == 0) continue;
            const float sdf = d - p.z();
            if (sdf < -trunc) continue;
            const float observed = std::min(1.f, sdf / trunc), w = NoiseWeight(d);
            const float weight = voxel->weight / kWeightScale, total = weight + w;
            voxel->tsdf = RoundToInt16((weight * (voxel->tsdf / kTsdfScale) + w * observed) / total * kTsdfScale);
            if (colour) {
              const uint8_t* bgr = frame.color_bgr.ptr<uint8_t>(v) + 3 * u;
              for (int k = 0; k < 3; ++k) {
                voxel->rgb[k] = static_cast<uint8_t>((weight * voxel->rgb[k] + w * bgr[2 - k]) / total + 0.5f);
              }
            }
            voxel->weight = static_cast<uint16_t>(std::min(total, config_.max_weight) * kWeightScale);
          }
        }
      }
    }
  });
}

}  // namespace keyshape::reconstruct
