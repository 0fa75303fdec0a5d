#pragma once
/// The inference library a planner links: load a keyshape model.pt, and from one RGBD frame of an object (its depth,
/// its mask or none, the intrinsics and T_world_camera) get the hybrid representation of kPAM-SC in the world frame:
/// the completed occupancy (probabilities in the frame's grid), its surface mesh, the occupied voxel centres, and the
/// semantic keypoints, with timings. LibTorch stays inside the library: this header includes none of it.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Mesh.hpp"
#include "infer/ModelInfo.hpp"

namespace keyshape::infer {

struct PerceiveConfig {
  int threads = 0;            ///< LibTorch's threads (0: one per core); set when the model is loaded
  /// Occupancy probability above which a cell is the object's; 0: the model's decode level, chosen on its val split
  /// (ModelInfo::DecodeThreshold, 0.5 for models without one).
  float threshold = 0.f;
  int min_visible_px = 200;   ///< fewer object pixels with depth: the frame is refused (voxelize leaves it out)
  double max_depth_m = 2.0;   ///< automatic segmentation: readings beyond are ignored
  /// A union at decode time: a voxel the frame saw occupied is decoded as the object's, whatever the network says
  /// (its probability raised to at least kObservedProbability). Off by default: it fattens the seen side by up to a
  /// voxel, and on the demo's test split it cost F@5mm 0.69 -> 0.56 against the truth (docs/evaluation.md).
  bool keep_observed = false;
};

/// The probability keep_observed gives a voxel seen occupied: above every threshold in use (0.5 and below), and for
/// a distance model (logits 6 a truncation) a surface about a millimetre outside its centre at R=32, 0.24 m.
inline constexpr float kObservedProbability = 0.6f;

struct Keypoint {
  std::string name;
  Eigen::Vector3d world = Eigen::Vector3d::Zero();
  Eigen::Vector3d grid = Eigen::Vector3d::Zero();
  double valid_probability = 0;  ///< the model's belief that the keypoint lies inside the grid
};

struct Timings {
  double segment_ms = 0, grid_ms = 0, network_ms = 0, mesh_ms = 0, total_ms = 0;
};

struct Perception {
  int resolution = 0;   ///< of the decoded field: the model's grid, or a point decoder's mesh_resolution
  double voxel_m = 0;   ///< the decoded field's cells
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_camera_grid = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_grid = Eigen::Isometry3d::Identity();
  cv::Mat mask;                               ///< CV_8UC1, the object's pixels (given or segmented)
  int visible_px = 0;
  std::vector<uint8_t> partial;               ///< [R, R, R] the model's input (its grid): 0 unknown, 1 free, 2 occupied
  std::vector<float> probabilities;           ///< [resolution^3] the decoded field's occupancy probabilities
  float threshold = 0.5f;                     ///< the probability of the decoded surface
  TriangleMesh mesh_world;                    ///< marching cubes of the probabilities at the threshold
  /// The collision geometry: the surface moved out by the model's collision margin (marching cubes at
  /// collision_threshold); empty for models without a margin, whose collision geometry is mesh_world.
  float collision_threshold = 0.5f;
  TriangleMesh collision_mesh_world;
  std::vector<Eigen::Vector3f> occupied_world;  ///< centres of the cells above the threshold
  std::vector<Keypoint> keypoints;
  Timings timings;
};

/// Grids through the network at once: probabilities [n, R, R, R], keypoints [n, K, 3] (grid frame, metres),
/// validity probabilities [n, K].
struct GridPrediction {
  std::vector<float> probabilities, keypoints, valid;
};

class Perceiver {
 public:
  /// Loads `model` (keyshape export's archive). Throws InputError naming the file when it is missing, not a
  /// TorchScript archive, or has no keyshape metadata.
  explicit Perceiver(const std::filesystem::path& model, const PerceiveConfig& config = {});
  ~Perceiver();
  Perceiver(const Perceiver&) = delete;
  Perceiver& operator=(const Perceiver&) = delete;

  const ModelInfo& info() const;
  const PerceiveConfig& config() const;

  /// One frame: `depth_m` CV_32FC1 (0 = no reading) in `camera`'s image, `mask` CV_8UC1 (non-zero: the object) or
  /// empty to segment the object automatically (table plane + clustering: the cluster nearest the optical axis).
  /// Safe to call from several threads at once. Throws std::runtime_error when the object is not seen well enough.
  Perception Perceive(const cv::Mat& depth_m, const cv::Mat& mask, const CameraIntrinsics& camera,
                      const Eigen::Isometry3d& T_world_camera) const;

  /// The network on `count` partial grids (C order, [count, R, R, R]), with keep_observed applied.
  GridPrediction Predict(const std::vector<uint8_t>& partial, int count) const;

  /// A point decoder's occupancy probabilities for one partial grid ([R, R, R]) at the centres of `resolution`^3
  /// cells over the grid's cube (C order), with keep_observed applied (a cell within a voxel seen occupied). The
  /// convolutions run once; cells within a voxel of the decoded surface or of the collision surface are read
  /// exactly, in chunks, and the rest take the field at the voxel centres upsampled trilinearly (far from the
  /// surface only its sign matters). Throws std::invalid_argument for a grid decoder.
  std::vector<float> PredictField(const std::vector<uint8_t>& partial, int resolution) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Frame `frame` of the scan folder `scan` (its depth, and T_world_camera from its poses.txt), with the mask in
/// `mask_png` or, when empty, segmented. Throws InputError naming the file and frame on bad input, an object not
/// seen well enough, or a scan whose category (when it names one) is not the model's.
Perception PerceiveScanFrame(const Perceiver& perceiver, const std::filesystem::path& scan, int frame,
                             const std::filesystem::path& mask_png = {});

/// The object's pixels in a frame without a mask: the table plane and the clusters above it (label's single-view
/// segmentation), the cluster whose centroid lies nearest the optical axis. Throws std::runtime_error when no object
/// stands on a table in view.
cv::Mat SegmentObject(const cv::Mat& depth_m, const CameraIntrinsics& camera, double max_depth_m = 2.0);

}  // namespace keyshape::infer
