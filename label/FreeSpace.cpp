#include "label/FreeSpace.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "datasets/Error.hpp"

namespace keyshape::label {

SeenFreeSpace::SeenFreeSpace(const CameraIntrinsics& camera, std::vector<Eigen::Isometry3d> T_world_camera,
                             std::vector<cv::Mat> depth, const FreeSpaceConfig& config)
    : camera_(camera), T_world_camera_(std::move(T_world_camera)), depth_(std::move(depth)), config_(config) {
  KS_THROW_UNLESS(T_world_camera_.size() == depth_.size(), T_world_camera_.size(), depth_.size());
  KS_THROW_UNLESS(config.tolerance_m > 0 && config.margin_px >= 0, config.tolerance_m, config.margin_px);
  for (cv::Mat& d : depth_) {
    KS_THROW_UNLESS(d.type() == CV_32F && d.cols == camera.width && d.rows == camera.height, d.cols, d.rows);
    // Kept as 16-bit in quarter millimetres (to 16 m; a reading beyond is as far as one can be): half the memory.
    cv::Mat quarters;
    d.convertTo(quarters, CV_16U, 1 / kDepthUnitM);  // saturates, and rounds to the nearest unit
    d = quarters;
  }
  for (const auto& T : T_world_camera_) T_camera_world_.push_back(T.inverse());
}

std::optional<int> SeenFreeSpace::PassingFrame(const Eigen::Vector3d& p_world, double tolerance_m) const {
  const int m = config_.margin_px;
  for (size_t f = 0; f < depth_.size(); ++f) {
    const Eigen::Vector3d p = T_camera_world_[f] * p_world;
    const auto pixel = camera_.Project(p);
    if (!pixel) continue;
    const int u = static_cast<int>(std::lround(pixel->x())), v = static_cast<int>(std::lround(pixel->y()));
    const int reach = std::max(m, 1);
    if (u - reach < 0 || v - reach < 0 || u + reach >= camera_.width || v + reach >= camera_.height) continue;
    // The pixel and its 8 neighbours, and the 8 pixels `m` away: every one must have read farther than the point
    // (where a surface is seen at a grazing angle, the next pixel's reading may lie well beyond the point on it).
    bool passed = true;
    for (const auto& [du, dv] : {std::pair{0, 0}, {-1, -1}, {0, -1}, {1, -1}, {-1, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1},
                                {-m, -m}, {0, -m}, {m, -m}, {-m, 0}, {m, 0}, {-m, m}, {0, m}, {m, m}}) {
      // No reading (0) or one not beyond: this frame did not pass it.
      passed = kDepthUnitM * depth_[f].at<uint16_t>(v + dv, u + du) > p.z() + tolerance_m;
      if (!passed) break;
    }
    if (passed) return static_cast<int>(f);
  }
  return std::nullopt;
}

}  // namespace keyshape::label
