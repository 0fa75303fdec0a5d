#pragma once
/// Deterministic random numbers for the simulator: the same seed gives the same numbers on every machine
/// and in every thread order (xoshiro256** seeded by splitmix64; no std:: distributions, whose output
/// differs between standard libraries).

#include <cmath>
#include <cstdint>
#include <numbers>

namespace keyshape::sim {

class Rng {
 public:
  explicit Rng(uint64_t seed) {
    for (auto& word : state_) word = SplitMix(seed);
  }
  /// An independent stream for sub-task `key` (a scene, a frame): the same (seed, key) always gives the same stream.
  Rng Fork(uint64_t key) const {
    uint64_t mix = state_[0] ^ (key * 0x9E3779B97F4A7C15ull) ^ 0xD1B54A32D192ED03ull;
    return Rng(SplitMix(mix));
  }
  uint64_t Next() {
    const uint64_t result = Rotl(state_[1] * 5, 7) * 9;
    const uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = Rotl(state_[3], 45);
    return result;
  }
  /// Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  /// Uniform integer in [lo, hi].
  int Int(int lo, int hi) { return lo + static_cast<int>(Uniform() * (hi - lo + 1)); }
  /// True with probability `p`.
  bool Bernoulli(double p) { return Uniform() < p; }
  /// Standard normal (Box–Muller).
  double Normal() {
    const double u = 1.0 - Uniform();  // (0, 1]
    const double v = Uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
  }
  double Normal(double mean, double sigma) { return mean + sigma * Normal(); }

 private:
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static uint64_t SplitMix(uint64_t& x) {
    uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  uint64_t state_[4];
};

}  // namespace keyshape::sim
