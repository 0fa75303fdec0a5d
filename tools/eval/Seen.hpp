#pragma once
/// The part of an object's surface that can be seen from outside: what a scan could ever observe, and so what a
/// completion is asked to recover. A shoe's foot cavity under the vamp is surface of the true mesh that no camera
/// above the table reaches; a mug's inside, seen through its open top, is not hidden.

#include <vector>

#include <Eigen/Core>

#include "datasets/Mesh.hpp"

namespace keyshape::eval {

/// Lines of sight SeenFromAbove tries: directions spread evenly over the upper hemisphere (a Fibonacci spiral), from
/// kSightMinElevationDeg above the horizontal to straight up.
inline constexpr int kSightDirections = 64;
inline constexpr double kSightMinElevationDeg = 2.0;

/// For each of `points` (on or near the surface of the closed `mesh`, in a frame whose z is up from the table at
/// z = 0), whether a straight line from it along one of the kSightDirections leaves without crossing the mesh: the
/// point is seen from outside, above the table. Lines start 0.1 mm from the point, so a point's own triangle does
/// not hide it. An empty mesh hides nothing.
std::vector<bool> SeenFromAbove(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& points);

/// The points of `points` that SeenFromAbove keeps, in their order.
std::vector<Eigen::Vector3f> SeenPoints(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& points);

}  // namespace keyshape::eval
