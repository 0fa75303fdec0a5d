#include "tools/report/Inspect.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/FrameLabels.hpp"
#include "datasets/Image.hpp"
#include "datasets/MarchingCubes.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Scan.hpp"
#include "datasets/ScanSummary.hpp"
#include "tools/report/Figures.hpp"
#include "train/Train.hpp"

namespace keyshape::report {
namespace fs = std::filesystem;

namespace {

constexpr int kTile = 256;

std::string Format(const char* format, auto... values) {
  char text[512];
  std::snprintf(text, sizeof text, format, values...);
  return text;
}

void WritePng(const fs::path& path, const cv::Mat& image, InspectResult& result) {
  report::WritePng(path, image);
  result.rendered.push_back(path);
}

/// Runs `read`; an error becomes one line of `problems`.
template <typename F>
bool Try(std::vector<std::string>& problems, F&& read) {
  try {
    read();
    return true;
  } catch (const std::exception& error) {
    problems.push_back(error.what());
    return false;
  }
}

// ----------------------------------------------------------------------------------------------------------- dataset

/// Three orthogonal projections of a [R, R, R] grid and a legend cell, 2 x 2 in a square tile. `partial`: 0 unknown,
/// 1 free, 2 occupied; otherwise 0/1 occupancy, shaded by the share of occupied cells along each ray.
cv::Mat ProjectionTile(const uint8_t* grid, int R, bool partial, const std::string& label) {
  const int half = kTile / 2;
  cv::Mat tile(kTile, kTile, CV_8UC3, cv::Scalar(255, 255, 255));
  const char* names[] = {"along x", "along y", "along z"};
  for (int axis = 0; axis < 3; ++axis) {
    cv::Mat view(R, R, CV_8UC3);
    for (int a = 0; a < R; ++a)
      for (int b = 0; b < R; ++b) {
        int occupied = 0, free = 0;
        for (int c = 0; c < R; ++c) {
          int i = 0, j = 0, k = 0;
          if (axis == 0) i = c, j = a, k = b;
          if (axis == 1) i = a, j = c, k = b;
          if (axis == 2) i = a, j = b, k = c;
          const uint8_t v = grid[(int64_t(i) * R + j) * R + k];
          occupied += partial ? v == 2 : v == 1;
          free += partial && v == 1;
        }
        cv::Vec3b color;
        if (partial) {
          color = occupied ? cv::Vec3b(220, 120, 30) : free ? cv::Vec3b(235, 235, 235) : cv::Vec3b(110, 110, 110);
        } else {
          const double share = std::min(1.0, 4.0 * occupied / R);
          const auto shade = [&](int lo) { return static_cast<uint8_t>(255 - share * (255 - lo)); };
          color = cv::Vec3b(shade(40), shade(110), shade(40));
        }
        view.at<cv::Vec3b>(a, b) = color;  // rows: the first remaining axis, columns: the second
      }
    cv::Mat scaled;
    cv::resize(view, scaled, {half - 4, half - 4}, 0, 0, cv::INTER_NEAREST);
    const cv::Rect cell((axis % 2) * half + 2, (axis / 2) * half + 2, half - 4, half - 4);
    scaled.copyTo(tile(cell));
    cv::putText(tile, names[axis], cell.tl() + cv::Point(3, 12), cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 200), 1,
                cv::LINE_AA);
  }
  const cv::Point legend(half + 8, half + 22);
  cv::putText(tile, label, legend, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  if (partial) {
    const std::pair<const char*, cv::Scalar> keys[] = {
        {"occupied", {220, 120, 30}}, {"free", {235, 235, 235}}, {"unknown", {110, 110, 110}}};
    for (int n = 0; n < 3; ++n) {
      const cv::Point at = legend + cv::Point(0, 22 + 20 * n);
      cv::rectangle(tile, {at.x, at.y - 10, 12, 12}, keys[n].second, cv::FILLED);
      cv::rectangle(tile, {at.x, at.y - 10, 12, 12}, cv::Scalar(150, 150, 150), 1);
      cv::putText(tile, keys[n].first, at + cv::Point(18, 0), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(40, 40, 40), 1,
                  cv::LINE_AA);
    }
  } else {
    cv::putText(tile, "darker: more", legend + cv::Point(0, 22), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(40, 40, 40), 1,
                cv::LINE_AA);
    cv::putText(tile, "cells along the ray", legend + cv::Point(0, 40), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  }
  return tile;
}

/// The complete occupancy's iso-surface with the keypoints, from the camera's side of the grid (grid frame: x right,
/// y down, z away from the camera).
cv::Mat SurfaceTile(const uint8_t* occupancy, const float* keypoints, const uint8_t* valid, int R, int K, float voxel) {
  const std::vector<float> grid(occupancy, occupancy + int64_t(R) * R * R);
  TriangleMesh mesh = MarchingCubesGrid(grid, {R, R, R}, voxel, 0.5f);
  // To a z-up frame for the renderer's "up": grid y down -> -z, grid z forward -> y.
  const auto up = [](const Eigen::Vector3f& p) { return Eigen::Vector3f(p.x(), p.z(), -p.y()); };
  for (auto& v : mesh.vertices) v = up(v);
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < K; ++k) {
    if (valid[k]) points.push_back(up(Eigen::Vector3f(keypoints[3 * k], keypoints[3 * k + 1], keypoints[3 * k + 2])).cast<double>());
  }
  const float extent = voxel * R;
  const Eigen::Vector3d centre(extent / 2, extent / 2, -extent / 2);
  const Eigen::Vector3d eye = centre + Eigen::Vector3d(0.4, -1.0, 0.6);
  return RenderScene({{{&mesh, cv::Scalar(170, 190, 170)}}, {}, points}, eye, centre, 0.45 * extent, kTile);
}

InspectResult InspectDataset(const fs::path& path, const InspectConfig& config, const ProgressCallback& progress) {
  InspectResult result;
  const DatasetInfo info = ReadDatasetInfo(path);
  const int R = info.resolution, K = static_cast<int>(info.keypoint_names.size());
  const int64_t cells = info.GridCount();
  struct SplitStats {
    std::set<std::string> instances;
    int files = 0, samples = 0;
  };
  std::map<std::string, SplitStats> splits;
  double fill = 0, seen = 0, unknown = 0;
  std::vector<double> keypoint_valid(K, 0);
  int read = 0, scans_found = 0;
  const fs::path scans = config.scans.empty() ? path.parent_path() / "scans" : config.scans;
  // Samples for the sheet: spread over the files.
  Sheet sheet;
  sheet.title = "dataset " + path.filename().string() + ": samples";
  sheet.columns = {"partial (input)", "occupancy (label)", "label surface, keypoints"};
  sheet.legend = info.keypoint_names;
  const int every = std::max<int>(1, static_cast<int>(info.files.size()) / std::max(1, config.render_items));
  for (size_t f = 0; f < info.files.size(); ++f) {
    const DatasetFile& file = info.files[f];
    SplitStats& split = splits[file.split];
    split.instances.insert(file.instance), ++split.files, split.samples += file.samples;
    SampleBlock block;
    if (Try(result.problems, [&] { block = ReadSampleFile(info, file); })) {
      // Cross-references: the scan folder, when it is at hand, holds the frames the samples came from.
      const fs::path scan = scans / file.scan;
      if (config.check && fs::exists(scan / "scan.json")) {
        ++scans_found;
        Try(result.problems, [&] {
          const int frames = ScanReader(scan).size();
          for (int s = 0; s < block.count; ++s) {
            if (block.frames[s] < 0 || block.frames[s] >= frames) {
              throw InputError(path / file.path, std::nullopt,
                               "sample " + std::to_string(s) + " names frame " + std::to_string(block.frames[s]) + " of " +
                                   scan.string() + ", which has " + std::to_string(frames));
            }
          }
        });
      }
      for (int s = 0; s < block.count; ++s) {
        int64_t occupied = 0, observed = 0, unseen = 0;
        for (int64_t c = 0; c < cells; ++c) {
          occupied += block.occupancy[s * cells + c];
          observed += block.partial[s * cells + c] == 2;
          unseen += block.partial[s * cells + c] == 0;
        }
        fill += static_cast<double>(occupied) / cells;
        seen += occupied ? static_cast<double>(observed) / occupied : 0;
        unknown += static_cast<double>(unseen) / cells;
        for (int k = 0; k < K; ++k) keypoint_valid[k] += block.keypoints_valid[s * K + k];
        ++read;
      }
      if (!config.render.empty() && static_cast<int>(f) % every == 0 && static_cast<int>(sheet.rows.size()) < config.render_items &&
          block.count > 0) {
        const int s = block.count / 2;
        sheet.rows.push_back({file.scan + "\n" + file.split + ", frame " + std::to_string(block.frames[s]),
                              {ProjectionTile(&block.partial[s * cells], R, true, "partial"),
                               ProjectionTile(&block.occupancy[s * cells], R, false, "occupancy"),
                               SurfaceTile(&block.occupancy[s * cells], &block.keypoints_grid[int64_t(s) * K * 3],
                                           &block.keypoints_valid[int64_t(s) * K], R, K, static_cast<float>(info.Voxel()))}});
      }
    }
    if (progress) progress(static_cast<int>(f + 1), static_cast<int>(info.files.size()));
  }
  const auto index = nlohmann::json::parse(ReadFileBytes(path / "dataset.json"), nullptr, false);
  const nlohmann::json stated = index.is_object() ? index.value("samples", nlohmann::json()) : nlohmann::json();
  if (index.is_object() && stated != info.samples) {
    result.problems.push_back((path / "dataset.json").string() + ": \"samples\" says " + stated.dump() +
                              ", its files hold " + std::to_string(info.samples));
  }
  if (config.check && fs::is_directory(path / "samples")) {
    std::set<std::string> known;
    for (const auto& f : info.files) known.insert(fs::path(f.path).lexically_normal().string());
    for (const auto& entry : fs::directory_iterator(path / "samples")) {
      const std::string relative = fs::relative(entry.path(), path).lexically_normal().string();
      if (entry.is_regular_file() && entry.path().extension() == ".npz" && !known.count(relative)) {
        result.problems.push_back(entry.path().string() + ": not listed in dataset.json (left by an interrupted run?)");
      }
    }
  }

  std::ostringstream s;
  s << "dataset " << path.string() << ": " << info.category << ", grid " << R << "^3 over " << info.extent_m * 1e3
    << " mm (" << Format("%.1f", info.Voxel() * 1e3) << " mm voxels), keypoints";
  for (const auto& k : info.keypoint_names) s << " " << k;
  s << "\n" << info.files.size() << " scans, " << info.samples << " samples (checksum " << info.Checksum() << ")\n";
  for (const char* name : {"train", "val", "test"}) {
    const SplitStats& split = splits[name];
    s << Format("  %-5s %4zu instances %6d samples\n", name, split.instances.size(), split.samples);
  }
  if (read > 0) {
    s << Format("occupancy fill %.2f %% of the grid; observed %.0f %% of the object's voxels; unknown %.0f %% of the grid\n",
                100 * fill / read, 100 * seen / read, 100 * unknown / read);
    s << "keypoints inside the grid:";
    for (int k = 0; k < K; ++k) s << Format(" %s %.0f %%", info.keypoint_names[k].c_str(), 100 * keypoint_valid[k] / read);
    s << "\n";
  }
  if (config.check) s << "scan folders found for " << scans_found << " of " << info.files.size() << " files in " << scans.string() << "\n";
  s << info.failed.size() << " failed scans" << (info.failed.empty() ? "" : ":") << "\n";
  for (const auto& [scan, why] : info.failed) s << "  " << scan << ": " << why << "\n";
  result.summary = s.str();
  if (!config.render.empty() && !sheet.rows.empty()) WritePng(config.render / "samples.png", sheet.Compose(), result);
  return result;
}

// -------------------------------------------------------------------------------------------------------------- scan

/// Camera centres from above (world x, y), reported and refined.
cv::Mat TrajectoryPlot(const std::vector<std::pair<std::string, std::vector<Eigen::Isometry3d>>>& trajectories) {
  const int W = 560, H = 460, margin = 40;
  cv::Mat plot(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  Eigen::AlignedBox2d box;
  for (const auto& [name, poses] : trajectories)
    for (const auto& T : poses) box.extend(T.translation().head<2>());
  if (box.isEmpty()) return plot;
  const double span = std::max(box.sizes().maxCoeff(), 1e-3) * 1.1;
  const Eigen::Vector2d centre = box.center();
  const double scale = (std::min(W, H) - 2 * margin) / span;
  const auto pixel = [&](const Eigen::Vector3d& p) {
    return cv::Point(static_cast<int>(W / 2 + scale * (p.x() - centre.x())), static_cast<int>(H / 2 - scale * (p.y() - centre.y())));
  };
  const cv::Scalar colors[] = {{160, 160, 160}, {30, 30, 220}};
  for (size_t t = 0; t < trajectories.size(); ++t) {
    const auto& poses = trajectories[t].second;
    for (size_t i = 1; i < poses.size(); ++i) cv::line(plot, pixel(poses[i - 1].translation()), pixel(poses[i].translation()), colors[t % 2], 2, cv::LINE_AA);
    for (const auto& T : poses) cv::circle(plot, pixel(T.translation()), 2, colors[t % 2], cv::FILLED, cv::LINE_AA);
    cv::line(plot, {margin, 20 + 18 * static_cast<int>(t)}, {margin + 20, 20 + 18 * static_cast<int>(t)}, colors[t % 2], 2);
    cv::putText(plot, trajectories[t].first, {margin + 26, 24 + 18 * static_cast<int>(t)}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  }
  const int bar_px = static_cast<int>(scale * 0.1);
  cv::line(plot, {W - margin - bar_px, H - 20}, {W - margin, H - 20}, cv::Scalar(40, 40, 40), 2);
  cv::putText(plot, "10 cm", {W - margin - bar_px, H - 26}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  cv::putText(plot, "camera centres from above (world x, y)", {margin, H - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  return plot;
}

InspectResult InspectScan(const fs::path& path, const InspectConfig& config, const ProgressCallback& progress) {
  InspectResult result;
  const ScanReader scan(path);
  const int frames = scan.size();
  std::ostringstream s;
  // Frames: all read under --check (each damaged one named); the summary streams them once otherwise.
  bool frames_ok = true;
  if (config.check) {
    for (int i = 0; i < frames; ++i) {
      frames_ok &= Try(result.problems, [&] { scan.ReadFrame(i); });
      if (progress) progress(i + 1, frames);
    }
  }
  if (frames_ok) {
    Try(result.problems, [&] { s << FormatSummaryText(SummarizeScan(scan, config.check ? ProgressCallback{} : progress)); });
  } else {
    s << "scan " << path.string() << ": " << frames << " frames, " << result.problems.size() << " damaged\n";
  }
  // The stages' outputs.
  const fs::path refined = path / "recon" / "poses_refined.txt";
  std::vector<Eigen::Isometry3d> refined_poses;
  if (fs::exists(refined)) {
    Try(result.problems, [&] {
      const auto poses = ReadTumTrajectory(refined);
      if (static_cast<int>(poses.size()) != frames) {
        throw InputError(refined, std::nullopt, std::to_string(poses.size()) + " poses for " + std::to_string(frames) + " frames");
      }
      for (const auto& p : poses) refined_poses.push_back(p.T_world_camera);
    });
    double moved = 0;
    for (size_t i = 0; i < refined_poses.size(); ++i) moved += (refined_poses[i].translation() - scan.poses()[i].translation()).norm();
    s << "recon: refined poses, mean change " << Format("%.1f", refined_poses.empty() ? 0.0 : 1e3 * moved / refined_poses.size())
      << " mm from the reported ones\n";
  } else {
    s << "recon: not reconstructed (keyshape reconstruct)\n";
  }
  const fs::path label = path / "label";
  int masks = 0;
  std::vector<FrameLabel> label_frames;
  if (fs::exists(label / "object.ply")) {
    for (int i = 0; i < frames; ++i) {
      const fs::path mask = label / "masks" / Format("%06d.png", i);
      if (!fs::exists(mask)) continue;
      ++masks;
      if (config.check) {
        Try(result.problems, [&] {
          const cv::Mat m = ReadMaskImage(mask, i);
          if (m.cols != scan.info().camera.width || m.rows != scan.info().camera.height) {
            throw InputError(mask, i, "mask size " + SizeText(m.size()) + " differs from the camera's");
          }
        });
      }
    }
    Try(result.problems, [&] { label_frames = ReadFrameLabels(label / "frames.json"); });
    if (config.check) Try(result.problems, [&] { ReadMesh(label / "object.ply"); });
    s << "label: object mesh, " << masks << " masks of " << frames << " frames\n";
  } else {
    s << "label: not labelled (keyshape label)\n";
  }
  if (config.check && fs::exists(path / "recon" / "scene.ply")) Try(result.problems, [&] { ReadMesh(path / "recon" / "scene.ply"); });
  result.summary = s.str();

  if (config.render.empty()) return result;
  // Frames: colour with the label's mask and keypoints; depth.
  Sheet sheet;
  sheet.title = "scan " + path.filename().string() + ": frames";
  sheet.columns = {"colour, label mask, keypoints", "depth"};
  const int shown = std::min(frames, config.render_items);
  for (int n = 0; n < shown; ++n) {
    const int i = shown > 1 ? n * (frames - 1) / (shown - 1) : 0;
    RgbdFrame frame;
    if (!Try(result.problems, [&] { frame = scan.ReadFrame(i); })) continue;
    cv::Mat mask;
    const fs::path mask_path = label / "masks" / Format("%06d.png", i);
    if (fs::exists(mask_path)) Try(result.problems, [&] { mask = ReadMaskImage(mask_path, i); });
    std::vector<Eigen::Vector3d> keypoints;
    for (const FrameLabel& f : label_frames) {
      if (f.index != i) continue;
      for (const KeypointView& k : f.keypoints) keypoints.push_back(k.camera);
    }
    sheet.rows.push_back({"frame " + std::to_string(i),
                          {FrameTile(frame.color_bgr, mask, scan.info().camera, keypoints, kTile), DepthTile(frame.depth_m, kTile)}});
  }
  if (!sheet.rows.empty()) WritePng(config.render / "frames.png", sheet.Compose(), result);
  // Meshes from two sides, and the trajectory.
  Sheet meshes;
  meshes.title = "scan " + path.filename().string() + ": meshes";
  meshes.columns = {"front", "back"};
  Eigen::AlignedBox3f object_box;
  if (fs::exists(label / "object.ply")) Try(result.problems, [&] { object_box = ReadMesh(label / "object.ply").Bounds(); });
  for (const auto& [name, file] : {std::pair<std::string, fs::path>{"fused scene", path / "recon" / "scene.ply"},
                                   {"object (label)", label / "object.ply"}}) {
    if (!fs::exists(file)) continue;
    TriangleMesh mesh;
    if (!Try(result.problems, [&] { mesh = ReadMesh(file); }) || mesh.triangles.empty()) continue;
    // The fused scene framed on the object (when labelled): the whole room would leave it a dot.
    const Eigen::AlignedBox3f box = object_box.isEmpty() ? mesh.Bounds() : object_box;
    const Eigen::Vector3d centre = box.center().cast<double>();
    const double radius = (object_box.isEmpty() || name != "fused scene" ? 0.5 : 1.5) * box.diagonal().norm();
    const Eigen::Vector3d eye = scan.poses().empty() ? Eigen::Vector3d(centre + Eigen::Vector3d(1, -1, 1)) : Eigen::Vector3d(scan.poses()[0].translation());
    const Eigen::Vector3d back = 2 * centre - eye + Eigen::Vector3d(0, 0, 2 * (eye.z() - centre.z()));
    meshes.rows.push_back({name, {RenderScene({{{&mesh, cv::Scalar(200, 200, 200)}}, {}, {}}, eye, centre, radius, kTile * 3 / 2),
                                  RenderScene({{{&mesh, cv::Scalar(200, 200, 200)}}, {}, {}}, back, centre, radius, kTile * 3 / 2)}});
  }
  if (!meshes.rows.empty()) WritePng(config.render / "meshes.png", meshes.Compose(), result);
  std::vector<std::pair<std::string, std::vector<Eigen::Isometry3d>>> trajectories = {{"reported (poses.txt)", scan.poses()}};
  if (!refined_poses.empty()) trajectories.push_back({"refined (recon/poses_refined.txt)", refined_poses});
  WritePng(config.render / "trajectory.png", TrajectoryPlot(trajectories), result);
  return result;
}

// --------------------------------------------------------------------------------------------------------------- run

InspectResult InspectRun(const fs::path& path, const InspectConfig& config) {
  InspectResult result;
  std::ostringstream s;
  const auto run = nlohmann::json::parse(ReadFileBytes(path / "run.json"), nullptr, false);
  if (!run.is_object()) throw InputError(path / "run.json", std::nullopt, "not JSON");
  const auto text = [&](const char* key) {
    const nlohmann::json v = run.value(key, nlohmann::json("?"));
    return v.is_string() ? v.get<std::string>() : v.dump();
  };
  if (run.contains("categories") && run["categories"].is_array()) {  // train --joint: one network, several categories
    s << "run " << path.string() << ": one network for " << run["categories"].size()
      << " categories (val figures: their means)\n";
    for (const nlohmann::json& entry : run["categories"]) {
      if (!entry.is_object()) continue;
      s << "  " << entry.value("category", std::string("?")) << ", dataset " << entry.value("dataset", std::string("?"))
        << "\n";
    }
  } else {
    s << "run " << path.string() << ": " << text("category") << ", dataset " << text("dataset") << "\n";
  }
  std::vector<train::EpochMetrics> epochs;
  const fs::path csv = path / "metrics.csv";
  if (fs::exists(csv)) {
    std::istringstream lines(ReadFileBytes(csv));
    std::string line;
    std::getline(lines, line);
    if (line != train::EpochMetrics::CsvHeader()) result.problems.push_back(csv.string() + ": unexpected header");
    for (int row = 2; std::getline(lines, line); ++row) {
      if (line.empty()) continue;
      Try(result.problems, [&] {
        try {
          epochs.push_back(train::EpochMetrics::ParseCsvRow(line));
        } catch (const std::invalid_argument& error) {
          throw InputError(csv, std::nullopt, "line " + std::to_string(row) + ": " + error.what());
        }
      });
    }
  }
  s << epochs.size() << " epochs\n";
  if (!epochs.empty()) s << "epoch  train loss  val loss  val IoU  visible IoU  F@5mm  keypoints mm\n";
  for (const auto& e : epochs) {
    s << Format("%5d  %10.4f  %8.4f  %7.3f  %11.3f  %5.3f  %12.1f\n", e.epoch, e.train_loss, e.val_loss, e.val_iou,
                e.val_visible_iou, e.val_fscore, e.val_keypoint_mm);
  }
  s << (fs::exists(path / "best" / "model.pt") ? "best model: best/model.pt\n" : "no best model yet\n");
  result.summary = s.str();
  if (!config.render.empty() && !epochs.empty()) WritePng(config.render / "training.png", PlotTrainingCurves(epochs), result);
  return result;
}

}  // namespace

InspectKind KindOf(const fs::path& path) {
  if (fs::exists(path / "dataset.json")) return InspectKind::kDataset;
  if (fs::exists(path / "scan.json")) return InspectKind::kScan;
  if (fs::exists(path / "run.json")) return InspectKind::kRun;
  throw InputError(path, std::nullopt, "not a dataset, scan or run folder (no dataset.json, scan.json or run.json)");
}

InspectResult Inspect(const fs::path& path, const InspectConfig& config, const ProgressCallback& progress) {
  const InspectKind kind = KindOf(path);
  if (!config.render.empty()) fs::create_directories(config.render);
  switch (kind) {
    case InspectKind::kDataset: return InspectDataset(path, config, progress);
    case InspectKind::kScan: return InspectScan(path, config, progress);
    case InspectKind::kRun: return InspectRun(path, config);
  }
  return {};
}

}  // namespace keyshape::report
