// Procedural shoes: random instances are closed, outward-facing, self-intersection free, within their documented
// ranges, resting on z = 0, with keypoints where they belong; the same seed gives the same mesh.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "datasets/Mesh.hpp"
#include "tests/common/MeshChecks.hpp"
#include "tools/sim/Shoe.hpp"

namespace {

using keyshape::TriangleMesh;
using keyshape::sim::ObjectModel;
using keyshape::sim::Rng;
using keyshape::sim::ShoeParams;

constexpr int kInstances = 200;

ObjectModel RandomShoe(uint64_t seed, ShoeParams* params = nullptr) {
  Rng rng(seed);
  const ShoeParams sampled = keyshape::sim::SampleShoeParams(rng);
  if (params) *params = sampled;
  return keyshape::sim::BuildShoe(sampled);
}

Eigen::Vector3d KeypointPosition(const ObjectModel& model, const std::string& name) {
  for (const auto& keypoint : model.keypoints) {
    if (keypoint.name == name) return keypoint.position;
  }
  ADD_FAILURE() << "no keypoint " << name;
  return Eigen::Vector3d::Zero();
}

double MinTriangleArea_m2(const TriangleMesh& mesh) {
  double smallest = std::numeric_limits<double>::infinity();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[t[2]].cast<double>();
    smallest = std::min(smallest, 0.5 * (b - a).cross(c - a).norm());
  }
  return smallest;
}

}  // namespace

TEST(Shoe, RandomInstancesAreClosedOutwardAndSimple) {
  for (uint64_t seed = 0; seed < kInstances; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const ObjectModel model = RandomShoe(seed);
    const TriangleMesh& mesh = model.mesh;
    EXPECT_EQ(model.category, "shoe");
    EXPECT_NO_THROW(mesh.Validate());
    const keyshape::MeshStats stats = keyshape::ComputeMeshStats(mesh);
    EXPECT_TRUE(stats.ClosedOutward()) << stats.boundary_edges << " " << stats.non_manifold_edges << " "
                                       << stats.misoriented_edges << " " << stats.signed_volume_m3;
    EXPECT_EQ(stats.components, 1);
    EXPECT_FALSE(keyshape::test::SelfIntersects(mesh));
    EXPECT_GT(MinTriangleArea_m2(mesh), 1e-10);
    EXPECT_GE(mesh.triangles.size(), 4000u);
    EXPECT_LE(mesh.triangles.size(), 20000u);
    EXPECT_EQ(mesh.vertex_colors.size(), mesh.vertices.size());
  }
}

TEST(Shoe, BoundsMatchParameters) {
  for (uint64_t seed = 0; seed < kInstances; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    ShoeParams p;
    const ObjectModel model = RandomShoe(seed, &p);
    const Eigen::AlignedBox3f box = model.mesh.Bounds();
    EXPECT_NEAR(box.min().z(), 0.0, 1e-6);
    EXPECT_NEAR(box.sizes().x(), p.length_m, 1e-3);
    EXPECT_NEAR(box.center().x(), 0.0, 1e-3);
    EXPECT_NEAR(box.sizes().y(), p.width_ratio * p.length_m, 2e-3);
    EXPECT_NEAR(box.center().y(), 0.0, 1e-4);
    const double top_m = std::max(KeypointPosition(model, "heel_top").z(), KeypointPosition(model, "tongue").z());
    EXPECT_GT(box.max().z(), top_m - 1e-4);
    // The collar follows the insole, so behind the tongue a steep heel drop lifts it a little above both ends.
    EXPECT_LT(box.max().z(), top_m + 0.5 * p.heel_drop_m + 2e-3);
    EXPECT_GT(box.max().z(), p.sole_thickness_m + p.heel_drop_m + p.collar_height_m - p.collar_dip_m - 1e-4);
  }
}

TEST(Shoe, RestsOnHeelAndBall) {
  for (uint64_t seed = 0; seed < kInstances; seed += 10) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    ShoeParams p;
    const ObjectModel model = RandomShoe(seed, &p);
    Eigen::AlignedBox2f contact;
    for (const auto& v : model.mesh.vertices) {
      if (v.z() < 1e-6f) contact.extend(v.head<2>());
    }
    EXPECT_LT(contact.min().x(), -0.4 * p.length_m);  // heel
    EXPECT_GT(contact.max().x(), 0.15 * p.length_m);  // ball
    EXPECT_LT(contact.min().y(), -0.1 * p.length_m);
    EXPECT_GT(contact.max().y(), 0.1 * p.length_m);
  }
}

TEST(Shoe, KeypointsAreWhereTheyBelong) {
  const std::vector<std::string> names = {"toe_top", "toe_bottom", "heel_bottom", "heel_top", "tongue", "sole_center"};
  for (uint64_t seed = 0; seed < kInstances; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    ShoeParams p;
    const ObjectModel model = RandomShoe(seed, &p);
    ASSERT_EQ(model.keypoints.size(), names.size());
    for (size_t i = 0; i < names.size(); ++i) EXPECT_EQ(model.keypoints[i].name, names[i]);
    auto at = [&](const std::string& name) { return KeypointPosition(model, name); };
    EXPECT_GT(at("toe_bottom").x(), at("heel_bottom").x() + 0.9 * p.length_m);
    EXPECT_GT(at("toe_top").x(), at("tongue").x());
    EXPECT_GT(at("tongue").x(), at("heel_top").x());
    EXPECT_GT(at("heel_top").z(), at("heel_bottom").z() + 0.05);
    EXPECT_GT(at("tongue").z(), p.sole_thickness_m + 0.03);
    EXPECT_GT(at("toe_top").z(), at("toe_bottom").z() + 0.01);
    EXPECT_GE(at("toe_bottom").z(), 0.0);
    EXPECT_NEAR(at("sole_center").z(), 0.0, 1e-9);
    EXPECT_NEAR(at("heel_bottom").z(), 0.0, 1e-9);
    Eigen::AlignedBox3d box = model.mesh.Bounds().cast<double>();
    box.min().array() -= 1e-3;
    box.max().array() += 1e-3;
    for (const auto& keypoint : model.keypoints) EXPECT_TRUE(box.contains(keypoint.position)) << keypoint.name;
  }
}

TEST(Shoe, SameSeedGivesIdenticalMesh) {
  const ObjectModel a = RandomShoe(7), b = RandomShoe(7), c = RandomShoe(8);
  ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
  EXPECT_TRUE(std::equal(a.mesh.vertices.begin(), a.mesh.vertices.end(), b.mesh.vertices.begin()));
  EXPECT_TRUE(std::equal(a.mesh.triangles.begin(), a.mesh.triangles.end(), b.mesh.triangles.begin()));
  EXPECT_EQ(a.mesh.vertex_colors, b.mesh.vertex_colors);
  EXPECT_EQ(a.parameters, b.parameters);
  EXPECT_NE(a.parameters, c.parameters);
}

TEST(Shoe, SamplingStaysWithinTheRanges) {
  const auto ranges = keyshape::sim::ShoeParameterRanges();
  const nlohmann::json defaults = keyshape::sim::ShoeParamsJson(ShoeParams{});
  EXPECT_EQ(ranges.size(), defaults.size());  // one range per field
  for (const auto& range : ranges) EXPECT_LT(range.min, range.max) << range.name;
  auto within = [](const nlohmann::json& value, const keyshape::sim::ParameterRange& range) {
    if (!value.is_array()) return value.get<double>() >= range.min && value.get<double>() <= range.max;
    return std::all_of(value.begin(), value.end(),
                       [&](const nlohmann::json& v) { return v.get<double>() >= range.min && v.get<double>() <= range.max; });
  };
  for (uint64_t seed = 0; seed < 1000; ++seed) {
    Rng rng(seed);
    const nlohmann::json sampled = keyshape::sim::ShoeParamsJson(keyshape::sim::SampleShoeParams(rng));
    for (const auto& range : ranges) {
      ASSERT_TRUE(sampled.contains(range.name)) << range.name;
      EXPECT_TRUE(within(sampled[range.name], range)) << range.name << " = " << sampled[range.name];
      EXPECT_TRUE(within(defaults[range.name], range)) << range.name;
    }
  }
}

TEST(Shoe, DefaultsBuildAndRecordEveryField) {
  const ObjectModel model = keyshape::sim::BuildShoe(ShoeParams{});
  EXPECT_TRUE(keyshape::ComputeMeshStats(model.mesh).ClosedOutward());
  EXPECT_EQ(model.parameters, keyshape::sim::ShoeParamsJson(ShoeParams{}));
  EXPECT_DOUBLE_EQ(model.parameters["length_m"].get<double>(), 0.28);
}

TEST(Shoe, ValidateRejectsFieldsOutsideTheRanges) {
  auto with = [](auto change) {
    ShoeParams p;
    change(p);
    return p;
  };
  EXPECT_NO_THROW(ShoeParams{}.Validate());
  EXPECT_THROW(with([](ShoeParams& p) { p.length_m = 0.40; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](ShoeParams& p) { p.width_ratio = 0.2; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](ShoeParams& p) { p.heel_drop_m = -0.01; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](ShoeParams& p) { p.opening_width_ratio = 1.2; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](ShoeParams& p) { p.collar_height_m = std::nan(""); }).Validate(), std::invalid_argument);
  EXPECT_THROW(keyshape::sim::BuildShoe(with([](ShoeParams& p) { p.toe_spring_m = 0.1; })), std::invalid_argument);
}
