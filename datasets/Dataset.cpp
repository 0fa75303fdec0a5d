#include "datasets/Dataset.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Category.hpp"
#include "datasets/Error.hpp"
#include "datasets/Json.hpp"
#include "datasets/Npz.hpp"

namespace keyshape {

namespace fs = std::filesystem;

std::vector<DatasetFile> DatasetInfo::Split(const std::string& name) const {
  std::vector<DatasetFile> out;
  for (const auto& f : files) {
    if (f.split == name) out.push_back(f);
  }
  return out;
}

int DatasetInfo::SplitSamples(const std::string& name) const {
  int n = 0;
  for (const auto& f : files) n += f.split == name ? f.samples : 0;
  return n;
}

std::string DatasetInfo::Checksum() const {
  std::string all;
  for (const auto& f : files) all += f.path + " " + f.crc32 + "\n";
  return Crc32Hex(all);
}

std::string DatasetVersionProblem(int version) {
  if (version == kDatasetVersion) return "";
  if (version == 1 || version == 2) {
    return "dataset version " + std::to_string(version) + " predates " +
           (version == 1 ? "the distance target (a distance array in each sample file)"
                         : "the point decoder's training points (points and point_distance arrays)") +
           ": build it again into a new folder, `keyshape dataset build --scans SCANS --out NEW_DS`, or run `keyshape "
           "voxelize SCAN --dataset NEW_DS` on each scan after `keyshape label SCAN`, which keeps their reconstruction";
  }
  return "unsupported dataset version " + std::to_string(version) + " (this keyshape reads version " +
         std::to_string(kDatasetVersion) + ")";
}

DatasetInfo ReadDatasetInfo(const fs::path& dataset) {
  const fs::path index = dataset / "dataset.json";
  if (!fs::exists(index)) throw InputError(index, std::nullopt, "missing: not a dataset folder");
  const nlohmann::json json = nlohmann::json::parse(ReadFileBytes(index), nullptr, false);
  if (!json.is_object() || json.value("format", nlohmann::json()) != kDatasetFormat) {
    throw InputError(index, std::nullopt, "not a keyshape dataset.json");
  }
  DatasetInfo info;
  info.root = dataset;
  try {
    if (const std::string problem = DatasetVersionProblem(JsonInt(json.at("version"))); !problem.empty()) {
      throw InputError(index, std::nullopt, problem);
    }
    const auto& grid = json.at("grid");
    info.resolution = JsonInt(grid.at("resolution"));
    info.extent_m = grid.at("extent_m").get<double>();
    info.front_margin = grid.at("front_margin").get<double>();
    info.distance_band_m = grid.at("distance_band_m").get<double>();
    info.distance_truncation_m = grid.at("distance_truncation_m").get<double>();
    info.point_samples = JsonInt(grid.at("point_samples"));
    info.category = json.value("category", "");
    info.keypoint_names = json.value("keypoint_names", std::vector<std::string>{});
    info.keypoint_mirror = KeypointMirror(info.keypoint_names);
    if (json.contains("keypoint_mirror")) {
      info.keypoint_mirror.clear();
      for (const auto& m : json.at("keypoint_mirror")) info.keypoint_mirror.push_back(JsonInt(m));
    }
    for (const auto& entry : json.at("files")) {
      info.files.push_back({entry.at("path").get<std::string>(), entry.at("scan").get<std::string>(),
                            entry.at("instance").get<std::string>(), entry.at("split").get<std::string>(),
                            entry.at("crc32").get<std::string>(), JsonInt(entry.at("samples"))});
    }
    for (const auto& entry : json.at("failed")) {
      info.failed.emplace_back(entry.at("scan").get<std::string>(), entry.value("reason", ""));
    }
  } catch (const nlohmann::json::exception& error) {
    throw InputError(index, std::nullopt, std::string("malformed: ") + error.what());
  }
  if (const std::string problem = KeypointMirrorProblem(info.keypoint_mirror, info.keypoint_names.size());
      !problem.empty()) {
    throw InputError(index, std::nullopt, problem);
  }
  if (info.resolution < 2 || info.resolution > 512 || !(info.extent_m > 0)) {
    throw InputError(index, std::nullopt, "bad grid: resolution " + std::to_string(info.resolution));
  }
  if (!(info.distance_band_m >= 0) || !(info.distance_truncation_m > info.distance_band_m) ||
      !std::isfinite(info.distance_truncation_m)) {
    throw InputError(index, std::nullopt, "bad grid: the distance target's band " + std::to_string(info.distance_band_m) +
                                              " m and truncation " + std::to_string(info.distance_truncation_m) +
                                              " m (the truncation must exceed the band)");
  }
  if (info.point_samples < 1 || info.point_samples > 1 << 20) {
    throw InputError(index, std::nullopt, "bad grid: point_samples " + std::to_string(info.point_samples));
  }
  for (const auto& f : info.files) {
    if (f.samples < 0 || (f.split != "train" && f.split != "val" && f.split != "test")) {
      throw InputError(index, std::nullopt, "bad entry for " + f.path);
    }
    const fs::path path(f.path);
    if (path.empty() || path.is_absolute() || std::find(path.begin(), path.end(), "..") != path.end()) {
      throw InputError(index, std::nullopt, "the sample file " + f.path + " lies outside the dataset folder");
    }
    info.samples += f.samples;
  }
  return info;
}

namespace {

/// The array `name` of `arrays` as `T`, with the expected dtype and shape.
template <typename T>
std::vector<T> Take(const fs::path& path, std::map<std::string, NpyArray>& arrays, const std::string& name,
                    const std::string& dtype, const std::vector<int64_t>& shape) {
  const auto found = arrays.find(name);
  if (found == arrays.end()) throw InputError(path, std::nullopt, "no array " + name);
  const NpyArray& a = found->second;
  auto text = [](const std::vector<int64_t>& s) {
    std::string out = "[";
    for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
    return out + "]";
  };
  if (a.dtype != dtype || a.shape != shape) {
    throw InputError(path, std::nullopt,
                     name + " is " + a.dtype + " " + text(a.shape) + ", expected " + dtype + " " + text(shape));
  }
  std::vector<T> out(a.bytes.size() / sizeof(T));
  std::memcpy(out.data(), a.bytes.data(), out.size() * sizeof(T));
  return out;
}

/// The float16 array `name` of `arrays` as float, with the expected shape.
std::vector<float> TakeFloat16(const fs::path& path, std::map<std::string, NpyArray>& arrays, const std::string& name,
                               const std::vector<int64_t>& shape) {
  const auto found = arrays.find(name);
  if (found == arrays.end()) throw InputError(path, std::nullopt, "no array " + name);
  if (found->second.dtype != "<f2" || found->second.shape != shape) {
    throw InputError(path, std::nullopt, name + " is not float16 of the shape the dataset gives (" +
                                             std::to_string(shape.size()) + " axes, the first " +
                                             std::to_string(shape[0]) + ")");
  }
  return found->second.Float16Values();
}

}  // namespace

SampleBlock ReadSampleFile(const DatasetInfo& info, const DatasetFile& file) {
  const fs::path path = info.root / file.path;
  if (!fs::exists(path)) throw InputError(path, std::nullopt, "missing (listed in dataset.json)");
  if (Crc32Hex(ReadFileBytes(path)) != file.crc32) {
    throw InputError(path, std::nullopt, "checksum differs from dataset.json: damaged file");
  }
  auto arrays = ReadNpz(path);
  const int64_t n = file.samples, R = info.resolution, K = static_cast<int64_t>(info.keypoint_names.size());
  SampleBlock block;
  block.count = file.samples;
  block.partial = Take<uint8_t>(path, arrays, "partial", "|u1", {n, R, R, R});
  block.occupancy = Take<uint8_t>(path, arrays, "occupancy", "|u1", {n, R, R, R});
  const int64_t P = info.point_samples;
  const float limit = static_cast<float>(info.distance_truncation_m) * 1.001f;
  block.distance = TakeFloat16(path, arrays, "distance", {n, R, R, R});
  block.point_distance = TakeFloat16(path, arrays, "point_distance", {n, P});
  for (const auto* distances : {&block.distance, &block.point_distance}) {
    for (const float d : *distances) {
      if (!(std::abs(d) <= limit)) throw InputError(path, std::nullopt, "a distance lies beyond the truncation");
    }
  }
  block.points = TakeFloat16(path, arrays, "points", {n, P, 3});
  // A point on the grid's far face may round up by float16's half step (0.32 m: 0.3201).
  const float edge = static_cast<float>(info.extent_m) * (1.f + 1.f / 1024);
  for (const float x : block.points) {
    if (!(x >= 0 && x <= edge)) {
      throw InputError(path, std::nullopt, "points holds a coordinate outside the grid");
    }
  }
  block.T_camera_grid = Take<float>(path, arrays, "T_camera_grid", "<f4", {n, 4, 4});
  block.keypoints_grid = Take<float>(path, arrays, "keypoints_grid", "<f4", {n, K, 3});
  block.keypoints_valid = Take<uint8_t>(path, arrays, "keypoints_valid", "|u1", {n, K});
  block.frames = Take<int32_t>(path, arrays, "frame", "<i4", {n});
  for (const uint8_t v : block.partial) {
    if (v > 2) throw InputError(path, std::nullopt, "partial holds a value other than 0, 1, 2");
  }
  for (const uint8_t v : block.occupancy) {
    if (v > 1) throw InputError(path, std::nullopt, "occupancy holds a value other than 0, 1");
  }
  for (const uint8_t v : block.keypoints_valid) {
    if (v > 1) throw InputError(path, std::nullopt, "keypoints_valid holds a value other than 0, 1");
  }
  for (int64_t i = 0; i < n; ++i) {
    if (block.frames[i] < 0) throw InputError(path, std::nullopt, "a negative frame number (sample " + std::to_string(i) + ")");
    const Eigen::Matrix4f T = block.CameraFromGrid(i);
    const Eigen::Matrix3f rotation = T.topLeftCorner<3, 3>();
    if (!T.allFinite() || (rotation * rotation.transpose() - Eigen::Matrix3f::Identity()).norm() > 1e-3f ||
        (T.row(3) - Eigen::RowVector4f(0, 0, 0, 1)).norm() > 1e-6f) {
      throw InputError(path, std::nullopt, "T_camera_grid is not a rigid motion (sample " + std::to_string(i) + ")");
    }
  }
  for (size_t i = 0; i < block.keypoints_grid.size(); ++i) {
    if (block.keypoints_valid[i / 3] && !std::isfinite(block.keypoints_grid[i])) {
      throw InputError(path, std::nullopt, "a valid keypoint is not finite (sample " + std::to_string(i / 3 / K) + ")");
    }
  }
  return block;
}

}  // namespace keyshape
