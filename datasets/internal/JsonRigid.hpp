#pragma once
/// Rigid motions in keyshape's JSON files (scan.json robot.T_world_base, hand_eye.json T_flange_camera): a 4x4 matrix
/// as 4 rows of 4 numbers (16 numbers in one list are read too).

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "datasets/Error.hpp"
#include "datasets/Pose.hpp"

namespace keyshape::internal {

inline nlohmann::json RigidJson(const Eigen::Isometry3d& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
  return rows;
}

/// Throws InputError naming `path` and `field` when `value` is not a rigid motion.
inline Eigen::Isometry3d ParseRigid(const nlohmann::json& value, const std::string& field,
                                    const std::filesystem::path& path) {
  std::vector<double> numbers;
  const auto add = [&](const nlohmann::json& number) {
    if (!number.is_number()) throw InputError(path, "field '" + field + "' holds a non-number: " + number.dump());
    numbers.push_back(number.get<double>());
  };
  if (!value.is_array()) throw InputError(path, "field '" + field + "' must be a 4x4 matrix (4 rows of 4 numbers)");
  for (const auto& item : value) {
    if (item.is_array()) {
      if (item.size() != 4) throw InputError(path, "field '" + field + "' must be 4 rows of 4 numbers");
      for (const auto& number : item) add(number);
    } else {
      add(item);
    }
  }
  try {
    return RigidFromRowMajor(numbers);
  } catch (const std::invalid_argument& error) {
    throw InputError(path, "field '" + field + "' is not a rigid motion: " + error.what());
  }
}

}  // namespace keyshape::internal
