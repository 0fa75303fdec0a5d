// Per-frame labels, label/frames.json and truth/frames.json (ReadFrameLabels).
#include "datasets/Error.hpp"
#include "datasets/FrameLabels.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(frame_labels) {
  const auto path = keyshape::fuzz::Scratch() / "frames.json";
  keyshape::fuzz::WriteBytes(path, keyshape::fuzz::View(data, size));
  try {
    for (const auto& frame : keyshape::ReadFrameLabels(path)) {
      if (frame.index < 0) __builtin_trap();
    }
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
