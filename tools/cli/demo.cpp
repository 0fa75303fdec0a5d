// `keyshape demo [--category mug|shoe] [--out DIR]`: flags -> DemoConfig -> RunDemo, a progress bar per step, the report's path.
#include <cstdio>
#include <memory>

#include "tools/cli/Cli.hpp"
#include "tools/report/Demo.hpp"

namespace keyshape::cli {

void AddDemoCommand(CLI::App& app) {
  auto c = std::make_shared<report::DemoConfig>();
  CLI::App* sub = app.add_subcommand(
      "demo", "The whole pipeline on simulated mugs or shoes: simulate, dataset build, train, export, eval, infer, "
              "plan, report");
  sub->add_option("--out", c->out, "Folder for everything the demo makes (resumes there)")->capture_default_str();
  sub->add_option("--category", c->category, "mug or shoe")
      ->check(CLI::IsMember({"mug", "shoe"}))
      ->capture_default_str();
  sub->add_option("--scenes", c->scenes, "Instances (by the instance hash, 20 give 16 train, 1 val, 3 test)")
      ->check(CLI::Range(4, 10000))
      ->capture_default_str();
  sub->add_option("--frames", c->frames, "Frames per scan")->check(CLI::Range(8, 1000))->capture_default_str();
  sub->add_option("--width", c->width, "Simulated image width")->check(CLI::Range(64, 4096))->capture_default_str();
  sub->add_option("--height", c->height, "Simulated image height")->check(CLI::Range(48, 4096))->capture_default_str();
  sub->add_option("--epochs", c->epochs, "Training epochs")->check(CLI::Range(1, 1000))->capture_default_str();
  sub->add_option("--seed", c->seed, "Simulation and training seed")->capture_default_str();
  sub->add_option("--threads", c->threads, "Threads (0: one per core)")->check(kNonNegative);
  sub->callback([c] {
    ValidateFlags(*c);
    std::unique_ptr<Progress> bar;
    const report::DemoResult result = report::RunDemo(*c, [&](const std::string& step) -> ProgressCallback {
      bar.reset();  // finishes the previous step's bar
      std::fprintf(stderr, "demo: %s\n", step.c_str());
      bar = std::make_unique<Progress>(step);
      return std::ref(*bar);
    });
    bar.reset();
    for (const auto& s : result.steps) std::printf("%-14s %6.0f s   %s\n", s.name.c_str(), s.seconds, s.command.c_str());
    std::printf("report: %s\n", result.report.c_str());
  });
}

}  // namespace keyshape::cli
