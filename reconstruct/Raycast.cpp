// Trilinear lookup and ray casting of a TsdfVolume.
#include <algorithm>
#include <cmath>

#include "datasets/Error.hpp"
#include "reconstruct/TsdfVolume.hpp"
#include "datasets/Parallel.hpp"

namespace keyshape::reconstruct {
namespace {

static_assert(kBlockSide == 8, "BlockOf and VoxelOffset shift by 3");

/// Block lookups along a ray hit the same block many times in a row: remember the last one.
class CachedLookup {
 public:
  explicit CachedLookup(const TsdfVolume& volume) : volume_(volume) {}
  const Voxel* Find(const Eigen::Vector3i& voxel) {
    const BlockIndex index = BlockOf(voxel);
    if (index != last_index_ || !looked_up_) {
      last_index_ = index;
      last_block_ = volume_.FindBlock(index);
      looked_up_ = true;
    }
    return last_block_ == nullptr ? nullptr : &last_block_->voxels[VoxelOffset(voxel)];
  }

 private:
  const TsdfVolume& volume_;
  BlockIndex last_index_ = BlockIndex::Zero();
  const Block* last_block_ = nullptr;
  bool looked_up_ = false;
};

/// Calls visit(voxel, weight) for the 8 voxels around a world point with their trilinear weights; voxel may be null.
template <typename Visit>
void ForEachCorner(CachedLookup& lookup, const Eigen::Vector3f& point_world, float voxel_size, const Visit& visit) {
  const Eigen::Vector3f g = point_world / voxel_size - Eigen::Vector3f::Constant(0.5f);
  const Eigen::Vector3i base = g.array().floor().cast<int>();
  const Eigen::Vector3f f = g - base.cast<float>();
  // All 8 inside one block (two in three): one lookup, then fixed offsets.
  const bool one_block = (base.x() & 7) < 7 && (base.y() & 7) < 7 && (base.z() & 7) < 7;
  const Voxel* first = one_block ? lookup.Find(base) : nullptr;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3i offset(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
    const float w = (offset.x() ? f.x() : 1 - f.x()) * (offset.y() ? f.y() : 1 - f.y()) * (offset.z() ? f.z() : 1 - f.z());
    if (one_block) {
      visit(first == nullptr ? nullptr : first + (offset.z() * kBlockSide + offset.y()) * kBlockSide + offset.x(), w);
    } else {
      visit(lookup.Find(base + offset), w);
    }
  }
}

std::optional<float> Trilinear(CachedLookup& lookup, const Eigen::Vector3f& point_world, float voxel_size,
                               float truncation) {
  float sdf = 0;
  bool observed = true;
  ForEachCorner(lookup, point_world, voxel_size, [&](const Voxel* voxel, float w) {
    if (voxel == nullptr || voxel->weight == 0) {
      observed = false;
    } else {
      sdf += w * SdfOf(*voxel, truncation);
    }
  });
  if (!observed) return std::nullopt;
  return sdf;
}

/// Trilinear colour (RGB) at a world point over the 8 voxels around it that carry colour.
Eigen::Vector3f TrilinearColor(CachedLookup& lookup, const Eigen::Vector3f& point_world, float voxel_size) {
  Eigen::Vector3f rgb = Eigen::Vector3f::Zero();
  float total = 0;
  ForEachCorner(lookup, point_world, voxel_size, [&](const Voxel* voxel, float w) {
    if (voxel == nullptr || voxel->weight == 0 || (voxel->rgb[0] | voxel->rgb[1] | voxel->rgb[2]) == 0) return;
    rgb += w * Eigen::Vector3f(voxel->rgb[0], voxel->rgb[1], voxel->rgb[2]);
    total += w;
  });
  return total > 0 ? Eigen::Vector3f(rgb / total) : rgb;
}

struct Hit {
  float depth_m = 0;
  Eigen::Vector3f normal_world = Eigen::Vector3f::Zero();
  Eigen::Vector3f rgb = Eigen::Vector3f::Zero();
};

/// March from the near limit: big steps through unallocated blocks, steps of the distance the TSDF promises
/// inside the band, and a linear interpolation at the first + to - crossing.
Hit CastRay(const TsdfVolume& volume, CachedLookup& lookup, const Eigen::AlignedBox3f& bounds,
            const Eigen::Vector3f& origin, const Eigen::Vector3f& ray) {
  const TsdfConfig& c = volume.config();
  const float vs = c.voxel_size_m, block_m = vs * kBlockSide, scale = ray.norm();
  // Only the stretch of the ray inside the allocated blocks' bounds (slab test).
  float t = c.min_depth_m, t_end = c.max_depth_m;
  for (int axis = 0; axis < 3; ++axis) {
    const float inverse = 1.f / ray[axis];
    float near = (bounds.min()[axis] - origin[axis]) * inverse, far = (bounds.max()[axis] - origin[axis]) * inverse;
    if (near > far) std::swap(near, far);
    if (std::isfinite(near)) t = std::max(t, near);
    if (std::isfinite(far)) t_end = std::min(t_end, far);
  }
  float previous_t = 0, previous = 0;  // the last sample, when has_previous
  bool has_previous = false;
  while (t < t_end) {
    const Eigen::Vector3f p = origin + t * ray;
    const Voxel* voxel = lookup.Find((p / vs).array().floor().cast<int>());
    if (voxel == nullptr || voxel->weight == 0) {
      has_previous = false;
      t += (voxel == nullptr ? 0.5f * block_m : vs) / scale;
      continue;
    }
    const std::optional<float> sdf = Trilinear(lookup, p, vs, c.truncation_m);
    if (sdf && has_previous && previous > 0 && *sdf <= 0) {
      const float hit_t = previous_t + (t - previous_t) * (previous / (previous - *sdf));
      const Eigen::Vector3f q = origin + hit_t * ray;
      Hit hit{hit_t, Eigen::Vector3f::Zero(), TrilinearColor(lookup, q, vs)};
      for (int axis = 0; axis < 3; ++axis) {
        const Eigen::Vector3f d = Eigen::Vector3f::Unit(axis) * vs;
        const auto plus = Trilinear(lookup, q + d, vs, c.truncation_m), minus = Trilinear(lookup, q - d, vs, c.truncation_m);
        if (plus && minus) hit.normal_world[axis] = *plus - *minus;
      }
      hit.normal_world.normalize();
      return hit;
    }
    has_previous = sdf.has_value();
    previous = sdf.value_or(0);
    previous_t = t;
    t += std::max(vs, sdf ? 0.8f * std::abs(*sdf) : vs) / scale;
  }
  return {};
}

}  // namespace

std::optional<float> TsdfVolume::Sdf(const Eigen::Vector3f& point_world) const {
  CachedLookup lookup(*this);
  return Trilinear(lookup, point_world, config_.voxel_size_m, config_.truncation_m);
}

RaycastView TsdfVolume::Raycast(const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera) const {
  camera.Validate();
  KS_THROW_UNLESS(T_world_camera.matrix().allFinite(), T_world_camera.matrix());
  RaycastView view{cv::Mat(camera.height, camera.width, CV_32FC1, cv::Scalar(0)),
                   cv::Mat(camera.height, camera.width, CV_32FC3, cv::Scalar(0, 0, 0)),
                   cv::Mat(camera.height, camera.width, CV_8UC3, cv::Scalar(0, 0, 0))};
  const Eigen::Matrix3f R = T_world_camera.linear().cast<float>();
  const Eigen::Vector3f origin = T_world_camera.translation().cast<float>();
  Eigen::AlignedBox3f bounds;  // of the allocated blocks, metres
  const float block_m = config_.voxel_size_m * kBlockSide;
  for (size_t b = 0; b < blocks_.size(); ++b) {
    const Eigen::Vector3f corner = blocks_[b].index.cast<float>() * block_m;
    bounds.extend(corner);
    bounds.extend(corner + Eigen::Vector3f::Constant(block_m));
  }
  if (bounds.isEmpty()) return view;
  ParallelFor(camera.height, ThreadCount(config_.threads), [&](int, int first, int last) {
    CachedLookup lookup(*this);
    for (int v = first; v < last; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        // A ray whose camera z component is 1: the ray parameter is the depth.
        const Eigen::Vector3f ray = R * Eigen::Vector3f(static_cast<float>((u - camera.cx_px) / camera.fx_px),
                                                        static_cast<float>((v - camera.cy_px) / camera.fy_px), 1.f);
        const Hit hit = CastRay(*this, lookup, bounds, origin, ray);
        if (hit.depth_m <= 0) continue;
        view.depth_m.at<float>(v, u) = hit.depth_m;
        const Eigen::Vector3f n = R.transpose() * hit.normal_world;
        view.normals_camera.at<cv::Vec3f>(v, u) = cv::Vec3f(n.x(), n.y(), n.z());
        view.color_bgr.at<cv::Vec3b>(v, u) =
            cv::Vec3b(static_cast<uint8_t>(hit.rgb[2] + 0.5f), static_cast<uint8_t>(hit.rgb[1] + 0.5f),
                      static_cast<uint8_t>(hit.rgb[0] + 0.5f));
      }
    }
  });
  return view;
}

}  // namespace keyshape::reconstruct
