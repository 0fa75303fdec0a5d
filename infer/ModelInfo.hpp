#pragma once
/// What a model.pt's metadata says: the JSON text `keyshape export` stores in the archive (attribute
/// `keyshape_metadata`, extra file `keyshape.json`), read before the network is run.

#include <filesystem>
#include <string>
#include <vector>

namespace keyshape::infer {

/// What model.pt's metadata says (keyshape export writes it).
struct ModelInfo {
  std::string category;
  std::vector<std::string> keypoint_names;
  std::vector<int> keypoint_mirror;  ///< each keypoint's image under the x mirror (datasets/Category.hpp)
  int resolution = 0;
  double extent_m = 0, front_margin = 0;
  /// What the shape output learnt: "occupancy" or "distance" (models before the distance target: occupancy). Either
  /// way sigmoid(logit) is 0.5 on the decoded surface; a distance model's logit is distance_per_logit_m metres a unit.
  std::string target = "occupancy";
  double distance_per_logit_m = 0;
  /// The shape head: "grid" (models before the point decoder too), or "points", whose field is read at any point and
  /// decoded on a grid of mesh_resolution^3 cells over the same cube (the input's resolution for a grid model).
  std::string decoder = "grid";
  int mesh_resolution = 0;
  /// The decode level and the collision margin export chose on the val split (0 and none for models without them):
  /// the surface where the logits cross decode_level_logit, and a distance model's collision geometry that surface
  /// moved out by collision_margin_m (0: none chosen).
  double decode_level_logit = 0;
  double collision_margin_m = 0;
  /// The probability of the decoded surface (sigmoid of the level), and of the collision geometry's.
  float DecodeThreshold() const;
  float CollisionThreshold() const;
  std::string metadata;  ///< the whole JSON text
  double Voxel() const { return extent_m / resolution; }
};

/// The field whose crossing of `level` is the model's surface at probability `threshold`, as its target
/// interpolates: the probabilities themselves for occupancy; for the distance target the logits, linear in the
/// distance, so marching cubes places the surface where the distance crosses its level.
struct SurfaceField {
  std::vector<float> values;
  float level = 0.5f;
  float outside = 0.f;  ///< the value beyond the grid, for MarchingCubesGrid: surfaces close at the grid's faces
};
SurfaceField DecodeField(const ModelInfo& info, const std::vector<float>& probabilities, float threshold = 0.5f);

/// The grid sizes a model may declare: a grid of kMaxModelResolution^3 voxels is already 64 MB of input.
inline constexpr int kMaxModelResolution = 256;
/// The finest decoding grid a point decoder may declare: 512^3 cells of float are 512 MB.
inline constexpr int kMaxMeshResolution = 512;

/// Parses the metadata text of the model at `path`. Throws InputError naming `path` when it is not JSON, not
/// "keyshape-model", lacks a field, or declares a grid or keypoints that no network could have (resolution outside
/// 2..kMaxModelResolution, extent not positive, front margin outside [0, 1), no or unnamed keypoints).
ModelInfo ParseModelMetadata(const std::string& text, const std::filesystem::path& path);

}  // namespace keyshape::infer
