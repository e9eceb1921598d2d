// Philox4x32-10 against Random123's known-answer vectors, and the per-run streams' contracts:
// a pure function of (seed, run, slot), independent slots, uniform in (0, 1), normal moments.
#include <gtest/gtest.h>

#include <cmath>

#include "mc/rng.hpp"

namespace tether::mc {
namespace {

TEST(Philox, MatchesRandom123KnownAnswerVectors) {
  EXPECT_EQ(philox4x32_10({0, 0, 0, 0}, {0, 0}),
            (Philox4x32{0x6627e8d5u, 0xe169c58du, 0xbc57ac4cu, 0x9b00dbd8u}));
  EXPECT_EQ(philox4x32_10({0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu},
                          {0xffffffffu, 0xffffffffu}),
            (Philox4x32{0x408f276du, 0x41c83b0eu, 0xa20bc7c6u, 0x6d5451fdu}));
  EXPECT_EQ(philox4x32_10({0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u},
                          {0xa4093822u, 0x299f31d0u}),
            (Philox4x32{0xd16cfe09u, 0x94fdccebu, 0x5001e420u, 0x24126ea1u}));
}

TEST(Stream, IsAPureFunctionOfSeedRunAndSlot) {
  Stream a(42, 1234, 7), b(42, 1234, 7);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_NE(Stream(42, 1234, 7).next_u64(), Stream(42, 1235, 7).next_u64());
  EXPECT_NE(Stream(42, 1234, 7).next_u64(), Stream(42, 1234, 8).next_u64());
  EXPECT_NE(Stream(42, 1234, 7).next_u64(), Stream(43, 1234, 7).next_u64());
  // run indices above 2^32 use the counter's second word
  EXPECT_NE(Stream(42, 1, 7).next_u64(), Stream(42, (uint64_t{1} << 32) + 1, 7).next_u64());
}

TEST(Stream, UniformsLieInTheOpenIntervalWithMeanOneHalf) {
  Stream s(7, 0, 0);
  double sum = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = s.uniform();
    ASSERT_GT(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  // standard error 1/sqrt(12 n) = 6.5e-4: 5 sigma
  EXPECT_NEAR(sum / n, 0.5, 3.3e-3);
}

// kNormalAbsMax bounds every normal(): the smallest uniform is 2^-54 (0.5 x 2^-53), so Box-Muller's
// radius is at most sqrt(-2 ln 2^-54); the bound is that rounded up, by less than 0.01.
TEST(Stream, NormalAbsMaxBoundsTheLargestBoxMullerRadius) {
  const double r_max = std::sqrt(-2.0 * std::log(0x1p-54));
  EXPECT_GE(kNormalAbsMax, r_max);
  EXPECT_LT(kNormalAbsMax - r_max, 0.01);
}

TEST(Stream, NormalsHaveZeroMeanUnitVarianceAndNoSkew) {
  Stream s(11, 3, 1);
  const int n = 200000;
  double m1 = 0, m2 = 0, m3 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = s.normal();
    ASSERT_TRUE(std::isfinite(z));
    m1 += z;
    m2 += z * z;
    m3 += z * z * z;
  }
  m1 /= n;
  m2 /= n;
  m3 /= n;
  EXPECT_NEAR(m1, 0.0, 5 * 1 / std::sqrt(n));
  EXPECT_NEAR(m2, 1.0, 5 * std::sqrt(2.0 / n));
  EXPECT_NEAR(m3, 0.0, 5 * std::sqrt(15.0 / n));
}

}  // namespace
}  // namespace tether::mc
