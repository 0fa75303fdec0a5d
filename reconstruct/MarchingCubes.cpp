#include "reconstruct/MarchingCubes.hpp"

#include "reconstruct/internal/Parallel.hpp"

#include <array>
#include <cmath>

namespace keyshape::reconstruct {
namespace {

// Cube corner k sits at (k & 1, (k >> 1) & 1, (k >> 2) & 1). The 12 edges join corners differing in one bit.
constexpr int kEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3}, {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
// Faces as corner cycles, counter-clockwise seen from outside the cube, with their outward normals.
constexpr int kFaces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
constexpr int kFaceNormal[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};

int EdgeOf(int a, int b) {
  for (int e = 0; e < 12; ++e) {
    if ((kEdges[e][0] == a && kEdges[e][1] == b) || (kEdges[e][0] == b && kEdges[e][1] == a)) return e;
  }
  return -1;
}

Eigen::Vector3f Corner(int k) { return Eigen::Vector3f(k & 1, (k >> 1) & 1, (k >> 2) & 1); }
Eigen::Vector3f EdgeMid(int e) { return 0.5f * (Corner(kEdges[e][0]) + Corner(kEdges[e][1])); }

/// The triangulation table, generated rather than typed in: on every face the iso-line segments are drawn with
/// the rule "inside corners stay apart" (so two cubes sharing a face always agree and the mesh is watertight),
/// oriented with the inside on a fixed side; the segments chain into loops that are fanned into triangles facing
/// the outside (positive TSDF).
struct Table {
  std::array<std::vector<std::array<int, 3>>, 256> triangles;
  Table() {
    for (int config = 0; config < 256; ++config) {
      auto inside = [config](int k) { return (config >> k) & 1; };
      int next[12];
      std::fill(std::begin(next), std::end(next), -1);
      for (int f = 0; f < 6; ++f) AddFaceSegments(f, inside, next);
      bool used[12] = {};
      for (int start = 0; start < 12; ++start) {
        if (next[start] < 0 || used[start]) continue;
        std::vector<int> loop;
        for (int e = start; !used[e]; e = next[e]) used[e] = true, loop.push_back(e);
        for (size_t i = 1; i + 1 < loop.size(); ++i) triangles[config].push_back({loop[0], loop[i], loop[i + 1]});
      }
    }
  }
  template <typename Inside>
  static void AddFaceSegments(int f, const Inside& inside, int* next) {
    const int* c = kFaces[f];
    std::vector<int> crossings;  // edges of the face that the surface crosses, in cycle order
    for (int i = 0; i < 4; ++i) {
      if (inside(c[i]) != inside(c[(i + 1) % 4])) crossings.push_back(EdgeOf(c[i], c[(i + 1) % 4]));
    }
    if (crossings.empty()) return;
    std::vector<std::pair<std::array<int, 2>, Eigen::Vector3f>> segments;  // edge pair and a point inside beside it
    if (crossings.size() == 2) {
      Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
      int n = 0;
      for (int i = 0; i < 4; ++i) {
        if (inside(c[i])) centroid += Corner(c[i]), ++n;
      }
      segments.push_back({{crossings[0], crossings[1]}, centroid / n});
    } else {  // four crossings: cut each inside corner off on its own
      for (int i = 0; i < 4; ++i) {
        if (!inside(c[i])) continue;
        segments.push_back({{EdgeOf(c[i], c[(i + 3) % 4]), EdgeOf(c[i], c[(i + 1) % 4])}, Corner(c[i])});
      }
    }
    const Eigen::Vector3f normal(kFaceNormal[f][0], kFaceNormal[f][1], kFaceNormal[f][2]);
    for (auto [edges, inner] : segments) {
      const Eigen::Vector3f p = EdgeMid(edges[0]), q = EdgeMid(edges[1]);
      if ((q - p).cross(inner - p).dot(normal) > 0) std::swap(edges[0], edges[1]);  // inside on the right
      next[edges[0]] = edges[1];
    }
  }
};

const Table& Triangulation() {
  static const Table table;
  return table;
}

}  // namespace

const std::vector<std::array<int, 3>>& MarchingCubesCase(int config) { return Triangulation().triangles[config & 255]; }

}  // namespace keyshape::reconstruct

namespace keyshape::reconstruct {
namespace {

/// The up to 8 blocks a cube of block `b` can touch: b itself and its +x, +y, +z neighbours (bit k of the slot =
/// offset along axis k).
std::array<int, 8> NeighbourSlots(const TsdfVolume& volume, const Block& block) {
  std::array<int, 8> slots;
  for (int n = 0; n < 8; ++n) {
    slots[n] = volume.FindBlockNumber(block.index + Eigen::Vector3i(n & 1, (n >> 1) & 1, (n >> 2) & 1));
  }
  return slots;
}

/// Per block: the vertex (local number) on each of its voxels' +x, +y, +z edges, or 0xffff.
struct EdgeVertices {
  std::vector<uint16_t> local;      // [voxel * 3 + axis]
  std::vector<Eigen::Vector3f> positions;
  std::vector<std::array<uint8_t, 3>> colors;
};

const Voxel* VoxelIn(const TsdfVolume& volume, const std::array<int, 8>& slots, const Eigen::Vector3i& local) {
  const int slot = (local.x() >> 3) | ((local.y() >> 3) << 1) | ((local.z() >> 3) << 2);
  if (slots[slot] < 0) return nullptr;
  return &volume.blocks()[slots[slot]].voxels[((local.z() & 7) * 8 + (local.y() & 7)) * 8 + (local.x() & 7)];
}

EdgeVertices BlockEdgeVertices(const TsdfVolume& volume, const Block& block, const std::array<int, 8>& slots,
                               float min_weight) {
  const float vs = volume.config().voxel_size_m, trunc = volume.config().truncation_m;
  EdgeVertices out;
  out.local.assign(kBlockVoxels * 3, 0xffff);
  for (int i = 0; i < kBlockVoxels; ++i) {
    const Voxel& a = block.voxels[i];
    if (WeightOf(a) < min_weight) continue;
    const Eigen::Vector3i local(i & 7, (i >> 3) & 7, i >> 6);
    for (int axis = 0; axis < 3; ++axis) {
      const Voxel* b = VoxelIn(volume, slots, local + Eigen::Vector3i::Unit(axis));
      if (b == nullptr || WeightOf(*b) < min_weight || (a.tsdf < 0) == (b->tsdf < 0)) continue;
      const float sa = SdfOf(a, trunc), sb = SdfOf(*b, trunc), s = sa / (sa - sb);
      const Eigen::Vector3i global = block.index * kBlockSide + local;
      Eigen::Vector3f p = (global.cast<float>() + Eigen::Vector3f::Constant(0.5f)) * vs;
      p[axis] += s * vs;
      out.local[i * 3 + axis] = static_cast<uint16_t>(out.positions.size());
      out.positions.push_back(p);
      std::array<uint8_t, 3> rgb;
      for (int k = 0; k < 3; ++k) rgb[k] = static_cast<uint8_t>((1 - s) * a.rgb[k] + s * b->rgb[k] + 0.5f);
      out.colors.push_back(rgb);
    }
  }
  return out;
}

}  // namespace

TriangleMesh ExtractMesh(const TsdfVolume& volume, const MeshingConfig& config) {
  const auto& blocks = volume.blocks();
  const int n = static_cast<int>(blocks.size());
  const int threads = internal::ThreadCount(config.threads);
  std::vector<std::array<int, 8>> slots(n);
  std::vector<EdgeVertices> edges(n);
  internal::ParallelFor(n, threads, [&](int, int begin, int end) {
    for (int b = begin; b < end; ++b) {
      slots[b] = NeighbourSlots(volume, blocks[b]);
      edges[b] = BlockEdgeVertices(volume, blocks[b], slots[b], config.min_weight);
    }
  });
  std::vector<int> offset(n + 1, 0);
  for (int b = 0; b < n; ++b) offset[b + 1] = offset[b] + static_cast<int>(edges[b].positions.size());
  TriangleMesh mesh;
  mesh.vertices.resize(offset[n]);
  mesh.vertex_colors.resize(offset[n]);
  for (int b = 0; b < n; ++b) {
    std::copy(edges[b].positions.begin(), edges[b].positions.end(), mesh.vertices.begin() + offset[b]);
    std::copy(edges[b].colors.begin(), edges[b].colors.end(), mesh.vertex_colors.begin() + offset[b]);
  }
  std::vector<std::vector<Eigen::Vector3i>> triangles(threads);
  internal::ParallelFor(n, threads, [&](int thread, int begin, int end) {
    for (int b = begin; b < end; ++b) {
      for (int i = 0; i < kBlockVoxels; ++i) {
        const Eigen::Vector3i local(i & 7, (i >> 3) & 7, i >> 6);
        int cube = 0;
        bool observed = true;
        for (int k = 0; k < 8 && observed; ++k) {
          const Voxel* v = VoxelIn(volume, slots[b], local + Eigen::Vector3i(k & 1, (k >> 1) & 1, (k >> 2) & 1));
          observed = v != nullptr && WeightOf(*v) >= config.min_weight;
          if (observed && v->tsdf < 0) cube |= 1 << k;
        }
        if (!observed || cube == 0 || cube == 255) continue;
        auto vertex = [&](int e) {
          const int a = kEdges[e][0], axis = kEdges[e][1] - a == 1 ? 0 : kEdges[e][1] - a == 2 ? 1 : 2;
          const Eigen::Vector3i owner = local + Eigen::Vector3i(a & 1, (a >> 1) & 1, (a >> 2) & 1);
          const int slot = (owner.x() >> 3) | ((owner.y() >> 3) << 1) | ((owner.z() >> 3) << 2);
          const int block = slots[b][slot];
          const int voxel = ((owner.z() & 7) * 8 + (owner.y() & 7)) * 8 + (owner.x() & 7);
          return offset[block] + edges[block].local[voxel * 3 + axis];
        };
        for (const auto& t : MarchingCubesCase(cube)) triangles[thread].emplace_back(vertex(t[0]), vertex(t[1]), vertex(t[2]));
      }
    }
  });
  for (const auto& part : triangles) mesh.triangles.insert(mesh.triangles.end(), part.begin(), part.end());
  mesh.vertex_normals = ComputeVertexNormals(mesh);
  return mesh;
}

}  // namespace keyshape::reconstruct
