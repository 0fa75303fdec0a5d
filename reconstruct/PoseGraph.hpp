#pragma once
/// A pose graph over a scan: relative-pose edges between frames (sequential ones from tracking, loop closures from
/// aligning non-adjacent frames that overlap), solved by Ceres with SuiteSparse's sparse Cholesky.

#include <vector>

#include <Eigen/Geometry>

namespace keyshape::reconstruct {

/// A measurement of T_i^-1 T_j (frame j in frame i), with its standard deviations.
struct PoseEdge {
  int i = 0, j = 0;
  Eigen::Isometry3d T_i_j = Eigen::Isometry3d::Identity();
  double sigma_m = 0.001;
  double sigma_rad = 0.002;
};

struct PoseGraphResult {
  std::vector<Eigen::Isometry3d> poses;
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
};

/// Poses that best agree with `edges`, starting from `initial`, with the first pose held fixed.
PoseGraphResult OptimizePoseGraph(const std::vector<Eigen::Isometry3d>& initial, const std::vector<PoseEdge>& edges);

}  // namespace keyshape::reconstruct
