#include "tools/plan/Motion.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include "datasets/Error.hpp"

namespace keyshape::plan {

namespace {

using Clock = std::chrono::steady_clock;
using Keypoints = std::vector<std::pair<std::string, Eigen::Vector3d>>;

double Ms(Clock::time_point since) { return std::chrono::duration<double, std::milli>(Clock::now() - since).count(); }

const Eigen::Vector3d* FindKeypoint(const Keypoints& keypoints, const std::string& name) {
  for (const auto& [n, p] : keypoints) {
    if (n == name) return &p;
  }
  return nullptr;
}

/// The value at `fraction` (0-1) of the sorted `values`.
double Quantile(std::vector<double> values, double fraction) {
  std::sort(values.begin(), values.end());
  return values[static_cast<size_t>(std::lround(fraction * (values.size() - 1)))];
}

Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(a.linear()).slerp(s, Eigen::Quaterniond(b.linear())).toRotationMatrix();
  T.translation() = (1 - s) * a.translation() + s * b.translation();
  return T;
}

/// A scene holding only `body` at `T_world_body`: for checks against the object before it is grasped.
CollisionScene ObstacleScene(const Body& body, const Eigen::Isometry3d& T_world_body) {
  CollisionScene scene{Scene{}};
  scene.AddObstacle(body, T_world_body);
  return scene;
}

}  // namespace

std::vector<Grasp> ChooseGrasps(const Task& task, const Keypoints& keypoints, const TriangleMesh& mesh_world,
                                const Body& mesh_body, const CollisionScene& scene) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d* rim = FindKeypoint(keypoints, task.grasp_keypoint);
  const Eigen::Vector3d* from = FindKeypoint(keypoints, task.grasp_reference.first);
  const Eigen::Vector3d* to = FindKeypoint(keypoints, task.grasp_reference.second);
  if (!rim || !from || !to) {
    throw std::invalid_argument("task " + task.name + " grasps by keypoints " + task.grasp_keypoint + ", " +
                                task.grasp_reference.first + " and " + task.grasp_reference.second +
                                ", which the object does not all have");
  }
  Eigen::Vector3d reference = (*to - *from) - (*to - *from).dot(up) * up;
  reference = reference.norm() > 1e-6 ? reference.normalized() : Eigen::Vector3d::UnitX();
  const CollisionScene around = ObstacleScene(mesh_body, Eigen::Isometry3d::Identity());
  std::vector<Grasp> good, rest;
  for (const double turn : task.grasp_turns_deg) {
    const Eigen::Vector3d u = Eigen::AngleAxisd(turn * std::numbers::pi / 180, up) * reference;
    const Eigen::Vector3d w = up.cross(u);
    std::vector<double> along;
    for (const auto& vertex : mesh_world.vertices) {
      const Eigen::Vector3d d = vertex.cast<double>() - *rim;
      const double s = d.dot(u), height = d.dot(up);
      if (s >= task.grasp_from_m && s <= task.grasp_to_m && std::abs(d.dot(w)) < 0.008 && height > -0.02 &&
          height < -0.004) {
        along.push_back(s);
      }
    }
    Grasp grasp;
    double middle = task.grasp_default_m;
    grasp.opening_m = 0.03;  // about a wall the geometry does not show: clear of keypoint spheres on the axis
    if (along.size() >= 4) {
      const double lo = Quantile(along, 0.1), hi = Quantile(along, 0.9);
      if (hi - lo + 0.03 <= Gripper::kMaxOpening) {
        middle = (lo + hi) / 2, grasp.wall_m = hi - lo, grasp.opening_m = grasp.wall_m + 0.03;
        grasp.from_geometry = true;
      }
    }
    const Eigen::Vector3d pinch = *rim + middle * u - 0.012 * up;
    grasp.T_world_gripper.linear().col(0) = u;
    grasp.T_world_gripper.linear().col(2) = -up;
    grasp.T_world_gripper.linear().col(1) = (-up).cross(u);
    grasp.T_world_gripper.translation() = pinch + Gripper::kPinch * up;
    const Body open = Gripper::Open(grasp.opening_m);
    const bool clear =
        !around.Collide(open, grasp.T_world_gripper, {}) && !scene.Collide(open, grasp.T_world_gripper, {});
    (clear && (grasp.from_geometry || mesh_world.triangles.empty()) ? good : rest).push_back(grasp);
  }
  good.insert(good.end(), rest.begin(), rest.end());
  return good;
}

void MotionConfig::Validate() const {
  KS_THROW_UNLESS(pregrasp_m > 0 && lift_m >= 0 && cartesian_step_m > 0 && joint_step_rad > 0 && tolerance_m >= 0 &&
                      rrt_budget_s >= 0 && rrt_step_rad > 0,
                  pregrasp_m, lift_m, cartesian_step_m, joint_step_rad, tolerance_m, rrt_budget_s, rrt_step_rad);
  ik.Validate();
}

namespace {

/// The contacts of one configuration, by kind.
struct ConfigContacts {
  std::optional<PathContact> object, arm, gripper;
  bool any() const { return object || arm || gripper; }
};

struct Checker {
  const Arm& arm;
  const CollisionScene& scene;
  const CollisionScene& obstacle;  ///< the object where it was seen, before the grasp
  const Body& object;
  const Grasp& grasp;
  const MotionConfig& config;
  Body open, closed;

  ConfigContacts Check(const Eigen::VectorXd& q, bool holding, const std::string& segment, int index) const {
    ConfigContacts out;
    const CheckOptions all{.tolerance_m = config.tolerance_m};
    const auto record = [&](std::optional<PathContact>& slot, const std::optional<Contact>& contact,
                            const std::string& body) {
      if (contact && !slot) slot = PathContact{*contact, body, segment, index};
    };
    for (const auto& [link, T] : arm.Links(q)) {
      record(out.arm, scene.Collide(*link, T, all), link->name);
      if (!holding) record(out.arm, obstacle.Collide(*link, T, all), link->name);
      if (out.arm) break;
    }
    const Eigen::Isometry3d T_world_gripper = arm.GripperPose(q);
    const Body& gripper = holding ? closed : open;
    record(out.gripper, scene.Collide(gripper, T_world_gripper, all), "gripper");
    if (!holding) record(out.gripper, obstacle.Collide(gripper, T_world_gripper, all), "gripper");
    if (holding) {
      const Eigen::Isometry3d T_world_object = T_world_gripper * grasp.T_world_gripper.inverse();
      record(out.object,
             scene.Collide(object, T_world_object, {.skip_supports = true, .tolerance_m = config.tolerance_m}),
             "object");
    }
    return out;
  }
  bool Free(const Eigen::VectorXd& q) const { return !Check(q, true, "", 0).any(); }
  /// The straight joint-space edge from a to b is free at joint_step_rad resolution.
  bool EdgeFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).cwiseAbs().maxCoeff() / config.joint_step_rad)));
    for (int i = 1; i <= steps; ++i) {
      if (!Free(a + (b - a) * (double(i) / steps))) return false;
    }
    return true;
  }
};

/// RRT-Connect (Kuffner and LaValle 2000) between two free configurations, within the limits, for at most budget_s;
/// the path shortcut afterwards. Empty when the budget runs out.
std::vector<Eigen::VectorXd> RrtConnect(const Checker& checker, const KinematicChain& chain,
                                        const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                        const MotionConfig& config) {
  struct Node {
    Eigen::VectorXd q;
    int parent;
  };
  std::vector<Node> trees[2] = {{{start, -1}}, {{goal, -1}}};
  std::mt19937 rng(config.seed);
  const auto deadline = Clock::now() + std::chrono::duration<double>(config.rrt_budget_s);
  const auto nearest = [](const std::vector<Node>& tree, const Eigen::VectorXd& q) {
    int best = 0;
    double best_d = (tree[0].q - q).squaredNorm();
    for (size_t i = 1; i < tree.size(); ++i) {
      const double d = (tree[i].q - q).squaredNorm();
      if (d < best_d) best = static_cast<int>(i), best_d = d;
    }
    return best;
  };
  // Extends `tree` towards q by one step; returns the new node's index, or -1 when blocked.
  const auto extend = [&](std::vector<Node>& tree, const Eigen::VectorXd& q) {
    const int near = nearest(tree, q);
    Eigen::VectorXd step = q - tree[near].q;
    if (step.norm() > config.rrt_step_rad) step *= config.rrt_step_rad / step.norm();
    const Eigen::VectorXd next = tree[near].q + step;
    if (!checker.EdgeFree(tree[near].q, next)) return -1;
    tree.push_back({next, near});
    return static_cast<int>(tree.size()) - 1;
  };
  const auto branch = [](const std::vector<Node>& tree, int node) {
    std::vector<Eigen::VectorXd> out;
    for (; node >= 0; node = tree[node].parent) out.push_back(tree[node].q);
    return out;
  };
  std::vector<Eigen::VectorXd> path;
  for (int iteration = 0; Clock::now() < deadline; ++iteration) {
    Eigen::VectorXd sample(chain.dof());
    for (int j = 0; j < chain.dof(); ++j) {
      std::uniform_real_distribution<double> u(chain.joints()[j].lower, chain.joints()[j].upper);
      sample[j] = u(rng);
    }
    std::vector<Node>& a = trees[iteration % 2];
    std::vector<Node>& b = trees[1 - iteration % 2];
    const int added = extend(a, sample);
    if (added < 0) continue;
    // Connect: grow b towards the new node until it arrives or is blocked.
    int reached = -1;
    for (;;) {
      const int grown = extend(b, a[added].q);
      if (grown < 0) break;
      if ((b[grown].q - a[added].q).norm() < 1e-9) {
        reached = grown;
        break;
      }
    }
    if (reached < 0) continue;
    std::vector<Eigen::VectorXd> from_a = branch(a, added), from_b = branch(b, reached);
    std::reverse(from_a.begin(), from_a.end());
    from_a.insert(from_a.end(), from_b.begin() + 1, from_b.end());
    if (iteration % 2 == 1) std::reverse(from_a.begin(), from_a.end());  // a was the goal's tree
    path = std::move(from_a);
    break;
  }
  // Shortcuts: replace the stretch between two random points by the straight edge where it is free.
  for (int k = 0; k < 60 && path.size() > 2; ++k) {
    std::uniform_int_distribution<size_t> pick(0, path.size() - 1);
    size_t i = pick(rng), j = pick(rng);
    if (i > j) std::swap(i, j);
    if (j - i < 2 || !checker.EdgeFree(path[i], path[j])) continue;
    path.erase(path.begin() + static_cast<long>(i) + 1, path.begin() + static_cast<long>(j));
  }
  return path;
}

}  // namespace

Motion PlanMotion(const Arm& arm, const CollisionScene& scene, const Task& task, const Body& object, const Grasp& grasp,
                  const Eigen::Isometry3d& action, const MotionConfig& config) {
  config.Validate();
  Motion motion;
  const Eigen::Isometry3d T_world_task = scene.scene().Frame(task.frame);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Isometry3d pregrasp = grasp.T_world_gripper, lift = grasp.T_world_gripper;
  pregrasp.translation() -= config.pregrasp_m * grasp.T_world_gripper.linear().col(2);
  lift.translation() += config.lift_m * up;
  const Eigen::Isometry3d place = action * grasp.T_world_gripper;
  Eigen::Isometry3d preplace = place;
  preplace.translation() -= task.approach_m * (T_world_task.linear() * task.approach.normalized());

  const Eigen::Isometry3d T_base_world = arm.T_world_base().inverse();
  const auto start_ik = Clock::now();
  const auto solve = [&](const Eigen::Isometry3d& T_world_gripper, const Eigen::VectorXd& seed) {
    return InverseKinematics(arm.chain(), T_base_world * T_world_gripper * Gripper::T_flange_gripper().inverse(), seed,
                             config.ik);
  };
  // A straight segment of the gripper from the last path point to `goal`, solved step by step.
  const auto straight = [&](const Eigen::Isometry3d& from, const Eigen::Isometry3d& goal, const std::string& name,
                            bool holding) {
    const int steps = std::max(
        1, static_cast<int>(std::ceil((goal.translation() - from.translation()).norm() / config.cartesian_step_m)));
    for (int i = 1; i <= steps; ++i) {
      const auto q = solve(Interpolate(from, goal, double(i) / steps), motion.path.back());
      if (!q) {
        motion.ik_failure =
            name + (i == steps ? "" : " (step " + std::to_string(i) + " of " + std::to_string(steps) + ")");
        return false;
      }
      motion.path.push_back(*q), motion.segment.push_back(name), motion.holding.push_back(holding);
    }
    return true;
  };
  const auto first = solve(pregrasp, arm.Seed());
  if (!first) {
    motion.ik_failure = "pre-grasp";
    motion.ik_ms = Ms(start_ik);
    return motion;
  }
  motion.path = {*first}, motion.segment = {"approach"}, motion.holding = {false};
  if (!straight(pregrasp, grasp.T_world_gripper, "approach", false) ||
      !straight(grasp.T_world_gripper, lift, "lift", true)) {
    motion.ik_ms = Ms(start_ik);
    return motion;
  }
  const Eigen::VectorXd q_lift = motion.path.back();
  const auto q_preplace = solve(preplace, q_lift);
  if (!q_preplace) {
    motion.ik_failure = "pre-place";
    motion.ik_ms = Ms(start_ik);
    return motion;
  }
  const size_t transfer_begin = motion.path.size();
  const int steps =
      std::max(1, static_cast<int>(std::ceil((*q_preplace - q_lift).cwiseAbs().maxCoeff() / config.joint_step_rad)));
  for (int i = 1; i <= steps; ++i) {
    motion.path.push_back(q_lift + (*q_preplace - q_lift) * (double(i) / steps));
    motion.segment.push_back("transfer"), motion.holding.push_back(true);
  }
  const bool placed = straight(preplace, place, "place", true);
  motion.ik_ms = Ms(start_ik);
  if (!placed) return motion;

  const auto start_check = Clock::now();
  const CollisionScene obstacle = ObstacleScene(object, Eigen::Isometry3d::Identity());
  Checker checker{arm,
                  scene,
                  obstacle,
                  object,
                  grasp,
                  config,
                  Gripper::Open(grasp.opening_m),
                  Gripper::Open(std::min(grasp.opening_m, std::max(grasp.wall_m, 0.0)))};
  const auto check_all = [&] {
    ConfigContacts first_contacts;
    for (size_t i = 0; i < motion.path.size(); ++i) {
      const ConfigContacts c = checker.Check(motion.path[i], motion.holding[i], motion.segment[i], static_cast<int>(i));
      if (!first_contacts.object) first_contacts.object = c.object;
      if (!first_contacts.arm) first_contacts.arm = c.arm;
      if (!first_contacts.gripper) first_contacts.gripper = c.gripper;
    }
    return first_contacts;
  };
  ConfigContacts contacts = check_all();
  const auto in_transfer = [&](const std::optional<PathContact>& c) { return c && c->segment == "transfer"; };
  if ((in_transfer(contacts.object) || in_transfer(contacts.arm) || in_transfer(contacts.gripper)) &&
      config.rrt_budget_s > 0 && checker.Free(q_lift) && checker.Free(*q_preplace)) {
    motion.rrt_used = true;
    const auto start_rrt = Clock::now();
    const std::vector<Eigen::VectorXd> way = RrtConnect(checker, arm.chain(), q_lift, *q_preplace, config);
    motion.rrt_ms = Ms(start_rrt);
    if (!way.empty()) {
      motion.rrt_solved = true;
      std::vector<Eigen::VectorXd> dense;
      for (size_t k = 1; k < way.size(); ++k) {
        const int n = std::max(
            1, static_cast<int>(std::ceil((way[k] - way[k - 1]).cwiseAbs().maxCoeff() / config.joint_step_rad)));
        for (int i = 1; i <= n; ++i) dense.push_back(way[k - 1] + (way[k] - way[k - 1]) * (double(i) / n));
      }
      const size_t transfer_end = transfer_begin + steps;
      motion.path.erase(motion.path.begin() + transfer_begin, motion.path.begin() + transfer_end);
      motion.segment.erase(motion.segment.begin() + transfer_begin, motion.segment.begin() + transfer_end);
      motion.holding.erase(motion.holding.begin() + transfer_begin, motion.holding.begin() + transfer_end);
      motion.path.insert(motion.path.begin() + transfer_begin, dense.begin(), dense.end());
      motion.segment.insert(motion.segment.begin() + transfer_begin, dense.size(), "transfer");
      motion.holding.insert(motion.holding.begin() + transfer_begin, dense.size(), true);
      contacts = check_all();
    }
  }
  motion.object_contact = contacts.object, motion.arm_contact = contacts.arm, motion.gripper_contact = contacts.gripper;
  const Eigen::Isometry3d T_world_object = arm.GripperPose(motion.path.back()) * grasp.T_world_gripper.inverse();
  motion.object_clearance_m = scene.Clearance(object, T_world_object, {.skip_supports = true});
  motion.check_ms = Ms(start_check) - motion.rrt_ms;
  return motion;
}

std::optional<PathContact> HeldContact(const Arm& arm, const CollisionScene& scene, const Motion& motion,
                                       const Grasp& grasp, const Body& body, double tolerance_m) {
  for (size_t i = 0; i < motion.path.size(); ++i) {
    if (!motion.holding[i]) continue;
    const Eigen::Isometry3d T = arm.GripperPose(motion.path[i]) * grasp.T_world_gripper.inverse();
    if (auto contact = scene.Collide(body, T, {.skip_supports = true, .tolerance_m = tolerance_m})) {
      return PathContact{*contact, body.name, motion.segment[i], static_cast<int>(i)};
    }
  }
  return std::nullopt;
}

}  // namespace keyshape::plan
