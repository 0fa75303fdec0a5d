#pragma once
/// PNG decoding through libpng with our own error handlers: a corrupt file gives a message we can report
/// in one line, instead of libpng printing to stderr as it does inside cv::imdecode.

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

}  // namespace keyshape::internal
