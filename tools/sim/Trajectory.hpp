#pragma once
/// The wrist camera's path over the object, and the pose error of the arm's kinematics.

#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "tools/sim/Random.hpp"

namespace keyshape::sim {

/// A smooth sweep over a hemisphere cap around the object, as an arm-mounted camera would fly it.
struct TrajectoryConfig {
  double min_elevation_deg = 25;   ///< above the table plane
  double max_elevation_deg = 65;
  double min_distance_m = 0.45;    ///< camera to the object's centre
  double max_distance_m = 0.70;
  double azimuth_span_deg = 300;   ///< how far around the object the sweep goes
  double azimuth_center_deg = std::numeric_limits<double>::quiet_NaN();  ///< the sweep's middle (0: from +x); NaN: random
  double look_jitter_m = 0.008;    ///< per-frame jitter of the point looked at
  double roll_jitter_deg = 1.5;    ///< per-frame rotation about the optical axis

  void Validate() const;
};

/// True T_world_camera of `frames` views of `target_world`: azimuth sweeps evenly, elevation and distance wave
/// smoothly between their limits, every view looks at the target with a small jitter.
std::vector<Eigen::Isometry3d> ScanTrajectory(const Eigen::Vector3d& target_world, int frames,
                                              const TrajectoryConfig& config, Rng& rng);

/// Error of the poses the arm reports (hand-eye calibration and joint encoder error), applied in the camera frame:
/// reported = truth * E(s), E = a constant offset, a smooth drift along the scan and per-frame jitter, scaled so
/// the RMS translation and rotation errors over the scan equal the given sizes.
struct PoseNoiseConfig {
  double translation_mm = 2.0;
  double rotation_deg = 0.3;
  void Validate() const;
};

std::vector<Eigen::Isometry3d> KinematicPoses(const std::vector<Eigen::Isometry3d>& truth,
                                              const PoseNoiseConfig& config, Rng& rng);

}  // namespace keyshape::sim
