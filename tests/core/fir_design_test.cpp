// FIR taps and their response (common/core/src/fir_design.cpp): the paper's taps, the
// Parks-McClellan designs for other frame rates against their spec, the magnitude response.
#include "ls/core/fir_design.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

namespace ls {
namespace {

// Independent magnitude: a symmetric FIR of odd length L = 2m+1 is, up to the linear phase,
// the real amplitude A(w) = w_m + 2 Sum_{k=1..m} w_{m+k} cos(k w).
double amplitudeSymmetric(const std::vector<double>& taps, double freqHz, double fps) {
  const std::size_t m = taps.size() / 2;
  const double w = 2.0 * std::numbers::pi * freqHz / fps;
  double a = taps[m];
  for (std::size_t k = 1; k <= m; ++k) a += 2.0 * taps[m + k] * std::cos(static_cast<double>(k) * w);
  return a;
}

TEST(FirDesign, PaperTapsNormalisedToUnitDcGain) {
  const double raw[9] = {0.06216, 0.01296, -0.13816, 0.28315, 0.65223,
                         0.28315, -0.13816, 0.01296, 0.06216};
  const std::span<const double> t = paperTaps();
  ASSERT_EQ(t.size(), 9u);
  double sum = 0.0;
  for (std::size_t k = 0; k < 9; ++k) {
    EXPECT_NEAR(t[k], raw[k] / 1.09245, 1e-12) << k;
    EXPECT_EQ(t[k], t[8 - k]);
    sum += t[k];
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_NEAR(attenuationDb(t, 0.0, 21.0), 0.0, 1e-12);
}

TEST(FirDesign, AttenuationAgreesWithSymmetricAmplitude) {
  const std::vector<double> paper(paperTaps().begin(), paperTaps().end());
  for (double f = 0.0; f <= 10.5; f += 0.25) {
    const double direct = -20.0 * std::log10(std::abs(amplitudeSymmetric(paper, f, 21.0)));
    EXPECT_NEAR(attenuationDb(paper, f, 21.0), direct, 1e-9) << f;
  }
  // Two-tap average: |H| = |cos(pi f / fps)|, a zero at Nyquist (floored at 300 dB).
  const std::vector<double> avg = {0.5, 0.5};
  EXPECT_NEAR(attenuationDb(avg, 5.0, 30.0), -20.0 * std::log10(std::cos(std::numbers::pi / 6)), 1e-12);
  EXPECT_NEAR(attenuationDb(avg, 15.0, 30.0), 300.0, 1e-6);
}

TEST(FirDesign, SpecEdgesStayBelowNyquist) {
  const FirSpec at21 = firSpecFor(21.0);
  EXPECT_DOUBLE_EQ(at21.passHz, 7.0);
  EXPECT_DOUBLE_EQ(at21.stopHz, 9.0);
  const FirSpec at60 = firSpecFor(60.0);
  EXPECT_DOUBLE_EQ(at60.passHz, 7.0);
  EXPECT_DOUBLE_EQ(at60.stopHz, 9.0);
  const FirSpec at15 = firSpecFor(15.0);
  EXPECT_NEAR(at15.passHz, 5.0, 1e-12);
  EXPECT_NEAR(at15.stopHz, 15.0 * 3.0 / 7.0, 1e-12);
  for (double fps : {0.0, 0.5, 1.0, 2.0, 7.0, 14.0, 18.0, 20.9, 21.0, 500.0, 1000.0, 5000.0,
                     std::numeric_limits<double>::quiet_NaN()}) {
    const FirSpec s = firSpecFor(fps);
    EXPECT_GE(s.fps, 1.0);
    EXPECT_LE(s.fps, 1000.0);
    EXPECT_GT(s.passHz, 0.0);
    EXPECT_LT(s.passHz, s.stopHz);
    EXPECT_LT(s.stopHz, 0.5 * s.fps) << fps;
  }
}

// The promise of each design, checked on its own grid with the symmetric amplitude.
void expectMeetsSpec(const FirDesign& d) {
  const FirSpec& s = d.spec;
  ASSERT_FALSE(d.taps.empty());
  ASSERT_EQ(d.taps.size() % 2, 1u);
  double sum = 0.0;
  for (std::size_t k = 0; k < d.taps.size(); ++k) {
    ASSERT_TRUE(std::isfinite(d.taps[k]));
    EXPECT_EQ(d.taps[k], d.taps[d.taps.size() - 1 - k]);
    sum += d.taps[k];
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_TRUE(d.meetsSpec) << s.fps;
  const int n = 2000;
  double gMin = 1e9, gMax = -1e9;
  for (int i = 0; i <= n; ++i) {
    const double f = s.passHz * i / n;
    const double g = 20.0 * std::log10(std::abs(amplitudeSymmetric(d.taps, f, s.fps)));
    gMin = std::min(gMin, g);
    gMax = std::max(gMax, g);
  }
  EXPECT_LE(gMax - gMin, s.passRippleDb + 1e-6) << s.fps;
  EXPECT_LE(gMax, s.passRippleDb) << s.fps;
  EXPECT_GE(gMin, -s.passRippleDb) << s.fps;
  for (int i = 0; i <= n; ++i) {
    const double f = s.stopHz + (0.5 * s.fps - s.stopHz) * i / n;
    EXPECT_GE(attenuationDb(d.taps, f, s.fps), s.stopAttenuationDb - 1e-6) << s.fps << " " << f;
  }
}

TEST(FirDesign, DesignedFiltersMeetTheirSpec) {
  std::printf("filter          fps  taps  delay[ms]  A(7Hz)[dB]  A(9Hz)[dB]  pass[Hz] stop[Hz]"
              "  ripple[dB]  minA_stop[dB]\n");
  const FirDesign paper = measureFir(paperTaps(), firSpecFor(21.0));
  std::printf("paper         %5.0f  %4zu  %9.1f  %10.2f  %10.2f  %8.2f %8.2f  %10.2f  %13.2f\n", 21.0,
              paper.taps.size(), 4.0 * 1000.0 / 21.0, attenuationDb(paper.taps, 7.0, 21.0),
              attenuationDb(paper.taps, 9.0, 21.0), paper.spec.passHz, paper.spec.stopHz,
              paper.passRippleDb, paper.stopAttenuationDb);
  // The paper's stop band is what the designs promise.
  EXPECT_GE(paper.stopAttenuationDb, kStopAttenuationDb);
  for (double fps : {15.0, 25.0, 30.0, 60.0, 120.0}) {
    const FirSpec spec = firSpecFor(fps);
    const FirDesign d = designLowpassFir(spec);
    expectMeetsSpec(d);
    // The estimate is a start: the design is within 20 % of it.
    const double est = static_cast<double>(estimateFirLength(spec));
    EXPECT_LE(std::abs(static_cast<double>(d.taps.size()) - est), 0.2 * est + 2.0) << fps;
    // Shortest: two taps fewer no longer meets the spec.
    EXPECT_FALSE(measureFir(designLowpassFirOfLength(d.taps.size() - 2, spec), spec).meetsSpec);
    const double delayMs = 0.5 * static_cast<double>(d.taps.size() - 1) * 1000.0 / fps;
    // Above Nyquist a frequency aliases: print n/a there.
    char a9[16] = "       n/a";
    if (9.0 < 0.5 * fps) std::snprintf(a9, sizeof a9, "%10.2f", attenuationDb(d.taps, 9.0, fps));
    std::printf("designed      %5.0f  %4zu  %9.1f  %10.2f  %s  %8.2f %8.2f  %10.2f  %13.2f\n", fps,
                d.taps.size(), delayMs, attenuationDb(d.taps, 7.0, fps), a9, spec.passHz,
                spec.stopHz, d.passRippleDb, d.stopAttenuationDb);
  }
}

TEST(FirDesign, ExtremeFrameRatesStillMeetSpec) {
  for (double fps : {1.0, 5.0, 240.0, 1000.0}) expectMeetsSpec(designLowpassFir(firSpecFor(fps)));
}

TEST(FirDesign, InvalidSpecGivesIdentity) {
  FirSpec bad = firSpecFor(30.0);
  bad.stopHz = bad.passHz;  // no transition band
  const FirDesign d = designLowpassFir(bad);
  ASSERT_EQ(d.taps.size(), 1u);
  EXPECT_EQ(d.taps[0], 1.0);
  EXPECT_FALSE(d.meetsSpec);
  FirSpec aboveNyquist = firSpecFor(30.0);
  aboveNyquist.stopHz = 16.0;
  EXPECT_FALSE(designLowpassFir(aboveNyquist).meetsSpec);
}

TEST(FirDesign, MeasureRejectsAShortFilter) {
  // A 3-tap average cannot reach 21 dB at 9 Hz at 60 fps: the check must say so.
  const std::vector<double> avg3 = {1.0 / 3, 1.0 / 3, 1.0 / 3};
  const FirDesign d = measureFir(avg3, firSpecFor(60.0));
  EXPECT_FALSE(d.meetsSpec);
  EXPECT_LT(d.stopAttenuationDb, kStopAttenuationDb);
}

}  // namespace
}  // namespace ls
