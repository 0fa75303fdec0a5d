#include "datasets/Image.hpp"

#include <cmath>
#include <exception>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/internal/ImageDecode.hpp"

namespace keyshape {
namespace {

cv::Mat Decode(const std::filesystem::path& path, std::optional<int64_t> frame) {
  std::string bytes;
  try {
    bytes = ReadFileBytes(path);
  } catch (const InputError& error) {
    throw InputError(path, frame, error.reason());
  }
  if (bytes.empty()) throw InputError(path, frame, "empty image file");
  if (internal::IsPng(bytes)) {
    std::string error;
    auto image = internal::DecodePng(bytes, error);
    if (!image) throw InputError(path, frame, "corrupt PNG: " + error);
    return *image;
  }
  if (internal::IsJpeg(bytes)) {
    std::string error;
    auto image = internal::DecodeJpeg(bytes, error);
    if (!image) throw InputError(path, frame, "corrupt JPEG: " + error);
    return *image;
  }
  // Netpbm alone goes to OpenCV: cv::imdecode would try every codec it has on any other bytes, DICOM among them,
  // whose reader allocates what a corrupt header claims (found by fuzz_image; tests/fuzz/regressions/image/).
  const bool netpbm = bytes.size() >= 2 && bytes[0] == 'P' && bytes[1] >= '1' && bytes[1] <= '6';
  if (!netpbm) throw InputError(path, frame, "not a PNG, JPEG or PPM/PGM image");
  cv::Mat image;
  try {
    image = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, bytes.data()), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& error) {
    throw InputError(path, frame, "corrupt image: " + cv::String(error.err));
  } catch (const std::exception& error) {
    throw InputError(path, frame, std::string("corrupt image (OpenCV's decoder failed: ") + error.what() + ")");
  }
  if (image.empty()) throw InputError(path, frame, "corrupt or unsupported image file");
  return image;
}


}  // namespace

cv::Mat ReadMaskImage(const std::filesystem::path& path, std::optional<int64_t> frame) {
  cv::Mat image = Decode(path, frame);
  if (image.type() != CV_8UC1) {
    throw InputError(path, frame, "a mask must be an 8-bit grey PNG, got " + std::to_string(image.channels()) +
                                      " channels of " + std::to_string(8 * image.elemSize1()) + " bits");
  }
  return image;
}

cv::Mat ReadColorImage(const std::filesystem::path& path, std::optional<int64_t> frame) {
  cv::Mat image = Decode(path, frame);
  if (image.depth() != CV_8U) {
    throw InputError(path, frame, "colour image must be 8-bit, got " + std::to_string(8 * image.elemSize1()) + "-bit");
  }
  if (image.channels() == 2) cv::extractChannel(image, image, 0);  // grey + alpha: drop alpha
  if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  if (image.channels() != 3) {
    throw InputError(path, frame, "colour image has " + std::to_string(image.channels()) + " channels");
  }
  return image;
}

cv::Mat ReadDepthImage(const std::filesystem::path& path, double depth_scale, std::optional<int64_t> frame) {
  if (!(std::isfinite(depth_scale) && depth_scale > 0)) {
    throw InputError(path, frame, "depth scale must be positive, got " + std::to_string(depth_scale));
  }
  const cv::Mat raw = Decode(path, frame);
  if (raw.channels() != 1) {
    throw InputError(path, frame, "depth image must have 1 channel, got " + std::to_string(raw.channels()));
  }
  if (raw.depth() != CV_16U) {
    throw InputError(path, frame,
                     std::to_string(8 * raw.elemSize1()) + "-bit depth image, a 16-bit PNG is required");
  }
  cv::Mat depth_m;
  raw.convertTo(depth_m, CV_32F, 1.0 / depth_scale);
  return depth_m;
}

std::string SizeText(cv::Size size) { return std::to_string(size.width) + "x" + std::to_string(size.height); }

std::string EncodeColorPng(const cv::Mat& color_bgr) {
  KS_THROW_UNLESS(color_bgr.type() == CV_8UC3, color_bgr.type());
  return internal::EncodePng(color_bgr);
}

std::string EncodeMaskPng(const cv::Mat& mask) {
  KS_THROW_UNLESS(mask.type() == CV_8UC1, mask.type());
  return internal::EncodePng(mask);
}

std::string EncodeMaskPng16(const cv::Mat& ids) {
  KS_THROW_UNLESS(ids.type() == CV_16UC1, ids.type());
  return internal::EncodePng(ids);
}

std::string EncodeDepthPng(const cv::Mat& depth_m, double depth_scale) {
  KS_THROW_UNLESS(depth_m.type() == CV_32FC1, depth_m.type());
  KS_THROW_UNLESS(std::isfinite(depth_scale) && depth_scale > 0, depth_scale);
  cv::Mat raw(depth_m.size(), CV_16UC1);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* in = depth_m.ptr<float>(v);
    uint16_t* out = raw.ptr<uint16_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const double value = std::round(static_cast<double>(in[u]) * depth_scale);
      out[u] = (std::isfinite(value) && value > 0 && value <= 65535) ? static_cast<uint16_t>(value) : 0;
    }
  }
  return internal::EncodePng(raw);
}

}  // namespace keyshape
