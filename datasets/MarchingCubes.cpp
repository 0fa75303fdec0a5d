#include "datasets/MarchingCubes.hpp"

#include <stdexcept>
#include <string>

#include <Eigen/Core>

namespace keyshape {
namespace {

constexpr const int (&kEdges)[12][2] = kCubeEdges;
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

TriangleMesh MarchingCubesGrid(const std::vector<float>& values, const std::array<int, 3>& size, float voxel_m,
                               float level, float outside) {
  const int nx = size[0], ny = size[1], nz = size[2];
  if (nx < 1 || ny < 1 || nz < 1 || static_cast<size_t>(nx) * ny * nz != values.size()) {
    throw std::invalid_argument("MarchingCubesGrid: " + std::to_string(values.size()) + " values for a " +
                                std::to_string(nx) + "x" + std::to_string(ny) + "x" + std::to_string(nz) + " grid");
  }
  // Corners run over the grid padded by one cell of `outside` on every side: padded (a, b, c) = grid (a-1, b-1, c-1).
  const int px = nx + 2, py = ny + 2, pz = nz + 2;
  const auto value = [&](int a, int b, int c) {
    const int i = a - 1, j = b - 1, k = c - 1;
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return outside;
    return values[(static_cast<size_t>(i) * ny + j) * nz + k];
  };
  const auto corner_index = [&](int a, int b, int c) { return (static_cast<size_t>(a) * py + b) * pz + c; };
  TriangleMesh mesh;
  std::vector<int> vertex_of(corner_index(px - 1, py - 1, pz - 1) * 3 + 3, -1);  // per padded corner and axis
  const auto vertex = [&](int a, int b, int c, int axis) {
    int& slot = vertex_of[corner_index(a, b, c) * 3 + axis];
    if (slot < 0) {
      const int a2 = a + (axis == 0), b2 = b + (axis == 1), c2 = c + (axis == 2);
      const float va = value(a, b, c), vb = value(a2, b2, c2);
      const float t = vb != va ? (level - va) / (vb - va) : 0.5f;
      const Eigen::Vector3f p = Eigen::Vector3f(a, b, c) + t * Eigen::Vector3f(a2 - a, b2 - b, c2 - c);
      slot = static_cast<int>(mesh.vertices.size());
      mesh.vertices.push_back((p - Eigen::Vector3f::Constant(0.5f)) * voxel_m);
    }
    return slot;
  };
  for (int a = 0; a + 1 < px; ++a) {
    for (int b = 0; b + 1 < py; ++b) {
      for (int c = 0; c + 1 < pz; ++c) {
        int cube = 0;
        for (int k = 0; k < 8; ++k) cube |= (value(a + (k & 1), b + ((k >> 1) & 1), c + ((k >> 2) & 1)) > level) << k;
        if (cube == 0 || cube == 255) continue;
        for (const auto& t : MarchingCubesCase(cube)) {
          Eigen::Vector3i triangle;
          for (int n = 0; n < 3; ++n) {
            const int from = kCubeEdges[t[n]][0], to = kCubeEdges[t[n]][1];
            const int axis = to - from == 1 ? 0 : to - from == 2 ? 1 : 2;
            triangle[n] = vertex(a + (from & 1), b + ((from >> 1) & 1), c + ((from >> 2) & 1), axis);
          }
          mesh.triangles.push_back(triangle);
        }
      }
    }
  }
  return mesh;
}

}  // namespace keyshape
