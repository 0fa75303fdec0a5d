#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "tests/common/Fixtures.hpp"

namespace keyshape {
namespace {
namespace fs = std::filesystem;

std::string EncodedBytes(const std::string& extension, const cv::Mat& image, std::vector<int> params = {}) {
  std::vector<uint8_t> buffer;
  EXPECT_TRUE(cv::imencode(extension, image, buffer, params));
  return std::string(buffer.begin(), buffer.end());
}

void ExpectSameAsOpenCv(const fs::path& path) {
  const cv::Mat ours = ReadColorImage(path);
  cv::Mat reference = cv::imread(path.string(), cv::IMREAD_COLOR);
  ASSERT_EQ(ours.type(), CV_8UC3);
  ASSERT_EQ(ours.size(), reference.size());
  EXPECT_EQ(cv::norm(ours, reference, cv::NORM_INF), 0.0) << path;
}

TEST(Image, ColourDecodingMatchesOpenCv) {
  const auto dir = test::TempDir();
  const cv::Mat color = test::SyntheticColor(test::SmallCamera(), 0);
  test::WriteText(dir / "rgb.png", EncodedBytes(".png", color));
  test::WriteText(dir / "rgb.jpg", EncodedBytes(".jpg", color, {cv::IMWRITE_JPEG_QUALITY, 90}));
  cv::Mat grey;
  cv::cvtColor(color, grey, cv::COLOR_BGR2GRAY);
  test::WriteText(dir / "grey.png", EncodedBytes(".png", grey));
  test::WriteText(dir / "grey.jpg", EncodedBytes(".jpg", grey));
  cv::Mat bgra;
  cv::cvtColor(color, bgra, cv::COLOR_BGR2BGRA);
  test::WriteText(dir / "bgra.png", EncodedBytes(".png", bgra));
  for (const char* name : {"rgb.png", "rgb.jpg", "grey.png", "grey.jpg", "bgra.png"}) ExpectSameAsOpenCv(dir / name);
  const auto tum = test::RealData("tum_fr3_cabinet_keyframes");
  if (!tum.empty()) ExpectSameAsOpenCv(tum / "raw_imgs/0000_rgb_raw.jpg");
}

TEST(Image, DepthKeepsSixteenBitValues) {
  const auto dir = test::TempDir();
  const cv::Mat raw = test::SyntheticDepthRaw(test::SmallCamera(), 3);
  test::WriteText(dir / "depth.png", EncodedBytes(".png", raw));
  const cv::Mat depth_m = ReadDepthImage(dir / "depth.png", 5000);
  cv::Mat back;
  depth_m.convertTo(back, CV_16U, 5000);
  EXPECT_EQ(cv::norm(back, raw, cv::NORM_INF), 0.0);
  EXPECT_THROW(ReadDepthImage(dir / "depth.png", -1), InputError);
  EXPECT_THROW(ReadColorImage(dir / "depth.png"), InputError);  // 16-bit is not colour
}

TEST(Image, CorruptFilesAreRejectedNotDecodedGrey) {
  const auto dir = test::TempDir();
  const cv::Mat color = test::SyntheticColor(test::SmallCamera(320, 240), 0);
  const std::string jpeg = EncodedBytes(".jpg", color), png = EncodedBytes(".png", color);
  std::string scribbled = jpeg;
  for (size_t i = jpeg.size() / 2; i < jpeg.size() / 2 + 100; ++i) scribbled[i] = 0x55;
  const std::vector<std::pair<std::string, std::string>> bad = {
      {jpeg.substr(0, jpeg.size() / 2), "corrupt JPEG"}, {scribbled, "corrupt JPEG"},
      {png.substr(0, png.size() / 2), "corrupt PNG"},    {png.substr(0, 20), "corrupt PNG"},
      {"", "empty image file"},                          {"hello", "not a PNG, JPEG or PPM/PGM image"}};
  for (size_t i = 0; i < bad.size(); ++i) {
    const fs::path path = dir / ("bad" + std::to_string(i));
    test::WriteText(path, bad[i].first);
    try {
      ReadColorImage(path, 7);
      ADD_FAILURE() << "decoded " << i;
    } catch (const InputError& error) {
      EXPECT_EQ(error.frame(), 7);
      EXPECT_NE(std::string(error.what()).find(bad[i].second), std::string::npos) << error.what();
    }
  }
}

}  // namespace
}  // namespace keyshape
