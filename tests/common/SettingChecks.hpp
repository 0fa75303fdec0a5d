#pragma once
/// Checks of configs that describe their settings once (datasets/Settings.hpp): every setting a visit lists, and a
/// way to change any one of them.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "datasets/Settings.hpp"

namespace keyshape::test {

/// The settings `config` visits, in order.
template <typename Config>
std::vector<Setting> VisitedSettings(const Config& config) {
  std::vector<Setting> settings;
  config.Visit([&](const Setting& setting, const auto&) { settings.push_back(setting); });
  return settings;
}

/// Setting k of `config` (in visit order) changed to another value of its type.
template <typename Config>
void ChangeSetting(Config& config, int k) {
  int at = 0;
  config.Visit([&](const Setting&, auto& value) {
    using T = std::decay_t<decltype(value)>;
    if (at++ != k) return;
    if constexpr (std::is_same_v<T, bool>) {
      value = !value;
    } else if constexpr (std::is_floating_point_v<T>) {
      value = std::isfinite(value) ? static_cast<T>(value * 2 + 1) : T(0);
    } else if constexpr (std::is_arithmetic_v<T>) {
      value = static_cast<T>(value * 2 + 1);
    } else if constexpr (std::is_enum_v<T>) {
      value = static_cast<T>(static_cast<int>(value) == 0 ? 1 : 0);
    } else if constexpr (std::is_same_v<T, std::string>) {
      value += "-other";
    } else if constexpr (std::is_same_v<T, std::filesystem::path>) {
      value = value.string() + "-other";
    } else if constexpr (std::is_same_v<T, std::vector<int>>) {
      value.push_back(1);
    } else if constexpr (std::is_same_v<T, std::optional<Eigen::AlignedBox3d>>) {
      value = Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 1));
    } else {
      static_assert(sizeof(T) == 0, "ChangeSetting: a setting type it cannot change");
    }
  });
}

/// `keyshape COMMAND --help` lists every flag that `config` visits, with its help text; or, when `keys` is given, the
/// flags of those settings alone (a command that offers a few of a large config's settings).
template <typename Config>
void ExpectHelpListsEveryFlag(const std::string& command, const Config& config, const std::vector<std::string>& keys = {}) {
  std::string help;
  FILE* pipe = popen((std::string(KEYSHAPE_BINARY) + " " + command + " --help").c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0;) help.append(buffer, n);
  ASSERT_EQ(pclose(pipe), 0) << help;
  size_t flags = 0;
  config.Visit([&](const Setting& setting, const auto&) {
    std::string flag = setting.flag;
    if (flag.starts_with("!")) flag = flag.substr(1);
    if (flag.empty()) return;
    if (!keys.empty() && std::find(keys.begin(), keys.end(), setting.key) == keys.end()) return;
    ++flags;
    bool listed = false;  // as itself, not as the start of a longer flag
    for (size_t at = help.find(flag); at != std::string::npos && !listed; at = help.find(flag, at + 1)) {
      const char next = at + flag.size() < help.size() ? help[at + flag.size()] : ' ';
      listed = !std::isalnum(static_cast<unsigned char>(next)) && next != '-';
    }
    EXPECT_TRUE(listed) << flag;
    EXPECT_NE(help.find(setting.help), std::string::npos) << setting.help;
  });
  EXPECT_GT(flags, 0u);
  if (!keys.empty()) {
    EXPECT_EQ(flags, keys.size()) << "a key that is not a flagged setting of the config";
  }
}

}  // namespace keyshape::test
