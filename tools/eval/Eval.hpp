#pragma once
/// `keyshape eval`: the completer against the baselines on a dataset split, and the safety experiment of kPAM-SC's
/// Table II (placing a mug upright in a tight container, or a shoe in a shelf's slot, checked for collision with each
/// method's geometry and with the true geometry). This header does not include LibTorch.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Progress.hpp"

namespace keyshape::eval {

/// The container of the safety experiment, in its own frame (z up, floor at z = 0): an open cylinder of inner radius
/// radius_m about the z axis, walls up to wall_height_m (a mug's holder: the handle must fit too, whichever way it
/// turns). The kPAM action (PlaceAction) puts the mug's bottom keypoint at (0, 0, clearance_m) with its bottom-to-top
/// axis along +z (the handle turned towards +x), reached by lowering the mug straight down into the holder. A
/// geometry collides when at least min_points of its points end up more than tolerance_m into the wall below its rim
/// (lowered vertically, a point that ends below the rim inside the wall has swept through the rim). The floor is not
/// checked: the mug is lowered until it rests on it. Keypoints-only checks its keypoints as spheres of
/// keypoint_radius_m. Geometry is the occupied voxel centres: probabilities above threshold.
/// The collision threshold of models without a val-chosen margin: the largest of 0.5, 0.3, 0.2, 0.15, 0.1 with at
/// most 5 % false negatives on the val split of the 100-scan mug dataset (docs/evaluation.md).
inline constexpr float kDefaultCollisionThreshold = 0.2f;

struct SafetyConfig {
  double radius_m = 0.08;
  double wall_height_m = 0.06;
  double clearance_m = 0.005;
  double tolerance_m = 0.002;
  double keypoint_radius_m = 0.01;
  /// The completer's probability above which a voxel is checked. 0: the model's collision geometry, its decoded
  /// surface moved out by the collision margin that export chose on the val split (ModelInfo::CollisionThreshold),
  /// or kDefaultCollisionThreshold for a model without a margin.
  float threshold = 0.f;
  int min_points = 1;      ///< a geometry collides when at least this many of its points do
};

/// The kPAM action of SafetyConfig for mug keypoints (bottom, top, handle; any frame): the rigid motion from that
/// frame to the container's.
Eigen::Isometry3f PlaceAction(const std::vector<Eigen::Vector3f>& keypoints, const SafetyConfig& config);

/// Whether `points` moved by `action` collide with the container of `config` (each point padded by radius_m).
bool Collides(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3f& action, double radius_m,
              const SafetyConfig& config);

struct EvalConfig {
  std::filesystem::path model, dataset;
  /// The scans the dataset was built from (empty: DS/../scans, where `dataset build` and the demo put them). When
  /// every evaluated scan has truth/ (simulated scans), each method is also scored against the true mesh and
  /// keypoints, and the safety experiment's "really collides" is decided by the true mesh.
  std::filesystem::path scans;
  std::string split = "test";
  bool baselines = false;  ///< also visible-only, convex hull and 6-DoF pose + template (and keypoints-only for safety)
  int max_samples = 0;     ///< > 0: the first this many samples of the split
  int threads = 0;
  bool keep_observed = false;  ///< infer::PerceiveConfig::keep_observed for the completer
  SafetyConfig safety;  ///< its radius_m is replaced by each of container_radii_m in turn
  /// The safety experiment places every sample in each of these holders (a case per sample and holder): the mugs'
  /// reach from their axis (body radius plus handle) is 65-100 mm, so no one size tells the methods apart.
  std::vector<double> container_radii_m = {0.070, 0.075, 0.080, 0.085, 0.090, 0.095};
  /// Shoes go into the shelf's slot (shoe_on_shelf) between walls this far apart, each sample into each: the shoes'
  /// ball width is 73-134 mm (docs/evaluation.md).
  std::vector<double> slot_widths_m = {0.090, 0.100, 0.110, 0.120, 0.130, 0.140};
  /// RRT-Connect's budget per placement when the transfer's straight line collides (keyshape plan's --rrt-budget).
  double rrt_budget_s = 0.5;
  void Validate() const;
};

/// A method's geometry and keypoints against one reference (the labels, or the truth); NaN where it has none.
struct Scores {
  double fscore = 0, chamfer_mm = 0, iou = 0;  ///< means over samples
  std::vector<double> keypoint_mm;             ///< per keypoint, mean over valid ones
  std::vector<double> keypoint_median_mm;      ///< per keypoint, median over valid ones
};

/// One holder's share of the safety experiment: the mug container of this radius, or the shelf slot of this width.
struct HolderResult {
  double size_m = 0;
  int cases = 0, ik_failures = 0, true_collisions = 0, false_negatives = 0, false_positives = 0;
};

struct MethodResult {
  std::string method;
  int samples = 0;
  /// Against the dataset's labels: the label occupancy and keypoints (a product of keyshape, with its errors).
  Scores label;
  /// Against the simulator's truth: its mesh and keypoints placed in each sample's grid by the frame's true pose.
  /// NaN throughout when the scans have no truth.
  Scores truth;
  /// The share of the voxels the frame saw occupied whose centre the method decodes as free (below 0.5). For
  /// occupancy, what it lost of what was seen; for the distance target a seen voxel's centre may lie up to 0.87
  /// voxel off the surface that crosses it, so the target itself has such centres. NaN without geometry.
  double observed_lost = 0;
  /// The safety experiment, decided by the planner (tools/plan): each case is one placement the planner made with the
  /// method's keypoints and geometry, checked with FCL along its path; the reference is checked on the same path.
  /// Cases with an IK failure have no path and are counted apart from the collisions.
  int safety_cases = 0, predicted_collisions = 0, true_collisions = 0;
  int false_negatives = 0;                     ///< says collision-free, the reference collides
  int false_positives = 0;                     ///< says it collides, the reference is free
  int ik_failures = 0;                         ///< no path: a waypoint out of the arm's reach
  int arm_collisions = 0, gripper_collisions = 0;  ///< the arm's capsules or the gripper met the scene on the path
  /// The point-in-holder test (Collides) on the same placements, for comparison.
  int holder_true_collisions = 0, holder_false_negatives = 0, holder_false_positives = 0;
  std::vector<HolderResult> per_holder;         ///< the same counts per holder, in EvalConfig's order
  int Planned() const { return safety_cases - ik_failures; }
  double FalseNegativeRate() const;            ///< of the cases where the reference collides
  double FalsePositiveRate() const;            ///< of the planned cases where the reference is free
  double HolderFalseNegativeRate() const;      ///< the holder test's, of the cases where its reference collides
};

/// The completer's scores on one scan's samples (its instance): how they spread over the split.
struct ScanResult {
  std::string scan;
  int samples = 0;
  Scores label, truth;  ///< truth: NaN throughout without truth
};

/// One table of results, as text cells (Markdown for the terminal and docs, HTML for the demo's report).
struct ResultTable {
  std::string title;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

struct EvalResult {
  std::string split;
  int samples = 0;
  bool against_truth = false;  ///< every sample was also scored against the truth; safety was judged by it
  /// The safety experiment's task: mug_in_container (mugs), shoe_on_shelf (shoes), or empty: none (another category,
  /// or its keypoints missing).
  std::string safety_task;
  std::vector<std::string> keypoint_names;
  std::vector<MethodResult> methods;
  std::vector<ScanResult> scans;  ///< the completer per scan, in the dataset's order
  std::string template_instance;  ///< the pose baseline's template
  float decode_threshold = 0.5f;     ///< the completer's surface probability (the model's decode level)
  float collision_threshold = 0.f;   ///< the completer's geometry in the safety experiment
  /// One placement of the safety experiment (action, grasp, IK, path, checks), median: printed by keyshape eval, not
  /// in metrics.json, which holds the same numbers whenever it is rerun.
  double plan_ms_median = 0;
  std::string Json() const;       ///< metrics.json
  /// Against the truth (with the safety experiment) when there is truth, then against the labels.
  std::vector<ResultTable> Tables() const;
  std::string Table() const;      ///< Tables() in Markdown, as docs/evaluation.md shows them
};

/// Runs the evaluation. Throws InputError for a bad model or dataset, or a split without samples, or damaged truth.
EvalResult Evaluate(const EvalConfig& config, const ProgressCallback& progress = {});

}  // namespace keyshape::eval
