#pragma once
/// A model of the scanned object (scan.json's object_model: a mesh of the user's, or of a category folder) aligned to
/// the label's closed mesh, so that the model's own keypoints (annotated once per mesh, in its frame and units) land
/// in the scan: LabelFusion's model alignment, without the clicks. The alignment is a similarity (scale, rotation,
/// translation): the model's units and its up axis need not be known, and a category's meshes may be scaled.
///
/// Method: both surfaces sampled by area; first guesses turned about the vertical every 15 degrees when the model's
/// up axis is known (its keypoints file's `up`), else one for each of the 24 ways to match the two point sets'
/// principal axes (the cube's rotations); the scale from their RMS radii; a few rounds of ICP with scale (Umeyama,
/// nearest points both ways on the exact surfaces, CGAL AABB trees, the farthest pairs trimmed) from every guess;
/// the three best refined; the best by the mean distance both ways (capped, so an unmatched part counts) kept.

#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "datasets/Mesh.hpp"

namespace keyshape::label {

struct ModelFit {
  double scale = 1;                                         ///< world metres per model unit
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();          ///< model axes to world
  Eigen::Vector3d t = Eigen::Vector3d::Zero();              ///< world = scale * R * model + t
  double rms_m = 0;     ///< RMS distance between the surfaces over the kept (untrimmed) pairs, both ways
  double within_5mm = 0;  ///< share of the object's surface samples within 5 mm of the aligned model
  Eigen::Vector3d Apply(const Eigen::Vector3d& model) const { return scale * (R * model) + t; }
};

/// The vertical of both: the model's up axis (its frame) and the world's (the table's normal).
struct Upright {
  Eigen::Vector3d model, world;
};

/// `model` (its own frame and units) aligned onto `object_world` (the label's closed mesh, world frame), its first
/// guesses upright when `up` is given. Throws std::invalid_argument when either mesh has no area.
ModelFit FitModel(const TriangleMesh& model, const TriangleMesh& object_world, const std::optional<Upright>& up = {});

}  // namespace keyshape::label
