#include "train/Train.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <unistd.h>

#include <ATen/autocast_mode.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "datasets/AtomicFile.hpp"
#include "datasets/Category.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/Json.hpp"
#include "datasets/LabelMesh.hpp"
#include "datasets/MarchingCubes.hpp"
#include "datasets/Parallel.hpp"
#include "datasets/ShapeMetrics.hpp"
#include "datasets/Text.hpp"
#include "train/internal/Distributed.hpp"
#include "train/internal/Loader.hpp"
#include "train/internal/Network.hpp"

#ifndef KEYSHAPE_VERSION
#define KEYSHAPE_VERSION "unknown"
#endif

namespace keyshape::train {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {


/// The shape head's last layer: its weights and bias are NAME_w and NAME_b.
std::string ShapeHead(const std::string& decoder) { return decoder == "points" ? "mlp2" : "occ"; }

double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

nlohmann::json RunSettings(const TrainConfig& config, const std::string& dataset_checksum) {
  nlohmann::json settings = FingerprintJson(config);
  settings["dataset_checksum"] = dataset_checksum;
  return settings;
}

struct Losses {
  torch::Tensor total, occupancy, keypoint_m;
};

/// What the losses are normalised by: the global batch's, so that the ranks' losses add up to the loss of the
/// whole batch (and their gradients to its gradient).
struct Normalisers {
  torch::Tensor occupied;  ///< occupied voxels of the global batch
  torch::Tensor valid;     ///< valid keypoints of the global batch
  double voxels = 0;       ///< voxels of the global batch
  double share = 1;        ///< this rank's samples / the global batch's
};

/// The normalisers of `batch` alone (one rank, or validation).
Normalisers LocalNormalisers(const Batch& batch) {
  return {batch.occupancy.sum(), batch.valid.sum(), static_cast<double>(batch.occupancy.numel()), 1.0};
}

/// The normalisers of the global batch that `batch` is this rank's share of: one small collective.
Normalisers GlobalNormalisers(const Batch& batch, Communicator& comm, const std::string& where) {
  Normalisers n = LocalNormalisers(batch);
  if (comm.size() == 1) return n;
  const torch::Tensor counts = torch::stack({n.occupied, n.valid}).to(torch::kFloat64);
  comm.AllReduceSum({counts}, "the batch's counts at " + where);
  n.occupied = counts[0].to(batch.occupancy.options());
  n.valid = counts[1].to(batch.occupancy.options());
  n.voxels *= comm.size();
  n.share = 1.0 / comm.size();
  return n;
}

/// The voxel centres the keypoint heatmaps cover (the module's `centres`, [R^3, 3]) and the grid's voxel.
struct HeatmapGrid {
  torch::Tensor centres;
  double voxel_m = 0;
};

Losses ComputeLosses(const NetworkOutput& out, const Batch& batch, const TrainConfig& c, const Normalisers& n,
                     const HeatmapGrid& grid) {
  const torch::Tensor& target = batch.occupancy;
  torch::Tensor pos_weight;
  if (c.pos_weight > 0) {
    pos_weight = torch::full({1}, c.pos_weight, target.options());
  } else {
    const torch::Tensor occupied = n.occupied.clamp_min(1);
    pos_weight = ((n.voxels - occupied) / occupied).sqrt().reshape({1}).detach();
  }
  // Means over this rank's share, weighted by the share: the ranks' terms add up to the global batch's means.
  torch::Tensor occupancy;
  if (c.decoder == "points") {
    // The same loss at the dataset's points; points a shift took out of the grid weigh nothing.
    const torch::Tensor predicted = out.occupancy_logits.clamp(-1, 1);
    const torch::Tensor weight =
        batch.point_valid * (1 + c.distance_band_weight * (batch.point_distance.abs() < 0.999).to(predicted.dtype()));
    occupancy = n.share * ((predicted - batch.point_distance).abs() * weight).mean();
  } else if (c.target == "distance") {
    // DeepSDF's clamped L1, the band within the truncation weighted up (most voxels lie far outside it). The head
    // learns the distance over the truncation itself; export scales it by kDistanceLogitScale into logits. (The
    // band's edge sits a little inside 1: the truncation rounds down in float16.)
    const torch::Tensor predicted = out.occupancy_logits.clamp(-1, 1);
    const torch::Tensor weight = 1 + c.distance_band_weight * (batch.distance.abs() < 0.999).to(predicted.dtype());
    occupancy = n.share * ((predicted - batch.distance).abs() * weight).mean();
  } else {
    occupancy = n.share * torch::binary_cross_entropy_with_logits(out.occupancy_logits, target, {}, pos_weight);
  }
  if (c.soft_iou_weight > 0 && c.decoder == "grid") {
    const torch::Tensor p = torch::sigmoid(out.occupancy_logits);
    const torch::Tensor both = (p * target).sum({1, 2, 3}), either = (p + target - p * target).sum({1, 2, 3});
    occupancy = occupancy + n.share * c.soft_iou_weight * (1 - both / either.clamp_min(1e-6)).mean();
  }
  const torch::Tensor per_point = (out.keypoints - batch.keypoints).abs().sum(-1);  // L1, metres
  const torch::Tensor keypoint_m = (per_point * batch.valid).sum() / n.valid.clamp_min(1);
  const torch::Tensor validity = n.share * torch::binary_cross_entropy_with_logits(out.valid_logits, batch.valid);
  torch::Tensor total = occupancy + c.keypoint_weight * keypoint_m + c.validity_weight * validity;
  if (c.heatmap_weight > 0) {
    const torch::Tensor heat = HeatmapDivergence(out.heat_logits, batch.keypoints, batch.valid, grid.centres,
                                                 kHeatmapSigmaVoxels * grid.voxel_m);
    total = total + c.heatmap_weight * heat / n.valid.clamp_min(1);
  }
  return {total, occupancy, keypoint_m};
}

Batch ToDevice(Batch batch, const torch::Device& device) {
  if (device.is_cpu()) return batch;
  return {batch.partial.to(device),     batch.occupancy.to(device),      batch.distance.to(device),
          batch.points.to(device),      batch.point_distance.to(device), batch.point_valid.to(device),
          batch.keypoints.to(device),   batch.valid.to(device)};
}

/// --mixed-precision: CUDA autocast to bfloat16 for the network's forward pass (no loss scaling needed).
class Autocast {
 public:
  explicit Autocast(bool enabled) : enabled_(enabled) {
    if (!enabled_) return;
    at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
    at::autocast::set_enabled(true);
  }
  ~Autocast() {
    if (!enabled_) return;
    at::autocast::set_enabled(false);
    at::autocast::clear_cache();
  }
  Autocast(const Autocast&) = delete;
  Autocast& operator=(const Autocast&) = delete;

 private:
  bool enabled_;
};

/// The network's outputs for `partial`, in float32: the shape at the voxels, or with `points`, a point decoder's
/// field at them.
NetworkOutput Forward(torch::jit::Module& module, const torch::Tensor& partial, bool mixed_precision,
                      const torch::Tensor& points = {}) {
  NetworkOutput out;
  {
    const Autocast autocast(mixed_precision);
    out = RunNetwork(module, partial, points);
  }
  if (mixed_precision) {
    out = {out.occupancy_logits.to(torch::kFloat32), out.keypoints.to(torch::kFloat32),
           out.valid_logits.to(torch::kFloat32), out.heat_logits.to(torch::kFloat32)};
  }
  return out;
}

double LearningRate(const TrainConfig& c, int epoch, int batch, int batches) {
  const double t = (epoch + static_cast<double>(batch) / std::max(1, batches)) / std::max(1, c.epochs);
  return c.learning_rate * (c.final_lr_share + (1 - c.final_lr_share) * 0.5 * (1 + std::cos(std::numbers::pi * t)));
}

void SetLearningRate(torch::optim::Adam& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

/// Validation metrics of `module` over `reader`'s samples (in file order, no augmentation, batches of the global
/// batch size). Batch j is rank (j mod ranks)'s; the sums are added over the ranks.
void Validate(torch::jit::Module& module, SampleReader& reader, const DatasetInfo& info, const TrainConfig& c,
              int threads, const torch::Device& device, Communicator& comm, EpochMetrics& m) {
  const auto order = EpochOrder(reader.files(), 0, 0, 1, false);
  const int R = info.resolution;
  const int64_t count = info.GridCount();
  const float voxel = static_cast<float>(info.Voxel());
  double loss = 0, iou = 0, visible = 0, fscore = 0, chamfer = 0, keypoint = 0;
  int samples = 0, surfaces = 0, keypoints = 0;
  module.eval();
  torch::NoGradGuard no_grad;
  const HeatmapGrid heatmap_grid{module.attr("centres").toTensor().cpu(), info.Voxel()};
  size_t batch_index = 0;
  for (size_t start = 0; start < order.size(); start += c.batch_size, ++batch_index) {
    if (static_cast<int>(batch_index % comm.size()) != comm.rank()) continue;
    const std::vector<SampleRef> refs(order.begin() + start, order.begin() + std::min(order.size(), start + c.batch_size));
    const Batch batch = reader.Read(refs, {}, 0, 0, 0);
    const NetworkOutput out = [&] {
      const NetworkOutput o = Forward(module, ToDevice(batch, device).partial, c.mixed_precision);
      return NetworkOutput{o.occupancy_logits.cpu(), o.keypoints.cpu(), o.valid_logits.cpu(), o.heat_logits.cpu()};
    }();
    const int B = static_cast<int>(refs.size());
    if (c.decoder == "points") {  // the loss at the points, as training computes it; the metrics at the voxels
      const Batch on = ToDevice(batch, device);
      const NetworkOutput o = Forward(module, on.partial, c.mixed_precision, on.points);
      const NetworkOutput at_points{o.occupancy_logits.cpu(), o.keypoints.cpu(), o.valid_logits.cpu(),
                                    o.heat_logits.cpu()};
      loss += ComputeLosses(at_points, batch, c, LocalNormalisers(batch), heatmap_grid).total.item<double>() * B;
    } else {
      loss += ComputeLosses(out, batch, c, LocalNormalisers(batch), heatmap_grid).total.item<double>() * B;
    }
    const bool distance = c.target == "distance";
    const torch::Tensor raw = out.occupancy_logits.contiguous();
    const torch::Tensor probability = torch::sigmoid(distance ? kDistanceLogitScale * raw : raw).contiguous();
    const torch::Tensor predicted = (probability > 0.5).to(torch::kUInt8).contiguous();
    // The target as a field that is 0.5 on its surface: the occupancy, or the distance mapped linearly.
    const torch::Tensor reference = (distance ? 0.5 + 0.5 * batch.distance : batch.occupancy).contiguous();
    const torch::Tensor truth = (reference > 0.5).to(torch::kUInt8).contiguous();
    const torch::Tensor seen = (batch.partial == 2).to(torch::kUInt8).contiguous();
    std::vector<SurfaceComparison> compared(B);
    ParallelForEach(B, threads, [&](int n) {
      // A distance model's surface where its (linear) distance crosses 0, as inference decodes it.
      const std::vector<Eigen::Vector3f> a =
          distance ? GridSurfacePoints(raw.data_ptr<float>() + n * count, R, voxel, 0.f, -2.f)
                   : GridSurfacePoints(probability.data_ptr<float>() + n * count, R, voxel);
      const std::vector<Eigen::Vector3f> b = GridSurfacePoints(reference.data_ptr<float>() + n * count, R, voxel);
      compared[n] = CompareSurfaces(a, b, kFscoreThresholdM);
    });
    for (int n = 0; n < B; ++n) {
      iou += OccupancyIoU(predicted.data_ptr<uint8_t>() + n * count, truth.data_ptr<uint8_t>() + n * count, count);
      visible += OccupancyIoU(seen.data_ptr<uint8_t>() + n * count, truth.data_ptr<uint8_t>() + n * count, count);
      fscore += compared[n].fscore;
      if (std::isfinite(compared[n].chamfer_m)) chamfer += compared[n].chamfer_m, ++surfaces;
    }
    const torch::Tensor error = (out.keypoints - batch.keypoints).norm(2, -1) * batch.valid;
    keypoint += error.sum().item<double>();
    keypoints += static_cast<int>(batch.valid.sum().item<double>());
    samples += B;
  }
  module.train();
  if (comm.size() > 1) {
    const torch::Tensor sums = torch::tensor(std::vector<double>{loss, iou, visible, fscore, chamfer, keypoint,
                                                                 double(samples), double(surfaces), double(keypoints)},
                                             torch::kFloat64);
    comm.AllReduceSum({sums}, "the validation of epoch " + std::to_string(m.epoch));
    const auto v = [&](int i) { return sums[i].item<double>(); };
    loss = v(0), iou = v(1), visible = v(2), fscore = v(3), chamfer = v(4), keypoint = v(5);
    samples = static_cast<int>(v(6)), surfaces = static_cast<int>(v(7)), keypoints = static_cast<int>(v(8));
  }
  const auto mean = [](double sum, int n) { return n ? sum / n : std::nan(""); };
  m.val_loss = mean(loss, samples);
  m.val_iou = mean(iou, samples);
  m.val_visible_iou = mean(visible, samples);
  m.val_fscore = mean(fscore, samples);
  m.val_chamfer_mm = 1e3 * mean(chamfer, surfaces);
  m.val_keypoint_mm = 1e3 * mean(keypoint, keypoints);
}

/// Saves `module` to `path` atomically.
void SaveModule(const torch::jit::Module& module, const fs::path& path,
                const torch::jit::ExtraFilesMap& extra = torch::jit::ExtraFilesMap()) {
  std::ostringstream bytes;
  module.save(bytes, extra);
  WriteFileAtomic(path, bytes.str());
}

void SaveOptimizer(const torch::optim::Adam& optimizer, const fs::path& path) {
  std::ostringstream bytes;
  torch::save(optimizer, bytes);
  WriteFileAtomic(path, bytes.str());
}

struct Checkpoint {
  int epoch = 0;       ///< the epoch in progress
  int batch = 0;       ///< batches of it done
  double loss_sum = 0, occupancy_sum = 0, keypoint_sum = 0, seconds = 0;
  int samples = 0;
  double best_iou = -1;
  std::vector<EpochMetrics> rows;
};

nlohmann::json RowJson(const EpochMetrics& m) {
  return {m.epoch, m.learning_rate, m.train_loss, m.train_occupancy_loss, m.train_keypoint_m, m.val_loss, m.val_iou,
          m.val_visible_iou, m.val_fscore, m.val_chamfer_mm, m.val_keypoint_mm, m.seconds};
}

EpochMetrics RowFrom(const nlohmann::json& j) {
  const auto number = [&](int i) { return j.at(i).is_number() ? j.at(i).get<double>() : std::nan(""); };
  EpochMetrics m;
  m.epoch = JsonInt(j.at(0));
  m.learning_rate = number(1), m.train_loss = number(2), m.train_occupancy_loss = number(3);
  m.train_keypoint_m = number(4), m.val_loss = number(5), m.val_iou = number(6), m.val_visible_iou = number(7);
  m.val_fscore = number(8), m.val_chamfer_mm = number(9), m.val_keypoint_mm = number(10), m.seconds = number(11);
  return m;
}

/// Writes the checkpoint: model and optimizer files under a new step name, then state.json naming them (the commit
/// point: a kill before it leaves the previous checkpoint whole), then removes older files.
void SaveCheckpoint(const fs::path& run, const torch::jit::Module& module, const torch::optim::Adam& optimizer,
                    const Checkpoint& state) {
  const fs::path dir = run / "checkpoint";
  fs::create_directories(dir);
  const std::string step = std::to_string(state.epoch) + "-" + std::to_string(state.batch);
  SaveModule(module, dir / ("model-" + step + ".pt"));
  SaveOptimizer(optimizer, dir / ("optimizer-" + step + ".pt"));
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : state.rows) rows.push_back(RowJson(r));
  const nlohmann::json json = {{"epoch", state.epoch},         {"batch", state.batch},
                               {"step", step},                 {"loss_sum", state.loss_sum},
                               {"occupancy_sum", state.occupancy_sum}, {"keypoint_sum", state.keypoint_sum},
                               {"samples", state.samples},     {"seconds", state.seconds},
                               {"best_iou", state.best_iou},   {"rows", rows}};
  WriteFileAtomic(dir / "state.json", json.dump(1) + "\n");
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name != "state.json" && name != "model-" + step + ".pt" && name != "optimizer-" + step + ".pt") {
      std::error_code error;
      fs::remove(entry.path(), error);
    }
  }
}

Checkpoint LoadState(const fs::path& run) {
  const fs::path path = run / "checkpoint" / "state.json";
  const nlohmann::json json = nlohmann::json::parse(ReadFileBytes(path), nullptr, false);
  Checkpoint state;
  try {
    state.epoch = JsonInt(json.at("epoch"));
    state.batch = JsonInt(json.at("batch"));
    state.loss_sum = json.at("loss_sum").get<double>();
    state.occupancy_sum = json.at("occupancy_sum").get<double>();
    state.keypoint_sum = json.at("keypoint_sum").get<double>();
    state.samples = JsonInt(json.at("samples"));
    state.seconds = json.at("seconds").get<double>();
    state.best_iou = json.at("best_iou").get<double>();
    for (const auto& row : json.at("rows")) state.rows.push_back(RowFrom(row));
  } catch (const nlohmann::json::exception& error) {
    throw InputError(path, std::nullopt, std::string("malformed checkpoint state: ") + error.what());
  }
  return state;
}

std::string Csv(const std::vector<EpochMetrics>& rows) {
  std::string out = EpochMetrics::CsvHeader() + "\n";
  for (const auto& r : rows) out += r.CsvRow() + "\n";
  return out;
}

}  // namespace

std::string RunSettingsJson(const TrainConfig& config, const std::string& dataset_checksum) {
  return RunSettings(config, dataset_checksum).dump();
}

void TrainConfig::Validate() const {
  KS_THROW_UNLESS(epochs >= 1 && batch_size >= 1, epochs, batch_size);
  KS_THROW_UNLESS(std::isfinite(learning_rate) && learning_rate > 0, learning_rate);
  KS_THROW_UNLESS(final_lr_share >= 0 && final_lr_share <= 1, final_lr_share);
  KS_THROW_UNLESS(soft_iou_weight >= 0 && keypoint_weight >= 0 && validity_weight >= 0 && pos_weight >= 0,
                  "loss weights must not be negative");
  KS_THROW_UNLESS(shift >= 0 && shuffle_files >= 1 && checkpoint_every >= 0 && max_batches >= 0 && threads >= 0,
                  shift, shuffle_files, checkpoint_every, max_batches, threads);
  if (device != "cpu" && device != "cuda") throw std::invalid_argument("--device is cpu or cuda, not " + device);
  if (device == "cuda" && !torch::cuda::is_available()) {
    throw std::invalid_argument(
        "--device cuda: " + std::string(!at::hasCUDA()
                                            ? "this build's LibTorch has no CUDA (configure with -DTorch_DIR= a "
                                              "CUDA-enabled LibTorch's share/cmake/Torch)"
                                            : "no CUDA device is visible") + "; or train with --device cpu");
  }
  if (mixed_precision && device != "cuda") {
    throw std::invalid_argument("--mixed-precision is bfloat16 autocast on CUDA: it needs --device cuda");
  }
  distributed.Validate();
  if (batch_size % distributed.world_size != 0) {
    throw std::invalid_argument("--batch-size " + std::to_string(batch_size) + " is the global batch: it must divide " +
                                "among the WORLD_SIZE=" + std::to_string(distributed.world_size) + " ranks");
  }
  KS_THROW_UNLESS(upsample == "transposed" || upsample == "nearest", "upsample: transposed or nearest", upsample);
  KS_THROW_UNLESS(target == "distance" || target == "occupancy", "target: distance or occupancy", target);
  KS_THROW_UNLESS(distance_band_weight >= 0, distance_band_weight);
  KS_THROW_UNLESS(decoder == "grid" || decoder == "points", "decoder: grid or points", decoder);
  if (decoder == "points" && target != "distance") {
    throw std::invalid_argument("--target " + target + " needs --decoder grid: the point decoder (the default) learns the "
                                "distance target");
  }
  NetworkConfig{.width = width, .levels = levels}.Validate();
}

std::string EpochMetrics::CsvHeader() {
  return "epoch,learning_rate,train_loss,train_occupancy_loss,train_keypoint_mm,val_loss,val_iou,val_visible_iou,"
         "val_fscore_5mm,val_chamfer_mm,val_keypoint_mm,seconds";
}

std::string EpochMetrics::CsvRow() const {
  char line[512];
  std::snprintf(line, sizeof line, "%d,%.6g,%.6f,%.6f,%.3f,%.6f,%.4f,%.4f,%.4f,%.3f,%.3f,%.1f", epoch, learning_rate,
                train_loss, train_occupancy_loss, 1e3 * train_keypoint_m, val_loss, val_iou, val_visible_iou,
                val_fscore, val_chamfer_mm, val_keypoint_mm, seconds);
  return line;
}

EpochMetrics EpochMetrics::ParseCsvRow(const std::string& row) {
  std::vector<double> v;
  std::stringstream fields(row);
  for (std::string field; std::getline(fields, field, ',');) {
    const auto value = ParseDouble(field);
    if (!value && field != "nan") throw std::invalid_argument("not a number: " + field);
    v.push_back(value ? *value : std::numeric_limits<double>::quiet_NaN());
  }
  if (v.size() != 12) throw std::invalid_argument("a metrics row has 12 fields, this one " + std::to_string(v.size()));
  EpochMetrics m;
  m.epoch = static_cast<int>(v[0]), m.learning_rate = v[1], m.train_loss = v[2], m.train_occupancy_loss = v[3];
  m.train_keypoint_m = v[4] / 1e3, m.val_loss = v[5], m.val_iou = v[6], m.val_visible_iou = v[7], m.val_fscore = v[8];
  m.val_chamfer_mm = v[9], m.val_keypoint_mm = v[10], m.seconds = v[11];
  return m;
}

namespace {

/// One rank's run, from its start to its end: all ranks check the inputs and build the same network; rank 0 alone
/// (the writer) writes the run folder.
/// One dataset of a run: its category, grid and keypoints, its splits, and where its keypoints lie among the
/// network's (a network of several categories answers for the one SetCategory names).
struct Part {
  DatasetInfo info;
  std::vector<DatasetFile> train_files, val_files;
  CategoryView view;
};

struct RankRun {
  Communicator& comm;
  const TrainConfig& config;
  std::vector<Part> parts;  ///< `dataset`'s, then `joint`'s
  int threads = 1;
  torch::Device device = torch::Device(torch::kCPU);
  bool writer = false;
  int local_batch = 0;  ///< this rank's share of the global batch
  fs::path run, run_json;
  TrainResult result;
  Checkpoint state;
  torch::jit::Module module;
  std::vector<torch::Tensor> parameters;
};

/// The datasets checked (a run of several: one grid resolution, a category each), the threads and the device chosen.
RankRun OpenRun(Communicator& comm, const TrainConfig& config) {
  RankRun r{.comm = comm, .config = config};
  std::vector<fs::path> datasets{config.dataset};
  datasets.insert(datasets.end(), config.joint.begin(), config.joint.end());
  int first_keypoint = 0;
  for (const fs::path& dataset : datasets) {
    Part part{.info = ReadDatasetInfo(dataset)};
    const DatasetInfo& info = part.info;
    part.train_files = info.Split("train"), part.val_files = info.Split("val");
    if (info.SplitSamples("train") < config.batch_size) {
      throw InputError(dataset / "dataset.json", std::nullopt,
                       "the train split holds " + std::to_string(info.SplitSamples("train")) +
                           " samples, fewer than one batch of " + std::to_string(config.batch_size));
    }
    for (const Part& other : r.parts) {
      if (info.resolution != other.info.resolution) {
        throw InputError(dataset / "dataset.json", std::nullopt,
                         "its grid has " + std::to_string(info.resolution) + " voxels a side, the run's first dataset " +
                             std::to_string(other.info.resolution) + ": one network reads one resolution");
      }
      if (info.category == other.info.category) {
        throw InputError(dataset / "dataset.json", std::nullopt,
                         "its category, " + info.category + ", is another dataset's of the run: merge datasets of one "
                         "category with `keyshape dataset merge`");
      }
    }
    const int keypoints = static_cast<int>(info.keypoint_names.size());
    part.view = {.category = static_cast<int>(r.parts.size()), .extent_m = info.extent_m,
                 .first_keypoint = first_keypoint, .keypoints = keypoints};
    first_keypoint += keypoints;
    r.parts.push_back(std::move(part));
  }
  // The cores of this machine are shared among its ranks.
  r.threads = config.threads > 0 ? config.threads : std::max(1, ThreadCount(0) / config.distributed.local_world_size);
  torch::set_num_threads(r.threads);
  r.device = config.device == "cuda"
                 ? torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(
                                                   config.distributed.local_rank %
                                                   std::max<int64_t>(1, torch::cuda::device_count())))
                 : torch::Device(torch::kCPU);
  r.writer = comm.rank() == 0;
  r.local_batch = config.batch_size / comm.size();
  r.run = config.out, r.run_json = r.run / "run.json";
  return r;
}

/// The checkpoint's network and state when resuming (the run's settings must be the same), else a new network.
/// Returns whether it resumed.
bool StartOrResume(RankRun& r, const nlohmann::json& settings) {
  const bool has_checkpoint = fs::exists(r.run / "checkpoint" / "state.json");
  if (r.config.resume && has_checkpoint) {
    const nlohmann::json saved = nlohmann::json::parse(ReadFileBytes(r.run_json), nullptr, false);
    if (!saved.is_object() || saved.value("settings", nlohmann::json()) != settings) {
      throw InputError(r.run_json, std::nullopt,
                       "the run was started with other settings or data: resume it with the same flags and dataset, "
                       "or train into a new folder");
    }
    r.state = LoadState(r.run);
    const std::string step = std::to_string(r.state.epoch) + "-" + std::to_string(r.state.batch);
    r.module = torch::jit::load((r.run / "checkpoint" / ("model-" + step + ".pt")).string(), r.device);
    for (auto p : r.module.parameters()) p.set_requires_grad(true);
    r.result.resumed_at_epoch = r.state.epoch;
    r.result.resumed_at_batch = r.state.batch;
    return true;
  }
  if (fs::exists(r.run_json) && !r.config.resume) {
    throw InputError(r.run, std::nullopt, "holds a run already: pass --resume to continue it, or train into a new folder");
  }
  const DatasetInfo& first = r.parts.front().info;
  const CategoryView& last = r.parts.back().view;
  r.module = MakeNetwork({.resolution = first.resolution,
                          .extent_m = first.extent_m,
                          .keypoints = last.first_keypoint + last.keypoints,
                          .width = r.config.width,
                          .levels = r.config.levels,
                          .seed = r.config.seed,
                          .transposed = r.config.upsample == "transposed",
                          .points = r.config.decoder == "points",
                          .categories = static_cast<int>(r.parts.size())});
  if (r.config.target == "distance") {
    // Most voxels lie a truncation or more outside the object: the head starts there, as a prior.
    torch::NoGradGuard no_grad;
    r.module.attr(ShapeHead(r.config.decoder) + "_b").toTensor().fill_(-1.0);
  }
  r.module.to(r.device);
  return false;
}

/// A dataset's entry of run.json: its path, category, keypoints and grid.
nlohmann::json PartJson(const fs::path& dataset, const DatasetInfo& info) {
  return {{"dataset", fs::absolute(dataset).string()},
          {"category", info.category},
          {"keypoint_names", info.keypoint_names},
          {"keypoint_mirror", info.keypoint_mirror},
          {"grid",
           {{"resolution", info.resolution},
            {"extent_m", info.extent_m},
            {"front_margin", info.front_margin},
            {"distance_band_m", info.distance_band_m},
            {"distance_truncation_m", info.distance_truncation_m}}}};
}

/// run.json: the format, the dataset, its grid and keypoints, and the settings a resumed run must share; a run of
/// several categories also lists each dataset's (`categories`, with where its keypoints lie among the network's).
void WriteRunJson(const RankRun& r, const nlohmann::json& settings) {
  fs::create_directories(r.run);
  nlohmann::json json = {{"format", "keyshape-run"}, {"version", 1}, {"keyshape_version", KEYSHAPE_VERSION}};
  json.update(PartJson(r.config.dataset, r.parts.front().info));
  if (r.parts.size() > 1) {
    json["categories"] = nlohmann::json::array();
    for (size_t p = 0; p < r.parts.size(); ++p) {
      nlohmann::json entry = PartJson(p == 0 ? r.config.dataset : r.config.joint[p - 1], r.parts[p].info);
      entry["dataset_checksum"] = r.parts[p].info.Checksum();
      entry["first_keypoint"] = r.parts[p].view.first_keypoint;
      json["categories"].push_back(std::move(entry));
    }
  }
  json["settings"] = settings;
  WriteFileAtomic(r.run_json, json.dump(2) + "\n");
}

/// An epoch's batches: each part's sample order (EpochOrder), and the batches as (part, batch of that part's order).
/// A run of several parts interleaves their batches in a shuffle drawn from (seed, epoch); a run of one takes its
/// batches in order. The incomplete last batch of each part is dropped; --max-batches keeps the first batches.
struct EpochPlan {
  std::vector<std::vector<SampleRef>> orders;
  std::vector<std::pair<int, int>> batches;
};

EpochPlan PlanEpoch(const RankRun& r, int epoch) {
  EpochPlan plan;
  for (size_t p = 0; p < r.parts.size(); ++p) {
    plan.orders.push_back(EpochOrder(r.parts[p].train_files, r.config.seed, epoch, r.config.shuffle_files, true));
    const int batches = r.parts[p].info.SplitSamples("train") / r.config.batch_size;
    for (int b = 0; b < batches; ++b) plan.batches.emplace_back(static_cast<int>(p), b);
  }
  if (r.parts.size() > 1) {
    std::mt19937_64 rng(r.config.seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(epoch) + 1);
    std::shuffle(plan.batches.begin(), plan.batches.end(), rng);
  }
  if (r.config.max_batches > 0 && static_cast<int>(plan.batches.size()) > r.config.max_batches) {
    plan.batches.resize(r.config.max_batches);
  }
  return plan;
}

/// Batch `b` of `batches` in `epoch` (batch `pb` of part `p`'s order): this rank's share of the global batch forward
/// and backward, the gradients and loss terms summed over the ranks, one Adam step, and the epoch's sums.
void TrainBatch(RankRun& r, torch::optim::Adam& optimizer, std::vector<SampleReader>& readers, const EpochPlan& plan,
                int epoch, int b, int batches) {
  const TrainConfig& config = r.config;
  const auto [p, pb] = plan.batches[b];
  const Part& part = r.parts[p];
  const std::string where = "epoch " + std::to_string(epoch + 1) + ", batch " + std::to_string(b + 1);
  // This rank's share of the global batch; augmentation draws from the samples' global positions.
  const int64_t first = int64_t(pb) * config.batch_size + int64_t(r.comm.rank()) * r.local_batch;
  const std::vector<SampleRef>& order = plan.orders[p];
  const std::vector<SampleRef> refs(order.begin() + first, order.begin() + first + r.local_batch);
  const Batch batch =
      ToDevice(readers[p].Read(refs, Augment{config.flip, config.shift}, config.seed, epoch, first), r.device);
  if (r.parts.size() > 1) SetCategory(r.module, part.view);
  SetLearningRate(optimizer, LearningRate(config, epoch, b, batches));
  const Normalisers normalisers = GlobalNormalisers(batch, r.comm, where);
  const Losses losses =
      ComputeLosses(Forward(r.module, batch.partial, config.mixed_precision,
                            config.decoder == "points" ? batch.points : torch::Tensor()),
                    batch, config, normalisers, {r.module.attr("centres").toTensor(), part.info.Voxel()});
  optimizer.zero_grad();
  losses.total.backward();
  // The gradients and the loss terms of the global batch: the sums of the ranks', in one collective.
  std::vector<torch::Tensor> sums;
  for (auto& parameter : r.parameters) {
    if (!parameter.grad().defined()) parameter.mutable_grad() = torch::zeros_like(parameter);
    sums.push_back(parameter.grad());
  }
  const torch::Tensor terms =
      torch::stack({losses.total.detach(), losses.occupancy.detach(), losses.keypoint_m.detach()}).to(torch::kFloat64);
  sums.push_back(terms);
  r.comm.AllReduceSum(sums, "the gradient sum at " + where);
  const double value = terms[0].item<double>();
  if (!std::isfinite(value)) {
    throw std::runtime_error("training diverged at " + where + " (loss " + std::to_string(value) +
                             "): lower --learning-rate");
  }
  optimizer.step();
  Checkpoint& state = r.state;
  state.loss_sum += value * config.batch_size;
  state.occupancy_sum += terms[1].item<double>() * config.batch_size;
  state.keypoint_sum += terms[2].item<double>() * config.batch_size;
  state.samples += config.batch_size;
}

/// A checkpoint after batch `b` every checkpoint_every batches within an epoch; it restarts `started`, the clock of
/// the epoch's seconds not yet in the state.
void CheckpointWithinEpoch(RankRun& r, const torch::optim::Adam& optimizer, int epoch, int b, int batches,
                           Clock::time_point& started) {
  const int every = r.config.checkpoint_every;
  if (every <= 0 || (b + 1) % every != 0 || b + 1 >= batches) return;
  r.state.epoch = epoch, r.state.batch = b + 1;
  r.state.seconds += Since(started), started = Clock::now();
  if (r.writer) SaveCheckpoint(r.run, r.module, optimizer, r.state);
}

/// The validation metrics of every part, each metric the mean over the parts that have it (the parts' val IoU among
/// them: what picks the best epoch; one part: its own).
void ValidateParts(RankRun& r, std::vector<SampleReader>& readers, EpochMetrics& m) {
  std::vector<EpochMetrics> per(r.parts.size(), m);
  for (size_t p = 0; p < r.parts.size(); ++p) {
    if (r.parts.size() > 1) SetCategory(r.module, r.parts[p].view);
    Validate(r.module, readers[p], r.parts[p].info, r.config, r.threads, r.device, r.comm, per[p]);
  }
  const auto mean = [&](double EpochMetrics::*field) {
    double sum = 0;
    int n = 0;
    for (const EpochMetrics& e : per) {
      if (std::isfinite(e.*field)) sum += e.*field, ++n;
    }
    m.*field = n ? sum / n : std::nan("");
  };
  for (double EpochMetrics::*field : {&EpochMetrics::val_loss, &EpochMetrics::val_iou, &EpochMetrics::val_visible_iou,
                                      &EpochMetrics::val_fscore, &EpochMetrics::val_chamfer_mm,
                                      &EpochMetrics::val_keypoint_mm}) {
    mean(field);
  }
}

/// The end of `epoch`: its metrics (validation included), best/ when it is the best so far, the checkpoint and
/// metrics.csv.
EpochMetrics EndEpoch(RankRun& r, torch::optim::Adam& optimizer, std::vector<SampleReader>& val_readers, int epoch,
                      int batches, Clock::time_point started) {
  Checkpoint& state = r.state;
  EpochMetrics m;
  m.epoch = epoch + 1;
  m.learning_rate = LearningRate(r.config, epoch, batches, batches);
  m.train_loss = state.loss_sum / std::max(1, state.samples);
  m.train_occupancy_loss = state.occupancy_sum / std::max(1, state.samples);
  m.train_keypoint_m = state.keypoint_sum / std::max(1, state.samples);
  ValidateParts(r, val_readers, m);
  m.seconds = state.seconds + Since(started);
  r.result.epochs.push_back(m);
  state = Checkpoint{.epoch = epoch + 1, .best_iou = state.best_iou, .rows = r.result.epochs};
  if (!(m.val_iou <= state.best_iou)) {  // better, or the first (NaN without a val split: always the latest)
    if (r.writer) {
      fs::create_directories(r.run / "best");
      SaveModule(r.module, r.run / "best" / "model.pt");
      WriteFileAtomic(r.run / "best" / "epoch.json",
                      nlohmann::json{{"epoch", m.epoch}, {"metrics", RowJson(m)}}.dump() + "\n");
    }
    if (std::isfinite(m.val_iou)) state.best_iou = m.val_iou;
  }
  if (r.writer) {
    SaveCheckpoint(r.run, r.module, optimizer, state);
    WriteFileAtomic(r.run / "metrics.csv", Csv(r.result.epochs));
  }
  return m;
}

/// The run on this rank: its start (new or resumed), rank 0's weights to every rank, then the epochs.
TrainResult TrainOn(Communicator& comm, const TrainConfig& config, const ProgressCallback& progress,
                    const std::function<void(const EpochMetrics&)>& on_epoch) {
  RankRun r = OpenRun(comm, config);
  nlohmann::json settings = RunSettings(config, r.parts.front().info.Checksum());
  if (r.parts.size() > 1) {  // the joint datasets, by category and checksum (their paths may move, as `dataset`'s)
    settings["joint"] = nlohmann::json::array();
    for (size_t p = 1; p < r.parts.size(); ++p) {
      settings["joint"].push_back({{"category", r.parts[p].info.category},
                                   {"dataset_checksum", r.parts[p].info.Checksum()}});
    }
  }
  const bool resumed = StartOrResume(r, settings);
  // Every rank has checked the run folder before rank 0 writes to it.
  comm.Barrier("the start of training");
  if (!resumed && r.writer) WriteRunJson(r, settings);
  r.module.train();
  r.result.parameters = ParameterCount(r.module);
  r.parameters = Parameters(r.module);
  comm.Broadcast(r.parameters, "the broadcast of rank 0's weights");
  torch::optim::Adam optimizer(r.parameters, torch::optim::AdamOptions(config.learning_rate));
  if (r.result.resumed_at_epoch >= 0) {
    const std::string step = std::to_string(r.state.epoch) + "-" + std::to_string(r.state.batch);
    std::istringstream bytes(ReadFileBytes(r.run / "checkpoint" / ("optimizer-" + step + ".pt")));
    torch::load(optimizer, bytes, r.device);
  }
  std::vector<SampleReader> train_readers, val_readers;
  train_readers.reserve(r.parts.size()), val_readers.reserve(r.parts.size());
  for (const Part& part : r.parts) {
    train_readers.emplace_back(part.info, part.train_files, config.shuffle_files + 1);
    val_readers.emplace_back(part.info, part.val_files, 2);
  }
  const int batches = static_cast<int>(PlanEpoch(r, 0).batches.size());
  const int total = batches * config.epochs;
  r.result.epochs = r.state.rows;
  for (int epoch = r.state.epoch; epoch < config.epochs; ++epoch) {
    const EpochPlan plan = PlanEpoch(r, epoch);
    Clock::time_point started = Clock::now();
    for (int b = epoch == r.state.epoch ? r.state.batch : 0; b < batches; ++b) {
      TrainBatch(r, optimizer, train_readers, plan, epoch, b, batches);
      if (progress) progress(epoch * batches + b + 1, total);
      CheckpointWithinEpoch(r, optimizer, epoch, b, batches, started);
    }
    const EpochMetrics m = EndEpoch(r, optimizer, val_readers, epoch, batches, started);
    if (on_epoch) on_epoch(m);
  }
  // No rank leaves (rank 0's store with it) while another still needs the group.
  comm.Barrier("the end of training");
  return r.result;
}

}  // namespace

TrainResult Train(const TrainConfig& config, const ProgressCallback& progress,
                  const std::function<void(const EpochMetrics&)>& on_epoch) {
  config.Validate();
  Communicator comm(config.distributed);
  try {
    return TrainOn(comm, config, progress, on_epoch);
  } catch (const CollectiveError&) {
    throw;  // another rank stopped: the error names it
  } catch (const std::exception& error) {
    comm.ReportFailure(error.what());  // the other ranks name this one and its reason
    throw;
  }
}

namespace {

/// The value of the field `values` (R^3, C order, voxels of `voxel`) at `p` (grid frame), trilinear between the
/// voxel centres, clamped at the faces.
float Trilinear(const float* values, int R, float voxel, const Eigen::Vector3f& p) {
  int i0[3];
  float t[3];
  for (int a = 0; a < 3; ++a) {
    const float u = std::clamp(p[a] / voxel - 0.5f, 0.f, static_cast<float>(R - 1));
    i0[a] = std::min(R - 2, static_cast<int>(u));
    t[a] = u - i0[a];
  }
  float sum = 0;
  for (int c = 0; c < 8; ++c) {
    const int di = c >> 2, dj = (c >> 1) & 1, dk = c & 1;
    const float w = (di ? t[0] : 1 - t[0]) * (dj ? t[1] : 1 - t[1]) * (dk ? t[2] : 1 - t[2]);
    sum += w * values[(int64_t(i0[0] + di) * R + i0[1] + dj) * R + i0[2] + dk];
  }
  return sum;
}

/// The decode level and the collision margin of a distance model, chosen on the val split (ExportModel).
struct Decoding {
  double level_logit = 0;       ///< the surface: where the logits cross this
  double collision_margin_m = 0;  ///< the surface moved out by this contains kMarginShare of the reference's points
  std::vector<double> margins_m;  ///< the same at each of kReportedShares
  int samples = 0;
  double fscore_at_level = 0, fscore_at_zero = 0;  ///< mean val F@5mm against the reference
  bool against_label_mesh = false;  ///< the reference: the label's mesh (true) or the distance target decoded at 0
};

/// The share of the label's surface that the collision geometry must contain. 0.95 of the labels' distance target
/// (which lies the band outside the label's faces) was as safe as 0.99 of the label's mesh: the 100-shoe model's
/// margin at 0.95 of its label meshes, 1.5 mm, missed 12 of 564 true collisions on its test split, where 2.5 mm
/// missed 2 of 598 (docs/training.md).
constexpr double kMarginShare = 0.99;
/// The shares whose margins the metadata records beside the chosen one.
constexpr double kReportedShares[] = {0.9, 0.95, 0.98, 0.99, 0.995};

/// A point decoder's field over `mesh_resolution`^3 cell centres of the grid, for each sample of `features`' batch,
/// read exactly (`field`) in chunks: the field inference meshes (infer's PredictField reads the cells near its level
/// so, and upsamples the rest, whose sign alone matters).
std::vector<std::vector<float>> FineFields(torch::jit::Module& module, const c10::IValue& features, int64_t batch,
                                           int mesh_resolution, double extent_m) {
  const int64_t cells = int64_t(mesh_resolution) * mesh_resolution * mesh_resolution;
  const float cell = static_cast<float>(extent_m / mesh_resolution);
  std::vector<std::vector<float>> out(batch, std::vector<float>(cells));
  constexpr int64_t kChunk = 1 << 14;
  for (int64_t start = 0; start < cells; start += kChunk) {
    const int64_t count = std::min(kChunk, cells - start);
    torch::Tensor points = torch::empty({1, count, 3}, torch::kFloat32);
    float* xyz = points.data_ptr<float>();
    for (int64_t n = 0; n < count; ++n) {
      Eigen::Map<Eigen::Vector3f>(xyz + 3 * n) = CellCentre(start + n, mesh_resolution, cell);
    }
    // [B, count]: `field` gives every sample of the batch the same points (a batch of one runs as two: Network.cpp).
    const torch::Tensor field = module.run_method("field", features, points).toTensor().contiguous();
    for (int64_t b = 0; b < batch; ++b) {
      std::copy_n(field.data_ptr<float>() + b * count, count, out[b].data() + start);
    }
  }
  return out;
}

/// Sweeps the level over +-half a voxel in eighths, then in 32nds about the best eighth, on `module`'s (exported:
/// logits) val outputs, decoded as inference decodes them (a point decoder's field on its `mesh_resolution` grid),
/// keeping the best mean F@5mm against the label's mesh (LabelMeshSurfaces; without the scans, the labels' distance
/// target decoded at 0, which carries the band; an InputError when the scans were `required`); the margin is the kMarginShare quantile of how far that reference's
/// points lie outside the surface at that level (0 for points inside).
Decoding ChooseDecoding(torch::jit::Module& module, const DatasetInfo& info, double distance_per_logit_m,
                        int mesh_resolution, const fs::path& scans, bool required) {
  const std::vector<DatasetFile> files = info.Split("val");
  const int R = info.resolution;
  const int64_t count = info.GridCount();
  const float voxel = static_cast<float>(info.Voxel());
  const double per_voxel = info.Voxel() / distance_per_logit_m;  // logits a voxel
  std::optional<std::vector<std::vector<Eigen::Vector3f>>> meshes = LabelMeshSurfaces(info, files, scans);
  if (!meshes && required) {
    throw InputError(scans, std::nullopt,
                     "holds no label mesh and refined poses (SCAN/label/object.ply, SCAN/recon/poses_refined.txt) "
                     "for every val scan of the dataset: give --scans the folder the dataset was built from");
  }
  std::vector<std::vector<Eigen::Vector3f>> references;
  std::vector<std::vector<float>> fields;
  SampleReader reader(info, files, 1);
  const auto order = EpochOrder(files, 0, 0, 1, false);  // file order: the order of `meshes`
  torch::NoGradGuard no_grad;
  module.eval();
  for (size_t start = 0; start < order.size(); start += 8) {
    const std::vector<SampleRef> refs(order.begin() + start, order.begin() + std::min(order.size(), start + 8));
    const Batch batch = reader.Read(refs, {}, 0, 0, 0);
    if (!meshes) {
      const torch::Tensor reference = (0.5 + 0.5 * batch.distance).contiguous();
      for (size_t n = 0; n < refs.size(); ++n) {
        references.push_back(GridSurfacePoints(reference.data_ptr<float>() + n * count, R, voxel));
      }
    }
    if (mesh_resolution != R) {
      const c10::IValue features = module.run_method("features", batch.partial);
      for (auto& field : FineFields(module, features, static_cast<int64_t>(refs.size()), mesh_resolution,
                                    info.extent_m)) {
        fields.push_back(std::move(field));
      }
      continue;
    }
    const torch::Tensor logits = RunNetwork(module, batch.partial).occupancy_logits.contiguous();
    for (size_t n = 0; n < refs.size(); ++n) {
      fields.emplace_back(logits.data_ptr<float>() + n * count, logits.data_ptr<float>() + (n + 1) * count);
    }
  }
  if (meshes) references = std::move(*meshes);
  KS_THROW_UNLESS(references.size() == fields.size(), references.size(), fields.size());
  const int M = mesh_resolution;
  const float cell = static_cast<float>(info.extent_m / M);
  Decoding d;
  d.against_label_mesh = meshes.has_value();
  d.samples = static_cast<int>(fields.size());
  if (d.samples == 0) return d;
  // The mean F@5mm of each level over the samples.
  const auto mean_fscore = [&](const std::vector<double>& levels) {
    std::vector<std::vector<double>> per(fields.size(), std::vector<double>(levels.size()));
    ParallelForEach(static_cast<int>(fields.size()), ThreadCount(0), [&](int n) {
      for (size_t l = 0; l < levels.size(); ++l) {
        const auto surface = GridSurfacePoints(fields[n].data(), M, cell, static_cast<float>(levels[l]), -12.f);
        per[n][l] = CompareSurfaces(surface, references[n], kFscoreThresholdM).fscore;
      }
    });
    std::vector<double> fscore(levels.size(), 0.0);
    for (const auto& row : per)
      for (size_t l = 0; l < levels.size(); ++l) fscore[l] += row[l] / d.samples;
    return fscore;
  };
  // Eighths of a voxel, then 32nds about the best eighth: the score can peak between two eighths (the 100-shoe
  // model's F@5mm against the labels on 80 test frames: 0.896 at 0, 0.866 an eighth inward, 0.914 a 24th inward).
  std::vector<double> levels;
  for (int e = -4; e <= 4; ++e) levels.push_back(e * per_voxel / 8);
  std::vector<double> fscore = mean_fscore(levels);
  d.fscore_at_zero = fscore[levels.size() / 2];
  const double coarse = levels[std::max_element(fscore.begin(), fscore.end()) - fscore.begin()];
  std::vector<double> fine;
  for (const int e : {-3, -2, -1, 1, 2, 3}) fine.push_back(coarse + e * per_voxel / 32);
  const std::vector<double> fine_fscore = mean_fscore(fine);
  levels.insert(levels.end(), fine.begin(), fine.end());
  fscore.insert(fscore.end(), fine_fscore.begin(), fine_fscore.end());
  const size_t best = std::max_element(fscore.begin(), fscore.end()) - fscore.begin();
  d.level_logit = levels[best];
  d.fscore_at_level = fscore[best];
  std::vector<double> outside;
  for (size_t n = 0; n < fields.size(); ++n) {
    for (const Eigen::Vector3f& p : references[n]) {
      outside.push_back(std::max(0.0, (d.level_logit - Trilinear(fields[n].data(), M, cell, p)) * distance_per_logit_m));
    }
  }
  if (!outside.empty()) {
    const auto quantile = [&](double share) {
      const size_t at = std::min(outside.size() - 1, static_cast<size_t>(share * outside.size()));
      std::nth_element(outside.begin(), outside.begin() + at, outside.end());
      return outside[at];
    };
    d.collision_margin_m = quantile(kMarginShare);
    for (const double share : kReportedShares) d.margins_m.push_back(quantile(share));
  }
  return d;
}

}  // namespace

namespace {

/// ExportModel, whose reading of run.json and best/epoch.json may throw nlohmann's exceptions.
std::string ExportRun(const fs::path& run, const fs::path& out, bool last, const fs::path& scans,
                      const std::string& category) {
  const fs::path run_json = run / "run.json";
  if (!fs::exists(run_json)) throw InputError(run, std::nullopt, "not a training run (no run.json)");
  nlohmann::json saved = nlohmann::json::parse(ReadFileBytes(run_json), nullptr, false);
  if (!saved.is_object() || saved.value("format", nlohmann::json()) != "keyshape-run") {
    throw InputError(run_json, std::nullopt, "not a keyshape run.json");
  }
  // A run of several categories: the one asked for stands in for the run's own dataset, grid and keypoints.
  std::optional<CategoryView> view;
  if (saved.contains("categories")) {
    std::string names;
    const nlohmann::json categories = saved["categories"];
    for (size_t c = 0; c < categories.size(); ++c) {
      const nlohmann::json& entry = categories.at(c);
      names += (names.empty() ? "" : ", ") + entry.value("category", std::string());
      if (entry.value("category", std::string()) != category) continue;
      view = CategoryView{.category = static_cast<int>(c),
                          .extent_m = entry.at("grid").at("extent_m").get<double>(),
                          .first_keypoint = JsonInt(entry.at("first_keypoint")),
                          .keypoints = static_cast<int>(entry.at("keypoint_names").size())};
      for (const char* key : {"dataset", "category", "keypoint_names", "keypoint_mirror", "grid"}) {
        saved[key] = entry.at(key);
      }
      saved["settings"]["dataset_checksum"] = entry.at("dataset_checksum");
    }
    if (!view) {
      throw InputError(run, std::nullopt,
                       "is a run of several categories (" + names + "): export one with --category NAME" +
                           (category.empty() ? "" : ", not " + category));
    }
  } else if (!category.empty() && category != saved.value("category", std::string())) {
    throw InputError(run, std::nullopt, "is a run of category " + saved.value("category", std::string()) + ", not " +
                                            category);
  }
  fs::path model_path = run / "best" / "model.pt";
  nlohmann::json epoch = nlohmann::json::object();
  if (!last && fs::exists(model_path)) {
    epoch = nlohmann::json::parse(ReadFileBytes(run / "best" / "epoch.json"), nullptr, false);
  } else {
    const Checkpoint state = LoadState(run);
    model_path = run / "checkpoint" / ("model-" + std::to_string(state.epoch) + "-" + std::to_string(state.batch) + ".pt");
    if (!state.rows.empty()) epoch = {{"epoch", state.rows.back().epoch}, {"metrics", RowJson(state.rows.back())}};
  }
  if (!fs::exists(model_path)) throw InputError(run, std::nullopt, "holds no trained model yet");
  torch::jit::Module module = torch::jit::load(model_path.string(), torch::Device(torch::kCPU));
  module.eval();
  if (view) SetCategory(module, *view);
  const nlohmann::json settings = saved.value("settings", nlohmann::json::object());
  // The target as the run's settings name it (runs before the distance target: occupancy).
  const std::string target = settings.value("target", "occupancy");
  const std::string decoder = settings.value("decoder", "grid");
  if (target == "distance") {
    // The head learnt the distance over the truncation: scaled into logits whose sigmoid is 0.5 on the surface.
    torch::NoGradGuard no_grad;
    module.attr(ShapeHead(decoder) + "_w").toTensor().mul_(kDistanceLogitScale);
    module.attr(ShapeHead(decoder) + "_b").toTensor().mul_(kDistanceLogitScale);
  }
  const nlohmann::json grid = saved.value("grid", nlohmann::json::object());
  // The decode level and the collision margin, on the val split of the run's dataset when it is still there.
  nlohmann::json decode = {{"level_logit", 0.0}, {"collision_margin_m", nullptr}};
  const fs::path dataset = saved.value("dataset", "");
  std::optional<DatasetInfo> info;  // read once: its checksum says whether it is still the run's
  if (target == "distance" && fs::exists(dataset / "dataset.json")) info = ReadDatasetInfo(dataset);
  if (target != "distance") {
    decode["chosen_on"] = "not chosen: an occupancy model decodes at probability 0.5";
  } else if (!info || info->Checksum() != settings.value("dataset_checksum", "")) {
    decode["chosen_on"] = "not chosen: the run's dataset is no longer where it was trained (" + dataset.string() + ")";
  } else {
    const double distance_per_logit_m = grid.value("distance_truncation_m", 0.0) / kDistanceLogitScale;
    const Decoding chosen = ChooseDecoding(module, *info, distance_per_logit_m,
                                           decoder == "points" ? kPointMeshScale * info->resolution : info->resolution,
                                           scans.empty() ? dataset.parent_path() / "scans" : scans, !scans.empty());
    nlohmann::json margins = nlohmann::json::object();  // share -> margin
    for (size_t k = 0; k < chosen.margins_m.size(); ++k) {
      char share[16];
      std::snprintf(share, sizeof share, "%g", kReportedShares[k]);
      margins[share] = chosen.margins_m[k];
    }
    if (chosen.samples == 0) {
      decode["chosen_on"] = "not chosen: the dataset's val split is empty";
    } else {
      decode = {{"level_logit", chosen.level_logit},
                {"level_m", chosen.level_logit * distance_per_logit_m},
                {"collision_margin_m", chosen.collision_margin_m},
                {"margin_share", kMarginShare},
                {"margins_m", margins},
                {"val_fscore_5mm_at_level", chosen.fscore_at_level},
                {"val_fscore_5mm_at_zero", chosen.fscore_at_zero},
                {"against", chosen.against_label_mesh ? "label mesh" : "label distance target"},
                {"chosen_on", "the val split (" + std::to_string(chosen.samples) + " samples) against " +
                                  (chosen.against_label_mesh
                                       ? std::string("the label's mesh (label/object.ply of each scan)")
                                       : std::string("the labels' distance target decoded at 0 (the scans' label "
                                                     "meshes were not found), whose surface lies the band outside")) +
                                  ": the level of the best mean F@5mm over +-half a voxel, in eighths and then "
                                  "32nds; the margin that puts " +
                                  std::to_string(std::lround(100 * kMarginShare)) + " % of that surface inside"}};
    }
  }
  nlohmann::json metrics = nlohmann::json::object();
  if (epoch.contains("metrics")) {
    const EpochMetrics m = RowFrom(epoch["metrics"]);
    metrics = {{"epoch", m.epoch},           {"val_iou", m.val_iou},
               {"val_visible_iou", m.val_visible_iou}, {"val_fscore_5mm", m.val_fscore},
               {"val_chamfer_mm", m.val_chamfer_mm},   {"val_keypoint_mm", m.val_keypoint_mm}};
  }
  const nlohmann::json meta = {
      {"format", "keyshape-model"},
      {"version", 1},
      {"keyshape_version", KEYSHAPE_VERSION},
      {"category", saved.value("category", "")},
      {"keypoint_names", saved.value("keypoint_names", nlohmann::json::array())},
      {"keypoint_mirror",
       saved.value("keypoint_mirror", KeypointMirror(saved.value("keypoint_names", std::vector<std::string>{})))},
      {"grid", grid},
      {"input", "partial: uint8 [B, R, R, R] in the viewer-centred grid (camera axes, arrays [i, j, k] along x, y, z "
                "from the grid's corner), 0 unknown, 1 free, 2 occupied"},
      {"outputs",
       {"shape logits float [B, R, R, R] (sigmoid > 0.5: the object; for the distance target, logit / "
        "target.logit_scale * target.distance_truncation_m is the distance to the surface, positive inside)",
        "keypoints float [B, K, 3], grid frame, metres", "keypoint validity logits float [B, K]"}},
      {"decoder", {{"kind", decoder},
                   {"mesh_resolution", decoder == "points" ? kPointMeshScale * grid.value("resolution", 0)
                                                           : grid.value("resolution", 0)},
                   {"query", decoder == "points" ? "query(partial, points float [B, P, 3] metres in the grid frame) -> "
                                                   "shape logits [B, P]; features(partial) and field(features, "
                                                   "points) read a fine grid in chunks"
                                                 : ""}}},
      {"decode", decode},
      {"target", {{"kind", target},
                  {"distance_band_m", grid.value("distance_band_m", 0.0)},
                  {"distance_truncation_m", grid.value("distance_truncation_m", 0.0)},
                  {"logit_scale", kDistanceLogitScale}}},
      // The dataset by its checksum, and by its path relative to the run folder: nothing of the training machine.
      {"dataset", {{"path_from_run", fs::path(saved.value("dataset", "")).lexically_relative(fs::absolute(run)).string()},
                   {"checksum", settings.value("dataset_checksum", "")}}},
      {"settings", settings},
      {"parameters", ParameterCount(module)},
      {"metrics", metrics}};
  const std::string text = meta.dump(2);
  module.register_attribute("keyshape_metadata", c10::StringType::get(), text);
  SaveModule(module, out, {{"keyshape.json", text}});
  return text;
}

}  // namespace

std::string ExportModel(const fs::path& run, const fs::path& out, bool last, const fs::path& scans,
                        const std::string& category) {
  try {
    return ExportRun(run, out, last, scans, category);
  } catch (const nlohmann::json::exception& error) {
    throw InputError(run, std::nullopt, std::string("malformed run.json or best/epoch.json: ") + error.what());
  }
}

}  // namespace keyshape::train
