#include "tools/sim/Shoe.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "datasets/Error.hpp"

// Construction: a generalised surface of revolution around a vertical axis through the collar opening's centre.
// Every ray (polar angle θ) carries a profile polyline with the same number of samples: sole bottom from the axis
// out to the sole edge, up the sole's side, the upper's outside up and over to the collar lip, the lip, the cavity
// (the upper's inside, one shell thickness below the outside) back out and down to the insole, the insole back to
// the axis. The rays form a θ × profile grid closed by two triangle fans on the axis: closed, manifold and
// consistently wound by construction; each profile is a simple curve in its half-plane, so nothing intersects.

namespace keyshape::sim {
namespace {

using Eigen::Vector2d;
using Polyline = std::vector<Vector2d>;  // (r, z) in a ray's half-plane
constexpr double kPi = std::numbers::pi;

constexpr double kUpperThickness_m = 0.004;   // shell of the upper; the lip's diameter
constexpr double kSoleInset_m = 0.002;        // sole ledge around the upper's base
constexpr double kSoleEdgeRadius_m = 0.003;   // rounding of the sole's bottom edge
constexpr double kMinInnerStretch_m = 0.0015; // cavity roof beyond the lip where the collar is thinnest
constexpr double kOpeningMargin_m = kSoleInset_m + kUpperThickness_m + kMinInnerStretch_m;
constexpr double kLipSmoothing_m = 0.004;     // smooth-min width where the opening follows the outline
constexpr double kBallPosition = 0.70;        // ball line, fraction of the length from the heel
constexpr double kToeCapFraction = 0.17;      // toe-cap rounding length / length
constexpr double kRimBlend_m = 0.04;          // distance over which the collar height gives way to the vamp line
constexpr double kRounding = 2.4;             // superellipse exponent of the upper's edge rounding
constexpr double kInnerRounding = 2.0;        // the cavity's: rounder, so the shell keeps its thickness there
constexpr double kColorBand_m = 0.001;        // upper samples this close to the sole keep the upper's colour
constexpr int kRays = 80;
constexpr int kDense = 160;                   // samples of an analytic curve before resampling
// Samples per profile part (the same on every ray, so the surface is a grid).
constexpr int kBottomSamples = 14, kEdgeSamples = 3, kWallSamples = 4, kLedgeSamples = 2, kUpperSamples = 28,
              kLipSamples = 6, kInnerSamples = 26, kInsoleSamples = 14;

struct Field {
  ParameterRange range;
  double ShoeParams::*member;
};

const std::vector<Field>& Fields() {
  static const std::vector<Field> fields = {
      {{"length_m", 0.22, 0.32, "m", "sole length, heel back to toe tip (EU sizes ~35-50)"}, &ShoeParams::length_m},
      {{"width_ratio", 0.33, 0.42, "", "ball width / length (slim to wide fit)"}, &ShoeParams::width_ratio},
      {{"heel_width_ratio", 0.62, 0.78, "", "heel width / ball width"}, &ShoeParams::heel_width_ratio},
      {{"toe_squareness", 2.0, 3.2, "", "superellipse exponent of the toe outline: 2 round, 3.2 square"},
       &ShoeParams::toe_squareness},
      {{"sole_thickness_m", 0.010, 0.030, "m", "sole thickness at the ball, ground to insole"},
       &ShoeParams::sole_thickness_m},
      {{"heel_drop_m", 0.005, 0.050, "m", "heel height: extra sole thickness at the heel over the ball"},
       &ShoeParams::heel_drop_m},
      {{"toe_spring_m", 0.005, 0.030, "m", "lift of the toe tip's sole bottom above the ground"},
       &ShoeParams::toe_spring_m},
      {{"toe_box_height_m", 0.030, 0.055, "m", "upper above the insole where the toe cap starts to round"},
       &ShoeParams::toe_box_height_m},
      {{"vamp_rise_m", 0.010, 0.040, "m", "rise of the vamp from the toe box to the tongue"}, &ShoeParams::vamp_rise_m},
      {{"collar_height_m", 0.045, 0.110, "m",
        "collar top at the back above the heel's insole (low-cut to high-top; 6-19 cm above the ground)"},
       &ShoeParams::collar_height_m},
      {{"collar_dip_m", 0.0, 0.020, "m", "how much lower the collar is at the ankle (sides)"}, &ShoeParams::collar_dip_m},
      {{"opening_length_ratio", 0.34, 0.46, "", "collar opening length, heel inside to tongue, / length"},
       &ShoeParams::opening_length_ratio},
      {{"opening_width_ratio", 0.85, 1.0, "", "collar opening width / inner width available at the opening"},
       &ShoeParams::opening_width_ratio},
  };
  return fields;
}

double Smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

/// Polynomial smooth minimum; never above std::min(a, b).
double SmoothMin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k / 4;
}

double Cross(const Vector2d& a, const Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double SignedPow(double value, double exponent) { return std::copysign(std::pow(std::abs(value), exponent), value); }

/// Andrew's monotone chain; counter-clockwise, no collinear points.
std::vector<Vector2d> ConvexHull(std::vector<Vector2d> points) {
  std::sort(points.begin(), points.end(), [](const Vector2d& a, const Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Vector2d> hull(2 * points.size());
  size_t k = 0;
  auto push = [&](const Vector2d& p, size_t floor) {
    while (k >= floor && Cross(hull[k - 1] - hull[k - 2], p - hull[k - 2]) <= 0) --k;
    hull[k++] = p;
  };
  for (const Vector2d& p : points) push(p, 2);
  const size_t lower = k + 1;
  for (size_t i = points.size() - 1; i-- > 0;) push(points[i], lower);
  hull.resize(k - 1);
  return hull;
}

/// Sole footprint: convex hull of a superellipse toe cap, the forefoot's rear half-ellipse and the heel's.
std::vector<Vector2d> FootprintOutline(const ShoeParams& p) {
  const double half_length = p.length_m / 2, half_width = p.width_ratio * p.length_m / 2;
  const double heel_half_width = p.heel_width_ratio * half_width;
  const double ball_x = -half_length + kBallPosition * p.length_m;
  std::vector<Vector2d> points;
  constexpr int kArc = 96;
  for (int i = 0; i <= kArc; ++i) {
    const double angle = kPi * i / kArc - kPi / 2;
    const double c = std::cos(angle), s = std::sin(angle);
    const double e = 2 / p.toe_squareness;
    points.emplace_back(ball_x + (half_length - ball_x) * std::pow(c, e), half_width * SignedPow(s, e));
    points.emplace_back(ball_x - 0.3 * p.length_m * c, half_width * s);
    points.emplace_back(-half_length + 1.2 * heel_half_width * (1 - c), heel_half_width * s);
  }
  return ConvexHull(points);
}

/// Quantities derived once per shoe; the opening's axis stands at (axis_x_m, 0).
struct Shape {
  ShoeParams params;
  std::vector<Vector2d> outline;
  double axis_x_m = 0;
  double lip_a_m = 0, lip_b_m = 0;  // semi-axes of the lip's centre line
  double ball_x_m = 0, tongue_x_m = 0, toe_box_x_m = 0, toe_cap_m = 0;
};

/// Distance from the axis to the (convex) outline along direction θ.
double OutlineRadius(const Shape& shape, double theta) {
  const Vector2d origin(shape.axis_x_m, 0), direction(std::cos(theta), std::sin(theta));
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < shape.outline.size(); ++i) {
    const Vector2d& p = shape.outline[i];
    const Vector2d edge = shape.outline[(i + 1) % shape.outline.size()] - p;
    const double denominator = Cross(direction, edge);
    if (std::abs(denominator) < 1e-15) continue;
    const double t = Cross(p - origin, edge) / denominator, s = Cross(p - origin, direction) / denominator;
    if (t > 0 && s >= -1e-12 && s <= 1 + 1e-12) best = std::min(best, t);
  }
  return best;
}

/// 1 / sin of the angle at which the ray θ crosses the outline (from the outline's polar slope), at most 4: offsets
/// from the outline along the ray are scaled by it to keep their width across the side.
double Obliquity(const Shape& shape, double theta, double radius_m) {
  constexpr double kStep = 0.02;  // smooths over the polygon's corners
  const double slope = (OutlineRadius(shape, theta + kStep) - OutlineRadius(shape, theta - kStep)) / (2 * kStep);
  return std::min(std::hypot(1.0, slope / radius_m), 4.0);
}

Shape MakeShape(const ShoeParams& p) {
  Shape shape{p, FootprintOutline(p)};
  const double lip_radius = kUpperThickness_m / 2;
  shape.lip_a_m = p.opening_length_ratio * p.length_m / 2 + lip_radius;
  shape.axis_x_m = -p.length_m / 2 + kOpeningMargin_m + shape.lip_a_m;
  const double side_m = OutlineRadius(shape, kPi / 2);
  const double room_m = side_m - Obliquity(shape, kPi / 2, side_m) * kOpeningMargin_m - lip_radius;
  shape.lip_b_m = p.opening_width_ratio * room_m + lip_radius;
  shape.ball_x_m = -p.length_m / 2 + kBallPosition * p.length_m;
  shape.tongue_x_m = shape.axis_x_m + shape.lip_a_m;
  shape.toe_cap_m = kToeCapFraction * p.length_m;
  shape.toe_box_x_m = p.length_m / 2 - kSoleInset_m - shape.toe_cap_m;
  return shape;
}

/// Sole top above the ground before toe spring: thicker at the heel by heel_drop_m, blended under the arch.
double SoleTop_m(const Shape& shape, double x) {
  const ShoeParams& p = shape.params;
  const double u = (x + p.length_m / 2) / p.length_m;
  return p.sole_thickness_m + p.heel_drop_m * (1 - Smoothstep((u - 0.22) / 0.40));
}

/// Toe spring: the whole shoe ahead of the ball bends up, quadratically to toe_spring_m at the tip.
double ToeSpring_m(const Shape& shape, double x) {
  const double t = std::clamp((x - shape.ball_x_m) / (shape.params.length_m / 2 - shape.ball_x_m), 0.0, 1.0);
  return shape.params.toe_spring_m * t * t;
}

/// Vamp line: upper height above the insole, falling from the tongue through the toe box (a ramp with a rounded
/// start), held at half the toe box height at the least.
double VampHeight_m(const Shape& shape, double x) {
  const ShoeParams& p = shape.params;
  constexpr double kRoundedStart = 0.3;  // fraction of tongue-to-toe-box over which the slope builds up
  const double t = std::max((x - shape.tongue_x_m) / (shape.toe_box_x_m - shape.tongue_x_m), 0.0);
  const double ramp = t < kRoundedStart ? t * t / (2 * kRoundedStart) : t - kRoundedStart / 2;
  const double height = p.toe_box_height_m + p.vamp_rise_m * (1 - ramp / (1 - kRoundedStart / 2));
  return std::max(height, p.toe_box_height_m / 2);
}

/// One ray of the grid: direction θ around the axis and the radii where the profile changes part.
struct Ray {
  double cos_theta = 1, sin_theta = 0;
  double outline_m = 0;     // sole edge
  double rim_m = 0;         // lip centre line
  double base_m = 0;        // where the upper's outside meets the sole top
  double round_m = 0;       // length of the upper's edge rounding (the toe cap at the front)
  double rim_height_m = 0;  // collar height above the insole at the lip
  double side_m = 0;        // the shell's thickness measured along the ray (the ray crosses the side obliquely)
};

Ray MakeRay(const Shape& shape, double theta) {
  const ShoeParams& p = shape.params;
  Ray ray;
  ray.cos_theta = std::cos(theta);
  ray.sin_theta = std::sin(theta);
  ray.outline_m = OutlineRadius(shape, theta);
  const double obliquity = Obliquity(shape, theta, ray.outline_m);
  ray.side_m = obliquity * kUpperThickness_m;
  const double ellipse_m = 1 / std::hypot(ray.cos_theta / shape.lip_a_m, ray.sin_theta / shape.lip_b_m);
  ray.rim_m = SmoothMin(ellipse_m, ray.outline_m - obliquity * kOpeningMargin_m, kLipSmoothing_m);
  ray.base_m = ray.outline_m - obliquity * kSoleInset_m;
  ray.round_m = std::min(ray.base_m - ray.rim_m, shape.toe_cap_m);
  const double front = (1 + ray.cos_theta) / 2;
  const double tongue_m = p.toe_box_height_m + p.vamp_rise_m;
  ray.rim_height_m = (1 - front) * p.collar_height_m + front * tongue_m -
                     p.collar_dip_m * ray.sin_theta * ray.sin_theta;
  KS_THROW_UNLESS(ray.base_m - ray.rim_m >= ray.side_m + kMinInnerStretch_m - 1e-9, theta, ray.rim_m);
  return ray;
}

double RayX(const Shape& shape, const Ray& ray, double r) { return shape.axis_x_m + r * ray.cos_theta; }
double Ground_m(const Shape& shape, const Ray& ray, double r) { return ToeSpring_m(shape, RayX(shape, ray, r)); }
double Insole_m(const Shape& shape, const Ray& ray, double r) {
  const double x = RayX(shape, ray, r);
  return SoleTop_m(shape, x) + ToeSpring_m(shape, x);
}

/// Upper height above the insole before the edge rounding: the collar's near the lip, the vamp line further out.
double UpperHeight_m(const Shape& shape, const Ray& ray, double r) {
  const double collar = 1 - Smoothstep((r - ray.rim_m) / kRimBlend_m);
  return collar * ray.rim_height_m + (1 - collar) * VampHeight_m(shape, RayX(shape, ray, r));
}

/// The upper's surface `depth_m` below its outside (`side_m` inside it along the ray), from the lip out to the sole
/// top, rounded over its last part by a superellipse quadrant. Depths 0: the outside; the shell's: the cavity.
Polyline UpperCurve(const Shape& shape, const Ray& ray, double depth_m, double side_m) {
  const double start = ray.base_m - ray.round_m, round = ray.round_m - side_m;
  const double exponent = depth_m > 0 ? kInnerRounding : kRounding;
  Polyline curve;
  for (int i = 0; i < kDense && start > ray.rim_m; ++i) {
    const double r = ray.rim_m + (start - ray.rim_m) * i / kDense;
    curve.emplace_back(r, Insole_m(shape, ray, r) + UpperHeight_m(shape, ray, r) - depth_m);
  }
  for (int i = 0; i <= kDense; ++i) {
    const double phi = kPi / 2 * (1 - static_cast<double>(i) / kDense);
    const double r = start + round * std::pow(std::max(std::cos(phi), 0.0), 2 / exponent);
    const double h = (UpperHeight_m(shape, ray, r) - depth_m) * std::pow(std::sin(phi), 2 / exponent);
    curve.emplace_back(r, Insole_m(shape, ray, r) + h);
  }
  return curve;
}

/// Arc length along `curve` at each of its points.
std::vector<double> ArcLengths(const Polyline& curve) {
  std::vector<double> length(curve.size(), 0.0);
  for (size_t i = 1; i < curve.size(); ++i) length[i] = length[i - 1] + (curve[i] - curve[i - 1]).norm();
  return length;
}

/// The point at arc length `target` along `curve`.
Vector2d PointAt(const Polyline& curve, const std::vector<double>& length, double target) {
  const size_t k = std::clamp<size_t>(std::lower_bound(length.begin(), length.end(), target) - length.begin(), 1,
                                      curve.size() - 1);
  const double span = length[k] - length[k - 1];
  const double f = span > 0 ? std::clamp((target - length[k - 1]) / span, 0.0, 1.0) : 1.0;
  return curve[k - 1] + f * (curve[k] - curve[k - 1]);
}

/// `count` points evenly spaced by arc length along `curve` from `from_m` to its end, both ends included.
Polyline Resample(const Polyline& curve, int count, double from_m = 0) {
  const std::vector<double> length = ArcLengths(curve);
  Polyline samples;
  for (int j = 0; j < count; ++j) {
    samples.push_back(PointAt(curve, length, from_m + (length.back() - from_m) * j / (count - 1)));
  }
  return samples;
}

/// A function z(r) sampled densely over [r0, r1].
template <typename Height>
Polyline Graph(double r0, double r1, Height height) {
  Polyline curve;
  for (int i = 0; i <= kDense; ++i) {
    const double r = r0 + (r1 - r0) * i / kDense;
    curve.emplace_back(r, height(r));
  }
  return curve;
}

/// Circular arc around `centre` from angle a0 to a1, then sheared up by `lift(r)`.
template <typename Lift>
Polyline Arc(const Vector2d& centre, double radius, double a0, double a1, Lift lift) {
  Polyline curve;
  for (int i = 0; i <= kDense; ++i) {
    const double a = a0 + (a1 - a0) * i / kDense;
    const Vector2d p = centre + radius * Vector2d(std::cos(a), std::sin(a));
    curve.emplace_back(p.x(), p.y() + lift(p.x()));
  }
  return curve;
}

struct ProfilePoint {
  Vector2d rz;
  bool sole = false;
};

/// Profile along one ray, from the sole's bottom on the axis to the insole on the axis.
std::vector<ProfilePoint> RayProfile(const Shape& shape, const Ray& ray) {
  const double e = kSoleEdgeRadius_m, t = kUpperThickness_m, edge = ray.outline_m;
  auto ground = [&](double r) { return Ground_m(shape, ray, r); };
  auto insole = [&](double r) { return Insole_m(shape, ray, r); };
  std::vector<ProfilePoint> profile;
  auto append = [&](const Polyline& samples, bool sole) {
    for (size_t i = profile.empty() ? 0 : 1; i < samples.size(); ++i) profile.push_back({samples[i], sole});
  };
  append(Resample(Graph(0, edge - e, ground), kBottomSamples + 1), true);
  append(Resample(Arc(Vector2d(edge - e, e), e, -kPi / 2, 0, ground), kEdgeSamples + 1), true);
  append(Resample({{edge, ground(edge) + e}, {edge, insole(edge)}}, kWallSamples + 1), true);
  append(Resample(Graph(edge, ray.base_m, insole), kLedgeSamples + 1), true);
  Polyline outside = UpperCurve(shape, ray, 0, 0);
  std::reverse(outside.begin(), outside.end());
  append({outside.front(), PointAt(outside, ArcLengths(outside), kColorBand_m)}, false);
  append(Resample(outside, kUpperSamples + 1, kColorBand_m), false);
  const Vector2d lip_top = outside.back();
  append(Resample(Arc(lip_top - Vector2d(0, t / 2), t / 2, kPi / 2, 3 * kPi / 2, [](double) { return 0.0; }),
                  kLipSamples + 1),
         false);
  append(Resample(UpperCurve(shape, ray, t, ray.side_m), kInnerSamples + 1), false);
  append(Resample(Graph(ray.base_m - ray.side_m, 0, insole), kInsoleSamples + 1), false);
  return profile;
}

/// Ray angles over [0, 2π), symmetric in y, spaced evenly by arc length along the outline plus the lip.
std::vector<double> RayAngles(const Shape& shape) {
  constexpr int kSteps = 720;
  std::vector<double> length(kSteps + 1, 0.0);
  Vector2d last_outline, last_rim;
  for (int i = 0; i <= kSteps; ++i) {
    const Ray ray = MakeRay(shape, kPi * i / kSteps);
    const Vector2d direction(ray.cos_theta, ray.sin_theta);
    const Vector2d outline = ray.outline_m * direction, rim = ray.rim_m * direction;
    if (i > 0) length[i] = length[i - 1] + (outline - last_outline).norm() + (rim - last_rim).norm();
    last_outline = outline;
    last_rim = rim;
  }
  const int half = kRays / 2;
  std::vector<double> angles(kRays, 0.0);
  for (int j = 1; j < half; ++j) {
    const double target = length.back() * j / half;
    const size_t k = std::lower_bound(length.begin(), length.end(), target) - length.begin();
    const double f = (target - length[k - 1]) / (length[k] - length[k - 1]);
    angles[j] = kPi * (static_cast<double>(k - 1) + f) / kSteps;
    angles[kRays - j] = 2 * kPi - angles[j];
  }
  angles[half] = kPi;
  return angles;
}

/// Stitches the rays' profiles into a grid closed by a fan at each end on the axis; outward-facing.
TriangleMesh StitchProfiles(const Shape& shape, const std::vector<double>& angles) {
  TriangleMesh mesh;
  const int rays = static_cast<int>(angles.size());
  auto add_vertex = [&](double x, double y, double z, bool sole) {
    mesh.vertices.emplace_back(Eigen::Vector3d(x, y, z).cast<float>());
    mesh.vertex_colors.push_back(sole ? shape.params.sole_color : shape.params.upper_color);
  };
  int rows = 0;
  std::vector<ProfilePoint> profile;
  for (int i = 0; i < rays; ++i) {
    const Ray ray = MakeRay(shape, angles[i]);
    profile = RayProfile(shape, ray);
    if (i == 0) add_vertex(shape.axis_x_m, 0, profile.front().rz.y(), true);
    rows = static_cast<int>(profile.size()) - 2;
    for (int j = 1; j <= rows; ++j) {
      const Vector2d& rz = profile[j].rz;
      add_vertex(RayX(shape, ray, rz.x()), rz.x() * ray.sin_theta, rz.y(), profile[j].sole);
    }
  }
  const int top = static_cast<int>(mesh.vertices.size());
  add_vertex(shape.axis_x_m, 0, profile.back().rz.y(), false);
  auto v = [&](int i, int j) { return 1 + (i % rays) * rows + j; };
  for (int i = 0; i < rays; ++i) {
    mesh.triangles.emplace_back(0, v(i + 1, 0), v(i, 0));
    for (int j = 0; j + 1 < rows; ++j) {
      mesh.triangles.emplace_back(v(i, j), v(i + 1, j), v(i + 1, j + 1));
      mesh.triangles.emplace_back(v(i, j), v(i + 1, j + 1), v(i, j + 1));
    }
    mesh.triangles.emplace_back(v(i, rows - 1), v(i + 1, rows - 1), top);
  }
  return mesh;
}

// kPAM shoe keypoints. heel_bottom, toe_bottom and sole_center give the sole line and the ground contact (placing a
// shoe on a surface), heel_top gives "up" out of the heel, tongue and toe_top the opening's front and the toe's top
// (grasping by the collar, aligning the toe).
std::vector<Keypoint> ShoeKeypoints(const Shape& shape) {
  const ShoeParams& p = shape.params;
  const Ray front = MakeRay(shape, 0), back = MakeRay(shape, kPi);
  const double toe_box_r = front.base_m - front.round_m;
  auto upper_top = [&](const Ray& ray, double r) {
    return Eigen::Vector3d(RayX(shape, ray, r), 0, Insole_m(shape, ray, r) + UpperHeight_m(shape, ray, r));
  };
  return {
      {"toe_top", upper_top(front, toe_box_r)},
      {"toe_bottom", Eigen::Vector3d(p.length_m / 2, 0, p.toe_spring_m)},
      {"heel_bottom", Eigen::Vector3d(-p.length_m / 2, 0, 0)},
      {"heel_top", upper_top(back, back.rim_m)},
      {"tongue", upper_top(front, front.rim_m)},
      {"sole_center", Eigen::Vector3d(0, 0, 0)},
  };
}

std::array<uint8_t, 3> HsvToRgb(double hue, double saturation, double value) {
  auto channel = [&](double n) {
    const double k = std::fmod(n + hue * 6, 6.0);
    const double v = value - value * saturation * std::clamp(std::min(k, 4 - k), 0.0, 1.0);
    return static_cast<uint8_t>(std::clamp(std::lround(v * 255), 0l, 255l));
  };
  return {channel(5), channel(3), channel(1)};
}

/// Soles are white (1/2), black (1/3) or gum (1/6); each channel jittered by up to 10 levels.
std::array<uint8_t, 3> SampleSoleColor(Rng& rng) {
  static constexpr std::array<std::array<int, 3>, 3> kPalette = {{{242, 240, 232}, {35, 33, 32}, {196, 140, 82}}};
  const int pick = rng.Int(0, 5);
  const auto& base = kPalette[pick < 3 ? 0 : pick < 5 ? 1 : 2];
  std::array<uint8_t, 3> color{};
  for (size_t c = 0; c < 3; ++c) color[c] = static_cast<uint8_t>(std::clamp(base[c] + rng.Int(-10, 10), 0, 255));
  return color;
}

}  // namespace

void ShoeParams::Validate() const {
  for (const Field& field : Fields()) {
    const double value = this->*field.member;
    if (!(value >= field.range.min && value <= field.range.max)) {
      throw std::invalid_argument("shoe parameter " + field.range.name + " must be in [" +
                                  std::to_string(field.range.min) + ", " + std::to_string(field.range.max) +
                                  "], but got " + std::to_string(value));
    }
  }
}

std::vector<ParameterRange> ShoeParameterRanges() {
  std::vector<ParameterRange> ranges;
  for (const Field& field : Fields()) ranges.push_back(field.range);
  ranges.push_back({"upper_color", 0, 255, "", "RGB bytes; any hue, saturation 0-0.9, value 0.15-0.95"});
  ranges.push_back({"sole_color", 0, 255, "", "RGB bytes; white, black or gum, jittered by 10 levels"});
  return ranges;
}

ShoeParams SampleShoeParams(Rng& rng) {
  ShoeParams params;
  for (const Field& field : Fields()) params.*field.member = rng.Uniform(field.range.min, field.range.max);
  const double hue = rng.Uniform(), saturation = rng.Uniform(0.0, 0.9), value = rng.Uniform(0.15, 0.95);
  params.upper_color = HsvToRgb(hue, saturation, value);
  params.sole_color = SampleSoleColor(rng);
  return params;
}

ObjectModel BuildShoe(const ShoeParams& params) {
  params.Validate();
  const Shape shape = MakeShape(params);
  ObjectModel model;
  model.category = "shoe";
  model.mesh = StitchProfiles(shape, RayAngles(shape));
  model.keypoints = ShoeKeypoints(shape);
  model.parameters = ShoeParamsJson(params);
  return model;
}

nlohmann::json ShoeParamsJson(const ShoeParams& params) {
  nlohmann::json json;
  for (const Field& field : Fields()) json[field.range.name] = params.*field.member;
  json["upper_color"] = params.upper_color;
  json["sole_color"] = params.sole_color;
  return json;
}

}  // namespace keyshape::sim
