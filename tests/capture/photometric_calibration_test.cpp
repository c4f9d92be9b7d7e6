#include "ls/capture/photometric_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace ls::capture {
namespace {

// ---------------------------------------------------------------------------------------------
// The paper's logarithmic HDR sensor, simulated: code = a ln L + b over eight decades
// (L = 1e-3 .. 1e5 -> codes ~200 .. ~3884 of 12 bits), per-pixel noise sigma = 1 code,
// quantised; a patch's code is the mean of its pixels.

constexpr double kA = 200.0;
constexpr double kB = 200.0 - kA * -6.907755278982137;  // L = 1e-3 -> code 200
constexpr int kBits = 12;

double trueCode(double L) { return kA * std::log(L) + kB; }

Patch simulatePatch(double L, int pixels, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 1.0);
  double sum = 0.0;
  for (int i = 0; i < pixels; ++i) {
    sum += std::clamp(std::round(trueCode(L) + noise(rng)), 0.0, 4095.0);
  }
  return {L, sum / pixels, 0};
}

const double kFitLuminances[6] = {2e-3, 5e-2, 1.0, 30.0, 1e3, 5e4};
const double kCheckLuminances[2] = {0.2, 8e3};

TEST(LogFit, ExactPatchesRecoverTheParameters) {
  std::vector<Patch> fit;
  for (double L : kFitLuminances) fit.push_back({L, trueCode(L), 0});
  Result<LogFit> f = fitLogResponse(fit, kBits);
  ASSERT_TRUE(f.ok()) << f.error();
  EXPECT_NEAR(f->a, kA, 1e-9 * kA);
  EXPECT_NEAR(f->b, kB, 1e-9 * kB);
  EXPECT_LT(f->rmsCodeResidual, 1e-9);
  EXPECT_LT(f->maxRelativeError, 1e-10);
  ASSERT_EQ(f->residuals.size(), 6u);
  EXPECT_EQ(f->response().model(), Response::Model::Logarithmic);
}

TEST(LogFit, SixNoisyPatchesRecoverEightDecadesWithinOnePercent) {
  // 20 noise streams; every one must hold the bound. Patches are 10x10 pixels.
  double worstDense = 0.0, worstLut = 0.0, worstCheck = 0.0, worstRms = 0.0, worstFitErr = 0.0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    std::vector<Patch> fit, check;
    for (double L : kFitLuminances) fit.push_back(simulatePatch(L, 100, rng));
    for (double L : kCheckLuminances) check.push_back(simulatePatch(L, 100, rng));
    Result<LogFit> f = fitLogResponse(fit, kBits);
    ASSERT_TRUE(f.ok()) << f.error();
    const Response r = f->response();
    worstRms = std::max(worstRms, f->rmsCodeResidual);
    worstFitErr = std::max(worstFitErr, f->maxRelativeError);

    // Dense luminances over all eight decades: L(code(L)) / L - 1.
    for (int i = 0; i <= 2000; ++i) {
      const double L = std::pow(10.0, -3.0 + 8.0 * i / 2000.0);
      const double err = std::abs(radianceAtCode(r, trueCode(L)) / L - 1.0);
      worstDense = std::max(worstDense, err);
      ASSERT_LT(err, 0.01) << "seed " << seed << " L " << L;
    }
    // The LUT itself against the true sensor's LUT on every code of the eight decades.
    const Response truth = Response::logarithmic(kA, kB, kBits);
    for (int c = 200; c <= 3884; ++c) {
      const double err = std::abs(static_cast<double>(r.lut()[static_cast<std::size_t>(c)]) /
                                      static_cast<double>(truth.lut()[static_cast<std::size_t>(c)]) - 1.0);
      worstLut = std::max(worstLut, err);
      ASSERT_LT(err, 0.01) << "seed " << seed << " code " << c;
    }
    for (const PatchResidual& res : checkResponse(r, check)) {
      worstCheck = std::max(worstCheck, std::abs(res.relativeError));
      ASSERT_LT(std::abs(res.relativeError), 0.01) << "seed " << seed << " L " << res.patch.luminance;
      ASSERT_LT(std::abs(res.codeResidual), 1.0);
    }
  }
  std::printf("log fit, 20 seeds: max dense lum error %.4f%%, max LUT error %.4f%%, max check error %.4f%%, "
              "max fit patch error %.4f%%, max rms code residual %.4f\n",
              100 * worstDense, 100 * worstLut, 100 * worstCheck, 100 * worstFitErr, worstRms);
}

TEST(LogFit, ASlopeOffByOnePercentFailsTheBound) {
  // The bound is not loose: 1% in a moves the eight-decade ends by ~9% in luminance.
  const Response wrong = Response::logarithmic(kA * 1.01, kB, kBits);
  EXPECT_GT(std::abs(radianceAtCode(wrong, trueCode(1e-3)) / 1e-3 - 1.0), 0.05);
}

TEST(CheckResponse, TableInterpolatesBetweenCodes) {
  const Response log = Response::logarithmic(kA, kB, kBits);
  const Response table = Response::table(std::vector<float>(log.lut().begin(), log.lut().end()), kBits);
  std::vector<Patch> patches;
  for (double L : {1e-3, 0.37, 12.0, 9e4}) patches.push_back({L, trueCode(L), 0});
  for (const PatchResidual& res : checkResponse(table, patches)) {
    // Linear interpolation of exp over one code: error <= (1/a)^2 / 8 ~ 3e-6, plus float rounding.
    EXPECT_LT(std::abs(res.relativeError), 1e-5) << res.patch.luminance;
    EXPECT_LT(std::abs(res.codeResidual), 1e-3) << res.patch.luminance;
  }
  for (const PatchResidual& res : checkResponse(log, patches)) EXPECT_LT(std::abs(res.relativeError), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Patches CSV

TEST(Patches, ParsesRolesCommentsAndCrlf) {
  const std::string text =
      "# gray card series, 2026-12-12\n"
      "luminance,code,role\r\n"
      "\n"
      "0.002, 957.1, fit   # darkest\n"
      "0.05,1600.5,fit\r\n"
      "  1 , 2181.6 , FIT\n"
      "0.2,1860,check\n";
  Result<PatchSet> p = parsePatches(text, "p.csv", 12);
  ASSERT_TRUE(p.ok()) << p.error();
  ASSERT_EQ(p->fit.size(), 3u);
  ASSERT_EQ(p->check.size(), 1u);
  EXPECT_EQ(p->fit[0].luminance, 0.002);
  EXPECT_EQ(p->fit[0].code, 957.1);
  EXPECT_EQ(p->fit[0].line, 4);
  EXPECT_EQ(p->fit[2].line, 6);
  EXPECT_EQ(p->check[0].code, 1860.0);
}

struct BadCsv {
  const char* text;
  const char* expect;
};

TEST(Patches, BadFilesNameTheLine) {
  const BadCsv cases[] = {
      {"luminance,code,role\n1,abc,fit\n", "p.csv:2: code 'abc' is not a number"},
      {"luminance,code,role\n1x,100,fit\n", "p.csv:2: luminance '1x' is not a number"},
      {"luminance,code,role\n1,100,fit\n-2,300,fit\n", "p.csv:3: luminance -2 must be finite and > 0"},
      {"luminance,code,role\n0,300,fit\n", "p.csv:2: luminance 0 must be finite and > 0"},
      {"luminance,code,role\n1,4095,fit\n", "p.csv:2: code 4095 is saturated"},
      {"luminance,code,role\n# c\n1,0,check\n", "p.csv:3: code 0 is saturated"},
      {"luminance,code,role\n1,5000,fit\n", "p.csv:2: code 5000 outside [0, 4095]"},
      {"luminance,code,role\n1,100\n", "p.csv:2: 2 fields, expected 3"},
      {"luminance,code,role\n1,100,train\n", "p.csv:2: role 'train' is neither fit nor check"},
      {"1,100,fit\n", "p.csv:1: expected the header"},
      {"# nothing\n\n", "p.csv: no patches"},
      {"luminance,code,role\nnan,100,fit\n", "p.csv:2: luminance nan must be finite"},
  };
  for (const BadCsv& c : cases) {
    Result<PatchSet> p = parsePatches(c.text, "p.csv", 12);
    ASSERT_FALSE(p.ok()) << c.text;
    EXPECT_NE(p.error().find(c.expect), std::string::npos) << p.error();
    EXPECT_EQ(p.error().find('\n'), std::string::npos) << p.error();
  }
  Result<PatchSet> missing = readPatches("/nonexistent_ls/patches.csv", 12);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("cannot open"), std::string::npos) << missing.error();
}

TEST(LogFit, DegenerateInputsAreErrors) {
  const std::vector<Patch> one = {{1.0, 1000.0, 4}};
  Result<LogFit> a = fitLogResponse(one, 12);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().find("at least 2 fit patches, got 1"), std::string::npos) << a.error();

  const std::vector<Patch> same = {{2.0, 1000.0, 0}, {2.0, 1010.0, 0}};
  Result<LogFit> b = fitLogResponse(same, 12);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("same luminance"), std::string::npos) << b.error();

  const std::vector<Patch> falling = {{1.0, 2000.0, 0}, {10.0, 1000.0, 0}};
  Result<LogFit> c = fitLogResponse(falling, 12);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("not > 0"), std::string::npos) << c.error();

  const std::vector<Patch> saturated = {{1.0, 2000.0, 0}, {10.0, 4095.0, 7}};
  Result<LogFit> d = fitLogResponse(saturated, 12);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("line 7: code 4095 is saturated"), std::string::npos) << d.error();

  const std::vector<Patch> negative = {{-1.0, 2000.0, 0}, {10.0, 3000.0, 0}};
  Result<LogFit> e = fitLogResponse(negative, 12);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().find("patch 1: luminance -1"), std::string::npos) << e.error();
}

// ---------------------------------------------------------------------------------------------
// Debevec-Malik on a simulated 8-bit camera with a gamma-like response:
// Z = round(255 (E dt / Xsat)^(1 / 2.2) + noise), clamped to [0, 255]; E log-uniform over
// 1e-5 .. 0.5 (4.7 decades); five exposures a factor 4 apart (1, 4, 16, 64, 256 us).

constexpr double kGamma = 2.2;
const std::vector<double> kExposures = {1.0, 4.0, 16.0, 64.0, 256.0};

struct Scene {
  int width = 96, height = 64;
  std::vector<double> E;  // per pixel
};

Scene makeScene() {
  Scene s;
  s.E.resize(static_cast<std::size_t>(s.width * s.height));
  // A smooth ramp over all pixels in log E (row-major), shuffled deterministically.
  std::mt19937 rng(11);
  for (std::size_t i = 0; i < s.E.size(); ++i) {
    s.E[i] = std::pow(10.0, -5.0 + 4.7 * static_cast<double>(i) / static_cast<double>(s.E.size() - 1));
  }
  std::shuffle(s.E.begin(), s.E.end(), rng);
  return s;
}

std::vector<RawFrame> expose(const Scene& s, std::mt19937& rng, double noiseSigma) {
  std::normal_distribution<double> noise(0.0, noiseSigma);
  std::vector<RawFrame> frames(kExposures.size());
  for (std::size_t j = 0; j < kExposures.size(); ++j) {
    const double dt = kExposures[j];
    RawFrame& f = frames[j];
    f.width = s.width;
    f.height = s.height;
    f.format = PixelFormat::Mono8;
    f.bitDepth = 8;
    f.exposure_us = dt;
    f.data.resize(s.E.size());
    for (std::size_t i = 0; i < s.E.size(); ++i) {
      const double x = std::min(1.0, s.E[i] * dt);
      f.data[i] = static_cast<std::uint8_t>(std::clamp(std::round(255.0 * std::pow(x, 1.0 / kGamma) + noise(rng)), 0.0, 255.0));
    }
  }
  return frames;
}

// Merged radiance against the truth, after the one free scale (the median of ln(E' / E)), in
// half-decade bins of the true E: the bias (mean of ln(E' / kE)) and the rms of E' / kE - 1.
struct MergeBin {
  double lo = 0.0;  // log10 E of the bin's lower edge
  double bias = 0.0, rms = 0.0;
  int count = 0;
};
struct MergeError {
  std::vector<MergeBin> bins;
  double rms = 0.0;  // over all pixels
};
MergeError mergeError(const Image& merged, const Scene& s) {
  std::vector<double> ratios(s.E.size());
  for (std::size_t i = 0; i < s.E.size(); ++i) ratios[i] = std::log(static_cast<double>(merged.rgb[3 * i]) / s.E[i]);
  std::vector<double> sorted = ratios;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double k = sorted[sorted.size() / 2];
  MergeError e;
  for (int b = 0; b < 10; ++b) e.bins.push_back({-5.0 + 0.5 * b, 0.0, 0.0, 0});
  double ss = 0.0;
  for (std::size_t i = 0; i < ratios.size(); ++i) {
    const double r = ratios[i] - k;
    const double rel = std::exp(r) - 1.0;
    ss += rel * rel;
    const int b = std::clamp(static_cast<int>(std::floor((std::log10(s.E[i]) + 5.0) / 0.5)), 0, 9);
    e.bins[static_cast<std::size_t>(b)].bias += r;
    e.bins[static_cast<std::size_t>(b)].rms += rel * rel;
    e.bins[static_cast<std::size_t>(b)].count++;
  }
  for (MergeBin& b : e.bins) {
    b.bias /= std::max(1, b.count);
    b.rms = std::sqrt(b.rms / std::max(1, b.count));
  }
  e.rms = std::sqrt(ss / static_cast<double>(ratios.size()));
  return e;
}

std::string binTable(const MergeError& e) {
  std::string out;
  char buf[96];
  for (const MergeBin& b : e.bins) {
    std::snprintf(buf, sizeof buf, " [1e%.1f: bias %+.2f%% rms %.2f%%]", b.lo, 100 * b.bias, 100 * b.rms);
    out += buf;
  }
  return out;
}

TEST(DebevecMalik, RecoversAGammaCurveAndMergesRelativeRadiance) {
  const Scene scene = makeScene();
  std::mt19937 rng(5);
  const std::vector<RawFrame> frames = expose(scene, rng, 0.5);
  Result<DebevecFit> fit = fitDebevecMalik(frames, kExposures);
  ASSERT_TRUE(fit.ok()) << fit.error();
  ASSERT_EQ(fit->g.size(), 256u);
  EXPECT_EQ(fit->response.model(), Response::Model::Table);
  EXPECT_EQ(fit->response.bits(), 8);
  EXPECT_TRUE(checkTable(fit->response.lut(), 8).ok());
  EXPECT_NEAR(fit->g[128], 0.0, 1e-9);

  // Curve shape: g(z) - g(128) against the true gamma curve 2.2 ln(z / 128) over the codes that
  // carry weight (the hat is 0 within 4 codes of either end).
  double worstShape = 0.0;
  for (int z = 8; z <= 247; ++z) {
    const double truth = kGamma * std::log(z / 128.0);
    const double err = std::abs(fit->g[static_cast<std::size_t>(z)] - truth);
    worstShape = std::max(worstShape, err);
    ASSERT_LT(err, 0.03) << "z " << z;  // 3% in radiance
  }
  // The merge, against the truth and against a merge through the true curve.
  Result<Image> merged = mergeExposures(frames, kExposures, fit->response);
  ASSERT_TRUE(merged.ok()) << merged.error();
  std::vector<float> trueTable(256);
  for (int z = 0; z < 256; ++z) trueTable[static_cast<std::size_t>(z)] = static_cast<float>(std::pow(std::max(z, 1) / 255.0, kGamma));
  Result<Image> mergedTrue = mergeExposures(frames, kExposures, Response::table(trueTable, 8));
  ASSERT_TRUE(mergedTrue.ok()) << mergedTrue.error();
  const MergeError e = mergeError(merged.value(), scene);
  const MergeError et = mergeError(mergedTrue.value(), scene);
  std::printf("Debevec-Malik 8-bit gamma 2.2 (noise 0.5 code), 5 exposures x4, %d samples, %d equations: rms "
              "residual %.4f (weighted %.4f) ln units, monotone fixes %d; curve max |dg| over z 8..247 = %.4f\n"
              "  merged, recovered curve: rms %.2f%%%s\n  merged, true curve:      rms %.2f%%%s\n",
              fit->samples, fit->equations, fit->rmsResidual, fit->weightedRmsResidual, fit->monotoneFixes,
              worstShape, 100 * e.rms, binTable(e).c_str(), 100 * et.rms, binTable(et).c_str());
  // Every bin from 1e-4.5 up (where the longest exposure's code is >= ~21) is unbiased within
  // 2% and has an rms error within 4%; the recovered curve costs at most 1% rms over the truth.
  for (std::size_t b = 1; b < e.bins.size(); ++b) {
    EXPECT_LT(std::abs(e.bins[b].bias), 0.02) << "bin 1e" << e.bins[b].lo;
    EXPECT_LT(e.bins[b].rms, 0.04) << "bin 1e" << e.bins[b].lo;
    EXPECT_LT(e.bins[b].rms, et.bins[b].rms + 0.01) << "bin 1e" << e.bins[b].lo;
  }
  EXPECT_LT(e.bins[0].rms, 0.10);
  EXPECT_LT(fit->weightedRmsResidual, 0.03);
}

TEST(DebevecMalik, DeterministicSamples) {
  const Scene scene = makeScene();
  std::mt19937 rng(5);
  const std::vector<RawFrame> frames = expose(scene, rng, 0.5);
  Result<DebevecFit> a = fitDebevecMalik(frames, kExposures);
  Result<DebevecFit> b = fitDebevecMalik(frames, kExposures);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->g, b->g);
}

TEST(DebevecMalik, LinearTenBitCameraOnFewerKnots) {
  // A linear 10-bit camera, 4 exposures 1, 3, 10, 30 us, 256 knots: g(z) = ln z + const. (With
  // ratios that are all powers of one factor f the data leave g free up to a function periodic
  // in ln z with period ln f; three exposures a factor 8 apart came out 7.7% off here.)
  const int w = 80, h = 60;
  std::vector<double> E(static_cast<std::size_t>(w * h));
  for (std::size_t i = 0; i < E.size(); ++i) E[i] = std::pow(10.0, -3.0 + 2.9 * static_cast<double>((i * 7919) % E.size()) / static_cast<double>(E.size()));
  const std::vector<double> dt = {1.0, 3.0, 10.0, 30.0};
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<RawFrame> frames(dt.size());
  for (std::size_t j = 0; j < dt.size(); ++j) {
    const double t = dt[j];
    RawFrame& f = frames[j];
    f.width = w;
    f.height = h;
    f.format = PixelFormat::Mono16;
    f.bitDepth = 10;
    f.data.resize(2 * E.size());
    for (std::size_t i = 0; i < E.size(); ++i) {
      const auto z = static_cast<std::uint16_t>(std::clamp(std::round(1023.0 * std::min(1.0, E[i] * t) + noise(rng)), 0.0, 1023.0));
      std::memcpy(f.data.data() + 2 * i, &z, 2);
    }
  }
  DebevecOptions opt;
  opt.knots = 256;
  Result<DebevecFit> fit = fitDebevecMalik(frames, dt, opt);
  ASSERT_TRUE(fit.ok()) << fit.error();
  ASSERT_EQ(fit->response.lut().size(), 1024u);
  // Shape: ln L(z) - ln L(512) = ln(z / 512) for z in 64..1000 (within 2%).
  const double ref = std::log(static_cast<double>(fit->response.radiance(512)));
  double worst = 0.0;
  for (std::uint32_t z = 64; z <= 1000; ++z) {
    const double err = std::abs(std::log(static_cast<double>(fit->response.radiance(z))) - ref - std::log(z / 512.0));
    worst = std::max(worst, err);
    ASSERT_LT(err, 0.02) << "z " << z;
  }
  std::printf("Debevec-Malik linear 10-bit, exposures 1/3/10/30 us, 256 knots: rms residual %.4f, curve max |dg| z 64..1000 = %.4f\n",
              fit->rmsResidual, worst);
}

TEST(DebevecMalik, BadStacksAreErrors) {
  const Scene scene = makeScene();
  std::mt19937 rng(5);
  std::vector<RawFrame> frames = expose(scene, rng, 0.5);
  const std::span<const RawFrame> all(frames);

  Result<DebevecFit> one = fitDebevecMalik(all.first(1), std::span<const double>(kExposures).first(1));
  ASSERT_FALSE(one.ok());
  EXPECT_NE(one.error().find("at least 2 exposures"), std::string::npos) << one.error();

  Result<DebevecFit> count = fitDebevecMalik(all, std::span<const double>(kExposures).first(3));
  ASSERT_FALSE(count.ok());
  EXPECT_NE(count.error().find("5 frames but 3 exposure times"), std::string::npos) << count.error();

  const std::vector<double> equal(5, 10.0);
  Result<DebevecFit> eq = fitDebevecMalik(all, equal);
  ASSERT_FALSE(eq.ok());
  EXPECT_NE(eq.error().find("all exposure times are equal"), std::string::npos) << eq.error();

  std::vector<double> negative = kExposures;
  negative[2] = -1.0;
  Result<DebevecFit> neg = fitDebevecMalik(all, negative);
  ASSERT_FALSE(neg.ok());
  EXPECT_NE(neg.error().find("exposure 3: time -1 us must be > 0"), std::string::npos) << neg.error();

  std::vector<RawFrame> mixed = frames;
  mixed[1].width = 48;
  mixed[1].data.resize(48 * 64);
  Result<DebevecFit> size = fitDebevecMalik(mixed, kExposures);
  ASSERT_FALSE(size.ok());
  EXPECT_NE(size.error().find("exposure 2: 48x64"), std::string::npos) << size.error();

  // All black: nothing is well exposed.
  std::vector<RawFrame> black = frames;
  for (RawFrame& f : black) std::fill(f.data.begin(), f.data.end(), std::uint8_t{0});
  Result<DebevecFit> dark = fitDebevecMalik(black, kExposures);
  ASSERT_FALSE(dark.ok());
  EXPECT_NE(dark.error().find("well exposed"), std::string::npos) << dark.error();

  // Merging with a response of another depth.
  Result<Image> m = mergeExposures(frames, kExposures, Response::logarithmic(100.0, 10.0, 12));
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("8-bit frames, the response is for 12 bits"), std::string::npos) << m.error();
}

TEST(DebevecMalik, MergeOfSaturatedAndBlackPixelsIsFiniteAndOrdered) {
  // A pixel saturated in every exposure takes the shortest one; a black one (L(0) = 0) is 0;
  // nothing is NaN or Inf.
  const Response r = Response::linear(1.0, 8);
  const std::vector<double> dt = {1.0, 10.0};
  std::vector<RawFrame> frames(2);
  for (int j = 0; j < 2; ++j) {
    RawFrame& f = frames[static_cast<std::size_t>(j)];
    f.width = 3;
    f.height = 1;
    f.format = PixelFormat::Mono8;
    f.bitDepth = 8;
    f.data = {255, 0, static_cast<std::uint8_t>(j == 0 ? 10 : 100)};
  }
  Result<Image> m = mergeExposures(frames, dt, r);
  ASSERT_TRUE(m.ok()) << m.error();
  for (float v : m->rgb) EXPECT_TRUE(std::isfinite(v));
  EXPECT_FLOAT_EQ(m->rgb[0], 255.0f);  // saturated: 255 / 1 us
  EXPECT_FLOAT_EQ(m->rgb[3], 0.0f);    // black: L(0) = 0
  EXPECT_NEAR(m->rgb[6], 10.0f, 1e-4f);  // both exposures agree: 10 / 1 = 100 / 10
}

}  // namespace
}  // namespace ls::capture

// ---------------------------------------------------------------------------------------------
// Exposure images from files, and RGB stacks.

namespace ls::capture {
namespace {

std::filesystem::path tempPath(const std::string& name) {
  return std::filesystem::path(::testing::TempDir()) / ("ls_photometric_" + name);
}

TEST(ReadExposureImage, MonoAndRgbCodesComeBackInRgbOrder) {
  cv::Mat mono(3, 5, CV_8UC1);
  for (int i = 0; i < 15; ++i) mono.at<std::uint8_t>(i / 5, i % 5) = static_cast<std::uint8_t>(17 * i);
  const auto monoPath = tempPath("mono.png");
  ASSERT_TRUE(cv::imwrite(monoPath.string(), mono));
  Result<RawFrame> m = readExposureImage(monoPath);
  ASSERT_TRUE(m.ok()) << m.error();
  EXPECT_EQ(m->format, PixelFormat::Mono8);
  EXPECT_EQ(m->bitDepth, 8);
  ASSERT_EQ(m->data.size(), 15u);
  for (int i = 0; i < 15; ++i) EXPECT_EQ(m->data[static_cast<std::size_t>(i)], 17 * i);

  cv::Mat bgr(2, 2, CV_16UC3, cv::Scalar(100, 2000, 4000));  // B, G, R
  const auto rgbPath = tempPath("rgb16.png");
  ASSERT_TRUE(cv::imwrite(rgbPath.string(), bgr));
  Result<RawFrame> c = readExposureImage(rgbPath, 12);
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->format, PixelFormat::Rgb16);
  EXPECT_EQ(c->bitDepth, 12);
  std::uint16_t px[3];
  std::memcpy(px, c->data.data(), sizeof px);
  EXPECT_EQ(px[0], 4000);
  EXPECT_EQ(px[1], 2000);
  EXPECT_EQ(px[2], 100);
  EXPECT_TRUE(c->validate().ok());

  Result<RawFrame> ten = readExposureImage(rgbPath, 10);
  ASSERT_FALSE(ten.ok());
  EXPECT_NE(ten.error().find("code 4000 above the 10-bit range 0..1023"), std::string::npos) << ten.error();
  Result<RawFrame> deep = readExposureImage(monoPath, 12);
  ASSERT_FALSE(deep.ok());
  EXPECT_NE(deep.error().find("12 bits do not fit its 8-bit samples"), std::string::npos) << deep.error();
  Result<RawFrame> missing = readExposureImage(tempPath("none.png"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("no such file"), std::string::npos) << missing.error();
  const auto junk = tempPath("junk.png");
  { std::ofstream(junk) << "not an image"; }
  Result<RawFrame> bad = readExposureImage(junk);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("cannot decode"), std::string::npos) << bad.error();
}

TEST(DebevecMalik, RgbStackPoolsChannelsAndKeepsColourRatios) {
  // One curve for all channels; the channels see E, E/3 and E/10: the merged image keeps the
  // ratios 1 : 1/3 : 1/10 within 2% on pixels well exposed in some frame.
  const Scene scene = makeScene();
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, 0.5);
  const double tint[3] = {1.0, 1.0 / 3.0, 0.1};
  std::vector<RawFrame> frames(kExposures.size());
  for (std::size_t j = 0; j < kExposures.size(); ++j) {
    RawFrame& f = frames[j];
    f.width = scene.width;
    f.height = scene.height;
    f.format = PixelFormat::Rgb8;
    f.bitDepth = 8;
    f.data.resize(3 * scene.E.size());
    for (std::size_t i = 0; i < scene.E.size(); ++i) {
      for (int c = 0; c < 3; ++c) {
        const double x = std::min(1.0, scene.E[i] * tint[c] * kExposures[j]);
        f.data[3 * i + static_cast<std::size_t>(c)] =
            static_cast<std::uint8_t>(std::clamp(std::round(255.0 * std::pow(x, 1.0 / kGamma) + noise(rng)), 0.0, 255.0));
      }
    }
  }
  Result<DebevecFit> fit = fitDebevecMalik(frames, kExposures);
  ASSERT_TRUE(fit.ok()) << fit.error();
  Result<Image> merged = mergeExposures(frames, kExposures, fit->response);
  ASSERT_TRUE(merged.ok()) << merged.error();
  double ss[2] = {0, 0};
  int n = 0;
  for (std::size_t i = 0; i < scene.E.size(); ++i) {
    if (scene.E[i] * 0.1 < 1e-4) continue;  // the blue channel must be above the darkest bins
    const float* p = merged->rgb.data() + 3 * i;
    ss[0] += std::pow(static_cast<double>(p[1] / p[0]) * 3.0 - 1.0, 2);
    ss[1] += std::pow(static_cast<double>(p[2] / p[0]) * 10.0 - 1.0, 2);
    ++n;
  }
  ASSERT_GT(n, 1000);
  EXPECT_LT(std::sqrt(ss[0] / n), 0.02);
  EXPECT_LT(std::sqrt(ss[1] / n), 0.02);
  std::printf("RGB stack: colour ratio rms errors G/R %.3f%%, B/R %.3f%% over %d pixels\n", 100 * std::sqrt(ss[0] / n),
              100 * std::sqrt(ss[1] / n), n);
}

}  // namespace
}  // namespace ls::capture
