#pragma once
// Shared by the client's command-line tests: light lists written as JSON, the client run
// headless, its --stats summary, and the images it wrote.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_util.h"
#include "ls/core/image.h"
#include "ls/core/light_set.h"
#include "ls/lightjson/light_json.h"
#include "ls/render/image_out.h"

namespace ls::test {

namespace fs = std::filesystem;

/// `n` lights spread over the upper hemisphere (deterministic), equal luminance-ish rgb.
inline LightSet spreadLights(std::size_t n, std::uint32_t seed = 7, float power = 3.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  LightSet s;
  for (std::size_t i = 0; i < n; ++i) {
    const float z = 0.15f + 0.85f * u(rng);
    const float phi = 6.2831853f * u(rng);
    const float r = std::sqrt(1.0f - z * z);
    const glm::vec3 d(r * std::cos(phi), r * std::sin(phi), z);
    const glm::vec3 c(0.6f + 0.4f * u(rng), 0.6f + 0.4f * u(rng), 0.6f + 0.4f * u(rng));
    s.push(glm::normalize(d), c * (power / static_cast<float>(std::max<std::size_t>(n, 1))));
  }
  return s;
}

inline fs::path writeLights(const std::string& name, const LightSet& lights) {
  const fs::path p = tempDir() / name;
  const Status st = writeLightsJson(p, lights);
  EXPECT_TRUE(st.ok()) << st.error();
  return p;
}

/// Runs the client headless on a light list; one frame unless `extra` says otherwise.
inline RunResult client(const std::string& args) {
  return run("lightstream-client --headless -q " + args);
}

inline nlohmann::json readStats(const fs::path& p) {
  const std::string text = readFile(p);
  if (text.empty()) return nlohmann::json();
  return nlohmann::json::parse(text, nullptr, false);
}

/// Reads an image the client wrote (EXR linear float, PNG scaled to [0, 1]) with ls_render's
/// readers (no OpenCV: these tests run in a client-only build).
inline Image readPicture(const fs::path& p) {
  Result<render::FloatImage> r =
      p.extension() == ".png" ? render::readPng(p) : render::readExr(p);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error());
  if (!r.ok()) return Image{};
  Image im;
  im.width = r->width;
  im.height = r->height;
  im.rgb = std::move(r->rgb);
  return im;
}

inline bool allFinite(const Image& im) {
  for (float v : im.rgb) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

inline double meanValue(const Image& im) {
  double s = 0.0;
  for (float v : im.rgb) s += v;
  return im.rgb.empty() ? 0.0 : s / static_cast<double>(im.rgb.size());
}

/// max |a - b| / max(max |b|, floor).
inline double maxRelativeDifference(const Image& a, const Image& b, double floor = 1e-6) {
  if (a.rgb.size() != b.rgb.size()) return INFINITY;
  double worst = 0.0, peak = floor;
  for (float v : b.rgb) peak = std::max(peak, static_cast<double>(std::abs(v)));
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    worst = std::max(worst, std::abs(static_cast<double>(a.rgb[i]) - b.rgb[i]));
  }
  return worst / peak;
}

/// Exactly one line on stderr (a trailing newline allowed).
inline bool oneLine(const std::string& err) { return !err.empty() && lineCount(err) == 1; }

}  // namespace ls::test
