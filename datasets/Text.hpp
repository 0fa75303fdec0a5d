#pragma once
/// Small text helpers shared by the readers: exact number parsing and printing, whitespace splitting.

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

}  // namespace keyshape
