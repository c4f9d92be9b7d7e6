// ToneAdaptation and the Reinhard scale (no GL).
#include "ls/render/tonemap.h"

#include <cmath>

#include <gtest/gtest.h>

namespace ls::render {
namespace {

TEST(ToneAdaptation, FirstUpdateTakesTheInput) {
  ToneAdaptation a(0.5);
  EXPECT_FALSE(a.initialised());
  EXPECT_DOUBLE_EQ(a.update(-2.5, 0.016), -2.5);
  EXPECT_TRUE(a.initialised());
}

TEST(ToneAdaptation, SteadyOnConstantInput) {
  ToneAdaptation a(0.5);
  a.update(1.25, 0.0);
  for (int i = 0; i < 600; ++i) {
    const double before = std::exp(a.adapted());
    a.update(1.25, 1.0 / 60.0);
    // Frame-to-frame change of the exposure scale below 0.5 % (here: none at all).
    EXPECT_LT(std::abs(std::exp(a.adapted()) / before - 1.0), 0.005);
  }
  EXPECT_NEAR(a.adapted(), 1.25, 1e-12);
}

TEST(ToneAdaptation, ReachesNinetyPercentOfAStepWithinTheStatedTime) {
  const double tau = 0.5;
  ToneAdaptation a(tau);
  const double t90 = a.timeToReach(0.9);
  EXPECT_NEAR(t90, tau * std::log(10.0), 1e-12);  // 1.151 s
  a.update(0.0, 0.0);
  const double dt = 1.0 / 60.0;
  double t = 0;
  while (a.adapted() < 0.9 * 3.0 && t < 10) {
    a.update(3.0, dt);
    t += dt;
  }
  EXPECT_LE(t, t90 + dt);
  EXPECT_GE(t, t90 - dt);  // not faster than stated either
  // Independent of the frame rate: 10 Hz reaches the same value at the same time.
  ToneAdaptation b(tau);
  b.update(0.0, 0.0);
  for (int i = 0; i < 10; ++i) b.update(3.0, 0.1);
  ToneAdaptation c(tau);
  c.update(0.0, 0.0);
  for (int i = 0; i < 1000; ++i) c.update(3.0, 0.001);
  EXPECT_NEAR(b.adapted(), c.adapted(), 1e-9);
  EXPECT_NEAR(b.adapted(), 3.0 * (1 - std::exp(-1.0 / tau)), 1e-9);
}

TEST(ToneAdaptation, IgnoresBadInput) {
  ToneAdaptation a(0.5);
  a.update(1.0, 0.0);
  EXPECT_DOUBLE_EQ(a.update(NAN, 0.1), 1.0);
  EXPECT_DOUBLE_EQ(a.update(INFINITY, 0.1), 1.0);
  EXPECT_DOUBLE_EQ(a.update(5.0, -1.0), 1.0);
  EXPECT_DOUBLE_EQ(a.update(5.0, NAN), 1.0);
  ToneAdaptation bad(-3.0);  // a bad time constant falls back to 0.5 s
  EXPECT_DOUBLE_EQ(bad.timeConstant(), 0.5);
  a.reset();
  EXPECT_DOUBLE_EQ(a.update(-4.0, 0.1), -4.0);
}

TEST(Reinhard, ScaleMapsTheLogAverageToTheKey) {
  EXPECT_NEAR(reinhardScale(std::log(2.0), std::nullopt) * 2.0, kReinhardKey, 1e-12);
  EXPECT_NEAR(reinhardScale(0.0, 1.0), 2.0, 1e-12);  // fixed EV: 2^EV
  EXPECT_NEAR(reinhardScale(0.0, -2.0), 0.25, 1e-12);
  EXPECT_TRUE(std::isfinite(reinhardScale(NAN, std::nullopt)));
  EXPECT_TRUE(std::isfinite(reinhardScale(-1e9, std::nullopt)));
}

}  // namespace
}  // namespace ls::render
