// JsonInt: the readers' integers. A damaged file's 7.8e94 in an integer field was a cast outside int's range
// (undefined behaviour, found by the model_metadata fuzzer); it must be refused as a type error instead.
#include <gtest/gtest.h>

#include "datasets/Category.hpp"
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

TEST(Category, BuiltinGridsAndTheMirrorOfSidedKeypoints) {
  EXPECT_EQ(BuiltinGridExtent("mug"), 0.24);
  EXPECT_EQ(BuiltinGridExtent("shoe"), 0.40);
  EXPECT_FALSE(BuiltinGridExtent("bowl").has_value());
  EXPECT_FALSE(BuiltinGridExtent("").has_value());
  // The built-in categories' keypoints lie on their plane of symmetry: each is its own image.
  EXPECT_EQ(KeypointMirror({"bottom_center", "top_center", "handle_center"}), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(KeypointMirror({"toe_top", "toe_bottom", "heel_bottom", "heel_top", "tongue", "sole_center"}),
            (std::vector<int>{0, 1, 2, 3, 4, 5}));
  // Sides swap, as prefixes or suffixes; a side without its other stays.
  EXPECT_EQ(KeypointMirror({"left_eye", "nose", "right_eye", "handle_right", "handle_left", "left_only"}),
            (std::vector<int>{2, 1, 0, 4, 3, 5}));
  EXPECT_EQ(KeypointMirror({"leftover", "rightmost"}), (std::vector<int>{0, 1}));  // no side: no "_" after it
  EXPECT_EQ(KeypointMirrorProblem({2, 1, 0}, 3), "");
  EXPECT_NE(KeypointMirrorProblem({1, 2, 0}, 3), "");  // not a pair swapping both ways
  EXPECT_NE(KeypointMirrorProblem({0, 3, 2}, 3), "");  // out of range
  EXPECT_NE(KeypointMirrorProblem({0, -1}, 2), "");
  EXPECT_NE(KeypointMirrorProblem({0}, 2), "");  // a count that differs
}

}  // namespace
}  // namespace keyshape
