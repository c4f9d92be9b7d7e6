#pragma once
// What the render benchmarks share: comma lists on the command line and the image error of a
// linear render against a reference (luminance over covered pixels, relative to the reference's
// mean: rmse, mean and max of |difference|), and the headless renderer of the built-in scene
// they all draw with.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "ls/render/context.h"
#include "ls/render/renderer.h"
#include "ls/render/scene.h"

namespace ls::bench {

/// A headless context and a renderer of the built-in scene at w x h.
struct HeadlessRenderer {
  std::unique_ptr<render::GlContext> context;
  std::unique_ptr<render::Renderer> renderer;
};

/// Creates it and says on stderr what it runs on ("TOOL: renderer, platform, WxH, maps S^2");
/// on failure says why ("TOOL: ...") and returns an empty one.
inline HeadlessRenderer makeHeadlessRenderer(const char* tool, int w, int h, int mapSize) {
  render::ContextOptions co;
  co.headless = true;
  co.width = w;
  co.height = h;
  auto ctx = render::GlContext::create(co);
  if (!ctx.ok()) {
    std::fprintf(stderr, "%s: %s\n", tool, ctx.error().c_str());
    return {};
  }
  auto made = render::Renderer::create(*ctx.value(), render::Scene::builtIn({}));
  if (!made.ok()) {
    std::fprintf(stderr, "%s: %s\n", tool, made.error().c_str());
    return {};
  }
  std::fprintf(stderr, "%s: %s, %s, %dx%d, shadow maps %d^2\n", tool,
               ctx.value()->rendererName().c_str(), ctx.value()->platform().c_str(), w, h, mapSize);
  return {std::move(ctx.value()), std::move(made.value())};
}

inline std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

inline double luminance(const float* p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

struct ImageError {
  double rmse = 0, mean = 0, max = 0;
};

/// `a` against `b` (rgb floats, one triple per pixel) over pixels where either is non-zero.
inline ImageError imageError(const std::vector<float>& a, const std::vector<float>& b) {
  double sumB = 0, sumSq = 0, sumAbs = 0, maxAbs = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i + 2 < b.size() && i + 2 < a.size(); i += 3) {
    const double la = luminance(&a[i]), lb = luminance(&b[i]);
    if (la == 0 && lb == 0) continue;
    ++count;
    sumB += lb;
    const double d = std::abs(la - lb);
    sumSq += d * d;
    sumAbs += d;
    maxAbs = std::max(maxAbs, d);
  }
  if (count == 0 || sumB <= 0) return {};
  const double mean = sumB / static_cast<double>(count);
  const double n = static_cast<double>(count);
  return {std::sqrt(sumSq / n) / mean, sumAbs / n / mean, maxAbs / mean};
}

}  // namespace ls::bench
