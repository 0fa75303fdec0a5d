#include "voxelize/Partial.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <sstream>

#include <octomap/OcTree.h>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"

namespace keyshape::voxelize {
namespace {

/// The part of segment a->b inside the box [0, extent]^3 (slab method); false when it misses the box.
bool ClipToBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double extent, Eigen::Vector3d* from,
               Eigen::Vector3d* to) {
  double t0 = 0, t1 = 1;
  const Eigen::Vector3d d = b - a;
  for (int axis = 0; axis < 3; ++axis) {
    if (std::abs(d[axis]) < 1e-15) {
      if (a[axis] < 0 || a[axis] > extent) return false;
      continue;
    }
    double u = (0 - a[axis]) / d[axis], v = (extent - a[axis]) / d[axis];
    if (u > v) std::swap(u, v);
    t0 = std::max(t0, u), t1 = std::min(t1, v);
    if (t0 > t1) return false;
  }
  *from = a + t0 * d, *to = a + t1 * d;
  return true;
}

}  // namespace

void PartialConfig::Validate() const { KS_THROW_UNLESS(ray_stride_px >= 1 && ray_stride_px <= 16, ray_stride_px); }

std::vector<uint8_t> PartialObservation(const cv::Mat& depth_m, const cv::Mat& mask, const CameraIntrinsics& camera,
                                        const Eigen::Isometry3d& T_camera_grid, const GridSpec& spec,
                                        const PartialConfig& config) {
  spec.Validate();
  config.Validate();
  KS_THROW_UNLESS(depth_m.type() == CV_32FC1 && mask.type() == CV_8UC1 && depth_m.size() == mask.size() &&
                      depth_m.cols == camera.width && depth_m.rows == camera.height,
                  depth_m.cols, depth_m.rows, mask.cols, mask.rows);
  const int R = spec.resolution;
  const double voxel = spec.Voxel(), extent = spec.extent_m;
  // OctoMap's keys at the grid's voxel size in the grid frame: key - 2^15 is the grid index.
  octomap::OcTree tree(voxel);
  const Eigen::Isometry3d T_grid_camera = T_camera_grid.inverse();
  const Eigen::Vector3d eye = T_grid_camera.translation();
  std::vector<uint8_t> grid(static_cast<size_t>(spec.Count()), kUnknown);
  auto index = [&](const octomap::OcTreeKey& key, int64_t* at) {
    const int i = int(key[0]) - 32768, j = int(key[1]) - 32768, k = int(key[2]) - 32768;
    if (i < 0 || j < 0 || k < 0 || i >= R || j >= R || k >= R) return false;
    *at = spec.Index(i, j, k);
    return true;
  };
  octomap::KeyRay ray;
  std::vector<int64_t> surface;
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* depth = depth_m.ptr<float>(v);
    const uint8_t* object = mask.ptr<uint8_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const bool on_object = object[u] != 0, sampled = u % config.ray_stride_px == 0 && v % config.ray_stride_px == 0;
      if (!(depth[u] > 0) || (!on_object && !sampled)) continue;
      const Eigen::Vector3d end = T_grid_camera * camera.Unproject(Eigen::Vector2d(u, v), depth[u]);
      if (on_object) {
        int64_t at;
        if (index(tree.coordToKey(end.x(), end.y(), end.z()), &at)) surface.push_back(at);
        if (!sampled) continue;
      }
      Eigen::Vector3d from, to;
      if (!ClipToBox(eye, end, extent, &from, &to)) continue;
      // computeRayKeys leaves out the voxel of the ray's end: the surface's own voxel stays out of the free space.
      if (!tree.computeRayKeys(octomap::point3d(from.x(), from.y(), from.z()), octomap::point3d(to.x(), to.y(), to.z()),
                               ray)) {
        continue;
      }
      const bool ends_inside = (to - end).squaredNorm() < 1e-18;
      for (auto key = ray.begin(); key != ray.end(); ++key) {
        int64_t at;
        if (index(*key, &at)) grid[at] = kFree;
      }
      if (!ends_inside) {  // the ray leaves the grid before its reading: its last voxel is free too
        int64_t at;
        if (index(tree.coordToKey(to.x(), to.y(), to.z()), &at)) grid[at] = kFree;
      }
    }
  }
  for (const int64_t at : surface) grid[at] = kOccupied;  // a surface seen wins over a neighbouring ray passing by
  return grid;
}

EncodedView EncodeView(const cv::Mat& depth_m, const cv::Mat& mask, const CameraIntrinsics& camera, const GridSpec& spec,
                       int min_visible_px, const PartialConfig& config) {
  KS_THROW_UNLESS(depth_m.type() == CV_32FC1 && mask.type() == CV_8UC1 && depth_m.size() == mask.size(), depth_m.cols,
                  depth_m.rows, mask.cols, mask.rows);
  std::vector<Eigen::Vector3f> visible;
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* d = depth_m.ptr<float>(v);
    const uint8_t* m = mask.ptr<uint8_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      if (m[u] && d[u] > 0) visible.push_back(camera.Unproject(Eigen::Vector2d(u, v), d[u]).cast<float>());
    }
  }
  EncodedView out;
  out.visible_px = static_cast<int>(visible.size());
  if (out.visible_px < min_visible_px || visible.empty()) return out;
  out.T_camera_grid = ViewerGrid(visible, spec);
  out.partial = PartialObservation(depth_m, mask, camera, out.T_camera_grid, spec, config);
  return out;
}

void WriteOctomap(const std::filesystem::path& path, const std::vector<uint8_t>& grid, const GridSpec& spec,
                  bool partial_encoding) {
  KS_THROW_UNLESS(static_cast<int64_t>(grid.size()) == spec.Count(), grid.size(), spec.Count());
  octomap::OcTree tree(spec.Voxel());
  const int R = spec.resolution;
  const double voxel = spec.Voxel();
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < R; ++j) {
      for (int k = 0; k < R; ++k) {
        const uint8_t value = grid[spec.Index(i, j, k)];
        if (value == 0) continue;
        const bool occupied = partial_encoding ? value == kOccupied : value != 0;
        tree.updateNode(octomap::point3d((i + 0.5) * voxel, (j + 0.5) * voxel, (k + 0.5) * voxel), occupied, true);
      }
    }
  }
  tree.updateInnerOccupancy();
  std::ostringstream out;
  {
    // OctoMap's writer prints " done." on stderr (C stdio, Debian's build keeps its debug output): keep it off the
    // user's terminal by pointing file descriptor 2 at /dev/null for the call.
    static std::mutex lock;
    const std::lock_guard guard(lock);
    std::fflush(stderr);
    const int saved = ::dup(2), null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) ::dup2(null, 2);
    tree.writeBinary(out);
    std::fflush(stderr);
    if (saved >= 0) ::dup2(saved, 2), ::close(saved);
    if (null >= 0) ::close(null);
  }
  WriteFileAtomic(path, out.str());
}

}  // namespace keyshape::voxelize
