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
  };
  std::vector<GpuMesh> meshes;
  Camera camera;
  Bounds bounds;

  GLuint shadowProgram = 0, lightingProgram = 0, displayProgram = 0, logProgram = 0;
  GLuint backdropProgram = 0, dotsProgram = 0, emptyVao = 0;
  enum Buf { kLights, kShadowMats, kRegionTable, kRegionOffsets, kRegionIndices, kGlossy,
             kPartial, kBufCount };
  GLuint buffers[kBufCount] = {};
  std::size_t capacity[kBufCount] = {};

  GLuint shadowTex = 0, shadowFbo = 0;
  int shadowSize = 0;
  std::size_t shadowLayers = 0;  // allocated layers
  GLint maxLayers = 256;

  GLuint hdrTex = 0, hdrDepth = 0, hdrFbo = 0, displayTex = 0, displayFbo = 0;
  int fbWidth = 0, fbHeight = 0;

  GLuint timers[2] = {};
  bool timerPending[2] = {};
  int timerIndex = 0;
  double lastGpuMs = -1;

  LightSet lights;
  std::vector<float> extents;  // per light, angular radius (rad), 0: a point light
  std::size_t dropped = 0;
  std::vector<GpuLight> gpuLights, gpuGlossy;
  std::vector<int> layerOf;
  std::vector<std::uint32_t> order;  // GPU position -> input light
  LightSet ordered;                  // the lights in GPU order
  std::vector<glm::mat4> shadowMats;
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
                     dotsProgram}) {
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
    glDeleteQueries(2, timers);
  }

  void ensureShadowMaps(std::size_t layers, int size) {
    layers = std::max<std::size_t>(layers, 1);
    if (shadowTex != 0 && layers <= shadowLayers && size == shadowSize) return;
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
  }

  // world -> light clip: orthographic along -d fitted to the 8 corners of the scene bounds.
  glm::mat4 shadowMatrix(const glm::vec3& d) const {
    const glm::vec3 c = bounds.centre();
    const float r = std::max(bounds.radius(), 1e-3f);
    const glm::vec3 up = std::abs(d.z) < 0.99f ? glm::vec3(0, 0, 1) : glm::vec3(1, 0, 0);
    const glm::mat4 view = glm::lookAt(c + d * (2.0f * r), c, up);
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (int k = 0; k < 8; ++k) {
      const glm::vec3 p((k & 1) ? bounds.max.x : bounds.min.x,
                        (k & 2) ? bounds.max.y : bounds.min.y,
                        (k & 4) ? bounds.max.z : bounds.min.z);
      const glm::vec3 q = glm::vec3(view * glm::vec4(p, 1.0f));
      lo = glm::min(lo, q);
      hi = glm::max(hi, q);
    }
    const float m = 0.01f * r;
    const glm::mat4 proj = glm::ortho(lo.x - m, hi.x + m, lo.y - m, hi.y + m, -hi.z - m, -lo.z + m);
    return proj * view;
  }

  // Largest world size of a shadow texel over the S matrices (for the depth offset).
  float shadowTexelWorld(int size) const {
    const float r = std::max(bounds.radius(), 1e-3f);
    return 2.0f * r / static_cast<float>(size);
  }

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
  auto lighting = link({{GL_VERTEX_SHADER, shaders::kLightingVertex},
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
  glCreateQueries(GL_TIME_ELAPSED, 2, m.timers);

  for (const Mesh& mesh : scene.meshes()) {
    if (mesh.indices.empty() || mesh.positions.size() != mesh.normals.size()) continue;
    Impl::GpuMesh g;
    g.material = mesh.material;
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
  m.ensureShadowMaps(1, 512);
  m.ensureTargets(context.width(), context.height());
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

void Renderer::setLights(const LightSet& lights, std::span<const float> extents) {
  Impl& m = *impl_;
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
  ++m.lightsVersion;
}

std::size_t Renderer::droppedLights() const { return impl_->dropped; }
void Renderer::setBackdrop(const EnvImage& image) { impl_->environment->setImage(image); }
const FrameInfo& Renderer::lastFrame() const { return impl_->info; }
double Renderer::logAverageLuminance() const { return impl_->logAverage; }
int Renderer::width() const { return impl_->fbWidth; }
int Renderer::height() const { return impl_->fbHeight; }
void Renderer::finish() const { glFinish(); }

FrameTiming Renderer::render(const RenderSettings& settings) {
  const auto start = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  FrameTiming timing;
  const int w = std::max(1, m.context->width());
  const int h = std::max(1, m.context->height());
  m.ensureTargets(w, h);

  // GPU time of an earlier frame, when its query is done (never waits).
  const int qi = m.timerIndex;
  if (m.timerPending[qi]) {
    GLint available = 0;
    glGetQueryObjectiv(m.timers[qi], GL_QUERY_RESULT_AVAILABLE, &available);
    if (available) {
      GLuint64 ns = 0;
      glGetQueryObjectui64v(m.timers[qi], GL_QUERY_RESULT, &ns);
      m.lastGpuMs = static_cast<double>(ns) * 1e-6;
      m.timerPending[qi] = false;
    }
  }
  const bool timerFree = !m.timerPending[qi];
  if (timerFree) glBeginQuery(GL_TIME_ELAPSED, m.timers[qi]);

  const LightSet& L = m.lights;
  const std::size_t n = L.size();
  std::size_t s = std::min({settings.shadowMaps, n, static_cast<std::size_t>(m.maxLayers)});
  const int mapSize = std::clamp(settings.shadowMapSize, 16, 8192);

  // Shadow directions and each light's layer.
  m.layerOf.assign(n, -1);
  m.shadowMats.clear();
  if (s > 0 && s < n && settings.clusterUnshadowed) {
    ClusterOptions co;
    co.budget = s;
    ClusterResult cr = clusterLights(L, co);
    // The radius eps(Q) is sized for lights over the whole sphere; a stream's hemisphere gives
    // about half of Q clusters (216 lights, Q = 72: 31). One retry with Q scaled by the
    // shortfall uses more of the S maps, kept only when it stays within S.
    if (cr.size() < s) {
      co.budget = s * s / std::max<std::size_t>(cr.size(), 1);
      ClusterResult wider = clusterLights(L, co);
      if (wider.size() <= s && wider.size() > cr.size()) cr = std::move(wider);
    }
    s = cr.size();
    for (std::size_t c = 0; c < cr.size(); ++c) {
      m.shadowMats.push_back(m.shadowMatrix(cr.lights.direction[c]));
      for (std::uint32_t i : cr.membersOf(c)) m.layerOf[i] = static_cast<int>(c);
    }
  } else {
    for (std::size_t i = 0; i < s; ++i) {
      m.shadowMats.push_back(m.shadowMatrix(L.direction[i]));
      m.layerOf[i] = static_cast<int>(i);
    }
  }
  // The GPU list in runs of one layer, layers ascending, unshadowed last (stable: in a run the
  // lights keep their stream order), so the lighting pass looks each map up once per fragment.
  m.order.resize(n);
  for (std::size_t i = 0; i < n; ++i) m.order[i] = static_cast<std::uint32_t>(i);
  const auto layerKey = [&m](std::uint32_t i) {
    return m.layerOf[i] < 0 ? std::numeric_limits<int>::max() : m.layerOf[i];
  };
  std::stable_sort(m.order.begin(), m.order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return layerKey(a) < layerKey(b);
  });
  m.ordered.clear();
  m.ordered.reserve(n);
  m.gpuLights.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = m.order[k];
    m.ordered.push(L.direction[i], L.rgb[i]);
    m.gpuLights[k] = {glm::vec4(L.direction[i], static_cast<float>(m.layerOf[i])),
                      glm::vec4(L.rgb[i], 0.0f)};
  }
  upload(m.buffers[Impl::kLights], m.capacity[Impl::kLights], m.gpuLights.data(),
         m.gpuLights.size() * sizeof(GpuLight));
  upload(m.buffers[Impl::kShadowMats], m.capacity[Impl::kShadowMats], m.shadowMats.data(),
         m.shadowMats.size() * sizeof(glm::mat4));

  // Glossy set H (paper 4.2), chosen once per light list and settings (chooseGlossy); each H
  // light takes the shadow layer of the light it was kept from.
  m.chooseGlossy(settings);
  const std::size_t nH = m.glossy.useSet ? m.glossy.set.size() : n;
  m.gpuGlossy.clear();
  if (m.glossy.useSet) {
    m.gpuGlossy.resize(nH);
    for (std::size_t i = 0; i < nH; ++i) {
      m.gpuGlossy[i] = {glm::vec4(m.glossy.set.direction[i],
                                  static_cast<float>(m.layerOf[m.glossy.source[i]])),
                        glm::vec4(m.glossy.set.rgb[i], 0.0f)};
    }
    std::stable_sort(m.gpuGlossy.begin(), m.gpuGlossy.end(), [](const GpuLight& a, const GpuLight& b) {
      const auto key = [](float layer) { return layer < 0.0f ? std::numeric_limits<float>::max() : layer; };
      return key(a.direction.w) < key(b.direction.w);
    });
  }
  upload(m.buffers[Impl::kGlossy], m.capacity[Impl::kGlossy], m.gpuGlossy.data(),
         m.gpuGlossy.size() * sizeof(GpuLight));

  // Region light lists (paper 4.1).
  std::size_t meanRegion = 0;
  if (settings.regionCulling) {
    if (!m.regions || m.regionsK != settings.regionCount) m.buildRegionTable(settings.regionCount);
    buildRegionLights(*m.regions, m.ordered, m.regionLights);  // indices into the GPU order
    const std::size_t used = m.regionLights.offsets.back();
    upload(m.buffers[Impl::kRegionOffsets], m.capacity[Impl::kRegionOffsets],
           m.regionLights.offsets.data(), m.regionLights.offsets.size() * sizeof(std::uint32_t));
    upload(m.buffers[Impl::kRegionIndices], m.capacity[Impl::kRegionIndices],
           m.regionLights.indices.data(), used * sizeof(std::uint32_t));
    meanRegion = m.regionLights.regions() > 0 ? used / m.regionLights.regions() : 0;
  }
  for (int b = 0; b < Impl::kBufCount; ++b) {
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, static_cast<GLuint>(b), m.buffers[b]);
  }

  // (1) Shadow maps: every layer in one instanced draw per mesh.
  m.ensureShadowMaps(s, mapSize);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  if (s > 0) {
    glBindFramebuffer(GL_FRAMEBUFFER, m.shadowFbo);
    glViewport(0, 0, mapSize, mapSize);
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_POLYGON_OFFSET_FILL);
    // Slope-scaled: the PCF taps reach 1.5 texels (diagonally 2.1) from the lookup point, so the
    // caster's depth is pushed back by 3 times its slope per texel (no acne on curved surfaces
    // lit at grazing angles, tests/render/reference_test.cpp); edges stay where they are.
    glPolygonOffset(3.0f, 2.0f);
    glUseProgram(m.shadowProgram);
    for (const Impl::GpuMesh& g : m.meshes) {
      glBindVertexArray(g.vao);
      glDrawElementsInstanced(GL_TRIANGLES, g.indexCount, GL_UNSIGNED_INT, nullptr,
                              static_cast<GLsizei>(s));
    }
    glDisable(GL_POLYGON_OFFSET_FILL);
  }

  // (2) Lighting into the linear HDR target (alpha 1 where geometry, 0 background).
  glBindFramebuffer(GL_FRAMEBUFFER, m.hdrFbo);
  glViewport(0, 0, w, h);
  const float clear[4] = {0, 0, 0, 0};
  glClearNamedFramebufferfv(m.hdrFbo, GL_COLOR, 0, clear);
  glClear(GL_DEPTH_BUFFER_BIT);
  if (!settings.lightsView) {
    glUseProgram(m.lightingProgram);
    glBindTextureUnit(0, m.shadowTex);
    const Camera& cam = m.camera;
    const glm::mat4 vp =
        glm::perspective(glm::radians(cam.fovYDegrees), static_cast<float>(w) / static_cast<float>(h),
                         cam.nearPlane, cam.farPlane) *
        glm::lookAt(cam.eye, cam.target, cam.up);
    glUniformMatrix4fv(0, 1, GL_FALSE, glm::value_ptr(vp));
    glUniform3fv(4, 1, glm::value_ptr(cam.eye));
    glUniform1i(5, static_cast<GLint>(n));
    glUniform1i(6, m.glossy.useSet ? static_cast<GLint>(nH) : -1);  // -1: fused, every light
    glUniform1i(7, settings.regionCulling ? 1 : 0);
    glUniform1i(8, m.regions ? m.regions->cubeSize() : 1);
    glUniform1f(9, 1.5f * m.shadowTexelWorld(mapSize));
    glUniform1f(10, 1.0f / static_cast<float>(mapSize));
    for (const Impl::GpuMesh& g : m.meshes) {
      const float r = std::clamp(g.material.roughness, 0.02f, 1.0f);
      glUniform3fv(1, 1, glm::value_ptr(g.material.albedo));
      glUniform1f(2, g.material.specular);
      glUniform1f(3, 2.0f / (r * r) - 2.0f);
      glBindVertexArray(g.vao);
      glDrawElements(GL_TRIANGLES, g.indexCount, GL_UNSIGNED_INT, nullptr);
    }
    if (settings.backdrop) m.environment->draw(vp);  // where no geometry is, alpha 0
  }

  // (3) Log-average luminance over covered pixels: work-group sums, summed here in double.
  glUseProgram(m.logProgram);
  glBindTextureUnit(1, m.hdrTex);
  glUniform1f(0, static_cast<float>(kLogAverageDelta));
  const GLuint gx = static_cast<GLuint>((w + 15) / 16), gy = static_cast<GLuint>((h + 15) / 16);
  upload(m.buffers[Impl::kPartial], m.capacity[Impl::kPartial], nullptr,
         static_cast<std::size_t>(gx) * gy * sizeof(glm::vec2));
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 6, m.buffers[Impl::kPartial]);
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  glDispatchCompute(gx, gy, 1);
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  m.partial.resize(static_cast<std::size_t>(gx) * gy);
  glGetNamedBufferSubData(m.buffers[Impl::kPartial], 0,
                          static_cast<GLsizeiptr>(m.partial.size() * sizeof(glm::vec2)),
                          m.partial.data());
  double sumLog = 0, count = 0;
  for (const glm::vec2& p : m.partial) {
    sumLog += p.x;
    count += p.y;
  }
  m.logAverage = count > 0 ? sumLog / count : std::log(kLogAverageDelta);

  // (4) Tone mapping into the display target, then the backdrop.
  glDisable(GL_DEPTH_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, m.displayFbo);
  glViewport(0, 0, w, h);
  glUseProgram(m.displayProgram);
  glBindVertexArray(m.emptyVao);
  const bool reinhard = settings.toneMap == ToneMap::Reinhard;
  const double scale = reinhard ? reinhardScale(settings.adaptedLogAverage, settings.exposureEv)
                                : (settings.exposureEv ? std::exp2(*settings.exposureEv) : 1.0);
  glUniform1i(0, reinhard ? 1 : 0);
  glUniform1f(1, static_cast<float>(scale));
  glDrawArrays(GL_TRIANGLES, 0, 3);

  if (settings.lightsView || settings.lightsInset) {
    int size = 0, x0 = 0, y0 = 0;
    if (settings.lightsView) {
      const float black[4] = {0, 0, 0, 1};
      glClearNamedFramebufferfv(m.displayFbo, GL_COLOR, 0, black);
      size = std::min(w, h);
      x0 = (w - size) / 2;
      y0 = (h - size) / 2;
    } else {
      size = std::max(16, std::min(w, h) / 3);
      x0 = w - size - 8;
      y0 = 8;
    }
    glViewport(x0, y0, size, size);
    glUseProgram(m.backdropProgram);
    glUniform4f(0, static_cast<float>(x0), static_cast<float>(y0), static_cast<float>(size),
                static_cast<float>(size));
    glDrawArrays(GL_TRIANGLES, 0, 3);
    float maxY = 0;
    for (const glm::vec3& c : L.rgb) maxY = std::max(maxY, 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z);
    if (n > 0 && maxY > 0) {
      glEnable(GL_PROGRAM_POINT_SIZE);
      glUseProgram(m.dotsProgram);
      glUniform1f(0, maxY);
      glUniform1f(1, std::max(3.0f, static_cast<float>(size) / 14.0f));
      glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(n));
      glDisable(GL_PROGRAM_POINT_SIZE);
    }
  }
  if (!m.context->headless() && settings.present) {
    glBlitNamedFramebuffer(m.displayFbo, 0, 0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT,
                           GL_NEAREST);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glBindVertexArray(0);
  if (timerFree) {
    glEndQuery(GL_TIME_ELAPSED);
    m.timerPending[qi] = true;
  }
  m.timerIndex = 1 - qi;

  m.info.lights = n;
  m.info.shadowMaps = s;
  m.info.glossyLights = nH;
  m.info.glossyError = m.glossy.error;
  m.info.meanRegionLights = meanRegion;
  timing.gpuMs = m.lastGpuMs;
  timing.cpuMs =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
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
