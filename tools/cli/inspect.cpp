// `keyshape inspect DS|SCAN|RUN [--check] [--render OUT]`: flags -> InspectConfig -> Inspect; the summary on stdout,
// every problem in it, and with --check one error line on stderr (exit 1) when there is any.
#include <cstdio>
#include <iostream>
#include <memory>

#include "datasets/Error.hpp"
#include "tools/cli/Cli.hpp"
#include "tools/report/Inspect.hpp"
#include "tools/report/Serve.hpp"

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
  auto serve = std::make_shared<report::ServeConfig>();
  auto port = std::make_shared<int>(-1);
  sub->add_option("--serve", *port, "Serve the browser viewer of a dataset on this port (0: any free one)")
      ->check(CLI::Range(0, 65535));
  sub->add_option("--address", serve->address, "The viewer's address (loopback unless you need another)")
      ->capture_default_str();
  sub->add_option("--scans", serve->scans, "A dataset's scan folders, for --check and the viewer (default: DS/../scans)");
  sub->callback([path, c, serve, port] {
    c->scans = serve->scans;
    if (*port >= 0) {
      if (report::KindOf(*path) != report::InspectKind::kDataset) throw UsageError("--serve needs a dataset folder");
      serve->dataset = *path, serve->port = *port;
      report::Serve(*serve, [&](int bound) {
        std::printf("viewer of %s on http://%s:%d/ (Ctrl-C stops it)\n", path->c_str(), serve->address.c_str(), bound);
        std::fflush(stdout);
      });
      return;
    }
    report::InspectResult result;
    {
      Progress progress("inspect");
      result = report::Inspect(*path, *c, std::ref(progress));
    }
    std::cout << result.summary;
    for (const auto& png : result.rendered) std::cout << "wrote " << png.string() << "\n";
    for (const auto& problem : result.problems) std::cout << "damaged: " << problem << "\n";
    if (!result.problems.empty() && c->check) {
      throw InputError(*path, std::nullopt,
                       std::to_string(result.problems.size()) + " damaged or missing file" +
                           (result.problems.size() == 1 ? "" : "s") + ", the first: " + result.problems[0]);
    }
    if (c->check) {
      std::cout << "check: every file is sound\n";
    }
  });
}

}  // namespace keyshape::cli
