// Counter-based random numbers of the thermal fluctuations: SplitMix64 (Steele, Lea
// and Flood 2014) evaluated at a counter, so that a number is a function of
// (seed, stream, counter) alone, whatever thread draws it and in whatever order.
// Internal to lib/.
#pragma once

#include <cmath>
#include <cstdint>

namespace lbib::fluid::noise {

inline uint64_t splitmix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// The starting point of one stream of a seed (the fluid's populations, the nodes'
// Langevin forces of one mesh) on SplitMix64's Weyl sequence: a pseudo-random
// point, so two streams share numbers only where their counters happen to differ by
// the distance of their starts, for N numbers drawn a chance of about N/2^64 (N =
// 10^13 numbers, 10^5 steps of 256³: 5e-7).
inline uint64_t stream_start(uint64_t seed, uint64_t stream) {
  return splitmix64(seed ^ splitmix64(stream));
}

inline constexpr uint64_t kGamma = 0x9e3779b97f4a7c15ULL;  // SplitMix64's increment
inline constexpr double kSqrt12 = 3.4641016151377545870548926830117;

// The 64-bit output at `counter` of the stream that starts at `start`.
inline uint64_t bits(uint64_t start, uint64_t counter) { return splitmix64(start + counter * kGamma); }

// Number `counter` of the stream: uniform on [−√3, √3), mean 0, variance 1.
inline double unit(uint64_t start, uint64_t counter) {
  return (double(bits(start, counter) >> 11) * 0x1.0p-53 - 0.5) * kSqrt12;
}

// Two numbers of the stream from the two halves of one 64-bit output at `counter`:
// each on the grid of 2^32 points (k + 1/2) 2^−32 √12 − √3 (mean 0, variance
// 1 − 2^−64).
inline void unit_pair(uint64_t start, uint64_t counter, double& a, double& b) {
  const uint64_t h = bits(start, counter);
  constexpr double scale = 0x1.0p-32 * kSqrt12, shift = 0.5 * kSqrt12;
  a = (double(uint32_t(h)) + 0.5) * scale - shift;
  b = (double(uint32_t(h >> 32)) + 0.5) * scale - shift;
}

inline constexpr uint64_t kFluidStream = 0x6c62696274686d6cULL;  // ASCII "lbibthml"
inline constexpr uint64_t kNodeStream = 0x6c6269626e6f6465ULL;   // ASCII "lbibnode"

}  // namespace lbib::fluid::noise
