#include "reconstruct/Icp.hpp"

#include <cmath>
#include <memory>
#include <numbers>
#include <optional>

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>
#include <ceres/rotation.h>
#include <Eigen/Core>
#include <opencv2/imgproc.hpp>

#include "datasets/Error.hpp"

namespace keyshape::reconstruct {
namespace {

/// n . (R(w) x + t - m): the distance of a frame point x (world, at the current estimate) to the model's tangent
/// plane at m after the correction (w, t) applied on the left.
struct PointToPlane {
  Eigen::Vector3d x, m, n;
  template <typename T>
  bool operator()(const T* correction, T* residual) const {
    const T point[3] = {T(x.x()), T(x.y()), T(x.z())};
    T moved[3];
    ceres::AngleAxisRotatePoint(correction, point, moved);
    residual[0] = T(n.x()) * (moved[0] + correction[3] - T(m.x())) + T(n.y()) * (moved[1] + correction[4] - T(m.y())) +
                  T(n.z()) * (moved[2] + correction[5] - T(m.z()));
    return true;
  }
};

/// The frame's intensity, bicubic, at pixel (column u, row v) = (x, y) of the pinhole projection.
using FrameImage = ceres::BiCubicInterpolator<ceres::Grid2D<float, 1>>;

/// scale * (I_frame(project(T_current^-1 C^-1 m)) - I_model): a textured model point m (world) seen by the camera
/// after the correction C = (R(w), t) applied on the left must show the model's intensity.
struct Photometric {
  Eigen::Vector3d m;
  double intensity, scale;
  Eigen::Matrix3d R_camera_world;
  Eigen::Vector3d t_camera_world;
  double fx, fy, cx, cy;
  const FrameImage* image;
  template <typename T>
  bool operator()(const T* correction, T* residual) const {
    const T shifted[3] = {T(m.x()) - correction[3], T(m.y()) - correction[4], T(m.z()) - correction[5]};
    const T inverse[3] = {-correction[0], -correction[1], -correction[2]};
    T q[3];
    ceres::AngleAxisRotatePoint(inverse, shifted, q);
    T p[3];
    for (int r = 0; r < 3; ++r) {
      p[r] = T(R_camera_world(r, 0)) * q[0] + T(R_camera_world(r, 1)) * q[1] + T(R_camera_world(r, 2)) * q[2] +
             T(t_camera_world[r]);
    }
    const T u = T(fx) * p[0] / p[2] + T(cx), v = T(fy) * p[1] / p[2] + T(cy);
    T value;
    image->Evaluate(v, u, &value);
    residual[0] = (value - T(intensity)) * T(scale);
    return true;
  }
};

/// The arm's motion as a measurement: the corrected camera pose C * T_current against the pose predicted from the
/// kinematics, in the predicted camera's frame, scaled by the prediction's uncertainty. Geometry outweighs it
/// wherever it constrains the pose; the prior holds the directions it leaves free.
struct MotionPrior {
  Eigen::Matrix3d R_current, R_predicted;
  Eigen::Vector3d c_current, c_predicted;
  double sigma_m, sigma_rad, point_sigma_m;  // residuals in the units of a point-to-plane distance
  template <typename T>
  bool operator()(const T* correction, T* residual) const {
    T R_c[9];
    ceres::AngleAxisToRotationMatrix(correction, R_c);  // column-major
    Eigen::Map<const Eigen::Matrix<T, 3, 3>> Rc(R_c);
    const Eigen::Matrix<T, 3, 3> R_new = Rc * R_current.cast<T>();
    const Eigen::Matrix<T, 3, 1> c_new = Rc * c_current.cast<T>() + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(correction + 3);
    const Eigen::Matrix<T, 3, 3> delta = R_predicted.transpose().cast<T>() * R_new;
    T angle_axis[3];
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(delta.data()), angle_axis);
    const Eigen::Matrix<T, 3, 1> offset = R_predicted.transpose().cast<T>() * (c_new - c_predicted.cast<T>());
    for (int k = 0; k < 3; ++k) {
      residual[k] = angle_axis[k] * T(point_sigma_m / sigma_rad);
      residual[3 + k] = offset[k] * T(point_sigma_m / sigma_m);
    }
    return true;
  }
};

/// A frame point with its normal, camera frame.
struct FramePoint {
  Eigen::Vector3d p, n;
};

/// Points at every `stride`-th pixel with a normal from the depth 4 pixels away on each side (adjacent pixels are too
/// close: Kinect noise at 1 m is as large as their spacing), at most `max_points`.
std::vector<FramePoint> FramePoints(const cv::Mat& depth, const CameraIntrinsics& camera, int stride, int max_points) {
  constexpr int kStep = 4;
  std::vector<FramePoint> points;
  for (int v = kStep; v + kStep < depth.rows; v += stride) {
    for (int u = kStep; u + kStep < depth.cols; u += stride) {
      const float d = depth.at<float>(v, u), l = depth.at<float>(v, u - kStep), r = depth.at<float>(v, u + kStep),
                  up = depth.at<float>(v - kStep, u), down = depth.at<float>(v + kStep, u);
      if (d <= 0 || l <= 0 || r <= 0 || up <= 0 || down <= 0) continue;
      const float jump = 0.05f * d;  // a neighbour across a depth edge would tilt the normal
      if (std::abs(l - d) > jump || std::abs(r - d) > jump || std::abs(up - d) > jump || std::abs(down - d) > jump) continue;
      const Eigen::Vector3d dx = camera.Unproject({u + kStep, v}, r) - camera.Unproject({u - kStep, v}, l);
      const Eigen::Vector3d dy = camera.Unproject({u, v + kStep}, down) - camera.Unproject({u, v - kStep}, up);
      Eigen::Vector3d n = dy.cross(dx);
      if (n.norm() < 1e-12) continue;
      n.normalize();
      const Eigen::Vector3d p = camera.Unproject({u, v}, d);
      if (n.dot(p) > 0) n = -n;
      points.push_back({p, n});
    }
  }
  if (static_cast<int>(points.size()) > max_points) {
    std::vector<FramePoint> thinned;
    for (int k = 0; k < max_points; ++k) thinned.push_back(points[size_t(k) * points.size() / max_points]);
    points.swap(thinned);
  }
  return points;
}

/// Intensity 0..1 of a BGR image.
cv::Mat Intensity(const cv::Mat& bgr) {
  cv::Mat grey, out;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(out, CV_32F, 1.0 / 255);
  return out;
}

/// A model surface point (world) with texture, and its intensity.
struct TexturePoint {
  Eigen::Vector3d m;
  double intensity;
};

/// Model pixels whose intensity changes by at least min_gradient per pixel, between neighbours on the same surface
/// (no depth edge), spread evenly, at most max_points.
std::vector<TexturePoint> TexturePoints(const RaycastView& model, const CameraIntrinsics& model_camera,
                                        const Eigen::Isometry3d& T_world_model, double min_gradient, int max_points) {
  std::vector<TexturePoint> points;
  if (model.color_bgr.empty()) return points;
  const cv::Mat intensity = Intensity(model.color_bgr);
  const cv::Mat& depth = model.depth_m;
  for (int v = 1; v + 1 < depth.rows; ++v) {
    for (int u = 1; u + 1 < depth.cols; ++u) {
      const float d = depth.at<float>(v, u);
      if (d <= 0) continue;
      bool smooth = true;
      for (const auto& [du, dv] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
        const float n = depth.at<float>(v + dv, u + du);
        smooth = smooth && n > 0 && std::abs(n - d) < 0.02f * d;
      }
      if (!smooth) continue;
      const double gx = 0.5 * (intensity.at<float>(v, u + 1) - intensity.at<float>(v, u - 1));
      const double gy = 0.5 * (intensity.at<float>(v + 1, u) - intensity.at<float>(v - 1, u));
      if (gx * gx + gy * gy < min_gradient * min_gradient) continue;
      points.push_back({T_world_model * model_camera.Unproject({u, v}, d), intensity.at<float>(v, u)});
    }
  }
  if (static_cast<int>(points.size()) > max_points) {
    std::vector<TexturePoint> thinned;
    for (int k = 0; k < max_points; ++k) thinned.push_back(points[size_t(k) * points.size() / max_points]);
    points.swap(thinned);
  }
  return points;
}

/// The texture points the camera at T_world_camera sees: inside the image and not hidden behind the frame's depth.
std::vector<const TexturePoint*> VisibleTexture(const std::vector<TexturePoint>& points, const cv::Mat& depth,
                                                const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera) {
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  std::vector<const TexturePoint*> out;
  for (const TexturePoint& point : points) {
    const Eigen::Vector3d p = T_camera_world * point.m;
    if (p.z() <= 0) continue;
    const double u = camera.fx_px * p.x() / p.z() + camera.cx_px, v = camera.fy_px * p.y() / p.z() + camera.cy_px;
    if (u < 2 || v < 2 || u > camera.width - 3 || v > camera.height - 3) continue;
    const float d = depth.at<float>(static_cast<int>(std::lround(v)), static_cast<int>(std::lround(u)));
    if (d <= 0 || std::abs(d - p.z()) > 0.01 + 0.02 * p.z()) continue;
    out.push_back(&point);
  }
  return out;
}

/// The frame's intensity for one level: blurred in proportion to the level's stride, so that coarse levels see
/// far-off texture.
struct LevelImage {
  cv::Mat intensity;
  std::unique_ptr<ceres::Grid2D<float, 1>> grid;
  std::unique_ptr<FrameImage> image;
  LevelImage(const cv::Mat& frame_intensity, int stride) {
    cv::GaussianBlur(frame_intensity, intensity, cv::Size(0, 0), std::max(1.0, 0.5 * stride));
    grid = std::make_unique<ceres::Grid2D<float, 1>>(intensity.ptr<float>(), 0, intensity.rows, 0, intensity.cols);
    image = std::make_unique<FrameImage>(*grid);
  }
};

struct Correspondence {
  Eigen::Vector3d x, m, n;  // world
};

/// Projective data association; `overlap` counts the points that land on the model at all.
std::vector<Correspondence> Associate(const std::vector<FramePoint>& points, const Eigen::Isometry3d& T_world_camera,
                                      const RaycastView& model, const CameraIntrinsics& model_camera,
                                      const Eigen::Isometry3d& T_world_model, double max_distance, double min_cos,
                                      int* overlap = nullptr) {
  const Eigen::Isometry3d T_model_world = T_world_model.inverse();
  std::vector<Correspondence> out;
  if (overlap != nullptr) *overlap = 0;
  for (const FramePoint& point : points) {
    const Eigen::Vector3d x = T_world_camera * point.p, y = T_model_world * x;
    if (y.z() <= 0) continue;
    const int u = static_cast<int>(std::lround(model_camera.fx_px * y.x() / y.z() + model_camera.cx_px));
    const int v = static_cast<int>(std::lround(model_camera.fy_px * y.y() / y.z() + model_camera.cy_px));
    if (u < 0 || v < 0 || u >= model_camera.width || v >= model_camera.height) continue;
    const float d = model.depth_m.at<float>(v, u);
    if (d <= 0) continue;
    if (overlap != nullptr) ++*overlap;
    const cv::Vec3f nm = model.normals_camera.at<cv::Vec3f>(v, u);
    const Eigen::Vector3d m = T_world_model * model_camera.Unproject({u, v}, d);
    const Eigen::Vector3d n = T_world_model.linear() * Eigen::Vector3d(nm[0], nm[1], nm[2]);
    if ((x - m).norm() > max_distance || n.dot(T_world_camera.linear() * point.n) < min_cos) continue;
    out.push_back({x, m, n});
  }
  return out;
}

/// One solve of the correction for fixed correspondences and the motion prior; returns it as a rigid transform
/// applied on the left.
Eigen::Isometry3d SolveCorrection(const std::vector<Correspondence>& pairs,
                                  const std::vector<const TexturePoint*>& texture, const FrameImage* image,
                                  const CameraIntrinsics& camera, const Eigen::Isometry3d& T_current,
                                  const Eigen::Isometry3d& T_predicted, const IcpConfig& config) {
  double correction[6] = {0, 0, 0, 0, 0, 0};
  // One loss for all point residuals, owned here: a new one per residual was thousands of allocations per solve.
  ceres::HuberLoss huber(config.huber_m);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  if (config.prior_sigma_m > 0) {
    auto* prior = new MotionPrior{T_current.linear(), T_predicted.linear(), T_current.translation(),
                                  T_predicted.translation(), config.prior_sigma_m,
                                  config.prior_sigma_deg * std::numbers::pi / 180, config.point_sigma_m};
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<MotionPrior, 6, 6>(prior), nullptr, correction);
  }
  for (const auto& pair : pairs) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointToPlane, 1, 6>(new PointToPlane{pair.x, pair.m, pair.n}),
                             &huber, correction);
  }
  const Eigen::Isometry3d T_camera_world = T_current.inverse();
  for (const TexturePoint* point : texture) {
    auto* term = new Photometric{point->m, point->intensity, config.point_sigma_m / config.photometric_sigma,
                                 T_camera_world.linear(), T_camera_world.translation(), camera.fx_px, camera.fy_px,
                                 camera.cx_px, camera.cy_px, image};
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Photometric, 1, 6>(term), &huber, correction);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 4;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w(correction[0], correction[1], correction[2]);
  if (w.norm() > 0) T.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(correction[3], correction[4], correction[5]);
  return T;
}

/// Inliers (within 3 Huber scales of their plane), their RMS distance and share of the points the model covers
/// (early in a scan the model covers only part of the view), and whether the alignment passes.
void Score(const std::vector<Correspondence>& pairs, int overlap, const IcpConfig& config, Alignment& result) {
  double sum = 0;
  int inliers = 0;
  for (const auto& pair : pairs) {
    const double r = pair.n.dot(pair.x - pair.m);
    if (std::abs(r) > 3 * config.huber_m) continue;
    sum += r * r;
    ++inliers;
  }
  result.correspondences = inliers;
  result.inlier_fraction = overlap == 0 ? 0 : static_cast<double>(inliers) / overlap;
  result.rms_m = inliers > 0 ? std::sqrt(sum / inliers) : 0;
  result.ok = inliers >= 20 && result.inlier_fraction >= config.min_inlier_fraction && result.rms_m <= config.max_rms_m;
}

}  // namespace

void IcpConfig::Validate() const {
  KS_THROW_UNLESS(!strides.empty(), "ICP needs at least one level");
  for (const int s : strides) KS_THROW_UNLESS(s >= 1, s);
  KS_THROW_UNLESS(iterations_per_level >= 1, iterations_per_level);
  KS_THROW_UNLESS(max_distance_m > 0 && huber_m > 0 && max_rms_m > 0, max_distance_m, huber_m, max_rms_m);
  KS_THROW_UNLESS(max_normal_angle_deg > 0 && max_normal_angle_deg <= 90, max_normal_angle_deg);
  KS_THROW_UNLESS(min_inlier_fraction >= 0 && min_inlier_fraction < 1, min_inlier_fraction);
  KS_THROW_UNLESS(max_points >= 10, max_points);
  KS_THROW_UNLESS(photometric_sigma >= 0 && max_photometric_points >= 0 && min_gradient > 0, photometric_sigma,
                  max_photometric_points, min_gradient);
  KS_THROW_UNLESS(prior_sigma_m >= 0 && prior_sigma_deg > 0 && point_sigma_m > 0, prior_sigma_m, prior_sigma_deg,
                  point_sigma_m);
}

Alignment AlignToModel(const RgbdFrame& frame, const CameraIntrinsics& camera, const RaycastView& model,
                       const CameraIntrinsics& model_camera, const Eigen::Isometry3d& T_world_model,
                       const Eigen::Isometry3d& T_world_initial, const IcpConfig& config) {
  config.Validate();
  const cv::Mat& depth_m = frame.depth_m;
  KS_THROW_UNLESS(depth_m.type() == CV_32FC1 && depth_m.cols == camera.width && depth_m.rows == camera.height);
  const double min_cos = std::cos(config.max_normal_angle_deg * std::numbers::pi / 180);
  Alignment result;
  result.T_world_camera = T_world_initial;
  const int levels = static_cast<int>(config.strides.size());
  std::vector<FramePoint> points;
  std::vector<Correspondence> pairs;
  const bool photometric = config.photometric_sigma > 0 && !frame.color_bgr.empty();
  const std::vector<TexturePoint> texture =
      photometric ? TexturePoints(model, model_camera, T_world_model, config.min_gradient, config.max_photometric_points)
                  : std::vector<TexturePoint>{};
  const cv::Mat frame_intensity = texture.empty() ? cv::Mat() : Intensity(frame.color_bgr);
  std::vector<const TexturePoint*> visible;
  for (int level = 0; level < levels; ++level) {
    points = FramePoints(depth_m, camera, config.strides[level], config.max_points);
    std::optional<LevelImage> image;
    if (!texture.empty()) image.emplace(frame_intensity, config.strides[level]);
    // Coarse levels accept farther pairs: the estimate is still off there.
    const double max_distance = config.max_distance_m * (levels - level);
    for (int iteration = 0; iteration < config.iterations_per_level; ++iteration) {
      pairs = Associate(points, result.T_world_camera, model, model_camera, T_world_model, max_distance, min_cos);
      if (pairs.size() < 20) break;
      visible = image ? VisibleTexture(texture, depth_m, camera, result.T_world_camera) : visible;
      const Eigen::Isometry3d correction =
          SolveCorrection(pairs, visible, image ? image->image.get() : nullptr, camera, result.T_world_camera,
                          T_world_initial, config);
      result.T_world_camera = correction * result.T_world_camera;
      if (correction.translation().norm() < 1e-5 && Eigen::AngleAxisd(correction.linear()).angle() < 1e-5) break;
    }
  }
  int overlap = 0;
  pairs = Associate(points, result.T_world_camera, model, model_camera, T_world_model, config.max_distance_m, min_cos,
                    &overlap);
  Score(pairs, overlap, config, result);
  result.photometric_points = static_cast<int>(visible.size());
  return result;
}

}  // namespace keyshape::reconstruct
