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
  std::printf("training on %s", config.dataset.c_str());
  for (const auto& joint : config.joint) std::printf(" and %s", joint.c_str());
  std::printf(" into %s (%d epochs, batch %d", config.out.c_str(), config.epochs, config.batch_size);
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
      "RANK, WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT (docs/training.md, \"Training on several "
      "processes\")");
  AddSettings(sub, c);
  sub->add_option("--joint", c.joint,
                  "Also train on these datasets, each of another category: one network for several categories, the "
                  "category an input (export --category writes one; docs/training.md)");
  sub->callback([config] { RunTrain(*config); });

  struct ExportFlags {
    std::string run, out, scans, category;
    bool last = false;
  };
  auto flags = std::make_shared<ExportFlags>();
  CLI::App* ex = app.add_subcommand("export", "Write a run's model as a TorchScript archive with its metadata");
  ex->add_option("RUN", flags->run, "Run folder (keyshape train --out)")->required();
  ex->add_option("--out", flags->out, "model.pt to write")->required();
  ex->add_flag("--last", flags->last, "The last epoch's model instead of the best validation IoU's");
  ex->add_option("--scans", flags->scans,
                 "The dataset's scan folders, whose label meshes choose a distance model's decode level (default: "
                 "the folder scans beside the dataset)");
  ex->add_option("--category", flags->category,
                 "A run of several categories (train --joint): the category whose model to write");
  ex->callback([flags] {
    train::ExportModel(flags->run, flags->out, flags->last, flags->scans, flags->category);
    std::printf("wrote %s (python: torch.jit.load('%s'); metadata in .keyshape_metadata)\n", flags->out.c_str(),
                flags->out.c_str());
  });
}

}  // namespace keyshape::cli
