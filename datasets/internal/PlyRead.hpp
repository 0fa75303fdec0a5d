#pragma once
/// keyshape's own PLY reader (ASCII and binary, either byte order): assimp 5.2's binary PLY parser misreads some
/// valid files (its line buffer can split the binary body; assimp issue #5692), including meshes keyshape writes.

#include <filesystem>
#include <string_view>

#include "datasets/Mesh.hpp"

namespace keyshape::internal {

/// Vertices (x y z, optional normals and colours), faces (vertex_indices or vertex_index lists, fan-triangulated);
/// other elements and properties are skipped. Throws InputError naming `path` on a bad header, truncated data or an
/// index out of range.
TriangleMesh ParsePly(const std::filesystem::path& path, std::string_view bytes, double scale);

}  // namespace keyshape::internal
