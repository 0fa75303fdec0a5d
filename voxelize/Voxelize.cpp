#include "voxelize/Voxelize.hpp"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/FrameLabels.hpp"
#include "datasets/Image.hpp"
#include "datasets/Mesh.hpp"
#include "datasets/Npz.hpp"
#include "datasets/Parallel.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Rasterizer.hpp"
#include "datasets/Scan.hpp"
#include "datasets/Text.hpp"
#include "voxelize/Occupancy.hpp"

namespace keyshape::voxelize {
namespace fs = std::filesystem;
namespace {

struct Frame {
  std::vector<uint8_t> partial, occupancy;
  Eigen::Isometry3d T_camera_grid;
  std::vector<float> keypoints;
  std::vector<uint8_t> valid;
  bool used = false;
};

Frame VoxelizeFrame(const ScanReader& scan, int index, const TriangleMesh& object_world,
                    const Eigen::Isometry3d& T_world_camera, const FrameLabel& label, const VoxelizeConfig& config) {
  Frame out;
  const fs::path mask_path = scan.path() / "label" / "masks" / MaskFileName(index);
  if (!fs::exists(mask_path)) throw InputError(mask_path, index, "mask missing: rerun `keyshape label`");
  cv::Mat mask = ReadMaskImage(mask_path, index);
  const cv::Mat depth = scan.ReadDepth(index);
  if (mask.size() != depth.size()) throw InputError(mask_path, index, "mask and depth sizes differ");
  // A mask pixel is the object's surface only where the reading agrees with the object's mesh there: where the mesh
  // is a little wider than the object, the mask reaches pixels that saw the background behind it.
  const CameraIntrinsics& camera = scan.info().camera;
  const CroppedView rendered = RenderCropped(object_world, camera.Undistorted(), T_world_camera);
  for (int v = 0; v < mask.rows; ++v) {
    for (int u = 0; u < mask.cols; ++u) {
      if (!mask.at<uint8_t>(v, u) || !(depth.at<float>(v, u) > 0)) continue;
      const cv::Point at(u - rendered.roi.x, v - rendered.roi.y);
      const float surface = rendered.roi.contains(cv::Point(u, v)) && !camera.HasDistortion()
                                ? rendered.view.depth_m.at<float>(at) : depth.at<float>(v, u);
      if (!(surface > 0) || depth.at<float>(v, u) > surface + config.surface_tolerance_m) mask.at<uint8_t>(v, u) = 0;
    }
  }
  std::vector<Eigen::Vector3f> visible;
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const float d = depth.at<float>(v, u);
      if (mask.at<uint8_t>(v, u) && d > 0) visible.push_back(scan.info().camera.Unproject({u, v}, d).cast<float>());
    }
  }
  if (static_cast<int>(visible.size()) < config.min_visible_px) return out;
  const GridSpec& spec = config.grid;
  out.T_camera_grid = ViewerGrid(visible, spec);
  out.partial = PartialObservation(depth, mask, scan.info().camera, out.T_camera_grid, spec, config.partial);
  TriangleMesh object_grid = object_world;
  object_grid.Transform((out.T_camera_grid.inverse() * T_world_camera.inverse()).cast<float>());
  out.occupancy = SolidOccupancy(object_grid, spec);
  const Eigen::Isometry3d T_grid_camera = out.T_camera_grid.inverse();
  for (const KeypointView& keypoint : label.keypoints) {
    const Eigen::Vector3d p = T_grid_camera * keypoint.camera;
    for (int axis = 0; axis < 3; ++axis) out.keypoints.push_back(static_cast<float>(p[axis]));
    out.valid.push_back((p.array() >= 0).all() && (p.array() < spec.extent_m).all());
  }
  out.used = true;
  return out;
}

nlohmann::json GridJson(const GridSpec& grid) {
  return {{"resolution", grid.resolution}, {"extent_m", grid.extent_m}, {"front_margin", grid.front_margin},
          {"encoding", "partial: 0 unknown, 1 free, 2 occupied; occupancy: 0 empty, 1 occupied"},
          {"axes", "camera axes (x right, y down, z forward); arrays [i, j, k] along x, y, z from the grid's corner"}};
}

}  // namespace

void VoxelizeConfig::Validate() const {
  grid.Validate();
  partial.Validate();
  KS_THROW_UNLESS(min_visible_px >= 1 && threads >= 0 && surface_tolerance_m > 0, min_visible_px, threads,
                  surface_tolerance_m);
}

ScanSamples VoxelizeScan(const fs::path& scan_path, const VoxelizeConfig& config, const ProgressCallback& progress) {
  config.Validate();
  const ScanReader scan(scan_path);
  const fs::path label = scan_path / "label";
  if (!fs::exists(label / "frames.json")) {
    throw InputError(label / "frames.json", std::nullopt, "missing: run `keyshape label` on the scan first");
  }
  const std::vector<FrameLabel> labels = ReadFrameLabels(label / "frames.json");
  const auto poses = ReadTumTrajectory(scan_path / "recon" / "poses_refined.txt");
  if (static_cast<int>(labels.size()) != scan.size() || static_cast<int>(poses.size()) != scan.size()) {
    throw InputError(label / "frames.json", std::nullopt,
                     "labels " + std::to_string(labels.size()) + " and refined poses " + std::to_string(poses.size()) +
                         " for a scan of " + std::to_string(scan.size()) + " frames: rerun reconstruct and label");
  }
  const TriangleMesh object = ReadMesh(label / "object.ply");
  std::vector<Frame> frames(scan.size());
  ParallelForEach(
      scan.size(), ThreadCount(config.threads),
      [&](int i) { frames[i] = VoxelizeFrame(scan, i, object, poses[i].T_world_camera, labels[i], config); }, progress);

  ScanSamples samples;
  samples.scan = scan_path.filename().string();
  if (samples.scan.empty()) samples.scan = scan_path.parent_path().filename().string();
  samples.category = scan.info().category;
  if (!labels.empty()) {
    for (const auto& k : labels.front().keypoints) samples.keypoint_names.push_back(k.name);
  }
  for (int i = 0; i < scan.size(); ++i) {
    Frame& f = frames[i];
    if (!f.used) continue;
    samples.frames.push_back(i);
    samples.partial.insert(samples.partial.end(), f.partial.begin(), f.partial.end());
    samples.occupancy.insert(samples.occupancy.end(), f.occupancy.begin(), f.occupancy.end());
    const Eigen::Matrix4f T = f.T_camera_grid.matrix().cast<float>();
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) samples.T_camera_grid.push_back(T(r, c));
    }
    samples.keypoints_grid.insert(samples.keypoints_grid.end(), f.keypoints.begin(), f.keypoints.end());
    samples.keypoints_valid.insert(samples.keypoints_valid.end(), f.valid.begin(), f.valid.end());
    f = Frame{};
  }
  return samples;
}

std::string EncodeSamples(const ScanSamples& s, const GridSpec& grid) {
  const int64_t n = s.Count(), r = grid.resolution, k = static_cast<int64_t>(s.keypoint_names.size());
  const std::vector<int32_t> frames(s.frames.begin(), s.frames.end());
  return EncodeNpz({{"partial", NpyArray::Uint8({n, r, r, r}, s.partial.data())},
                    {"occupancy", NpyArray::Uint8({n, r, r, r}, s.occupancy.data())},
                    {"T_camera_grid", NpyArray::Float32({n, 4, 4}, s.T_camera_grid.data())},
                    {"keypoints_grid", NpyArray::Float32({n, k, 3}, s.keypoints_grid.data())},
                    {"keypoints_valid", NpyArray::Uint8({n, k}, s.keypoints_valid.data())},
                    {"frame", NpyArray::Int32({n}, frames.data())}});
}

std::string SplitOf(const std::string& instance) {
  Fingerprint hash;
  hash.Add(instance);
  const double u = static_cast<double>(std::stoull(hash.Hex(), nullptr, 16) % 1000) / 1000.0;
  return u < 0.8 ? "train" : u < 0.9 ? "val" : "test";
}

namespace {

/// dataset.json as it is, or a new one for `grid` (and the scan's category and keypoints, when given).
nlohmann::json OpenIndex(const fs::path& dataset, const GridSpec& grid) {
  const fs::path index = dataset / "dataset.json";
  if (!fs::exists(index)) {
    return {{"format", kDatasetFormat}, {"version", kDatasetVersion}, {"grid", GridJson(grid)},
            {"files", nlohmann::json::array()}, {"failed", nlohmann::json::array()}};
  }
  nlohmann::json json = nlohmann::json::parse(ReadFileBytes(index), nullptr, false);
  if (!json.is_object() || json.value("format", "") != kDatasetFormat) {
    throw InputError(index, std::nullopt, "not a keyshape dataset.json");
  }
  if (json.value("version", 0) != kDatasetVersion) {
    throw InputError(index, std::nullopt, "unsupported dataset version " + std::to_string(json.value("version", 0)));
  }
  const auto& g = json["grid"];
  if (!g.is_object() || g.value("resolution", 0) != grid.resolution || g.value("extent_m", 0.0) != grid.extent_m ||
      g.value("front_margin", 0.0) != grid.front_margin) {
    throw InputError(index, std::nullopt, "the dataset's grid is " + g.dump() + ": use the same grid");
  }
  if (!json.contains("files") || !json["files"].is_array() || !json.contains("failed") || !json["failed"].is_array()) {
    throw InputError(index, std::nullopt, "no files or failed list");
  }
  return json;
}

/// Drops `scan`'s entries from files and failed.
void Forget(nlohmann::json& json, const std::string& scan) {
  for (const char* list : {"files", "failed"}) {
    nlohmann::json kept = nlohmann::json::array();
    for (const auto& entry : json[list]) {
      if (entry.value("scan", "") != scan) kept.push_back(entry);
    }
    json[list] = kept;
  }
}

/// Sorts the lists by scan, recomputes splits and the sample count, and writes dataset.json atomically.
void WriteIndex(const fs::path& dataset, nlohmann::json json) {
  for (const char* list : {"files", "failed"}) {
    std::sort(json[list].begin(), json[list].end(), [](const auto& a, const auto& b) { return a["scan"] < b["scan"]; });
  }
  nlohmann::json splits = {{"train", nlohmann::json::array()}, {"val", nlohmann::json::array()}, {"test", nlohmann::json::array()}};
  int total = 0;
  for (const auto& entry : json["files"]) {
    auto& split = splits[entry["split"].get<std::string>()];
    if (std::find(split.begin(), split.end(), entry["instance"]) == split.end()) split.push_back(entry["instance"]);
    total += entry["samples"].get<int>();
  }
  json["splits"] = splits;
  json["samples"] = total;
  fs::create_directories(dataset);
  WriteFileAtomic(dataset / "dataset.json", json.dump(2) + "\n");
}

}  // namespace

void AddToDataset(const fs::path& dataset, const ScanSamples& samples, const GridSpec& grid) {
  nlohmann::json json = OpenIndex(dataset, grid);
  const fs::path index = dataset / "dataset.json";
  if (!json.contains("category")) {
    json["category"] = samples.category;
    json["keypoint_names"] = samples.keypoint_names;
  }
  if (json.value("category", "") != samples.category) {
    throw InputError(index, std::nullopt, "the dataset holds category " + json.value("category", std::string()) +
                                              ", scan " + samples.scan + " " + samples.category);
  }
  if (json["keypoint_names"].get<std::vector<std::string>>() != samples.keypoint_names) {
    throw InputError(index, std::nullopt, "scan " + samples.scan + "'s keypoints differ from the dataset's");
  }
  fs::create_directories(dataset / "samples");
  const std::string file = "samples/" + samples.scan + ".npz", bytes = EncodeSamples(samples, grid);
  WriteFileAtomic(dataset / file, bytes);
  Forget(json, samples.scan);
  json["files"].push_back({{"path", file}, {"scan", samples.scan}, {"instance", samples.scan},
                           {"split", SplitOf(samples.scan)}, {"samples", samples.Count()}, {"crc32", Crc32Hex(bytes)}});
  WriteIndex(dataset, json);
}

void RecordFailure(const fs::path& dataset, const std::string& scan, const std::string& reason, const GridSpec& grid) {
  nlohmann::json json = OpenIndex(dataset, grid);
  Forget(json, scan);
  std::error_code error;
  fs::remove(dataset / "samples" / (scan + ".npz"), error);
  json["failed"].push_back({{"scan", scan}, {"reason", reason}});
  WriteIndex(dataset, json);
}

int AppendToDataset(const fs::path& dataset, const fs::path& scan, const VoxelizeConfig& config,
                    const ProgressCallback& progress) {
  const ScanSamples samples = VoxelizeScan(scan, config, progress);
  AddToDataset(dataset, samples, config.grid);
  return samples.Count();
}

void MergeDatasets(const std::vector<fs::path>& datasets, const fs::path& out) {
  KS_THROW_UNLESS(!datasets.empty(), "no datasets to merge");
  nlohmann::json merged;
  for (const fs::path& dataset : datasets) {
    const fs::path index = dataset / "dataset.json";
    if (!fs::exists(index)) throw InputError(index, std::nullopt, "missing: not a dataset folder");
    const nlohmann::json raw = nlohmann::json::parse(ReadFileBytes(index), nullptr, false);
    if (!raw.is_object() || !raw.contains("grid")) throw InputError(index, std::nullopt, "not a keyshape dataset.json");
    const GridSpec grid{raw["grid"].value("resolution", 0), raw["grid"].value("extent_m", 0.0),
                        raw["grid"].value("front_margin", 0.0)};
    const nlohmann::json json = OpenIndex(dataset, grid);
    if (merged.is_null()) {
      merged = json;
      merged["files"] = nlohmann::json::array();
      merged["failed"] = nlohmann::json::array();
    } else if (merged["grid"] != json["grid"] || merged.value("category", "") != json.value("category", "") ||
               merged.value("keypoint_names", nlohmann::json()) != json.value("keypoint_names", nlohmann::json())) {
      throw InputError(index, std::nullopt, "grid, category or keypoints differ from " + datasets.front().string() + "'s");
    }
    for (const auto& entry : json["failed"]) Forget(merged, entry["scan"]), merged["failed"].push_back(entry);
    for (const auto& entry : json["files"]) {
      const std::string file = entry["path"];
      const std::string bytes = ReadFileBytes(dataset / file);
      if (Crc32Hex(bytes) != entry.value("crc32", "")) {
        throw InputError(dataset / file, std::nullopt, "checksum differs from dataset.json: damaged file");
      }
      fs::create_directories(out / "samples");
      WriteFileAtomic(out / file, bytes);
      Forget(merged, entry["scan"]);
      merged["files"].push_back(entry);
    }
  }
  WriteIndex(out, merged);
}

}  // namespace keyshape::voxelize
