// Every fuzz target over its seed corpus (tests/fuzz/corpus/<target>/) and the inputs fuzzing once found
// (tests/fuzz/regressions/<target>/): each must end in keyshape::InputError or be read, never anything else; every
// seed must be read.
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "tests/fuzz/Harness.hpp"

namespace keyshape::fuzz {
namespace {
namespace fs = std::filesystem;

std::vector<fs::path> Inputs(const fs::path& folder) {
  std::vector<fs::path> files;
  if (fs::is_directory(folder)) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      if (entry.is_regular_file()) files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(FuzzCorpus, EveryTargetHasSeeds) {
  ASSERT_EQ(Targets().size(), 13u);
  for (const auto& [name, target] : Targets()) {
    EXPECT_GE(Inputs(fs::path(KEYSHAPE_FUZZ_DIR) / "corpus" / name).size(), 2u) << name << " has no seed corpus";
  }
}

TEST(FuzzCorpus, EveryInputIsReadOrRefusedWithAnInputError) {
  int replayed = 0;
  for (const auto& [name, target] : Targets()) {
    for (const char* kind : {"corpus", "regressions"}) {
      for (const auto& file : Inputs(fs::path(KEYSHAPE_FUZZ_DIR) / kind / name)) {
        std::ifstream in(file, std::ios::binary);
        const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        SCOPED_TRACE(file.string());
        bool read = false;
        EXPECT_NO_THROW(read = target(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
        // The seeds are valid files of their format, so that fuzzing starts deep inside the reader.
        if (kind == std::string("corpus")) {
          EXPECT_TRUE(read) << "the seed is refused: " << LastRefusal();
        }
        ++replayed;
      }
    }
  }
  EXPECT_GT(replayed, 0);
  std::error_code ignored;
  fs::remove_all(Scratch(), ignored);
}

}  // namespace
}  // namespace keyshape::fuzz
