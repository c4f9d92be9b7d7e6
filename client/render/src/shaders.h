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

// E = Sum rgb_i max(0, n.d_i) V_i; radiance = albedo / pi E + the glossy lobe over every light
// (in the same loop) or over the glossy set H.
inline constexpr const char* kLightingFragment = R"(#version 450 core
struct Light { vec4 direction; vec4 rgb; };
layout(std430, binding = 0) readonly buffer Lights { Light lights[]; };
layout(std430, binding = 1) readonly buffer ShadowMatrices { mat4 shadowMatrix[]; };
layout(std430, binding = 2) readonly buffer RegionTable { uint regionTable[]; };
layout(std430, binding = 3) readonly buffer RegionOffsets { uint regionOffsets[]; };
layout(std430, binding = 4) readonly buffer RegionIndices { uint regionIndices[]; };
layout(std430, binding = 5) readonly buffer GlossyLights { Light glossy[]; };
layout(std430, binding = 7) readonly buffer ShadowParams { vec4 shadowParam[]; };
layout(binding = 0) uniform sampler2DArrayShadow shadowMaps;
layout(binding = 2) uniform sampler2DArray shadowDepths;  // the same maps, raw depth
layout(location = 1) uniform vec3 albedo;
layout(location = 2) uniform float specular;
layout(location = 3) uniform float exponent;
layout(location = 4) uniform vec3 eye;
layout(location = 5) uniform int lightCount;
layout(location = 6) uniform int glossyCount;  // < 0: the lobe over every light (fused)
layout(location = 7) uniform int useRegions;
layout(location = 8) uniform int cubeSize;
layout(location = 10) uniform float texelSize;
in vec3 wPosition;
in vec3 wNormal;
layout(location = 0) out vec4 colour;

const float kPi = 3.14159265358979;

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

// Visibility at p in shadow map `layer` (< 0: unshadowed, 1). The lookup point is moved towards
// the light by the layer's depth offset (1.5 texels in world units, as clip z): a depth bias that
// leaves the point's place in the map, so shadow edges stay where they are (an offset along the
// normal moves them); the slope-scaled polygon offset of the shadow pass covers surfaces at
// grazing angles.
//  - A point light (shadowParam.x = 0), or a penumbra under 1.5 texels: 4 bilinear depth
//    comparisons (hardware PCF) at +-0.5 texel, a 3x3-texel tent.
//  - A light with an angular extent (PCSS, Fernando 2005, for a directional light): the
//    penumbra at the receiver is (d_receiver - d_blocker) * shadowParam.x texels. 4 raw-depth
//    taps over the widest penumbra a blocker could cast here (a blocker at the map's near
//    plane) give the mean blocker depth (none: lit); then 8 bilinear comparisons on a disc of
//    that width (Vogel's golden-angle disc), turned per pixel (interleaved gradient noise) so its
//    steps read as fine grain instead of bands. Widths are clamped to kMaxPenumbra texels.
const float kMaxPenumbra = 96.0;
float visibility(float layerF, vec3 p) {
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
    for (int i = 0; i < 4; ++i) {
      vec2 o = vec2((i & 1) == 0 ? -0.5 : 0.5, (i & 2) == 0 ? -0.5 : 0.5) * search;
      float d = texture(shadowDepths, vec3(uvz.xy + o * texelSize, layerF)).r;
      if (d < uvz.z) { blocker += d; blockers += 1.0; }
    }
    if (blockers == 0.0) return 1.0;
    float width = min(q.x * (uvz.z - blocker / blockers), kMaxPenumbra);
    if (width > 1.5) {
      float a = 6.2831853 * fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715))));
      float v = 0.0;
      for (int i = 0; i < 8; ++i) {
        // Vogel's disc: radius sqrt((i + 0.5) / 8) of the penumbra's half width, golden angle.
        float t = a + 2.3999632 * float(i);
        vec2 o = vec2(cos(t), sin(t)) * (sqrt((float(i) + 0.5) * 0.125) * 0.5 * width);
        v += texture(shadowMaps, vec4(uvz.xy + o * texelSize, layerF, uvz.z));
      }
      return 0.125 * v;
    }
  }
  float v = 0.0;
  v += texture(shadowMaps, vec4(uvz.xy + vec2(-0.5, -0.5) * texelSize, layerF, uvz.z));
  v += texture(shadowMaps, vec4(uvz.xy + vec2(0.5, -0.5) * texelSize, layerF, uvz.z));
  v += texture(shadowMaps, vec4(uvz.xy + vec2(-0.5, 0.5) * texelSize, layerF, uvz.z));
  v += texture(shadowMaps, vec4(uvz.xy + vec2(0.5, 0.5) * texelSize, layerF, uvz.z));
  return 0.25 * v;
}

uint lightIndex(uint k, bool indexed) { return indexed ? regionIndices[k] : k; }

// Sum rgb_i max(0, n.d_i) V_i over lights [first, end) (through the region list when indexed)
// into e and, when withGlossy, the glossy lobe's Sum rgb_i (n.h_i)^exponent max(0, n.d_i) V_i
// over the same lights into g (the lobe over every light: the lights a region list leaves out
// have n.d <= 0 for every normal of the region, so they add nothing to either sum).
// The CPU orders the lights by shadow layer, unshadowed last, so a list is runs of one layer:
// a run's cosine-weighted rgb is summed, then its map is looked up once, for both sums. SIMD
// execution (the lanes of llvmpipe and of a GPU) runs a branch's body for all lanes whenever one
// takes it, so a lookup per light costs N lookups per fragment, even for lights without a map;
// per run it costs S (+1).
void shade(vec3 n, vec3 v, uint first, uint end, bool indexed, bool withGlossy, out vec3 e,
           out vec3 g) {
  e = vec3(0.0);
  g = vec3(0.0);
  uint k = first;
  while (k < end) {
    float layer = lights[lightIndex(k, indexed)].direction.w;
    vec3 sum = vec3(0.0);
    vec3 gsum = vec3(0.0);
    for (; k < end; ++k) {
      Light l = lights[lightIndex(k, indexed)];
      if (l.direction.w != layer) break;
      float c = dot(n, l.direction.xyz);
      if (c > 0.0) {
        sum += l.rgb.rgb * c;
        if (withGlossy) {
          vec3 h = normalize(l.direction.xyz + v);
          gsum += l.rgb.rgb * (pow(max(dot(n, h), 0.0), exponent) * c);
        }
      }
    }
    float vis = visibility(layer, wPosition);
    e += sum * vis;
    g += gsum * vis;
  }
}

// The glossy lobe's Sum rgb_i (n.h_i)^exponent max(0, n.d_i) V_i over the glossy set, in runs of
// one layer as above (the CPU orders the set the same way).
vec3 glossyLobe(vec3 n, vec3 v) {
  vec3 g = vec3(0.0);
  int k = 0;
  while (k < glossyCount) {
    float layer = glossy[k].direction.w;
    vec3 sum = vec3(0.0);
    for (; k < glossyCount; ++k) {
      Light l = glossy[k];
      if (l.direction.w != layer) break;
      float c = dot(n, l.direction.xyz);
      if (c > 0.0) {
        vec3 h = normalize(l.direction.xyz + v);
        sum += l.rgb.rgb * (pow(max(dot(n, h), 0.0), exponent) * c);
      }
    }
    g += sum * visibility(layer, wPosition);
  }
  return g;
}

void main() {
  vec3 n = normalize(wNormal);
  vec3 v = normalize(eye - wPosition);
  // glossyCount < 0: the lobe over every light, in the diffuse loop (one light fetch and one
  // map lookup per run for both); >= 0: the lobe over the glossy set H alone.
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
