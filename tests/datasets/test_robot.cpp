#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

#include "datasets/Error.hpp"
#include "datasets/Robot.hpp"
#include "tests/common/Fixtures.hpp"

namespace keyshape {
namespace {
namespace fs = std::filesystem;
constexpr double kPi = std::numbers::pi;

KinematicChain Iiwa14(const std::string& tip = "iiwa_link_ee") {
  return KinematicChain::FromUrdfText(KinematicChain::BuiltinUrdf("iiwa14"), "iiwa14.urdf",
                                      KinematicChain::BuiltinBaseLink("iiwa14"), tip);
}

Eigen::Isometry3d Rotation(const Eigen::Vector3d& axis, double angle) {
  return Eigen::Isometry3d(Eigen::AngleAxisd(angle, axis));
}

Eigen::Isometry3d Translation(double x, double y, double z) {
  return Eigen::Isometry3d(Eigen::Translation3d(x, y, z));
}

/// Uniform within each joint's limits shrunk by `margin`.
Eigen::VectorXd RandomQ(const KinematicChain& chain, std::mt19937& rng, double margin = 0) {
  Eigen::VectorXd q(chain.dof());
  for (int i = 0; i < chain.dof(); ++i) {
    const ChainJoint& joint = chain.joints()[i];
    q[i] = std::uniform_real_distribution<double>(joint.lower + margin, joint.upper - margin)(rng);
  }
  return q;
}

/// The KUKA LBR iiwa 14 R820 in standard Denavit-Hartenberg parameters (a = 0): an independent formulation, whose
/// frame 7 is KUKA's flange frame.
Eigen::Isometry3d DenavitHartenberg(const Eigen::VectorXd& q) {
  const double d[7] = {0.36, 0, 0.42, 0, 0.40, 0, 0.126};
  const double alpha_deg[7] = {-90, 90, 90, -90, -90, 90, 0};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 7; ++i) {
    T = T * Rotation(Eigen::Vector3d::UnitZ(), q[i]) * Translation(0, 0, d[i]) *
        Rotation(Eigen::Vector3d::UnitX(), alpha_deg[i] * kPi / 180);
  }
  return T;
}

double RotationDistance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle();
}

void ExpectReaches(const KinematicChain& chain, const std::optional<Eigen::VectorXd>& q,
                   const Eigen::Isometry3d& T_goal) {
  ASSERT_TRUE(q.has_value());
  const Eigen::Isometry3d T = chain.Forward(*q);
  EXPECT_LT((T.translation() - T_goal.translation()).norm(), 1e-6);
  EXPECT_LT(RotationDistance(T.linear(), T_goal.linear()), 1e-6);
  EXPECT_EQ(chain.FirstOutOfLimits(*q, 0), -1) << q->transpose();
}

TEST(Robot, Iiwa14AtZeroStandsStraightUp) {
  const KinematicChain chain = Iiwa14();
  ASSERT_EQ(chain.dof(), 7);
  EXPECT_EQ(chain.base_link(), "iiwa_link_0");
  EXPECT_EQ(chain.tip_link(), "iiwa_link_ee");
  EXPECT_EQ(KinematicChain::BuiltinFlangeLink("iiwa14"), "iiwa_link_ee_kuka");  // KUKA's flange: z out of it
  const double limit_deg[7] = {170, 120, 170, 120, 170, 120, 175};
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(chain.joints()[i].name, "iiwa_joint_" + std::to_string(i + 1));
    EXPECT_FALSE(chain.joints()[i].prismatic);
    EXPECT_NEAR(chain.joints()[i].upper, limit_deg[i] * kPi / 180, 1e-15);
    EXPECT_EQ(chain.joints()[i].lower, -chain.joints()[i].upper);
  }
  // 360 + 420 + 400 + 126 mm. Drake's iiwa_link_ee has x up (out of the flange): Ry(-90 deg); its iiwa_link_ee_kuka,
  // KUKA's flange frame, is aligned with the base.
  const Eigen::Isometry3d T_base_ee = chain.Forward(Eigen::VectorXd::Zero(7));
  EXPECT_LT((T_base_ee.translation() - Eigen::Vector3d(0, 0, 1.306)).norm(), 1e-15);
  Eigen::Matrix3d R_base_ee;
  R_base_ee << 0, 0, -1, 0, 1, 0, 1, 0, 0;
  EXPECT_LT((T_base_ee.linear() - R_base_ee).cwiseAbs().maxCoeff(), 1e-15) << T_base_ee.matrix();
  const Eigen::Isometry3d T_base_kuka = Iiwa14("iiwa_link_ee_kuka").Forward(Eigen::VectorXd::Zero(7));
  EXPECT_LT((T_base_kuka.translation() - Eigen::Vector3d(0, 0, 1.306)).norm(), 1e-15);
  EXPECT_LT((T_base_kuka.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Robot, LinkFramesEndAtTheTipAndStackTheIiwasJointOrigins) {
  const KinematicChain chain = Iiwa14("iiwa_link_ee_kuka");
  const auto upright = chain.LinkFrames(Eigen::VectorXd::Zero(7));
  ASSERT_EQ(upright.size(), 8u);
  // Straight up at zero: joints 1-7 at 0.1575, 0.36, 0.5645, 0.78, 0.9645, 1.18, 1.261 m; the flange at 1.306 m.
  const double z[8] = {0.1575, 0.36, 0.5645, 0.78, 0.9645, 1.18, 1.261, 1.306};
  for (int i = 0; i < 8; ++i) EXPECT_LT((upright[i].translation() - Eigen::Vector3d(0, 0, z[i])).norm(), 1e-12) << i;
  const Eigen::VectorXd q = (Eigen::VectorXd(7) << 0.3, -0.7, 0.2, 1.1, -0.4, 0.9, 1.5).finished();
  const auto frames = chain.LinkFrames(q);
  EXPECT_LT((frames.back().matrix() - chain.Forward(q).matrix()).cwiseAbs().maxCoeff(), 1e-15);
  // Joint 1's frame: turned by q[0] about the base's z axis.
  EXPECT_NEAR(frames[0].linear().col(0).dot(Eigen::Vector3d(std::cos(0.3), std::sin(0.3), 0)), 1.0, 1e-12);
}

TEST(Robot, Iiwa14SingleJointMotions) {
  const KinematicChain chain = Iiwa14();
  // A2 at +90 deg lays the arm above axis 2 (0.36 m up) along +x; A4 at +90 deg lays the part above axis 4
  // (0.78 m up, 0.526 m long) along -x; A1 turns it all about z.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q[1] = kPi / 2;
  EXPECT_LT((chain.Forward(q).translation() - Eigen::Vector3d(0.946, 0, 0.36)).norm(), 1e-12);
  q[0] = kPi / 2;
  EXPECT_LT((chain.Forward(q).translation() - Eigen::Vector3d(0, 0.946, 0.36)).norm(), 1e-12);
  q.setZero();
  q[3] = kPi / 2;
  EXPECT_LT((chain.Forward(q).translation() - Eigen::Vector3d(-0.526, 0, 0.78)).norm(), 1e-12);
}

TEST(Robot, ForwardMatchesDenavitHartenberg) {
  const KinematicChain chain = Iiwa14(), kuka = Iiwa14("iiwa_link_ee_kuka");
  // iiwa_link_ee = KUKA's flange frame turned -90 deg about y, a constant found at q = 0 and held at every q.
  const Eigen::Isometry3d T_kuka_ee = Rotation(Eigen::Vector3d::UnitY(), -kPi / 2);
  std::mt19937 rng(7);
  for (int sample = 0; sample < 200; ++sample) {
    const Eigen::VectorXd q = RandomQ(chain, rng);
    const Eigen::Isometry3d T_dh = DenavitHartenberg(q);
    const Eigen::Isometry3d T_kuka = kuka.Forward(q), T_ee = chain.Forward(q);
    EXPECT_LT((T_ee.translation() - T_dh.translation()).norm(), 1e-9) << q.transpose();
    EXPECT_LT((T_kuka.translation() - T_dh.translation()).norm(), 1e-9);
    EXPECT_LT(RotationDistance(T_kuka.linear(), T_dh.linear()), 1e-9);
    EXPECT_LT(RotationDistance(T_ee.linear(), (T_dh * T_kuka_ee).linear()), 1e-9);
  }
}

/// Central differences of Forward: linear velocity of the tip origin, and the rotation's angle-axis.
Eigen::Matrix<double, 6, Eigen::Dynamic> NumericJacobian(const KinematicChain& chain, const Eigen::VectorXd& q) {
  const double h = 1e-6;
  Eigen::Matrix<double, 6, Eigen::Dynamic> jacobian(6, chain.dof());
  for (int i = 0; i < chain.dof(); ++i) {
    Eigen::VectorXd plus = q, minus = q;
    plus[i] += h;
    minus[i] -= h;
    const Eigen::Isometry3d T_plus = chain.Forward(plus), T_minus = chain.Forward(minus);
    const Eigen::AngleAxisd turn(T_plus.linear() * T_minus.linear().transpose());
    jacobian.col(i) << (T_plus.translation() - T_minus.translation()) / (2 * h), turn.angle() * turn.axis() / (2 * h);
  }
  return jacobian;
}

TEST(Robot, JacobianMatchesFiniteDifferences) {
  const KinematicChain chain = Iiwa14();
  std::mt19937 rng(11);
  for (int sample = 0; sample < 50; ++sample) {
    const Eigen::VectorXd q = RandomQ(chain, rng);
    EXPECT_LT((chain.Jacobian(q) - NumericJacobian(chain, q)).cwiseAbs().maxCoeff(), 1e-6) << q.transpose();
  }
}

TEST(Robot, LimitsAndSizes) {
  const KinematicChain chain = Iiwa14();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  EXPECT_EQ(chain.FirstOutOfLimits(q), -1);
  q[2] = chain.joints()[2].upper + 1e-10;
  EXPECT_EQ(chain.FirstOutOfLimits(q), -1);  // within the default tolerance
  q[4] = chain.joints()[4].lower - 1e-6;
  EXPECT_EQ(chain.FirstOutOfLimits(q), 4);
  EXPECT_EQ(chain.FirstOutOfLimits(q, 0), 2);
  q[1] = std::nan("");
  EXPECT_EQ(chain.FirstOutOfLimits(q), 1);
  EXPECT_THROW(chain.Forward(Eigen::VectorXd::Zero(6)), std::invalid_argument);
  EXPECT_THROW(chain.Jacobian(Eigen::VectorXd::Zero(8)), std::invalid_argument);
  EXPECT_THROW(chain.FirstOutOfLimits(Eigen::VectorXd::Zero(6)), std::invalid_argument);
  EXPECT_THROW(InverseKinematics(chain, Eigen::Isometry3d::Identity(), Eigen::VectorXd::Zero(6)),
               std::invalid_argument);
}

TEST(Robot, UnknownBuiltinListsTheKnownOnes) {
  EXPECT_EQ(KinematicChain::BuiltinNames(), std::vector<std::string>{"iiwa14"});
  try {
    KinematicChain::BuiltinUrdf("ur5");
    FAIL();
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("ur5"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("iiwa14"), std::string::npos) << error.what();
  }
  EXPECT_THROW(KinematicChain::BuiltinBaseLink("ur5"), std::invalid_argument);
  EXPECT_THROW(KinematicChain::BuiltinFlangeLink("ur5"), std::invalid_argument);
}

TEST(Ik, RoundTripFromPerturbedAndZeroSeeds) {
  const KinematicChain chain = Iiwa14();
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.05);
  for (int sample = 0; sample < 40; ++sample) {
    const Eigen::VectorXd q = RandomQ(chain, rng, 0.05);
    const Eigen::Isometry3d T_goal = chain.Forward(q);
    Eigen::VectorXd seed = q;
    for (int i = 0; i < 7; ++i) seed[i] += noise(rng);
    const auto from_near = InverseKinematics(chain, T_goal, seed);
    ExpectReaches(chain, from_near, T_goal);
    if (from_near) {
      EXPECT_LT((*from_near - q).cwiseAbs().maxCoeff(), 0.3) << "strayed from a nearby seed";
    }
    ExpectReaches(chain, InverseKinematics(chain, T_goal, Eigen::VectorXd::Zero(7)), T_goal);
  }
}

TEST(Ik, UnreachableGoalGivesNullopt) {
  const KinematicChain chain = Iiwa14();
  const Eigen::Isometry3d T_goal = Translation(2, 0, 0.5);
  EXPECT_FALSE(InverseKinematics(chain, T_goal, Eigen::VectorXd::Zero(7)).has_value());
}

TEST(Ik, ReachesGoalsThatNeedAJointWithinTheMargin) {
  const KinematicChain chain = Iiwa14();
  std::mt19937 rng(5);
  for (int sample = 0; sample < 10; ++sample) {
    Eigen::VectorXd q = RandomQ(chain, rng, 0.05);
    q[1] = chain.joints()[1].upper - 0.005;  // A2 within the 0.02 rad margin: the arm bent far down
    q[3] = chain.joints()[3].upper - 0.005;
    const Eigen::Isometry3d T_goal = chain.Forward(q);
    ExpectReaches(chain, InverseKinematics(chain, T_goal, q), T_goal);
  }
}

TEST(Ik, FastFromNearbySeedAndFromScratch) {
  const KinematicChain chain = Iiwa14();
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0, 0.01);
  std::vector<Eigen::VectorXd> qs;
  for (int sample = 0; sample < 100; ++sample) qs.push_back(RandomQ(chain, rng, 0.05));
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  for (const Eigen::VectorXd& q : qs) {
    Eigen::VectorXd seed = q;
    for (int i = 0; i < 7; ++i) seed[i] += noise(rng);
    ASSERT_TRUE(InverseKinematics(chain, chain.Forward(q), seed));
  }
  const auto middle = Clock::now();
  for (const Eigen::VectorXd& q : qs) ASSERT_TRUE(InverseKinematics(chain, chain.Forward(q), Eigen::VectorXd::Zero(7)));
  const double near_ms = std::chrono::duration<double, std::milli>(middle - start).count() / qs.size();
  const double scratch_ms = std::chrono::duration<double, std::milli>(Clock::now() - middle).count() / qs.size();
  std::cout << "IK from a nearby seed " << near_ms << " ms, from zero " << scratch_ms << " ms (mean)\n";
  // Generous bounds: sanitizer builds run several times slower.
  EXPECT_LT(near_ms, 1.0);
  EXPECT_LT(scratch_ms, 10.0);
}

TEST(Ik, ConfigValidation) {
  const KinematicChain chain = Iiwa14();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(7);
  const auto solve = [&](const IkConfig& config) {
    return InverseKinematics(chain, chain.Forward(zero), zero, config);
  };
  EXPECT_TRUE(solve({}));
  EXPECT_THROW(solve({.max_iterations = -1}), std::invalid_argument);
  EXPECT_THROW(solve({.tolerance_m = 0}), std::invalid_argument);
  EXPECT_THROW(solve({.tolerance_rad = -1}), std::invalid_argument);
  EXPECT_THROW(solve({.damping = -1}), std::invalid_argument);
  EXPECT_THROW(solve({.limit_margin = -0.1}), std::invalid_argument);
  EXPECT_THROW(solve({.restarts = -1}), std::invalid_argument);
}

// base -> a (fixed) -> b (revolute about 0 0 2) -> c (fixed) -> d (fixed) -> e (prismatic) -> f (continuous) ->
// tip (fixed); "side" hangs off b, off the chain.
const char* const kTestChainUrdf = R"(<?xml version="1.0"?>
<robot name="test">
  <link name="base"/> <link name="a"/> <link name="b"/> <link name="c"/> <link name="d"/> <link name="e"/>
  <link name="f"/> <link name="tip"/> <link name="side"/>
  <joint name="fixed_a" type="fixed"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 0 0.2" rpy="0 0 0.5"/></joint>
  <joint name="turn" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.3 0" rpy="0.2 0 0"/><axis xyz="0 0 2"/>
    <limit lower="-1" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="fixed_side" type="fixed"><parent link="b"/><child link="side"/></joint>
  <joint name="fixed_c" type="fixed"><parent link="b"/><child link="c"/>
    <origin xyz="0.05 0 0" rpy="0 0.3 0"/></joint>
  <joint name="fixed_d" type="fixed"><parent link="c"/><child link="d"/>
    <origin xyz="0 0 0.4" rpy="0.1 0.2 0.3"/></joint>
  <joint name="slide" type="prismatic"><parent link="d"/><child link="e"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.3" effort="1" velocity="1"/></joint>
  <joint name="spin" type="continuous"><parent link="e"/><child link="f"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="fixed_tip" type="fixed"><parent link="f"/><child link="tip"/>
    <origin xyz="0 0 0.07" rpy="0.4 0 0"/></joint>
</robot>
)";

Eigen::Isometry3d Rpy(double x, double y, double z, double roll, double pitch, double yaw) {
  return Translation(x, y, z) * Rotation(Eigen::Vector3d::UnitZ(), yaw) * Rotation(Eigen::Vector3d::UnitY(), pitch) *
         Rotation(Eigen::Vector3d::UnitX(), roll);
}

TEST(KinematicChain, FixedJointsFoldIntoTheMovingOnes) {
  const fs::path file = test::TempDir() / "robot.urdf";
  test::WriteText(file, kTestChainUrdf);
  const KinematicChain chain = KinematicChain::FromUrdfFile(file, "", "tip");
  EXPECT_EQ(chain.base_link(), "base");
  ASSERT_EQ(chain.dof(), 3);
  EXPECT_EQ(chain.joints()[0].name, "turn");
  EXPECT_EQ(chain.joints()[0].axis, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(chain.joints()[0].lower, -1);
  EXPECT_EQ(chain.joints()[0].upper, 1.5);
  EXPECT_TRUE(chain.joints()[1].prismatic);
  EXPECT_FALSE(chain.joints()[2].prismatic);
  EXPECT_EQ(chain.joints()[2].lower, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(chain.joints()[2].upper, std::numeric_limits<double>::infinity());
  std::mt19937 rng(13);
  for (int sample = 0; sample < 20; ++sample) {
    std::uniform_real_distribution<double> uniform(0, 1);
    const Eigen::Vector3d q(2.5 * uniform(rng) - 1, 0.3 * uniform(rng), 20 * uniform(rng) - 10);
    const Eigen::Isometry3d T_expected = Rpy(0.1, 0, 0.2, 0, 0, 0.5) * Rpy(0, 0.3, 0, 0.2, 0, 0) *
                                         Rotation(Eigen::Vector3d::UnitZ(), q[0]) * Rpy(0.05, 0, 0, 0, 0.3, 0) *
                                         Rpy(0, 0, 0.4, 0.1, 0.2, 0.3) * Translation(0, 0, 0.1) *
                                         Translation(q[1], 0, 0) * Translation(0, 0.1, 0) *
                                         Rotation(Eigen::Vector3d::UnitY(), q[2]) * Rpy(0, 0, 0.07, 0.4, 0, 0);
    EXPECT_LT((chain.Forward(q).matrix() - T_expected.matrix()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((chain.Jacobian(q) - NumericJacobian(chain, q)).cwiseAbs().maxCoeff(), 1e-6);
  }
  // A chain from a link in the middle: the fixed joints above it are not part of it.
  const KinematicChain lower = KinematicChain::FromUrdfFile(file, "c", "tip");
  ASSERT_EQ(lower.dof(), 2);
  EXPECT_LT((lower.joints()[0].T_previous_joint.matrix() - Rpy(0, 0, 0.4, 0.1, 0.2, 0.3).matrix() *
                                                              Translation(0, 0, 0.1).matrix())
                .cwiseAbs()
                .maxCoeff(),
            1e-15);
  EXPECT_EQ(KinematicChain::FromUrdfFile(file, "tip", "tip").dof(), 0);
}

TEST(KinematicChain, BadUrdfNamesFileAndProblem) {
  const fs::path dir = test::TempDir();
  test::WriteText(dir / "robot.urdf", KinematicChain::BuiltinUrdf("iiwa14"));
  std::string floating = kTestChainUrdf, zero_axis = kTestChainUrdf, reversed = kTestChainUrdf;
  floating.replace(floating.find("\"prismatic\""), 11, "\"floating\"");
  zero_axis.replace(zero_axis.find("0 0 2"), 5, "0 0 0");
  reversed.replace(reversed.find("lower=\"-1\" upper=\"1.5\""), 22, "lower=\"2\" upper=\"1.5\"");
  test::WriteText(dir / "floating.urdf", floating);
  test::WriteText(dir / "zero_axis.urdf", zero_axis);
  test::WriteText(dir / "reversed.urdf", reversed);
  test::WriteText(dir / "garbage.urdf", "this is not <xml");
  test::WriteText(dir / "not_urdf.urdf", "<?xml version=\"1.0\"?><sdf version=\"1.7\"><model/></sdf>");
  struct Case {
    std::string file, base, tip, expected;
  };
  const std::vector<Case> cases = {
      {"robot.urdf", "", "iiwa_link_9", "no link \"iiwa_link_9\" (links: iiwa_link_0, iiwa_link_1,"},
      {"robot.urdf", "", "iiwa_link_9", "iiwa_link_ee"},
      {"robot.urdf", "iiwa_link_99", "iiwa_link_ee", "no link \"iiwa_link_99\""},
      {"robot.urdf", "iiwa_link_5", "iiwa_link_2", "link \"iiwa_link_2\" is not below link \"iiwa_link_5\""},
      {"robot.urdf", "iiwa_link_ee_kuka", "iiwa_link_ee", "link \"iiwa_link_ee\" is not below link"},
      {"floating.urdf", "base", "tip",
       "joint \"slide\" is a floating joint; a chain holds fixed, revolute, continuous and prismatic joints"},
      {"zero_axis.urdf", "base", "tip", "joint \"turn\" has a zero axis"},
      {"reversed.urdf", "base", "tip", "joint \"turn\": lower limit 2 > upper limit 1.5"},
      {"garbage.urdf", "", "tip", "cannot be parsed as URDF"},
      {"not_urdf.urdf", "", "tip", "cannot be parsed as URDF"},
      {"missing.urdf", "", "tip", "file not found"},
  };
  for (const Case& c : cases) {
    try {
      KinematicChain::FromUrdfFile(dir / c.file, c.base, c.tip);
      ADD_FAILURE() << c.file << " " << c.tip << ": no error";
    } catch (const InputError& error) {
      const std::string what = error.what();
      EXPECT_EQ(error.file(), dir / c.file);
      EXPECT_EQ(what.find((dir / c.file).string() + ": "), 0u) << what;
      EXPECT_NE(what.find(c.expected), std::string::npos) << what;
    }
  }
}

}  // namespace
}  // namespace keyshape
