#pragma once
/// Marching cubes on a TsdfVolume: a triangle mesh of the zero level set with vertex colours and normals.

#include "datasets/Mesh.hpp"
#include "datasets/Settings.hpp"
#include "reconstruct/TsdfVolume.hpp"

namespace keyshape::reconstruct {

struct MeshingConfig {
  float min_weight = 0.1f;  ///< voxels with less accumulated weight count as unobserved (one reading weighs 1/64..1)
  int threads = 0;          ///< 0: one per core

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "meshing.min_weight", .added_later = true}, c.min_weight);
    v(Setting{.key = "meshing.threads", .fingerprint = false}, c.threads);
  }
};

/// The surface where the TSDF changes sign between two observed voxels, in the world frame; triangles face free
/// space (positive TSDF), neighbouring cubes share vertices, so a surface seen all round is a closed mesh.
TriangleMesh ExtractMesh(const TsdfVolume& volume, const MeshingConfig& config = {});

}  // namespace keyshape::reconstruct
