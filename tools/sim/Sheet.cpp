#include "tools/sim/Sheet.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "datasets/Rasterizer.hpp"
#include "tools/sim/Camera.hpp"

namespace keyshape::sim {
namespace {

const cv::Scalar kKeypointBgr[] = {{40, 40, 230}, {40, 200, 40}, {230, 120, 30}, {30, 200, 230},
                                   {200, 40, 200}, {200, 200, 40}, {120, 120, 120}, {0, 0, 0}};

}  // namespace

cv::Scalar KeypointColor(size_t k) { return kKeypointBgr[k % std::size(kKeypointBgr)]; }

void DrawKeypoint(cv::Mat& image_bgr, cv::Point at, size_t k, bool visible, int radius_px) {
  cv::circle(image_bgr, at, radius_px + 1, cv::Scalar(255, 255, 255), visible ? cv::FILLED : 2, cv::LINE_AA);
  cv::circle(image_bgr, at, radius_px, KeypointColor(k), visible ? cv::FILLED : 1, cv::LINE_AA);
}

cv::Mat RenderInstanceTile(const ObjectModel& model, int size_px) {
  const Eigen::AlignedBox3f box = model.mesh.Bounds();
  const Eigen::Vector3d centre = box.center().cast<double>();
  const double radius = 0.5 * box.diagonal().norm();
  const double fov = 40.0 * std::numbers::pi / 180, azimuth = -60.0 * std::numbers::pi / 180,
               elevation = 30.0 * std::numbers::pi / 180;
  const double distance = radius / std::sin(fov / 2);
  const Eigen::Vector3d eye =
      centre + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                          std::sin(elevation));
  CameraIntrinsics camera;
  camera.width = camera.height = size_px;
  camera.fx_px = camera.fy_px = 0.5 * size_px / std::tan(fov / 2);
  camera.cx_px = camera.cy_px = 0.5 * (size_px - 1);
  const Eigen::Isometry3d T_world_camera = LookAt(eye, centre);
  RenderConfig config;
  config.background_rgb = {245, 245, 245};
  RenderedView view = Render({{&model.mesh, 1}}, camera, T_world_camera, config);
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  for (size_t k = 0; k < model.keypoints.size(); ++k) {
    const Eigen::Vector3d p = T_camera_world * model.keypoints[k].position;
    const auto pixel = camera.Project(p);
    if (!pixel) continue;
    const cv::Point at(static_cast<int>(std::lround(pixel->x())), static_cast<int>(std::lround(pixel->y())));
    if (at.x < 0 || at.y < 0 || at.x >= size_px || at.y >= size_px) continue;
    const float seen = view.depth_m.at<float>(at);
    const bool visible = seen == 0 || p.z() < seen + 0.004;
    DrawKeypoint(view.color_bgr, at, k, visible, std::max(3, size_px / 64));
  }
  return view.color_bgr;
}

cv::Mat RenderInstanceSheet(const std::string& title, const std::function<ObjectModel(int)>& make, int columns,
                            int rows, int tile_px) {
  const int header = 40, footer = 36;
  cv::Mat sheet(header + rows * tile_px + footer, columns * tile_px, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<std::string> names;
  for (int i = 0; i < columns * rows; ++i) {
    const ObjectModel model = make(i);
    if (names.empty()) for (const auto& keypoint : model.keypoints) names.push_back(keypoint.name);
    const cv::Rect cell((i % columns) * tile_px, header + (i / columns) * tile_px, tile_px, tile_px);
    RenderInstanceTile(model, tile_px).copyTo(sheet(cell));
    cv::rectangle(sheet, cell, cv::Scalar(200, 200, 200), 1);
    cv::putText(sheet, std::to_string(i), cell.tl() + cv::Point(6, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
  }
  cv::putText(sheet, title, {10, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.75, cv::Scalar(30, 30, 30), 2, cv::LINE_AA);
  int x = 10;
  const int y = sheet.rows - footer / 2;
  for (size_t k = 0; k < names.size(); ++k) {
    cv::circle(sheet, {x + 6, y - 4}, 6, KeypointColor(k), cv::FILLED, cv::LINE_AA);
    cv::putText(sheet, names[k], {x + 16, y + 1}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
    x += 24 + 9 * static_cast<int>(names[k].size());
  }
  return sheet;
}

}  // namespace keyshape::sim
