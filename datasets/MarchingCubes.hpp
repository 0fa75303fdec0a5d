#pragma once
/// Marching cubes: the cube triangulation table (shared with reconstruct's TSDF mesher) and the surface of a dense
/// grid of values (a predicted occupancy probability, a 0/1 occupancy).

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "datasets/Mesh.hpp"

namespace keyshape {

/// Cube corner k sits at (k & 1, (k >> 1) & 1, (k >> 2) & 1); the 12 edges join corners differing in one bit.
inline constexpr int kCubeEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                          {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

/// The triangles (as cube edge numbers) of cube configuration `config` (bit k set: corner k inside), facing the
/// outside. Two cubes sharing a face always agree, so a surface is closed wherever the inside is bounded.
const std::vector<std::array<int, 3>>& MarchingCubesCase(int config);

/// The surface where a dense [nx, ny, nz] grid (C order: index (i * ny + j) * nz + k) crosses `level`, inside where
/// values exceed it, in the grid's frame: voxel (i, j, k)'s value sits at its centre ((i, j, k) + 0.5) * voxel_m.
/// Beyond the grid the value is `outside`, so an object touching the grid's faces is closed there. Triangles face
/// the outside, neighbouring cubes share vertices.
TriangleMesh MarchingCubesGrid(const std::vector<float>& values, const std::array<int, 3>& size, float voxel_m,
                               float level = 0.5f, float outside = 0.f);

/// Where value `index` of a cubic [n, n, n] grid sits for MarchingCubesGrid: the centre of cell (i, j, k), C order,
/// cells `voxel_m` wide. A point decoder is read there to fill a grid that is meshed (infer, and export's level).
inline Eigen::Vector3f CellCentre(int64_t index, int n, float voxel_m) {
  return {(index / (int64_t(n) * n) + 0.5f) * voxel_m, (index / n % n + 0.5f) * voxel_m, (index % n + 0.5f) * voxel_m};
}

}  // namespace keyshape
