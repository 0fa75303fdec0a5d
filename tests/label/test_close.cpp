// Closing against what the cameras saw: an analytic cup whose inner wall broke off in a band, so the floor is a
// piece of its own and hole filling puts a lid across the cavity. Views that look into the cavity saw the floor
// through the lid, which is carved down to it; views from low down never saw below the rim, and the lid stays.
// The depth fit on the same cup: a fused thin wall lies outside both of its faces, and the fit moves each face back
// onto the readings of the views that saw it.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include <opencv2/core.hpp>

#include "datasets/Rasterizer.hpp"
#include "label/Close.hpp"
#include "label/DepthFit.hpp"
#include "label/FreeSpace.hpp"
#include "tools/sim/Camera.hpp"

namespace keyshape::label {
namespace {

constexpr double kOuter = 0.04, kInner = 0.037, kHeight = 0.1, kFloor = 0.008;  // m
constexpr double kGapLow = 0.02, kGapHigh = 0.05;  // the band of inner wall that is missing
constexpr int kSegments = 96;

/// The surface of revolution of a profile (radius, height) about the z axis, appended to `mesh`.
void Revolve(const std::vector<Eigen::Vector2d>& profile, TriangleMesh& mesh) {
  const int base = static_cast<int>(mesh.vertices.size()), rows = static_cast<int>(profile.size());
  for (const Eigen::Vector2d& p : profile) {
    for (int k = 0; k < kSegments; ++k) {
      const double a = 2 * std::numbers::pi * k / kSegments;
      mesh.vertices.emplace_back(float(p.x() * std::cos(a)), float(p.x() * std::sin(a)), float(p.y()));
    }
  }
  for (int i = 0; i + 1 < rows; ++i) {
    for (int k = 0; k < kSegments; ++k) {
      const int a = base + i * kSegments + k, b = base + i * kSegments + (k + 1) % kSegments;
      mesh.triangles.emplace_back(a, b, b + kSegments);
      mesh.triangles.emplace_back(a, b + kSegments, a + kSegments);
    }
  }
}

/// The profile from `from` to `to` in steps of about 3 mm (a TSDF mesh's density).
void Segment(const Eigen::Vector2d& from, const Eigen::Vector2d& to, std::vector<Eigen::Vector2d>& profile) {
  const int steps = std::max(1, static_cast<int>(std::ceil((to - from).norm() / 0.003)));
  for (int s = profile.empty() ? 0 : 1; s <= steps; ++s) profile.push_back(from + (to - from) * (double(s) / steps));
}

/// The whole cup, closed (the truth the cameras see), or as the scan left it: no bottom (the table hid it) and no
/// inner wall between kGapLow and kGapHigh. The floor's disc ends at a small radius (a revolved profile has no
/// apex); the seen cup leaves that tiny hole open too, and closing fills it. `out` moves the wall's faces, the rim
/// and the floor that far outwards (a fused surface's bias); the bottom stays on the table.
TriangleMesh Cup(bool seen, double out = 0) {
  TriangleMesh mesh;
  const double apex = 0.002, outer = kOuter + out, inner = kInner - out, rim = kHeight + out, bottom = kFloor + out;
  std::vector<Eigen::Vector2d> wall;
  if (!seen) Segment({apex, 0}, {outer, 0}, wall);
  Segment({outer, 0}, {outer, rim}, wall);
  Segment({outer, rim}, {inner, rim}, wall);
  Segment({inner, rim}, {inner, seen ? kGapHigh : bottom}, wall);
  if (!seen) Segment({inner, bottom}, {apex, bottom}, wall);
  Revolve(wall, mesh);
  if (seen) {
    std::vector<Eigen::Vector2d> floor;
    Segment({kInner, kGapLow}, {kInner, kFloor}, floor);
    Segment({kInner, kFloor}, {apex, kFloor}, floor);
    Revolve(floor, mesh);
  }
  return mesh;
}

/// Camera at `elevation_deg` above the table and 0.5 m from the cup's centre, looking at it (x right, y down).
Eigen::Isometry3d View(double elevation_deg, double azimuth_deg) {
  const double e = elevation_deg * std::numbers::pi / 180, a = azimuth_deg * std::numbers::pi / 180;
  const Eigen::Vector3d target(0, 0, kHeight / 2);
  return sim::LookAt(target + 0.5 * Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)),
                     target);
}

/// The depth images of the whole cup standing on a table, seen from `elevations` (8 azimuths each) by a Kinect's
/// 640x480 camera (CameraIntrinsics{}), with Gaussian noise of `sigma_m` (seeded).
struct CupViews {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<cv::Mat> depth;
};
CupViews Views(const std::vector<double>& elevations, double sigma_m = 0) {
  const TriangleMesh truth = Cup(false);
  TriangleMesh table;
  table.vertices = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  table.triangles = {{0, 1, 2}, {0, 2, 3}};
  CupViews views;
  cv::RNG rng(7);
  for (const double elevation : elevations) {
    for (int k = 0; k < 8; ++k) {
      views.poses.push_back(View(elevation, 45.0 * k + 10));
      cv::Mat depth = Render({{.mesh_world = &truth}, {.mesh_world = &table}}, CameraIntrinsics{}, views.poses.back(),
                             {.color = false}).depth_m;
      if (sigma_m > 0) {
        cv::Mat noise(depth.size(), CV_32FC1);
        rng.fill(noise, cv::RNG::NORMAL, 0, sigma_m);
        noise.setTo(0, depth <= 0);
        depth += noise;
      }
      views.depth.push_back(depth);
    }
  }
  return views;
}

SeenFreeSpace SeenBy(const std::vector<double>& elevations) {
  CupViews views = Views(elevations);
  return SeenFreeSpace(CameraIntrinsics{}, views.poses, std::move(views.depth));
}

/// Mean radius of the wall's outer (or inner) face over the heights `lo`..`hi`, in metres.
double WallRadius(const TriangleMesh& mesh, bool outer, double lo, double hi) {
  double sum = 0;
  int count = 0;
  for (const auto& v : mesh.vertices) {
    const double r = std::hypot(v.x(), v.y());
    if (v.z() < lo || v.z() > hi || (r > 0.5 * (kOuter + kInner)) != outer) continue;
    sum += r, ++count;
  }
  EXPECT_GT(count, 100);
  return sum / std::max(count, 1);
}

/// The highest vertex of `mesh` near the cup's axis, below the rim: inside the cavity.
double HighestOnAxis(const TriangleMesh& mesh) {
  double highest = -1;
  for (const auto& v : mesh.vertices) {
    if (std::hypot(v.x(), v.y()) < 0.02 && v.z() < kHeight - 0.005) highest = std::max(highest, double(v.z()));
  }
  return highest;
}

TEST(Close, AFillNeverLiesWhereACameraSawThrough) {
  const Plane table;
  const double true_volume =
      std::numbers::pi * (kOuter * kOuter * kHeight - kInner * kInner * (kHeight - kFloor));
  // Without the cameras: the floor, a piece of its own, is dropped, and the broken wall's edge gets a lid.
  const ClosedObject lidded = CloseObject(Cup(true), table);
  ASSERT_TRUE(lidded.closed);
  EXPECT_EQ(lidded.pieces_dropped, 1);
  EXPECT_GT(HighestOnAxis(lidded.mesh), kFloor + 0.02);  // faired, the lid sags from the edge: 35 mm at the axis
  const double lid_volume = ComputeMeshStats(lidded.mesh).signed_volume_m3;
  EXPECT_GT(lid_volume, true_volume + 0.5 * std::numbers::pi * kInner * kInner * (kGapHigh - kFloor));

  // Views from 60-85 degrees saw the floor through the lid: the fill is carved down to the floor.
  const SeenFreeSpace high = SeenBy({60, 75, 85});
  const ClosedObject carved = CloseObject(Cup(true), table, {}, &high);
  ASSERT_TRUE(carved.closed);
  EXPECT_TRUE(ComputeMeshStats(carved.mesh).ClosedOutward());
  EXPECT_GT(carved.carved_vertices, 0);
  for (size_t v = 0; v < carved.mesh.vertices.size(); ++v) {
    EXPECT_FALSE(high.Contains(carved.mesh.vertices[v].cast<double>())) << "vertex " << v << " lies where a ray passed";
  }
  // On the floor, within a step of the carving.
  EXPECT_LT(HighestOnAxis(carved.mesh), kFloor + 0.0015);
  const double carved_volume = ComputeMeshStats(carved.mesh).signed_volume_m3;
  std::printf("cup: true volume %.1f cm3, lidded %.1f, carved %.1f (%d vertices carved)\n", 1e6 * true_volume,
              1e6 * lid_volume, 1e6 * carved_volume, carved.carved_vertices);
  // What stays is a ring along the wall, where the readings beside the pixel (FreeSpaceConfig::margin_px) hit the
  // wall: 23 of the lid's 132 cm3 too many.
  EXPECT_LT(std::abs(carved_volume - true_volume), 0.3 * (lid_volume - true_volume));

  // Views from 5-15 degrees never looked below the rim: no ray passed the lid, and it stays.
  const SeenFreeSpace low = SeenBy({5, 10, 15});
  const ClosedObject kept = CloseObject(Cup(true), table, {}, &low);
  EXPECT_EQ(kept.carved_vertices, 0);
  EXPECT_NEAR(ComputeMeshStats(kept.mesh).signed_volume_m3, lid_volume, 1e-9);
}

TEST(DepthFit, MovesBothFacesOfAThinWallOntoTheirOwnReadings) {
  // Both faces of the 3 mm wall, the rim and the floor 1 mm out, as a TSDF whose band is wider than the wall leaves
  // them; views from 20-60 degrees, the outer wall seen from all round, the far inner wall over the rim.
  for (const double sigma : {0.0, 0.0015}) {
    SCOPED_TRACE("depth noise " + std::to_string(1e3 * sigma) + " mm");
    const CupViews views = Views({20, 30, 45, 60}, sigma);
    TriangleMesh mesh = Cup(false, 0.001);
    const TriangleMesh fused = mesh;
    const DepthFitStats stats =
        FitToDepth(mesh, CameraIntrinsics{}, views.poses, [&](int i) { return views.depth[i]; });
    ASSERT_EQ(mesh.vertices.size(), fused.vertices.size());
    ASSERT_EQ(mesh.triangles, fused.triangles);
    const double outer = WallRadius(mesh, true, 0.01, kHeight - 0.01);
    const double inner = WallRadius(mesh, false, kHeight - 0.05, kHeight - 0.01);
    std::printf("noise %.1f mm: outer wall %+.2f mm, inner wall %+.2f mm from the truth (fused: +1.00); %d of %d "
                "vertices moved, mean %+.2f mm\n", 1e3 * sigma, 1e3 * (outer - kOuter), 1e3 * (kInner - inner),
                stats.vertices_moved, stats.vertices, 1e3 * stats.mean_shift_m);
    EXPECT_NEAR(WallRadius(fused, true, 0.01, kHeight - 0.01), kOuter + 0.001, 1e-5);
    EXPECT_NEAR(outer, kOuter, 0.0002);
    EXPECT_NEAR(inner, kInner, 0.0002);
    EXPECT_LT(stats.mean_shift_m, -0.0006);
    // The bottom, on the table, no camera saw: it stays.
    for (size_t v = 0; v < mesh.vertices.size(); ++v) {
      const Eigen::Vector3f& f = fused.vertices[v];
      if (f.z() == 0 && std::hypot(f.x(), f.y()) < kInner) {
        EXPECT_EQ(mesh.vertices[v], fused.vertices[v]) << "vertex " << v;
      }
    }
  }
  // No passes: nothing moves.
  const CupViews views = Views({45});
  TriangleMesh mesh = Cup(false, 0.001);
  const DepthFitStats none = FitToDepth(mesh, CameraIntrinsics{}, views.poses, [&](int i) { return views.depth[i]; },
                                        {.iterations = 0});
  EXPECT_EQ(none.vertices_moved, 0);
  EXPECT_EQ(mesh.vertices, Cup(false, 0.001).vertices);
}

}  // namespace
}  // namespace keyshape::label
