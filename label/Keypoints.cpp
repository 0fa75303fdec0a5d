#include "label/Keypoints.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "datasets/Error.hpp"
#include "datasets/KeypointFile.hpp"

namespace keyshape::label {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kAreaPerSample_m2 = 2e-6;  // ~1.4 mm spacing: several samples per 3 mm marching-cubes triangle
constexpr size_t kMaxSamples = 300000;

/// Table frame: z along the table normal, origin on the table; x, y arbitrary in the table plane.
struct TableFrame {
  Eigen::Matrix3d R_world_table;
  Eigen::Vector3d origin_world;
  Eigen::Vector3d ToWorld(const Eigen::Vector3d& point_table) const { return origin_world + R_world_table * point_table; }
};

TableFrame MakeTableFrame(const Plane& table) {
  const double norm = table.normal.norm();
  KS_THROW_UNLESS(std::isfinite(norm) && norm > 0 && std::isfinite(table.offset), table.normal.transpose(), table.offset);
  const Eigen::Vector3d z = table.normal / norm;
  const Eigen::Vector3d helper = std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = (helper - helper.dot(z) * z).normalized();
  TableFrame frame;
  frame.R_world_table.col(0) = x;
  frame.R_world_table.col(1) = z.cross(x);
  frame.R_world_table.col(2) = z;
  frame.origin_world = -table.offset / norm * z;
  return frame;
}

/// Points spread evenly over the surface by area (quasi-random, deterministic), table frame: the heuristics see the
/// surface, not how it happens to be triangulated.
std::vector<Eigen::Vector3d> SurfaceSamples(const TriangleMesh& mesh, const TableFrame& frame) {
  std::vector<Eigen::Vector3d> corners(mesh.vertices.size());
  for (size_t i = 0; i < corners.size(); ++i) {
    corners[i] = frame.R_world_table.transpose() * (mesh.vertices[i].cast<double>() - frame.origin_world);
  }
  double total_m2 = 0;
  for (const auto& t : mesh.triangles) total_m2 += 0.5 * (corners[t[1]] - corners[t[0]]).cross(corners[t[2]] - corners[t[0]]).norm();
  const double per_sample = std::max(kAreaPerSample_m2, total_m2 / kMaxSamples);
  std::vector<Eigen::Vector3d> samples;
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Eigen::Vector3d &a = corners[mesh.triangles[i][0]], &b = corners[mesh.triangles[i][1]],
                          &c = corners[mesh.triangles[i][2]];
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (!(area > 0)) continue;
    const int count = std::max(1, static_cast<int>(std::lround(area / per_sample)));
    for (int j = 0; j < count; ++j) {
      // R2 low-discrepancy sequence folded into the triangle.
      const double k = static_cast<double>(j + 7 * (i % 97));
      double u = std::fmod(0.5 + k * 0.7548776662466927, 1.0), v = std::fmod(0.5 + k * 0.5698402909980532, 1.0);
      if (u + v > 1) u = 1 - u, v = 1 - v;
      samples.push_back(a + u * (b - a) + v * (c - a));
    }
  }
  return samples;
}

/// The q-quantile (0..1) of `values` (copied, partially sorted).
double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * static_cast<double>(values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

double Median(std::vector<double> values) { return Quantile(std::move(values), 0.5); }

std::string Mm(double metres) {
  std::ostringstream out;
  out.precision(1);
  out << std::fixed << metres * 1000 << " mm";
  return out.str();
}

KeypointEstimate Unsure(const std::string& problem) { return {{}, problem}; }

// ---- mug ----

struct Circle {
  Eigen::Vector2d centre{0, 0};
  double radius = 0;
  double residual = 0;  ///< median absolute radial residual of the inliers
  size_t inliers = 0;
};

/// Algebraic (Kasa) circle fit.
Circle FitCircle(const std::vector<Eigen::Vector2d>& points) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d row(p.x(), p.y(), 1);
    A += row * row.transpose();
    b += row * p.squaredNorm();
  }
  const Eigen::Vector3d x = A.ldlt().solve(b);
  Circle circle;
  circle.centre = 0.5 * x.head<2>();
  circle.radius = std::sqrt(std::max(0.0, x.z() + circle.centre.squaredNorm()));
  return circle;
}

/// Circle fit that drops points far outside (the handle) or inside: refits on the points within a band of the
/// median residual.
Circle TrimmedCircle(std::vector<Eigen::Vector2d> points) {
  Circle circle;
  for (int round = 0; round < 4 && points.size() >= 6; ++round) {
    circle = FitCircle(points);
    std::vector<double> residuals;
    for (const auto& p : points) residuals.push_back(std::abs((p - circle.centre).norm() - circle.radius));
    const double limit = std::max(0.002, 3 * Median(residuals));
    std::vector<Eigen::Vector2d> kept;
    for (size_t i = 0; i < points.size(); ++i) if (residuals[i] <= limit) kept.push_back(points[i]);
    circle.residual = Median(residuals);
    circle.inliers = kept.size();
    points = std::move(kept);
  }
  return circle;
}

constexpr int kAzimuthBins = 36;
constexpr double kSlice_m = 0.004;

int AzimuthBin(const Eigen::Vector2d& offset, int bins) {
  const double a = std::atan2(offset.y(), offset.x()) + kPi;
  return std::min(bins - 1, static_cast<int>(a / (2 * kPi) * bins));
}

/// Per height slice, per azimuth bin around `centre`: the outermost sample (xy), or NaN when the bin is empty.
std::vector<std::vector<Eigen::Vector2d>> Outermost(const std::vector<Eigen::Vector3d>& samples,
                                                    const Eigen::Vector2d& centre, int slices) {
  const Eigen::Vector2d none(std::nan(""), std::nan(""));
  std::vector<std::vector<Eigen::Vector2d>> outer(slices, std::vector<Eigen::Vector2d>(kAzimuthBins, none));
  for (const auto& p : samples) {
    const int s = static_cast<int>(p.z() / kSlice_m);
    if (s < 0 || s >= slices) continue;
    const Eigen::Vector2d offset = p.head<2>() - centre;
    Eigen::Vector2d& best = outer[s][AzimuthBin(offset, kAzimuthBins)];
    if (std::isnan(best.x()) || offset.norm() > (best - centre).norm()) best = p.head<2>();
  }
  return outer;
}

struct Body {
  Eigen::Vector2d centre;
  std::vector<double> radius_m;  ///< outer radius per kSlice_m slice (NaN where unknown)
  double typical_radius_m = 0, residual_m = 0;
  double top_m = 0;
};

/// The body's vertical axis and radial profile from trimmed circle fits of the outermost points per slice.
Body FitBody(const std::vector<Eigen::Vector3d>& samples, double height_m) {
  const int slices = static_cast<int>(height_m / kSlice_m) + 1;
  Body body;
  body.centre = Eigen::Vector2d::Zero();
  std::vector<double> us, vs;
  for (const auto& p : samples) us.push_back(p.x()), vs.push_back(p.y());
  body.centre = {Median(us), Median(vs)};
  std::vector<double> residuals, radii;
  for (int iteration = 0; iteration < 3; ++iteration) {
    const auto outer = Outermost(samples, body.centre, slices);
    std::vector<double> cx, cy;
    residuals.clear(), radii.clear();
    for (int s = static_cast<int>(0.15 * slices); s < static_cast<int>(0.9 * slices); ++s) {
      std::vector<Eigen::Vector2d> points;
      for (const auto& p : outer[s]) if (!std::isnan(p.x())) points.push_back(p);
      if (points.size() < kAzimuthBins / 2) continue;
      const Circle circle = TrimmedCircle(points);
      cx.push_back(circle.centre.x()), cy.push_back(circle.centre.y());
      residuals.push_back(circle.residual + (circle.inliers < points.size() / 2 ? 1.0 : 0.0));
      radii.push_back(circle.radius);
    }
    if (cx.empty()) return body;
    body.centre = {Median(cx), Median(cy)};
  }
  body.typical_radius_m = Median(radii);
  body.residual_m = Median(residuals);
  const auto outer = Outermost(samples, body.centre, slices);
  for (int s = 0; s < slices; ++s) {
    std::vector<double> r;
    for (const auto& p : outer[s]) if (!std::isnan(p.x())) r.push_back((p - body.centre).norm());
    body.radius_m.push_back(r.size() >= kAzimuthBins / 2 ? Median(r) : std::nan(""));
  }
  return body;
}

double BodyRadius(const Body& body, double z_m) {
  const int n = static_cast<int>(body.radius_m.size());
  const int s = std::clamp(static_cast<int>(z_m / kSlice_m), 0, n - 1);
  double best = std::nan("");  // the larger neighbour: a slice cut through the base fillet or the rim reads small
  for (int k = std::max(0, s - 1); k <= std::min(n - 1, s + 1); ++k) {
    if (!std::isnan(body.radius_m[k]) && !(body.radius_m[k] <= best)) best = body.radius_m[k];
  }
  return std::isnan(best) ? body.typical_radius_m : best;
}

/// Rim height: per azimuth bin, the highest sample near the body's top radius; the median over bins.
double RimHeight(const std::vector<Eigen::Vector3d>& samples, const Body& body, double height_m) {
  const double r_top = BodyRadius(body, height_m - kSlice_m);
  std::vector<double> top(kAzimuthBins, -1);
  for (const auto& p : samples) {
    const Eigen::Vector2d offset = p.head<2>() - body.centre;
    const double r = offset.norm();
    if (r < r_top - 0.015 || r > r_top + 0.004) continue;
    double& best = top[AzimuthBin(offset, kAzimuthBins)];
    best = std::max(best, p.z());
  }
  std::erase_if(top, [](double h) { return h < 0; });
  return top.empty() ? height_m : Median(top);
}

/// Samples standing out of the body by more than `margin_m`, in the largest azimuthally contiguous cluster.
std::vector<Eigen::Vector3d> HandleSamples(const std::vector<Eigen::Vector3d>& samples, const Body& body,
                                           double margin_m, double top_m) {
  constexpr int kBins = 72;
  std::vector<std::vector<Eigen::Vector3d>> bins(kBins);
  for (const auto& p : samples) {
    if (p.z() < 0.003 || p.z() > top_m) continue;
    const Eigen::Vector2d offset = p.head<2>() - body.centre;
    if (offset.norm() > BodyRadius(body, p.z()) + margin_m) bins[AzimuthBin(offset, kBins)].push_back(p);
  }
  auto filled = [&](int b) { return bins[(b + kBins) % kBins].size() >= 3; };
  int start = 0;
  while (start < kBins && filled(start)) ++start;  // a run start that is not mid-cluster
  if (start == kBins) return {};                   // everything stands out: no distinct handle
  std::vector<Eigen::Vector3d> best, run;
  for (int k = 1; k <= kBins; ++k) {
    const int b = (start + k) % kBins;
    if (filled(b)) {
      run.insert(run.end(), bins[b].begin(), bins[b].end());
    } else {
      if (run.size() > best.size()) best.swap(run);
      run.clear();
    }
  }
  return best;
}

std::optional<Eigen::Vector3d> HandleCentreTable(const std::vector<Eigen::Vector3d>& handle,
                                                 const std::vector<Eigen::Vector3d>& samples, const Body& body,
                                                 double top_m) {
  Eigen::Vector2d mean_direction = Eigen::Vector2d::Zero();
  for (const auto& p : handle) mean_direction += (p.head<2>() - body.centre).normalized();
  const Eigen::Vector2d dir = mean_direction.normalized(), lateral(-dir.y(), dir.x());
  // The handle's height extent, from everything in its azimuth window that leaves the wall (attachments included).
  double half_width = 0;
  for (const auto& p : handle) half_width = std::max(half_width, std::abs((p.head<2>() - body.centre).dot(lateral)));
  std::vector<double> z;
  for (const auto& p : samples) {
    const Eigen::Vector2d offset = p.head<2>() - body.centre;
    if (p.z() < 0.003 || p.z() > top_m || offset.dot(dir) <= 0 || std::abs(offset.dot(lateral)) > half_width) continue;
    if (offset.norm() > BodyRadius(body, p.z()) + 0.0025) z.push_back(p.z());
  }
  const double z_mid = 0.5 * (Quantile(z, 0.01) + Quantile(z, 0.99));
  // At mid height the tube is vertical: its cross-section is centred between its radial and lateral extremes.
  std::vector<double> along, across;
  for (const auto& p : handle) {
    if (std::abs(p.z() - z_mid) > 0.004) continue;
    along.push_back((p.head<2>() - body.centre).dot(dir));
    across.push_back((p.head<2>() - body.centre).dot(lateral));
  }
  if (along.size() < 5) return std::nullopt;
  const double outer = Quantile(along, 0.97);
  std::erase_if(along, [&](double a) { return a < outer - 0.025; });  // keep the outer branch only
  const double a = 0.5 * (Quantile(along, 0.03) + outer), c = 0.5 * (Quantile(across, 0.03) + Quantile(across, 0.97));
  const Eigen::Vector2d xy = body.centre + a * dir + c * lateral;
  return Eigen::Vector3d(xy.x(), xy.y(), z_mid);
}

// ---- shoe ----

struct Footprint {
  Eigen::Vector2d centre, along, across;  ///< `along` from heel to toe once oriented
  double back_m = 0, front_m = 0, left_m = 0, right_m = 0, mid_across_m = 0;
};

Footprint FitFootprint(const std::vector<Eigen::Vector3d>& samples) {
  Footprint f;
  f.centre = Eigen::Vector2d::Zero();
  for (const auto& p : samples) f.centre += p.head<2>();
  f.centre /= static_cast<double>(samples.size());
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  for (const auto& p : samples) covariance += (p.head<2>() - f.centre) * (p.head<2>() - f.centre).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(covariance);
  f.along = solver.eigenvectors().col(1);
  f.across = Eigen::Vector2d(-f.along.y(), f.along.x());
  std::vector<double> s, t;
  for (const auto& p : samples) s.push_back((p.head<2>() - f.centre).dot(f.along)), t.push_back((p.head<2>() - f.centre).dot(f.across));
  f.back_m = Quantile(s, 0.0005), f.front_m = Quantile(s, 0.9995);
  f.right_m = Quantile(t, 0.0005), f.left_m = Quantile(t, 0.9995);
  f.mid_across_m = 0.5 * (f.left_m + f.right_m);
  return f;
}

/// Highest surface per 3 mm of length along the footprint's mid line (a 12 mm wide band); NaN where empty.
struct TopProfile {
  double start_m = 0, bin_m = 0.003;
  std::vector<double> top_m;
  double S(size_t i) const { return start_m + (static_cast<double>(i) + 0.5) * bin_m; }
  /// Index and height of the highest bin with S in [from, to].
  std::pair<size_t, double> Highest(double from, double to) const {
    std::pair<size_t, double> best{0, -1};
    for (size_t i = 0; i < top_m.size(); ++i) {
      if (S(i) >= from && S(i) <= to && top_m[i] > best.second) best = {i, top_m[i]};
    }
    return best;
  }
};

TopProfile MakeTopProfile(const std::vector<Eigen::Vector3d>& samples, const Footprint& f) {
  TopProfile profile;
  profile.start_m = f.back_m - 0.01;
  profile.top_m.assign(static_cast<size_t>((f.front_m - f.back_m + 0.02) / profile.bin_m) + 1, -1);
  for (const auto& p : samples) {
    const Eigen::Vector2d offset = p.head<2>() - f.centre;
    if (std::abs(offset.dot(f.across) - f.mid_across_m) > 0.006) continue;
    const double k = (offset.dot(f.along) - profile.start_m) / profile.bin_m;
    if (k < 0 || k >= static_cast<double>(profile.top_m.size())) continue;
    double& top = profile.top_m[static_cast<size_t>(k)];
    top = std::max(top, p.z());
  }
  return profile;
}

void Flip(Footprint& f, TopProfile& profile) {
  f.along = -f.along, f.across = -f.across;
  std::swap(f.back_m, f.front_m);
  f.back_m = -f.back_m, f.front_m = -f.front_m, f.mid_across_m = -f.mid_across_m;
  std::reverse(profile.top_m.begin(), profile.top_m.end());
  profile.start_m = -(profile.start_m + profile.bin_m * static_cast<double>(profile.top_m.size()));
}


}  // namespace


KeypointEstimate CategoryKeypoints(const std::string& category, const TriangleMesh& object_world, const Plane& table) {
  if (category == "mug") return MugKeypoints(object_world, table);
  if (category == "shoe") return ShoeKeypoints(object_world, table);
  return Unsure("no keypoint heuristic for category " + category + " (pass --keypoints FILE)");
}

KeypointEstimate MugKeypoints(const TriangleMesh& object_world, const Plane& table) {
  const TableFrame frame = MakeTableFrame(table);
  std::vector<Eigen::Vector3d> samples = SurfaceSamples(object_world, frame);
  std::erase_if(samples, [](const Eigen::Vector3d& p) { return p.z() < -0.005; });
  if (samples.size() < 500) return Unsure("the mesh is too small for the mug heuristic");
  std::vector<double> heights;
  for (const auto& p : samples) heights.push_back(p.z());
  const double height_m = Quantile(heights, 0.999);
  if (height_m < 0.02) return Unsure("the mesh is too flat for a mug (" + Mm(height_m) + " high)");
  const Body body = FitBody(samples, height_m);
  if (body.typical_radius_m <= 0.005) return Unsure("no round body found");
  if (body.residual_m > std::max(0.0025, 0.05 * body.typical_radius_m)) {
    return Unsure("the body is not round (circle fit residual " + Mm(body.residual_m) + " at radius " +
                  Mm(body.typical_radius_m) + ")");
  }
  const double top_m = RimHeight(samples, body, height_m);
  const double margin_m = std::max(0.004, 0.08 * body.typical_radius_m);
  const std::vector<Eigen::Vector3d> handle = HandleSamples(samples, body, margin_m, top_m);
  if (handle.empty()) return Unsure("no handle found");
  if (static_cast<double>(handle.size()) * kAreaPerSample_m2 < 1.5e-4) {
    return Unsure("handle too small (" + std::to_string(handle.size()) + " samples stand out of the body)");
  }
  const std::optional<Eigen::Vector3d> handle_centre = HandleCentreTable(handle, samples, body, top_m);
  if (!handle_centre) return Unsure("the handle has no outer branch at its middle height");
  KeypointEstimate estimate;
  estimate.keypoints = {{"bottom_center", frame.ToWorld({body.centre.x(), body.centre.y(), 0})},
                        {"top_center", frame.ToWorld({body.centre.x(), body.centre.y(), top_m})},
                        {"handle_center", frame.ToWorld(*handle_centre)}};
  return estimate;
}

KeypointEstimate ShoeKeypoints(const TriangleMesh& object_world, const Plane& table) {
  const TableFrame frame = MakeTableFrame(table);
  std::vector<Eigen::Vector3d> samples = SurfaceSamples(object_world, frame);
  std::erase_if(samples, [](const Eigen::Vector3d& p) { return p.z() < -0.005; });
  if (samples.size() < 500) return Unsure("the mesh is too small for the shoe heuristic");
  Footprint f = FitFootprint(samples);
  const double length_m = f.front_m - f.back_m, width_m = f.left_m - f.right_m;
  if (!(length_m > 1.5 * width_m)) {
    return Unsure("the footprint is not elongated (" + Mm(length_m) + " x " + Mm(width_m) + ")");
  }
  TopProfile profile = MakeTopProfile(samples, f);
  // The heel end is the higher one: the collar stands up at the very back, the toe cap rounds down to the tip.
  const double end_m = 0.12 * length_m;
  const double back_top = profile.Highest(f.back_m, f.back_m + end_m).second;
  const double front_top = profile.Highest(f.front_m - end_m, f.front_m).second;
  if (std::abs(back_top - front_top) >= 0.15 * std::max(back_top, front_top)) {
    if (front_top > back_top) Flip(f, profile);
  } else {
    // Ends of about one height: the collar opening, a stretch of the mid line that lies low or was never seen from
    // above (the cameras look down on a shoe's top everywhere else), sits in the heel's half.
    const double top = std::max(back_top, front_top);
    double weight = 0, centre = 0;
    for (size_t i = 0; i < profile.top_m.size(); ++i) {
      const double s = profile.S(i);
      if (s < f.back_m + end_m || s > f.front_m - end_m || profile.top_m[i] >= 0.6 * top) continue;
      weight += 1, centre += s;
    }
    const double middle = 0.5 * (f.back_m + f.front_m);
    if (weight < 3 || std::abs(centre / weight - middle) < 0.08 * length_m) {
      return Unsure("the shoe's ends are not clearly different in height (" + Mm(back_top) + " and " + Mm(front_top) +
                    ") and no opening shows which is the heel");
    }
    if (centre / weight > middle) Flip(f, profile);
  }
  // heel_top: where the steep back of the heel gives way (slope 1) to the collar's lip, whether the opening behind
  // it is open or filled by a patch that rises towards the front.
  size_t heel_bin = 0;
  for (size_t i = 0; i < profile.top_m.size(); ++i) {
    auto score = [&](size_t k) { return profile.top_m[k] - (profile.S(k) - f.back_m); };
    if (profile.S(i) <= f.back_m + 0.15 * length_m && score(i) > score(heel_bin)) heel_bin = i;
  }
  const double heel_top = profile.top_m[heel_bin];
  // tongue: the opening's front lip, the highest point of the middle with the opening's drop behind it.
  const double tongue_from = f.back_m + 0.3 * length_m;
  const auto [tongue_bin, tongue_top] = profile.Highest(tongue_from, f.back_m + 0.62 * length_m);
  double behind = tongue_top;
  // A stretch never seen from above (no sample) is the opening seen into nothing: as deep as it gets.
  for (size_t i = heel_bin; i < tongue_bin; ++i) behind = std::min(behind, std::max(0.0, profile.top_m[i]));
  if (tongue_top - behind < 0.01 || profile.S(tongue_bin) < tongue_from + 0.01) {
    return Unsure("no drop behind the tongue (the collar opening filled?): cannot place the tongue");
  }
  const double toe_top_s = f.front_m - 0.002 - 0.17 * length_m;
  const auto toe_top = profile.Highest(toe_top_s - 0.0045, toe_top_s + 0.0045).second;
  std::vector<double> tip_heights;
  for (const auto& p : samples) {
    const Eigen::Vector2d offset = p.head<2>() - f.centre;
    if (offset.dot(f.along) > f.front_m - 0.004 && std::abs(offset.dot(f.across) - f.mid_across_m) < 0.008) {
      tip_heights.push_back(p.z());
    }
  }
  const double toe_bottom = tip_heights.empty() ? 0.0 : Quantile(tip_heights, 0.05);
  auto world = [&](double s, double z) {
    const Eigen::Vector2d xy = f.centre + s * f.along + f.mid_across_m * f.across;
    return frame.ToWorld({xy.x(), xy.y(), z});
  };
  KeypointEstimate estimate;
  estimate.keypoints = {{"toe_top", world(toe_top_s, toe_top)},
                        {"toe_bottom", world(f.front_m, toe_bottom)},
                        {"heel_bottom", world(f.back_m, 0)},
                        {"heel_top", world(profile.S(heel_bin), heel_top)},
                        {"tongue", world(profile.S(tongue_bin), tongue_top)},
                        {"sole_center", world(0.5 * (f.back_m + f.front_m), 0)}};
  return estimate;
}

std::vector<NamedPoint> ReadKeypointFile(const std::filesystem::path& path) {
  const KeypointAnnotation file = ReadKeypointAnnotation(path);
  if (file.frame == "object" && !file.T_world_object) throw InputError(path, "frame object needs T_world_object");
  const Eigen::Isometry3d T = file.T_world_object.value_or(Eigen::Isometry3d::Identity());
  std::vector<NamedPoint> points;
  for (const auto& [name, p] : file.points) points.push_back({name, T * p});
  return points;
}

}  // namespace keyshape::label
