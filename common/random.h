// The one seeded generator and the one uniform draw that reproducibility rests on: the same
// numbers on every platform and standard library (the std distributions differ between them).
#pragma once

#include <cstdint>
#include <limits>

namespace onav {

// splitmix64's finaliser alone (Stafford's mix 13): a bijection of 64 bits in which every
// input bit moves every output bit (hash tables over packed keys).
constexpr uint64_t splitmix64_mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// splitmix64 (Steele, Lea and Flood 2014): advances `*state` by the golden gamma and returns
// the mix of the new state.
constexpr uint64_t splitmix64(uint64_t* state) { return splitmix64_mix(*state += 0x9E3779B97F4A7C15ull); }

// The first splitmix64 draw from state `x`: a bijection that spreads `x` over all 64 bits
// (seeds derived from seeds).
constexpr uint64_t mix64(uint64_t x) { return splitmix64(&x); }

// A uniform double in [0, 1) from the top 53 of 64 random bits.
constexpr double uniform01(uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

// A uniform double in [0, 1) from one draw of a 64-bit engine (std::mt19937_64, SplitMix64).
template <class Engine>
double uniform01(Engine* engine) {
  static_assert(Engine::max() == std::numeric_limits<uint64_t>::max() && Engine::min() == 0,
                "uniform01 needs 64 random bits per draw");
  return uniform01(static_cast<uint64_t>((*engine)()));
}

// splitmix64 as a standard UniformRandomBitGenerator: a small, portable random stream.
class SplitMix64 {
 public:
  using result_type = uint64_t;
  explicit constexpr SplitMix64(uint64_t seed) : state_(seed) {}
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<uint64_t>::max(); }
  constexpr result_type operator()() { return splitmix64(&state_); }

 private:
  uint64_t state_;
};

}  // namespace onav
