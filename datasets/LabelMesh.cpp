#include "datasets/LabelMesh.hpp"

#include <Eigen/Geometry>

#include "datasets/Error.hpp"
#include "datasets/Mesh.hpp"
#include "datasets/Pose.hpp"
#include "datasets/ShapeMetrics.hpp"

namespace keyshape {

std::optional<std::vector<std::vector<Eigen::Vector3f>>> LabelMeshSurfaces(const DatasetInfo& info,
                                                                          const std::vector<DatasetFile>& files,
                                                                          const std::filesystem::path& scans) {
  std::vector<std::vector<Eigen::Vector3f>> out;
  const float extent = static_cast<float>(info.extent_m);
  namespace fs = std::filesystem;
  for (const DatasetFile& file : files) {  // every scan's label first, before reading any
    const fs::path scan = scans / file.scan;
    if (!fs::exists(scan / "label" / "object.ply") || !fs::exists(scan / "recon" / "poses_refined.txt")) {
      return std::nullopt;
    }
  }
  for (const DatasetFile& file : files) {
    const fs::path scan = scans / file.scan;
    const std::vector<Eigen::Vector3f> world = SampleSurface(ReadMesh(scan / "label" / "object.ply"),
                                                             kGridSurfacePoints, 3);
    const std::vector<StampedPose> poses = ReadTumTrajectory(scan / "recon" / "poses_refined.txt");
    const SampleBlock block = ReadSampleFile(info, file);
    for (int n = 0; n < block.count; ++n) {
      const int frame = block.frames[n];
      if (frame < 0 || frame >= static_cast<int>(poses.size())) {
        throw InputError(scan / "recon" / "poses_refined.txt", frame, "no refined pose for this sample's frame");
      }
      const Eigen::Isometry3d T_world_grid =
          poses[frame].T_world_camera * Eigen::Isometry3d(block.CameraFromGrid(n).cast<double>());
      const Eigen::Isometry3f T_grid_world = T_world_grid.inverse().cast<float>();
      std::vector<Eigen::Vector3f>& points = out.emplace_back();
      for (const Eigen::Vector3f& w : world) {
        const Eigen::Vector3f p = T_grid_world * w;
        if ((p.array() >= 0.f).all() && (p.array() <= extent).all()) points.push_back(p);
      }
    }
  }
  return out;
}

}  // namespace keyshape
