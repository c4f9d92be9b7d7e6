#pragma once
// GLSL 4.50 sources of ls_render, embedded as raw strings (private to the library).
//
// Buffer bindings (std430): 0 lights {vec4 direction + shadow layer in w (-1: none), vec4 rgb},
// ordered by layer with the unshadowed last (the lighting pass looks a map up once per run),
// 1 shadow matrices (mat4 per layer, world -> light clip), 2 region table (uint per cube texel),
// 3 region offsets, 4 region light indices, 5 glossy lights (as 0), 6 log-average partial sums,
// 7 shadow-layer parameters (vec4 per layer: penumbra texels per unit of depth difference,
// depth offset in clip z, 0, 0), 8 the layers a shadow pass redraws (int per instance).

namespace ls::render::shaders {

inline constexpr const char* kShadowVertexLayer = R"(#version 450 core
#extension GL_ARB_shader_viewport_layer_array : require
layout(location = 0) in vec3 position;
layout(std430, binding = 1) readonly buffer ShadowMatrices { mat4 shadowMatrix[]; };
layout(std430, binding = 8) readonly buffer RedrawLayers { int redrawLayer[]; };
void main() {
  int layer = redrawLayer[gl_InstanceID];
  gl_Position = shadowMatrix[layer] * vec4(position, 1.0);
  gl_Layer = layer;
}
)";

inline constexpr const char* kShadowVertexForGeometry = R"(#version 450 core
layout(location = 0) in vec3 position;
layout(std430, binding = 1) readonly buffer ShadowMatrices { mat4 shadowMatrix[]; };
layout(std430, binding = 8) readonly buffer RedrawLayers { int redrawLayer[]; };
flat out int vLayer;
void main() {
  int layer = redrawLayer[gl_InstanceID];
  gl_Position = shadowMatrix[layer] * vec4(position, 1.0);
  vLayer = layer;
}
)";

inline constexpr const char* kShadowGeometry = R"(#version 450 core
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
flat in int vLayer[];
void main() {
  for (int i = 0; i < 3; ++i) {
    gl_Position = gl_in[i].gl_Position;
    gl_Layer = vLayer[0];
    EmitVertex();
  }
  EndPrimitive();
}
)";

inline constexpr const char* kShadowFragment = R"(#version 450 core
void main() {}
)";

inline constexpr const char* kLightingVertex = R"(#version 450 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 0) uniform mat4 viewProjection;
out vec3 wPosition;
out vec3 wNormal;
void main() {
  wPosition = position;
  wNormal = normal;
  gl_Position = viewProjection * vec4(position, 1.0);
}
)";

// Geometry: world position (w = 1 + the mesh's material index; 0: no geometry) and normal per
// pixel, drawn when the framebuffer or the scene changes; the visibility and shading passes
// read it.
inline constexpr const char* kGeometryFragment = R"(#version 450 core
layout(location = 1) uniform float materialIndex;
in vec3 wPosition;
in vec3 wNormal;
layout(location = 0) out vec4 gPosition;
layout(location = 1) out vec4 gNormal;
void main() {
  gPosition = vec4(wPosition, 1.0 + materialIndex);
  gNormal = vec4(normalize(wNormal), 0.0);
}
)";

// Visibility: per pixel, V of shadow layer `layer` into its channel of the cached visibility
// (layer l in texel layer l / 4, channel l % 4; the colour mask keeps the other three). One
// fullscreen pass per layer whose map was redrawn (or every layer, after the geometry changed),
// so the shading pass reads one texel per 4 maps instead of filtering every map.
inline constexpr const char* kVisibilityFragment = R"(#version 450 core
layout(std430, binding = 1) readonly buffer ShadowMatrices { mat4 shadowMatrix[]; };
layout(std430, binding = 7) readonly buffer ShadowParams { vec4 shadowParam[]; };
layout(binding = 0) uniform sampler2DArrayShadow shadowMaps;
layout(binding = 2) uniform sampler2DArray shadowDepths;  // the same maps, raw depth
layout(binding = 3) uniform sampler2D gPositions;
layout(location = 0) uniform int layer;
layout(location = 10) uniform float texelSize;
layout(location = 0) out vec4 colour;

// Visibility at p in shadow map `layer` (< 0: unshadowed, 1). The lookup point is moved towards
// the light by the layer's depth offset (1.5 texels in world units, as clip z): a depth bias that
// leaves the point's place in the map, so shadow edges stay where they are (an offset along the
// normal moves them); the slope-scaled polygon offset of the shadow pass covers surfaces at
// grazing angles.
//  - A point light (shadowParam.x = 0), or a penumbra under 1.5 texels: 4 bilinear depth
//    comparisons (hardware PCF) at +-0.5 texel, a 3x3-texel tent.
//  - A light with an angular extent (PCSS, Fernando 2005, for a directional light): the
//    penumbra at the receiver is (d_receiver - d_blocker) * shadowParam.x texels. 16 raw-depth
//    taps over the widest penumbra a blocker could cast here (a blocker at the map's near
//    plane) give the mean blocker depth (none: lit); then 32 bilinear comparisons on a disc of
//    that width (Vogel's golden-angle disc), turned per pixel (interleaved gradient noise) so its
//    steps read as fine grain instead of bands. Widths are clamped to kMaxPenumbra texels.
const float kMaxPenumbra = 96.0;
// Taps of the blocker search and of the filter: the visibility pass runs only for maps just
// redrawn, so it can afford a smooth estimate.
const int kBlockerTaps = 16;
const int kFilterTaps = 32;
float visibility(float layerF, vec3 p, ivec2 pixel) {
  if (layerF < 0.0) return 1.0;
  int layer = int(layerF);
  mat4 m = shadowMatrix[layer];
  vec4 q = shadowParam[layer];
  vec4 s = m * vec4(p, 1.0);
  s.z -= q.y;
  vec3 uvz = s.xyz * 0.5 + 0.5;
  float search = min(q.x * uvz.z, kMaxPenumbra);
  if (search > 1.5) {
    float blocker = 0.0, blockers = 0.0;
    float a0 = 6.2831853 * fract(52.9829189 * fract(dot(vec2(pixel) + 0.5, vec2(0.06711056, 0.00583715))));
    for (int i = 0; i < kBlockerTaps; ++i) {
      float t = a0 + 2.3999632 * float(i);
      vec2 o = vec2(cos(t), sin(t)) * (sqrt((float(i) + 0.5) / float(kBlockerTaps)) * 0.5 * search);
      float d = texture(shadowDepths, vec3(uvz.xy + o * texelSize, layerF)).r;
      if (d < uvz.z) { blocker += d; blockers += 1.0; }
    }
    if (blockers == 0.0) return 1.0;
    float width = min(q.x * (uvz.z - blocker / blockers), kMaxPenumbra);
    if (width > 1.5) {
      float v = 0.0;
      for (int i = 0; i < kFilterTaps; ++i) {
        // Vogel's disc: radius sqrt((i + 0.5) / taps) of the penumbra's half width, golden angle.
        float t = a0 + 2.3999632 * float(i);
        vec2 o = vec2(cos(t), sin(t)) * (sqrt((float(i) + 0.5) / float(kFilterTaps)) * 0.5 * width);
        v += texture(shadowMaps, vec4(uvz.xy + o * texelSize, layerF, uvz.z));
      }
      return v / float(kFilterTaps);
    }
  }
  float v = 0.0;
  v += texture(shadowMaps, vec4(uvz.xy + vec2(-0.5, -0.5) * texelSize, layerF, uvz.z));
  v += texture(shadowMaps, vec4(uvz.xy + vec2(0.5, -0.5) * texelSize, layerF, uvz.z));
  v += texture(shadowMaps, vec4(uvz.xy + vec2(-0.5, 0.5) * texelSize, layerF, uvz.z));
  v += texture(shadowMaps, vec4(uvz.xy + vec2(0.5, 0.5) * texelSize, layerF, uvz.z));
  return 0.25 * v;
}

void main() {
  ivec2 pixel = ivec2(gl_FragCoord.xy);
  vec4 gp = texelFetch(gPositions, pixel, 0);
  colour = vec4(gp.w == 0.0 ? 1.0 : visibility(float(layer), gp.xyz, pixel));
}
)";

// Shading (deferred: one fragment per pixel): E = Sum rgb_i max(0, n.d_i) V_i; radiance =
// albedo / pi E + the glossy lobe over every light (in the same loop) or over the glossy set H.
// V_i is the cached visibility of light i's shadow layer (the visibility pass).
inline constexpr const char* kLightingFragment = R"(#version 450 core
struct Light { vec4 direction; vec4 rgb; };
struct MaterialData { vec4 albedoSpecular; vec4 exponent; };
layout(std430, binding = 0) readonly buffer Lights { Light lights[]; };
layout(std430, binding = 2) readonly buffer RegionTable { uint regionTable[]; };
layout(std430, binding = 3) readonly buffer RegionOffsets { uint regionOffsets[]; };
layout(std430, binding = 4) readonly buffer RegionIndices { uint regionIndices[]; };
layout(std430, binding = 5) readonly buffer GlossyLights { Light glossy[]; };
layout(std430, binding = 9) readonly buffer Materials { MaterialData materials[]; };
layout(binding = 3) uniform sampler2D gPositions;
layout(binding = 4) uniform sampler2D gNormals;
layout(binding = 5) uniform sampler2DArray visibilityCache;
layout(location = 4) uniform vec3 eye;
layout(location = 5) uniform int lightCount;
layout(location = 6) uniform int glossyCount;  // < 0: the lobe over every light (fused)
layout(location = 7) uniform int useRegions;
layout(location = 8) uniform int cubeSize;
layout(location = 0) out vec4 colour;

const float kPi = 3.14159265358979;
ivec2 pixel;
float exponent;
int visTexel = -1;
vec4 visValue;

// The texel of ls::AngularRegions::texelOf (face = 2 axis + sign, u, v the next two axes).
uint texelOf(vec3 n) {
  vec3 a = abs(n);
  int axis = 2;
  if (a.x >= a.y && a.x >= a.z) axis = 0; else if (a.y >= a.z) axis = 1;
  float m = a[axis];
  if (!(m > 0.0)) { n = vec3(0.0, 0.0, 1.0); axis = 2; m = 1.0; }
  int face = 2 * axis + (n[axis] < 0.0 ? 1 : 0);
  float u = n[(axis + 1) % 3] / m;
  float v = n[(axis + 2) % 3] / m;
  float half_ = 0.5 * float(cubeSize);
  int col = clamp(int((u + 1.0) * half_), 0, cubeSize - 1);
  int row = clamp(int((v + 1.0) * half_), 0, cubeSize - 1);
  return uint((face * cubeSize + row) * cubeSize + col);
}

// V of shadow layer `layerF` here (< 0: unshadowed, 1), one texel fetch per 4 layers (the
// runs come in ascending layer order, so consecutive runs mostly share the texel).
float cachedVisibility(float layerF) {
  if (layerF < 0.0) return 1.0;
  int layer = int(layerF);
  if (layer / 4 != visTexel) {
    visTexel = layer / 4;
    visValue = texelFetch(visibilityCache, ivec3(pixel, visTexel), 0);
  }
  return visValue[layer % 4];
}

uint lightIndex(uint k, bool indexed) { return indexed ? regionIndices[k] : k; }

// Sum rgb_i max(0, n.d_i) V_i over lights [first, end) (through the region list when indexed)
// into e and, when withGlossy, the glossy lobe's Sum rgb_i (n.h_i)^exponent max(0, n.d_i) V_i
// over the same lights into g (the lobe over every light: the lights a region list leaves out
// have n.d <= 0 for every normal of the region, so they add nothing to either sum). V_i is the
// cached visibility of the light's layer; the CPU orders the lights by layer, so a fragment
// fetches one texel per 4 layers.
void shade(vec3 n, vec3 v, uint first, uint end, bool indexed, bool withGlossy, out vec3 e,
           out vec3 g) {
  e = vec3(0.0);
  g = vec3(0.0);
  for (uint k = first; k < end; ++k) {
    Light l = lights[lightIndex(k, indexed)];
    float c = dot(n, l.direction.xyz);
    if (c > 0.0) {
      vec3 w = l.rgb.rgb * (c * cachedVisibility(l.direction.w));
      e += w;
      if (withGlossy) {
        vec3 h = normalize(l.direction.xyz + v);
        g += w * pow(max(dot(n, h), 0.0), exponent);
      }
    }
  }
}

// The glossy lobe's Sum rgb_i (n.h_i)^exponent max(0, n.d_i) V_i over the glossy set (ordered
// by layer the same way).
vec3 glossyLobe(vec3 n, vec3 v) {
  vec3 g = vec3(0.0);
  for (int k = 0; k < glossyCount; ++k) {
    Light l = glossy[k];
    float c = dot(n, l.direction.xyz);
    if (c > 0.0) {
      vec3 h = normalize(l.direction.xyz + v);
      g += l.rgb.rgb * (pow(max(dot(n, h), 0.0), exponent) * c * cachedVisibility(l.direction.w));
    }
  }
  return g;
}

void main() {
  pixel = ivec2(gl_FragCoord.xy);
  vec4 gp = texelFetch(gPositions, pixel, 0);
  if (gp.w == 0.0) { colour = vec4(0.0); return; }
  MaterialData mat = materials[int(gp.w) - 1];
  vec3 albedo = mat.albedoSpecular.rgb;
  float specular = mat.albedoSpecular.a;
  exponent = mat.exponent.x;
  vec3 wPosition = gp.xyz;
  vec3 n = normalize(texelFetch(gNormals, pixel, 0).xyz);
  vec3 v = normalize(eye - wPosition);
  // glossyCount < 0: the lobe over every light, in the diffuse loop (one light fetch and one
  // visibility read per run for both); >= 0: the lobe over the glossy set H alone.
  bool fused = glossyCount < 0 && specular > 0.0;
  vec3 e, g;
  if (useRegions != 0) {
    uint r = regionTable[texelOf(n)];
    shade(n, v, regionOffsets[r], regionOffsets[r + 1u], true, fused, e, g);
  } else {
    shade(n, v, 0u, uint(lightCount), false, fused, e, g);
  }
  vec3 radiance = albedo * (1.0 / kPi) * e;
  if (specular > 0.0) {
    float norm = specular * (exponent + 8.0) / (8.0 * kPi);
    radiance += norm * (fused ? g : glossyLobe(n, v));
  }
  colour = vec4(radiance, 1.0);
}
)";

inline constexpr const char* kFullscreenVertex = R"(#version 450 core
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

// Reinhard global: Y' = s Y, Yd = Y' / (1 + Y'), rgb scaled by Yd / Y; then sRGB encoding.
inline constexpr const char* kDisplayFragment = R"(#version 450 core
layout(binding = 1) uniform sampler2D hdr;
layout(location = 0) uniform int reinhard;
layout(location = 1) uniform float scale;
layout(location = 0) out vec4 colour;
float srgb(float c) {
  c = clamp(c, 0.0, 1.0);
  return c <= 0.0031308 ? 12.92 * c : 1.055 * pow(c, 1.0 / 2.4) - 0.055;
}
void main() {
  vec3 c = max(texelFetch(hdr, ivec2(gl_FragCoord.xy), 0).rgb, vec3(0.0));
  if (reinhard != 0) {
    float y = dot(c, vec3(0.2126, 0.7152, 0.0722));
    float ys = y * scale;
    c = y > 0.0 ? c * ((ys / (1.0 + ys)) / y) : vec3(0.0);
  } else {
    c *= scale;
  }
  colour = vec4(srgb(c.r), srgb(c.g), srgb(c.b), 1.0);
}
)";

// Sum of ln(delta + Y) and the count over covered pixels (alpha > 0), per 16x16 work group.
inline constexpr const char* kLogAverageCompute = R"(#version 450 core
layout(local_size_x = 16, local_size_y = 16) in;
layout(binding = 1) uniform sampler2D hdr;
layout(std430, binding = 6) writeonly buffer Partial { vec2 partial[]; };
layout(location = 0) uniform float delta;
shared float sumLog[256];
shared float count[256];
void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = textureSize(hdr, 0);
  float l = 0.0, c = 0.0;
  if (p.x < size.x && p.y < size.y) {
    vec4 t = texelFetch(hdr, p, 0);
    if (t.a > 0.0) {
      float y = max(dot(t.rgb, vec3(0.2126, 0.7152, 0.0722)), 0.0);
      l = log(delta + y);
      c = 1.0;
    }
  }
  uint i = gl_LocalInvocationIndex;
  sumLog[i] = l;
  count[i] = c;
  barrier();
  for (uint s = 128u; s > 0u; s >>= 1) {
    if (i < s) { sumLog[i] += sumLog[i + s]; count[i] += count[i + s]; }
    barrier();
  }
  if (i == 0u) partial[gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x] = vec2(sumLog[0], count[0]);
}
)";

// Backdrop disc: the upper hemisphere as an angular fisheye (radius = zenith angle / 90 deg),
// with rings at 30 and 60 degrees of elevation and the horizon.
inline constexpr const char* kBackdropFragment = R"(#version 450 core
layout(location = 0) uniform vec4 viewport;  // x, y, size, size
layout(location = 0) out vec4 colour;
void main() {
  vec2 p = (gl_FragCoord.xy - viewport.xy) / viewport.zw * 2.0 - 1.0;
  float r = length(p);
  if (r > 1.0) discard;
  float ring = min(min(abs(r - 1.0 / 3.0), abs(r - 2.0 / 3.0)), abs(r - 0.985));
  float line = ring < 0.008 ? 0.25 : 0.0;
  colour = vec4(vec3(0.06 + line), 1.0);
}
)";

// One point per light: x = +x world, y = +y world (seen from above), r = zenith angle / 90 deg;
// size grows with the square root of the light's luminance, colour is its chromaticity.
inline constexpr const char* kDotsVertex = R"(#version 450 core
struct Light { vec4 direction; vec4 rgb; };
layout(std430, binding = 0) readonly buffer Lights { Light lights[]; };
layout(location = 0) uniform float maxLuminance;
layout(location = 1) uniform float maxPointSize;
out vec3 dotColour;
void main() {
  Light l = lights[gl_VertexID];
  vec3 d = l.direction.xyz;
  float y = dot(l.rgb.rgb, vec3(0.2126, 0.7152, 0.0722));
  if (d.z < 0.0 || !(y > 0.0)) { gl_Position = vec4(2.0, 2.0, 2.0, 1.0); gl_PointSize = 1.0; dotColour = vec3(0.0); return; }
  float theta = acos(clamp(d.z, -1.0, 1.0));
  float h = length(d.xy);
  vec2 xy = h > 1e-6 ? d.xy / h * (theta / 1.57079633) : vec2(0.0);
  gl_Position = vec4(xy, 0.0, 1.0);
  gl_PointSize = clamp(maxPointSize * sqrt(y / maxLuminance), 2.0, maxPointSize);
  float m = max(max(l.rgb.r, l.rgb.g), l.rgb.b);
  dotColour = l.rgb.rgb / m;
}
)";

inline constexpr const char* kDotsFragment = R"(#version 450 core
in vec3 dotColour;
layout(location = 0) out vec4 colour;
void main() {
  vec2 q = gl_PointCoord * 2.0 - 1.0;
  if (dot(q, q) > 1.0) discard;
  colour = vec4(dotColour, 1.0);
}
)";

}  // namespace ls::render::shaders
