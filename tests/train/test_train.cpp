// keyshape train / export: the loader's order and augmentation, learning on a small analytic dataset (the loss
// falls, validation IoU beats the visible-only baseline), a run killed at random moments resumes to the weights of
// an uninterrupted run, and Python's torch.jit.load runs the exported model to the C++ outputs.

#include <gtest/gtest.h>

#include <cstdlib>
#include <random>
#include <set>
#include <tuple>

#include <nlohmann/json.hpp>
#include <torch/script.h>

#include "datasets/AtomicFile.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/Npz.hpp"
#include "tests/common/Fixtures.hpp"
#include "tests/common/SettingChecks.hpp"
#include "tests/common/SyntheticDataset.hpp"
#include "train/Train.hpp"
#include "train/internal/Loader.hpp"
#include "train/internal/Network.hpp"

namespace keyshape::train {
namespace {
namespace fs = std::filesystem;

/// A fast configuration for the R=16 analytic dataset.
TrainConfig Tiny(const fs::path& dataset, const fs::path& out) {
  TrainConfig c;
  c.dataset = dataset;
  c.out = out;
  c.epochs = 2;
  c.batch_size = 4;
  c.width = 4;
  c.levels = 3;
  c.learning_rate = 3e-3;
  c.threads = 2;
  c.checkpoint_every = 5;
  return c;
}

TEST(Loader, EpochOrderIsAShuffledPermutationFixedBySeedAndEpoch) {
  std::vector<DatasetFile> files(5);
  for (int f = 0; f < 5; ++f) files[f].samples = 3 + f;
  const auto a = EpochOrder(files, 1, 0, 2, true), again = EpochOrder(files, 1, 0, 2, true);
  const auto other = EpochOrder(files, 1, 1, 2, true);
  std::set<std::pair<int, int>> seen;
  for (const auto& r : a) EXPECT_TRUE(seen.insert({r.file, r.index}).second);
  EXPECT_EQ(seen.size(), 25u);
  bool same = true, differs = false;
  for (size_t i = 0; i < a.size(); ++i) {
    same &= a[i].file == again[i].file && a[i].index == again[i].index;
    differs |= a[i].file != other[i].file || a[i].index != other[i].index;
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(differs);
  // Windows of two files: the first window's samples come from two files only.
  std::set<int> first_window;
  for (size_t i = 0; i < 7; ++i) first_window.insert(a[i].file);
  EXPECT_LE(first_window.size(), 2u);
  const auto plain = EpochOrder(files, 1, 0, 2, false);
  EXPECT_EQ(plain.front().file, 0);
  EXPECT_EQ(plain.back().file, 4);
}

TEST(Loader, FlipAndShiftMoveVoxelsAndKeypointsTogether) {
  const fs::path dir = test::TempDir();
  testing::WriteSyntheticDataset(dir / "ds", {.files = 2, .samples_per_file = 4});
  const DatasetInfo info = ReadDatasetInfo(dir / "ds");
  SampleReader reader(info, info.files, 2);
  const std::vector<SampleRef> refs{{0, 1}};
  const Batch plain = reader.Read(refs, {}, 0, 0, 0);
  const int R = info.resolution;
  const float voxel = static_cast<float>(info.Voxel());
  int flips = 0;
  for (int position = 0; position < 24; ++position) {
    const Batch moved = reader.Read(refs, {.flip = true, .shift = 2}, 7, 3, position);
    // Find the shift and flip by the keypoint: the bottom centre moved by whole voxels (x mirrored when flipped).
    const auto p = plain.keypoints[0][0], q = moved.keypoints[0][0];
    const int dy = static_cast<int>(std::lround((q[1] - p[1]).item<float>() / voxel));
    const int dz = static_cast<int>(std::lround((q[2] - p[2]).item<float>() / voxel));
    const float x = p[0].item<float>(), x2 = q[0].item<float>();
    const int dx_plain = static_cast<int>(std::lround((x2 - x) / voxel));
    const int dx_flip = static_cast<int>(std::lround((x2 - (static_cast<float>(info.extent_m) - x)) / voxel));
    const bool flipped = std::abs(x2 - x - dx_plain * voxel) > 1e-4f;
    const int dx = flipped ? dx_flip : dx_plain;
    flips += flipped;
    EXPECT_LE(std::max({std::abs(dx), std::abs(dy), std::abs(dz)}), 2);
    for (int i = 0; i < R; ++i)
      for (int j = 0; j < R; ++j)
        for (int k = 0; k < R; ++k) {
          const int si = i - dx, sj = j - dy, sk = k - dz;
          if (si < 0 || sj < 0 || sk < 0 || si >= R || sj >= R || sk >= R) continue;
          const int from = flipped ? R - 1 - si : si;
          ASSERT_EQ(moved.partial[0][i][j][k].item<int>(), plain.partial[0][from][sj][sk].item<int>());
          ASSERT_EQ(moved.occupancy[0][i][j][k].item<float>(), plain.occupancy[0][from][sj][sk].item<float>());
        }
    // The training points moved with the voxels: each point's target lies within the distance to its voxel's
    // centre of that voxel's target (both are distances, 1-Lipschitz), over the truncation.
    const auto points = moved.points.accessor<float, 3>();
    const auto target = moved.point_distance.accessor<float, 2>();
    const auto valid = moved.point_valid.accessor<float, 2>();
    const auto grid = moved.distance.accessor<float, 4>();
    const float per_truncation = 1.f / static_cast<float>(info.distance_truncation_m);
    int checked = 0;
    for (int n = 0; n < info.point_samples; ++n) {
      if (valid[0][n] == 0) continue;
      int c[3];
      float off = 0;
      for (int a = 0; a < 3; ++a) {
        c[a] = std::clamp(static_cast<int>(points[0][n][a] / voxel), 0, R - 1);
        off += std::pow(points[0][n][a] - (c[a] + 0.5f) * voxel, 2.f);
      }
      // Voxels shifted in from outside the grid hold no target: skip those.
      if (c[0] - dx < 0 || c[1] - dy < 0 || c[2] - dz < 0 || c[0] - dx >= R || c[1] - dy >= R || c[2] - dz >= R) continue;
      ++checked;
      ASSERT_LE(std::abs(target[0][n] - grid[0][c[0]][c[1]][c[2]]), std::sqrt(off) * per_truncation + 2e-3f) << n;
    }
    EXPECT_GT(checked, info.point_samples / 2);
  }
  EXPECT_GT(flips, 3);
  EXPECT_LT(flips, 21);
}

TEST(Loader, AFlipSwapsTheKeypointsTheDatasetMirrors) {
  const fs::path dir = test::TempDir();
  testing::WriteSyntheticDataset(dir / "ds", {.files = 1, .samples_per_file = 2});
  const DatasetInfo info = ReadDatasetInfo(dir / "ds");
  EXPECT_EQ(info.keypoint_mirror, (std::vector<int>{0, 1}));  // bottom and top centres: each its own image
  DatasetInfo sided = info;  // as if they were left_ and right_ keypoints
  sided.keypoint_mirror = {1, 0};
  SampleReader reader(info, info.files, 1), sided_reader(sided, sided.files, 1);
  int flips = 0;
  for (int position = 0; position < 16; ++position) {
    const Batch plain = reader.Read({{0, 0}}, {.flip = true}, 5, 0, position);
    const Batch swapped = sided_reader.Read({{0, 0}}, {.flip = true}, 5, 0, position);
    const bool flipped = !torch::equal(plain.partial, reader.Read({{0, 0}}, {}, 5, 0, position).partial);
    flips += flipped;
    // Unflipped the keypoints stay; flipped, the first is where the second went, and the other way round.
    EXPECT_TRUE(torch::allclose(swapped.keypoints[0][0], plain.keypoints[0][flipped ? 1 : 0])) << position;
    EXPECT_TRUE(torch::allclose(swapped.keypoints[0][1], plain.keypoints[0][flipped ? 0 : 1])) << position;
  }
  EXPECT_GT(flips, 2);
  EXPECT_LT(flips, 14);
}

TEST(Network, IsSmallAndGivesTheDocumentedShapes) {
  torch::jit::Module net = MakeNetwork({});
  EXPECT_LT(ParameterCount(net), 1'000'000);
  torch::NoGradGuard no_grad;
  for (const int batch : {1, 3}) {
    const NetworkOutput out = RunNetwork(net, torch::zeros({batch, 32, 32, 32}, torch::kUInt8));
    EXPECT_EQ(out.occupancy_logits.sizes(), (std::vector<int64_t>{batch, 32, 32, 32}));
    EXPECT_EQ(out.keypoints.sizes(), (std::vector<int64_t>{batch, 3, 3}));
    EXPECT_EQ(out.valid_logits.sizes(), (std::vector<int64_t>{batch, 3}));
    // Integral regression: keypoints are weighted means of voxel centres, inside the grid.
    EXPECT_GE(out.keypoints.min().item<float>(), 0.f);
    EXPECT_LE(out.keypoints.max().item<float>(), 0.24f);
  }
  EXPECT_THROW(MakeNetwork({.resolution = 30}), std::invalid_argument);
}

// A network of several categories reads the category as input planes: the same partial grid gives another answer
// for another category, and a network of one has no such planes (its source and parameters are as they were).
TEST(Network, ANetworkOfSeveralCategoriesReadsTheCategory) {
  for (const bool points : {false, true}) {
    SCOPED_TRACE(points);
    torch::jit::Module net = MakeNetwork({.resolution = 16, .points = points, .categories = 2});
    torch::jit::Module one = MakeNetwork({.resolution = 16, .points = points});
    EXPECT_EQ(NetworkSource({.resolution = 16, .points = points}).find("category"), std::string::npos);
    EXPECT_THROW(SetCategory(one, {}), std::invalid_argument);
    EXPECT_THROW(SetCategory(net, {.category = 2}), std::invalid_argument);
    EXPECT_THROW(SetCategory(net, {.first_keypoint = 2, .keypoints = 2}), std::invalid_argument);  // of 3
    // The first convolution reads 2 more planes (and a point decoder's MLP 2 more channels).
    EXPECT_EQ(net.attr("enc0a_w").toTensor().size(1), 4);
    EXPECT_EQ(ParameterCount(net) - ParameterCount(one), (points ? 8 * 27 * 2 + 32 * 2 : 8 * 27 * 2));
    torch::NoGradGuard no_grad;
    torch::Tensor partial = torch::ones({2, 16, 16, 16}, torch::kUInt8);
    partial.narrow(1, 4, 8).fill_(2);
    const NetworkOutput first = RunNetwork(net, partial);
    // The second category: a 0.40 m grid, and the last two of the union's three keypoints.
    SetCategory(net, {.category = 1, .extent_m = 0.40, .first_keypoint = 1, .keypoints = 2});
    const NetworkOutput second = RunNetwork(net, partial);
    EXPECT_GT((first.occupancy_logits - second.occupancy_logits).abs().max().item<float>(), 1e-4f);
    EXPECT_EQ(second.keypoints.sizes(), (std::vector<int64_t>{2, 2, 3}));
    EXPECT_EQ(second.valid_logits.sizes(), (std::vector<int64_t>{2, 2}));
    EXPECT_LE(second.keypoints.max().item<float>(), 0.40f);
    EXPECT_NEAR(net.attr("centres").toTensor().max().item<float>(), 0.40f * 15.5f / 16, 1e-6f);  // its voxel centres
    SetCategory(net, {});
    const NetworkOutput again = RunNetwork(net, partial);
    EXPECT_EQ((first.occupancy_logits - again.occupancy_logits).abs().max().item<float>(), 0.f);
    EXPECT_EQ((first.keypoints - again.keypoints).abs().max().item<float>(), 0.f);
    // A batch of one (run as two, Network.cpp) reads it too.
    EXPECT_EQ(RunNetwork(net, partial.narrow(0, 0, 1)).occupancy_logits.size(0), 1);
    // The view is saved with the module: an archive of one category's view answers as that view did.
    SetCategory(net, {.category = 1, .extent_m = 0.40, .first_keypoint = 1, .keypoints = 2});
    const fs::path archive = test::TempDir() / "view.pt";
    net.save(archive.string());
    torch::jit::Module loaded = torch::jit::load(archive.string());
    const NetworkOutput reloaded = RunNetwork(loaded, partial);
    EXPECT_EQ((reloaded.keypoints - second.keypoints).abs().max().item<float>(), 0.f);
    EXPECT_EQ((reloaded.occupancy_logits - second.occupancy_logits).abs().max().item<float>(), 0.f);
  }
}

TEST(Network, TheHeatmapLossVanishesOnItsTargetAndPullsTheMeanToTheKeypoint) {
  torch::jit::Module net = MakeNetwork({.resolution = 16, .extent_m = 0.16, .keypoints = 2, .width = 4, .levels = 3});
  const torch::Tensor centres = net.attr("centres").toTensor();  // [4096, 3], 1 cm voxels
  const double sigma = 0.01;
  const torch::Tensor keypoints = torch::tensor({0.043f, 0.071f, 0.102f, 0.12f, 0.03f, 0.05f}).reshape({1, 2, 3});
  const torch::Tensor both = torch::ones({1, 2});
  const torch::Tensor d2 = (keypoints.unsqueeze(2) - centres).pow(2).sum(-1);
  // Logits that are the target's own log-density (up to a constant): no divergence.
  const torch::Tensor exact = -d2 / (2 * sigma * sigma) + 3.0;
  EXPECT_NEAR(HeatmapDivergence(exact, keypoints, both, centres, sigma).item<double>(), 0.0, 1e-4);
  // A flat heatmap: the divergence is log(V) minus the target's entropy, per keypoint; an invalid keypoint adds
  // nothing.
  const torch::Tensor flat = torch::zeros({1, 2, 4096});
  const torch::Tensor log_target = torch::log_softmax(-d2 / (2 * sigma * sigma), 2);
  const torch::Tensor entropy = -(log_target.exp() * log_target).sum(2)[0];
  const double one = std::log(4096.0) - entropy[0].item<double>();
  EXPECT_GT(one, 3.0);
  EXPECT_NEAR(HeatmapDivergence(flat, keypoints, torch::tensor({1.f, 0.f}).reshape({1, 2}), centres, sigma)
                  .item<double>(), one, 1e-3);
  // A heatmap split between two places: descending the divergence moves the softmax's mean onto the keypoint,
  // where the keypoints' L1 alone is content with any heatmap of the right mean.
  torch::Tensor heat = torch::full({1, 2, 4096}, -20.f);
  heat.index_put_({0, torch::indexing::Slice(), 0}, 0.f);
  heat.index_put_({0, torch::indexing::Slice(), 4095}, 0.f);
  heat.set_requires_grad(true);
  const auto mean_error = [&] {
    const torch::Tensor mean = torch::matmul(torch::softmax(heat.detach(), 2), centres);
    return (mean - keypoints).norm(2, -1).max().item<double>();
  };
  const double before = mean_error();
  for (int step = 0; step < 1000; ++step) {
    const torch::Tensor loss = HeatmapDivergence(heat, keypoints, both, centres, sigma);
    loss.backward();
    torch::NoGradGuard no_grad;
    heat.sub_(20.0 * heat.grad());
    heat.mutable_grad().zero_();
  }
  EXPECT_GT(before, 0.03);
  EXPECT_LT(mean_error(), 0.003) << "from " << before;
}

TEST(Network, ThePointDecoderReadsOneFieldAtAnyPointAndAtTheVoxelCentresAsForward) {
  torch::jit::Module net = MakeNetwork({.resolution = 16, .width = 4, .levels = 3, .seed = 3, .points = true});
  torch::NoGradGuard no_grad;
  torch::manual_seed(1);
  const torch::Tensor partial = torch::randint(0, 3, {2, 16, 16, 16}, torch::kLong).to(torch::kUInt8);
  const NetworkOutput out = RunNetwork(net, partial);
  ASSERT_EQ(out.occupancy_logits.sizes(), (std::vector<int64_t>{2, 16, 16, 16}));
  // Queried at the voxel centres, the field is forward's grid.
  const torch::Tensor centres = net.attr("centres").toTensor().unsqueeze(0).expand({2, -1, -1}).contiguous();
  const torch::Tensor at_centres = net.run_method("query", partial, centres).toTensor();
  EXPECT_LT((at_centres.reshape({2, 16, 16, 16}) - out.occupancy_logits).abs().max().item<float>(), 1e-4f);
  // A batch of one gives the same values as its place in the batch (the doubled batch is undone).
  const torch::Tensor one = net.run_method("query", partial.narrow(0, 1, 1), centres.narrow(0, 0, 1)).toTensor();
  EXPECT_LT((one[0] - at_centres[1]).abs().max().item<float>(), 1e-4f);
  // Between the centres it interpolates: along a line the field moves in small steps, not a voxel's jumps.
  const torch::Tensor t = torch::linspace(0.02, 0.22, 401);
  const torch::Tensor line = torch::stack({t, torch::full_like(t, 0.1), torch::full_like(t, 0.13)}, 1).unsqueeze(0);
  const torch::Tensor v = net.run_method("query", partial.narrow(0, 0, 1), line).toTensor()[0];
  const float step = (v.slice(0, 1) - v.slice(0, 0, -1)).abs().max().item<float>();
  const float range = (v.max() - v.min()).item<float>();
  EXPECT_GT(range, 0.f);
  EXPECT_LT(step, 0.2f * range) << "steps of " << step << " over a range of " << range;
  const NetworkOutput points = RunNetwork(net, partial, line.expand({2, -1, -1}));
  EXPECT_EQ(points.occupancy_logits.sizes(), (std::vector<int64_t>{2, 401}));
  EXPECT_LT((points.keypoints - out.keypoints).abs().max().item<float>(), 1e-6f);
}

TEST(Settings, TodaysRunSettingsStayTheSameSoOldRunsResume) {
  // run.json's "settings" of the demo's run (12 epochs, the rest default), as the code before TrainConfig::Visit
  // wrote it: existing runs must resume, and their models' metadata must read the same. One change since: the
  // shape target ("target", distance by default) enters every run's settings, so a run from before it (on a dataset
  // of version 1, which is refused anyway) cannot be resumed as a distance run. Another: the shape head ("decoder",
  // the point decoder by default) enters every run's settings, so a grid run from before it (on a dataset of version
  // 2, refused anyway) cannot be resumed as a point decoder. A third: the keypoint heatmaps' loss ("heatmap_weight",
  // on by default) enters every run's settings, so a run from before it does not resume with a loss it never had.
  TrainConfig c;
  c.epochs = 12;
  c.threads = 2;  // not a run setting: it does not enter
  c.dataset = "/anywhere";
  EXPECT_EQ(RunSettingsJson(c, "761bc606"),
            R"({"batch_size":8,"dataset_checksum":"761bc606","decoder":"points","epochs":12,"final_lr_share":0.05,)"
            R"("flip":true,"heatmap_weight":0.1,)"
            R"("keypoint_weight":10.0,"learning_rate":0.001,"levels":4,"max_batches":0,"pos_weight":0.0,"seed":0,)"
            R"("shift":2,"shuffle_files":16,"soft_iou_weight":0.0,"target":"distance","upsample":"transposed",)"
            R"("validity_weight":0.1,"width":8})");
}

TEST(Settings, EveryVisitedSettingReachesTheFingerprintUnlessMarkedOut) {
  const TrainConfig base;
  const std::string before = RunSettingsJson(base, "0");
  const std::vector<Setting> settings = test::VisitedSettings(base);
  ASSERT_GE(settings.size(), 20u);
  for (int k = 0; k < static_cast<int>(settings.size()); ++k) {
    TrainConfig changed = base;
    test::ChangeSetting(changed, k);
    const bool differs = RunSettingsJson(changed, "0") != before;
    EXPECT_EQ(differs, settings[k].fingerprint) << settings[k].key;
  }
}

/// A config as a new field would leave it: one more line in its Visit, nothing else.
struct Grown {
  int old_field = 3;
  double new_field = 0.25;
  template <typename Visitor>
  void Visit(Visitor&& v) const {
    v(Setting{.key = "old_field", .flag = "--old-field"}, old_field);
    v(Setting{.key = "new_field", .flag = "--new-field"}, new_field);
  }
};

TEST(Settings, ANewFieldReachesTheFingerprintWithoutAnotherEdit) {
  const nlohmann::json json = FingerprintJson(Grown{});
  EXPECT_EQ(json, nlohmann::json::parse(R"({"old_field": 3, "new_field": 0.25})"));
}

TEST(Settings, TrainsHelpListsEveryFlaggedSetting) { test::ExpectHelpListsEveryFlag("train", TrainConfig{}); }

/// Six epochs of the tiny network on `target` over a synthetic dataset of KEYSHAPE_TEST_SEED (default 0) in `dir`.
TrainConfig SeededRun(const fs::path& dir, const std::string& target) {
  const unsigned seed = static_cast<unsigned>(test::TestSeed(0));
  testing::WriteSyntheticDataset(dir / "ds", {.files = 12, .samples_per_file = 16, .seed = seed});
  TrainConfig c = Tiny(dir / "ds", dir / "run");
  c.epochs = 6;
  c.seed = seed;
  c.target = target;
  return c;
}

TEST(Train, LossFallsAndValidationBeatsTheVisibleOnlyBaseline) {
  const fs::path dir = test::TempDir();
  TrainConfig c = SeededRun(dir, "occupancy");  // the distance target (the default) has its own tests below
  c.decoder = "grid";
  const TrainResult result = Train(c);
  ASSERT_EQ(result.epochs.size(), 6u);
  const EpochMetrics &first = result.epochs.front(), &last = result.epochs.back();
  std::printf("train loss %.3f -> %.3f; val IoU %.3f (visible only %.3f), F@5mm %.3f, Chamfer %.1f mm, keypoints "
              "%.1f mm\n", first.train_loss, last.train_loss, last.val_iou, last.val_visible_iou, last.val_fscore,
              last.val_chamfer_mm, last.val_keypoint_mm);
  EXPECT_LT(last.train_loss, 0.8 * first.train_loss);
  EXPECT_GT(last.val_iou, last.val_visible_iou + 0.1);
  EXPECT_LT(last.val_keypoint_mm, 30);
  const std::string csv = ReadFileBytes(dir / "run" / "metrics.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 7);
  // A second run into the same folder is refused; a resume of the finished run trains nothing more.
  EXPECT_THROW(Train(c), InputError);
  c.resume = true;
  EXPECT_EQ(Train(c).epochs.size(), 6u);
  c.learning_rate = 1e-2;
  EXPECT_THROW(Train(c), InputError);  // other settings
}

TEST(Train, TheDistanceTargetLearnsTheShape) {
  const fs::path dir = test::TempDir();
  TrainConfig grid = SeededRun(dir, "distance");
  grid.decoder = "grid";
  const TrainResult result = Train(grid);
  const EpochMetrics &first = result.epochs.front(), &last = result.epochs.back();
  std::printf("distance target: train loss %.3f -> %.3f; val IoU %.3f (visible only %.3f), F@5mm %.3f, Chamfer %.1f mm\n",
              first.train_loss, last.train_loss, last.val_iou, last.val_visible_iou, last.val_fscore, last.val_chamfer_mm);
  EXPECT_LT(last.train_loss, 0.8 * first.train_loss);
  EXPECT_GT(last.val_iou, last.val_visible_iou + 0.1);  // against the target decoded at 0
  EXPECT_EQ(nlohmann::json::parse(ReadFileBytes(dir / "run" / "run.json"))["settings"]["target"], "distance");
}

TEST(Train, ThePointDecoderLearnsTheShape) {
  const fs::path dir = test::TempDir();
  TrainConfig c = SeededRun(dir, "distance");  // the point decoder: the default
  const TrainResult result = Train(c);
  const EpochMetrics &first = result.epochs.front(), &last = result.epochs.back();
  std::printf("point decoder: train loss %.3f -> %.3f; val IoU %.3f (visible only %.3f), F@5mm %.3f, Chamfer %.1f mm\n",
              first.train_loss, last.train_loss, last.val_iou, last.val_visible_iou, last.val_fscore, last.val_chamfer_mm);
  EXPECT_LT(last.train_loss, 0.8 * first.train_loss);
  EXPECT_GT(last.val_iou, last.val_visible_iou + 0.1);
  c.target = "occupancy";
  EXPECT_THROW(c.Validate(), std::invalid_argument);
}

// One network for two categories (train --joint): batches of one category each, the category an input. It learns
// both; export --category writes either as a model of that category alone, with its keypoints and grid.
TEST(Train, ANetworkOfTwoCategoriesLearnsBothAndExportsEach) {
  const fs::path dir = test::TempDir();
  const unsigned seed = static_cast<unsigned>(test::TestSeed(0));
  testing::WriteSyntheticDataset(dir / "cylinders", {.files = 10, .samples_per_file = 12, .seed = seed});
  testing::WriteSyntheticDataset(dir / "mugs",
                                 {.extent_m = 0.32, .files = 10, .samples_per_file = 12, .seed = seed + 1, .handles = true});
  TrainConfig c = Tiny(dir / "cylinders", dir / "run");
  c.joint = {dir / "mugs"};
  c.epochs = 5;
  c.decoder = "grid";  // the quicker head (the point decoder's grid edge per category: Network.ANetworkOfSeveral...)
  c.seed = seed;
  const TrainResult result = Train(c);
  const EpochMetrics &first = result.epochs.front(), &last = result.epochs.back();
  std::printf("two categories: train loss %.3f -> %.3f; mean val IoU %.3f (visible only %.3f), keypoints %.1f mm\n",
              first.train_loss, last.train_loss, last.val_iou, last.val_visible_iou, last.val_keypoint_mm);
  EXPECT_LT(last.train_loss, 0.8 * first.train_loss);
  EXPECT_GT(last.val_iou, last.val_visible_iou + 0.1);
  const nlohmann::json run = nlohmann::json::parse(ReadFileBytes(dir / "run" / "run.json"));
  ASSERT_EQ(run["categories"].size(), 2u);
  EXPECT_EQ(run["categories"][1]["first_keypoint"], 2);
  EXPECT_EQ(run["settings"]["joint"][0]["category"], "mug");
  EXPECT_THROW(ExportModel(dir / "run", dir / "none.pt"), InputError);  // which category?
  EXPECT_THROW(ExportModel(dir / "run", dir / "shoe.pt", false, {}, "shoe"), InputError);
  EXPECT_FALSE(fs::exists(dir / "none.pt"));
  torch::NoGradGuard no_grad;
  for (const auto& [category, keypoints, extent] :
       {std::tuple{std::string("cylinder"), 2, 0.24}, std::tuple{std::string("mug"), 3, 0.32}}) {
    SCOPED_TRACE(category);
    const fs::path model = dir / (category + ".pt");
    const nlohmann::json meta = nlohmann::json::parse(ExportModel(dir / "run", model, false, {}, category));
    EXPECT_EQ(meta["category"], category);
    EXPECT_EQ(meta["keypoint_names"].size(), static_cast<size_t>(keypoints));
    EXPECT_DOUBLE_EQ(meta["grid"]["extent_m"].get<double>(), extent);
    torch::jit::Module loaded = torch::jit::load(model.string());
    const auto out = loaded.forward({torch::ones({2, 16, 16, 16}, torch::kUInt8)}).toTuple();
    EXPECT_EQ(out->elements()[1].toTensor().sizes(), (std::vector<int64_t>{2, keypoints, 3}));
    EXPECT_LE(out->elements()[1].toTensor().max().item<float>(), extent);  // keypoints in its grid
  }
  // One category twice, or another resolution, is refused.
  TrainConfig twice = Tiny(dir / "cylinders", dir / "twice");
  twice.joint = {dir / "cylinders"};
  EXPECT_THROW(Train(twice), InputError);
  testing::WriteSyntheticDataset(dir / "fine", {.resolution = 32, .files = 4, .samples_per_file = 4, .handles = true});
  twice.joint = {dir / "fine"};
  EXPECT_THROW(Train(twice), InputError);
}

TEST(Train, RunsKilledAtRandomMomentsResumeToTheUninterruptedWeights) {
  const fs::path dir = test::TempDir();
  testing::WriteSyntheticDataset(dir / "ds", {.files = 8, .samples_per_file = 12});
  const TrainConfig c = Tiny(dir / "ds", dir / "whole");
  Train(c);
  const auto flags = [&](const fs::path& out) {
    return std::vector<std::string>{KEYSHAPE_BINARY, "train", "--dataset", (dir / "ds").string(), "--out", out.string(),
                                    "--epochs", "2", "--batch-size", "4", "--width", "4", "--levels", "3",
                                    "--learning-rate", "0.003", "--threads", "2", "--checkpoint-every", "5", "--resume"};
  };
  const unsigned seed = test::KillSeed();
  SCOPED_TRACE("KEYSHAPE_KILL_SEED=" + std::to_string(seed));
  std::mt19937 rng(seed);
  for (int attempt = 0; attempt < 2; ++attempt) {
    const fs::path out = dir / ("killed" + std::to_string(attempt));
    for (int kill = 0; kill < 2; ++kill) {
      test::SpawnAndKill(flags(out), std::chrono::milliseconds(std::uniform_int_distribution<int>(500, 5000)(rng)));
    }
    std::string command;
    for (const auto& a : flags(out)) command += a + " ";
    ASSERT_EQ(std::system((command + "> /dev/null 2>&1").c_str()), 0);
    // The last checkpoint's weights equal the uninterrupted run's, bit for bit.
    torch::jit::Module a = torch::jit::load((dir / "whole" / "checkpoint" / "model-2-0.pt").string());
    torch::jit::Module b = torch::jit::load((out / "checkpoint" / "model-2-0.pt").string());
    const auto pa = Parameters(a), pb = Parameters(b);
    ASSERT_EQ(pa.size(), pb.size());
    for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << "parameter " << i;
    // metrics.csv: the same rows but for the seconds column.
    const auto rows = [](const fs::path& run) {
      std::string text = ReadFileBytes(run / "metrics.csv"), kept;
      std::istringstream lines(text);
      for (std::string line; std::getline(lines, line);) kept += line.substr(0, line.rfind(',')) + "\n";
      return kept;
    };
    EXPECT_EQ(rows(out), rows(dir / "whole"));
  }
}

TEST(Export, PythonRunsTheModelToTheCppOutputs) {
  if (std::system("/usr/bin/python3 -c 'import torch, numpy' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3 with torch and numpy (Debian python3-torch, python3-numpy) is absent";
  }
  const fs::path root = test::TempDir();
  testing::WriteSyntheticDataset(root / "ds", {.files = 4, .samples_per_file = 8});
  for (const std::string decoder : {"grid", "points"}) {
  SCOPED_TRACE(decoder);
  const fs::path dir = root / decoder;
  fs::create_directories(dir);
  fs::create_directory_symlink(root / "ds", dir / "ds");
  TrainConfig c = Tiny(dir / "ds", dir / "run");
  c.epochs = 1;
  c.target = "distance";  // the export that changes the module: its head scaled into logits
  c.decoder = decoder;
  Train(c);
  const std::string metadata = ExportModel(dir / "run", dir / "model.pt");
  const auto meta = nlohmann::json::parse(metadata);
  EXPECT_EQ(meta["keypoint_names"], (std::vector<std::string>{"bottom_center", "top_center"}));
  EXPECT_EQ(meta["target"]["kind"], "distance");
  EXPECT_EQ(meta["decoder"]["kind"], decoder);
  EXPECT_EQ(meta["decoder"]["mesh_resolution"], decoder == "points" ? kPointMeshScale * 16 : 16);
  EXPECT_EQ(meta["dataset"]["path_from_run"], "../ds");  // nothing of this machine's absolute paths
  EXPECT_EQ(meta["decode"]["against"], "label distance target");  // a synthetic dataset: no scans, no label meshes
  // Scans named that hold no label meshes: an error naming the folder, and the model written before kept.
  try {
    ExportModel(dir / "run", dir / "model.pt", false, dir / "no-scans");
    ADD_FAILURE() << "export read label meshes that are not there";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find((dir / "no-scans").string()), std::string::npos) << error.what();
  }
  EXPECT_EQ(torch::jit::load((dir / "model.pt").string()).attr("keyshape_metadata").toStringRef(), metadata);
  EXPECT_EQ(metadata.find(dir.string()), std::string::npos);
  // C++ outputs of the exported archive on two real samples.
  const DatasetInfo info = ReadDatasetInfo(dir / "ds");
  SampleReader reader(info, info.files, 1);
  const Batch batch = reader.Read({{0, 0}, {0, 1}}, {}, 0, 0, 0);
  torch::jit::Module model = torch::jit::load((dir / "model.pt").string());
  torch::NoGradGuard no_grad;
  const NetworkOutput out = RunNetwork(model, batch.partial);
  // The exported logits are the trained head's distance (over the truncation) times kDistanceLogitScale.
  torch::jit::Module trained = torch::jit::load((dir / "run" / "best" / "model.pt").string());
  trained.eval();
  const NetworkOutput raw = RunNetwork(trained, batch.partial);
  EXPECT_LT((out.occupancy_logits - kDistanceLogitScale * raw.occupancy_logits).abs().max().item<float>(), 1e-4f);
  EXPECT_LT((out.keypoints - raw.keypoints).abs().max().item<float>(), 1e-6f);
  // A point decoder's field at the samples' training points, for Python to read the same.
  const torch::Tensor points = batch.points.contiguous();
  const torch::Tensor field = decoder == "points" ? model.run_method("query", batch.partial, points).toTensor()
                                                  : torch::zeros({2, 1});
  if (decoder == "points") {
    const torch::Tensor raw_field = trained.run_method("query", batch.partial, points).toTensor();
    EXPECT_LT((field - kDistanceLogitScale * raw_field).abs().max().item<float>(), 1e-4f);
  }
  const auto array = [](const torch::Tensor& t) {
    const torch::Tensor f = t.contiguous().to(torch::kFloat32);
    return NpyArray::Float32(std::vector<int64_t>(f.sizes().begin(), f.sizes().end()), f.data_ptr<float>());
  };
  const torch::Tensor partial = batch.partial.contiguous();
  WriteFileAtomic(dir / "io.npz",
                  EncodeNpz({{"partial", NpyArray::Uint8(std::vector<int64_t>(partial.sizes().begin(), partial.sizes().end()),
                                                          partial.data_ptr<uint8_t>())},
                             {"occupancy", array(out.occupancy_logits)},
                             {"keypoints", array(out.keypoints)},
                             {"valid", array(out.valid_logits)},
                             {"points", array(points)},
                             {"field", array(field)}}));
  test::WriteText(dir / "check.py",
                  "import json, sys, numpy, torch\n"
                  "m = torch.jit.load(sys.argv[1])\n"
                  "assert not m.training\n"
                  "meta = json.loads(m.keyshape_metadata)\n"
                  "assert meta['grid']['resolution'] == 16, meta\n"
                  "assert meta['target']['kind'] == 'distance', meta\n"
                  "io = numpy.load(sys.argv[2])\n"
                  "with torch.no_grad():\n"
                  "    out = m(torch.from_numpy(io['partial']))\n"
                  "    field = m.query(torch.from_numpy(io['partial']), torch.from_numpy(io['points'])) "
                  "if meta['decoder']['kind'] == 'points' else torch.zeros(2, 1)\n"
                  "out = list(out) + [field]\n"
                  "d = max(float(numpy.abs(o.numpy() - io[k]).max()) for o, k in zip(out, ['occupancy', 'keypoints', 'valid', 'field']))\n"
                  "print('max abs difference', d)\n"
                  "sys.exit(0 if d <= 1e-5 else 1)\n");
  const std::string command =
      "/usr/bin/python3 " + (dir / "check.py").string() + " " + (dir / "model.pt").string() + " " + (dir / "io.npz").string();
  EXPECT_EQ(std::system(command.c_str()), 0);
  }
}

TEST(Train, BadInputGivesClearErrors) {
  const fs::path dir = test::TempDir();
  testing::WriteSyntheticDataset(dir / "ds", {.files = 3, .samples_per_file = 4});
  // A flipped byte in a sample file: the error names the file.
  const DatasetInfo info = ReadDatasetInfo(dir / "ds");
  const fs::path file = dir / "ds" / info.Split("train").front().path;
  std::string bytes = ReadFileBytes(file);
  bytes[bytes.size() / 2] ^= 0x5a;
  WriteFileAtomic(file, bytes);
  TrainConfig c = Tiny(dir / "ds", dir / "run");
  try {
    Train(c);
    ADD_FAILURE() << "a damaged sample file was read";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(file.filename().string()), std::string::npos) << error.what();
  }
  c.dataset = dir / "missing";
  EXPECT_THROW(Train(c), InputError);
  c.device = "cuda";
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  EXPECT_THROW(ExportModel(dir / "nothing", dir / "model.pt"), InputError);
}

}  // namespace
}  // namespace keyshape::train
