// The TSDF file (TsdfVolume::Load).
#include <cmath>

#include "datasets/Error.hpp"
#include "reconstruct/TsdfVolume.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(tsdf) {
  const auto path = keyshape::fuzz::Scratch() / "volume.tsdf";
  keyshape::fuzz::WriteBytes(path, keyshape::fuzz::View(data, size));
  try {
    const auto volume = keyshape::reconstruct::TsdfVolume::Load(path);
    // Every block that is read is found again by its index, and its key gives back that index.
    for (int b = 0; b < static_cast<int>(volume.blocks().size()); ++b) {
      const auto& index = volume.blocks()[b].index;
      if (volume.FindBlockNumber(index) != b) __builtin_trap();
      if ((index.array() < -(1 << 20)).any() || (index.array() >= (1 << 20)).any()) __builtin_trap();
    }
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
