#pragma once
/// Colours of simulated objects and tables.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "tools/sim/Random.hpp"

namespace keyshape::sim {

/// RGB bytes of hue `h` (0..1, wraps), saturation `s` and value `v` (0..1).
inline std::array<uint8_t, 3> HsvToRgb(double h, double s, double v) {
  h = (h - std::floor(h)) * 6;
  const int sector = static_cast<int>(h) % 6;
  const double f = h - std::floor(h), p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  const double rgb[6][3] = {{v, t, p}, {q, v, p}, {p, v, t}, {p, q, v}, {t, p, v}, {v, p, q}};
  auto byte = [](double x) { return static_cast<uint8_t>(std::lround(std::clamp(x, 0.0, 1.0) * 255)); };
  return {byte(rgb[sector][0]), byte(rgb[sector][1]), byte(rgb[sector][2])};
}

/// A glaze or plastic colour: any hue, from pastel to saturated, never black.
inline std::array<uint8_t, 3> RandomGlaze(Rng& rng) {
  const double h = rng.Uniform(), s = rng.Uniform(0.05, 0.85), v = rng.Uniform(0.35, 0.95);
  return HsvToRgb(h, s, v);
}

}  // namespace keyshape::sim
