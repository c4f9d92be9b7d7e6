// Renderer: shadow maps, lighting, log-average, tone mapping and backdrop (see renderer.h).
#include "ls/render/renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include <epoxy/gl.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>

#include "ls/core/angular_regions.h"
#include "ls/core/cluster.h"
#include "ls/core/light_sets.h"
#include "ls/render/shadow_cache.h"
#include "ls/render/tonemap.h"
#include "backdrop_pass.h"
#include "shaders.h"

namespace ls::render {

namespace {

struct GpuLight {
  glm::vec4 direction;  // xyz unit, w shadow layer (-1: none)
  glm::vec4 rgb;
};

std::string oneLine(std::string s) {
  for (char& ch : s) {
    if (ch == '\n' || ch == '\r') ch = ' ';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

Result<GLuint> compile(GLenum type, const char* source, const char* name) {
  const GLuint sh = glCreateShader(type);
  glShaderSource(sh, 1, &source, nullptr);
  glCompileShader(sh);
  GLint ok = 0;
  glGetShaderiv(sh, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    std::string log(4096, '\0');
    GLsizei len = 0;
    glGetShaderInfoLog(sh, static_cast<GLsizei>(log.size()), &len, log.data());
    log.resize(static_cast<std::size_t>(std::max(len, 0)));
    glDeleteShader(sh);
    return Error{std::string("shader ") + name + " does not compile: " + oneLine(log)};
  }
  return sh;
}

struct Stage {
  GLenum type;
  const char* source;
};

Result<GLuint> link(std::initializer_list<Stage> stages, const char* name) {
  const GLuint prog = glCreateProgram();
  std::vector<GLuint> shaders;
  for (const Stage& s : stages) {
    auto sh = compile(s.type, s.source, name);
    if (!sh.ok()) {
      for (GLuint x : shaders) glDeleteShader(x);
      glDeleteProgram(prog);
      return Error{sh.error()};
    }
    glAttachShader(prog, sh.value());
    shaders.push_back(sh.value());
  }
  glLinkProgram(prog);
  for (GLuint x : shaders) glDeleteShader(x);
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    std::string log(4096, '\0');
    GLsizei len = 0;
    glGetProgramInfoLog(prog, static_cast<GLsizei>(log.size()), &len, log.data());
    log.resize(static_cast<std::size_t>(std::max(len, 0)));
    glDeleteProgram(prog);
    return Error{std::string("program ") + name + " does not link: " + oneLine(log)};
  }
  return prog;
}

// Uploads `bytes` into `buffer`, growing its store when needed (at least 64 bytes, so an empty
// list still binds a valid range).
void upload(GLuint buffer, std::size_t& capacity, const void* data, std::size_t bytes) {
  if (bytes > capacity || capacity == 0) {
    capacity = std::max<std::size_t>(64, bytes + bytes / 2);
    glNamedBufferData(buffer, static_cast<GLsizeiptr>(capacity), nullptr, GL_DYNAMIC_DRAW);
  }
  if (bytes > 0) glNamedBufferSubData(buffer, 0, static_cast<GLsizeiptr>(bytes), data);
}

}  // namespace

struct Renderer::Impl {
  GlContext* context = nullptr;
  struct GpuMesh {
    GLuint vao = 0, vbo = 0, ebo = 0;
    GLsizei indexCount = 0;
    Material material;
    bool castsShadow = true;
  };
  std::vector<GpuMesh> meshes;
  Camera camera;
  Bounds bounds;         // every mesh: the shadow maps' depth range
  Bounds casterBounds;   // the meshes that cast shadows: the maps' extent
  bool hasCasters = false;

  GLuint shadowProgram = 0, lightingProgram = 0, displayProgram = 0, logProgram = 0;
  GLuint geometryProgram = 0, visibilityProgram = 0;
  GLuint backdropProgram = 0, dotsProgram = 0, emptyVao = 0;
  enum Buf { kLights, kShadowMats, kRegionTable, kRegionOffsets, kRegionIndices, kGlossy,
             kPartial, kShadowParams, kRedraw, kMaterials, kBufCount };
  GLuint buffers[kBufCount] = {};
  std::size_t capacity[kBufCount] = {};

  GLuint shadowTex = 0, shadowFbo = 0, rawDepthSampler = 0;
  int shadowSize = 0;
  std::size_t shadowLayers = 0;  // allocated layers
  GLint maxLayers = 256;

  GLuint hdrTex = 0, hdrDepth = 0, hdrFbo = 0, displayTex = 0, displayFbo = 0;
  GLuint gPosTex = 0, gNormalTex = 0, gFbo = 0;  // the G-buffer (shares hdrDepth)
  bool geometryValid = false;
  GLuint visTex = 0;            // cached visibility, RGBA8 array: 4 shadow layers per texel
  GLuint visFbo = 0;            // draws into one layer of visTex
  std::size_t visLayers = 0;    // shadow layers it holds (a multiple of 4)
  std::vector<char> visValid;   // per shadow layer: its cached visibility is current
  std::vector<int> visList;     // scratch: the layers the visibility pass computes
  int fbWidth = 0, fbHeight = 0;

  // GPU timestamps at the pass boundaries, a ring of kTimerFrames frames (read when available,
  // never waited for).
  static constexpr int kTimerFrames = 3;
  GLuint stamps[kTimerFrames][kPassCount + 1] = {};
  bool stampsPending[kTimerFrames] = {};
  int stampFrame = 0;
  double lastGpuMs = -1;
  double lastPassGpuMs[kPassCount] = {-1, -1, -1, -1, -1, -1, -1, -1};

  LightSet lights;
  std::vector<float> extents;  // per light, angular radius (rad), 0: a point light
  LightSet previousLights;     // the list before the last setLights (scratch)
  std::vector<float> previousExtents;
  std::size_t dropped = 0;
  std::vector<GpuLight> gpuLights, gpuGlossy;
  std::vector<int> layerOf;
  std::vector<std::uint32_t> order;  // GPU position -> input light
  LightSet ordered;                  // the lights in GPU order
  // Prepare: what the list and its settings give (recomputed only when they change).
  struct PrepareKey {
    std::uint64_t version = ~0ull;
    std::size_t shadows = 0;
    bool cluster = false, culling = false, soft = false;
    std::size_t regionCount = 0;
    bool glossySets = false, glossyPrefix = false;
    std::size_t glossyHigh = 0;
    double glossyTolerance = 0.0;
    std::size_t glossyMinLights = 0;
    bool operator==(const PrepareKey&) const = default;
  } prepared;
  std::size_t shadowCount = 0;          // S in use
  std::vector<glm::vec3> shadowDirs;    // per shadow direction (light or cluster)
  std::vector<float> shadowExtents;     // its angular radius (rad)
  std::vector<int> slotOf;              // shadow direction -> layer (ShadowCache)
  std::size_t meanRegion = 0;
  // Shadow update.
  ShadowCache cache;
  std::vector<glm::mat4> shadowMats;    // per layer, of the direction it was drawn for
  std::vector<glm::vec4> shadowParams;  // per layer (shaders.h binding 7)
  std::vector<float> layerTexelWorld, layerDepthWorld;  // per layer, of its drawn matrix
  std::vector<float> layerExtent;       // per layer, the extent of the direction it serves
  std::vector<float> layerDrawnExtent;  // per layer, the extent its parameters hold (-1: none)
  std::vector<int> redraw;
  std::uint64_t frameIndex = 0;
  int cachedMapSize = 0;
  bool shadowsInvalid = false;
  std::unique_ptr<AngularRegions> regions;
  std::size_t regionsK = 0;
  RegionLights regionLights;
  std::vector<glm::vec2> partial;
  float glossyExponent = 0.0f;  // the sharpest lobe of the scene's glossy meshes (0: none)
  std::uint64_t lightsVersion = 0;
  struct Glossy {
    bool valid = false;
    std::uint64_t version = 0;  // the light list and settings it was chosen for
    bool sets = false, prefix = false;
    std::size_t high = 0;
    double tolerance = 0.0;
    std::size_t minLights = 0;
    bool useSet = false;                 // the lobe over `set` (else over every light, fused)
    LightSet set;                        // H
    std::vector<std::uint32_t> source;   // per H light, the input light whose layer it takes
    double error = -1.0;                 // glossyLobeError of `set` (-1: not estimated)
  } glossy;
  double logAverage = std::log(kLogAverageDelta);
  FrameInfo info;
  std::unique_ptr<BackdropPass> environment;  // the environment image behind the scene

  ~Impl() {
    for (GpuMesh& m : meshes) {
      glDeleteVertexArrays(1, &m.vao);
      glDeleteBuffers(1, &m.vbo);
      glDeleteBuffers(1, &m.ebo);
    }
    for (GLuint p : {shadowProgram, lightingProgram, displayProgram, logProgram, backdropProgram,
                     dotsProgram, geometryProgram, visibilityProgram}) {
      if (p) glDeleteProgram(p);
    }
    glDeleteVertexArrays(1, &emptyVao);
    glDeleteBuffers(kBufCount, buffers);
    glDeleteTextures(1, &shadowTex);
    glDeleteFramebuffers(1, &shadowFbo);
    glDeleteTextures(1, &hdrTex);
    glDeleteRenderbuffers(1, &hdrDepth);
    glDeleteFramebuffers(1, &hdrFbo);
    glDeleteTextures(1, &displayTex);
    glDeleteFramebuffers(1, &displayFbo);
    glDeleteTextures(1, &gPosTex);
    glDeleteTextures(1, &gNormalTex);
    glDeleteFramebuffers(1, &gFbo);
    glDeleteTextures(1, &visTex);
    glDeleteFramebuffers(1, &visFbo);
    glDeleteSamplers(1, &rawDepthSampler);
    glDeleteQueries(kTimerFrames * static_cast<GLsizei>(kPassCount + 1), &stamps[0][0]);
  }

  // The map array holds at least `layers` layers of size^2; a new texture loses every map.
  void ensureShadowMaps(std::size_t layers, int size) {
    layers = std::max<std::size_t>(layers, 1);
    if (shadowTex != 0 && layers <= shadowLayers && size == shadowSize) return;
    cache.invalidate();
    glDeleteTextures(1, &shadowTex);
    glDeleteFramebuffers(1, &shadowFbo);
    shadowLayers = std::min<std::size_t>((layers + 15) / 16 * 16, static_cast<std::size_t>(maxLayers));
    shadowSize = size;
    glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &shadowTex);
    glTextureStorage3D(shadowTex, 1, GL_DEPTH_COMPONENT32F, size, size,
                       static_cast<GLsizei>(shadowLayers));
    glTextureParameteri(shadowTex, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTextureParameteri(shadowTex, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTextureParameteri(shadowTex, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_BORDER);
    glTextureParameteri(shadowTex, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_BORDER);
    const float border[4] = {1.0f, 1.0f, 1.0f, 1.0f};
    glTextureParameterfv(shadowTex, GL_TEXTURE_BORDER_COLOR, border);
    glTextureParameteri(shadowTex, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
    glTextureParameteri(shadowTex, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
    glCreateFramebuffers(1, &shadowFbo);
    glNamedFramebufferTexture(shadowFbo, GL_DEPTH_ATTACHMENT, shadowTex, 0);
    glNamedFramebufferDrawBuffer(shadowFbo, GL_NONE);
    glNamedFramebufferReadBuffer(shadowFbo, GL_NONE);
  }

  void ensureTargets(int w, int h) {
    if (hdrFbo != 0 && w == fbWidth && h == fbHeight) return;
    glDeleteTextures(1, &hdrTex);
    glDeleteRenderbuffers(1, &hdrDepth);
    glDeleteFramebuffers(1, &hdrFbo);
    glDeleteTextures(1, &displayTex);
    glDeleteFramebuffers(1, &displayFbo);
    fbWidth = w;
    fbHeight = h;
    glCreateTextures(GL_TEXTURE_2D, 1, &hdrTex);
    glTextureStorage2D(hdrTex, 1, GL_RGBA32F, w, h);
    glTextureParameteri(hdrTex, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(hdrTex, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glCreateRenderbuffers(1, &hdrDepth);
    glNamedRenderbufferStorage(hdrDepth, GL_DEPTH_COMPONENT24, w, h);
    glCreateFramebuffers(1, &hdrFbo);
    glNamedFramebufferTexture(hdrFbo, GL_COLOR_ATTACHMENT0, hdrTex, 0);
    glNamedFramebufferRenderbuffer(hdrFbo, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, hdrDepth);
    glCreateTextures(GL_TEXTURE_2D, 1, &displayTex);
    glTextureStorage2D(displayTex, 1, GL_RGBA8, w, h);
    glCreateFramebuffers(1, &displayFbo);
    glNamedFramebufferTexture(displayFbo, GL_COLOR_ATTACHMENT0, displayTex, 0);
    glDeleteTextures(1, &gPosTex);
    glDeleteTextures(1, &gNormalTex);
    glDeleteFramebuffers(1, &gFbo);
    glCreateTextures(GL_TEXTURE_2D, 1, &gPosTex);
    glTextureStorage2D(gPosTex, 1, GL_RGBA32F, w, h);
    glCreateTextures(GL_TEXTURE_2D, 1, &gNormalTex);
    glTextureStorage2D(gNormalTex, 1, GL_RGBA16F, w, h);
    for (GLuint t : {gPosTex, gNormalTex}) {
      glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    }
    glCreateFramebuffers(1, &gFbo);
    glNamedFramebufferTexture(gFbo, GL_COLOR_ATTACHMENT0, gPosTex, 0);
    glNamedFramebufferTexture(gFbo, GL_COLOR_ATTACHMENT1, gNormalTex, 0);
    const GLenum attachments[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    glNamedFramebufferDrawBuffers(gFbo, 2, attachments);
    glNamedFramebufferRenderbuffer(gFbo, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, hdrDepth);
    geometryValid = false;
    glDeleteTextures(1, &visTex);
    visTex = 0;
    visLayers = 0;
  }

  // The cached visibility holds at least `layers` shadow layers at the framebuffer's size; a
  // new texture must be recomputed for every layer.
  void ensureVisibility(std::size_t layers) {
    const std::size_t want = std::max<std::size_t>((layers + 3) / 4 * 4, 4);
    if (visTex != 0 && want <= visLayers) return;
    glDeleteTextures(1, &visTex);
    visLayers = want;
    glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &visTex);
    glTextureStorage3D(visTex, 1, GL_RGBA8, fbWidth, fbHeight, static_cast<GLsizei>(visLayers / 4));
    glTextureParameteri(visTex, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(visTex, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    visValid.assign(visLayers, 0);
  }

  // World -> light clip for a light from d: orthographic along -d, its x/y fitted to the
  // casters' bounds seen from the light (a receiver outside them cannot be shadowed: the
  // border compares lit), its depth range to the whole scene's, so every receiver's depth lies
  // in the map's range. texelWorld / depthWorld: one texel's world size (the larger side) and
  // the world length of the depth range.
  glm::mat4 shadowMatrix(const glm::vec3& d, int size, float& texelWorld, float& depthWorld) const {
    const Bounds& cb = hasCasters ? casterBounds : bounds;
    const glm::vec3 c = cb.centre();
    const float r = std::max(bounds.radius() + glm::length(bounds.centre() - c), 1e-3f);
    const glm::vec3 up = std::abs(d.z) < 0.99f ? glm::vec3(0, 0, 1) : glm::vec3(1, 0, 0);
    const glm::mat4 view = glm::lookAt(c + d * (2.0f * r), c, up);
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    float zlo = std::numeric_limits<float>::max(), zhi = -std::numeric_limits<float>::max();
    for (const Bounds* b : {&cb, &bounds}) {
      for (int k = 0; k < 8; ++k) {
        const glm::vec3 p((k & 1) ? b->max.x : b->min.x, (k & 2) ? b->max.y : b->min.y,
                          (k & 4) ? b->max.z : b->min.z);
        const glm::vec3 q = glm::vec3(view * glm::vec4(p, 1.0f));
        if (b == &cb) {
          lo = glm::min(lo, q);
          hi = glm::max(hi, q);
        }
        zlo = std::min(zlo, q.z);
        zhi = std::max(zhi, q.z);
      }
    }
    const float m = 0.01f * std::max(cb.radius(), 1e-3f);
    const float mz = 0.01f * r;
    texelWorld = std::max(hi.x - lo.x, hi.y - lo.y) / static_cast<float>(size) + 2.0f * m / static_cast<float>(size);
    depthWorld = zhi - zlo + 2.0f * mz;
    const glm::mat4 proj = glm::ortho(lo.x - m, hi.x + m, lo.y - m, hi.y + m, -zhi - mz, -zlo + mz);
    return proj * view;
  }

  glm::mat4 viewProjection(int w, int h) const {
    return glm::perspective(glm::radians(camera.fovYDegrees),
                            static_cast<float>(w) / static_cast<float>(h), camera.nearPlane,
                            camera.farPlane) *
           glm::lookAt(camera.eye, camera.target, camera.up);
  }

  void prepare(const RenderSettings& st);
  void updateShadows(const RenderSettings& st, int mapSize);
  void geometry(int w, int h);
  void visibility(int w, int h);
  void shade(const RenderSettings& st, int w, int h);
  void toneMap(const RenderSettings& st, int w, int h);
  void output(const RenderSettings& st, int w, int h);
  void layerParams(std::size_t layer);

  // The glossy set of RenderSettings (renderer.h): forced (glossyHigh > 0), or the adaptive rule:
  // with N >= glossyMinLights, the smallest of N/27, N/9, N/3 (>= 8) whose folded H has an
  // estimated lobe error <= glossyTolerance; otherwise none (the lobe over every light).
  void chooseGlossy(const RenderSettings& st) {
    Glossy& g = glossy;
    if (g.valid && g.version == lightsVersion && g.sets == st.glossySets &&
        g.prefix == st.glossyPrefix && g.high == st.glossyHigh && g.tolerance == st.glossyTolerance &&
        g.minLights == st.glossyMinLights) {
      return;
    }
    g.valid = true;
    g.version = lightsVersion;
    g.sets = st.glossySets;
    g.prefix = st.glossyPrefix;
    g.high = st.glossyHigh;
    g.tolerance = st.glossyTolerance;
    g.minLights = st.glossyMinLights;
    g.useSet = false;
    g.set.clear();
    g.source.clear();
    g.error = -1.0;
    const std::size_t n = lights.size();
    if (!st.glossySets || n == 0 || glossyExponent <= 0.0f) return;
    const auto take = [&](std::size_t nH) {
      if (st.glossyPrefix) {
        g.set = makeLightSets(lights, n, nH).high;
      } else {
        g.set = foldLights(lights, nH).lights;
      }
      g.source.resize(g.set.size());
      for (std::size_t i = 0; i < g.source.size(); ++i) g.source[i] = static_cast<std::uint32_t>(i);
      g.useSet = true;
    };
    if (st.glossyHigh > 0) {
      take(std::min(st.glossyHigh, n));
      g.error = glossyLobeError(lights, g.set, glossyExponent);
      return;
    }
    if (n < st.glossyMinLights) return;
    for (std::size_t div : {27u, 9u, 3u}) {
      const std::size_t nH = n / div;
      if (nH < 8) continue;
      take(nH);
      g.error = glossyLobeError(lights, g.set, glossyExponent);
      if (g.error <= st.glossyTolerance) return;
    }
    g.useSet = false;  // no H within the tolerance: every light (g.error: the last estimate)
    g.set.clear();
    g.source.clear();
  }

  void buildRegionTable(std::size_t k) {
    RegionOptions o;
    o.count = std::max<std::size_t>(k, 1);
    regions = std::make_unique<AngularRegions>(o);
    regionsK = k;
    const int s = regions->cubeSize();
    std::vector<std::uint32_t> table(static_cast<std::size_t>(6 * s * s));
    // For every texel, the region its centre maps to (regionOf through the table itself).
    for (int face = 0; face < 6; ++face) {
      for (int row = 0; row < s; ++row) {
        for (int col = 0; col < s; ++col) {
          const double u = -1.0 + (2.0 * col + 1.0) / s;
          const double v = -1.0 + (2.0 * row + 1.0) / s;
          const glm::vec3 dir(cubeFaceDirection(face, u, v));
          table[regions->texelOf(dir)] = regions->regionOf(dir);
        }
      }
    }
    upload(buffers[kRegionTable], capacity[kRegionTable], table.data(),
           table.size() * sizeof(std::uint32_t));
  }
};

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::~Renderer() = default;

Result<std::unique_ptr<Renderer>> Renderer::create(GlContext& context, const Scene& scene) {
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.context = &context;
  m.camera = scene.camera();
  m.bounds = scene.bounds();

  auto shadow = context.hasVertexLayer()
                    ? link({{GL_VERTEX_SHADER, shaders::kShadowVertexLayer},
                            {GL_FRAGMENT_SHADER, shaders::kShadowFragment}},
                           "shadow")
                    : link({{GL_VERTEX_SHADER, shaders::kShadowVertexForGeometry},
                            {GL_GEOMETRY_SHADER, shaders::kShadowGeometry},
                            {GL_FRAGMENT_SHADER, shaders::kShadowFragment}},
                           "shadow");
  if (!shadow.ok()) return Error{shadow.error()};
  m.shadowProgram = shadow.value();
  auto geometry = link({{GL_VERTEX_SHADER, shaders::kLightingVertex},
                        {GL_FRAGMENT_SHADER, shaders::kGeometryFragment}},
                       "geometry");
  if (!geometry.ok()) return Error{geometry.error()};
  m.geometryProgram = geometry.value();
  auto visibility = link({{GL_VERTEX_SHADER, shaders::kFullscreenVertex},
                          {GL_FRAGMENT_SHADER, shaders::kVisibilityFragment}},
                         "visibility");
  if (!visibility.ok()) return Error{visibility.error()};
  m.visibilityProgram = visibility.value();
  auto lighting = link({{GL_VERTEX_SHADER, shaders::kFullscreenVertex},
                        {GL_FRAGMENT_SHADER, shaders::kLightingFragment}},
                       "lighting");
  if (!lighting.ok()) return Error{lighting.error()};
  m.lightingProgram = lighting.value();
  auto display = link({{GL_VERTEX_SHADER, shaders::kFullscreenVertex},
                       {GL_FRAGMENT_SHADER, shaders::kDisplayFragment}},
                      "display");
  if (!display.ok()) return Error{display.error()};
  m.displayProgram = display.value();
  auto logAvg = link({{GL_COMPUTE_SHADER, shaders::kLogAverageCompute}}, "log-average");
  if (!logAvg.ok()) return Error{logAvg.error()};
  m.logProgram = logAvg.value();
  auto backdrop = link({{GL_VERTEX_SHADER, shaders::kFullscreenVertex},
                        {GL_FRAGMENT_SHADER, shaders::kBackdropFragment}},
                       "backdrop");
  if (!backdrop.ok()) return Error{backdrop.error()};
  m.backdropProgram = backdrop.value();
  auto dots = link({{GL_VERTEX_SHADER, shaders::kDotsVertex},
                    {GL_FRAGMENT_SHADER, shaders::kDotsFragment}},
                   "light dots");
  if (!dots.ok()) return Error{dots.error()};
  m.dotsProgram = dots.value();
  auto environment = BackdropPass::create();
  if (!environment.ok()) return Error{environment.error()};
  m.environment = std::move(environment.value());

  glCreateVertexArrays(1, &m.emptyVao);
  glCreateBuffers(Impl::kBufCount, m.buffers);
  for (int b = 0; b < Impl::kBufCount; ++b) upload(m.buffers[b], m.capacity[b], nullptr, 0);
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &m.maxLayers);
  glCreateQueries(GL_TIMESTAMP, Impl::kTimerFrames * static_cast<GLsizei>(kPassCount + 1),
                  &m.stamps[0][0]);
  // The shadow maps read as raw depth (the PCSS blocker search): a sampler without comparison.
  glCreateSamplers(1, &m.rawDepthSampler);
  glSamplerParameteri(m.rawDepthSampler, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glSamplerParameteri(m.rawDepthSampler, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glSamplerParameteri(m.rawDepthSampler, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_BORDER);
  glSamplerParameteri(m.rawDepthSampler, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_BORDER);
  const float farBorder[4] = {1.0f, 1.0f, 1.0f, 1.0f};
  glSamplerParameterfv(m.rawDepthSampler, GL_TEXTURE_BORDER_COLOR, farBorder);
  glSamplerParameteri(m.rawDepthSampler, GL_TEXTURE_COMPARE_MODE, GL_NONE);
  for (const Mesh& mesh : scene.meshes()) {
    if (!mesh.castsShadow || mesh.positions.empty()) continue;
    if (!m.hasCasters) m.casterBounds = {mesh.positions.front(), mesh.positions.front()};
    m.hasCasters = true;
    for (const glm::vec3& p : mesh.positions) {
      m.casterBounds.min = glm::min(m.casterBounds.min, p);
      m.casterBounds.max = glm::max(m.casterBounds.max, p);
    }
  }

  for (const Mesh& mesh : scene.meshes()) {
    if (mesh.indices.empty() || mesh.positions.size() != mesh.normals.size()) continue;
    Impl::GpuMesh g;
    g.material = mesh.material;
    g.castsShadow = mesh.castsShadow;
    g.indexCount = static_cast<GLsizei>(mesh.indices.size());
    std::vector<float> interleaved;
    interleaved.reserve(mesh.positions.size() * 6);
    for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
      const glm::vec3& p = mesh.positions[i];
      const glm::vec3& nn = mesh.normals[i];
      interleaved.insert(interleaved.end(), {p.x, p.y, p.z, nn.x, nn.y, nn.z});
    }
    glCreateBuffers(1, &g.vbo);
    glNamedBufferStorage(g.vbo, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)),
                         interleaved.data(), 0);
    glCreateBuffers(1, &g.ebo);
    glNamedBufferStorage(g.ebo, static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
                         mesh.indices.data(), 0);
    glCreateVertexArrays(1, &g.vao);
    glVertexArrayVertexBuffer(g.vao, 0, g.vbo, 0, 6 * sizeof(float));
    glVertexArrayElementBuffer(g.vao, g.ebo);
    glEnableVertexArrayAttrib(g.vao, 0);
    glEnableVertexArrayAttrib(g.vao, 1);
    glVertexArrayAttribFormat(g.vao, 0, 3, GL_FLOAT, GL_FALSE, 0);
    glVertexArrayAttribFormat(g.vao, 1, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float));
    glVertexArrayAttribBinding(g.vao, 0, 0);
    glVertexArrayAttribBinding(g.vao, 1, 0);
    if (g.material.specular > 0.0f) {
      const float r = std::clamp(g.material.roughness, 0.02f, 1.0f);
      m.glossyExponent = std::max(m.glossyExponent, 2.0f / (r * r) - 2.0f);
    }
    m.meshes.push_back(g);
  }
  // Materials by mesh (the G-buffer's w): albedo + specular weight, the lobe's exponent.
  std::vector<glm::vec4> materials;
  for (const Impl::GpuMesh& g : m.meshes) {
    const float r = std::clamp(g.material.roughness, 0.02f, 1.0f);
    materials.push_back(glm::vec4(g.material.albedo, g.material.specular));
    materials.push_back(glm::vec4(2.0f / (r * r) - 2.0f, 0.0f, 0.0f, 0.0f));
  }
  upload(m.buffers[Impl::kMaterials], m.capacity[Impl::kMaterials], materials.data(),
         materials.size() * sizeof(glm::vec4));
  m.ensureShadowMaps(1, 512);
  m.ensureTargets(context.width(), context.height());
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

void Renderer::setLights(const LightSet& lights, std::span<const float> extents) {
  Impl& m = *impl_;
  // The list the renderer holds, kept to see whether the new one differs (a steady stream sends
  // the same list every frame: then nothing is prepared again).
  std::swap(m.lights, m.previousLights);
  std::swap(m.extents, m.previousExtents);
  m.lights.clear();
  m.lights.reserve(lights.size());
  m.extents.clear();
  m.dropped = 0;
  const std::size_t n = std::min(lights.direction.size(), lights.rgb.size());
  for (std::size_t i = 0; i < n; ++i) {
    const glm::vec3 d = lights.direction[i];
    const glm::vec3 c = lights.rgb[i];
    const float len = glm::length(d);
    const bool goodRgb = std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z) &&
                         c.x >= 0.0f && c.y >= 0.0f && c.z >= 0.0f;
    if (!goodRgb || !(len > 0.0f) || !std::isfinite(len)) {
      ++m.dropped;
      continue;
    }
    m.lights.push(d / len, c);
    const float e = i < extents.size() ? extents[i] : 0.0f;
    m.extents.push_back(std::isfinite(e) && e > 0.0f ? std::min(e, 1.5707964f) : 0.0f);
  }
  if (m.lights.direction != m.previousLights.direction || m.lights.rgb != m.previousLights.rgb ||
      m.extents != m.previousExtents) {
    ++m.lightsVersion;
  }
}

std::size_t Renderer::droppedLights() const { return impl_->dropped; }
void Renderer::setBackdrop(const EnvImage& image) { impl_->environment->setImage(image); }
const FrameInfo& Renderer::lastFrame() const { return impl_->info; }
double Renderer::logAverageLuminance() const { return impl_->logAverage; }
int Renderer::width() const { return impl_->fbWidth; }
int Renderer::height() const { return impl_->fbHeight; }
void Renderer::finish() const { glFinish(); }

const char* passName(Pass pass) {
  switch (pass) {
    case Pass::Prepare: return "prepare";
    case Pass::Geometry: return "geometry";
    case Pass::ShadowUpdate: return "shadow_update";
    case Pass::Visibility: return "visibility";
    case Pass::Shading: return "shading";
    case Pass::Backdrop: return "backdrop";
    case Pass::ToneMap: return "tone_map";
    case Pass::Output: return "output";
  }
  return "?";
}

void Renderer::invalidateShadows() { impl_->shadowsInvalid = true; }

// Prepare: shadow directions (each light's own, or the clusters' of 4.3) and their extents, the
// layers (ShadowCache::assign), the GPU order in runs of one layer, the glossy set, the region
// lists, and their uploads. Runs only when the light list or the settings that shape it changed.
void Renderer::Impl::prepare(const RenderSettings& st) {
  const LightSet& L = lights;
  const std::size_t n = L.size();
  std::size_t s = std::min({st.shadowMaps, n, static_cast<std::size_t>(maxLayers)});
  if (!hasCasters) s = 0;  // nothing casts a shadow: no maps needed
  // The cached visibility takes a byte per map and pixel: S within kMaxVisibilityBytes.
  const std::size_t pixels = static_cast<std::size_t>(std::max(fbWidth, 1)) * static_cast<std::size_t>(std::max(fbHeight, 1));
  s = std::min(s, std::max<std::size_t>(kMaxVisibilityBytes / pixels / 4 * 4, 4));
  const PrepareKey key{lightsVersion,      s,
                       st.clusterUnshadowed, st.regionCulling,
                       st.softShadows,       st.regionCount,
                       st.glossySets,        st.glossyPrefix,
                       st.glossyHigh,        st.glossyTolerance,
                       st.glossyMinLights};
  info.prepared = !(st.cacheShadows && key == prepared);
  if (!info.prepared) return;
  const bool softChanged = prepared.soft != key.soft;
  prepared = key;

  // Shadow directions and each light's shadow direction.
  layerOf.assign(n, -1);
  shadowDirs.clear();
  shadowExtents.clear();
  bool byIdentity = true;
  if (s > 0 && s < n && st.clusterUnshadowed) {
    ClusterOptions co;
    co.budget = s;
    ClusterResult cr = clusterLights(L, co);
    // The radius eps(Q) is sized for lights over the whole sphere; a stream's hemisphere gives
    // about half of Q clusters (216 lights, Q = 72: 31), a cell level's uneven spacing fewer
    // still (72 cell lights of studio, Q = 16: 5). Q is searched (bisection, at most 8
    // clusterings, on a list change only) for the most clusters within S, so the maps are used.
    if (cr.size() < s) {
      std::size_t lo = s, hi = std::max<std::size_t>(s + 1, s * s / std::max<std::size_t>(cr.size(), 1) * 2);
      for (int step = 0; step < 8 && lo + 1 < hi && cr.size() < s; ++step) {
        co.budget = lo + (hi - lo) / 2;
        ClusterResult tried = clusterLights(L, co);
        if (tried.size() <= s) {
          lo = co.budget;
          if (tried.size() > cr.size()) cr = std::move(tried);
        } else {
          hi = co.budget;
        }
      }
    }
    s = cr.size();
    byIdentity = false;  // clusters have no identity of their own: matched by direction
    // A cluster's extent: the equivalent disc of its members (their own extents and their
    // spread about the cluster's direction).
    shadowExtents = mergedExtents(L, extents, cr);
    for (std::size_t c = 0; c < cr.size(); ++c) {
      shadowDirs.push_back(cr.lights.direction[c]);
      for (std::uint32_t i : cr.membersOf(c)) layerOf[i] = static_cast<int>(c);
    }
  } else {
    for (std::size_t i = 0; i < s; ++i) {
      shadowDirs.push_back(L.direction[i]);
      shadowExtents.push_back(extents.empty() ? 0.0f : extents[i]);
      layerOf[i] = static_cast<int>(i);
    }
  }
  shadowCount = s;
  // Layers: shadow direction k -> the cache's slot (its map may be kept from earlier lists).
  if (!st.cacheShadows) cache.invalidate();
  cache.assign(shadowDirs, byIdentity, slotOf);
  for (int& l : layerOf) {
    if (l >= 0) l = slotOf[static_cast<std::size_t>(l)];
  }
  const std::size_t layers = cache.slots();
  shadowMats.resize(layers, glm::mat4(1.0f));
  shadowParams.resize(layers, glm::vec4(0.0f));
  layerExtent.assign(layers, 0.0f);
  for (std::size_t k = 0; k < shadowDirs.size(); ++k) {
    layerExtent[static_cast<std::size_t>(slotOf[k])] = shadowExtents[k];
  }
  layerTexelWorld.resize(layers, 0.0f);
  layerDepthWorld.resize(layers, 1.0f);

  // The GPU list in runs of one layer, layers ascending, unshadowed last (stable: in a run the
  // lights keep their stream order), so the lighting pass looks each map up once per fragment.
  order.resize(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(i);
  const auto layerKey = [this](std::uint32_t i) {
    return layerOf[i] < 0 ? std::numeric_limits<int>::max() : layerOf[i];
  };
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return layerKey(a) < layerKey(b);
  });
  ordered.clear();
  ordered.reserve(n);
  gpuLights.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = order[k];
    ordered.push(L.direction[i], L.rgb[i]);
    gpuLights[k] = {glm::vec4(L.direction[i], static_cast<float>(layerOf[i])),
                    glm::vec4(L.rgb[i], 0.0f)};
  }
  upload(buffers[kLights], capacity[kLights], gpuLights.data(), gpuLights.size() * sizeof(GpuLight));

  // Glossy set H (paper 4.2), chosen once per light list and settings (chooseGlossy); each H
  // light takes the shadow layer of the light it was kept from.
  chooseGlossy(st);
  const std::size_t nH = glossy.useSet ? glossy.set.size() : n;
  gpuGlossy.clear();
  if (glossy.useSet) {
    gpuGlossy.resize(nH);
    for (std::size_t i = 0; i < nH; ++i) {
      gpuGlossy[i] = {glm::vec4(glossy.set.direction[i], static_cast<float>(layerOf[glossy.source[i]])),
                      glm::vec4(glossy.set.rgb[i], 0.0f)};
    }
    std::stable_sort(gpuGlossy.begin(), gpuGlossy.end(), [](const GpuLight& a, const GpuLight& b) {
      const auto k = [](float layer) { return layer < 0.0f ? std::numeric_limits<float>::max() : layer; };
      return k(a.direction.w) < k(b.direction.w);
    });
  }
  upload(buffers[kGlossy], capacity[kGlossy], gpuGlossy.data(), gpuGlossy.size() * sizeof(GpuLight));

  // Region light lists (paper 4.1).
  meanRegion = 0;
  if (st.regionCulling) {
    if (!regions || regionsK != st.regionCount) buildRegionTable(st.regionCount);
    buildRegionLights(*regions, ordered, regionLights);  // indices into the GPU order
    const std::size_t used = regionLights.offsets.back();
    upload(buffers[kRegionOffsets], capacity[kRegionOffsets], regionLights.offsets.data(),
           regionLights.offsets.size() * sizeof(std::uint32_t));
    upload(buffers[kRegionIndices], capacity[kRegionIndices], regionLights.indices.data(),
           used * sizeof(std::uint32_t));
    meanRegion = regionLights.regions() > 0 ? used / regionLights.regions() : 0;
  } else if (!regions) {
    buildRegionTable(st.regionCount);  // the shader's table binding must be valid
  }
  // The layers' penumbra parameters follow the new extents (their matrices stay until
  // redrawn); a layer's cached visibility is recomputed when its extent changed by more than a
  // tenth (or by 0.06 degrees near zero): a filtered stream's extents drift by less every frame.
  ensureVisibility(layers);
  layerDrawnExtent.resize(layers, -1.0f);
  if (softChanged) std::fill(layerDrawnExtent.begin(), layerDrawnExtent.end(), -1.0f);
  bool changed = false;
  for (std::size_t k = 0; k < shadowDirs.size(); ++k) {
    const std::size_t l = static_cast<std::size_t>(slotOf[k]);
    const float was = layerDrawnExtent[l];
    if (!(was >= 0.0f) || std::abs(layerExtent[l] - was) > 0.1f * was + 1e-3f) {
      layerParams(l);
      visValid[l] = 0;
      changed = true;
    }
  }
  if (changed) {
    upload(buffers[kShadowParams], capacity[kShadowParams], shadowParams.data(),
           shadowParams.size() * sizeof(glm::vec4));
  }
}

// Layer l's shader parameters (binding 7): the penumbra in texels per unit of depth difference,
// 2 tan(alpha) depthWorld / texelWorld (a directional light of angular radius alpha casts a
// penumbra 2 tan(alpha) times the receiver-blocker distance wide), and the depth offset, 1.5
// texels in world units as map depth (clip z).
void Renderer::Impl::layerParams(std::size_t l) {
  const float extent = layerExtent[l];
  layerDrawnExtent[l] = extent;
  const float texel = std::max(layerTexelWorld[l], 1e-9f);
  const float depth = std::max(layerDepthWorld[l], 1e-9f);
  const float soft = prepared.soft ? 2.0f * std::tan(std::min(extent, 1.2f)) * depth / texel : 0.0f;
  shadowParams[l] = glm::vec4(soft, 2.0f * 1.5f * texel / depth, 0.0f, 0.0f);
}

// Shadow update: the layers the cache says must be redrawn (every used layer without the cache),
// cleared and drawn in one instanced draw per caster mesh.
void Renderer::Impl::updateShadows(const RenderSettings& st, int mapSize) {
  info.shadowRedrawn = 0;
  ensureShadowMaps(cache.slots(), mapSize);
  if (mapSize != cachedMapSize || shadowsInvalid || !st.cacheShadows) {
    cache.invalidate();
    cachedMapSize = mapSize;
    shadowsInvalid = false;
  }
  // The angle that moves a map by half a texel: a rotation by a turns the casters' bounds
  // (radius R) by up to R a, half a texel of 2R / size at a = 1 / size.
  const double threshold = 1.0 / static_cast<double>(mapSize);
  cache.plan(frameIndex, threshold, st.shadowUpdateBudget, redraw);
  info.shadowStale = cache.staleSlots();
  info.shadowStaleFrames = cache.staleFrames();
  if (redraw.empty() || shadowCount == 0) return;
  ensureVisibility(cache.slots());
  for (int l : redraw) {
    const std::size_t u = static_cast<std::size_t>(l);
    shadowMats[u] = shadowMatrix(cache.drawn(l), mapSize, layerTexelWorld[u], layerDepthWorld[u]);
    layerParams(u);
    visValid[u] = 0;
  }
  upload(buffers[kShadowMats], capacity[kShadowMats], shadowMats.data(),
         shadowMats.size() * sizeof(glm::mat4));
  upload(buffers[kShadowParams], capacity[kShadowParams], shadowParams.data(),
         shadowParams.size() * sizeof(glm::vec4));
  upload(buffers[kRedraw], capacity[kRedraw], redraw.data(), redraw.size() * sizeof(int));
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kShadowMats, buffers[kShadowMats]);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kRedraw, buffers[kRedraw]);
  const float far = 1.0f;
  for (int l : redraw) {
    glClearTexSubImage(shadowTex, 0, 0, 0, l, mapSize, mapSize, 1, GL_DEPTH_COMPONENT, GL_FLOAT, &far);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, shadowFbo);
  glViewport(0, 0, mapSize, mapSize);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glEnable(GL_POLYGON_OFFSET_FILL);
  // Slope-scaled: the PCF taps reach 1.5 texels (diagonally 2.1) from the lookup point, so the
  // caster's depth is pushed back by 3 times its slope per texel (no acne on curved surfaces
  // lit at grazing angles, tests/render/reference_test.cpp); edges stay where they are.
  glPolygonOffset(3.0f, 2.0f);
  glUseProgram(shadowProgram);
  for (const GpuMesh& g : meshes) {
    if (!g.castsShadow) continue;
    glBindVertexArray(g.vao);
    glDrawElementsInstanced(GL_TRIANGLES, g.indexCount, GL_UNSIGNED_INT, nullptr,
                            static_cast<GLsizei>(redraw.size()));
  }
  glDisable(GL_POLYGON_OFFSET_FILL);
  info.shadowRedrawn = redraw.size();
}

// Geometry: the G-buffer (world position + material, normal) and the depth the backdrop tests
// against; drawn only when the framebuffer changed (the scene and its camera are fixed).
void Renderer::Impl::geometry(int w, int h) {
  info.geometryDrawn = false;
  if (geometryValid) return;
  glBindFramebuffer(GL_FRAMEBUFFER, gFbo);
  glViewport(0, 0, w, h);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  const float zero[4] = {0, 0, 0, 0};
  glClearNamedFramebufferfv(gFbo, GL_COLOR, 0, zero);
  glClearNamedFramebufferfv(gFbo, GL_COLOR, 1, zero);
  glClear(GL_DEPTH_BUFFER_BIT);
  glUseProgram(geometryProgram);
  const glm::mat4 vp = viewProjection(w, h);
  glUniformMatrix4fv(0, 1, GL_FALSE, glm::value_ptr(vp));
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    glUniform1f(1, static_cast<float>(i));
    glBindVertexArray(meshes[i].vao);
    glDrawElements(GL_TRIANGLES, meshes[i].indexCount, GL_UNSIGNED_INT, nullptr);
  }
  geometryValid = true;
  std::fill(visValid.begin(), visValid.end(), 0);  // every layer's visibility, anew
  info.geometryDrawn = true;
}

// Visibility: each pixel's V of the layers in use whose cached value is not current (their map
// was redrawn, their extent changed, or the geometry is new): one fullscreen pass per layer.
void Renderer::Impl::visibility(int w, int h) {
  info.visibilityUpdated = 0;
  visList.clear();
  for (std::size_t k = 0; k < shadowDirs.size() && k < slotOf.size(); ++k) {
    const std::size_t l = static_cast<std::size_t>(slotOf[k]);
    if (l < visValid.size() && !visValid[l]) visList.push_back(static_cast<int>(l));
  }
  if (visList.empty() || shadowCount == 0) return;
  std::sort(visList.begin(), visList.end());
  visList.erase(std::unique(visList.begin(), visList.end()), visList.end());
  if (visFbo == 0) glCreateFramebuffers(1, &visFbo);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kShadowMats, buffers[kShadowMats]);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kShadowParams, buffers[kShadowParams]);
  glUseProgram(visibilityProgram);
  glBindTextureUnit(0, shadowTex);
  glBindTextureUnit(2, shadowTex);
  glBindSampler(2, rawDepthSampler);
  glBindTextureUnit(3, gPosTex);
  glUniform1f(10, 1.0f / static_cast<float>(std::max(shadowSize, 1)));
  glDisable(GL_DEPTH_TEST);
  glBindVertexArray(emptyVao);
  glViewport(0, 0, w, h);
  int attached = -1;
  for (int l : visList) {
    if (l / 4 != attached) {
      attached = l / 4;
      glNamedFramebufferTextureLayer(visFbo, GL_COLOR_ATTACHMENT0, visTex, 0, attached);
      glBindFramebuffer(GL_FRAMEBUFFER, visFbo);
    }
    const int c = l % 4;
    glColorMask(c == 0, c == 1, c == 2, c == 3);
    glUniform1i(0, l);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glBindSampler(2, 0);
  for (int l : visList) visValid[static_cast<std::size_t>(l)] = 1;
  info.visibilityUpdated = visList.size();
}

// Shading (deferred) into the linear HDR target: alpha 1 where geometry, 0 background; the
// depth stays the geometry pass's, for the backdrop.
void Renderer::Impl::shade(const RenderSettings& st, int w, int h) {
  for (int b = 0; b < kBufCount; ++b) {
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, static_cast<GLuint>(b), buffers[b]);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, hdrFbo);
  glViewport(0, 0, w, h);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  const float clear[4] = {0, 0, 0, 0};
  glClearNamedFramebufferfv(hdrFbo, GL_COLOR, 0, clear);
  if (st.lightsView) return;
  glUseProgram(lightingProgram);
  glBindTextureUnit(3, gPosTex);
  glBindTextureUnit(4, gNormalTex);
  glBindTextureUnit(5, visTex);
  const std::size_t n = lights.size();
  glUniform3fv(4, 1, glm::value_ptr(camera.eye));
  glUniform1i(5, static_cast<GLint>(n));
  glUniform1i(6, glossy.useSet ? static_cast<GLint>(glossy.set.size()) : -1);  // -1: fused
  glUniform1i(7, st.regionCulling ? 1 : 0);
  glUniform1i(8, regions ? regions->cubeSize() : 1);
  glBindVertexArray(emptyVao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

// Tone map: the log-average luminance over covered pixels (work-group sums, summed here in
// double), then Reinhard (or none) into the display target.
void Renderer::Impl::toneMap(const RenderSettings& st, int w, int h) {
  glUseProgram(logProgram);
  glBindTextureUnit(1, hdrTex);
  glUniform1f(0, static_cast<float>(kLogAverageDelta));
  const GLuint gx = static_cast<GLuint>((w + 15) / 16), gy = static_cast<GLuint>((h + 15) / 16);
  upload(buffers[kPartial], capacity[kPartial], nullptr, static_cast<std::size_t>(gx) * gy * sizeof(glm::vec2));
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 6, buffers[kPartial]);
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  glDispatchCompute(gx, gy, 1);
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  partial.resize(static_cast<std::size_t>(gx) * gy);
  glGetNamedBufferSubData(buffers[kPartial], 0, static_cast<GLsizeiptr>(partial.size() * sizeof(glm::vec2)),
                          partial.data());
  double sumLog = 0, count = 0;
  for (const glm::vec2& p : partial) {
    sumLog += p.x;
    count += p.y;
  }
  logAverage = count > 0 ? sumLog / count : std::log(kLogAverageDelta);

  glDisable(GL_DEPTH_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, displayFbo);
  glViewport(0, 0, w, h);
  glUseProgram(displayProgram);
  glBindVertexArray(emptyVao);
  const bool reinhard = st.toneMap == ToneMap::Reinhard;
  const double scale = reinhard ? reinhardScale(st.adaptedLogAverage, st.exposureEv)
                                : (st.exposureEv ? std::exp2(*st.exposureEv) : 1.0);
  glUniform1i(0, reinhard ? 1 : 0);
  glUniform1f(1, static_cast<float>(scale));
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

// Output: the light dots (inset or the whole view), then the window.
void Renderer::Impl::output(const RenderSettings& st, int w, int h) {
  const std::size_t n = lights.size();
  if (st.lightsView || st.lightsInset) {
    int size = 0, x0 = 0, y0 = 0;
    if (st.lightsView) {
      const float black[4] = {0, 0, 0, 1};
      glClearNamedFramebufferfv(displayFbo, GL_COLOR, 0, black);
      size = std::min(w, h);
      x0 = (w - size) / 2;
      y0 = (h - size) / 2;
    } else {
      size = std::max(16, std::min(w, h) / 3);
      x0 = w - size - 8;
      y0 = 8;
    }
    glViewport(x0, y0, size, size);
    glUseProgram(backdropProgram);
    glUniform4f(0, static_cast<float>(x0), static_cast<float>(y0), static_cast<float>(size),
                static_cast<float>(size));
    glDrawArrays(GL_TRIANGLES, 0, 3);
    float maxY = 0;
    for (const glm::vec3& c : lights.rgb) maxY = std::max(maxY, 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z);
    if (n > 0 && maxY > 0) {
      glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kLights, buffers[kLights]);
      glEnable(GL_PROGRAM_POINT_SIZE);
      glUseProgram(dotsProgram);
      glUniform1f(0, maxY);
      glUniform1f(1, std::max(3.0f, static_cast<float>(size) / 14.0f));
      glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(n));
      glDisable(GL_PROGRAM_POINT_SIZE);
    }
  }
  if (!context->headless() && st.present) {
    glBlitNamedFramebuffer(displayFbo, 0, 0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glBindVertexArray(0);
}

FrameTiming Renderer::render(const RenderSettings& settings) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  Impl& m = *impl_;
  FrameTiming timing;
  const int w = std::max(1, m.context->width());
  const int h = std::max(1, m.context->height());
  m.ensureTargets(w, h);

  // The GPU times of an earlier frame, when its timestamps are all there (never waits).
  const int fi = m.stampFrame;
  if (m.stampsPending[fi]) {
    GLint available = 0;
    glGetQueryObjectiv(m.stamps[fi][kPassCount], GL_QUERY_RESULT_AVAILABLE, &available);
    if (available) {
      GLuint64 t[kPassCount + 1] = {};
      for (std::size_t k = 0; k <= kPassCount; ++k) glGetQueryObjectui64v(m.stamps[fi][k], GL_QUERY_RESULT, &t[k]);
      for (std::size_t k = 0; k < kPassCount; ++k) {
        m.lastPassGpuMs[k] = t[k + 1] >= t[k] ? static_cast<double>(t[k + 1] - t[k]) * 1e-6 : 0.0;
      }
      m.lastGpuMs = t[kPassCount] >= t[0] ? static_cast<double>(t[kPassCount] - t[0]) * 1e-6 : -1.0;
      m.stampsPending[fi] = false;
    }
  }
  const bool stamping = !m.stampsPending[fi];
  auto mark = start;
  const auto boundary = [&](std::size_t k) {
    if (stamping) glQueryCounter(m.stamps[fi][k], GL_TIMESTAMP);
    if (k > 0) {
      const auto now = Clock::now();
      m.info.passCpuMs[k - 1] = std::chrono::duration<double, std::milli>(now - mark).count();
      mark = now;
    }
  };
  const int mapSize = std::clamp(settings.shadowMapSize, 16, 8192);
  m.ensureVisibility(m.cache.slots());
  boundary(0);
  m.prepare(settings);
  boundary(1);
  m.geometry(w, h);
  boundary(2);
  m.updateShadows(settings, mapSize);
  boundary(3);
  m.visibility(w, h);
  boundary(4);
  m.shade(settings, w, h);
  boundary(5);
  // Backdrop: the environment behind the scene, at the far plane of the geometry's depth.
  if (settings.backdrop && !settings.lightsView) {
    glBindFramebuffer(GL_FRAMEBUFFER, m.hdrFbo);
    glViewport(0, 0, w, h);
    m.environment->draw(m.viewProjection(w, h));  // where no geometry is, alpha 0
  }
  boundary(6);
  m.toneMap(settings, w, h);
  boundary(7);
  m.output(settings, w, h);
  boundary(8);
  if (stamping) m.stampsPending[fi] = true;
  m.stampFrame = (fi + 1) % Impl::kTimerFrames;
  ++m.frameIndex;

  m.info.lights = m.lights.size();
  m.info.shadowMaps = m.shadowCount;
  m.info.glossyLights = m.glossy.useSet ? m.glossy.set.size() : m.lights.size();
  m.info.glossyError = m.glossy.error;
  m.info.meanRegionLights = m.meanRegion;
  for (std::size_t k = 0; k < kPassCount; ++k) m.info.passGpuMs[k] = m.lastPassGpuMs[k];
  timing.gpuMs = m.lastGpuMs;
  timing.cpuMs = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return timing;
}

void Renderer::readLinear(std::vector<float>& rgb) const {
  const Impl& m = *impl_;
  const auto w = static_cast<std::size_t>(m.fbWidth), h = static_cast<std::size_t>(m.fbHeight);
  std::vector<float> rgba(w * h * 4);
  glGetTextureImage(m.hdrTex, 0, GL_RGBA, GL_FLOAT, static_cast<GLsizei>(rgba.size() * sizeof(float)),
                    rgba.data());
  rgb.resize(w * h * 3);
  for (std::size_t y = 0; y < h; ++y) {
    const float* src = rgba.data() + (h - 1 - y) * w * 4;  // GL rows are bottom-up
    float* dst = rgb.data() + y * w * 3;
    for (std::size_t x = 0; x < w; ++x) {
      dst[3 * x] = src[4 * x];
      dst[3 * x + 1] = src[4 * x + 1];
      dst[3 * x + 2] = src[4 * x + 2];
    }
  }
}

void Renderer::readDisplay(std::vector<std::uint8_t>& rgba) const {
  const Impl& m = *impl_;
  const auto w = static_cast<std::size_t>(m.fbWidth), h = static_cast<std::size_t>(m.fbHeight);
  std::vector<std::uint8_t> raw(w * h * 4);
  glGetTextureImage(m.displayTex, 0, GL_RGBA, GL_UNSIGNED_BYTE, static_cast<GLsizei>(raw.size()),
                    raw.data());
  rgba.resize(w * h * 4);
  for (std::size_t y = 0; y < h; ++y) {
    std::copy_n(raw.data() + (h - 1 - y) * w * 4, w * 4, rgba.data() + y * w * 4);
  }
}

}  // namespace ls::render
