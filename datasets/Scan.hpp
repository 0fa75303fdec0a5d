#pragma once
/// The keyshape scan folder (docs/scans.md; its owners: docs/architecture.md): scan.json, rgb/NNNNNN.png,
/// depth/NNNNNN.png, poses.txt.
/// ScanReader streams frames one at a time; ScanWriter stages a scan in "<SCAN>.partial" and renames it
/// into place when complete, resuming a staged scan an interrupted run left behind.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"

namespace keyshape {

inline constexpr const char* kScanFormat = "keyshape-scan";
inline constexpr int kScanVersion = 1;

/// One RGBD frame: colour CV_8UC3 (BGR) registered to depth CV_32FC1 (metres, 0 = no reading).
struct RgbdFrame {
  cv::Mat color_bgr;
  cv::Mat depth_m;
};

/// scan.json "robot": the arm whose joint log (SCAN/joints.txt) gives the camera poses, with SCAN/hand_eye.json
/// (RobotScan.hpp). T_world_camera = T_world_base * FK(q) * T_flange_camera.
struct RobotInfo {
  std::string model = "iiwa14";  ///< a built-in robot, or a URDF file (name ending .urdf) inside the scan folder
  std::string base_link;         ///< "": the built-in's base, or the URDF's root link
  std::string flange_link;       ///< the link the camera is mounted on; "": the built-in's flange
  Eigen::Matrix4d T_world_base = Eigen::Matrix4d::Identity();
  bool operator==(const RobotInfo&) const = default;
};

/// The contents of scan.json.
struct ScanInfo {
  CameraIntrinsics camera;
  double depth_scale = 1000;         ///< depth PNG value per metre
  int frames = 0;
  std::string pose_source = "truth";  ///< kinematics | mocap | odometry | truth
  std::string category;               ///< object category, empty when unknown
  std::string source;                 ///< where the frames came from (importer and input), free text
  /// The instance scanned (splits follow it: every scan of one instance lands in the same split); empty: the scan
  /// folder's name. `simulate --category mesh:DIR` writes the mesh's name.
  std::string instance;
  /// A model of the scanned object, when there is one (a mesh of the user's, as LabelFusion aligns one): the mesh file,
  /// absolute or relative to the scan folder. label aligns it to the scan and carries its keypoints
  /// (MESH_STEM.keypoints.yaml beside it, frame "object") into every frame.
  std::string object_model;
  /// The grid edge (metres) the scan's category needs, when it is not a built-in one: voxelize's default extent.
  double grid_extent_m = 0;
  std::optional<RobotInfo> robot;     ///< set: the poses come from joints.txt by forward kinematics

  /// Throws std::invalid_argument when a field is out of range.
  void Validate() const;
  bool operator==(const ScanInfo&) const = default;
};

/// scan.json text of `info`.
std::string FormatScanJson(const ScanInfo& info);
/// Parses scan.json text; throws InputError naming `path` on bad JSON, missing fields, wrong format or version.
ScanInfo ParseScanJson(const std::string& text, const std::filesystem::path& path);

/// True when `scan` is a readable scan folder whose scan.json equals `info`: a rerun of the job that wrote it.
bool ScanIsUpToDate(const std::filesystem::path& scan, const ScanInfo& info);

/// Paths of frame `index` inside a scan folder.
std::filesystem::path ColorPath(const std::filesystem::path& scan, int index);
std::filesystem::path DepthPath(const std::filesystem::path& scan, int index);

/// Reads a scan folder. Opening reads scan.json and poses.txt and checks that every frame's files exist;
/// frames are decoded only when asked for, so a long scan is never held in memory.
class ScanReader {
 public:
  /// Throws InputError naming the file (and frame) that is missing or invalid.
  explicit ScanReader(const std::filesystem::path& scan);

  const std::filesystem::path& path() const { return path_; }
  const ScanInfo& info() const { return info_; }
  int size() const { return info_.frames; }
  /// T_world_camera of every frame, in frame order: poses.txt, or for a robot scan (info().robot) the forward
  /// kinematics of joints.txt with hand_eye.json.
  const std::vector<Eigen::Isometry3d>& poses() const { return poses_; }
  /// This scan with other poses (e.g. kinematics with another hand-eye calibration); `poses` has size() entries.
  ScanReader WithPoses(std::vector<Eigen::Isometry3d> poses) const;
  /// Decodes frame `index`; throws InputError when an image is corrupt or does not match the camera.
  RgbdFrame ReadFrame(int index) const;
  /// Decodes only the depth of frame `index` (CV_32F metres), for jobs that need no colour.
  cv::Mat ReadDepth(int index) const;

 private:
  void CheckFrameFiles() const;

  std::filesystem::path path_;
  ScanInfo info_;
  std::vector<Eigen::Isometry3d> poses_;
};

/// Writes a scan folder atomically: frames go to "<SCAN>.partial", and Finish() renames it to SCAN.
class ScanWriter {
 public:
  /// Starts (or resumes) staging a scan of `poses.size()` frames. A staged folder whose scan.json differs from
  /// `info` is discarded. Throws InputError when SCAN exists and `overwrite` is false.
  ScanWriter(const std::filesystem::path& scan, ScanInfo info, std::vector<Eigen::Isometry3d> poses,
             bool overwrite = false);
  ~ScanWriter();
  ScanWriter(const ScanWriter&) = delete;
  ScanWriter& operator=(const ScanWriter&) = delete;

  /// The folder being staged: files a caller adds here (e.g. a simulator's truth/) are renamed with the scan.
  const std::filesystem::path& staging_path() const { return staging_; }
  /// True when an earlier, interrupted run already staged frame `index`.
  bool HasFrame(int index) const;
  /// Writes frame `index` (each file atomically). Throws std::invalid_argument when it does not match the camera.
  void WriteFrame(int index, const RgbdFrame& frame);
  /// Writes poses.txt and scan.json and renames the staged folder to SCAN (replacing it when `overwrite`).
  void Finish();
  /// Removes the staged folder; a later run starts afresh.
  void Abandon();

 private:
  std::filesystem::path scan_;
  std::filesystem::path staging_;
  ScanInfo info_;
  std::vector<Eigen::Isometry3d> poses_;
  bool overwrite_ = false;
  bool done_ = false;
};

}  // namespace keyshape
