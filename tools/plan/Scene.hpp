#pragma once
/// A planner's world as SDFormat describes it: every collision shape of every model, placed in the world frame, and
/// the named frames a task refers to. Read with libsdformat (the parser Drake's SDFormat support is built on), so a
/// scene a user writes for keyshape also loads in Drake or Gazebo. The task scenes keyshape ships are generated here
/// too (TaskSceneSdf), and written out by `keyshape plan --write-scene` for users to copy and edit.

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Mesh.hpp"

namespace keyshape::plan {

/// One collision shape. Boxes are centred on their frame; cylinders and capsules run along its z axis, centred.
struct Shape {
  enum class Kind { kBox, kSphere, kCylinder, kCapsule, kMesh };
  Kind kind = Kind::kBox;
  std::string name;  ///< "model::link::collision"
  Eigen::Isometry3d T_world_shape = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< box: edge lengths
  double radius_m = 0, length_m = 0;               ///< sphere, cylinder, capsule (length without the caps)
  std::shared_ptr<const TriangleMesh> mesh;        ///< mesh: vertices in the shape's frame, scaled
  /// A surface objects are set down on (a collision whose name starts with "support"): the held object may rest on it
  /// and is lowered until it does, so its contact with a support is not a collision; the arm and gripper still
  /// collide with it.
  bool support = false;
};

struct Scene {
  std::filesystem::path file;
  std::vector<Shape> shapes;
  /// T_world_frame of every <frame>, by "model::frame" (and by its bare name when no other model has one so named).
  std::map<std::string, Eigen::Isometry3d> frames;
  /// The frame called `name`; InputError naming the file and listing its frames when there is none.
  const Eigen::Isometry3d& Frame(const std::string& name) const;
};

/// Reads the SDFormat file at `path`: a <world> of models, or one <model> (nested models are read too). Collision
/// geometry: box, sphere, cylinder, capsule and mesh (OBJ, PLY, STL; a file URI, relative to the SDF file or
/// absolute). Throws InputError naming the file: one that is not SDFormat, libsdformat's first error or warning (it
/// names the element and the line), a geometry keyshape cannot check (plane, heightmap, ...), a mesh URI that is not a
/// file, or a mesh that cannot be read.
Scene ReadScene(const std::filesystem::path& path);
/// The same from SDFormat text; relative mesh URIs are resolved against `path`'s folder, which errors name.
Scene ParseScene(const std::string& sdf, const std::filesystem::path& path);

/// Triangles of `shape` in the world frame (cylinders and capsules with `segments` sides): for pictures.
TriangleMesh ShapeMesh(const Shape& shape, int segments = 24);

/// The task scenes keyshape ships, all on the simulator's table (top at z = 0, 1.2 x 0.8 m, centred at the origin;
/// the IIWA's base at (-0.55, 0, 0) by default). Dimensions in docs/planning.md.
struct TaskSceneConfig {
  std::string task = "mug_in_container";  ///< mug_in_container, mug_on_rack, shoe_on_shelf
  /// mug_in_container: the container's inner radius and wall height (the kPAM-SC holder), and where it stands.
  double container_radius_m = 0.08, container_height_m = 0.06;
  Eigen::Vector2d container_xy{0.05, 0.32};
  Eigen::Vector2d rack_xy{0.05, -0.34};  ///< mug_on_rack: the rack's post
  /// shoe_on_shelf: the slot's back. The shelf is 180 mm across (y 0.22-0.40 m, to the table's edge): clear of a shoe
  /// lying anywhere the simulator puts it (its centre within 40 mm of the origin, its heel or toe 0.17 m away at most).
  Eigen::Vector2d shelf_xy{0.12, 0.31};
  double shelf_slot_width_m = 0.13;      ///< between the slot's side walls
  void Validate() const;
};

/// The widest slot the shelf holds: its board is 180 mm across, the slot's walls 10 mm thick.
inline constexpr double kShelfMaxSlotWidthM = 0.16;

/// The names of the built-in tasks.
std::vector<std::string> TaskNames();

/// SDFormat 1.7 text of the built-in scene of `config.task`: the table, and the container, rack or shelf with the
/// frame its task places at (container::place, rack::peg, shelf::slot).
std::string TaskSceneSdf(const TaskSceneConfig& config);

}  // namespace keyshape::plan
