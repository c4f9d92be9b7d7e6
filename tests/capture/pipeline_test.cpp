// The capture pipeline (server/capture/src/pipeline.cpp): the synthetic round trip against the
// ground truth, and bad frames skipped, counted and survived.
#include "ls/capture/pipeline.h"

#include <cmath>
#include <cstring>
#include <deque>
#include <iostream>
#include <string>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/capture/synth_camera.h"
#include "ls/core/lights.h"
#include "ls/core/mapping.h"
#include "ls/core/reference.h"

namespace ls::capture {
namespace {

double Y(const glm::dvec3& c) { return luminance(c.x, c.y, c.z); }

// Power-weighted mean direction of the cells brighter than a fraction of the brightest.
glm::dvec3 sunDirection(const PolarMap& m, double fraction) {
  double peak = 0.0;
  for (std::size_t c = 0; c < m.cellCount(); ++c) {
    peak = std::max(peak, luminance(m.rgb[3 * c], m.rgb[3 * c + 1], m.rgb[3 * c + 2]));
  }
  glm::dvec3 sum(0.0);
  for (int i = 0; i < m.height; ++i) {
    for (int j = 0; j < m.width; ++j) {
      const float* v = m.cell(j, i);
      const double y = luminance(v[0], v[1], v[2]);
      if (y < fraction * peak) continue;
      sum += y * polarCellSolidAngle(i, m.width, m.height) *
             polarToDirection({j + 0.5, i + 0.5}, m.width, m.height);
    }
  }
  return glm::normalize(sum);
}

struct Errors {
  double diffuse = 0.0, shadow = 0.0;
};

// Errors of N lights sampled from `map`, measured against the exact quadrature of `truth`.
Errors lightErrors(const PolarMap& map, const PolarMap& truth, std::size_t n) {
  SampleOptions so;
  so.count = n;
  const LightSet lights = sampleLights(map, so).lights;
  const IrradianceReference ref(truth);
  const ShadowScene scene;
  return {diffuseError(lights, ref, referenceNormals()),
          relativeRmse(shadowEstimate(lights, scene), shadowReference(truth, scene))};
}

TEST(CapturePipeline, SyntheticRoundTripMatchesTheGroundTruth) {
  for (const char* name : {"park", "sunset"}) {
    SynthCameraOptions options;  // 1 Mpx, log response over 8 decades, 12 bits, noise 1.5 codes
    Result<SynthCamera> camera =
        SynthCamera::open(std::string(LS_DATA_DIR) + "/hdri/" + name + ".exr", options);
    ASSERT_TRUE(camera.ok()) << camera.error();
    const PolarMap truth = camera->truth(0);
    auto source = std::make_unique<SynthSource>(camera.value(), name);
    Result<CapturePipeline> pipeline =
        CapturePipeline::open(std::move(source), std::nullopt, std::nullopt);
    ASSERT_TRUE(pipeline.ok()) << pipeline.error();
    std::optional<CapturedFrame> frame = pipeline->next();
    ASSERT_TRUE(frame.has_value());
    const PolarMap& map = frame->map;

    // Total power within 1%.
    const double pTruth = Y(totalPower(truth)), pMap = Y(totalPower(map));
    EXPECT_NEAR(pMap, pTruth, 0.01 * pTruth) << name;
    // The sun's direction within 0.5 degrees.
    const double sunError =
        std::acos(std::min(1.0, glm::dot(sunDirection(map, 0.1), sunDirection(truth, 0.1))));
    EXPECT_LT(sunError, 0.5 * kPi / 180.0) << name;
    // Per-cell error, reported.
    double sq = 0.0, w = 0.0;
    for (int i = 0; i < map.height; ++i) {
      const double dw = polarCellSolidAngle(i, map.width, map.height);
      for (int j = 0; j < map.width; ++j) {
        const double e = luminance(map.cell(j, i)[0], map.cell(j, i)[1], map.cell(j, i)[2]);
        const double t = luminance(truth.cell(j, i)[0], truth.cell(j, i)[1], truth.cell(j, i)[2]);
        sq += dw * (e - t) * (e - t);
        w += dw * t;
      }
    }
    const double cellRelRms = std::sqrt(sq / kTwoPi) / (w / kTwoPi);
    // Solid-angle-weighted RMS of the cell luminance error relative to the mean luminance:
    // park 0.995 (the sun's cells: a disc a few pixels wide against 1 degree cells, and since
    // its repair, data/README.md, the sun holds 70% of the map's luminous power at 13383, so
    // its cells dominate; 0.141 for the blue-only sun before), sunset 0.0146 (noise and log
    // quantisation) today; bounds ~10-25% above, so a shifted table, a lost sub-pixel split or
    // a wrong solid angle fails here.
    const double rmsBound = std::string(name) == "park" ? 1.15 : 0.018;
    EXPECT_LT(cellRelRms, rmsBound) << name;
    // The lights from this path score within 10% of the lights sampled from the truth.
    for (std::size_t n : {std::size_t{72}, std::size_t{216}}) {
      const Errors direct = lightErrors(truth, truth, n);
      const Errors captured = lightErrors(map, truth, n);
      std::cout << name << ": power " << pMap / pTruth - 1.0 << ", sun " << sunError * 180.0 / kPi
                << " deg, cell rel. RMS " << cellRelRms << ", N=" << n << " diffuse "
                << captured.diffuse << " (direct " << direct.diffuse << "), shadow "
                << captured.shadow << " (direct " << direct.shadow << ")\n";
      EXPECT_LE(captured.diffuse, 1.1 * direct.diffuse + 1e-3) << name << " N=" << n;
      EXPECT_LE(captured.shadow, 1.1 * direct.shadow + 1e-3) << name << " N=" << n;
    }
  }
}

// A scripted camera: good frames, then every kind of bad one, then good again.
class ScriptedSource : public FrameSource {
 public:
  explicit ScriptedSource(std::deque<Result<std::optional<RawFrame>>> script)
      : script_(std::move(script)) {}
  Result<std::optional<RawFrame>> next() override {
    if (script_.empty()) return std::optional<RawFrame>{};
    Result<std::optional<RawFrame>> r = std::move(script_.front());
    script_.pop_front();
    return r;
  }
  std::string describe() const override { return "scripted"; }
  SourceStats stats() const override { return {}; }
  double fps() const override { return 21.0; }

 private:
  std::deque<Result<std::optional<RawFrame>>> script_;
};

RawFrame flatFrame(const FisheyeLens& lens, std::uint16_t code, std::uint64_t seq) {
  RawFrame f;
  f.width = lens.width;
  f.height = lens.height;
  f.format = PixelFormat::Mono16;
  f.bitDepth = 12;
  f.sequence = seq;
  f.data.resize(2 * static_cast<std::size_t>(f.width) * f.height);
  for (std::size_t i = 0; i < f.data.size() / 2; ++i) std::memcpy(f.data.data() + 2 * i, &code, 2);
  return f;
}

TEST(CapturePipeline, BadFramesAreSkippedCountedAndTheStreamGoesOn) {
  const FisheyeLens lens = defaultSynthLens(128, 128);
  const Response response = Response::logarithmic(200.0, 1000.0, 12);
  std::deque<Result<std::optional<RawFrame>>> script;
  script.emplace_back(std::optional<RawFrame>(flatFrame(lens, 1500, 0)));
  script.emplace_back(std::optional<RawFrame>(flatFrame(lens, 0, 1)));     // black
  script.emplace_back(std::optional<RawFrame>(flatFrame(lens, 4095, 2)));  // saturated
  RawFrame small = flatFrame(defaultSynthLens(64, 64), 1500, 3);           // wrong size
  script.emplace_back(std::optional<RawFrame>(small));
  RawFrame truncated = flatFrame(lens, 1500, 4);
  truncated.data.resize(truncated.data.size() / 2);                       // wrong data length
  script.emplace_back(std::optional<RawFrame>(truncated));
  RawFrame wrongBits = flatFrame(lens, 1500, 5);
  wrongBits.bitDepth = 16;                                                 // not the response's
  script.emplace_back(std::optional<RawFrame>(wrongBits));
  script.emplace_back(Error{"camera: timeout waiting for a frame"});       // vanished camera
  script.emplace_back(std::optional<RawFrame>(flatFrame(lens, 1600, 7)));
  Result<CapturePipeline> p = CapturePipeline::open(std::make_unique<ScriptedSource>(script),
                                                    lens, response);
  ASSERT_TRUE(p.ok()) << p.error();
  std::vector<std::string> warnings;
  p->setWarningHandler([&](const std::string& w) { warnings.push_back(w); });

  std::optional<CapturedFrame> a = p->next();
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->sequence, 0u);
  std::optional<CapturedFrame> b = p->next();  // everything bad in between is skipped
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->sequence, 7u);
  EXPECT_FALSE(p->next().has_value());  // the end
  EXPECT_TRUE(p->finalError().empty());

  const PipelineStats& s = p->stats();
  EXPECT_EQ(s.frames, 2u);
  EXPECT_EQ(s.black, 1u);
  EXPECT_EQ(s.saturated, 1u);
  EXPECT_EQ(s.invalid, 3u);
  EXPECT_EQ(s.sourceErrors, 1u);
  ASSERT_EQ(warnings.size(), 6u);
  for (const std::string& w : warnings) {
    EXPECT_EQ(w.find('\n'), std::string::npos);
    EXPECT_NE(w.find("skipped"), std::string::npos) << w;
  }
  // The good frames are calibrated: a flat code gives a flat, finite, positive map.
  const float expected = response.radiance(1600);
  for (float v : b->map.rgb) EXPECT_NEAR(v, expected, 1e-4f * expected);
}

TEST(CapturePipeline, SourceThatKeepsFailingEndsWithAReason) {
  const FisheyeLens lens = defaultSynthLens(64, 64);
  std::deque<Result<std::optional<RawFrame>>> script;
  for (int k = 0; k < 20; ++k) script.emplace_back(Error{"camera: control lost"});
  PipelineOptions po;
  po.maxConsecutiveErrors = 5;
  Result<CapturePipeline> p = CapturePipeline::open(std::make_unique<ScriptedSource>(script),
                                                    lens, Response(), po);
  ASSERT_TRUE(p.ok());
  EXPECT_FALSE(p->next().has_value());
  EXPECT_EQ(p->stats().sourceErrors, 5u);
  EXPECT_NE(p->finalError().find("5 source errors in a row"), std::string::npos)
      << p->finalError();
}

TEST(CapturePipeline, NonSynthSourceNeedsALens) {
  Result<CapturePipeline> p = CapturePipeline::open(
      std::make_unique<ScriptedSource>(std::deque<Result<std::optional<RawFrame>>>{}),
      std::nullopt, std::nullopt);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().find("--lens"), std::string::npos) << p.error();
}

}  // namespace
}  // namespace ls::capture
