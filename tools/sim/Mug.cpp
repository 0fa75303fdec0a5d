#include "tools/sim/Mug.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "tools/sim/Colors.hpp"

namespace keyshape::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kHoleColumns = 8;      // wall cells across a handle attachment
constexpr int kHoleRows = 6;         // wall cells along the wall at an attachment
constexpr int kFunnelRings = 4;      // rings of the flare from the wall hole to the handle tube
constexpr double kSpacing_m = 0.0035;
constexpr double kHoleFlare = 1.6;   // hole half-size / handle half-size: the flare where handle meets wall

const std::vector<ParameterRange>& Ranges() {
  static const std::vector<ParameterRange> ranges = {
      {"height_m", 0.07, 0.13, "m", "total height, base to rim"},
      {"rim_radius_m", 0.035, 0.055, "m", "outer radius at the rim"},
      {"bottom_ratio", 0.7, 1.15, "", "outer radius at the base / rim radius"},
      {"straight_wall", 0, 1, "choice", "probability 0.4 of a straight (conical) wall, else a curved one"},
      {"wall_bulge", -0.06, 0.12, "", "curved walls: bulge of the radius at mid-height, share of the rim radius"},
      {"wall_thickness_m", 0.002, 0.006, "m", "radial wall thickness"},
      {"bottom_thickness_m", 0.003, 0.008, "m", "thickness of the base"},
      {"base_fillet_m", 0.001, 0.006, "m", "rounding radius of the outer base edge"},
      {"handle_shape", 0, 2, "choice", "round loop, D or C-shaped ear, equally likely"},
      {"handle_thickness_m", 0.006, 0.014, "m", "handle cross-section in its own plane"},
      {"handle_width_ratio", 1.0, 1.8, "", "handle cross-section across its plane / thickness (at least 8 mm)"},
      {"round.handle_span_m", 0.018, 0.04, "m", "round: reach of the handle's centre line out from the wall"},
      {"round.handle_bottom", 0.15, 0.35, "", "round: lower attachment height / height"},
      {"round.handle_top", 0.65, 0.85, "", "round: upper attachment height / height"},
      {"round.handle_squareness", 1.8, 2.6, "", "round: superellipse exponent of the centre line"},
      {"round.handle_skew", -0.1, 0.15, "", "round: widening of the upper half"},
      {"d.handle_span_m", 0.018, 0.035, "m", "D: reach of the handle's centre line out from the wall"},
      {"d.handle_bottom", 0.12, 0.3, "", "D: lower attachment height / height"},
      {"d.handle_top", 0.7, 0.88, "", "D: upper attachment height / height"},
      {"d.handle_squareness", 3.5, 5.0, "", "D: superellipse exponent (straight back, rounded corners)"},
      {"d.handle_skew", -0.1, 0.1, "", "D: widening of the upper half"},
      {"ear.handle_span_m", 0.014, 0.028, "m", "ear: reach of the handle's centre line out from the wall"},
      {"ear.handle_bottom", 0.3, 0.5, "", "ear: lower attachment height / height"},
      {"ear.handle_top", 0.72, 0.88, "", "ear: upper attachment height / height"},
      {"ear.handle_squareness", 2.0, 3.0, "", "ear: superellipse exponent"},
      {"ear.handle_skew", 0.3, 0.7, "", "ear: widening of the upper half (the C of an ear)"},
  };
  return ranges;
}

double Draw(Rng& rng, const std::string& name) {
  for (const auto& range : Ranges()) {
    if (range.name == name) return rng.Uniform(range.min, range.max);
  }
  throw std::logic_error("no mug range " + name);
}

double OuterRadius(const MugParams& p, double z_m) {
  const double s = z_m / p.height_m;
  return p.rim_radius_m * (p.bottom_ratio + (1 - p.bottom_ratio) * s + p.wall_bulge * std::sin(kPi * s));
}

double InnerFillet(const MugParams& p) { return std::min(0.004, 0.8 * p.wall_thickness_m); }

/// The handle's centre line at t in [0, 1], from the lower attachment (on the wall) to the upper one.
Eigen::Vector3d HandleCentre(const MugParams& p, double t) {
  const double a = -kPi / 2 + kPi * t, e = 2.0 / p.handle_squareness;
  const double c = std::pow(std::max(0.0, std::cos(a)), e), s = std::sin(a);
  const double z_low = p.handle_bottom * p.height_m, z_high = p.handle_top * p.height_m;
  const double z = 0.5 * (z_low + z_high) + 0.5 * (z_high - z_low) * std::copysign(std::pow(std::abs(s), e), s);
  return {OuterRadius(p, z) + p.handle_span_m * c * (1 + p.handle_skew * s), 0, z};
}

/// Unit vector in the handle's plane, normal to the centre line; +z at the lower attachment.
Eigen::Vector3d HandleNormal(const MugParams& p, double t) {
  const double h = 1e-4;
  const Eigen::Vector3d tangent = HandleCentre(p, std::min(1.0, t + h)) - HandleCentre(p, std::max(0.0, t - h));
  return Eigen::Vector3d(-tangent.z(), 0, tangent.x()).normalized();
}

Eigen::Vector3d RingPoint(const MugParams& p, double t, double phi) {
  return HandleCentre(p, t) + 0.5 * p.handle_width_m * std::cos(phi) * Eigen::Vector3d::UnitY() +
         0.5 * p.handle_thickness_m * std::sin(phi) * HandleNormal(p, t);
}

/// Height of a point above the body's outer surface, measured radially.
double Clearance(const MugParams& p, const Eigen::Vector3d& point) {
  return std::hypot(point.x(), point.y()) - OuterRadius(p, std::clamp(point.z(), 0.0, p.height_m));
}

struct HoleSize {
  double half_z_m, half_y_m, half_angle;
};

HoleSize Hole(const MugParams& p) {
  const double half_y = kHoleFlare * 0.5 * p.handle_width_m;
  const double r = std::min(OuterRadius(p, p.handle_bottom * p.height_m), OuterRadius(p, p.handle_top * p.height_m));
  return {kHoleFlare * 0.5 * p.handle_thickness_m, half_y, std::asin(std::min(0.5, half_y / r))};
}

/// The (r, z) profile revolved into the body: outer base, base fillet, outer wall, rim, inner wall, inner fillet,
/// inner base; the first and last points lie on the axis.
struct Profile {
  std::vector<Eigen::Vector2d> points;  // (r, z)
  std::vector<bool> inside;
  int low_hole_row = 0, high_hole_row = 0;  // first row of each attachment hole; a hole spans kHoleRows cells
};

void AddArc(Profile& profile, const Eigen::Vector2d& centre, double radius, double from, double to, int n, bool in) {
  for (int i = 1; i <= n; ++i) {
    const double a = from + (to - from) * i / n;
    profile.points.push_back(centre + radius * Eigen::Vector2d(std::cos(a), std::sin(a)));
    profile.inside.push_back(in);
  }
}

/// Samples after `from` up to and including `to` along the wall of radius `radius(z)`.
template <typename Radius>
void AddWall(Profile& profile, double from_z, double to_z, int n, Radius radius, bool in) {
  for (int i = 1; i <= n; ++i) {
    const double z = from_z + (to_z - from_z) * i / n;
    profile.points.emplace_back(radius(z), z);
    profile.inside.push_back(in);
  }
}

int Cells(double length_m) { return std::max(2, static_cast<int>(std::ceil(std::abs(length_m) / kSpacing_m))); }

Profile BodyProfile(const MugParams& p) {
  Profile profile;
  const double h = p.height_m, w = p.wall_thickness_m, f = p.base_fillet_m, b = p.bottom_thickness_m;
  auto outer = [&p](double z) { return OuterRadius(p, z); };
  auto inner = [&p, w](double z) { return OuterRadius(p, z) - w; };
  profile.points.emplace_back(0, 0);
  profile.inside.push_back(false);
  const double r_arc = outer(f) - f;
  for (int i = 1, n = Cells(r_arc); i <= n; ++i) profile.points.emplace_back(r_arc * i / n, 0), profile.inside.push_back(false);
  AddArc(profile, {r_arc, f}, f, -kPi / 2, 0, 4, false);
  const HoleSize hole = Hole(p);
  const double z_low = p.handle_bottom * h, z_high = p.handle_top * h, z_top = h - w / 2;
  const double breaks[] = {f, z_low - hole.half_z_m, z_low + hole.half_z_m, z_high - hole.half_z_m,
                           z_high + hole.half_z_m, z_top};
  for (int k = 0; k < 5; ++k) {
    if (k == 1) profile.low_hole_row = static_cast<int>(profile.points.size()) - 1;
    if (k == 3) profile.high_hole_row = static_cast<int>(profile.points.size()) - 1;
    AddWall(profile, breaks[k], breaks[k + 1], k % 2 == 1 ? kHoleRows : Cells(breaks[k + 1] - breaks[k]), outer, false);
  }
  for (int i = 1; i <= 8; ++i) {  // rim: a half circle; its inner half takes the inside colour
    const double a = kPi * i / 8;
    profile.points.emplace_back(outer(z_top) - w / 2 + w / 2 * std::cos(a), z_top + w / 2 * std::sin(a));
    profile.inside.push_back(i > 4);
  }
  const double f_in = InnerFillet(p), z_in = b + f_in;
  AddWall(profile, z_top, z_in, Cells(z_top - z_in), inner, true);
  const double r_in_arc = inner(z_in) - f_in;
  AddArc(profile, {r_in_arc, z_in}, f_in, 0, -kPi / 2, 4, true);
  for (int i = 1, n = Cells(r_in_arc); i <= n; ++i) {
    profile.points.emplace_back(r_in_arc * (1.0 - static_cast<double>(i) / n), b);
    profile.inside.push_back(true);
  }
  profile.points.back().x() = 0;  // exactly on the axis
  return profile;
}

/// Column angles: kHoleColumns cells across [-half_angle, half_angle] (the attachments), the rest even.
std::vector<double> ColumnAngles(const MugParams& p, double half_angle) {
  std::vector<double> angles;
  for (int j = 0; j <= kHoleColumns; ++j) angles.push_back(-half_angle + 2 * half_angle * j / kHoleColumns);
  const int rest = std::max(8, static_cast<int>(std::ceil((2 * kPi - 2 * half_angle) * p.rim_radius_m / kSpacing_m)));
  for (int j = 1; j < rest; ++j) angles.push_back(half_angle + (2 * kPi - 2 * half_angle) * j / rest);
  return angles;
}

/// Builds meshes with shared vertex bookkeeping.
struct MeshBuilder {
  TriangleMesh mesh;
  int Add(const Eigen::Vector3d& point, const std::array<uint8_t, 3>& rgb) {
    mesh.vertices.push_back(point.cast<float>());
    mesh.vertex_colors.push_back(rgb);
    return static_cast<int>(mesh.vertices.size()) - 1;
  }
  void Triangle(int a, int b, int c) { mesh.triangles.emplace_back(a, b, c); }
  /// Joins two rings of equal size with quads, winding as the attachment holes require.
  void Strip(const std::vector<int>& a, const std::vector<int>& b) {
    const size_t m = a.size();
    for (size_t k = 0; k < m; ++k) {
      const size_t k1 = (k + 1) % m;
      Triangle(a[k], a[k1], b[k1]);
      Triangle(a[k], b[k1], b[k]);
    }
  }
};

struct Body {
  std::vector<int> low_hole, high_hole;  // boundary loops of the two attachment holes (see HoleLoop)
  std::vector<double> low_phi, high_phi; // their angles around the handle tube
};

/// Boundary of the hole of cells [row, row + kHoleRows) x [0, kHoleColumns): counter-clockwise in (angle, z) for
/// the lower hole, clockwise for the upper one, starting at its corner of smallest angle and lowest (lower hole) or
/// highest (upper hole) row. In the handle tube's (y, normal) frame both loops then run counter-clockwise.
std::vector<std::pair<int, int>> HoleLoop(int row, bool upper) {
  const int s0 = upper ? row + kHoleRows : row, s1 = upper ? row : row + kHoleRows, step = upper ? -1 : 1;
  std::vector<std::pair<int, int>> loop;  // (row, column)
  for (int j = 0; j < kHoleColumns; ++j) loop.emplace_back(s0, j);
  for (int s = s0; s != s1; s += step) loop.emplace_back(s, kHoleColumns);
  for (int j = kHoleColumns; j > 0; --j) loop.emplace_back(s1, j);
  for (int s = s1; s != s0; s -= step) loop.emplace_back(s, 0);
  return loop;
}

bool InHole(const Profile& profile, int s, int j) {
  if (j >= kHoleColumns) return false;
  return (s >= profile.low_hole_row && s < profile.low_hole_row + kHoleRows) ||
         (s >= profile.high_hole_row && s < profile.high_hole_row + kHoleRows);
}

Body AddBody(const MugParams& p, MeshBuilder& builder) {
  const Profile profile = BodyProfile(p);
  const HoleSize hole = Hole(p);
  const std::vector<double> angles = ColumnAngles(p, hole.half_angle);
  const int rows = static_cast<int>(profile.points.size()), columns = static_cast<int>(angles.size());
  auto colour = [&](int s) { return profile.inside[s] ? p.inside_rgb : p.outside_rgb; };
  const int pole0 = builder.Add({0, 0, 0}, colour(0));
  std::vector<int> index((rows - 2) * columns);
  for (int s = 1; s < rows - 1; ++s) {
    for (int j = 0; j < columns; ++j) {
      const Eigen::Vector2d& rz = profile.points[s];
      index[(s - 1) * columns + j] =
          builder.Add({rz.x() * std::cos(angles[j]), rz.x() * std::sin(angles[j]), rz.y()}, colour(s));
    }
  }
  const int pole1 = builder.Add({0, 0, profile.points.back().y()}, colour(rows - 1));
  auto vertex = [&](int s, int j) { return index[(s - 1) * columns + (j % columns)]; };
  for (int j = 0; j < columns; ++j) {
    builder.Triangle(pole0, vertex(1, j + 1), vertex(1, j));
    builder.Triangle(vertex(rows - 2, j), vertex(rows - 2, j + 1), pole1);
    for (int s = 1; s < rows - 2; ++s) {
      if (InHole(profile, s, j)) continue;
      builder.Triangle(vertex(s, j), vertex(s, j + 1), vertex(s + 1, j + 1));
      builder.Triangle(vertex(s, j), vertex(s + 1, j + 1), vertex(s + 1, j));
    }
  }
  Body body;
  for (const bool upper : {false, true}) {
    const int row = upper ? profile.high_hole_row : profile.low_hole_row;
    const double z_centre = (upper ? p.handle_top : p.handle_bottom) * p.height_m;
    auto& loop = upper ? body.high_hole : body.low_hole;
    auto& phi = upper ? body.high_phi : body.low_phi;
    for (const auto& [s, j] : HoleLoop(row, upper)) {
      loop.push_back(vertex(s, j));
      const Eigen::Vector3f& v = builder.mesh.vertices[loop.back()];
      const double along_normal = (v.z() - z_centre) * (upper ? -1 : 1);  // the tube's normal is -z at the top
      double a = std::atan2(along_normal / hole.half_z_m, v.y() / hole.half_y_m);
      while (!phi.empty() && a < phi.back()) a += 2 * kPi;
      phi.push_back(a);
    }
  }
  return body;
}

/// Where the tube leaves the flare: the first t (from `from` towards `to`) at which the whole ring clears the wall.
double TubeEnd(const MugParams& p, const std::vector<double>& phi, double from, double to) {
  const double clearance = std::max(0.002, 0.35 * p.handle_thickness_m);
  const double step = (to - from) / 500;
  for (double t = from + step; (to - t) * (to - from) > 0; t += step) {
    bool clear = true;
    for (const double a : phi) clear = clear && Clearance(p, RingPoint(p, t, a)) >= clearance;
    if (clear) return t;
  }
  return to;
}

std::vector<double> Blend(const std::vector<double>& a, const std::vector<double>& b, double s) {
  std::vector<double> out(a.size());
  for (size_t k = 0; k < a.size(); ++k) out[k] = a[k] + (b[k] - a[k]) * s;
  return out;
}

std::vector<int> AddRing(MeshBuilder& builder, const MugParams& p, const std::vector<Eigen::Vector3d>& points) {
  std::vector<int> ring;
  for (const auto& point : points) ring.push_back(builder.Add(point, p.outside_rgb));
  return ring;
}

std::vector<Eigen::Vector3d> TubeRing(const MugParams& p, double t, const std::vector<double>& phi) {
  std::vector<Eigen::Vector3d> ring;
  for (const double a : phi) ring.push_back(RingPoint(p, t, a));
  return ring;
}

/// Rings of the flare from a hole loop (on the wall) to the tube's first ring.
std::vector<std::vector<Eigen::Vector3d>> Funnel(const TriangleMesh& mesh, const std::vector<int>& loop,
                                                 const std::vector<Eigen::Vector3d>& tube_ring) {
  std::vector<std::vector<Eigen::Vector3d>> rings;
  for (int i = 1; i < kFunnelRings; ++i) {
    // Ease-out: the flare leaves the wall steeply and meets the tube smoothly.
    const double s = static_cast<double>(i) / kFunnelRings, w = 1 - (1 - s) * (1 - s);
    std::vector<Eigen::Vector3d> ring;
    for (size_t k = 0; k < loop.size(); ++k) {
      const Eigen::Vector3d wall = mesh.vertices[loop[k]].cast<double>();
      ring.push_back(wall + w * (tube_ring[k] - wall));
    }
    rings.push_back(ring);
  }
  return rings;
}

struct TubeSpan {
  double t_start, t_end;
};

TubeSpan TubeRange(const MugParams& p, const std::vector<double>& low_phi, const std::vector<double>& high_phi) {
  return {TubeEnd(p, low_phi, 0.0, 0.5), TubeEnd(p, high_phi, 1.0, 0.5)};
}

void AddHandle(const MugParams& p, const Body& body, MeshBuilder& builder) {
  const auto [t0, t1] = TubeRange(p, body.low_phi, body.high_phi);
  double length = 0;
  for (int i = 0; i < 200; ++i) {
    length += (HandleCentre(p, t0 + (t1 - t0) * (i + 1) / 200) - HandleCentre(p, t0 + (t1 - t0) * i / 200)).norm();
  }
  const int n = std::max(8, static_cast<int>(std::ceil(length / 0.003)));
  std::vector<std::vector<int>> rings{body.low_hole};
  const auto first = TubeRing(p, t0, body.low_phi), last = TubeRing(p, t1, body.high_phi);
  for (const auto& ring : Funnel(builder.mesh, body.low_hole, first)) rings.push_back(AddRing(builder, p, ring));
  for (int i = 0; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    rings.push_back(AddRing(builder, p, TubeRing(p, t0 + (t1 - t0) * s, Blend(body.low_phi, body.high_phi, s))));
  }
  auto top = Funnel(builder.mesh, body.high_hole, last);
  std::reverse(top.begin(), top.end());
  for (const auto& ring : top) rings.push_back(AddRing(builder, p, ring));
  rings.push_back(body.high_hole);
  for (size_t i = 0; i + 1 < rings.size(); ++i) builder.Strip(rings[i], rings[i + 1]);
}

/// Smallest radius of curvature of the handle's centre line (circumradius of consecutive samples).
double MinBendRadius(const MugParams& p, double t0, double t1) {
  double smallest = 1e9;
  const int n = 300;
  for (int i = 1; i < n; ++i) {
    const Eigen::Vector3d a = HandleCentre(p, t0 + (t1 - t0) * (i - 1) / n), b = HandleCentre(p, t0 + (t1 - t0) * i / n),
                          c = HandleCentre(p, t0 + (t1 - t0) * (i + 1) / n);
    const double area2 = (b - a).cross(c - a).norm();
    if (area2 > 1e-15) smallest = std::min(smallest, (b - a).norm() * (c - b).norm() * (c - a).norm() / (2 * area2));
  }
  return smallest;
}

std::string HandleProblem(const MugParams& p) {
  const HoleSize hole = Hole(p);
  std::vector<double> phi;
  for (int k = 0; k < 2 * (kHoleColumns + kHoleRows); ++k) phi.push_back(2 * kPi * k / (2 * (kHoleColumns + kHoleRows)));
  const auto [t0, t1] = TubeRange(p, phi, phi);
  if (t0 > 0.35 || t1 < 0.65) return "the handle does not leave the wall";
  if (MinBendRadius(p, t0, t1) < 0.6 * p.handle_thickness_m) return "the handle bends tighter than its thickness";
  for (int i = 0; i <= 100; ++i) {
    for (const double a : phi) {
      const Eigen::Vector3d point = RingPoint(p, t0 + (t1 - t0) * i / 100, a);
      if (Clearance(p, point) < 0.001) return "the handle touches the body";
      if (point.z() > p.height_m) return "the handle reaches above the rim";
    }
  }
  const double z_low = p.handle_bottom * p.height_m, z_high = p.handle_top * p.height_m;
  if (z_low - hole.half_z_m < p.base_fillet_m + 0.003) return "the lower attachment is too low";
  if (z_high + hole.half_z_m > p.height_m - p.wall_thickness_m - 0.003) return "the upper attachment is too high";
  if (z_high - z_low < 2 * hole.half_z_m + 0.01) return "the attachments are too close";
  return "";
}

}  // namespace

std::vector<ParameterRange> MugParameterRanges() { return Ranges(); }

std::string MugProblem(const MugParams& p) {
  const bool finite = std::isfinite(p.height_m) && std::isfinite(p.rim_radius_m) && std::isfinite(p.bottom_ratio) &&
                      std::isfinite(p.wall_bulge) && std::isfinite(p.handle_span_m) && std::isfinite(p.handle_skew);
  if (!finite || p.height_m <= 0 || p.rim_radius_m <= 0 || p.bottom_ratio <= 0) return "non-positive body size";
  if (!(p.wall_thickness_m > 0 && p.bottom_thickness_m > 0 && p.base_fillet_m > 0)) return "non-positive thickness";
  if (!(p.handle_thickness_m > 0 && p.handle_width_m > 0 && p.handle_span_m > 0 && p.handle_squareness >= 1))
    return "bad handle size";
  if (!(p.handle_bottom > 0 && p.handle_bottom < p.handle_top && p.handle_top < 1)) return "bad handle heights";
  if (p.handle_shape != "round" && p.handle_shape != "d" && p.handle_shape != "ear") return "unknown handle shape";
  if (p.bottom_thickness_m + InnerFillet(p) > 0.5 * p.height_m) return "the base is thicker than half the mug";
  for (int i = 0; i <= 50; ++i) {
    if (OuterRadius(p, p.height_m * i / 50) - p.wall_thickness_m < 2 * InnerFillet(p) + 0.005)
      return "the wall leaves no room inside";
  }
  if (p.handle_span_m < p.handle_thickness_m + 0.006) return "the handle leaves no room for a finger";
  return HandleProblem(p);
}

MugParams SampleMugParams(Rng& rng) {
  static const char* kShapes[] = {"round", "d", "ear"};
  for (int attempt = 0; attempt < 1000; ++attempt) {
    MugParams p;
    p.height_m = Draw(rng, "height_m");
    p.rim_radius_m = Draw(rng, "rim_radius_m");
    p.bottom_ratio = Draw(rng, "bottom_ratio");
    const bool straight = rng.Bernoulli(0.4);
    p.wall_bulge = Draw(rng, "wall_bulge");
    if (straight) p.wall_bulge = 0;
    p.wall_thickness_m = Draw(rng, "wall_thickness_m");
    p.bottom_thickness_m = Draw(rng, "bottom_thickness_m");
    p.base_fillet_m = Draw(rng, "base_fillet_m");
    p.handle_shape = kShapes[rng.Int(0, 2)];
    p.handle_thickness_m = Draw(rng, "handle_thickness_m");
    p.handle_width_m = std::max(0.008, p.handle_thickness_m * Draw(rng, "handle_width_ratio"));
    p.handle_span_m = Draw(rng, p.handle_shape + ".handle_span_m");
    p.handle_bottom = Draw(rng, p.handle_shape + ".handle_bottom");
    p.handle_top = Draw(rng, p.handle_shape + ".handle_top");
    p.handle_squareness = Draw(rng, p.handle_shape + ".handle_squareness");
    p.handle_skew = Draw(rng, p.handle_shape + ".handle_skew");
    p.outside_rgb = RandomGlaze(rng);
    p.inside_rgb = rng.Bernoulli(0.3) ? std::array<uint8_t, 3>{236, 234, 226} : p.outside_rgb;
    if (MugProblem(p).empty()) return p;
  }
  throw std::logic_error("SampleMugParams: no valid mug in 1000 draws");
}

ObjectModel BuildMug(const MugParams& params) {
  const std::string problem = MugProblem(params);
  if (!problem.empty()) throw std::invalid_argument("mug parameters: " + problem);
  MeshBuilder builder;
  const Body body = AddBody(params, builder);
  AddHandle(params, body, builder);
  ObjectModel model;
  model.category = "mug";
  model.mesh = std::move(builder.mesh);
  model.mesh.vertex_normals = ComputeVertexNormals(model.mesh);
  model.keypoints = {{"bottom_center", {0, 0, 0}},
                     {"top_center", {0, 0, params.height_m}},
                     {"handle_center", HandleCentre(params, 0.5)}};
  model.parameters = MugParamsJson(params);
  return model;
}

nlohmann::json MugParamsJson(const MugParams& p) {
  return {{"height_m", p.height_m},
          {"rim_radius_m", p.rim_radius_m},
          {"bottom_ratio", p.bottom_ratio},
          {"wall_bulge", p.wall_bulge},
          {"wall_thickness_m", p.wall_thickness_m},
          {"bottom_thickness_m", p.bottom_thickness_m},
          {"base_fillet_m", p.base_fillet_m},
          {"handle_shape", p.handle_shape},
          {"handle_thickness_m", p.handle_thickness_m},
          {"handle_width_m", p.handle_width_m},
          {"handle_span_m", p.handle_span_m},
          {"handle_bottom", p.handle_bottom},
          {"handle_top", p.handle_top},
          {"handle_squareness", p.handle_squareness},
          {"handle_skew", p.handle_skew},
          {"outside_rgb", p.outside_rgb},
          {"inside_rgb", p.inside_rgb}};
}

}  // namespace keyshape::sim
