// BudgetController against synthetic cost models: it converges to the frame-time target, holds
// without oscillating on a steady stream, follows a stream whose light count changes, and a
// controller without hysteresis (the negative control) does oscillate, so the oscillation check
// can fail.
#include "ls/client/budget_controller.h"

#include <cmath>
#include <cstdint>
#include <functional>
#include <set>
#include <vector>

#include <gtest/gtest.h>

namespace ls::client {
namespace {

// Frame time of a level: fixed part + per light + per shadow map, with +-noise (deterministic).
struct CostModel {
  double fixedMs = 2.0;
  double perLightMs = 0.01;
  double perShadowMs = 0.4;
  double noise = 0.03;  // relative, uniform in [-noise, noise]
  std::uint64_t state = 12345;
  double operator()(const BudgetLevel& l) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const double u = static_cast<double>(state >> 11) / 9007199254740992.0;  // [0, 1)
    const double clean = fixedMs + perLightMs * static_cast<double>(l.lights) +
                         perShadowMs * static_cast<double>(l.shadows);
    return clean * (1.0 + noise * (2.0 * u - 1.0));
  }
  double clean(const BudgetLevel& l) const {
    return fixedMs + perLightMs * static_cast<double>(l.lights) +
           perShadowMs * static_cast<double>(l.shadows);
  }
};

struct Trace {
  std::vector<BudgetLevel> levels;  // per frame, the level it was rendered at
  std::vector<double> ms;
};

Trace simulate(BudgetController& c, CostModel& cost, int frames,
               const std::function<void(int)>& each = {}) {
  Trace t;
  for (int f = 0; f < frames; ++f) {
    if (each) each(f);
    const BudgetLevel l = c.level();
    const double ms = cost(l);
    t.levels.push_back(l);
    t.ms.push_back(ms);
    c.update(ms);
  }
  return t;
}

// Level changes in frames [from, to).
int changesIn(const Trace& t, int from, int to) {
  int n = 0;
  for (int f = std::max(from, 1); f < to; ++f) n += t.levels[f] == t.levels[f - 1] ? 0 : 1;
  return n;
}

// A-B-A-B: the number of returns to a light count left two changes before, in [from, to).
int oscillations(const Trace& t, int from, int to) {
  std::vector<std::size_t> seq;
  for (int f = from; f < to; ++f) {
    if (seq.empty() || seq.back() != t.levels[f].lights) seq.push_back(t.levels[f].lights);
  }
  int n = 0;
  for (std::size_t i = 2; i < seq.size(); ++i) n += seq[i] == seq[i - 2] ? 1 : 0;
  return n;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(BudgetController, OffReturnsEverything) {
  BudgetOptions o;
  o.targetMs = 0.0;
  o.maxShadows = 16;
  BudgetController c(o);
  c.setAvailable(216);
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(c.update(1000.0));
  EXPECT_EQ(c.level().lights, 216u);
  EXPECT_EQ(c.level().shadows, 16u);
  c.setAvailable(8);
  EXPECT_EQ(c.level().lights, 8u);
  EXPECT_EQ(c.level().shadows, 8u);  // Smax is clipped to the light count
}

TEST(BudgetController, LadderIsDistinctAndDescending) {
  BudgetOptions o;
  o.targetMs = 10.0;
  o.maxShadows = 16;
  BudgetController c(o);
  for (std::size_t n : {0u, 1u, 2u, 8u, 72u, 216u, 1024u}) {
    c.setAvailable(n);
    const auto& ladder = c.ladder();
    ASSERT_FALSE(ladder.empty());
    EXPECT_EQ(ladder.front().lights, n);
    EXPECT_EQ(ladder.front().shadows, std::min<std::size_t>(16, n));
    EXPECT_EQ(ladder.back().lights, std::min<std::size_t>(1, n));
    EXPECT_EQ(ladder.back().shadows, 0u);
    for (std::size_t i = 1; i < ladder.size(); ++i) {
      EXPECT_LE(ladder[i].lights, ladder[i - 1].lights);
      EXPECT_LE(ladder[i].shadows, ladder[i - 1].shadows);
      EXPECT_FALSE(ladder[i] == ladder[i - 1]);
      EXPECT_LE(ladder[i].shadows, ladder[i].lights);
    }
  }
}

TEST(BudgetController, ConvergesAndHoldsWithoutOscillation) {
  for (double target : {6.0, 10.0, 16.0, 33.0}) {
    SCOPED_TRACE(target);
    BudgetOptions o;
    o.targetMs = target;
    o.maxShadows = 64;
    BudgetController c(o);
    c.setAvailable(1024);
    CostModel cost;  // 1024 lights + 64 maps cost 2 + 10.24 + 25.6 = 37.8 ms
    const Trace t = simulate(c, cost, 4000);
    // Converged within 400 frames, then held: at most one change and no A-B-A in 3600 frames.
    EXPECT_LE(changesIn(t, 400, 4000), 1);
    EXPECT_EQ(oscillations(t, 400, 4000), 0);
    const std::vector<double> tail(t.ms.begin() + 400, t.ms.end());
    const double m = median(tail);
    if (cost.clean({1024, 64}) <= target) {
      EXPECT_EQ(t.levels.back().lights, 1024u);  // everything fits: top level
    } else {
      EXPECT_LE(m, target * 1.0);   // holds the target
      EXPECT_GE(m, target * 0.65);  // without giving away more than a step or two
    }
  }
}

TEST(BudgetController, EverythingFitsStaysAtTheTop) {
  BudgetOptions o;
  o.targetMs = 100.0;
  o.maxShadows = 16;
  BudgetController c(o);
  c.setAvailable(216);
  CostModel cost;
  const Trace t = simulate(c, cost, 1000);
  EXPECT_EQ(c.changes(), 0u);
  EXPECT_EQ(t.levels.back().lights, 216u);
  EXPECT_EQ(t.levels.back().shadows, 16u);
}

TEST(BudgetController, RecoversAfterALoadSpike) {
  BudgetOptions o;
  o.targetMs = 16.0;
  o.maxShadows = 32;
  BudgetController c(o);
  c.setAvailable(1024);
  CostModel cost;
  simulate(c, cost, 800);
  const BudgetLevel steady = c.level();
  // The machine slows down 2x for 300 frames, then recovers.
  CostModel slow = cost;
  slow.fixedMs *= 2;
  slow.perLightMs *= 2;
  slow.perShadowMs *= 2;
  const Trace during = simulate(c, slow, 300);
  EXPECT_LT(c.level().lights, steady.lights);
  EXPECT_LE(median(std::vector<double>(during.ms.begin() + 100, during.ms.end())), 16.0);
  // Back up, held: climbs again within ~2000 frames (back-offs included) without overshooting
  // the target for long.
  const Trace after = simulate(c, cost, 3000);
  EXPECT_GE(c.level().lights, steady.lights / 2);
  EXPECT_LE(median(std::vector<double>(after.ms.begin() + 2000, after.ms.end())), 16.0);
  EXPECT_EQ(oscillations(after, 2000, 3000), 0);
}

TEST(BudgetController, FollowsAStreamWhoseLightCountChanges) {
  BudgetOptions o;
  o.targetMs = 12.0;
  o.maxShadows = 16;
  BudgetController c(o);
  CostModel cost;
  // 1024 lights for 1500 frames, then 216 for 1500, then 1024 again.
  auto available = [](int f) -> std::size_t { return f < 1500 || f >= 3000 ? 1024 : 216; };
  const Trace t = simulate(c, cost, 4500, [&](int f) { c.setAvailable(available(f)); });
  for (int f = 0; f < 4500; ++f) ASSERT_LE(t.levels[f].lights, available(f)) << f;
  // Each phase converges within 500 frames and holds the target after that.
  for (int phase = 0; phase < 3; ++phase) {
    SCOPED_TRACE(phase);
    const int from = phase * 1500 + 500, to = phase * 1500 + 1500;
    EXPECT_LE(changesIn(t, from, to), 1);
    EXPECT_EQ(oscillations(t, from, to), 0);
    const double m = median(std::vector<double>(t.ms.begin() + from, t.ms.begin() + to));
    EXPECT_LE(m, 12.0);
  }
  // 216 lights with 16 maps cost 2 + 2.16 + 6.4 = 10.6 ms: the 216 phase renders them all.
  EXPECT_EQ(t.levels[2999].lights, 216u);
  EXPECT_EQ(t.levels[2999].shadows, 16u);
  // 1024 lights do not fit (2 + 10.24 + 6.4 = 18.6 ms): fewer, in both 1024 phases.
  EXPECT_LT(t.levels[1499].lights, 1024u);
  EXPECT_LT(t.levels[4499].lights, 1024u);
}

TEST(BudgetController, NegativeControlWithoutHysteresisOscillates) {
  // No hold band, no prediction, no back-off: the same steady stream flips between two levels.
  BudgetOptions o;
  o.targetMs = 16.0;
  o.maxShadows = 64;
  o.lowerBand = 1.0;
  o.predictUp = false;
  o.holdFrames = 0;
  BudgetController c(o);
  c.setAvailable(1024);
  CostModel cost;
  const Trace t = simulate(c, cost, 4000);
  EXPECT_GT(oscillations(t, 400, 4000), 20);
}

TEST(BudgetController, IgnoresNonFiniteAndNegativeTimes) {
  BudgetOptions o;
  o.targetMs = 10.0;
  BudgetController c(o);
  c.setAvailable(216);
  for (int i = 0; i < 100; ++i) {
    EXPECT_FALSE(c.update(std::nan("")));
    EXPECT_FALSE(c.update(-5.0));
    EXPECT_FALSE(c.update(INFINITY));
  }
  EXPECT_EQ(c.level().lights, 216u);
}

TEST(BudgetController, ZeroLightsIsOneLevel) {
  BudgetOptions o;
  o.targetMs = 10.0;
  BudgetController c(o);
  c.setAvailable(0);
  EXPECT_EQ(c.ladder().size(), 1u);
  for (int i = 0; i < 50; ++i) c.update(100.0);
  EXPECT_EQ(c.level().lights, 0u);
  EXPECT_EQ(c.level().shadows, 0u);
}

}  // namespace
}  // namespace ls::client
