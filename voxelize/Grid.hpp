#pragma once
/// The viewer-centred grid of a frame: axes along the camera's, a fixed metric extent per category, R voxels a side,
/// centred on the object's visible extent. Voxel (i, j, k) spans [i, i+1) x [j, j+1) x [k, k+1) voxels from the
/// grid's origin corner along its x (right), y (down), z (forward); arrays are [R, R, R] indexed [i, j, k], C order.

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Settings.hpp"

namespace keyshape::voxelize {

struct GridSpec {
  int resolution = 32;     ///< voxels a side (32, 64, 128)
  /// Edge of the cube, metres. voxelize's setting is 0 unless given: the scan's category's (GridForCategory).
  double extent_m = 0.24;
  /// Share of the extent left in front of the nearest visible point: the rest holds the unseen back.
  double front_margin = 0.15;

  double Voxel() const { return extent_m / resolution; }
  int64_t Count() const { return int64_t(resolution) * resolution * resolution; }
  int64_t Index(int i, int j, int k) const { return (int64_t(i) * resolution + j) * resolution + k; }

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  /// `category_extent`: an extent of 0 (the category's, not yet known) passes too.
  void Validate(bool category_extent = false) const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "grid.resolution",
              .flag = "--resolution",
              .help = "Grid voxels a side (32, 64 or 128)",
              .min = 4,
              .max = 512},
      c.resolution);
    v(Setting{.key = "grid.extent_m",
              .flag = "--extent",
              .help = "Grid edge in metres (default: the scan's category's, mugs 0.24, shoes 0.40)",
              .check = SettingCheck::kNonNegative,
              .show_default = false},
      c.extent_m);
    v(Setting{.key = "grid.front_margin"}, c.front_margin);
  }
};

/// T_camera_grid for an object whose visible surface points (camera frame) are `visible`: centred on their extent
/// across the view (x, y); along the view the nearest point sits front_margin of the extent behind the grid's face.
/// Points farther than 3/4 of the grid's edge from the median point (along any axis) are strays and do not count.
/// Throws std::invalid_argument when `visible` is empty.
Eigen::Isometry3d ViewerGrid(const std::vector<Eigen::Vector3f>& visible, const GridSpec& spec);

}  // namespace keyshape::voxelize
