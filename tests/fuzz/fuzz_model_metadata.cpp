// The model's metadata (infer::ParseModelMetadata), the JSON that keyshape export stores in model.pt.
#include "datasets/Error.hpp"
#include "infer/ModelInfo.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(model_metadata) {
  try {
    const auto info = keyshape::infer::ParseModelMetadata(std::string(keyshape::fuzz::View(data, size)), "model.pt");
    if (info.resolution < 2 || !(info.extent_m > 0) || info.keypoint_names.empty()) __builtin_trap();
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
