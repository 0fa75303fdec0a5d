#pragma once
/// Shared glue of the subcommands: usage errors, progress display, the registration functions.

#include <chrono>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

namespace keyshape::cli {

/// A flag value the library rejected: reported as bad usage (exit 2), not bad input.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A flag check for numbers that must be positive: "must be positive, got -5".
inline const CLI::Validator kPositive(
    [](std::string& value) {
      try {
        if (std::stod(value) > 0) return std::string();
      } catch (const std::exception&) {
      }
      return "must be a positive number, got " + value;
    },
    "POSITIVE");

/// Runs `validate` and turns its std::invalid_argument into a UsageError.
template <typename Config>
void ValidateFlags(const Config& config) {
  try {
    config.Validate();
  } catch (const std::invalid_argument& error) {
    throw UsageError(error.what());
  }
}

/// Progress of a long job on stderr: a redrawn bar on a terminal, a plain line every 10% otherwise.
class Progress {
 public:
  explicit Progress(std::string label);
  ~Progress();
  void operator()(int done, int total);

 private:
  std::string label_;
  bool terminal_;
  int last_tenth_ = -1;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_draw_{};
};

void AddScanCommands(CLI::App& app);
void AddDemoCommand(CLI::App& app);
void AddInspectCommand(CLI::App& app);
void AddMeshCommands(CLI::App& app);
void AddSimulateCommand(CLI::App& app);
void AddReconstructCommand(CLI::App& app);
void AddCalibrateCommand(CLI::App& app);
void AddLabelCommand(CLI::App& app);
void AddVoxelizeCommand(CLI::App& app);
void AddDatasetCommands(CLI::App& app);
void AddTrainCommands(CLI::App& app);
void AddInferCommand(CLI::App& app);
void AddEvalCommand(CLI::App& app);

}  // namespace keyshape::cli
