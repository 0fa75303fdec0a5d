// Self-supervised samples against the simulator's truth on simulated scans (after reconstruct and label): per frame,
// the pipeline's occupancy (label mesh at refined poses) against the true mesh at the true poses in the same grid
// (IoU), and the partial observation's free voxels inside the true object (eroded by a voxel) and occupied voxels
// outside it (dilated by a voxel); and the label masks' readings (what the encoder makes the occupied voxels from)
// against the true surface at the true pose: how many lie more than 15 mm from it (the background seen past the
// object's edge), and how many within 3 mm.
//   build/bench/voxelize_vs_truth SCAN... [--resolution R]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "datasets/FrameLabels.hpp"
#include "datasets/Image.hpp"
#include "datasets/Mesh.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Scan.hpp"
#include "datasets/ShapeMetrics.hpp"
#include "voxelize/Occupancy.hpp"
#include "voxelize/Partial.hpp"
#include "voxelize/Voxelize.hpp"

namespace {

using keyshape::voxelize::GridSpec;

/// `grid` grown (dilate) or shrunk (erode) by one voxel over the 26-neighbourhood.
std::vector<uint8_t> Morph(const std::vector<uint8_t>& grid, const GridSpec& spec, bool dilate) {
  const int R = spec.resolution;
  std::vector<uint8_t> out(grid.size());
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < R; ++j)
      for (int k = 0; k < R; ++k) {
        bool any = false, all = true;
        for (int di = -1; di <= 1; ++di)
          for (int dj = -1; dj <= 1; ++dj)
            for (int dk = -1; dk <= 1; ++dk) {
              const int a = i + di, b = j + dj, c = k + dk;
              const bool v = a >= 0 && b >= 0 && c >= 0 && a < R && b < R && c < R && grid[spec.Index(a, b, c)];
              any |= v, all &= v;
            }
        out[spec.Index(i, j, k)] = dilate ? any : all;
      }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  keyshape::voxelize::VoxelizeConfig config;
  std::vector<std::string> scans;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--resolution") == 0 && i + 1 < argc) {
      config.grid.resolution = std::stoi(argv[++i]);
    } else {
      scans.emplace_back(argv[i]);
    }
  }
  if (scans.empty()) {
    std::fprintf(stderr, "usage: voxelize_vs_truth SCAN... [--resolution R]\n");
    return 2;
  }
  const GridSpec& spec = config.grid;
  const int64_t count = spec.Count();
  std::vector<double> all_ious;
  long free_voxels = 0, free_inside = 0, occupied = 0, occupied_outside = 0, readings = 0, readings_far = 0,
       readings_near = 0;
  for (const std::string& scan : scans) {
    const auto samples = keyshape::voxelize::VoxelizeScan(scan, config);
    const keyshape::TriangleMesh truth = keyshape::ReadMesh(scan + "/truth/object.ply");
    const auto true_poses = keyshape::ReadTumTrajectory(scan + "/truth/poses.txt");
    const keyshape::ScanReader reader(scan);
    const std::vector<Eigen::Vector3f> true_points = keyshape::SampleSurface(truth, 200000);
    for (const int frame : samples.frames) {
      const cv::Mat depth = reader.ReadDepth(frame);
      const cv::Mat mask = keyshape::ReadMaskImage(scan + "/label/masks/" + keyshape::MaskFileName(frame), frame);
      std::vector<Eigen::Vector3f> seen;
      for (int v = 0; v < depth.rows; ++v)
        for (int u = 0; u < depth.cols; ++u) {
          const float d = depth.at<float>(v, u);
          if (!mask.at<uint8_t>(v, u) || !(d > 0)) continue;
          seen.push_back((true_poses[frame].T_world_camera * reader.info().camera.Unproject({u, v}, d)).cast<float>());
        }
      for (const float d : keyshape::NearestDistances(seen, true_points)) {
        ++readings, readings_far += d > 0.015f, readings_near += d < 0.003f;
      }
    }
    std::vector<double> ious;
    long extra = 0, extra_far = 0, missed = 0, real_total = 0;
    for (int n = 0; n < samples.Count(); ++n) {
      Eigen::Matrix4f T;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) T(r, c) = samples.T_camera_grid[16 * n + 4 * r + c];
      keyshape::TriangleMesh truth_grid = truth;
      truth_grid.Transform((Eigen::Isometry3d(T.cast<double>()).inverse() *
                            true_poses[samples.frames[n]].T_world_camera.inverse()).cast<float>());
      const auto true_occupancy = keyshape::voxelize::SolidOccupancy(truth_grid, spec);
      const auto near = Morph(true_occupancy, spec, true);
      const auto deep = Morph(keyshape::voxelize::InsideCentres(truth_grid, spec), spec, false);
      int both = 0, either = 0;
      for (int64_t at = 0; at < count; ++at) {
        const bool found = samples.occupancy[n * count + at] != 0, real = true_occupancy[at] != 0;
        both += found && real, either += found || real;
        extra += found && !real, extra_far += found && !near[at], missed += real && !found, real_total += real;
        const uint8_t seen = samples.partial[n * count + at];
        if (seen == keyshape::voxelize::kFree) ++free_voxels, free_inside += deep[at];
        if (seen == keyshape::voxelize::kOccupied) ++occupied, occupied_outside += !near[at];
      }
      ious.push_back(either ? double(both) / either : 1.0);
    }
    std::sort(ious.begin(), ious.end());
    std::printf("%s: %d samples, occupancy IoU median %.3f min %.3f; per true voxel %.3f extra (%.3f beyond a voxel), %.3f missed\n",
                scan.c_str(), samples.Count(), ious.empty() ? 0.0 : ious[ious.size() / 2],
                ious.empty() ? 0.0 : ious.front(), double(extra) / std::max(1L, real_total), double(extra_far) / std::max(1L, real_total),
                double(missed) / std::max(1L, real_total));
    all_ious.insert(all_ious.end(), ious.begin(), ious.end());
  }
  std::sort(all_ious.begin(), all_ious.end());
  std::printf("{\"resolution\": %d, \"samples\": %zu, \"iou_median\": %.3f, \"free_inside\": %ld, \"free\": %ld, "
              "\"occupied_outside\": %ld, \"occupied\": %ld, \"readings\": %ld, \"readings_beyond_15mm\": %ld, "
              "\"readings_within_3mm\": %ld}\n",
              spec.resolution, all_ious.size(), all_ious.empty() ? 0.0 : all_ious[all_ious.size() / 2], free_inside,
              free_voxels, occupied_outside, occupied, readings, readings_far, readings_near);
  return 0;
}
