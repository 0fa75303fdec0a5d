#pragma once
/// `keyshape simulate`: scans of random tabletop scenes by a simulated arm-mounted RGBD camera, in the scan
/// folder format of a real capture, with the truth the pipeline never reads in SCAN/truth/.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "datasets/Camera.hpp"
#include "datasets/Progress.hpp"
#include "tools/sim/Arm.hpp"
#include "tools/sim/MeshObject.hpp"
#include "tools/sim/ObjectModel.hpp"
#include "tools/sim/Scene.hpp"
#include "tools/sim/SensorNoise.hpp"
#include "tools/sim/Trajectory.hpp"

namespace keyshape::sim {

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
  ArmConfig arm;                 ///< a robot: the camera rides on its wrist, the scans log joints (pose_noise unused)
  int threads = 0;               ///< frames rendered at once; 0: one per core

  /// Throws std::invalid_argument naming the bad value.
  void Validate() const;
};

/// `config` with the camera on `robot`'s wrist: its reachable path (ArmTrajectory), the objects at the scan spot, and a
/// RealSense D4xx (0.2 m minimum range: the Kinect model's 0.4 m would not see an object 0.3 m away).
SimulateConfig WithArm(SimulateConfig config, const std::string& robot);

/// The simulated sensor: 525 px focal length at 640 px width (Kinect-like, 62 degrees across), scaled to the size.
CameraIntrinsics SimulatedCamera(int width, int height);

/// Folder name of scene `index` under the output folder, e.g. "mug_0003".
std::string SceneName(const SimulateConfig& config, int index);

/// Draws one object of the category ("mug", "shoe"); for mesh:PATH loads the mesh (no randomness).
ObjectModel MakeObject(const SimulateConfig& config, Rng& rng);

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
