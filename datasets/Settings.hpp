#pragma once
/// Settings described once. A config struct lists its fields in one `Visit` function, each with a `Setting`: its key
/// in fingerprints and files, the CLI flag that sets it, its help text, its check. The fingerprint of a run, the
/// resume check, the model's metadata and the CLI's options all read that one list (after Drake's Serialize), so a
/// new field is added in one place and cannot be forgotten in another. A config that holds others visits them in
/// its own Visit.
///
///   template <typename Self, typename Visitor>
///   static void VisitFields(Self& c, Visitor&& v) {
///     v(Setting{.key = "epochs", .flag = "--epochs", .help = "Passes over the train split", .check = kPositive},
///       c.epochs);
///     ...
///   }

#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "datasets/Text.hpp"

namespace keyshape {

/// What a flag's value must be. kBytes: a byte count, with an optional unit (500M, 2G).
enum class SettingCheck { kNone, kPositive, kNonNegative, kBytes };

struct Setting {
  const char* key = "";   ///< its name in fingerprints and files ("batch_size"; "icp.huber_m" in a nested config)
  const char* flag = "";  ///< the CLI flag ("--batch-size"; "!--no-flip" for a flag that clears a bool); "": none
  const char* help = "";
  SettingCheck check = SettingCheck::kNone;
  double min = -std::numeric_limits<double>::infinity();  ///< the range a number's flag accepts
  double max = std::numeric_limits<double>::infinity();
  std::vector<std::string> choices;  ///< the values allowed, when they are few
  bool fingerprint = true;   ///< part of what a run's outputs depend on: in its fingerprint and its resume check
  bool required = false;     ///< a flag the command cannot run without
  bool show_default = true;  ///< the help shows the default value
  /// Came after its config's fingerprint was first written: it enters the fingerprint only when it differs from its
  /// default, so that the stamps and scans made before it stay valid. New settings are added this way.
  bool added_later = false;
  /// In the fingerprint the value joins the array `group` (in visit order) instead of a key of its own. A group whose
  /// first setting is added later enters whole when that setting differs from its default (it switches the group on).
  const char* group = "";
  /// The field holds the flag's value times this: 1e-3 for a flag in millimetres that sets a field in metres.
  double flag_scale = 1;
};

/// The thread count of a stage, `key`: the flag --threads (0: one per core); outputs do not depend on it.
inline Setting ThreadsSetting(const char* key) {
  return Setting{.key = key,
                 .flag = "--threads",
                 .help = "Threads (0: one per core)",
                 .check = SettingCheck::kNonNegative,
                 .fingerprint = false,
                 .show_default = false};
}

/// A setting's value as JSON: numbers, bools and text as themselves, a path as text, a box as [min..., max...] or
/// null when unset. Other types convert through their `to_json`.
template <typename T>
nlohmann::json SettingValue(const T& value) {
  if constexpr (std::is_same_v<T, std::filesystem::path>) {
    return value.string();
  } else if constexpr (std::is_same_v<T, std::optional<Eigen::AlignedBox3d>>) {
    if (!value) return nullptr;
    return {value->min().x(), value->min().y(), value->min().z(), value->max().x(), value->max().y(), value->max().z()};
  } else {
    return value;
  }
}

/// One fingerprinted setting of a config, its value and its default's.
struct SettingEntry {
  Setting setting;
  nlohmann::json value, default_value;
  bool IsDefault() const { return value.dump() == default_value.dump(); }  // dump: NaN reads as null on both sides
};

/// The fingerprinted settings of `config` in visit order, with the values of a default-constructed Config.
template <typename Config>
std::vector<SettingEntry> FingerprintEntries(const Config& config) {
  std::vector<SettingEntry> entries;
  config.Visit([&](const Setting& setting, const auto& value) {
    if (setting.fingerprint) entries.push_back({setting, SettingValue(value), nullptr});
  });
  size_t k = 0;
  const Config defaults{};
  defaults.Visit([&](const Setting& setting, const auto& value) {
    if (setting.fingerprint) entries.at(k++).default_value = SettingValue(value);
  });
  return entries;
}

/// Whether `entries[k]` enters the fingerprint (Setting::added_later, Setting::group).
inline bool Enters(const std::vector<SettingEntry>& entries, size_t k) {
  const Setting& setting = entries[k].setting;
  if (*setting.group == '\0') return !setting.added_later || !entries[k].IsDefault();
  for (const SettingEntry& first : entries) {
    if (std::string(first.setting.group) == setting.group) return !first.setting.added_later || !first.IsDefault();
  }
  return true;
}

/// The fingerprinted settings of `config` (a struct with a `Visit(visitor)`), as a JSON object {key: value}; grouped
/// ones as {group: [value, ...]}.
template <typename Config>
nlohmann::json FingerprintJson(const Config& config) {
  const std::vector<SettingEntry> entries = FingerprintEntries(config);
  nlohmann::json json = nlohmann::json::object();
  for (size_t k = 0; k < entries.size(); ++k) {
    if (!Enters(entries, k)) continue;
    const Setting& setting = entries[k].setting;
    if (*setting.group == '\0') {
      json[setting.key] = entries[k].value;
    } else {
      json[setting.group].push_back(entries[k].value);
    }
  }
  return json;
}

/// The fingerprinted settings of `config` as one line of text, in the layout of fingerprints older than JSON ones:
/// every number (FormatDouble) followed by ",", in visit order; then every text setting as it is; then every setting
/// added later that differs from its default, as key=value;.
template <typename Config>
std::string FingerprintText(const Config& config) {
  const std::vector<SettingEntry> entries = FingerprintEntries(config);
  std::string numbers, texts, later;
  for (size_t k = 0; k < entries.size(); ++k) {
    const SettingEntry& entry = entries[k];
    if (!Enters(entries, k)) continue;
    if (entry.setting.added_later) {
      later += std::string(entry.setting.key) + "=" + entry.value.dump() + ";";
    } else if (entry.value.is_number()) {
      numbers += FormatDouble(entry.value.get<double>()) + ",";
    } else if (entry.value.is_string()) {
      texts += entry.value.get<std::string>();
    } else {
      texts += entry.value.dump();
    }
  }
  return numbers + texts + later;
}

}  // namespace keyshape
