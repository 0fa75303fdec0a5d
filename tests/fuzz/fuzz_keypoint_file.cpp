// A user's keypoint file, JSON or YAML (label::ReadKeypointFile): the first byte picks the extension.
#include "datasets/Error.hpp"
#include "label/Keypoints.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(keypoint_file) {
  if (size == 0) return false;
  const auto path = keyshape::fuzz::Scratch() / (data[0] % 2 ? "keypoints.yaml" : "keypoints.json");
  keyshape::fuzz::WriteBytes(path, keyshape::fuzz::View(data + 1, size - 1));
  try {
    const auto points = keyshape::label::ReadKeypointFile(path);
    if (points.empty()) __builtin_trap();
    for (const auto& point : points) {
      if (!point.world.allFinite()) __builtin_trap();
    }
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
