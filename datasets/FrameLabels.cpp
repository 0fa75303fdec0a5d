#include "datasets/FrameLabels.hpp"

#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Json.hpp"


namespace keyshape {
namespace {

nlohmann::json Box(const cv::Rect& box) { return {box.x, box.y, box.width, box.height}; }

}  // namespace

std::pair<cv::Rect, int> MaskExtent(const cv::Mat& mask) {
  const int count = cv::countNonZero(mask);
  return {count > 0 ? cv::boundingRect(mask) : cv::Rect(), count};
}

KeypointView ProjectKeypoint(const std::string& name, const Eigen::Vector3d& world, const CameraIntrinsics& camera,
                             const Eigen::Isometry3d& T_world_camera) {
  KeypointView view{name, T_world_camera.inverse() * world, {0, 0}, false, std::nullopt};
  if (const auto pixel = camera.Project(view.camera)) {
    view.pixel = *pixel;
    view.in_image = pixel->x() >= -0.5 && pixel->y() >= -0.5 && pixel->x() < camera.width - 0.5 &&
                    pixel->y() < camera.height - 0.5;
  }
  return view;
}

void RequireLabelVersion(const std::filesystem::path& report) {
  const nlohmann::json json =
      std::filesystem::exists(report) ? nlohmann::json::parse(ReadFileBytes(report), nullptr, false) : nlohmann::json();
  const nlohmann::json stated = json.is_object() ? json.value("version", nlohmann::json()) : nlohmann::json();
  const int version = stated.is_number_integer() ? JsonInt(stated) : 0;
  if (version >= kLabelVersion) return;
  throw InputError(report, std::nullopt,
                   (version == 1 ? "labels of version 1 keep readings from behind the object's edge in their masks"
                    : version == 2 ? "labels of version 2 may close holes across space the cameras saw through"
                                     " (a lid in a mug's cavity)"
                    : version == 3 ? "labels of version 3 lie outside both faces of a thin wall (made before the"
                                     " depth fit)"
                                   : std::string("missing or unreadable")) +
                       ": run `keyshape label` on the scan again");
}

std::string MaskFileName(int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", index);
  return name;
}

void WriteFrameLabels(const std::filesystem::path& path, const std::vector<FrameLabel>& frames) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& frame : frames) {
    nlohmann::json keypoints = nlohmann::json::array();
    for (const auto& k : frame.keypoints) {
      nlohmann::json entry = {{"name", k.name},
                              {"camera", {k.camera.x(), k.camera.y(), k.camera.z()}},
                              {"pixel", {k.pixel.x(), k.pixel.y()}},
                              {"depth", k.camera.z()},
                              {"in_image", k.in_image}};
      if (k.visible) entry["visible"] = *k.visible;
      keypoints.push_back(std::move(entry));
    }
    list.push_back({{"index", frame.index},
                    {"bbox_obj", Box(frame.bbox_obj)},
                    {"bbox_visib", Box(frame.bbox_visib)},
                    {"px_count_all", frame.px_count_all},
                    {"px_count_visib", frame.px_count_visib},
                    {"visib_fract", frame.VisibleFraction()},
                    {"keypoints", keypoints}});
  }
  WriteFileAtomic(path, nlohmann::json{{"frames", list}}.dump(1) + "\n");
}

std::vector<FrameLabel> ReadFrameLabels(const std::filesystem::path& path) {
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(ReadFileBytes(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, std::nullopt, std::string("not JSON: ") + e.what());
  }
  if (!json.is_object() || !json.contains("frames") || !json["frames"].is_array()) {
    throw InputError(path, std::nullopt, "no \"frames\" list");
  }
  std::vector<FrameLabel> frames;
  for (const auto& entry : json["frames"]) {
    const int64_t at = static_cast<int64_t>(frames.size());
    try {
      FrameLabel frame;
      frame.index = JsonInt(entry.at("index"));
      for (auto [key, box] : {std::pair{"bbox_obj", &frame.bbox_obj}, std::pair{"bbox_visib", &frame.bbox_visib}}) {
        const auto values = JsonInts(entry.at(key));
        if (values.size() != 4) throw InputError(path, frame.index, std::string(key) + " must hold 4 numbers");
        *box = cv::Rect(values[0], values[1], values[2], values[3]);
      }
      frame.px_count_all = JsonInt(entry.at("px_count_all"));
      frame.px_count_visib = JsonInt(entry.at("px_count_visib"));
      for (const auto& k : entry.at("keypoints")) {
        KeypointView view;
        view.name = k.at("name").get<std::string>();
        const auto camera = k.at("camera").get<std::vector<double>>();
        const auto pixel = k.at("pixel").get<std::vector<double>>();
        if (camera.size() != 3 || pixel.size() != 2) {
          throw InputError(path, frame.index, "keypoint " + view.name + ": camera needs 3 numbers, pixel 2");
        }
        view.camera = Eigen::Vector3d(camera[0], camera[1], camera[2]);
        view.pixel = Eigen::Vector2d(pixel[0], pixel[1]);
        if (!view.camera.allFinite() || !view.pixel.allFinite()) {
          throw InputError(path, frame.index, "keypoint " + view.name + " is not finite");
        }
        view.in_image = k.at("in_image").get<bool>();
        if (k.contains("visible")) view.visible = k["visible"].get<bool>();
        frame.keypoints.push_back(std::move(view));
      }
      frames.push_back(std::move(frame));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(path, at, std::string("bad frame entry: ") + e.what());
    }
  }
  return frames;
}

}  // namespace keyshape
