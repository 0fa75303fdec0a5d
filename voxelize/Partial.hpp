#pragma once
/// The partial observation of one frame in its grid, by OctoMap ray casting: occupied where the object's surface was
/// seen, free where rays passed (the object's pixels up to its surface, and every other pixel's ray up to what it
/// saw, which carves the space around the object's silhouette), unknown elsewhere. Encoded as docs/datasets.md says:
/// 0 unknown, 1 free, 2 occupied. The octree of a grid is written as OctoMap's .bt for octovis.

#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Settings.hpp"
#include "voxelize/Grid.hpp"

namespace keyshape::voxelize {

inline constexpr uint8_t kUnknown = 0, kFree = 1, kOccupied = 2;

struct PartialConfig {
  int ray_stride_px = 2;  ///< free-space rays from every n-th pixel in each direction (all object pixels are surface)

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "partial.ray_stride_px"}, c.ray_stride_px);
  }
};

/// `depth_m` CV_32FC1 (0 = no reading), `mask` CV_8UC1 (non-zero = object), both in the camera's image (distortion
/// is undone per pixel). `T_camera_grid` places the grid in the camera frame.
std::vector<uint8_t> PartialObservation(const cv::Mat& depth_m, const cv::Mat& mask, const CameraIntrinsics& camera,
                                        const Eigen::Isometry3d& T_camera_grid, const GridSpec& spec,
                                        const PartialConfig& config = {});

/// One frame as the network sees it, made the same way for training (voxelize) and inference (infer): the object's
/// readings (mask pixels with depth, unprojected), the viewer-centred grid on them, and the partial observation.
struct EncodedView {
  int visible_px = 0;                  ///< mask pixels with depth: the object's readings
  Eigen::Isometry3d T_camera_grid = Eigen::Isometry3d::Identity();
  std::vector<uint8_t> partial;        ///< [R, R, R]; empty when visible_px < min_visible_px
};

/// The frame encoder: `depth_m` and `mask` as PartialObservation takes them. A frame with fewer than
/// `min_visible_px` readings on the object gets no grid (an empty `partial`): the caller skips or refuses it.
EncodedView EncodeView(const cv::Mat& depth_m, const cv::Mat& mask, const CameraIntrinsics& camera, const GridSpec& spec,
                       int min_visible_px, const PartialConfig& config = {});

/// Writes a grid (partial: 1 free, 2 occupied; occupancy: 1 occupied) as an OctoMap .bt in the grid frame.
void WriteOctomap(const std::filesystem::path& path, const std::vector<uint8_t>& grid, const GridSpec& spec,
                  bool partial_encoding);

}  // namespace keyshape::voxelize
