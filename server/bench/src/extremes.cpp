// Numerical extremes through the path the commands use: the case map is written as a float EXR,
// read back by loadEnvironmentMap (the sanitising rule), sampled by FrameProcessor and measured
// against the reference quadrature of the sanitised map. The unsanitised map is also handed to
// FrameProcessor directly (the core's own rule) to show it never lets a NaN out either.
#include "ls/bench/extremes.h"

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>

#include <spdlog/spdlog.h>

#include "ls/bench/error.h"
#include "ls/core/frame_processor.h"
#include "ls/core/polar_map.h"
#include "ls/core/reference.h"
#include "ls/io/image_io.h"

namespace ls::bench {
namespace {

namespace fs = std::filesystem;

struct Case {
  std::string name;
  std::string input;
  std::size_t n = 0;  // 0 here means "the options' N" unless nExplicit
  bool nExplicit = false;
  // Fills a W x H polar image (row 0 at the zenith); empty: the base map file itself.
  std::function<void(Image&)> fill;
};

Image blankImage(int w, int h, float value) {
  Image img;
  img.width = w;
  img.height = h;
  img.rgb.assign(3 * static_cast<std::size_t>(w) * h, value);
  return img;
}

// Every 100th cell (all three channels) set to v on a uniform sky of radiance 1.
void sprinkle(Image& img, float v) {
  const std::size_t cells = static_cast<std::size_t>(img.width) * img.height;
  for (std::size_t c = 0; c < cells; ++c) {
    float* p = img.rgb.data() + 3 * c;
    const float value = c % 100 == 37 ? v : 1.0f;
    p[0] = p[1] = p[2] = value;
  }
}

std::vector<Case> cases(std::size_t n) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::vector<Case> c;
  c.push_back({"black", "every value 0", n, false, [](Image& img) { std::fill(img.rgb.begin(), img.rgb.end(), 0.0f); }});
  c.push_back({"nan-all", "every value NaN", n, false,
               [=](Image& img) { std::fill(img.rgb.begin(), img.rgb.end(), kNaN); }});
  c.push_back({"nan", "uniform 1, 1 % of cells NaN", n, false,
               [=](Image& img) { sprinkle(img, kNaN); }});
  c.push_back({"+inf", "uniform 1, 1 % of cells +Inf", n, false,
               [=](Image& img) { sprinkle(img, kInf); }});
  c.push_back({"-inf", "uniform 1, 1 % of cells -Inf", n, false,
               [=](Image& img) { sprinkle(img, -kInf); }});
  c.push_back({"negative", "uniform 1, 1 % of cells -0.5", n, false,
               [](Image& img) { sprinkle(img, -0.5f); }});
  c.push_back({"range-1e-8..1e8", "log ramp 1e-8 ... 1e8 over the cells (channels shifted)", n,
               false, [](Image& img) {
                 const std::size_t cells = static_cast<std::size_t>(img.width) * img.height;
                 for (std::size_t k = 0; k < cells; ++k) {
                   // 16 decades across the cells; each channel's ramp starts at another cell so
                   // that colour varies too.
                   for (std::size_t ch = 0; ch < 3; ++ch) {
                     const double t =
                         static_cast<double>((k + ch * cells / 3) % cells) / static_cast<double>(cells - 1);
                     img.rgb[3 * k + ch] = static_cast<float>(std::pow(10.0, -8.0 + 16.0 * t));
                   }
                 }
               }});
  c.push_back({"hot-zenith", "black, one cell 1e4 at the zenith (row 0)", n, false,
               [](Image& img) {
                 std::fill(img.rgb.begin(), img.rgb.end(), 0.0f);
                 float* p = img.pixel(img.width / 3, 0);
                 p[0] = p[1] = p[2] = 1e4f;
               }});
  c.push_back({"hot-horizon", "black, one cell 1e4 at the horizon (last row)", n, false,
               [](Image& img) {
                 std::fill(img.rgb.begin(), img.rgb.end(), 0.0f);
                 float* p = img.pixel(img.width / 4, img.height - 1);
                 p[0] = p[1] = p[2] = 1e4f;
               }});
  c.push_back({"hot-seam", "black, two cells 1e4 either side of phi = 0 (theta 45 deg)", n,
               false, [](Image& img) {
                 std::fill(img.rgb.begin(), img.rgb.end(), 0.0f);
                 for (int x : {0, img.width - 1}) {
                   float* p = img.pixel(x, img.height / 2);
                   p[0] = p[1] = p[2] = 1e4f;
                 }
               }});
  c.push_back({"N=0", "bundled map, no lights asked", 0, true, {}});
  c.push_back({"N=1", "bundled map, one light", 1, true, {}});
  c.push_back({"N=65536", "bundled map, 65536 lights (more than its 32400 cells)", 65536, true,
               {}});
  return c;
}

double luminanceOf(const glm::dvec3& c) { return luminance(c.x, c.y, c.z); }

// Luminance integral of the finite values (negative ones included), cells as the PolarMap's.
double finitePower(const Image& img) {
  glm::dvec3 sum(0.0);
  for (int i = 0; i < img.height; ++i) {
    const double omega = polarCellSolidAngle(i, img.width, img.height);
    for (int j = 0; j < img.width; ++j) {
      const float* p = img.pixel(j, i);
      for (int ch = 0; ch < 3; ++ch) {
        if (std::isfinite(p[ch])) sum[ch] += static_cast<double>(p[ch]) * omega;
      }
    }
  }
  return luminanceOf(sum);
}

std::size_t countNonFinite(const LightSet& lights) {
  std::size_t bad = 0;
  for (std::size_t i = 0; i < lights.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      bad += std::isfinite(lights.direction[i][k]) ? 0 : 1;
      bad += std::isfinite(lights.rgb[i][k]) ? 0 : 1;
    }
  }
  return bad;
}

std::size_t countNonFinite(const std::vector<glm::dvec3>& v) {
  std::size_t bad = 0;
  for (const glm::dvec3& x : v) {
    for (int k = 0; k < 3; ++k) bad += std::isfinite(x[k]) ? 0 : 1;
  }
  return bad;
}

PolarMap rawPolar(const Image& img) {
  PolarMap m(img.width, img.height);
  m.rgb = img.rgb;
  return m;
}

}  // namespace

std::vector<ExtremesRow> runExtremesBench(const ExtremesOptions& o) {
  const PolarSize polar = o.polar;
  const std::vector<Method>& methods = o.methods;
  const fs::path base =
      o.baseMap.empty() ? fs::path(LS_DATA_DIR) / "hdri" / "park.exr" : o.baseMap;
  std::error_code ec;
  fs::create_directories(o.workDir, ec);
  if (ec) throw BenchError(o.workDir.string() + ": cannot create folder: " + ec.message());

  const ShadowScene scene;
  const std::vector<glm::dvec3> normals = referenceNormals();
  std::vector<ExtremesRow> rows;
  for (const Case& c : cases(o.lights)) {
    // The case's file: written as float EXR, read back as `sample` reads a map.
    fs::path file = base;
    Image raw;
    if (c.fill) {
      raw = blankImage(polar.width, polar.height, 0.0f);
      c.fill(raw);
      file = o.workDir / (c.name + ".exr");
      if (Status s = writeImage(file, raw); !s) throw BenchError(s.error());
    }
    Result<LoadedMap> loaded = loadEnvironmentMap(file, polar.width, polar.height);
    if (!loaded) throw BenchError(loaded.error());
    const PolarMap& map = loaded->map;
    if (!c.fill) {
      // The base map's own values (a real map has no invalid ones, but count what there is).
      raw.width = map.width;
      raw.height = map.height;
      raw.rgb = map.rgb;
    }
    const IrradianceReference ref(map);
    const std::vector<glm::dvec3> shadowRef = shadowReference(map, scene);
    const double mapPower = luminanceOf(totalPower(map));
    spdlog::info("extremes: {} ({} values replaced, map power {:.6g})", c.name,
                 loaded->sanitized.total(), mapPower);

    for (Method method : methods) {
      ExtremesRow r;
      r.name = c.name;
      r.input = c.input;
      r.method = std::string(methodName(method));
      r.n = c.nExplicit ? c.n : o.lights;
      ProcessingOptions choice;
      choice.lights = r.n;
      choice.method = method;
      choice.filter = FilterChoice::None;
      const FrameProcessorOptions po = frameProcessorOptions(choice);
      FrameProcessor processor(po);
      const LightSet& lights = processor.process(map, 0).lights;
      r.lights = lights.size();
      r.replaced = loaded->sanitized.total();
      r.inputPower = finitePower(raw);
      r.mapPower = mapPower;
      r.lightPower = luminanceOf(lights.totalRgb());
      r.conserveExpected = r.n >= 1;
      const double diff = std::abs(r.lightPower - r.mapPower);
      r.conserved = std::isfinite(r.lightPower) && diff <= kPowerTolerance * r.mapPower;
      r.nonFinite = countNonFinite(lights);
      const std::vector<glm::dvec3> shadowEst = shadowEstimate(lights, scene);
      r.diffuse = diffuseError(lights, ref, normals);
      r.shadow = relativeRmse(shadowEst, shadowRef);
      r.nonFinite += countNonFinite(shadowEst) + (std::isfinite(r.diffuse) ? 0 : 1) +
                     (std::isfinite(r.shadow) ? 0 : 1);

      FrameProcessor rawProcessor(po);
      r.rawNonFinite = countNonFinite(rawProcessor.process(rawPolar(raw), 0).lights);
      rows.push_back(r);
    }
  }
  return rows;
}

void writeExtremesCsv(const std::vector<ExtremesRow>& rows, const fs::path& path) {
  std::ofstream csv(path);
  if (!csv) throw BenchError(path.string() + ": cannot open for writing");
  csv.precision(10);
  csv << "case,input,method,n,lights,replaced,input_power,map_power,light_power,power_ratio,"
         "conserve_expected,conserved,non_finite,raw_non_finite,diffuse_error,shadow_error\n";
  for (const ExtremesRow& r : rows) {
    // Both zero (black map): the lights carry all of nothing.
    const double ratio = r.mapPower > 0 ? r.lightPower / r.mapPower : (r.lightPower == 0 ? 1 : 0);
    csv << r.name << ",\"" << r.input << "\"," << r.method << ',' << r.n << ',' << r.lights << ','
        << r.replaced << ',' << r.inputPower << ',' << r.mapPower << ',' << r.lightPower << ','
        << ratio << ',' << (r.conserveExpected ? 1 : 0) << ',' << (r.conserved ? 1 : 0) << ','
        << r.nonFinite << ',' << r.rawNonFinite << ',' << r.diffuse << ',' << r.shadow << '\n';
  }
}

}  // namespace ls::bench
