#pragma once
// Counter-based random numbers: a value is a pure function of (seed, stream, index), so noise is
// reproducible whatever order or how often it is evaluated (RK4 stages, replays, threads).

#include <cmath>
#include <cstdint>

namespace wmrlab {

inline std::uint64_t SplitMix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

class NoiseStream {
 public:
  NoiseStream() = default;
  NoiseStream(std::uint64_t seed, std::uint64_t stream) : key_(SplitMix64(seed ^ SplitMix64(stream + 0x51ED))) {}

  // Uniform in (0, 1).
  double Uniform(std::uint64_t index) const {
    const std::uint64_t bits = SplitMix64(key_ ^ SplitMix64(index));
    return (static_cast<double>(bits >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }

  // Standard normal (Box-Muller on two independent uniforms of the same index).
  double Gaussian(std::uint64_t index) const {
    const double u1 = Uniform(2 * index), u2 = Uniform(2 * index + 1);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::uint64_t key_ = 0;
};

}  // namespace wmrlab
