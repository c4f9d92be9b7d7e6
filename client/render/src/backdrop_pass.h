#pragma once
// BackdropPass: the environment image drawn behind the scene (private to ls_render).
//
// Into the linear HDR target after the lighting pass, only where no geometry was drawn (a
// fullscreen triangle at the far plane, depth test LEQUAL against the cleared depth, depth
// writes off), alpha 0 (so the log-average over covered pixels, alpha > 0, is unchanged). Each
// pixel's view ray comes from the inverse view-projection of the scene camera, so the sky stands
// where its light comes from and the tone map after it treats the sky and the objects alike.
//
// Lookup: direction d (world, +z the zenith) -> theta = acos(d.z), phi = atan2(d.y, d.x) in
// [0, 2 pi); texture coordinates (phi / 2 pi, theta / (pi / 2)), bilinear, repeating in azimuth,
// clamped at the zenith and the horizon. Below the horizon (d.z < 0) the image has nothing: the
// pass draws a dim ground, the horizon row at the same azimuth times the factor (a grey
// ground lit by the horizon; not a measurement; kBackdropGroundFactor of renderer.h).
#include <memory>

#include <epoxy/gl.h>
#include <glm/mat4x4.hpp>

#include "ls/core/result.h"
#include "ls/render/renderer.h"

namespace ls::render {

class BackdropPass {
 public:
  /// Compiles its program (needs a current GL 4.5 context).
  static Result<std::unique_ptr<BackdropPass>> create();
  ~BackdropPass();
  BackdropPass(const BackdropPass&) = delete;
  BackdropPass& operator=(const BackdropPass&) = delete;

  /// Uploads the image (width x height x 3 linear floats, non-finite or negative values as 0);
  /// an empty or inconsistent one removes it.
  void setImage(const EnvImage& image);
  bool hasImage() const { return texture_ != 0; }
  /// Draws into the bound framebuffer (the HDR target with the scene's depth) at its viewport;
  /// `viewProjection` is the scene camera's. Leaves depth test on, depth func LESS, writes on.
  void draw(const glm::mat4& viewProjection) const;

 private:
  BackdropPass(GLuint program, GLuint vao) : program_(program), vao_(vao) {}
  GLuint program_ = 0;
  GLuint vao_ = 0;
  GLuint texture_ = 0;
};

}  // namespace ls::render
