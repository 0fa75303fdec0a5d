#include "voxelize/Voxelize.hpp"

#include <algorithm>
#include <cmath>

#include "datasets/AtomicFile.hpp"
#include "datasets/Category.hpp"
#include "datasets/Error.hpp"
#include "datasets/FrameLabels.hpp"
#include "datasets/Image.hpp"
#include "datasets/Mesh.hpp"
#include "datasets/Npz.hpp"
#include "datasets/Parallel.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Scan.hpp"
#include "datasets/Text.hpp"
#include "voxelize/Occupancy.hpp"

namespace keyshape::voxelize {
namespace fs = std::filesystem;
namespace {

struct Frame {
  std::vector<uint8_t> partial, occupancy;
  std::vector<float> distance, points, point_distance;
  Eigen::Isometry3d T_camera_grid;
  std::vector<float> keypoints;
  std::vector<uint8_t> valid;
  bool used = false;
};

/// The largest float16 value at most `extent`: where a stored training point may lie (the nearest float16 to the
/// extent itself may lie beyond it, as it does for 0.23 m).
float HalfAtMost(float extent) {
  Eigen::half h(extent);
  if (static_cast<float>(h) > extent) h = Eigen::half_impl::raw_uint16_to_half(static_cast<uint16_t>(h.x - 1));
  return static_cast<float>(h);
}

Frame VoxelizeFrame(const ScanReader& scan, int index, const TriangleMesh& object_world,
                    const Eigen::Isometry3d& T_world_camera, const FrameLabel& label, const VoxelizeConfig& config,
                    const GridSpec& spec) {
  Frame out;
  const fs::path mask_path = scan.path() / "label" / "masks" / MaskFileName(index);
  if (!fs::exists(mask_path)) throw InputError(mask_path, index, "mask missing: rerun `keyshape label`");
  const cv::Mat mask = ReadMaskImage(mask_path, index);
  const cv::Mat depth = scan.ReadDepth(index);
  if (mask.size() != depth.size()) throw InputError(mask_path, index, "mask and depth sizes differ");
  // The label's visible mask holds only pixels whose reading agrees with the object's mesh (label/Masks.hpp), so the
  // frame is encoded from the mask as it is, exactly as `keyshape infer --mask` encodes it.
  EncodedView view = EncodeView(depth, mask, scan.info().camera, spec, config.min_visible_px, config.partial);
  if (view.partial.empty()) return out;
  out.T_camera_grid = view.T_camera_grid;
  out.partial = std::move(view.partial);
  TriangleMesh object_grid = object_world;
  object_grid.Transform((out.T_camera_grid.inverse() * T_world_camera.inverse()).cast<float>());
  out.occupancy = SolidOccupancy(object_grid, spec);
  const DatasetGrid target = DatasetGridOf(spec);
  out.distance = HybridDistance(object_grid, spec, target.distance_band_m, target.distance_truncation_m);
  // The point decoder's training points, at the coordinates the float16 array will hold, so each keeps its target.
  std::vector<Eigen::Vector3f> points = SampleTrainingPoints(object_grid, spec, kPointSamples, 0x5eed0000u + index);
  const float far_face = HalfAtMost(static_cast<float>(spec.extent_m));
  for (Eigen::Vector3f& p : points) {
    for (int axis = 0; axis < 3; ++axis) p[axis] = static_cast<float>(Eigen::half(p[axis]));
    p = p.cwiseMin(far_face);  // rounding may pass the far face
    for (int axis = 0; axis < 3; ++axis) out.points.push_back(p[axis]);
  }
  out.point_distance = HybridDistanceAt(object_grid, spec, points, target.distance_band_m, target.distance_truncation_m);
  const Eigen::Isometry3d T_grid_camera = out.T_camera_grid.inverse();
  for (const KeypointView& keypoint : label.keypoints) {
    const Eigen::Vector3d p = T_grid_camera * keypoint.camera;
    for (int axis = 0; axis < 3; ++axis) out.keypoints.push_back(static_cast<float>(p[axis]));
    out.valid.push_back((p.array() >= 0).all() && (p.array() < spec.extent_m).all());
  }
  out.used = true;
  return out;
}

}  // namespace

DatasetGrid DatasetGridOf(const GridSpec& grid) {
  return {grid.resolution, grid.extent_m, grid.front_margin, kDistanceBandVoxels * grid.Voxel(),
          kDistanceTruncationVoxels * grid.Voxel(), kPointSamples};
}

GridSpec GridForCategory(GridSpec grid, const std::string& category, const fs::path& scan_json,
                         double scan_extent_m) {
  if (grid.extent_m > 0) return grid;
  const std::optional<double> extent = scan_extent_m > 0 ? scan_extent_m : BuiltinGridExtent(category);
  if (!extent) {
    throw InputError(scan_json, std::nullopt,
                     (category.empty() ? std::string("the scan names no category")
                                       : "category '" + category + "' has no built-in grid") +
                         ": give the grid's edge with --extent METRES");
  }
  grid.extent_m = *extent;
  return grid;
}

void VoxelizeConfig::Validate() const {
  grid.Validate(true);
  partial.Validate();
  KS_THROW_UNLESS(min_visible_px >= 1 && threads >= 0, min_visible_px, threads);
}

ScanSamples VoxelizeScan(const fs::path& scan_path, const VoxelizeConfig& config, const ProgressCallback& progress) {
  config.Validate();
  const ScanReader scan(scan_path);
  const fs::path label = scan_path / "label";
  if (!fs::exists(label / "frames.json")) {
    throw InputError(label / "frames.json", std::nullopt, "missing: run `keyshape label` on the scan first");
  }
  RequireLabelVersion(label / "report.json");
  const std::vector<FrameLabel> labels = ReadFrameLabels(label / "frames.json");
  const auto poses = ReadTumTrajectory(scan_path / "recon" / "poses_refined.txt");
  if (static_cast<int>(labels.size()) != scan.size() || static_cast<int>(poses.size()) != scan.size()) {
    throw InputError(label / "frames.json", std::nullopt,
                     "labels " + std::to_string(labels.size()) + " and refined poses " + std::to_string(poses.size()) +
                         " for a scan of " + std::to_string(scan.size()) + " frames: rerun reconstruct and label");
  }
  const GridSpec grid =
      GridForCategory(config.grid, scan.info().category, scan_path / "scan.json", scan.info().grid_extent_m);
  const TriangleMesh object = ReadMesh(label / "object.ply");
  std::vector<Frame> frames(scan.size());
  ParallelForEach(
      scan.size(), ThreadCount(config.threads),
      [&](int i) { frames[i] = VoxelizeFrame(scan, i, object, poses[i].T_world_camera, labels[i], config, grid); },
      progress);

  ScanSamples samples;
  samples.grid = grid;
  samples.scan = scan_path.filename().string();
  if (samples.scan.empty()) samples.scan = scan_path.parent_path().filename().string();
  samples.category = scan.info().category;
  samples.instance = scan.info().instance;
  if (!labels.empty()) {
    for (const auto& k : labels.front().keypoints) samples.keypoint_names.push_back(k.name);
  }
  for (int i = 0; i < scan.size(); ++i) {
    Frame& f = frames[i];
    if (!f.used) continue;
    samples.frames.push_back(i);
    samples.partial.insert(samples.partial.end(), f.partial.begin(), f.partial.end());
    samples.occupancy.insert(samples.occupancy.end(), f.occupancy.begin(), f.occupancy.end());
    samples.distance.insert(samples.distance.end(), f.distance.begin(), f.distance.end());
    samples.points.insert(samples.points.end(), f.points.begin(), f.points.end());
    samples.point_distance.insert(samples.point_distance.end(), f.point_distance.begin(), f.point_distance.end());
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

std::string EncodeSamples(const ScanSamples& s) {
  const int64_t n = s.Count(), r = s.grid.resolution, k = static_cast<int64_t>(s.keypoint_names.size());
  const std::vector<int32_t> frames(s.frames.begin(), s.frames.end());
  return EncodeNpz({{"partial", NpyArray::Uint8({n, r, r, r}, s.partial.data())},
                    {"occupancy", NpyArray::Uint8({n, r, r, r}, s.occupancy.data())},
                    {"distance", NpyArray::Float16({n, r, r, r}, s.distance.data())},
                    {"points", NpyArray::Float16({n, kPointSamples, 3}, s.points.data())},
                    {"point_distance", NpyArray::Float16({n, kPointSamples}, s.point_distance.data())},
                    {"T_camera_grid", NpyArray::Float32({n, 4, 4}, s.T_camera_grid.data())},
                    {"keypoints_grid", NpyArray::Float32({n, k, 3}, s.keypoints_grid.data())},
                    {"keypoints_valid", NpyArray::Uint8({n, k}, s.keypoints_valid.data())},
                    {"frame", NpyArray::Int32({n}, frames.data())}});
}

void AddToDataset(const fs::path& dataset, const ScanSamples& samples) {
  AddSampleFile(dataset, DatasetGridOf(samples.grid),
                {samples.scan, samples.instance, samples.category, samples.keypoint_names, samples.Count()},
                [&] { return EncodeSamples(samples); });
}

int AppendToDataset(const fs::path& dataset, const fs::path& scan, const VoxelizeConfig& config,
                    const ProgressCallback& progress) {
  const ScanSamples samples = VoxelizeScan(scan, config, progress);
  AddToDataset(dataset, samples);
  return samples.Count();
}

}  // namespace keyshape::voxelize
