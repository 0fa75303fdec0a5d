#include "reconstruct/TsdfVolume.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <new>
#include <type_traits>

#include <sys/mman.h>

#include "datasets/Error.hpp"
#include "reconstruct/internal/Integrate.hpp"
#include "datasets/Parallel.hpp"

namespace keyshape::reconstruct {
namespace fs = std::filesystem;
namespace {

constexpr int kAllocationStride = 4;

/// The block index packed in a BlockKey (sign-extending each 21-bit field).
BlockIndex KeyBlock(uint64_t key) {
  auto field = [key](int shift) {
    const int value = static_cast<int>((key >> shift) & ((1u << 21) - 1));
    return value >= (1 << 20) ? value - (1 << 21) : value;
  };
  return {field(0), field(21), field(42)};
}

}  // namespace

const Voxel* TsdfVolume::FindVoxel(const Eigen::Vector3i& voxel) const {
  const Block* block = FindBlock(BlockOf(voxel));
  return block == nullptr ? nullptr : &block->voxels[VoxelOffset(voxel)];
}

uint64_t BlockKey(const BlockIndex& index) {
  const uint64_t mask = (1u << 21) - 1;
  return (static_cast<uint64_t>(index.x()) & mask) | ((static_cast<uint64_t>(index.y()) & mask) << 21) |
         ((static_cast<uint64_t>(index.z()) & mask) << 42);
}

void TsdfConfig::Validate() const {
  KS_THROW_UNLESS(std::isfinite(voxel_size_m) && voxel_size_m > 0, voxel_size_m);
  KS_THROW_UNLESS(std::isfinite(truncation_m) && truncation_m >= voxel_size_m, "truncation must be at least a voxel",
                  truncation_m, voxel_size_m);
  KS_THROW_UNLESS(min_depth_m >= 0 && max_depth_m > min_depth_m, min_depth_m, max_depth_m);
  KS_THROW_UNLESS(max_weight >= 1 && max_weight < 255, max_weight);
  KS_THROW_UNLESS(edge_jump >= 0, edge_jump);
  KS_THROW_UNLESS(threads >= 0, threads);
}

TsdfVolume::TsdfVolume(const TsdfConfig& config) : config_(config) { config_.Validate(); }

void SlabDeleter::operator()(Block* slab) const { munmap(slab, bytes); }

namespace {
constexpr size_t kHugePage = 2 << 20, kPage = 4096;
}  // namespace

size_t BlockStore::NextSlabCount() const {
  // A sixteenth of what is there (at most 6.25% slack), from 32 blocks up to what fits a huge page.
  return std::clamp(blocks_.size() / 16, size_t{32}, kHugePage / sizeof(Block));
}

BlockStore::Slab BlockStore::MapSlab(size_t count) {
  if (count == kHugePage / sizeof(Block)) {
    // A 2 MB-aligned 2 MB range marked for a transparent huge page: one fault maps it all, where granted.
    void* memory = mmap(nullptr, 2 * kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (memory == MAP_FAILED) throw std::bad_alloc();
    char* start = static_cast<char*>(memory);
    char* aligned = reinterpret_cast<char*>((reinterpret_cast<uintptr_t>(start) + kHugePage - 1) & ~(kHugePage - 1));
    if (aligned > start) munmap(start, aligned - start);
    if (aligned + kHugePage < start + 2 * kHugePage) munmap(aligned + kHugePage, start + 2 * kHugePage - aligned - kHugePage);
    madvise(aligned, kHugePage, MADV_HUGEPAGE);  // a hint: without it, 4 KB pages
    return Slab(reinterpret_cast<Block*>(aligned), SlabDeleter{kHugePage});
  }
  // Populated in the kernel at once, rather than by a page fault per block.
  const size_t mapped = (count * sizeof(Block) + kPage - 1) / kPage * kPage;
  void* memory = mmap(nullptr, mapped, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
  if (memory == MAP_FAILED) throw std::bad_alloc();
  return Slab(static_cast<Block*>(memory), SlabDeleter{mapped});
}

void BlockStore::PrepareSpare() {
  if (spare_) return;
  spare_ = MapSlab(NextSlabCount());
  volatile char* bytes = reinterpret_cast<char*>(spare_.get());
  for (size_t offset = 0; offset < spare_.get_deleter().bytes; offset += kPage) bytes[offset] = 0;  // fault in
}

Block& BlockStore::Append() {
  if (free_in_slab_ == 0) {
    Slab slab = spare_ ? std::move(spare_) : MapSlab(NextSlabCount());
    allocated_bytes_ += slab.get_deleter().bytes;
    // The blocks a mapping holds: page rounding adds less than a block.
    slab_capacity_ = free_in_slab_ = slab.get_deleter().bytes / sizeof(Block);
    slabs_.push_back(std::move(slab));
  }
  // Anonymous mappings are zero-filled and Block is an implicit-lifetime aggregate whose zero state is all-zero
  // bytes: a new block needs no further writes, only its index.
  static_assert(std::is_aggregate_v<Block> && std::is_trivially_destructible_v<Block>);
  Block* block = slabs_.back().get() + (slab_capacity_ - free_in_slab_--);
  blocks_.push_back(block);
  return *block;
}

std::pair<int, bool> BlockTable::Insert(uint64_t key, int number) {
  if (2 * (size_ + 1) > slots_.size()) Grow();
  for (size_t i = Hash(key) & mask_;; i = (i + 1) & mask_) {
    if (slots_[i].number < 0) {
      slots_[i] = {key, number};
      ++size_;
      return {number, true};
    }
    if (slots_[i].key == key) return {slots_[i].number, false};
  }
}

void BlockTable::Grow() {
  std::vector<Slot> old = std::move(slots_);
  slots_.assign(std::max<size_t>(1024, 2 * old.size()), Slot{});
  mask_ = slots_.size() - 1;
  size_ = 0;
  for (const Slot& slot : old) {
    if (slot.number >= 0) Insert(slot.key, slot.number);
  }
}

int TsdfVolume::AllocateBlock(const BlockIndex& index) {
  const auto [number, inserted] = lookup_.Insert(BlockKey(index), static_cast<int>(blocks_.size()));
  if (inserted) blocks_.Append().index = index;
  return number;
}

const Block* TsdfVolume::FindBlock(const BlockIndex& index) const {
  const int number = FindBlockNumber(index);
  return number < 0 ? nullptr : &blocks_[number];
}

int TsdfVolume::FindBlockNumber(const BlockIndex& index) const {
  return lookup_.Find(BlockKey(index));
}

double TsdfVolume::BytesPerVoxel() const {
  if (blocks_.empty()) return 0;
  return static_cast<double>(AllocatedBytes()) / static_cast<double>(VoxelCount());
}

size_t TsdfVolume::AllocatedBytes() const { return blocks_.AllocatedBytes() + lookup_.AllocatedBytes(); }

size_t TsdfVolume::BlocksWithin(size_t bytes) {
  // A block, 1/16 of one as slab slack, a pointer and its vector's doubling, and the hash table at a quarter full
  // (4 slots of 16 bytes) just after it grew.
  constexpr size_t kPerBlock = sizeof(Block) + sizeof(Block) / 16 + 2 * sizeof(Block*) + 4 * 16;
  return bytes / kPerBlock;
}

std::vector<Block*> TsdfVolume::BandBlocks(const internal::PreparedFrame& prepared, const CameraIntrinsics& camera,
                                           const Eigen::Isometry3d& T_world_camera, int threads) {
  const cv::Mat& depth = prepared.depth_m;
  const float block_m = config_.voxel_size_m * kBlockSide, trunc = config_.truncation_m;
  const Eigen::Matrix3f R = T_world_camera.linear().cast<float>();
  const Eigen::Vector3f t = T_world_camera.translation().cast<float>();
  // Blocks the truncation band of every fourth pixel passes through (a block spans 7 pixels or more up to 3 m at
  // 5 mm voxels, so none is missed), in image row order per thread; a small cache of recent keys drops most
  // repeats. A known block is claimed by the first thread to meet it (a flag per block); the new keys alone are
  // allocated serially afterwards.
  const int steps = static_cast<int>(std::ceil(2 * trunc / (0.5f * block_m)));
  const size_t known = blocks_.size();
  std::vector<uint8_t> claimed(known);
  std::vector<std::vector<Block*>> listed(threads);
  std::vector<std::vector<uint64_t>> fresh(threads);
  ParallelFor(depth.rows / kAllocationStride, threads, [&](int part, int begin, int end) {
    // The last thread also faults in the next slab, off the serial allocation below.
    if (part == threads - 1) blocks_.PrepareSpare();
    constexpr size_t kRecent = 1024;
    std::vector<uint64_t> recent(kRecent, ~0ull);
    for (int v = begin * kAllocationStride; v < end * kAllocationStride; v += kAllocationStride) {
      const float* row = depth.ptr<float>(v);
      for (int u = 0; u < depth.cols; u += kAllocationStride) {
        if (row[u] == 0) continue;
        const Eigen::Vector3f ray(static_cast<float>((u - camera.cx_px) / camera.fx_px),
                                  static_cast<float>((v - camera.cy_px) / camera.fy_px), 1.f);
        for (int s = 0; s <= steps; ++s) {
          const float z = row[u] - trunc + 2 * trunc * s / steps;
          const Eigen::Vector3f p = R * (ray * z) + t;
          const uint64_t key = BlockKey(BlockIndex((p / block_m).array().floor().cast<int>()));
          uint64_t& slot = recent[(key * 0x9e3779b97f4a7c15ull) >> 54];
          if (slot == key) continue;
          slot = key;
          const int number = lookup_.Find(key);  // nothing inserts until all threads are done
          if (number < 0) {
            fresh[part].push_back(key);
          } else if (std::atomic_ref<uint8_t>(claimed[number]).exchange(1, std::memory_order_relaxed) == 0) {
            listed[part].push_back(&blocks_[number]);
          }
        }
      }
    }
  });
  std::vector<Block*> active;
  for (const auto& part : listed) active.insert(active.end(), part.begin(), part.end());
  for (const auto& part : fresh) {
    for (const uint64_t key : part) {
      if (config_.max_blocks > 0 && blocks_.size() >= config_.max_blocks) {
        dropped_blocks_ += lookup_.Find(key) < 0;
        continue;
      }
      const int before = static_cast<int>(blocks_.size());
      if (AllocateBlock(KeyBlock(key)) == before) active.push_back(&blocks_[before]);
    }
  }
  return active;
}

void TsdfVolume::Integrate(const RgbdFrame& frame, const CameraIntrinsics& camera,
                           const Eigen::Isometry3d& T_world_camera) {
  camera.Validate();
  KS_THROW_UNLESS(!camera.HasDistortion(), "integrate undistorted frames (UndistortImage)");
  KS_THROW_UNLESS(frame.depth_m.type() == CV_32FC1 && frame.depth_m.cols == camera.width &&
                      frame.depth_m.rows == camera.height, frame.depth_m.cols, frame.depth_m.rows);
  KS_THROW_UNLESS(frame.color_bgr.empty() || (frame.color_bgr.type() == CV_8UC3 &&
                                              frame.color_bgr.size() == frame.depth_m.size()));
  KS_THROW_UNLESS(T_world_camera.matrix().allFinite(), T_world_camera.matrix());
  const int threads = ThreadCount(config_.threads);
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); };
  const auto start = Clock::now();
  const internal::PreparedFrame prepared = internal::PrepareFrame(frame, camera, T_world_camera, config_, threads);
  const auto allocate = Clock::now();
  timings_.prepare_s += std::chrono::duration<double>(allocate - start).count();
  const std::vector<Block*> active = BandBlocks(prepared, camera, T_world_camera, threads);
  timings_.allocate_s += since(allocate);

  // Every voxel of those blocks, with the fastest kernel this CPU has.
  const auto fuse = Clock::now();
  const internal::Kernel kernel = internal::BestKernel();
  // Chunks of 64 blocks dealt out in turn: the blocks are in image row order, and one half of an image can hold far
  // more surface than the other.
  constexpr int kChunk = 64;
  const int count = static_cast<int>(active.size()), chunks = (count + kChunk - 1) / kChunk;
  ParallelFor(threads, threads, [&](int thread, int, int) {
    for (int c = thread; c < chunks; c += threads) {
      internal::IntegrateBlocks(kernel, prepared, config_, active.data(), c * kChunk, std::min(count, (c + 1) * kChunk));
    }
  });
  timings_.fuse_s += since(fuse);
  ++timings_.frames;
}

}  // namespace keyshape::reconstruct
