#include "backdrop_pass.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>

namespace ls::render {
namespace {

constexpr const char* kVertex = R"(#version 450 core
out vec2 ndc;
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)) * 2.0 - 1.0;
  ndc = p;
  gl_Position = vec4(p, 1.0, 1.0);  // at the far plane: drawn only where the depth is cleared
}
)";

constexpr const char* kFragment = R"(#version 450 core
layout(binding = 2) uniform sampler2D env;
layout(location = 0) uniform mat4 inverseViewProjection;
layout(location = 1) uniform float groundFactor;
in vec2 ndc;
layout(location = 0) out vec4 colour;
const float kPi = 3.14159265358979323846;
void main() {
  vec4 nearP = inverseViewProjection * vec4(ndc, -1.0, 1.0);
  vec4 farP = inverseViewProjection * vec4(ndc, 1.0, 1.0);
  vec3 d = normalize(farP.xyz / farP.w - nearP.xyz / nearP.w);
  float phi = atan(d.y, d.x);
  if (phi < 0.0) phi += 2.0 * kPi;
  float theta = acos(clamp(d.z, -1.0, 1.0));
  vec3 c;
  if (d.z >= 0.0) {
    c = texture(env, vec2(phi / (2.0 * kPi), theta / (0.5 * kPi))).rgb;
  } else {
    c = groundFactor * texture(env, vec2(phi / (2.0 * kPi), 1.0)).rgb;
  }
  colour = vec4(max(c, vec3(0.0)), 0.0);  // alpha 0: not a covered pixel
}
)";

Result<GLuint> compile(GLenum type, const char* source) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    std::string log(4096, '\0');
    GLsizei len = 0;
    glGetShaderInfoLog(s, static_cast<GLsizei>(log.size()), &len, log.data());
    log.resize(static_cast<std::size_t>(std::max(len, 0)));
    std::replace(log.begin(), log.end(), '\n', ' ');
    glDeleteShader(s);
    return Error{"backdrop shader does not compile: " + log};
  }
  return s;
}

}  // namespace

Result<std::unique_ptr<BackdropPass>> BackdropPass::create() {
  auto vs = compile(GL_VERTEX_SHADER, kVertex);
  if (!vs) return Error{vs.error()};
  auto fs = compile(GL_FRAGMENT_SHADER, kFragment);
  if (!fs) {
    glDeleteShader(vs.value());
    return Error{fs.error()};
  }
  const GLuint prog = glCreateProgram();
  glAttachShader(prog, vs.value());
  glAttachShader(prog, fs.value());
  glLinkProgram(prog);
  glDeleteShader(vs.value());
  glDeleteShader(fs.value());
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    glDeleteProgram(prog);
    return Error{"backdrop program does not link"};
  }
  GLuint vao = 0;
  glCreateVertexArrays(1, &vao);
  return std::unique_ptr<BackdropPass>(new BackdropPass(prog, vao));
}

BackdropPass::~BackdropPass() {
  if (texture_) glDeleteTextures(1, &texture_);
  if (vao_) glDeleteVertexArrays(1, &vao_);
  if (program_) glDeleteProgram(program_);
}

void BackdropPass::setImage(const EnvImage& image) {
  if (texture_) {
    glDeleteTextures(1, &texture_);
    texture_ = 0;
  }
  const std::size_t n = static_cast<std::size_t>(std::max(image.width, 0)) *
                        static_cast<std::size_t>(std::max(image.height, 0));
  if (n == 0 || image.rgb.size() != 3 * n) return;
  std::vector<float> rgb(image.rgb);
  for (float& v : rgb)
    if (!(v >= 0.0f && v <= 3.0e38f)) v = 0.0f;  // the sanitising rule (ls/core/sanitize.h)
  glCreateTextures(GL_TEXTURE_2D, 1, &texture_);
  glTextureStorage2D(texture_, 1, GL_RGB32F, image.width, image.height);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage2D(texture_, 0, 0, 0, image.width, image.height, GL_RGB, GL_FLOAT, rgb.data());
  glTextureParameteri(texture_, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(texture_, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(texture_, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTextureParameteri(texture_, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

void BackdropPass::draw(const glm::mat4& viewProjection) const {
  if (!texture_) return;
  const glm::mat4 inverse = glm::inverse(viewProjection);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glDepthMask(GL_FALSE);
  glUseProgram(program_);
  glBindTextureUnit(2, texture_);
  glUniformMatrix4fv(0, 1, GL_FALSE, glm::value_ptr(inverse));
  glUniform1f(1, kBackdropGroundFactor);
  glBindVertexArray(vao_);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDepthMask(GL_TRUE);
  glDepthFunc(GL_LESS);
}

}  // namespace ls::render
