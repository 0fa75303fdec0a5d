// Marching cubes: the cube table, and dense grids against analytic shapes.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "datasets/MarchingCubes.hpp"

namespace keyshape {
namespace {

TEST(MarchingCubes, TableIsConsistent) {
  for (int config = 1; config < 255; ++config) {
    const auto& triangles = MarchingCubesCase(config);
    EXPECT_FALSE(triangles.empty()) << config;
    // Each edge used by a cube's triangles is used by exactly two of them, or lies on the cube's boundary loops:
    // over all triangles, every directed edge pair appears once.
    std::set<std::pair<int, int>> directed;
    for (const auto& t : triangles) {
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(directed.insert({t[k], t[(k + 1) % 3]}).second) << config;
    }
  }
  EXPECT_EQ(MarchingCubesCase(1).size(), 1u);
  EXPECT_TRUE(MarchingCubesCase(0).empty());
  EXPECT_TRUE(MarchingCubesCase(255).empty());
}

/// A sphere's smooth indicator 0.5 - (|p - c| - r) / voxel, clamped to [0, 1]: its 0.5 level is the sphere.
std::vector<float> SphereGrid(int n, float voxel, const Eigen::Vector3f& centre, float radius) {
  std::vector<float> values(static_cast<size_t>(n) * n * n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3f p = (Eigen::Vector3f(i, j, k) + Eigen::Vector3f::Constant(0.5f)) * voxel;
        values[(static_cast<size_t>(i) * n + j) * n + k] =
            std::clamp(0.5f - ((p - centre).norm() - radius) / voxel, 0.f, 1.f);
      }
  return values;
}

TEST(MarchingCubes, GridSphereIsClosedOutwardAndOnTheSphere) {
  const int n = 32;
  const float voxel = 0.0075f, radius = 0.07f;
  const Eigen::Vector3f centre = Eigen::Vector3f::Constant(0.12f);
  const TriangleMesh mesh = MarchingCubesGrid(SphereGrid(n, voxel, centre, radius), {n, n, n}, voxel);
  ASSERT_FALSE(mesh.triangles.empty());
  const MeshStats stats = ComputeMeshStats(mesh);
  EXPECT_TRUE(stats.ClosedOutward());
  EXPECT_EQ(stats.components, 1);
  for (const auto& v : mesh.vertices) EXPECT_NEAR((v - centre).norm(), radius, 0.1f * voxel);  // linear along edges, not radial
  const double volume = 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
  EXPECT_NEAR(stats.signed_volume_m3, volume, 0.01 * volume);
}

TEST(MarchingCubes, GridTouchingItsFacesIsClosedThere) {
  // A 0/1 box filling the grid's corner region: closed at the faces by the outside value.
  const int n = 6;
  std::vector<float> values(n * n * n, 0.f);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < 2; ++k) values[(i * n + j) * n + k] = 1.f;
  const TriangleMesh mesh = MarchingCubesGrid(values, {n, n, n}, 1.f);
  const MeshStats stats = ComputeMeshStats(mesh);
  EXPECT_TRUE(stats.ClosedOutward());
  // The 0.5 level of a 0/1 grid lies half way between centres: the box [-0.5+0.5, 3] x [0, 6] x [0, 2] in metres.
  const Eigen::AlignedBox3f box = mesh.Bounds();
  EXPECT_NEAR(box.min().x(), 0.f, 1e-6f);
  EXPECT_NEAR(box.max().x(), 3.f, 1e-6f);
  EXPECT_NEAR(box.max().y(), 6.f, 1e-6f);
  EXPECT_NEAR(box.max().z(), 2.f, 1e-6f);
}

TEST(MarchingCubes, GridSizeMismatchThrows) {
  EXPECT_THROW(MarchingCubesGrid(std::vector<float>(10), {2, 2, 2}, 1.f), std::invalid_argument);
}

}  // namespace
}  // namespace keyshape
