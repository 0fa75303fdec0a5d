#pragma once
/// The label's own mesh in a dataset sample's grid: the surface a sample's targets encode, read from its scan.

#include <filesystem>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "datasets/Dataset.hpp"

namespace keyshape {

/// The label's mesh in the grid of each sample of `files`, in file order: label/object.ply of the scan under `scans`
/// sampled over its area (kGridSurfacePoints over the whole mesh, those inside the grid kept), moved by the sample's
/// refined pose (recon/poses_refined.txt) and T_camera_grid, as dataset build placed it. The distance target's
/// surface without its band (the target's zero level lies the band outside a solid part's faces). nullopt when a
/// scan's label mesh or refined poses are not there; InputError for a sample whose frame has no pose.
std::optional<std::vector<std::vector<Eigen::Vector3f>>> LabelMeshSurfaces(const DatasetInfo& info,
                                                                          const std::vector<DatasetFile>& files,
                                                                          const std::filesystem::path& scans);

}  // namespace keyshape
