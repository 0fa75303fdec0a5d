#include "tools/report/Figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Image.hpp"
#include "datasets/Rasterizer.hpp"
#include "tools/sim/Camera.hpp"
#include "tools/sim/Sheet.hpp"

namespace keyshape::report {
namespace {

using sim::DrawKeypoint;
using sim::KeypointColor;

const cv::Scalar kInk(40, 40, 40), kGridLine(225, 225, 225), kPaper(255, 255, 255);

void Text(cv::Mat& image, const std::string& text, cv::Point at, double scale = 0.45, int thickness = 1,
          cv::Scalar color = kInk) {
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, color, thickness, cv::LINE_AA);
}

std::optional<cv::Point> Pixel(const CameraIntrinsics& camera, const Eigen::Vector3d& p_camera) {
  const auto pixel = camera.Project(p_camera);
  if (!pixel) return std::nullopt;
  return cv::Point(static_cast<int>(std::lround(pixel->x())), static_cast<int>(std::lround(pixel->y())));
}

}  // namespace

void WritePng(const std::filesystem::path& path, const cv::Mat& image_bgr) {
  WriteFileAtomic(path, EncodeColorPng(image_bgr));
}

cv::Mat RenderScene(const Scene3d& scene, const Eigen::Vector3d& eye, const Eigen::Vector3d& centre, double radius_m,
                    int size_px) {
  const double fov = 40.0 * std::numbers::pi / 180;
  Eigen::Vector3d direction = eye - centre;
  if (direction.norm() < 1e-9) direction = Eigen::Vector3d(1, 0, 0);
  // Straight down (or up) would leave the image's up undefined: tilt a little.
  if (std::abs(direction.normalized().z()) > 0.995) direction += Eigen::Vector3d(0.1 * direction.norm(), 0, 0);
  const Eigen::Vector3d from = centre + direction.normalized() * (radius_m / std::sin(fov / 2));
  CameraIntrinsics camera;
  camera.width = camera.height = size_px;
  camera.fx_px = camera.fy_px = 0.5 * size_px / std::tan(fov / 2);
  camera.cx_px = camera.cy_px = 0.5 * (size_px - 1);
  const Eigen::Isometry3d T_world_camera = sim::LookAt(from, centre);
  RenderConfig config;
  config.background_rgb = {250, 250, 250};
  std::vector<RenderItem> items;
  for (const auto& [mesh, bgr] : scene.meshes) {
    items.push_back({mesh, 1, {static_cast<uint8_t>(bgr[2]), static_cast<uint8_t>(bgr[1]), static_cast<uint8_t>(bgr[0])}});
  }
  RenderedView view = Render(items, camera, T_world_camera, config);
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  const auto seen = [&](const Eigen::Vector3d& p, cv::Point at) {
    const float depth = view.depth_m.at<float>(at);
    return depth == 0 || p.z() < depth + 0.006;
  };
  const cv::Rect inside(0, 0, size_px, size_px);
  const int dot = std::max(1, size_px / 160);
  for (const auto& [points, bgr] : scene.points) {
    for (const auto& point : points) {
      const Eigen::Vector3d p = T_camera_world * point.cast<double>();
      const auto at = Pixel(camera, p);
      if (at && inside.contains(*at) && seen(p, *at)) cv::circle(view.color_bgr, *at, dot, bgr, cv::FILLED);
    }
  }
  for (size_t k = 0; k < scene.keypoints.size(); ++k) {
    const Eigen::Vector3d p = T_camera_world * scene.keypoints[k];
    const auto at = Pixel(camera, p);
    if (at && inside.contains(*at)) DrawKeypoint(view.color_bgr, *at, k, seen(p, *at), std::max(3, size_px / 64));
  }
  return view.color_bgr;
}

cv::Mat FrameTile(const cv::Mat& color_bgr, const cv::Mat& mask, const CameraIntrinsics& camera,
                  const std::vector<Eigen::Vector3d>& keypoints_camera, int size_px) {
  cv::Mat image = color_bgr.clone();
  std::vector<std::vector<cv::Point>> contours;
  cv::Rect box(0, 0, image.cols, image.rows);
  if (!mask.empty() && cv::countNonZero(mask) > 0) {
    cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(image, contours, -1, cv::Scalar(0, 230, 255), std::max(1, image.cols / 320), cv::LINE_AA);
    const cv::Rect tight = cv::boundingRect(mask);
    const int side = static_cast<int>(std::max(tight.width, tight.height) * 4 / 3) + 8;
    box = cv::Rect(tight.x + tight.width / 2 - side / 2, tight.y + tight.height / 2 - side / 2, side, side);
  }
  for (size_t k = 0; k < keypoints_camera.size(); ++k) {
    const auto at = Pixel(camera, keypoints_camera[k]);
    if (at) DrawKeypoint(image, *at, k, true, std::max(3, box.width / 60));
  }
  // Pad so that the square may reach past the image's edges.
  const int pad = std::max(box.width, box.height);
  cv::Mat padded;
  cv::copyMakeBorder(image, padded, pad, pad, pad, pad, cv::BORDER_CONSTANT, cv::Scalar(250, 250, 250));
  cv::Mat tile;
  cv::resize(padded(box + cv::Point(pad, pad)), tile, {size_px, size_px}, 0, 0, cv::INTER_AREA);
  return tile;
}

cv::Mat DepthTile(const cv::Mat& depth_m, int size_px) {
  std::vector<float> values;
  for (int y = 0; y < depth_m.rows; ++y)
    for (int x = 0; x < depth_m.cols; ++x)
      if (const float d = depth_m.at<float>(y, x); d > 0 && std::isfinite(d)) values.push_back(d);
  float lo = 0, hi = 1;
  if (!values.empty()) {
    std::sort(values.begin(), values.end());
    lo = values[values.size() * 2 / 100], hi = std::max(values[values.size() * 98 / 100], lo + 1e-3f);
  }
  cv::Mat gray(depth_m.size(), CV_8UC1);
  for (int y = 0; y < depth_m.rows; ++y)
    for (int x = 0; x < depth_m.cols; ++x) {
      const float d = depth_m.at<float>(y, x);
      gray.at<uint8_t>(y, x) = d > 0 && std::isfinite(d) ? static_cast<uint8_t>(1 + 254 * std::clamp((d - lo) / (hi - lo), 0.f, 1.f)) : 0;
    }
  cv::Mat color;
  cv::applyColorMap(gray, color, cv::COLORMAP_TURBO);
  color.setTo(cv::Scalar(0, 0, 0), gray == 0);
  const double scale = static_cast<double>(size_px) / std::max(depth_m.cols, depth_m.rows);
  cv::Mat tile(size_px, size_px, CV_8UC3, cv::Scalar(0, 0, 0)), resized;
  cv::resize(color, resized, {}, scale, scale, cv::INTER_NEAREST);
  resized.copyTo(tile(cv::Rect((size_px - resized.cols) / 2, (size_px - resized.rows) / 2, resized.cols, resized.rows)));
  char text[64];
  std::snprintf(text, sizeof text, "%.2f-%.2f m", lo, hi);
  Text(tile, text, {6, size_px - 8}, 0.4, 1, cv::Scalar(255, 255, 255));
  return tile;
}

cv::Mat PlotTrainingCurves(const std::vector<train::EpochMetrics>& epochs, int width_px, int height_px) {
  cv::Mat plot(height_px, width_px, CV_8UC3, kPaper);
  struct Series {
    std::string name;
    std::vector<double> values;
    cv::Scalar color;
  };
  struct Panel {
    std::string title;
    std::vector<Series> series;
  };
  std::vector<Panel> panels(3);
  panels[0].title = "loss";
  panels[1].title = "IoU (val)";
  panels[2].title = "keypoint error, mm (val)";
  Series train_loss{"train", {}, {200, 90, 30}}, val_loss{"val", {}, {30, 30, 220}};
  Series iou{"completion", {}, {30, 30, 220}}, visible{"visible only", {}, {150, 150, 150}};
  Series keypoints{"keypoints", {}, {40, 160, 40}};
  for (const auto& e : epochs) {
    train_loss.values.push_back(e.train_loss), val_loss.values.push_back(e.val_loss);
    iou.values.push_back(e.val_iou), visible.values.push_back(e.val_visible_iou);
    keypoints.values.push_back(e.val_keypoint_mm);
  }
  panels[0].series = {train_loss, val_loss};
  panels[1].series = {iou, visible};
  panels[2].series = {keypoints};
  // The title on the first line above each panel, its legend right-aligned on the second: they never overlap.
  const int panel_w = width_px / 3, left = 48, right = 12, top = 44, bottom = 36;
  for (size_t p = 0; p < panels.size(); ++p) {
    const cv::Rect area(static_cast<int>(p) * panel_w + left, top, panel_w - left - right, height_px - top - bottom);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& s : panels[p].series)
      for (const double v : s.values)
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    if (!std::isfinite(lo)) lo = 0, hi = 1;
    if (p == 1) lo = 0, hi = std::max(hi, 1e-3);
    if (hi - lo < 1e-9) hi = lo + 1;
    lo -= 0.05 * (hi - lo), hi += 0.05 * (hi - lo);
    cv::rectangle(plot, area, kGridLine, 1);
    for (int t = 0; t <= 4; ++t) {
      const double v = lo + (hi - lo) * t / 4;
      const int y = area.y + area.height - static_cast<int>(area.height * t / 4.0);
      cv::line(plot, {area.x, y}, {area.x + area.width, y}, kGridLine, 1);
      char label[32];
      std::snprintf(label, sizeof label, hi - lo < 5 ? "%.2f" : "%.0f", v);
      Text(plot, label, {area.x - 44, y + 4}, 0.35);
    }
    const int n = static_cast<int>(epochs.size());
    const auto x_of = [&](int i) { return area.x + (n <= 1 ? area.width / 2 : area.width * i / (n - 1)); };
    const auto y_of = [&](double v) { return area.y + area.height - static_cast<int>(area.height * (v - lo) / (hi - lo)); };
    for (int i = 0; i < n; i += std::max(1, n / 8)) Text(plot, std::to_string(epochs[i].epoch), {x_of(i) - 4, area.y + area.height + 14}, 0.35);
    Text(plot, "epoch", {area.x + area.width / 2 - 18, height_px - 6}, 0.4);
    Text(plot, panels[p].title, {area.x, top - 24}, 0.5, 1);
    int legend_x = area.x + area.width;
    for (auto s = panels[p].series.rbegin(); s != panels[p].series.rend(); ++s) {
      int baseline = 0;
      const int text_w = cv::getTextSize(s->name, cv::FONT_HERSHEY_SIMPLEX, 0.38, 1, &baseline).width;
      legend_x -= 15 + text_w + 14;
      cv::line(plot, {legend_x, top - 10}, {legend_x + 12, top - 10}, s->color, 2, cv::LINE_AA);
      Text(plot, s->name, {legend_x + 15, top - 6}, 0.38, 1, s->color);
    }
    for (const auto& s : panels[p].series) {
      for (int i = 0; i < n; ++i) {
        if (!std::isfinite(s.values[i])) continue;
        const cv::Point at(x_of(i), y_of(s.values[i]));
        cv::circle(plot, at, 3, s.color, cv::FILLED, cv::LINE_AA);
        if (i > 0 && std::isfinite(s.values[i - 1])) cv::line(plot, {x_of(i - 1), y_of(s.values[i - 1])}, at, s.color, 2, cv::LINE_AA);
      }
    }
  }
  return plot;
}

cv::Mat Sheet::Compose() const {
  int tile = 0, count = 0;
  for (const auto& row : rows) {
    for (const auto& t : row.second) tile = std::max(tile, t.cols);
    count = std::max(count, static_cast<int>(row.second.size()));
  }
  count = std::max(count, static_cast<int>(columns.size()));
  const int label_w = 150, header = 40 + (columns.empty() ? 0 : 22), footer = legend.empty() ? 8 : 34;
  cv::Mat sheet(header + static_cast<int>(rows.size()) * tile + footer, label_w + count * tile, CV_8UC3, kPaper);
  Text(sheet, title, {10, 28}, 0.7, 2);
  for (size_t c = 0; c < columns.size(); ++c) Text(sheet, columns[c], {label_w + static_cast<int>(c) * tile + 6, header - 8}, 0.45);
  for (size_t r = 0; r < rows.size(); ++r) {
    const int y = header + static_cast<int>(r) * tile;
    int line = 0;
    std::string caption = rows[r].first;
    for (size_t start = 0; start < caption.size(); ++line) {  // one line per '\n'
      const size_t end = std::min(caption.find('\n', start), caption.size());
      Text(sheet, caption.substr(start, end - start), {8, y + 22 + 18 * line}, line == 0 ? 0.5 : 0.4, line == 0 ? 2 : 1);
      start = end + 1;
    }
    for (size_t c = 0; c < rows[r].second.size(); ++c) {
      const cv::Mat& t = rows[r].second[c];
      const cv::Rect cell(label_w + static_cast<int>(c) * tile, y, t.cols, t.rows);
      t.copyTo(sheet(cell));
      cv::rectangle(sheet, cell, cv::Scalar(210, 210, 210), 1);
    }
  }
  int x = label_w;
  for (size_t k = 0; k < legend.size(); ++k) {
    const int y = sheet.rows - 14;
    cv::circle(sheet, {x + 6, y - 4}, 6, KeypointColor(k), cv::FILLED, cv::LINE_AA);
    Text(sheet, legend[k], {x + 16, y + 1}, 0.45);
    x += 30 + 9 * static_cast<int>(legend[k].size());
  }
  return sheet;
}

}  // namespace keyshape::report
