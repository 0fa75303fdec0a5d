// `keyshape train --dataset DS --out RUN` and `keyshape export RUN --out model.pt`: flags -> TrainConfig -> Train;
// ExportModel.
#include <cstdio>
#include <memory>

#include "train/Train.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

void RunTrain(train::TrainConfig config) {
  const double timeout_s = config.distributed.timeout_s;
  try {
    config.distributed = train::DistributedFromEnvironment();
  } catch (const std::invalid_argument& error) {
    throw UsageError(error.what());
  }
  config.distributed.timeout_s = timeout_s;
  ValidateFlags(config);
  const train::DistributedConfig& d = config.distributed;
  if (d.rank != 0) {  // rank 0 reports for the run; the others speak only of their own errors
    train::Train(config);
    return;
  }
  std::printf("training on %s into %s (%d epochs, batch %d", config.dataset.c_str(), config.out.c_str(), config.epochs,
              config.batch_size);
  if (d.Distributed()) std::printf(" over %d ranks, %d each", d.world_size, config.batch_size / d.world_size);
  std::printf(", %s)\n", config.device.c_str());
  std::fflush(stdout);
  train::TrainResult result;
  {
    Progress progress("train");
    result = train::Train(config, std::ref(progress), [](const train::EpochMetrics& m) {
      std::fprintf(stderr, "\n");
      std::printf("epoch %d: loss %.4f (val %.4f), val IoU %.3f (visible only %.3f), F@5mm %.3f, Chamfer %.2f mm, "
                  "keypoints %.1f mm, %.0f s\n",
                  m.epoch, m.train_loss, m.val_loss, m.val_iou, m.val_visible_iou, m.val_fscore, m.val_chamfer_mm,
                  m.val_keypoint_mm, m.seconds);
      std::fflush(stdout);
    });
  }
  if (result.resumed_at_epoch >= 0) {
    std::printf("resumed at epoch %d, batch %d\n", result.resumed_at_epoch + 1, result.resumed_at_batch);
  }
  std::printf("%lld parameters; metrics in %s/metrics.csv, model in %s/best/model.pt\n",
              static_cast<long long>(result.parameters), config.out.c_str(), config.out.c_str());
}

}  // namespace

void AddTrainCommands(CLI::App& app) {
  auto config = std::make_shared<train::TrainConfig>();
  auto& c = *config;
  CLI::App* sub = app.add_subcommand(
      "train",
      "Train the shape completer with keypoint heads on a dataset (LibTorch). Data-parallel under torchrun or srun: "
      "RANK, WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT (README \"Training on several "
      "processes\")");
  sub->add_option("--dataset", c.dataset, "Dataset folder (keyshape voxelize / dataset build)")->required();
  sub->add_option("--out", c.out, "Run folder: checkpoints, metrics.csv, best/model.pt")->required();
  sub->add_option("--epochs", c.epochs, "Passes over the train split")->check(CLI::PositiveNumber)->capture_default_str();
  sub->add_option("--batch-size", c.batch_size, "Samples per step (the global batch, divided among the ranks)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--learning-rate", c.learning_rate, "Adam's step size, decayed along a cosine")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--width", c.width, "Network channels at full resolution (a multiple of 4)")->capture_default_str();
  sub->add_option("--levels", c.levels, "Network resolutions (R must divide by 2^(levels-1))")->capture_default_str();
  sub->add_option("--upsample", c.upsample, "Up a level: transposed (2x2x2 stride-2 convolution) or nearest (+ 3x3x3)")
      ->check(CLI::IsMember({"transposed", "nearest"}))
      ->capture_default_str();
  sub->add_option("--soft-iou", c.soft_iou_weight, "Weight of the soft-IoU loss term (0: weighted BCE alone)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--keypoint-weight", c.keypoint_weight, "Weight of the keypoints' L1 loss, per metre")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--pos-weight", c.pos_weight, "BCE weight of occupied voxels (0: sqrt(empty/occupied) per batch)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("!--no-flip", c.flip, "Do not mirror samples left-right (categories whose keypoints have a side)");
  sub->add_option("--shift", c.shift, "Shift samples by up to this many voxels per axis (0: no shifts)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--shuffle-files", c.shuffle_files, "Sample files shuffled together (held decoded in memory)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--checkpoint-every", c.checkpoint_every, "Batches between checkpoints (and one per epoch)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--max-batches", c.max_batches, "Stop each epoch after this many batches (0: the whole split)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--threads", c.threads, "Threads (0: one per core)")->check(CLI::NonNegativeNumber);
  sub->add_option("--seed", c.seed, "Seed of the initial weights, the order and the augmentation")->capture_default_str();
  sub->add_flag("--resume", c.resume, "Continue the run in --out from its last checkpoint");
  sub->add_option("--device", c.device, "cpu, or cuda with a CUDA-enabled LibTorch (each rank: GPU LOCAL_RANK)")
      ->check(CLI::IsMember({"cpu", "cuda"}))
      ->capture_default_str();
  sub->add_flag("--mixed-precision", c.mixed_precision,
                "CUDA: bfloat16 autocast for the network (weights stay float32)");
  sub->add_option("--dist-timeout", c.distributed.timeout_s,
                  "Data-parallel runs: seconds a rank may wait for the others (rendezvous, each collective)")
      ->check(kPositive)
      ->capture_default_str();
  sub->callback([config] { RunTrain(*config); });

  struct ExportFlags {
    std::string run, out;
    bool last = false;
  };
  auto flags = std::make_shared<ExportFlags>();
  CLI::App* ex = app.add_subcommand("export", "Write a run's model as a TorchScript archive with its metadata");
  ex->add_option("RUN", flags->run, "Run folder (keyshape train --out)")->required();
  ex->add_option("--out", flags->out, "model.pt to write")->required();
  ex->add_flag("--last", flags->last, "The last epoch's model instead of the best validation IoU's");
  ex->callback([flags] {
    train::ExportModel(flags->run, flags->out, flags->last);
    std::printf("wrote %s (python: torch.jit.load('%s'); metadata in .keyshape_metadata)\n", flags->out.c_str(),
                flags->out.c_str());
  });
}

}  // namespace keyshape::cli
