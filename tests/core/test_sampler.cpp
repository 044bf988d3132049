// The sampler on its own: outputs defined by this code and the standard's
// std::mt19937_64, pinned.  The pinned values were checked against an
// independent re-implementation (Python: mt19937_64 from its definition,
// then (x >> 11) * 2^-53 and the polar method as documented in sampler.hpp).
#include "contact/sampler.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace contact {
namespace {

TEST(Sampler, TheGeneratorIsTheStandardOne) {
  std::mt19937_64 g;  // the standard's check: 10000th output for the default seed
  g.discard(9999);
  EXPECT_EQ(g(), 9981545732273789042ull);
}

TEST(Sampler, UniformIsTheTop53BitsOfTheGenerator) {
  Sampler s(1);
  std::mt19937_64 g(1);
  for (int k = 0; k < 1000; ++k) {
    const double u = s.uniform();
    EXPECT_EQ(u, static_cast<double>(g() >> 11) / 9007199254740992.0);
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

TEST(Sampler, PinsTheFirstOutputs) {
  Sampler u(1);
  EXPECT_EQ(u.uniform(), 0x1.122deafddb434p-3);
  EXPECT_EQ(u.uniform(), 0x1.175c928118c7cp-3);
  EXPECT_EQ(u.uniform(), 0x1.ce0b479deb99p-2);
  EXPECT_EQ(u.uniform(), 0x1.5876015e4d7p-6);
  Sampler n(1);  // the polar method on the same uniforms, pairs u m, v m
  EXPECT_EQ(n.normal(), -0x1.42c3b2b722171p-5);
  EXPECT_EQ(n.normal(), -0x1.8c1da014dda09p-2);
  EXPECT_EQ(n.normal(), -0x1.fdd85e535a47ap-3);
  EXPECT_EQ(n.normal(), 0x1.5fa75918ca312p-1);
  EXPECT_EQ(n.normal(), -0x1.bfaac17196978p-5);
  EXPECT_EQ(n.normal(), -0x1.971d689089fdbp-1);
}

TEST(Sampler, NormalHasUnitMomentsAndUniformIsFlat) {
  Sampler s(42);
  constexpr int N = 200000;
  double m1 = 0.0, m2 = 0.0, m4 = 0.0, mu = 0.0;
  for (int k = 0; k < N; ++k) {
    const double x = s.normal();
    m1 += x;
    m2 += x * x;
    m4 += x * x * x * x;
  }
  for (int k = 0; k < N; ++k) mu += s.uniform();
  EXPECT_NEAR(m1 / N, 0.0, 0.01);
  EXPECT_NEAR(m2 / N, 1.0, 0.01);
  EXPECT_NEAR(m4 / N, 3.0, 0.06);
  EXPECT_NEAR(mu / N, 0.5, 0.003);
}

}  // namespace
}  // namespace contact
