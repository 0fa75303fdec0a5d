// Meshes (ReadMesh): keyshape's own PLY reader, and OBJ, STL and OFF through assimp. The first byte picks the
// extension, the rest is the file.
#include <array>

#include "datasets/Error.hpp"
#include "datasets/Mesh.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(mesh) {
  if (size == 0) return false;
  static const std::array<const char*, 4> extensions = {".ply", ".obj", ".stl", ".off"};
  const auto path = keyshape::fuzz::Scratch() / (std::string("mesh") + extensions[data[0] % extensions.size()]);
  keyshape::fuzz::WriteBytes(path, keyshape::fuzz::View(data + 1, size - 1));
  try {
    const keyshape::TriangleMesh mesh = keyshape::ReadMesh(path);
    // A mesh that is read has triangles, indices that name its vertices, finite values (Validate throws otherwise).
    if (mesh.triangles.empty()) __builtin_trap();
    mesh.Validate();
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
