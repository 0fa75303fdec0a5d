#include "tools/sim/MeshObject.hpp"

#include <cmath>
#include <algorithm>
#include <cstdio>

#include "datasets/Error.hpp"

namespace keyshape::sim {
namespace {

/// Rotation taking the mesh's `up` axis to +z.
Eigen::Matrix3f UpRotation(const std::string& up) {
  const Eigen::Vector3f axes[] = {Eigen::Vector3f::UnitX(), Eigen::Vector3f::UnitY(), Eigen::Vector3f::UnitZ()};
  const bool negative = up.front() == '-';
  const Eigen::Vector3f from = (negative ? -1.f : 1.f) * axes[up.back() - 'x'];
  return Eigen::Quaternionf::FromTwoVectors(from, Eigen::Vector3f::UnitZ()).toRotationMatrix();
}

}  // namespace

void MeshObjectConfig::Validate() const {
  KS_THROW_UNLESS(!path.empty(), "mesh path is empty");
  KS_THROW_UNLESS(std::isfinite(scale) && scale > 0, scale);
  static const char* kAxes[] = {"x", "y", "z", "-x", "-y", "-z"};
  KS_THROW_UNLESS(std::find(std::begin(kAxes), std::end(kAxes), up_axis) != std::end(kAxes),
                  "up axis must be x, y, z, -x, -y or -z", up_axis);
  KS_THROW_UNLESS(!category.empty(), "category is empty");
}

ObjectModel LoadMeshObject(const MeshObjectConfig& config) {
  config.Validate();
  ObjectModel model;
  model.category = config.category;
  model.mesh = ReadMesh(config.path, {.scale = config.scale});
  Eigen::Isometry3f upright = Eigen::Isometry3f::Identity();
  upright.linear() = UpRotation(config.up_axis);
  model.mesh.Transform(upright);
  const Eigen::AlignedBox3f box = model.mesh.Bounds();
  const float size = box.sizes().maxCoeff();
  if (size > 1.5f || size < 0.01f) {
    char reason[200];
    std::snprintf(reason, sizeof(reason),
                  "the mesh is %.4g m across after --mesh-scale %g, not a tabletop object (is it in %s?)", size,
                  config.scale, size > 1.5f ? "millimetres or centimetres" : "a unit smaller than metres");
    throw InputError(config.path, reason);
  }
  Eigen::Isometry3f centre = Eigen::Isometry3f::Identity();
  centre.translation() = -Eigen::Vector3f(box.center().x(), box.center().y(), box.min().z());
  model.mesh.Transform(centre);
  if (model.mesh.vertex_colors.empty() && model.mesh.texture.empty()) {
    model.mesh.vertex_colors.assign(model.mesh.vertices.size(), {170, 170, 175});
  }
  if (model.mesh.vertex_normals.empty()) model.mesh.vertex_normals = ComputeVertexNormals(model.mesh);
  const Eigen::Vector3f sizes = model.mesh.Bounds().sizes();
  const MeshStats stats = ComputeMeshStats(WeldVertices(model.mesh, 1e-4f));
  model.parameters = {{"mesh", config.path.string()},      {"scale", config.scale},
                      {"up_axis", config.up_axis},         {"size_m", {sizes.x(), sizes.y(), sizes.z()}},
                      {"triangles", model.mesh.triangles.size()}, {"textured", !model.mesh.texture.empty()},
                      {"closed_after_welding_0.1mm", stats.Closed()}};
  return model;
}

}  // namespace keyshape::sim
