#pragma once
/// A CPU z-buffer renderer of triangle meshes into a pinhole camera: depth, colour, instance ids and normals.
/// The one renderer of keyshape: the simulator draws scans with it, label draws masks, eval draws truth.

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Mesh.hpp"

namespace keyshape {

/// One mesh in the scene, in the world frame. Its colour comes from the texture, else the vertex colours,
/// else `color_rgb`.
struct RenderItem {
  const TriangleMesh* mesh_world = nullptr;
  uint16_t instance_id = 0;  ///< written to the instance image; 0 means "background"
  std::array<uint8_t, 3> color_rgb{180, 180, 180};
};

/// What to draw and how to light it. Lighting is fixed in the world, so a surface keeps its colour across views.
struct RenderConfig {
  bool color = true;    ///< shade a colour image
  bool normals = false; ///< write camera-frame face normals
  Eigen::Vector3d light_direction_world{0.3, 0.2, 1.0};  ///< towards the light
  double ambient = 0.35;                                  ///< share of light that reaches every surface
  double near_m = 0.01;                                   ///< triangles are clipped at this depth
  /// Keep each pixel's farthest surface instead of its nearest: a closed mesh's back, where a ray leaves it.
  bool farthest = false;
  std::array<uint8_t, 3> background_rgb{0, 0, 0};

  void Validate() const;
};

/// Images of one view; pixels where no surface is seen hold 0 (depth, instance, normal) or the background colour.
struct RenderedView {
  cv::Mat depth_m;         ///< CV_32FC1, depth along the camera z axis, metres
  cv::Mat color_bgr;       ///< CV_8UC3, when RenderConfig::color
  cv::Mat instance;        ///< CV_16UC1, RenderItem::instance_id of the visible surface
  cv::Mat normals_camera;  ///< CV_32FC3, unit face normals facing the camera, when RenderConfig::normals
};

/// Renders `items` seen by `camera` at `T_world_camera` (camera-to-world). Pixel centres are at integer
/// coordinates (Camera.hpp); depth is exact for planar triangles (perspective-correct); both faces of every
/// triangle are drawn. Lens distortion is not modelled: pass a camera without distortion.
RenderedView Render(const std::vector<RenderItem>& items, const CameraIntrinsics& camera,
                    const Eigen::Isometry3d& T_world_camera, const RenderConfig& config = {});

/// One mesh alone (instance id 1), rendered into the part of the image its vertices project into: for a small
/// object far cheaper than a whole image. A mesh reaching behind the near plane gets the whole image.
struct CroppedView {
  cv::Rect roi;       ///< where `view` lies in the image; empty when the mesh is outside it
  RenderedView view;  ///< roi-sized images
};
CroppedView RenderCropped(const TriangleMesh& mesh_world, const CameraIntrinsics& camera,
                          const Eigen::Isometry3d& T_world_camera, const RenderConfig& config = {.color = false});

}  // namespace keyshape
