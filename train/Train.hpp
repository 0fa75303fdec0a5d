#pragma once
/// `keyshape train` and `keyshape export`: fit the shape completer with keypoint heads on a keyshape dataset, with
/// LibTorch, and export it as a TorchScript archive with its metadata inside.
///
/// RUN/ holds run.json (settings and the dataset's checksum), checkpoint/ (model.pt, optimizer.pt, state.json;
/// replaced as a whole, atomically), best/model.pt (the epoch with the best validation IoU) and metrics.csv (one
/// row per epoch). This header does not include LibTorch.
///
/// Data-parallel training: several processes ("ranks", PyTorch's launch conventions: RANK, WORLD_SIZE, MASTER_ADDR,
/// MASTER_PORT as torchrun sets them) each take a disjoint share of every global batch, and their gradients are
/// summed over PyTorch's c10d runtime (Gloo). The losses are normalised over the global batch, so W ranks compute the
/// gradients of one rank with the same --batch-size. Rank 0 alone writes the run folder (a shared file system when
/// the ranks are on several machines); resume works with any number of ranks.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "datasets/Progress.hpp"
#include "datasets/Settings.hpp"

namespace keyshape::train {

/// Where this process stands in a data-parallel run. The default is a run of one process.
struct DistributedConfig {
  int rank = 0;
  int world_size = 1;
  int local_rank = 0;               ///< among the ranks on this machine: the CUDA device it uses
  int local_world_size = 1;         ///< ranks on this machine: the default threads are the cores shared among them
  std::string master_addr;          ///< rank 0's host: it serves the rendezvous store (TCPStore) on master_port
  int master_port = 29500;
  bool agent_store = false;         ///< torchrun's agent serves the store (TORCHELASTIC_USE_AGENT_STORE): all connect
  int restart_count = 0;            ///< torchrun's TORCHELASTIC_RESTART_COUNT: keys of a restarted group stay apart
  std::string socket_interface;     ///< GLOO_SOCKET_IFNAME: the network interface Gloo binds (empty: by address)
  double timeout_s = 300;           ///< rendezvous and every collective: a rank silent this long is an error

  bool Distributed() const { return world_size > 1; }
  void Validate() const;
};

/// The run's place from the environment, as torchrun and docs/training.md's Slurm script set it: RANK, WORLD_SIZE,
/// LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT (and torchrun's TORCHELASTIC_*, GLOO_SOCKET_IFNAME). None of them
/// set: one process. Throws std::invalid_argument naming the variable that is missing or malformed.
DistributedConfig DistributedFromEnvironment();

struct TrainConfig {
  std::filesystem::path dataset;
  /// One network for several categories: these datasets, each of a category of its own, are trained beside
  /// `dataset` (`keyshape train --joint DS`). The category is an input of the network (one-hot planes); every batch
  /// is of one category; the best epoch is the one of the best mean val IoU over the categories; `keyshape export
  /// --category NAME` writes one category's model. Their checksums join the run's settings.
  std::vector<std::filesystem::path> joint;
  std::filesystem::path out;      ///< the run folder
  int epochs = 20;
  int batch_size = 8;             ///< the global batch: divided among the ranks of a data-parallel run
  double learning_rate = 1e-3;    ///< Adam's, decayed along a cosine to final_lr_share of it by the last epoch
  double final_lr_share = 0.05;
  int width = 8;                  ///< network channels at full resolution
  int levels = 4;                 ///< network resolutions
  std::string upsample = "transposed";  ///< up a level: "transposed" (2x2x2 stride 2) or "nearest" (+ 3x3x3 conv)
  /// What the shape head learns: "distance", the dataset's hybrid distance target (a weighted L1 on its value over
  /// the truncation, clamped to [-1, 1]), or "occupancy" (weighted BCE on the occupancy).
  std::string target = "distance";
  double distance_band_weight = 4.0;  ///< distance target: extra weight of voxels within the truncation
  /// The shape head: "grid", a 1x1x1 convolution at the voxels, trained at the voxel centres; or "points", the point
  /// decoder (train/internal/Network.hpp), trained at the dataset's points and read at any point (infer extracts
  /// its mesh on a finer grid; the default: F@5mm 0.672 -> 0.788 against the truth on the demo's test split,
  /// docs/evaluation.md). Points need the distance target.
  std::string decoder = "points";
  double soft_iou_weight = 0;     ///< > 0: add a soft-IoU term (weight 1 collapsed to "all occupied" on a small
                                  ///< analytic dataset: off by default)
  double keypoint_weight = 10.0;  ///< per metre of L1 keypoint error
  double validity_weight = 0.1;   ///< BCE of the keypoint validity logits
  /// The keypoint heatmaps' KL divergence from a Gaussian of kHeatmapSigmaVoxels around each labelled keypoint, per
  /// valid keypoint (0: integral regression alone)
  double heatmap_weight = 0.1;
  double pos_weight = 0;          ///< BCE weight of occupied voxels; 0: sqrt(empty / occupied) of each batch
  bool flip = true;               ///< augment: mirror across the grid's x (left-right in the image) half the time
  int shift = 2;                  ///< augment: shift the grids by up to this many voxels per axis (0: none)
  int shuffle_files = 16;         ///< sample files shuffled together (memory: this many decoded files)
  int checkpoint_every = 100;     ///< batches between checkpoints within an epoch (and one at every epoch's end)
  int max_batches = 0;            ///< > 0: stop each epoch after this many batches (quick runs)
  int threads = 0;                ///< 0: one per core (shared among the ranks on this machine)
  uint64_t seed = 0;
  bool resume = false;            ///< continue RUN from its checkpoint (settings must match)
  std::string device = "cpu";     ///< "cpu", or "cuda" with a CUDA-enabled LibTorch (rank r: GPU LOCAL_RANK)
  bool mixed_precision = false;   ///< CUDA: autocast to bfloat16 (the weights and Adam stay float32)
  DistributedConfig distributed;

  /// Every setting once (datasets/Settings.hpp): the run's settings in run.json (what --resume checks, and what the
  /// exported model's metadata records) are the fingerprinted ones; `keyshape train`'s flags are the ones with a flag.
  /// A new setting is added here and nowhere else.
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    constexpr SettingCheck kPositive = SettingCheck::kPositive, kNonNegative = SettingCheck::kNonNegative;
    v(Setting{.key = "dataset", .flag = "--dataset", .help = "Dataset folder (keyshape voxelize / dataset build)",
              .fingerprint = false, .required = true, .show_default = false},
      c.dataset);
    v(Setting{.key = "out", .flag = "--out", .help = "Run folder: checkpoints, metrics.csv, best/model.pt",
              .fingerprint = false, .required = true, .show_default = false},
      c.out);
    v(Setting{.key = "epochs", .flag = "--epochs", .help = "Passes over the train split", .check = kPositive}, c.epochs);
    v(Setting{.key = "batch_size", .flag = "--batch-size",
              .help = "Samples per step (the global batch, divided among the ranks)", .check = kPositive},
      c.batch_size);
    v(Setting{.key = "learning_rate", .flag = "--learning-rate", .help = "Adam's step size, decayed along a cosine",
              .check = kPositive},
      c.learning_rate);
    v(Setting{.key = "final_lr_share", .help = "The learning rate at the last epoch, as a share of the first"},
      c.final_lr_share);
    v(Setting{.key = "width", .flag = "--width", .help = "Network channels at full resolution (a multiple of 4)"},
      c.width);
    v(Setting{.key = "levels", .flag = "--levels", .help = "Network resolutions (R must divide by 2^(levels-1))"},
      c.levels);
    v(Setting{.key = "upsample", .flag = "--upsample",
              .help = "Up a level: transposed (2x2x2 stride-2 convolution) or nearest (+ 3x3x3)",
              .choices = {"transposed", "nearest"}},
      c.upsample);
    v(Setting{.key = "target", .flag = "--target",
              .help = "Shape target: distance (the dataset's truncated hybrid distance) or occupancy",
              .choices = {"distance", "occupancy"}},
      c.target);
    v(Setting{.key = "decoder", .flag = "--decoder",
              .help = "Shape head: grid (at the voxels) or points (trilinear features at any point, an MLP; needs "
                      "--target distance)",
              .choices = {"grid", "points"}},
      c.decoder);
    v(Setting{.key = "distance_band_weight", .flag = "--distance-band-weight",
              .help = "Distance target: extra L1 weight of voxels within the truncation band", .check = kNonNegative,
              .added_later = true},
      c.distance_band_weight);
    v(Setting{.key = "soft_iou_weight", .flag = "--soft-iou",
              .help = "Weight of the soft-IoU loss term (0: weighted BCE alone)", .check = kNonNegative},
      c.soft_iou_weight);
    v(Setting{.key = "keypoint_weight", .flag = "--keypoint-weight",
              .help = "Weight of the keypoints' L1 loss, per metre", .check = kNonNegative},
      c.keypoint_weight);
    v(Setting{.key = "validity_weight", .help = "Weight of the keypoint validity loss"}, c.validity_weight);
    v(Setting{.key = "heatmap_weight", .flag = "--heatmap-weight",
              .help = "Weight of the keypoint heatmaps' loss: their KL divergence from a Gaussian of one voxel around "
                      "each labelled keypoint (0: the keypoints' L1 alone)",
              .check = kNonNegative},
      c.heatmap_weight);
    v(Setting{.key = "pos_weight", .flag = "--pos-weight",
              .help = "BCE weight of occupied voxels (0: sqrt(empty/occupied) per batch)", .check = kNonNegative},
      c.pos_weight);
    v(Setting{.key = "flip", .flag = "!--no-flip",
              .help = "Do not mirror samples left-right (categories whose keypoints have a side)"},
      c.flip);
    v(Setting{.key = "shift", .flag = "--shift",
              .help = "Shift samples by up to this many voxels per axis (0: no shifts)", .check = kNonNegative},
      c.shift);
    v(Setting{.key = "shuffle_files", .flag = "--shuffle-files",
              .help = "Sample files shuffled together (held decoded in memory)", .check = kPositive},
      c.shuffle_files);
    v(Setting{.key = "checkpoint_every", .flag = "--checkpoint-every",
              .help = "Batches between checkpoints (and one per epoch)", .check = kNonNegative, .fingerprint = false},
      c.checkpoint_every);
    v(Setting{.key = "max_batches", .flag = "--max-batches",
              .help = "Stop each epoch after this many batches (0: the whole split)", .check = kNonNegative,
              .show_default = false},
      c.max_batches);
    v(ThreadsSetting("threads"), c.threads);
    v(Setting{.key = "seed", .flag = "--seed", .help = "Seed of the initial weights, the order and the augmentation"},
      c.seed);
    v(Setting{.key = "resume", .flag = "--resume", .help = "Continue the run in --out from its last checkpoint",
              .fingerprint = false},
      c.resume);
    v(Setting{.key = "device", .flag = "--device",
              .help = "cpu, or cuda with a CUDA-enabled LibTorch (each rank: GPU LOCAL_RANK)",
              .choices = {"cpu", "cuda"}, .fingerprint = false},
      c.device);
    v(Setting{.key = "mixed_precision", .flag = "--mixed-precision",
              .help = "CUDA: bfloat16 autocast for the network (weights stay float32)", .fingerprint = false},
      c.mixed_precision);
    v(Setting{.key = "dist_timeout_s", .flag = "--dist-timeout",
              .help = "Data-parallel runs: seconds a rank may wait for the others (rendezvous, each collective)",
              .check = kPositive, .fingerprint = false},
      c.distributed.timeout_s);
  }
};

/// The distance target's logits: the shape head learns the distance over its truncation, and export multiplies it
/// by this, so that sigmoid(logit) is 0.5 on the surface and under 0.0025 (above 0.9975) a truncation outside
/// (inside) it.
inline constexpr double kDistanceLogitScale = 6.0;

/// The spread of the keypoint heatmaps' target (TrainConfig::heatmap_weight), in voxels.
inline constexpr double kHeatmapSigmaVoxels = 1.0;

/// A point decoder's mesh is extracted on a grid this many times finer than its input (64^3 at R = 32: F@5mm 0.788 against
/// the truth on the demo's test split, where 128^3 gave 0.769 at eight times the cost, docs/evaluation.md).
inline constexpr int kPointMeshScale = 2;

/// run.json's "settings", what a resumed run must share with the run it continues and what the exported model's
/// metadata records: the dataset's checksum and the fingerprinted settings of TrainConfig::Visit, as JSON text.
std::string RunSettingsJson(const TrainConfig& config, const std::string& dataset_checksum);

/// One row of metrics.csv.
struct EpochMetrics {
  int epoch = 0;
  double learning_rate = 0;
  double train_loss = 0, train_occupancy_loss = 0, train_keypoint_m = 0;
  double val_loss = 0;
  double val_iou = 0;            ///< mean over samples, threshold 0.5
  double val_visible_iou = 0;    ///< the observed voxels alone (the visible-only baseline)
  double val_fscore = 0;         ///< at 5 mm, surfaces as marching cubes of the grids at 0.5
  double val_chamfer_mm = 0;
  double val_keypoint_mm = 0;    ///< mean over valid keypoints
  double seconds = 0;

  static std::string CsvHeader();
  std::string CsvRow() const;
  /// The inverse of CsvRow. Throws std::invalid_argument on a row of other fields.
  static EpochMetrics ParseCsvRow(const std::string& row);
};

struct TrainResult {
  std::vector<EpochMetrics> epochs;  ///< every epoch of the run, resumed ones included
  int64_t parameters = 0;
  int resumed_at_epoch = -1;         ///< -1: a fresh run
  int resumed_at_batch = 0;
};

/// Trains per `config`. Progress counts batches of the whole run. `on_epoch` is called after each epoch's
/// validation. Throws InputError for a bad dataset, or a run folder holding another run (without --resume: any run).
TrainResult Train(const TrainConfig& config, const ProgressCallback& progress = {},
                  const std::function<void(const EpochMetrics&)>& on_epoch = {});

/// Writes RUN's best (or last) model as a TorchScript archive with its metadata: a JSON string attribute
/// `keyshape_metadata` and the same text as the archive's extra file `keyshape.json` (grid, input encoding,
/// outputs, keypoint names, category, dataset checksum, keyshape version, the epoch and its metrics).
/// A distance model's decode level and collision margin are chosen on the val split against each scan's label mesh
/// under `scans` (empty: the dataset's sibling folder `scans`), or, where those are absent, against the labels'
/// distance target; a `scans` given that lacks them is an InputError. A run of several categories (TrainConfig::joint)
/// exports one of them, `category`, as a model of that category alone: its grid, keypoints and val split (an
/// InputError naming the run's categories without one). Returns the metadata.
std::string ExportModel(const std::filesystem::path& run, const std::filesystem::path& out, bool last = false,
                        const std::filesystem::path& scans = {}, const std::string& category = {});

}  // namespace keyshape::train
