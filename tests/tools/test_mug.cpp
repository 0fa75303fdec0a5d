// Procedural mugs: 200 random instances are closed, outward-facing, single, self-intersection-free meshes (CGAL's
// exact test), within the documented ranges, with keypoints where they belong.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/common/MeshChecks.hpp"
#include "tools/sim/Mug.hpp"

namespace keyshape::sim {
namespace {

const Eigen::Vector3d& Find(const ObjectModel& model, const std::string& name) {
  for (const auto& keypoint : model.keypoints) {
    if (keypoint.name == name) return keypoint.position;
  }
  throw std::runtime_error("no keypoint " + name);
}

/// Largest radius of the body at height z, from the vertices on the side away from the handle.
double BodyRadiusAt(const TriangleMesh& mesh, double z) {
  double radius = 0;
  for (const auto& v : mesh.vertices) {
    if (v.x() < 0 && std::abs(v.z() - z) < 0.003) radius = std::max(radius, std::hypot(double(v.x()), double(v.y())));
  }
  return radius;
}

double RangeMin(const std::string& name) {
  for (const auto& r : MugParameterRanges()) if (r.name == name) return r.min;
  return NAN;
}
double RangeMax(const std::string& name) {
  for (const auto& r : MugParameterRanges()) if (r.name == name) return r.max;
  return NAN;
}

TEST(Mug, TwoHundredInstancesAreClosedManifoldsWithKeypointsInPlace) {
  int shapes[3] = {0, 0, 0};
  for (int seed = 0; seed < 200; ++seed) {
    Rng rng(seed);
    const MugParams p = SampleMugParams(rng);
    const ObjectModel mug = BuildMug(p);
    const MeshStats stats = ComputeMeshStats(mug.mesh);
    ASSERT_TRUE(stats.ClosedOutward()) << "seed " << seed << ": boundary " << stats.boundary_edges << " non-manifold "
                                       << stats.non_manifold_edges << " misoriented " << stats.misoriented_edges;
    ASSERT_EQ(stats.components, 1) << seed;
    ASSERT_FALSE(test::SelfIntersects(mug.mesh)) << seed;
    const Eigen::AlignedBox3f box = mug.mesh.Bounds();
    EXPECT_NEAR(box.min().z(), 0, 1e-6) << seed;
    EXPECT_NEAR(box.max().z(), p.height_m, 1e-5) << seed;
    EXPECT_GE(p.height_m, RangeMin("height_m"));
    EXPECT_LE(p.height_m, RangeMax("height_m"));
    EXPECT_GE(p.rim_radius_m, RangeMin("rim_radius_m"));
    EXPECT_LE(p.rim_radius_m, RangeMax("rim_radius_m"));
    EXPECT_GE(p.handle_thickness_m, 0.006);
    EXPECT_LE(p.handle_thickness_m, 0.014);
    EXPECT_GE(p.wall_thickness_m, 0.002);
    EXPECT_LE(p.wall_thickness_m, 0.006);
    // Keypoints: bottom on the table at the axis, top at the rim's height above it, handle outside the body.
    const Eigen::Vector3d bottom = Find(mug, "bottom_center"), top = Find(mug, "top_center");
    const Eigen::Vector3d handle = Find(mug, "handle_center");
    EXPECT_EQ(bottom, Eigen::Vector3d::Zero());
    EXPECT_NEAR((top - bottom).z(), p.height_m, 1e-9);
    EXPECT_NEAR(top.head<2>().norm(), 0, 1e-9);
    EXPECT_GT(std::hypot(handle.x(), handle.y()),
              BodyRadiusAt(mug.mesh, handle.z()) + 0.5 * p.handle_thickness_m) << seed;
    EXPECT_GT(handle.z(), 0);
    EXPECT_LT(handle.z(), p.height_m);
    EXPECT_EQ(mug.mesh.vertex_colors.size(), mug.mesh.vertices.size());
    ++shapes[p.handle_shape == "round" ? 0 : p.handle_shape == "d" ? 1 : 2];
  }
  for (const int count : shapes) EXPECT_GT(count, 30);  // every handle shape is drawn
}

TEST(Mug, SameSeedSameMesh) {
  Rng a(42), b(42);
  const ObjectModel first = BuildMug(SampleMugParams(a)), second = BuildMug(SampleMugParams(b));
  ASSERT_EQ(first.mesh.vertices.size(), second.mesh.vertices.size());
  for (size_t i = 0; i < first.mesh.vertices.size(); ++i) ASSERT_EQ(first.mesh.vertices[i], second.mesh.vertices[i]);
  EXPECT_EQ(first.parameters, second.parameters);
}

TEST(Mug, RejectsParametersItCannotBuild) {
  MugParams p;
  EXPECT_EQ(MugProblem(p), "");
  p.wall_thickness_m = 0;
  EXPECT_THROW(BuildMug(p), std::invalid_argument);
  p = MugParams{};
  p.handle_top = 0.2;  // below the lower attachment
  EXPECT_NE(MugProblem(p), "");
  p = MugParams{};
  p.handle_span_m = 0.008;  // no room for a finger
  EXPECT_NE(MugProblem(p), "");
  p = MugParams{};
  p.handle_shape = "teacup";
  EXPECT_NE(MugProblem(p), "");
  for (const auto& range : MugParameterRanges()) EXPECT_LT(range.min, range.max) << range.name;
}

}  // namespace
}  // namespace keyshape::sim
