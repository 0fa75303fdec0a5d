#include "label/ModelFit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "datasets/ShapeMetrics.hpp"
#include "datasets/Statistics.hpp"

namespace keyshape::label {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Triangles = std::vector<Kernel::Triangle_3>;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
using Points = std::vector<Eigen::Vector3d>;

constexpr int kCoarsePoints = 300, kFinePoints = 1500;
constexpr int kCoarseRounds = 6, kFineRounds = 10, kRefined = 3, kYaws = 24;
/// Pairs farther than this times the median pair distance are left out, or this share of the object's RMS radius if
/// that is more (so a nearly exact fit keeps the pairs, a handle's, that turn it the last degrees).
constexpr double kTrim = 2.5, kTrimFloor = 0.1;
/// Fits are ranked by the mean pair distance both ways, each capped here: a fit that leaves part of either surface
/// unmatched (a mug's handle on the wrong side) pays for all of it, where the trimmed RMS it minimises would not.
constexpr double kScoreCap = 0.01;

/// The exact surface of a mesh, for nearest-point queries.
class Surface {
 public:
  explicit Surface(const TriangleMesh& mesh) {
    const auto point = [&](int v) {
      const Eigen::Vector3f& p = mesh.vertices[v];
      return Kernel::Point_3(p.x(), p.y(), p.z());
    };
    for (const Eigen::Vector3i& t : mesh.triangles) {
      const Kernel::Triangle_3 triangle(point(t[0]), point(t[1]), point(t[2]));
      if (!triangle.is_degenerate()) triangles_.push_back(triangle);
    }
    if (triangles_.empty()) throw std::invalid_argument("a mesh without area");
    tree_.insert(triangles_.begin(), triangles_.end());
    tree_.build();
    tree_.accelerate_distance_queries();
  }
  Eigen::Vector3d Nearest(const Eigen::Vector3d& p) const {
    const Kernel::Point_3 q = tree_.closest_point(Kernel::Point_3(p.x(), p.y(), p.z()));
    return {q.x(), q.y(), q.z()};
  }
  /// The nearest surface point and its triangle's unit normal.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> NearestWithNormal(const Eigen::Vector3d& p) const {
    const auto [q, primitive] = tree_.closest_point_and_primitive(Kernel::Point_3(p.x(), p.y(), p.z()));
    const Kernel::Vector_3 n = primitive->supporting_plane().orthogonal_vector();
    const Eigen::Vector3d normal(n.x(), n.y(), n.z());
    return {{q.x(), q.y(), q.z()}, normal.normalized()};
  }

 private:
  Triangles triangles_;
  Tree tree_;
};

Points Sample(const TriangleMesh& mesh, int count, uint64_t seed) {
  Points out;
  for (const Eigen::Vector3f& p : SampleSurface(mesh, count, seed)) out.push_back(p.cast<double>());
  if (out.empty()) throw std::invalid_argument("a mesh without area");
  return out;
}

Eigen::Vector3d Mean(const Points& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points) sum += p;
  return sum / static_cast<double>(points.size());
}

/// Principal axes (columns, largest variance first, right-handed) and the RMS radius about the mean.
std::pair<Eigen::Matrix3d, double> Axes(const Points& points, const Eigen::Vector3d& mean) {
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& p : points) covariance += (p - mean) * (p - mean).transpose();
  covariance /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  Eigen::Matrix3d axes = solver.eigenvectors().rowwise().reverse();
  if (axes.determinant() < 0) axes.col(2) *= -1;
  return {axes, std::sqrt(covariance.trace())};
}

/// The 24 rotations of the cube: signed permutation matrices of determinant +1.
std::vector<Eigen::Matrix3d> CubeRotations() {
  std::vector<Eigen::Matrix3d> out;
  std::array<int, 3> order = {0, 1, 2};
  do {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) G(r, order[r]) = (signs >> r) & 1 ? -1 : 1;
      if (G.determinant() > 0) out.push_back(G);
    }
  } while (std::next_permutation(order.begin(), order.end()));
  return out;
}

struct Pairs {
  Points from, to;  ///< model side (model frame), object side (world)
  std::vector<double> distance;
};

/// Nearest points both ways under `fit`: each model sample to the object's surface, each object sample to the
/// model's surface.
Pairs Match(const ModelFit& fit, const Points& model_points, const Points& object_points, const Surface& model,
            const Surface& object) {
  Pairs pairs;
  for (const auto& p : model_points) {
    const Eigen::Vector3d q = object.Nearest(fit.Apply(p));
    pairs.from.push_back(p), pairs.to.push_back(q), pairs.distance.push_back((fit.Apply(p) - q).norm());
  }
  const Eigen::Matrix3d R_inverse = fit.R.transpose();
  for (const auto& q : object_points) {
    const Eigen::Vector3d p = model.Nearest(R_inverse * (q - fit.t) / fit.scale);
    pairs.from.push_back(p), pairs.to.push_back(q), pairs.distance.push_back((fit.Apply(p) - q).norm());
  }
  return pairs;
}

/// One round: the pairs of `fit`, trimmed, and Umeyama's similarity on them. Returns the kept pairs' RMS before it.
double Round(ModelFit& fit, const Points& model_points, const Points& object_points, const Surface& model,
             const Surface& object, double floor) {
  const Pairs pairs = Match(fit, model_points, object_points, model, object);
  const double limit = std::max(kTrim * Median(pairs.distance), floor);
  std::vector<int> kept;
  double squared = 0;
  for (size_t i = 0; i < pairs.distance.size(); ++i) {
    if (pairs.distance[i] > limit) continue;
    kept.push_back(static_cast<int>(i));
    squared += pairs.distance[i] * pairs.distance[i];
  }
  Eigen::Matrix3Xd from(3, kept.size()), to(3, kept.size());
  for (size_t k = 0; k < kept.size(); ++k) from.col(k) = pairs.from[kept[k]], to.col(k) = pairs.to[kept[k]];
  const Eigen::Matrix4d T = Eigen::umeyama(from, to, true);
  const double scale = T.topLeftCorner<3, 3>().col(0).norm();
  if (std::isfinite(scale) && scale > 0) {
    fit.scale = scale;
    fit.R = T.topLeftCorner<3, 3>() / scale;
    fit.t = T.topRightCorner<3, 1>();
  }
  return std::sqrt(squared / std::max<size_t>(1, kept.size()));
}

/// One point-to-plane round (Gauss-Newton on a small turn, shift and scale change about the pairs' centre): the pairs
/// of `fit` both ways with the normal at their surface end, trimmed as in Round. It converges in a few rounds where
/// point-to-point ICP creeps, along a near-symmetric object's free turn (a mug's yaw, which its handle alone fixes).
void PlaneRound(ModelFit& fit, const Points& model_points, const Points& object_points, const Surface& model,
                const Surface& object, double floor) {
  std::vector<Eigen::Vector3d> w, q, n;
  for (const auto& p : model_points) {
    const Eigen::Vector3d at = fit.Apply(p);
    const auto [nearest, normal] = object.NearestWithNormal(at);
    w.push_back(at), q.push_back(nearest), n.push_back(normal);
  }
  const Eigen::Matrix3d R_inverse = fit.R.transpose();
  for (const auto& target : object_points) {
    const auto [nearest, normal] = model.NearestWithNormal(R_inverse * (target - fit.t) / fit.scale);
    w.push_back(fit.Apply(nearest)), q.push_back(target), n.push_back(fit.R * normal);
  }
  std::vector<double> distance;
  for (size_t i = 0; i < w.size(); ++i) distance.push_back((w[i] - q[i]).norm());
  const double limit = std::max(kTrim * Median(distance), floor);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  int kept = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    if (distance[i] <= limit) c += w[i], ++kept;
  }
  if (kept < 7) return;
  c /= kept;
  Eigen::Matrix<double, 7, 7> A = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Zero();
  for (size_t i = 0; i < w.size(); ++i) {
    if (distance[i] > limit) continue;
    const Eigen::Vector3d a = w[i] - c;
    Eigen::Matrix<double, 7, 1> J;
    J << a.cross(n[i]), n[i], n[i].dot(a);
    const double r = n[i].dot(w[i] - q[i]);
    A += J * J.transpose(), b -= J * r;
  }
  A.diagonal().array() += 1e-9 * A.diagonal().maxCoeff();
  const Eigen::Matrix<double, 7, 1> x = A.ldlt().solve(b);
  if (!x.allFinite()) return;
  const Eigen::Vector3d omega = x.head<3>();
  const Eigen::Matrix3d turn = omega.norm() > 0 ? Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix()
                                                : Eigen::Matrix3d::Identity();
  const double grow = 1 + x[6];
  if (!(grow > 0.5 && grow < 2)) return;
  fit.scale *= grow;
  fit.R = turn * fit.R;
  fit.t = c + grow * (turn * (fit.t - c)) + x.segment<3>(3);
}

/// How well `fit` matches, from one Match both ways: the RMS over the pairs Round would keep, the mean distance with
/// each capped at `cap` (kScoreCap relative to the object's size), and the share of the object's samples within 5 mm
/// of the model.
struct Quality {
  double rms = 0, score = 0, within_5mm = 0;
};

Quality Measure(const ModelFit& fit, const Points& model_points, const Points& object_points, const Surface& model,
                const Surface& object, double floor, double cap) {
  const Pairs pairs = Match(fit, model_points, object_points, model, object);
  const double limit = std::max(kTrim * Median(pairs.distance), floor);
  double squared = 0, sum = 0;
  int kept = 0, within = 0;
  for (size_t i = 0; i < pairs.distance.size(); ++i) {
    const double d = pairs.distance[i];
    if (d <= limit) squared += d * d, ++kept;
    sum += std::min(d, cap);
    if (i >= model_points.size()) within += d <= 0.005;  // an object sample to the model
  }
  return {.rms = std::sqrt(squared / std::max(1, kept)),
          .score = sum / static_cast<double>(pairs.distance.size()),
          .within_5mm = static_cast<double>(within) / static_cast<double>(std::max<size_t>(1, object_points.size()))};
}

}  // namespace

ModelFit FitModel(const TriangleMesh& model_mesh, const TriangleMesh& object_mesh, const std::optional<Upright>& up) {
  const Surface model(model_mesh), object(object_mesh);
  const Points model_fine = Sample(model_mesh, kFinePoints, 11), object_fine = Sample(object_mesh, kFinePoints, 12);
  const auto first = [](const Points& points) {
    return Points(points.begin(), points.begin() + std::min<size_t>(kCoarsePoints, points.size()));
  };
  const Points model_coarse = first(model_fine), object_coarse = first(object_fine);
  const Eigen::Vector3d model_mean = Mean(model_fine), object_mean = Mean(object_fine);
  const auto [model_axes, model_radius] = Axes(model_fine, model_mean);
  const auto [object_axes, object_radius] = Axes(object_fine, object_mean);
  // The cap in proportion to the object (1 cm for a mug's 4 cm RMS radius).
  const double cap = kScoreCap * object_radius / 0.04;
  const double floor = kTrimFloor * object_radius;
  // First guesses: upright, each of kYaws turns about the vertical; or else the principal axes matched each way.
  std::vector<Eigen::Matrix3d> starts;
  if (up) {
    const Eigen::Matrix3d upright =
        Eigen::Quaterniond::FromTwoVectors(up->model.normalized(), up->world.normalized()).toRotationMatrix();
    for (int k = 0; k < kYaws; ++k) {
      starts.push_back(Eigen::AngleAxisd(2 * std::numbers::pi * k / kYaws, up->world.normalized()) * upright);
    }
  } else {
    for (const Eigen::Matrix3d& G : CubeRotations()) starts.push_back(object_axes * G * model_axes.transpose());
  }
  std::vector<std::pair<double, ModelFit>> guesses;
  for (const Eigen::Matrix3d& R : starts) {
    ModelFit fit;
    fit.scale = object_radius / model_radius;
    fit.R = R;
    fit.t = object_mean - fit.scale * (fit.R * model_mean);
    for (int round = 0; round < kCoarseRounds; ++round) Round(fit, model_coarse, object_coarse, model, object, floor);
    guesses.emplace_back(Measure(fit, model_coarse, object_coarse, model, object, floor, cap).score, fit);
  }
  std::sort(guesses.begin(), guesses.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  ModelFit best;
  double best_score = INFINITY;
  for (int g = 0; g < std::min<int>(kRefined, guesses.size()); ++g) {
    ModelFit fit = guesses[g].second;
    for (int round = 0; round < kFineRounds; ++round) PlaneRound(fit, model_fine, object_fine, model, object, floor);
    const Quality quality = Measure(fit, model_fine, object_fine, model, object, floor, cap);
    fit.rms_m = quality.rms, fit.within_5mm = quality.within_5mm;
    if (quality.score < best_score) best_score = quality.score, best = fit;
  }
  return best;
}

}  // namespace keyshape::label
