// Colour, depth and mask images (ReadColorImage, ReadDepthImage, ReadMaskImage): the first byte picks the reader and
// the file's extension, the rest is the file.
#include <array>

#include <opencv2/core.hpp>

#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(image) {
  if (size == 0) return false;
  static const std::array<const char*, 3> extensions = {".png", ".jpg", ".ppm"};
  const int reader = data[0] % 3;
  const auto path = keyshape::fuzz::Scratch() / (std::string("image") + extensions[(data[0] / 3) % 3]);
  keyshape::fuzz::WriteBytes(path, keyshape::fuzz::View(data + 1, size - 1));
  try {
    if (reader == 0) {
      const cv::Mat color = keyshape::ReadColorImage(path, 7);
      if (color.type() != CV_8UC3 || color.empty()) __builtin_trap();
    } else if (reader == 1) {
      const cv::Mat depth = keyshape::ReadDepthImage(path, 1000.0, 7);
      if (depth.type() != CV_32FC1 || depth.empty() || !cv::checkRange(depth)) __builtin_trap();
    } else {
      const cv::Mat mask = keyshape::ReadMaskImage(path, 7);
      if (mask.type() != CV_8UC1 || mask.empty()) __builtin_trap();
    }
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
