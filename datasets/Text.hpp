#pragma once
/// Small text helpers shared by the readers: exact number parsing and printing, whitespace splitting.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace keyshape {

/// Parses a number with std::from_chars; the whole token must be consumed. nullopt otherwise.
std::optional<double> ParseDouble(std::string_view token);
/// Shortest decimal text that reads back to exactly `value`.
std::string FormatDouble(double value);
/// Splits on spaces, tabs and carriage returns, dropping empty tokens.
std::vector<std::string_view> SplitWhitespace(std::string_view line);

/// FNV-1a hash of texts, for fingerprints of a job's inputs (not for security).
class Fingerprint {
 public:
  void Add(std::string_view text) {
    for (const unsigned char c : text) hash_ = (hash_ ^ c) * 1099511628211ull;
  }
  /// 16 hexadecimal digits.
  std::string Hex() const;

 private:
  uint64_t hash_ = 1469598103934665603ull;
};

}  // namespace keyshape
