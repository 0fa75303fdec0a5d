#include "reconstruct/PoseGraph.hpp"

#include <ceres/ceres.h>

#include "datasets/Error.hpp"

namespace keyshape::reconstruct {
namespace {

/// Residual of one edge, as in Ceres' pose_graph_3d example: the translation error and twice the vector part of
/// the rotation error quaternion, each divided by its standard deviation.
struct EdgeCost {
  Eigen::Vector3d t_ij;
  Eigen::Quaterniond q_ij;
  double sigma_m, sigma_rad;
  template <typename T>
  bool operator()(const T* p_i, const T* q_i, const T* p_j, const T* q_j, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> pi(p_i), pj(p_j);
    const Eigen::Map<const Eigen::Quaternion<T>> qi(q_i), qj(q_j);
    const Eigen::Quaternion<T> qi_inverse = qi.conjugate();
    const Eigen::Quaternion<T> q_estimate = qi_inverse * qj;
    const Eigen::Matrix<T, 3, 1> p_estimate = qi_inverse * (pj - pi);
    const Eigen::Quaternion<T> delta = q_ij.template cast<T>() * q_estimate.conjugate();
    const Eigen::Matrix<T, 3, 1> dp = (p_estimate - t_ij.template cast<T>()) / T(sigma_m);
    const Eigen::Matrix<T, 3, 1> dq = T(2.0) * delta.vec() / T(sigma_rad);
    for (int k = 0; k < 3; ++k) residual[k] = dp[k], residual[3 + k] = dq[k];
    return true;
  }
};

}  // namespace

PoseGraphResult OptimizePoseGraph(const std::vector<Eigen::Isometry3d>& initial, const std::vector<PoseEdge>& edges) {
  const int n = static_cast<int>(initial.size());
  KS_THROW_UNLESS(n >= 1, n);
  std::vector<Eigen::Vector3d> positions(n);
  std::vector<Eigen::Quaterniond> rotations(n);
  for (int k = 0; k < n; ++k) {
    positions[k] = initial[k].translation();
    rotations[k] = Eigen::Quaterniond(initial[k].linear()).normalized();
  }
  ceres::Problem problem;
  for (const PoseEdge& e : edges) {
    KS_THROW_UNLESS(e.i >= 0 && e.j >= 0 && e.i < n && e.j < n && e.i != e.j, e.i, e.j, n);
    KS_THROW_UNLESS(e.sigma_m > 0 && e.sigma_rad > 0, e.sigma_m, e.sigma_rad);
    auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 6, 3, 4, 3, 4>(
        new EdgeCost{e.T_i_j.translation(), Eigen::Quaterniond(e.T_i_j.linear()).normalized(), e.sigma_m, e.sigma_rad});
    problem.AddResidualBlock(cost, nullptr, positions[e.i].data(), rotations[e.i].coeffs().data(),
                             positions[e.j].data(), rotations[e.j].coeffs().data());
  }
  for (int k = 0; k < n; ++k) {
    if (!problem.HasParameterBlock(positions[k].data())) continue;
    problem.SetManifold(rotations[k].coeffs().data(), new ceres::EigenQuaternionManifold);
  }
  if (problem.HasParameterBlock(positions[0].data())) {
    problem.SetParameterBlockConstant(positions[0].data());
    problem.SetParameterBlockConstant(rotations[0].coeffs().data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;  // SuiteSparse's CHOLMOD in Debian's Ceres
  options.max_num_iterations = 100;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  PoseGraphResult result;
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.iterations = static_cast<int>(summary.iterations.size());
  for (int k = 0; k < n; ++k) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = rotations[k].normalized().toRotationMatrix();
    pose.translation() = positions[k];
    result.poses.push_back(pose);
  }
  return result;
}

}  // namespace keyshape::reconstruct
