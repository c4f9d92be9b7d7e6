// Exposure and gain through the source's interface (pipeline.h): every source's frames are
// divided by their own exposure and gain, generically. A files: sequence with exposure steps
// (frames.csv beside the images) gives constant light power; codes without a response are
// refused; a response given for float frames is said to be unused.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "ls/capture/pipeline.h"
#include "ls/capture/synth_camera.h"
#include "ls/core/lights.h"

namespace ls::capture {
namespace {

namespace fs = std::filesystem;

double Y(const glm::vec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

// Luminous power of 72 lights sampled from the map (what a render node receives).
double lightPower(const PolarMap& map) {
  SampleOptions so;
  so.count = 72;
  const LightSet lights = sampleLights(map, so).lights;
  double y = 0.0;
  for (const glm::vec3& c : lights.rgb) y += Y(c);
  return y;
}

fs::path freshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("ls-exposure-" + name + "-" +
                                                    std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// The bound: frames of one static scene differ only by sensor noise (1.5 codes, a 0.7% step
// of radiance per pixel value, averaged over ~50 000 pixels) and the log quantisation; their
// light power agrees within 0.3%. Without the exposure rescale a x4 step is a +300% jump.
constexpr double kPowerBound = 0.003;

TEST(Exposure, FilesSequenceWithExposureStepsGivesConstantLightPower) {
  SynthCameraOptions o;
  o.lens = defaultSynthLens(256, 256);
  // An exposure with room for x4 above it (the automatic one puts park's sun at code 4045, a
  // factor 1.26 below the top code 4095: a x4 step would clip it).
  Result<SynthCamera> probe = SynthCamera::open(std::string(LS_DATA_DIR) + "/hdri/park.exr", o);
  ASSERT_TRUE(probe.ok()) << probe.error();
  o.exposure = probe->exposure() / 4.0;
  o.exposureSteps = {{2, 0.25}, {4, 4.0}};
  Result<SynthCamera> camera = SynthCamera::open(std::string(LS_DATA_DIR) + "/hdri/park.exr", o);
  ASSERT_TRUE(camera.ok()) << camera.error();
  const fs::path dir = freshDir("files");
  ASSERT_TRUE(writeSynthSequence(camera.value(), 6, dir));

  SourceOptions so;
  so.pace = false;
  so.codeBits = 12;
  Result<std::unique_ptr<FrameSource>> source = openSource("files:" + (dir / "frame_*.png").string(), so);
  ASSERT_TRUE(source.ok()) << source.error();
  EXPECT_NE(source.value()->describe().find("exposure of 6 from frames.csv"), std::string::npos)
      << source.value()->describe();
  Result<FisheyeLens> lens = readLens(dir / "lens.yaml");
  Result<Response> response = readResponse(dir / "response.yaml");
  ASSERT_TRUE(lens.ok() && response.ok());
  EXPECT_EQ(response->referenceExposureUs(), o.referenceExposureUs);
  Result<CapturePipeline> p = CapturePipeline::open(std::move(source.value()), lens.value(),
                                                    response.value());
  ASSERT_TRUE(p.ok()) << p.error();
  std::vector<std::string> notes;
  p->setNoteHandler([&](const std::string& n) { notes.push_back(n); });

  const double truth = lightPower(camera->truth(0));
  std::vector<double> power;
  CapturedFrame f;
  const double factors[] = {1, 1, 0.25, 0.25, 4, 4};
  while (p->next(f)) {
    EXPECT_DOUBLE_EQ(f.exposure_us, o.referenceExposureUs * factors[f.sequence]);
    EXPECT_DOUBLE_EQ(f.radianceScale, 1.0 / factors[f.sequence]);
    power.push_back(lightPower(f.map));
  }
  ASSERT_EQ(power.size(), 6u) << p->finalError();
  for (std::size_t k = 0; k < power.size(); ++k) {
    std::printf("frame %zu: exposure x%g, light power %.5f (%+.4f%% of frame 0)\n", k, factors[k],
                power[k], 100.0 * (power[k] / power[0] - 1.0));
    EXPECT_NEAR(power[k] / power[0], 1.0, kPowerBound) << "frame " << k;
  }
  // And absolute: the reference exposure is the response's, so frame 0 is the truth's power
  // (a 256 px sensor loses ~1% at its rim, synth_camera.h).
  EXPECT_NEAR(power[0] / truth, 1.0, 0.02);
  EXPECT_TRUE(notes.empty()) << notes.front();
  fs::remove_all(dir);
}

// A scripted source of flat frames with given exposure and gain.
class ScriptedSource : public FrameSource {
 public:
  explicit ScriptedSource(std::deque<RawFrame> frames) : frames_(std::move(frames)) {}
  Result<std::optional<RawFrame>> next() override {
    if (frames_.empty()) return std::optional<RawFrame>{};
    RawFrame f = std::move(frames_.front());
    frames_.pop_front();
    return std::optional<RawFrame>(std::move(f));
  }
  std::string describe() const override { return "scripted"; }
  SourceStats stats() const override { return {}; }
  double fps() const override { return 21.0; }

 private:
  std::deque<RawFrame> frames_;
};

RawFrame flat(const FisheyeLens& lens, std::uint16_t code, std::uint64_t seq, double exposureUs,
              double gainDb) {
  RawFrame f;
  f.width = lens.width;
  f.height = lens.height;
  f.format = PixelFormat::Mono16;
  f.bitDepth = 12;
  f.sequence = seq;
  f.exposure_us = exposureUs;
  f.gain_db = gainDb;
  f.data.resize(2 * static_cast<std::size_t>(f.width) * static_cast<std::size_t>(f.height));
  for (std::size_t i = 0; i < f.data.size() / 2; ++i) std::memcpy(f.data.data() + 2 * i, &code, 2);
  return f;
}

TEST(Exposure, ExposureAndGainDivideGenericallyAgainstTheReference) {
  const FisheyeLens lens = defaultSynthLens(64, 64);
  const Response linear = Response::linear(100.0, 12).withReference(1000.0, 0.0);
  std::deque<RawFrame> frames;
  frames.push_back(flat(lens, 1000, 0, 1000.0, 0.0));   // the reference: 10
  frames.push_back(flat(lens, 1000, 1, 2000.0, 0.0));   // twice the exposure: 5
  frames.push_back(flat(lens, 1000, 2, 1000.0, 20.0));  // 20 dB = x10 gain: 1
  frames.push_back(flat(lens, 1000, 3, 0.0, 0.0));      // unknown: not rescaled, 10
  Result<CapturePipeline> p =
      CapturePipeline::open(std::make_unique<ScriptedSource>(frames), lens, linear);
  ASSERT_TRUE(p.ok()) << p.error();
  std::vector<std::string> notes;
  p->setNoteHandler([&](const std::string& n) { notes.push_back(n); });
  const float expected[] = {10.0f, 5.0f, 1.0f, 10.0f};
  CapturedFrame f;
  for (float e : expected) {
    ASSERT_TRUE(p->next(f)) << p->finalError();
    for (float v : f.map.rgb) ASSERT_NEAR(v, e, 1e-5f * e) << "frame " << f.sequence;
  }
  ASSERT_EQ(notes.size(), 1u);  // said once
  EXPECT_NE(notes[0].find("exposure unknown"), std::string::npos) << notes[0];
}

TEST(Exposure, WithoutAStatedReferenceTheFirstFrameIsTheReference) {
  const FisheyeLens lens = defaultSynthLens(64, 64);
  std::deque<RawFrame> frames;
  frames.push_back(flat(lens, 1000, 0, 500.0, 6.0));
  frames.push_back(flat(lens, 1000, 1, 500.0, 6.0));
  frames.push_back(flat(lens, 2000, 2, 1000.0, 6.0));  // twice the codes at twice the exposure
  Result<CapturePipeline> p = CapturePipeline::open(std::make_unique<ScriptedSource>(frames), lens,
                                                    Response::linear(100.0, 12));
  ASSERT_TRUE(p.ok());
  std::vector<std::string> notes;
  p->setNoteHandler([&](const std::string& n) { notes.push_back(n); });
  CapturedFrame f;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(p->next(f));
    // A constant exposure keeps the response's own values (10); the step is divided out.
    for (float v : f.map.rgb) ASSERT_NEAR(v, 10.0f, 1e-4f) << "frame " << k;
  }
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("500 us"), std::string::npos) << notes[0];
}

TEST(Exposure, CodesWithoutAResponseAreRefusedNamingTheOption) {
  const FisheyeLens lens = defaultSynthLens(64, 64);
  std::deque<RawFrame> frames;
  frames.push_back(flat(lens, 1000, 0, 1000.0, 0.0));
  Result<CapturePipeline> p =
      CapturePipeline::open(std::make_unique<ScriptedSource>(frames), lens, std::nullopt);
  ASSERT_TRUE(p.ok());
  CapturedFrame f;
  EXPECT_FALSE(p->next(f));
  EXPECT_NE(p->finalError().find("--response"), std::string::npos) << p->finalError();
  EXPECT_NE(p->finalError().find("Mono16"), std::string::npos) << p->finalError();
  EXPECT_EQ(p->finalError().find('\n'), std::string::npos);
  EXPECT_EQ(p->stats().frames, 0u);
}

TEST(Exposure, AResponseGivenForFloatFramesIsSaidOnceToBeUnused) {
  const FisheyeLens lens = defaultSynthLens(64, 64);
  std::deque<RawFrame> frames;
  for (std::uint64_t k = 0; k < 3; ++k) {
    RawFrame f;
    f.width = lens.width;
    f.height = lens.height;
    f.format = PixelFormat::RgbFloat;
    f.bitDepth = 32;
    f.sequence = k;
    const std::vector<float> rgb(3 * 64 * 64, 0.5f);
    f.data.resize(rgb.size() * sizeof(float));
    std::memcpy(f.data.data(), rgb.data(), f.data.size());
    frames.push_back(std::move(f));
  }
  Result<CapturePipeline> p = CapturePipeline::open(std::make_unique<ScriptedSource>(frames), lens,
                                                    Response::logarithmic(200.0, 1000.0, 12));
  ASSERT_TRUE(p.ok());
  std::vector<std::string> warnings;
  p->setWarningHandler([&](const std::string& w) { warnings.push_back(w); });
  CapturedFrame f;
  int n = 0;
  while (p->next(f)) {
    ++n;
    for (float v : f.map.rgb) ASSERT_NEAR(v, 0.5f, 1e-6f);  // radiance as it is
  }
  EXPECT_EQ(n, 3);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("not applied"), std::string::npos) << warnings[0];
}

TEST(Exposure, ResponseFilesKeepTheirReference) {
  const fs::path dir = freshDir("response");
  const Response r = Response::linear(250.0, 12).withReference(2500.0, 3.0);
  ASSERT_TRUE(writeResponse(dir / "r.yaml", r));
  Result<Response> back = readResponse(dir / "r.yaml");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->referenceExposureUs(), 2500.0);
  EXPECT_EQ(back->referenceGainDb(), 3.0);
  // Without the keys: not stated.
  {
    std::FILE* f = std::fopen((dir / "plain.yaml").c_str(), "w");
    std::fputs("%YAML:1.0\n---\nmodel: linear\nbits: 12\nscale: 250\n", f);
    std::fclose(f);
  }
  Result<Response> plain = readResponse(dir / "plain.yaml");
  ASSERT_TRUE(plain.ok()) << plain.error();
  EXPECT_EQ(plain->referenceExposureUs(), 0.0);
  {
    // The linear camera example of docs/usage.md, "Response files".
    std::FILE* f = std::fopen((dir / "doc.yaml").c_str(), "w");
    std::fputs("%YAML:1.0\n---\nmodel: linear\nbits: 12\nscale: 4095.\n"
               "reference_exposure_us: 1000.\nreference_gain_db: 0.\n", f);
    std::fclose(f);
  }
  Result<Response> doc = readResponse(dir / "doc.yaml");
  ASSERT_TRUE(doc.ok()) << doc.error();
  EXPECT_EQ(doc->model(), Response::Model::Linear);
  EXPECT_FLOAT_EQ(doc->radiance(4095), 1.0f);
  EXPECT_EQ(doc->referenceExposureUs(), 1000.0);
  {
    std::FILE* f = std::fopen((dir / "bad.yaml").c_str(), "w");
    std::fputs("%YAML:1.0\n---\nmodel: linear\nbits: 12\nscale: 250\nreference_exposure_us: -5\n", f);
    std::fclose(f);
  }
  Result<Response> bad = readResponse(dir / "bad.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("reference_exposure_us"), std::string::npos) << bad.error();
  fs::remove_all(dir);
}

TEST(Exposure, MalformedFramesCsvIsAClearError) {
  const fs::path dir = freshDir("csv");
  {
    std::FILE* f = std::fopen((dir / "frame_00000.png").c_str(), "w");
    std::fputs("not a png", f);
    std::fclose(f);
    f = std::fopen((dir / "frames.csv").c_str(), "w");
    std::fputs("frame,exposure_us\n0,abc\n", f);
    std::fclose(f);
  }
  SourceOptions so;
  so.pace = false;
  Result<std::unique_ptr<FrameSource>> s = openSource("files:" + (dir / "frame_*.png").string(), so);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("frames.csv:2"), std::string::npos) << s.error();
  EXPECT_NE(s.error().find("exposure_us"), std::string::npos) << s.error();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ls::capture
