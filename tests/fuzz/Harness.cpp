#include "tests/fuzz/Harness.hpp"

#include <fstream>
#include <stdexcept>

#include <unistd.h>

namespace keyshape::fuzz {
namespace fs = std::filesystem;

std::map<std::string, Target>& Targets() {
  static std::map<std::string, Target> targets;
  return targets;
}

const fs::path& Scratch() {
  static const fs::path folder = [] {
    const fs::path path = fs::temp_directory_path() / ("keyshape-fuzz-" + std::to_string(getpid()));
    fs::create_directories(path);
    return path;
  }();
  return folder;
}

namespace {
std::string& Refusal() {
  static std::string refusal;
  return refusal;
}
}  // namespace

bool Refused(const std::exception& error) {
  Refusal() = error.what();
  return false;
}

const std::string& LastRefusal() { return Refusal(); }

void WriteBytes(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("fuzz harness: cannot write " + path.string());
}

}  // namespace keyshape::fuzz
