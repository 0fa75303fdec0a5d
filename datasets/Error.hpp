#pragma once
/// Errors shared by every keyshape stage: preconditions that throw with the offending values, and
/// input errors that name the file and frame. A library never prints and never aborts; `main` catches.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

namespace keyshape {

/// Bad data read from disk: names the file, the frame (when there is one) and what is wrong.
class InputError : public std::runtime_error {
 public:
  InputError(const std::filesystem::path& file, std::optional<int64_t> frame, const std::string& what);
  InputError(const std::filesystem::path& file, const std::string& what) : InputError(file, std::nullopt, what) {}
  const std::filesystem::path& file() const { return file_; }
  std::optional<int64_t> frame() const { return frame_; }
  /// The bare complaint, without file and frame.
  const std::string& reason() const { return reason_; }

 private:
  std::filesystem::path file_;
  std::optional<int64_t> frame_;
  std::string reason_;
};

namespace internal {
template <typename... Values>
[[noreturn]] void ThrowPrecondition(const char* condition, const char* names, const Values&... values) {
  std::ostringstream out;
  out << "failed: " << condition;
  if constexpr (sizeof...(values) > 0) {
    out << " (" << names << " = ";
    const char* separator = "";
    ((out << separator << values, separator = ", "), ...);
    out << ")";
  }
  throw std::invalid_argument(out.str());
}
}  // namespace internal

}  // namespace keyshape

/// Throws std::invalid_argument naming the condition and the values when `cond` is false; never compiled out.
#define KS_THROW_UNLESS(cond, ...)                                                        \
  do {                                                                                   \
    if (!(cond)) ::keyshape::internal::ThrowPrecondition(#cond, #__VA_ARGS__ __VA_OPT__(,) __VA_ARGS__); \
  } while (false)
