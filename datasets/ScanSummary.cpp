#include "datasets/ScanSummary.hpp"

#include <cmath>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

namespace keyshape {
namespace {

constexpr double kBinM = 0.001;
constexpr int kBins = 100000;  // 100 m in 1 mm bins; deeper readings go to the last bin

class DepthHistogram {
 public:
  void Add(const cv::Mat& depth_m) {
    for (int v = 0; v < depth_m.rows; ++v) {
      const float* row = depth_m.ptr<float>(v);
      for (int u = 0; u < depth_m.cols; ++u) {
        ++pixels_;
        const float d = row[u];
        if (!(d > 0)) continue;
        ++counts_[static_cast<int>(std::min<double>(d / kBinM, kBins - 1))];
        ++valid_;
        min_ = std::min(min_, static_cast<double>(d));
        max_ = std::max(max_, static_cast<double>(d));
      }
    }
  }
  double Median() const {
    if (valid_ == 0) return 0;
    int64_t seen = 0;
    for (int bin = 0; bin < kBins; ++bin) {
      seen += counts_[bin];
      if (2 * seen >= valid_) return (bin + 0.5) * kBinM;
    }
    return 0;
  }
  double ValidFraction() const { return pixels_ > 0 ? static_cast<double>(valid_) / pixels_ : 0; }
  double Min() const { return valid_ > 0 ? min_ : 0; }
  double Max() const { return valid_ > 0 ? max_ : 0; }

 private:
  std::vector<int64_t> counts_ = std::vector<int64_t>(kBins, 0);
  int64_t pixels_ = 0, valid_ = 0;
  double min_ = INFINITY, max_ = 0;
};

}  // namespace

ScanSummary SummarizeScan(const ScanReader& scan, const ProgressCallback& progress) {
  ScanSummary summary;
  summary.info = scan.info();
  DepthHistogram histogram;
  for (int i = 0; i < scan.size(); ++i) {
    histogram.Add(scan.ReadDepth(i));
    if (progress) progress(i + 1, scan.size());
  }
  summary.depth_min_m = histogram.Min();
  summary.depth_median_m = histogram.Median();
  summary.depth_max_m = histogram.Max();
  summary.valid_fraction = histogram.ValidFraction();
  const auto& poses = scan.poses();
  if (!poses.empty()) summary.camera_min_m = summary.camera_max_m = poses.front().translation();
  for (size_t i = 1; i < poses.size(); ++i) {
    summary.trajectory_length_m += (poses[i].translation() - poses[i - 1].translation()).norm();
    const Eigen::AngleAxisd step(poses[i - 1].linear().transpose() * poses[i].linear());
    summary.rotation_total_deg += step.angle() * 180.0 / M_PI;
    summary.camera_min_m = summary.camera_min_m.cwiseMin(poses[i].translation());
    summary.camera_max_m = summary.camera_max_m.cwiseMax(poses[i].translation());
  }
  return summary;
}

std::string FormatSummaryText(const ScanSummary& s) {
  const auto& c = s.info.camera;
  const Eigen::Vector3d extent = s.camera_max_m - s.camera_min_m;
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(3);
  out << "frames        " << s.info.frames << "  (poses: " << s.info.pose_source << ")\n";
  if (!s.info.category.empty()) out << "category      " << s.info.category << "\n";
  if (!s.info.source.empty()) out << "source        " << s.info.source << "\n";
  if (s.info.robot) {
    const auto& robot = *s.info.robot;
    out << "robot         " << robot.model << " (" << (robot.base_link.empty() ? "root" : robot.base_link) << " -> "
        << (robot.flange_link.empty() ? "flange" : robot.flange_link) << "): joints.txt + hand_eye.json\n";
  }
  out << "resolution    " << c.width << " x " << c.height << "\n";
  out << "intrinsics    fx " << c.fx_px << "  fy " << c.fy_px << "  cx " << c.cx_px << "  cy " << c.cy_px;
  out << (c.HasDistortion() ? "  (with distortion)" : "  (no distortion)") << "\n";
  out << "depth scale   " << s.info.depth_scale << " per metre\n";
  out << "depth         min " << s.depth_min_m << " m  median " << s.depth_median_m << " m  max " << s.depth_max_m
      << " m\n";
  out.precision(1);
  out << "valid depth   " << 100.0 * s.valid_fraction << " % of pixels\n";
  out.precision(3);
  out << "trajectory    " << s.trajectory_length_m << " m, ";
  out.precision(1);
  out << s.rotation_total_deg << " deg of rotation\n";
  out.precision(3);
  out << "camera extent " << extent.x() << " x " << extent.y() << " x " << extent.z() << " m\n";
  return out.str();
}

std::string FormatSummaryJson(const ScanSummary& s) {
  // The camera block as scan.json writes it, so its field list lives in one place (FormatScanJson).
  const nlohmann::json camera = nlohmann::json::parse(FormatScanJson(s.info)).at("camera");
  nlohmann::json json = {
      {"frames", s.info.frames},
      {"pose_source", s.info.pose_source},
      {"category", s.info.category},
      {"source", s.info.source},
      {"camera", camera},
      {"robot", s.info.robot ? nlohmann::json::parse(FormatScanJson(s.info)).at("robot") : nlohmann::json()},
      {"depth_m", {{"min", s.depth_min_m}, {"median", s.depth_median_m}, {"max", s.depth_max_m}}},
      {"valid_fraction", s.valid_fraction},
      {"trajectory_length_m", s.trajectory_length_m},
      {"rotation_total_deg", s.rotation_total_deg},
      {"camera_min_m", {s.camera_min_m.x(), s.camera_min_m.y(), s.camera_min_m.z()}},
      {"camera_max_m", {s.camera_max_m.x(), s.camera_max_m.y(), s.camera_max_m.z()}},
  };
  return json.dump(2) + "\n";
}

}  // namespace keyshape
