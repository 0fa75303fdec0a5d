#pragma once
/// `keyshape simulate`: scans of random tabletop scenes by a simulated arm-mounted RGBD camera, in the scan
/// folder format of a real capture, with the truth the pipeline never reads in SCAN/truth/.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "datasets/Camera.hpp"
#include "datasets/Progress.hpp"
#include "datasets/Robot.hpp"
#include "datasets/Settings.hpp"
#include "tools/sim/Arm.hpp"
#include "tools/sim/MeshObject.hpp"
#include "tools/sim/ObjectModel.hpp"
#include "tools/sim/Scene.hpp"
#include "tools/sim/SensorNoise.hpp"
#include "tools/sim/Trajectory.hpp"

namespace keyshape::sim {

/// A noise model in settings and fingerprints: its name.
inline void to_json(nlohmann::json& json, NoiseModel model) { json = NoiseModelName(model); }

struct SimulateConfig {
  std::string category = "mug";  ///< mug | shoe | mesh:PATH
  MeshObjectConfig mesh;         ///< scale, up axis and category of mesh:PATH (the path comes from `category`)
  int scenes = 1;
  int frames = 40;
  uint64_t seed = 0;
  int width = 640;
  int height = 480;
  NoiseModel noise = NoiseModel::kKinect;
  PoseNoiseConfig pose_noise;
  bool background_scan = false;  ///< also scan each scene without its object, into "<scan>_background"
  SceneConfig scene;
  TrajectoryConfig trajectory;
  /// "fixed": every scene follows `trajectory` with `frames` frames. "varied": each scene draws its own path within
  /// kVariedViewpoints and from a third to twice `frames` frames (DrawViewpoints), the same for the same seed.
  std::string viewpoints = "fixed";
  ArmConfig arm;                 ///< a robot: the camera rides on its wrist, the scans log joints (pose_noise unused)
  int threads = 0;               ///< frames rendered at once; 0: one per core

  /// Every setting once (datasets/Settings.hpp). Their FingerprintJson, with the scene's index, is a scan's settings
  /// hash in scan.json's source: a rerun with other settings is never mistaken for an up-to-date scan.
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  /// Throws std::invalid_argument naming the bad value.
  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    constexpr bool kLater = true;
    constexpr SettingCheck kPositive = SettingCheck::kPositive, kNonNegative = SettingCheck::kNonNegative;
    v(Setting{.key = "category", .flag = "--category", .help = "mug, shoe, or mesh:PATH (any mesh assimp reads)"},
      c.category);
    v(Setting{.key = "scenes", .flag = "--scenes", .help = "Scenes (one scan each)", .min = 1, .max = 100000,
              .fingerprint = false},  // each scan's own settings have its index instead
      c.scenes);
    v(Setting{.key = "frames", .flag = "--frames", .help = "Frames per scan", .min = 1, .max = 100000}, c.frames);
    v(Setting{.key = "seed", .flag = "--seed", .help = "Random seed: the same seed gives the same bytes"}, c.seed);
    v(Setting{.key = "width", .flag = "--width", .help = "Image width in pixels", .min = 16, .max = 4096}, c.width);
    v(Setting{.key = "height", .flag = "--height", .help = "Image height in pixels", .min = 16, .max = 4096},
      c.height);
    v(Setting{.key = "noise"}, c.noise);  // --noise: by name (ParseNoiseModel)
    v(Setting{.key = "pose_noise_mm", .flag = "--pose-noise-mm", .help = "RMS translation error of the reported poses",
              .check = kNonNegative},
      c.pose_noise.translation_mm);
    v(Setting{.key = "pose_noise_deg", .flag = "--pose-noise-deg", .help = "RMS rotation error of the reported poses",
              .check = kNonNegative},
      c.pose_noise.rotation_deg);
    const char* trajectory = "trajectory";
    v(Setting{.key = "min_elevation_deg", .flag = "--min-elevation", .help = "Lowest view above the table plane, degrees",
              .min = 1, .max = 88, .group = trajectory},
      c.trajectory.min_elevation_deg);
    v(Setting{.key = "max_elevation_deg", .flag = "--max-elevation",
              .help = "Highest view above the table plane, degrees (high views see into a mug's cavity)", .min = 1,
              .max = 88, .group = trajectory},
      c.trajectory.max_elevation_deg);
    v(Setting{.key = "min_distance_m", .group = trajectory}, c.trajectory.min_distance_m);
    v(Setting{.key = "max_distance_m", .group = trajectory}, c.trajectory.max_distance_m);
    v(Setting{.key = "azimuth_span_deg", .group = trajectory}, c.trajectory.azimuth_span_deg);
    v(Setting{.key = "look_jitter_m", .group = trajectory}, c.trajectory.look_jitter_m);
    v(Setting{.key = "roll_jitter_deg", .group = trajectory}, c.trajectory.roll_jitter_deg);
    v(Setting{.key = "azimuth_center_deg", .added_later = kLater}, c.trajectory.azimuth_center_deg);
    v(Setting{.key = "viewpoints", .flag = "--viewpoints",
              .help = "fixed: every scene's path from the trajectory settings; varied: each scene draws its elevations "
                      "(10-80 deg), distances (0.45-0.9 m), sweep (120-360 deg) and frames (a third to twice --frames)",
              .choices = {"fixed", "varied"}, .added_later = kLater},
      c.viewpoints);
    // The arm's settings count when there is an arm: its robot switches the group on.
    const char* arm = "arm";
    v(Setting{.key = "robot", .flag = "--robot",
              .help = "Carry the camera on this arm's wrist (iiwa14): scans log joints.txt + hand_eye.json, poses by "
                      "forward kinematics; each view reached by inverse kinematics",
              .choices = KinematicChain::BuiltinNames(), .show_default = false, .added_later = kLater, .group = arm},
      c.arm.robot);
    v(Setting{.key = "hand_eye_error_mm", .flag = "--hand-eye-error-mm",
              .help = "--robot: translation error of the recorded hand-eye", .min = 0, .max = 100,
              .added_later = kLater, .group = arm},
      c.arm.hand_eye_error_mm);
    v(Setting{.key = "hand_eye_error_deg", .flag = "--hand-eye-error-deg",
              .help = "--robot: rotation error of the recorded hand-eye", .min = 0, .max = 30, .added_later = kLater,
              .group = arm},
      c.arm.hand_eye_error_deg);
    v(Setting{.key = "joint_noise_deg", .flag = "--joint-noise-deg",
              .help = "--robot: encoder noise (std. dev.) of each joint angle", .min = 0, .max = 5,
              .added_later = kLater, .group = arm},
      c.arm.joint_noise_deg);
    v(Setting{.key = "arm_base_x", .added_later = kLater, .group = arm}, c.arm.base_world.x());
    v(Setting{.key = "arm_base_y", .added_later = kLater, .group = arm}, c.arm.base_world.y());
    v(Setting{.key = "arm_base_z", .added_later = kLater, .group = arm}, c.arm.base_world.z());
    v(Setting{.key = "background_scan", .flag = "--background-scan",
              .help = "Also scan each scene without its object (<scan>_background)",
              .fingerprint = false},  // ... and whether it is a background scan
      c.background_scan);
    v(Setting{.key = "table_length_m", .added_later = kLater}, c.scene.table_length_m);
    v(Setting{.key = "table_width_m", .added_later = kLater}, c.scene.table_width_m);
    v(Setting{.key = "table_height_m", .added_later = kLater}, c.scene.table_height_m);
    v(Setting{.key = "workspace_half_m"}, c.scene.workspace_half_m);
    v(Setting{.key = "distractors", .flag = "--distractors", .help = "Boxes and cylinders around the object", .min = 0,
              .max = 20},
      c.scene.distractors);
    v(Setting{.key = "mesh_path", .fingerprint = false}, c.mesh.path);  // mesh:PATH's path, set from the category
    v(Setting{.key = "mesh_scale", .flag = "--mesh-scale",
              .help = "mesh:PATH: multiplies positions (0.01 for centimetres)", .check = kPositive},
      c.mesh.scale);
    v(Setting{.key = "mesh_scale_jitter", .flag = "--mesh-scale-jitter",
              .help = "mesh:PATH: each scene scales its mesh by U[1-J, 1+J]", .check = kNonNegative,
              .added_later = kLater},
      c.mesh.scale_jitter);
    v(Setting{.key = "mesh_up", .flag = "--mesh-up", .help = "mesh:PATH: the mesh axis that points up",
              .choices = {"x", "y", "z", "-x", "-y", "-z"}},
      c.mesh.up_axis);
    v(Setting{.key = "mesh_category", .flag = "--mesh-category", .help = "mesh:PATH: category written to scan.json"},
      c.mesh.category);
    v(Setting{.key = "threads", .flag = "--threads", .help = "Frames rendered at once (0: one per core)",
              .check = kNonNegative, .fingerprint = false, .show_default = false},
      c.threads);
  }
};


/// The bounds of --viewpoints varied: a scene's elevation band lies in [10, 80] degrees and spans at least 10, its
/// distance band in [0.45, 0.9] m (Kinect-like sensors read nothing nearer than about 0.4 m) and spans at least
/// 0.05, its sweep in [120, 360] degrees.
struct ViewpointRanges {
  double min_elevation_deg = 10, max_elevation_deg = 80, min_elevation_span_deg = 10;
  double min_distance_m = 0.45, max_distance_m = 0.9, min_distance_span_m = 0.05;
  double min_sweep_deg = 120, max_sweep_deg = 360;
};
inline constexpr ViewpointRanges kVariedViewpoints{};

/// Scene `index`'s own settings: `config` itself for fixed viewpoints; for varied ones its trajectory and frames
/// drawn within kVariedViewpoints from the seed and the index alone (so a scene keeps its path when scenes are added).
SimulateConfig DrawViewpoints(const SimulateConfig& config, int index);

/// Everything that changes scene `index`'s bytes (the fingerprinted settings of SimulateConfig::Visit), as JSON text:
/// its hash goes into scan.json's source, so that a rerun with other settings is never mistaken for an up-to-date
/// scan, nor resumed into one.
std::string SceneSettings(const SimulateConfig& config, int index, bool background);

/// `config` with the camera on `robot`'s wrist: its reachable path (ArmTrajectory), the objects at the scan spot, and a
/// RealSense D4xx (0.2 m minimum range: the Kinect model's 0.4 m would not see an object 0.3 m away).
SimulateConfig WithArm(SimulateConfig config, const std::string& robot);

/// The simulated sensor: 525 px focal length at 640 px width (Kinect-like, 62 degrees across), scaled to the size.
CameraIntrinsics SimulatedCamera(int width, int height);

/// Folder name of scene `index` under the output folder, e.g. "mug_0003".
std::string SceneName(const SimulateConfig& config, int index);

/// Draws one object of the category ("mug", "shoe"); for mesh:PATH loads the mesh (no randomness).
ObjectModel MakeObject(const SimulateConfig& config, Rng& rng);

/// The grid edge a category of meshes needs (scan.json's grid_extent_m for one without a built-in grid): the largest
/// bounding-box diagonal at the largest jittered scale, over 0.85 (the grid's front margin), up to whole centimetres.
double MeshGridExtent(const std::vector<ObjectModel>& objects, double scale_jitter);

/// `simulate --export-meshes DIR`: instead of scanning, each scene's object (the instance its scan would hold, at its
/// origin) as DIR/NAME.ply with DIR/NAME.keypoints.yaml (frame object, metres): a category folder for mesh:DIR.
/// Returns the meshes written.
std::vector<std::filesystem::path> ExportMeshes(const SimulateConfig& config, const std::filesystem::path& out);

struct SimulateResult {
  std::vector<std::filesystem::path> scans;  ///< every scan folder of the run, in order
  int scans_up_to_date = 0;                  ///< left as they were: an earlier run with the same settings wrote them
  int frames_resumed = 0;                    ///< frames an interrupted run had staged
};

/// Writes config.scenes scans (and their backgrounds) into `out`. Same config, same bytes. A scan that exists
/// with the same settings is kept; with different settings it is an InputError unless `overwrite`.
SimulateResult Simulate(const SimulateConfig& config, const std::filesystem::path& out, bool overwrite = false,
                        const ProgressCallback& progress = {});

}  // namespace keyshape::sim
