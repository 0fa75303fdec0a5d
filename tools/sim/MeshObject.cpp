#include "tools/sim/MeshObject.hpp"

#include <cmath>
#include <algorithm>
#include <cctype>
#include <cstdio>

#include "datasets/Error.hpp"
#include "datasets/KeypointFile.hpp"

namespace keyshape::sim {
namespace fs = std::filesystem;
namespace {

/// Rotation taking the mesh's `up` axis to +z.
Eigen::Matrix3f UpRotation(const std::string& up) {
  const Eigen::Vector3f from = AxisDirection(up).cast<float>();
  return Eigen::Quaternionf::FromTwoVectors(from, Eigen::Vector3f::UnitZ()).toRotationMatrix();
}

}  // namespace

void MeshObjectConfig::Validate() const {
  KS_THROW_UNLESS(!path.empty(), "mesh path is empty");
  KS_THROW_UNLESS(std::isfinite(scale) && scale > 0, scale);
  KS_THROW_UNLESS(scale_jitter >= 0 && scale_jitter < 0.5, "scale jitter: 0 to 0.5", scale_jitter);
  KS_THROW_UNLESS(IsAxisName(up_axis), "up axis must be x, y, z, -x, -y or -z", up_axis);
  KS_THROW_UNLESS(!category.empty(), "category is empty");
}

const std::vector<std::string>& MeshExtensions() {
  static const std::vector<std::string> kExtensions = {".obj", ".ply", ".stl", ".off", ".glb", ".gltf", ".fbx", ".dae"};
  return kExtensions;
}

namespace {

/// `mesh`'s source: its keypoints file when there is one (required: `need_keypoints`), and its units and up axis.
MeshSource SourceOf(const MeshObjectConfig& config, const fs::path& mesh, bool need_keypoints) {
  MeshSource source{.mesh = mesh, .scale = config.scale, .up_axis = config.up_axis};
  const fs::path keypoints = MeshKeypointFile(mesh);
  if (!fs::exists(keypoints)) {
    if (need_keypoints) throw InputError(mesh, "no keypoints beside it: " + keypoints.filename().string() + " is missing");
    return source;
  }
  const KeypointAnnotation annotation = ReadKeypointAnnotation(keypoints);
  if (annotation.frame != "object") {
    throw InputError(keypoints, "a mesh's keypoints are in its own frame and units: \"frame\": \"object\"");
  }
  source.keypoints = keypoints;
  source.keypoint_names = annotation.Names();
  if (annotation.scale) source.scale = *annotation.scale;
  if (annotation.up_axis) source.up_axis = *annotation.up_axis;
  return source;
}

}  // namespace

std::vector<MeshSource> ListMeshSources(const MeshObjectConfig& config) {
  config.Validate();
  std::error_code error;
  if (!fs::is_directory(config.path, error)) return {SourceOf(config, config.path, false)};
  std::vector<fs::path> meshes;
  for (const auto& entry : fs::directory_iterator(config.path)) {
    std::string extension = entry.path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
    const auto& known = MeshExtensions();
    if (entry.is_regular_file() && std::find(known.begin(), known.end(), extension) != known.end()) {
      meshes.push_back(entry.path());
    }
  }
  std::sort(meshes.begin(), meshes.end());
  if (meshes.empty()) throw InputError(config.path, "no mesh files in the folder (.obj, .ply, .stl, .off, ...)");
  std::vector<MeshSource> sources;
  for (const fs::path& mesh : meshes) {
    sources.push_back(SourceOf(config, mesh, true));
    if (sources.back().keypoint_names != sources.front().keypoint_names) {
      throw InputError(sources.back().keypoints, "names other keypoints than " +
                                                     sources.front().keypoints.filename().string() +
                                                     ": every mesh of a category names the same ones");
    }
  }
  return sources;
}

ObjectModel LoadMeshObject(const MeshObjectConfig& config, const MeshSource& source) {
  config.Validate();
  MeshObjectConfig mesh_config = config;
  mesh_config.scale = source.scale, mesh_config.up_axis = source.up_axis;
  mesh_config.Validate();
  ObjectModel model;
  model.category = config.category;
  model.mesh = ReadMesh(source.mesh, {.scale = source.scale});
  Eigen::Isometry3f upright = Eigen::Isometry3f::Identity();
  upright.linear() = UpRotation(source.up_axis);
  model.mesh.Transform(upright);
  const Eigen::AlignedBox3f box = model.mesh.Bounds();
  const float size = box.sizes().maxCoeff();
  if (size > 1.5f || size < 0.01f) {
    char reason[200];
    std::snprintf(reason, sizeof(reason),
                  "the mesh is %.4g m across after scaling by %g (--mesh-scale, or its keypoints file's scale), not a "
                  "tabletop object (is it in %s?)", size,
                  source.scale, size > 1.5f ? "millimetres or centimetres" : "a unit smaller than metres");
    throw InputError(source.mesh, reason);
  }
  Eigen::Isometry3f centre = Eigen::Isometry3f::Identity();
  centre.translation() = -Eigen::Vector3f(box.center().x(), box.center().y(), box.min().z());
  model.mesh.Transform(centre);
  if (!source.keypoints.empty()) {
    const Eigen::Isometry3d T = (centre * upright).cast<double>();
    for (const auto& [name, p] : ReadKeypointAnnotation(source.keypoints).points) {
      model.keypoints.push_back({name, T * (source.scale * p)});
    }
  }
  if (model.mesh.vertex_colors.empty() && model.mesh.texture.empty()) {
    model.mesh.vertex_colors.assign(model.mesh.vertices.size(), {170, 170, 175});
  }
  if (model.mesh.vertex_normals.empty()) model.mesh.vertex_normals = ComputeVertexNormals(model.mesh);
  const Eigen::Vector3f sizes = model.mesh.Bounds().sizes();
  const MeshStats stats = ComputeMeshStats(WeldVertices(model.mesh, 1e-4f));
  model.parameters = {{"mesh", source.mesh.string()},      {"scale", source.scale},
                      {"up_axis", source.up_axis},         {"size_m", {sizes.x(), sizes.y(), sizes.z()}},
                      {"triangles", model.mesh.triangles.size()}, {"textured", !model.mesh.texture.empty()},
                      {"closed_after_welding_0.1mm", stats.Closed()}};
  if (!source.keypoints.empty()) model.parameters["keypoints"] = source.keypoints.string();
  return model;
}

ObjectModel LoadMeshObject(const MeshObjectConfig& config) {
  return LoadMeshObject(config, SourceOf(config, config.path, false));
}

ObjectModel JitterScale(ObjectModel object, double jitter, Rng& rng) {
  if (jitter <= 0) return object;
  const double factor = rng.Uniform(1 - jitter, 1 + jitter);
  for (auto& v : object.mesh.vertices) v *= static_cast<float>(factor);
  for (auto& k : object.keypoints) k.position *= factor;
  object.parameters["scale_factor"] = factor;
  if (object.parameters.contains("size_m")) {
    for (auto& size : object.parameters["size_m"]) size = size.get<double>() * factor;
  }
  return object;
}

}  // namespace keyshape::sim
