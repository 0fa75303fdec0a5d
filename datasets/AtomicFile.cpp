#include "datasets/AtomicFile.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include "datasets/Error.hpp"

namespace keyshape {
namespace fs = std::filesystem;

namespace {
fs::path TemporarySibling(const fs::path& path) {
  return path.parent_path() / ("." + path.filename().string() + kTemporaryMarker + std::to_string(::getpid()));
}
}  // namespace

void WriteFileAtomic(const fs::path& path, std::string_view bytes) {
  const fs::path temporary = TemporarySibling(path);
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path, std::string("cannot create file: ") + std::strerror(errno));
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      out.close();
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw InputError(path, "write failed (disk full?)");
    }
  }
  std::error_code error;
  fs::rename(temporary, path, error);
  if (error) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw InputError(path, "cannot rename into place: " + error.message());
  }
}

std::string ReadFileBytes(const fs::path& path) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) {
    throw InputError(path, fs::exists(path, error) ? "not a regular file" : "file not found");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return std::move(buffer).str();
}

void ReplaceFolder(const std::filesystem::path& staging, const std::filesystem::path& out) {
  std::error_code error;
  if (std::filesystem::exists(out, error)) {
    std::filesystem::path old = out;
    old += ".old-" + std::to_string(::getpid());
    std::filesystem::rename(out, old);
    std::filesystem::rename(staging, out);
    std::filesystem::remove_all(old, error);
  } else {
    std::filesystem::rename(staging, out);
  }
}

}  // namespace keyshape
