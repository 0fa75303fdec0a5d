#pragma once
/// The planner bundle: what `keyshape infer` hands a planner, as files a planner loads (docs/inference.md).
///
/// BUNDLE/object.obj           the completed mesh, world frame
/// BUNDLE/object_points.pcd    the occupied voxel centres, world frame (also as object_points.ply)
/// BUNDLE/observed_points.ply  the voxels the frame saw occupied, world frame (the input, for comparison)
/// BUNDLE/keypoints.yaml       name: [x, y, z], world frame, metres
/// BUNDLE/object.sdf           SDFormat 1.7, the mesh as visual and collision geometry (Drake's parser loads it)
/// BUNDLE/occupancy.bt         OctoMap, grid frame (T_world_grid in result.json)
/// BUNDLE/result.json          {"format": "keyshape-bundle", "version": 1, poses, grid, keypoints with validity,
///                             counts, timings, the model's metadata}

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Mesh.hpp"
#include "infer/Perceive.hpp"

namespace keyshape::infer {

/// Writes the bundle of `perception` into `out` (created; files replaced atomically). `source` says where the frame
/// came from (kept in result.json).
void WriteBundle(const std::filesystem::path& out, const Perception& perception, const ModelInfo& model,
                 const std::string& source = "");

/// A bundle as a planner reads it back: the geometry and keypoints in the world frame, the poses, and the paths of
/// the files a planner's own parsers load (the SDFormat model, the OctoMap).
struct Bundle {
  std::filesystem::path folder;
  std::string category;   ///< the model's category ("mug", ...)
  std::string source;     ///< where the frame came from
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_camera_grid = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_grid = Eigen::Isometry3d::Identity();
  int resolution = 0;     ///< voxels a side of the grid
  double voxel_m = 0;     ///< edge of a voxel
  double extent_m = 0;    ///< edge of the grid
  TriangleMesh mesh_world;                    ///< object.obj (empty when the completion was empty)
  std::vector<Eigen::Vector3f> points_world;  ///< object_points.ply: occupied voxel centres
  std::vector<Keypoint> keypoints;            ///< result.json's keypoints: name, world, grid, validity
  std::string model_metadata;                 ///< result.json's "model": the metadata of the model that made it
  std::filesystem::path Sdf() const { return folder / "object.sdf"; }
  std::filesystem::path Octomap() const { return folder / "occupancy.bt"; }
  /// The keypoint called `name`; throws std::out_of_range naming it when the bundle has none of that name.
  const Keypoint& keypoint(const std::string& name) const;
};

/// Reads the bundle in `folder`, checking it as it goes: result.json's format and version, rigid finite poses, the
/// keypoints, and that the mesh and points hold the counts result.json records. Throws InputError naming the file
/// that is missing, damaged or of another version.
Bundle ReadBundle(const std::filesystem::path& folder);

}  // namespace keyshape::infer
