#pragma once
/// Complete occupancy of a closed mesh in a grid: voxels whose centre lies inside the mesh (an exact parity scan
/// along the grid's z) plus every voxel a triangle crosses (triangle-box overlap, separating axes), so that walls
/// and handles thinner than a voxel survive.

#include <cstdint>
#include <vector>

#include "datasets/Mesh.hpp"
#include "voxelize/Grid.hpp"

namespace keyshape::voxelize {

/// `mesh_grid` in the grid frame (metres from the origin corner). Returns R^3 values 0/1 in GridSpec::Index order.
std::vector<uint8_t> SolidOccupancy(const TriangleMesh& mesh_grid, const GridSpec& spec);

/// Voxel centres inside the mesh only (parity scan), for tests and for meshes known to be thick.
std::vector<uint8_t> InsideCentres(const TriangleMesh& mesh_grid, const GridSpec& spec);

}  // namespace keyshape::voxelize
