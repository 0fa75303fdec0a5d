#pragma once
/// Procedural mugs (kPAM's mug category): a cup of revolution with rounded rim and base, and a handle tube
/// that flares into the wall, so the whole mug is one closed genus-1 surface.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "tools/sim/ObjectModel.hpp"
#include "tools/sim/Random.hpp"

namespace keyshape::sim {

/// Shape of one mug, metres. Object frame: axis z, base on z = 0, handle towards +x.
/// The outer radius at height z is lerp(bottom, rim, z/h) + wall_bulge * rim_radius * sin(pi z/h).
struct MugParams {
  double height_m = 0.10;
  double rim_radius_m = 0.045;       ///< outer radius at the rim
  double bottom_ratio = 0.9;         ///< outer radius at the base / rim radius
  double wall_bulge = 0.0;           ///< 0: straight (conical) wall; > 0 barrel, < 0 waisted
  double wall_thickness_m = 0.004;
  double bottom_thickness_m = 0.005;
  double base_fillet_m = 0.004;      ///< rounding of the outer base edge
  std::string handle_shape = "round"; ///< round | d | ear
  double handle_thickness_m = 0.010; ///< in the handle's plane
  double handle_width_m = 0.014;     ///< across the handle's plane (y)
  double handle_span_m = 0.025;      ///< how far the handle's centre line reaches out from the wall
  double handle_bottom = 0.25;       ///< lower attachment height / height
  double handle_top = 0.75;          ///< upper attachment height / height
  double handle_squareness = 2.0;    ///< superellipse exponent of the handle's centre line: 2 round, 4 D-shaped
  double handle_skew = 0.0;          ///< > 0 widens the handle's upper half (an ear)
  std::array<uint8_t, 3> outside_rgb{200, 60, 50};
  std::array<uint8_t, 3> inside_rgb{200, 60, 50};
};

/// The sampled ranges, the single list SampleMugParams draws from (and the table in docs/scans.md).
std::vector<ParameterRange> MugParameterRanges();

/// A random mug from MugParameterRanges(); retries draws whose handle would touch the body or itself.
MugParams SampleMugParams(Rng& rng);

/// Why `params` cannot be built (the handle too tight, the attachments off the wall, ...), or "" when it can.
std::string MugProblem(const MugParams& params);

/// The mug's closed mesh (vertex colours and normals) and keypoints bottom_center (centre of the base, on the
/// table), top_center (centre of the rim circle) and handle_center (middle of the handle's centre line).
/// Throws std::invalid_argument naming the problem when MugProblem(params) is not empty.
ObjectModel BuildMug(const MugParams& params);

nlohmann::json MugParamsJson(const MugParams& params);

}  // namespace keyshape::sim
