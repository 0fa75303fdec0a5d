#include "tools/plan/Scene.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include <sdf/sdf.hh>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Robot.hpp"
#include "datasets/Text.hpp"

namespace keyshape::plan {

namespace fs = std::filesystem;

namespace {

Eigen::Isometry3d ToEigen(const ignition::math::Pose3d& pose) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const auto& q = pose.Rot();
  T.linear() = Eigen::Quaterniond(q.W(), q.X(), q.Y(), q.Z()).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(pose.Pos().X(), pose.Pos().Y(), pose.Pos().Z());
  return T;
}

/// The name of the first element of `text`, after the XML declaration, comments and doctype; "" when none.
std::string RootElement(const std::string& text) {
  size_t at = 0;
  while ((at = text.find('<', at)) != std::string::npos) {
    if (text.compare(at, 4, "<!--") == 0) {
      at = text.find("-->", at);
      if (at == std::string::npos) return "";
      continue;
    }
    if (text.compare(at, 2, "<?") == 0 || text.compare(at, 2, "<!") == 0) {
      ++at;
      continue;
    }
    size_t end = at + 1;
    while (end < text.size() && (std::isalnum(static_cast<unsigned char>(text[end])) || text[end] == '_' ||
                                 text[end] == ':' || text[end] == '-')) {
      ++end;
    }
    return text.substr(at + 1, end - at - 1);
  }
  return "";
}

[[noreturn]] void FailWith(const fs::path& path, const sdf::Error& error) {
  std::string what = "SDFormat: " + error.Message();
  if (error.XmlPath()) what += " (at " + *error.XmlPath();
  if (error.LineNumber())
    what += std::string(error.XmlPath() ? ", " : " (at ") + "line " + std::to_string(*error.LineNumber());
  if (error.XmlPath() || error.LineNumber()) what += ")";
  throw InputError(path, what);
}

void Check(const fs::path& path, const sdf::Errors& errors) {
  if (!errors.empty()) FailWith(path, errors.front());
}

/// A mesh URI as a file: "file://" stripped, relative to the SDF file's folder.
fs::path MeshFile(const fs::path& path, const std::string& uri, const std::string& element) {
  std::string file = uri;
  if (file.starts_with("file://")) file = file.substr(7);
  if (file.empty() || file.find("://") != std::string::npos) {
    throw InputError(path, "mesh URI \"" + uri + "\" of " + element +
                               " is not a file (keyshape reads file paths, relative to the SDF file or absolute; "
                               "model:// and package:// need a resource path it does not have)");
  }
  const fs::path p(file);
  return p.is_absolute() ? p : path.parent_path() / p;
}

struct Reader {
  fs::path path;
  Scene scene;
  std::map<std::string, int> bare_frames;  // bare frame name -> how many models have one

  void AddFrame(const std::string& model, const std::string& name, const Eigen::Isometry3d& T_world_frame) {
    scene.frames[model.empty() ? name : model + "::" + name] = T_world_frame;
    if (!model.empty() && ++bare_frames[name] == 1) scene.frames[name] = T_world_frame;
    if (!model.empty() && bare_frames[name] > 1) scene.frames.erase(name);
  }

  void AddCollision(const sdf::Collision& collision, const std::string& name, const Eigen::Isometry3d& T_world_shape) {
    Shape shape;
    shape.name = name;
    shape.T_world_shape = T_world_shape;
    shape.support = collision.Name().starts_with("support");
    const sdf::Geometry& geometry = *collision.Geom();
    const auto positive = [&](double value, const char* what) {
      if (!(value > 0) || !std::isfinite(value)) {
        throw InputError(path,
                         std::string(what) + " of collision " + name + " must be positive, got " + FormatDouble(value));
      }
      return value;
    };
    switch (geometry.Type()) {
      case sdf::GeometryType::BOX: {
        const auto& size = geometry.BoxShape()->Size();
        shape.kind = Shape::Kind::kBox;
        shape.size = Eigen::Vector3d(positive(size.X(), "box size x"), positive(size.Y(), "box size y"),
                                     positive(size.Z(), "box size z"));
        break;
      }
      case sdf::GeometryType::SPHERE:
        shape.kind = Shape::Kind::kSphere;
        shape.radius_m = positive(geometry.SphereShape()->Radius(), "sphere radius");
        break;
      case sdf::GeometryType::CYLINDER:
        shape.kind = Shape::Kind::kCylinder;
        shape.radius_m = positive(geometry.CylinderShape()->Radius(), "cylinder radius");
        shape.length_m = positive(geometry.CylinderShape()->Length(), "cylinder length");
        break;
      case sdf::GeometryType::CAPSULE:
        shape.kind = Shape::Kind::kCapsule;
        shape.radius_m = positive(geometry.CapsuleShape()->Radius(), "capsule radius");
        shape.length_m = positive(geometry.CapsuleShape()->Length(), "capsule length");
        break;
      case sdf::GeometryType::MESH: {
        const sdf::Mesh& mesh = *geometry.MeshShape();
        const fs::path file = MeshFile(path, mesh.Uri(), "collision " + name);
        TriangleMesh triangles;
        try {
          triangles = ReadMesh(file);
        } catch (const InputError& error) {
          throw InputError(path, "the mesh of collision " + name + ": " + error.what());
        }
        const Eigen::Vector3f scale(mesh.Scale().X(), mesh.Scale().Y(), mesh.Scale().Z());
        if (!scale.allFinite() || (scale.array() <= 0).any())
          throw InputError(path, "mesh scale of collision " + name + " must be positive");
        for (auto& v : triangles.vertices) v = v.cwiseProduct(scale);
        shape.kind = Shape::Kind::kMesh;
        shape.mesh = std::make_shared<const TriangleMesh>(std::move(triangles));
        break;
      }
      default:
        throw InputError(path, "collision " + name +
                                   " has a geometry keyshape does not check (it reads box, sphere, "
                                   "cylinder, capsule and mesh)");
    }
    scene.shapes.push_back(std::move(shape));
  }

  void AddModel(const sdf::Model& model, const Eigen::Isometry3d& T_world_model, const std::string& prefix) {
    const std::string name = prefix + model.Name();
    for (uint64_t f = 0; f < model.FrameCount(); ++f) {
      const sdf::Frame& frame = *model.FrameByIndex(f);
      ignition::math::Pose3d pose;
      Check(path, frame.SemanticPose().Resolve(pose, "__model__"));
      AddFrame(name, frame.Name(), T_world_model * ToEigen(pose));
    }
    for (uint64_t l = 0; l < model.LinkCount(); ++l) {
      const sdf::Link& link = *model.LinkByIndex(l);
      for (uint64_t c = 0; c < link.CollisionCount(); ++c) {
        const sdf::Collision& collision = *link.CollisionByIndex(c);
        ignition::math::Pose3d pose;
        Check(path, collision.SemanticPose().Resolve(pose, "__model__"));
        AddCollision(collision, name + "::" + link.Name() + "::" + collision.Name(), T_world_model * ToEigen(pose));
      }
    }
    for (uint64_t m = 0; m < model.ModelCount(); ++m) {
      const sdf::Model& nested = *model.ModelByIndex(m);
      ignition::math::Pose3d pose;
      Check(path, nested.SemanticPose().Resolve(pose, "__model__"));
      AddModel(nested, T_world_model * ToEigen(pose), name + "::");
    }
  }
};

}  // namespace

const Eigen::Isometry3d& Scene::Frame(const std::string& name) const {
  const auto it = frames.find(name);
  if (it != frames.end()) return it->second;
  std::string known;
  for (const auto& [frame, pose] : frames) known += (known.empty() ? "" : ", ") + frame;
  throw InputError(file, "no frame \"" + name + "\" (the scene's frames: " + (known.empty() ? "none" : known) + ")");
}

Scene ParseScene(const std::string& sdf_text, const fs::path& path) {
  const std::string root_element = RootElement(sdf_text);
  if (root_element != "sdf") {
    throw InputError(path, root_element.empty()
                               ? std::string("not SDFormat: no XML element")
                               : "not SDFormat: its root element is <" + root_element + ">, not <sdf>");
  }
  // libsdformat prints its errors too (and, for a broken file, urdfdom's as it tries the file as URDF): keyshape
  // reports the first one itself, naming the file.
  sdf::Console::Instance()->SetQuiet(true);
  sdf::ParserConfig config;
  config.SetWarningsPolicy(sdf::EnforcementPolicy::ERR);
  config.SetUnrecognizedElementsPolicy(sdf::EnforcementPolicy::ERR);
  sdf::Root root;
  sdf::Errors errors;
  WithUrdfLogCaptured([&] { errors = root.LoadSdfString(sdf_text, config); });
  Check(path, errors);
  Reader reader{.path = path};
  reader.scene.file = path;
  if (const sdf::Model* model = root.Model()) reader.AddModel(*model, ToEigen(model->RawPose()), "");
  for (uint64_t w = 0; w < root.WorldCount(); ++w) {
    const sdf::World& world = *root.WorldByIndex(w);
    for (uint64_t f = 0; f < world.FrameCount(); ++f) {
      ignition::math::Pose3d pose;
      Check(path, world.FrameByIndex(f)->SemanticPose().Resolve(pose, "world"));
      reader.AddFrame("", world.FrameByIndex(f)->Name(), ToEigen(pose));
    }
    for (uint64_t m = 0; m < world.ModelCount(); ++m) {
      const sdf::Model& model = *world.ModelByIndex(m);
      ignition::math::Pose3d pose;
      Check(path, model.SemanticPose().Resolve(pose, "world"));
      reader.AddModel(model, ToEigen(pose), "");
    }
  }
  if (reader.scene.shapes.empty())
    throw InputError(path,
                     "no collision geometry: neither a <model> nor a <world> of models with <collision> elements");
  return reader.scene;
}

Scene ReadScene(const fs::path& path) { return ParseScene(ReadFileBytes(path), path); }

TriangleMesh ShapeMesh(const Shape& shape, int segments) {
  TriangleMesh mesh;
  const auto quad = [&](int a, int b, int c, int d) {
    mesh.triangles.emplace_back(a, b, c);
    mesh.triangles.emplace_back(a, c, d);
  };
  switch (shape.kind) {
    case Shape::Kind::kBox: {
      const Eigen::Vector3d h = shape.size / 2;
      for (int i = 0; i < 8; ++i) {
        mesh.vertices.emplace_back((i & 1 ? h.x() : -h.x()), (i & 2 ? h.y() : -h.y()), (i & 4 ? h.z() : -h.z()));
      }
      quad(0, 2, 3, 1), quad(4, 5, 7, 6), quad(0, 1, 5, 4), quad(2, 6, 7, 3), quad(0, 4, 6, 2), quad(1, 3, 7, 5);
      break;
    }
    case Shape::Kind::kMesh:
      mesh.vertices = shape.mesh->vertices, mesh.triangles = shape.mesh->triangles;
      break;
    default: {
      // A surface of revolution about z: rings of (radius, z) from the bottom pole to the top one.
      std::vector<std::pair<double, double>> rings;
      const double r = shape.radius_m, half = shape.length_m / 2;
      const int caps = shape.kind == Shape::Kind::kCylinder ? 0 : segments / 4;
      const double offset = shape.kind == Shape::Kind::kSphere ? 0 : half;
      if (shape.kind == Shape::Kind::kCylinder) {
        rings = {{0, -half}, {r, -half}, {r, half}, {0, half}};
      } else {
        for (int i = 0; i <= caps; ++i) {
          const double a = -std::numbers::pi / 2 + std::numbers::pi / 2 * i / caps;
          rings.emplace_back(r * std::cos(a), r * std::sin(a) - offset);
        }
        for (int i = 0; i <= caps; ++i) {
          const double a = std::numbers::pi / 2 * i / caps;
          rings.emplace_back(r * std::cos(a), r * std::sin(a) + offset);
        }
      }
      for (const auto& [radius, z] : rings) {
        for (int s = 0; s < segments; ++s) {
          const double a = 2 * std::numbers::pi * s / segments;
          mesh.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), z);
        }
      }
      for (size_t ring = 0; ring + 1 < rings.size(); ++ring) {
        for (int s = 0; s < segments; ++s) {
          const int a = static_cast<int>(ring) * segments, b = a + segments, next = (s + 1) % segments;
          quad(a + s, a + next, b + next, b + s);
        }
      }
    }
  }
  mesh.Transform(shape.T_world_shape.cast<float>());
  return mesh;
}

void TaskSceneConfig::Validate() const {
  const auto names = TaskNames();
  if (std::find(names.begin(), names.end(), task) == names.end()) {
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown task \"" + task + "\" (known: " + known + ")");
  }
  KS_THROW_UNLESS(container_radius_m > 0.02 && container_radius_m < 0.3 && container_height_m > 0 &&
                      container_height_m < 0.3 && shelf_slot_width_m > 0.03 &&
                      shelf_slot_width_m <= kShelfMaxSlotWidthM,
                  container_radius_m, container_height_m, shelf_slot_width_m);
  KS_THROW_UNLESS(container_xy.allFinite() && rack_xy.allFinite() && shelf_xy.allFinite(), "finite positions");
}

std::vector<std::string> TaskNames() { return {"mug_in_container", "mug_on_rack", "shoe_on_shelf"}; }

namespace {

/// SDFormat's <pose>: x y z roll pitch yaw (R = Rz(yaw) Ry(pitch) Rx(roll)).
std::string PoseText(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d ypr = T.linear().eulerAngles(2, 1, 0);
  char text[160];
  std::snprintf(text, sizeof(text), "%.9f %.9f %.9f %.12f %.12f %.12f", T.translation().x(), T.translation().y(),
                T.translation().z(), ypr[2], ypr[1], ypr[0]);
  return text;
}

Eigen::Isometry3d At(double x, double y, double z, double yaw = 0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

struct SdfWriter {
  std::ostringstream out;
  void Box(const std::string& name, const Eigen::Isometry3d& T, double x, double y, double z) {
    out << "        <collision name=\"" << name << "\"><pose>" << PoseText(T) << "</pose><geometry><box><size>" << x
        << " " << y << " " << z << "</size></box></geometry></collision>\n";
  }
  void Cylinder(const std::string& name, const Eigen::Isometry3d& T, double radius, double length) {
    out << "        <collision name=\"" << name << "\"><pose>" << PoseText(T) << "</pose><geometry><cylinder><radius>"
        << radius << "</radius><length>" << length << "</length></cylinder></geometry></collision>\n";
  }
  void BeginModel(const std::string& name, const Eigen::Isometry3d& T, const std::string& comment) {
    out << "    <!-- " << comment << " -->\n    <model name=\"" << name
        << "\">\n      <static>true</static>\n      <pose>" << PoseText(T) << "</pose>\n";
  }
  void Frame(const std::string& name, const Eigen::Isometry3d& T) {
    out << "      <frame name=\"" << name << "\"><pose>" << PoseText(T) << "</pose></frame>\n";
  }
  void BeginLink(const std::string& name) { out << "      <link name=\"" << name << "\">\n"; }
  void EndLink() { out << "      </link>\n"; }
  void EndModel() { out << "    </model>\n"; }
};

constexpr double kTableLength = 1.2, kTableWidth = 0.8, kTableThickness = 0.05;

}  // namespace

std::string TaskSceneSdf(const TaskSceneConfig& c) {
  c.Validate();
  SdfWriter w;
  w.out << "<?xml version=\"1.0\"?>\n<!-- keyshape plan: the " << c.task
        << " task scene (docs/planning.md). Collisions named support* are surfaces objects are set down on. -->\n"
        << "<sdf version=\"1.7\">\n  <world name=\"" << c.task << "\">\n";
  w.BeginModel("table", At(0, 0, -kTableThickness / 2), "the simulator's table: top at z = 0, centred at the origin");
  w.BeginLink("top");
  w.Box("support_top", Eigen::Isometry3d::Identity(), kTableLength, kTableWidth, kTableThickness);
  w.EndLink();
  w.EndModel();
  if (c.task == "mug_in_container") {
    // A floor and a ring of 32 wall staves whose inner faces lie radius_m from the axis: kPAM-SC's tight container, a
    // holder (a round hole in a block): its 40 mm walls are thicker than any handle reaches past them, so no handle
    // hooks over the rim.
    constexpr int kStaves = 32;
    constexpr double kWall = 0.04, kFloor = 0.006;
    const double r = c.container_radius_m, h = c.container_height_m;
    w.BeginModel("container", At(c.container_xy.x(), c.container_xy.y(), 0),
                 "a cylindrical mug container: inner radius " + FormatDouble(r) + " m, walls " + FormatDouble(h) +
                     " m above its floor");
    w.Frame("place", At(0, 0, kFloor));
    w.BeginLink("body");
    w.Cylinder("support_floor", At(0, 0, kFloor / 2), r + kWall, kFloor);
    const double chord = 2 * (r + kWall) * std::tan(std::numbers::pi / kStaves);
    for (int i = 0; i < kStaves; ++i) {
      const double a = 2 * std::numbers::pi * i / kStaves;
      w.Box("wall_" + std::to_string(i),
            At((r + kWall / 2) * std::cos(a), (r + kWall / 2) * std::sin(a), kFloor + h / 2, a), kWall, chord, h);
    }
    w.EndLink();
    w.EndModel();
  } else if (c.task == "mug_on_rack") {
    // A post with one peg pointing at the robot (-x), 10 degrees up; the mug hangs by its handle 70 mm along it.
    constexpr double kPost = 0.015, kHeight = 0.42, kPegHeight = 0.30, kPegRadius = 0.006, kPegLength = 0.11;
    const double tilt = 10 * std::numbers::pi / 180;
    const Eigen::Vector3d along(-std::cos(tilt), 0, std::sin(tilt)), up(std::sin(tilt), 0, std::cos(tilt));
    Eigen::Isometry3d T_peg = Eigen::Isometry3d::Identity();  // x out along the peg, z up (off vertical by the tilt)
    T_peg.linear().col(0) = along, T_peg.linear().col(2) = up, T_peg.linear().col(1) = up.cross(along);
    const Eigen::Vector3d root(-kPost, 0, kPegHeight);
    w.BeginModel("rack", At(c.rack_xy.x(), c.rack_xy.y(), 0), "a mug rack: a post and one peg");
    T_peg.translation() = root + 0.07 * along;
    w.Frame("peg", T_peg);
    w.BeginLink("body");
    w.Box("support_base", At(0, 0, 0.005), 0.18, 0.18, 0.01);
    w.Cylinder("post", At(0, 0, 0.01 + kHeight / 2), kPost, kHeight);
    Eigen::Isometry3d T_cylinder = Eigen::Isometry3d::Identity();  // the cylinder's z along the peg
    T_cylinder.linear().col(2) = along, T_cylinder.linear().col(0) = up, T_cylinder.linear().col(1) = along.cross(up);
    T_cylinder.translation() = root + (kPegLength / 2) * along;
    w.Cylinder("peg", T_cylinder, kPegRadius, kPegLength);
    w.EndLink();
    w.EndModel();
  } else {
    // A board on two side panels; on it a slot between two walls with a stop at the back (+x); the toe points to the
    // open front (-x, towards the robot).
    constexpr double kBoardHeight = 0.12, kBoard = 0.02, kLength = 0.40, kDepth = 0.18, kWallHeight = 0.05;
    static_assert(kShelfMaxSlotWidthM + 0.02 <= kDepth);
    const double half = c.shelf_slot_width_m / 2;
    w.BeginModel("shelf", At(c.shelf_xy.x(), c.shelf_xy.y(), 0),
                 "a shoe shelf with a slot " + FormatDouble(c.shelf_slot_width_m) + " m wide");
    Eigen::Isometry3d T_slot = At(-0.01, 0, kBoardHeight, std::numbers::pi);  // x to the front, at the stop's face
    w.Frame("slot", T_slot);
    w.BeginLink("body");
    w.Box("support_board", At(-kLength / 2, 0, kBoardHeight - kBoard / 2), kLength, kDepth, kBoard);
    for (const double side : {-1.0, 1.0}) {
      w.Box(side < 0 ? "panel_right" : "panel_left",
            At(-kLength / 2, side * (kDepth / 2 - 0.01), (kBoardHeight - kBoard) / 2), kLength, 0.02,
            kBoardHeight - kBoard);
      w.Box(side < 0 ? "slot_right" : "slot_left",
            At(-kLength / 2, side * (half + 0.005), kBoardHeight + kWallHeight / 2), kLength, 0.01, kWallHeight);
    }
    w.Box("stop", At(0.005, 0, kBoardHeight + kWallHeight / 2), 0.01, 2 * half + 0.02, kWallHeight);
    w.EndLink();
    w.EndModel();
  }
  w.out << "  </world>\n</sdf>\n";
  return w.out.str();
}

}  // namespace keyshape::plan
