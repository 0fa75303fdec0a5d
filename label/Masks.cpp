#include "label/Masks.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/Error.hpp"
#include "datasets/Rasterizer.hpp"

namespace keyshape::label {
namespace {

/// An image of the pinhole camera.Undistorted() seen through the scan's own (maybe distorted) camera: each pixel of
/// the distorted image looks where its undistorted ray meets the pinhole image (nearest neighbour).
cv::Mat IntoScanImage(const cv::Mat& pinhole_image, const CameraIntrinsics& camera) {
  if (!camera.HasDistortion()) return pinhole_image;
  const CameraIntrinsics pinhole = camera.Undistorted();
  cv::Mat map_x(camera.height, camera.width, CV_32FC1), map_y(camera.height, camera.width, CV_32FC1);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector2d ray = camera.UndistortPixel(Eigen::Vector2d(u, v));
      map_x.at<float>(v, u) = static_cast<float>(pinhole.fx_px * ray.x() + pinhole.cx_px);
      map_y.at<float>(v, u) = static_cast<float>(pinhole.fy_px * ray.y() + pinhole.cy_px);
    }
  }
  cv::Mat warped;
  cv::remap(pinhole_image, warped, map_x, map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  return warped;
}

/// BOP's visibility: a rendered pixel is visible unless the observed depth there is nearer by more than the tolerance.
bool Visible(float rendered, float observed, float tolerance) {
  return rendered > 0 && (!(observed > 0) || observed >= rendered - tolerance);
}

}  // namespace

cv::Mat ObjectDepth(const TriangleMesh& object_world, const CameraIntrinsics& camera,
                    const Eigen::Isometry3d& T_world_camera, bool back) {
  const CroppedView alone =
      RenderCropped(object_world, camera.Undistorted(), T_world_camera, {.color = false, .farthest = back});
  cv::Mat depth(camera.height, camera.width, CV_32FC1, cv::Scalar(0));
  if (!alone.roi.empty()) alone.view.depth_m.copyTo(depth(alone.roi));
  return IntoScanImage(depth, camera);
}

void MaskConfig::Validate() const { KS_THROW_UNLESS(visible_tolerance_m > 0, visible_tolerance_m); }

FrameMasks LabelFrame(int index, const TriangleMesh& object_world, const std::vector<NamedPoint>& keypoints_world,
                      const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera,
                      const cv::Mat& observed_depth_m, const MaskConfig& config) {
  config.Validate();
  KS_THROW_UNLESS(observed_depth_m.type() == CV_32FC1 && observed_depth_m.cols == camera.width &&
                      observed_depth_m.rows == camera.height, observed_depth_m.cols, observed_depth_m.rows);
  const cv::Mat rendered = ObjectDepth(object_world, camera, T_world_camera);
  const cv::Mat back = ObjectDepth(object_world, camera, T_world_camera, true);
  const float tolerance = static_cast<float>(config.visible_tolerance_m);
  FrameMasks out;
  out.full = cv::Mat(camera.height, camera.width, CV_8UC1, cv::Scalar(0));
  out.visible = out.full.clone();
  for (int v = 0; v < camera.height; ++v) {
    const float* object = rendered.ptr<float>(v);
    const float* seen = observed_depth_m.ptr<float>(v);
    const float* leaves = back.ptr<float>(v);
    uint8_t* full = out.full.ptr<uint8_t>(v);
    uint8_t* visible = out.visible.ptr<uint8_t>(v);
    for (int u = 0; u < camera.width; ++u) {
      if (!(object[u] > 0)) continue;
      full[u] = 255;
      // Visible, and the reading not beyond the object's back: a reading farther than where the ray leaves the mesh
      // saw past the object's edge (where the mesh is a little wider than the object, or its pose a little off).
      if (Visible(object[u], seen[u], tolerance) && !(seen[u] > leaves[u] + tolerance)) visible[u] = 255;
    }
  }
  out.label.index = index;
  std::tie(out.label.bbox_obj, out.label.px_count_all) = MaskExtent(out.full);
  std::tie(out.label.bbox_visib, out.label.px_count_visib) = MaskExtent(out.visible);
  for (const NamedPoint& keypoint : keypoints_world) {
    KeypointView view = ProjectKeypoint(keypoint.name, keypoint.world, camera, T_world_camera);
    bool visible = false;
    if (view.in_image) {
      const int u = static_cast<int>(std::lround(view.pixel.x())), v = static_cast<int>(std::lround(view.pixel.y()));
      const double depth = view.camera.z(), object = rendered.at<float>(v, u), seen = observed_depth_m.at<float>(v, u);
      visible = (!(object > 0) || object >= depth - config.visible_tolerance_m) &&
                (!(seen > 0) || seen >= depth - config.visible_tolerance_m);
    }
    view.visible = visible;
    out.label.keypoints.push_back(std::move(view));
  }
  return out;
}

cv::Mat InstanceMask(const std::vector<const TriangleMesh*>& meshes_world, const CameraIntrinsics& camera,
                     const Eigen::Isometry3d& T_world_camera, const cv::Mat& observed_depth_m, const MaskConfig& config) {
  config.Validate();
  KS_THROW_UNLESS(meshes_world.size() < 65535, meshes_world.size());
  std::vector<RenderItem> items;
  for (size_t k = 0; k < meshes_world.size(); ++k) items.push_back({meshes_world[k], static_cast<uint16_t>(k + 1)});
  const RenderedView view = Render(items, camera.Undistorted(), T_world_camera, {.color = false});
  const cv::Mat depth = IntoScanImage(view.depth_m, camera);
  cv::Mat ids = IntoScanImage(view.instance, camera);
  const float tolerance = static_cast<float>(config.visible_tolerance_m);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      if (!Visible(depth.at<float>(v, u), observed_depth_m.at<float>(v, u), tolerance)) ids.at<uint16_t>(v, u) = 0;
    }
  }
  return ids;
}

double MaskIou(const cv::Mat& a, const cv::Mat& b) {
  KS_THROW_UNLESS(a.size() == b.size() && a.type() == CV_8UC1 && b.type() == CV_8UC1, a.cols, a.rows, b.cols, b.rows);
  cv::Mat both, either;
  cv::bitwise_and(a != 0, b != 0, both);
  cv::bitwise_or(a != 0, b != 0, either);
  const int u = cv::countNonZero(either);
  return u == 0 ? 1.0 : static_cast<double>(cv::countNonZero(both)) / u;
}

}  // namespace keyshape::label
