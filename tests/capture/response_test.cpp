#include "ls/capture/response.h"

#include <cfloat>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace ls::capture {
namespace {

std::filesystem::path tempFile(const std::string& name) {
  return std::filesystem::path(::testing::TempDir()) / ("ls_response_" + name);
}

void writeText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

bool allFinite(std::span<const float> v) {
  for (float x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

TEST(Response, LogarithmicLutIsTheModelsFormula) {
  const double a = 180.5, b = 1900.25;
  const Response r = Response::logarithmic(a, b, 12);
  ASSERT_EQ(r.lut().size(), 4096u);
  EXPECT_EQ(r.model(), Response::Model::Logarithmic);
  for (std::uint32_t c = 0; c < 4096; ++c) {
    const double expected = std::exp((static_cast<double>(c) - b) / a);
    ASSERT_EQ(r.radiance(c), static_cast<float>(expected)) << "code " << c;
    // The inverse: a ln(L) + b gives the code back (float rounding is ~6e-8 relative).
    ASSERT_NEAR(a * std::log(static_cast<double>(r.radiance(c))) + b, c, 1e-4) << "code " << c;
  }
  for (std::size_t c = 1; c < r.lut().size(); ++c) ASSERT_GT(r.lut()[c], r.lut()[c - 1]);
  // Codes above the range clamp to the top entry.
  EXPECT_EQ(r.radiance(4096), r.radiance(4095));
  EXPECT_EQ(r.radiance(65535), r.radiance(4095));
}

TEST(Response, LogarithmicOverflowClampsToFloatRange) {
  // a = 10 over 16 bits spans exp(6553): far past FLT_MAX and below FLT_MIN.
  const Response r = Response::logarithmic(10.0, 30000.0, 16);
  EXPECT_TRUE(allFinite(r.lut()));
  EXPECT_EQ(r.radiance(65535), FLT_MAX);
  EXPECT_EQ(r.radiance(0), 0.0f);
  for (std::size_t c = 1; c < r.lut().size(); ++c) ASSERT_GE(r.lut()[c], r.lut()[c - 1]);
}

TEST(Response, LinearLutIsCodeOverScale) {
  const Response r = Response::linear(40.0, 8);
  ASSERT_EQ(r.lut().size(), 256u);
  for (std::uint32_t c = 0; c < 256; ++c) ASSERT_EQ(r.radiance(c), static_cast<float>(c / 40.0));
  for (std::size_t c = 1; c < r.lut().size(); ++c) ASSERT_GT(r.lut()[c], r.lut()[c - 1]);
}

TEST(Response, IdentityAndTable) {
  const Response id;
  EXPECT_EQ(id.model(), Response::Model::Identity);
  EXPECT_TRUE(id.lut().empty());
  EXPECT_EQ(id.radiance(1234), 1234.0f);

  const Response t = Response::table({0.0f, 0.5f, 2.0f}, 2);  // padded with its last entry
  ASSERT_EQ(t.lut().size(), 4u);
  EXPECT_EQ(t.radiance(3), 2.0f);
  EXPECT_TRUE(checkTable(t.lut(), 2).ok());
}

TEST(Response, YamlRoundTripIsExact) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> step(0.0f, 1e-3f);
  std::vector<float> table(1024);
  float acc = 1e-6f;
  for (float& v : table) {
    acc += step(rng) * acc + 1e-9f;  // arbitrary floats, growing over many decades
    v = acc;
  }
  const Response responses[] = {Response(), Response::logarithmic(173.123456789012, 2011.9876543210987, 12),
                                Response::linear(3.3333333333333335, 16), Response::table(table, 10)};
  int k = 0;
  for (const Response& r : responses) {
    const auto path = tempFile("roundtrip" + std::to_string(k++) + ".yaml");
    ASSERT_TRUE(writeResponse(path, r).ok());
    Result<Response> back = readResponse(path);
    ASSERT_TRUE(back.ok()) << back.error();
    EXPECT_EQ(back->model(), r.model());
    EXPECT_EQ(back->a(), r.a());
    EXPECT_EQ(back->b(), r.b());
    EXPECT_EQ(back->scale(), r.scale());
    if (r.model() != Response::Model::Identity) {
      EXPECT_EQ(back->bits(), r.bits());
    }
    ASSERT_EQ(back->lut().size(), r.lut().size());
    EXPECT_EQ(0, std::memcmp(back->lut().data(), r.lut().data(), r.lut().size() * sizeof(float)))
        << modelName(r.model());
  }
}

struct BadFile {
  const char* name;
  const char* text;
  const char* expect;  // a piece of the message
};

TEST(Response, BadFilesGiveOneLineErrors) {
  const auto missing = tempFile("does_not_exist.yaml");
  Result<Response> m = readResponse(missing);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("no such file"), std::string::npos) << m.error();

  const BadFile cases[] = {
      {"garbage", "%YAML:1.0\n---\nmodel: [unclosed\n  bits: {\n", "bad YAML"},
      {"nomodel", "%YAML:1.0\n---\nbits: 12\na: 1.0\n", "missing field 'model'"},
      {"nobits", "%YAML:1.0\n---\nmodel: logarithmic\na: 1.0\nb: 2.0\n", "missing field 'bits'"},
      {"bigbits", "%YAML:1.0\n---\nmodel: linear\nbits: 20\nscale: 1.0\n", "out of range"},
      {"unknown", "%YAML:1.0\n---\nmodel: cubic\nbits: 8\n", "unknown model 'cubic'"},
      {"nega", "%YAML:1.0\n---\nmodel: logarithmic\nbits: 12\na: -3.0\nb: 2.0\n", "must be finite and > 0"},
      {"noa", "%YAML:1.0\n---\nmodel: logarithmic\nbits: 12\nb: 2.0\n", "missing field 'a'"},
      {"texta", "%YAML:1.0\n---\nmodel: logarithmic\nbits: 12\na: hello\nb: 2.0\n", "'a' is not a number"},
      {"zeroscale", "%YAML:1.0\n---\nmodel: linear\nbits: 8\nscale: 0.0\n", "must be finite and > 0"},
      {"notable", "%YAML:1.0\n---\nmodel: table\nbits: 2\n", "missing field 'table'"},
      {"size", "%YAML:1.0\n---\nmodel: table\nbits: 2\ntable: [ 0.0, 1.0, 2.0 ]\n", "3 entries, 2 bits need 4"},
      {"nonmono", "%YAML:1.0\n---\nmodel: table\nbits: 2\ntable: [ 0.0, 1.0, 0.5, 2.0 ]\n", "not monotone"},
      {"nan", "%YAML:1.0\n---\nmodel: table\nbits: 2\ntable: [ 0.0, .Nan, 1.0, 2.0 ]\n", "not a finite"},
      {"inf", "%YAML:1.0\n---\nmodel: table\nbits: 2\ntable: [ 0.0, 1.0, 2.0, .Inf ]\n", "not a finite"},
      {"negative", "%YAML:1.0\n---\nmodel: table\nbits: 1\ntable: [ -1.0, 2.0 ]\n", "not a finite"},
      {"constant", "%YAML:1.0\n---\nmodel: table\nbits: 1\ntable: [ 1.0, 1.0 ]\n", "constant"},
      {"strtable", "%YAML:1.0\n---\nmodel: table\nbits: 1\ntable: [ 1.0, x ]\n", "not a number"},
  };
  for (const BadFile& c : cases) {
    const auto path = tempFile(std::string(c.name) + ".yaml");
    writeText(path, c.text);
    Result<Response> r = readResponse(path);
    ASSERT_FALSE(r.ok()) << c.name;
    EXPECT_NE(r.error().find(c.expect), std::string::npos) << c.name << ": " << r.error();
    EXPECT_EQ(r.error().find('\n'), std::string::npos) << c.name << ": " << r.error();
    EXPECT_EQ(r.error().rfind(path.string(), 0), 0u) << c.name << ": names the file: " << r.error();
  }
}

TEST(Response, WriteToAnUnwritablePlaceFails) {
  const Status s = writeResponse("/nonexistent_dir_ls/x.yaml", Response::linear(1.0, 8));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.error().find("/nonexistent_dir_ls/x.yaml"), std::string::npos) << s.error();
}

// ---------------------------------------------------------------------------------------------
// applyResponse

template <class T>
RawFrame makeFrame(int w, int h, PixelFormat f, int bitDepth, const std::vector<T>& codes) {
  RawFrame frame;
  frame.width = w;
  frame.height = h;
  frame.format = f;
  frame.bitDepth = bitDepth;
  frame.data.resize(codes.size() * sizeof(T));
  std::memcpy(frame.data.data(), codes.data(), frame.data.size());
  return frame;
}

TEST(ApplyResponse, Mono16ThroughTheLogLut) {
  const Response r = Response::logarithmic(200.0, 2048.0, 12);
  std::vector<std::uint16_t> codes = {0, 1, 2047, 2048, 4095, 4096, 65535, 1000};
  const RawFrame frame = makeFrame(4, 2, PixelFormat::Mono16, 12, codes);
  Result<Image> img = applyResponse(frame, r);
  ASSERT_TRUE(img.ok()) << img.error();
  ASSERT_EQ(img->width, 4);
  for (std::size_t i = 0; i < codes.size(); ++i) {
    const float expected = r.radiance(codes[i]);  // codes past 12 bits clamp to the top
    for (int c = 0; c < 3; ++c) EXPECT_EQ(img->rgb[3 * i + static_cast<std::size_t>(c)], expected);
  }
  EXPECT_FLOAT_EQ(img->rgb[3 * 3], 1.0f);  // code b -> L = 1
}

TEST(ApplyResponse, Rgb8AndRgb16PerChannel) {
  const Response r8 = Response::linear(2.0, 8);
  const std::vector<std::uint8_t> c8 = {0, 10, 255, 1, 2, 3};
  Result<Image> a = applyResponse(makeFrame(2, 1, PixelFormat::Rgb8, 8, c8), r8);
  ASSERT_TRUE(a.ok()) << a.error();
  for (std::size_t i = 0; i < c8.size(); ++i) EXPECT_EQ(a->rgb[i], static_cast<float>(c8[i]) / 2.0f);

  const Response r16 = Response::logarithmic(1000.0, 30000.0, 16);
  const std::vector<std::uint16_t> c16 = {0, 30000, 65535, 12345, 40000, 1};
  Result<Image> b = applyResponse(makeFrame(1, 2, PixelFormat::Rgb16, 16, c16), r16);
  ASSERT_TRUE(b.ok()) << b.error();
  for (std::size_t i = 0; i < c16.size(); ++i) EXPECT_EQ(b->rgb[i], r16.radiance(c16[i]));
}

TEST(ApplyResponse, BayerFlatColourFieldIsExactEverywhere) {
  // A uniform colour: every site of colour c has code k_c, so every output pixel is (L_R, L_G, L_B),
  // borders and corners included, for all four patterns.
  const Response r = Response::logarithmic(150.0, 2000.0, 12);
  const std::uint16_t k[3] = {2500, 1800, 900};
  const PixelFormat formats[] = {PixelFormat::BayerRG16, PixelFormat::BayerGR16, PixelFormat::BayerGB16,
                                 PixelFormat::BayerBG16};
  const int colourOf[4][2][2] = {{{0, 1}, {1, 2}}, {{1, 0}, {2, 1}}, {{1, 2}, {0, 1}}, {{2, 1}, {1, 0}}};
  const int w = 7, h = 5;  // odd sizes: every border case
  for (int p = 0; p < 4; ++p) {
    std::vector<std::uint16_t> codes(static_cast<std::size_t>(w * h));
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) codes[static_cast<std::size_t>(y * w + x)] = k[colourOf[p][y & 1][x & 1]];
    }
    Result<Image> img = applyResponse(makeFrame(w, h, formats[p], 12, codes), r);
    ASSERT_TRUE(img.ok()) << img.error();
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        for (int c = 0; c < 3; ++c) {
          ASSERT_FLOAT_EQ(img->pixel(x, y)[c], r.radiance(k[c])) << pixelFormatName(formats[p]) << " " << x << "," << y;
        }
      }
    }
  }
}

TEST(ApplyResponse, BayerAgreesWithOpenCvBilinearInTheInterior) {
  // Linear response with scale 1: radiance = code, so our radiance-domain demosaic must equal
  // OpenCV's bilinear code-domain demosaic (up to its integer rounding) away from the border.
  // OpenCV names a pattern by the 2x2 block at (1, 1): GenICam RG (R at 0,0) is OpenCV BG.
  const int w = 32, h = 24;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> code(0, 4095);
  std::vector<std::uint16_t> codes(static_cast<std::size_t>(w * h));
  for (auto& c : codes) c = static_cast<std::uint16_t>(code(rng));
  const cv::Mat mosaic(h, w, CV_16UC1, codes.data());
  const struct {
    PixelFormat format;
    int cvCode;
  } cases[] = {{PixelFormat::BayerRG16, cv::COLOR_BayerBG2RGB},
               {PixelFormat::BayerGR16, cv::COLOR_BayerGB2RGB},
               {PixelFormat::BayerGB16, cv::COLOR_BayerGR2RGB},
               {PixelFormat::BayerBG16, cv::COLOR_BayerRG2RGB}};
  const Response r = Response::linear(1.0, 12);
  for (const auto& c : cases) {
    cv::Mat rgb;
    cv::cvtColor(mosaic, rgb, c.cvCode);
    Result<Image> img = applyResponse(makeFrame(w, h, c.format, 12, codes), r);
    ASSERT_TRUE(img.ok()) << img.error();
    for (int y = 2; y < h - 2; ++y) {
      for (int x = 2; x < w - 2; ++x) {
        const cv::Vec3w ref = rgb.at<cv::Vec3w>(y, x);
        for (int ch = 0; ch < 3; ++ch) {
          ASSERT_NEAR(img->pixel(x, y)[ch], static_cast<float>(ref[ch]), 0.51f)
              << pixelFormatName(c.format) << " " << x << "," << y << " ch " << ch;
        }
      }
    }
  }
}

TEST(ApplyResponse, FloatFramesAreSanitisedNotMapped) {
  const std::vector<float> v = {1.5f, NAN, -2.0f, INFINITY, 0.0f, 1e30f};
  const RawFrame frame = makeFrame(2, 1, PixelFormat::RgbFloat, 32, v);
  Result<Image> img = applyResponse(frame, Response::logarithmic(100.0, 10.0, 12));
  ASSERT_TRUE(img.ok()) << img.error();
  const std::vector<float> expected = {1.5f, 0.0f, 0.0f, 0.0f, 0.0f, 1e30f};
  EXPECT_EQ(img->rgb, expected);
}

TEST(ApplyResponse, BadFramesAreErrors) {
  const Response r = Response::logarithmic(200.0, 2048.0, 12);
  RawFrame shortFrame = makeFrame<std::uint16_t>(4, 4, PixelFormat::Mono16, 12, std::vector<std::uint16_t>(15));
  Result<Image> a = applyResponse(shortFrame, r);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().find("bytes"), std::string::npos) << a.error();

  Result<Image> b = applyResponse(makeFrame<std::uint8_t>(2, 2, PixelFormat::Mono8, 8, std::vector<std::uint8_t>(4)), r);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("8-bit codes, the response is for 12 bits"), std::string::npos) << b.error();

  // The identity takes any depth: code -> code.
  Result<Image> c = applyResponse(makeFrame<std::uint8_t>(2, 1, PixelFormat::Mono8, 8, {7, 255}), Response());
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->rgb[3], 255.0f);
}

}  // namespace
}  // namespace ls::capture
