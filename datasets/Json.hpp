#pragma once
/// Checked integers from JSON. nlohmann's get<int>() casts a floating-point value to int, which is undefined
/// behaviour outside int's range (7.8e94, say, in a damaged file); every reader of a keyshape file takes its
/// integers through JsonInt instead, so a fraction or an out-of-range number is refused as a type error.

#include <cstdint>
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>

namespace keyshape {

/// The value as an int; throws nlohmann::json::type_error unless it is an integer within int's range.
inline int JsonInt(const nlohmann::json& value) {
  constexpr auto kMax = static_cast<uint64_t>(std::numeric_limits<int>::max());
  const bool fits = (value.is_number_unsigned() && value.get<uint64_t>() <= kMax) ||
                    (value.is_number_integer() && !value.is_number_unsigned() &&
                     value.get<int64_t>() >= std::numeric_limits<int>::min() && value.get<int64_t>() <= int64_t(kMax));
  if (!fits) throw nlohmann::json::type_error::create(302, "expected an integer, got " + value.dump(), &value);
  return static_cast<int>(value.get<int64_t>());
}

/// Every element of a JSON array as an int (JsonInt's rules); throws nlohmann::json::type_error otherwise.
inline std::vector<int> JsonInts(const nlohmann::json& array) {
  if (!array.is_array()) throw nlohmann::json::type_error::create(302, "expected a list, got " + array.dump(), &array);
  std::vector<int> values;
  for (const auto& value : array) values.push_back(JsonInt(value));
  return values;
}

}  // namespace keyshape
