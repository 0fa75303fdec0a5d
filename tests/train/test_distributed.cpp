// Data-parallel keyshape train on loopback, as torchrun starts it (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT): two
// ranks train the model of one rank with the same global batch; a killed rank makes the other fail naming it, and
// the run resumes on another number of ranks; a rank's own error is quoted by the other.

#include <gtest/gtest.h>

#include <csignal>
#include <cstdlib>
#include <sstream>
#include <thread>

#include <torch/script.h>

#include "datasets/AtomicFile.hpp"
#include "datasets/Dataset.hpp"
#include "tests/common/Fixtures.hpp"
#include "tests/common/SyntheticDataset.hpp"
#include "train/Train.hpp"
#include "train/internal/Loader.hpp"
#include "train/internal/Network.hpp"

namespace keyshape::train {
namespace {
namespace fs = std::filesystem;
using std::chrono::seconds;

std::vector<std::string> TrainFlags(const fs::path& dataset, const fs::path& out, int threads) {
  return {KEYSHAPE_BINARY, "train", "--dataset", dataset.string(), "--out", out.string(), "--epochs", "2",
          "--batch-size", "4", "--width", "4", "--levels", "3", "--learning-rate", "0.003",
          "--threads", std::to_string(threads), "--checkpoint-every", "3", "--resume", "--dist-timeout", "60",
          "--seed", std::to_string(test::TestSeed(0))};
}

std::vector<std::string> RankEnv(int rank, int world, int port) {
  return {"RANK=" + std::to_string(rank), "WORLD_SIZE=" + std::to_string(world), "LOCAL_RANK=" + std::to_string(rank),
          "LOCAL_WORLD_SIZE=" + std::to_string(world), "MASTER_ADDR=127.0.0.1", "MASTER_PORT=" + std::to_string(port)};
}

std::vector<EpochMetrics> Metrics(const fs::path& run) {
  std::istringstream lines(ReadFileBytes(run / "metrics.csv"));
  std::vector<EpochMetrics> rows;
  std::string line;
  std::getline(lines, line);  // header
  while (std::getline(lines, line)) rows.push_back(EpochMetrics::ParseCsvRow(line));
  return rows;
}

/// The largest differences between the outputs of two checkpoints on the dataset's first samples: occupancy
/// probability, keypoints in mm. (Not the weights: Adam moves a weight whose gradient is rounding noise, a conv bias
/// under group normalisation, by the learning rate whatever the noise's size, and the output does not see it.)
std::pair<double, double> OutputDifference(const fs::path& dataset, const fs::path& a, const fs::path& b) {
  const DatasetInfo info = ReadDatasetInfo(dataset);
  SampleReader reader(info, info.files, 1);
  const Batch batch = reader.Read({{0, 0}, {0, 1}, {0, 2}, {0, 3}}, {}, 0, 0, 0);
  torch::jit::Module ma = torch::jit::load(a.string()), mb = torch::jit::load(b.string());
  torch::NoGradGuard no_grad;
  const NetworkOutput oa = RunNetwork(ma, batch.partial), ob = RunNetwork(mb, batch.partial);
  return {(torch::sigmoid(oa.occupancy_logits) - torch::sigmoid(ob.occupancy_logits)).abs().max().item<double>(),
          1e3 * (oa.keypoints - ob.keypoints).abs().max().item<double>()};
}

void ExpectSameModel(const fs::path& dataset, const fs::path& one, const fs::path& other, const char* what) {
  const auto [probability, keypoint_mm] =
      OutputDifference(dataset, one / "checkpoint" / "model-2-0.pt", other / "checkpoint" / "model-2-0.pt");
  std::printf("%s vs 1 rank: outputs differ by at most %.2g in occupancy probability, %.2g mm in keypoints\n", what,
              probability, keypoint_mm);
  // Rounding differences grow over the steps: seed 0 3.3e-5 and 0.0015 mm, the worst of seeds 1-5 (4) 0.012 and
  // 0.71 mm (docs/development.md, Test bounds).
  EXPECT_LT(probability, 0.018) << what;
  EXPECT_LT(keypoint_mm, 1.1) << what;
}

void ExpectSameCurve(const std::vector<EpochMetrics>& one, const std::vector<EpochMetrics>& two) {
  ASSERT_EQ(one.size(), two.size());
  for (size_t e = 0; e < one.size(); ++e) {
    std::printf("epoch %zu: train loss %.6f vs %.6f (relative difference %.2g), val IoU %.4f vs %.4f\n", e + 1,
                one[e].train_loss, two[e].train_loss, std::abs(two[e].train_loss / one[e].train_loss - 1),
                one[e].val_iou, two[e].val_iou);
    // The same gradients up to float32 rounding of sums in another order (docs/training.md).
    // Seeds 0-5: at most 9e-5 relative and 0.0025 in IoU.
    EXPECT_NEAR(two[e].train_loss, one[e].train_loss, 1.4e-4 * one[e].train_loss) << "epoch " << e + 1;
    EXPECT_NEAR(two[e].val_iou, one[e].val_iou, 0.004) << "epoch " << e + 1;
    EXPECT_NEAR(two[e].val_keypoint_mm, one[e].val_keypoint_mm, 0.5) << "epoch " << e + 1;
  }
}

TEST(Distributed, TwoRanksOnLoopbackTrainTheModelOfOneRankAndAStoppedRankIsNamed) {
  const fs::path dir = test::TempDir();
  const unsigned seed = static_cast<unsigned>(test::TestSeed(0));
  testing::WriteSyntheticDataset(dir / "ds", {.files = 6, .samples_per_file = 8, .seed = seed});
  // One rank, in this process: the reference.
  TrainConfig c;
  c.dataset = dir / "ds", c.out = dir / "one", c.epochs = 2, c.batch_size = 4, c.width = 4, c.levels = 3;
  c.learning_rate = 3e-3, c.threads = 2, c.checkpoint_every = 3, c.seed = seed;
  Train(c);

  // Two ranks, one thread each, as torchrun --nproc-per-node 2 starts them.
  {
    const int port = test::FreePort();
    test::Child rank0(TrainFlags(dir / "ds", dir / "two", 1), RankEnv(0, 2, port), (dir / "rank0.log").string());
    test::Child rank1(TrainFlags(dir / "ds", dir / "two", 1), RankEnv(1, 2, port), (dir / "rank1.log").string());
    EXPECT_EQ(rank0.Wait(seconds(300)), 0) << test::ReadText(dir / "rank0.log");
    EXPECT_EQ(rank1.Wait(seconds(60)), 0) << test::ReadText(dir / "rank1.log");
  }
  ExpectSameCurve(Metrics(dir / "one"), Metrics(dir / "two"));
  ExpectSameModel(dir / "ds", dir / "one", dir / "two", "2 ranks");
  // Rank 0 alone wrote the run folder, and rank 1 said nothing.
  EXPECT_EQ(test::ReadText(dir / "rank1.log"), "");

  // Rank 1 killed after the first checkpoint: rank 0 fails within seconds, naming it; the run resumes on one rank.
  {
    const int port = test::FreePort();
    test::Child rank0(TrainFlags(dir / "ds", dir / "killed", 1), RankEnv(0, 2, port), (dir / "killed0.log").string());
    test::Child rank1(TrainFlags(dir / "ds", dir / "killed", 1), RankEnv(1, 2, port), (dir / "killed1.log").string());
    const auto deadline = std::chrono::steady_clock::now() + seconds(120);
    while (!fs::exists(dir / "killed" / "checkpoint" / "state.json") && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(rank1.Kill());
    const auto killed_at = std::chrono::steady_clock::now();
    const std::optional<int> status = rank0.Wait(seconds(50));  // well within --dist-timeout 60
    ASSERT_TRUE(status.has_value()) << "rank 0 still waits for the killed rank";
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed_at).count();
    const std::string log = test::ReadText(dir / "killed0.log");
    std::printf("rank 0 exited (status %d) %.1f s after rank 1 was killed: %s\n", *status, waited, log.c_str());
    EXPECT_NE(*status, 0);
    EXPECT_NE(*status, -SIGPIPE) << "rank 0 died of SIGPIPE writing to the killed rank";
    EXPECT_NE(log.find("rank 1 stopped"), std::string::npos) << log;
    EXPECT_NE(log.find("--resume"), std::string::npos) << log;
  }
  std::string command;
  for (const auto& a : TrainFlags(dir / "ds", dir / "killed", 2)) command += a + " ";
  ASSERT_EQ(std::system((command + "> " + (dir / "resumed.log").string() + " 2>&1").c_str()), 0)
      << test::ReadText(dir / "resumed.log");
  ExpectSameCurve(Metrics(dir / "one"), Metrics(dir / "killed"));
  ExpectSameModel(dir / "ds", dir / "one", dir / "killed", "2 ranks killed, resumed on 1");

  // A rank that fails on its own (rank 0 cannot create the run folder: a file is in the way): the other quotes it.
  test::WriteText(dir / "a-file", "");
  {
    const int port = test::FreePort();
    const auto flags = TrainFlags(dir / "ds", dir / "a-file" / "run", 1);
    test::Child rank0(flags, RankEnv(0, 2, port), (dir / "own0.log").string());
    test::Child rank1(flags, RankEnv(1, 2, port), (dir / "own1.log").string());
    EXPECT_EQ(rank0.Wait(seconds(50)), 1);
    EXPECT_EQ(rank1.Wait(seconds(50)), 1);
    const std::string log = test::ReadText(dir / "own1.log");
    EXPECT_NE(log.find("rank 0 failed: "), std::string::npos) << log;
    EXPECT_NE(log.find("Not a directory"), std::string::npos) << log;
  }
}

TEST(Distributed, TheEnvironmentIsReadAsTorchrunSetsIt) {
  const auto with = [](const std::vector<std::pair<const char*, const char*>>& variables) {
    for (const char* name : {"RANK", "WORLD_SIZE", "LOCAL_RANK", "LOCAL_WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT",
                             "TORCHELASTIC_USE_AGENT_STORE", "TORCHELASTIC_RESTART_COUNT"}) {
      unsetenv(name);
    }
    for (const auto& [name, value] : variables) setenv(name, value, 1);
    return DistributedFromEnvironment();
  };
  EXPECT_FALSE(with({}).Distributed());
  const DistributedConfig c = with({{"RANK", "3"}, {"WORLD_SIZE", "4"}, {"LOCAL_RANK", "1"}, {"LOCAL_WORLD_SIZE", "2"},
                                    {"MASTER_ADDR", "node7"}, {"MASTER_PORT", "29400"},
                                    {"TORCHELASTIC_USE_AGENT_STORE", "True"}, {"TORCHELASTIC_RESTART_COUNT", "2"}});
  EXPECT_EQ(c.rank, 3);
  EXPECT_EQ(c.world_size, 4);
  EXPECT_EQ(c.local_rank, 1);
  EXPECT_EQ(c.local_world_size, 2);
  EXPECT_EQ(c.master_addr, "node7");
  EXPECT_EQ(c.master_port, 29400);
  EXPECT_TRUE(c.agent_store);
  EXPECT_EQ(c.restart_count, 2);
  // Each malformed or missing variable is named.
  const auto message = [&](const std::vector<std::pair<const char*, const char*>>& variables) {
    try {
      with(variables);
    } catch (const std::invalid_argument& error) {
      return std::string(error.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message({{"RANK", "0"}}).find("WORLD_SIZE"), std::string::npos);
  EXPECT_NE(message({{"RANK", "2"}, {"WORLD_SIZE", "2"}}).find("RANK=2"), std::string::npos);
  EXPECT_NE(message({{"RANK", "x"}, {"WORLD_SIZE", "2"}}).find("RANK=x"), std::string::npos);
  EXPECT_NE(message({{"RANK", "0"}, {"WORLD_SIZE", "2"}}).find("MASTER_ADDR"), std::string::npos);
  EXPECT_NE(message({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}}).find("MASTER_PORT"),
            std::string::npos);
  EXPECT_NE(message({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}, {"MASTER_PORT", "70000"}}).find("65535"),
            std::string::npos);
  with({});
  // A global batch that does not divide among the ranks.
  TrainConfig t;
  t.batch_size = 5;
  t.distributed.world_size = 2, t.distributed.master_addr = "127.0.0.1";
  EXPECT_THROW(t.Validate(), std::invalid_argument);
  t.batch_size = 4;
  EXPECT_NO_THROW(t.Validate());
  t.mixed_precision = true;
  EXPECT_THROW(t.Validate(), std::invalid_argument);  // CPU
}

}  // namespace
}  // namespace keyshape::train
