#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "datasets/Error.hpp"
#include "datasets/Import.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Text.hpp"
#include "tests/common/Fixtures.hpp"

namespace keyshape {
namespace {
namespace fs = std::filesystem;

double RotationDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.linear() - b.linear()).cwiseAbs().maxCoeff();
}

TEST(TumImport, RealKeyframesKeepTheirGroundTruth) {
  const auto folder = test::RealData("tum_fr3_cabinet_keyframes");
  KS_SKIP_WITHOUT(folder);
  ImportConfig config{.format = "tum", .input = folder, .poses_file = "truth_cam_poses.txt", .associate = "index"};
  const ImportPlan plan = PlanImport(config);
  ASSERT_EQ(plan.info.frames, 58);
  // Intrinsics and depth scale come from the folder's ORB-SLAM settings file TUM3.yaml.
  EXPECT_EQ(plan.info.camera.fx_px, 535.4);
  EXPECT_EQ(plan.info.camera.cy_px, 247.6);
  EXPECT_EQ(plan.info.depth_scale, 5000.0);
  const auto out = test::TempDir() / "tum";
  const ImportResult result = ImportScan(plan, out);
  EXPECT_EQ(result.frames_written, 58);
  const ScanReader scan(out);
  const auto truth = ReadTumTrajectory(folder / "truth_cam_poses.txt");
  ASSERT_EQ(truth.size(), 58u);
  for (int i = 0; i < 58; ++i) {
    EXPECT_EQ(scan.poses()[i].translation(), truth[i].T_world_camera.translation()) << i;
    EXPECT_LT(RotationDifference(scan.poses()[i], truth[i].T_world_camera), 1e-14) << i;
  }
  // Depth is the source's 16-bit data, unchanged.
  const cv::Mat source = cv::imread((folder / "depth_imgs/0057_depth_raw.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat copied = cv::imread(DepthPath(out, 57).string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cv::norm(source, copied, cv::NORM_INF), 0.0);
  // A rerun finds the scan up to date.
  EXPECT_TRUE(ImportScan(plan, out).up_to_date);
}

TEST(TumImport, RealKeyframesNeedIndexAssociation) {
  const auto folder = test::RealData("tum_fr3_cabinet_keyframes");
  KS_SKIP_WITHOUT(folder);
  // rgb.txt stamps are 0..57 while the ground truth has real times: timestamp association finds nothing.
  ImportConfig config{.format = "tum", .input = folder, .poses_file = "truth_cam_poses.txt"};
  try {
    PlanImport(config);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("--associate index"), std::string::npos) << error.what();
  }
}

TEST(TumImport, AssociatesByTimestampLikeAssociatePy) {
  const auto folder = test::TempDir() / "tum";
  test::WriteTumSequence(folder, 6);
  // Drop the ground truth around frame 2: that frame must be left out, with a note.
  std::string truth = test::ReadText(folder / "groundtruth.txt"), kept;
  std::istringstream lines(truth);
  std::string line;
  int data_line = 0;
  while (std::getline(lines, line)) {
    if (line[0] != '#' && data_line++ / 3 == 2) continue;
    kept += line + "\n";
  }
  test::WriteText(folder / "groundtruth.txt", kept);
  const ImportPlan plan = PlanImport({.format = "tum", .input = folder});
  ASSERT_EQ(plan.frames.size(), 5u);
  ASSERT_EQ(plan.notes.size(), 1u);
  const std::vector<int> expected{0, 1, 3, 4, 5};
  for (int k = 0; k < 5; ++k) {
    EXPECT_LT((plan.frames[k].T_world_camera.translation() - test::SyntheticPose(expected[k]).translation()).norm(), 1e-6);
    EXPECT_LT(RotationDifference(plan.frames[k].T_world_camera, test::SyntheticPose(expected[k])), 1e-6);
  }
  EXPECT_EQ(plan.info.camera.width, 64);
  EXPECT_EQ(plan.info.camera.fx_px, 51.2);  // from camera.yaml
  const auto out = test::TempDir() / "scan";
  ImportScan(plan, out);
  const RgbdFrame frame = ScanReader(out).ReadFrame(2);  // source frame 3
  cv::Mat expected_depth;
  test::SyntheticDepthRaw(test::SmallCamera(), 3).convertTo(expected_depth, CV_32F, 1.0 / 5000);
  EXPECT_EQ(cv::norm(frame.depth_m, expected_depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(frame.color_bgr, test::SyntheticColor(test::SmallCamera(), 3), cv::NORM_INF), 0.0);
}

TEST(TumImport, IndexAssociationNeedsEqualCounts) {
  const auto folder = test::TempDir() / "tum";
  test::WriteTumSequence(folder, 4);  // 3 ground-truth lines per frame
  try {
    PlanImport({.format = "tum", .input = folder, .associate = "index"});
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(error.reason().find("4 colour, 4 depth, 12 poses"), std::string::npos) << error.what();
  }
}

TEST(TumImport, IntrinsicsFlagOverridesAndFreiburgDefaultsApply) {
  const auto folder = test::TempDir() / "rgbd_dataset_freiburg1_desk";
  test::WriteTumSequence(folder, 2);
  fs::remove(folder / "camera.yaml");
  const ImportPlan defaults = PlanImport({.format = "tum", .input = folder});
  EXPECT_EQ(defaults.info.camera.fx_px, 517.3);
  EXPECT_EQ(defaults.info.camera.distortion[0], 0.2624);
  const ImportPlan flagged = PlanImport({.format = "tum", .input = folder, .intrinsics = std::array{60.0, 61.0, 31.5, 23.5}});
  EXPECT_EQ(flagged.info.camera.fy_px, 61.0);
  const auto other = test::TempDir() / "plain";
  test::WriteTumSequence(other, 2);
  fs::remove(other / "camera.yaml");
  EXPECT_THROW(PlanImport({.format = "tum", .input = other}), InputError);
}

TEST(SevenScenesImport, SyntheticSequenceRoundTrips) {
  const auto folder = test::TempDir() / "seq-01";
  test::WriteSevenScenesSequence(folder, 4);
  const ImportPlan plan = PlanImport({.format = "7scenes", .input = folder});
  ASSERT_EQ(plan.frames.size(), 4u);
  EXPECT_EQ(plan.info.depth_scale, 1000.0);
  EXPECT_EQ(plan.info.camera.fx_px, 51.2);
  const auto out = test::TempDir() / "scan";
  ImportScan(plan, out);
  const ScanReader scan(out);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((scan.poses()[i].matrix() - test::SyntheticPose(i).matrix()).cwiseAbs().maxCoeff(), 1e-12);
  }
  const cv::Mat source = cv::imread((folder / "frame-000001.depth.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cv::norm(source, cv::imread(DepthPath(out, 1).string(), cv::IMREAD_UNCHANGED), cv::NORM_INF), 0.0);
}

TEST(SevenScenesImport, RejectsAMatrixThatIsNotRigid) {
  const auto folder = test::TempDir() / "seq-01";
  test::WriteSevenScenesSequence(folder, 2);
  test::WriteText(folder / "frame-000001.pose.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  try {
    PlanImport({.format = "7scenes", .input = folder});
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.frame(), 1);
    EXPECT_NE(error.reason().find("not a rotation"), std::string::npos);
  }
}

TEST(SevenScenesImport, MissingDepthMarkedWith65535BecomesNoReading) {
  const auto folder = test::TempDir() / "seq-01";
  test::WriteSevenScenesSequence(folder, 1);
  cv::Mat depth_mm = cv::imread((folder / "frame-000000.depth.png").string(), cv::IMREAD_UNCHANGED);
  depth_mm(cv::Rect(0, 0, 8, 8)).setTo(65535);
  cv::imwrite((folder / "frame-000000.depth.png").string(), depth_mm);
  const auto out = test::TempDir() / "scan";
  ImportScan(PlanImport({.format = "7scenes", .input = folder}), out);
  const cv::Mat depth_m = ScanReader(out).ReadDepth(0);
  EXPECT_EQ(depth_m.at<float>(3, 3), 0.f);
  EXPECT_GT(depth_m.at<float>(20, 20), 0.f);
}

TEST(SevenScenesImport, AbsurdFrameNumberIsAnInputError) {
  const auto folder = test::TempDir() / "seq-01";
  test::WriteSevenScenesSequence(folder, 1);
  test::WriteText(folder / "frame-99999999999999999999.depth.png", "x");
  EXPECT_THROW(PlanImport({.format = "7scenes", .input = folder}), InputError);
}

TEST(RedwoodImport, BadFrameIdsInTheLog) {
  const auto dir = test::TempDir();
  const std::string matrix = "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  for (const auto& [log, expected] : std::vector<std::pair<std::string, std::string>>{
           {"nan 0 1\n" + matrix, "not a non-negative integer"},
           {"0 0 1\n" + matrix + "0 0 1\n" + matrix, "appears twice"},
           {"0 0 1\n1 0 0 0\n", "truncated"},
           {"", "trajectory is empty"}}) {
    const auto folder = dir / std::to_string(std::hash<std::string>{}(log));
    fs::create_directories(folder / "color");
    fs::create_directories(folder / "depth");
    test::WriteText(folder / "camera_primesense.json", "{\"width\": 64, \"height\": 48, \"intrinsic_matrix\": "
                                                       "[51.2, 0, 0, 0, 51.2, 0, 31.5, 23.5, 1]}");
    cv::imwrite((folder / "color/00000.png").string(), test::SyntheticColor(test::SmallCamera(), 0));
    cv::imwrite((folder / "depth/00000.png").string(), test::SyntheticDepthRaw(test::SmallCamera(), 0));
    test::WriteText(folder / "trajectory.log", log);
    try {
      PlanImport({.format = "redwood", .input = folder});
      ADD_FAILURE() << log;
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find(expected), std::string::npos) << error.what();
    }
  }
}

TEST(Import, ChangedSourceIsNotUpToDate) {
  const auto folder = test::TempDir() / "seq";
  test::WriteSevenScenesSequence(folder, 2);
  const auto out = test::TempDir() / "scan";
  ImportScan(PlanImport({.format = "7scenes", .input = folder}), out);
  EXPECT_TRUE(ImportScan(PlanImport({.format = "7scenes", .input = folder}), out).up_to_date);
  test::WriteText(folder / "frame-000001.pose.txt", "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_THROW(ImportScan(PlanImport({.format = "7scenes", .input = folder}), out), InputError);
  EXPECT_EQ(ImportScan(PlanImport({.format = "7scenes", .input = folder}), out, /*overwrite=*/true).frames_written, 2);
  EXPECT_EQ(ScanReader(out).poses()[1].translation().x(), 0.5);
}

TEST(RedwoodImport, RealFramesKeepTrajectoryLog) {
  const auto folder = test::RealData("open3d_rgbd");
  KS_SKIP_WITHOUT(folder);
  const ImportPlan plan = PlanImport({.format = "redwood", .input = folder});
  ASSERT_EQ(plan.frames.size(), 5u);  // rgbd.match pairs 5 frames; the two extra depth PNGs are ignored
  EXPECT_EQ(plan.info.camera.fx_px, 525.0);
  EXPECT_EQ(plan.info.camera.cx_px, 319.5);
  EXPECT_EQ(plan.info.camera.width, 640);
  const auto out = test::TempDir() / "redwood";
  ImportScan(plan, out);
  const ScanReader scan(out);
  // trajectory.log: blocks of "i j n" and a 4x4 row-major camera-to-world matrix.
  std::ifstream log(folder / "trajectory.log");
  for (int i = 0; i < 5; ++i) {
    int a, b, c;
    log >> a >> b >> c;
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      for (int k = 0; k < 4; ++k) log >> m(r, k);
    }
    EXPECT_LT((scan.poses()[i].matrix() - m).cwiseAbs().maxCoeff(), 1e-9) << i;
  }
  EXPECT_EQ(scan.ReadFrame(4).color_bgr.size(), cv::Size(640, 480));
}

TEST(Import, ConfigValidateRejectsEachBadField) {
  EXPECT_NO_THROW((ImportConfig{.format = "tum"}.Validate()));
  EXPECT_THROW((ImportConfig{.format = "kitti"}.Validate()), std::invalid_argument);
  EXPECT_THROW((ImportConfig{.format = "tum", .associate = "nearest"}.Validate()), std::invalid_argument);
  EXPECT_THROW((ImportConfig{.format = "tum", .max_time_difference_s = 0}.Validate()), std::invalid_argument);
  EXPECT_THROW((ImportConfig{.format = "tum", .depth_scale = -5000.0}.Validate()), std::invalid_argument);
  EXPECT_THROW((ImportConfig{.format = "tum", .intrinsics = std::array{0.0, 1.0, 1.0, 1.0}}.Validate()),
               std::invalid_argument);
}

TEST(Import, InterruptedImportResumesAndBadInputLeavesNothing) {
  const auto folder = test::TempDir() / "seq";
  test::WriteSevenScenesSequence(folder, 5);
  const ImportPlan plan = PlanImport({.format = "7scenes", .input = folder});
  const auto out = test::TempDir() / "scan";
  // Stop after 3 frames, as a kill would: the staged folder stays behind.
  try {
    ImportScan(plan, out, false, [](int done, int) {
      if (done == 3) throw std::runtime_error("interrupted");
    });
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::exists(out.string() + ".partial"));
  const ImportResult resumed = ImportScan(plan, out);
  EXPECT_EQ(resumed.frames_resumed, 3);
  EXPECT_EQ(resumed.frames_written, 2);
  // A corrupt source frame: the error names it, and neither the scan nor a staged folder is left.
  test::WriteText(folder / "frame-000003.depth.png", "\x89PNG\r\n\x1a\n truncated");
  const auto second = test::TempDir() / "second";
  try {
    ImportScan(PlanImport({.format = "7scenes", .input = folder}), second);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.frame(), 3);
    EXPECT_EQ(error.file().filename(), "frame-000003.depth.png");
  }
  EXPECT_FALSE(fs::exists(second));
  EXPECT_FALSE(fs::exists(second.string() + ".partial"));
}

}  // namespace
}  // namespace keyshape
