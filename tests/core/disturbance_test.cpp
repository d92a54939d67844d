// Tests of core/src/disturbance.cpp: seeded generator, Gauss-Markov statistics, replay.
#include "rovlab/core/disturbance.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace rovlab {
namespace {

TEST(Rng, SameSeedSameSequenceOtherSeedOther) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    EXPECT_NE(x, c.next_u64());
  }
}

TEST(Rng, NormalHasUnitVariance) {
  Rng r(1);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
}

TEST(Disturbances, ConstantPartsWithoutRandomness) {
  DisturbanceParams p;
  p.current.constant_ned = Vec3(0.1, -0.2, 0);
  p.cable.constant_body << 1, 2, 3, 0, 0, 0.5;
  Disturbances d(p, 0.1);
  for (int n = 0; n < 50; ++n) {
    const auto& s = d.at_tick(n);
    EXPECT_EQ(s.v_c_ned, p.current.constant_ned);
    EXPECT_EQ(s.tau_c, p.cable.constant_body);
  }
}

TEST(Disturbances, GaussMarkovHasItsStationaryDeviationAndCorrelation) {
  DisturbanceParams p;
  p.current.random.sigma = 0.05;
  p.current.random.time_constant = 5.0;
  p.seed = 9;
  Disturbances d(p, 0.1);
  const int n = 400000;
  double s2 = 0, lag = 0, prev = 0;
  for (int k = 0; k < n; ++k) {
    const double x = d.at_tick(k).v_c_ned(0);
    s2 += x * x;
    if (k) lag += x * prev;
    prev = x;
  }
  EXPECT_NEAR(std::sqrt(s2 / n), 0.05, 0.004);
  // one-step correlation exp(-h/T)
  EXPECT_NEAR(lag / s2, std::exp(-0.1 / 5.0), 0.01);
}

TEST(Disturbances, ReplayReturnsTheRecordedSamples) {
  std::vector<DisturbanceSample> rec(3);
  rec[1].v_c_ned = Vec3(1, 2, 3);
  rec[2].tau_c(0) = 7;
  Disturbances d(rec);
  EXPECT_EQ(d.at_tick(1).v_c_ned, Vec3(1, 2, 3));
  EXPECT_EQ(d.at_tick(2).tau_c(0), 7);
  EXPECT_EQ(d.at_tick(10).tau_c(0), 7);  // the last is held
}

}  // namespace
}  // namespace rovlab
