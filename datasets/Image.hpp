#pragma once
/// Colour and depth image files. In memory colour is CV_8UC3 in OpenCV's BGR order and depth is
/// CV_32FC1 in metres with 0 = no reading; on disk colour is 8-bit PNG/JPEG and depth 16-bit PNG.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

namespace keyshape {

/// Reads an 8-bit grey mask (0 = outside); throws InputError naming the file and frame otherwise.
cv::Mat ReadMaskImage(const std::filesystem::path& path, std::optional<int64_t> frame = std::nullopt);

/// Reads an 8-bit colour image (PNG, JPEG, PPM, ...) as CV_8UC3 BGR; grey and BGRA are converted.
/// Throws InputError naming `path` and `frame` when it is missing, corrupt or not 8-bit.
cv::Mat ReadColorImage(const std::filesystem::path& path, std::optional<int64_t> frame = std::nullopt);

/// Reads a 16-bit single-channel depth PNG as metres (value / depth_scale, 0 stays 0).
/// Throws InputError when it is missing, corrupt, 8-bit, multi-channel, or `depth_scale` is not positive.
cv::Mat ReadDepthImage(const std::filesystem::path& path, double depth_scale,
                       std::optional<int64_t> frame = std::nullopt);

/// "WxH", as error messages print image sizes.
std::string SizeText(cv::Size size);

/// PNG bytes of a CV_8UC3 BGR image.
std::string EncodeColorPng(const cv::Mat& color_bgr);
/// 8-bit grey PNG bytes of a CV_8UC1 image (masks: 0 background, 255 object).
std::string EncodeMaskPng(const cv::Mat& mask);
/// PNG of a CV_16UC1 image of instance numbers (0 = none), as BOP's and LabelFusion's label images.
std::string EncodeMaskPng16(const cv::Mat& ids);
/// 16-bit PNG bytes of a CV_32F depth image: round(depth_m * depth_scale); non-finite, non-positive
/// and unrepresentable (> 65535 / depth_scale) depths become 0, "no reading".
std::string EncodeDepthPng(const cv::Mat& depth_m, double depth_scale);

}  // namespace keyshape
