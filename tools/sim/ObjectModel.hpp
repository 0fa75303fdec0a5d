#pragma once
/// What a category generator produces: one object instance in its own frame, with its semantic keypoints.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "datasets/Mesh.hpp"

namespace keyshape::sim {

/// A named semantic keypoint (kPAM), in the object frame, metres.
struct Keypoint {
  std::string name;
  Eigen::Vector3d position;
};

/// One sampled parameter of a category: its name, range and unit, as docs/scans.md's tables list it.
struct ParameterRange {
  std::string name;
  double min = 0;
  double max = 0;
  std::string unit;         ///< "m", "rad", "" (ratio), "choice"
  std::string description;
};

/// An object instance. Object frame: z up, the object resting on the plane z = 0, origin below its centre
/// (mug: on the axis; shoe: under the sole, x from heel to toe). The mesh is closed, outward-facing, and carries
/// per-vertex colours.
struct ObjectModel {
  std::string category;
  TriangleMesh mesh;
  std::vector<Keypoint> keypoints;
  nlohmann::json parameters;  ///< the instance's sampled parameters (metres, radians), for truth/object.json
};

}  // namespace keyshape::sim
