#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Scan.hpp"
#include "datasets/ScanSummary.hpp"
#include "tests/common/Fixtures.hpp"

namespace keyshape {
namespace {
namespace fs = std::filesystem;

ScanInfo SmallScanInfo() {
  ScanInfo info;
  info.camera = test::SmallCamera();
  info.camera.distortion = {0.1, -0.05, 0.001, -0.002, 0.01};
  info.depth_scale = 5000;
  info.pose_source = "kinematics";
  info.category = "mug";
  return info;
}

RgbdFrame SyntheticFrame(const ScanInfo& info, int index) {
  RgbdFrame frame;
  frame.color_bgr = test::SyntheticColor(info.camera, index);
  test::SyntheticDepthRaw(info.camera, index).convertTo(frame.depth_m, CV_32F, 1.0 / info.depth_scale);
  return frame;
}

std::vector<Eigen::Isometry3d> SyntheticPoses(int n) {
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < n; ++i) poses.push_back(test::SyntheticPose(i));
  return poses;
}

fs::path WriteSmallScan(const fs::path& path, int frames) {
  const ScanInfo info = SmallScanInfo();
  ScanWriter writer(path, info, SyntheticPoses(frames));
  for (int i = 0; i < frames; ++i) writer.WriteFrame(i, SyntheticFrame(info, i));
  writer.Finish();
  return path;
}

TEST(Scan, WriteReadIsBitExact) {
  const auto scan = WriteSmallScan(test::TempDir() / "scan", 4);
  EXPECT_FALSE(fs::exists(scan.string() + ".partial"));
  const ScanReader reader(scan);
  ScanInfo expected = SmallScanInfo();
  expected.frames = 4;
  EXPECT_EQ(reader.info(), expected);
  for (int i = 0; i < 4; ++i) {
    const RgbdFrame frame = reader.ReadFrame(i);
    const RgbdFrame original = SyntheticFrame(expected, i);
    EXPECT_EQ(cv::norm(frame.color_bgr, original.color_bgr, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(frame.depth_m, original.depth_m, cv::NORM_INF), 0.0);
    // The stored 16-bit values are the source's, exactly.
    const cv::Mat raw = cv::imread(DepthPath(scan, i).string(), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(cv::norm(raw, test::SyntheticDepthRaw(expected.camera, i), cv::NORM_INF), 0.0);
    EXPECT_EQ(reader.poses()[i].translation(), test::SyntheticPose(i).translation());
    EXPECT_LT((reader.poses()[i].linear() - test::SyntheticPose(i).linear()).cwiseAbs().maxCoeff(), 1e-15);
  }
  // Writing what was read gives the same files, byte for byte.
  const auto copy = test::TempDir() / "copy";
  {
    ScanWriter writer(copy, reader.info(), reader.poses());
    for (int i = 0; i < reader.size(); ++i) writer.WriteFrame(i, reader.ReadFrame(i));
    writer.Finish();
  }
  for (const char* file : {"scan.json", "rgb/000002.png", "depth/000003.png"}) {
    EXPECT_EQ(test::ReadText(copy / file), test::ReadText(scan / file)) << file;
  }
}

TEST(Scan, ReaderStreamsAndReportsTheBadFrameOnlyWhenRead) {
  const auto scan = WriteSmallScan(test::TempDir() / "scan", 5);
  test::WriteText(DepthPath(scan, 4), "not a png");
  const ScanReader reader(scan);  // opening decodes no image
  EXPECT_NO_THROW(reader.ReadFrame(0));
  try {
    reader.ReadFrame(4);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.frame(), 4);
    EXPECT_EQ(error.file(), DepthPath(scan, 4));
  }
}

TEST(Scan, ReaderChecksEveryFrameFileAtOpen) {
  const auto scan = WriteSmallScan(test::TempDir() / "scan", 5);
  fs::remove(ColorPath(scan, 3));
  try {
    ScanReader reader(scan);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.frame(), 3);
    EXPECT_NE(error.reason().find("missing"), std::string::npos);
  }
}

TEST(Scan, ReaderRejectsFramesOfTheWrongSize) {
  const auto scan = WriteSmallScan(test::TempDir() / "scan", 2);
  cv::imwrite(ColorPath(scan, 1).string(), cv::Mat(10, 10, CV_8UC3, cv::Scalar(1, 2, 3)));
  const ScanReader reader(scan);
  EXPECT_THROW(reader.ReadFrame(1), InputError);
}

TEST(Scan, WriterResumesAnInterruptedScan) {
  const auto scan = test::TempDir() / "scan";
  const ScanInfo info = SmallScanInfo();
  {
    ScanWriter writer(scan, info, SyntheticPoses(5));
    for (int i = 0; i < 3; ++i) writer.WriteFrame(i, SyntheticFrame(info, i));
  }  // interrupted: no Finish
  EXPECT_FALSE(fs::exists(scan));
  ScanWriter writer(scan, info, SyntheticPoses(5));
  EXPECT_TRUE(writer.HasFrame(2));
  EXPECT_FALSE(writer.HasFrame(3));
  EXPECT_THROW(writer.Finish(), std::invalid_argument);  // frames 3 and 4 missing
  for (int i = 3; i < 5; ++i) writer.WriteFrame(i, SyntheticFrame(info, i));
  writer.Finish();
  EXPECT_EQ(ScanReader(scan).size(), 5);
}

TEST(Scan, WriterDiscardsAStagedScanOfDifferentContent) {
  const auto scan = test::TempDir() / "scan";
  const ScanInfo info = SmallScanInfo();
  {
    ScanWriter writer(scan, info, SyntheticPoses(3));
    writer.WriteFrame(0, SyntheticFrame(info, 0));
  }
  ScanInfo other = info;
  other.category = "shoe";
  const ScanWriter writer(scan, other, SyntheticPoses(3));
  EXPECT_FALSE(writer.HasFrame(0));
}

TEST(Scan, WriterNeverDamagesAnExistingScan) {
  const auto scan = WriteSmallScan(test::TempDir() / "scan", 2);
  const std::string before = test::ReadText(scan / "poses.txt");
  EXPECT_THROW(ScanWriter(scan, SmallScanInfo(), SyntheticPoses(3)), InputError);
  EXPECT_EQ(test::ReadText(scan / "poses.txt"), before);
  {
    ScanWriter writer(scan, SmallScanInfo(), SyntheticPoses(3), /*overwrite=*/true);
    for (int i = 0; i < 3; ++i) writer.WriteFrame(i, SyntheticFrame(SmallScanInfo(), i));
    EXPECT_EQ(ScanReader(scan).size(), 2);  // the old scan stays whole until Finish
    writer.Finish();
  }
  EXPECT_EQ(ScanReader(scan).size(), 3);
}

TEST(Scan, ScanJsonRoundTripsAndRejectsBadContent) {
  ScanInfo info = SmallScanInfo();
  info.frames = 7;
  info.source = "tum import of /data";
  EXPECT_EQ(ParseScanJson(FormatScanJson(info), "scan.json"), info);
  const std::string good = FormatScanJson(info);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return text.replace(at, from.size(), to);
  };
  const std::vector<std::pair<std::string, std::string>> bad = {
      {good.substr(0, good.size() / 2), "not valid JSON"},
      {replaced("\"version\": 1", "\"version\": 2"), "unsupported scan version 2"},
      {replaced("\"keyshape-scan\"", "\"keyshape-dataset\""), "format"},
      {replaced("\"depth_scale\": 5000.0", "\"depth_scale\": -5000.0"), "depth_scale must be positive"},
      {replaced("\"fx\": 51.2", "\"fx\": \"big\""), "camera.fx"},
      {replaced("\"fx\": 51.2", "\"fx\": 0"), "invalid camera"},
      {replaced("\"frames\": 7", "\"frames\": -7"), "frames"},
      {replaced("\"frames\": 7,", ""), "missing field 'frames'"},
      {replaced("\"kinematics\"", "\"guess\""), "pose_source"},
      {"[1, 2]", "JSON object"},
      {replaced("\"frames\": 7", "\"frames\": 5.7"), "'frames' must be an integer"},
      {replaced("\"width\": 64", "\"width\": 4294967296"), "'camera.width' must be an integer"},
      {replaced("\"depth_scale\": 5000.0", "\"depth_scale\": 1e400"), "not valid JSON"},
  };
  for (const auto& [text, expected] : bad) {
    try {
      ParseScanJson(text, "/some/scan.json");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find(expected), std::string::npos) << error.what();
      EXPECT_EQ(error.file(), "/some/scan.json");
    }
  }
}

TEST(Scan, ValidateRejectsEachBadField) {
  ScanInfo info = SmallScanInfo();
  EXPECT_NO_THROW(info.Validate());
  info.depth_scale = 0;
  EXPECT_THROW(info.Validate(), std::invalid_argument);
  info = SmallScanInfo();
  info.frames = -1;
  EXPECT_THROW(info.Validate(), std::invalid_argument);
  info = SmallScanInfo();
  info.pose_source = "vibes";
  EXPECT_THROW(info.Validate(), std::invalid_argument);
  info = SmallScanInfo();
  info.camera.fx_px = -1;
  EXPECT_THROW(info.Validate(), std::invalid_argument);
}

TEST(Scan, DepthEncodingDropsWhatSixteenBitsCannotHold) {
  cv::Mat depth_m = (cv::Mat_<float>(1, 5) << 1.0f, -1.0f, NAN, 20.0f, 0.0002f);
  const std::string png = EncodeDepthPng(depth_m, 5000);
  const cv::Mat raw = cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data())),
                                   cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  EXPECT_EQ(raw.at<uint16_t>(0), 5000);
  EXPECT_EQ(raw.at<uint16_t>(1), 0);  // negative
  EXPECT_EQ(raw.at<uint16_t>(2), 0);  // NaN
  EXPECT_EQ(raw.at<uint16_t>(3), 0);  // 100000 > 65535: no reading rather than a wrong one
  EXPECT_EQ(raw.at<uint16_t>(4), 1);
}

TEST(Scan, SummaryCopesWithAbsurdDepthScale) {
  const auto scan = WriteSmallScan(test::TempDir() / "scan", 2);
  const std::string json = test::ReadText(scan / "scan.json");
  test::WriteText(scan / "scan.json", json.substr(0, json.find("5000.0")) + "1e-09" + json.substr(json.find("5000.0") + 6));
  const ScanSummary summary = SummarizeScan(ScanReader(scan));  // depths of 1e12 m land in the last bin
  EXPECT_GT(summary.depth_max_m, 1e11);
  EXPECT_NEAR(summary.depth_median_m, 100.0, 0.01);
}

TEST(Scan, SummaryMatchesTheFrames) {
  const auto scan = test::TempDir() / "scan";
  ScanInfo info = SmallScanInfo();
  std::vector<Eigen::Isometry3d> poses(3, Eigen::Isometry3d::Identity());
  poses[1].translation() = Eigen::Vector3d(1, 0, 0);
  poses[2].translation() = Eigen::Vector3d(1, 2, 0);
  poses[2].linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  {
    ScanWriter writer(scan, info, poses);
    for (int i = 0; i < 3; ++i) {
      RgbdFrame frame{test::SyntheticColor(info.camera, i), cv::Mat(info.camera.height, info.camera.width, CV_32F,
                                                                    cv::Scalar(0.5f + i))};
      frame.depth_m(cv::Rect(0, 0, info.camera.width / 2, info.camera.height)).setTo(0);  // half the pixels invalid
      writer.WriteFrame(i, frame);
    }
    writer.Finish();
  }
  const ScanSummary summary = SummarizeScan(ScanReader(scan));
  EXPECT_FLOAT_EQ(summary.depth_min_m, 0.5);
  EXPECT_FLOAT_EQ(summary.depth_max_m, 2.5);
  EXPECT_NEAR(summary.depth_median_m, 1.5, 0.001);
  EXPECT_DOUBLE_EQ(summary.valid_fraction, 0.5);
  EXPECT_DOUBLE_EQ(summary.trajectory_length_m, 3.0);
  EXPECT_NEAR(summary.rotation_total_deg, 90.0, 1e-9);
  EXPECT_EQ(summary.camera_max_m, Eigen::Vector3d(1, 2, 0));
  EXPECT_NE(FormatSummaryText(summary).find("64 x 48"), std::string::npos);
  EXPECT_NE(FormatSummaryJson(summary).find("\"valid_fraction\": 0.5"), std::string::npos);
}

}  // namespace
}  // namespace keyshape
