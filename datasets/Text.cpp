#include "datasets/Text.hpp"

#include <cstdio>

#include <algorithm>
#include <charconv>

#include "datasets/Error.hpp"

namespace keyshape {

std::vector<std::string_view> SplitWhitespace(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t position = 0;
  while (position < line.size()) {
    const size_t begin = line.find_first_not_of(" \t\r", position);
    if (begin == std::string_view::npos) break;
    const size_t end = std::min(line.find_first_of(" \t\r", begin), line.size());
    tokens.push_back(line.substr(begin, end - begin));
    position = end;
  }
  return tokens;
}

std::optional<double> ParseDouble(std::string_view token) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  double value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size()) return std::nullopt;
  return value;
}

std::string FormatDouble(double value) {
  char buffer[64];
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  KS_THROW_UNLESS(error == std::errc(), value);
  return std::string(buffer, end);
}

std::string Fingerprint::Hex() const {
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(hash_));
  return text;
}

}  // namespace keyshape
