#include "tools/plan/Collision.hpp"

#include <cmath>
#include <limits>

namespace keyshape::plan {

namespace {

fcl::Transform3d ToFcl(const Eigen::Isometry3d& T) {
  fcl::Transform3d out = fcl::Transform3d::Identity();
  out.linear() = T.linear();
  out.translation() = T.translation();
  return out;
}

/// A mesh's bounding-volume tree whose local box is computed once: FCL's CollisionObject recomputes it, a pass over
/// every vertex, each time one is made, and Collide makes one for every configuration it checks (a fifth of eval's
/// time on the shoe demo). The vertices never change after MeshGeometry, so the first box stays right; the flag is
/// set there, before the geometry is shared between threads.
class MeshTree final : public fcl::BVHModel<fcl::OBBRSSd> {
 public:
  void computeLocalAABB() override {
    if (boxed_) return;
    fcl::BVHModel<fcl::OBBRSSd>::computeLocalAABB();
    boxed_ = true;
  }

 private:
  bool boxed_ = false;
};

std::shared_ptr<fcl::CollisionGeometryd> MeshGeometry(const TriangleMesh& mesh) {
  auto model = std::make_shared<MeshTree>();
  std::vector<fcl::Vector3d> vertices;
  vertices.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) vertices.push_back(v.cast<double>());
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) triangles.emplace_back(t[0], t[1], t[2]);
  model->beginModel(static_cast<int>(triangles.size()), static_cast<int>(vertices.size()));
  model->addSubModel(vertices, triangles);
  model->endModel();
  model->computeLocalAABB();
  return model;
}

bool Overlap(const fcl::AABBd& a, const fcl::AABBd& b, double margin) {
  return (a.min_.array() - margin <= b.max_.array()).all() && (b.min_.array() - margin <= a.max_.array()).all();
}

/// The deepest overlap of `moving` (a body's part; `mesh` when it is a triangle mesh) with a scene entry, or nullopt
/// when they do not touch. A mesh in an analytic shape: its deepest vertex by the shape's signed distance. Otherwise
/// the deepest of FCL's contacts (for two meshes: no depth, NaN).
std::optional<Contact> Deepest(const fcl::CollisionObjectd& moving, bool mesh, const fcl::CollisionObjectd& fixed,
                               const Shape* shape, bool fixed_mesh) {
  fcl::CollisionRequestd first(1, true);
  fcl::CollisionResultd touching;
  fcl::collide(&moving, &fixed, first, touching);
  if (!touching.isCollision()) return std::nullopt;
  Contact deepest{.point = touching.getContact(0).pos, .depth_m = std::numeric_limits<double>::quiet_NaN()};
  if (mesh && fixed_mesh) return deepest;
  if (mesh && shape && shape->kind != Shape::Kind::kMesh) {
    const auto& model = static_cast<const fcl::BVHModel<fcl::OBBRSSd>&>(*moving.collisionGeometry());
    const Eigen::Isometry3d T(moving.getTransform().matrix());
    deepest.depth_m = 0;
    for (int i = 0; i < model.num_vertices; ++i) {
      const Eigen::Vector3d p = T * model.vertices[i];
      const double depth = -ShapeSignedDistance(*shape, p);
      if (depth > deepest.depth_m) deepest.depth_m = depth, deepest.point = p;
    }
    return deepest;
  }
  fcl::CollisionRequestd all(1 << 16, true);
  fcl::CollisionResultd result;
  fcl::collide(&moving, &fixed, all, result);
  for (size_t i = 0; i < result.numContacts(); ++i) {
    const auto& c = result.getContact(i);
    if (i == 0 || c.penetration_depth > deepest.depth_m) deepest.point = c.pos, deepest.depth_m = c.penetration_depth;
  }
  return deepest;
}

}  // namespace

std::shared_ptr<fcl::CollisionGeometryd> ShapeGeometry(const Shape& shape) {
  std::shared_ptr<fcl::CollisionGeometryd> geometry;
  switch (shape.kind) {
    case Shape::Kind::kBox:
      geometry = std::make_shared<fcl::Boxd>(shape.size);
      break;
    case Shape::Kind::kSphere:
      geometry = std::make_shared<fcl::Sphered>(shape.radius_m);
      break;
    case Shape::Kind::kCylinder:
      geometry = std::make_shared<fcl::Cylinderd>(shape.radius_m, shape.length_m);
      break;
    case Shape::Kind::kCapsule:
      geometry = std::make_shared<fcl::Capsuled>(shape.radius_m, shape.length_m);
      break;
    case Shape::Kind::kMesh:
      return MeshGeometry(*shape.mesh);
  }
  geometry->computeLocalAABB();
  return geometry;
}

void Body::AddBox(const std::string& part, const Eigen::Isometry3d& T_body_part, const Eigen::Vector3d& size) {
  auto box = std::make_shared<fcl::Boxd>(size);
  box->computeLocalAABB();
  parts.push_back({part, box, T_body_part, false});
}

void Body::AddSphere(const std::string& part, const Eigen::Vector3d& centre, double radius_m) {
  auto sphere = std::make_shared<fcl::Sphered>(radius_m);
  sphere->computeLocalAABB();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = centre;
  parts.push_back({part, sphere, T, false});
}

void Body::AddCapsule(const std::string& part, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius_m) {
  const Eigen::Vector3d axis = b - a;
  auto capsule = std::make_shared<fcl::Capsuled>(radius_m, axis.norm());
  capsule->computeLocalAABB();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = (a + b) / 2;
  if (axis.norm() > 1e-12)
    T.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
  parts.push_back({part, capsule, T, false});
}

void Body::AddMesh(const std::string& part, const TriangleMesh& mesh) {
  if (mesh.triangles.empty()) return;
  parts.push_back({part, MeshGeometry(mesh), Eigen::Isometry3d::Identity(), true});
}

void Body::AddShape(const Shape& shape) {
  parts.push_back({shape.name, ShapeGeometry(shape), shape.T_world_shape, shape.kind == Shape::Kind::kMesh});
}

CollisionScene::CollisionScene(const Scene& scene) : scene_(scene) {
  for (const Shape& shape : scene_.shapes) {
    Entry entry{.name = shape.name,
                .support = shape.support,
                .mesh = shape.kind == Shape::Kind::kMesh,
                .geometry = ShapeGeometry(shape),
                .shape = &shape};
    entry.object = std::make_unique<fcl::CollisionObjectd>(entry.geometry, ToFcl(shape.T_world_shape));
    entry.object->computeAABB();
    entries_.push_back(std::move(entry));
  }
  scene_entries_ = entries_.size();
}

void CollisionScene::AddObstacle(const Body& body, const Eigen::Isometry3d& T_world_body) {
  for (const Body::Part& part : body.parts) {
    Entry entry{.name = body.name + "::" + part.name, .mesh = part.mesh, .geometry = part.geometry};
    entry.object = std::make_unique<fcl::CollisionObjectd>(entry.geometry, ToFcl(T_world_body * part.T_body_part));
    entry.object->computeAABB();
    entries_.push_back(std::move(entry));
  }
}

void CollisionScene::ClearObstacles() { entries_.resize(scene_entries_); }

std::optional<Contact> CollisionScene::Collide(const Body& body, const Eigen::Isometry3d& T_world_body,
                                               const CheckOptions& options) const {
  std::optional<Contact> deepest;
  for (const Body::Part& part : body.parts) {
    fcl::CollisionObjectd moving(part.geometry, ToFcl(T_world_body * part.T_body_part));
    moving.computeAABB();
    for (const Entry& entry : entries_) {
      if (options.skip_supports && entry.support) continue;
      if (!Overlap(moving.getAABB(), entry.object->getAABB(), 0)) continue;
      const std::optional<Contact> found = Deepest(moving, part.mesh, *entry.object, entry.shape, entry.mesh);
      if (!found) continue;
      Contact contact = *found;
      contact.part = part.name, contact.shape = entry.name;
      if (contact.depth_m <= options.tolerance_m) continue;
      if (!deepest || !(contact.depth_m <= deepest->depth_m)) deepest = contact;
      if (std::isnan(contact.depth_m)) return deepest;
    }
  }
  return deepest;
}

double CollisionScene::Clearance(const Body& body, const Eigen::Isometry3d& T_world_body, const CheckOptions& options,
                                 double cap_m) const {
  double best = cap_m;
  for (const Body::Part& part : body.parts) {
    fcl::CollisionObjectd moving(part.geometry, ToFcl(T_world_body * part.T_body_part));
    moving.computeAABB();
    for (const Entry& entry : entries_) {
      if ((options.skip_supports && entry.support) || !Overlap(moving.getAABB(), entry.object->getAABB(), best))
        continue;
      if (const std::optional<Contact> overlap = Deepest(moving, part.mesh, *entry.object, entry.shape, entry.mesh)) {
        best = std::min(best, std::isnan(overlap->depth_m) ? 0.0 : -overlap->depth_m);
        continue;
      }
      fcl::DistanceRequestd request(true);
      fcl::DistanceResultd result;
      fcl::distance(&moving, entry.object.get(), request, result);
      best = std::min(best, result.min_distance);
    }
  }
  return best;
}

}  // namespace keyshape::plan
