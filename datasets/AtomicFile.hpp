#pragma once
/// Atomic file output: write to a temporary name beside the target, then rename over it, so an
/// interrupted run never leaves a half-written file under the final name.

#include <filesystem>
#include <string>
#include <string_view>

namespace keyshape {

/// Writes `bytes` to `path` atomically (temporary sibling + rename). Throws InputError naming `path` on failure.
void WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes);

/// Reads a whole file. Throws InputError naming `path` when it is missing or unreadable.
std::string ReadFileBytes(const std::filesystem::path& path);

/// Moves a finished staging folder to `out` atomically, replacing an earlier `out` only now that the new one is whole
/// (the old one is renamed aside, then removed).
void ReplaceFolder(const std::filesystem::path& staging, const std::filesystem::path& out);

/// Marks the temporary files of WriteFileAtomic: "<dir>/.<name>.tmp-<pid>". A file whose name holds it is
/// the leftover of a write that was cut short.
inline constexpr const char* kTemporaryMarker = ".tmp-";

}  // namespace keyshape
