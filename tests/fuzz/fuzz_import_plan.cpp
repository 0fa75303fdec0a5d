// The importers' text files (PlanImport): the first byte picks a format and which of its files the rest replaces in
// a small valid source folder: TUM (rgb.txt, depth.txt, groundtruth.txt, the ORB-SLAM settings YAML), 7-Scenes
// (camera-intrinsics.txt, a frame's pose.txt), Redwood (trajectory.log, the Open3D camera JSON).
#include <array>

#include <opencv2/core.hpp>

#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/Import.hpp"
#include "tests/fuzz/Harness.hpp"

namespace {
namespace fs = std::filesystem;
using keyshape::fuzz::WriteBytes;

struct Source {
  const char* format;
  std::vector<std::pair<const char*, const char*>> files;  ///< name, valid content (kDepth: a depth PNG)
};

/// The content of the depth images: the plan reads the first one for the image size.
constexpr const char* kDepth = "<depth png>";
const std::string& DepthPng() {
  static const std::string png = keyshape::EncodeDepthPng(cv::Mat::zeros(480, 640, CV_32F), 1000.0);
  return png;
}

const std::array<Source, 3>& Sources() {
  static const std::array<Source, 3> sources = {{
      {"tum",
       {{"rgb.txt", "# colour\n1.0 rgb/1.png\n1.1 rgb/2.png\n"},
        {"depth.txt", "# depth\n1.0 depth/1.png\n1.1 depth/2.png\n"},
        {"groundtruth.txt", "# truth\n1.0 0 0 0 0 0 0 1\n1.1 0.1 0 0 0 0 0.0998 0.995\n"},
        {"camera.yaml", "%YAML:1.0\nCamera.fx: 525.0\nCamera.fy: 525.0\nCamera.cx: 319.5\nCamera.cy: 239.5\n"
                        "Camera.k1: 0.1\nDepthMapFactor: 5000.0\n"},
        {"depth/1.png", kDepth}}},
      {"7scenes",
       {{"camera-intrinsics.txt", "585 0 320\n0 585 240\n0 0 1\n"},
        {"frame-000000.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"},
        {"frame-000000.color.png", ""},
        {"frame-000000.depth.png", kDepth}}},
      {"redwood",
       {{"trajectory.log", "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"},
        {"camera.json", R"({"width": 640, "height": 480, "intrinsic_matrix": [525, 0, 0, 0, 525, 0, 319.5, 239.5, 1]})"},
        {"color/000000.jpg", ""},
        {"depth/000000.png", kDepth}}},
  }};
  return sources;
}

}  // namespace

KEYSHAPE_FUZZ_TARGET(import_plan) {
  if (size == 0) return false;
  const Source& source = Sources()[data[0] % Sources().size()];
  const size_t replaced = (data[0] / Sources().size()) % source.files.size();
  const fs::path input = keyshape::fuzz::Scratch() / "source";
  fs::remove_all(input);
  for (const char* folder : {"rgb", "depth", "color"}) fs::create_directories(input / folder);
  for (size_t i = 0; i < source.files.size(); ++i) {
    const char* content = source.files[i].second;
    WriteBytes(input / source.files[i].first, i == replaced       ? keyshape::fuzz::View(data + 1, size - 1)
                                              : content == kDepth ? std::string_view(DepthPng())
                                                                  : std::string_view(content));
  }
  keyshape::ImportConfig config{.format = source.format, .input = input};
  try {
    const keyshape::ImportPlan plan = keyshape::PlanImport(config);
    for (const auto& frame : plan.frames) {
      if (!frame.T_world_camera.matrix().allFinite()) __builtin_trap();
    }
    plan.info.Validate();  // a plan that is made describes a valid scan
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
