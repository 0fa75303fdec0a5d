#include "voxelize/Grid.hpp"

#include <algorithm>
#include <vector>

#include <stdexcept>

#include "datasets/Error.hpp"

namespace keyshape::voxelize {

void GridSpec::Validate(bool category_extent) const {
  KS_THROW_UNLESS(resolution >= 4 && resolution <= 512, "resolution must be 4..512", resolution);
  KS_THROW_UNLESS((extent_m > 0 || (category_extent && extent_m == 0)) && extent_m < 10, "extent must be positive metres",
                  extent_m);
  KS_THROW_UNLESS(front_margin >= 0 && front_margin < 1, front_margin);
}

Eigen::Isometry3d ViewerGrid(const std::vector<Eigen::Vector3f>& visible, const GridSpec& spec) {
  spec.Validate();
  if (visible.empty()) throw std::invalid_argument("no visible object point to centre the grid on");
  // Stray readings (mixed pixels at the mask's edge that saw the background, a speck of another surface) would
  // stretch the extent: only points within 3/4 of the grid's edge of the median point count, since the object must
  // fit in the grid anyway.
  Eigen::Vector3d median;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<float> values;
    values.reserve(visible.size());
    for (const auto& p : visible) values.push_back(p[axis]);
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    median[axis] = values[values.size() / 2];
  }
  const double reach = 0.75 * spec.extent_m;
  Eigen::AlignedBox3d box;
  for (const auto& p : visible) {
    if (((p.cast<double>() - median).array().abs() <= reach).all()) box.extend(p.cast<double>());
  }
  const Eigen::Vector3d centre = box.center();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(centre.x() - spec.extent_m / 2, centre.y() - spec.extent_m / 2,
                                    box.min().z() - spec.front_margin * spec.extent_m);
  return T;
}

}  // namespace keyshape::voxelize
