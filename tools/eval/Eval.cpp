#include "tools/eval/Eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <optional>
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
#include "datasets/Statistics.hpp"
#include "infer/Perceive.hpp"
#include "tools/eval/Seen.hpp"
#include "tools/plan/Plan.hpp"
#include "tools/sim/Truth.hpp"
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
  bool distance = false;  ///< grid holds a distance model's probabilities: decoded on its logits (DecodeField)
  /// A point decoder's field on its finer mesh grid ([fine_resolution^3] probabilities): its surface comes from
  /// there, as infer's mesh does; IoU, the seen voxels and the safety experiment read `grid`, the same field at the
  /// voxel centres.
  std::vector<float> fine;
  int fine_resolution = 0;
  float threshold = 0.5f;  ///< the probability of its surface: the completer's is the model's decode level
};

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
    return Median(values);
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

/// Sums of one method's Scores against one reference; the keypoint errors are kept whole for their medians.
struct ScoreSums {
  double fscore = 0, chamfer = 0, iou = 0;
  int geometry = 0, chamfer_count = 0;
  std::vector<std::vector<double>> keypoint_errors;  ///< per keypoint, metres, one per valid sample
  void Add(const ScoreSums& p) {
    fscore += p.fscore, chamfer += p.chamfer, iou += p.iou, geometry += p.geometry, chamfer_count += p.chamfer_count;
    for (size_t q = 0; q < keypoint_errors.size(); ++q) {
      keypoint_errors[q].insert(keypoint_errors[q].end(), p.keypoint_errors[q].begin(), p.keypoint_errors[q].end());
    }
  }
  /// The means, and the keypoint errors' medians beside their means.
  Scores Summary() const {
    Scores s;
    s.fscore = geometry ? fscore / geometry : kNaN;
    s.iou = geometry ? iou / geometry : kNaN;
    s.chamfer_mm = chamfer_count ? 1e3 * chamfer / chamfer_count : kNaN;
    for (const std::vector<double>& errors : keypoint_errors) {
      s.keypoint_mm.push_back(errors.empty() ? kNaN : 1e3 * Mean(errors));
      s.keypoint_median_mm.push_back(errors.empty() ? kNaN : 1e3 * Median(errors));
    }
    return s;
  }
};

/// One holder's (container radius or slot width) share of the safety experiment.
struct HolderSums {
  int cases = 0, ik_failures = 0, predicted = 0, collides = 0, fn = 0, fp = 0;
  void Add(const HolderSums& p) {
    cases += p.cases, ik_failures += p.ik_failures, predicted += p.predicted, collides += p.collides, fn += p.fn,
        fp += p.fp;
  }
};

struct Accumulator {
  ScoreSums label, truth;
  int64_t seen = 0, lost = 0;  ///< voxels seen occupied, and of them decoded free
  int arm_collisions = 0, gripper_collisions = 0;
  int holder_collides = 0, holder_fn = 0, holder_fp = 0;  ///< the point-in-holder test on the planner's placements
  std::vector<HolderSums> holders;  ///< per holder, in the order of Setup::holders; their sum: the method's totals
  std::vector<double> plan_ms;
  void Add(const Accumulator& p) {
    label.Add(p.label), truth.Add(p.truth);
    for (size_t h = 0; h < holders.size(); ++h) holders[h].Add(p.holders[h]);
    seen += p.seen, lost += p.lost;
    arm_collisions += p.arm_collisions, gripper_collisions += p.gripper_collisions;
    holder_collides += p.holder_collides, holder_fn += p.holder_fn, holder_fp += p.holder_fp;
    plan_ms.insert(plan_ms.end(), p.plan_ms.begin(), p.plan_ms.end());
  }
};

}  // namespace

void EvalConfig::Validate() const {
  KS_THROW_UNLESS(split == "train" || split == "val" || split == "test", "split: train, val or test", split);
  KS_THROW_UNLESS(max_samples >= 0 && threads >= 0, max_samples, threads);
  KS_THROW_UNLESS(!container_radii_m.empty(), "no container");
  for (const double r : container_radii_m) KS_THROW_UNLESS(r > 0, "container radius", r);
  KS_THROW_UNLESS(!slot_widths_m.empty(), "no slot");
  for (const double w : slot_widths_m) {
    KS_THROW_UNLESS(w > 0.03 && w <= plan::kShelfMaxSlotWidthM, "slot width, 0.03 to 0.16 m", w);
  }
  KS_THROW_UNLESS(safety.min_points >= 1 && safety.wall_height_m > 0 && safety.tolerance_m >= 0 &&
                      safety.keypoint_radius_m >= 0 && safety.threshold >= 0 && safety.threshold < 1,
                  "bad container");
}

double MethodResult::FalseNegativeRate() const {
  return true_collisions ? static_cast<double>(false_negatives) / true_collisions : kNaN;
}
double MethodResult::FalsePositiveRate() const {
  const int free = Planned() - true_collisions;
  return free ? static_cast<double>(false_positives) / free : kNaN;
}
double MethodResult::HolderFalseNegativeRate() const {
  return holder_true_collisions ? static_cast<double>(holder_false_negatives) / holder_true_collisions : kNaN;
}

namespace {

/// The methods compared. kLabels is the dataset's own target (label occupancy and keypoints), scored against the
/// truth only: how far the training target itself is from the object.
enum class Method { kCompleter, kVisible, kHull, kPoseTemplate, kKeypoints, kLabels };

const char* MethodName(Method m) {
  switch (m) {
    case Method::kCompleter: return "shape completion (keyshape)";
    case Method::kVisible: return "visible only";
    case Method::kHull: return "convex hull of observed";
    case Method::kPoseTemplate: return "6-DoF pose + template";
    case Method::kKeypoints: return "keypoints only (kPAM)";
    case Method::kLabels: return "labels (the training target)";
  }
  return "";
}

/// The keypoints `task` reads: its point targets, its axes' ends and its grasp's.
std::vector<std::string> TaskKeypoints(const plan::Task& task) {
  std::vector<std::string> names;
  for (const plan::PointTarget& p : task.points) names.push_back(p.keypoint);
  for (const plan::AxisTarget* axis : {&task.primary, &task.secondary}) names.push_back(axis->from), names.push_back(axis->to);
  names.insert(names.end(), {task.grasp_keypoint, task.grasp_reference.first, task.grasp_reference.second});
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

/// What every sample of the evaluation shares: the dataset and its grid, the methods, the pose template.
struct Setup {
  DatasetInfo info;
  int total = 0;  ///< samples to evaluate
  int R = 0, K = 0;
  int64_t cells = 0;
  float voxel = 0;
  voxelize::GridSpec spec;
  bool mug_keypoints = false;  ///< bottom, top and handle first: the label's mug can stand upright without truth
  Template pose_template;
  fs::path scans;
  bool truth = false;          ///< every evaluated scan has truth/
  infer::ModelInfo model;     ///< its target decides how the labels are scored and the completer decoded
  bool distance = false;      ///< the model learnt the distance target
  /// The safety experiment's: --collision-threshold, or the model's collision geometry (its val-chosen margin), or
  /// kDefaultCollisionThreshold for models without one.
  float collision_threshold = kDefaultCollisionThreshold;
  std::vector<Method> methods;
  Accumulator empty;
  int threads = 1;
  /// The planner of the safety experiment: the task (none: no experiment), the keypoints it reads (indices), the arm,
  /// and one scene per holder (container radius or slot width).
  std::optional<plan::Task> task;
  std::vector<int> task_keypoints;
  std::optional<plan::Arm> arm;
  std::vector<plan::CollisionScene> holders;
  std::vector<double> holder_sizes_m;  ///< each holder's container radius or slot width
  plan::PlanOptions plan_options;
};

/// The files whose samples are evaluated: the split's, up to `total` samples.
std::vector<DatasetFile> EvaluatedFiles(const Setup& s, const std::string& split) {
  std::vector<DatasetFile> out;
  int samples = 0;
  for (const DatasetFile& f : s.info.Split(split)) {
    if (samples >= s.total) break;
    out.push_back(f), samples += f.samples;
  }
  return out;
}

/// The dataset checked against the model, and the methods to compare.
Setup Prepare(const EvalConfig& config, const infer::ModelInfo& model) {
  Setup s{.info = ReadDatasetInfo(config.dataset)};
  const DatasetInfo& info = s.info;
  if (model.resolution != info.resolution || std::abs(model.extent_m - info.extent_m) > 1e-9 ||
      model.keypoint_names != info.keypoint_names) {
    throw InputError(config.dataset / "dataset.json", std::nullopt,
                     "the model was trained on another grid or keypoints than this dataset's");
  }
  if (model.category != info.category) {
    throw InputError(config.dataset / "dataset.json", std::nullopt,
                     "the dataset holds category '" + info.category + "', and the model was trained on '" +
                         model.category + "'");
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
  s.model = model;
  s.distance = model.target == "distance";
  s.collision_threshold = config.safety.threshold > 0      ? config.safety.threshold
                          : model.collision_margin_m > 0 ? model.CollisionThreshold()
                                                         : kDefaultCollisionThreshold;
  s.scans = config.scans.empty() ? config.dataset.parent_path() / "scans" : config.scans;
  s.truth = true;
  for (const DatasetFile& f : EvaluatedFiles(s, config.split)) s.truth = s.truth && sim::HasObjectTruth(s.scans / f.scan);
  s.methods = {Method::kCompleter};
  if (config.baselines) {
    s.methods.insert(s.methods.end(), {Method::kVisible, Method::kHull, Method::kPoseTemplate, Method::kKeypoints});
  }
  if (s.truth) s.methods.push_back(Method::kLabels);
  for (ScoreSums* sums : {&s.empty.label, &s.empty.truth}) sums->keypoint_errors.assign(s.K, {});
  s.threads = ThreadCount(config.threads);
  // The category's task, when the dataset has every keypoint it reads; without truth only the mug (whose label
  // stands upright from its own keypoints) has a world to be planned in.
  const std::string task = info.category == "mug" ? "mug_in_container" : info.category == "shoe" ? "shoe_on_shelf" : "";
  if (!task.empty() && (s.truth || s.mug_keypoints)) {
    s.task = plan::BuiltinTask(task, config.safety.clearance_m);
    for (const std::string& name : TaskKeypoints(*s.task)) {
      const auto at = std::find(info.keypoint_names.begin(), info.keypoint_names.end(), name);
      if (at == info.keypoint_names.end()) {
        s.task.reset();
        break;
      }
      s.task_keypoints.push_back(static_cast<int>(at - info.keypoint_names.begin()));
    }
  }
  if (s.task) {
    s.arm.emplace();
    const bool mug = task == "mug_in_container";
    for (const double size : mug ? config.container_radii_m : config.slot_widths_m) {
      plan::TaskSceneConfig scene{.task = task};
      if (mug) scene.container_radius_m = size, scene.container_height_m = config.safety.wall_height_m;
      if (!mug) scene.shelf_slot_width_m = size;
      s.holders.emplace_back(plan::ParseScene(plan::TaskSceneSdf(scene), "built-in " + task + ".sdf"));
      s.holder_sizes_m.push_back(size);
    }
    s.empty.holders.assign(s.holders.size(), {});
    s.plan_options.motion.tolerance_m = config.safety.tolerance_m;
    s.plan_options.motion.rrt_budget_s = config.rrt_budget_s;
  }
  return s;
}

/// What a method is scored against: an occupancy grid, points on its surface, the points that decide a collision,
/// and keypoints (grid frame).
struct Reference {
  std::vector<uint8_t> occupancy;
  std::vector<Vec3> surface;
  /// The surface a method is asked to recover (recall's side), when it is not the whole `surface` (the label's): of
  /// the true surface, the part seen from outside (Seen.hpp), as no scan sees a shoe's cavity under its vamp.
  /// Precision reads `surface`.
  std::optional<std::vector<Vec3>> recover;
  const std::vector<Vec3>& Recover() const { return recover ? *recover : surface; }
  std::vector<Vec3> solid;  ///< the label's occupied voxel centres; points spread densely over the true surface
  std::vector<Vec3> keypoints;
  std::vector<bool> valid;
};

/// A scan's truth, read once for its samples: the true surface densely sampled in the world frame.
struct ScanTruth {
  sim::ObjectTruth truth;
  std::vector<Vec3> dense;     ///< kDensePoints over the true mesh, world frame
  std::vector<bool> seen;      ///< for the first kGridSurfacePoints of `dense`: seen from outside (SeenFromAbove)
  std::vector<int> keypoint;   ///< for each of the dataset's keypoints, its index in the truth's (-1: absent)
  plan::Body body;             ///< the true mesh for FCL, world frame
};

/// About one point per 1.5 mm² of a mug's surface: the safety check's stand-in for the true solid.
constexpr int kDensePoints = 20000;

ScanTruth ReadScanTruth(const Setup& setup, const DatasetFile& file) {
  ScanTruth t{.truth = sim::ReadObjectTruth(setup.scans / file.scan)};
  t.dense = SampleSurface(t.truth.object_world, kDensePoints, 2);
  t.seen = SeenFromAbove(t.truth.object_world,
                         {t.dense.begin(), t.dense.begin() + std::min<size_t>(t.dense.size(), kGridSurfacePoints)});
  t.body.name = "truth";
  t.body.AddMesh("mesh", t.truth.object_world);
  for (const auto& name : setup.info.keypoint_names) {
    const auto it = std::find(t.truth.keypoint_names.begin(), t.truth.keypoint_names.end(), name);
    t.keypoint.push_back(it == t.truth.keypoint_names.end() ? -1 : static_cast<int>(it - t.truth.keypoint_names.begin()));
  }
  return t;
}

/// Sample `s` of a block: the label it is scored against, the truth when the scan has it, and what its frame saw.
struct SampleTruth {
  Reference label;
  std::vector<float> target;          ///< the model's training target, 0.5 on its surface
  std::optional<Reference> truth;
  std::vector<float> seen;            ///< 1 where the frame saw the object
  std::vector<Vec3> observed;         ///< the seen voxels' centres
  /// Where the planner finds the grid: by the frame's true pose in the simulator's world (whose table the planner's
  /// scene shares); without truth, the label's keypoints stood upright at the table's middle.
  Eigen::Isometry3d T_world_grid = Eigen::Isometry3d::Identity();
  const plan::Body* truth_body = nullptr;  ///< the true mesh (the scan's), which decides what really collides
  plan::Body label_body;                   ///< without truth, the label's surface decides, world frame
  const plan::Body& ReferenceBody() const { return truth_body ? *truth_body : label_body; }
};

bool InGrid(const Vec3& p, float extent) { return (p.array() >= 0.f).all() && (p.array() <= extent).all(); }

SampleTruth TruthOf(const Setup& setup, const SampleBlock& block, int s, const ScanTruth* scan_truth) {
  const int64_t cells = setup.cells;
  SampleTruth t;
  Reference& label = t.label;
  // The model's training target as the model's own output reads: the occupancy, or the distance as the logits of a
  // distance model (sigmoid 0.5 on the surface), so that --collision-threshold means the same margin for both.
  t.target.resize(cells);
  for (int64_t c = 0; c < cells; ++c) {
    t.target[c] = setup.distance
                      ? 1.f / (1.f + std::exp(-block.distance[s * cells + c] / static_cast<float>(setup.model.distance_per_logit_m)))
                      : static_cast<float>(block.occupancy[s * cells + c]);
  }
  label.occupancy.resize(cells);
  for (int64_t c = 0; c < cells; ++c) label.occupancy[c] = t.target[c] > 0.5f;
  const infer::SurfaceField field = infer::DecodeField(setup.model, t.target);
  label.surface = GridSurfacePoints(field.values.data(), setup.R, setup.voxel, field.level, field.outside);
  label.solid = Occupied(t.target, setup.R, setup.voxel);
  for (int q = 0; q < setup.K; ++q) {
    const float* p = block.keypoints_grid.data() + (int64_t(s) * setup.K + q) * 3;
    label.keypoints.emplace_back(p[0], p[1], p[2]);
    label.valid.push_back(block.keypoints_valid[int64_t(s) * setup.K + q] != 0);
  }
  t.seen.resize(cells);
  for (int64_t c = 0; c < cells; ++c) t.seen[c] = block.partial[s * cells + c] == 2;
  t.observed = Occupied(t.seen, setup.R, setup.voxel);
  if (!scan_truth) {
    if (setup.mug_keypoints) {
      const Eigen::Vector3d bottom = label.keypoints[0].cast<double>(), top = label.keypoints[1].cast<double>();
      Eigen::Isometry3d T_world_object = Eigen::Isometry3d::Identity();  // the label's mug, upright at the origin
      T_world_object.linear() = Eigen::Quaterniond::FromTwoVectors(top - bottom, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      T_world_object.translation() = -(T_world_object.linear() * bottom);
      t.T_world_grid = T_world_object;
      TriangleMesh mesh = MarchingCubesGrid(field.values, {setup.R, setup.R, setup.R}, setup.voxel, field.level, field.outside);
      mesh.Transform(t.T_world_grid.cast<float>());
      t.label_body.name = "label";
      t.label_body.AddMesh("mesh", mesh);
    }
    return t;
  }
  t.T_world_grid =
      scan_truth->truth.T_world_camera[block.frames[s]] * Eigen::Isometry3d(block.CameraFromGrid(s).cast<double>());
  t.truth_body = &scan_truth->body;
  const Eigen::Isometry3f T_grid_world = t.T_world_grid.inverse().cast<float>();
  Reference& truth = t.truth.emplace();
  TriangleMesh mesh = scan_truth->truth.object_world;
  mesh.Transform(T_grid_world);
  truth.occupancy = voxelize::SolidOccupancy(mesh, setup.spec);
  const float extent = static_cast<float>(setup.spec.extent_m);
  truth.recover.emplace();
  for (size_t i = 0; i < scan_truth->dense.size(); ++i) {
    const Vec3 p = T_grid_world * scan_truth->dense[i];
    truth.solid.push_back(p);
    // The first kGridSurfacePoints of the dense sample are themselves spread by area; scored inside the grid, what
    // the completer can answer for.
    if (i < static_cast<size_t>(kGridSurfacePoints) && InGrid(p, extent)) {
      truth.surface.push_back(p);
      if (scan_truth->seen[i]) truth.recover->push_back(p);
    }
  }
  for (int q = 0; q < setup.K; ++q) {
    const int index = scan_truth->keypoint[q];
    truth.keypoints.push_back(index >= 0 ? Vec3(T_grid_world * scan_truth->truth.keypoints_world[index].cast<float>()) : Vec3::Zero());
    truth.valid.push_back(index >= 0 && InGrid(truth.keypoints.back(), extent));
  }
  return t;
}

/// What one method says about one sample.
struct MethodAnswer {
  Method method;
  bool available = true;  ///< false: the pose baseline without a template
  Answer answer;
};

/// Each method's answer for grid `b` of `prediction`.
std::vector<MethodAnswer> Answers(const Setup& setup, const infer::GridPrediction& prediction, int b,
                                  const SampleTruth& truth, std::vector<float> fine) {
  const int64_t cells = setup.cells;
  Answer completer{.has_geometry = true, .has_keypoints = true};
  if (!fine.empty()) completer.fine = std::move(fine), completer.fine_resolution = setup.model.mesh_resolution;
  completer.threshold = setup.model.DecodeThreshold();
  completer.grid.assign(prediction.probabilities.begin() + b * cells, prediction.probabilities.begin() + (b + 1) * cells);
  for (int q = 0; q < setup.K; ++q) {
    const float* p = prediction.keypoints.data() + (int64_t(b) * setup.K + q) * 3;
    completer.keypoints.emplace_back(p[0], p[1], p[2]);
  }
  std::vector<MethodAnswer> answers;
  for (const Method m : setup.methods) {
    MethodAnswer a{.method = m};
    switch (m) {
      case Method::kCompleter: a.answer = completer, a.answer.distance = setup.distance; break;
      case Method::kVisible: a.answer = {true, truth.seen, false, {}}; break;
      case Method::kHull: a.answer = {true, HullOccupancy(truth.observed, setup.spec), false, {}}; break;
      case Method::kPoseTemplate: {
        a.available = setup.pose_template.ok;
        if (!a.available) break;
        const Eigen::Isometry3f T = PoseTemplate(setup.pose_template, completer.keypoints, truth.observed);
        TriangleMesh posed = setup.pose_template.mesh;
        posed.Transform(T);
        a.answer = {true, ToFloat(voxelize::SolidOccupancy(posed, setup.spec)), true, {}};
        for (const auto& k : setup.pose_template.keypoints) a.answer.keypoints.push_back(T * k);
        break;
      }
      case Method::kKeypoints: a.answer = {false, {}, true, completer.keypoints}; break;
      case Method::kLabels:
        a.answer = {true, truth.target, true, truth.label.keypoints, setup.distance};
        break;
    }
    answers.push_back(std::move(a));
  }
  return answers;
}

/// `answer`, whose decoded surface is `surface`, against `ref`.
void ScoreAgainst(const Setup& setup, const Answer& answer, const std::vector<Vec3>& surface, const Reference& ref,
                  ScoreSums& sums) {
  if (answer.has_geometry) {
    std::vector<uint8_t> binary(setup.cells);
    for (int64_t c = 0; c < setup.cells; ++c) binary[c] = answer.grid[c] > answer.threshold;
    sums.iou += OccupancyIoU(binary.data(), ref.occupancy.data(), setup.cells);
    const SurfaceComparison compared = CompareSurfaces(surface, ref.surface, ref.Recover(), kFscoreThresholdM);
    sums.fscore += compared.fscore;
    if (std::isfinite(compared.chamfer_m)) sums.chamfer += compared.chamfer_m, ++sums.chamfer_count;
    ++sums.geometry;
  }
  if (answer.has_keypoints) {
    for (int q = 0; q < setup.K; ++q) {
      if (!ref.valid[q]) continue;
      sums.keypoint_errors[q].push_back((answer.keypoints[q] - ref.keypoints[q]).norm());
    }
  }
}

/// A method's collision geometry as the planner gets it, grid frame: its field (a point decoder's finer one when there
/// is one) meshed at `threshold` (for a distance model, the logit of that probability), as infer meshes the bundle's
/// collision mesh; a 0/1 grid at 0.5, its voxels' faces.
TriangleMesh CollisionMesh(const Setup& setup, const Answer& answer, float threshold) {
  const bool fine = answer.fine_resolution > 0;
  const std::vector<float>& grid = fine ? answer.fine : answer.grid;
  const int R = fine ? answer.fine_resolution : setup.R;
  const float voxel = static_cast<float>(setup.info.extent_m / R);
  if (answer.distance) {
    const infer::SurfaceField field = infer::DecodeField(setup.model, grid, threshold);
    return MarchingCubesGrid(field.values, {R, R, R}, voxel, field.level, field.outside);
  }
  return MarchingCubesGrid(grid, {R, R, R}, voxel, threshold, 0.f);
}

/// Answer `m` scored into `a`: against the labels and the truth, then the safety experiment.
void Score(const Setup& setup, const EvalConfig& config, const SampleTruth& truth, const std::vector<MethodAnswer>& answers,
           size_t m, Accumulator& a) {
  const MethodAnswer& method = answers[m];
  if (!method.available) return;
  const Answer& answer = method.answer;
  std::vector<Vec3> surface;
  if (answer.has_geometry) {
    const bool fine = answer.fine_resolution > 0;
    const std::vector<float>& grid = fine ? answer.fine : answer.grid;
    const infer::SurfaceField field = answer.distance ? infer::DecodeField(setup.model, grid, answer.threshold)
                                                      : infer::SurfaceField{grid, answer.threshold, 0.f};
    const int R = fine ? answer.fine_resolution : setup.R;
    surface = GridSurfacePoints(field.values.data(), R, static_cast<float>(setup.info.extent_m / R), field.level,
                                field.outside);
  }
  if (method.method != Method::kLabels) ScoreAgainst(setup, answer, surface, truth.label, a.label);
  if (answer.has_geometry) {
    for (int64_t c = 0; c < setup.cells; ++c) {
      if (truth.seen[c] > 0.5f) ++a.seen, a.lost += answer.grid[c] < answer.threshold;
    }
  }
  if (truth.truth) ScoreAgainst(setup, answer, surface, *truth.truth, a.truth);
  // Safety: the planner places the mug with the method's own keypoints (geometry baselines use the completer's) and
  // its geometry (keypoints alone as spheres), and checks it with FCL along its path; the reference (the true mesh
  // where there is one) is checked on the same path. The point-in-holder test judges the same placements too.
  const Reference& ref = truth.truth ? *truth.truth : truth.label;
  if (!setup.task) return;
  for (const int q : setup.task_keypoints) {
    if (!ref.valid[q]) return;
  }
  const std::vector<Vec3>& keypoints = answer.has_keypoints ? answer.keypoints : answers[0].answer.keypoints;
  const plan::Task& task = *setup.task;
  plan::PlanObject object{.category = task.category, .keypoint_radius_m = config.safety.keypoint_radius_m};
  for (const int q : setup.task_keypoints) {
    object.keypoints.emplace_back(setup.info.keypoint_names[q], truth.T_world_grid * keypoints[q].cast<double>());
  }
  const bool completer = method.method == Method::kCompleter;
  if (answer.has_geometry) {
    object.mesh_world = CollisionMesh(setup, answer, completer ? setup.collision_threshold : 0.5f);
    object.mesh_world.Transform(truth.T_world_grid.cast<float>());
  }
  const bool holder_test = task.name == "mug_in_container";
  std::vector<Vec3> points;
  if (holder_test) {
    points = answer.has_geometry ? Occupied(answer.grid, setup.R, setup.voxel, setup.collision_threshold)
                                 : std::vector<Vec3>(keypoints.begin(), keypoints.begin() + 3);
  }
  const plan::PreparedObject prepared(std::move(object));  // one FCL tree for every holder
  for (size_t c = 0; c < setup.holders.size(); ++c) {
    const plan::CollisionScene& scene = setup.holders[c];
    const plan::PlanResult plan = plan::PlanPlacement(*setup.arm, scene, task, prepared, setup.plan_options);
    HolderSums& holder_sums = a.holders[c];
    ++holder_sums.cases;
    a.plan_ms.push_back(plan.total_ms);
    if (!plan.motion.ik_failure.empty()) {
      ++holder_sums.ik_failures;
      continue;
    }
    a.arm_collisions += plan.motion.arm_contact.has_value();
    a.gripper_collisions += plan.motion.gripper_contact.has_value();
    const bool said = plan.motion.object_contact.has_value();
    const bool real = plan::HeldContact(*setup.arm, scene, plan.motion, plan.grasp, truth.ReferenceBody(),
                                        config.safety.tolerance_m).has_value();
    holder_sums.predicted += said, holder_sums.collides += real;
    holder_sums.fn += !said && real, holder_sums.fp += said && !real;
    if (!holder_test) continue;
    // The point-in-holder test on the same placement: the points in the container's frame (floor at z = 0).
    SafetyConfig holder = config.safety;
    holder.radius_m = config.container_radii_m[c];
    const Eigen::Isometry3f T_container_grid =
        (scene.scene().Frame(task.frame).inverse() * plan.action.action * truth.T_world_grid).cast<float>();
    SafetyConfig reference = holder;
    if (truth.truth) reference.min_points = 1;  // the true surface: any point of it in the wall
    const bool holder_real = Collides(ref.solid, T_container_grid, 0.0, reference);
    if (!answer.has_geometry) holder.min_points = 1;  // any keypoint's sphere
    const bool holder_said = Collides(points, T_container_grid, answer.has_geometry ? 0.0 : holder.keypoint_radius_m, holder);
    a.holder_collides += holder_real, a.holder_fn += !holder_said && holder_real, a.holder_fp += holder_said && !holder_real;
  }
}

EvalResult Summarise(const Setup& setup, const EvalConfig& config, const std::vector<Accumulator>& acc, int done,
                     std::vector<ScanResult> scans) {
  EvalResult result;
  result.scans = std::move(scans);
  result.split = config.split;
  result.safety_task = setup.task ? setup.task->name : "";
  result.samples = done;
  result.against_truth = setup.truth;
  result.keypoint_names = setup.info.keypoint_names;
  result.template_instance = setup.pose_template.instance;
  result.decode_threshold = setup.model.DecodeThreshold();
  result.collision_threshold = setup.collision_threshold;
  std::vector<double> plan_ms;
  for (size_t m = 0; m < setup.methods.size(); ++m) {
    const Accumulator& a = acc[m];
    MethodResult r;
    r.method = MethodName(setup.methods[m]);
    r.samples = done;
    r.label = a.label.Summary(), r.truth = a.truth.Summary();
    r.observed_lost = a.seen ? static_cast<double>(a.lost) / a.seen : kNaN;
    HolderSums total;
    for (const HolderSums& sums : a.holders) total.Add(sums);
    r.safety_cases = total.cases, r.predicted_collisions = total.predicted, r.true_collisions = total.collides;
    r.false_negatives = total.fn, r.false_positives = total.fp;
    r.ik_failures = total.ik_failures, r.arm_collisions = a.arm_collisions, r.gripper_collisions = a.gripper_collisions;
    r.holder_true_collisions = a.holder_collides, r.holder_false_negatives = a.holder_fn;
    r.holder_false_positives = a.holder_fp;
    for (size_t h = 0; h < a.holders.size(); ++h) {
      const HolderSums& sums = a.holders[h];
      r.per_holder.push_back({.size_m = setup.holder_sizes_m[h], .cases = sums.cases, .ik_failures = sums.ik_failures,
                              .true_collisions = sums.collides, .false_negatives = sums.fn,
                              .false_positives = sums.fp});
    }
    result.methods.push_back(r);
    plan_ms.insert(plan_ms.end(), a.plan_ms.begin(), a.plan_ms.end());
  }
  if (!plan_ms.empty()) result.plan_ms_median = Median(plan_ms);
  return result;
}

}  // namespace

EvalResult Evaluate(const EvalConfig& config, const ProgressCallback& progress) {
  config.Validate();
  const infer::Perceiver perceiver(config.model, {.threads = config.threads, .keep_observed = config.keep_observed});
  const Setup setup = Prepare(config, perceiver.info());
  std::vector<Accumulator> acc(setup.methods.size(), setup.empty);
  std::vector<ScanResult> scans;
  int done = 0;
  for (const DatasetFile& file : EvaluatedFiles(setup, config.split)) {
    if (done >= setup.total) break;
    const SampleBlock block = ReadSampleFile(setup.info, file);
    Accumulator completer = setup.empty;  // this scan's, for its ScanResult
    const int first = done;
    std::optional<ScanTruth> scan_truth;
    if (setup.truth) {
      scan_truth = ReadScanTruth(setup, file);
      for (const int frame : block.frames) {
        if (frame < 0 || frame >= static_cast<int>(scan_truth->truth.T_world_camera.size())) {
          throw InputError(setup.scans / file.scan / "truth" / "poses.txt", frame, "no true pose for this sample's frame");
        }
      }
    }
    const int n = std::min(block.count, setup.total - done);
    for (int start = 0; start < n; start += 8) {
      const int count = std::min(8, n - start);
      const std::vector<uint8_t> partial(block.partial.begin() + start * setup.cells,
                                         block.partial.begin() + (start + count) * setup.cells);
      const infer::GridPrediction prediction = perceiver.Predict(partial, count);
      std::vector<std::vector<float>> fine(count);  // a point decoder's field on its mesh grid
      if (setup.model.decoder == "points") {
        for (int b = 0; b < count; ++b) {
          fine[b] = perceiver.PredictField({partial.begin() + b * setup.cells, partial.begin() + (b + 1) * setup.cells},
                                           setup.model.mesh_resolution);
        }
      }
      std::vector<std::vector<Accumulator>> per(count, std::vector<Accumulator>(setup.methods.size(), setup.empty));
      ParallelForEach(count, setup.threads, [&](int b) {
        const SampleTruth truth = TruthOf(setup, block, start + b, scan_truth ? &*scan_truth : nullptr);
        const std::vector<MethodAnswer> answers = Answers(setup, prediction, b, truth, std::move(fine[b]));
        for (size_t m = 0; m < setup.methods.size(); ++m) Score(setup, config, truth, answers, m, per[b][m]);
      });
      for (int b = 0; b < count; ++b) {
        for (size_t m = 0; m < setup.methods.size(); ++m) acc[m].Add(per[b][m]);
        completer.Add(per[b][0]);
      }
      done += count;
      if (progress) progress(done, setup.total);
    }
    scans.push_back({file.scan, done - first, completer.label.Summary(), completer.truth.Summary()});
  }
  return Summarise(setup, config, acc, done, std::move(scans));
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

namespace {
nlohmann::json ScoresJson(const Scores& s, const std::vector<std::string>& names) {
  nlohmann::json keypoints = nlohmann::json::object();
  nlohmann::json medians = nlohmann::json::object();
  for (size_t q = 0; q < names.size(); ++q) {
    keypoints[names[q]] = Number(s.keypoint_mm[q]), medians[names[q]] = Number(s.keypoint_median_mm[q]);
  }
  return {{"fscore_5mm", Number(s.fscore)}, {"chamfer_mm", Number(s.chamfer_mm)}, {"iou", Number(s.iou)},
          {"keypoint_mm", keypoints}, {"keypoint_median_mm", medians}};
}
}  // namespace

std::string EvalResult::Json() const {
  nlohmann::json out = {{"split", split},
                        {"samples", samples},
                        {"keypoint_names", keypoint_names},
                        {"template_instance", template_instance},
                        {"fscore_threshold_mm", 1e3 * kFscoreThresholdM},
                        {"decode_threshold", decode_threshold},
                        {"collision_threshold", collision_threshold},
                        {"against_truth", against_truth},
                        {"safety_task", safety_task},
                        {"safety_judged_by", against_truth ? "truth" : "label"},
                        {"safety_decided_by", "keyshape plan (FCL along the planned path)"}};
  nlohmann::json per_scan = nlohmann::json::array();
  for (const ScanResult& r : scans) {
    per_scan.push_back({{"scan", r.scan},
                        {"samples", r.samples},
                        {"label", ScoresJson(r.label, keypoint_names)},
                        {"truth", against_truth ? ScoresJson(r.truth, keypoint_names) : nlohmann::json(nullptr)}});
  }
  out["per_scan"] = per_scan;
  nlohmann::json list = nlohmann::json::array();
  for (const auto& m : methods) {
    nlohmann::json per_holder = nlohmann::json::array();
    const char* size = safety_task == "mug_in_container" ? "container_radius_mm" : "slot_width_mm";
    for (const HolderResult& h : m.per_holder) {
      per_holder.push_back({{size, 1e3 * h.size_m},
                            {"cases", h.cases},
                            {"ik_failures", h.ik_failures},
                            {"true_collisions", h.true_collisions},
                            {"false_negatives", h.false_negatives},
                            {"false_positives", h.false_positives}});
    }
    list.push_back({{"method", m.method},
                    {"label", ScoresJson(m.label, keypoint_names)},
                    {"truth", against_truth ? ScoresJson(m.truth, keypoint_names) : nlohmann::json(nullptr)},
                    {"observed_lost", Number(m.observed_lost)},
                    {"safety",
                     {{"cases", m.safety_cases},
                      {"predicted_collisions", m.predicted_collisions},
                      {"true_collisions", m.true_collisions},
                      {"false_negatives", m.false_negatives},
                      {"false_positives", m.false_positives},
                      {"false_negative_rate", Number(m.FalseNegativeRate())},
                      {"false_positive_rate", Number(m.FalsePositiveRate())},
                      {"ik_failures", m.ik_failures},
                      {"arm_collisions", m.arm_collisions},
                      {"gripper_collisions", m.gripper_collisions},
                      {"per_holder", per_holder},
                      {"holder_test",
                       safety_task != "mug_in_container"
                           ? nlohmann::json(nullptr)
                           : nlohmann::json{{"true_collisions", m.holder_true_collisions},
                                            {"false_negatives", m.holder_false_negatives},
                                            {"false_positives", m.holder_false_positives},
                                            {"false_negative_rate", Number(m.HolderFalseNegativeRate())}}}}}});
  }
  out["methods"] = list;
  return out.dump(2) + "\n";
}

std::vector<ResultTable> EvalResult::Tables() const {
  const bool holder_test = safety_task == "mug_in_container";
  const auto table = [&](bool truth, bool safety) {
    ResultTable t;
    t.header = {"method", "F@5mm", "Chamfer mm", "IoU"};
    for (const auto& k : keypoint_names) t.header.push_back(k + " mm (mean / median)");
    if (safety) {
      t.header.insert(t.header.end(), {"seen centres outside", "false negatives", "false positives"});
      if (holder_test) t.header.push_back("holder test FN");
      t.header.push_back("IK failures / arm / gripper");
    }
    for (const auto& m : methods) {
      const Scores& s = truth ? m.truth : m.label;
      const auto finite = [](double x) { return std::isfinite(x); };
      if (!finite(s.fscore) && std::none_of(s.keypoint_mm.begin(), s.keypoint_mm.end(), finite)) {
        continue;  // not scored against this reference (the labels against themselves)
      }
      std::vector<std::string> row = {m.method, Cell(s.fscore, "%.3f"), Cell(s.chamfer_mm, "%.2f"), Cell(s.iou, "%.3f")};
      for (size_t q = 0; q < s.keypoint_mm.size(); ++q) {
        row.push_back(std::isfinite(s.keypoint_mm[q]) ? Cell(s.keypoint_mm[q], "%.1f") + " / " +
                                                            Cell(s.keypoint_median_mm[q], "%.1f")
                                                      : "-");
      }
      if (safety) {
        row.push_back(Cell(100 * m.observed_lost, "%.1f %%"));
        row.push_back(Cell(100 * m.FalseNegativeRate(), "%.0f %%") + " (" + std::to_string(m.false_negatives) + "/" +
                      std::to_string(m.true_collisions) + ")");
        row.push_back(Cell(100 * m.FalsePositiveRate(), "%.0f %%") + " (" + std::to_string(m.false_positives) + "/" +
                      std::to_string(m.Planned() - m.true_collisions) + ")");
        if (holder_test) {
          row.push_back(Cell(100 * m.HolderFalseNegativeRate(), "%.0f %%") + " (" +
                        std::to_string(m.holder_false_negatives) + "/" + std::to_string(m.holder_true_collisions) + ")");
        }
        row.push_back(std::to_string(m.ik_failures) + " / " + std::to_string(m.arm_collisions) + " / " +
                      std::to_string(m.gripper_collisions));
      }
      t.rows.push_back(std::move(row));
    }
    return t;
  };
  std::vector<ResultTable> out;
  if (against_truth) {
    out.push_back(table(true, !safety_task.empty()));
    out.back().title = "Against the simulator's truth (its mesh and keypoints placed by each frame's true pose); "
                       "safety (" + (safety_task.empty() ? std::string("none for this category") : safety_task) +
                       "): the planner's FCL check decides, the true mesh on the same path decides what really "
                       "collides";
  }
  out.push_back(table(false, !against_truth && !safety_task.empty()));
  out.back().title = against_truth ? "Against the labels (the dataset's own target, as the model learnt it: occupancy, or the "
                                     "distance target decoded at 0; and keypoints, which have errors)"
                                   : "Against the labels (the dataset's own occupancy and keypoints: the scans have no "
                                     "truth/); safety: the label occupancy decides what really collides";
  return out;
}

std::string EvalResult::Table() const {
  std::ostringstream s;
  for (const ResultTable& t : Tables()) {
    s << t.title << "\n\n|";
    for (const auto& h : t.header) s << " " << h << " |";
    s << "\n|";
    for (size_t c = 0; c < t.header.size(); ++c) s << "---|";
    s << "\n";
    for (const auto& row : t.rows) {
      s << "|";
      for (const auto& cell : row) s << " " << cell << " |";
      s << "\n";
    }
    s << "\n";
  }
  return s.str();
}

}  // namespace keyshape::eval
