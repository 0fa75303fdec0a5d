#pragma once
/// The per-voxel part of TSDF integration: one frame, prepared once, fused into a list of blocks. Two kernels compute
/// the same update: a portable scalar one and an AVX2 one that takes a row of 8 voxels at a time (the CPU is asked at
/// run time; tests compare the two voxel by voxel).

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "reconstruct/TsdfVolume.hpp"

namespace keyshape::reconstruct::internal {

/// A frame ready for the kernels: usable depth (0 where not integrated), colour packed as R | G << 8 | B << 16, the
/// camera and the world-to-camera transform.
struct PreparedFrame {
  cv::Mat depth_m;  ///< CV_32FC1
  cv::Mat rgb;      ///< CV_32SC1, R | G << 8 | B << 16; empty when the frame has no colour
  int width = 0, height = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Matrix3f R_camera_world = Eigen::Matrix3f::Identity();
  Eigen::Vector3f t_camera_world = Eigen::Vector3f::Zero();
};

/// Zeroes readings out of [min_depth, max_depth] and (edge_jump > 0) on the far side of depth jumps; packs the
/// colour; rows in parallel.
PreparedFrame PrepareFrame(const RgbdFrame& frame, const CameraIntrinsics& camera,
                           const Eigen::Isometry3d& T_world_camera, const TsdfConfig& config, int threads);

/// Standard deviation of a Kinect v1 reading at depth z (Nguyen et al. 2012): kNoiseSigmaM + kNoiseQuadratic
/// (z - kNoiseDepthM)^2 metres; kReferenceSigmaM is its value at 0.5 m.
inline constexpr float kNoiseSigmaM = 0.0012f, kNoiseQuadratic = 0.0019f, kNoiseDepthM = 0.4f;
inline constexpr float kReferenceSigmaM = 0.00121900f;  // kNoiseSigmaM + kNoiseQuadratic (0.5 - kNoiseDepthM)^2
/// The least weight of one reading: a far reading still counts (and survives the weight's 1/256 steps).
inline constexpr float kMinReadingWeight = 1.f / 64;
/// TsdfConfig::weight_dropoff: a reading keeps its full weight up to max(kDropoffStartVoxels voxels,
/// kDropoffSigmas of its DepthSigma) behind its surface (nearer than its noise, a voxel is not known to lie behind
/// it), and its share falls linearly over kDropoffSpanVoxels voxels from there to kMinBehindShare.
inline constexpr float kDropoffStartVoxels = 1.f, kDropoffSigmas = 3.f, kDropoffSpanVoxels = 1.f;
inline constexpr float kMinBehindShare = 1.f / 16;

inline float DepthSigma(float z) { return kNoiseSigmaM + kNoiseQuadratic * (z - kNoiseDepthM) * (z - kNoiseDepthM); }

/// Inverse-variance weight of a reading at depth z, relative to a reading at 0.5 m, clamped to
/// [kMinReadingWeight, 1]. The AVX2 kernel evaluates the same expression.
inline float NoiseWeight(float z) {
  const float ratio = kReferenceSigmaM / DepthSigma(z);
  const float w = ratio * ratio;
  return w < kMinReadingWeight ? kMinReadingWeight : (w > 1.f ? 1.f : w);
}

enum class Kernel { kScalar, kAvx2 };

/// The fastest kernel this CPU runs.
Kernel BestKernel();

/// Fuses the frame into every voxel of `blocks[begin, end)`: projective signed distance d - z of the voxel centre,
/// truncated to [-1, 1] of the band (voxels farther than the band behind the surface are left alone), folded into
/// the voxel's running weighted average with the reading's NoiseWeight, weight capped at max_weight.
void IntegrateBlocks(Kernel kernel, const PreparedFrame& frame, const TsdfConfig& config, Block* const* blocks,
                     int begin, int end);

}  // namespace keyshape::reconstruct::internal
