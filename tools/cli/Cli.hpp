#pragma once
/// Shared glue of the subcommands: usage errors, progress display, the registration functions.

#include <chrono>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>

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

/// A flag check for numbers that may be zero but not negative: "must be a non-negative number, got -1".
inline const CLI::Validator kNonNegative(
    [](std::string& value) {
      try {
        if (std::stod(value) >= 0) return std::string();
      } catch (const std::exception&) {
      }
      return "must be a non-negative number, got " + value;
    },
    "NONNEGATIVE");

/// A box flag "x0,y0,z0,x1,y1,z1" (metres): six numbers, each low below its high.
Eigen::AlignedBox3d ParseBox(const std::string& flag, const std::string& text);

/// One flag from a config's setting (datasets/Settings.hpp): an option, or a flag for a bool; its check, choices, range,
/// scale and default as the setting says. Settings without a flag are left out.
template <typename T>
void AddSetting(CLI::App* sub, const Setting& setting, T& value) {
  if (*setting.flag == '\0') return;
  CLI::Option* option = nullptr;
  if constexpr (std::is_same_v<T, bool>) {
    sub->add_flag(setting.flag, value, setting.help);
    return;
  } else if constexpr (std::is_same_v<T, std::optional<Eigen::AlignedBox3d>>) {
    const std::string flag = setting.flag;
    option = sub->add_option_function<std::string>(
        setting.flag, [&value, flag](const std::string& text) { value = ParseBox(flag, text); }, setting.help);
  } else if constexpr (std::is_floating_point_v<T>) {
    const double scale = setting.flag_scale;
    if (scale == 1) {
      option = sub->add_option(setting.flag, value, setting.help);
    } else {
      option = sub->add_option_function<double>(
          setting.flag, [&value, scale](const double& x) { value = static_cast<T>(x * scale); }, setting.help);
      if (setting.show_default) option->default_str(FormatDouble(value / scale));
    }
  } else {
    option = sub->add_option(setting.flag, value, setting.help);
  }
  if (setting.check == SettingCheck::kPositive) option->check(std::is_integral_v<T> ? CLI::PositiveNumber : kPositive);
  if (setting.check == SettingCheck::kNonNegative) option->check(kNonNegative);
  if (setting.check == SettingCheck::kBytes) option->transform(CLI::AsSizeValue(false));
  if constexpr (std::is_arithmetic_v<T>) {
    if (std::isfinite(setting.min) || std::isfinite(setting.max)) {
      option->check(CLI::Range(static_cast<T>(setting.min), static_cast<T>(setting.max)));
    }
  }
  if (!setting.choices.empty()) option->check(CLI::IsMember(setting.choices));
  if (setting.required) option->required();
  if (setting.show_default && setting.flag_scale == 1) option->capture_default_str();
}

/// Every flag of `config` (a struct with a `Visit(visitor)`), in the order it lists its settings.
template <typename Config>
void AddSettings(CLI::App* sub, Config& config) {
  config.Visit([sub](const Setting& setting, auto& value) { AddSetting(sub, setting, value); });
}

/// The flags of the settings `keys` of `config`, in that order: for a command that offers a few of a large config's
/// settings. A key that is not a flagged setting of `config` is a programming error.
template <typename Config>
void AddSettings(CLI::App* sub, Config& config, std::initializer_list<std::string_view> keys) {
  for (const std::string_view key : keys) {
    bool found = false;
    config.Visit([&](const Setting& setting, auto& value) {
      if (key != setting.key || *setting.flag == '\0') return;
      AddSetting(sub, setting, value);
      found = true;
    });
    if (!found) throw std::logic_error("AddSettings: no flagged setting " + std::string(key));
  }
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
void AddPlanCommand(CLI::App& app);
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
