#include "datasets/Category.hpp"

#include <algorithm>

namespace keyshape {

std::optional<double> BuiltinGridExtent(const std::string& category) {
  if (category == "mug") return 0.24;
  if (category == "shoe") return 0.40;
  return std::nullopt;
}

namespace {

/// `name` with its side swapped ("left_X" <-> "right_X", "X_left" <-> "X_right"), or empty when it names no side.
std::string OtherSide(const std::string& name) {
  for (const auto& [a, b] : {std::pair<std::string, std::string>{"left", "right"}, {"right", "left"}}) {
    if (name.starts_with(a + "_")) return b + name.substr(a.size());
    if (name.ends_with("_" + a)) return name.substr(0, name.size() - a.size()) + b;
  }
  return {};
}

}  // namespace

std::vector<int> KeypointMirror(const std::vector<std::string>& names) {
  std::vector<int> mirror(names.size());
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string other = OtherSide(names[i]);
    const auto it = other.empty() ? names.end() : std::find(names.begin(), names.end(), other);
    mirror[i] = it == names.end() ? static_cast<int>(i) : static_cast<int>(it - names.begin());
  }
  return mirror;
}

std::string KeypointMirrorProblem(const std::vector<int>& mirror, size_t count) {
  if (mirror.size() != count) {
    return "keypoint_mirror has " + std::to_string(mirror.size()) + " entries for " + std::to_string(count) +
           " keypoints";
  }
  for (size_t i = 0; i < count; ++i) {
    if (mirror[i] < 0 || static_cast<size_t>(mirror[i]) >= count || mirror[mirror[i]] != static_cast<int>(i)) {
      return "keypoint_mirror[" + std::to_string(i) + "] = " + std::to_string(mirror[i]) +
             " is not a pair swapping both ways";
    }
  }
  return {};
}

}  // namespace keyshape
