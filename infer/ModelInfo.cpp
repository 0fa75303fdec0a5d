#include "infer/ModelInfo.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "datasets/Category.hpp"
#include "datasets/Error.hpp"
#include "datasets/Json.hpp"

namespace keyshape::infer {

SurfaceField DecodeField(const ModelInfo& info, const std::vector<float>& probabilities, float threshold) {
  if (info.target != "distance") return {probabilities, threshold, 0.f};
  const auto logit = [](float p) {
    p = std::clamp(p, 1e-7f, 1.f - 1e-7f);
    return std::log(p / (1.f - p));
  };
  // Beyond the grid: two truncations outside (logit -12), so an object touching a face closes within half a voxel.
  SurfaceField field{std::vector<float>(probabilities.size()), logit(threshold), -12.f};
  for (size_t i = 0; i < probabilities.size(); ++i) field.values[i] = logit(probabilities[i]);
  return field;
}

float ModelInfo::DecodeThreshold() const { return static_cast<float>(1 / (1 + std::exp(-decode_level_logit))); }

float ModelInfo::CollisionThreshold() const {
  const double shift = distance_per_logit_m > 0 ? collision_margin_m / distance_per_logit_m : 0;
  return static_cast<float>(1 / (1 + std::exp(-(decode_level_logit - shift))));
}

ModelInfo ParseModelMetadata(const std::string& text, const std::filesystem::path& path) {
  const nlohmann::json json = nlohmann::json::parse(text, nullptr, false);
  if (json.is_discarded()) throw InputError(path, "the keyshape metadata is not JSON");
  ModelInfo info;
  info.metadata = text;
  try {
    if (json.at("format").get<std::string>() != "keyshape-model") throw std::runtime_error("format is not keyshape-model");
    info.category = json.value("category", "");
    info.keypoint_names = json.at("keypoint_names").get<std::vector<std::string>>();
    info.keypoint_mirror = KeypointMirror(info.keypoint_names);  // models before the mirror: from the names
    if (json.contains("keypoint_mirror")) {
      info.keypoint_mirror.clear();
      for (const auto& m : json.at("keypoint_mirror")) info.keypoint_mirror.push_back(JsonInt(m));
    }
    info.resolution = JsonInt(json.at("grid").at("resolution"));
    info.extent_m = json.at("grid").at("extent_m").get<double>();
    info.front_margin = json.at("grid").at("front_margin").get<double>();
    if (json.contains("target")) {
      const auto& target = json.at("target");
      info.target = target.at("kind").get<std::string>();
      if (info.target != "occupancy" && info.target != "distance") throw std::runtime_error("unknown target " + info.target);
      if (info.target == "distance") {
        info.distance_per_logit_m = target.at("distance_truncation_m").get<double>() / target.at("logit_scale").get<double>();
        if (!(info.distance_per_logit_m > 0) || !std::isfinite(info.distance_per_logit_m)) {
          throw std::runtime_error("bad distance target scale");
        }
      }
    }
    info.mesh_resolution = info.resolution;
    if (json.contains("decoder")) {
      info.decoder = json.at("decoder").at("kind").get<std::string>();
      if (info.decoder != "grid" && info.decoder != "points") throw std::runtime_error("unknown decoder " + info.decoder);
      info.mesh_resolution = JsonInt(json.at("decoder").at("mesh_resolution"));
      if (info.decoder == "points" && info.target != "distance") throw std::runtime_error("a point decoder without a distance target");
    }
    if (json.contains("decode")) {
      const auto& decode = json.at("decode");
      info.decode_level_logit = decode.at("level_logit").get<double>();
      if (!decode.at("collision_margin_m").is_null()) info.collision_margin_m = decode.at("collision_margin_m").get<double>();
      if (!(std::abs(info.decode_level_logit) < 12) || !(info.collision_margin_m >= 0 && info.collision_margin_m < 0.1)) {
        throw std::runtime_error("bad decode level or collision margin");
      }
    }
  } catch (const std::exception& error) {
    throw InputError(path, std::string("malformed keyshape metadata: ") + error.what());
  }
  if (info.mesh_resolution < info.resolution || info.mesh_resolution > kMaxMeshResolution ||
      (info.decoder == "grid" && info.mesh_resolution != info.resolution)) {
    throw InputError(path, "bad decoder in the metadata: mesh resolution " + std::to_string(info.mesh_resolution) +
                               " for a " + info.decoder + " decoder on a grid of " + std::to_string(info.resolution));
  }
  if (info.resolution < 2 || info.resolution > kMaxModelResolution || !(info.extent_m > 0) ||
      !std::isfinite(info.extent_m) || !(info.front_margin >= 0 && info.front_margin < 1)) {
    throw InputError(path, "bad grid in the metadata: resolution " + std::to_string(info.resolution) + ", extent " +
                               std::to_string(info.extent_m) + " m, front margin " + std::to_string(info.front_margin));
  }
  if (info.keypoint_names.empty()) throw InputError(path, "the metadata names no keypoints");
  if (const std::string problem = KeypointMirrorProblem(info.keypoint_mirror, info.keypoint_names.size());
      !problem.empty()) {
    throw InputError(path, "bad metadata: " + problem);
  }
  for (const auto& name : info.keypoint_names) {
    if (name.empty()) throw InputError(path, "the metadata has a keypoint without a name");
  }
  return info;
}

}  // namespace keyshape::infer
