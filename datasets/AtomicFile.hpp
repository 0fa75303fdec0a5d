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

/// A temporary sibling name for `path` that is unique to this process: "<dir>/.<name>.tmp-<pid>".
std::filesystem::path TemporarySibling(const std::filesystem::path& path);

}  // namespace keyshape
