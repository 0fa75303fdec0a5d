#include "tools/eval/Eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <sstream>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/convex_hull_3.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/MarchingCubes.hpp"
#include "datasets/Parallel.hpp"
#include "datasets/ShapeMetrics.hpp"
#include "infer/Perceive.hpp"
#include "voxelize/Grid.hpp"
#include "voxelize/Occupancy.hpp"

namespace keyshape::eval {
namespace fs = std::filesystem;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

using Vec3 = Eigen::Vector3f;

/// What one method says about one sample: an occupancy grid (probabilities or 0/1) and keypoints in the grid frame.
struct Answer {
  bool has_geometry = false;
  std::vector<float> grid;
  bool has_keypoints = false;
  std::vector<Vec3> keypoints;
};

std::vector<Vec3> Surface(const std::vector<float>& grid, int R, float voxel) {
  return GridSurfacePoints(grid.data(), R, voxel);
}

/// Centres of the cells above `threshold`.
std::vector<Vec3> Occupied(const std::vector<float>& grid, int R, float voxel, float threshold = 0.5f) {
  std::vector<Vec3> out;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < R; ++j)
      for (int k = 0; k < R; ++k)
        if (grid[(int64_t(i) * R + j) * R + k] > threshold) out.push_back((Vec3(i, j, k) + Vec3::Constant(0.5f)) * voxel);
  return out;
}

std::vector<float> ToFloat(const std::vector<uint8_t>& grid) { return {grid.begin(), grid.end()}; }

/// The convex hull of `points` solid-voxelized; the points' own cells when they span no volume.
std::vector<float> HullOccupancy(const std::vector<Vec3>& points, const voxelize::GridSpec& spec) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  std::vector<Kernel::Point_3> input;
  for (const auto& p : points) input.emplace_back(p.x(), p.y(), p.z());
  TriangleMesh hull;
  if (input.size() >= 4) {
    CGAL::Surface_mesh<Kernel::Point_3> mesh;
    CGAL::convex_hull_3(input.begin(), input.end(), mesh);
    std::vector<int> index(mesh.number_of_vertices() + mesh.number_of_removed_vertices(), -1);
    for (const auto v : mesh.vertices()) {
      index[v.idx()] = static_cast<int>(hull.vertices.size());
      const auto& p = mesh.point(v);
      hull.vertices.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    }
    for (const auto f : mesh.faces()) {
      std::vector<int> corners;
      for (const auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) corners.push_back(index[v.idx()]);
      for (size_t n = 1; n + 1 < corners.size(); ++n) hull.triangles.emplace_back(corners[0], corners[n], corners[n + 1]);
    }
  }
  std::vector<float> grid(spec.Count(), 0.f);
  if (hull.triangles.size() >= 4) {
    const auto occupancy = voxelize::SolidOccupancy(hull, spec);
    for (size_t i = 0; i < grid.size(); ++i) grid[i] = occupancy[i];
  }
  const double voxel = spec.Voxel();
  for (const auto& p : points) {  // the observed cells are in, whatever the hull
    const Eigen::Vector3i c = (p.cast<double>() / voxel).array().floor().cast<int>();
    if ((c.array() >= 0).all() && (c.array() < spec.resolution).all()) grid[spec.Index(c.x(), c.y(), c.z())] = 1.f;
  }
  return grid;
}

/// The rigid motion (no scale) taking `from` onto `to` in the least-squares sense.
Eigen::Isometry3f Rigid(const std::vector<Vec3>& from, const std::vector<Vec3>& to) {
  Eigen::Matrix3Xd a(3, from.size()), b(3, to.size());
  for (size_t i = 0; i < from.size(); ++i) a.col(i) = from[i].cast<double>(), b.col(i) = to[i].cast<double>();
  const Eigen::Matrix4d T = Eigen::umeyama(a, b, false);
  return Eigen::Isometry3f(T.cast<float>());
}

/// The 6-DoF pose baseline's template: one training instance's complete shape and keypoints. The instance is the
/// train split's typical one: the first sample of each file is measured by its height (bottom to top keypoint) and
/// its reach from that axis (the farthest occupied voxel centre, the handle's end), and the template is the
/// instance nearest to both medians (relative differences summed).
struct Template {
  std::string instance;
  TriangleMesh mesh;           // its grid frame
  std::vector<Vec3> surface;   // points on it
  std::vector<Vec3> keypoints;
  bool ok = false;
};

Template MakeTemplate(const DatasetInfo& info) {
  Template best;
  const int K = static_cast<int>(info.keypoint_names.size());
  const int R = info.resolution;
  const float voxel = static_cast<float>(info.Voxel());
  struct Candidate {
    double height, reach;
    size_t file;
  };
  std::vector<Candidate> candidates;
  const auto files = info.Split("train");
  for (size_t f = 0; f < files.size() && K >= 2; ++f) {
    const SampleBlock block = ReadSampleFile(info, files[f]);
    if (block.count == 0 || !block.keypoints_valid[0] || !block.keypoints_valid[1]) continue;
    const Vec3 a(block.keypoints_grid[0], block.keypoints_grid[1], block.keypoints_grid[2]);
    const Vec3 b(block.keypoints_grid[3], block.keypoints_grid[4], block.keypoints_grid[5]);
    const Vec3 axis = (b - a).normalized();
    const std::vector<float> grid(block.occupancy.begin(), block.occupancy.begin() + info.GridCount());
    double reach = 0;
    for (const Vec3& p : Occupied(grid, R, voxel)) reach = std::max(reach, double(((p - a) - (p - a).dot(axis) * axis).norm()));
    candidates.push_back({(b - a).norm(), reach, f});
  }
  if (candidates.empty()) return best;
  const auto median = [&](double Candidate::*field) {
    std::vector<double> values;
    for (const auto& c : candidates) values.push_back(c.*field);
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    return values[values.size() / 2];
  };
  const double height = median(&Candidate::height), reach = median(&Candidate::reach);
  const auto distance = [&](const Candidate& c) {
    return std::abs(c.height / height - 1) + std::abs(c.reach / std::max(reach, 1e-9) - 1);
  };
  const Candidate& typical = *std::min_element(candidates.begin(), candidates.end(), [&](const Candidate& x, const Candidate& y) {
    return distance(x) < distance(y);
  });
  const DatasetFile& file = files[typical.file];
  const SampleBlock block = ReadSampleFile(info, file);
  const std::vector<float> grid(block.occupancy.begin(), block.occupancy.begin() + info.GridCount());
  best.instance = file.instance;
  best.mesh = MarchingCubesGrid(grid, {R, R, R}, voxel, 0.5f);
  best.surface = SampleSurface(best.mesh, 1000, 1);
  for (int q = 0; q < K; ++q) {
    best.keypoints.emplace_back(block.keypoints_grid[3 * q], block.keypoints_grid[3 * q + 1], block.keypoints_grid[3 * q + 2]);
  }
  best.ok = !best.surface.empty();
  return best;
}

/// The template posed on a sample: keypoints onto `keypoints` (the completer's, as kPAM's detector gives them), then
/// ICP of the observed points against the template's surface.
Eigen::Isometry3f PoseTemplate(const Template& t, const std::vector<Vec3>& keypoints, const std::vector<Vec3>& observed) {
  Eigen::Isometry3f T = keypoints.size() >= 3 ? Rigid(t.keypoints, keypoints) : Eigen::Isometry3f::Identity();
  if (keypoints.size() < 3 && !observed.empty()) {  // centroids
    Vec3 a = Vec3::Zero(), b = Vec3::Zero();
    for (const auto& p : t.surface) a += p;
    for (const auto& p : observed) b += p;
    T.translation() = b / observed.size() - a / t.surface.size();
  }
  if (observed.size() < 3) return T;
  for (int iteration = 0; iteration < 20; ++iteration) {
    std::vector<Vec3> posed;
    for (const auto& p : t.surface) posed.push_back(T * p);
    const std::vector<int> nearest = NearestIndices(observed, posed);
    std::vector<Vec3> from, to;
    const float reject = iteration < 5 ? 0.05f : 0.015f;
    for (size_t i = 0; i < observed.size(); ++i) {
      if ((posed[nearest[i]] - observed[i]).norm() > reject) continue;
      from.push_back(t.surface[nearest[i]]);
      to.push_back(observed[i]);
    }
    if (from.size() < 3) break;
    T = Rigid(from, to);
  }
  return T;
}

}  // namespace

Eigen::Isometry3f PlaceAction(const std::vector<Vec3>& k, const SafetyConfig& c) {
  KS_THROW_UNLESS(k.size() >= 3, "the kPAM action needs the bottom, top and handle keypoints", k.size());
  const Vec3 z = (k[1] - k[0]).normalized();
  Vec3 x = (k[2] - k[0]) - (k[2] - k[0]).dot(z) * z;
  x = x.norm() > 1e-6f ? x.normalized() : z.unitOrthogonal();
  Eigen::Matrix3f R;
  R.row(0) = x, R.row(1) = z.cross(x), R.row(2) = z;
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = R;
  T.translation() = Vec3(0, 0, static_cast<float>(c.clearance_m)) - R * k[0];
  return T;
}

bool Collides(const std::vector<Vec3>& points, const Eigen::Isometry3f& action, double radius, const SafetyConfig& c) {
  const double r = radius - c.tolerance_m;
  int hits = 0;
  for (const auto& point : points) {
    const Vec3 p = action * point;
    hits += p.z() - r < c.wall_height_m && std::hypot(p.x(), p.y()) + r > c.radius_m;
  }
  return hits >= c.min_points;
}

namespace {

struct Accumulator {
  double fscore = 0, chamfer = 0, iou = 0;
  int geometry = 0, chamfer_count = 0;
  std::vector<double> keypoint_sum;
  std::vector<int> keypoint_count;
  int cases = 0, predicted = 0, truth = 0, fn = 0, fp = 0;
};

}  // namespace

void EvalConfig::Validate() const {
  KS_THROW_UNLESS(split == "train" || split == "val" || split == "test", "split: train, val or test", split);
  KS_THROW_UNLESS(max_samples >= 0 && threads >= 0, max_samples, threads);
  KS_THROW_UNLESS(!container_radii_m.empty(), "no container");
  for (const double r : container_radii_m) KS_THROW_UNLESS(r > 0, "container radius", r);
  KS_THROW_UNLESS(safety.min_points >= 1 && safety.wall_height_m > 0 && safety.tolerance_m >= 0 &&
                      safety.keypoint_radius_m >= 0 && safety.threshold > 0 && safety.threshold < 1,
                  "bad container");
}

double MethodResult::FalseNegativeRate() const {
  return true_collisions ? static_cast<double>(false_negatives) / true_collisions : kNaN;
}
double MethodResult::FalsePositiveRate() const {
  const int free = safety_cases - true_collisions;
  return free ? static_cast<double>(false_positives) / free : kNaN;
}

namespace {

/// What every sample of the evaluation shares: the dataset and its grid, the methods, the pose template.
struct Setup {
  DatasetInfo info;
  int total = 0;  ///< samples to evaluate
  int R = 0, K = 0;
  int64_t cells = 0;
  float voxel = 0;
  voxelize::GridSpec spec;
  bool mug_keypoints = false;  ///< the safety experiment needs the mug's bottom, top and handle keypoints
  Template pose_template;
  std::vector<std::string> methods;
  Accumulator empty;
  int threads = 1;
};

/// The dataset checked against the model, and the methods to compare.
Setup Prepare(const EvalConfig& config, const infer::ModelInfo& model) {
  Setup s{.info = ReadDatasetInfo(config.dataset)};
  const DatasetInfo& info = s.info;
  if (model.resolution != info.resolution || std::abs(model.extent_m - info.extent_m) > 1e-9 ||
      model.keypoint_names != info.keypoint_names) {
    throw InputError(config.dataset / "dataset.json", std::nullopt,
                     "the model was trained on another grid or keypoints than this dataset's");
  }
  s.total = info.SplitSamples(config.split);
  if (config.max_samples > 0) s.total = std::min(s.total, config.max_samples);
  if (s.total == 0) throw InputError(config.dataset / "dataset.json", std::nullopt, "the " + config.split + " split is empty");
  s.R = info.resolution, s.K = static_cast<int>(info.keypoint_names.size());
  s.cells = info.GridCount();
  s.voxel = static_cast<float>(info.Voxel());
  s.spec = voxelize::GridSpec{s.R, info.extent_m, info.front_margin};
  s.mug_keypoints = s.K >= 3 && info.keypoint_names[0] == "bottom_center" && info.keypoint_names[1] == "top_center" &&
                    info.keypoint_names[2] == "handle_center";
  s.pose_template = config.baselines ? MakeTemplate(info) : Template{};
  s.methods = {"shape completion (keyshape)"};
  if (config.baselines) {
    s.methods.insert(s.methods.end(),
                     {"visible only", "convex hull of observed", "6-DoF pose + template", "keypoints only (kPAM)"});
  }
  s.empty.keypoint_sum.assign(s.K, 0), s.empty.keypoint_count.assign(s.K, 0);
  s.threads = ThreadCount(config.threads);
  return s;
}

/// Sample `s` of a block as the truth it is scored against, and what its frame saw.
struct SampleTruth {
  std::vector<float> occupancy;
  std::vector<uint8_t> occupancy_u8;
  std::vector<Vec3> surface, points;  ///< the occupancy's surface and its occupied voxel centres
  std::vector<Vec3> keypoints;
  std::vector<bool> valid;
  std::vector<float> seen;            ///< 1 where the frame saw the object
  std::vector<Vec3> observed;         ///< the seen voxels' centres
};

SampleTruth TruthOf(const Setup& setup, const SampleBlock& block, int s) {
  const int64_t cells = setup.cells;
  SampleTruth t;
  t.occupancy.assign(block.occupancy.begin() + s * cells, block.occupancy.begin() + (s + 1) * cells);
  t.occupancy_u8.assign(block.occupancy.begin() + s * cells, block.occupancy.begin() + (s + 1) * cells);
  t.surface = Surface(t.occupancy, setup.R, setup.voxel), t.points = Occupied(t.occupancy, setup.R, setup.voxel);
  for (int q = 0; q < setup.K; ++q) {
    const float* p = block.keypoints_grid.data() + (int64_t(s) * setup.K + q) * 3;
    t.keypoints.emplace_back(p[0], p[1], p[2]);
    t.valid.push_back(block.keypoints_valid[int64_t(s) * setup.K + q] != 0);
  }
  t.seen.resize(cells);
  for (int64_t c = 0; c < cells; ++c) t.seen[c] = block.partial[s * cells + c] == 2;
  t.observed = Occupied(t.seen, setup.R, setup.voxel);
  return t;
}

/// Each method's answer for grid `b` of `prediction`: the completer's, then the baselines'.
std::vector<Answer> Answers(const Setup& setup, const EvalConfig& config, const infer::GridPrediction& prediction, int b,
                            const SampleTruth& truth) {
  const int64_t cells = setup.cells;
  std::vector<Answer> answers(setup.methods.size());
  answers[0].has_geometry = true;
  answers[0].grid.assign(prediction.probabilities.begin() + b * cells, prediction.probabilities.begin() + (b + 1) * cells);
  answers[0].has_keypoints = true;
  for (int q = 0; q < setup.K; ++q) {
    const float* p = prediction.keypoints.data() + (int64_t(b) * setup.K + q) * 3;
    answers[0].keypoints.emplace_back(p[0], p[1], p[2]);
  }
  if (!config.baselines) return answers;
  answers[1] = {true, truth.seen, false, {}};
  answers[2] = {true, HullOccupancy(truth.observed, setup.spec), false, {}};
  if (setup.pose_template.ok) {
    const Eigen::Isometry3f T = PoseTemplate(setup.pose_template, answers[0].keypoints, truth.observed);
    TriangleMesh posed = setup.pose_template.mesh;
    posed.Transform(T);
    answers[3] = {true, ToFloat(voxelize::SolidOccupancy(posed, setup.spec)), true, {}};
    for (const auto& k : setup.pose_template.keypoints) answers[3].keypoints.push_back(T * k);
  }
  answers[4] = {false, {}, true, answers[0].keypoints};
  return answers;
}

/// Method `m`'s answer scored into `a`: its geometry and keypoints against the truth, then the safety experiment.
void Score(const Setup& setup, const EvalConfig& config, const SampleTruth& truth, const std::vector<Answer>& answers,
           size_t m, Accumulator& a) {
  const Answer& answer = answers[m];
  if (answer.has_geometry) {
    std::vector<uint8_t> binary(setup.cells);
    for (int64_t c = 0; c < setup.cells; ++c) binary[c] = answer.grid[c] > 0.5f;
    a.iou += OccupancyIoU(binary.data(), truth.occupancy_u8.data(), setup.cells);
    const SurfaceComparison compared =
        CompareSurfaces(Surface(answer.grid, setup.R, setup.voxel), truth.surface, kFscoreThresholdM);
    a.fscore += compared.fscore;
    if (std::isfinite(compared.chamfer_m)) a.chamfer += compared.chamfer_m, ++a.chamfer_count;
    ++a.geometry;
  }
  if (answer.has_keypoints) {
    for (int q = 0; q < setup.K; ++q) {
      if (!truth.valid[q]) continue;
      a.keypoint_sum[q] += (answer.keypoints[q] - truth.keypoints[q]).norm();
      ++a.keypoint_count[q];
    }
  }
  // Safety: the method's own keypoints place the mug (geometry baselines use the completer's), its geometry
  // (or keypoints as spheres) and the truth are checked under that placement.
  if (!setup.mug_keypoints || !truth.valid[0] || !truth.valid[1] || !truth.valid[2]) return;
  const std::vector<Vec3>& keypoints = answer.has_keypoints ? answer.keypoints : answers[0].keypoints;
  if (m == 3 && !setup.pose_template.ok) return;
  const Eigen::Isometry3f action = PlaceAction(keypoints, config.safety);
  const std::vector<Vec3> points = answer.has_geometry ? Occupied(answer.grid, setup.R, setup.voxel, config.safety.threshold)
                                                       : std::vector<Vec3>(keypoints.begin(), keypoints.begin() + 3);
  for (const double radius : config.container_radii_m) {
    SafetyConfig container = config.safety;
    container.radius_m = radius;
    const bool real = Collides(truth.points, action, 0.0, container);
    if (!answer.has_geometry) container.min_points = 1;  // any keypoint's sphere
    const bool said = Collides(points, action, answer.has_geometry ? 0.0 : container.keypoint_radius_m, container);
    ++a.cases;
    a.predicted += said, a.truth += real, a.fn += !said && real, a.fp += said && !real;
  }
}

void Add(Accumulator& a, const Accumulator& p) {
  a.fscore += p.fscore, a.chamfer += p.chamfer, a.iou += p.iou, a.geometry += p.geometry;
  a.chamfer_count += p.chamfer_count;
  for (size_t q = 0; q < a.keypoint_sum.size(); ++q) {
    a.keypoint_sum[q] += p.keypoint_sum[q], a.keypoint_count[q] += p.keypoint_count[q];
  }
  a.cases += p.cases, a.predicted += p.predicted, a.truth += p.truth, a.fn += p.fn, a.fp += p.fp;
}

EvalResult Summarise(const Setup& setup, const EvalConfig& config, const std::vector<Accumulator>& acc, int done) {
  EvalResult result;
  result.split = config.split;
  result.samples = done;
  result.keypoint_names = setup.info.keypoint_names;
  result.template_instance = setup.pose_template.instance;
  for (size_t m = 0; m < setup.methods.size(); ++m) {
    const Accumulator& a = acc[m];
    MethodResult r;
    r.method = setup.methods[m];
    r.samples = done;
    r.fscore = a.geometry ? a.fscore / a.geometry : kNaN;
    r.iou = a.geometry ? a.iou / a.geometry : kNaN;
    r.chamfer_mm = a.chamfer_count ? 1e3 * a.chamfer / a.chamfer_count : kNaN;
    for (int q = 0; q < setup.K; ++q) {
      r.keypoint_mm.push_back(a.keypoint_count[q] ? 1e3 * a.keypoint_sum[q] / a.keypoint_count[q] : kNaN);
    }
    r.safety_cases = a.cases, r.predicted_collisions = a.predicted, r.true_collisions = a.truth;
    r.false_negatives = a.fn, r.false_positives = a.fp;
    result.methods.push_back(r);
  }
  return result;
}

}  // namespace

EvalResult Evaluate(const EvalConfig& config, const ProgressCallback& progress) {
  config.Validate();
  const infer::Perceiver perceiver(config.model, {.threads = config.threads});
  const Setup setup = Prepare(config, perceiver.info());
  std::vector<Accumulator> acc(setup.methods.size(), setup.empty);
  int done = 0;
  for (const DatasetFile& file : setup.info.Split(config.split)) {
    if (done >= setup.total) break;
    const SampleBlock block = ReadSampleFile(setup.info, file);
    const int n = std::min(block.count, setup.total - done);
    for (int start = 0; start < n; start += 8) {
      const int count = std::min(8, n - start);
      const std::vector<uint8_t> partial(block.partial.begin() + start * setup.cells,
                                         block.partial.begin() + (start + count) * setup.cells);
      const infer::GridPrediction prediction = perceiver.Predict(partial, count);
      std::vector<std::vector<Accumulator>> per(count, std::vector<Accumulator>(setup.methods.size(), setup.empty));
      ParallelForEach(count, setup.threads, [&](int b) {
        const SampleTruth truth = TruthOf(setup, block, start + b);
        const std::vector<Answer> answers = Answers(setup, config, prediction, b, truth);
        for (size_t m = 0; m < setup.methods.size(); ++m) Score(setup, config, truth, answers, m, per[b][m]);
      });
      for (int b = 0; b < count; ++b) {
        for (size_t m = 0; m < setup.methods.size(); ++m) Add(acc[m], per[b][m]);
      }
      done += count;
      if (progress) progress(done, setup.total);
    }
  }
  return Summarise(setup, config, acc, done);
}

namespace {
nlohmann::json Number(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }
std::string Cell(double x, const char* format) {
  if (!std::isfinite(x)) return "-";
  char text[32];
  std::snprintf(text, sizeof text, format, x);
  return text;
}
}  // namespace

std::string EvalResult::Json() const {
  nlohmann::json out = {{"split", split}, {"samples", samples}, {"keypoint_names", keypoint_names},
                        {"template_instance", template_instance}, {"fscore_threshold_mm", 1e3 * kFscoreThresholdM}};
  nlohmann::json list = nlohmann::json::array();
  for (const auto& m : methods) {
    nlohmann::json keypoints = nlohmann::json::object();
    for (size_t q = 0; q < keypoint_names.size(); ++q) keypoints[keypoint_names[q]] = Number(m.keypoint_mm[q]);
    list.push_back({{"method", m.method},
                    {"fscore_5mm", Number(m.fscore)},
                    {"chamfer_mm", Number(m.chamfer_mm)},
                    {"iou", Number(m.iou)},
                    {"keypoint_mm", keypoints},
                    {"safety",
                     {{"cases", m.safety_cases},
                      {"predicted_collisions", m.predicted_collisions},
                      {"true_collisions", m.true_collisions},
                      {"false_negatives", m.false_negatives},
                      {"false_positives", m.false_positives},
                      {"false_negative_rate", Number(m.FalseNegativeRate())},
                      {"false_positive_rate", Number(m.FalsePositiveRate())}}}});
  }
  out["methods"] = list;
  return out.dump(2) + "\n";
}

std::string EvalResult::Table() const {
  std::ostringstream s;
  s << "| method | F@5mm | Chamfer mm | IoU |";
  for (const auto& k : keypoint_names) s << " " << k << " mm |";
  s << " false negatives | false positives |\n|---|---|---|---|";
  for (size_t q = 0; q < keypoint_names.size(); ++q) s << "---|";
  s << "---|---|\n";
  for (const auto& m : methods) {
    s << "| " << m.method << " | " << Cell(m.fscore, "%.3f") << " | " << Cell(m.chamfer_mm, "%.2f") << " | "
      << Cell(m.iou, "%.3f") << " |";
    for (const double k : m.keypoint_mm) s << " " << Cell(k, "%.1f") << " |";
    s << " " << Cell(100 * m.FalseNegativeRate(), "%.0f %%") << " (" << m.false_negatives << "/" << m.true_collisions
      << ") | " << Cell(100 * m.FalsePositiveRate(), "%.0f %%") << " (" << m.false_positives << "/"
      << m.safety_cases - m.true_collisions << ") |\n";
  }
  return s.str();
}

}  // namespace keyshape::eval
