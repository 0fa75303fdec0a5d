#include "voxelize/Grid.hpp"

#include <stdexcept>

#include "datasets/Error.hpp"

namespace keyshape::voxelize {

void GridSpec::Validate() const {
  KS_THROW_UNLESS(resolution >= 4 && resolution <= 512, "resolution must be 4..512", resolution);
  KS_THROW_UNLESS(extent_m > 0 && extent_m < 10, "extent must be positive metres", extent_m);
  KS_THROW_UNLESS(front_margin >= 0 && front_margin < 1, front_margin);
}

Eigen::Isometry3d ViewerGrid(const std::vector<Eigen::Vector3f>& visible, const GridSpec& spec) {
  spec.Validate();
  if (visible.empty()) throw std::invalid_argument("no visible object point to centre the grid on");
  Eigen::AlignedBox3d box;
  for (const auto& p : visible) box.extend(p.cast<double>());
  const Eigen::Vector3d centre = box.center();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(centre.x() - spec.extent_m / 2, centre.y() - spec.extent_m / 2,
                                    box.min().z() - spec.front_margin * spec.extent_m);
  return T;
}

}  // namespace keyshape::voxelize
