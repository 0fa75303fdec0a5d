#include "datasets/KeypointFile.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <iterator>
#include <optional>
#include <set>
#include <stdexcept>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "datasets/Error.hpp"
#include "datasets/Yaml.hpp"

namespace keyshape {
namespace {

/// A keypoint file's content before validation, whatever its syntax.
struct RawKeypoints {
  std::string frame;  ///< "" when missing
  std::vector<std::pair<std::string, std::vector<double>>> points;
  std::optional<std::vector<double>> T_world_object;  ///< row-major, flattened
  std::optional<double> scale;
  std::optional<std::string> up;
};

std::vector<double> JsonNumbers(const nlohmann::ordered_json& value, const std::string& what) {
  std::vector<double> numbers;
  if (!value.is_array()) throw std::runtime_error(what + " is not a list of numbers");
  for (const auto& item : value) {
    if (item.is_array()) {
      const auto row = JsonNumbers(item, what);
      numbers.insert(numbers.end(), row.begin(), row.end());
    } else if (item.is_number()) {
      numbers.push_back(item.get<double>());
    } else {
      throw std::runtime_error(what + " holds a non-number");
    }
  }
  return numbers;
}

RawKeypoints ParseJson(std::istream& in) {
  const auto json = nlohmann::ordered_json::parse(in);
  if (!json.is_object()) throw std::runtime_error("the top level is not an object");
  RawKeypoints raw;
  if (json.contains("frame") && json["frame"].is_string()) raw.frame = json["frame"].get<std::string>();
  if (json.contains("T_world_object")) raw.T_world_object = JsonNumbers(json["T_world_object"], "T_world_object");
  if (json.contains("scale")) {
    if (!json["scale"].is_number()) throw std::runtime_error("scale is not a number");
    raw.scale = json["scale"].get<double>();
  }
  if (json.contains("up")) {
    if (!json["up"].is_string()) throw std::runtime_error("up is not a string");
    raw.up = json["up"].get<std::string>();
  }
  if (!json.contains("keypoints")) throw std::runtime_error("no \"keypoints\"");
  const auto& keypoints = json["keypoints"];
  if (keypoints.is_object()) {
    for (const auto& [name, value] : keypoints.items()) raw.points.emplace_back(name, JsonNumbers(value, "keypoint " + name));
  } else if (keypoints.is_array()) {
    for (const auto& entry : keypoints) {
      if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string()) {
        throw std::runtime_error("a keypoint entry has no \"name\"");
      }
      const std::string name = entry["name"].get<std::string>();
      const char* key = entry.contains("world") ? "world" : entry.contains("object") ? "object" : "position";
      if (!entry.contains(key)) throw std::runtime_error("keypoint " + name + " has no position (\"world\")");
      raw.points.emplace_back(name, JsonNumbers(entry[key], "keypoint " + name));
    }
  } else {
    throw std::runtime_error("\"keypoints\" is neither a list nor a map");
  }
  return raw;
}

std::vector<double> YamlNumbers(const cv::FileNode& node, const std::string& what) {
  std::vector<double> numbers;
  if (!node.isSeq()) throw std::runtime_error(what + " is not a list of numbers");
  for (const auto& item : node) {
    if (item.isSeq()) {
      const auto row = YamlNumbers(item, what);
      numbers.insert(numbers.end(), row.begin(), row.end());
    } else if (item.isReal() || item.isInt()) {
      numbers.push_back(static_cast<double>(item));
    } else {
      throw std::runtime_error(what + " holds a non-number");
    }
  }
  return numbers;
}

RawKeypoints ParseYaml(const std::filesystem::path& path) {
  const cv::FileStorage storage = ReadYaml(path);
  RawKeypoints raw;
  if (storage["frame"].isString()) raw.frame = static_cast<std::string>(storage["frame"]);
  if (!storage["T_world_object"].empty()) raw.T_world_object = YamlNumbers(storage["T_world_object"], "T_world_object");
  if (!storage["scale"].empty()) {
    if (!storage["scale"].isReal() && !storage["scale"].isInt()) throw std::runtime_error("scale is not a number");
    raw.scale = static_cast<double>(storage["scale"]);
  }
  if (!storage["up"].empty()) {
    if (!storage["up"].isString()) throw std::runtime_error("up is not a string");
    raw.up = static_cast<std::string>(storage["up"]);
  }
  const cv::FileNode keypoints = storage["keypoints"];
  if (keypoints.empty()) throw std::runtime_error("no \"keypoints\"");
  if (keypoints.isMap()) {
    for (const auto& item : keypoints) raw.points.emplace_back(item.name(), YamlNumbers(item, "keypoint " + item.name()));
  } else if (keypoints.isSeq()) {
    for (const auto& entry : keypoints) {
      if (!entry.isMap() || !entry["name"].isString()) throw std::runtime_error("a keypoint entry has no \"name\"");
      const std::string name = static_cast<std::string>(entry["name"]);
      const char* key = !entry["world"].empty() ? "world" : !entry["object"].empty() ? "object" : "position";
      if (entry[key].empty()) throw std::runtime_error("keypoint " + name + " has no position (\"world\")");
      raw.points.emplace_back(name, YamlNumbers(entry[key], "keypoint " + name));
    }
  } else {
    throw std::runtime_error("\"keypoints\" is neither a list nor a map");
  }
  return raw;
}

/// The rigid transform in `numbers` (4x4 row-major), or why it is not one.
Eigen::Isometry3d RigidTransform(const std::vector<double>& numbers) {
  if (numbers.size() != 16) throw std::runtime_error("T_world_object has " + std::to_string(numbers.size()) + " numbers, not 16");
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r) for (int c = 0; c < 4; ++c) M(r, c) = numbers[4 * r + c];
  if (!M.allFinite()) throw std::runtime_error("T_world_object has a non-finite value");
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const bool rigid = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-3 && R.determinant() > 0 &&
                     M.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1));
  if (!rigid) throw std::runtime_error("T_world_object is not a rigid transform (rotation, translation, last row 0 0 0 1)");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

KeypointAnnotation Validate(const RawKeypoints& raw) {
  if (raw.frame.empty()) throw std::runtime_error("no \"frame\" (world or object)");
  if (raw.frame != "world" && raw.frame != "object") throw std::runtime_error("unknown frame \"" + raw.frame + "\" (world or object)");
  KeypointAnnotation out;
  out.frame = raw.frame;
  if (raw.scale && !(std::isfinite(*raw.scale) && *raw.scale > 0)) throw std::runtime_error("scale must be positive");
  if (raw.up && !IsAxisName(*raw.up)) throw std::runtime_error("up must be x, y, z, -x, -y or -z");
  if ((raw.scale || raw.up) && raw.frame != "object") throw std::runtime_error("scale and up belong to frame object");
  out.scale = raw.scale, out.up_axis = raw.up;
  if (raw.T_world_object) out.T_world_object = RigidTransform(*raw.T_world_object);
  if (raw.points.empty()) throw std::runtime_error("no keypoints");
  std::set<std::string> names;
  for (const auto& [name, xyz] : raw.points) {
    if (name.empty()) throw std::runtime_error("a keypoint has an empty name");
    if (!names.insert(name).second) throw std::runtime_error("duplicate keypoint " + name);
    if (xyz.size() != 3) throw std::runtime_error("keypoint " + name + " has " + std::to_string(xyz.size()) + " coordinates, not 3");
    const Eigen::Vector3d p(xyz[0], xyz[1], xyz[2]);
    if (!p.allFinite()) throw std::runtime_error("keypoint " + name + " has a non-finite coordinate");
    out.points.emplace_back(name, p);
  }
  return out;
}

}  // namespace

std::filesystem::path MeshKeypointFile(const std::filesystem::path& mesh) {
  return mesh.parent_path() / (mesh.stem().string() + ".keypoints.yaml");
}

bool IsAxisName(const std::string& axis) {
  const bool negative = axis.size() == 2 && axis[0] == '-';
  return axis.size() == (negative ? 2u : 1u) && axis.back() >= 'x' && axis.back() <= 'z';
}

Eigen::Vector3d AxisDirection(const std::string& axis) {
  if (!IsAxisName(axis)) throw std::invalid_argument("axis must be x, y, z, -x, -y or -z: " + axis);
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  v[axis.back() - 'x'] = axis[0] == '-' ? -1 : 1;
  return v;
}

std::vector<std::string> KeypointAnnotation::Names() const {
  std::vector<std::string> names;
  for (const auto& [name, p] : points) names.push_back(name);
  return names;
}

KeypointAnnotation ReadKeypointAnnotation(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  std::ifstream in(path);
  if (!in) throw InputError(path, "cannot open the keypoint file");
  try {
    if (extension == ".json") return Validate(ParseJson(in));
    if (extension == ".yaml" || extension == ".yml") return Validate(ParseYaml(path));
  } catch (const nlohmann::json::exception& error) {
    throw InputError(path, std::string("not valid JSON: ") + error.what());
  } catch (const cv::Exception& error) {
    throw InputError(path, "not valid YAML: " + error.msg);
  } catch (const InputError&) {
    throw;
  } catch (const std::runtime_error& error) {
    throw InputError(path, error.what());
  }
  throw InputError(path, "unknown keypoint file type " + extension + " (.json, .yaml or .yml)");
}

}  // namespace keyshape
