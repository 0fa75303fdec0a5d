#pragma once
/// Per-frame object labels, as BOP's scene_gt_info plus projected keypoints: the format of truth/frames.json (what the
/// simulator knows) and label/frames.json (what `keyshape label` found), so that one reader serves tests, eval and
/// voxelize.
///   {"frames": [{"index", "bbox_obj": [x, y, w, h], "bbox_visib", "px_count_all", "px_count_visib", "visib_fract",
///                "keypoints": [{"name", "camera": [x, y, z], "pixel": [u, v], "depth", "in_image", "visible"}]}]}
/// "visible" (not occluded) is written by label only; the simulator's truth has no occlusion test for keypoints.

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"

namespace keyshape {

/// label/report.json's "version". 2: the visible masks leave out readings that lie behind the object's surface (the
/// background seen past its edge), and voxelize encodes frames from the masks as they are; labels of version 1 need
/// `keyshape label` again. 3: closing never fills a hole across space the cameras saw through (a lid faired across a
/// mug's cavity above the floor they saw is carved down to it); labels of version 2 may hold such a lid. 4: the
/// object's mesh is moved onto the readings of each face (label/DepthFit.hpp); labels of version 3 lie outside both
/// faces of a thin wall by up to a few millimetres.
inline constexpr int kLabelVersion = 4;

/// Throws InputError naming `report` (a scan's label/report.json) when it is missing, unreadable, or of a label
/// version before kLabelVersion, saying to run `keyshape label` again.
void RequireLabelVersion(const std::filesystem::path& report);

/// A keypoint seen from one frame.
struct KeypointView {
  std::string name;
  Eigen::Vector3d camera = Eigen::Vector3d::Zero();  ///< metres, camera frame
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();   ///< projection; meaningful when camera.z() > 0
  bool in_image = false;                             ///< in front of the camera and inside the image
  std::optional<bool> visible;                       ///< in the image and not hidden by a nearer surface
};

struct FrameLabel {
  int index = 0;
  cv::Rect bbox_obj, bbox_visib;  ///< x, y, width, height in pixels; empty when no pixel
  int px_count_all = 0;           ///< pixels of the object if nothing hid it
  int px_count_visib = 0;         ///< pixels where the object is the visible surface
  std::vector<KeypointView> keypoints;

  double VisibleFraction() const { return px_count_all > 0 ? double(px_count_visib) / px_count_all : 0.0; }
};

/// Bounding box and count of the non-zero pixels of a CV_8UC1 mask.
std::pair<cv::Rect, int> MaskExtent(const cv::Mat& mask);

/// `world` seen by `camera` at `T_world_camera` (visibility left unset).
KeypointView ProjectKeypoint(const std::string& name, const Eigen::Vector3d& world, const CameraIntrinsics& camera,
                             const Eigen::Isometry3d& T_world_camera);

/// Mask file name of frame `index` ("000042.png").
std::string MaskFileName(int index);

/// Writes frames.json atomically.
void WriteFrameLabels(const std::filesystem::path& path, const std::vector<FrameLabel>& frames);

/// Reads frames.json; throws InputError naming the file (and the frame) when it is not in this format.
std::vector<FrameLabel> ReadFrameLabels(const std::filesystem::path& path);

}  // namespace keyshape
