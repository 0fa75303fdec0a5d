#pragma once
/// Shared glue of the subcommands: usage errors, progress display, the registration functions.

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <CLI/CLI.hpp>

#include "datasets/Settings.hpp"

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

/// One flag from a config's setting (datasets/Settings.hpp): an option, or a flag for a bool; its check, choices and
/// default as the setting says. Settings without a flag are left out.
template <typename T>
void AddSetting(CLI::App* sub, const Setting& setting, T& value) {
  if (*setting.flag == '\0') return;
  if constexpr (std::is_same_v<T, bool>) {
    sub->add_flag(setting.flag, value, setting.help);
  } else {
    CLI::Option* option = sub->add_option(setting.flag, value, setting.help);
    if (setting.check == SettingCheck::kPositive) option->check(std::is_integral_v<T> ? CLI::PositiveNumber : kPositive);
    if (setting.check == SettingCheck::kNonNegative) option->check(CLI::NonNegativeNumber);
    if constexpr (std::is_arithmetic_v<T>) {
      if (std::isfinite(setting.min) || std::isfinite(setting.max)) {
        option->check(CLI::Range(static_cast<T>(setting.min), static_cast<T>(setting.max)));
      }
    }
    if (!setting.choices.empty()) option->check(CLI::IsMember(setting.choices));
    if (setting.required) option->required();
    if (setting.show_default) option->capture_default_str();
  }
}

/// Every flag of `config` (a struct with a `Visit(visitor)`), in the order it lists its settings.
template <typename Config>
void AddSettings(CLI::App* sub, Config& config) {
  config.Visit([sub](const Setting& setting, auto& value) { AddSetting(sub, setting, value); });
}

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
