#include "reconstruct/MarchingCubes.hpp"

#include "datasets/MarchingCubes.hpp"
#include "datasets/Parallel.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <memory>


namespace keyshape::reconstruct {
namespace {

constexpr int kSide = kBlockSide + 1;  // a block's cubes reach one voxel into its +x, +y, +z neighbours

/// A block's voxels and the layer of its +x, +y, +z neighbours, copied so that the cubes read plain array cells;
/// cells of unallocated or too lightly observed voxels have weight 0.
struct Neighbourhood {
  Voxel cells[kSide * kSide * kSide];  // x fastest
  static int Cell(int x, int y, int z) { return (z * kSide + y) * kSide + x; }
};

/// The block numbers of b and its +x, +y, +z neighbours (bit k of the slot = offset along axis k), -1 where absent.
std::array<int, 8> NeighbourSlots(const TsdfVolume& volume, const Block& block) {
  std::array<int, 8> slots;
  for (int n = 0; n < 8; ++n) {
    slots[n] = volume.FindBlockNumber(block.index + Eigen::Vector3i(n & 1, (n >> 1) & 1, (n >> 2) & 1));
  }
  return slots;
}

/// Fills the neighbourhood; false when it holds no sign change between observed voxels (no cube of the block can
/// carry a triangle, no edge of it a vertex).
bool Gather(const TsdfVolume& volume, const std::array<int, 8>& slots, uint16_t min_weight, Neighbourhood& n) {
  bool negative = false, positive = false;
  for (int z = 0; z < kSide; ++z) {
    for (int y = 0; y < kSide; ++y) {
      for (int x = 0; x < kSide; ++x) {
        const int slot = (x >> 3) | ((y >> 3) << 1) | ((z >> 3) << 2);
        Voxel& cell = n.cells[Neighbourhood::Cell(x, y, z)];
        if (slots[slot] < 0) {
          cell = Voxel{};
          continue;
        }
        cell = volume.blocks()[slots[slot]].voxels[((z & 7) * kBlockSide + (y & 7)) * kBlockSide + (x & 7)];
        if (cell.weight < min_weight) {
          cell.weight = 0;
          continue;
        }
        negative |= cell.tsdf < 0;
        positive |= cell.tsdf >= 0;
      }
    }
  }
  return negative && positive;
}

/// Which of a block's 3 x 512 voxel edges (voxel * 3 + axis, the edge from the voxel towards +axis) carry a vertex,
/// as a bit set with running counts: a vertex's number in the block is the rank of its edge.
struct EdgeBits {
  static constexpr int kWords = kBlockVoxels * 3 / 64;
  uint64_t bits[kWords] = {};
  uint16_t before[kWords] = {};  // vertices in the words before
  void Set(int edge) { bits[edge >> 6] |= uint64_t{1} << (edge & 63); }
  void Count() {
    for (int w = 1; w < kWords; ++w) before[w] = static_cast<uint16_t>(before[w - 1] + std::popcount(bits[w - 1]));
  }
  int Rank(int edge) const {
    return before[edge >> 6] + std::popcount(bits[edge >> 6] & ((uint64_t{1} << (edge & 63)) - 1));
  }
};

/// One thread's output: vertices of its blocks in block, voxel, axis order.
struct Vertices {
  std::vector<Eigen::Vector3f> positions;
  std::vector<std::array<uint8_t, 3>> colors;
};

void BlockVertices(const Neighbourhood& n, const Block& block, float voxel_size, float truncation, EdgeBits& edges,
                   Vertices& out) {
  const int step[3] = {1, kSide, kSide * kSide};
  for (int i = 0; i < kBlockVoxels; ++i) {
    const int x = i & 7, y = (i >> 3) & 7, z = i >> 6;
    const int cell = Neighbourhood::Cell(x, y, z);
    const Voxel& a = n.cells[cell];
    if (a.weight == 0) continue;
    for (int axis = 0; axis < 3; ++axis) {
      const Voxel& b = n.cells[cell + step[axis]];
      if (b.weight == 0 || (a.tsdf < 0) == (b.tsdf < 0)) continue;
      const float sa = SdfOf(a, truncation), sb = SdfOf(b, truncation), s = sa / (sa - sb);
      Eigen::Vector3f p = ((block.index * kBlockSide + Eigen::Vector3i(x, y, z)).cast<float>() +
                           Eigen::Vector3f::Constant(0.5f)) * voxel_size;
      p[axis] += s * voxel_size;
      edges.Set(i * 3 + axis);
      out.positions.push_back(p);
      std::array<uint8_t, 3> rgb;
      for (int k = 0; k < 3; ++k) rgb[k] = static_cast<uint8_t>((1 - s) * a.rgb[k] + s * b.rgb[k] + 0.5f);
      out.colors.push_back(rgb);
    }
  }
}

/// Removes the vertices no triangle uses: a sign change between two observed voxels whose cubes all touch an
/// unobserved voxel (the edge of what was seen) has a vertex but no triangle.
void DropUnusedVertices(TriangleMesh& mesh) {
  std::vector<int> remap(mesh.vertices.size(), -1);
  for (const auto& t : mesh.triangles) remap[t[0]] = remap[t[1]] = remap[t[2]] = 0;
  int kept = 0;
  for (size_t i = 0; i < remap.size(); ++i) {
    if (remap[i] < 0) continue;
    remap[i] = kept;
    mesh.vertices[kept] = mesh.vertices[i];
    mesh.vertex_colors[kept] = mesh.vertex_colors[i];
    ++kept;
  }
  mesh.vertices.resize(kept);
  mesh.vertex_colors.resize(kept);
  for (auto& t : mesh.triangles) t = Eigen::Vector3i(remap[t[0]], remap[t[1]], remap[t[2]]);
}

}  // namespace

TriangleMesh ExtractMesh(const TsdfVolume& volume, const MeshingConfig& config) {
  const auto& blocks = volume.blocks();
  const int n = static_cast<int>(blocks.size());
  const int threads = std::max(1, std::min(ThreadCount(config.threads), n));
  const uint16_t min_weight = static_cast<uint16_t>(std::max(1.f, std::ceil(config.min_weight * kWeightScale)));
  const float vs = volume.config().voxel_size_m, trunc = volume.config().truncation_m;

  // 1. Per block, the vertices on the edges from its voxels towards +x, +y, +z.
  std::vector<std::array<int, 8>> slots(n);
  std::vector<EdgeBits> edges(n);
  std::vector<uint8_t> crossed(n);
  std::vector<int> vertex_count(n);
  std::vector<Vertices> parts(threads);
  ParallelFor(n, threads, [&](int thread, int begin, int end) {
    auto neighbourhood = std::make_unique<Neighbourhood>();
    for (int b = begin; b < end; ++b) {
      slots[b] = NeighbourSlots(volume, blocks[b]);
      crossed[b] = Gather(volume, slots[b], min_weight, *neighbourhood);
      if (!crossed[b]) continue;
      const size_t before = parts[thread].positions.size();
      BlockVertices(*neighbourhood, blocks[b], vs, trunc, edges[b], parts[thread]);
      edges[b].Count();
      vertex_count[b] = static_cast<int>(parts[thread].positions.size() - before);
    }
  });
  std::vector<int> offset(n + 1, 0);
  for (int b = 0; b < n; ++b) offset[b + 1] = offset[b] + vertex_count[b];
  TriangleMesh mesh;
  mesh.vertices.reserve(offset[n]);
  mesh.vertex_colors.reserve(offset[n]);
  for (const Vertices& part : parts) {  // threads took contiguous block ranges in order
    mesh.vertices.insert(mesh.vertices.end(), part.positions.begin(), part.positions.end());
    mesh.vertex_colors.insert(mesh.vertex_colors.end(), part.colors.begin(), part.colors.end());
  }

  // 2. Per cube, its triangles between those vertices.
  std::vector<std::vector<Eigen::Vector3i>> triangles(threads);
  ParallelFor(n, threads, [&](int thread, int begin, int end) {
    auto neighbourhood = std::make_unique<Neighbourhood>();
    const Voxel* cells = neighbourhood->cells;
    for (int b = begin; b < end; ++b) {
      if (!crossed[b]) continue;
      Gather(volume, slots[b], min_weight, *neighbourhood);
      for (int i = 0; i < kBlockVoxels; ++i) {
        const int x = i & 7, y = (i >> 3) & 7, z = i >> 6;
        int cube = 0;
        bool observed = true;
        for (int k = 0; k < 8 && observed; ++k) {
          const Voxel& v = cells[Neighbourhood::Cell(x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1))];
          observed = v.weight != 0;
          cube |= (v.tsdf < 0) << k;
        }
        if (!observed || cube == 0 || cube == 255) continue;
        auto vertex = [&](int e) {
          const int a = kCubeEdges[e][0], axis = kCubeEdges[e][1] - a == 1 ? 0 : kCubeEdges[e][1] - a == 2 ? 1 : 2;
          const int ox = x + (a & 1), oy = y + ((a >> 1) & 1), oz = z + ((a >> 2) & 1);
          const int block = slots[b][(ox >> 3) | ((oy >> 3) << 1) | ((oz >> 3) << 2)];
          const int voxel = ((oz & 7) * kBlockSide + (oy & 7)) * kBlockSide + (ox & 7);
          return offset[block] + edges[block].Rank(voxel * 3 + axis);
        };
        for (const auto& t : MarchingCubesCase(cube)) {
          triangles[thread].emplace_back(vertex(t[0]), vertex(t[1]), vertex(t[2]));
        }
      }
    }
  });
  size_t total = 0;
  for (const auto& part : triangles) total += part.size();
  mesh.triangles.reserve(total);
  for (const auto& part : triangles) mesh.triangles.insert(mesh.triangles.end(), part.begin(), part.end());
  DropUnusedVertices(mesh);
  mesh.vertex_normals = ComputeVertexNormals(mesh);
  return mesh;
}

}  // namespace keyshape::reconstruct
