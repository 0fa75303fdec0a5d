#include "datasets/Rasterizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "datasets/Error.hpp"

namespace keyshape {
namespace {

/// A vertex of a (possibly near-clipped) triangle: pixel position, 1/z, and its weights over the original
/// triangle's three vertices, so that attributes are always interpolated on the original triangle.
struct ScreenVertex {
  double u = 0, v = 0, inv_z = 0;
  Eigen::Vector3d weights;
};

/// The visibility buffer: per pixel the nearest surface's item, triangle and perspective-correct weights.
struct VisibilityBuffer {
  int width = 0, height = 0;
  std::vector<float> inv_z;          // 0 where nothing was drawn
  std::vector<int32_t> triangle;     // -1 where nothing was drawn
  std::vector<uint16_t> item;
  std::vector<Eigen::Vector2f> weights;  // weights of the triangle's vertices 1 and 2

  /// Sized and cleared for a new view; the memory is kept between views, because faulting in fresh pages for
  /// every frame cost more than drawing it.
  void Reset(int w, int h) {
    width = w, height = h;
    const size_t n = size_t(w) * h;
    inv_z.assign(n, 0.f);
    triangle.assign(n, -1);
    item.resize(n);
    weights.resize(n);
  }
};

/// Edge function of the line p -> q at pixel (x, y), evaluated with the endpoints in a canonical order so that
/// two triangles sharing the edge get exactly opposite values: no pixel on a shared edge is missed by both.
struct Edge {
  double a = 0, b = 0, c = 0;
  Edge(const ScreenVertex& p, const ScreenVertex& q) {
    const bool swap = std::tie(q.u, q.v) < std::tie(p.u, p.v);
    const ScreenVertex& s = swap ? q : p;
    const ScreenVertex& t = swap ? p : q;
    a = s.v - t.v;
    b = t.u - s.u;
    c = s.u * t.v - s.v * t.u;
    if (swap) a = -a, b = -b, c = -c;
  }
  double At(double x, double y) const { return a * x + b * y + c; }
};

/// Column range [first, last] of row `y` where `edge` can be >= 0, widened by a pixel against rounding; the exact
/// test is still done per pixel.
void ClipSpan(const Edge& edge, double y, double scale, int& first, int& last) {
  const double r = (edge.b * y + edge.c) * scale, a = edge.a * scale;  // sign-normalised: inside is >= 0
  if (a == 0) {
    if (r < 0) last = first - 1;
    return;
  }
  const double x = -r / a;
  if (!std::isfinite(x)) return;
  if (a > 0) first = std::max(first, static_cast<int>(std::max(-1e9, std::floor(x))) - 1);
  else last = std::min(last, static_cast<int>(std::min(1e9, std::ceil(x))) + 1);
}

template <bool kFarthest>
void RasterizeTriangle(const ScreenVertex& v0, const ScreenVertex& v1, const ScreenVertex& v2, int32_t triangle,
                       uint16_t item, VisibilityBuffer& buffer) {
  const Edge e0(v1, v2), e1(v2, v0), e2(v0, v1);
  const double d0 = e0.At(v0.u, v0.v), d1 = e1.At(v1.u, v1.v), d2 = e2.At(v2.u, v2.v);
  if (std::abs(d0) < 1e-12 || std::abs(d1) < 1e-12 || std::abs(d2) < 1e-12) return;  // degenerate on screen
  const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({v0.u, v1.u, v2.u}))));
  const int x1 = std::min(buffer.width - 1, static_cast<int>(std::floor(std::max({v0.u, v1.u, v2.u}))));
  const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({v0.v, v1.v, v2.v}))));
  const int y1 = std::min(buffer.height - 1, static_cast<int>(std::floor(std::max({v0.v, v1.v, v2.v}))));
  const double s0 = 1.0 / d0, s1 = 1.0 / d1, s2 = 1.0 / d2;
  // Each screen vertex's 1/z times its weight of the original triangle's vertices 1 and 2.
  const double w1[3] = {v0.inv_z * v0.weights.y(), v1.inv_z * v1.weights.y(), v2.inv_z * v2.weights.y()};
  const double w2[3] = {v0.inv_z * v0.weights.z(), v1.inv_z * v1.weights.z(), v2.inv_z * v2.weights.z()};
  for (int y = y0; y <= y1; ++y) {
    const double r0 = e0.b * y + e0.c, r1 = e1.b * y + e1.c, r2 = e2.b * y + e2.c;
    const size_t row = size_t(y) * buffer.width;
    int first = x0, last = x1;
    ClipSpan(e0, y, s0, first, last);
    ClipSpan(e1, y, s1, first, last);
    ClipSpan(e2, y, s2, first, last);
    for (int x = first; x <= last; ++x) {
      const double l0 = (e0.a * x + r0) * s0, l1 = (e1.a * x + r1) * s1, l2 = (e2.a * x + r2) * s2;
      if (l0 < 0 || l1 < 0 || l2 < 0) continue;
      const double sum = l0 + l1 + l2;
      const double inv_z = (l0 * v0.inv_z + l1 * v1.inv_z + l2 * v2.inv_z) / sum;
      const size_t i = row + x;
      if (kFarthest ? buffer.triangle[i] >= 0 && inv_z >= buffer.inv_z[i] : inv_z <= buffer.inv_z[i]) continue;
      buffer.inv_z[i] = static_cast<float>(inv_z);
      buffer.triangle[i] = triangle;
      buffer.item[i] = item;
      // Perspective-correct weights of the original triangle's vertices 1 and 2.
      const double q = 1.0 / (sum * inv_z);
      buffer.weights[i] = Eigen::Vector2f(static_cast<float>(q * (l0 * w1[0] + l1 * w1[1] + l2 * w1[2])),
                                          static_cast<float>(q * (l0 * w2[0] + l1 * w2[1] + l2 * w2[2])));
    }
  }
}

/// Clips a camera-frame triangle at z = near (Sutherland–Hodgman); returns 0, 3 or 4 vertices.
int ClipNear(const std::array<Eigen::Vector3d, 3>& p, double near, std::array<Eigen::Vector3d, 4>& out_p,
             std::array<Eigen::Vector3d, 4>& out_w) {
  int n = 0;
  for (int k = 0; k < 3; ++k) {
    const int j = (k + 1) % 3;
    const bool in_k = p[k].z() >= near, in_j = p[j].z() >= near;
    if (in_k) out_p[n] = p[k], out_w[n++] = Eigen::Vector3d::Unit(k);
    if (in_k != in_j) {
      const double t = (near - p[k].z()) / (p[j].z() - p[k].z());
      out_p[n] = p[k] + t * (p[j] - p[k]);
      out_w[n++] = (1 - t) * Eigen::Vector3d::Unit(k) + t * Eigen::Vector3d::Unit(j);
    }
  }
  return n;
}

ScreenVertex ToScreen(const CameraIntrinsics& camera, const Eigen::Vector3d& p, const Eigen::Vector3d& weights) {
  const double inv_z = 1.0 / p.z();
  return {camera.fx_px * p.x() * inv_z + camera.cx_px, camera.fy_px * p.y() * inv_z + camera.cy_px, inv_z, weights};
}

template <bool kFarthest>
void RasterizeItem(const RenderItem& item, uint16_t item_index, const CameraIntrinsics& camera,
                   const Eigen::Isometry3d& T_camera_world, double near, VisibilityBuffer& buffer) {
  const TriangleMesh& mesh = *item.mesh_world;
  std::vector<Eigen::Vector3d> points_camera(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) points_camera[i] = T_camera_world * mesh.vertices[i].cast<double>();
  std::array<Eigen::Vector3d, 4> clipped_p, clipped_w;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const std::array<Eigen::Vector3d, 3> p{points_camera[tri[0]], points_camera[tri[1]], points_camera[tri[2]]};
    const int tri_index = static_cast<int32_t>(t);
    if (p[0].z() >= near && p[1].z() >= near && p[2].z() >= near) {
      RasterizeTriangle<kFarthest>(ToScreen(camera, p[0], Eigen::Vector3d::UnitX()), ToScreen(camera, p[1], Eigen::Vector3d::UnitY()),
                        ToScreen(camera, p[2], Eigen::Vector3d::UnitZ()), tri_index, item_index, buffer);
      continue;
    }
    const int n = ClipNear(p, near, clipped_p, clipped_w);
    if (n < 3) continue;
    const ScreenVertex first = ToScreen(camera, clipped_p[0], clipped_w[0]);
    for (int k = 1; k + 1 < n; ++k) {
      RasterizeTriangle<kFarthest>(first, ToScreen(camera, clipped_p[k], clipped_w[k]),
                        ToScreen(camera, clipped_p[k + 1], clipped_w[k + 1]), tri_index, item_index, buffer);
    }
  }
}

/// Albedo (RGB, 0..1) of the triangle's vertices, when it is not textured.
std::array<Eigen::Vector3f, 3> VertexAlbedo(const RenderItem& item, const Eigen::Vector3i& tri) {
  const TriangleMesh& mesh = *item.mesh_world;
  std::array<Eigen::Vector3f, 3> albedo;
  for (int k = 0; k < 3; ++k) {
    const auto& c = mesh.vertex_colors.empty() ? item.color_rgb : mesh.vertex_colors[tri[k]];
    albedo[k] = Eigen::Vector3f(c[0], c[1], c[2]) * (1.f / 255.f);
  }
  return albedo;
}

/// Albedo (RGB, 0..1) at vertex weights `w`: the texture when there is one, else the vertex or item colour.
Eigen::Vector3f Albedo(const TriangleMesh& mesh, const Eigen::Vector3i& tri, const std::array<Eigen::Vector3f, 3>& vertex,
                       const Eigen::Vector3f& w) {
  if (!mesh.texcoords.empty() && !mesh.texture.empty()) {
    const Eigen::Vector2f uv = w[0] * mesh.texcoords[tri[0]] + w[1] * mesh.texcoords[tri[1]] + w[2] * mesh.texcoords[tri[2]];
    return SampleTexture(mesh.texture, uv.x(), uv.y());
  }
  return w[0] * vertex[0] + w[1] * vertex[1] + w[2] * vertex[2];
}

/// Per-triangle shading inputs, the same for every pixel of a triangle (the camera is on one side of its plane).
struct Facet {
  uint16_t item = 0xffff;
  int32_t triangle = -1;
  Eigen::Vector3f face_world = Eigen::Vector3f::Zero(), normal_camera = Eigen::Vector3f::Zero();
  float flat_intensity = 0;
  std::array<Eigen::Vector3f, 3> vertex_albedo{Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()};
};

Facet MakeFacet(const RenderItem& item, uint16_t item_index, int32_t triangle, const Eigen::Vector3f& ray_camera,
                const Eigen::Matrix3f& R_camera_world, const Eigen::Vector3f& light, float ambient) {
  const TriangleMesh& mesh = *item.mesh_world;
  const Eigen::Vector3i& tri = mesh.triangles[triangle];
  const Eigen::Vector3f& a = mesh.vertices[tri[0]];
  Facet facet{item_index, triangle, (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a).normalized(), {}, 0};
  // Both sides are drawn: the normal faces the camera.
  if ((R_camera_world * facet.face_world).dot(ray_camera) > 0) facet.face_world = -facet.face_world;
  facet.normal_camera = R_camera_world * facet.face_world;
  facet.flat_intensity = ambient + (1.f - ambient) * std::max(0.f, facet.face_world.dot(light));
  facet.vertex_albedo = VertexAlbedo(item, tri);
  return facet;
}

uint8_t Byte(float v) { return static_cast<uint8_t>(std::clamp(v, 0.f, 255.f) + 0.5f); }

/// Turns the visibility buffer into images: depth, instance ids, shaded colour, normals.
RenderedView Shade(const std::vector<RenderItem>& items, const CameraIntrinsics& camera,
                   const Eigen::Isometry3d& T_world_camera, const RenderConfig& config, const VisibilityBuffer& buffer) {
  const int w = buffer.width, h = buffer.height;
  RenderedView view;
  view.depth_m = cv::Mat(h, w, CV_32FC1, cv::Scalar(0));
  view.instance = cv::Mat(h, w, CV_16UC1, cv::Scalar(0));
  const auto& bg = config.background_rgb;
  if (config.color) view.color_bgr = cv::Mat(h, w, CV_8UC3, cv::Scalar(bg[2], bg[1], bg[0]));
  if (config.normals) view.normals_camera = cv::Mat(h, w, CV_32FC3, cv::Scalar(0, 0, 0));
  const Eigen::Matrix3f R_camera_world = T_world_camera.linear().transpose().cast<float>();
  const Eigen::Vector3f light = config.light_direction_world.normalized().cast<float>();
  const float ambient = static_cast<float>(config.ambient);
  Facet facet;
  for (int y = 0; y < h; ++y) {
    float* depth = view.depth_m.ptr<float>(y);
    uint16_t* instance = view.instance.ptr<uint16_t>(y);
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * w + x;
      if (buffer.triangle[i] < 0) continue;
      depth[x] = 1.f / buffer.inv_z[i];
      const RenderItem& item = items[buffer.item[i]];
      instance[x] = item.instance_id;
      if (!config.color && !config.normals) continue;
      if (buffer.triangle[i] != facet.triangle || buffer.item[i] != facet.item) {
        const Eigen::Vector3f ray(static_cast<float>((x - camera.cx_px) / camera.fx_px),
                                  static_cast<float>((y - camera.cy_px) / camera.fy_px), 1.f);
        facet = MakeFacet(item, buffer.item[i], buffer.triangle[i], ray, R_camera_world, light, ambient);
      }
      if (config.normals) {
        view.normals_camera.ptr<cv::Vec3f>(y)[x] =
            cv::Vec3f(facet.normal_camera.x(), facet.normal_camera.y(), facet.normal_camera.z());
      }
      if (!config.color) continue;
      const TriangleMesh& mesh = *item.mesh_world;
      const Eigen::Vector3i& tri = mesh.triangles[facet.triangle];
      const Eigen::Vector2f& w12 = buffer.weights[i];
      const Eigen::Vector3f weights(1.f - w12.x() - w12.y(), w12.x(), w12.y());
      float intensity = facet.flat_intensity;
      if (!mesh.vertex_normals.empty()) {
        Eigen::Vector3f normal = (weights[0] * mesh.vertex_normals[tri[0]] + weights[1] * mesh.vertex_normals[tri[1]] +
                                  weights[2] * mesh.vertex_normals[tri[2]]).normalized();
        if (normal.dot(facet.face_world) < 0) normal = -normal;
        intensity = ambient + (1.f - ambient) * std::max(0.f, normal.dot(light));
      }
      const Eigen::Vector3f rgb = Albedo(mesh, tri, facet.vertex_albedo, weights) * (255.f * intensity);
      view.color_bgr.ptr<cv::Vec3b>(y)[x] = cv::Vec3b(Byte(rgb.z()), Byte(rgb.y()), Byte(rgb.x()));
    }
  }
  return view;
}

}  // namespace

void RenderConfig::Validate() const {
  KS_THROW_UNLESS(std::isfinite(near_m) && near_m > 0, near_m);
  KS_THROW_UNLESS(std::isfinite(ambient) && ambient >= 0 && ambient <= 1, ambient);
  KS_THROW_UNLESS(light_direction_world.allFinite() && light_direction_world.norm() > 0,
                  light_direction_world.transpose());
}

RenderedView Render(const std::vector<RenderItem>& items, const CameraIntrinsics& camera,
                    const Eigen::Isometry3d& T_world_camera, const RenderConfig& config) {
  camera.Validate();
  config.Validate();
  KS_THROW_UNLESS(!camera.HasDistortion(), "the rasterizer draws a pinhole camera: undistort first");
  KS_THROW_UNLESS(T_world_camera.matrix().allFinite(), T_world_camera.matrix());
  KS_THROW_UNLESS(items.size() < std::numeric_limits<uint16_t>::max(), items.size());
  thread_local VisibilityBuffer buffer;
  buffer.Reset(camera.width, camera.height);
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  for (size_t k = 0; k < items.size(); ++k) {
    KS_THROW_UNLESS(items[k].mesh_world != nullptr, k);
    items[k].mesh_world->Validate();
    const auto rasterize = config.farthest ? RasterizeItem<true> : RasterizeItem<false>;
    rasterize(items[k], static_cast<uint16_t>(k), camera, T_camera_world, config.near_m, buffer);
  }
  return Shade(items, camera, T_world_camera, config, buffer);
}

CroppedView RenderCropped(const TriangleMesh& mesh_world, const CameraIntrinsics& camera,
                          const Eigen::Isometry3d& T_world_camera, const RenderConfig& config) {
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  double u0 = camera.width, v0 = camera.height, u1 = -1, v1 = -1;
  for (const auto& vertex : mesh_world.vertices) {
    const Eigen::Vector3d p = T_camera_world * vertex.cast<double>();
    if (p.z() < std::max(0.02, config.near_m)) {
      return {cv::Rect(0, 0, camera.width, camera.height), Render({{&mesh_world, 1}}, camera, T_world_camera, config)};
    }
    const double u = camera.fx_px * p.x() / p.z() + camera.cx_px, v = camera.fy_px * p.y() / p.z() + camera.cy_px;
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
  }
  const int x0 = std::max(0, static_cast<int>(std::floor(u0))), y0 = std::max(0, static_cast<int>(std::floor(v0)));
  const int x1 = std::min(camera.width - 1, static_cast<int>(std::ceil(u1)));
  const int y1 = std::min(camera.height - 1, static_cast<int>(std::ceil(v1)));
  if (x1 < x0 || y1 < y0) return {};
  CameraIntrinsics crop = camera;
  crop.width = x1 - x0 + 1, crop.height = y1 - y0 + 1, crop.cx_px -= x0, crop.cy_px -= y0;
  return {cv::Rect(x0, y0, crop.width, crop.height), Render({{&mesh_world, 1}}, crop, T_world_camera, config)};
}

}  // namespace keyshape
