// dataset.json (ReadDatasetInfo).
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(dataset_json) {
  const auto folder = keyshape::fuzz::Scratch() / "dataset";
  std::filesystem::create_directories(folder);
  keyshape::fuzz::WriteBytes(folder / "dataset.json", keyshape::fuzz::View(data, size));
  try {
    const keyshape::DatasetInfo info = keyshape::ReadDatasetInfo(folder);
    // What is read describes a grid that can be allocated and files that stay inside the dataset.
    if (info.resolution < 1 || !(info.Voxel() > 0) || info.GridCount() > (int64_t(1) << 30)) __builtin_trap();
    int samples = 0;
    for (const auto& file : info.files) {
      if (file.samples < 0 || std::filesystem::path(file.path).is_absolute()) __builtin_trap();
      samples += file.samples;
    }
    if (samples != info.samples) __builtin_trap();
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
