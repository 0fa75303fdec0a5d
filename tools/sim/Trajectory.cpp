#include "tools/sim/Trajectory.hpp"

#include <cmath>
#include <numbers>

#include "datasets/Error.hpp"
#include "tools/sim/Camera.hpp"

namespace keyshape::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180;

/// A random smooth function on s in [0, 1] with values in [-1, 1]: two low-frequency sinusoids.
struct Wave {
  double f1, p1, f2, p2, mix;
  explicit Wave(Rng& rng)
      : f1(rng.Uniform(0.5, 1.5)), p1(rng.Uniform(0, 2 * kPi)), f2(rng.Uniform(1.5, 3.0)), p2(rng.Uniform(0, 2 * kPi)),
        mix(rng.Uniform(0, 0.35)) {}
  double operator()(double s) const {
    return (1 - mix) * std::sin(2 * kPi * f1 * s + p1) + mix * std::sin(2 * kPi * f2 * s + p2);
  }
};

/// The 6-vector (translation, rotation vector) error of each frame before scaling.
std::vector<Eigen::Matrix<double, 6, 1>> RawErrors(int frames, Rng& rng) {
  Eigen::Matrix<double, 6, 1> offset;
  for (int k = 0; k < 6; ++k) offset[k] = rng.Normal();
  std::vector<Wave> drift;
  for (int k = 0; k < 6; ++k) drift.emplace_back(rng);
  std::vector<Eigen::Matrix<double, 6, 1>> errors(frames);
  for (int i = 0; i < frames; ++i) {
    const double s = frames > 1 ? static_cast<double>(i) / (frames - 1) : 0;
    for (int k = 0; k < 6; ++k) errors[i][k] = offset[k] + 0.8 * drift[k](s) + 0.25 * rng.Normal();
  }
  return errors;
}

double Rms(const std::vector<Eigen::Matrix<double, 6, 1>>& errors, int first) {
  double sum = 0;
  for (const auto& e : errors) sum += e.segment<3>(first).squaredNorm();
  return std::sqrt(sum / static_cast<double>(errors.size()));
}

}  // namespace

void TrajectoryConfig::Validate() const {
  KS_THROW_UNLESS(min_elevation_deg > 0 && min_elevation_deg <= max_elevation_deg && max_elevation_deg < 89,
                  min_elevation_deg, max_elevation_deg);
  KS_THROW_UNLESS(min_distance_m > 0.05 && min_distance_m <= max_distance_m, min_distance_m, max_distance_m);
  KS_THROW_UNLESS(azimuth_span_deg > 0 && azimuth_span_deg <= 360, azimuth_span_deg);
  KS_THROW_UNLESS(!std::isinf(azimuth_center_deg), azimuth_center_deg);
  KS_THROW_UNLESS(look_jitter_m >= 0 && roll_jitter_deg >= 0, look_jitter_m, roll_jitter_deg);
}

void PoseNoiseConfig::Validate() const {
  KS_THROW_UNLESS(std::isfinite(translation_mm) && translation_mm >= 0, translation_mm);
  KS_THROW_UNLESS(std::isfinite(rotation_deg) && rotation_deg >= 0, rotation_deg);
}

std::vector<Eigen::Isometry3d> ScanTrajectory(const Eigen::Vector3d& target_world, int frames,
                                              const TrajectoryConfig& config, Rng& rng) {
  config.Validate();
  KS_THROW_UNLESS(frames > 0, frames);
  const double span = config.azimuth_span_deg * kDeg;
  double azimuth0 = rng.Uniform(0, 2 * kPi);  // drawn either way: the rest of the path stays the same
  if (std::isfinite(config.azimuth_center_deg)) azimuth0 = config.azimuth_center_deg * kDeg - 0.5 * span;
  const Wave elevation_wave(rng), distance_wave(rng);
  const double e_mid = 0.5 * (config.min_elevation_deg + config.max_elevation_deg) * kDeg,
               e_amp = 0.5 * (config.max_elevation_deg - config.min_elevation_deg) * kDeg;
  const double d_mid = 0.5 * (config.min_distance_m + config.max_distance_m),
               d_amp = 0.5 * (config.max_distance_m - config.min_distance_m);
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < frames; ++i) {
    const double s = frames > 1 ? static_cast<double>(i) / (frames - 1) : 0;
    const double azimuth = azimuth0 + span * s, elevation = e_mid + e_amp * elevation_wave(s);
    const double distance = d_mid + d_amp * distance_wave(s);
    const Eigen::Vector3d eye = target_world + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                                          std::cos(elevation) * std::sin(azimuth),
                                                                          std::sin(elevation));
    const Eigen::Vector3d look = target_world + config.look_jitter_m * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    Eigen::Isometry3d pose = LookAt(eye, look);
    pose.linear() = pose.linear() * Eigen::AngleAxisd(config.roll_jitter_deg * kDeg * rng.Normal(),
                                                      Eigen::Vector3d::UnitZ()).toRotationMatrix();
    poses.push_back(pose);
  }
  return poses;
}

std::vector<Eigen::Isometry3d> KinematicPoses(const std::vector<Eigen::Isometry3d>& truth,
                                              const PoseNoiseConfig& config, Rng& rng) {
  config.Validate();
  const auto errors = RawErrors(static_cast<int>(truth.size()), rng);
  const double t_scale = Rms(errors, 0) > 0 ? 1e-3 * config.translation_mm / Rms(errors, 0) : 0;
  const double r_scale = Rms(errors, 3) > 0 ? config.rotation_deg * kDeg / Rms(errors, 3) : 0;
  std::vector<Eigen::Isometry3d> reported;
  for (size_t i = 0; i < truth.size(); ++i) {
    Eigen::Isometry3d error = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d rotation = r_scale * errors[i].segment<3>(3);
    if (rotation.norm() > 0) error.linear() = Eigen::AngleAxisd(rotation.norm(), rotation.normalized()).toRotationMatrix();
    error.translation() = t_scale * errors[i].head<3>();
    reported.push_back(truth[i] * error);
  }
  return reported;
}

}  // namespace keyshape::sim
