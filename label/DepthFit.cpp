#include "label/DepthFit.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "datasets/Error.hpp"
#include "datasets/Parallel.hpp"
#include "label/Masks.hpp"

namespace keyshape::label {
namespace {

/// One frame's word on one vertex: how far along its normal the readings put it, and how much to trust that.
struct Vote {
  int vertex;
  float shift_m, weight;
};

/// The rendered depth at a sub-pixel position, bilinear over the four pixels around it; nullopt where one of them has
/// no surface or they span more than `spread_m` (an edge: two surfaces meet there).
std::optional<double> RenderedDepthAt(const cv::Mat& rendered, const Eigen::Vector2d& pixel, double spread_m) {
  const int u0 = static_cast<int>(std::floor(pixel.x())), v0 = static_cast<int>(std::floor(pixel.y()));
  if (u0 < 0 || v0 < 0 || u0 + 1 >= rendered.cols || v0 + 1 >= rendered.rows) return std::nullopt;
  const double a = rendered.at<float>(v0, u0), b = rendered.at<float>(v0, u0 + 1);
  const double c = rendered.at<float>(v0 + 1, u0), d = rendered.at<float>(v0 + 1, u0 + 1);
  if (!(a > 0 && b > 0 && c > 0 && d > 0)) return std::nullopt;
  if (std::max({a, b, c, d}) - std::min({a, b, c, d}) > spread_m) return std::nullopt;
  const double fu = pixel.x() - u0, fv = pixel.y() - v0;
  return (1 - fv) * ((1 - fu) * a + fu * b) + fv * ((1 - fu) * c + fu * d);
}

/// Median of (reading - rendered) over the window around (u, v), counting pixels where both exist and agree within
/// `outlier_m`; nullopt unless half the window does.
std::optional<double> MedianResidual(const cv::Mat& observed, const cv::Mat& rendered, int u, int v, int window,
                                     double outlier_m, std::vector<float>& scratch) {
  scratch.clear();
  for (int y = std::max(0, v - window); y <= std::min(observed.rows - 1, v + window); ++y) {
    const float* seen = observed.ptr<float>(y);
    const float* drawn = rendered.ptr<float>(y);
    for (int x = std::max(0, u - window); x <= std::min(observed.cols - 1, u + window); ++x) {
      if (!(seen[x] > 0) || !(drawn[x] > 0)) continue;
      const float residual = seen[x] - drawn[x];
      if (std::abs(residual) <= outlier_m) scratch.push_back(residual);
    }
  }
  const int side = 2 * window + 1;
  if (2 * static_cast<int>(scratch.size()) < side * side) return std::nullopt;
  auto middle = scratch.begin() + scratch.size() / 2;
  std::nth_element(scratch.begin(), middle, scratch.end());
  return *middle;
}

/// Every vote of one frame on the vertices it sees from their front.
std::vector<Vote> FrameVotes(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& normals,
                             const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera,
                             const cv::Mat& observed, const DepthFitConfig& config) {
  KS_THROW_UNLESS(observed.type() == CV_32FC1 && observed.cols == camera.width && observed.rows == camera.height,
                  observed.cols, observed.rows);
  const cv::Mat rendered = ObjectDepth(mesh, camera, T_world_camera);
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  std::vector<Vote> votes;
  std::vector<float> scratch;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d p = T_camera_world * mesh.vertices[i].cast<double>();
    const Eigen::Vector3d n = T_camera_world.linear() * normals[i].cast<double>();
    if (!(p.z() > 0)) continue;
    const double facing = -p.normalized().dot(n);
    if (facing < config.min_cos) continue;
    const std::optional<Eigen::Vector2d> pixel = camera.Project(p);
    if (!pixel) continue;
    const std::optional<double> drawn = RenderedDepthAt(rendered, *pixel, config.outlier_m);
    if (!drawn || std::abs(*drawn - p.z()) > config.visible_m) continue;  // another surface is in front
    const int u = static_cast<int>(std::lround(pixel->x())), v = static_cast<int>(std::lround(pixel->y()));
    const std::optional<double> residual =
        MedianResidual(observed, rendered, u, v, config.window_px, config.outlier_m, scratch);
    if (!residual) continue;
    // A surface moved by s along n meets the ray through p a depth s / (p/p.z . n) further: the residual's share
    // along the normal is residual * (p/p.z . n), negative (inwards) where the readings lie beyond the mesh.
    const double shift = *residual * p.dot(n) / p.z();
    votes.push_back({static_cast<int>(i), static_cast<float>(shift), static_cast<float>(facing * facing)});
  }
  return votes;
}

}  // namespace

void DepthFitConfig::Validate() const {
  KS_THROW_UNLESS(iterations >= 0 && max_shift_m > 0 && outlier_m > 0 && visible_m > 0, iterations, max_shift_m,
                  outlier_m, visible_m);
  KS_THROW_UNLESS(min_cos > 0 && min_cos < 1 && window_px >= 0 && min_views >= 1, min_cos, window_px, min_views);
}

DepthFitStats FitToDepth(TriangleMesh& mesh, const CameraIntrinsics& camera,
                         const std::vector<Eigen::Isometry3d>& T_world_camera,
                         const std::function<cv::Mat(int)>& read_depth, const DepthFitConfig& config, int threads) {
  config.Validate();
  const size_t n = mesh.vertices.size();
  DepthFitStats stats;
  stats.vertices = static_cast<int>(n);
  if (config.iterations == 0 || n == 0 || T_world_camera.empty()) return stats;
  const auto neighbours = VertexNeighbours(mesh);
  const int frames = static_cast<int>(T_world_camera.size());
  std::vector<double> total(n, 0.0);  // how far each vertex has moved along its normal, all passes together
  std::vector<uint8_t> moved(n, 0);
  for (int pass = 0; pass < config.iterations; ++pass) {
    const std::vector<Eigen::Vector3f> normals = ComputeVertexNormals(mesh);
    std::vector<std::vector<Vote>> votes(frames);
    ParallelForEach(frames, ThreadCount(threads), [&](int f) {
      votes[f] = FrameVotes(mesh, normals, camera, T_world_camera[f], read_depth(f), config);
    });
    std::vector<double> sum(n, 0.0), weight(n, 0.0);
    std::vector<int> views(n, 0);
    for (const auto& frame : votes) {
      for (const Vote& vote : frame) sum[vote.vertex] += vote.weight * vote.shift_m, weight[vote.vertex] += vote.weight,
                                     ++views[vote.vertex];
    }
    // Each vertex's own estimate, then averaged with its neighbours' (one ring): a reading's noise is a millimetre
    // or two, a 5x5 window and a few frames leave a few tenths, the ring smooths what is left.
    std::vector<double> own(n, 0.0);
    std::vector<uint8_t> known(n, 0);
    for (size_t i = 0; i < n; ++i) {
      if (views[i] >= config.min_views) own[i] = sum[i] / weight[i], known[i] = 1;
    }
    for (size_t i = 0; i < n; ++i) {
      if (!known[i]) continue;
      double s = own[i];
      int count = 1;
      for (int j : neighbours[i]) {
        if (known[j]) s += own[j], ++count;
      }
      const double shift = std::clamp(total[i] + s / count, -config.max_shift_m, config.max_shift_m) - total[i];
      mesh.vertices[i] += (shift * normals[i].cast<double>()).cast<float>();
      total[i] += shift;
      moved[i] = 1;
    }
  }
  std::vector<double> magnitudes;
  double signed_sum = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!moved[i]) continue;
    magnitudes.push_back(std::abs(total[i]));
    signed_sum += total[i];
  }
  stats.vertices_moved = static_cast<int>(magnitudes.size());
  if (!magnitudes.empty()) {
    stats.mean_shift_m = signed_sum / static_cast<double>(magnitudes.size());
    std::nth_element(magnitudes.begin(), magnitudes.begin() + magnitudes.size() / 2, magnitudes.end());
    stats.median_abs_shift_m = magnitudes[magnitudes.size() / 2];
  }
  if (!mesh.vertex_normals.empty()) mesh.vertex_normals = ComputeVertexNormals(mesh);
  return stats;
}

}  // namespace keyshape::label
