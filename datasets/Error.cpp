#include "datasets/Error.hpp"

namespace keyshape {
namespace {
std::string Describe(const std::filesystem::path& file, std::optional<int64_t> frame, const std::string& what) {
  std::string text = file.string();
  if (frame) text += " (frame " + std::to_string(*frame) + ")";
  return text + ": " + what;
}
}  // namespace

InputError::InputError(const std::filesystem::path& file, std::optional<int64_t> frame, const std::string& what)
    : std::runtime_error(Describe(file, frame, what)), file_(file), frame_(frame), reason_(what) {}

}  // namespace keyshape
