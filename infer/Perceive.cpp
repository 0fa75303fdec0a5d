#include "infer/Perceive.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>
#include <ATen/Parallel.h>
#include <torch/script.h>

#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/Scan.hpp"
#include "datasets/MarchingCubes.hpp"
#include "label/Segment.hpp"
#include "voxelize/Grid.hpp"
#include "voxelize/Partial.hpp"

namespace keyshape::infer {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double Ms(Clock::time_point since) { return std::chrono::duration<double, std::milli>(Clock::now() - since).count(); }

ModelInfo ReadInfo(const fs::path& path, torch::jit::Module& module) {
  if (!module.hasattr("keyshape_metadata")) {
    throw InputError(path, std::nullopt, "a TorchScript archive without keyshape metadata: write it with keyshape export");
  }
  return ParseModelMetadata(module.attr("keyshape_metadata").toStringRef(), path);
}

}  // namespace

struct Perceiver::Impl {
  PerceiveConfig config;
  ModelInfo info;
  torch::jit::Module module;
};

Perceiver::Perceiver(const fs::path& model, const PerceiveConfig& config) : impl_(std::make_unique<Impl>()) {
  KS_THROW_UNLESS(config.threshold >= 0 && config.threshold < 1 && config.min_visible_px >= 1 && config.threads >= 0,
                  config.threshold, config.min_visible_px, config.threads);
  impl_->config = config;
  if (!fs::exists(model)) throw InputError(model, std::nullopt, "missing");
  try {
    impl_->module = torch::jit::load(model.string());
  } catch (const c10::Error& error) {
    throw InputError(model, std::nullopt, "not a TorchScript archive (torch::jit::load failed)");
  }
  impl_->module.eval();
  impl_->info = ReadInfo(model, impl_->module);
  if (impl_->config.threshold == 0) impl_->config.threshold = impl_->info.DecodeThreshold();
  if (config.threads > 0) at::set_num_threads(config.threads);
}

Perceiver::~Perceiver() = default;

const ModelInfo& Perceiver::info() const { return impl_->info; }
const PerceiveConfig& Perceiver::config() const { return impl_->config; }

GridPrediction Perceiver::Predict(const std::vector<uint8_t>& partial, int count) const {
  const int R = impl_->info.resolution;
  const int64_t cells = int64_t(R) * R * R;
  KS_THROW_UNLESS(count >= 1 && static_cast<int64_t>(partial.size()) == count * cells, partial.size(), count, R);
  torch::NoGradGuard no_grad;
  const torch::Tensor input =
      torch::from_blob(const_cast<uint8_t*>(partial.data()), {count, R, R, R}, torch::kUInt8);
  torch::jit::Module module = impl_->module;  // a handle: the methods and parameters are shared
  const auto out = module.forward({input}).toTuple();
  const torch::Tensor probabilities = torch::sigmoid(out->elements()[0].toTensor()).contiguous();
  const torch::Tensor keypoints = out->elements()[1].toTensor().contiguous();
  const torch::Tensor valid = torch::sigmoid(out->elements()[2].toTensor()).contiguous();
  GridPrediction p;
  p.probabilities.assign(probabilities.data_ptr<float>(), probabilities.data_ptr<float>() + probabilities.numel());
  if (impl_->config.keep_observed) {
    for (size_t c = 0; c < p.probabilities.size(); ++c) {
      if (partial[c] == 2) p.probabilities[c] = std::max(p.probabilities[c], kObservedProbability);
    }
  }
  p.keypoints.assign(keypoints.data_ptr<float>(), keypoints.data_ptr<float>() + keypoints.numel());
  p.valid.assign(valid.data_ptr<float>(), valid.data_ptr<float>() + valid.numel());
  return p;
}

std::vector<float> Perceiver::PredictField(const std::vector<uint8_t>& partial, int resolution) const {
  const ModelInfo& info = impl_->info;
  if (info.decoder != "points") throw std::invalid_argument("PredictField: the model has a grid decoder");
  const int R = info.resolution;
  KS_THROW_UNLESS(static_cast<int64_t>(partial.size()) == int64_t(R) * R * R && resolution >= 1 &&
                      resolution <= kMaxMeshResolution, partial.size(), R, resolution);
  torch::NoGradGuard no_grad;
  torch::jit::Module module = impl_->module;
  const torch::Tensor input = torch::from_blob(const_cast<uint8_t*>(partial.data()), {1, R, R, R}, torch::kUInt8);
  const c10::IValue features = module.run_method("features", input);
  // The field at the voxel centres, upsampled trilinearly to the fine cells: exact where it matters, far from the
  // surface, only its sign does. Cells within a voxel of the surface (or of the collision surface, the margin out)
  // are read exactly, in chunks of at most 2^17 points (OccNet's MISE refines only near the surface alike).
  const torch::Tensor dense = module.run_method("dense", features).toTensor().narrow(0, 0, 1).unsqueeze(1);
  const torch::Tensor coarse =
      torch::upsample_trilinear3d(dense, {resolution, resolution, resolution}, false).flatten().contiguous();
  const float* up = coarse.data_ptr<float>();
  const double per_logit = info.distance_per_logit_m;
  const float level = std::log(impl_->config.threshold / (1 - impl_->config.threshold));
  const float band = static_cast<float>(info.Voxel() / per_logit);
  const float low = level - static_cast<float>(info.collision_margin_m / per_logit) - band, high = level + band;
  std::vector<int64_t> near;
  for (int64_t c = 0; c < coarse.numel(); ++c) {
    if (up[c] > low && up[c] < high) near.push_back(c);
  }
  const float cell = static_cast<float>(info.extent_m / resolution);
  std::vector<float> out(up, up + coarse.numel());
  constexpr int64_t kChunk = 1 << 17;
  for (size_t start = 0; start < near.size(); start += kChunk) {
    const int64_t count = std::min<int64_t>(kChunk, static_cast<int64_t>(near.size() - start));
    torch::Tensor points = torch::empty({1, count, 3}, torch::kFloat32);
    float* xyz = points.data_ptr<float>();
    for (int64_t n = 0; n < count; ++n) {
      Eigen::Map<Eigen::Vector3f>(xyz + 3 * n) = CellCentre(near[start + n], resolution, cell);
    }
    const torch::Tensor field = module.run_method("field", features, points).toTensor().contiguous();
    const float* v = field.data_ptr<float>();
    for (int64_t n = 0; n < count; ++n) out[near[start + n]] = v[n];
  }
  for (float& v : out) v = 1.f / (1.f + std::exp(-v));
  if (impl_->config.keep_observed) {
    const voxelize::GridSpec spec{R, info.extent_m, info.front_margin};
    for (int i = 0; i < resolution; ++i)
      for (int j = 0; j < resolution; ++j)
        for (int k = 0; k < resolution; ++k) {
          const auto voxel = [&](int c) { return std::min(R - 1, static_cast<int>((c + 0.5) * R / resolution)); };
          float& v = out[(int64_t(i) * resolution + j) * resolution + k];
          if (partial[spec.Index(voxel(i), voxel(j), voxel(k))] == 2) v = std::max(v, kObservedProbability);
        }
  }
  return out;
}

cv::Mat SegmentObject(const cv::Mat& depth_m, const CameraIntrinsics& camera, double max_depth_m) {
  const label::FrameSegmentation found = label::SegmentFrame(depth_m, camera, label::SegmentConfig{}, max_depth_m);
  if (found.found.empty()) throw std::runtime_error("no object stands on a table in view");
  // The object the camera looks at: the instance whose centroid lies nearest the optical axis.
  int best = 0;
  double nearest = 1e30;
  for (size_t k = 0; k < found.found.size(); ++k) {
    const Eigen::Vector3d& c = found.found[k].centroid;
    const double off_axis = std::hypot(c.x(), c.y()) / std::max(c.z(), 1e-3);
    if (off_axis < nearest) nearest = off_axis, best = static_cast<int>(k);
  }
  cv::Mat mask = found.instances == static_cast<uint16_t>(best + 1);
  return mask;
}

Perception Perceiver::Perceive(const cv::Mat& depth_m, const cv::Mat& mask_in, const CameraIntrinsics& camera,
                               const Eigen::Isometry3d& T_world_camera) const {
  const Clock::time_point start = Clock::now();
  const PerceiveConfig& config = impl_->config;
  const ModelInfo& info = impl_->info;
  if (depth_m.type() != CV_32FC1 || depth_m.cols != camera.width || depth_m.rows != camera.height) {
    throw std::invalid_argument("Perceive: depth must be CV_32FC1 of the camera's size");
  }
  if (!T_world_camera.matrix().allFinite()) throw std::invalid_argument("Perceive: T_world_camera is not finite");
  Perception out;
  out.T_world_camera = T_world_camera;
  Clock::time_point t = Clock::now();
  if (mask_in.empty()) {
    out.mask = SegmentObject(depth_m, camera, config.max_depth_m);
  } else {
    if (mask_in.size() != depth_m.size() || mask_in.type() != CV_8UC1) {
      throw std::invalid_argument("Perceive: the mask must be CV_8UC1 of the depth's size");
    }
    out.mask = mask_in;
  }
  out.timings.segment_ms = Ms(t);

  t = Clock::now();
  // voxelize's encoder with its settings: the frame reaches the network as the training samples did.
  const voxelize::GridSpec spec{info.resolution, info.extent_m, info.front_margin};
  voxelize::EncodedView view = voxelize::EncodeView(depth_m, out.mask, camera, spec, config.min_visible_px);
  out.visible_px = view.visible_px;
  if (view.partial.empty()) {
    throw std::runtime_error("the object is seen in " + std::to_string(out.visible_px) + " pixels with depth, fewer than " +
                             std::to_string(config.min_visible_px));
  }
  out.T_camera_grid = view.T_camera_grid;
  out.T_world_grid = T_world_camera * out.T_camera_grid;
  out.partial = std::move(view.partial);
  out.timings.grid_ms = Ms(t);

  t = Clock::now();
  const GridPrediction p = Predict(out.partial, 1);
  // The decoded field: the network's grid, or a point decoder's read on its finer mesh grid.
  out.resolution = info.mesh_resolution;
  out.voxel_m = info.extent_m / out.resolution;
  out.probabilities = info.decoder == "points" ? PredictField(out.partial, out.resolution) : p.probabilities;
  out.timings.network_ms = Ms(t);

  t = Clock::now();
  const int R = out.resolution;
  out.threshold = config.threshold;
  const SurfaceField field = DecodeField(info, out.probabilities, config.threshold);
  out.mesh_world = MarchingCubesGrid(field.values, {R, R, R}, static_cast<float>(out.voxel_m), field.level, field.outside);
  out.mesh_world.Transform(out.T_world_grid.cast<float>());
  out.collision_threshold = out.threshold;
  if (info.collision_margin_m > 0) {
    // The same field at a level the margin further out (a distance model's logits are linear in the distance).
    out.collision_threshold = info.CollisionThreshold();
    const float level = field.level - static_cast<float>(info.collision_margin_m / info.distance_per_logit_m);
    out.collision_mesh_world = MarchingCubesGrid(field.values, {R, R, R}, static_cast<float>(out.voxel_m), level,
                                                 field.outside);
    out.collision_mesh_world.Transform(out.T_world_grid.cast<float>());
  }
  const Eigen::Isometry3f T = out.T_world_grid.cast<float>();
  const float voxel = static_cast<float>(out.voxel_m);
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < R; ++j)
      for (int k = 0; k < R; ++k) {
        if (out.probabilities[(int64_t(i) * R + j) * R + k] > config.threshold) {
          out.occupied_world.push_back(T * ((Eigen::Vector3f(i, j, k) + Eigen::Vector3f::Constant(0.5f)) * voxel));
        }
      }
  for (size_t q = 0; q < info.keypoint_names.size(); ++q) {
    Keypoint k;
    k.name = info.keypoint_names[q];
    k.grid = Eigen::Vector3d(p.keypoints[3 * q], p.keypoints[3 * q + 1], p.keypoints[3 * q + 2]);
    k.world = out.T_world_grid * k.grid;
    k.valid_probability = p.valid[q];
    out.keypoints.push_back(k);
  }
  out.timings.mesh_ms = Ms(t);
  out.timings.total_ms = Ms(start);
  return out;
}

Perception PerceiveScanFrame(const Perceiver& perceiver, const fs::path& scan_path, int frame, const fs::path& mask_png) {
  const ScanReader scan(scan_path);
  if (frame < 0 || frame >= scan.size()) {
    throw InputError(scan_path, frame, "no such frame: the scan has " + std::to_string(scan.size()));
  }
  const std::string& category = scan.info().category, &model = perceiver.info().category;
  if (!category.empty() && !model.empty() && category != model) {
    throw InputError(scan_path / "scan.json", frame,
                     "the scan's object is a " + category + ", and the model was trained on " + model + " (category)");
  }
  const cv::Mat depth = scan.ReadDepth(frame);
  cv::Mat mask;
  if (!mask_png.empty()) {
    mask = ReadMaskImage(mask_png, frame);
    if (mask.size() != depth.size()) throw InputError(mask_png, frame, "mask and depth sizes differ");
  }
  try {
    return perceiver.Perceive(depth, mask, scan.info().camera, scan.poses()[frame]);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& error) {
    throw InputError(mask_png.empty() ? scan_path : mask_png, frame, error.what());
  }
}

}  // namespace keyshape::infer
