// `keyshape inspect DS|SCAN|RUN [--check] [--render OUT]`: flags -> InspectConfig -> Inspect; the summary on stdout,
// every problem on stderr, exit 1 when --check finds any.
#include <cstdio>
#include <iostream>
#include <memory>

#include "datasets/Error.hpp"
#include "tools/cli/Cli.hpp"
#include "tools/report/Inspect.hpp"

namespace keyshape::cli {

void AddInspectCommand(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  auto c = std::make_shared<report::InspectConfig>();
  CLI::App* sub = app.add_subcommand(
      "inspect", "Summarise a dataset, scan or training run; --check verifies every file; --render writes PNG sheets");
  sub->add_option("PATH", *path, "Dataset, scan or run folder")->required();
  sub->add_flag("--check", c->check, "Read and verify every file; exit 1 naming each damaged or missing one");
  sub->add_option("--render", c->render, "Folder for PNG contact sheets");
  sub->add_option("--items", c->render_items, "Samples or frames per sheet")->check(CLI::Range(1, 100))->capture_default_str();
  sub->callback([path, c] {
    report::InspectResult result;
    {
      Progress progress("inspect");
      result = report::Inspect(*path, *c, std::ref(progress));
    }
    std::cout << result.summary;
    for (const auto& png : result.rendered) std::cout << "wrote " << png.string() << "\n";
    for (const auto& problem : result.problems) std::cerr << "keyshape: damaged: " << problem << "\n";
    if (!result.problems.empty() && c->check) {
      throw InputError(*path, std::nullopt,
                       std::to_string(result.problems.size()) + " damaged or missing file" +
                           (result.problems.size() == 1 ? "" : "s") + " (listed above)");
    }
    if (c->check) {
      std::cout << "check: every file is sound\n";
    }
  });
}

}  // namespace keyshape::cli
