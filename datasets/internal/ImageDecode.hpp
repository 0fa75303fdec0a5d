#pragma once
/// PNG and JPEG decoding through libpng and libjpeg with our own error handlers: a corrupt file gives a
/// message we can report in one line, where inside cv::imdecode the libraries print to stderr, and a JPEG
/// with corrupt data is rejected instead of decoded with grey blocks.

#include <optional>
#include <string>
#include <string_view>

#include <opencv2/core/mat.hpp>

namespace keyshape::internal {

/// True when `bytes` starts with the PNG signature.
bool IsPng(std::string_view bytes);

/// Decodes a PNG to CV_8UC{1,2,3,4} or CV_16UC{1,2,3,4}, colour in BGR(A) order as OpenCV does; palette and
/// low-bit grey are expanded to 8 bits. Returns nullopt with `error` set on a corrupt or truncated file.
std::optional<cv::Mat> DecodePng(std::string_view bytes, std::string& error);

/// PNG bytes of a CV_8UC1, CV_8UC3 (BGR) or CV_16UC1 image: the "sub" row filter and run-length deflate at level 1.
/// On simulated Kinect frames that is 2.4x (colour) and 2.2x (depth) faster than cv::imencode at level 1, which
/// tries every filter on every row, and 10% (colour) and 2% (depth) smaller.
std::string EncodePng(const cv::Mat& image);

/// True when `bytes` starts with the JPEG start-of-image marker.
bool IsJpeg(std::string_view bytes);

/// Decodes a baseline or progressive JPEG to CV_8UC3 BGR (CV_8UC1 for grey). Returns nullopt with `error` set
/// when libjpeg fails or warns (corrupt or truncated data would otherwise decode to grey blocks).
std::optional<cv::Mat> DecodeJpeg(std::string_view bytes, std::string& error);

}  // namespace keyshape::internal
