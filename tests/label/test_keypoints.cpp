#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "datasets/Error.hpp"
#include "label/Keypoints.hpp"
#include "label/ModelFit.hpp"
#include "tests/common/Fixtures.hpp"
#include "tools/sim/Mug.hpp"
#include "tools/sim/Random.hpp"
#include "tools/sim/Shoe.hpp"

namespace keyshape::label {
namespace {

namespace fs = std::filesystem;
using sim::Rng;
constexpr double kPi = std::numbers::pi;
const std::array<uint8_t, 3> kInside{1, 2, 3};

/// A world frame in which the table is z = 0 (flat) or tilted by 35 degrees about a random axis, shifted.
Eigen::Isometry3d WorldFromTable(Rng& rng, bool tilted) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (!tilted) return T;
  const double a = rng.Uniform(0, 2 * kPi);
  T.linear() = Eigen::AngleAxisd(35 * kPi / 180, Eigen::Vector3d(std::cos(a), std::sin(a), 0)).toRotationMatrix() *
               Eigen::AngleAxisd(rng.Uniform(0, 2 * kPi), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
  return T;
}

Plane TableIn(const Eigen::Isometry3d& T_world_table) {
  Plane table;
  table.normal = T_world_table.linear().col(2);
  table.offset = -table.normal.dot(T_world_table.translation());
  return table;
}

/// Makes a model mesh look reconstructed: ~1 mm vertex noise, everything below 3 mm replaced by a flat cap on the
/// table; optionally drops the triangles coloured `drop_rgb` (a mug's inside). Table frame in, table frame out.
TriangleMesh Degrade(TriangleMesh mesh, Rng& rng, const std::array<uint8_t, 3>* drop_rgb = nullptr) {
  if (drop_rgb) {
    std::erase_if(mesh.triangles, [&](const Eigen::Vector3i& t) {
      return mesh.vertex_colors[t[0]] == *drop_rgb && mesh.vertex_colors[t[1]] == *drop_rgb &&
             mesh.vertex_colors[t[2]] == *drop_rgb;
    });
  }
  for (auto& v : mesh.vertices) {
    v += 0.0006f * Eigen::Vector3f(float(rng.Normal()), float(rng.Normal()), float(rng.Normal()));
    if (v.z() < 0.003f) v.z() = 0;
  }
  mesh.vertex_normals.clear();
  return mesh;
}

/// Fills the shoe's collar opening with a patch, as hole filling does when the cavity was not seen: drops the
/// lip's inner half, the cavity and the insole, and fans the lip's top ring to its centroid. Relies on BuildShoe's
/// layout (a bottom pole, 80 rays of 97 profile samples, a top pole; the lip's top is sample 51 of a ray).
TriangleMesh PatchShoeOpening(TriangleMesh mesh) {
  constexpr int kRays = 80, kRows = 97, kLipTop = 51;
  if (mesh.vertices.size() != 2 + kRays * kRows) {
    ADD_FAILURE() << "BuildShoe's layout changed: " << mesh.vertices.size() << " vertices";
    return mesh;
  }
  auto row = [&](int v) { return v == 0 ? -1 : v == int(mesh.vertices.size()) - 1 ? kRows : (v - 1) % kRows; };
  std::erase_if(mesh.triangles, [&](const Eigen::Vector3i& t) {
    return row(t[0]) > kLipTop || row(t[1]) > kLipTop || row(t[2]) > kLipTop;
  });
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  for (int i = 0; i < kRays; ++i) centre += mesh.vertices[1 + i * kRows + kLipTop] / float(kRays);
  mesh.vertices.push_back(centre);
  mesh.vertex_colors.push_back(mesh.vertex_colors.back());
  const int c = int(mesh.vertices.size()) - 1;
  for (int i = 0; i < kRays; ++i) {
    mesh.triangles.emplace_back(1 + i * kRows + kLipTop, 1 + ((i + 1) % kRays) * kRows + kLipTop, c);
  }
  return mesh;
}

struct Errors {
  std::map<std::string, std::vector<double>> by_name;
  std::vector<std::string> order;
  void Add(const std::string& name, double error_m) {
    if (!by_name.count(name)) order.push_back(name);
    by_name[name].push_back(error_m);
  }
  static double Median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  }
  void Print(const std::string& category) const {
    for (const auto& name : order) {
      const auto& e = by_name.at(name);
      std::printf("%s %-14s median %.2f mm  max %.2f mm  (n=%zu)\n", category.c_str(), name.c_str(), 1000 * Median(e),
                  1000 * *std::max_element(e.begin(), e.end()), e.size());
    }
  }
};

/// Runs the heuristic on `model` placed on a table (random yaw and position) in a flat and a tilted world.
/// Counts in `unsure` the estimates that report a problem; only `tolerated` (a substring) is not a failure.
void Measure(const sim::ObjectModel& model, Rng& rng, bool drop_inside, Errors& errors, int& unsure,
             const std::string& tolerated = "") {
  for (const bool tilted : {false, true}) {
    Eigen::Isometry3d T_table_object = Eigen::Isometry3d::Identity();
    T_table_object.linear() = Eigen::AngleAxisd(rng.Uniform(0, 2 * kPi), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T_table_object.translation() = Eigen::Vector3d(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3), 0);
    const Eigen::Isometry3d T_world_table = WorldFromTable(rng, tilted);
    TriangleMesh mesh = model.mesh;
    mesh.Transform(T_table_object.cast<float>());
    mesh = Degrade(std::move(mesh), rng, drop_inside ? &kInside : nullptr);
    mesh.Transform(T_world_table.cast<float>());
    const KeypointEstimate estimate = CategoryKeypoints(model.category, mesh, TableIn(T_world_table));
    if (!estimate.ok()) {
      ++unsure;
      if (!tolerated.empty() && estimate.problem.find(tolerated) != std::string::npos) continue;
      ADD_FAILURE() << model.category << (tilted ? " (tilted)" : "") << ": " << estimate.problem << "\n"
                    << model.parameters.dump();
      continue;
    }
    ASSERT_EQ(estimate.keypoints.size(), model.keypoints.size());
    for (size_t k = 0; k < model.keypoints.size(); ++k) {
      EXPECT_EQ(estimate.keypoints[k].name, model.keypoints[k].name);
      const Eigen::Vector3d truth = T_world_table * T_table_object * model.keypoints[k].position;
      errors.Add(model.keypoints[k].name, (estimate.keypoints[k].world - truth).norm());
    }
  }
}

TEST(Keypoints, MugHeuristicMatchesTheSimulatorsKeypoints) {
  Rng rng(test::TestSeed(11));
  Errors errors;
  int unsure = 0;
  for (int i = 0; i < 20; ++i) {
    sim::MugParams params = sim::SampleMugParams(rng);
    params.outside_rgb = {200, 60, 50};
    params.inside_rgb = kInside;
    Measure(sim::BuildMug(params), rng, i % 2 == 1, errors, unsure);
  }
  errors.Print("mug");
  EXPECT_EQ(unsure, 0);
  // Seeds 11 (the default) and 1-5 (KEYSHAPE_TEST_SEED): worst median 0.54 mm (top_center), worst error 1.03 mm
  // (handle_center); the bounds are 1.5 times those (were 5 and 12 mm).
  for (const auto& [name, e] : errors.by_name) {
    EXPECT_LE(Errors::Median(e), 0.0008) << name;
    EXPECT_LE(*std::max_element(e.begin(), e.end()), 0.00155) << name;
  }
}

TEST(Keypoints, ShoeHeuristicMatchesTheSimulatorsKeypoints) {
  Rng rng(test::TestSeed(12));
  Errors errors;
  int unsure = 0, patched_unsure = 0;
  for (int i = 0; i < 20; ++i) {
    sim::ObjectModel shoe = sim::BuildShoe(sim::SampleShoeParams(rng));
    // A patched opening may hide the tongue: the heuristic must then say so rather than guess.
    const bool patched = i % 2 == 1;
    if (patched) shoe.mesh = PatchShoeOpening(std::move(shoe.mesh));
    Measure(shoe, rng, false, errors, patched ? patched_unsure : unsure, patched ? "cannot place the tongue" : "");
  }
  errors.Print("shoe");
  std::printf("shoe: %d of 20 open and %d of 20 patched estimates unsure\n", unsure, patched_unsure);
  EXPECT_EQ(unsure, 0);
  std::vector<double> all;
  for (const auto& [name, e] : errors.by_name) all.insert(all.end(), e.begin(), e.end());
  std::printf("shoe: median of all keypoints %.2f mm\n", 1000 * Errors::Median(all));
  // Seeds 12 (the default) and 1-5: 0.97 mm at worst (seed 12); the bound is 1.5 times that (was 5 mm).
  EXPECT_LE(Errors::Median(all), 0.00145);
}

/// Closed cylinder (or a box with `sides` = 4) of the given size, standing on z = 0.
TriangleMesh Prism(double radius_m, double height_m, int sides, double stretch_x = 1) {
  return test::ClosedPrism(Eigen::Vector3d::Zero(), radius_m, height_m, sides, stretch_x);
}

TEST(Keypoints, UnsureWithoutAHandleOrAnElongatedFootprint) {
  Rng rng(3);
  const TriangleMesh cylinder = Degrade(Prism(0.04, 0.1, 120), rng);
  EXPECT_EQ(MugKeypoints(cylinder, {}).problem, "no handle found");
  const KeypointEstimate box_mug = MugKeypoints(Prism(0.06, 0.1, 4), {});
  EXPECT_FALSE(box_mug.ok());
  EXPECT_TRUE(box_mug.keypoints.empty());
  const KeypointEstimate box = ShoeKeypoints(Degrade(Prism(0.12, 0.08, 4), rng), {});
  EXPECT_NE(box.problem.find("not elongated"), std::string::npos) << box.problem;
  const KeypointEstimate bar = ShoeKeypoints(Degrade(Prism(0.07, 0.08, 4, 3.0), rng), {});
  EXPECT_NE(bar.problem.find("not clearly different"), std::string::npos) << bar.problem;
  EXPECT_FALSE(MugKeypoints(TriangleMesh{}, {}).ok());
  EXPECT_EQ(CategoryKeypoints("bottle", cylinder, {}).problem,
            "no keypoint heuristic for category bottle (pass --keypoints FILE)");
  Plane bad;
  bad.normal = Eigen::Vector3d::Zero();
  EXPECT_THROW(MugKeypoints(cylinder, bad), std::invalid_argument);
}

TEST(Keypoints, TheRealYcbMugHasAHandleAndItsCentresOnTheAxis) {
  const fs::path ycb = test::RealData("mesh_ycb_025_mug");
  KS_SKIP_WITHOUT(ycb);
  TriangleMesh mug = ReadMesh(ycb / "textured.obj", {.scale = 0.01});
  const Eigen::AlignedBox3f bounds = mug.Bounds();
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.translation() = Eigen::Vector3f(0.2f, -0.1f, -bounds.min().z());
  mug.Transform(T);
  const KeypointEstimate estimate = MugKeypoints(mug, {});
  ASSERT_TRUE(estimate.ok()) << estimate.problem;
  for (const auto& k : estimate.keypoints) {
    std::printf("ycb mug %-14s %.4f %.4f %.4f\n", k.name.c_str(), k.world.x(), k.world.y(), k.world.z());
  }
  const double height = bounds.sizes().z();
  EXPECT_NEAR(estimate.keypoints[0].world.z(), 0.0, 1e-6);
  EXPECT_NEAR(estimate.keypoints[1].world.z(), height, 0.004);
  const Eigen::Vector3f box_centre = mug.Bounds().center();
  EXPECT_LT((estimate.keypoints[0].world.head<2>() - box_centre.head<2>().cast<double>()).norm(), 0.03);
  // The handle stands out of the body: further from the axis than the body's radius (~4.3 cm).
  const Eigen::Vector3d handle = estimate.keypoints[2].world - estimate.keypoints[0].world;
  EXPECT_GT(handle.head<2>().norm(), 0.05);
  EXPECT_GT(handle.z(), 0.2 * height);
  EXPECT_LT(handle.z(), 0.8 * height);
}

// ---- keypoint files ----

TEST(KeypointFile, ReadsTheSimulatorsJsonAndAMap) {
  const fs::path dir = test::TempDir();
  test::WriteText(dir / "list.json", R"({"frame": "world", "keypoints": [
      {"name": "top_center", "world": [0.1, 0.2, 0.3]}, {"name": "bottom_center", "world": [0.1, 0.2, 0.0]}]})");
  const auto list = ReadKeypointFile(dir / "list.json");
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].name, "top_center");
  EXPECT_TRUE(list[0].world.isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  test::WriteText(dir / "map.json", R"({"frame": "world", "keypoints": {"zeta": [1, 2, 3], "alpha": [4, 5, 6]}})");
  const auto map = ReadKeypointFile(dir / "map.json");
  ASSERT_EQ(map.size(), 2u);
  EXPECT_EQ(map[0].name, "zeta");  // file order, not sorted
  EXPECT_TRUE(map[1].world.isApprox(Eigen::Vector3d(4, 5, 6)));
}

TEST(KeypointFile, ObjectFrameIsMappedByTWorldObject) {
  const fs::path dir = test::TempDir();
  // A quarter turn about z and a shift: object (1, 0, 0) -> world (10, 1, 0.5).
  test::WriteText(dir / "object.json", R"({"frame": "object", "T_world_object": [[0, -1, 0, 10], [1, 0, 0, 0],
      [0, 0, 1, 0.5], [0, 0, 0, 1]], "keypoints": [{"name": "a", "object": [1, 0, 0]}]})");
  EXPECT_TRUE(ReadKeypointFile(dir / "object.json")[0].world.isApprox(Eigen::Vector3d(10, 1, 0.5)));
  test::WriteText(dir / "object.yaml",
                  "%YAML:1.0\nframe: object\nT_world_object: [0, -1, 0, 10, 1, 0, 0, 0, 0, 0, 1, 0.5, 0, 0, 0, 1]\n"
                  "keypoints:\n  a: [1, 0, 0]\n  b: [0, 0, 1]\n");
  const auto yaml = ReadKeypointFile(dir / "object.yaml");
  ASSERT_EQ(yaml.size(), 2u);
  EXPECT_TRUE(yaml[0].world.isApprox(Eigen::Vector3d(10, 1, 0.5)));
  EXPECT_TRUE(yaml[1].world.isApprox(Eigen::Vector3d(10, 0, 1.5)));
}

TEST(KeypointFile, ReadsYamlLists) {
  const fs::path dir = test::TempDir();
  test::WriteText(dir / "list.yml", "frame: world\nkeypoints:\n  - name: tongue\n    world: [0.5, 0.25, 0.125]\n"
                                    "  - name: toe_top\n    world: [1, 2, 3]\n");
  const auto list = ReadKeypointFile(dir / "list.yml");
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[1].name, "toe_top");
  EXPECT_TRUE(list[0].world.isApprox(Eigen::Vector3d(0.5, 0.25, 0.125)));
}

TEST(KeypointFile, BadFilesThrowInputErrorNamingTheFileAndTheProblem) {
  const fs::path dir = test::TempDir();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"keypoints": [{"name": "a", "world": [1, 2, 3]}]})", "frame"},
      {R"({"frame": "camera", "keypoints": [{"name": "a", "world": [1, 2, 3]}]})", "unknown frame"},
      {R"({"frame": "world", "keypoints": [{"name": "a", "world": [1, 2]}]})", "2 coordinates"},
      {R"({"frame": "world", "keypoints": [{"name": "a", "world": [1, 2, 3]}, {"name": "a", "world": [1, 2, 3]}]})",
       "duplicate keypoint a"},
      {R"({"frame": "world", "keypoints": []})", "no keypoints"},
      {R"({"frame": "world", "keypoints": [{"world": [1, 2, 3]}]})", "no \"name\""},
      {R"({"frame": "object", "keypoints": {"a": [1, 2, 3]}})", "T_world_object"},
      {R"({"frame": "object", "T_world_object": [1, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
           "keypoints": {"a": [1, 2, 3]}})", "not a rigid transform"},
      {R"({"frame": "world", "keypoints": {"a": [1, 2, "x"]}})", "non-number"},
      {R"({"frame": "world", "keypoints": [)", "not valid JSON"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const fs::path file = dir / ("bad" + std::to_string(i) + ".json");
    test::WriteText(file, cases[i].first);
    try {
      ReadKeypointFile(file);
      ADD_FAILURE() << "no error for " << cases[i].first;
    } catch (const InputError& error) {
      EXPECT_EQ(error.file(), file);
      EXPECT_NE(error.reason().find(cases[i].second), std::string::npos) << error.what();
    }
  }
  const std::vector<std::pair<std::string, std::string>> yaml_cases = {
      {"frame: world\nkeypoints:\n  a: [1, 2]\n", "2 coordinates"},
      {"frame: world\nkeypoints:\n  a: [1, 2, .nan]\n", "non-finite"},
      {"frame: world\nkeypoints:\n  a: [1, 2, 3]\n  a: [1, 2, 3]\n", "duplicate keypoint a"},
      {"keypoints:\n  a: [1, 2, 3]\n", "frame"},
      {"frame: world\nkeypoints: [\n", "YAML"},
  };
  for (size_t i = 0; i < yaml_cases.size(); ++i) {
    const fs::path file = dir / ("bad" + std::to_string(i) + ".yaml");
    test::WriteText(file, yaml_cases[i].first);
    try {
      ReadKeypointFile(file);
      ADD_FAILURE() << "no error for " << yaml_cases[i].first;
    } catch (const InputError& error) {
      EXPECT_EQ(error.file(), file);
      EXPECT_NE(error.reason().find(yaml_cases[i].second), std::string::npos) << error.what();
    }
  }
  test::WriteText(dir / "points.txt", "a 1 2 3\n");
  EXPECT_THROW(ReadKeypointFile(dir / "points.txt"), InputError);
  EXPECT_THROW(ReadKeypointFile(dir / "missing.json"), InputError);
}

}  // namespace

// A model in its own units and axes (centimetres, y up), aligned onto the object where it stands: the similarity and
// the keypoints it carries come back, for mugs (whose handle alone breaks their symmetry) and shoes. The fit on a
// real label mesh (closed from a noisy scan) is tested end to end by Example.ANewCategoryFromMeshes.
TEST(ModelFit, RecoversTheScaleTurnAndKeypointsOfAModelInOtherUnitsAndAxes) {
  for (const std::string category : {"mug", "shoe"}) {
    SCOPED_TRACE(category);
    for (uint64_t seed = 0; seed < 3; ++seed) {
      keyshape::sim::Rng rng(seed);
      const keyshape::sim::ObjectModel object = category == "mug"
                                                    ? keyshape::sim::BuildMug(keyshape::sim::SampleMugParams(rng))
                                                    : keyshape::sim::BuildShoe(keyshape::sim::SampleShoeParams(rng));
      // The model: centimetres, its up along +y (a mesh file's frame).
      Eigen::Matrix3d to_model;
      to_model << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // z up -> y up
      TriangleMesh model = object.mesh;
      for (auto& v : model.vertices) v = (100.0 * (to_model * v.cast<double>())).cast<float>();
      // The object where the scan found it: 1.07 times the model's size (a category's meshes are scaled), turned.
      const double true_scale = 0.0107;
      const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.7 + seed, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX())).toRotationMatrix() *
                                to_model.transpose();
      const Eigen::Vector3d t(0.12, -0.31, 0.74);
      TriangleMesh world = model;
      for (auto& v : world.vertices) v = (true_scale * (R * v.cast<double>()) + t).cast<float>();
      for (const bool upright : {true, false}) {
        std::optional<keyshape::label::Upright> up;
        if (upright) up = keyshape::label::Upright{Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()};
        const keyshape::label::ModelFit fit = keyshape::label::FitModel(model, world, up);
        std::printf("%s %d %s: scale %.5f (true %.5f), RMS %.2f mm, within 5 mm %.3f\n", category.c_str(), int(seed),
                    upright ? "upright" : "any", fit.scale, true_scale, 1e3 * fit.rms_m, fit.within_5mm);
        EXPECT_NEAR(fit.scale / true_scale, 1.0, 0.005);
        EXPECT_LT(fit.rms_m, 5e-4);
        EXPECT_GT(fit.within_5mm, 0.99);
        for (const auto& k : object.keypoints) {
          const Eigen::Vector3d in_model = 100.0 * (to_model * k.position);
          const Eigen::Vector3d expected = true_scale * (R * in_model) + t;
          EXPECT_LT((fit.Apply(in_model) - expected).norm(), 1e-3) << k.name;
        }
      }
    }
  }
}

}  // namespace keyshape::label
