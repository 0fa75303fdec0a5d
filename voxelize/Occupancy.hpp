#pragma once
/// Complete occupancy of a closed mesh in a grid: voxels whose centre lies inside the mesh (an exact parity scan
/// along the grid's z) plus every voxel a triangle crosses (triangle-box overlap, separating axes), so that walls
/// and handles thinner than a voxel survive.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "datasets/Mesh.hpp"
#include "voxelize/Grid.hpp"

namespace keyshape::voxelize {

/// `mesh_grid` in the grid frame (metres from the origin corner). Returns R^3 values 0/1 in GridSpec::Index order.
std::vector<uint8_t> SolidOccupancy(const TriangleMesh& mesh_grid, const GridSpec& spec);

/// Voxel centres inside the mesh only (parity scan), for tests and for meshes known to be thick.
std::vector<uint8_t> InsideCentres(const TriangleMesh& mesh_grid, const GridSpec& spec);

/// The distance target's constants, in voxels: the thin-wall band's half-thickness and the truncation.
inline constexpr double kDistanceBandVoxels = 0.25;
inline constexpr double kDistanceTruncationVoxels = 2.0;

/// The hybrid target's value at a point `signed_m` from the surface (positive inside): max(signed, band_m -
/// unsigned), clamped to [-truncation_m, truncation_m].
inline float HybridValue(double signed_m, double band_m, double truncation_m) {
  return static_cast<float>(std::clamp(std::max(signed_m, band_m - std::abs(signed_m)), -truncation_m, truncation_m));
}

/// The hybrid distance target of a closed mesh at every voxel centre, metres: max(signed, band_m - unsigned), with the
/// signed distance positive inside (the parity scan of InsideCentres) and the unsigned one exact (point to triangle).
/// Its zero level is the surface of a solid, and a shell band_m either side of a wall too thin for any voxel centre to
/// lie in it, so thin walls and handles survive decoding. Clamped to [-truncation_m, truncation_m]: distances are
/// computed only within truncation_m + band_m of a triangle. R^3 values in GridSpec::Index order.
std::vector<float> HybridDistance(const TriangleMesh& mesh_grid, const GridSpec& spec, double band_m, double truncation_m);

/// HybridDistance at arbitrary points of the grid frame, exactly as at voxel centres: the unsigned distance point to
/// triangle, the sign from the parity of the mesh's crossings along z below the point.
std::vector<float> HybridDistanceAt(const TriangleMesh& mesh_grid, const GridSpec& spec,
                                    const std::vector<Eigen::Vector3f>& points, double band_m, double truncation_m);

/// The point decoder's training points per sample, and how they are drawn (in voxels of the grid): half on the
/// surface plus Gaussian noise of kPointNearSigmaVoxels, a quarter with kPointFarSigmaVoxels, a quarter uniform in
/// the grid (as IF-Nets draw theirs). Points that the noise takes out of the grid are drawn uniformly instead.
inline constexpr int kPointSamples = 2048;
inline constexpr double kPointNearSigmaVoxels = 0.4;
inline constexpr double kPointFarSigmaVoxels = 1.5;

/// `count` training points for `mesh_grid` in the grid, drawn from `seed` alone. Without triangles, all uniform.
std::vector<Eigen::Vector3f> SampleTrainingPoints(const TriangleMesh& mesh_grid, const GridSpec& spec, int count,
                                                  uint64_t seed);

}  // namespace keyshape::voxelize
