// Shape metrics against brute force and analytic cases.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "datasets/ShapeMetrics.hpp"
#include "datasets/Statistics.hpp"

namespace keyshape {
namespace {

std::vector<Eigen::Vector3f> RandomPoints(int n, float scale, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<Eigen::Vector3f> out;
  for (int i = 0; i < n; ++i) out.emplace_back(u(rng), u(rng), u(rng));
  return out;
}

TEST(ShapeMetrics, NearestDistancesMatchBruteForce) {
  const auto points = RandomPoints(500, 0.1f, 1);
  auto queries = RandomPoints(300, 0.3f, 2);  // many beyond the points' bounds
  queries.emplace_back(5.f, -3.f, 0.f);
  queries.emplace_back(1000.f, 20.f, -300.f);  // far away: looked up without searching empty shells out to it
  const auto found = NearestDistances(queries, points);
  const auto index = NearestIndices(queries, points);
  for (size_t q = 0; q < queries.size(); ++q) {
    float best = 1e9f;
    for (const auto& p : points) best = std::min(best, (p - queries[q]).norm());
    EXPECT_FLOAT_EQ(found[q], best) << q;
    EXPECT_FLOAT_EQ((points[index[q]] - queries[q]).norm(), best) << q;
  }
  EXPECT_TRUE(std::isinf(NearestDistances(queries, {})[0]));
  // Points on a plane (a box without thickness), as a surface's are, against the same queries.
  auto flat = RandomPoints(4000, 0.1f, 3);
  for (auto& p : flat) p.z() = 0.02f;
  const auto on_plane = NearestDistances(queries, flat);
  for (size_t q = 0; q < queries.size(); ++q) {
    float best = 1e9f;
    for (const auto& p : flat) best = std::min(best, (p - queries[q]).norm());
    EXPECT_FLOAT_EQ(on_plane[q], best) << q;
  }
}

TEST(ShapeMetrics, ComparesShiftedSurfaces) {
  // Two parallel unit squares 3 mm apart, densely sampled.
  TriangleMesh square;
  square.vertices = {{0, 0, 0}, {0.1f, 0, 0}, {0.1f, 0.1f, 0}, {0, 0.1f, 0}};
  square.triangles = {{0, 1, 2}, {0, 2, 3}};
  TriangleMesh shifted = square;
  for (auto& v : shifted.vertices) v.z() += 0.003f;
  const auto a = SampleSurface(square, 4000, 1), b = SampleSurface(shifted, 4000, 2);
  ASSERT_EQ(a.size(), 4000u);
  for (const auto& p : a) EXPECT_TRUE(p.x() >= 0 && p.x() <= 0.1f && p.y() >= 0 && p.y() <= 0.1f && p.z() == 0);
  const SurfaceComparison near = CompareSurfaces(a, b, 0.005);
  EXPECT_NEAR(near.chamfer_m, 0.003, 0.0003);
  EXPECT_DOUBLE_EQ(near.fscore, 1.0);
  const SurfaceComparison tight = CompareSurfaces(a, b, 0.002);
  EXPECT_DOUBLE_EQ(tight.fscore, 0.0);
  const SurfaceComparison same = CompareSurfaces(a, a, 0.001);
  EXPECT_DOUBLE_EQ(same.chamfer_m, 0.0);
  EXPECT_DOUBLE_EQ(same.fscore, 1.0);
  EXPECT_DOUBLE_EQ(CompareSurfaces({}, a, 0.005).fscore, 0.0);
  EXPECT_TRUE(std::isinf(CompareSurfaces({}, a, 0.005).chamfer_m));
}

TEST(ShapeMetrics, OccupancyIoU) {
  const std::vector<uint8_t> a = {1, 1, 0, 0, 1}, b = {1, 0, 0, 1, 1}, empty(5, 0);
  EXPECT_DOUBLE_EQ(OccupancyIoU(a.data(), b.data(), 5), 2.0 / 4.0);
  EXPECT_DOUBLE_EQ(OccupancyIoU(empty.data(), empty.data(), 5), 1.0);
}

TEST(Statistics, MeanAndMedian) {
  EXPECT_DOUBLE_EQ(Mean(std::vector<double>{1, 2, 6}), 3.0);
  EXPECT_DOUBLE_EQ(Median(std::vector<double>{6, 1, 2}), 2.0);
  EXPECT_DOUBLE_EQ(Median(std::vector<float>{4, 1, 3, 2}), 3.0);  // the upper middle of an even count
  EXPECT_TRUE(std::isnan(Mean(std::vector<double>{})));
  EXPECT_TRUE(std::isnan(Median(std::vector<int>{})));
}

}  // namespace
}  // namespace keyshape
