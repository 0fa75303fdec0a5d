#pragma once
/// Background subtraction on a tabletop: the table as the dominant plane (PCL RANSAC), everything on or below it
/// dropped, the rest split into objects (PCL Euclidean clustering); or, with a scan of the empty scene, everything
/// near its surface dropped (change detection, as LabelFusion does); and the single-view segmentation of one frame,
/// which the inference library uses to find the object in a planner's view. A library of its own
/// (keyshape_label_segment): the planner carries PCL's segmentation, not the rest of label (docs/architecture.md).

#include <filesystem>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Settings.hpp"
#include "label/Plane.hpp"

namespace keyshape::label {

struct SegmentConfig {
  std::optional<Eigen::AlignedBox3d> workspace;  ///< world frame; unset: derived from the cameras (ScanWorkspace)
  double plane_threshold_m = 0.005;   ///< RANSAC inlier distance of the table
  double table_margin_m = 0.008;      ///< points less than this above the table are table (for clustering)
  double cluster_tolerance_m = 0.01;  ///< points closer than this belong to the same object
  int min_cluster_points = 150;       ///< smaller clusters are noise
  double background_threshold_m = 0.008;  ///< --background: surface this close to the empty scene's is background

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "segment.workspace",
              .flag = "--workspace",
              .help = "Box x0,y0,z0,x1,y1,z1 (world frame, metres) holding the table and the object; default: around "
                      "the point the cameras looked at",
              .show_default = false,
              .added_later = true},
      c.workspace);
    v(Setting{.key = "segment.plane_threshold_m", .added_later = true}, c.plane_threshold_m);
    v(Setting{.key = "segment.table_margin_m", .added_later = true}, c.table_margin_m);
    v(Setting{.key = "segment.cluster_tolerance_m",
              .flag = "--cluster-tolerance",
              .help = "Points closer than this (m) belong to the same object",
              .check = SettingCheck::kPositive},
      c.cluster_tolerance_m);
    v(Setting{.key = "segment.min_cluster_points", .added_later = true}, c.min_cluster_points);
    v(Setting{.key = "segment.background_threshold_m", .added_later = true}, c.background_threshold_m);
  }
};

/// One object: indices into the points given, largest clusters first.
struct Cluster {
  std::vector<int> indices;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::AlignedBox3d bounds;
};

struct Tabletop {
  Plane table;
  int table_inliers = 0;
  std::vector<Cluster> clusters;  ///< largest first
};

/// The box a scan looked at: centred on the point nearest to every camera's optical axis, its half-size half the
/// median camera distance to that point (at least 15 cm).
Eigen::AlignedBox3d ScanWorkspace(const std::vector<Eigen::Isometry3d>& T_world_camera);

/// The table plane among `points` (world frame) inside `workspace`, its normal turned towards `viewpoint` (where the
/// cameras were); with `keep` given, only points where keep[i] is set are clustered (the table is still found among
/// all). Throws std::runtime_error naming what is missing when there is no plane or no point above it.
Tabletop SegmentTabletop(const std::vector<Eigen::Vector3f>& points, const Eigen::AlignedBox3d& workspace,
                         const Eigen::Vector3d& viewpoint, const SegmentConfig& config,
                         const std::vector<uint8_t>* keep = nullptr);

/// Change detection: 1 for each point farther than `threshold_m` from every point of `background`.
std::vector<uint8_t> AwayFromBackground(const std::vector<Eigen::Vector3f>& points,
                                        const std::vector<Eigen::Vector3f>& background, double threshold_m);

/// The cluster an object scan is about: nearest (along the table) to `focus`, the workspace centre.
int FocusCluster(const Tabletop& tabletop, const Eigen::Vector3d& focus);

/// Where one object found on the table lies (the frame of the points it was found among).
struct ObjectExtent {
  int points = 0;                  ///< surface points of its cluster
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::AlignedBox3d bounds;
};
ObjectExtent Describe(const Cluster& cluster);

/// Single-view labelling of one frame (no reconstruction needed): the frame's depth back-projected, the table
/// plane and the clusters above it.
struct FrameSegmentation {
  cv::Mat instances;                ///< CV_16UC1, instance numbers (1 = largest, 0 = none)
  Plane table_camera;               ///< in the camera frame
  std::vector<ObjectExtent> found;  ///< camera frame, largest first
};
/// `depth_m` CV_32FC1 (0 = no reading) in `camera`'s image; readings beyond `max_depth_m` are ignored. Throws
/// std::runtime_error when there are too few readings, no table or nothing on it.
FrameSegmentation SegmentFrame(const cv::Mat& depth_m, const CameraIntrinsics& camera, const SegmentConfig& config,
                               double max_depth_m = 2.0);

/// Writes frame `frame`'s segmentation into `out` (created): instances.png (16-bit ids, 0 = none) and
/// instances.json (the table in the camera frame; each instance's id, pixels, bbox and camera-frame centroid).
void WriteFrameSegmentation(const std::filesystem::path& out, int frame, const FrameSegmentation& segmentation);

}  // namespace keyshape::label
