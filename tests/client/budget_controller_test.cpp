// BudgetController against synthetic cost models: it converges to the frame-time target, holds
// without oscillating on a steady stream, follows a stream whose light count changes, and a
// controller without hysteresis (the negative control) does oscillate, so the oscillation check
// can fail.
#include "ls/client/budget_controller.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <set>
#include <string>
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

// ---------------------------------------------------------------------------------------------
// LevelBudget: the stream's levels as the light ladder, the shadow maps on their own.

const std::vector<std::size_t> kLevels = {8, 24, 72, 216, 648};

// Frame time = a * lights + b * shadows + c, with +-noise (deterministic), as in CostModel.
struct LinearCost {
  double perLight = 0.05, perShadow = 2.0, fixed = 5.0, noise = 0.03;
  std::uint64_t state = 777;
  double clean(std::size_t l, std::size_t s) const {
    return perLight * static_cast<double>(l) + perShadow * static_cast<double>(s) + fixed;
  }
  double operator()(std::size_t l, std::size_t s) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const double u = static_cast<double>(state >> 11) / 9007199254740992.0;
    return clean(l, s) * (1.0 + noise * (2.0 * u - 1.0));
  }
};

struct LevelRun {
  std::vector<int> level;             // per frame, the level rendered
  std::vector<std::size_t> shadows;   // ... and its shadow maps
  std::vector<double> ms;
};

// Renders `frames` frames; the subscription reaches a new level `lag` frames after it is asked
// for (frames of the old level meanwhile, as StreamClient's make-before-break delivers them).
LevelRun runLevels(LevelBudget& c, LinearCost& cost, int frames, int lag = 2,
                   const std::function<void(int)>& each = {}) {
  LevelRun r;
  int shown = c.level(), asked = c.level(), since = 0;
  for (int f = 0; f < frames; ++f) {
    if (each) each(f);
    if (c.level() != asked) {
      asked = c.level();
      since = 0;
    }
    if (shown != asked && ++since > lag) shown = asked;
    const std::size_t s = c.shadows();
    const std::size_t lights = kLevels[static_cast<std::size_t>(shown)];
    const double ms = cost(lights, std::min(s, lights));
    r.level.push_back(shown);
    r.shadows.push_back(s);
    r.ms.push_back(ms);
    c.update(ms, shown, s);
  }
  return r;
}

int levelChanges(const LevelRun& r, int from, int to) {
  int n = 0;
  for (int f = std::max(from, 1); f < to; ++f)
    n += r.level[f] != r.level[f - 1] || r.shadows[f] != r.shadows[f - 1] ? 1 : 0;
  return n;
}

// The largest level whose frame with all its shadow maps (min(16, n)) costs at most T.
int largestFitting(const LinearCost& cost, double target) {
  int best = 0;
  for (std::size_t k = 0; k < kLevels.size(); ++k)
    if (cost.clean(kLevels[k], std::min<std::size_t>(16, kLevels[k])) <= target) best = static_cast<int>(k);
  return best;
}

LevelBudget levelBudget(double targetMs, double bytesPerSecond = 0.0) {
  LevelBudgetOptions o;
  o.targetMs = targetMs;
  o.bytesPerSecond = bytesPerSecond;
  o.maxShadows = 16;
  return LevelBudget(o);
}

TEST(LevelBudget, ShadowLadderIsDistinctDescendingToZero) {
  LevelBudget c = levelBudget(50.0);
  const std::vector<std::size_t>& s = c.shadowLadder();
  ASSERT_GE(s.size(), 3u);
  EXPECT_EQ(s.front(), 16u);
  EXPECT_EQ(s.back(), 0u);
  for (std::size_t i = 1; i < s.size(); ++i) EXPECT_LT(s[i], s[i - 1]);
  ASSERT_TRUE(c.setLevels(kLevels, 4, 4));
  EXPECT_EQ(c.level(), 4);
  EXPECT_EQ(c.shadows(), 16u);
  ASSERT_TRUE(c.setLevels(kLevels, 0, 4));
  EXPECT_EQ(c.shadows(), 8u);  // no more maps than the level has lights
  EXPECT_FALSE(c.setLevels({}, 0, 0));
  EXPECT_FALSE(c.active());
}

TEST(LevelBudget, ReachesTheRightLevelAndHoldsItFor1000Frames) {
  // 0.05 ms a light, 2 ms a shadow map, 5 ms fixed, target 55 ms: 216 lights with 16 maps cost
  // 47.8 ms, 648 lights 69.4 ms. From above and from below.
  for (const int start : {4, 0}) {
    LinearCost cost;
    LevelBudget c = levelBudget(55.0);
    ASSERT_TRUE(c.setLevels(kLevels, start, 4));
    const LevelRun r = runLevels(c, cost, 1400);
    const int want = largestFitting(cost, 55.0);
    ASSERT_EQ(want, 3);
    EXPECT_EQ(r.level.back(), want) << "from level " << start;
    EXPECT_EQ(r.shadows.back(), 16u) << "from level " << start;
    EXPECT_EQ(levelChanges(r, 400, 1400), 0) << "from level " << start;
    std::vector<double> tail(r.ms.begin() + 400, r.ms.end());
    EXPECT_LE(median(tail), 55.0);
    ASSERT_TRUE(c.msPerLight());
    EXPECT_NEAR(*c.msPerLight(), cost.perLight, 0.2 * cost.perLight);
  }
}

TEST(LevelBudget, ACostStepTakesLightsFirstThenShadowsAndBack) {
  LinearCost cost;
  LevelBudget c = levelBudget(55.0);
  ASSERT_TRUE(c.setLevels(kLevels, 4, 4));
  (void)runLevels(c, cost, 300);
  ASSERT_EQ(c.level(), 3);
  ASSERT_EQ(c.shadows(), 16u);
  const std::size_t before = c.changes().size();
  cost.fixed = 40.0;  // something else takes 35 ms of every frame
  const LevelRun r = runLevels(c, cost, 1500);
  const std::vector<LevelChange>& ch = c.changes();
  ASSERT_GT(ch.size(), before + 1);
  // Every change after the step: first the light level goes down, the shadow maps kept (only
  // clipped to the level's lights); shadow maps go only once the lights are at the floor.
  bool shadowsGiven = false;
  int prevLevel = 3;
  std::size_t prevShadows = 16;
  for (std::size_t i = before; i < ch.size(); ++i) {
    const LevelChange& e = ch[i];
    SCOPED_TRACE(e.why);
    if (e.level < prevLevel) {
      EXPECT_FALSE(shadowsGiven) << "lights went down after shadow maps did";
      EXPECT_EQ(e.shadows, std::min(prevShadows, kLevels[static_cast<std::size_t>(e.level)]));
    } else if (e.shadows < prevShadows) {
      EXPECT_EQ(e.level, 0) << "shadow maps given up above the light floor";
      shadowsGiven = true;
    }
    prevLevel = e.level;
    prevShadows = e.shadows;
  }
  EXPECT_TRUE(shadowsGiven);
  EXPECT_EQ(c.level(), 0);
  EXPECT_LT(c.shadows(), 8u);
  EXPECT_GT(c.shadows(), 0u);
  EXPECT_LE(cost.clean(8, c.shadows()), 55.0);
  EXPECT_EQ(levelChanges(r, 500, 1500), 0);

  // The load goes: shadow maps come back before lights, up to the level's lights each time.
  const std::size_t mid = c.changes().size();
  cost.fixed = 5.0;
  (void)runLevels(c, cost, 1500);
  ASSERT_GT(c.changes().size(), mid);
  prevLevel = c.changes()[mid - 1].level;
  prevShadows = c.changes()[mid - 1].shadows;
  for (std::size_t i = mid; i < c.changes().size(); ++i) {
    const LevelChange& e = c.changes()[i];
    SCOPED_TRACE(e.why);
    if (e.level > prevLevel) {
      EXPECT_EQ(prevShadows, std::min<std::size_t>(16, kLevels[static_cast<std::size_t>(prevLevel)]))
          << "more lights while shadow maps were missing";
    }
    prevLevel = e.level;
    prevShadows = e.shadows;
  }
  EXPECT_EQ(c.level(), 3);
  EXPECT_EQ(c.shadows(), 16u);
}

TEST(LevelBudget, LightsThatDoNotHelpKeepTheLevelAndGiveShadowMaps) {
  // Lights nearly free (0.002 ms each), 20 ms a shadow map: fewer lights would save 1 ms of
  // 330; the measurement says so and the maps go instead, the level stays above the floor.
  LinearCost cost;
  cost.perLight = 0.002;
  cost.perShadow = 20.0;
  cost.fixed = 10.0;
  LevelBudget c = levelBudget(100.0);
  ASSERT_TRUE(c.setLevels(kLevels, 4, 4));
  const LevelRun r = runLevels(c, cost, 1200);
  EXPECT_GE(c.level(), 3);  // one step down at most (before the cost per light is measured)
  EXPECT_LT(c.shadows(), 16u);
  EXPECT_LE(cost.clean(kLevels[static_cast<std::size_t>(c.level())], c.shadows()), 100.0);
  EXPECT_EQ(levelChanges(r, 400, 1200), 0);
  bool said = false;
  for (const LevelChange& e : c.changes()) said = said || e.why.find("would save") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(LevelBudget, FramesOfTheLevelBeingLeftAreNotMeasured) {
  // Frames of another level than the controller's (the old subscription) never complete a
  // window: a slow switch cannot be mistaken for the new level's cost.
  LevelBudget c = levelBudget(50.0);
  ASSERT_TRUE(c.setLevels(kLevels, 4, 4));
  for (int f = 0; f < 100; ++f) c.update(200.0, 4, 16);  // over budget: asks for less
  ASSERT_LT(c.level(), 4);
  const std::uint64_t windows = c.windows();
  for (int f = 0; f < 100; ++f) c.update(200.0, 4, 16);  // still the old level shown
  EXPECT_EQ(c.windows(), windows);
  for (int f = 0; f < 8; ++f) c.update(30.0, c.level(), c.shadows());
  EXPECT_EQ(c.windows(), windows + 1);
}

// Level k's bytes/s on the wire: fps * (n_k * 8 + 200), and 300 B/s of other topics.
double levelRate(int k) { return 30.0 * (static_cast<double>(kLevels[static_cast<std::size_t>(k)]) * 8.0 + 200.0); }
constexpr double kOtherRate = 300.0;

// One rate window per call: the level subscribed measured alone.
int runRate(LevelBudget& c, int windows) {
  int changes = 0;
  for (int w = 0; w < windows; ++w) changes += c.updateRate(levelRate(c.level()), kOtherRate) ? 1 : 0;
  return changes;
}

TEST(LevelBudget, RateBudgetPicksTheLargestLevelWhoseMeasuredBytesFit) {
  const double budget = 80000.0;  // 216 lights: 58140 B/s; 648: 161820 B/s
  int want = 0;
  for (int k = 0; k < static_cast<int>(kLevels.size()); ++k)
    if (levelRate(k) + kOtherRate <= budget) want = k;
  ASSERT_EQ(want, 3);
  // The stream's own estimate is off (6 bytes a light and 100 a message): only its shape helps
  // the first step up; the measurements decide.
  std::vector<double> estimate;
  for (std::size_t n : kLevels) estimate.push_back(30.0 * (static_cast<double>(n) * 6.0 + 100.0));
  for (const int start : {4, 0, 2}) {
    LevelBudget c = levelBudget(0.0, budget);
    ASSERT_TRUE(c.setLevels(kLevels, start, 4, estimate));
    runRate(c, 20);
    EXPECT_EQ(c.level(), want) << "from level " << start;
    EXPECT_EQ(c.shadows(), 16u);
    EXPECT_EQ(runRate(c, 1000), 0) << "from level " << start;  // holds
  }
  // A budget just below a level's measured rate: never that level, and no flapping at its edge.
  LevelBudget edge = levelBudget(0.0, levelRate(3) + kOtherRate - 1.0);
  ASSERT_TRUE(edge.setLevels(kLevels, 0, 4, estimate));
  runRate(edge, 20);
  EXPECT_EQ(edge.level(), 2);
  EXPECT_EQ(runRate(edge, 1000), 0);
}

TEST(LevelBudget, RateCapsTheFrameBudget) {
  // Frames cheap enough for every level, bytes for level 2 only: the rate decides.
  LinearCost cost;
  cost.perLight = 0.001;
  cost.perShadow = 0.1;
  LevelBudget c = levelBudget(50.0, levelRate(2) + kOtherRate + 100.0);
  ASSERT_TRUE(c.setLevels(kLevels, 4, 4));
  for (int w = 0; w < 30; ++w) {
    (void)runLevels(c, cost, 30);
    c.updateRate(levelRate(c.level()), kOtherRate);
  }
  EXPECT_EQ(c.level(), 2);
  EXPECT_EQ(c.rateLevel(), 2);
  EXPECT_EQ(c.shadows(), 16u);
}

}  // namespace
}  // namespace ls::client
