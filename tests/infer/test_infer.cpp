// The inference library: a frame of a simulated mug through a small trained model into the planner bundle (which
// Open3D and an XML parser load), automatic segmentation, calls from two threads, bad models; keyshape eval with
// every baseline and the safety experiment; the installed CMake package linked by the example planner program.

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <functional>
#include <regex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <torch/script.h>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/FrameLabels.hpp"
#include "datasets/Image.hpp"
#include "datasets/MarchingCubes.hpp"
#include "datasets/Scan.hpp"
#include "datasets/ShapeMetrics.hpp"
#include "infer/Bundle.hpp"
#include "infer/Perceive.hpp"
#include "label/Label.hpp"
#include "reconstruct/Reconstruct.hpp"
#include "tests/common/Fixtures.hpp"
#include "tests/common/SyntheticDataset.hpp"
#include "tools/eval/Eval.hpp"
#include "tools/report/PlanFigure.hpp"
#include "tools/sim/Simulate.hpp"
#include "train/Train.hpp"
#include "voxelize/Voxelize.hpp"

namespace keyshape::infer {
namespace {
namespace fs = std::filesystem;
using namespace keyshape::eval;  // Eval.* below: the evaluation library (tools/eval), which the planner does not link

/// A small model trained briefly on the synthetic mugs (R=16, 0.24 m), exported; with `decoder` "points", the point
/// decoder. CTest runs each test in its own process: the model is trained once per build of this binary (keyed by
/// its modification time) and published by an atomic rename, so later tests load it. A lock file makes tests that
/// start together (ctest -j) wait for the one that trains instead of training too (under ASan a training takes
/// minutes).
fs::path SmallModel(const std::string& decoder = "grid") {
  return [&] {
    const auto built = fs::last_write_time("/proc/self/exe").time_since_epoch().count();
    const fs::path cached =
        fs::temp_directory_path() / ("keyshape-infer-model-" + decoder + "-" + std::to_string(built) + ".pt");
    const std::string lock_path = cached.string() + ".lock";
    const int lock = ::open(lock_path.c_str(), O_CREAT | O_RDWR, 0644);
    if (lock >= 0) ::flock(lock, LOCK_EX);
    const struct Unlock {
      int fd;
      ~Unlock() {
        if (fd >= 0) ::close(fd);  // releases the lock
      }
    } unlock{lock};
    if (fs::exists(cached)) return cached;
    const fs::path dir = fs::temp_directory_path() / ("keyshape-infer-model-" + decoder + std::to_string(::getpid()));
    fs::remove_all(dir);
    testing::WriteSyntheticDataset(dir / "ds", {.files = 12, .samples_per_file = 16, .handles = true});
    train::TrainConfig c;
    c.dataset = dir / "ds";
    c.out = dir / "run";
    c.epochs = 6;
    c.batch_size = 4;
    c.width = 4;
    c.levels = 3;
    c.learning_rate = 3e-3;
    c.decoder = decoder;
    train::Train(c);
    train::ExportModel(dir / "run", dir / "model.pt");
    fs::rename(dir / "model.pt", cached);
    fs::remove_all(dir);
    return cached;
  }();
}

fs::path SimulatedScan(const fs::path& dir) {
  sim::SimulateConfig simulate;
  simulate.scenes = 1;
  simulate.frames = 2;
  simulate.width = 320;
  simulate.height = 240;
  return sim::Simulate(simulate, dir / "scans").scans.front();
}

bool HavePythonOpen3d() { return std::system("/usr/bin/python3 -c 'import open3d' > /dev/null 2>&1") == 0; }

TEST(Perceive, SimulatedMugFrameGivesTheBundleAPlannerLoads) {
  const fs::path dir = test::TempDir();
  const fs::path scan_path = SimulatedScan(dir);
  const Perceiver perceiver(SmallModel());
  EXPECT_EQ(perceiver.info().keypoint_names, (std::vector<std::string>{"bottom_center", "top_center", "handle_center"}));
  const Perception p = PerceiveScanFrame(perceiver, scan_path, 0, scan_path / "truth" / "masks" / "000000.png");
  const int R = perceiver.info().resolution;
  ASSERT_EQ(p.probabilities.size(), static_cast<size_t>(R * R * R));
  ASSERT_EQ(p.partial.size(), p.probabilities.size());
  EXPECT_GT(p.visible_px, 200);
  EXPECT_TRUE(p.T_world_grid.isApprox(p.T_world_camera * p.T_camera_grid));
  // Everything lies in the frame's grid, in the world frame.
  const Eigen::Isometry3d T_grid_world = p.T_world_grid.inverse();
  for (const auto& v : p.mesh_world.vertices) {
    const Eigen::Vector3d g = T_grid_world * v.cast<double>();
    EXPECT_TRUE((g.array() > -1e-4).all() && (g.array() < perceiver.info().extent_m + 1e-4).all()) << g.transpose();
  }
  ASSERT_FALSE(p.occupied_world.empty());
  ASSERT_EQ(p.keypoints.size(), 3u);
  for (const auto& k : p.keypoints) EXPECT_TRUE(k.world.isApprox(p.T_world_grid * k.grid));
  EXPECT_GT(p.timings.total_ms, 0);

  WriteBundle(dir / "bundle", p, perceiver.info(), "test");
  for (const char* name : {"object.obj", "object_points.pcd", "object_points.ply", "keypoints.yaml", "object.sdf",
                           "occupancy.bt", "result.json"}) {
    EXPECT_TRUE(fs::exists(dir / "bundle" / name)) << name;
  }
  const std::string yaml = ReadFileBytes(dir / "bundle" / "keypoints.yaml");
  EXPECT_NE(yaml.find("handle_center: ["), std::string::npos);
  const auto result = nlohmann::json::parse(ReadFileBytes(dir / "bundle" / "result.json"));
  EXPECT_EQ(result["keypoints"].size(), 3u);
  // The decode level and the collision margin that export chose on the val split: the collision mesh lies outside
  // the surface by about the margin.
  const ModelInfo& info = perceiver.info();
  std::printf("decode threshold %.3f, collision margin %.2f mm (threshold %.3f)\n", info.DecodeThreshold(),
              1e3 * info.collision_margin_m, info.CollisionThreshold());
  EXPECT_FLOAT_EQ(p.threshold, info.DecodeThreshold());
  ASSERT_GT(info.collision_margin_m, 0);
  ASSERT_FALSE(p.collision_mesh_world.triangles.empty());
  EXPECT_EQ(result["files"]["collision_mesh"], "object_collision.obj");
  EXPECT_GT(p.collision_mesh_world.Bounds().volume(), p.mesh_world.Bounds().volume());
  EXPECT_EQ(result["occupied_voxels"].get<size_t>(), p.occupied_world.size());
  if (!HavePythonOpen3d()) GTEST_SKIP() << "python3-open3d absent: the bundle's files were not opened by Open3D";
  test::WriteText(dir / "load.py",
                  "import sys, xml.etree.ElementTree as ET, open3d as o3d\n"
                  "d = sys.argv[1]\n"
                  "m = o3d.io.read_triangle_mesh(d + '/object.obj')\n"
                  "assert len(m.triangles) == int(sys.argv[2]), (len(m.triangles), sys.argv[2])\n"
                  "for f in ['object_points.ply', 'object_points.pcd']:\n"
                  "    assert len(o3d.io.read_point_cloud(d + '/' + f).points) == int(sys.argv[3]), f\n"
                  "root = ET.parse(d + '/object.sdf').getroot()\n"
                  "assert root.tag == 'sdf' and root.get('version') == '1.7'\n"
                  "link = root.find('model/link')\n"
                  "assert link.find('visual/geometry/mesh/uri').text == 'object.obj'\n"
                  "import json\n"
                  "collision = json.load(open(d + '/result.json'))['files']['collision_mesh']\n"
                  "assert link.find('collision/geometry/mesh/uri').text == collision\n"
                  "assert len(o3d.io.read_triangle_mesh(d + '/' + collision).triangles) > 0, collision\n"
                  "assert float(link.find('inertial/mass').text) > 0\n"
                  "keys = dict(l.split(':', 1) for l in open(d + '/keypoints.yaml') if not l.startswith('#'))\n"
                  "assert set(keys) == {'bottom_center', 'top_center', 'handle_center'}, keys\n"
                  "assert all(len(eval(v)) == 3 for v in keys.values())\n");
  const std::string command = "/usr/bin/python3 " + (dir / "load.py").string() + " " + (dir / "bundle").string() + " " +
                              std::to_string(p.mesh_world.triangles.size()) + " " +
                              std::to_string(p.occupied_world.size());
  EXPECT_EQ(std::system(command.c_str()), 0);
}

TEST(Plan, TheBundleOfKeyshapeInferIsPlannedThroughLibsdformatAndFcl) {
  const fs::path dir = test::TempDir();
  const fs::path scan_path = SimulatedScan(dir);
  const Perceiver perceiver(SmallModel());
  const Perception p = PerceiveScanFrame(perceiver, scan_path, 0, scan_path / "truth" / "masks" / "000000.png");
  WriteBundle(dir / "bundle", p, perceiver.info(), "test");
  // The planner reads the object through object.sdf (libsdformat, warnings as errors): its collision mesh.
  const plan::PlanObject object = plan::ReadBundleObject(dir / "bundle");
  EXPECT_EQ(object.category, "mug");
  EXPECT_EQ(object.keypoints.size(), 3u);
  EXPECT_EQ(object.mesh_world.triangles.size(), p.collision_mesh_world.triangles.size());
  report::PlanCommandConfig config;
  config.plan.bundle = dir / "bundle";
  // The small model's collision mesh is its surface moved out by the margin export chose (20 mm, 99 % of its labels'
  // surface inside; 13 mm at the earlier 95 %): in a 95 mm holder the penalty pushes it off the walls and tilts the
  // axis 16 degrees; in a 105 mm one the axis holds.
  config.plan.builtin.container_radius_m = 0.105;
  config.truth_scan = scan_path;
  config.picture_px = 160;
  const report::PlanCommandResult r = report::RunPlan(config);
  const auto json = nlohmann::json::parse(ReadFileBytes(dir / "bundle" / "plan" / "plan.json"));
  EXPECT_EQ(json["format"], "keyshape-plan");
  EXPECT_EQ(json["outcome"], r.plan.outcome);
  EXPECT_TRUE(r.has_truth);
  EXPECT_EQ(json["truth"]["collides"], r.truth_contact.has_value());
  // The small model's keypoints may tip the mug's axis far enough that the place's orientation is out of the arm's
  // reach: then the plan says which waypoint, and no path; otherwise the whole path is in plan.json.
  const std::set<std::string> outcomes = {"success", "ik_failure", "object_collision", "arm_collision",
                                          "gripper_collision"};
  EXPECT_TRUE(outcomes.contains(r.plan.outcome)) << r.plan.outcome;
  EXPECT_LT(r.plan.action.axis_error_deg, 10);
  if (r.plan.outcome == "ik_failure") {
    EXPECT_TRUE(json["ik_failure"] == "pre-grasp" || json["ik_failure"] == "pre-place" ||
                json["ik_failure"].get<std::string>().find("step") != std::string::npos) << json["ik_failure"];
  } else {
    EXPECT_GT(r.plan.motion.path.size(), 40u);
    EXPECT_EQ(json["path"].size(), r.plan.motion.path.size());
  }
  std::printf("plan of the small model's bundle: %s, %.1f ms\n", r.plan.outcome.c_str(), r.plan.total_ms);
  const cv::Mat picture = ReadColorImage(dir / "bundle" / "plan" / "plan.png", 0);
  EXPECT_EQ(picture.cols, 3 * 160);
  EXPECT_EQ(picture.rows, 160);
  // A bundle of another category for this task, or a scene without the task's frame: errors naming the file.
  auto result = nlohmann::json::parse(ReadFileBytes(dir / "bundle" / "result.json"));
  result["category"] = "shoe";
  WriteFileAtomic(dir / "bundle" / "result.json", result.dump());
  try {
    report::RunPlan(config);
    ADD_FAILURE() << "a shoe bundle was planned into the mug container";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("the bundle holds a shoe"), std::string::npos) << error.what();
  }
}

TEST(Perceive, APointDecoderMeshesItsFieldOnItsFinerGrid) {
  const fs::path dir = test::TempDir();
  const fs::path scan_path = SimulatedScan(dir);
  const fs::path mask = scan_path / "truth" / "masks" / "000000.png";
  const Perceiver points(SmallModel("points"));
  const ModelInfo& info = points.info();
  ASSERT_EQ(info.decoder, "points");
  const int fine = info.mesh_resolution;
  EXPECT_EQ(fine, 2 * info.resolution);
  const Perception p = PerceiveScanFrame(points, scan_path, 0, mask);
  ASSERT_EQ(p.resolution, fine);
  EXPECT_DOUBLE_EQ(p.voxel_m, info.extent_m / fine);
  ASSERT_EQ(p.probabilities.size(), static_cast<size_t>(fine) * fine * fine);
  ASSERT_EQ(p.partial.size(), static_cast<size_t>(info.resolution) * info.resolution * info.resolution);
  ASSERT_FALSE(p.mesh_world.triangles.empty());
  // The fine field is the one forward gives at the voxel centres: its mesh lies near the coarse grid's mesh.
  const GridPrediction coarse = points.Predict(p.partial, 1);
  const SurfaceField coarse_field = DecodeField(info, coarse.probabilities);
  const int R = info.resolution;
  TriangleMesh coarse_mesh = MarchingCubesGrid(coarse_field.values, {R, R, R}, static_cast<float>(info.Voxel()),
                                               coarse_field.level, coarse_field.outside);
  coarse_mesh.Transform(p.T_world_grid.cast<float>());
  const SurfaceComparison compared = CompareSurfaces(p.mesh_world.vertices, coarse_mesh.vertices, 0.005);
  std::printf("point decoder: %zu triangles at %d^3 against %zu at %d^3, Chamfer %.2f mm\n", p.mesh_world.triangles.size(),
              fine, coarse_mesh.triangles.size(), R, 1e3 * compared.chamfer_m);
  EXPECT_GT(p.mesh_world.triangles.size(), 2 * coarse_mesh.triangles.size());  // twice as fine: about 4 times
  EXPECT_LT(compared.chamfer_m, info.Voxel());
  // The bundle carries the fine grid.
  WriteBundle(dir / "bundle", p, info, "test");
  const auto result = nlohmann::json::parse(ReadFileBytes(dir / "bundle" / "result.json"));
  EXPECT_EQ(result["grid"]["resolution"], fine);
  EXPECT_EQ(result["occupied_voxels"].get<size_t>(), p.occupied_world.size());
  // keep_observed: every fine cell inside a voxel seen occupied is the object's.
  const Perceiver keep(SmallModel("points"), {.keep_observed = true});
  const std::vector<float> kept = keep.PredictField(p.partial, fine);
  const voxelize::GridSpec spec{R, info.extent_m, info.front_margin};
  int seen = 0;
  for (int i = 0; i < fine; ++i)
    for (int j = 0; j < fine; ++j)
      for (int k = 0; k < fine; ++k) {
        if (p.partial[spec.Index(i * R / fine, j * R / fine, k * R / fine)] != 2) continue;
        ++seen;
        EXPECT_GE(kept[(int64_t(i) * fine + j) * fine + k], kObservedProbability);
      }
  EXPECT_GT(seen, 0);
  EXPECT_THROW(Perceiver(SmallModel()).PredictField(p.partial, fine), std::invalid_argument);
  // Reading only the cells near the surfaces exactly decodes as reading every cell would: the same side of the
  // decoded surface and of the collision surface everywhere.
  {
    torch::jit::Module module = torch::jit::load(SmallModel("points").string());
    module.eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor input = torch::from_blob(const_cast<uint8_t*>(p.partial.data()), {1, R, R, R}, torch::kUInt8);
    const torch::Tensor axis = (torch::arange(fine, torch::kFloat32) + 0.5f) * static_cast<float>(info.extent_m / fine);
    const auto grid = torch::meshgrid({axis, axis, axis}, "ij");
    const torch::Tensor all = torch::stack({grid[0].flatten(), grid[1].flatten(), grid[2].flatten()}, 1).unsqueeze(0);
    const torch::Tensor every = torch::sigmoid(module.run_method("query", input, all).toTensor()).flatten().contiguous();
    int differ = 0;
    for (int64_t c = 0; c < every.numel(); ++c) {
      for (const float t : {p.threshold, p.collision_threshold}) differ += (every.data_ptr<float>()[c] > t) != (p.probabilities[c] > t);
    }
    EXPECT_EQ(differ, 0);
  }
}

/// A perception made by hand (no model): a unit-voxel box of occupied voxels and a quad mesh, three keypoints.
Perception HandMadePerception() {
  Perception p;
  p.resolution = 4;
  p.voxel_m = 0.06;
  p.T_world_camera = Eigen::Translation3d(0.1, -0.2, 0.5) * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ());
  p.T_camera_grid = Eigen::Isometry3d(Eigen::Translation3d(-0.12, -0.12, 0.3));
  p.T_world_grid = p.T_world_camera * p.T_camera_grid;
  p.partial.assign(64, 0);
  p.probabilities.assign(64, 0.f);
  for (int i : {21, 22, 25, 26}) p.partial[i] = 2, p.probabilities[i] = 0.9f;
  for (int i : {21, 22, 25, 26, 42}) {
    p.probabilities[i] = 0.9f;
    const Eigen::Vector3f centre((i / 16 + 0.5f) * 0.06f, (i / 4 % 4 + 0.5f) * 0.06f, (i % 4 + 0.5f) * 0.06f);
    p.occupied_world.push_back(p.T_world_grid.cast<float>() * centre);
  }
  p.mesh_world.vertices = {{0, 0, 0}, {0.1f, 0, 0}, {0.1f, 0.1f, 0}, {0, 0.1f, 0}};
  p.mesh_world.triangles = {{0, 1, 2}, {0, 2, 3}};
  for (const char* name : {"bottom_center", "top_center", "handle_center"}) {
    Keypoint k;
    k.name = name;
    k.grid = Eigen::Vector3d(0.05, 0.1, 0.15 + 0.01 * p.keypoints.size());
    k.world = p.T_world_grid * k.grid;
    k.valid_probability = 0.75;
    p.keypoints.push_back(k);
  }
  return p;
}

TEST(Bundle, ReadsBackWhatWriteBundleWroteAndRefusesDamagedOnes) {
  const fs::path dir = test::TempDir();
  const Perception p = HandMadePerception();
  ModelInfo model;
  model.category = "mug";
  model.resolution = 4;
  model.extent_m = 0.24;
  model.front_margin = 0.15;
  model.metadata = R"({"category": "mug", "resolution": 4})";
  WriteBundle(dir / "bundle", p, model, "by hand");
  const Bundle b = ReadBundle(dir / "bundle");
  EXPECT_EQ(b.category, "mug");
  EXPECT_EQ(b.source, "by hand");
  EXPECT_TRUE(b.T_world_camera.isApprox(p.T_world_camera, 1e-12));
  EXPECT_TRUE(b.T_world_grid.isApprox(p.T_world_grid, 1e-12));
  EXPECT_EQ(b.resolution, 4);
  EXPECT_DOUBLE_EQ(b.voxel_m, 0.06);
  EXPECT_DOUBLE_EQ(b.extent_m, 0.24);
  ASSERT_EQ(b.mesh_world.triangles.size(), 2u);
  ASSERT_EQ(b.points_world.size(), p.occupied_world.size());
  // object_points.ply holds float32 coordinates: the same points to the bit.
  for (size_t i = 0; i < b.points_world.size(); ++i) EXPECT_EQ(b.points_world[i], p.occupied_world[i]) << i;
  ASSERT_EQ(b.keypoints.size(), 3u);
  EXPECT_TRUE(b.keypoint("handle_center").world.isApprox(p.keypoints[2].world, 1e-12));
  EXPECT_DOUBLE_EQ(b.keypoint("top_center").valid_probability, 0.75);
  EXPECT_THROW(b.keypoint("spout"), std::out_of_range);
  EXPECT_EQ(nlohmann::json::parse(b.model_metadata)["resolution"], 4);
  EXPECT_TRUE(fs::exists(b.Sdf()));
  EXPECT_TRUE(fs::exists(b.Octomap()));

  // Each damage: a copy of the bundle with one file changed, and the file the error must name.
  const std::string result = ReadFileBytes(dir / "bundle" / "result.json");
  const auto damaged = [&](const std::string& name, const std::string& file, const std::string& bytes,
                           const std::string& named = "") {
    const fs::path copy = dir / name;
    fs::copy(dir / "bundle", copy, fs::copy_options::recursive);
    if (bytes.empty()) {
      fs::remove(copy / file);
    } else {
      test::WriteText(copy / file, bytes);
    }
    try {
      ReadBundle(copy);
      ADD_FAILURE() << name << ": no error";
    } catch (const InputError& error) {
      EXPECT_EQ(error.file(), copy / (named.empty() ? file : named)) << name << ": " << error.what();
    }
  };
  const auto edited = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json json = nlohmann::json::parse(result);
    edit(json);
    return json.dump(2);
  };
  damaged("no_result", "result.json", "");
  damaged("truncated_result", "result.json", result.substr(0, result.size() / 2));
  damaged("not_a_bundle", "result.json", R"({"format": "keyshape-dataset", "version": 1})");
  damaged("newer", "result.json", edited([](nlohmann::json& j) { j["version"] = 2; }));
  damaged("nan_pose", "result.json", edited([](nlohmann::json& j) { j["T_world_grid"][0][3] = "nan"; }));
  damaged("sheared_pose", "result.json", edited([](nlohmann::json& j) { j["T_world_camera"][0][1] = 0.5; }));
  damaged("bad_keypoint", "result.json", edited([](nlohmann::json& j) { j["keypoints"][1]["world"] = {1, 2}; }));
  damaged("no_grid", "result.json", edited([](nlohmann::json& j) { j.erase("grid"); }));
  damaged("other_voxel", "result.json", edited([](nlohmann::json& j) { j["grid"]["voxel_m"] = 0.05; }));
  damaged("grid_moved", "result.json", edited([](nlohmann::json& j) { j["T_world_grid"][2][3] = 0.9; }));
  damaged("more_voxels", "result.json", edited([](nlohmann::json& j) { j["occupied_voxels"] = 6; }), "object_points.ply");
  damaged("no_mesh", "object.obj", "");
  damaged("junk_mesh", "object.obj", "not a mesh\n");
  damaged("no_points", "object_points.ply", "");
  damaged("junk_points", "object_points.ply", "ply\nformat ascii 1.0\nelement vertex 9\n");
}

TEST(Perceive, SegmentsTheObjectItselfAndIsSafeFromTwoThreads) {
  const fs::path dir = test::TempDir();
  const fs::path scan_path = SimulatedScan(dir);
  const Perceiver perceiver(SmallModel());
  const ScanReader scan(scan_path);
  const cv::Mat depth = scan.ReadDepth(1);
  const cv::Mat truth = ReadMaskImage(scan_path / "truth" / "masks" / "000001.png");
  const Perception p = perceiver.Perceive(depth, cv::Mat(), scan.info().camera, scan.poses()[1]);
  // The segmented object against the true visible mask (the segmentation drops a few millimetres above the table).
  const double both = cv::countNonZero(p.mask & truth), either = cv::countNonZero(p.mask | truth);
  EXPECT_GT(both / either, 0.75);
  Perception a, b;
  std::thread first([&] { a = perceiver.Perceive(depth, truth, scan.info().camera, scan.poses()[1]); });
  std::thread second([&] { b = perceiver.Perceive(depth, truth, scan.info().camera, scan.poses()[1]); });
  first.join();
  second.join();
  const Perception serial = perceiver.Perceive(depth, truth, scan.info().camera, scan.poses()[1]);
  EXPECT_EQ(a.probabilities, serial.probabilities);
  EXPECT_EQ(b.probabilities, serial.probabilities);
}

TEST(Perceive, ADatasetFrameWithItsMaskIsEncodedAsItsSample) {
  // A simulated scan through reconstruct, label and voxelize in the model's grid; then `keyshape infer --mask` on
  // each frame with its label mask. The network must see what training saw: the same grid, byte for byte.
  sim::SimulateConfig simulate;
  simulate.scenes = 1;
  simulate.frames = 6;
  simulate.width = 320;
  simulate.height = 240;
  simulate.seed = 4;
  simulate.pose_noise = {.translation_mm = 5, .rotation_deg = 1};
  const fs::path dir = test::TempDir();
  const fs::path scan = sim::Simulate(simulate, dir / "scans").scans.front();
  reconstruct::ReconstructConfig recon;
  reconstruct::WriteReconstruction(scan, reconstruct::Reconstruct(ScanReader(scan), recon), recon);
  label::LabelScan(scan, {});
  const Perceiver perceiver(SmallModel());
  voxelize::VoxelizeConfig config;
  config.grid = {perceiver.info().resolution, perceiver.info().extent_m, perceiver.info().front_margin};
  const voxelize::ScanSamples samples = voxelize::VoxelizeScan(scan, config);
  ASSERT_GE(samples.Count(), 4);
  const int64_t count = config.grid.Count();
  int64_t occupied = 0;
  for (int n = 0; n < samples.Count(); ++n) {
    const int frame = samples.frames[n];
    SCOPED_TRACE("frame " + std::to_string(frame));
    const Perception p = PerceiveScanFrame(perceiver, scan, frame, scan / "label" / "masks" / MaskFileName(frame));
    const std::vector<uint8_t> sample(samples.partial.begin() + n * count, samples.partial.begin() + (n + 1) * count);
    EXPECT_TRUE(p.partial == sample);
    occupied += std::count(sample.begin(), sample.end(), voxelize::kOccupied);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        EXPECT_EQ(static_cast<float>(p.T_camera_grid(r, c)), samples.T_camera_grid[16 * n + 4 * r + c]) << r << c;
      }
  }
  EXPECT_GT(occupied, 20 * samples.Count());  // the grids hold the object, not an empty frame's
}

TEST(Perceive, BadModelsAndFramesGiveClearErrors) {
  const fs::path dir = test::TempDir();
  EXPECT_THROW(Perceiver(dir / "missing.pt"), InputError);
  test::WriteText(dir / "junk.pt", "not an archive");
  EXPECT_THROW(Perceiver(dir / "junk.pt"), InputError);
  const Perceiver perceiver(SmallModel());
  const CameraIntrinsics camera = test::SmallCamera(64, 48);
  const cv::Mat depth(48, 64, CV_32FC1, cv::Scalar(0.5f)), empty_mask(48, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(perceiver.Perceive(depth, empty_mask, camera, Eigen::Isometry3d::Identity()), std::runtime_error);
  Eigen::Isometry3d nan_pose = Eigen::Isometry3d::Identity();
  nan_pose(0, 3) = std::nan("");
  EXPECT_THROW(perceiver.Perceive(depth, empty_mask, camera, nan_pose), std::invalid_argument);
}

TEST(Eval, ThePlacementAndTheHolderCheckMatchAnAnalyticMug) {
  // A mug in its own frame: body radius 40 mm, 100 mm tall, a handle reaching 75 mm from the axis at mid-height;
  // some points 20 mm under the bottom (they rest on the floor) and a rim flare reaching 90 mm above the walls.
  std::vector<Eigen::Vector3f> points, keypoints = {{0, 0, 0}, {0, 0, 0.1f}, {0.06f, 0, 0.05f}};
  for (int i = 0; i < 64; ++i) {
    const float a = 2 * float(M_PI) * i / 64;
    for (int j = 0; j <= 10; ++j) points.emplace_back(0.04f * std::cos(a), 0.04f * std::sin(a), 0.01f * j);
  }
  for (int j = 0; j <= 10; ++j) points.emplace_back(0.045f + 0.003f * j, 0, 0.05f);
  points.emplace_back(0, 0, -0.02f);
  points.emplace_back(0, 0.09f, 0.1f);
  // Seen in an arbitrary frame.
  const Eigen::Isometry3f G = Eigen::Translation3f(0.1f, -0.2f, 0.3f) *
                              Eigen::AngleAxisf(1.1f, Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized());
  for (auto& p : points) p = G * p;
  for (auto& k : keypoints) k = G * k;
  SafetyConfig c;  // 5 mm clearance, 2 mm tolerance, walls 60 mm
  const Eigen::Isometry3f action = PlaceAction(keypoints, c);
  EXPECT_LT((action * keypoints[0] - Eigen::Vector3f(0, 0, 0.005f)).norm(), 1e-6f);
  EXPECT_LT((action * keypoints[1] - Eigen::Vector3f(0, 0, 0.105f)).norm(), 1e-6f);
  EXPECT_NEAR((action * keypoints[2]).y(), 0, 1e-6f);  // the handle turned towards +x
  EXPECT_GT((action * keypoints[2]).x(), 0);
  // The handle's end (75 mm) decides, less the 2 mm tolerance; the floor and the flare above the walls do not.
  for (const auto& [radius, collides] :
       std::vector<std::pair<double, bool>>{{0.060, true}, {0.0725, true}, {0.0735, false}, {0.080, false}}) {
    c.radius_m = radius;
    EXPECT_EQ(Collides(points, action, 0.0, c), collides) << radius;
  }
  c.radius_m = 0.066;  // three handle points (69, 72, 75 mm) reach past 68 mm
  c.min_points = 3;
  EXPECT_TRUE(Collides(points, action, 0.0, c));
  c.min_points = 4;
  EXPECT_FALSE(Collides(points, action, 0.0, c));
  // Keypoints as 1 cm spheres: the handle keypoint reaches 60 + 10 - 2 mm.
  c.min_points = 1;
  c.radius_m = 0.067;
  EXPECT_TRUE(Collides(keypoints, action, 0.01, c));
  c.radius_m = 0.069;
  EXPECT_FALSE(Collides(keypoints, action, 0.01, c));
}

TEST(Eval, EveryBaselineAndTheSafetyExperimentRun) {
  const fs::path dir = test::TempDir();
  testing::WriteSyntheticDataset(dir / "ds", {.files = 12, .samples_per_file = 16, .handles = true});
  EvalConfig c;
  c.model = SmallModel();
  c.dataset = dir / "ds";
  c.split = "val";
  c.baselines = true;
  c.container_radii_m = {0.07, 0.08, 0.09};  // these synthetic mugs reach 60-96 mm from their axis
  const EvalResult r = Evaluate(c);
  std::printf("%s", r.Table().c_str());
  ASSERT_EQ(r.methods.size(), 5u);  // these scans have no truth/: no "labels" row
  EXPECT_FALSE(r.against_truth);
  // Per scan: the split's samples, each scan's scores, whose sample-weighted mean is the completer's.
  ASSERT_FALSE(r.scans.empty());
  int per_scan_samples = 0;
  double weighted_iou = 0;
  for (const ScanResult& s : r.scans) per_scan_samples += s.samples, weighted_iou += s.samples * s.label.iou;
  EXPECT_EQ(per_scan_samples, r.samples);
  EXPECT_NEAR(weighted_iou / r.samples, r.methods[0].label.iou, 1e-9);
  EXPECT_EQ(nlohmann::json::parse(r.Json())["per_scan"].size(), r.scans.size());
  EXPECT_FALSE(r.template_instance.empty());
  for (size_t m = 0; m < 4; ++m) {
    const Scores& s = r.methods[m].label;
    EXPECT_TRUE(std::isfinite(s.iou) && std::isfinite(s.fscore) && std::isfinite(s.chamfer_mm)) << r.methods[m].method;
    EXPECT_TRUE(std::isnan(r.methods[m].truth.fscore)) << r.methods[m].method;
    EXPECT_GT(r.methods[m].safety_cases, 0) << r.methods[m].method;
  }
  // visible only and the hull give no keypoints; keypoints only gives no geometry.
  EXPECT_TRUE(std::isnan(r.methods[1].label.keypoint_mm[0]));
  EXPECT_TRUE(std::isnan(r.methods[4].label.iou));
  EXPECT_GT(r.methods[4].safety_cases, 0);
  // The hull holds the observed voxels, so it is at least as complete as visible-only.
  EXPECT_GE(r.methods[2].label.iou, r.methods[1].label.iou - 1e-9);
  // The completer beats visible-only on this easily learnt shape.
  EXPECT_GT(r.methods[0].label.iou, r.methods[1].label.iou);
  const auto json = nlohmann::json::parse(r.Json());
  EXPECT_EQ(json["methods"].size(), 5u);
  EXPECT_TRUE(json["methods"][0]["truth"].is_null());
  EXPECT_EQ(json["safety_judged_by"], "label");
  // Per holder: the counts add up to the method's; the keypoint medians sit beside the means.
  for (const MethodResult& m : r.methods) {
    ASSERT_EQ(m.per_holder.size(), c.container_radii_m.size()) << m.method;
    int cases = 0, ik = 0, collides = 0, fn = 0, fp = 0;
    for (const HolderResult& h : m.per_holder) {
      cases += h.cases, ik += h.ik_failures, collides += h.true_collisions;
      fn += h.false_negatives, fp += h.false_positives;
    }
    EXPECT_EQ(cases, m.safety_cases) << m.method;
    EXPECT_EQ(ik, m.ik_failures) << m.method;
    EXPECT_EQ(collides, m.true_collisions) << m.method;
    EXPECT_EQ(fn, m.false_negatives) << m.method;
    EXPECT_EQ(fp, m.false_positives) << m.method;
  }
  EXPECT_NEAR(json["methods"][0]["safety"]["per_holder"][1]["container_radius_mm"].get<double>(), 80.0, 1e-9);
  const Scores& completer = r.methods[0].label;
  ASSERT_EQ(completer.keypoint_median_mm.size(), completer.keypoint_mm.size());
  for (const double median : completer.keypoint_median_mm) EXPECT_TRUE(std::isfinite(median) && median > 0);
  EXPECT_EQ(json["methods"][0]["label"]["keypoint_median_mm"].size(), r.keypoint_names.size());
  ASSERT_EQ(r.Tables().size(), 1u);  // against the labels only, and it says why
  EXPECT_NE(r.Tables()[0].title.find("no truth/"), std::string::npos);
  // A point decoder is scored on its fine mesh grid, and also beats visible-only.
  c.model = SmallModel("points");
  c.baselines = false;
  c.container_radii_m = {0.08};  // the safety experiment ran above: one holder is enough for what follows
  const EvalResult points = Evaluate(c);
  std::printf("%s", points.Table().c_str());
  EXPECT_TRUE(std::isfinite(points.methods[0].label.fscore));
  EXPECT_GT(points.methods[0].label.iou, r.methods[1].label.iou);
  // Export chose the point decoder's level on this val split (the same synthetic files), decoded as eval decodes it,
  // on the 2x finer grid: the mean F@5mm it recorded at that level is the one eval scores there, against the labels.
  const nlohmann::json decode = nlohmann::json::parse(Perceiver(c.model).info().metadata)["decode"];
  std::printf("export's val F@5mm at its level %.4f (at zero %.4f), eval's %.4f\n",
              decode["val_fscore_5mm_at_level"].get<double>(), decode["val_fscore_5mm_at_zero"].get<double>(),
              points.methods[0].label.fscore);
  EXPECT_NEAR(decode["val_fscore_5mm_at_level"].get<double>(), points.methods[0].label.fscore, 0.001);
  // And at level 0 (probability 0.5), the same model with its metadata's level set there: where the 2x finer
  // surface and the voxels' part most (choosing on the voxels gave 0.408 at zero here, against eval's 0.386).
  nlohmann::json meta = nlohmann::json::parse(Perceiver(c.model).info().metadata);
  meta["decode"]["level_logit"] = 0.0;
  torch::jit::Module module = torch::jit::load(c.model.string());
  module.setattr("keyshape_metadata", meta.dump());
  c.model = dir / "level0.pt";
  module.save(c.model.string());
  const EvalResult at_zero = Evaluate(c);
  std::printf("export's val F@5mm at level 0 %.4f, eval's %.4f\n", decode["val_fscore_5mm_at_zero"].get<double>(),
              at_zero.methods[0].label.fscore);
  EXPECT_NEAR(decode["val_fscore_5mm_at_zero"].get<double>(), at_zero.methods[0].label.fscore, 0.001);
}

TEST(Package, ThePlannerLibraryNeedsOnlyWhatTheMapDraws) {
  // docs/architecture.md: keyshape_infer uses datasets (OpenCV, assimp, PNG, JPEG, urdfdom), label's segmentation
  // (PCL), voxelize's observation (OctoMap) and LibTorch; not Ceres (reconstruct), CGAL, or SuiteSparse.
  const fs::path dir = test::TempDir();
  const std::string library = std::string(KEYSHAPE_BUILD_DIR) + "/infer/libkeyshape_infer.so";
  const std::string command = "readelf -d " + library + " > " + (dir / "dynamic").string();
  ASSERT_EQ(std::system(command.c_str()), 0);
  const std::regex needed(R"(\(NEEDED\)\s+Shared library: \[([^\]]+)\])");
  const std::regex drawn(
      R"(^(ld-linux|lib(opencv_|c10|torch|pcl_(common|kdtree|search|segmentation|sample_consensus)|assimp|png|jpeg|)"
      R"(urdfdom|console_bridge|octom|stdc\+\+|m\.|gcc_s|c\.|asan|ubsan|tsan)))");
  const std::string text = ReadFileBytes(dir / "dynamic");
  int count = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), needed); it != std::sregex_iterator(); ++it, ++count) {
    const std::string name = (*it)[1];
    EXPECT_TRUE(std::regex_search(name, drawn)) << library << " needs " << name << ", which the map does not draw";
  }
  EXPECT_GT(count, 5);
}

TEST(Package, TheExamplePlannerBuildsAgainstTheInstalledLibraryAndRuns) {
  const fs::path dir = test::TempDir();
  const fs::path source = fs::path(KEYSHAPE_SOURCE_DIR);
  const std::string prefix = (dir / "prefix").string();
  const auto run = [](const std::string& command) { return std::system((command + " > /dev/null 2>&1").c_str()); };
  ASSERT_EQ(run("cmake --install " + std::string(KEYSHAPE_BUILD_DIR) + " --prefix " + prefix), 0);
  ASSERT_EQ(run("cmake -S " + (source / "examples" / "planner").string() + " -B " + (dir / "example").string() +
                " -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=" + prefix),
            0);
  ASSERT_EQ(run("cmake --build " + (dir / "example").string()), 0);
  const fs::path scan = SimulatedScan(dir);
  ASSERT_EQ(run((dir / "example" / "perceive_object").string() + " " + SmallModel().string() + " " + scan.string() +
                " 0 " + (dir / "bundle").string()),
            0);
  EXPECT_TRUE(fs::exists(dir / "bundle" / "object.sdf"));
}

}  // namespace
}  // namespace keyshape::infer
