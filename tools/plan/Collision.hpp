#pragma once
/// Collision checks with FCL (the library MoveIt and Drake's proximity engine use): rigid bodies made of boxes,
/// spheres, capsules and triangle meshes (as OBBRSS bounding-volume trees), checked against a Scene's shapes. FCL
/// decides whether two bodies touch; a contact counts when they overlap by more than a tolerance. The depth of a
/// mesh in a scene's box, sphere, cylinder or capsule is its deepest vertex's (the shape's exact signed distance:
/// FCL's own depths of triangle contacts are off by a millimetre or more); of two primitives, FCL's; meshes against
/// meshes have no depth, so any overlap of two meshes counts.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <fcl/fcl.h>

#include "datasets/Mesh.hpp"
#include "tools/plan/Scene.hpp"

namespace keyshape::plan {

/// A rigid body: named parts in the body's frame.
struct Body {
  struct Part {
    std::string name;
    std::shared_ptr<fcl::CollisionGeometryd> geometry;
    Eigen::Isometry3d T_body_part = Eigen::Isometry3d::Identity();
    bool mesh = false;
  };
  std::string name;
  std::vector<Part> parts;

  void AddBox(const std::string& part, const Eigen::Isometry3d& T_body_part, const Eigen::Vector3d& size);
  void AddSphere(const std::string& part, const Eigen::Vector3d& centre, double radius_m);
  /// A capsule from `a` to `b` (the axis, caps beyond them) of radius `radius_m`.
  void AddCapsule(const std::string& part, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius_m);
  /// A triangle mesh, vertices in the body's frame; nothing for an empty mesh.
  void AddMesh(const std::string& part, const TriangleMesh& mesh);
  /// The part of `shape` (placed by its T_world_shape, read as T_body_part).
  void AddShape(const Shape& shape);
  bool empty() const { return parts.empty(); }
};

/// Where two bodies touch: the part of the moving body, the shape of the scene, a point of the contact (world
/// frame), and how deep the surfaces overlap (NaN for mesh against mesh).
struct Contact {
  std::string part, shape;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double depth_m = 0;
};

/// What a check skips: the supports (for a held object lowered onto them), and named shapes.
struct CheckOptions {
  bool skip_supports = false;
  double tolerance_m = 0;  ///< overlaps up to this depth are not collisions
};

/// The scene's shapes as FCL objects, with their bounding boxes, for repeated checks of moving bodies.
class CollisionScene {
 public:
  explicit CollisionScene(const Scene& scene);
  /// Adds a body standing still in the scene (the object on the table before it is grasped), named `body.name`.
  void AddObstacle(const Body& body, const Eigen::Isometry3d& T_world_body);
  /// Removes the obstacles added with AddObstacle.
  void ClearObstacles();

  /// The first contact of `body` at `T_world_body` deeper than options.tolerance_m, or nullopt.
  std::optional<Contact> Collide(const Body& body, const Eigen::Isometry3d& T_world_body,
                                 const CheckOptions& options) const;
  /// The smallest signed distance between `body` and the shapes the options keep (negative: the depth of overlap),
  /// capped at `cap_m` (shapes farther than that are not measured).
  double Clearance(const Body& body, const Eigen::Isometry3d& T_world_body, const CheckOptions& options,
                   double cap_m = 0.1) const;

  /// The signed distance of `point_world` to the scene's analytic shapes (box, sphere, cylinder, capsule; meshes are
  /// not measured), skipping supports when asked: the smooth penalty of the kPAM action.
  template <typename T>
  T SignedDistance(const Eigen::Matrix<T, 3, 1>& point_world, bool skip_supports, double cap_m) const;

  const Scene& scene() const { return scene_; }

 private:
  struct Entry {
    std::string name;
    bool support = false, mesh = false;
    std::shared_ptr<fcl::CollisionGeometryd> geometry;
    std::unique_ptr<fcl::CollisionObjectd> object;
    const Shape* shape = nullptr;  ///< the scene's analytic shape (its depth is measured exactly); null otherwise
  };
  Scene scene_;
  std::vector<Entry> entries_;
  size_t scene_entries_ = 0;
};

/// The FCL geometry of a scene shape (meshes as OBBRSS trees).
std::shared_ptr<fcl::CollisionGeometryd> ShapeGeometry(const Shape& shape);

// ---- the analytic signed distance, for plain doubles and Ceres' jets alike.

/// The signed distance of `p`, in the shape's own frame, to an analytic shape (a mesh: 1e9).
template <typename T>
T LocalSignedDistance(const Shape& shape, const Eigen::Matrix<T, 3, 1>& p) {
  using std::abs, std::max, std::min, std::sqrt;
  const auto length = [](const T& x, const T& y, const T& z) {
    const T squared = x * x + y * y + z * z;
    return squared > T(0) ? sqrt(squared) : T(0);
  };
  switch (shape.kind) {
    case Shape::Kind::kBox: {
      const Eigen::Matrix<T, 3, 1> q(abs(p.x()) - T(shape.size.x() / 2), abs(p.y()) - T(shape.size.y() / 2),
                                     abs(p.z()) - T(shape.size.z() / 2));
      const T zero(0);
      const T outside = length(max(q.x(), zero), max(q.y(), zero), max(q.z(), zero));
      return outside + min(max(q.x(), max(q.y(), q.z())), zero);
    }
    case Shape::Kind::kSphere:
      return length(p.x(), p.y(), p.z()) - T(shape.radius_m);
    case Shape::Kind::kCapsule: {
      const T h(shape.length_m / 2);
      const T z = p.z() > h ? p.z() - h : (p.z() < -h ? p.z() + h : T(0));
      return length(p.x(), p.y(), z) - T(shape.radius_m);
    }
    case Shape::Kind::kCylinder: {
      const T radial = length(p.x(), p.y(), T(0)) - T(shape.radius_m), axial = abs(p.z()) - T(shape.length_m / 2);
      const T zero(0);
      return min(max(radial, axial), zero) + length(max(radial, zero), max(axial, zero), zero);
    }
    case Shape::Kind::kMesh:
      break;
  }
  return T(1e9);
}

template <typename T>
T ShapeSignedDistance(const Shape& shape, const Eigen::Matrix<T, 3, 1>& point_world) {
  return LocalSignedDistance(shape, Eigen::Matrix<T, 3, 1>(shape.T_world_shape.inverse().cast<T>() * point_world));
}

template <typename T>
T CollisionScene::SignedDistance(const Eigen::Matrix<T, 3, 1>& point_world, bool skip_supports, double cap_m) const {
  T best(cap_m);
  for (const Shape& shape : scene_.shapes) {
    if ((skip_supports && shape.support) || shape.kind == Shape::Kind::kMesh) continue;
    const T d = ShapeSignedDistance(shape, point_world);
    if (d < best) best = d;
  }
  return best;
}

}  // namespace keyshape::plan
