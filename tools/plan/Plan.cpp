#include "tools/plan/Plan.hpp"

#include <chrono>

#include <nlohmann/json.hpp>

#include "datasets/Error.hpp"
#include "infer/Bundle.hpp"

namespace keyshape::plan {

namespace fs = std::filesystem;

Body PlanObject::CollisionBody() const {
  Body body;
  body.name = "object";
  if (!mesh_world.triangles.empty()) {
    body.AddMesh("mesh", mesh_world);
  } else {
    for (const auto& [name, p] : keypoints) body.AddSphere(name, p, keypoint_radius_m);
  }
  return body;
}

PenaltyPoints PlanObject::Penalty() const {
  if (!mesh_world.triangles.empty()) return SurfacePoints(mesh_world);
  PenaltyPoints points;
  for (const auto& [name, p] : keypoints) points.points.push_back(p), points.radii.push_back(keypoint_radius_m);
  return points;
}

PreparedObject::PreparedObject(PlanObject plan_object)
    : object(std::move(plan_object)), body(object.CollisionBody()), penalty(object.Penalty()) {}

PlanResult PlanPlacement(const Arm& arm, const CollisionScene& scene, const Task& task, const PreparedObject& prepared,
                         const PlanOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const PlanObject& object = prepared.object;
  PlanResult result;
  result.task = task;
  result.action = SolveAction(task, object.keypoints, prepared.penalty, scene, options.action);
  // The grasps in order until one the arm can carry to the place (IK at every waypoint and step). The open gripper
  // must clear the object's mesh (keypoint spheres do not count there).
  const Body none;
  const Body& mesh_body = object.mesh_world.triangles.empty() ? none : prepared.body;
  for (const Grasp& grasp : ChooseGrasps(task, object.keypoints, object.mesh_world, mesh_body, scene)) {
    result.grasp = grasp;
    result.motion = PlanMotion(arm, scene, task, prepared.body, grasp, result.action.action, options.motion);
    if (result.motion.ik_failure.empty()) break;
  }
  for (const auto& [name, p] : object.keypoints) result.placed_keypoints.emplace_back(name, result.action.action * p);
  const Motion& m = result.motion;
  result.outcome = !m.ik_failure.empty() ? "ik_failure"
                   : m.object_contact    ? "object_collision"
                   : m.arm_contact       ? "arm_collision"
                   : m.gripper_contact   ? "gripper_collision"
                                         : "success";
  result.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return result;
}

namespace {

nlohmann::json Matrix(const Eigen::Isometry3d& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
  return rows;
}

nlohmann::json ContactJson(const std::optional<PathContact>& c) {
  if (!c) return nullptr;
  return {{"body", c->body},
          {"part", c->contact.part},
          {"shape", c->contact.shape},
          {"point", {c->contact.point.x(), c->contact.point.y(), c->contact.point.z()}},
          {"depth_m", std::isnan(c->contact.depth_m) ? nlohmann::json(nullptr) : nlohmann::json(c->contact.depth_m)},
          {"segment", c->segment},
          {"path_index", c->index}};
}

}  // namespace

std::string PlanJson(const PlanResult& r, const Arm& arm) {
  nlohmann::json path = nlohmann::json::array();
  for (size_t i = 0; i < r.motion.path.size(); ++i) {
    path.push_back(
        {{"q", std::vector<double>(r.motion.path[i].data(), r.motion.path[i].data() + r.motion.path[i].size())},
         {"segment", r.motion.segment[i]},
         {"holding", static_cast<bool>(r.motion.holding[i])}});
  }
  nlohmann::json placed = nlohmann::json::object();
  for (const auto& [name, p] : r.placed_keypoints) placed[name] = {p.x(), p.y(), p.z()};
  const nlohmann::json json = {
      {"format", "keyshape-plan"},
      {"version", 1},
      {"task", {{"name", r.task.name}, {"frame", r.task.frame}}},
      {"outcome", r.outcome},
      {"ik_failure", r.motion.ik_failure.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.motion.ik_failure)},
      {"first_contact",
       {{"object", ContactJson(r.motion.object_contact)},
        {"arm", ContactJson(r.motion.arm_contact)},
        {"gripper", ContactJson(r.motion.gripper_contact)}}},
      {"object_clearance_m", r.motion.object_clearance_m},
      {"action",
       {{"T_placed_seen", Matrix(r.action.action)},
        {"keypoint_error_m", r.action.keypoint_error_m},
        {"axis_error_deg", r.action.axis_error_deg},
        {"penalty_penetration_m", r.action.penetration_m},
        {"iterations", r.action.iterations}}},
      {"placed_keypoints", placed},
      {"grasp",
       {{"T_world_gripper", Matrix(r.grasp.T_world_gripper)},
        {"opening_m", r.grasp.opening_m},
        {"wall_m", r.grasp.wall_m},
        {"from_geometry", r.grasp.from_geometry}}},
      {"robot",
       {{"name", "iiwa14"},
        {"T_world_base", Matrix(arm.T_world_base())},
        {"flange", arm.chain().tip_link()},
        {"joints",
         [&] {
           std::vector<std::string> names;
           for (const auto& j : arm.chain().joints()) names.push_back(j.name);
           return names;
         }()}}},
      {"path", path},
      {"rrt", {{"used", r.motion.rrt_used}, {"solved", r.motion.rrt_solved}, {"ms", r.motion.rrt_ms}}},
      {"timings_ms",
       {{"action", r.action.milliseconds},
        {"ik", r.motion.ik_ms},
        {"check", r.motion.check_ms},
        {"total", r.total_ms}}}};
  return json.dump(1) + "\n";
}

void PlanConfig::Validate() const {
  KS_THROW_UNLESS(clearance_m >= 0 && clearance_m < 0.1, clearance_m);
  TaskSceneConfig scene_config = builtin;
  scene_config.task = task;
  scene_config.Validate();
  arm.Validate();
  options.action.Validate();
  options.motion.Validate();
}

PlanObject ReadBundleObject(const fs::path& folder) {
  const infer::Bundle bundle = infer::ReadBundle(folder);
  PlanObject object;
  object.category = bundle.category;
  for (const auto& k : bundle.keypoints) object.keypoints.emplace_back(k.name, k.world);
  const Scene model = ReadScene(bundle.Sdf());
  for (const Shape& shape : model.shapes) {
    if (shape.kind != Shape::Kind::kMesh) continue;
    TriangleMesh mesh = *shape.mesh;
    mesh.Transform(shape.T_world_shape.cast<float>());
    const int offset = static_cast<int>(object.mesh_world.vertices.size());
    for (const auto& v : mesh.vertices) object.mesh_world.vertices.push_back(v);
    for (const auto& t : mesh.triangles) object.mesh_world.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  }
  return object;
}

Scene ConfigScene(const PlanConfig& config) {
  if (!config.scene.empty()) return ReadScene(config.scene);
  TaskSceneConfig scene_config = config.builtin;
  scene_config.task = config.task;
  return ParseScene(TaskSceneSdf(scene_config), "built-in " + config.task + ".sdf");
}

}  // namespace keyshape::plan
