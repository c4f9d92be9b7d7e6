#pragma once
// GlContext: an OpenGL 4.5 core context, either in a GLFW 3.3 window (resizable, vsync
// optional, keys) or headless through EGL with no display at all: the EGL device platform
// (EGL_EXT_platform_device) when an NVIDIA device is enumerated, else Mesa's surfaceless platform
// (EGL_PLATFORM_SURFACELESS_MESA, llvmpipe here). libepoxy resolves GL and EGL. A KHR_debug
// callback counts GL errors (messages of type GL_DEBUG_TYPE_ERROR) and prints the first few.
//
// One context per object; the constructor makes it current on the calling thread and every
// later call must come from that thread.
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "ls/core/result.h"

namespace ls::render {

struct ContextOptions {
  bool headless = false;  ///< EGL device (NVIDIA) / EGL surfaceless (Mesa); no display needed
  int width = 640, height = 480;  ///< window size, or the headless framebuffer size, pixels
  bool vsync = false;             ///< window only: swap interval 1
  std::string title = "lightstream";
};

enum class Key { Escape, Plus, Minus, S, Other };

class GlContext {
 public:
  /// A window (DISPLAY or WAYLAND_DISPLAY must be set, else the error is
  /// "no display (DISPLAY unset); use --headless") or a headless context. Errors are one line.
  static Result<std::unique_ptr<GlContext>> create(const ContextOptions& options);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  bool headless() const { return headless_; }
  /// Framebuffer size, pixels: the window's (follows resizes) or the headless size.
  int width() const { return width_; }
  int height() const { return height_; }
  /// Headless: resize the (offscreen) framebuffer size the renderer uses. Window: ignored.
  void setHeadlessSize(int width, int height);
  /// Window: the user closed it or pressed Esc. Headless: false.
  bool shouldClose() const;
  /// Window: process events (keys, resizes). Headless: no-op.
  void pollEvents();
  /// The next key press since the last call, if any (Escape, Plus for '+'/'=' and keypad +,
  /// Minus for '-' and keypad -, S).
  std::optional<Key> takeKey();
  /// Window: present the default framebuffer. Headless: glFlush only.
  void swapBuffers();
  /// GL errors reported by the debug callback so far.
  std::uint64_t glErrors() const { return *errors_; }
  /// GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  std::string rendererName() const;
  /// "window", "egl-device" or "egl-surfaceless" (or "egl-default").
  const std::string& platform() const { return platform_; }
  /// Whether GL_ARB_shader_viewport_layer_array is present (gl_Layer from the vertex shader).
  bool hasVertexLayer() const { return vertexLayer_; }

  struct Native;  // GLFW window or EGL display + context (private)

 private:
  GlContext() = default;
  void installDebugCallback();

  std::unique_ptr<Native> native_;
  bool headless_ = false;
  bool vertexLayer_ = false;
  int width_ = 0, height_ = 0;
  std::string platform_;
  std::unique_ptr<std::uint64_t> errors_ = std::make_unique<std::uint64_t>(0);
  std::deque<Key> keys_;
  friend struct GlContextAccess;
};

}  // namespace ls::render
