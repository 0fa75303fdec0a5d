// SDFormat scenes and models (plan::ParseScene, libsdformat underneath): the task scenes, a bundle's object.sdf, a
// user's own. Mesh URIs are resolved beside a scratch file, where a small OBJ (cup.obj) lies.
#include <cmath>

#include "datasets/Error.hpp"
#include "tests/fuzz/Harness.hpp"
#include "tools/plan/Scene.hpp"

KEYSHAPE_FUZZ_TARGET(scene) {
  static const bool mesh_written = [] {
    keyshape::fuzz::WriteBytes(keyshape::fuzz::Scratch() / "cup.obj",
                               "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
    return true;
  }();
  (void)mesh_written;
  try {
    const keyshape::plan::Scene scene = keyshape::plan::ParseScene(std::string(keyshape::fuzz::View(data, size)),
                                                                   keyshape::fuzz::Scratch() / "scene.sdf");
    // A scene that is read has shapes, rigid finite poses and positive sizes.
    if (scene.shapes.empty()) __builtin_trap();
    for (const auto& shape : scene.shapes) {
      const Eigen::Matrix3d R = shape.T_world_shape.linear();
      if (!shape.T_world_shape.matrix().allFinite() || !(R.transpose() * R).isIdentity(1e-6)) __builtin_trap();
      if (shape.kind == keyshape::plan::Shape::Kind::kBox && !(shape.size.array() > 0).all()) __builtin_trap();
      if (shape.kind == keyshape::plan::Shape::Kind::kMesh && (!shape.mesh || shape.mesh->triangles.empty())) {
        __builtin_trap();
      }
    }
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
