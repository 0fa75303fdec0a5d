#include "tests/common/SyntheticDataset.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "voxelize/Occupancy.hpp"
#include "voxelize/Voxelize.hpp"

namespace keyshape::testing {

void WriteSyntheticDataset(const std::filesystem::path& dataset, const SyntheticDatasetConfig& c) {
  std::filesystem::remove_all(dataset);
  const voxelize::GridSpec grid{c.resolution, c.extent_m, 0.15};
  const int R = c.resolution;
  const float voxel = static_cast<float>(grid.Voxel()), extent = static_cast<float>(c.extent_m);
  std::mt19937 rng(c.seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  bool has_val = false;
  for (int f = 0, made = 0; made < c.files || !has_val; ++f) {
    const std::string name = "cylinder_" + std::to_string(f);
    const std::string split = SplitOf(name);
    if (made >= c.files && split != "val") continue;  // keep drawing names until one falls in val
    has_val |= split == "val";
    ++made;
    voxelize::ScanSamples s;
    s.scan = name;
    s.grid = grid;
    s.category = c.handles ? "mug" : "cylinder";
    s.keypoint_names = {"bottom_center", "top_center"};
    if (c.handles) s.keypoint_names.push_back("handle_center");
    for (int n = 0; n < c.samples_per_file; ++n) {
      const float radius = extent * (0.15f + 0.15f * u(rng)), half = extent * (0.15f + 0.2f * u(rng));
      const float cx = extent * (0.4f + 0.2f * u(rng)), cy = extent * (0.4f + 0.2f * u(rng));
      const float cz = extent * 0.15f + radius + voxel * u(rng);  // the front face near the grid's front margin
      const float side = u(rng) < 0.5f ? 1.f : -1.f, reach = extent * 0.1f;  // the handle: a box beside the wall
      s.frames.push_back(n);
      const size_t base = s.occupancy.size();
      s.occupancy.resize(base + grid.Count(), 0);
      s.partial.resize(base + grid.Count(), 0);
      s.distance.resize(base + grid.Count(), 0.f);
      const DatasetGrid target = voxelize::DatasetGridOf(grid);
      const float band = static_cast<float>(target.distance_band_m), truncation = static_cast<float>(target.distance_truncation_m);
      const float box_x = side * (2 * radius - voxel + reach) / 2, box_half = (reach + voxel) / 2;
      // The signed distance (positive inside) of the cylinder and the handle's box at a point relative to the
      // cylinder's centre, exact near their faces, their union the larger; then the hybrid target as voxelize
      // computes it from a mesh.
      const auto hybrid = [&](float x, float y, float z) {
        float sd = std::min(radius - std::hypot(x, z), half - std::abs(y));
        if (c.handles) {
          sd = std::max(sd, std::min({box_half - std::abs(x - box_x), 0.5f * half - std::abs(y), 0.04f * extent - std::abs(z)}));
        }
        return voxelize::HybridValue(sd, band, truncation);
      };
      for (int i = 0; i < R; ++i)
        for (int j = 0; j < R; ++j) {
          bool seen = false;
          for (int k = 0; k < R; ++k) {
            const float x = (i + 0.5f) * voxel - cx, y = (j + 0.5f) * voxel - cy, z = (k + 0.5f) * voxel - cz;
            const bool handle = c.handles && side * x >= radius - voxel && side * x <= radius + reach &&
                                std::abs(y) <= 0.5f * half && std::abs(z) <= 0.04f * extent;
            const bool inside = (x * x + z * z <= radius * radius && std::abs(y) <= half) || handle;
            const size_t at = base + grid.Index(i, j, k);
            s.occupancy[at] = inside;
            s.distance[at] = hybrid(x, y, z);
            s.partial[at] = seen ? 0 : inside ? 2 : 1;
            seen |= inside;
          }
        }
      // Training points: half near the wall (a random angle and height, off the wall by up to a voxel), half uniform.
      for (int p = 0; p < voxelize::kPointSamples; ++p) {
        float x = extent * u(rng) - cx, y = extent * u(rng) - cy, z = extent * u(rng) - cz;
        if (p % 2 == 0) {
          const float angle = 6.2831853f * u(rng), r = radius + voxel * (2 * u(rng) - 1);
          x = r * std::cos(angle), z = r * std::sin(angle), y = half * (2 * u(rng) - 1);
        }
        const float grid_point[3] = {std::clamp(x + cx, 0.f, extent), std::clamp(y + cy, 0.f, extent),
                                     std::clamp(z + cz, 0.f, extent)};
        s.points.insert(s.points.end(), grid_point, grid_point + 3);
        s.point_distance.push_back(hybrid(grid_point[0] - cx, grid_point[1] - cy, grid_point[2] - cz));
      }
      const float T[16] = {1, 0, 0, -cx, 0, 1, 0, -cy, 0, 0, 1, -cz, 0, 0, 0, 1};
      s.T_camera_grid.insert(s.T_camera_grid.end(), T, T + 16);
      // y points down: the bottom face is at +half.
      const float keypoints[9] = {cx, cy + half, cz, cx, cy - half, cz, cx + side * (radius + 0.5f * reach), cy, cz};
      const int K = c.handles ? 3 : 2;
      s.keypoints_grid.insert(s.keypoints_grid.end(), keypoints, keypoints + 3 * K);
      for (int q = 0; q < K; ++q) s.keypoints_valid.push_back(1);
    }
    voxelize::AddToDataset(dataset, s);
  }
}

}  // namespace keyshape::testing
