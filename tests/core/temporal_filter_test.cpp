// The temporal filter of the light stream (common/core/src/temporal_filter.cpp): DC gain, step
// response and delay, power preservation, and every defined edge case (start-up, gaps, light
// count changes, cancelling directions, zero power, non-finite input).
#include "ls/core/temporal_filter.h"

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/count_allocations.h"  // replaces operator new for this binary

namespace ls {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

std::uint64_t periodNs(double fps) { return static_cast<std::uint64_t>(std::llround(1e9 / fps)); }

glm::vec3 randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  for (;;) {
    const glm::vec3 v(n(rng), n(rng), n(rng));
    const float l = glm::length(v);
    if (l > 1e-3f) return v / l;
  }
}

LightSet randomSet(std::size_t n, std::mt19937_64& rng) {
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  LightSet s;
  for (std::size_t i = 0; i < n; ++i) s.push(randomUnit(rng), glm::vec3(u(rng), u(rng), u(rng)));
  return s;
}

TemporalFilterOptions optionsFor(FilterKind kind, double fps) {
  TemporalFilterOptions o;
  o.kind = kind;
  o.fps = fps;
  return o;
}

// Every kind the filter offers, with a frame rate that suits it.
std::vector<TemporalFilterOptions> allKinds() {
  return {optionsFor(FilterKind::PaperFir21Hz, 21.0), optionsFor(FilterKind::DesignedFir, 60.0),
          optionsFor(FilterKind::DesignedFir, 15.0), optionsFor(FilterKind::Iir, 21.0),
          optionsFor(FilterKind::Iir, 60.0), optionsFor(FilterKind::None, 30.0)};
}

bool allFinite(const LightSet& s) {
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(s.direction[i][c]) || !std::isfinite(s.rgb[i][c])) return false;
  return true;
}

void expectValid(const LightSet& s, const char* what) {
  ASSERT_TRUE(allFinite(s)) << what;
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_NEAR(glm::length(s.direction[i]), 1.0f, 1e-5f) << what << " light " << i;
    for (int c = 0; c < 3; ++c) EXPECT_GE(s.rgb[i][c], 0.0f) << what;
  }
}

void expectSumIs(const LightSet& s, const glm::dvec3& p, double rel, const char* what) {
  const glm::dvec3 sum = s.totalRgb();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], p[c], rel * std::max(1.0, std::abs(p[c]))) << what;
}

TEST(TemporalFilter, DefaultIsThePaperFirAt21Hz) {
  const TemporalFilter f;
  EXPECT_EQ(f.kind(), FilterKind::PaperFir21Hz);
  EXPECT_EQ(f.fps(), 21.0);
  ASSERT_EQ(f.taps().size(), 9u);
  const double raw[9] = {0.06216, 0.01296, -0.13816, 0.28315, 0.65223,
                         0.28315, -0.13816, 0.01296, 0.06216};
  double sum = 0.0;
  for (std::size_t k = 0; k < 9; ++k) {
    EXPECT_NEAR(f.taps()[k], raw[k] / 1.09245, 1e-12);
    sum += f.taps()[k];
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_EQ(f.delayFrames(), 4.0);
  EXPECT_NEAR(f.delayMs(), 4000.0 / 21.0, 1e-9);
  EXPECT_NEAR(f.delayMs(30.0), 4000.0 / 30.0, 1e-9);
  EXPECT_EQ(f.gapFillLimitFrames(), 9u);
  EXPECT_EQ(kindFor(21.0), FilterKind::PaperFir21Hz);
  EXPECT_EQ(kindFor(20.5), FilterKind::PaperFir21Hz);
  EXPECT_EQ(kindFor(21.5), FilterKind::PaperFir21Hz);
  EXPECT_EQ(kindFor(21.6), FilterKind::DesignedFir);
  EXPECT_EQ(kindFor(30.0), FilterKind::DesignedFir);
  EXPECT_EQ(kindFor(15.0), FilterKind::DesignedFir);
}

TEST(TemporalFilter, DesignedKindUsesTheDesign) {
  const TemporalFilter f(optionsFor(FilterKind::DesignedFir, 60.0));
  const FirDesign d = designLowpassFir(firSpecFor(60.0));
  ASSERT_EQ(f.taps().size(), d.taps.size());
  for (std::size_t k = 0; k < d.taps.size(); ++k) EXPECT_EQ(f.taps()[k], d.taps[k]);
  EXPECT_EQ(f.delayFrames(), 0.5 * static_cast<double>(d.taps.size() - 1));
  EXPECT_GE(f.attenuationDb(9.0), kStopAttenuationDb);
}

// DC gain 1 from frame 0 (start-up padding): a constant input comes out unchanged.
TEST(TemporalFilter, ConstantInputUnchangedFromTheStart) {
  std::mt19937_64 rng(11);
  const LightSet in = randomSet(200, rng);
  const glm::dvec3 power = in.totalRgb();
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    LightSet out;
    for (int t = 0; t < 80; ++t) {
      f.process(in, power, static_cast<std::uint64_t>(t) * periodNs(o.fps), out);
      ASSERT_EQ(out.size(), in.size());
      for (std::size_t i = 0; i < in.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
          ASSERT_NEAR(out.direction[i][c], in.direction[i][c], 2e-6f) << int(o.kind) << " t " << t;
          ASSERT_NEAR(out.rgb[i][c], in.rgb[i][c], 1e-5f * std::max(1.0f, in.rgb[i][c]));
        }
      }
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(f.filteredPower()[c], power[c], 1e-9 * power[c]);
    }
  }
}

// A step in power (1 -> 3) and in direction (a -> b, 90 degrees apart) at frame s.
struct StepRun {
  std::vector<double> power;            // filtered power, channel 0
  std::vector<glm::vec3> direction;     // filtered direction of light 0
};

StepRun runStep(TemporalFilter& f, int s, int frames, glm::vec3 a, glm::vec3 b) {
  StepRun r;
  LightSet out;
  for (int t = 0; t < frames; ++t) {
    LightSet in;
    const bool after = t >= s;
    in.push(after ? b : a, glm::vec3(after ? 3.0f : 1.0f));
    f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(f.fps()), out);
    r.power.push_back(f.filteredPower().x);
    r.direction.push_back(out.direction[0]);
  }
  return r;
}

TEST(TemporalFilter, FirStepSettlesAfterOrderAndCrossesMidpointAtDelay) {
  const glm::vec3 a(1.0f, 0.0f, 0.0f), b(0.0f, 0.0f, 1.0f);
  for (const TemporalFilterOptions& o :
       {optionsFor(FilterKind::PaperFir21Hz, 21.0), optionsFor(FilterKind::DesignedFir, 30.0),
        optionsFor(FilterKind::DesignedFir, 60.0)}) {
    TemporalFilter f(o);
    const int d = static_cast<int>(f.delayFrames());
    const int m = 2 * d;  // order
    const int s = 20;
    const StepRun r = runStep(f, s, s + m + 10, a, b);
    for (int t = 0; t < s; ++t) EXPECT_NEAR(r.power[t], 1.0, 1e-12) << t;
    // After delay + M/2 = M frames every tap sees the new value.
    for (int t = s + m; t < s + m + 10; ++t) {
      EXPECT_NEAR(r.power[t], 3.0, 1e-12) << t;
      EXPECT_NEAR(glm::length(r.direction[t] - b), 0.0f, 1e-6f) << t;
    }
    // One frame earlier the oldest tap still sees the old value.
    EXPECT_GT(std::abs(r.power[s + m - 1] - 3.0), 1e-6);
    // Midpoint 2 is crossed between s + D - 1 and s + D; a symmetric FIR's step response is
    // antisymmetric about the delay: y[s+D-1] + y[s+D] = 1 + 3.
    EXPECT_LT(r.power[s + d - 1], 2.0);
    EXPECT_GT(r.power[s + d], 2.0);
    EXPECT_NEAR(r.power[s + d - 1] + r.power[s + d], 4.0, 1e-12);
    // The direction: the bisector of a and b lies between the same two frames.
    const glm::vec3 mid = glm::normalize(a + b);
    EXPECT_LT(glm::dot(r.direction[s + d - 1], b), glm::dot(mid, b));
    EXPECT_GT(glm::dot(r.direction[s + d], b), glm::dot(mid, b));
  }
}

TEST(TemporalFilter, IirHasDcGainOneNoOvershootAndItsStatedDelay) {
  for (double fps : {21.0, 30.0, 60.0}) {
    TemporalFilter f(optionsFor(FilterKind::Iir, fps));
    EXPECT_TRUE(f.taps().empty());
    EXPECT_NEAR(f.attenuationDb(0.0), 0.0, 1e-9);
    // -3 dB at the cutoff min(7, fps/3) Hz.
    EXPECT_NEAR(f.attenuationDb(firSpecFor(fps).passHz), 10.0 * std::log10(2.0), 1e-6) << fps;
    const int s = 5;
    const StepRun r = runStep(f, s, 200, glm::vec3(1, 0, 0), glm::vec3(0, 0, 1));
    for (int t = 0; t < s; ++t) EXPECT_NEAR(r.power[t], 1.0, 1e-12);
    for (int t = s; t < 200; ++t) {
      EXPECT_GE(r.power[t], r.power[t - 1] - 1e-12) << "monotone";
      EXPECT_LE(r.power[t], 3.0 + 1e-12) << "no overshoot";
    }
    EXPECT_NEAR(r.power.back(), 3.0, 1e-9);
    // Group delay at DC = Sum_k k h[k] = Sum_n (1 - g[n]), g the unit step response.
    double area = 0.0;
    for (int t = s; t < 200; ++t) area += (3.0 - r.power[t]) / 2.0;
    EXPECT_NEAR(area, f.delayFrames(), 1e-6) << fps;
  }
  // At 21 fps the IIR lags less than one frame, the paper FIR four.
  EXPECT_LT(TemporalFilter(optionsFor(FilterKind::Iir, 21.0)).delayFrames(), 1.0);
}

TEST(TemporalFilter, NoneIsTheIdentityWithZeroDelay) {
  std::mt19937_64 rng(5);
  TemporalFilter f(optionsFor(FilterKind::None, 30.0));
  EXPECT_EQ(f.delayFrames(), 0.0);
  EXPECT_EQ(f.delayMs(), 0.0);
  LightSet out;
  for (int t = 0; t < 20; ++t) {
    const LightSet in = randomSet(static_cast<std::size_t>(t * 7 % 50), rng);
    f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * 33'000'000u, out);
    ASSERT_EQ(out.size(), in.size());
    for (std::size_t i = 0; i < in.size(); ++i) {
      EXPECT_EQ(out.direction[i], in.direction[i]);
      EXPECT_EQ(out.rgb[i], in.rgb[i]);
    }
  }
}

// Power: Sum rgb_out equals the filtered power, which equals an independent convolution of the
// power sequence (clamped at 0); the lights keep their relative colours.
TEST(TemporalFilter, PowerIsTheFilteredPowerAndColoursAreKept) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0.2, 3.0);
  TemporalFilter f;
  const std::span<const double> w = f.taps();
  std::vector<glm::dvec3> powers;
  LightSet out;
  for (int t = 0; t < 60; ++t) {
    LightSet in = randomSet(64, rng);
    // The frame's power need not be Sum rgb (e.g. an exact integral): scale it randomly.
    const glm::dvec3 p = in.totalRgb() * glm::dvec3(u(rng), u(rng), u(rng));
    powers.push_back(p);
    f.process(in, p, static_cast<std::uint64_t>(t) * periodNs(21.0), out);
    glm::dvec3 expect(0.0);
    for (std::size_t k = 0; k < w.size(); ++k)
      expect += w[k] * powers[static_cast<std::size_t>(std::max(0, t - static_cast<int>(k)))];
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(f.filteredPower()[c], std::max(0.0, expect[c]), 1e-9 * powers[0][c]);
    }
    expectSumIs(out, f.filteredPower(), 1e-5, "sum = filtered power");
    // Relative colours: out_i / in_i is the same for every light, per channel.
    for (int c = 0; c < 3; ++c) {
      const double r0 = out.rgb[0][c] / in.rgb[0][c];
      for (std::size_t i = 1; i < in.size(); ++i)
        EXPECT_NEAR(out.rgb[i][c] / in.rgb[i][c], r0, 1e-5 * r0);
    }
  }
}

TEST(TemporalFilter, PowerOverWideDynamicRange) {
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    LightSet out;
    for (int t = 0; t < 40; ++t) {
      LightSet in;
      const float scale = (t % 2) ? 1e8f : 1e-8f;
      for (int i = 0; i < 16; ++i) in.push(glm::vec3(0, 0, 1), glm::vec3(scale * float(i + 1)));
      f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(o.fps), out);
      expectValid(out, "dynamic range");
      expectSumIs(out, f.filteredPower(), 1e-5, "dynamic range");
    }
  }
}

// Start-up: fewer frames than taps; the first frame fills the history.
TEST(TemporalFilter, StartUpPadsWithTheFirstFrame) {
  TemporalFilter f;
  LightSet in;
  in.push(glm::vec3(0, 1, 0), glm::vec3(2.0f));
  const LightSet first = f.process(in, in.totalRgb(), 0);
  EXPECT_TRUE(f.lastFrame().historyReset);
  EXPECT_NEAR(first.direction[0].y, 1.0f, 1e-6f);
  EXPECT_NEAR(f.filteredPower().x, 2.0, 1e-12);
  // Second frame differs: the output mixes it with the padded first frame: w0 x1 + (1 - w0) x0.
  in.rgb[0] = glm::vec3(4.0f);
  f.process(in, in.totalRgb(), periodNs(21.0));
  EXPECT_FALSE(f.lastFrame().historyReset);
  EXPECT_NEAR(f.filteredPower().x, 2.0 + 2.0 * f.taps()[0], 1e-12);
}

TEST(TemporalFilter, LightCountChangesStartOwnHistories) {
  for (const TemporalFilterOptions& o : allKinds()) {
    // ref sees light 0 only: light 0's output must not depend on the other lights.
    TemporalFilter f(o), ref(o);
    const std::uint64_t dt = periodNs(o.fps);
    const glm::vec3 a(1, 0, 0), b(0, 1, 0), c(0, 0, 1), a2 = glm::normalize(glm::vec3(1, 1, 0));
    std::uint64_t t = 0;
    auto step = [&](const LightSet& in) {
      LightSet solo;
      solo.push(in.direction[0], in.rgb[0]);
      const LightSet out = f.process(in, in.totalRgb(), t);
      const LightSet r = ref.process(solo, solo.totalRgb(), t);
      t += dt;
      EXPECT_NEAR(glm::length(out.direction[0] - r.direction[0]), 0.0f, 1e-7f) << int(o.kind);
      return out;
    };
    LightSet one, two;
    one.push(a, glm::vec3(1.0f));
    for (int k = 0; k < 12; ++k) step(one);
    // Grow: light 1 appears with direction b and must come out as b exactly (own padding).
    two.push(a, glm::vec3(1.0f));
    two.push(b, glm::vec3(1.0f));
    LightSet out = step(two);
    EXPECT_EQ(f.lastFrame().newLights, 1u);
    EXPECT_NEAR(glm::length(out.direction[1] - b), 0.0f, 1e-6f) << int(o.kind);
    // Light 0 changes now; light 1 keeps b, then vanishes.
    two.direction[0] = a2;
    for (int k = 0; k < 3; ++k) out = step(two);
    EXPECT_NEAR(glm::length(out.direction[1] - b), 0.0f, 1e-6f);
    step(one);
    // Light 1 comes back with direction c: its old history (b) is gone.
    two.direction[1] = c;
    out = step(two);
    EXPECT_EQ(f.lastFrame().newLights, 1u);
    EXPECT_NEAR(glm::length(out.direction[1] - c), 0.0f, 1e-6f) << int(o.kind);
    if (o.kind == FilterKind::None) {
      EXPECT_NEAR(glm::length(out.direction[0] - a2), 0.0f, 1e-6f);
    }
    // An empty frame is valid.
    out = f.process(LightSet{}, glm::dvec3(0.0), t);
    EXPECT_TRUE(out.empty());
  }
}

TEST(TemporalFilter, RandomLightCountEveryFrameNeverNaN) {
  std::mt19937_64 rng(99);
  std::uniform_int_distribution<std::size_t> size(0, 300);
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    LightSet out;
    for (int t = 0; t < 150; ++t) {
      const LightSet in = randomSet(size(rng), rng);
      f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(o.fps), out);
      ASSERT_EQ(out.size(), in.size());
      expectValid(out, "random sizes");
      if (!in.empty()) expectSumIs(out, f.filteredPower(), 1e-5, "random sizes");
    }
  }
}

// Per-light constant directions survive any sequence of sizes: index bookkeeping is right.
TEST(TemporalFilter, RandomSizesKeepPerLightConstants) {
  std::mt19937_64 rng(3);
  std::vector<glm::vec3> fixed(300);
  for (glm::vec3& d : fixed) d = randomUnit(rng);
  std::uniform_int_distribution<std::size_t> size(0, 300);
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    LightSet out;
    for (int t = 0; t < 60; ++t) {
      LightSet in;
      const std::size_t n = size(rng);
      for (std::size_t i = 0; i < n; ++i) in.push(fixed[i], glm::vec3(1.0f));
      f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(o.fps), out);
      for (std::size_t i = 0; i < n; ++i)
        ASSERT_NEAR(glm::length(out.direction[i] - fixed[i]), 0.0f, 2e-6f) << int(o.kind);
    }
  }
}

TEST(TemporalFilter, AntipodeFlipEveryFrameStaysFinite) {
  const glm::vec3 d = glm::normalize(glm::vec3(0.3f, -0.4f, 0.8f));
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    LightSet out;
    for (int t = 0; t < 50; ++t) {
      LightSet in;
      in.push((t % 2) ? -d : d, glm::vec3(1.0f));
      in.push(d, glm::vec3(1.0f));  // a steady neighbour is unaffected
      f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(o.fps), out);
      expectValid(out, "antipode");
      EXPECT_NEAR(glm::length(out.direction[1] - d), 0.0f, 2e-6f);
      // The filtered vector is +-d times a gain; its direction is +-d.
      EXPECT_NEAR(std::abs(glm::dot(out.direction[0], d)), 1.0f, 1e-5f) << int(o.kind);
    }
  }
}

TEST(TemporalFilter, CancellingDirectionFallsBackToNewestInput) {
  // Flip every frame: the paper FIR passes Nyquist at |H| = 0.084, so with a threshold of 0.5
  // every filtered vector "cancels" and the output is the newest input; with the default
  // 1e-3 it does not, and the output is the sign of the filtered vector instead.
  const glm::vec3 d(0, 0, 1);
  TemporalFilterOptions strict;
  strict.minFilteredNorm = 0.5f;
  TemporalFilter f(strict), g;
  int differ = 0;
  for (int t = 0; t < 40; ++t) {
    LightSet in;
    const glm::vec3 cur = (t % 2) ? -d : d;
    in.push(cur, glm::vec3(1.0f));
    const LightSet a = f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(21.0));
    const LightSet b = g.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(21.0));
    if (t >= 9) {
      EXPECT_EQ(f.lastFrame().directionFallbacks, 1u);
      EXPECT_EQ(a.direction[0], cur);
      EXPECT_EQ(g.lastFrame().directionFallbacks, 0u);
      differ += glm::dot(b.direction[0], cur) < 0.0f;
    }
  }
  EXPECT_GT(differ, 0);
  // An exact cancellation: two-light history a, -a with taps (.5, .5) is not reachable with
  // the stock kinds; a step to the antipode passes near zero and must stay finite.
  TemporalFilter h;
  for (int t = 0; t < 30; ++t) {
    LightSet in;
    in.push(t < 10 ? d : -d, glm::vec3(1.0f));
    const LightSet o = h.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(21.0));
    expectValid(o, "step to antipode");
  }
}

TEST(TemporalFilter, ZeroPowerFrames) {
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    LightSet out;
    for (int t = 0; t < 40; ++t) {
      LightSet in;
      const bool dark = t >= 10 && t < 25;
      for (int i = 0; i < 8; ++i)
        in.push(glm::vec3(0, 0, 1), dark ? glm::vec3(0.0f) : glm::vec3(float(i + 1)));
      f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(o.fps), out);
      expectValid(out, "zero power");
      expectSumIs(out, f.filteredPower(), 1e-5, "zero power");
      // After 15 dark frames the fade-out is over (the 60 fps design's 31 taps excepted).
      if (t == 24 && !(o.kind == FilterKind::DesignedFir && o.fps > 30.0)) {
        EXPECT_NEAR(f.filteredPower().x, 0.0, 1e-3) << int(o.kind);
      }
      if (o.kind == FilterKind::None && dark) {
        EXPECT_EQ(f.filteredPower().x, 0.0);
      }
    }
  }
  // All black from the start: output black, finite.
  TemporalFilter f;
  LightSet in;
  in.push(glm::vec3(0, 0, 1), glm::vec3(0.0f));
  for (int t = 0; t < 12; ++t) {
    const LightSet out = f.process(in, glm::dvec3(0.0), static_cast<std::uint64_t>(t) * periodNs(21.0));
    expectValid(out, "black");
    EXPECT_EQ(out.rgb[0], glm::vec3(0.0f));
  }
}

// Power never goes negative although the FIR's taps do (a step down to black undershoots).
TEST(TemporalFilter, FilteredPowerIsClampedAtZero) {
  TemporalFilter f;
  bool clamped = false;
  for (int t = 0; t < 30; ++t) {
    LightSet in;
    in.push(glm::vec3(0, 0, 1), glm::vec3(t < 10 ? 1.0f : 0.0f));
    const LightSet out = f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * periodNs(21.0));
    // Unclamped: 1 - cumulative taps; negative where the taps' partial sums exceed 1.
    double unclamped = 0.0;
    for (std::size_t k = 0; k < 9; ++k) unclamped += (t - static_cast<int>(k) < 10) ? f.taps()[k] : 0.0;
    clamped |= unclamped < 0.0;
    EXPECT_NEAR(f.filteredPower().x, std::max(0.0, unclamped), 1e-12) << t;
    EXPECT_GE(out.rgb[0].x, 0.0f);
  }
  EXPECT_TRUE(clamped) << "the test should exercise the clamp";
}

// Gaps: a short one is filled by repeating the last frame, a long one resets.
TEST(TemporalFilter, ShortGapRepeatsTheLastFrame) {
  std::mt19937_64 rng(8);
  for (const TemporalFilterOptions& o : allKinds()) {
    if (o.kind == FilterKind::None) continue;
    TemporalFilter gap(o), ref(o);
    const std::uint64_t dt = periodNs(o.fps);
    std::vector<LightSet> frames;
    for (int k = 0; k < 12; ++k) frames.push_back(randomSet(20, rng));
    // ref sees frames 0..5, then frame 5 three more times, then 6..; gap skips 3 timestamps.
    LightSet a, b;
    std::uint64_t t = 0;
    for (int k = 0; k < 6; ++k, t += dt) {
      gap.process(frames[k], frames[k].totalRgb(), t, a);
      ref.process(frames[k], frames[k].totalRgb(), t, b);
    }
    for (int r = 0; r < 3; ++r, t += dt) ref.process(frames[5], frames[5].totalRgb(), t, b);
    for (int k = 6; k < 12; ++k, t += dt) {
      gap.process(frames[k], frames[k].totalRgb(), t, a);
      ref.process(frames[k], frames[k].totalRgb(), t, b);
      if (k == 6) {
        EXPECT_EQ(gap.lastFrame().missingFrames, 3u);
        EXPECT_EQ(gap.lastFrame().filledFrames, 3u);
        EXPECT_FALSE(gap.lastFrame().historyReset);
      }
      for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_NEAR(glm::length(a.direction[i] - b.direction[i]), 0.0f, 1e-6f) << int(o.kind);
        EXPECT_NEAR(glm::length(a.rgb[i] - b.rgb[i]), 0.0f, 1e-5f);
      }
    }
  }
}

TEST(TemporalFilter, TenFrameGapResetsHistory) {
  std::mt19937_64 rng(4);
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    const std::uint64_t dt = periodNs(o.fps);
    LightSet out;
    std::uint64_t t = 0;
    for (int k = 0; k < 10; ++k, t += dt) {
      const LightSet in = randomSet(30, rng);
      f.process(in, in.totalRgb(), t, out);
    }
    // 10 frames missing: t jumps by 11 periods.
    t += 10 * dt;
    const LightSet next = randomSet(30, rng);
    f.process(next, next.totalRgb(), t, out);
    EXPECT_EQ(f.lastFrame().missingFrames, 10u);
    expectValid(out, "gap");
    const bool resets = f.gapFillLimitFrames() < 10 && o.kind != FilterKind::None;
    EXPECT_EQ(f.lastFrame().historyReset, resets) << int(o.kind);
    if (f.lastFrame().historyReset) {
      // Like start-up: the output is the new frame itself.
      for (std::size_t i = 0; i < next.size(); ++i) {
        EXPECT_NEAR(glm::length(out.direction[i] - next.direction[i]), 0.0f, 2e-6f);
        EXPECT_NEAR(glm::length(out.rgb[i] - next.rgb[i]), 0.0f, 1e-5f);
      }
    }
  }
  // The 60 fps design has 31 taps: a 10-frame gap is filled, not reset.
  TemporalFilter long60(optionsFor(FilterKind::DesignedFir, 60.0));
  EXPECT_GT(long60.gapFillLimitFrames(), 10u);
}

TEST(TemporalFilter, TimeGoingBackwardsResetsAndEqualTimeIsNextFrame) {
  TemporalFilter f;
  LightSet in;
  in.push(glm::vec3(0, 0, 1), glm::vec3(1.0f));
  f.process(in, in.totalRgb(), 5'000'000'000u);
  f.process(in, in.totalRgb(), 5'000'000'000u);
  EXPECT_FALSE(f.lastFrame().historyReset);
  EXPECT_EQ(f.lastFrame().missingFrames, 0u);
  f.process(in, in.totalRgb(), 1'000'000'000u);
  EXPECT_TRUE(f.lastFrame().historyReset);
  // A huge jump (years) is a reset, not an overflow.
  f.process(in, in.totalRgb(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_TRUE(f.lastFrame().historyReset);
  // reset() makes the next frame a start-up frame.
  f.reset();
  f.process(in, in.totalRgb(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_TRUE(f.lastFrame().historyReset);
}

TEST(TemporalFilter, NonFiniteInputIsSanitised) {
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    const std::uint64_t dt = periodNs(o.fps);
    const glm::vec3 d0 = glm::normalize(glm::vec3(1, 2, 3));
    LightSet good;
    good.push(d0, glm::vec3(1.0f));
    good.push(d0, glm::vec3(2.0f));
    std::uint64_t t = 0;
    for (int k = 0; k < 10; ++k, t += dt) f.process(good, good.totalRgb(), t);
    // A NaN direction: replaced by the light's previous direction.
    LightSet bad = good;
    bad.direction[0] = glm::vec3(kNaN, 0.0f, 1.0f);
    LightSet out = f.process(bad, good.totalRgb(), t);
    t += dt;
    expectValid(out, "nan direction");
    EXPECT_NEAR(glm::length(out.direction[0] - d0), 0.0f, 2e-6f);
    EXPECT_EQ(f.lastFrame().sanitizedValues, 1u);
    // NaN / Inf / negative rgb and a NaN power: rgb -> 0, power -> Sum rgb.
    bad = good;
    bad.rgb[0] = glm::vec3(kNaN, kInf, -1.0f);
    out = f.process(bad, glm::dvec3(std::nan(""), 3.0, -std::numeric_limits<double>::infinity()), t);
    t += dt;
    expectValid(out, "nan rgb");
    EXPECT_EQ(f.lastFrame().sanitizedValues, 5u);
    expectSumIs(out, f.filteredPower(), 1e-5, "nan rgb");
    // A zero-length direction on a new light (no history): +z.
    bad = good;
    bad.push(glm::vec3(0.0f), glm::vec3(1.0f));
    out = f.process(bad, bad.totalRgb(), t);
    t += dt;
    expectValid(out, "zero direction");
    EXPECT_EQ(out.direction[2], glm::vec3(0, 0, 1));
    // Everything non-finite in the very first frame of a fresh filter.
    TemporalFilter g(o);
    LightSet junk;
    for (int i = 0; i < 5; ++i) junk.push(glm::vec3(kNaN), glm::vec3(kInf));
    out = g.process(junk, glm::dvec3(std::nan("")), 0);
    expectValid(out, "junk");
    // Huge but finite values stay finite.
    LightSet huge;
    for (int i = 0; i < 4; ++i) huge.push(glm::vec3(1e30f, 0, 0), glm::vec3(3e38f));
    out = g.process(huge, huge.totalRgb() * 10.0, dt);
    expectValid(out, "huge");
    // Denormal rgb with a normal power: the scale overflows float, the output must not.
    LightSet tiny;
    for (int i = 0; i < 4; ++i) tiny.push(glm::vec3(0, 0, 1), glm::vec3(1e-44f));
    TemporalFilter h(o);
    out = h.process(tiny, glm::dvec3(1.0), 0);
    expectValid(out, "denormal");
    expectSumIs(out, h.filteredPower(), 1e-5, "denormal");
  }
}

// Random garbage of every kind, for every filter: the output is always finite and valid.
TEST(TemporalFilter, FuzzNeverProducesNaN) {
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  std::uniform_int_distribution<int> pick(0, 19);
  std::uniform_int_distribution<std::size_t> size(0, 64);
  const float specials[] = {kNaN, kInf, -kInf, 0.0f, -0.0f, 1e-30f, 1e30f, -1.0f};
  auto value = [&]() { return pick(rng) == 0 ? specials[pick(rng) % 8] : u(rng); };
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    LightSet out;
    std::uint64_t t = 0;
    for (int k = 0; k < 300; ++k) {
      LightSet in;
      const std::size_t n = size(rng);
      for (std::size_t i = 0; i < n; ++i)
        in.push(glm::vec3(value(), value(), value()),
                glm::vec3(std::abs(value()), std::abs(value()), std::abs(value())));
      const glm::dvec3 p(value(), value(), value());
      t += (pick(rng) == 0) ? periodNs(o.fps) * static_cast<std::uint64_t>(pick(rng)) : periodNs(o.fps);
      if (pick(rng) == 0) t /= 2;  // time going backwards now and then
      f.process(in, p, t, out);
      ASSERT_EQ(out.size(), n);
      expectValid(out, "fuzz");
      ASSERT_TRUE(std::isfinite(f.filteredPower().x));
    }
  }
}

// After warm-up at the largest light count, process() into a reused output allocates nothing,
// for every kind, whatever the sizes, gaps and sanitising.
TEST(TemporalFilter, NoAllocationPerFrameAfterWarmUp) {
  std::mt19937_64 rng(77);
  std::vector<LightSet> frames;
  for (std::size_t n : {1024u, 300u, 0u, 1024u, 17u, 800u}) frames.push_back(randomSet(n, rng));
  frames[4].direction[3] = glm::vec3(kNaN);
  for (const TemporalFilterOptions& o : allKinds()) {
    TemporalFilter f(o);
    LightSet out;
    const std::uint64_t dt = periodNs(o.fps);
    std::uint64_t t = 0;
    for (int k = 0; k < 3; ++k, t += dt) f.process(frames[0], frames[0].totalRgb(), t, out);
    const std::size_t before = test::allocationCount.load();
    for (int k = 0; k < 60; ++k) {
      const LightSet& in = frames[static_cast<std::size_t>(k) % frames.size()];
      t += (k % 13 == 12) ? 4 * dt : dt;  // a gap now and then
      f.process(in, in.totalRgb(), t, out);
    }
    EXPECT_EQ(test::allocationCount.load(), before) << int(o.kind);
  }
}

TEST(TemporalFilter, ReportsDelaysAndAttenuations) {
  std::printf("kind          fps  delay[frames]  delay[ms]  A(7Hz)[dB]  A(9Hz)[dB]\n");
  for (const TemporalFilterOptions& o :
       {optionsFor(FilterKind::PaperFir21Hz, 21.0), optionsFor(FilterKind::DesignedFir, 15.0),
        optionsFor(FilterKind::DesignedFir, 25.0), optionsFor(FilterKind::DesignedFir, 30.0),
        optionsFor(FilterKind::DesignedFir, 60.0), optionsFor(FilterKind::DesignedFir, 120.0),
        optionsFor(FilterKind::Iir, 21.0), optionsFor(FilterKind::Iir, 30.0),
        optionsFor(FilterKind::Iir, 60.0), optionsFor(FilterKind::Iir, 120.0)}) {
    const TemporalFilter f(o);
    const char* name = o.kind == FilterKind::PaperFir21Hz ? "paper"
                       : o.kind == FilterKind::DesignedFir ? "designed" : "iir";
    char a9[16] = "       n/a";
    if (9.0 < 0.5 * o.fps) std::snprintf(a9, sizeof a9, "%10.2f", f.attenuationDb(9.0));
    std::printf("%-10s %6.0f  %13.3f  %9.1f  %10.2f  %s\n", name, o.fps, f.delayFrames(),
                f.delayMs(), f.attenuationDb(7.0), a9);
    EXPECT_GT(f.delayFrames(), 0.0);
    EXPECT_TRUE(std::isfinite(f.attenuationDb(7.0)));
  }
}

}  // namespace
}  // namespace ls

namespace ls {
namespace {

// perLightPower: each light's rgb is filtered with the same taps as its direction, then scaled
// so that the set sums to the filtered total power (temporal_filter.h).
TEST(TemporalFilter, PerLightPowerFiltersEachLightsShare) {
  for (TemporalFilterOptions o : allKinds()) {
    o.perLightPower = true;
    TemporalFilter f(o);
    TemporalFilterOptions total = o;
    total.perLightPower = false;
    TemporalFilter g(total);
    std::mt19937_64 rng(7);
    const auto period = static_cast<std::uint64_t>(1e9 / o.fps);
    const LightSet base = randomSet(12, rng);
    // The alternation's amplitude that passes: the filter's gain at the Nyquist rate.
    const double gain = std::pow(10.0, -f.attenuationDb(0.5 * f.fps()) / 20.0);
    const auto settled = static_cast<int>(f.gapFillLimitFrames());  // the start is forgotten
    for (int t = 0; t < settled + 12; ++t) {
      LightSet in = base;
      // Power moves between lights 0 and 1 from frame to frame (what cell weights of a noisy
      // map do); the total stays the same.
      const float a = (t % 2 == 0) ? 1.0f : 3.0f;
      in.rgb[0] = glm::vec3(a);
      in.rgb[1] = glm::vec3(4.0f - a);
      const glm::dvec3 power = in.totalRgb();
      const LightSet out = f.process(in, power, static_cast<std::uint64_t>(t) * period);
      const LightSet ref = g.process(in, power, static_cast<std::uint64_t>(t) * period);
      expectValid(out, "per-light");
      // The total and the directions are those of the total-power filter.
      expectSumIs(out, g.filteredPower(), 1e-5, "per-light sum");
      for (std::size_t i = 0; i < out.size(); ++i)
        EXPECT_EQ(out.direction[i], ref.direction[i]) << i;
      if (o.kind == FilterKind::None) {
        for (std::size_t i = 0; i < out.size(); ++i)
          for (int c = 0; c < 3; ++c) EXPECT_NEAR(out.rgb[i][c], ref.rgb[i][c], 1e-5f * ref.rgb[i][c]);
        continue;
      }
      if (t >= settled) {
        // Lights 0 and 1 swap 1 and 3 every frame: filtered, each carries 2 +- the filter's
        // Nyquist gain (the low-pass removes the alternation), the total-power filter passes it.
        const double share = out.rgb[0].y / out.totalRgb().y * in.totalRgb().y;
        EXPECT_LT(gain, 0.7) << int(o.kind);
        EXPECT_NEAR(share, 2.0, gain + 0.01) << int(o.kind) << " t " << t;
        EXPECT_NEAR(ref.rgb[0].y / ref.totalRgb().y * in.totalRgb().y, a, 0.05 * a);
      }
    }
  }
}

TEST(TemporalFilter, PerLightPowerReproducesAConstantInputAndStartsNewLights) {
  for (TemporalFilterOptions o : allKinds()) {
    o.perLightPower = true;
    TemporalFilter f(o);
    std::mt19937_64 rng(3);
    const LightSet in = randomSet(10, rng);
    const auto period = static_cast<std::uint64_t>(1e9 / o.fps);
    for (int t = 0; t < 5; ++t) {
      const LightSet out = f.process(in, in.totalRgb(), static_cast<std::uint64_t>(t) * period);
      for (std::size_t i = 0; i < in.size(); ++i)
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(out.rgb[i][c], in.rgb[i][c], 1e-4f) << i;
    }
    // Two more lights: they start with their own value; the sum is the power given.
    LightSet more = in;
    more.push(glm::vec3(0, 0, 1), glm::vec3(5.0f));
    more.push(glm::vec3(1, 0, 0), glm::vec3(0.5f));
    const LightSet out = f.process(more, more.totalRgb(), 5 * period);
    ASSERT_EQ(out.size(), 12u);
    expectValid(out, "grown");
    EXPECT_NEAR(out.rgb[10].x / out.totalRgb().x, 5.0 / more.totalRgb().x, 0.05);
  }
}

// perLightExtent: each light's extent is filtered as its square with the same taps; directions
// and powers are those of the filter without it.
TEST(TemporalFilter, PerLightExtentIsSteadyAndLeavesTheRestAlone) {
  for (TemporalFilterOptions o : allKinds()) {
    o.perLightPower = true;
    const TemporalFilterOptions plain = o;
    o.perLightExtent = true;
    TemporalFilter f(o), g(plain);
    std::mt19937_64 rng(11);
    const LightSet base = randomSet(9, rng);
    const auto period = static_cast<std::uint64_t>(1e9 / o.fps);
    const double gain = std::pow(10.0, -f.attenuationDb(0.5 * f.fps()) / 20.0);
    const auto settled = static_cast<int>(f.gapFillLimitFrames());
    std::vector<float> extent(base.size(), 0.2f), filtered;
    LightSet out, ref;
    for (int t = 0; t < settled + 12; ++t) {
      LightSet in = base;
      in.rgb[0] = glm::vec3(t % 2 == 0 ? 1.0f : 3.0f);
      // Light 0's extent alternates between 0.1 and 0.3 (squares 0.01 and 0.09, mean 0.05);
      // light 1 is a point; light 2 sends nonsense, taken as 0.
      extent[0] = t % 2 == 0 ? 0.1f : 0.3f;
      extent[1] = 0.0f;
      extent[2] = t % 3 == 0 ? NAN : -1.0f;
      const std::uint64_t ts = static_cast<std::uint64_t>(t) * period;
      f.process(in, extent, in.totalRgb(), ts, out, filtered);
      g.process(in, in.totalRgb(), ts, ref);
      ASSERT_EQ(filtered.size(), in.size());
      EXPECT_EQ(out.direction, ref.direction);
      for (std::size_t i = 0; i < in.size(); ++i)
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(out.rgb[i][c], ref.rgb[i][c], 1e-5f * ref.rgb[i][c]);
      for (const float e : filtered) {
        EXPECT_TRUE(std::isfinite(e));
        EXPECT_GE(e, 0.0f);
      }
      EXPECT_EQ(filtered[1], 0.0f);
      EXPECT_EQ(filtered[2], 0.0f);
      for (std::size_t i = 3; i < in.size(); ++i) EXPECT_NEAR(filtered[i], 0.2f, 1e-5f) << i;
      if (o.kind == FilterKind::None) {
        EXPECT_EQ(filtered[0], extent[0]);
      } else if (t >= settled) {
        // The square's alternation (+- 0.04) passes only with the Nyquist gain (plus what is
        // left of the start's transient, < 1e-3 of it).
        const double sq = static_cast<double>(filtered[0]) * filtered[0];
        EXPECT_NEAR(sq, 0.05, 0.04 * gain + 1e-4) << t;
      }
    }
    // Without the option (or the overload) nothing is filtered: the output is cleared.
    std::vector<float> none = {1.0f};
    g.process(base, extent, base.totalRgb(), 100 * period, ref, none);
    EXPECT_TRUE(none.empty());
  }
}

}  // namespace
}  // namespace ls
