#include "label/Label.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <optional>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/KeypointFile.hpp"
#include "datasets/Image.hpp"
#include "datasets/Parallel.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Scan.hpp"
#include "reconstruct/Reconstruct.hpp"

namespace keyshape::label {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

nlohmann::json Vector(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

std::vector<Eigen::Isometry3d> RefinedPoses(const fs::path& scan, int frames) {
  const fs::path path = scan / "recon" / "poses_refined.txt";
  if (!fs::exists(path)) throw InputError(path, std::nullopt, "missing: run `keyshape reconstruct` on the scan first");
  std::vector<Eigen::Isometry3d> poses;
  for (const StampedPose& pose : ReadTumTrajectory(path)) poses.push_back(pose.T_world_camera);
  if (static_cast<int>(poses.size()) != frames) {
    throw InputError(path, std::nullopt, "holds " + std::to_string(poses.size()) + " poses for a scan of " +
                                             std::to_string(frames) + " frames: rerun `keyshape reconstruct`");
  }
  return poses;
}

TriangleMesh SceneMesh(const fs::path& scan) {
  const fs::path path = scan / "recon" / "scene.ply";
  if (!fs::exists(path)) throw InputError(path, std::nullopt, "missing: run `keyshape reconstruct` on the scan first");
  return ReadMesh(path);
}

/// The background scan's fused surface, reconstructing it first (at the object scan's voxel size) when needed.
TriangleMesh BackgroundSurface(const fs::path& scan, const fs::path& background) {
  if (!fs::exists(background / "recon" / "scene.ply")) {
    reconstruct::ReconstructConfig config;
    const fs::path report = scan / "recon" / "report.json";
    if (fs::exists(report)) {
      const auto json = nlohmann::json::parse(ReadFileBytes(report), nullptr, false);
      if (json.is_object() && json.contains("voxel_size_m") && json.contains("truncation_m")) {
        config.tsdf.voxel_size_m = json["voxel_size_m"].get<float>();
        config.tsdf.truncation_m = json["truncation_m"].get<float>();
      }
    }
    const ScanReader reader(background);
    reconstruct::WriteReconstruction(background, reconstruct::Reconstruct(reader, config), config);
  }
  return SceneMesh(background);
}

/// Vertices reached from `seeds` along mesh edges through vertices where `allowed` is set.
std::vector<uint8_t> GrowOverMesh(const std::vector<std::vector<int>>& neighbours, const std::vector<int>& seeds,
                                  const std::vector<uint8_t>& allowed) {
  std::vector<uint8_t> reached(neighbours.size());
  std::deque<int> queue;
  for (const int s : seeds) {
    if (allowed[s] && !reached[s]) reached[s] = 1, queue.push_back(s);
  }
  while (!queue.empty()) {
    const int v = queue.front();
    queue.pop_front();
    for (const int w : neighbours[v]) {
      if (allowed[w] && !reached[w]) reached[w] = 1, queue.push_back(w);
    }
  }
  return reached;
}

/// The triangles of `mesh` whose three vertices are selected, with their vertices renumbered.
TriangleMesh SubMesh(const TriangleMesh& mesh, const std::vector<uint8_t>& selected) {
  TriangleMesh part;
  std::vector<int> number(mesh.vertices.size(), -1);
  const bool colored = mesh.vertex_colors.size() == mesh.vertices.size();
  for (const auto& t : mesh.triangles) {
    if (!selected[t.x()] || !selected[t.y()] || !selected[t.z()]) continue;
    Eigen::Vector3i renumbered;
    for (int k = 0; k < 3; ++k) {
      int& slot = number[t[k]];
      if (slot < 0) {
        slot = static_cast<int>(part.vertices.size());
        part.vertices.push_back(mesh.vertices[t[k]]);
        if (colored) part.vertex_colors.push_back(mesh.vertex_colors[t[k]]);
      }
      renumbered[k] = slot;
    }
    part.triangles.push_back(renumbered);
  }
  return part;
}


std::string InstanceMeshName(int k) {
  char name[32];
  std::snprintf(name, sizeof(name), "%02d.ply", k + 1);
  return name;
}

/// An instance in report.json; its id is its number in instances/masks/ (1 = largest).
nlohmann::json InstanceJson(const Instance& instance, int k) {
  nlohmann::json json = {{"id", k + 1}, {"points", instance.points}, {"centroid", Vector(instance.centroid)},
                         {"bounds", {Vector(instance.bounds.min()), Vector(instance.bounds.max())}},
                         {"closed", instance.closed.closed}};
  if (instance.problem.empty()) {
    json["mesh"] = "instances/" + InstanceMeshName(k);
  } else {
    json["problem"] = instance.problem;
  }
  return json;
}

void WriteKeypoints(const fs::path& path, const std::vector<NamedPoint>& keypoints) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& k : keypoints) list.push_back({{"name", k.name}, {"world", Vector(k.world)}});
  WriteFileAtomic(path, nlohmann::json{{"frame", "world"}, {"keypoints", list}}.dump(2) + "\n");
}

}  // namespace

void LabelConfig::Validate() const {
  segment.Validate();
  close.Validate();
  masks.Validate();
  KS_THROW_UNLESS(cut_height_m >= 0 && cut_height_m < close.cap_band_m, "the cut height must lie inside the cap band",
                  cut_height_m, close.cap_band_m);
  KS_THROW_UNLESS(threads >= 0, threads);
}

namespace {

/// What segmentation found in the scene: the table and its clusters, and the scene's vertices above the cut.
struct Found {
  Tabletop tabletop;
  std::vector<uint8_t> above;
};

/// The objects among the scene's surface: the table, every instance, the one the scan is about.
Found FindObjects(const fs::path& scan_path, const LabelConfig& config, const std::vector<Eigen::Isometry3d>& poses,
                  const TriangleMesh& scene, Labels& labels) {
  labels.workspace = config.segment.workspace ? *config.segment.workspace : ScanWorkspace(poses);
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
  for (const auto& T : poses) viewpoint += T.translation() / static_cast<double>(poses.size());
  std::vector<uint8_t> changed;
  if (!config.background.empty()) {
    changed = AwayFromBackground(scene.vertices, BackgroundSurface(scan_path, config.background).vertices,
                                 config.segment.background_threshold_m);
  }
  Found found;
  try {
    found.tabletop = SegmentTabletop(scene.vertices, labels.workspace, viewpoint, config.segment,
                                     changed.empty() ? nullptr : &changed);
  } catch (const std::runtime_error& error) {
    throw InputError(scan_path / "recon" / "scene.ply", std::nullopt, error.what());
  }
  if (found.tabletop.clusters.empty()) {
    throw InputError(scan_path / "recon" / "scene.ply", std::nullopt,
                     changed.empty() ? "no object stands on the table inside the workspace"
                                     : "no surface differs from the background scan " + config.background.string());
  }
  labels.table = found.tabletop.table;
  labels.table_inliers = found.tabletop.table_inliers;
  for (const auto& cluster : found.tabletop.clusters) labels.instances.push_back(Instance{Describe(cluster)});
  // With a background scan what changed is the object: its largest piece. Otherwise the piece the cameras looked at.
  labels.object = changed.empty() ? FocusCluster(found.tabletop, labels.workspace.center()) : 0;
  found.above.resize(scene.vertices.size());
  for (size_t i = 0; i < scene.vertices.size(); ++i) {
    const Eigen::Vector3d p = scene.vertices[i].cast<double>();
    found.above[i] = labels.workspace.contains(p) && labels.table.SignedDistance(p) > config.cut_height_m;
  }
  return found;
}

/// Every instance's surface followed from its cluster down to the cut, and closed. An instance that cannot be closed
/// keeps its problem; the scan's object must close.
void CloseInstances(const fs::path& scan_path, const LabelConfig& config, const TriangleMesh& scene,
                    const Found& found, const SeenFreeSpace* free_space, Labels& labels) {
  const auto neighbours = VertexNeighbours(scene);
  for (size_t k = 0; k < found.tabletop.clusters.size(); ++k) {
    const TriangleMesh part = SubMesh(scene, GrowOverMesh(neighbours, found.tabletop.clusters[k].indices, found.above));
    try {
      labels.instances[k].closed = CloseObject(part, labels.table, config.close, free_space);
    } catch (const std::runtime_error& error) {
      if (static_cast<int>(k) == labels.object) {
        throw InputError(scan_path / "recon" / "scene.ply", std::nullopt, error.what());
      }
      labels.instances[k].problem = error.what();
    }
  }
}

/// What every frame saw through, for the closing (nullopt when it is switched off).
std::optional<SeenFreeSpace> FreeSpaceOf(const ScanReader& scan, const LabelConfig& config,
                                         const std::vector<Eigen::Isometry3d>& poses,
                                         const std::vector<cv::Mat>& depth) {
  if (config.close.free_space.tolerance_m == 0) return std::nullopt;
  return SeenFreeSpace(scan.info().camera, poses, depth, config.close.free_space);  // keeps its own 16-bit copy
}

/// Every frame's depth (CV_32F metres), read once for closing's free space, the depth fit's passes and the masks.
std::vector<cv::Mat> ReadAllDepth(const ScanReader& scan, int threads) {
  std::vector<cv::Mat> depth(scan.size());
  ParallelForEach(scan.size(), ThreadCount(threads), [&](int i) { depth[i] = scan.ReadDepth(i); });
  return depth;
}

/// A model's alignment is trusted when this share of the object's surface lies within 5 mm of it.
constexpr double kModelFitWithin5mm = 0.7;

/// The keypoints of the scan's object model (scan.json's object_model, its MESH_STEM.keypoints.yaml in the mesh's
/// frame and units) carried into the world by aligning the model to the object's closed mesh.
void ModelKeypoints(const fs::path& scan_path, const std::string& object_model, Labels& labels) {
  fs::path mesh = object_model;
  if (mesh.is_relative()) mesh = scan_path / mesh;
  const fs::path keypoints = MeshKeypointFile(mesh);
  if (!fs::exists(mesh)) throw InputError(scan_path / "scan.json", "object_model " + mesh.string() + " not found");
  if (!fs::exists(keypoints)) {
    throw InputError(mesh, "the object model has no keypoints beside it (" + keypoints.filename().string() + ")");
  }
  const KeypointAnnotation annotation = ReadKeypointAnnotation(keypoints);
  if (annotation.frame != "object") throw InputError(keypoints, "a model's keypoints are in its frame: frame object");
  const double units = annotation.scale.value_or(1.0);
  std::optional<Upright> up;  // the file's up axis stands the first guesses upright on the table
  if (annotation.up_axis) up = Upright{AxisDirection(*annotation.up_axis), labels.table.normal};
  const ModelFit fit = FitModel(ReadMesh(mesh, {.scale = units}), labels.closed().mesh, up);
  if (!(fit.within_5mm >= kModelFitWithin5mm)) {
    char reason[240];
    std::snprintf(reason, sizeof reason,
                  "the object model %s does not fit the scanned object: %.0f %% of the object within 5 mm of it "
                  "(RMS %.1f mm; at least %.0f %% needed)",
                  mesh.c_str(), 100 * fit.within_5mm, 1e3 * fit.rms_m, 100 * kModelFitWithin5mm);
    throw InputError(scan_path, reason);
  }
  labels.keypoints.clear();
  for (const auto& [name, p] : annotation.points) labels.keypoints.push_back({name, fit.Apply(units * p)});
  labels.model_fit = fit;
  labels.keypoint_source = "model " + mesh.string();
}

/// Keypoints: the user's file, the scan's object model aligned to it, or the category's heuristic on the surface the
/// scan saw (a cap or a faired patch is a guess: a shoe's toe rises off the table where the cap meets it); an unsure
/// heuristic or a model that does not fit fails the scan.
void FindKeypoints(const fs::path& scan_path, const LabelConfig& config, const ScanInfo& info,
                   const std::string& category, Labels& labels) {
  if (!config.keypoints_file.empty()) {
    labels.keypoints = ReadKeypointFile(config.keypoints_file);
    labels.keypoint_source = "file " + config.keypoints_file.string();
  } else if (!info.object_model.empty()) {
    ModelKeypoints(scan_path, info.object_model, labels);
  } else if (category == "mug" || category == "shoe") {
    const KeypointEstimate estimate = CategoryKeypoints(category, labels.closed().Observed(), labels.table);
    if (!estimate.ok()) {
      throw InputError(scan_path, std::nullopt, "the " + category + " keypoint heuristic is unsure: " + estimate.problem +
                                                    " (pass --keypoints FILE)");
    }
    labels.keypoints = estimate.keypoints;
    labels.keypoint_source = category + " heuristic";
  } else {
    labels.keypoint_source = "none (no heuristic for category \"" + category + "\"; pass --keypoints FILE)";
  }
}

/// Masks and keypoints of every frame from its `depth`, written to `staging` (made anew) as they come; on failure
/// nothing is left.
void LabelFrames(const ScanReader& scan, const LabelConfig& config, const std::vector<Eigen::Isometry3d>& poses,
                 const std::vector<cv::Mat>& depth, const fs::path& staging, Labels& labels,
                 const ProgressCallback& progress) {
  std::error_code error;
  fs::remove_all(staging, error);
  fs::create_directories(staging / "masks");
  fs::create_directories(staging / "masks_full");
  fs::create_directories(staging / "instances" / "masks");
  const TriangleMesh& object = labels.closed().mesh;
  std::vector<const TriangleMesh*> instance_meshes;
  for (const auto& instance : labels.instances) instance_meshes.push_back(&instance.closed.mesh);
  labels.frames.resize(scan.size());
  try {
    ParallelForEach(
        scan.size(), ThreadCount(config.threads),
        [&](int i) {
          const FrameMasks masks =
              LabelFrame(i, object, labels.keypoints, scan.info().camera, poses[i], depth[i], config.masks);
          WriteFileAtomic(staging / "masks" / MaskFileName(i), EncodeMaskPng(masks.visible));
          WriteFileAtomic(staging / "masks_full" / MaskFileName(i), EncodeMaskPng(masks.full));
          WriteFileAtomic(staging / "instances" / "masks" / MaskFileName(i),
                          EncodeMaskPng16(InstanceMask(instance_meshes, scan.info().camera, poses[i], depth[i], config.masks)));
          labels.frames[i] = masks.label;
        },
        progress);
  } catch (...) {
    fs::remove_all(staging, error);
    throw;
  }
}

/// report.json: the mode, the table, every instance, the object's mesh, the keypoints, the visible fraction, timings.
nlohmann::json LabelReport(const Labels& labels, const LabelConfig& config, const std::string& category) {
  const TriangleMesh& object = labels.closed().mesh;
  nlohmann::json instances = nlohmann::json::array();
  for (size_t k = 0; k < labels.instances.size(); ++k) instances.push_back(InstanceJson(labels.instances[k], int(k)));
  std::vector<double> fractions;
  for (const auto& frame : labels.frames) fractions.push_back(frame.VisibleFraction());
  std::sort(fractions.begin(), fractions.end());
  const MeshStats stats = ComputeMeshStats(object);
  return {
      {"format", "keyshape-label-report"},
      {"version", kLabelVersion},
      {"category", category},
      {"mode", config.background.empty() ? "table plane + clusters" : "background scan " + config.background.string()},
      {"workspace", {Vector(labels.workspace.min()), Vector(labels.workspace.max())}},
      {"table", {{"normal", Vector(labels.table.normal)}, {"offset", labels.table.offset},
                 {"inliers", labels.table_inliers}}},
      {"instances", instances},
      {"object_instance", labels.object + 1},
      {"object_mesh", {{"vertices", object.vertices.size()}, {"triangles", object.triangles.size()},
                       {"closed", labels.closed().closed}, {"volume_m3", stats.signed_volume_m3},
                       {"bottom_caps", labels.closed().bottom_caps}, {"holes_filled", labels.closed().holes_filled},
                       {"carved_vertices", labels.closed().carved_vertices},
                       {"pieces_dropped", labels.closed().pieces_dropped}}},
      {"depth_fit", {{"vertices_moved", labels.depth_fit.vertices_moved},
                     {"mean_shift_mm", 1e3 * labels.depth_fit.mean_shift_m},
                     {"median_abs_shift_mm", 1e3 * labels.depth_fit.median_abs_shift_m}}},
      {"keypoints", {{"source", labels.keypoint_source}, {"count", labels.keypoints.size()}}},
      {"model_fit", labels.model_fit ? nlohmann::json{{"scale", labels.model_fit->scale},
                                                      {"rms_mm", 1e3 * labels.model_fit->rms_m},
                                                      {"within_5mm", labels.model_fit->within_5mm}}
                                     : nlohmann::json(nullptr)},
      {"median_visible_fraction", fractions.empty() ? 0.0 : fractions[fractions.size() / 2]},
      {"timings_s", {{"segment", labels.segment_s}, {"close", labels.close_s}, {"depth_fit", labels.fit_s},
                     {"masks", labels.masks_s}}}};
}

/// The rest of SCAN/label/ into `staging`: the object's and every instance's mesh, keypoints.json, frames.json,
/// report.json.
void WriteLabels(const fs::path& staging, const Labels& labels, const LabelConfig& config, const std::string& category) {
  WriteMesh(staging / "object.ply", labels.closed().mesh);
  for (size_t k = 0; k < labels.instances.size(); ++k) {
    if (!labels.instances[k].closed.mesh.triangles.empty()) {
      WriteMesh(staging / "instances" / InstanceMeshName(static_cast<int>(k)), labels.instances[k].closed.mesh);
    }
  }
  WriteKeypoints(staging / "keypoints.json", labels.keypoints);
  WriteFrameLabels(staging / "frames.json", labels.frames);
  WriteFileAtomic(staging / "report.json", LabelReport(labels, config, category).dump(2) + "\n");
}

}  // namespace

Labels LabelScan(const fs::path& scan_path, const LabelConfig& config, const ProgressCallback& progress) {
  config.Validate();
  const ScanReader scan(scan_path);
  const std::vector<Eigen::Isometry3d> poses = RefinedPoses(scan_path, scan.size());
  const TriangleMesh scene = SceneMesh(scan_path);
  Labels labels;
  auto start = Clock::now();
  const Found found = FindObjects(scan_path, config, poses, scene, labels);
  labels.segment_s = Since(start);
  start = Clock::now();
  const std::vector<cv::Mat> depth = ReadAllDepth(scan, config.threads);
  const std::optional<SeenFreeSpace> free_space = FreeSpaceOf(scan, config, poses, depth);
  CloseInstances(scan_path, config, scene, found, free_space ? &*free_space : nullptr, labels);
  labels.close_s = Since(start);
  start = Clock::now();
  labels.depth_fit = FitToDepth(labels.instances[labels.object].closed.mesh, scan.info().camera, poses,
                                [&](int i) { return depth[i]; }, config.depth_fit, config.threads);
  labels.fit_s = Since(start);
  const std::string category = config.category.empty() ? scan.info().category : config.category;
  FindKeypoints(scan_path, config, scan.info(), category, labels);
  start = Clock::now();
  const fs::path staging = scan_path / "label.partial", out = scan_path / "label";
  LabelFrames(scan, config, poses, depth, staging, labels, progress);
  labels.masks_s = Since(start);
  WriteLabels(staging, labels, config, category);
  ReplaceFolder(staging, out);
  return labels;
}

FrameLabelling LabelSingleFrame(const ScanReader& scan, int frame, const SegmentConfig& config) {
  FrameLabelling result;
  try {
    result.segmentation = SegmentFrame(scan.ReadDepth(frame), scan.info().camera, config);
  } catch (const std::runtime_error& error) {
    throw InputError(DepthPath(scan.path(), frame), frame, error.what());
  }
  result.out = scan.path() / "label" / ("frame_" + MaskFileName(frame).substr(0, 6));
  WriteFrameSegmentation(result.out, frame, result.segmentation);
  return result;
}

}  // namespace keyshape::label
