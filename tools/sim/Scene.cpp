#include "tools/sim/Scene.hpp"

#include <cmath>
#include <numbers>

#include "datasets/Error.hpp"
#include "tools/sim/Colors.hpp"

namespace keyshape::sim {
namespace {

constexpr double kPi = std::numbers::pi;

/// A rectangle in the plane z = `z_m`, facing up, with texture coordinates repeating every `tile_m`.
TriangleMesh Plane(double length_m, double width_m, double z_m, double tile_m) {
  TriangleMesh plane;
  const float hx = static_cast<float>(length_m / 2), hy = static_cast<float>(width_m / 2), z = static_cast<float>(z_m);
  plane.vertices = {{-hx, -hy, z}, {hx, -hy, z}, {hx, hy, z}, {-hx, hy, z}};
  plane.triangles = {{0, 1, 2}, {0, 2, 3}};
  for (const auto& v : plane.vertices) {
    plane.texcoords.emplace_back(v.x() / static_cast<float>(tile_m), v.y() / static_cast<float>(tile_m));
  }
  return plane;
}

/// Wood-like texture: rings distorted by smooth noise, with fine grain, so tracking has texture to follow.
cv::Mat WoodTexture(Rng& rng, int size_px) {
  const auto base = HsvToRgb(rng.Uniform(0.05, 0.11), rng.Uniform(0.35, 0.65), rng.Uniform(0.45, 0.8));
  double wave[6][4];
  for (auto& w : wave) w[0] = rng.Uniform(1, 4), w[1] = rng.Uniform(1, 4), w[2] = rng.Uniform(0, 2 * kPi), w[3] = rng.Uniform(0.3, 1);
  const double rings = rng.Uniform(10, 22);
  cv::Mat texture(size_px, size_px, CV_8UC3);
  for (int y = 0; y < size_px; ++y) {
    for (int x = 0; x < size_px; ++x) {
      const double u = static_cast<double>(x) / size_px, v = static_cast<double>(y) / size_px;
      double warp = 0;  // periodic in (u, v), so the texture tiles without seams
      for (const auto& w : wave) warp += w[3] * std::sin(2 * kPi * (std::round(w[0]) * u + std::round(w[1]) * v) + w[2]);
      // Rings stretched along u, as planks are; fine noise for the grain.
      const double grain = 0.5 + 0.5 * std::sin(2 * kPi * (rings * v + 0.6 * warp));
      const double shade = 0.82 + 0.18 * grain * grain + 0.05 * rng.Normal();
      cv::Vec3b& px = texture.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) px[2 - k] = static_cast<uint8_t>(std::clamp(base[k] * shade, 0.0, 255.0));
    }
  }
  return texture;
}

TriangleMesh Box(const Eigen::Vector3d& size) {
  TriangleMesh box;
  for (int i = 0; i < 8; ++i) {
    box.vertices.emplace_back(((i & 1) - 0.5) * size.x(), (((i >> 1) & 1) - 0.5) * size.y(), ((i >> 2) & 1) * size.z());
  }
  box.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                   {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return box;
}

TriangleMesh Cylinder(double radius_m, double height_m, int sides = 48) {
  TriangleMesh cylinder;
  cylinder.vertices = {{0, 0, 0}, {0, 0, static_cast<float>(height_m)}};
  for (int i = 0; i < sides; ++i) {
    const double a = 2 * kPi * i / sides;
    cylinder.vertices.emplace_back(radius_m * std::cos(a), radius_m * std::sin(a), 0);
    cylinder.vertices.emplace_back(radius_m * std::cos(a), radius_m * std::sin(a), height_m);
  }
  for (int i = 0; i < sides; ++i) {
    const int b0 = 2 + 2 * i, t0 = b0 + 1, b1 = 2 + 2 * ((i + 1) % sides), t1 = b1 + 1;
    cylinder.triangles.insert(cylinder.triangles.end(), {{0, b1, b0}, {1, t0, t1}, {b0, b1, t1}, {b0, t1, t0}});
  }
  return cylinder;
}

double FootprintRadius(const TriangleMesh& mesh) {
  double radius = 0;
  for (const auto& v : mesh.vertices) radius = std::max(radius, std::hypot(double(v.x()), double(v.y())));
  return radius;
}

void Colour(TriangleMesh& mesh, const std::array<uint8_t, 3>& rgb) {
  mesh.vertex_colors.assign(mesh.vertices.size(), rgb);
}

Eigen::Isometry3d RestingPose(double x, double y, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, 0);
  return T;
}

void AddDistractors(Scene& scene, const SceneConfig& config, Rng& rng) {
  const Eigen::Vector2d object_xy = scene.T_world_object.translation().head<2>();
  const double object_radius = FootprintRadius(scene.object.mesh);
  std::vector<std::pair<Eigen::Vector2d, double>> placed{{object_xy, object_radius}};
  for (int d = 0, attempts = 0; d < config.distractors && attempts < 1000; ++attempts) {
    const bool box = rng.Bernoulli(0.5);
    TriangleMesh mesh = box ? Box({rng.Uniform(0.03, 0.09), rng.Uniform(0.03, 0.09), rng.Uniform(0.02, 0.12)})
                            : Cylinder(rng.Uniform(0.015, 0.04), rng.Uniform(0.03, 0.15));
    const double radius = FootprintRadius(mesh);
    const Eigen::Vector2d xy(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.25, 0.25));
    bool free = true;
    for (const auto& [centre, r] : placed) free = free && (xy - centre).norm() > r + radius + 0.03;
    if (!free) continue;
    mesh.Transform(RestingPose(xy.x(), xy.y(), rng.Uniform(0, 2 * kPi)).cast<float>());
    Colour(mesh, RandomGlaze(rng));
    scene.distractors_world.push_back(std::move(mesh));
    placed.emplace_back(xy, radius);
    ++d;
  }
}

}  // namespace

void SceneConfig::Validate() const {
  KS_THROW_UNLESS(table_length_m > 0.4 && table_width_m > 0.4, table_length_m, table_width_m);
  KS_THROW_UNLESS(table_height_m > 0, table_height_m);
  KS_THROW_UNLESS(workspace_half_m >= 0 && workspace_half_m < 0.2, workspace_half_m);
  KS_THROW_UNLESS(distractors >= 0 && distractors <= 20, distractors);
}

std::vector<RenderItem> Scene::Items(bool with_object) const {
  // Nearest first: surfaces behind them then fail the depth test early.
  std::vector<RenderItem> items;
  if (with_object) items.push_back({&object_world, kObjectInstance});
  for (size_t d = 0; d < distractors_world.size(); ++d) {
    items.push_back({&distractors_world[d], static_cast<uint16_t>(kFirstDistractorInstance + d)});
  }
  items.push_back({&table_world, 0});
  items.push_back({&floor_world, 0});
  return items;
}

std::vector<Keypoint> Scene::KeypointsWorld() const {
  std::vector<Keypoint> keypoints = object.keypoints;
  for (auto& keypoint : keypoints) keypoint.position = T_world_object * keypoint.position;
  return keypoints;
}

Scene MakeScene(ObjectModel object, const SceneConfig& config, Rng& rng) {
  config.Validate();
  Scene scene;
  scene.object = std::move(object);
  const double w = config.workspace_half_m;
  scene.T_world_object = RestingPose(rng.Uniform(-w, w), rng.Uniform(-w, w), rng.Uniform(0, 2 * kPi));
  scene.object_world = scene.object.mesh;
  scene.object_world.Transform(scene.T_world_object.cast<float>());
  scene.table_world = Plane(config.table_length_m, config.table_width_m, 0, 0.4);
  scene.table_world.texture = WoodTexture(rng, 256);
  scene.floor_world = Plane(6, 6, -config.table_height_m, 1);
  Colour(scene.floor_world, HsvToRgb(rng.Uniform(), rng.Uniform(0, 0.2), rng.Uniform(0.3, 0.6)));
  scene.floor_world.texcoords.clear();
  AddDistractors(scene, config, rng);
  return scene;
}

}  // namespace keyshape::sim
