#pragma once
/// The table: the plane objects rest on.

#include <Eigen/Core>

namespace keyshape::label {

/// Points x with normal.dot(x) + offset = 0; `normal` is unit and points up, towards the object.
struct Plane {
  Eigen::Vector3d normal{0, 0, 1};
  double offset = 0;

  double SignedDistance(const Eigen::Vector3d& x) const { return normal.dot(x) + offset; }
  Eigen::Vector3d Project(const Eigen::Vector3d& x) const { return x - SignedDistance(x) * normal; }
};

}  // namespace keyshape::label
