// `keyshape plan --bundle B --task T [--scene S.sdf] [--out DIR]`: a kPAM-SC placement for the IIWA from a bundle, with
// the real SDFormat parser and FCL. `keyshape plan --task T --write-scene FILE` writes the task's built-in scene.
#include <cstdio>
#include <memory>

#include "datasets/AtomicFile.hpp"
#include "tools/cli/Cli.hpp"
#include "tools/report/PlanFigure.hpp"

namespace keyshape::cli {
namespace {

struct PlanFlags {
  report::PlanCommandConfig config;
  std::string bundle, scene, out, truth, write_scene;
};

void PrintContact(const char* kind, const std::optional<plan::PathContact>& c) {
  if (!c) return;
  std::printf("  %s collision: %s (%s) with %s at (%.3f, %.3f, %.3f), %s, path point %d, depth %.1f mm\n", kind,
              c->body.c_str(), c->contact.part.c_str(), c->contact.shape.c_str(), c->contact.point.x(),
              c->contact.point.y(), c->contact.point.z(), c->segment.c_str(), c->index, 1e3 * c->contact.depth_m);
}

void RunPlan(PlanFlags& f) {
  f.config.plan.builtin.task = f.config.plan.task;
  if (!f.write_scene.empty()) {
    WriteFileAtomic(f.write_scene, plan::TaskSceneSdf(f.config.plan.builtin));
    std::printf("%s: the %s scene (SDFormat 1.7)\n", f.write_scene.c_str(), f.config.plan.task.c_str());
    return;
  }
  if (f.bundle.empty()) throw UsageError("--bundle is required (or --write-scene FILE)");
  f.config.plan.bundle = f.bundle, f.config.plan.scene = f.scene, f.config.out = f.out, f.config.truth_scan = f.truth;
  const report::PlanCommandResult r = report::RunPlan(f.config);
  const plan::PlanResult& p = r.plan;
  std::printf("%s: %s, %s\n", f.bundle.c_str(), p.task.name.c_str(), p.outcome.c_str());
  std::printf(
      "  action: keypoints %.1f mm from their targets, axis %.2f deg, %.1f mm into the scene (penalty), %d "
      "iterations\n",
      1e3 * p.action.keypoint_error_m, p.action.axis_error_deg, 1e3 * p.action.penetration_m, p.action.iterations);
  std::printf("  grasp: opening %.0f mm, wall %.1f mm%s\n", 1e3 * p.grasp.opening_m, 1e3 * p.grasp.wall_m,
              p.grasp.from_geometry ? "" : " (no wall in the geometry there: placed by the keypoints)");
  if (!p.motion.ik_failure.empty()) std::printf("  IK failure: %s\n", p.motion.ik_failure.c_str());
  PrintContact("object", p.motion.object_contact);
  PrintContact("arm", p.motion.arm_contact);
  PrintContact("gripper", p.motion.gripper_contact);
  if (p.motion.ik_failure.empty()) {
    std::printf(
        "  path: %zu points, the object %.1f mm from the scene at the place%s\n", p.motion.path.size(),
        1e3 * p.motion.object_clearance_m,
        p.motion.rrt_used ? (p.motion.rrt_solved ? ", transfer by RRT-Connect" : ", RRT-Connect found no way") : "");
  }
  if (r.has_truth) {
    std::printf(
        "  the true shape on this path: %s\n",
        r.truth_contact
            ? ("collides with " + r.truth_contact->contact.shape + " (" + r.truth_contact->segment + ")").c_str()
            : "free");
  }
  std::printf("  %.1f ms (action %.1f, IK %.1f, checks %.1f, RRT %.1f); %s, %s\n", p.total_ms, p.action.milliseconds,
              p.motion.ik_ms, p.motion.check_ms, p.motion.rrt_ms, r.json.c_str(), r.picture.c_str());
}

}  // namespace

void AddPlanCommand(CLI::App& app) {
  auto flags = std::make_shared<PlanFlags>();
  plan::PlanConfig& c = flags->config.plan;
  CLI::App* sub = app.add_subcommand(
      "plan", "A kPAM-SC placement for the IIWA from a bundle (keyshape infer): action, grasp, IK, path, FCL checks");
  sub->add_option("--bundle", flags->bundle, "Bundle folder (keyshape infer --out)");
  sub->add_option("--task", c.task, "mug_in_container, mug_on_rack or shoe_on_shelf")
      ->capture_default_str()
      ->check(CLI::IsMember(plan::TaskNames()));
  sub->add_option("--scene", flags->scene,
                  "SDFormat scene (a <world> of models, or one <model>) holding the task's frame [default: the task's "
                  "built-in scene; --write-scene writes it]");
  sub->add_option("--out", flags->out, "Folder for plan.json and plan.png [default: BUNDLE/plan]");
  sub->add_option("--truth", flags->truth,
                  "A simulated scan whose truth/ holds the object: its true shape is checked "
                  "on the same path and drawn");
  sub->add_option("--write-scene", flags->write_scene, "Write the task's built-in scene to FILE (SDFormat) and stop");
  sub->add_option("--container-radius", c.builtin.container_radius_m, "Built-in container's inner radius (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.03, 0.25));
  sub->add_option("--container-height", c.builtin.container_height_m, "Built-in container's wall height (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 0.25));
  sub->add_option("--clearance", c.clearance_m, "Height of the placed keypoint over its surface (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.05));
  sub->add_option("--rrt-budget", c.options.motion.rrt_budget_s,
                  "Seconds RRT-Connect may take when the transfer's straight line collides (0: no RRT)")
      ->capture_default_str()
      ->check(kNonNegative);
  sub->add_option("--tolerance", c.options.motion.tolerance_m, "Overlaps up to this depth are not collisions (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.02));
  sub->callback([flags] { RunPlan(*flags); });
}

}  // namespace keyshape::cli
