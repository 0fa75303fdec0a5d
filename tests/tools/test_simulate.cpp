// The simulator end to end: scans a real capture's reader accepts, truth that matches, byte-identical reruns,
// resume after an interruption, background scans, mesh files, trajectories and pose noise of the stated size.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <numbers>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/KeypointFile.hpp"
#include "datasets/Mesh.hpp"
#include "datasets/Pose.hpp"
#include "datasets/RobotScan.hpp"
#include "datasets/Scan.hpp"
#include "datasets/Text.hpp"
#include "tests/common/Fixtures.hpp"
#include "tests/common/SettingChecks.hpp"
#include "tools/sim/Camera.hpp"
#include "tools/sim/Simulate.hpp"
#include "tools/sim/Truth.hpp"

namespace keyshape::sim {
namespace {
namespace fs = std::filesystem;

SimulateConfig Small(const std::string& category = "mug") {
  SimulateConfig config;
  config.category = category;
  config.frames = 4;
  config.width = 160;
  config.height = 120;
  config.seed = 3;
  return config;
}

/// Every file under `root` (relative path -> bytes).
std::map<std::string, std::string> Tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.is_regular_file()) files[fs::relative(entry.path(), root).string()] = ReadFileBytes(entry.path());
  }
  return files;
}

TEST(Simulate, WritesAScanTheReaderAcceptsWithItsTruth) {
  const fs::path out = test::TempDir() / "sim";
  SimulateConfig config = Small();
  config.scene.distractors = 2;
  const SimulateResult result = Simulate(config, out);
  ASSERT_EQ(result.scans.size(), 1u);
  const ScanReader scan(out / "mug_0000");
  EXPECT_EQ(scan.info().category, "mug");
  EXPECT_EQ(scan.info().pose_source, "kinematics");
  EXPECT_EQ(scan.size(), 4);
  const RgbdFrame frame = scan.ReadFrame(2);
  EXPECT_GT(cv::countNonZero(frame.depth_m), frame.depth_m.total() / 2);
  const fs::path truth = out / "mug_0000" / "truth";
  for (const char* file : {"poses.txt", "scene.json", "object.ply", "keypoints.json", "frames.json", "masks/000003.png"}) {
    EXPECT_TRUE(fs::is_regular_file(truth / file)) << file;
  }
  const nlohmann::json frames = nlohmann::json::parse(ReadFileBytes(truth / "frames.json"))["frames"];
  ASSERT_EQ(frames.size(), 4u);
  for (const auto& f : frames) {
    EXPECT_GT(f["px_count_visib"].get<int>(), 20);  // the object is in view of every frame
    EXPECT_LE(f["px_count_visib"].get<int>(), f["px_count_all"].get<int>());
    EXPECT_EQ(f["keypoints"].size(), 3u);
  }
  // The visible mask agrees with frames.json, and the object mesh sits on the table.
  const cv::Mat mask = cv::imread((truth / "masks/000001.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cv::countNonZero(mask), frames[1]["px_count_visib"].get<int>());
  const TriangleMesh object = ReadMesh(truth / "object.ply");
  EXPECT_NEAR(object.Bounds().min().z(), 0, 1e-6);
  EXPECT_TRUE(ComputeMeshStats(object).ClosedOutward());
  // The unoccluded counts match a whole-image render of the object alone from the true pose.
  const auto poses = ReadTumTrajectory(truth / "poses.txt");
  for (int i = 0; i < 4; ++i) {
    const RenderedView alone = Render({{&object, 1}}, scan.info().camera, poses[i].T_world_camera, {.color = false});
    const cv::Mat pixels = alone.instance != 0;
    EXPECT_EQ(cv::countNonZero(pixels), frames[i]["px_count_all"].get<int>()) << i;
    const cv::Rect box = cv::boundingRect(pixels);
    EXPECT_EQ(frames[i]["bbox_obj"], nlohmann::json({box.x, box.y, box.width, box.height})) << i;
  }
}

TEST(Simulate, ReportedPosesCarryTheRequestedError) {
  const fs::path out = test::TempDir() / "sim";
  SimulateConfig config = Small();
  config.frames = 30;
  config.width = 32;
  config.height = 24;
  config.pose_noise = {.translation_mm = 3.0, .rotation_deg = 0.5};
  Simulate(config, out);
  const auto reported = ReadTumTrajectory(out / "mug_0000" / "poses.txt");
  const auto truth = ReadTumTrajectory(out / "mug_0000" / "truth" / "poses.txt");
  ASSERT_EQ(reported.size(), truth.size());
  double t2 = 0, r2 = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    const Eigen::Isometry3d error = truth[i].T_world_camera.inverse() * reported[i].T_world_camera;
    t2 += error.translation().squaredNorm();
    r2 += std::pow(Eigen::AngleAxisd(error.linear()).angle(), 2);
  }
  EXPECT_NEAR(std::sqrt(t2 / truth.size()) * 1e3, 3.0, 1e-3);
  EXPECT_NEAR(std::sqrt(r2 / truth.size()) * 180 / std::numbers::pi, 0.5, 1e-3);
}

TEST(Simulate, SameSeedGivesIdenticalBytesAndOtherSeedsDiffer) {
  const fs::path dir = test::TempDir();
  SimulateConfig config = Small("shoe");
  config.noise = NoiseModel::kRealsense;
  Simulate(config, dir / "a");
  config.threads = 1;  // thread count must not change a byte
  Simulate(config, dir / "b");
  EXPECT_TRUE(Tree(dir / "a") == Tree(dir / "b"));
  config.seed = 4;
  Simulate(config, dir / "c");
  EXPECT_NE(ReadFileBytes(dir / "a/shoe_0000/depth/000000.png"), ReadFileBytes(dir / "c/shoe_0000/depth/000000.png"));
}

TEST(Simulate, RerunIsUpToDateAndOtherSettingsNeedOverwrite) {
  const fs::path out = test::TempDir() / "sim";
  SimulateConfig config = Small();
  Simulate(config, out);
  const auto before = Tree(out);
  EXPECT_EQ(Simulate(config, out).scans_up_to_date, 1);
  EXPECT_TRUE(Tree(out) == before);
  config.noise = NoiseModel::kNone;
  EXPECT_THROW(Simulate(config, out), InputError);
  EXPECT_TRUE(Tree(out) == before);  // nothing damaged
  EXPECT_EQ(Simulate(config, out, /*overwrite=*/true).scans_up_to_date, 0);
  EXPECT_NE(ReadFileBytes(out / "mug_0000/depth/000000.png"), before.at("mug_0000/depth/000000.png"));
}

TEST(Simulate, ResumesAnInterruptedRunToTheSameBytes) {
  const fs::path dir = test::TempDir();
  SimulateConfig config = Small();
  config.threads = 1;
  Simulate(config, dir / "clean");
  int calls = 0;
  EXPECT_THROW(Simulate(config, dir / "cut", false,
                        [&](int, int) {
                          if (++calls == 2) throw std::runtime_error("killed");
                        }),
               std::runtime_error);
  EXPECT_FALSE(fs::exists(dir / "cut" / "mug_0000"));
  EXPECT_TRUE(fs::exists(dir / "cut" / "mug_0000.partial"));
  const SimulateResult resumed = Simulate(config, dir / "cut");
  EXPECT_GE(resumed.frames_resumed, 1);
  EXPECT_TRUE(Tree(dir / "clean") == Tree(dir / "cut"));
}

TEST(Simulate, BackgroundScanIsTheSameSceneWithoutTheObject) {
  const fs::path out = test::TempDir() / "sim";
  SimulateConfig config = Small();
  config.noise = NoiseModel::kNone;
  config.pose_noise = {.translation_mm = 0, .rotation_deg = 0};
  config.background_scan = true;
  const SimulateResult result = Simulate(config, out);
  ASSERT_EQ(result.scans.size(), 2u);
  const ScanReader with(out / "mug_0000"), without(out / "mug_0000_background");
  EXPECT_EQ(without.info().category, "background");
  const cv::Mat mask = cv::imread((out / "mug_0000/truth/masks/000000.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat a = with.ReadDepth(0), b = without.ReadDepth(0);
  const cv::Mat differs = cv::abs(a - b) > 1e-3f;
  EXPECT_GT(cv::countNonZero(mask), 0);
  EXPECT_EQ(cv::countNonZero(differs & (mask == 0)), 0);  // only where the object was
  EXPECT_GT(cv::countNonZero(differs & mask), cv::countNonZero(mask) * 9 / 10);
}

/// A closed box mesh file in centimetres, 8 x 6 x 10 cm, z up.
fs::path WriteBoxObj(const fs::path& dir) {
  const fs::path path = dir / "box_cm.obj";
  test::WriteText(path,
                  "v -4 -3 0\nv 4 -3 0\nv -4 3 0\nv 4 3 0\nv -4 -3 10\nv 4 -3 10\nv -4 3 10\nv 4 3 10\n"
                  "f 1 3 2\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf 1 2 5\nf 2 6 5\nf 3 7 4\nf 4 7 8\nf 1 5 3\nf 3 5 7\n"
                  "f 2 4 6\nf 4 8 6\n");
  return path;
}

TEST(Simulate, MeshFileObjectsStandUprightOnTheTable) {
  const fs::path dir = test::TempDir();
  SimulateConfig config = Small("mesh:" + WriteBoxObj(dir).string());
  config.mesh.scale = 0.01;
  config.mesh.category = "box";
  Simulate(config, dir / "sim");
  const TriangleMesh object = ReadMesh(dir / "sim/box_0000/truth/object.ply");
  EXPECT_NEAR(object.Bounds().min().z(), 0, 1e-6);
  EXPECT_NEAR(object.Bounds().max().z(), 0.10, 1e-6);
  EXPECT_EQ(ScanReader(dir / "sim/box_0000").info().category, "box");
  config.mesh.up_axis = "y";  // the box's 6 cm side becomes its height
  Rng rng(0);
  EXPECT_NEAR(MakeObject(config, rng).mesh.Bounds().sizes().z(), 0.06, 1e-6);
  config.mesh.scale = 1.0;  // 10 m tall: a unit mistake, reported with a hint
  try {
    MakeObject(config, rng);
    FAIL() << "no error for a 10 m object";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("--mesh-scale"), std::string::npos) << error.what();
  }
  config.category = "mesh:" + (dir / "missing.obj").string();
  EXPECT_THROW(Simulate(config, dir / "sim2"), InputError);
}

// A category folder: the simulator's own mugs exported with their keypoints (in centimetres, as a mesh file may be,
// saying so in its keypoints file), simulated as a new category; each scene holds one mesh, scaled and placed at
// random, and records it as its model and instance, with the grid its category needs.
TEST(Simulate, ACategoryFolderOfMeshesWithTheirKeypoints) {
  const fs::path dir = test::TempDir();
  SimulateConfig mugs = Small("mug");
  mugs.scenes = 3;
  const std::vector<fs::path> exported = ExportMeshes(mugs, dir / "meshes");
  ASSERT_EQ(exported.size(), 3u);
  EXPECT_EQ(exported[1].filename(), "mug_0001.ply");
  // mug_0001 to centimetres: its keypoints file says so.
  TriangleMesh centimetres = ReadMesh(exported[1]);
  for (auto& v : centimetres.vertices) v *= 100.f;
  WriteMesh(exported[1], centimetres);
  const fs::path keypoints = dir / "meshes" / "mug_0001.keypoints.yaml";
  const std::string metres = ReadFileBytes(keypoints);
  {
    const KeypointAnnotation a = ReadKeypointAnnotation(keypoints);
    std::string yaml = "frame: object\nscale: 0.01\nkeypoints:\n";
    for (const auto& [name, p] : a.points) {
      yaml += "  " + name + ": [" + FormatDouble(100 * p.x()) + ", " + FormatDouble(100 * p.y()) + ", " +
              FormatDouble(100 * p.z()) + "]\n";
    }
    test::WriteText(keypoints, yaml);
  }
  SimulateConfig config = Small("mesh:" + (dir / "meshes").string());
  config.scenes = 4, config.mesh.category = "cup", config.mesh.scale_jitter = 0.1;
  Simulate(config, dir / "sim");
  for (int i = 0; i < 4; ++i) {
    const fs::path scan = dir / "sim" / ("cup_000" + std::to_string(i));
    SCOPED_TRACE(scan.string());
    const ScanInfo info = ScanReader(scan).info();
    EXPECT_EQ(info.category, "cup");
    EXPECT_EQ(info.instance, "mug_000" + std::to_string(i % 3));
    EXPECT_EQ(fs::path(info.object_model), fs::absolute(exported[i % 3]).lexically_normal());
    EXPECT_GT(info.grid_extent_m, 0.12);  // the mugs' diagonal and more: a cup's grid
    EXPECT_LT(info.grid_extent_m, 0.35);
    // The truth holds the mesh as placed, with its keypoints where they belong on it: the scaled mesh, and the bottom
    // centre on the table under the top centre.
    const ObjectTruth truth = ReadObjectTruth(scan);
    ASSERT_EQ(truth.keypoint_names, (std::vector<std::string>{"bottom_center", "top_center", "handle_center"}));
    EXPECT_NEAR(truth.keypoints_world[0].z(), 0, 2e-3);
    EXPECT_NEAR(truth.keypoints_world[1].z(), truth.object_world.Bounds().max().z(), 0.01);
    EXPECT_NEAR((truth.keypoints_world[1] - truth.keypoints_world[0]).head<2>().norm(), 0, 1e-3);
    const double height = truth.object_world.Bounds().sizes().z();
    const TriangleMesh source = ReadMesh(exported[i % 3], {.scale = i % 3 == 1 ? 0.01 : 1.0});
    EXPECT_NEAR(height / source.Bounds().sizes().z(), 1.0, 0.1 + 1e-6);  // within the jitter
  }
  // Every mesh needs its keypoints, and the same ones.
  test::WriteText(keypoints, metres);
  fs::remove(dir / "meshes" / "mug_0002.keypoints.yaml");
  try {
    Simulate(config, dir / "sim2");
    FAIL() << "a mesh without keypoints was simulated";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("mug_0002.ply"), std::string::npos) << error.what();
  }
  test::WriteText(dir / "meshes" / "mug_0002.keypoints.yaml", "frame: object\nkeypoints:\n  rim: [0, 0, 0.1]\n");
  try {
    Simulate(config, dir / "sim2");
    FAIL() << "meshes naming other keypoints were simulated";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("mug_0002.keypoints.yaml"), std::string::npos) << error.what();
  }
  EXPECT_FALSE(fs::exists(dir / "sim2"));  // refused before anything was written
}

TEST(Simulate, TheRealYcbMugRendersWithItsTexture) {
  const fs::path ycb = test::RealData("mesh_ycb_025_mug");
  KS_SKIP_WITHOUT(ycb);
  SimulateConfig config = Small("mesh:" + (ycb / "textured.obj").string());
  config.mesh.scale = 0.01;
  config.mesh.category = "mug";
  Rng rng(0);
  const ObjectModel mug = MakeObject(config, rng);
  ASSERT_FALSE(mug.mesh.texture.empty());
  EXPECT_NEAR(mug.mesh.Bounds().sizes().z(), 0.0812, 0.002);
  // Seen from the side, the textured mug is not the flat grey of an untextured one.
  RenderConfig render;
  render.ambient = 1.0;
  const CameraIntrinsics camera = SimulatedCamera(160, 120);
  const RenderedView view = Render({{&mug.mesh, 1}}, camera, LookAt({0.4, 0.0, 0.1}, {0, 0, 0.04}), render);
  cv::Scalar mean, stddev;
  cv::meanStdDev(view.color_bgr, mean, stddev, view.instance == 1);
  EXPECT_GT(cv::countNonZero(view.instance == 1), 500);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 10.0);
}

TEST(Simulate, TrajectoryStaysOnTheHemisphereCapAndLooksAtTheObject) {
  Rng rng(5);
  const TrajectoryConfig config;
  const Eigen::Vector3d target(0.05, -0.03, 0.05);
  const auto poses = ScanTrajectory(target, 60, config, rng);
  double sweep = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d offset = poses[i].translation() - target;
    const double elevation = std::asin(offset.z() / offset.norm()) * 180 / std::numbers::pi;
    EXPECT_GE(elevation, config.min_elevation_deg - 1e-9);
    EXPECT_LE(elevation, config.max_elevation_deg + 1e-9);
    EXPECT_GE(offset.norm(), config.min_distance_m - 1e-9);
    EXPECT_LE(offset.norm(), config.max_distance_m + 1e-9);
    // The optical axis passes within a few jitter sigmas of the target.
    const Eigen::Vector3d axis = poses[i].linear().col(2);
    EXPECT_LT((-offset - axis.dot(-offset) * axis).norm(), 5 * config.look_jitter_m);
    EXPECT_LT(poses[i].linear().col(1).z(), 0);  // image "down" points down: the camera is upright
    if (i > 0) sweep += std::abs(std::remainder(std::atan2(offset.y(), offset.x()) -
                                                    std::atan2((poses[i - 1].translation() - target).y(),
                                                               (poses[i - 1].translation() - target).x()),
                                                2 * std::numbers::pi));
  }
  EXPECT_NEAR(sweep * 180 / std::numbers::pi, config.azimuth_span_deg, 1.0);
}

TEST(Simulate, VariedViewpointsDrawEachScenesPathWithinTheDocumentedRanges) {
  SimulateConfig config;
  config.viewpoints = "varied";
  config.frames = 60;
  const ViewpointRanges& r = kVariedViewpoints;
  double lowest = 90, highest = 0, nearest = 1, farthest = 0, narrowest = 360, widest = 0;
  int fewest = 1000, most = 0;
  for (int index = 0; index < 200; ++index) {
    const SimulateConfig scene = DrawViewpoints(config, index);
    const TrajectoryConfig& t = scene.trajectory;
    EXPECT_GE(t.min_elevation_deg, r.min_elevation_deg);
    EXPECT_LE(t.max_elevation_deg, r.max_elevation_deg);
    EXPECT_GE(t.max_elevation_deg - t.min_elevation_deg, r.min_elevation_span_deg - 1e-9);
    EXPECT_GE(t.min_distance_m, r.min_distance_m);
    EXPECT_LE(t.max_distance_m, r.max_distance_m);
    EXPECT_GE(t.max_distance_m - t.min_distance_m, r.min_distance_span_m - 1e-9);
    EXPECT_NO_THROW(scene.Validate());
    lowest = std::min(lowest, t.min_elevation_deg), highest = std::max(highest, t.max_elevation_deg);
    nearest = std::min(nearest, t.min_distance_m), farthest = std::max(farthest, t.max_distance_m);
    narrowest = std::min(narrowest, t.azimuth_span_deg), widest = std::max(widest, t.azimuth_span_deg);
    fewest = std::min(fewest, scene.frames), most = std::max(most, scene.frames);
    // The same seed and index, the same scene, whatever the other scenes.
    EXPECT_EQ(DrawViewpoints(config, index).frames, scene.frames);
  }
  // 200 scenes reach near every end of the ranges.
  EXPECT_LT(lowest, 12);
  EXPECT_GT(highest, 78);
  EXPECT_LT(nearest, 0.46);
  EXPECT_GT(farthest, 0.89);
  EXPECT_LT(narrowest, 130);
  EXPECT_GT(widest, 350);
  EXPECT_GE(fewest, 20);
  EXPECT_LE(fewest, 22);
  EXPECT_GE(most, 118);
  EXPECT_LE(most, 120);
  // Fixed viewpoints: the config itself.
  config.viewpoints = "fixed";
  EXPECT_EQ(DrawViewpoints(config, 3).trajectory.min_elevation_deg, config.trajectory.min_elevation_deg);
  EXPECT_EQ(DrawViewpoints(config, 3).frames, 60);

  // Two scans: each with its drawn frame count, its path inside its drawn bands, recorded in truth/scene.json.
  config.viewpoints = "varied";
  config.frames = 6;
  config.scenes = 2;
  config.width = 64;
  config.height = 48;
  const fs::path dir = test::TempDir();
  const SimulateResult result = Simulate(config, dir);
  for (int index = 0; index < 2; ++index) {
    const SimulateConfig scene = DrawViewpoints(config, index);
    const ScanReader scan(result.scans[index]);
    EXPECT_EQ(scan.size(), scene.frames);
    const auto json = nlohmann::json::parse(ReadFileBytes(result.scans[index] / "truth" / "scene.json"));
    EXPECT_EQ(json["trajectory"]["frames"].get<int>(), scene.frames);
    EXPECT_EQ(json["trajectory"]["sweep_deg"].get<double>(), scene.trajectory.azimuth_span_deg);
    const Eigen::Vector3d target = ReadMesh(result.scans[index] / "truth" / "object.ply").Bounds().center().cast<double>();
    for (const auto& pose : ReadTumTrajectory(result.scans[index] / "truth" / "poses.txt")) {
      const Eigen::Vector3d offset = pose.T_world_camera.translation() - target;
      const double elevation = std::asin(offset.z() / offset.norm()) * 180 / std::numbers::pi;
      // The path looks at the object's centre; the bands hold for the point it aims at, within the look jitter.
      EXPECT_GE(elevation, scene.trajectory.min_elevation_deg - 2);
      EXPECT_LE(elevation, scene.trajectory.max_elevation_deg + 2);
      EXPECT_GE(offset.norm(), scene.trajectory.min_distance_m - 0.02);
      EXPECT_LE(offset.norm(), scene.trajectory.max_distance_m + 0.02);
    }
  }
}

TEST(Simulate, SceneObjectsRestOnTheTableApart) {
  Rng rng(9);
  SceneConfig config;
  config.distractors = 6;
  SimulateConfig sim;
  const Scene scene = MakeScene(MakeObject(sim, rng), config, rng);
  EXPECT_NEAR(scene.object_world.Bounds().min().z(), 0, 1e-6);
  EXPECT_EQ(scene.distractors_world.size(), 6u);
  // Footprints (circles around each object's centre on the table) never overlap.
  auto footprint = [](const TriangleMesh& mesh, const Eigen::Vector2f& centre) {
    float radius = 0;
    for (const auto& v : mesh.vertices) radius = std::max(radius, (v.head<2>() - centre).norm());
    return radius;
  };
  const Eigen::Vector2f object_xy = scene.T_world_object.translation().head<2>().cast<float>();
  const float object_radius = footprint(scene.object_world, object_xy);
  for (const auto& distractor : scene.distractors_world) {
    EXPECT_TRUE(ComputeMeshStats(distractor).ClosedOutward());
    EXPECT_NEAR(distractor.Bounds().min().z(), 0, 1e-6);
    const Eigen::Vector2f xy = distractor.Bounds().center().head<2>();
    EXPECT_GT((xy - object_xy).norm(), object_radius + footprint(distractor, xy));
  }
}

TEST(Simulate, ValidateRejectsBadSettings) {
  SimulateConfig config;
  EXPECT_NO_THROW(config.Validate());
  config.category = "cup";
  EXPECT_THROW(config.Validate(), std::invalid_argument);
  config = SimulateConfig{};
  config.frames = 0;
  EXPECT_THROW(config.Validate(), std::invalid_argument);
  config = SimulateConfig{};
  config.pose_noise.translation_mm = -1;
  EXPECT_THROW(config.Validate(), std::invalid_argument);
  config = SimulateConfig{};
  config.category = "mesh:x.obj";
  config.mesh.up_axis = "w";
  EXPECT_THROW(config.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace keyshape::sim

namespace keyshape::sim {
namespace {

// --robot: every view of the arm's path is reached by inverse kinematics within the joint limits (over many paths and
// the whole scan spot), the truth joints give the true poses, the recorded ones carry the encoder noise, and the
// recorded hand-eye carries an error of exactly the requested size.
TEST(Simulate, ARobotScanLogsJointsThatReachEveryView) {
  const ArmConfig arm{.robot = "iiwa14"};
  const HandEye exact{SimulatedHandEye(), {}, ""};
  Rng rng(17);
  for (int path = 0; path < 25; ++path) {
    const Eigen::Vector3d target(rng.Uniform(-kArmWorkspaceHalfM, kArmWorkspaceHalfM),
                                 rng.Uniform(-kArmWorkspaceHalfM, kArmWorkspaceHalfM), rng.Uniform(0.02, 0.08));
    const auto views = ScanTrajectory(target, 40, ArmTrajectory(), rng);
    EXPECT_NO_THROW(FlyArm(views, arm, exact, rng)) << "path " << path;
  }

  const fs::path dir = test::TempDir();
  SimulateConfig config = WithArm(Small(), "iiwa14");
  config.frames = 12;
  config.scenes = 2;
  Simulate(config, dir);
  const KinematicChain chain = LoadRobot(dir / "mug_0000", ArmRobotInfo(config.arm));
  double sum_squares = 0;
  int samples = 0;
  for (const char* name : {"mug_0000", "mug_0001"}) {
    const fs::path scan = dir / name;
    const ScanReader reader(scan);
    ASSERT_TRUE(reader.info().robot.has_value());
    EXPECT_EQ(reader.info().pose_source, "kinematics");
    // The scan's poses are the forward kinematics of its own log: poses.txt holds the same.
    const auto written = ReadTumTrajectory(scan / "poses.txt");
    for (int i = 0; i < reader.size(); ++i) {
      EXPECT_LT((written[i].T_world_camera.matrix() - reader.poses()[i].matrix()).cwiseAbs().maxCoeff(), 1e-12);
    }
    const auto truth_poses = ReadTumTrajectory(scan / "truth/poses.txt");
    const auto truth_joints = ReadJointLog(JointsPath(scan / "truth"), chain, reader.size());
    const auto recorded_joints = ReadJointLog(JointsPath(scan), chain, reader.size());
    const Eigen::Isometry3d X = ReadHandEye(HandEyePath(scan / "truth"), 7).T_flange_camera;
    EXPECT_LT((X.matrix() - SimulatedHandEye().matrix()).cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::Isometry3d T_world_base(reader.info().robot->T_world_base);
    for (int i = 0; i < reader.size(); ++i) {
      const Eigen::Isometry3d reached = T_world_base * chain.Forward(truth_joints[i].q) * X;
      EXPECT_LT((reached.matrix() - truth_poses[i].T_world_camera.matrix()).cwiseAbs().maxCoeff(), 1e-9) << i;
      EXPECT_EQ(chain.FirstOutOfLimits(truth_joints[i].q), -1);
      const Eigen::VectorXd noise = recorded_joints[i].q - truth_joints[i].q;
      sum_squares += noise.squaredNorm();
      samples += static_cast<int>(noise.size());
    }
    // One rig: both scans record the same calibration, 5 mm and 1 degree off the true mount.
    const HandEye recorded = ReadHandEye(HandEyePath(scan), 7);
    const Eigen::Isometry3d error = X.inverse() * recorded.T_flange_camera;
    EXPECT_NEAR(error.translation().norm(), 0.005, 1e-12);
    EXPECT_NEAR(Eigen::AngleAxisd(error.linear()).angle() * 180 / std::numbers::pi, 1.0, 1e-9);
  }
  EXPECT_EQ(test::ReadText(HandEyePath(dir / "mug_0000")), test::ReadText(HandEyePath(dir / "mug_0001")));
  const double noise_deg = std::sqrt(sum_squares / samples) * 180 / std::numbers::pi;
  EXPECT_GT(noise_deg, 0.015);
  EXPECT_LT(noise_deg, 0.025);
}

TEST(SimulateSettings, TodaysSceneSettingsStaySoScansSimulatedBeforeStayUpToDate) {
  // Hashes in scan.json's source as the code before SimulateConfig::Visit wrote them (scan.json's "[settings ...]").
  const auto hash = [](const SimulateConfig& config, int index, bool background) {
    Fingerprint fingerprint;
    fingerprint.Add(SceneSettings(config, index, background));
    return fingerprint.Hex();
  };
  EXPECT_EQ(SceneSettings(SimulateConfig{}, 0, false),
            R"({"background":false,"category":"mug","distractors":0,"frames":40,"height":480,)"
            R"("mesh_category":"object","mesh_scale":1.0,"mesh_up":"z","noise":"kinect","pose_noise_deg":0.3,)"
            R"("pose_noise_mm":2.0,"scene":0,"seed":0,"trajectory":[25.0,65.0,0.45,0.7,300.0,0.008,1.5],)"
            R"("width":640,"workspace_half_m":0.1})");
  EXPECT_EQ(hash(SimulateConfig{}, 0, false), "366e70f9868736c3");
  SimulateConfig shoe{.category = "shoe", .frames = 24, .seed = 7, .noise = NoiseModel::kRealsense};
  shoe.scene.distractors = 3;
  EXPECT_EQ(hash(shoe, 3, true), "3cc379eebab8dd5b");
  SimulateConfig centred;
  centred.trajectory.azimuth_center_deg = 30;
  centred.trajectory.max_elevation_deg = 80;
  EXPECT_EQ(hash(centred, 0, false), "065424bfc9074c8e");
  SimulateConfig arm{.noise = NoiseModel::kRealsense};
  arm.arm.robot = "iiwa14";
  arm.arm.base_world.y() = 0.1;
  EXPECT_EQ(hash(arm, 0, false), "4633abad085021f2");
  SimulateConfig mesh{.category = "mesh:/a/b.obj"};
  mesh.mesh = {.scale = 0.01, .up_axis = "y", .category = "mug"};
  EXPECT_EQ(hash(mesh, 0, false), "ad15fc21cc604a38");
}

TEST(SimulateSettings, SimulatesHelpListsEveryFlaggedSetting) {
  test::ExpectHelpListsEveryFlag("simulate", SimulateConfig{});
}

TEST(SimulateSettings, EveryVisitedSettingReachesTheSceneSettingsUnlessMarkedOut) {
  // Without an arm its settings do not count (they change nothing); with one every one does.
  SimulateConfig with_arm;
  with_arm.arm.robot = "iiwa14";
  for (const SimulateConfig& base : {SimulateConfig{}, with_arm}) {
    const std::string before = SceneSettings(base, 0, false);
    const std::vector<Setting> settings = test::VisitedSettings(base);
    ASSERT_GE(settings.size(), 30u);
    for (int k = 0; k < static_cast<int>(settings.size()); ++k) {
      SimulateConfig changed = base;
      test::ChangeSetting(changed, k);
      const bool switched_off = std::string(settings[k].group) == "arm" && !base.arm.enabled() &&
                                std::string(settings[k].key) != "robot";
      EXPECT_EQ(SceneSettings(changed, 0, false) != before, settings[k].fingerprint && !switched_off)
          << settings[k].key << " (robot \"" << base.arm.robot << "\")";
    }
  }
}

}  // namespace
}  // namespace keyshape::sim
