#include "tools/report/PlanFigure.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "tools/report/Figures.hpp"
#include "tools/sim/Truth.hpp"

namespace keyshape::report {

namespace fs = std::filesystem;

namespace {

TriangleMesh Moved(const TriangleMesh& mesh, const Eigen::Isometry3d& T) {
  TriangleMesh out;
  out.vertices = mesh.vertices, out.triangles = mesh.triangles;
  out.Transform(T.cast<float>());
  return out;
}

void Label(cv::Mat& image, const std::string& text) {
  cv::putText(image, text, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {40, 40, 40}, 1, cv::LINE_AA);
}

}  // namespace

cv::Mat DrawPlan(const plan::Arm& arm, const plan::Scene& scene, const plan::PlanObject& object,
                 const plan::PlanResult& result, const TriangleMesh* truth_world, int size_px) {
  const cv::Scalar grey(185, 185, 185), table(215, 222, 228), orange(60, 140, 235), dark(90, 90, 90),
      blue(220, 140, 60), green(90, 180, 90), path_colour(40, 40, 200);
  std::vector<TriangleMesh> meshes;
  meshes.reserve(scene.shapes.size() + 16);
  std::vector<std::pair<const TriangleMesh*, cv::Scalar>> fixed;
  for (const plan::Shape& shape : scene.shapes) meshes.push_back(plan::ShapeMesh(shape));
  for (size_t i = 0; i < scene.shapes.size(); ++i) {
    fixed.emplace_back(&meshes[i], scene.shapes[i].name.starts_with("table::") ? table : grey);
  }
  const plan::Motion& motion = result.motion;
  const bool has_path = !motion.path.empty();
  const Eigen::VectorXd q_end = has_path ? motion.path.back() : arm.Seed();
  std::vector<std::pair<const TriangleMesh*, cv::Scalar>> robot;
  const auto add_body = [&](const plan::Body& body, const Eigen::Isometry3d& T, const cv::Scalar& colour) {
    for (const plan::Body::Part& part : body.parts) {
      plan::Shape shape;
      shape.T_world_shape = T * part.T_body_part;
      if (const auto* box = dynamic_cast<const fcl::Boxd*>(part.geometry.get())) {
        shape.kind = plan::Shape::Kind::kBox, shape.size = box->side;
      } else if (const auto* capsule = dynamic_cast<const fcl::Capsuled*>(part.geometry.get())) {
        shape.kind = plan::Shape::Kind::kCapsule, shape.radius_m = capsule->radius, shape.length_m = capsule->lz;
      } else {
        continue;
      }
      meshes.push_back(plan::ShapeMesh(shape));
      robot.emplace_back(nullptr, colour);
    }
  };
  const size_t robot_begin = meshes.size();
  for (const auto& [link, T] : arm.Links(q_end)) add_body(*link, T, orange);
  add_body(plan::Gripper::Open(result.grasp.wall_m), arm.GripperPose(q_end), dark);
  for (size_t i = 0; i < robot.size(); ++i) robot[i].first = &meshes[robot_begin + i];
  const TriangleMesh completed_placed = Moved(object.mesh_world, result.action.action);
  const TriangleMesh truth_placed = truth_world ? Moved(*truth_world, result.action.action) : TriangleMesh{};
  std::vector<Eigen::Vector3f> path;
  for (const auto& q : motion.path) path.push_back(arm.GripperPose(q).translation().cast<float>());

  // View 1: everything, seen from the front, to the robot's right.
  Scene3d overview;
  overview.meshes = fixed;
  overview.meshes.insert(overview.meshes.end(), robot.begin(), robot.end());
  overview.meshes.emplace_back(&object.mesh_world, blue);
  overview.meshes.emplace_back(&completed_placed, blue);
  overview.points.emplace_back(path, path_colour);
  const Eigen::Vector3d centre(-0.15, 0.0, 0.25);
  cv::Mat a = RenderScene(overview, centre + Eigen::Vector3d(1.1, -1.0, 0.9), centre, 0.62, size_px);
  Label(a, "plan: " + result.outcome);
  // Views 2 and 3: the place, close up, with the completed shape and with the truth.
  const Eigen::Vector3d place = result.action.action * object.mesh_world.Bounds().center().cast<double>();
  const Eigen::Vector3d eye = place + Eigen::Vector3d(-0.25, -0.3, 0.3);
  Scene3d close;
  close.meshes = fixed;
  close.meshes.emplace_back(&completed_placed, blue);
  for (const auto& [name, p] : result.placed_keypoints) close.keypoints.push_back(p);
  cv::Mat b = RenderScene(close, eye, place, 0.13, size_px);
  Label(b, "completed shape at the place");
  Scene3d truth = close;
  truth.meshes.back() = {truth_world ? &truth_placed : &completed_placed, truth_world ? green : blue};
  cv::Mat c = RenderScene(truth, eye, place, 0.13, size_px);
  Label(c, truth_world ? "the true shape, same placement" : "no truth: the completed shape");
  cv::Mat out;
  cv::hconcat(std::vector<cv::Mat>{a, b, c}, out);
  return out;
}

PlanCommandResult RunPlan(const PlanCommandConfig& config) {
  config.plan.Validate();
  PlanCommandResult out;
  const plan::Task task = plan::BuiltinTask(config.plan.task, config.plan.clearance_m);
  // The scene first (and its task frame), then the bundle: each error names its file before anything is planned.
  const plan::Scene scene = plan::ConfigScene(config.plan);
  scene.Frame(task.frame);
  const plan::PlanObject object = plan::ReadBundleObject(config.plan.bundle);
  if (!object.category.empty() && object.category != task.category) {
    throw InputError(config.plan.bundle / "result.json",
                     "the bundle holds a " + object.category + "; task " + task.name + " places a " + task.category);
  }
  std::optional<sim::ObjectTruth> truth;
  if (!config.truth_scan.empty()) truth = sim::ReadObjectTruth(config.truth_scan);
  const plan::CollisionScene collision(scene);
  const plan::Arm arm(config.plan.arm);
  out.plan = plan::PlanPlacement(arm, collision, task, object, config.plan.options);
  nlohmann::json json = nlohmann::json::parse(plan::PlanJson(out.plan, arm));
  json["bundle"] = config.plan.bundle.string();
  json["scene"] = scene.file.string();
  if (truth) {
    out.has_truth = true;
    plan::Body body;
    body.name = "truth";
    body.AddMesh("mesh", truth->object_world);
    if (out.plan.motion.ik_failure.empty()) {
      out.truth_contact = plan::HeldContact(arm, collision, out.plan.motion, out.plan.grasp, body,
                                            config.plan.options.motion.tolerance_m);
    }
    json["truth"] = {{"scan", config.truth_scan.string()},
                     {"collides", out.truth_contact.has_value()},
                     {"shape", out.truth_contact ? nlohmann::json(out.truth_contact->contact.shape) : nlohmann::json()},
                     {"segment", out.truth_contact ? nlohmann::json(out.truth_contact->segment) : nlohmann::json()}};
  }
  const fs::path dir = config.out.empty() ? config.plan.bundle / "plan" : config.out;
  fs::create_directories(dir);
  out.json = dir / "plan.json", out.picture = dir / "plan.png";
  WriteFileAtomic(out.json, json.dump(1) + "\n");
  WritePng(out.picture,
           DrawPlan(arm, scene, object, out.plan, truth ? &truth->object_world : nullptr, config.picture_px));
  return out;
}

}  // namespace keyshape::report
