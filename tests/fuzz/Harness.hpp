#pragma once
/// One fuzz target per reader. Each target feeds its bytes to a keyshape reader and accepts exactly one outcome for
/// bad bytes: keyshape::InputError, the error that names the file. Anything else that escapes (another exception, a
/// crash, a sanitizer report, a hang) is a finding.
///
/// KEYSHAPE_FUZZ_TARGET(name) { ... } defines the target's body, which returns true when the bytes were read. Built as a libFuzzer program (KEYSHAPE_FUZZ_MAIN,
/// the fuzz preset) it is LLVMFuzzerTestOneInput; built into test_fuzz_corpus it registers itself, and the test
/// replays tests/fuzz/corpus/<name>/ and tests/fuzz/regressions/<name>/ through it in every build.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <stdexcept>
#include <string_view>

namespace keyshape::fuzz {

/// True when the reader read the bytes, false when it refused them with an InputError.
using Target = bool (*)(const uint8_t* data, size_t size);

/// The targets of this program, by name.
std::map<std::string, Target>& Targets();
inline bool Register(const char* name, Target target) { return Targets().emplace(name, target).second; }

/// A folder of this process's own under the temporary directory, made on first use (readers take paths).
const std::filesystem::path& Scratch();
/// Writes `bytes` to `path` (not atomically: the harness owns the folder).
void WriteBytes(const std::filesystem::path& path, std::string_view bytes);
/// Notes why a reader refused the bytes (the test prints it for a refused seed); returns false.
bool Refused(const std::exception& error);
/// What the last refusal said.
const std::string& LastRefusal();
inline std::string_view View(const uint8_t* data, size_t size) { return {reinterpret_cast<const char*>(data), size}; }

}  // namespace keyshape::fuzz

#ifdef KEYSHAPE_FUZZ_MAIN
#define KEYSHAPE_FUZZ_ENTRY(name)                                                   \
  extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {         \
    name(data, size);                                                               \
    return 0;                                                                       \
  }
#else
#define KEYSHAPE_FUZZ_ENTRY(name) [[maybe_unused]] static const bool registered_##name = ::keyshape::fuzz::Register(#name, name);
#endif

#define KEYSHAPE_FUZZ_TARGET(name)                      \
  static bool name(const uint8_t* data, size_t size);   \
  KEYSHAPE_FUZZ_ENTRY(name)                             \
  static bool name(const uint8_t* data, size_t size)
