// `keyshape label` on simulated scans (arm error, Kinect noise, then reconstruct) against the simulator's truth:
// visible masks, the closed object mesh, per-frame keypoints; the background-scan mode; bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

#include "datasets/Error.hpp"
#include "datasets/FrameLabels.hpp"
#include "datasets/Image.hpp"
#include "datasets/Pose.hpp"
#include "label/Label.hpp"
#include "reconstruct/Reconstruct.hpp"
#include "tests/common/Fixtures.hpp"
#include "tests/common/SurfaceDistance.hpp"
#include "tools/sim/Simulate.hpp"

namespace keyshape::label {
namespace {
namespace fs = std::filesystem;

/// A small simulated scan of `category`, reconstructed (3 mm voxels); the background scan too when asked.
fs::path ReconstructedScan(const std::string& category, bool background, int distractors = 0,
                           const sim::MeshObjectConfig& mesh = {}) {
  sim::SimulateConfig config;
  config.category = category;
  config.mesh = mesh;
  config.frames = 30;
  config.width = 320;
  config.height = 240;
  config.seed = test::TestSeed(5);
  config.pose_noise = {.translation_mm = 5, .rotation_deg = 1};
  config.background_scan = background;
  config.scene.distractors = distractors;
  const fs::path dir = test::TempDir();
  const fs::path scan = sim::Simulate(config, dir).scans.front();
  reconstruct::ReconstructConfig recon;
  reconstruct::WriteReconstruction(scan, reconstruct::Reconstruct(ScanReader(scan), recon), recon);
  return scan;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values.empty() ? 0 : values[values.size() / 2];
}

cv::Mat ReadMask(const fs::path& path) { return cv::imread(path.string(), cv::IMREAD_UNCHANGED); }

/// Visible-mask IoU of every frame against truth/masks.
std::vector<double> MaskIous(const fs::path& scan, const std::string& masks = "label/masks") {
  std::vector<double> ious;
  for (int i = 0; i < ScanReader(scan).size(); ++i) {
    ious.push_back(MaskIou(ReadMask(scan / masks / MaskFileName(i)), ReadMask(scan / "truth/masks" / MaskFileName(i))));
  }
  return ious;
}

/// Camera-frame keypoint errors of every frame (what training sees), metres.
std::vector<double> KeypointErrors(const fs::path& scan) {
  const auto truth = ReadFrameLabels(scan / "truth/frames.json"), found = ReadFrameLabels(scan / "label/frames.json");
  EXPECT_EQ(truth.size(), found.size());
  std::vector<double> errors;
  for (size_t i = 0; i < std::min(truth.size(), found.size()); ++i) {
    EXPECT_EQ(truth[i].keypoints.size(), found[i].keypoints.size());
    for (size_t k = 0; k < std::min(truth[i].keypoints.size(), found[i].keypoints.size()); ++k) {
      EXPECT_EQ(truth[i].keypoints[k].name, found[i].keypoints[k].name);
      errors.push_back((truth[i].keypoints[k].camera - found[i].keypoints[k].camera).norm());
    }
  }
  return errors;
}

/// The object mesh moved by the rigid motion that maps the refined cameras onto the true ones (the map's frame is
/// only as good as the arm's mean error, as in ATE), then its mean symmetric surface distance to the true mesh.
double AlignedSurfaceDistance(const fs::path& scan) {
  const auto refined = ReadTumTrajectory(scan / "recon/poses_refined.txt");
  const auto truth = ReadTumTrajectory(scan / "truth/poses.txt");
  Eigen::Matrix3Xd from(3, 4 * refined.size()), to(3, 4 * refined.size());
  for (size_t i = 0; i < refined.size(); ++i) {
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d offset = k == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.3 * Eigen::Vector3d::Unit(k - 1));
      from.col(4 * i + k) = refined[i].T_world_camera * offset;
      to.col(4 * i + k) = truth[i].T_world_camera * offset;
    }
  }
  TriangleMesh object = ReadMesh(scan / "label/object.ply");
  object.Transform(Eigen::Isometry3f(Eigen::umeyama(from, to, false).cast<float>()));
  const TriangleMesh true_object = ReadMesh(scan / "truth/object.ply");
  return 0.5 * (test::MeanSurfaceDistance(object, true_object) + test::MeanSurfaceDistance(true_object, object));
}

// Issue 5's targets: median visible-mask IoU >= 0.95, object mesh within 2 mm, keypoints within 5 mm (median).
TEST(Label, MugScanGivesTheTrueMasksMeshAndKeypoints) {
  const fs::path scan = ReconstructedScan("mug", true);
  const Labels labels = LabelScan(scan, {});
  for (const char* file : {"object.ply", "keypoints.json", "frames.json", "report.json", "masks/000029.png",
                           "masks_full/000029.png"}) {
    EXPECT_TRUE(fs::exists(scan / "label" / file)) << file;
  }
  EXPECT_FALSE(fs::exists(scan / "label.partial"));
  EXPECT_EQ(labels.instances.size(), 1u);
  EXPECT_TRUE(ComputeMeshStats(ReadMesh(scan / "label/object.ply")).ClosedOutward());
  EXPECT_EQ(labels.keypoint_source, "mug heuristic");

  const std::vector<double> ious = MaskIous(scan);
  const double iou = Median(ious), keypoint_error = Median(KeypointErrors(scan));
  const double surface = AlignedSurfaceDistance(scan);
  std::printf("mug: median visible-mask IoU %.3f (min %.3f), surface %.2f mm, keypoints %.1f mm\n", iou,
              *std::min_element(ious.begin(), ious.end()), 1e3 * surface, 1e3 * keypoint_error);
  EXPECT_GE(iou, 0.93);  // 320x240 (the README's 640x480 figures are higher): a pixel of border weighs twice as much
  EXPECT_LE(surface, 0.002);  // seeds 1-5: 1.31-1.73 mm
  EXPECT_LE(keypoint_error, 0.0024);  // seeds 1-5: 0.9-1.6 mm (docs/development.md, Test bounds)
  // The rim's centre is seen through the opening, the bottom's never.
  const auto frames = ReadFrameLabels(scan / "label/frames.json");
  int top = 0, bottom = 0;
  for (const auto& frame : frames) top += *frame.keypoints[1].visible, bottom += *frame.keypoints[0].visible;
  EXPECT_GT(top, 0.8 * frames.size());
  EXPECT_EQ(bottom, 0);

  // The same scene scanned without the mug: change detection finds the same object.
  LabelConfig with_background;
  with_background.background = scan.parent_path() / (scan.filename().string() + "_background");
  LabelScan(scan, with_background);
  const double background_iou = Median(MaskIous(scan));
  std::printf("mug with --background: median visible-mask IoU %.3f\n", background_iou);
  EXPECT_NEAR(background_iou, iou, 0.002);  // seeds 1-5: equal to 3 digits

  // A user's keypoint file replaces the heuristic: the simulator's own truth file gives the true keypoints.
  LabelConfig from_file;
  from_file.keypoints_file = scan / "truth/keypoints.json";
  EXPECT_EQ(LabelScan(scan, from_file).keypoint_source, "file " + from_file.keypoints_file.string());
}

// Among distractors: every object on the table becomes an instance (its own closed mesh and id in the instance
// masks), the shoe the cameras looked at is the labelled object.
TEST(Label, ShoeScanAmongDistractorsGivesTheTrueMasksAndKeypoints) {
  const fs::path scan = ReconstructedScan("shoe", false, 2);
  const Labels labels = LabelScan(scan, {});
  EXPECT_EQ(labels.keypoints.size(), 6u);
  ASSERT_GE(labels.instances.size(), 2u);
  for (size_t k = 0; k < labels.instances.size(); ++k) {
    EXPECT_TRUE(fs::exists(scan / "label/instances" / (std::string(k < 9 ? "0" : "") + std::to_string(k + 1) + ".ply")));
  }
  const cv::Mat ids = ReadMask(scan / "label/instances/masks/000010.png");
  ASSERT_EQ(ids.type(), CV_16UC1);
  EXPECT_GT(MaskIou(ids == labels.object + 1, ReadMask(scan / "label/masks/000010.png")), 0.99);
  const double iou = Median(MaskIous(scan)), keypoint_error = Median(KeypointErrors(scan));
  const double surface = AlignedSurfaceDistance(scan);
  std::printf("shoe: median visible-mask IoU %.3f, surface %.2f mm, keypoints %.1f mm\n", iou, 1e3 * surface,
              1e3 * keypoint_error);
  EXPECT_GE(iou, 0.93);
  EXPECT_LE(surface, 0.0025);  // the shoe's cavity is seen only through its opening
  EXPECT_LE(keypoint_error, 0.003);  // seeds 1-5: 0.9-2.0 mm
}

// A scan of the real YCB mug (a scanned mesh, not a procedural one): the mug heuristic finds its handle.
TEST(Label, ScanOfTheRealYcbMug) {
  const fs::path ycb = test::RealData("mesh_ycb_025_mug");
  KS_SKIP_WITHOUT(ycb);
  const fs::path scan =
      ReconstructedScan("mesh:" + (ycb / "textured.obj").string(), false, 0, {.scale = 0.01, .category = "mug"});
  const Labels labels = LabelScan(scan, {});
  EXPECT_EQ(labels.keypoint_source, "mug heuristic");
  ASSERT_EQ(labels.keypoints.size(), 3u);
  const double iou = Median(MaskIous(scan)), surface = AlignedSurfaceDistance(scan);
  const Eigen::Vector3d handle = labels.keypoints[2].world - labels.keypoints[0].world;
  const double reach = (handle - handle.dot(labels.table.normal) * labels.table.normal).norm();
  std::printf("YCB mug: median visible-mask IoU %.3f, surface %.2f mm, handle %.0f mm from the axis\n", iou,
              1e3 * surface, 1e3 * reach);
  EXPECT_NEAR(reach, 0.066, 0.004);  // the heuristic on the YCB mesh itself (Keypoints.TheRealYcbMug...)
  EXPECT_GE(iou, 0.92);
  EXPECT_LE(surface, 0.002);
}

TEST(Label, BadScansFailNamingTheFileAndWriteNothing) {
  sim::SimulateConfig config;
  config.frames = 6;
  config.width = 160;
  config.height = 120;
  config.background_scan = true;
  const fs::path dir = test::TempDir();
  const fs::path scan = sim::Simulate(config, dir).scans.front();
  try {
    LabelScan(scan, {});
    ADD_FAILURE() << "labelled a scan that was never reconstructed";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("poses_refined.txt"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("keyshape reconstruct"), std::string::npos) << error.what();
  }
  // The empty scene: a table and nothing on it.
  const fs::path empty = dir / (scan.filename().string() + "_background");
  reconstruct::ReconstructConfig recon;
  recon.refine = "none";
  reconstruct::WriteReconstruction(empty, reconstruct::Reconstruct(ScanReader(empty), recon), recon);
  try {
    LabelScan(empty, {});
    ADD_FAILURE() << "found an object in an empty scene";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("no object"), std::string::npos) << error.what();
  }
  EXPECT_FALSE(fs::exists(empty / "label"));
  EXPECT_FALSE(fs::exists(empty / "label.partial"));
}

// Single views of real Kinect tabletops (mOSD, labelled per object): the plane + cluster subtraction on one frame's
// depth, each labelled object against the instance that overlaps it most. Cylindrical scenes (cups, cans, mugs apart)
// and complex ones (stacked and touching objects, which clustering cannot split).
TEST(Label, SingleRealFramesSegmentTheObjectsOnTheTable) {
  const fs::path frames = test::RealData("mosd_tabletop") / "frames";
  KS_SKIP_WITHOUT(test::RealData("mosd_tabletop"));
  CameraIntrinsics camera;
  camera.width = 640, camera.height = 480, camera.fx_px = camera.fy_px = 525, camera.cx_px = 319.5, camera.cy_px = 239.5;
  std::vector<double> simple;
  for (const int scene : {33, 35, 38, 62, 63, 64}) {
    const std::string name = "test" + std::to_string(scene);
    const cv::Mat depth = ReadDepthImage(frames / (name + "_depth.png"), 1000);
    const cv::Mat truth = ReadMask(frames / (name + "_label.png"));
    const FrameSegmentation found = SegmentFrame(depth, camera, {});
    std::vector<double> ious;
    for (int object = 2; object < 26; ++object) {
      const cv::Mat mask = (truth >= 10 * object) & (truth < 10 * object + 10) & (depth > 0);
      if (cv::countNonZero(mask) < 500) continue;
      double best = 0;
      for (size_t k = 0; k < found.found.size(); ++k) best = std::max(best, MaskIou(mask, found.instances == int(k + 1)));
      ious.push_back(best);
      std::printf("  object %d: %d px, best IoU %.3f\n", object, cv::countNonZero(mask), best);
    }
    double mean = 0;
    for (const double iou : ious) mean += iou / ious.size();
    std::printf("mOSD %s: %zu objects labelled, %zu found, mean best IoU %.3f, median %.3f\n", name.c_str(), ious.size(),
                found.found.size(), mean, Median(ious));
    if (scene < 60) simple.insert(simple.end(), ious.begin(), ious.end());
  }
  // Separate objects come out whole (IoU 0.98-1.0); objects standing closer than the 1 cm cluster tolerance come out
  // as one instance, which caps the IoU of each.
  EXPECT_GE(Median(simple), 0.65);
}

}  // namespace
}  // namespace keyshape::label
