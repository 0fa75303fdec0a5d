#pragma once
/// A truncated signed distance field in sparse 8^3 voxel blocks, allocated where depth is seen (voxel hashing,
/// after Niessner et al. 2013 and voxblox): projective integration of RGBD frames, ray casting, trilinear lookup,
/// and a versioned binary file.

#include <cstdint>
#include <memory>
#include <filesystem>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Scan.hpp"
#include "datasets/Settings.hpp"

namespace keyshape::reconstruct {
namespace internal {
struct PreparedFrame;
}  // namespace internal

inline constexpr int kBlockSide = 8;
inline constexpr int kBlockVoxels = kBlockSide * kBlockSide * kBlockSide;

struct TsdfConfig {
  float voxel_size_m = 0.003f;    ///< 2-4 mm for tabletop objects
  float truncation_m = 0.009f;    ///< half-width of the band around the surface that is integrated; keep it near
                                  ///< 3 voxels: a band wider than a wall (a mug's 2-6 mm) blurs both its faces
  float min_depth_m = 0.1f;
  float max_depth_m = 1.5f;       ///< readings beyond are ignored
  float max_weight = 64.f;        ///< cap of a voxel's accumulated weight: old frames fade after this many
  float edge_jump = 0;            ///< > 0: a pixel with a neighbour nearer by more than this share of its depth
                                  ///< (the far side of a jump, where time-of-flight sensors mix depths) is not
                                  ///< integrated; 0: jumps are kept (Kinect-type sensors)
  /// A reading's weight behind the surface falls linearly from a voxel (or three noise sigmas) behind it to a
  /// sixteenth a voxel further (voxblox's weight drop-off, steeper): the back of a wall thinner than the band drags
  /// its other face outward less. Off by default: it thins the label's walls towards the truth on 640x480 mug scans,
  /// but breaks thin parts of coarser scans and worsens tracking at room scale (docs/stages.md).
  bool weight_dropoff = false;
  int threads = 0;                ///< 0: one per core
  size_t max_blocks = 0;          ///< 0: no limit; else blocks beyond are not allocated (dropped_blocks() counts)

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "tsdf.voxel_size_m",
              .flag = "--voxel-size",
              .help = "TSDF voxel edge in metres (tabletop objects: 0.002-0.004)",
              .check = SettingCheck::kPositive},
      c.voxel_size_m);
    v(Setting{.key = "tsdf.truncation_m",
              .flag = "--truncation",
              .help = "Half-width of the TSDF band in metres (about 3 voxels)",
              .check = SettingCheck::kPositive},
      c.truncation_m);
    v(Setting{.key = "tsdf.min_depth_m", .added_later = true}, c.min_depth_m);
    v(Setting{.key = "tsdf.max_depth_m",
              .flag = "--max-depth",
              .help = "Ignore depth beyond this many metres",
              .check = SettingCheck::kPositive},
      c.max_depth_m);
    v(Setting{.key = "tsdf.max_weight", .added_later = true}, c.max_weight);
    v(Setting{.key = "tsdf.edge_jump", .added_later = true}, c.edge_jump);
    v(Setting{.key = "tsdf.weight_dropoff",
              .flag = "--weight-dropoff",
              .help = "Readings weigh less behind the surface, from a voxel (or three noise sigmas) to a voxel further "
                      "(voxblox's weight drop-off): a wall thinner than the band keeps its faces",
              .added_later = true},
      c.weight_dropoff);
    v(ThreadsSetting("tsdf.threads"), c.threads);
    v(Setting{.key = "tsdf.max_blocks", .added_later = true}, c.max_blocks);
  }
};

/// 8 bytes per voxel: TSDF in [-1, 1] as int16, weight in 1/256 steps, colour.
struct Voxel {
  int16_t tsdf = 0;
  uint16_t weight = 0;
  uint8_t rgb[3] = {0, 0, 0};
  uint8_t unused = 0;
};
static_assert(sizeof(Voxel) == 8);

/// Integer coordinates of a block (block-aligned multiples of 8 voxels).
using BlockIndex = Eigen::Vector3i;

struct Block {
  BlockIndex index;
  Voxel voxels[kBlockVoxels];  ///< x fastest, then y, then z
};

/// Blocks in slabs of a sixteenth of the blocks already there, from 32 blocks up to one 2 MB huge page (510 blocks,
/// madvised for transparent huge pages): one allocation and, where the kernel grants the huge page, one page fault
/// per slab instead of one per block; at most 6.25% slack; blocks never move.
/// Unmaps a slab of BlockStore.
struct SlabDeleter {
  size_t bytes = 0;  ///< of the mapping
  void operator()(Block* slab) const;
};

class BlockStore {
 public:
  BlockStore() = default;
  BlockStore(BlockStore&&) = default;
  BlockStore& operator=(BlockStore&&) = default;

  size_t size() const { return blocks_.size(); }
  bool empty() const { return blocks_.empty(); }
  Block& operator[](size_t i) { return *blocks_[i]; }
  const Block& operator[](size_t i) const { return *blocks_[i]; }
  /// Appends a zeroed block.
  Block& Append();
  /// Maps the next slab and faults its pages in now (where that costs nothing else, such as beside other threads'
  /// work), so that the Append calls that fill it do not; no-op when a spare slab is ready.
  void PrepareSpare();
  size_t AllocatedBytes() const { return allocated_bytes_ + blocks_.capacity() * sizeof(Block*); }

 private:

  using Slab = std::unique_ptr<Block, SlabDeleter>;
  /// A new slab of `count` blocks, zero-filled.
  static Slab MapSlab(size_t count);
  size_t NextSlabCount() const;

  std::vector<Slab> slabs_;
  Slab spare_;
  std::vector<Block*> blocks_;
  size_t slab_capacity_ = 0, free_in_slab_ = 0;
  size_t allocated_bytes_ = 0;
};

/// Block index key -> block number, open addressing with linear probing (voxel hashing's table), kept at most half
/// full. Lookups may run on several threads while nothing inserts.
class BlockTable {
 public:
  /// The number stored for `key`, or -1.
  int Find(uint64_t key) const {
    if (slots_.empty()) return -1;
    for (size_t i = Hash(key) & mask_;; i = (i + 1) & mask_) {
      if (slots_[i].key == key) return slots_[i].number;
      if (slots_[i].number < 0) return -1;
    }
  }
  /// Stores `number` for `key` unless the key is there; returns the stored number and whether it was inserted.
  std::pair<int, bool> Insert(uint64_t key, int number);
  size_t size() const { return size_; }
  size_t AllocatedBytes() const { return slots_.capacity() * sizeof(Slot); }

 private:
  struct Slot {
    uint64_t key = 0;
    int32_t number = -1;
  };
  static size_t Hash(uint64_t key) {  // splitmix64's finaliser
    key = (key ^ (key >> 30)) * 0xbf58476d1ce4e5b9ull;
    key = (key ^ (key >> 27)) * 0x94d049bb133111ebull;
    return static_cast<size_t>(key ^ (key >> 31));
  }
  void Grow();

  std::vector<Slot> slots_;
  size_t mask_ = 0;
  size_t size_ = 0;
};

/// Images ray cast from the volume; 0 where the ray met no surface.
struct RaycastView {
  cv::Mat depth_m;         ///< CV_32FC1
  cv::Mat normals_camera;  ///< CV_32FC3, unit, facing the camera
  cv::Mat color_bgr;       ///< CV_8UC3
};

/// Where integration time went, summed over the frames fused so far.
struct IntegrationTimings {
  int frames = 0;
  double prepare_s = 0;   ///< depth filtering and colour packing
  double allocate_s = 0;  ///< finding and allocating the blocks of the truncation band
  double fuse_s = 0;      ///< the per-voxel update
};

class TsdfVolume {
 public:
  explicit TsdfVolume(const TsdfConfig& config = {});

  /// Fuses one frame seen from `T_world_camera` (camera-to-world). Depth CV_32F metres, colour CV_8UC3 BGR of the
  /// camera's size (colour may be empty).
  void Integrate(const RgbdFrame& frame, const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera);

  /// Depth, normals and colour of the zero crossing seen through each pixel.
  RaycastView Raycast(const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera) const;

  /// Trilinear TSDF (metres, signed) at a world point; nullopt where any of the 8 voxels is unobserved.
  std::optional<float> Sdf(const Eigen::Vector3f& point_world) const;

  const TsdfConfig& config() const { return config_; }
  const IntegrationTimings& timings() const { return timings_; }
  /// Allocated blocks, in allocation order.
  const BlockStore& blocks() const { return blocks_; }
  /// The block at `index`, or nullptr.
  const Block* FindBlock(const BlockIndex& index) const;
  /// Position of the block at `index` in blocks(), or -1.
  int FindBlockNumber(const BlockIndex& index) const;
  /// The voxel with global integer index `voxel` (centre at (voxel + 0.5) * voxel_size), or nullptr when its block
  /// is not allocated.
  const Voxel* FindVoxel(const Eigen::Vector3i& voxel) const;
  size_t VoxelCount() const { return blocks_.size() * kBlockVoxels; }
  /// Bytes of storage per allocated voxel, the hash table included.
  double BytesPerVoxel() const;
  /// Bytes of storage, blocks and hash table.
  size_t AllocatedBytes() const;
  /// Blocks that max_blocks kept from being allocated: the band of those frames was partly left out.
  size_t dropped_blocks() const { return dropped_blocks_; }
  /// The most blocks whose storage (blocks, slab slack, hash table at its emptiest) fits in `bytes`.
  static size_t BlocksWithin(size_t bytes);

  /// Versioned binary file ("KSTSDF", version, config, blocks); written atomically.
  void Save(const std::filesystem::path& path) const;
  /// Throws InputError naming the file when it is not a keyshape TSDF or is truncated.
  static TsdfVolume Load(const std::filesystem::path& path);

 private:
  int AllocateBlock(const BlockIndex& index);
  /// The blocks the frame's truncation band passes through, allocated where new.
  std::vector<Block*> BandBlocks(const internal::PreparedFrame& prepared, const CameraIntrinsics& camera,
                                 const Eigen::Isometry3d& T_world_camera, int threads);

  TsdfConfig config_;
  BlockStore blocks_;
  BlockTable lookup_;
  IntegrationTimings timings_;
  size_t dropped_blocks_ = 0;
};

/// Packs a block index into the hash key (21 bits per axis).
uint64_t BlockKey(const BlockIndex& index);

/// The block holding global voxel `voxel` (arithmetic shift: floor division by 8 for negative indices too), and the
/// voxel's offset in it (x fastest).
inline BlockIndex BlockOf(const Eigen::Vector3i& voxel) { return {voxel.x() >> 3, voxel.y() >> 3, voxel.z() >> 3}; }
inline int VoxelOffset(const Eigen::Vector3i& voxel) {
  return ((voxel.z() & 7) * kBlockSide + (voxel.y() & 7)) * kBlockSide + (voxel.x() & 7);
}

/// A voxel stores its TSDF in [-1, 1] of the band times kTsdfScale, its weight times kWeightScale.
inline constexpr float kTsdfScale = 32767.f;
inline constexpr float kWeightScale = 256.f;

/// A voxel's TSDF in metres and its weight.
inline float SdfOf(const Voxel& v, float truncation_m) { return v.tsdf * (truncation_m / kTsdfScale); }
inline float WeightOf(const Voxel& v) { return v.weight / kWeightScale; }

}  // namespace keyshape::reconstruct
