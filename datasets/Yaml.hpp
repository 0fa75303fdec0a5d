#pragma once
/// YAML files read through OpenCV's cv::FileStorage (ORB-SLAM settings, keypoint files).

#include <filesystem>

#include <opencv2/core.hpp>

namespace keyshape {

/// Parses the YAML file at `path`, adding the "%YAML:1.0" directive that cv::FileStorage needs and hand-written files
/// lack. Throws InputError naming `path` when the file cannot be read or parsed, whatever the parser raised:
/// cv::Exception, and also std::length_error, which OpenCV 4.6's parser lets escape on some corrupt inputs (found by
/// fuzz_keypoint_file; tests/fuzz/regressions/keypoint_file/).
cv::FileStorage ReadYaml(const std::filesystem::path& path);

}  // namespace keyshape
