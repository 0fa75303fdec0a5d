#pragma once
/// Settings described once. A config struct lists its fields in one `Visit` function, each with a `Setting`: its key
/// in fingerprints and files, the CLI flag that sets it, its help text, its check. The fingerprint of a run, the
/// resume check, the model's metadata and the CLI's options all read that one list (after Drake's Serialize), so a
/// new field is added in one place and cannot be forgotten in another.
///
///   template <typename Self, typename Visitor>
///   static void VisitFields(Self& c, Visitor&& v) {
///     v(Setting{.key = "epochs", .flag = "--epochs", .help = "Passes over the train split", .check = kPositive},
///       c.epochs);
///     ...
///   }

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace keyshape {

/// What a flag's value must be.
enum class SettingCheck { kNone, kPositive, kNonNegative };

struct Setting {
  const char* key = "";   ///< its name in fingerprints and files ("batch_size")
  const char* flag = "";  ///< the CLI flag ("--batch-size"; "!--no-flip" for a flag that clears a bool); "": none
  const char* help = "";
  SettingCheck check = SettingCheck::kNone;
  std::vector<std::string> choices;  ///< the values allowed, when they are few
  bool fingerprint = true;   ///< part of what a run's outputs depend on: in its fingerprint and its resume check
  bool required = false;     ///< a flag the command cannot run without
  bool show_default = true;  ///< the help shows the default value
};

/// The fingerprinted settings of `config` (a struct with a `Visit(visitor)`), as a JSON object {key: value}.
template <typename Config>
nlohmann::json FingerprintJson(const Config& config) {
  nlohmann::json json = nlohmann::json::object();
  config.Visit([&](const Setting& setting, const auto& value) {
    if (setting.fingerprint) json[setting.key] = value;
  });
  return json;
}

}  // namespace keyshape
