#include "tools/plan/Action.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "datasets/Error.hpp"

namespace keyshape::plan {

namespace {

using Clock = std::chrono::steady_clock;

/// R = exp(delta) * R0 applied to `p`, for jets and doubles.
template <typename T>
Eigen::Matrix<T, 3, 1> Rotate(const T* delta, const Eigen::Matrix3d& R0, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = R0 * p;
  const T in[3] = {T(q.x()), T(q.y()), T(q.z())};
  T out[3];
  ceres::AngleAxisRotatePoint(delta, in, out);
  return {out[0], out[1], out[2]};
}

/// A keypoint at its target (task frame): placed = exp(delta) R0 (k - c) + t.
struct PointCost {
  Eigen::Vector3d relative, target;
  double scale;
  template <typename T>
  bool operator()(const T* delta, const T* t, T* residual) const {
    const Eigen::Matrix<T, 3, 1> p = Rotate(delta, R0, relative);
    for (int i = 0; i < 3; ++i) residual[i] = T(scale) * (p[i] + t[i] - T(target[i]));
    return true;
  }
  Eigen::Matrix3d R0;
};

/// A unit direction of the object turned onto the task's direction.
struct AxisCost {
  Eigen::Vector3d axis, direction;
  double scale;
  Eigen::Matrix3d R0;
  template <typename T>
  bool operator()(const T* delta, T* residual) const {
    const Eigen::Matrix<T, 3, 1> a = Rotate(delta, R0, axis);
    for (int i = 0; i < 3; ++i) residual[i] = T(scale) * (a[i] - T(direction[i]));
    return true;
  }
};

/// The width of the penalty's softened hinge.
constexpr double kSoft = 0.0005;

/// A shape near a penalty point, with the transform from the task frame into the shape's.
struct NearShape {
  const Shape* shape;
  Eigen::Isometry3d T_shape_task;
};

/// A point of the geometry kept `reach` (the margin plus its radius) out of the shapes near it.
struct PenaltyCost {
  Eigen::Vector3d relative;
  double reach, scale;
  Eigen::Matrix3d R0;
  std::vector<NearShape> near;
  template <typename T>
  bool operator()(const T* delta, const T* t, T* residual) const {
    const Eigen::Matrix<T, 3, 1> p = Rotate(delta, R0, relative) + Eigen::Matrix<T, 3, 1>(t[0], t[1], t[2]);
    T d(1e9);
    for (const NearShape& n : near) {
      const T s = LocalSignedDistance(*n.shape, Eigen::Matrix<T, 3, 1>(n.T_shape_task.cast<T>() * p));
      if (s < d) d = s;
    }
    // A softened hinge (softplus over kSoft): smooth, so Levenberg-Marquardt converges; nil a few kSoft out.
    using std::exp, std::log;
    const T x = (T(reach) - d) / T(kSoft);
    residual[0] = x > T(20) ? T(scale) * (T(reach) - d) : x < T(-20) ? T(0) : T(scale * kSoft) * log(T(1) + exp(x));
    return true;
  }
};

/// A penalty point sees the shapes within this distance of it where a round starts (none: it is left out).
constexpr double kPenaltyRange = 0.06;

Eigen::Vector3d Find(const std::vector<std::pair<std::string, Eigen::Vector3d>>& keypoints, const std::string& name,
                     const std::string& task) {
  for (const auto& [n, p] : keypoints) {
    if (n == name) return p;
  }
  throw std::invalid_argument("task " + task + " needs keypoint " + name + ", which the object does not have");
}

/// The rotation taking the object's (primary, secondary) frame onto the task's.
Eigen::Matrix3d FrameOf(const Eigen::Vector3d& primary, const Eigen::Vector3d& secondary) {
  const Eigen::Vector3d a = primary.normalized();
  Eigen::Vector3d b = secondary - secondary.dot(a) * a;
  b = b.norm() > 1e-9 ? b.normalized() : a.unitOrthogonal();
  Eigen::Matrix3d F;
  F.col(0) = a, F.col(1) = b, F.col(2) = a.cross(b);
  return F;
}

}  // namespace

Task BuiltinTask(const std::string& name, double clearance_m) {
  Task task;
  task.name = name;
  if (name == "mug_in_container") {
    // kPAM-SC's mug into a tight container: the bottom on the floor, upright; the handle turns freely.
    task.category = "mug", task.frame = "container::place";
    task.points = {{"bottom_center", Eigen::Vector3d(0, 0, clearance_m)}};
    task.primary = {"bottom_center", "top_center", Eigen::Vector3d::UnitZ(), 1};
    task.secondary = {"bottom_center", "handle_center", Eigen::Vector3d::UnitX(), 0};
    task.approach = -Eigen::Vector3d::UnitZ(), task.approach_m = 0.12;
    task.grasp_keypoint = "top_center", task.grasp_from_m = 0.01, task.grasp_to_m = 0.09;
    task.grasp_reference = {"bottom_center", "handle_center"},
    task.grasp_turns_deg = {90, -90, 120, -120, 150, -150, 180};
  } else if (name == "mug_on_rack") {
    // The handle on the peg, the mug hanging from it: its axis across the peg, level, the rim towards the table's
    // middle (the peg frame's -y: where the arm reaches the rim from); the handle up.
    task.category = "mug", task.frame = "rack::peg";
    task.points = {{"handle_center", Eigen::Vector3d::Zero()}};
    task.primary = {"bottom_center", "top_center", -Eigen::Vector3d::UnitY(), 1};
    task.secondary = {"bottom_center", "handle_center", Eigen::Vector3d::UnitZ(), 1};
    task.approach = -Eigen::Vector3d::UnitX(), task.approach_m = 0.10;
    task.grasp_keypoint = "top_center", task.grasp_from_m = 0.01, task.grasp_to_m = 0.09;
    task.grasp_reference = {"bottom_center", "handle_center"}, task.grasp_turns_deg = {180, 150, -150, 120, -120};
  } else if (name == "shoe_on_shelf") {
    // The heel at the slot's stop, the toe forward along the slot, the sole on the board. The sole's line is heel to
    // sole centre, both on the ground: toe_bottom rides the toe spring (10-25 mm up), and levelling heel to toe
    // would tip the shoe's ball into the board.
    task.category = "shoe", task.frame = "shelf::slot";
    task.points = {{"heel_bottom", Eigen::Vector3d(0.01, 0, clearance_m)}};
    task.primary = {"heel_bottom", "sole_center", Eigen::Vector3d::UnitX(), 1};
    task.secondary = {"heel_bottom", "heel_top", Eigen::Vector3d::UnitZ(), 1};
    task.approach = -Eigen::Vector3d::UnitZ(), task.approach_m = 0.12;
    task.grasp_keypoint = "heel_top", task.grasp_from_m = -0.03, task.grasp_to_m = 0.04;
    task.grasp_reference = {"heel_bottom", "toe_bottom"}, task.grasp_turns_deg = {0, 20, -20, 40, -40};
    task.grasp_default_m = 0.005;
  } else {
    TaskSceneConfig{.task = name}.Validate();  // throws, listing the tasks
  }
  return task;
}

void ActionConfig::Validate() const {
  KS_THROW_UNLESS(axis_length_m > 0 && penalty_weight >= 0 && margin_m >= 0 && max_iterations > 0, axis_length_m,
                  penalty_weight, margin_m, max_iterations);
}

PenaltyPoints SurfacePoints(const TriangleMesh& mesh, int count) {
  PenaltyPoints out;
  if (mesh.triangles.empty() || count <= 0) return out;
  // Stratified by area: walk the triangles' cumulative area and take a point at each 1/count of it (its centroid
  // moved by a fixed, per-point pattern), so the points spread over the surface as area does.
  std::vector<double> cumulative;
  double total = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
                          c = mesh.vertices[t[2]].cast<double>();
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative.push_back(total);
  }
  if (!(total > 0)) return out;
  for (int i = 0; i < count; ++i) {
    const double at = (i + 0.5) / count * total;
    const size_t f = std::min<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), at) - cumulative.begin(),
                                      mesh.triangles.size() - 1);
    const auto& t = mesh.triangles[f];
    const double u = std::fmod(0.618034 * i, 1.0), v = std::fmod(0.754878 * i, 1.0);
    const double s = u + v > 1 ? 1 - u : u, r = u + v > 1 ? 1 - v : v;
    out.points.push_back((1 - s - r) * mesh.vertices[t[0]].cast<double>() + s * mesh.vertices[t[1]].cast<double>() +
                         r * mesh.vertices[t[2]].cast<double>());
    out.radii.push_back(0);
  }
  return out;
}

ActionResult SolveAction(const Task& task, const std::vector<std::pair<std::string, Eigen::Vector3d>>& keypoints,
                         const PenaltyPoints& geometry, const CollisionScene& scene, const ActionConfig& config) {
  config.Validate();
  KS_THROW_UNLESS(geometry.points.size() == geometry.radii.size(), geometry.points.size(), geometry.radii.size());
  const auto start = Clock::now();
  const Eigen::Isometry3d T_world_task = scene.scene().Frame(task.frame);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& [name, p] : keypoints) centre += p;
  centre /= std::max<size_t>(1, keypoints.size());

  // The first guess: the object's (primary, secondary) frame turned onto the task's, the first point target met.
  const auto at = [&](const std::string& name) { return Find(keypoints, name, task.name); };
  const Eigen::Vector3d primary = at(task.primary.to) - at(task.primary.from);
  const Eigen::Vector3d secondary = at(task.secondary.to) - at(task.secondary.from);
  // Directions of the task are in the task frame, the object's in the world: R0 maps world directions to task ones.
  const Eigen::Matrix3d R0 =
      FrameOf(task.primary.direction, task.secondary.direction) * FrameOf(primary, secondary).transpose();
  double delta[3] = {0, 0, 0};
  Eigen::Vector3d t = task.points.empty()
                          ? Eigen::Vector3d::Zero()
                          : Eigen::Vector3d(task.points[0].target - R0 * (at(task.points[0].keypoint) - centre));

  const Eigen::Vector3d a = primary.normalized();
  Eigen::Vector3d b = secondary - secondary.dot(a) * a;
  b = b.norm() > 1e-9 ? b.normalized() : a.unitOrthogonal();
  const Eigen::Matrix3d task_frame = FrameOf(task.primary.direction, task.secondary.direction);
  const auto placed = [&](const Eigen::Vector3d& p) {  // task frame, at the current delta and t
    const double q[3] = {R0.row(0).dot(p - centre), R0.row(1).dot(p - centre), R0.row(2).dot(p - centre)};
    double out[3];
    ceres::AngleAxisRotatePoint(delta, q, out);
    return Eigen::Vector3d(out[0] + t[0], out[1] + t[1], out[2] + t[2]);
  };
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = config.max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  // A tenth of a millimetre is all a placement needs: stop when a step changes the cost or the parameters less.
  options.function_tolerance = 1e-5;
  options.parameter_tolerance = 1e-4;
  int iterations = 0;
  // Each penalty point sees only the shapes near it where the round starts; a solution that moved points next to
  // shapes they did not see is solved again from there (at most kRounds times).
  constexpr int kRounds = 4;
  for (int round = 0; round < kRounds; ++round) {
    ceres::Problem problem;
    for (const PointTarget& target : task.points) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointCost, 3, 3, 3>(
                                   new PointCost{at(target.keypoint) - centre, target.target, 1.0, R0}),
                               nullptr, delta, t.data());
    }
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AxisCost, 3, 3>(new AxisCost{
                                 a, task_frame.col(0), config.axis_length_m * std::sqrt(task.primary.weight), R0}),
                             nullptr, delta);
    if (task.secondary.weight > 0) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AxisCost, 3, 3>(new AxisCost{
                                   b, task_frame.col(1), config.axis_length_m * std::sqrt(task.secondary.weight), R0}),
                               nullptr, delta);
    }
    std::vector<std::vector<const Shape*>> seen(geometry.points.size());
    if (config.penalty_weight > 0) {
      for (size_t i = 0; i < geometry.points.size(); ++i) {
        const Eigen::Vector3d here = T_world_task * placed(geometry.points[i]);
        std::vector<std::pair<double, const Shape*>> distances;
        for (const Shape& shape : scene.scene().shapes) {
          if (shape.support || shape.kind == Shape::Kind::kMesh) continue;
          const double d = ShapeSignedDistance(shape, here) - geometry.radii[i];
          if (d < kPenaltyRange) distances.emplace_back(d, &shape);
        }
        if (distances.empty()) continue;
        std::vector<NearShape> near;
        for (const auto& [d, shape] : distances) {
          near.push_back({shape, shape->T_world_shape.inverse() * T_world_task});
          seen[i].push_back(shape);
        }
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PenaltyCost, 1, 3, 3>(
                                     new PenaltyCost{geometry.points[i] - centre, geometry.radii[i] + config.margin_m,
                                                     std::sqrt(config.penalty_weight), R0, std::move(near)}),
                                 nullptr, delta, t.data());
      }
    }
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    iterations += static_cast<int>(summary.iterations.size());
    // Done when no point came within its reach of a shape it did not see.
    bool unseen = false;
    for (size_t i = 0; i < geometry.points.size() && !unseen && config.penalty_weight > 0; ++i) {
      const Eigen::Vector3d here = T_world_task * placed(geometry.points[i]);
      for (const Shape& shape : scene.scene().shapes) {
        if (shape.support || shape.kind == Shape::Kind::kMesh ||
            std::find(seen[i].begin(), seen[i].end(), &shape) != seen[i].end()) {
          continue;
        }
        if (ShapeSignedDistance(shape, here) < geometry.radii[i] + config.margin_m + 2 * kSoft) {
          unseen = true;
          break;
        }
      }
    }
    if (!unseen) break;
  }
  double R_delta[9];
  ceres::AngleAxisToRotationMatrix(delta, R_delta);
  const Eigen::Matrix3d R = Eigen::Map<const Eigen::Matrix3d>(R_delta) * R0;  // column-major, as Eigen's
  ActionResult result;
  Eigen::Isometry3d placed_in_task = Eigen::Isometry3d::Identity();
  placed_in_task.linear() = R;
  placed_in_task.translation() = t - R * centre;
  result.action = T_world_task * placed_in_task;
  double squared = 0;
  for (const PointTarget& target : task.points)
    squared += (placed_in_task * at(target.keypoint) - target.target).squaredNorm();
  result.keypoint_error_m = task.points.empty() ? 0 : std::sqrt(squared / task.points.size());
  const double cosine = std::clamp((R * a).dot(task_frame.col(0)), -1.0, 1.0);
  result.axis_error_deg = std::acos(cosine) * 180 / std::numbers::pi;
  for (size_t i = 0; i < geometry.points.size(); ++i) {
    const Eigen::Vector3d p = result.action * geometry.points[i];
    result.penetration_m = std::max(result.penetration_m, geometry.radii[i] - scene.SignedDistance(p, true, 0.05));
  }
  result.iterations = iterations;
  result.milliseconds = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return result;
}

}  // namespace keyshape::plan
