// JsonInt: the readers' integers. A damaged file's 7.8e94 in an integer field was a cast outside int's range
// (undefined behaviour, found by the model_metadata fuzzer); it must be refused as a type error instead.
#include <gtest/gtest.h>

#include "datasets/Json.hpp"

namespace keyshape {
namespace {

TEST(Json, IntegersWithinIntAreReadAndEverythingElseIsATypeError) {
  using nlohmann::json;
  EXPECT_EQ(JsonInt(json::parse("32")), 32);
  EXPECT_EQ(JsonInt(json::parse("-2147483648")), -2147483648LL);
  EXPECT_EQ(JsonInt(json::parse("2147483647")), 2147483647);
  for (const char* bad : {"7.77778e+94", "-3e40", "32.0", "2.5", "2147483648", "-2147483649", "18446744073709551615",
                          "\"32\"", "null", "true", "[32]"}) {
    EXPECT_THROW(JsonInt(json::parse(bad)), json::type_error) << bad;
  }
  EXPECT_EQ(JsonInts(json::parse("[1, -2, 3]")), (std::vector<int>{1, -2, 3}));
  EXPECT_THROW(JsonInts(json::parse("[1, 1e300]")), json::type_error);
  EXPECT_THROW(JsonInts(json::parse("7")), json::type_error);
}

}  // namespace
}  // namespace keyshape
