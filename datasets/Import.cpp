#include "datasets/Import.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>

#include <Eigen/SVD>

#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Text.hpp"
#include "datasets/internal/ImportFormats.hpp"

namespace keyshape {
namespace fs = std::filesystem;

void ImportConfig::Validate() const {
  KS_THROW_UNLESS(format == "tum" || format == "7scenes" || format == "redwood", format);
  KS_THROW_UNLESS(associate == "timestamp" || associate == "index", associate);
  KS_THROW_UNLESS(max_time_difference_s > 0, max_time_difference_s);
  if (depth_scale) KS_THROW_UNLESS(std::isfinite(*depth_scale) && *depth_scale > 0, *depth_scale);
  if (intrinsics) {
    for (double v : *intrinsics) KS_THROW_UNLESS(std::isfinite(v), v);
    KS_THROW_UNLESS((*intrinsics)[0] > 0 && (*intrinsics)[1] > 0, (*intrinsics)[0], (*intrinsics)[1]);
  }
}

namespace {

/// FNV-1a over every planned frame's file names, sizes and modification times and its pose: a changed source
/// gives a different scan.json "source", so neither a rerun ("up to date") nor a resume keeps stale frames.
std::string SourceFingerprint(const ImportPlan& plan) {
  Fingerprint fingerprint;
  for (size_t i = 0; i < plan.frames.size(); ++i) {
    const ImportedFrame& frame = plan.frames[i];
    for (const fs::path& file : {frame.color, frame.depth}) {
      std::error_code error;
      fingerprint.Add(file.string());
      fingerprint.Add(std::to_string(fs::file_size(file, error)));
      fingerprint.Add(std::to_string(fs::last_write_time(file, error).time_since_epoch().count()));
    }
    fingerprint.Add(FormatTumLine({static_cast<double>(i), frame.T_world_camera}));
  }
  return fingerprint.Hex();
}

}  // namespace

ImportPlan PlanImport(const ImportConfig& config) {
  config.Validate();
  std::error_code error;
  if (!fs::is_directory(config.input, error)) throw InputError(config.input, "input folder not found");
  ImportPlan plan = config.format == "tum"       ? internal::PlanTumImport(config)
                    : config.format == "7scenes" ? internal::PlanSevenScenesImport(config)
                                                 : internal::PlanRedwoodImport(config);
  plan.info.category = config.category;
  plan.info.frames = static_cast<int>(plan.frames.size());
  if (plan.frames.empty()) throw InputError(config.input, "the sequence has no frames with poses");
  plan.info.source += " [fingerprint " + SourceFingerprint(plan) + "]";
  return plan;
}

namespace {

RgbdFrame ReadSourceFrame(const ImportPlan& plan, int index) {
  const ImportedFrame& source = plan.frames[index];
  RgbdFrame frame{ReadColorImage(source.color, index), ReadDepthImage(source.depth, plan.info.depth_scale, index)};
  if (plan.max_depth_is_invalid) {
    frame.depth_m.setTo(0, frame.depth_m >= static_cast<float>((65535 - 0.5) / plan.info.depth_scale));
  }
  const cv::Size expected(plan.info.camera.width, plan.info.camera.height);
  if (frame.depth_m.size() != expected) {
    throw InputError(source.depth, index, "depth image is " + SizeText(frame.depth_m.size()) +
                                              ", the sequence's camera is " + SizeText(expected));
  }
  if (frame.color_bgr.size() != frame.depth_m.size()) {
    throw InputError(source.color, index, "colour image is " + SizeText(frame.color_bgr.size()) +
                                              " but its depth image is " + SizeText(frame.depth_m.size()));
  }
  return frame;
}

}  // namespace

ImportResult ImportScan(const ImportPlan& plan, const fs::path& out, bool overwrite, const ProgressCallback& progress) {
  ImportResult result;
  std::error_code error;
  if (!overwrite && fs::exists(out, error)) {
    if (!ScanIsUpToDate(out, plan.info)) {
      throw InputError(out, "output exists and holds something else (remove it or pass --overwrite)");
    }
    result.up_to_date = true;
    return result;
  }
  std::vector<Eigen::Isometry3d> poses;
  for (const auto& frame : plan.frames) poses.push_back(frame.T_world_camera);
  ScanWriter writer(out, plan.info, poses, overwrite);
  const int total = static_cast<int>(plan.frames.size());
  try {
    for (int i = 0; i < total; ++i) {
      if (writer.HasFrame(i)) {
        ++result.frames_resumed;
      } else {
        writer.WriteFrame(i, ReadSourceFrame(plan, i));
        ++result.frames_written;
      }
      if (progress) progress(i + 1, total);
    }
  } catch (const InputError&) {
    writer.Abandon();  // bad input: the user must fix the source, so nothing is kept
    throw;
  }
  writer.Finish();
  return result;
}

namespace internal {

fs::path Resolve(const fs::path& folder, const fs::path& file) { return file.is_absolute() ? file : folder / file; }

std::vector<double> ReadNumbers(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, fs::exists(path) ? "cannot open" : "file not found");
  std::vector<double> numbers;
  std::string token;
  while (in >> token) {
    const auto value = ParseDouble(token);
    if (!value) throw InputError(path, "cannot parse number '" + token + "'");
    numbers.push_back(*value);
  }
  return numbers;
}

ImportPlan StartPlan(const ImportConfig& config, double default_depth_scale, const char* default_pose_source) {
  ImportPlan plan;
  plan.info.depth_scale = config.depth_scale.value_or(default_depth_scale);
  plan.info.pose_source = config.pose_source.empty() ? default_pose_source : config.pose_source;
  return plan;
}

void FinishCamera(const ImportConfig& config, ImportPlan& plan) {
  if (plan.frames.empty()) return;
  const cv::Mat depth = ReadDepthImage(plan.frames.front().depth, plan.info.depth_scale, 0);
  plan.info.camera.width = depth.cols;
  plan.info.camera.height = depth.rows;
  if (config.intrinsics) {
    const auto [fx, fy, cx, cy] = *config.intrinsics;
    plan.info.camera.fx_px = fx;
    plan.info.camera.fy_px = fy;
    plan.info.camera.cx_px = cx;
    plan.info.camera.cy_px = cy;
  }
  try {
    plan.info.camera.Validate();
  } catch (const std::invalid_argument& error) {
    const fs::path source = config.camera_file.empty() ? config.input : Resolve(config.input, config.camera_file);
    throw InputError(source, std::string("invalid intrinsics: ") + error.what());
  }
}

std::string DescribeSource(const ImportConfig& config, const std::string& details) {
  std::error_code error;
  const fs::path input = fs::weakly_canonical(fs::absolute(config.input), error);
  return config.format + " import of " + input.string() + (details.empty() ? "" : " (" + details + ")");
}

}  // namespace internal
}  // namespace keyshape
