#include "infer/ModelInfo.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "datasets/Error.hpp"

namespace keyshape::infer {

ModelInfo ParseModelMetadata(const std::string& text, const std::filesystem::path& path) {
  const nlohmann::json json = nlohmann::json::parse(text, nullptr, false);
  if (json.is_discarded()) throw InputError(path, "the keyshape metadata is not JSON");
  ModelInfo info;
  info.metadata = text;
  try {
    if (json.at("format").get<std::string>() != "keyshape-model") throw std::runtime_error("format is not keyshape-model");
    info.category = json.value("category", "");
    info.keypoint_names = json.at("keypoint_names").get<std::vector<std::string>>();
    info.resolution = json.at("grid").at("resolution").get<int>();
    info.extent_m = json.at("grid").at("extent_m").get<double>();
    info.front_margin = json.at("grid").at("front_margin").get<double>();
  } catch (const std::exception& error) {
    throw InputError(path, std::string("malformed keyshape metadata: ") + error.what());
  }
  if (info.resolution < 2 || info.resolution > kMaxModelResolution || !(info.extent_m > 0) ||
      !std::isfinite(info.extent_m) || !(info.front_margin >= 0 && info.front_margin < 1)) {
    throw InputError(path, "bad grid in the metadata: resolution " + std::to_string(info.resolution) + ", extent " +
                               std::to_string(info.extent_m) + " m, front margin " + std::to_string(info.front_margin));
  }
  if (info.keypoint_names.empty()) throw InputError(path, "the metadata names no keypoints");
  for (const auto& name : info.keypoint_names) {
    if (name.empty()) throw InputError(path, "the metadata has a keypoint without a name");
  }
  return info;
}

}  // namespace keyshape::infer
