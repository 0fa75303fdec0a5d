// dataset.json's writers: adding a scan's sample file, recording a failed scan, merging shards. The index is read,
// changed and written here alone (reading it for training and evaluation: Dataset.cpp).
#include <algorithm>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Category.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/Json.hpp"
#include "datasets/Npz.hpp"
#include "datasets/Text.hpp"

namespace keyshape {
namespace fs = std::filesystem;
namespace {

nlohmann::json GridJson(const DatasetGrid& grid) {
  return {{"resolution", grid.resolution}, {"extent_m", grid.extent_m}, {"front_margin", grid.front_margin},
          {"distance_band_m", grid.distance_band_m}, {"distance_truncation_m", grid.distance_truncation_m},
          {"point_samples", grid.point_samples},
          {"encoding", "partial: 0 unknown, 1 free, 2 occupied; occupancy: 0 empty, 1 occupied; distance: metres, "
                       "max(signed distance (positive inside), distance_band_m - unsigned distance), clamped to "
                       "+-distance_truncation_m; points: metres in the grid frame; point_distance: distance at them"},
          {"axes", "camera axes (x right, y down, z forward); arrays [i, j, k] along x, y, z from the grid's corner"}};
}

/// dataset.json as it is, or a new one for `grid` (and the scan's category and keypoints, when given).
nlohmann::json OpenIndex(const fs::path& dataset, const DatasetGrid& grid) {
  const fs::path index = dataset / "dataset.json";
  if (!fs::exists(index)) {
    return {{"format", kDatasetFormat}, {"version", kDatasetVersion}, {"grid", GridJson(grid)},
            {"files", nlohmann::json::array()}, {"failed", nlohmann::json::array()}};
  }
  // ReadDatasetInfo checks every field this file's edits read, so what follows cannot meet a wrong type.
  const DatasetInfo info = ReadDatasetInfo(dataset);
  nlohmann::json json = nlohmann::json::parse(ReadFileBytes(index));
  if (info.resolution != grid.resolution || info.extent_m != grid.extent_m || info.front_margin != grid.front_margin ||
      info.point_samples != grid.point_samples) {
    throw InputError(index, std::nullopt, "the dataset's grid is " + json["grid"].dump() + ": use the same grid");
  }
  if (!json["files"].is_array() || !json["failed"].is_array()) {
    throw InputError(index, std::nullopt, "no files or failed list");
  }
  if (json.contains("category") && !json.contains("keypoint_names")) {
    throw InputError(index, std::nullopt, "a category without keypoint_names");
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
    total += JsonInt(entry["samples"]);
  }
  json["splits"] = splits;
  json["samples"] = total;
  fs::create_directories(dataset);
  WriteFileAtomic(dataset / "dataset.json", json.dump(2) + "\n");
}

}  // namespace

std::string SplitOf(const std::string& instance) {
  Fingerprint hash;
  hash.Add(instance);
  const double u = static_cast<double>(std::stoull(hash.Hex(), nullptr, 16) % 1000) / 1000.0;
  return u < 0.8 ? "train" : u < 0.9 ? "val" : "test";
}

void AddSampleFile(const fs::path& dataset, const DatasetGrid& grid, const SampleFileEntry& entry,
                   const std::function<std::string()>& encode) {
  nlohmann::json json = OpenIndex(dataset, grid);
  const fs::path index = dataset / "dataset.json";
  if (!json.contains("category")) {
    json["category"] = entry.category;
    json["keypoint_names"] = entry.keypoint_names;
    json["keypoint_mirror"] = KeypointMirror(entry.keypoint_names);
  }
  if (json.value("category", "") != entry.category) {
    throw InputError(index, std::nullopt, "the dataset holds category " + json.value("category", std::string()) +
                                              ", scan " + entry.scan + " " + entry.category);
  }
  if (json["keypoint_names"].get<std::vector<std::string>>() != entry.keypoint_names) {
    throw InputError(index, std::nullopt, "scan " + entry.scan + "'s keypoints differ from the dataset's");
  }
  fs::create_directories(dataset / "samples");
  const std::string file = "samples/" + entry.scan + ".npz", bytes = encode();
  WriteFileAtomic(dataset / file, bytes);
  Forget(json, entry.scan);
  const std::string instance = entry.instance.empty() ? entry.scan : entry.instance;
  json["files"].push_back({{"path", file}, {"scan", entry.scan}, {"instance", instance},
                           {"split", SplitOf(instance)}, {"samples", entry.samples}, {"crc32", Crc32Hex(bytes)}});
  WriteIndex(dataset, json);
}

void RecordFailure(const fs::path& dataset, const std::string& scan, const std::string& reason, const DatasetGrid& grid) {
  nlohmann::json json = OpenIndex(dataset, grid);
  Forget(json, scan);
  std::error_code error;
  fs::remove(dataset / "samples" / (scan + ".npz"), error);
  json["failed"].push_back({{"scan", scan}, {"reason", reason}});
  WriteIndex(dataset, json);
}

void MergeDatasets(const std::vector<fs::path>& datasets, const fs::path& out) {
  KS_THROW_UNLESS(!datasets.empty(), "no datasets to merge");
  nlohmann::json merged;
  for (const fs::path& dataset : datasets) {
    const fs::path index = dataset / "dataset.json";
    if (!fs::exists(index)) throw InputError(index, std::nullopt, "missing: not a dataset folder");
    const DatasetInfo info = ReadDatasetInfo(dataset);
    const DatasetGrid grid{info.resolution,      info.extent_m,          info.front_margin,
                           info.distance_band_m, info.distance_truncation_m, info.point_samples};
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

}  // namespace keyshape
