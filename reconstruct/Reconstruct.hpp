#pragma once
/// `keyshape reconstruct`: a scan's frames fused into a TSDF, each frame first aligned to the model fused so far
/// (frame-to-model ICP from the pose the arm reported), then the mesh, the refined poses and a report in SCAN/recon/.

#include <filesystem>
#include <string>
#include <vector>

#include "datasets/Progress.hpp"
#include "datasets/Scan.hpp"
#include "reconstruct/Icp.hpp"
#include "reconstruct/MarchingCubes.hpp"
#include "reconstruct/TsdfVolume.hpp"

namespace keyshape::reconstruct {

struct ReconstructConfig {
  TsdfConfig tsdf;
  std::string refine = "icp";  ///< none: fuse at the scan's poses; icp: align every frame to the model first;
                               ///< full: icp, then a pose graph with loop closures, then fuse again
  IcpConfig icp;
  MeshingConfig meshing;
  int model_downscale = 2;           ///< the model is ray cast for tracking at 1/this of the image size
  double max_failed_fraction = 0.5;  ///< more frames than this failing to align fails the scan
  int loop_min_gap = 8;              ///< full: frames at least this far apart in the scan are loop candidates ...
  double loop_max_distance_m = 0.45; ///< ... when their cameras are this close
  double loop_max_angle_deg = 60;    ///< ... and look this much alike
  int max_loops = 60;
  size_t max_memory_bytes = 0;       ///< 0: no limit; else the TSDF volume's budget: when a frame's band would not fit,
                                     ///< reconstruction starts again at twice the voxel size (and truncation) ...
  int max_coarsenings = 2;           ///< ... at most this often, then fails with an InputError

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    c.tsdf.Visit(v);
    v(Setting{.key = "refine",
              .flag = "--refine",
              .help = "Pose refinement: none (fuse at the scan's poses), icp (frame-to-model), full (icp, then a pose "
                      "graph with loop closures)",
              .choices = {"none", "icp", "full"}},
      c.refine);
    c.icp.Visit(v);
    c.meshing.Visit(v);
    v(Setting{.key = "model_downscale", .added_later = true}, c.model_downscale);
    v(Setting{.key = "max_failed_fraction", .added_later = true}, c.max_failed_fraction);
    v(Setting{.key = "loop_min_gap", .added_later = true}, c.loop_min_gap);
    v(Setting{.key = "loop_max_distance_m", .added_later = true}, c.loop_max_distance_m);
    v(Setting{.key = "loop_max_angle_deg", .added_later = true}, c.loop_max_angle_deg);
    v(Setting{.key = "max_loops", .added_later = true}, c.max_loops);
    v(Setting{.key = "max_memory_bytes",
              .flag = "--max-memory",
              .help = "Budget of the TSDF volume (500M, 2G; 0: none): a scan that needs more is reconstructed again at "
                      "twice the voxel size, at most --max-coarsenings times, then refused",
              .check = SettingCheck::kBytes,
              .show_default = false,
              .added_later = true},
      c.max_memory_bytes);
    v(Setting{.key = "max_coarsenings",
              .flag = "--max-coarsenings",
              .help = "How often --max-memory may double the voxel size",
              .min = 0,
              .max = 4,
              .added_later = true},
      c.max_coarsenings);
  }
};

struct FrameReport {
  int index = 0;
  bool aligned = true;          ///< false: kept at the pose predicted from the arm's motion and not fused
  double rms_m = 0;
  double inlier_fraction = 0;
  int correspondences = 0;
  int photometric_points = 0;   ///< textured model points compared with the frame's intensity
  double correction_m = 0;      ///< how far ICP moved the camera from its prediction
  double correction_deg = 0;
  double seconds = 0;
};

struct Reconstruction {
  std::vector<Eigen::Isometry3d> poses;  ///< refined T_world_camera per frame
  std::vector<FrameReport> frames;
  TsdfVolume volume;
  TriangleMesh mesh;
  double integrate_s = 0, track_s = 0, mesh_s = 0, graph_s = 0;
  int loop_candidates = 0, loop_edges = 0;  ///< full: pairs tried, and those aligned and added to the graph
  int coarsenings = 0;  ///< times the voxel size was doubled to keep within max_memory_bytes (volume.config() has it)
};

/// Reconstructs the scan. Throws InputError naming the scan when more than max_failed_fraction of its frames fail
/// to align, a frame cannot be read, or the volume does not fit max_memory_bytes even after max_coarsenings.
Reconstruction Reconstruct(const ScanReader& scan, const ReconstructConfig& config, const ProgressCallback& progress = {});

/// Writes SCAN/recon/ (poses_refined.txt, scene.ply, scene.tsdf, report.json) through SCAN/recon.partial/, replacing
/// an earlier recon/ only when complete.
void WriteReconstruction(const std::filesystem::path& scan, const Reconstruction& result, const ReconstructConfig& config);

/// Absolute trajectory error after the rigid alignment (Horn/Umeyama, no scale) of `estimate` onto `truth`, as TUM's
/// evaluate_ate: RMSE of positions (m), and the mean rotation error (degrees) after the same alignment.
struct TrajectoryError {
  double ate_rmse_m = 0;
  double mean_rotation_deg = 0;
};
TrajectoryError CompareTrajectories(const std::vector<Eigen::Isometry3d>& estimate,
                                    const std::vector<Eigen::Isometry3d>& truth);

}  // namespace keyshape::reconstruct
