#pragma once
/// Marching cubes on a TsdfVolume: a triangle mesh of the zero level set with vertex colours and normals.

#include "datasets/Mesh.hpp"
#include "reconstruct/TsdfVolume.hpp"

namespace keyshape::reconstruct {

struct MeshingConfig {
  float min_weight = 0.1f;  ///< voxels with less accumulated weight count as unobserved (one reading weighs 1/64..1)
  int threads = 0;          ///< 0: one per core
};

/// The surface where the TSDF changes sign between two observed voxels, in the world frame; triangles face free
/// space (positive TSDF), neighbouring cubes share vertices, so a surface seen all round is a closed mesh.
TriangleMesh ExtractMesh(const TsdfVolume& volume, const MeshingConfig& config = {});

}  // namespace keyshape::reconstruct
