// `keyshape eval --model model.pt --dataset DS [--scans DIR] [--split test] [--baselines] --out metrics.json`: flags -> EvalConfig ->
// Evaluate; metrics.json and the table on stdout.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "tools/eval/Eval.hpp"
#include "tools/plan/Scene.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

struct EvalFlags {
  eval::EvalConfig config;
  std::string out;
};

void RunEval(const EvalFlags& f) {
  ValidateFlags(f.config);
  // Before the minutes of evaluating: a folder for metrics.json that cannot be made fails now.
  const std::filesystem::path parent = std::filesystem::absolute(f.out).parent_path();
  std::error_code error;
  std::filesystem::create_directories(parent, error);
  if (error) throw InputError(parent, "cannot create the folder for --out: " + error.message());
  eval::EvalResult result;
  {
    Progress progress("eval");
    result = eval::Evaluate(f.config, std::ref(progress));
  }
  WriteFileAtomic(f.out, result.Json());
  std::printf("%d %s samples of %s%s\n\n%s\nmetrics in %s\n", result.samples, result.split.c_str(),
              f.config.dataset.c_str(),
              result.template_instance.empty() ? "" : (" (pose baseline template: " + result.template_instance + ")").c_str(),
              result.Table().c_str(), f.out.c_str());
  if (result.plan_ms_median > 0) {
    std::printf("safety: each placement planned in %.1f ms (median: action, grasp, IK, path, FCL checks)\n",
                result.plan_ms_median);
  }
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto flags = std::make_shared<EvalFlags>();
  auto& c = flags->config;
  CLI::App* sub = app.add_subcommand(
      "eval", "The completer against the baselines on a dataset split: F-score, Chamfer, IoU, keypoints, safety");
  sub->add_option("--model", c.model, "model.pt (keyshape export)")->required();
  sub->add_option("--dataset", c.dataset, "Dataset folder")->required();
  sub->add_option("--scans", c.scans,
                  "The scan folders the dataset was built from, for their truth/ (default: DATASET/../scans); when "
                  "every scan has one, methods are also scored against the truth, and it judges the safety experiment");
  sub->add_option("--split", c.split, "train, val or test")->check(CLI::IsMember({"train", "val", "test"}))->capture_default_str();
  sub->add_flag("--baselines", c.baselines,
                "Also visible-only, convex hull of the observed voxels, 6-DoF pose + template, keypoints only");
  sub->add_option("--max-samples", c.max_samples, "Only the split's first this many samples (0: all)")
      ->check(kNonNegative);
  sub->add_option("--container-radius", c.container_radii_m,
                  "Safety, mugs: the cylindrical holders' inner radii, m (each sample is placed in each)")
      ->check(kPositive)
      ->delimiter(',')
      ->capture_default_str();
  sub->add_option("--slot-width", c.slot_widths_m,
                  "Safety, shoes: the shelf slot's widths, m (each sample is placed in each)")
      ->check(CLI::Range(0.031, plan::kShelfMaxSlotWidthM).description("in (0.03, 0.16]"))
      ->delimiter(',')
      ->capture_default_str();
  sub->add_option("--collision-points", c.safety.min_points,
                  "Safety: a geometry collides when at least this many of its voxels reach into the container")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--collision-threshold", c.safety.threshold,
                  "Safety: the completer's occupancy probability above which a voxel is checked (0: the model's "
                  "collision margin, chosen on its val split)")
      ->check(CLI::Range(0.0, 0.999).description("in [0, 1)"))
      ->capture_default_str();
  sub->add_option("--threads", c.threads, "Threads (0: one per core)")->check(kNonNegative);
  sub->add_flag("--keep-observed", c.keep_observed,
                "Decode every voxel the frame saw occupied as the object's, whatever the network says");
  sub->add_option("--out", flags->out, "metrics.json to write")->required();
  sub->callback([flags] { RunEval(*flags); });
}

}  // namespace keyshape::cli
