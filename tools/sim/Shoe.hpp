#pragma once
/// Procedural shoes (kPAM's shoe category): a sole with heel drop and toe spring, an upper shell whose collar
/// opening leads down into the foot cavity. Object frame: z up, resting on z = 0, x from heel (-) to toe (+),
/// origin at the middle of the sole's footprint.

#include <array>
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "tools/sim/ObjectModel.hpp"
#include "tools/sim/Random.hpp"

namespace keyshape::sim {

/// Shape and colours of one shoe (metres or ratios; the defaults are a men's sneaker, EU 44).
/// Every field's range is listed by ShoeParameterRanges() under the field's name.
struct ShoeParams {
  double length_m = 0.28;              ///< sole length, heel back to toe tip
  double width_ratio = 0.37;           ///< ball width / length
  double heel_width_ratio = 0.70;      ///< heel width / ball width
  double toe_squareness = 2.4;         ///< superellipse exponent of the toe outline: 2 round, 3.2 square
  double sole_thickness_m = 0.018;     ///< ground to insole at the ball
  double heel_drop_m = 0.012;          ///< extra sole thickness at the heel over the ball (heel height)
  double toe_spring_m = 0.015;         ///< lift of the toe tip's sole bottom above the ground
  double toe_box_height_m = 0.040;     ///< upper above the insole where the toe cap starts to round
  double vamp_rise_m = 0.025;          ///< tongue height above the insole minus toe_box_height_m
  double collar_height_m = 0.060;      ///< collar top at the back of the heel, above the heel's insole
  double collar_dip_m = 0.010;         ///< how much lower the collar is at the ankle (sides)
  double opening_length_ratio = 0.40;  ///< collar opening length (heel inside to tongue) / length
  double opening_width_ratio = 0.90;   ///< collar opening width / inner width available at the opening
  std::array<uint8_t, 3> upper_color = {30, 60, 150};   ///< RGB
  std::array<uint8_t, 3> sole_color = {240, 240, 235};  ///< RGB

  /// Throws std::invalid_argument naming the first field outside ShoeParameterRanges().
  void Validate() const;
};

/// The sampled parameters with their ranges, one per ShoeParams field, named as the field.
std::vector<ParameterRange> ShoeParameterRanges();

/// Draws every numeric field uniformly from ShoeParameterRanges(); colours as their range descriptions say.
ShoeParams SampleShoeParams(Rng& rng);

/// Closed, outward-facing, genus-0 shoe mesh (15,520 triangles, per-vertex colours, no normals) with its keypoints
/// toe_top, toe_bottom, heel_bottom, heel_top, tongue, sole_center; category "shoe". Throws when
/// `params` fails Validate().
ObjectModel BuildShoe(const ShoeParams& params);

/// Every field of `params` by name (colours as [r, g, b]), for truth/object.json.
nlohmann::json ShoeParamsJson(const ShoeParams& params);

}  // namespace keyshape::sim
