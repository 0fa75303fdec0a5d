// The TSDF file: "KSTSDF\0\0", uint32 version, uint32 voxel count per block side, float voxel size, truncation,
// min and max depth, max weight, edge jump, uint64 block count, then per block int32 x, y, z and 512 voxels of
// 8 bytes (int16 tsdf, uint16 weight, 3 x uint8 rgb, pad), little-endian.
#include <bit>
#include <cstring>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "reconstruct/TsdfVolume.hpp"

namespace keyshape::reconstruct {
namespace {

static_assert(std::endian::native == std::endian::little, "the TSDF file is written in the host's byte order");
constexpr char kMagic[8] = {'K', 'S', 'T', 'S', 'D', 'F', '\0', '\0'};
constexpr uint32_t kVersion = 1;

template <typename T>
void Put(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

/// Reads the file's fields in order, throwing InputError when it ends early.
class Cursor {
 public:
  Cursor(const std::string& bytes, const std::filesystem::path& path) : bytes_(bytes), path_(path) {}
  template <typename T>
  T Get() {
    T value;
    Read(&value, sizeof(T));
    return value;
  }
  void Read(void* out, size_t size) {
    if (at_ + size > bytes_.size()) throw InputError(path_, "TSDF file is truncated");
    std::memcpy(out, bytes_.data() + at_, size);
    at_ += size;
  }
  bool AtEnd() const { return at_ == bytes_.size(); }

 private:
  const std::string& bytes_;
  const std::filesystem::path& path_;
  size_t at_ = 0;
};

}  // namespace

void TsdfVolume::Save(const std::filesystem::path& path) const {
  std::string out(kMagic, sizeof(kMagic));
  Put(out, kVersion);
  Put(out, static_cast<uint32_t>(kBlockSide));
  for (const float value : {config_.voxel_size_m, config_.truncation_m, config_.min_depth_m, config_.max_depth_m,
                            config_.max_weight, config_.edge_jump}) {
    Put(out, value);
  }
  Put(out, static_cast<uint64_t>(blocks_.size()));
  out.reserve(out.size() + blocks_.size() * (12 + sizeof(Block::voxels)));
  for (size_t b = 0; b < blocks_.size(); ++b) {
    const Block& block = blocks_[b];
    for (int k = 0; k < 3; ++k) Put(out, static_cast<int32_t>(block.index[k]));
    out.append(reinterpret_cast<const char*>(block.voxels), sizeof(block.voxels));
  }
  WriteFileAtomic(path, out);
}

TsdfVolume TsdfVolume::Load(const std::filesystem::path& path) {
  const std::string bytes = ReadFileBytes(path);
  Cursor in(bytes, path);
  char magic[8];
  in.Read(magic, sizeof(magic));
  if (std::memcmp(magic, kMagic, sizeof(magic)) != 0) throw InputError(path, "not a keyshape TSDF file");
  const uint32_t version = in.Get<uint32_t>();
  if (version != kVersion) throw InputError(path, "TSDF file version " + std::to_string(version) + " (this keyshape reads 1)");
  if (in.Get<uint32_t>() != kBlockSide) throw InputError(path, "TSDF file has another block size");
  TsdfConfig config;
  for (float* field : {&config.voxel_size_m, &config.truncation_m, &config.min_depth_m, &config.max_depth_m,
                       &config.max_weight, &config.edge_jump}) {
    *field = in.Get<float>();
  }
  try {
    config.Validate();
  } catch (const std::invalid_argument& error) {
    throw InputError(path, std::string("TSDF file has an invalid configuration: ") + error.what());
  }
  const uint64_t count = in.Get<uint64_t>();
  if (count > bytes.size() / sizeof(Block::voxels)) throw InputError(path, "TSDF file is truncated");
  TsdfVolume volume(config);
  for (uint64_t b = 0; b < count; ++b) {
    BlockIndex index;
    for (int k = 0; k < 3; ++k) index[k] = in.Get<int32_t>();
    // The hash key holds 21 bits per axis: an index beyond would alias another block.
    if ((index.array() < -(1 << 20)).any() || (index.array() >= (1 << 20)).any()) {
      throw InputError(path, "TSDF file has a block index outside +-2^20 (" + std::to_string(index.x()) + ", " +
                                 std::to_string(index.y()) + ", " + std::to_string(index.z()) + ")");
    }
    Block& block = volume.blocks_[volume.AllocateBlock(index)];
    if (volume.blocks_.size() != b + 1) throw InputError(path, "TSDF file repeats a block");
    in.Read(block.voxels, sizeof(block.voxels));
  }
  if (!in.AtEnd()) throw InputError(path, "TSDF file has trailing bytes");
  return volume;
}

}  // namespace keyshape::reconstruct
