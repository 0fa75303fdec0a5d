// `keyshape dataset build`: a failed scan recorded and skipped, SIGKILL at random moments then a rerun gives the
// dataset of an uninterrupted run byte for byte, and shards merged give it too.
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <random>
#include <set>
#include <thread>

#include "datasets/AtomicFile.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Settings.hpp"
#include "tests/common/Fixtures.hpp"
#include "tests/common/SettingChecks.hpp"
#include "tools/pipeline/Build.hpp"
#include "tools/sim/Simulate.hpp"

namespace keyshape::pipeline {
namespace {
namespace fs = std::filesystem;

/// The dataset's files (dataset.json and samples/), path -> bytes.
std::map<std::string, std::string> Contents(const fs::path& dataset) {
  std::map<std::string, std::string> files{{"dataset.json", ReadFileBytes(dataset / "dataset.json")}};
  for (const auto& entry : fs::directory_iterator(dataset / "samples")) {
    files["samples/" + entry.path().filename().string()] = ReadFileBytes(entry.path());
  }
  return files;
}

TEST(DatasetBuild, KilledRunsResumeToTheSameDatasetAndShardsMergeToIt) {
  const fs::path dir = test::TempDir();
  sim::SimulateConfig simulate;
  simulate.scenes = 3;
  simulate.frames = 16;
  simulate.width = 320;
  simulate.height = 240;
  simulate.pose_noise = {.translation_mm = 5, .rotation_deg = 1};
  sim::Simulate(simulate, dir / "scans");
  // A scan that cannot be labelled (an empty scene) is recorded and skipped.
  simulate.scenes = 1;
  simulate.frames = 6;
  simulate.seed = 77;
  simulate.background_scan = true;
  sim::Simulate(simulate, dir / "empty");
  fs::rename(dir / "empty" / "mug_0000_background", dir / "scans" / "zz_empty");

  const BuildResult whole = BuildDataset(dir / "scans", dir / "whole", {});
  EXPECT_EQ(whole.scans, 4);
  EXPECT_EQ(whole.built, 3);
  EXPECT_EQ(whole.failed, 1);
  const auto expected = Contents(dir / "whole");
  EXPECT_NE(expected.at("dataset.json").find("\"scan\": \"zz_empty\""), std::string::npos);
  EXPECT_EQ(BuildDataset(dir / "scans", dir / "whole", {}).up_to_date, 3);  // a rerun redoes nothing that is done

  const unsigned seed = test::KillSeed();
  SCOPED_TRACE("KEYSHAPE_KILL_SEED=" + std::to_string(seed));
  std::mt19937 rng(seed);
  for (int attempt = 0; attempt < 2; ++attempt) {
    const fs::path out = dir / ("killed" + std::to_string(attempt));
    for (int kill = 0; kill < 2; ++kill) {
      test::SpawnAndKill({KEYSHAPE_BINARY, "dataset", "build", "--scans", (dir / "scans").string(), "--out", out.string()},
                         std::chrono::milliseconds(std::uniform_int_distribution<int>(300, 4000)(rng)));
    }
    BuildDataset(dir / "scans", out, {});
    EXPECT_EQ(Contents(out), expected) << out;
    for (const auto& entry : fs::recursive_directory_iterator(out)) {
      EXPECT_EQ(entry.path().filename().string().find(kTemporaryMarker), std::string::npos) << entry.path();
    }
  }

  BuildConfig shard;
  shard.shards = 2;
  BuildDataset(dir / "scans", dir / "shard0", shard);
  shard.shard = 1;
  BuildDataset(dir / "scans", dir / "shard1", shard);
  MergeDatasets({dir / "shard0", dir / "shard1"}, dir / "merged");
  EXPECT_EQ(Contents(dir / "merged"), expected);
}

TEST(DatasetBuildSettings, TodaysStampsStaySoBuiltScansStayDone) {
  // out/build/SCAN.done as today's code writes it: existing datasets must resume. The stamps last changed with label
  // version 4 (kLabelVersion: the object's mesh moved onto each face's readings, depth_fit.*), whose scans must be
  // labelled and voxelized again. BuildDataset stamps its grid with the extent resolved (the category's, unless given),
  // so a mug scan's stamp holds 0.24 m, as it did when 0.24 m was the default.
  BuildConfig mug;
  mug.voxelize.grid.extent_m = 0.24;
  EXPECT_EQ(ScanStamp(mug), "d15873051b25407e");
  BuildConfig wide;
  wide.voxelize.grid = {.resolution = 64, .extent_m = 0.4};
  wide.jobs = 3;  // how the work is spread: not a setting of the samples
  wide.label.threads = 2;
  EXPECT_EQ(ScanStamp(wide), "749e752f79fc32b9");
  BuildConfig shoe = mug;
  shoe.reconstruct.tsdf.voxel_size_m = 0.004f;
  shoe.label.category = "shoe";
  EXPECT_EQ(ScanStamp(shoe), "8e5440ee38e3c296");
  BuildConfig full = mug;
  full.reconstruct.refine = "full";
  full.reconstruct.icp.photometric_sigma = 0;
  full.label.keypoints_file = "/x/k.json";
  EXPECT_EQ(ScanStamp(full), "8eb5d700dd4f5891");
}

TEST(DatasetBuildSettings, EveryStageSettingReachesTheStampUnlessMarkedOut) {
  // Each stage's config lists its settings once; BuildConfig visits them all, so a setting added to any stage (or a
  // nested config) reaches the stamp with no edit here or in Build.cpp.
  const BuildConfig base;
  const std::string before = ScanStamp(base);
  const std::vector<Setting> settings = test::VisitedSettings(base);
  ASSERT_GE(settings.size(), 55u);
  std::set<std::string> keys;
  for (int k = 0; k < static_cast<int>(settings.size()); ++k) {
    EXPECT_TRUE(keys.insert(settings[k].key).second || !settings[k].fingerprint) << "twice: " << settings[k].key;
    BuildConfig changed = base;
    test::ChangeSetting(changed, k);
    EXPECT_EQ(ScanStamp(changed) != before, settings[k].fingerprint) << settings[k].key;
  }
}

/// A config as a new field would leave it: one more line in its Visit, nothing else.
struct Grown {
  double old_field = 3;
  double new_field = 0.25;
  template <typename Visitor>
  void Visit(Visitor&& v) const {
    v(Setting{.key = "old_field"}, old_field);
    v(Setting{.key = "new_field", .added_later = true}, new_field);
  }
};

TEST(DatasetBuildSettings, ANewFieldEntersTheFingerprintTextWhenSetAndLeavesOldStampsAlone) {
  EXPECT_EQ(FingerprintText(Grown{}), "3,");
  EXPECT_EQ(FingerprintText(Grown{.new_field = 0.5}), "3,new_field=0.5;");
}

// The stage commands' flags come from their configs' settings: each help lists them with the setting's text.
TEST(DatasetBuildSettings, StageCommandsHelpListsEveryFlaggedSetting) {
  test::ExpectHelpListsEveryFlag("reconstruct", reconstruct::ReconstructConfig{});
  test::ExpectHelpListsEveryFlag("label", label::LabelConfig{});
  test::ExpectHelpListsEveryFlag("voxelize", voxelize::VoxelizeConfig{});
  test::ExpectHelpListsEveryFlag("calibrate", reconstruct::ReconstructConfig{}, {"tsdf.voxel_size_m", "tsdf.threads"});
  test::ExpectHelpListsEveryFlag("dataset build", BuildConfig{},
                                 {"jobs", "grid.resolution", "grid.extent_m", "tsdf.voxel_size_m", "category"});
}

}  // namespace
}  // namespace keyshape::pipeline
