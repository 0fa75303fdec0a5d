// The planner bundle: the completed object in the formats a planner loads (OBJ, PCD, PLY, YAML, SDFormat, OctoMap).
#include "infer/Bundle.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "voxelize/Partial.hpp"

namespace keyshape::infer {
namespace fs = std::filesystem;

namespace {

std::string Number(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6f", x);
  return text;
}

/// PCD v0.7, ASCII: x y z of each point.
std::string EncodePcd(const std::vector<Eigen::Vector3f>& points) {
  std::ostringstream s;
  s << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
    << "WIDTH " << points.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << points.size() << "\nDATA ascii\n";
  for (const auto& p : points) s << Number(p.x()) << " " << Number(p.y()) << " " << Number(p.z()) << "\n";
  return s.str();
}

/// SDFormat 1.7 model: one link whose visual and collision geometry is the mesh (a URI relative to the .sdf, as
/// Drake's parser resolves it), with a nominal mass and the inertia of the mesh's bounding box.
std::string EncodeSdf(const std::string& name, const TriangleMesh& mesh_world, const std::string& collision_uri,
                      double mass_kg) {
  const Eigen::AlignedBox3f box = mesh_world.Bounds();
  Eigen::Vector3d size = Eigen::Vector3d::Constant(0.01), centre = Eigen::Vector3d::Zero();
  if (!box.isEmpty()) size = box.sizes().cast<double>(), centre = box.center().cast<double>();
  const double ixx = mass_kg / 12 * (size.y() * size.y() + size.z() * size.z());
  const double iyy = mass_kg / 12 * (size.x() * size.x() + size.z() * size.z());
  const double izz = mass_kg / 12 * (size.x() * size.x() + size.y() * size.y());
  std::ostringstream s;
  s << "<?xml version=\"1.0\"?>\n"
       "<!-- keyshape infer: the completed object in the world frame (the mesh's vertices are world coordinates, so "
       "the model's pose is the identity). Mass nominal, inertia of the mesh's bounding box. -->\n"
       "<sdf version=\"1.7\">\n"
       "  <model name=\"" << name << "\">\n"
       "    <link name=\"" << name << "_body\">\n"
       "      <inertial>\n"
       "        <pose>" << Number(centre.x()) << " " << Number(centre.y()) << " " << Number(centre.z()) << " 0 0 0</pose>\n"
       "        <mass>" << Number(mass_kg) << "</mass>\n"
       "        <inertia><ixx>" << Number(ixx) << "</ixx><ixy>0</ixy><ixz>0</ixz><iyy>" << Number(iyy)
    << "</iyy><iyz>0</iyz><izz>" << Number(izz) << "</izz></inertia>\n"
       "      </inertial>\n"
       "      <visual name=\"visual\">\n"
       "        <geometry><mesh><uri>object.obj</uri></mesh></geometry>\n"
       "      </visual>\n"
       "      <collision name=\"collision\">\n"
       "        <geometry><mesh><uri>" << collision_uri << "</uri></mesh></geometry>\n"
       "      </collision>\n"
       "    </link>\n"
       "  </model>\n"
       "</sdf>\n";
  return s.str();
}

nlohmann::json PoseJson(const Eigen::Isometry3d& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
  return rows;
}

/// result.json, read and checked field by field: every problem is an InputError naming the file.
class ResultReader {
 public:
  explicit ResultReader(const fs::path& path) : path_(path) {
    std::error_code error;
    if (!fs::is_regular_file(path, error)) Fail("missing: not a keyshape bundle (keyshape infer writes one)");
    json_ = nlohmann::json::parse(ReadFileBytes(path), nullptr, false);
    if (json_.is_discarded()) Fail("not valid JSON (truncated or damaged)");
    if (!json_.is_object() || json_.value("format", nlohmann::json()) != "keyshape-bundle") {
      Fail("not a keyshape-bundle result");
    }
    const nlohmann::json& version = At(json_, "version");
    if (!version.is_number_integer() || version.get<int64_t>() != 1) {
      Fail("bundle version " + version.dump() + ", this keyshape reads version 1: rerun keyshape infer");
    }
  }

  const nlohmann::json& json() const { return json_; }

  [[noreturn]] void Fail(const std::string& what) const { throw InputError(path_, std::nullopt, what); }

  const nlohmann::json& At(const nlohmann::json& object, const std::string& key) const {
    if (!object.is_object() || !object.contains(key)) Fail("no \"" + key + "\"");
    return object[key];
  }

  double Number(const nlohmann::json& object, const std::string& key) const {
    const nlohmann::json& value = At(object, key);
    if (!value.is_number() || !std::isfinite(value.get<double>())) Fail("\"" + key + "\" is not a finite number");
    return value.get<double>();
  }

  int64_t Count(const nlohmann::json& object, const std::string& key) const {
    const nlohmann::json& value = At(object, key);
    if (!value.is_number_unsigned()) Fail("\"" + key + "\" is not a count");
    return value.get<int64_t>();
  }

  std::string Text(const nlohmann::json& object, const std::string& key) const {
    const nlohmann::json& value = At(object, key);
    if (!value.is_string()) Fail("\"" + key + "\" is not a string");
    return value.get<std::string>();
  }

  Eigen::Vector3d Vector(const nlohmann::json& value, const std::string& what) const {
    if (!value.is_array() || value.size() != 3) Fail(what + " is not three numbers");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
      if (!value[i].is_number() || !std::isfinite(value[i].get<double>())) Fail(what + " is not three finite numbers");
      v[i] = value[i].get<double>();
    }
    return v;
  }

  /// A 4 x 4 rigid transform, rows first.
  Eigen::Isometry3d Pose(const std::string& key) const {
    const nlohmann::json& rows = At(json_, key);
    if (!rows.is_array() || rows.size() != 4) Fail("\"" + key + "\" is not a 4 x 4 matrix");
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      if (!rows[r].is_array() || rows[r].size() != 4) Fail("\"" + key + "\" is not a 4 x 4 matrix");
      for (int c = 0; c < 4; ++c) {
        if (!rows[r][c].is_number() || !std::isfinite(rows[r][c].get<double>())) Fail("\"" + key + "\" is not finite");
        m(r, c) = rows[r][c].get<double>();
      }
    }
    const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
    if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-4) || R.determinant() < 0 ||
        !m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))) {
      Fail("\"" + key + "\" is not a rigid transform");
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.matrix() = m;
    return T;
  }

 private:
  fs::path path_;
  nlohmann::json json_;
};

std::vector<Keypoint> ReadKeypoints(const ResultReader& result) {
  const nlohmann::json& list = result.At(result.json(), "keypoints");
  if (!list.is_array()) result.Fail("\"keypoints\" is not a list");
  std::vector<Keypoint> keypoints;
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string what = "keypoint " + std::to_string(i);
    Keypoint k;
    k.name = result.Text(list[i], "name");
    k.world = result.Vector(result.At(list[i], "world"), what + "'s \"world\"");
    k.grid = result.Vector(result.At(list[i], "grid"), what + "'s \"grid\"");
    k.valid_probability = result.Number(list[i], "valid_probability");
    keypoints.push_back(std::move(k));
  }
  return keypoints;
}

}  // namespace

void WriteBundle(const fs::path& out, const Perception& p, const ModelInfo& model, const std::string& source) {
  fs::create_directories(out);
  WriteMesh(out / "object.obj", p.mesh_world);
  TriangleMesh points;
  points.vertices = p.occupied_world;
  WriteMesh(out / "object_points.ply", points);
  WriteFileAtomic(out / "object_points.pcd", EncodePcd(p.occupied_world));
  TriangleMesh observed;  // the voxels the frame saw occupied: the input (the model's grid), for comparison
  const Eigen::Isometry3f T = p.T_world_grid.cast<float>();
  const int R = model.resolution;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < R; ++j)
      for (int k = 0; k < R; ++k) {
        if (p.partial[(static_cast<size_t>(i) * R + j) * R + k] != 2) continue;
        observed.vertices.push_back(T * ((Eigen::Vector3f(i, j, k) + Eigen::Vector3f::Constant(0.5f)) *
                                         static_cast<float>(model.Voxel())));
      }
  WriteMesh(out / "observed_points.ply", observed);
  std::ostringstream yaml;
  yaml << "# keyshape infer: semantic keypoints, world frame, metres\n";
  for (const auto& k : p.keypoints) {
    yaml << k.name << ": [" << Number(k.world.x()) << ", " << Number(k.world.y()) << ", " << Number(k.world.z()) << "]\n";
  }
  WriteFileAtomic(out / "keypoints.yaml", yaml.str());
  const std::string name = model.category.empty() ? "object" : model.category;
  // The collision geometry: the surface moved out by the model's collision margin, where it has one.
  const bool inflated = !p.collision_mesh_world.triangles.empty();
  const std::string collision = inflated ? "object_collision.obj" : "object.obj";
  if (inflated) WriteMesh(out / collision, p.collision_mesh_world);
  WriteFileAtomic(out / "object.sdf", EncodeSdf(name, p.mesh_world, collision, 0.3));
  std::vector<uint8_t> occupied(p.probabilities.size());
  for (size_t i = 0; i < occupied.size(); ++i) occupied[i] = p.probabilities[i] > p.threshold;
  voxelize::WriteOctomap(out / "occupancy.bt", occupied, {p.resolution, model.extent_m, model.front_margin}, false);
  nlohmann::json keypoints = nlohmann::json::array();
  for (const auto& k : p.keypoints) {
    keypoints.push_back({{"name", k.name},
                         {"world", {k.world.x(), k.world.y(), k.world.z()}},
                         {"grid", {k.grid.x(), k.grid.y(), k.grid.z()}},
                         {"valid_probability", k.valid_probability}});
  }
  const nlohmann::json result = {
      {"format", "keyshape-bundle"},
      {"version", 1},
      {"source", source},
      {"category", model.category},
      {"files",
       {{"mesh", "object.obj"}, {"collision_mesh", collision},
        {"points", {"object_points.pcd", "object_points.ply"}}, {"observed", "observed_points.ply"},
        {"keypoints", "keypoints.yaml"},
        {"sdf", "object.sdf"}, {"occupancy", "occupancy.bt (grid frame: T_world_grid)"}}},
      {"T_world_camera", PoseJson(p.T_world_camera)},
      {"T_camera_grid", PoseJson(p.T_camera_grid)},
      {"T_world_grid", PoseJson(p.T_world_grid)},
      {"grid", {{"resolution", p.resolution}, {"voxel_m", p.voxel_m}, {"extent_m", model.extent_m}}},
      {"visible_px", p.visible_px},
      {"threshold", p.threshold},
      {"collision", {{"threshold", p.collision_threshold}, {"margin_m", model.collision_margin_m}}},
      {"occupied_voxels", p.occupied_world.size()},
      {"mesh", {{"vertices", p.mesh_world.vertices.size()}, {"triangles", p.mesh_world.triangles.size()}}},
      {"keypoints", keypoints},
      {"timings_ms",
       {{"segment", p.timings.segment_ms}, {"grid", p.timings.grid_ms}, {"network", p.timings.network_ms},
        {"mesh", p.timings.mesh_ms}, {"total", p.timings.total_ms}}},
      {"model", nlohmann::json::parse(model.metadata, nullptr, false)}};
  WriteFileAtomic(out / "result.json", result.dump(2) + "\n");
}

const Keypoint& Bundle::keypoint(const std::string& name) const {
  for (const Keypoint& k : keypoints) {
    if (k.name == name) return k;
  }
  throw std::out_of_range("the bundle in " + folder.string() + " has no keypoint \"" + name + "\"");
}

Bundle ReadBundle(const fs::path& folder) {
  const ResultReader result(folder / "result.json");
  const nlohmann::json& json = result.json();
  Bundle b;
  b.folder = folder;
  b.category = result.Text(json, "category");
  b.source = result.Text(json, "source");
  b.T_world_camera = result.Pose("T_world_camera");
  b.T_camera_grid = result.Pose("T_camera_grid");
  b.T_world_grid = result.Pose("T_world_grid");
  const nlohmann::json& grid = result.At(json, "grid");
  b.resolution = static_cast<int>(result.Count(grid, "resolution"));
  b.voxel_m = result.Number(grid, "voxel_m");
  b.extent_m = result.Number(grid, "extent_m");
  if (b.resolution < 1 || b.resolution > kMaxModelResolution || !(b.voxel_m > 0) ||
      std::abs(b.voxel_m * b.resolution - b.extent_m) > 1e-6 * b.extent_m) {
    result.Fail("\"grid\" is not a grid of at most " + std::to_string(kMaxModelResolution) + " voxels a side");
  }
  if (!b.T_world_grid.isApprox(b.T_world_camera * b.T_camera_grid, 1e-6)) {
    result.Fail("T_world_grid is not T_world_camera * T_camera_grid");
  }
  b.keypoints = ReadKeypoints(result);
  b.model_metadata = result.At(json, "model").dump();
  for (const char* file : {"object.obj", "object_points.ply"}) {
    std::error_code error;
    if (!fs::is_regular_file(folder / file, error)) {
      throw InputError(folder / file, std::nullopt, "missing: the bundle is incomplete");
    }
  }
  const int64_t triangles = result.Count(result.At(json, "mesh"), "triangles");
  if (triangles > 0) b.mesh_world = ReadMesh(folder / "object.obj");
  if (static_cast<int64_t>(b.mesh_world.triangles.size()) != triangles) {
    throw InputError(folder / "object.obj", std::nullopt, "holds " + std::to_string(b.mesh_world.triangles.size()) +
                     " triangles, result.json says " + std::to_string(triangles) + ": the bundle is damaged");
  }
  const int64_t voxels = result.Count(json, "occupied_voxels");
  if (voxels > 0) b.points_world = ReadPlyPoints(folder / "object_points.ply");
  if (static_cast<int64_t>(b.points_world.size()) != voxels) {
    throw InputError(folder / "object_points.ply", std::nullopt, "holds " + std::to_string(b.points_world.size()) +
                     " points, result.json says " + std::to_string(voxels) + ": the bundle is damaged");
  }
  for (const Eigen::Vector3f& p : b.points_world) {
    if (!p.allFinite()) throw InputError(folder / "object_points.ply", std::nullopt, "a point is not finite");
  }
  return b;
}

}  // namespace keyshape::infer
