// A user's keypoint file, JSON or YAML (ReadKeypointAnnotation, which label's --keypoints and a mesh's
// NAME.keypoints.yaml both go through): the first byte picks the extension.
#include "datasets/Error.hpp"
#include "datasets/KeypointFile.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(keypoint_file) {
  if (size == 0) return false;
  const auto path = keyshape::fuzz::Scratch() / (data[0] % 2 ? "keypoints.yaml" : "keypoints.json");
  keyshape::fuzz::WriteBytes(path, keyshape::fuzz::View(data + 1, size - 1));
  try {
    const keyshape::KeypointAnnotation file = keyshape::ReadKeypointAnnotation(path);
    if (file.points.empty() || (file.frame != "world" && file.frame != "object")) __builtin_trap();
    for (const auto& [name, p] : file.points) {
      if (name.empty() || !p.allFinite()) __builtin_trap();
    }
    if (file.T_world_object && !file.T_world_object->matrix().allFinite()) __builtin_trap();
    if (file.scale && !(*file.scale > 0)) __builtin_trap();
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
