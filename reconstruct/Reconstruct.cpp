#include "reconstruct/Reconstruct.hpp"


#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Text.hpp"
#include "reconstruct/PoseGraph.hpp"

namespace keyshape::reconstruct {
namespace fs = std::filesystem;
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

double AngleDeg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180 / std::numbers::pi; }

/// The camera at 1/scale of the size (pixel centres stay at integer coordinates).
CameraIntrinsics Downscaled(const CameraIntrinsics& camera, int scale) {
  CameraIntrinsics small = camera;
  small.width = camera.width / scale;
  small.height = camera.height / scale;
  small.fx_px = camera.fx_px / scale;
  small.fy_px = camera.fy_px / scale;
  small.cx_px = (camera.cx_px + 0.5) / scale - 0.5;
  small.cy_px = (camera.cy_px + 0.5) / scale - 0.5;
  return small;
}

/// The frame as the volume takes it: undistorted when the camera has distortion, depth beyond the limit dropped.
RgbdFrame Prepared(const ScanReader& scan, int index, const TsdfConfig& tsdf) {
  RgbdFrame frame = scan.ReadFrame(index);
  const CameraIntrinsics& camera = scan.info().camera;
  if (camera.HasDistortion()) {
    frame.color_bgr = UndistortImage(camera, frame.color_bgr);
    frame.depth_m = UndistortImage(camera, frame.depth_m);
  }
  frame.depth_m.setTo(0, frame.depth_m > tsdf.max_depth_m);
  return frame;
}

/// Pairs of frames far apart in the scan whose cameras see the same place, most distant in the scan first.
std::vector<std::pair<int, int>> LoopCandidates(const std::vector<Eigen::Isometry3d>& poses, const ReconstructConfig& c) {
  std::vector<std::pair<int, int>> pairs;
  const int n = static_cast<int>(poses.size());
  for (int gap = n - 1; gap >= c.loop_min_gap; --gap) {
    for (int i = 0; i + gap < n; ++i) {
      const Eigen::Isometry3d& a = poses[i];
      const Eigen::Isometry3d& b = poses[i + gap];
      const double angle = std::acos(std::clamp(a.linear().col(2).dot(b.linear().col(2)), -1.0, 1.0)) * 180 / std::numbers::pi;
      if ((a.translation() - b.translation()).norm() < c.loop_max_distance_m && angle < c.loop_max_angle_deg) {
        pairs.emplace_back(i, i + gap);
      }
    }
  }
  // Spread the chosen pairs over the scan rather than taking many neighbours of one long gap.
  std::vector<std::pair<int, int>> chosen;
  const size_t stride = std::max<size_t>(1, pairs.size() / std::max(1, c.max_loops));
  for (size_t k = 0; k < pairs.size() && static_cast<int>(chosen.size()) < c.max_loops; k += stride) chosen.push_back(pairs[k]);
  return chosen;
}

/// The pose graph of --refine full: tracking's relative poses between neighbours, loop closures from aligning
/// frame j to a model of frame i alone; returns the optimised poses.
std::vector<Eigen::Isometry3d> CloseLoops(const ScanReader& scan, const ReconstructConfig& config,
                                          const std::vector<Eigen::Isometry3d>& poses, Reconstruction& result) {
  const CameraIntrinsics camera = scan.info().camera.Undistorted();
  const CameraIntrinsics model_camera = Downscaled(camera, config.model_downscale);
  std::vector<PoseEdge> edges;
  for (size_t i = 0; i + 1 < poses.size(); ++i) {
    edges.push_back({static_cast<int>(i), static_cast<int>(i + 1), poses[i].inverse() * poses[i + 1], 0.0005, 0.001});
  }
  IcpConfig icp = config.icp;
  icp.prior_sigma_m = 0;  // the pose graph weighs the arm's motion through the sequential edges
  const auto candidates = LoopCandidates(poses, config);
  result.loop_candidates = static_cast<int>(candidates.size());
  for (const auto& [i, j] : candidates) {
    TsdfVolume single(config.tsdf);
    single.Integrate(Prepared(scan, i, config.tsdf), camera, poses[i]);
    const RaycastView model = single.Raycast(model_camera, poses[j]);
    const Alignment a = AlignToModel(Prepared(scan, j, config.tsdf), camera, model, model_camera, poses[j], poses[j], icp);
    if (!a.ok || a.inlier_fraction < 0.5) continue;
    edges.push_back({i, j, poses[i].inverse() * a.T_world_camera, 0.001, 0.002});
    ++result.loop_edges;
  }
  return OptimizePoseGraph(poses, edges).poses;
}

/// The rigid motion that best maps the aligned frames' cameras (centre and 30 cm along each axis) onto where the arm
/// reported them (Umeyama, least squares).
Eigen::Isometry3d AnchorToReported(const std::vector<Eigen::Isometry3d>& refined,
                                   const std::vector<Eigen::Isometry3d>& reported, const std::vector<FrameReport>& frames) {
  std::vector<Eigen::Vector3d> from, to;
  for (size_t i = 0; i < refined.size(); ++i) {
    if (!frames[i].aligned) continue;
    for (const Eigen::Vector3d& offset : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.3, 0, 0),
                                          Eigen::Vector3d(0, 0.3, 0), Eigen::Vector3d(0, 0, 0.3)}) {
      from.push_back(refined[i] * offset);
      to.push_back(reported[i] * offset);
    }
  }
  if (from.empty()) return Eigen::Isometry3d::Identity();
  Eigen::Matrix3Xd a(3, from.size()), b(3, to.size());
  for (size_t k = 0; k < from.size(); ++k) a.col(k) = from[k], b.col(k) = to[k];
  return Eigen::Isometry3d(Eigen::umeyama(a, b, false));
}

}  // namespace

void ReconstructConfig::Validate() const {
  tsdf.Validate();
  icp.Validate();
  KS_THROW_UNLESS(refine == "none" || refine == "icp" || refine == "full", "refine must be none, icp or full", refine);
  KS_THROW_UNLESS(loop_min_gap >= 2 && loop_max_distance_m > 0 && loop_max_angle_deg > 0 && max_loops >= 0,
                  loop_min_gap, loop_max_distance_m, loop_max_angle_deg, max_loops);
  KS_THROW_UNLESS(model_downscale >= 1 && model_downscale <= 8, model_downscale);
  KS_THROW_UNLESS(max_failed_fraction >= 0 && max_failed_fraction <= 1, max_failed_fraction);
  KS_THROW_UNLESS(max_coarsenings >= 0 && max_coarsenings <= 4, max_coarsenings);
}

namespace {

/// One reconstruction at config's voxel size; nullopt as soon as the volume reaches config.tsdf.max_blocks.
std::optional<Reconstruction> ReconstructAt(const ScanReader& scan, const ReconstructConfig& config,
                                            const ProgressCallback& progress) {
  const CameraIntrinsics camera = scan.info().camera.Undistorted();
  const CameraIntrinsics model_camera = Downscaled(camera, config.model_downscale);
  const auto& reported = scan.poses();
  Reconstruction result{{}, {}, TsdfVolume(config.tsdf), {}, 0, 0, 0};
  int failed = 0;
  for (int i = 0; i < scan.size(); ++i) {
    const auto start = std::chrono::steady_clock::now();
    const RgbdFrame frame = Prepared(scan, i, config.tsdf);
    FrameReport report;
    report.index = i;
    // The first frame anchors the map; later ones start from the last refined pose moved as the arm moved.
    Eigen::Isometry3d pose = i == 0 ? reported[0] : result.poses.back() * reported[i - 1].inverse() * reported[i];
    if (config.refine != "none" && i > 0) {
      const auto track = std::chrono::steady_clock::now();
      const RaycastView model = result.volume.Raycast(model_camera, pose);
      const Alignment alignment = AlignToModel(frame, camera, model, model_camera, pose, pose, config.icp);
      report.aligned = alignment.ok;
      report.rms_m = alignment.rms_m;
      report.inlier_fraction = alignment.inlier_fraction;
      report.correspondences = alignment.correspondences;
      report.photometric_points = alignment.photometric_points;
      if (alignment.ok) {
        const Eigen::Isometry3d change = pose.inverse() * alignment.T_world_camera;
        report.correction_m = change.translation().norm();
        report.correction_deg = AngleDeg(change.linear());
        pose = alignment.T_world_camera;
      }
      result.track_s += Seconds(track);
    }
    result.poses.push_back(pose);
    if (report.aligned) {
      const auto integrate = std::chrono::steady_clock::now();
      result.volume.Integrate(frame, camera, pose);
      result.integrate_s += Seconds(integrate);
      if (result.volume.dropped_blocks() > 0) return std::nullopt;
    } else {
      ++failed;
    }
    report.seconds = Seconds(start);
    result.frames.push_back(report);
    if (progress) progress(i + 1, scan.size());
  }
  if (failed > config.max_failed_fraction * scan.size()) {
    throw InputError(scan.path(), std::to_string(failed) + " of " + std::to_string(scan.size()) +
                                      " frames failed to align to the model (poses too far off, or too little geometry)");
  }
  if (config.refine == "full") {
    const auto graph = std::chrono::steady_clock::now();
    result.poses = CloseLoops(scan, config, result.poses, result);
    result.graph_s = Seconds(graph);
  }
  if (config.refine != "none") {
    // Tracking keeps the first frame's reported pose as the map's frame, and with it that frame's error. The arm's
    // poses as a whole place the map better: the rigid motion that best maps the refined cameras onto the reported
    // ones moves every pose, and the frames are fused again there (integration is cheap beside tracking).
    const auto integrate = std::chrono::steady_clock::now();
    const Eigen::Isometry3d anchor = AnchorToReported(result.poses, reported, result.frames);
    for (auto& pose : result.poses) pose = anchor * pose;
    result.volume = TsdfVolume(config.tsdf);
    for (int i = 0; i < scan.size(); ++i) {
      if (result.frames[i].aligned) result.volume.Integrate(Prepared(scan, i, config.tsdf), camera, result.poses[i]);
    }
    if (result.volume.dropped_blocks() > 0) return std::nullopt;
    result.integrate_s += Seconds(integrate);
  }
  const auto meshing = std::chrono::steady_clock::now();
  result.mesh = ExtractMesh(result.volume, config.meshing);
  result.mesh_s = Seconds(meshing);
  return result;
}

}  // namespace

Reconstruction Reconstruct(const ScanReader& scan, const ReconstructConfig& config, const ProgressCallback& progress) {
  config.Validate();
  ReconstructConfig attempt = config;
  if (config.max_memory_bytes > 0) attempt.tsdf.max_blocks = std::max<size_t>(1, TsdfVolume::BlocksWithin(config.max_memory_bytes));
  for (int coarsenings = 0;; ++coarsenings) {
    if (auto result = ReconstructAt(scan, attempt, progress)) {
      result->coarsenings = coarsenings;
      return std::move(*result);
    }
    if (coarsenings == config.max_coarsenings) {
      throw InputError(scan.path(), "the TSDF volume needs more than --max-memory " +
                                        FormatDouble(std::round(config.max_memory_bytes / 1e5) / 10) + " MB (" +
                                        std::to_string(attempt.tsdf.max_blocks) + " blocks) even at " +
                                        FormatDouble(std::round(attempt.tsdf.voxel_size_m * 1e4) / 10) +
                                        " mm voxels: raise --max-memory, or lower --max-depth");
    }
    // Twice the voxel: a surface needs about a quarter of the blocks.
    attempt.tsdf.voxel_size_m *= 2;
    attempt.tsdf.truncation_m *= 2;
  }
}

void WriteReconstruction(const fs::path& scan, const Reconstruction& result, const ReconstructConfig& config) {
  const fs::path staging = scan / "recon.partial", out = scan / "recon";
  std::error_code error;
  fs::remove_all(staging, error);
  fs::create_directories(staging);
  std::vector<StampedPose> stamped;
  for (size_t i = 0; i < result.poses.size(); ++i) stamped.push_back({static_cast<double>(i), result.poses[i]});
  WriteTumTrajectory(staging / "poses_refined.txt", stamped);
  WriteMesh(staging / "scene.ply", result.mesh);
  result.volume.Save(staging / "scene.tsdf");
  nlohmann::json frames = nlohmann::json::array(), failed = nlohmann::json::array();
  for (const FrameReport& f : result.frames) {
    frames.push_back({{"index", f.index}, {"aligned", f.aligned}, {"rms_mm", f.rms_m * 1e3},
                      {"inlier_fraction", f.inlier_fraction}, {"correspondences", f.correspondences},
                      {"photometric_points", f.photometric_points},
                      {"correction_mm", f.correction_m * 1e3}, {"correction_deg", f.correction_deg},
                      {"ms", f.seconds * 1e3}});
    if (!f.aligned) failed.push_back({{"index", f.index}, {"rms_mm", f.rms_m * 1e3}, {"inlier_fraction", f.inlier_fraction}});
  }
  const nlohmann::json report = {
      {"format", "keyshape-recon-report"},
      {"version", 1},
      {"refine", config.refine},
      {"voxel_size_m", result.volume.config().voxel_size_m},
      {"truncation_m", result.volume.config().truncation_m},
      {"coarsenings", result.coarsenings},
      {"max_memory_mb", config.max_memory_bytes / 1e6},
      {"max_depth_m", config.tsdf.max_depth_m},
      {"frames", frames},
      {"failed_frames", failed},
      {"timings_s", {{"integrate", result.integrate_s}, {"track", result.track_s}, {"pose_graph", result.graph_s},
                     {"mesh", result.mesh_s}}},
      {"loop_closures", {{"candidates", result.loop_candidates}, {"accepted", result.loop_edges}}},
      {"blocks", result.volume.blocks().size()},
      {"voxels", result.volume.VoxelCount()},
      {"bytes_per_voxel", result.volume.BytesPerVoxel()},
      {"memory_mb", result.volume.AllocatedBytes() / 1e6},
      {"mesh", {{"vertices", result.mesh.vertices.size()}, {"triangles", result.mesh.triangles.size()}}}};
  WriteFileAtomic(staging / "report.json", report.dump(2) + "\n");
  ReplaceFolder(staging, out);
}

TrajectoryError CompareTrajectories(const std::vector<Eigen::Isometry3d>& estimate,
                                    const std::vector<Eigen::Isometry3d>& truth) {
  KS_THROW_UNLESS(estimate.size() == truth.size() && estimate.size() >= 3, estimate.size(), truth.size());
  Eigen::Matrix3Xd from(3, estimate.size()), to(3, truth.size());
  for (size_t i = 0; i < estimate.size(); ++i) from.col(i) = estimate[i].translation(), to.col(i) = truth[i].translation();
  Eigen::Isometry3d align(Eigen::umeyama(from, to, false));
  TrajectoryError error;
  for (size_t i = 0; i < estimate.size(); ++i) {
    const Eigen::Isometry3d aligned = align * estimate[i];
    error.ate_rmse_m += (aligned.translation() - truth[i].translation()).squaredNorm();
    error.mean_rotation_deg += AngleDeg(aligned.linear().transpose() * truth[i].linear());
  }
  error.ate_rmse_m = std::sqrt(error.ate_rmse_m / estimate.size());
  error.mean_rotation_deg /= estimate.size();
  return error;
}

}  // namespace keyshape::reconstruct
