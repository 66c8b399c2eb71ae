#include "common/random.h"

#include <random>

#include <gtest/gtest.h>

namespace onav {
namespace {

TEST(Random, SplitMix64MatchesTheReferenceStream) {
  // the reference implementation's first draws from state 0
  SplitMix64 rng(0);
  EXPECT_EQ(rng(), 0xe220a8397b1dcdafull);
  EXPECT_EQ(rng(), 0x6e789e6aa1b965f4ull);
  EXPECT_EQ(rng(), 0x06c45d188009454full);
}

TEST(Random, Mix64IsTheFirstDraw) {
  for (const uint64_t x : {0ull, 1ull, 42ull, ~0ull}) {
    SplitMix64 rng(x);
    EXPECT_EQ(mix64(x), rng());
    uint64_t state = x;
    EXPECT_EQ(mix64(x), splitmix64(&state));
  }
}

TEST(Random, SplitMix64IsTheMixOfTheAdvancedState) {
  EXPECT_EQ(splitmix64_mix(0), 0u);
  EXPECT_EQ(splitmix64_mix(0x9E3779B97F4A7C15ull), 0xe220a8397b1dcdafull);
}

TEST(Random, Uniform01UsesTheTop53Bits) {
  EXPECT_EQ(uniform01(uint64_t{0}), 0.0);
  EXPECT_EQ(uniform01(uint64_t{1} << 63), 0.5);
  EXPECT_LT(uniform01(~uint64_t{0}), 1.0);
  EXPECT_EQ(uniform01(~uint64_t{0}), 1.0 - 0x1.0p-53);
}

TEST(Random, Uniform01DrawsOnceFromAnEngine) {
  std::mt19937_64 a(7), b(7);
  for (int i = 0; i < 100; ++i) {
    const double u = uniform01(&a);
    EXPECT_EQ(u, uniform01(b()));
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

}  // namespace
}  // namespace onav
