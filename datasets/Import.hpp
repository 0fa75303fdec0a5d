#pragma once
/// `keyshape scan import`: RGBD sequences in the layouts users already have (TUM RGB-D, 7-Scenes,
/// Redwood/Open3D) converted to a keyshape scan folder.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Progress.hpp"
#include "datasets/Scan.hpp"

namespace keyshape {

/// What to import and how to read it. Files named relative to `input` unless absolute.
struct ImportConfig {
  std::string format;                               ///< tum | 7scenes | redwood
  std::filesystem::path input;                      ///< the sequence folder
  std::optional<std::array<double, 4>> intrinsics;  ///< fx, fy, cx, cy in pixels; overrides any camera file
  std::filesystem::path camera_file;  ///< TUM: OpenCV/ORB-SLAM YAML; 7scenes: 3x3 text; redwood: Open3D JSON
  std::optional<double> depth_scale;  ///< depth PNG value per metre; default: the format's (5000 TUM, else 1000)
  std::filesystem::path poses_file;   ///< TUM: groundtruth.txt; redwood: trajectory.log (defaults)
  std::string associate = "timestamp";  ///< TUM: timestamp (associate.py) | index (k-th line with k-th line)
  double max_time_difference_s = 0.02;  ///< TUM association tolerance, associate.py's default
  std::string pose_source;              ///< default: mocap for TUM, odometry otherwise
  std::string category;

  /// Throws std::invalid_argument for an unknown format or association, or out-of-range numbers.
  void Validate() const;
};

/// One source frame: its files and its pose.
struct ImportedFrame {
  std::filesystem::path color;
  std::filesystem::path depth;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

/// The import worked out from the source's lists, poses and camera, before any image is converted.
struct ImportPlan {
  ScanInfo info;                     ///< depth_scale = the source's, so depth is copied without loss
  std::vector<ImportedFrame> frames;
  std::vector<std::string> notes;    ///< what the user should know (frames skipped by association, ...)
  bool max_depth_is_invalid = false; ///< 7-Scenes marks missing depth with 65535, not 0
};

/// Reads the source's lists, poses and camera. Throws InputError naming the source file that is wrong.
ImportPlan PlanImport(const ImportConfig& config);

/// What ImportScan did.
struct ImportResult {
  int frames_written = 0;
  int frames_resumed = 0;    ///< already staged by an interrupted run
  bool up_to_date = false;   ///< `out` already held this import; nothing was done
};

/// Converts the planned frames into the scan folder `out`, staged and renamed into place (ScanWriter).
/// A rerun of a finished import is a no-op; a rerun after an interruption resumes. On bad input the staged
/// folder is removed and `out` is untouched. Throws InputError naming the file and frame.
ImportResult ImportScan(const ImportPlan& plan, const std::filesystem::path& out, bool overwrite = false,
                        const ProgressCallback& progress = {});

}  // namespace keyshape
