#pragma once
/// Camera placement helpers for the simulator.

#include <Eigen/Geometry>

namespace keyshape::sim {

/// T_world_camera of a camera at `eye` looking at `target` (OpenCV axes: z forward, x right, y down), with the image's
/// up direction as close to `up_world` as possible. Requires eye != target and the view not parallel to up_world.
inline Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                                const Eigen::Vector3d& up_world = Eigen::Vector3d::UnitZ()) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(up_world).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << x, y, z;
  T.translation() = eye;
  return T;
}

}  // namespace keyshape::sim
