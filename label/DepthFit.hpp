#pragma once
/// The object's closed mesh moved onto the depth readings that saw it. A fused surface is biased where a wall is
/// thinner than the TSDF's band: each side's band behind its surface reaches the other face and pushes it out
/// (docs/stages.md). Each face's own readings are not: a vertex seen from the front by a frame has the depth of the
/// readings around its pixel, so the median difference between them and the mesh's rendered depth, turned into a
/// distance along the vertex normal and averaged over the frames, is how far the face lies from what the camera saw.
/// Vertices the readings do not reach (the bottom's cap, hidden faces) stay where they are.

#include <functional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Mesh.hpp"
#include "datasets/Settings.hpp"

namespace keyshape::label {

struct DepthFitConfig {
  int iterations = 4;            ///< passes, each with the mesh rendered anew; 0: keep the fused surface
  double max_shift_m = 0.003;    ///< no vertex moves farther than this from the fused surface in all
  double outlier_m = 0.004;      ///< readings farther than this from the rendered surface belong to something else
  double visible_m = 0.001;      ///< a vertex is seen by a frame where its depth is the rendered depth within this
  double min_cos = 0.3;          ///< views more grazing than this (cosine between the ray and the normal) are left out
  int window_px = 2;             ///< readings within this many pixels of the vertex's pixel (a 5x5 window)
  int min_views = 2;             ///< vertices seen by fewer frames stay

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "depth_fit.iterations",
              .flag = "--depth-fit",
              .help = "Passes moving the object's mesh onto the readings that saw each face (0: the fused surface)",
              .check = SettingCheck::kNonNegative},
      c.iterations);
    v(Setting{.key = "depth_fit.max_shift_m",
              .flag = "--depth-fit-max-shift",
              .help = "Farthest a vertex moves from the fused surface (m)",
              .check = SettingCheck::kPositive},
      c.max_shift_m);
  }
};

struct DepthFitStats {
  int vertices = 0;            ///< the mesh's
  int vertices_moved = 0;      ///< seen by enough frames to move
  double mean_shift_m = 0;     ///< signed, along the outward normal, over the moved vertices (< 0: inwards)
  double median_abs_shift_m = 0;
};

/// Moves `mesh_world` (closed, outward-facing) onto the readings of `frames` views: `read_depth(i)` gives frame i's
/// depth (CV_32FC1 metres, 0 = no reading, `camera`'s size), seen from `T_world_camera[i]`. Topology is kept.
DepthFitStats FitToDepth(TriangleMesh& mesh_world, const CameraIntrinsics& camera,
                         const std::vector<Eigen::Isometry3d>& T_world_camera,
                         const std::function<cv::Mat(int)>& read_depth, const DepthFitConfig& config = {},
                         int threads = 0);

}  // namespace keyshape::label
