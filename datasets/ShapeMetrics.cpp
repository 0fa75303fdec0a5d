#include "datasets/ShapeMetrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "datasets/MarchingCubes.hpp"

namespace keyshape {

double OccupancyIoU(const uint8_t* a, const uint8_t* b, int64_t n) {
  int64_t both = 0, either = 0;
  for (int64_t i = 0; i < n; ++i) {
    const bool x = a[i] != 0, y = b[i] != 0;
    both += x && y, either += x || y;
  }
  return either ? static_cast<double>(both) / static_cast<double>(either) : 1.0;
}

std::vector<Eigen::Vector3f> SampleSurface(const TriangleMesh& mesh, int count, uint64_t seed) {
  std::vector<double> cumulative;
  double total = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    total += 0.5 * static_cast<double>((b - a).cross(c - a).norm());
    cumulative.push_back(total);
  }
  std::vector<Eigen::Vector3f> out;
  if (!(total > 0) || count <= 0) return out;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  out.reserve(count);
  for (int n = 0; n < count; ++n) {
    const size_t i = std::min(cumulative.size() - 1, static_cast<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(),
                                                                                         uniform(rng) * total) -
                                                                        cumulative.begin()));
    const auto& t = mesh.triangles[i];
    double u = uniform(rng), v = uniform(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3f &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    out.push_back(a + static_cast<float>(u) * (b - a) + static_cast<float>(v) * (c - a));
  }
  return out;
}

std::vector<Eigen::Vector3f> GridSurfacePoints(const float* values, int R, float voxel_m, float level, float outside) {
  const std::vector<float> grid(values, values + int64_t(R) * R * R);
  return SampleSurface(MarchingCubesGrid(grid, {R, R, R}, voxel_m, level, outside), kGridSurfacePoints, 0);
}

namespace {

/// An exact k-d tree over `points`, implicit in one array of them in tree order: the range [lo, hi) splits at its
/// middle element along the axis of the range's widest spread; ranges of kLeaf points or fewer are searched point by
/// point. The points are copied in that order, so a leaf is read from contiguous memory (one comparison of 20,000
/// surface points a side: 17 ms, 20 ms through an index array, Open3D 31 ms; tools/bench/metrics_vs_open3d.py).
class KdTree {
 public:
  explicit KdTree(const std::vector<Eigen::Vector3f>& points) : order_(points.size()), axis_(points.size(), 0) {
    for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
    Build(points, 0, static_cast<int>(order_.size()));
    sorted_.reserve(points.size());
    for (const int i : order_) sorted_.push_back(points[i]);
  }

  /// The nearest point's index and distance; among equally near points the lowest index.
  std::pair<int, float> Nearest(const Eigen::Vector3f& query) const {
    Search search{query};
    Eigen::Vector3f offsets = Eigen::Vector3f::Zero();
    Visit(0, static_cast<int>(order_.size()), search, 0.f, offsets);
    return {search.at < 0 ? -1 : order_[search.at], std::sqrt(search.squared)};
  }

 private:
  static constexpr int kLeaf = 8;
  struct Search {
    Eigen::Vector3f query;
    float squared = std::numeric_limits<float>::infinity();
    int at = -1;  ///< the nearest so far: its place in tree order
  };

  void Build(const std::vector<Eigen::Vector3f>& points, int lo, int hi) {
    if (hi - lo <= kLeaf) return;
    Eigen::AlignedBox3f box;
    for (int i = lo; i < hi; ++i) box.extend(points[order_[i]]);
    int axis = 0;
    box.sizes().maxCoeff(&axis);
    const int mid = (lo + hi) / 2;
    std::nth_element(order_.begin() + lo, order_.begin() + mid, order_.begin() + hi,
                     [&](int a, int b) { return points[a][axis] < points[b][axis]; });
    axis_[mid] = static_cast<uint8_t>(axis);
    Build(points, lo, mid);
    Build(points, mid + 1, hi);
  }

  void Consider(int at, Search& s) const {
    const float d = (sorted_[at] - s.query).squaredNorm();
    if (d < s.squared || (d == s.squared && s.at >= 0 && order_[at] < order_[s.at])) s.squared = d, s.at = at;
  }

  /// `box_squared`: the squared distance from the query to the range's region, from `offsets`, its distance to the
  /// region along each axis (the splits on the way down: Arya and Mount's incremental distance).
  void Visit(int lo, int hi, Search& s, float box_squared, Eigen::Vector3f& offsets) const {
    if (hi - lo <= kLeaf) {
      for (int i = lo; i < hi; ++i) Consider(i, s);
      return;
    }
    const int mid = (lo + hi) / 2, axis = axis_[mid];
    Consider(mid, s);
    const float offset = s.query[axis] - sorted_[mid][axis];
    // The near side first; the far side only if its region is no farther than the best so far (as near: a tie
    // there may have a lower index).
    if (offset < 0) {
      Visit(lo, mid, s, box_squared, offsets);
    } else {
      Visit(mid + 1, hi, s, box_squared, offsets);
    }
    const float previous = offsets[axis];
    const float far_squared = box_squared - previous * previous + offset * offset;
    if (far_squared <= s.squared) {
      offsets[axis] = offset;
      if (offset < 0) {
        Visit(mid + 1, hi, s, far_squared, offsets);
      } else {
        Visit(lo, mid, s, far_squared, offsets);
      }
      offsets[axis] = previous;
    }
  }

  std::vector<int> order_;               ///< tree order -> the point's index
  std::vector<uint8_t> axis_;            ///< per range middle: its split axis
  std::vector<Eigen::Vector3f> sorted_;  ///< the points in tree order
};

/// The nearest of `points` to each query: distances, and indices when `indices` is given.
std::vector<float> Nearest(const std::vector<Eigen::Vector3f>& queries, const std::vector<Eigen::Vector3f>& points,
                           std::vector<int>* indices) {
  std::vector<float> out(queries.size(), std::numeric_limits<float>::infinity());
  if (indices) indices->assign(queries.size(), -1);
  if (points.empty()) return out;
  const KdTree tree(points);
  for (size_t q = 0; q < queries.size(); ++q) {
    const auto [index, distance] = tree.Nearest(queries[q]);
    out[q] = distance;
    if (indices) (*indices)[q] = index;
  }
  return out;
}

}  // namespace

std::vector<float> NearestDistances(const std::vector<Eigen::Vector3f>& queries,
                                    const std::vector<Eigen::Vector3f>& points) {
  return Nearest(queries, points, nullptr);
}

std::vector<int> NearestIndices(const std::vector<Eigen::Vector3f>& queries, const std::vector<Eigen::Vector3f>& points) {
  std::vector<int> indices;
  Nearest(queries, points, &indices);
  return indices;
}

SurfaceComparison CompareSurfaces(const std::vector<Eigen::Vector3f>& predicted,
                                  const std::vector<Eigen::Vector3f>& truth, double threshold_m) {
  return CompareSurfaces(predicted, truth, truth, threshold_m);
}

SurfaceComparison CompareSurfaces(const std::vector<Eigen::Vector3f>& predicted,
                                  const std::vector<Eigen::Vector3f>& truth,
                                  const std::vector<Eigen::Vector3f>& truth_to_recover, double threshold_m) {
  SurfaceComparison out;
  if (predicted.empty() || truth.empty() || truth_to_recover.empty()) {
    const bool both_empty = predicted.empty() && truth_to_recover.empty();
    out.chamfer_m = both_empty ? 0.0 : std::numeric_limits<double>::infinity();
    out.precision = out.recall = out.fscore = both_empty ? 1.0 : 0.0;
    return out;
  }
  const auto to_truth = NearestDistances(predicted, truth);
  const auto to_predicted = NearestDistances(truth_to_recover, predicted);
  double sum_a = 0, sum_b = 0;
  int near_a = 0, near_b = 0;
  for (const float d : to_truth) sum_a += d, near_a += d <= threshold_m;
  for (const float d : to_predicted) sum_b += d, near_b += d <= threshold_m;
  out.chamfer_m = 0.5 * (sum_a / static_cast<double>(to_truth.size()) + sum_b / static_cast<double>(to_predicted.size()));
  out.precision = static_cast<double>(near_a) / static_cast<double>(to_truth.size());
  out.recall = static_cast<double>(near_b) / static_cast<double>(to_predicted.size());
  out.fscore = out.precision + out.recall > 0 ? 2 * out.precision * out.recall / (out.precision + out.recall) : 0.0;
  return out;
}

}  // namespace keyshape
