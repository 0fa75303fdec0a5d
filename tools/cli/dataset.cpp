// `keyshape dataset build|merge`: flags -> BuildConfig -> BuildDataset, or MergeDatasets.
#include <cstdio>
#include <memory>

#include "datasets/Dataset.hpp"
#include "tools/cli/Cli.hpp"
#include "tools/pipeline/Build.hpp"

namespace keyshape::cli {
namespace {

struct BuildFlags {
  std::string scans, out, shard = "0/1";
  pipeline::BuildConfig config;
};

void ParseShard(const std::string& text, pipeline::BuildConfig& config) {
  const auto slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument(text);
    size_t used = 0;
    config.shard = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument(text);
    config.shards = std::stoi(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    throw UsageError("--shard needs i/n (e.g. 3/16), got " + text);
  }
}

void RunBuild(BuildFlags& flags) {
  ParseShard(flags.shard, flags.config);
  ValidateFlags(flags.config);
  pipeline::BuildResult result;
  {
    Progress progress("dataset build");
    result = pipeline::BuildDataset(flags.scans, flags.out, flags.config, std::ref(progress));
  }
  std::printf("%d scans (shard %d/%d): %d built, %d up to date, %d failed (listed in %s/dataset.json); %d samples\n",
              result.scans, flags.config.shard, flags.config.shards, result.built, result.up_to_date, result.failed,
              flags.out.c_str(), result.samples);
}

}  // namespace

void AddDatasetCommands(CLI::App& app) {
  CLI::App* dataset = app.add_subcommand("dataset", "Build and merge training datasets");
  dataset->require_subcommand(1);

  auto flags = std::make_shared<BuildFlags>();
  CLI::App* build = dataset->add_subcommand(
      "build", "reconstruct + label + voxelize every scan of a folder into a dataset (resumes after an interruption)");
  build->add_option("--scans", flags->scans, "Folder of scan folders (<name>_background: the empty scene of <name>)")
      ->required();
  build->add_option("--out", flags->out, "Dataset folder")->required();
  AddSettings(build, flags->config, {"jobs"});
  build->add_option("--shard", flags->shard, "i/n: this process builds the scans whose sorted position modulo n is i")
      ->capture_default_str();
  AddSettings(build, flags->config, {"grid.resolution", "grid.extent_m", "tsdf.voxel_size_m", "category"});
  build->callback([flags] { RunBuild(*flags); });

  auto inputs = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  CLI::App* merge = dataset->add_subcommand("merge", "Join datasets of one grid (e.g. the shards of a build)");
  merge->add_option("DS", *inputs, "Dataset folders")->required();
  merge->add_option("--out", *out, "Merged dataset folder")->required();
  merge->callback([inputs, out] {
    std::vector<std::filesystem::path> paths(inputs->begin(), inputs->end());
    MergeDatasets(paths, *out);
    std::printf("merged %zu datasets into %s\n", paths.size(), out->c_str());
  });
}

}  // namespace keyshape::cli
