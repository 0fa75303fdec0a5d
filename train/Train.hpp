#pragma once
/// `keyshape train` and `keyshape export`: fit the shape completer with keypoint heads on a keyshape dataset, with
/// LibTorch on the CPU, and export it as a TorchScript archive with its metadata inside.
///
/// RUN/ holds run.json (settings and the dataset's checksum), checkpoint/ (model.pt, optimizer.pt, state.json;
/// replaced as a whole, atomically), best/model.pt (the epoch with the best validation IoU) and metrics.csv (one
/// row per epoch). This header does not include LibTorch.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "datasets/Progress.hpp"

namespace keyshape::train {

struct TrainConfig {
  std::filesystem::path dataset;
  std::filesystem::path out;      ///< the run folder
  int epochs = 20;
  int batch_size = 8;
  double learning_rate = 1e-3;    ///< Adam's, decayed along a cosine to final_lr_share of it by the last epoch
  double final_lr_share = 0.05;
  int width = 8;                  ///< network channels at full resolution
  int levels = 4;                 ///< network resolutions
  std::string upsample = "transposed";  ///< up a level: "transposed" (2x2x2 stride 2) or "nearest" (+ 3x3x3 conv)
  double soft_iou_weight = 0;     ///< > 0: add a soft-IoU term (weight 1 collapsed to "all occupied" on a small
                                  ///< analytic dataset: off by default)
  double keypoint_weight = 10.0;  ///< per metre of L1 keypoint error
  double validity_weight = 0.1;   ///< BCE of the keypoint validity logits
  double pos_weight = 0;          ///< BCE weight of occupied voxels; 0: sqrt(empty / occupied) of each batch
  bool flip = true;               ///< augment: mirror across the grid's x (left-right in the image) half the time
  int shift = 2;                  ///< augment: shift the grids by up to this many voxels per axis (0: none)
  int shuffle_files = 16;         ///< sample files shuffled together (memory: this many decoded files)
  int checkpoint_every = 100;     ///< batches between checkpoints within an epoch (and one at every epoch's end)
  int max_batches = 0;            ///< > 0: stop each epoch after this many batches (quick runs)
  int threads = 0;                ///< 0: one per core
  uint64_t seed = 0;
  bool resume = false;            ///< continue RUN from its checkpoint (settings must match)
  std::string device = "cpu";

  void Validate() const;
};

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
/// Returns the metadata.
std::string ExportModel(const std::filesystem::path& run, const std::filesystem::path& out, bool last = false);

}  // namespace keyshape::train
