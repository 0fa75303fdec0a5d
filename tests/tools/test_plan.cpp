// The planning side (tools/plan): scenes read with libsdformat, FCL checks against the analytic holder test, the kPAM
// action with Ceres, the grasp, IK, the straight line and RRT-Connect.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/ShapeMetrics.hpp"
#include "tests/common/Fixtures.hpp"
#include "tools/eval/Eval.hpp"
#include "tools/eval/Seen.hpp"
#include "tools/plan/Plan.hpp"
#include "tools/sim/Arm.hpp"
#include "tools/sim/Mug.hpp"
#include "tools/sim/Shoe.hpp"

namespace keyshape::plan {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = std::numbers::pi;

/// A cup standing on the table at (x, y): outer radius 40 mm, walls 4 mm, 90 mm tall, a 6 mm floor, a handle box
/// reaching 60 mm from the axis on +x; its keypoints as label finds them.
struct Cup {
  TriangleMesh mesh;
  std::vector<std::pair<std::string, Eigen::Vector3d>> keypoints;
};

Cup MakeCup(double x, double y, double yaw = 0) {
  Cup cup;
  // The profile (radius, height) from the bottom's centre up the outside, over the rim and down the inside.
  std::vector<std::pair<double, double>> profile = {{0, 0}};
  for (int i = 0; i <= 18; ++i) profile.emplace_back(0.04, 0.005 * i);
  for (int i = 18; i >= 0; --i) profile.emplace_back(0.036, 0.006 + (0.09 - 0.006) * i / 18);
  profile.emplace_back(0, 0.006);
  constexpr int kSides = 48;
  for (const auto& [r, z] : profile) {
    for (int s = 0; s < kSides; ++s) {
      const double a = 2 * kPi * s / kSides;
      cup.mesh.vertices.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  }
  for (size_t ring = 0; ring + 1 < profile.size(); ++ring) {
    for (int s = 0; s < kSides; ++s) {
      const int a = static_cast<int>(ring) * kSides, b = a + kSides, n = (s + 1) % kSides;
      cup.mesh.triangles.emplace_back(a + s, b + s, b + n);
      cup.mesh.triangles.emplace_back(a + s, b + n, a + n);
    }
  }
  Shape handle{.kind = Shape::Kind::kBox, .size = Eigen::Vector3d(0.024, 0.01, 0.05)};
  handle.T_world_shape.translation() = Eigen::Vector3d(0.048, 0, 0.045);
  const TriangleMesh box = ShapeMesh(handle);
  const int offset = static_cast<int>(cup.mesh.vertices.size());
  for (const auto& v : box.vertices) cup.mesh.vertices.push_back(v);
  for (const auto& t : box.triangles) cup.mesh.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, 0);
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  cup.mesh.Transform(T.cast<float>());
  cup.keypoints = {{"bottom_center", T * Eigen::Vector3d(0, 0, 0.006)},
                   {"top_center", T * Eigen::Vector3d(0, 0, 0.09)},
                   {"handle_center", T * Eigen::Vector3d(0.05, 0, 0.045)}};
  return cup;
}

Scene BuiltinScene(const std::string& task, double radius = 0.08) {
  return ParseScene(TaskSceneSdf({.task = task, .container_radius_m = radius}), "built-in " + task + ".sdf");
}

TEST(Seen, ASoleOnTheTableAndTheRoofOfAShoesCavityAreHiddenAndAMugsInsideIsNot) {
  // The default shoe (length 0.28 m, the insole 18 mm up at the ball, the cavity's roof 55-60 mm up), in front of
  // the collar opening (0 < x < 90 mm, |y| < 20 mm): the sole, lying on the table, and the cavity's roof under the
  // vamp, facing down, are hidden; the vamp's top is seen, and so is most of the insole, from behind over the heel
  // through the collar opening. A mug's inside is seen through its open top.
  const sim::ObjectModel shoe = sim::BuildShoe({});
  const std::vector<Eigen::Vector3f> points = SampleSurface(shoe.mesh, 20000, 3);
  const std::vector<bool> seen = eval::SeenFromAbove(shoe.mesh, points);
  std::array<int, 4> count{}, counted_seen{};  // sole, roof, top, insole
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (p.x() < 0.0 || p.x() > 0.09 || std::abs(p.y()) > 0.02) continue;
    const bool flat = p.x() < 0.05;  // before the toe spring
    const int part = p.z() < 0.0005 && flat                  ? 0
                     : p.z() > 0.054 && p.z() < 0.059         ? 1
                     : p.z() > 0.074                          ? 2
                     : p.z() > 0.015 && p.z() < 0.025 && flat ? 3
                                                              : -1;
    if (part >= 0) ++count[part], counted_seen[part] += seen[i];
  }
  std::printf("shoe, seen: sole %d of %d, cavity roof %d of %d, vamp top %d of %d, insole %d of %d\n", counted_seen[0],
              count[0], counted_seen[1], count[1], counted_seen[2], count[2], counted_seen[3], count[3]);
  for (const int c : count) ASSERT_GT(c, 30);
  EXPECT_EQ(counted_seen[0], 0);
  EXPECT_EQ(counted_seen[1], 0);
  EXPECT_GT(counted_seen[2], 0.97 * count[2]);
  EXPECT_GT(counted_seen[3], count[3] / 2);
  EXPECT_EQ(eval::SeenPoints(shoe.mesh, points).size(),
            static_cast<size_t>(std::count(seen.begin(), seen.end(), true)));

  const sim::ObjectModel mug = sim::BuildMug({});
  const std::vector<Eigen::Vector3f> mug_points = SampleSurface(mug.mesh, 5000, 3);
  const std::vector<bool> mug_seen = eval::SeenFromAbove(mug.mesh, mug_points);
  int above = 0, above_seen = 0, bottom = 0, bottom_seen = 0;
  for (size_t i = 0; i < mug_points.size(); ++i) {
    if (mug_points[i].z() > 0.0005) ++above, above_seen += mug_seen[i];
    else ++bottom, bottom_seen += mug_seen[i];
  }
  std::printf("mug: seen %d of %d points off the table, %d of %d on it\n", above_seen, above, bottom_seen, bottom);
  EXPECT_GT(above_seen, 0.99 * above);
  EXPECT_LT(bottom_seen, 0.15 * bottom);  // only the rounded edge of the foot, at the lowest lines of sight
}

TEST(PlanScene, TheBuiltinScenesParseWithLibsdformatAndHoldTheirTaskFrames) {
  const fs::path dir = test::TempDir();
  for (const auto& [task, frame] : std::vector<std::pair<std::string, std::string>>{
           {"mug_in_container", "container::place"}, {"mug_on_rack", "rack::peg"}, {"shoe_on_shelf", "shelf::slot"}}) {
    // Warnings are errors here: libsdformat takes the generated files without either.
    WriteFileAtomic(dir / (task + ".sdf"), TaskSceneSdf({.task = task}));
    const Scene scene = ReadScene(dir / (task + ".sdf"));
    EXPECT_NO_THROW(scene.Frame(frame)) << task;
    EXPECT_EQ(BuiltinTask(task).frame, frame);
    int supports = 0;
    for (const Shape& s : scene.shapes) supports += s.support;
    EXPECT_GE(supports, 2) << task << ": the table's top and the surface the task sets down on";
  }
  // The container: 32 staves whose inner faces lie the radius from its axis, walls 60 mm above the floor.
  for (const double radius : {0.07, 0.08, 0.095}) {
    const CollisionScene scene(BuiltinScene("mug_in_container", radius));
    const Eigen::Isometry3d place = scene.scene().Frame("container::place");
    EXPECT_NEAR(scene.SignedDistance<double>(place * Eigen::Vector3d(0, 0, 0.03), true, 1.0), radius, 1e-8);
    EXPECT_NEAR(place.translation().z(), 0.006, 1e-9);
    // Just above the rim and on the axis side of the wall nothing is near; just below the rim a point 1 mm into the
    // wall is 1 mm inside.
    const Eigen::Vector3d wall = place * Eigen::Vector3d(radius + 0.001, 0, 0.059);
    EXPECT_NEAR(scene.SignedDistance<double>(wall, true, 1.0), -0.001, 1e-9);
    EXPECT_GT(scene.SignedDistance<double>(place * Eigen::Vector3d(radius + 0.001, 0, 0.0615), true, 1.0), 0.0014);
  }
  EXPECT_THROW(TaskSceneSdf({.task = "mug_in_a_box"}), std::invalid_argument);
}

TEST(PlanScene, TheShelfStandsClearOfEveryShoeTheSimulatorLaysOnTheTable) {
  // The longest and widest shoe of the simulator's ranges (0.32 m, 134 mm at the ball), its centre at the corners of
  // the simulator's workspace, turned every 15 degrees: it never touches the shelf where it lies, so every contact
  // eval counts is the placement's.
  sim::ShoeParams params;
  params.length_m = 0.32, params.width_ratio = 0.42;
  const sim::ObjectModel shoe = sim::BuildShoe(params);
  plan::Body body;
  body.name = "shoe";
  body.AddMesh("mesh", shoe.mesh);
  const CollisionScene shelf(BuiltinScene("shoe_on_shelf"));
  int contacts = 0;
  for (const double x : {-sim::kArmWorkspaceHalfM, sim::kArmWorkspaceHalfM}) {
    for (const double y : {-sim::kArmWorkspaceHalfM, sim::kArmWorkspaceHalfM}) {
      for (int yaw = 0; yaw < 360; yaw += 15) {
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.translation() = Eigen::Vector3d(x, y, 0);
        T.linear() = Eigen::AngleAxisd(yaw * std::numbers::pi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        contacts += shelf.Collide(body, T, {.skip_supports = true}).has_value();
      }
    }
  }
  EXPECT_EQ(contacts, 0);
}

TEST(PlanScene, BadFilesNameTheFileAndTheElement) {
  const fs::path dir = test::TempDir();
  const auto fails = [&](const std::string& name, const std::string& text, const std::string& expected) {
    WriteFileAtomic(dir / name, text);
    try {
      ReadScene(dir / name);
      ADD_FAILURE() << name << " was read";
    } catch (const InputError& error) {
      const std::string what = error.what();
      EXPECT_NE(what.find(name), std::string::npos) << what;
      EXPECT_NE(what.find(expected), std::string::npos) << what;
    }
  };
  const std::string head = "<?xml version=\"1.0\"?>\n<sdf version=\"1.7\">\n";
  const auto model = [&](const std::string& collision) {
    return head + "<model name=\"m\"><static>true</static><link name=\"l\"><collision name=\"c\"><geometry>" +
           collision + "</geometry></collision></link></model></sdf>\n";
  };
  fails("robot.urdf", "<?xml version=\"1.0\"?>\n<robot name=\"r\"><link name=\"a\"/></robot>\n",
        "its root element is <robot>, not <sdf>");
  fails("text.sdf", "just text", "not SDFormat");
  fails("nameless.sdf",
        head +
            "<model name=\"m\"><link><collision name=\"c\"><geometry><box><size>1 1 1</size></box>"
            "</geometry></collision></link></model></sdf>\n",
        "element[link]");
  fails("missing_mesh.sdf", model("<mesh><uri>nowhere.obj</uri></mesh>"), "nowhere.obj");
  fails("package_mesh.sdf", model("<mesh><uri>package://drake/x.obj</uri></mesh>"), "is not a file");
  fails("plane.sdf", model("<plane><normal>0 0 1</normal><size>1 1</size></plane>"), "does not check");
  fails("flat_box.sdf", model("<box><size>1 1 0</size></box>"), "box size z of collision m::l::c must be positive");
  fails("unknown_element.sdf", model("<box><size>1 1 1</size><colour>red</colour></box>"), "colour");
  fails("empty_world.sdf", head + "<world name=\"w\"></world></sdf>\n", "no collision geometry");
  // A scene without the task's frame: the frame is named, and the scene's frames listed.
  WriteFileAtomic(dir / "table.sdf", model("<box><size>1 1 1</size></box>"));
  const Scene table = ReadScene(dir / "table.sdf");
  try {
    table.Frame("container::place");
    ADD_FAILURE();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("no frame \"container::place\" (the scene's frames: none)"),
              std::string::npos)
        << error.what();
  }
  // A mesh next to the file, scaled.
  WriteMesh(dir / "cup.obj", MakeCup(0, 0).mesh);
  WriteFileAtomic(dir / "cup.sdf", model("<mesh><uri>cup.obj</uri><scale>2 2 2</scale></mesh>"));
  const Scene cup = ReadScene(dir / "cup.sdf");
  ASSERT_EQ(cup.shapes.size(), 1u);
  EXPECT_NEAR(cup.shapes[0].mesh->Bounds().max().z(), 0.18, 1e-6);
}

/// FCL's decision for the cup (the mesh) against eval's point-in-holder test (its vertices) on the same placement:
/// the cup upright on the container's floor, off its axis by `offset`, lowered straight down into it.
TEST(PlanCollision, TheFclCheckAgreesWithTheAnalyticHolderTest) {
  const Cup cup = MakeCup(0, 0);
  Body body;
  body.name = "cup";
  body.AddMesh("mesh", cup.mesh);
  int agree = 0, collide = 0, free = 0;
  for (const double radius : {0.045, 0.05, 0.055, 0.06, 0.065, 0.07}) {
    const CollisionScene scene(BuiltinScene("mug_in_container", radius));
    const Eigen::Isometry3d place = scene.scene().Frame("container::place");
    for (int k = 0; k < 12; ++k) {
      const double yaw = 0.5 * k, offset = 0.001 * (k % 6);
      Eigen::Isometry3d T_place_cup = Eigen::Isometry3d::Identity();
      T_place_cup.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      T_place_cup.translation() = Eigen::Vector3d(offset * std::cos(1.3 * k), offset * std::sin(1.3 * k), 0.005);
      // The analytic test: the vertices more than 2 mm into the wall below its rim.
      eval::SafetyConfig holder;
      holder.radius_m = radius;
      std::vector<Eigen::Vector3f> vertices = cup.mesh.vertices;
      double reach = 0;
      for (auto& v : vertices) {
        v = (T_place_cup.cast<float>() * v);
        if (v.z() < holder.wall_height_m) reach = std::max(reach, double(std::hypot(v.x(), v.y())));
      }
      // The staves' corners lie 0.5 % beyond the radius: leave out cases that close to the wall.
      if (std::abs(reach - radius - holder.tolerance_m) < 0.006 * radius) continue;
      const bool analytic = eval::Collides(vertices, Eigen::Isometry3f::Identity(), 0.0, holder);
      // FCL, along the lowering from 60 mm above.
      bool fcl_collides = false;
      for (int step = 0; step <= 12; ++step) {
        Eigen::Isometry3d T = place * T_place_cup;
        T.translation().z() += 0.06 * (12 - step) / 12;
        fcl_collides =
            fcl_collides || scene.Collide(body, T, {.skip_supports = true, .tolerance_m = 0.002}).has_value();
      }
      EXPECT_EQ(fcl_collides, analytic) << "radius " << radius << " case " << k << " reach " << reach;
      agree += fcl_collides == analytic, collide += analytic, free += !analytic;
    }
  }
  EXPECT_GE(collide, 15);
  EXPECT_GE(free, 15);
  std::printf("FCL and the holder test agree on %d cases (%d collide, %d free)\n", agree, collide, free);
}

TEST(PlanAction, KeypointsReachTheirTargetsAndThePenaltyKeepsTheShapeOut) {
  const CollisionScene scene(BuiltinScene("mug_in_container", 0.055));
  const Task task = BuiltinTask("mug_in_container");
  const Eigen::Isometry3d place = scene.scene().Frame("container::place");
  // Tipped over and far from the container: the action stands it up on the floor, its handle towards the frame's +x.
  Cup cup = MakeCup(0.02, -0.05, 0.7);
  Eigen::Isometry3d tip = Eigen::Isometry3d::Identity();
  tip.linear() = Eigen::AngleAxisd(1.2, Eigen::Vector3d(1, 0.3, 0).normalized()).toRotationMatrix();
  cup.mesh.Transform(tip.cast<float>());
  for (auto& [name, p] : cup.keypoints) p = tip * p;
  const ActionResult plain = SolveAction(task, cup.keypoints, {}, scene);
  EXPECT_LT(plain.keypoint_error_m, 1e-6);
  EXPECT_LT(plain.axis_error_deg, 1e-3);
  const Eigen::Vector3d bottom = place.inverse() * (plain.action * cup.keypoints[0].second);
  EXPECT_LT((bottom - Eigen::Vector3d(0, 0, 0.005)).norm(), 1e-6);
  const Eigen::Vector3d handle = place.inverse() * (plain.action * cup.keypoints[2].second);
  EXPECT_NEAR(handle.y(), 0, 1e-6);
  EXPECT_GT(handle.x(), 0);
  // Its surface in the penalty: the handle (60 mm) reaches 5 mm into the 55 mm container's wall, so the action shifts
  // the cup until it is out, paying in keypoint error (the bottom leaves the centre).
  const PenaltyPoints surface = SurfacePoints(cup.mesh, 400);
  const ActionResult kept = SolveAction(task, cup.keypoints, surface, scene);
  double before = 0;
  for (const auto& p : surface.points)
    before = std::max(before, -scene.SignedDistance<double>(plain.action * p, true, 1));
  EXPECT_LT(kept.penetration_m, 0.001) << "from " << before;
  EXPECT_GT(before, 0.0045);
  EXPECT_GT(kept.keypoint_error_m, 0.004);
  EXPECT_LT(kept.keypoint_error_m, 0.03);
  EXPECT_LT(kept.axis_error_deg, 5);
  std::printf(
      "penalty: %.1f mm into the wall -> %.2f mm, bottom moved %.1f mm, axis %.2f deg, %d iterations, %.1f ms\n",
      1e3 * before, 1e3 * kept.penetration_m, 1e3 * kept.keypoint_error_m, kept.axis_error_deg, kept.iterations,
      kept.milliseconds);
  // A missing keypoint is an error naming it.
  auto two = cup.keypoints;
  two.pop_back();
  EXPECT_THROW(SolveAction(task, two, {}, scene), std::invalid_argument);
}

TEST(PlanMotion, AMugGoesIntoTheContainerAndATooSmallContainerIsACollision) {
  const Arm arm;
  const Task task = BuiltinTask("mug_in_container");
  const Cup cup = MakeCup(0.01, -0.02, 0.4);
  const PlanObject object{.category = "mug", .keypoints = cup.keypoints, .mesh_world = cup.mesh};
  const CollisionScene wide(BuiltinScene("mug_in_container", 0.085));
  const PlanResult ok = PlanPlacement(arm, wide, task, object);
  EXPECT_EQ(ok.outcome, "success") << PlanJson(ok, arm).substr(0, 1500);
  EXPECT_TRUE(ok.grasp.from_geometry);
  EXPECT_NEAR(ok.grasp.wall_m, 0.004, 0.0015);
  ASSERT_GT(ok.motion.path.size(), 40u);
  EXPECT_EQ(ok.motion.segment.front(), "approach");
  EXPECT_EQ(ok.motion.segment.back(), "place");
  // The path ends where the action puts the gripper, within the joint limits.
  const Eigen::Isometry3d end = arm.GripperPose(ok.motion.path.back());
  const Eigen::Isometry3d want = ok.action.action * ok.grasp.T_world_gripper;
  EXPECT_LT((end.translation() - want.translation()).norm(), 1e-5);
  EXPECT_LT((end.linear() - want.linear()).norm(), 1e-5);
  for (const auto& q : ok.motion.path) EXPECT_EQ(arm.chain().FirstOutOfLimits(q), -1);
  EXPECT_GT(ok.motion.object_clearance_m, 0);
  EXPECT_LT(ok.motion.object_clearance_m, 0.03);
  std::printf("plan: %zu path points, clearance %.1f mm, action %.1f ms, ik %.1f ms, checks %.1f ms, total %.1f ms\n",
              ok.motion.path.size(), 1e3 * ok.motion.object_clearance_m, ok.action.milliseconds, ok.motion.ik_ms,
              ok.motion.check_ms, ok.total_ms);
  // A container narrower than the handle's reach: the object's collision, with the wall it meets, on the way down.
  // (The cup spans 100 mm from its body's far side to the handle's end: 90 mm across cannot hold it however the
  // action shifts and turns it.)
  const CollisionScene narrow(BuiltinScene("mug_in_container", 0.045));
  const PlanResult bad = PlanPlacement(arm, narrow, task, object);
  EXPECT_EQ(bad.outcome, "object_collision");
  ASSERT_TRUE(bad.motion.object_contact.has_value());
  EXPECT_EQ(bad.motion.object_contact->segment, "place");
  EXPECT_NE(bad.motion.object_contact->contact.shape.find("container::body::wall_"), std::string::npos);
  EXPECT_GT(bad.motion.object_contact->contact.depth_m, 0.002);
  // The true shape on the same path: HeldContact (eval's "really collides").
  Body truth;
  truth.name = "truth";
  truth.AddMesh("mesh", cup.mesh);
  EXPECT_TRUE(HeldContact(arm, narrow, bad.motion, bad.grasp, truth, 0.002).has_value());
  EXPECT_FALSE(HeldContact(arm, wide, ok.motion, ok.grasp, truth, 0.002).has_value());
  // Out of reach: an IK failure, not a collision.
  const Cup far = MakeCup(1.2, 0, 0);
  const PlanResult unreachable =
      PlanPlacement(arm, wide, task, {.category = "mug", .keypoints = far.keypoints, .mesh_world = far.mesh});
  EXPECT_EQ(unreachable.outcome, "ik_failure");
  EXPECT_EQ(unreachable.motion.ik_failure, "pre-grasp");
}

TEST(PlanMotion, TheRackAndTheShelfTasksPlaceTheirKeypoints) {
  const Arm arm;
  // The cup on the rack: its handle keypoint on the peg's axis, the cup level across the peg, hanging below it.
  const Cup cup = MakeCup(0.0, -0.05, 2.0);
  const CollisionScene rack(BuiltinScene("mug_on_rack"));
  const PlanResult hung = PlanPlacement(arm, rack, BuiltinTask("mug_on_rack"),
                                        {.category = "mug", .keypoints = cup.keypoints, .mesh_world = cup.mesh});
  const Eigen::Isometry3d peg = rack.scene().Frame("rack::peg");
  EXPECT_LT(hung.action.keypoint_error_m, 0.01);
  const Eigen::Vector3d handle = peg.inverse() * hung.placed_keypoints[2].second;
  const Eigen::Vector3d axis =
      peg.linear().transpose() * (hung.placed_keypoints[1].second - hung.placed_keypoints[0].second);
  EXPECT_LT(handle.norm(), 0.01) << handle.transpose();
  EXPECT_GT(-axis.normalized().y(), 0.98) << axis.transpose();
  EXPECT_LT(hung.placed_keypoints[0].second.z(), hung.placed_keypoints[2].second.z());  // the body below the handle
  EXPECT_NE(hung.outcome, "ik_failure") << PlanJson(hung, arm).substr(0, 600);
  std::printf("rack: %s, %zu path points, %.1f ms\n", hung.outcome.c_str(), hung.motion.path.size(), hung.total_ms);
  // The simulator's shoe on the shelf: heel at the slot's stop, toe forward, sole down.
  sim::ObjectModel shoe = sim::BuildShoe(sim::ShoeParams{});
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.02, -0.05, 0);
  T.linear() = Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  shoe.mesh.Transform(T.cast<float>());
  PlanObject object{.category = "shoe", .mesh_world = shoe.mesh};
  for (const auto& k : shoe.keypoints) object.keypoints.emplace_back(k.name, T * k.position);
  const CollisionScene shelf(BuiltinScene("shoe_on_shelf"));
  const PlanResult shelved = PlanPlacement(arm, shelf, BuiltinTask("shoe_on_shelf"), object);
  const Eigen::Isometry3d slot = shelf.scene().Frame("shelf::slot");
  const auto placed = [&](const std::string& name) {
    for (const auto& [n, p] : shelved.placed_keypoints) {
      if (n == name) return Eigen::Vector3d(slot.inverse() * p);
    }
    return Eigen::Vector3d(Eigen::Vector3d::Constant(1e9));
  };
  EXPECT_LT((placed("heel_bottom") - Eigen::Vector3d(0.01, 0, 0.005)).norm(), 0.01)
      << placed("heel_bottom").transpose();
  EXPECT_GT((placed("toe_bottom") - placed("heel_bottom")).normalized().x(), 0.98);
  EXPECT_NEAR(placed("sole_center").z(), placed("heel_bottom").z(), 0.002);  // the sole flat on the board
  EXPECT_NE(shelved.outcome, "object_collision");  // a 104 mm wide shoe in the 130 mm slot fits
  EXPECT_NE(shelved.outcome, "ik_failure") << PlanJson(shelved, arm).substr(0, 600);
  std::printf("shelf: %s (wall %.1f mm, from geometry %d), %zu path points, %.1f ms\n", shelved.outcome.c_str(),
              1e3 * shelved.grasp.wall_m, shelved.grasp.from_geometry, shelved.motion.path.size(), shelved.total_ms);
}

TEST(PlanMotion, RrtConnectGoesAroundABarrierTheStraightLineHits) {
  // A wall between the table's middle and the container, taller than the lift: the joint-space line hits it.
  std::string sdf = TaskSceneSdf({.task = "mug_in_container"});
  sdf.insert(sdf.rfind("  </world>"),
             "    <model name=\"barrier\"><static>true</static><pose>0.02 0.17 0.14 0 0 0</pose><link name=\"l\">"
             "<collision name=\"c\"><geometry><box><size>0.24 0.02 0.28</size></box></geometry></collision></link>"
             "</model>\n");
  const CollisionScene scene(ParseScene(sdf, "barrier.sdf"));
  const Arm arm;
  const Cup cup = MakeCup(0.0, -0.03, 0.4);
  PlanOptions options;
  options.motion.rrt_budget_s = 10;
  const PlanResult result =
      PlanPlacement(arm, scene, BuiltinTask("mug_in_container"),
                    {.category = "mug", .keypoints = cup.keypoints, .mesh_world = cup.mesh}, options);
  EXPECT_TRUE(result.motion.rrt_used);
  EXPECT_TRUE(result.motion.rrt_solved);
  EXPECT_EQ(result.outcome, "success") << PlanJson(result, arm).substr(0, 1200);
  std::printf("RRT-Connect: %.0f ms, path %zu points\n", result.motion.rrt_ms, result.motion.path.size());
}

}  // namespace
}  // namespace keyshape::plan
