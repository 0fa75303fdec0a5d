#pragma once
/// A tabletop scene: a textured table on a floor, one object resting on it, optional distractor objects.

#include <vector>

#include <Eigen/Geometry>

#include "datasets/Rasterizer.hpp"
#include "tools/sim/ObjectModel.hpp"
#include "tools/sim/Random.hpp"

namespace keyshape::sim {

/// Instance ids in the rendered instance image.
inline constexpr uint16_t kObjectInstance = 1;
inline constexpr uint16_t kFirstDistractorInstance = 2;

/// World frame: the table top is the plane z = 0, centred at the origin.
struct SceneConfig {
  double table_length_m = 1.2;     ///< along x
  double table_width_m = 0.8;      ///< along y
  double table_height_m = 0.75;    ///< the floor lies this far below the table top
  double workspace_half_m = 0.10;  ///< the object's centre is uniform in [-w, w]^2 on the table
  int distractors = 0;             ///< boxes and cylinders placed around the object, never touching it

  void Validate() const;
};

struct Scene {
  ObjectModel object;                    ///< in its own frame
  Eigen::Isometry3d T_world_object;      ///< resting pose: a random position and yaw on the table
  TriangleMesh object_world;
  TriangleMesh table_world, floor_world;
  std::vector<TriangleMesh> distractors_world;

  /// Meshes to render; without the object for a background scan. The items point into this scene.
  std::vector<RenderItem> Items(bool with_object = true) const;
  /// The object's keypoints in the world frame.
  std::vector<Keypoint> KeypointsWorld() const;
};

/// Places `object` on a new table. Deterministic in `rng`.
Scene MakeScene(ObjectModel object, const SceneConfig& config, Rng& rng);

}  // namespace keyshape::sim
