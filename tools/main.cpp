// The keyshape command line: one binary, one thin file per subcommand under cli/.
#include <malloc.h>

#include <exception>
#include <iostream>

#include "datasets/Error.hpp"
#include "tools/cli/Cli.hpp"

int main(int argc, char** argv) {
  // Frames are a few MB each: keep freed image buffers in the heap instead of returning them to the kernel and
  // faulting fresh zeroed pages in for the next frame (a quarter of simulate's time otherwise).
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  CLI::App app{"keyshape: self-supervised scans to shape completion and keypoints for manipulation", "keyshape"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "keyshape 0.1.0");
  app.failure_message([](const CLI::App* command, const CLI::Error& error) {
    return command->get_name() + ": " + error.what() + " (see --help)\n";
  });
  keyshape::cli::AddScanCommands(app);
  keyshape::cli::AddMeshCommands(app);
  keyshape::cli::AddSimulateCommand(app);
  keyshape::cli::AddReconstructCommand(app);
  keyshape::cli::AddCalibrateCommand(app);
  keyshape::cli::AddLabelCommand(app);
  keyshape::cli::AddVoxelizeCommand(app);
  keyshape::cli::AddDatasetCommands(app);
  keyshape::cli::AddTrainCommands(app);
  keyshape::cli::AddInferCommand(app);
  keyshape::cli::AddPlanCommand(app);
  keyshape::cli::AddEvalCommand(app);
  keyshape::cli::AddInspectCommand(app);
  keyshape::cli::AddDemoCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int code = app.exit(error);
    return code == 0 ? 0 : 2;
  } catch (const keyshape::cli::UsageError& error) {
    std::cerr << "keyshape: usage error: " << error.what() << " (see --help)\n";
    return 2;
  } catch (const keyshape::InputError& error) {
    std::cerr << "keyshape: error: " << error.what() << "\n";
    return 1;
  } catch (const std::exception& error) {
    std::cerr << "keyshape: error: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
