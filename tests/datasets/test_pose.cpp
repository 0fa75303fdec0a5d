#include <gtest/gtest.h>

#include "datasets/Associate.hpp"
#include "datasets/Error.hpp"
#include "datasets/Pose.hpp"
#include "tests/common/Fixtures.hpp"

namespace keyshape {
namespace {

TEST(Pose, ParsesTumLineWithTabsAndTrailingWhitespace) {
  const auto pose = ParseTumLine("1341841278.8427\t-2.5508\t0.9872\t1.1019\t-0.4871\t0.7673\t-0.3519\t0.2239\t\r");
  EXPECT_EQ(pose.stamp, 1341841278.8427);
  EXPECT_EQ(pose.T_world_camera.translation(), Eigen::Vector3d(-2.5508, 0.9872, 1.1019));
  const Eigen::Quaterniond q = Eigen::Quaterniond(0.2239, -0.4871, 0.7673, -0.3519).normalized();
  EXPECT_LT((pose.T_world_camera.linear() - q.toRotationMatrix()).norm(), 1e-15);
}

TEST(Pose, RejectsBadLines) {
  EXPECT_THROW(ParseTumLine("0 1 2 3 0 0 0"), std::invalid_argument);             // 7 fields
  EXPECT_THROW(ParseTumLine("0 1 2 3 0 0 0 1 5"), std::invalid_argument);         // 9 fields
  EXPECT_THROW(ParseTumLine("0 1 2 x 0 0 0 1"), std::invalid_argument);           // not a number
  EXPECT_THROW(ParseTumLine("0 1 2 3 nan 0 0 1"), std::invalid_argument);         // NaN quaternion
  EXPECT_THROW(ParseTumLine("0 inf 2 3 0 0 0 1"), std::invalid_argument);         // infinite translation
  EXPECT_THROW(ParseTumLine("0 1 2 3 0 0 0 2"), std::invalid_argument);           // norm 2
  EXPECT_THROW(ParseTumLine("0 1 2 3 0 0 0 0"), std::invalid_argument);           // norm 0
  EXPECT_NO_THROW(ParseTumLine("0 1 2 3 0 0 0 1.005"));                            // normalised
}

TEST(Pose, FormatReadsBackExactly) {
  for (int i = 0; i < 50; ++i) {
    const StampedPose pose{static_cast<double>(i), test::SyntheticPose(i)};
    const std::string line = FormatTumLine(pose);
    const StampedPose parsed = ParseTumLine(line);
    EXPECT_EQ(parsed.stamp, pose.stamp);
    EXPECT_EQ(parsed.T_world_camera.translation(), pose.T_world_camera.translation());
    EXPECT_LT((parsed.T_world_camera.linear() - pose.T_world_camera.linear()).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(Pose, ReadTrajectoryNamesFileAndLine) {
  const auto dir = test::TempDir();
  test::WriteText(dir / "good.txt", "# comment\n\n0 1 2 3 0 0 0 1\n1 1 2 3 0 0 1 0\n");
  EXPECT_EQ(ReadTumTrajectory(dir / "good.txt").size(), 2u);
  test::WriteText(dir / "bad.txt", "0 1 2 3 0 0 0 1\n1 1 2 3 0 0 0 3\n");
  try {
    ReadTumTrajectory(dir / "bad.txt");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("bad.txt"), std::string::npos);
    EXPECT_NE(std::string(error.what()).find("line 2"), std::string::npos) << error.what();
  }
  EXPECT_THROW(ReadTumTrajectory(dir / "missing.txt"), InputError);
}

TEST(Associate, GreedyByDifferenceLikeAssociatePy) {
  // 1.003 is 0.003 from 1.000 but 0.001 from 1.004: the closest pair is taken first, so 1.003 gets 1.004
  // and 0.990 gets 1.000.
  const std::vector<double> first{0.990, 1.003}, second{1.000, 1.004, 2.0};
  const auto matches = AssociateByTimestamp(first, second, 0.02);
  ASSERT_EQ(matches.size(), 2u);
  EXPECT_EQ(matches[0], std::make_pair(0, 0));
  EXPECT_EQ(matches[1], std::make_pair(1, 1));
  EXPECT_TRUE(AssociateByTimestamp({0.0}, {0.5}, 0.02).empty());
  EXPECT_THROW(AssociateByTimestamp({0.0}, {0.0}, 0.0), std::invalid_argument);
}

TEST(Associate, EachStampUsedOnce) {
  const auto matches = AssociateByTimestamp({1.0, 1.001, 1.002}, {1.0005}, 0.02);
  ASSERT_EQ(matches.size(), 1u);
}

}  // namespace
}  // namespace keyshape
