#pragma once
/// Shape completion metrics as the literature reports them: occupancy IoU, and between two surfaces the Chamfer
/// distance and the F-score at a distance threshold (precision: predicted points near the truth; recall: true points
/// near the prediction), on points spread evenly over the surfaces.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "datasets/Mesh.hpp"

namespace keyshape {

/// |a and b| / |a or b| over `n` cells (non-zero = occupied); 1 when both are empty.
double OccupancyIoU(const uint8_t* a, const uint8_t* b, int64_t n);

/// `count` points spread over `mesh` by area, the same points for the same mesh and seed; none for an empty mesh.
std::vector<Eigen::Vector3f> SampleSurface(const TriangleMesh& mesh, int count, uint64_t seed = 0);

/// The surface the completion metrics compare (training's validation and eval alike): marching cubes of an [R, R, R]
/// grid of occupancy (probabilities or 0/1, C order) at 0.5 (or of another field at `level`), voxels of `voxel_m`, as
/// kGridSurfacePoints points spread by area (seed 0), in the grid frame. So many that the sampling itself costs
/// little: two samplings of one shoe's surface (0.15 m^2) score F@5mm 0.93 and Chamfer 2.5 mm against each other at
/// 2,000 points, 1.00 and 1.25 mm at 20,000; a label mesh against its true shoe 0.69 at 2,000 and 0.89 at 20,000,
/// where 100,000 give 0.90 (docs/evaluation.md).
inline constexpr int kGridSurfacePoints = 20000;
inline constexpr double kFscoreThresholdM = 0.005;  ///< the F-score's distance threshold
std::vector<Eigen::Vector3f> GridSurfacePoints(const float* values, int R, float voxel_m, float level = 0.5f,
                                               float outside = 0.f);

/// For each of `queries`, the distance to the nearest of `points` (infinity when `points` is empty).
std::vector<float> NearestDistances(const std::vector<Eigen::Vector3f>& queries,
                                    const std::vector<Eigen::Vector3f>& points);

/// For each of `queries`, the index of the nearest of `points` (-1 when `points` is empty).
std::vector<int> NearestIndices(const std::vector<Eigen::Vector3f>& queries, const std::vector<Eigen::Vector3f>& points);

struct SurfaceComparison {
  double chamfer_m = 0;  ///< mean of the two directions' mean nearest distances; infinity when a side is empty
  double precision = 0, recall = 0, fscore = 0;
};

SurfaceComparison CompareSurfaces(const std::vector<Eigen::Vector3f>& predicted,
                                  const std::vector<Eigen::Vector3f>& truth, double threshold_m);

/// As above, with precision and the predicted side of the Chamfer distance against `truth` and recall and the true
/// side against `truth_to_recover`, the part of the true surface a method is asked to find (eval: the part seen from
/// outside, tools/eval/Seen.hpp). A predicted point on hidden true surface is right; hidden surface left out is not
/// missed.
SurfaceComparison CompareSurfaces(const std::vector<Eigen::Vector3f>& predicted,
                                  const std::vector<Eigen::Vector3f>& truth,
                                  const std::vector<Eigen::Vector3f>& truth_to_recover, double threshold_m);

}  // namespace keyshape
