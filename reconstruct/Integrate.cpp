#include "reconstruct/internal/Integrate.hpp"

#include <algorithm>
#include <cmath>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "datasets/Parallel.hpp"

namespace keyshape::reconstruct::internal {
namespace {

/// A block's first voxel centre in the camera frame and the camera-frame steps of one voxel along the world axes:
/// the rows' start points follow with two multiply-adds each.
struct BlockGeometry {
  Eigen::Vector3f origin, step_x, step_y, step_z;
  inline __attribute__((always_inline)) BlockGeometry(const PreparedFrame& f, const Block& block, float voxel_size)
      : origin(f.R_camera_world * (((block.index * kBlockSide).cast<float>() + Eigen::Vector3f::Constant(0.5f)) *
                                   voxel_size) + f.t_camera_world),
        step_x(f.R_camera_world.col(0) * voxel_size),
        step_y(f.R_camera_world.col(1) * voxel_size),
        step_z(f.R_camera_world.col(2) * voxel_size) {}
  /// Where the row of voxels (y, z) of the block starts.
  Eigen::Vector3f Row(int y, int z) const {
    return origin + static_cast<float>(y) * step_y + static_cast<float>(z) * step_z;
  }
};

/// A reading's weight share at a voxel `sdf` in front of its surface (negative behind it), for a reading of noise
/// `sigma`: max(floor, min(1, (sdf + start + span) / span)), start = max(kDropoffStartVoxels voxels,
/// kDropoffSigmas sigma), floor kMinBehindShare. Without TsdfConfig::weight_dropoff the floor is 1: every reading
/// weighs its NoiseWeight across the band.
struct Dropoff {
  float start_min = 0, sigmas = 0, span = 1, inv_span = 1, floor = 1;
  explicit Dropoff(const TsdfConfig& config) {
    if (!config.weight_dropoff) return;
    start_min = kDropoffStartVoxels * config.voxel_size_m, sigmas = kDropoffSigmas;
    span = kDropoffSpanVoxels * config.voxel_size_m, inv_span = 1.f / span, floor = kMinBehindShare;
  }
  float Share(float sdf, float sigma) const {
    const float start = std::max(start_min, sigmas * sigma);
    return std::max(floor, std::min(1.f, (sdf + start + span) * inv_span));
  }
};

void IntegrateScalar(const PreparedFrame& f, const TsdfConfig& config, Block* const* blocks, int begin, int end) {
  const float trunc = config.truncation_m, inv_trunc = 1.f / trunc;
  const Dropoff dropoff(config);
  const bool colour = !f.rgb.empty();
  for (int a = begin; a < end; ++a) {
    Block& block = *blocks[a];
    const BlockGeometry geometry(f, block, config.voxel_size_m);
    for (int z = 0; z < kBlockSide; ++z) {
      for (int y = 0; y < kBlockSide; ++y) {
        const Eigen::Vector3f start = geometry.Row(y, z);
        Voxel* voxel = &block.voxels[(z * kBlockSide + y) * kBlockSide];
        for (int x = 0; x < kBlockSide; ++x, ++voxel) {
          const Eigen::Vector3f p = start + static_cast<float>(x) * geometry.step_x;
          if (!(p.z() > config.min_depth_m)) continue;
          const float inv_z = 1.f / p.z();
          const int u = static_cast<int>(std::floor(f.fx * p.x() * inv_z + (f.cx + 0.5f)));
          const int v = static_cast<int>(std::floor(f.fy * p.y() * inv_z + (f.cy + 0.5f)));
          if (u < 0 || v < 0 || u >= f.width || v >= f.height) continue;
          const float d = f.depth_m.ptr<float>(v)[u];
          const float sdf = d - p.z();
          if (!(d > 0) || sdf < -trunc) continue;
          const float observed = std::min(1.f, sdf * inv_trunc);
          const float w = std::max(kMinReadingWeight, NoiseWeight(d) * dropoff.Share(sdf, DepthSigma(d)));
          const float weight = voxel->weight * (1 / kWeightScale), total = weight + w, inv_total = 1 / total;
          voxel->tsdf = static_cast<int16_t>(std::nearbyint((weight * voxel->tsdf + w * observed * kTsdfScale) * inv_total));
          if (colour) {
            const uint32_t rgb = f.rgb.ptr<uint32_t>(v)[u];
            for (int k = 0; k < 3; ++k) {
              const float seen = static_cast<float>((rgb >> (8 * k)) & 0xff);
              voxel->rgb[k] = static_cast<uint8_t>((weight * voxel->rgb[k] + w * seen) * inv_total + 0.5f);
            }
          }
          voxel->weight = static_cast<uint16_t>(std::min(total, config.max_weight) * kWeightScale);
        }
      }
    }
  }
}

#if defined(__x86_64__)
/// The scalar kernel's update for a row of 8 voxels at once. A voxel is 8 bytes, so a row is one 64-byte line: loaded as two
/// registers of four voxels, split into the (tsdf, weight) and the colour dwords, updated, blended under the mask of
/// voxels that take the reading, interleaved back and stored.
__attribute__((target("avx2,fma"))) void IntegrateAvx2(const PreparedFrame& f, const TsdfConfig& config,
                                                        Block* const* blocks, int begin, int end) {
  const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 fx = _mm256_set1_ps(f.fx), fy = _mm256_set1_ps(f.fy);
  const __m256 cx = _mm256_set1_ps(f.cx + 0.5f), cy = _mm256_set1_ps(f.cy + 0.5f);
  const __m256 min_depth = _mm256_set1_ps(config.min_depth_m), zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1);
  const __m256 minus_trunc = _mm256_set1_ps(-config.truncation_m), inv_trunc = _mm256_set1_ps(1 / config.truncation_m);
  const Dropoff dropoff(config);
  const __m256 max_weight = _mm256_set1_ps(config.max_weight);
  const __m256 dropoff_start = _mm256_set1_ps(dropoff.start_min), dropoff_sigmas = _mm256_set1_ps(dropoff.sigmas),
               dropoff_span = _mm256_set1_ps(dropoff.span), dropoff_inv_span = _mm256_set1_ps(dropoff.inv_span),
               dropoff_floor = _mm256_set1_ps(dropoff.floor);
  const __m256i width = _mm256_set1_epi32(f.width), height = _mm256_set1_epi32(f.height);
  const __m256i minus_one = _mm256_set1_epi32(-1), byte = _mm256_set1_epi32(0xff);
  const float* depth = f.depth_m.ptr<float>();
  const int* rgb_image = f.rgb.empty() ? nullptr : f.rgb.ptr<int>();
  const bool colour = !f.rgb.empty();
  for (int a = begin; a < end; ++a) {
    Block& block = *blocks[a];
    const BlockGeometry geometry(f, block, config.voxel_size_m);
    // How px, py, pz change from one voxel of a row to the next.
    const __m256 step_px = _mm256_set1_ps(geometry.step_x.x()), step_py = _mm256_set1_ps(geometry.step_x.y()),
                 step_pz = _mm256_set1_ps(geometry.step_x.z());
    for (int z = 0; z < kBlockSide; ++z) {
      for (int y = 0; y < kBlockSide; ++y) {
        const Eigen::Vector3f start = geometry.Row(y, z);
        const __m256 px = _mm256_fmadd_ps(lane, step_px, _mm256_set1_ps(start.x()));
        const __m256 py = _mm256_fmadd_ps(lane, step_py, _mm256_set1_ps(start.y()));
        const __m256 pz = _mm256_fmadd_ps(lane, step_pz, _mm256_set1_ps(start.z()));
        const __m256 in_front = _mm256_cmp_ps(pz, min_depth, _CMP_GT_OQ);
        if (_mm256_movemask_ps(in_front) == 0) continue;
        const __m256 inv_z = _mm256_div_ps(one, pz);
        const __m256i u = _mm256_cvttps_epi32(_mm256_floor_ps(_mm256_fmadd_ps(_mm256_mul_ps(fx, px), inv_z, cx)));
        const __m256i v = _mm256_cvttps_epi32(_mm256_floor_ps(_mm256_fmadd_ps(_mm256_mul_ps(fy, py), inv_z, cy)));
        const __m256i inside = _mm256_and_si256(
            _mm256_and_si256(_mm256_cmpgt_epi32(u, minus_one), _mm256_cmpgt_epi32(width, u)),
            _mm256_and_si256(_mm256_cmpgt_epi32(v, minus_one), _mm256_cmpgt_epi32(height, v)));
        __m256 take = _mm256_and_ps(in_front, _mm256_castsi256_ps(inside));
        if (_mm256_movemask_ps(take) == 0) continue;
        const __m256i pixel = _mm256_and_si256(_mm256_add_epi32(_mm256_mullo_epi32(v, width), u), _mm256_castps_si256(take));
        // Eight scalar loads rather than a gather instruction: as fast on Intel, faster on AMD Zen, whose gathers are
        // microcoded (fuse time 8.2 -> 7.7 ms per TUM frame on this EPYC). Lanes that take no reading load pixel 0.
        alignas(32) int index[8];
        _mm256_store_si256(reinterpret_cast<__m256i*>(index), pixel);
        const __m256 d = _mm256_and_ps(take, _mm256_setr_ps(depth[index[0]], depth[index[1]], depth[index[2]], depth[index[3]],
                                                             depth[index[4]], depth[index[5]], depth[index[6]], depth[index[7]]));
        const __m256 sdf = _mm256_sub_ps(d, pz);
        take = _mm256_and_ps(take, _mm256_and_ps(_mm256_cmp_ps(d, zero, _CMP_GT_OQ),
                                                 _mm256_cmp_ps(sdf, minus_trunc, _CMP_GE_OQ)));
        if (_mm256_movemask_ps(take) == 0) continue;

        const __m256 observed = _mm256_min_ps(one, _mm256_mul_ps(sdf, inv_trunc));
        const __m256 dz = _mm256_sub_ps(d, _mm256_set1_ps(kNoiseDepthM));
        const __m256 sigma =
            _mm256_fmadd_ps(_mm256_mul_ps(_mm256_set1_ps(kNoiseQuadratic), dz), dz, _mm256_set1_ps(kNoiseSigmaM));
        const __m256 ratio = _mm256_div_ps(_mm256_set1_ps(kReferenceSigmaM), sigma);
        const __m256 full_until = _mm256_max_ps(dropoff_start, _mm256_mul_ps(dropoff_sigmas, sigma));
        const __m256 behind = _mm256_max_ps(
            dropoff_floor,
            _mm256_min_ps(one, _mm256_mul_ps(_mm256_add_ps(_mm256_add_ps(sdf, full_until), dropoff_span), dropoff_inv_span)));
        // max(kMinReadingWeight, NoiseWeight * share), as the scalar kernel: NoiseWeight's own floor is implied.
        const __m256 w = _mm256_max_ps(_mm256_set1_ps(kMinReadingWeight),
                                       _mm256_mul_ps(_mm256_min_ps(one, _mm256_mul_ps(ratio, ratio)), behind));

        Voxel* voxels = &block.voxels[(z * kBlockSide + y) * kBlockSide];
        const __m256 lo = _mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(voxels)));
        const __m256 hi = _mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(voxels + 4)));
        const __m256i packed = _mm256_castpd_si256(
            _mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(lo, hi, _MM_SHUFFLE(2, 0, 2, 0))), 0xD8));
        const __m256i colours = _mm256_castpd_si256(
            _mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(lo, hi, _MM_SHUFFLE(3, 1, 3, 1))), 0xD8));
        const __m256 old_tsdf = _mm256_cvtepi32_ps(_mm256_srai_epi32(_mm256_slli_epi32(packed, 16), 16));
        const __m256 weight = _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_srli_epi32(packed, 16)), _mm256_set1_ps(1 / kWeightScale));
        const __m256 total = _mm256_add_ps(weight, w);
        const __m256 inv_total = _mm256_div_ps(one, total);
        const __m256i tsdf = _mm256_cvtps_epi32(_mm256_mul_ps(
            _mm256_fmadd_ps(weight, old_tsdf, _mm256_mul_ps(_mm256_mul_ps(w, observed), _mm256_set1_ps(kTsdfScale))),
            inv_total));
        const __m256i new_weight =
            _mm256_cvttps_epi32(_mm256_mul_ps(_mm256_min_ps(total, max_weight), _mm256_set1_ps(kWeightScale)));
        const __m256i new_packed =
            _mm256_or_si256(_mm256_and_si256(tsdf, _mm256_set1_epi32(0xffff)), _mm256_slli_epi32(new_weight, 16));
        __m256i new_colours = colours;
        if (colour) {
          const __m256i seen = _mm256_setr_epi32(rgb_image[index[0]], rgb_image[index[1]], rgb_image[index[2]],
                                                 rgb_image[index[3]], rgb_image[index[4]], rgb_image[index[5]],
                                                 rgb_image[index[6]], rgb_image[index[7]]);
          new_colours = _mm256_andnot_si256(_mm256_set1_epi32(0xffffff), colours);
          for (int k = 0; k < 3; ++k) {
            const __m256 old_c = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(colours, 8 * k), byte));
            const __m256 seen_c = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(seen, 8 * k), byte));
            const __m256 c = _mm256_fmadd_ps(_mm256_fmadd_ps(weight, old_c, _mm256_mul_ps(w, seen_c)), inv_total,
                                             _mm256_set1_ps(0.5f));
            new_colours = _mm256_or_si256(new_colours, _mm256_slli_epi32(_mm256_cvttps_epi32(c), 8 * k));
          }
        }
        const __m256i mask = _mm256_castps_si256(take);
        const __m256i out_packed = _mm256_blendv_epi8(packed, new_packed, mask);
        const __m256i out_colours = _mm256_blendv_epi8(colours, new_colours, mask);
        // Voxel order 0 1 2 3 | 4 5 6 7 in both; unpack gives (0 1 | 4 5) and (2 3 | 6 7) interleaved.
        const __m256i first = _mm256_unpacklo_epi32(out_packed, out_colours);
        const __m256i second = _mm256_unpackhi_epi32(out_packed, out_colours);
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(voxels), _mm256_permute2x128_si256(first, second, 0x20));
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(voxels + 4), _mm256_permute2x128_si256(first, second, 0x31));
      }
    }
  }
}
#endif

}  // namespace

PreparedFrame PrepareFrame(const RgbdFrame& frame, const CameraIntrinsics& camera,
                           const Eigen::Isometry3d& T_world_camera, const TsdfConfig& config, int threads) {
  PreparedFrame f;
  f.width = camera.width;
  f.height = camera.height;
  f.fx = static_cast<float>(camera.fx_px);
  f.fy = static_cast<float>(camera.fy_px);
  f.cx = static_cast<float>(camera.cx_px);
  f.cy = static_cast<float>(camera.cy_px);
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  f.R_camera_world = T_camera_world.linear().cast<float>();
  f.t_camera_world = T_camera_world.translation().cast<float>();
  const cv::Mat& depth_m = frame.depth_m;
  f.depth_m = cv::Mat(depth_m.size(), CV_32FC1);
  const bool colour = !frame.color_bgr.empty();
  if (colour) f.rgb = cv::Mat(depth_m.size(), CV_32SC1);
  const float min_depth = config.min_depth_m, max_depth = config.max_depth_m, edge_jump = config.edge_jump;
  // Depth jumps are kept by default: on a Kinect-type sensor both sides are real surface, the object's outline and
  // what lies behind it (a mug's inner wall below its rim), and readings beside dropouts and shadows are good ones
  // (measured on simulated mug scans: dropping either loses surface and adds error). With edge_jump > 0 the far
  // side of a jump is left out, for sensors that mix depths across edges (time of flight).
  auto far_side = [=](float d, float n) { return (edge_jump > 0) & (n > 0) & (d - n > edge_jump * d); };
  auto usable = [=](float d, float left, float right, float up, float down) {
    const bool behind = far_side(d, left) | far_side(d, right) | far_side(d, up) | far_side(d, down);
    return (d >= min_depth) & (d <= max_depth) & !behind;
  };

  const int last = depth_m.cols - 1;
  ParallelFor(depth_m.rows, threads, [&](int, int begin, int end) {
    for (int v = begin; v < end; ++v) {
      const float* __restrict row = depth_m.ptr<float>(v);
      const float* __restrict up = depth_m.ptr<float>(std::max(0, v - 1));
      const float* __restrict down = depth_m.ptr<float>(std::min(depth_m.rows - 1, v + 1));
      float* __restrict out = f.depth_m.ptr<float>(v);
      // Branchless, so that the compiler vectorises it; the border columns compare with themselves.
      out[0] = usable(row[0], row[0], row[std::min(1, last)], up[0], down[0]) ? row[0] : 0.f;
      for (int u = 1; u < last; ++u) {
        out[u] = usable(row[u], row[u - 1], row[u + 1], up[u], down[u]) ? row[u] : 0.f;
      }
      if (last > 0) out[last] = usable(row[last], row[last - 1], row[last], up[last], down[last]) ? row[last] : 0.f;
      if (!colour) continue;
      const uint8_t* __restrict bgr = frame.color_bgr.ptr<uint8_t>(v);
      uint32_t* __restrict rgb = f.rgb.ptr<uint32_t>(v);
      for (int u = 0; u <= last; ++u) rgb[u] = bgr[3 * u + 2] | bgr[3 * u + 1] << 8 | bgr[3 * u] << 16;
    }
  });
  return f;
}

Kernel BestKernel() {
#if defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2) return Kernel::kAvx2;
#endif
  return Kernel::kScalar;
}

void IntegrateBlocks(Kernel kernel, const PreparedFrame& frame, const TsdfConfig& config, Block* const* blocks,
                     int begin, int end) {
#if defined(__x86_64__)
  if (kernel == Kernel::kAvx2) return IntegrateAvx2(frame, config, blocks, begin, end);
#endif
  IntegrateScalar(frame, config, blocks, begin, end);
}

}  // namespace keyshape::reconstruct::internal
