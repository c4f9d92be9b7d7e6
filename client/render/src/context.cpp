// GlContext: GLFW window or headless EGL (device platform on NVIDIA, surfaceless on Mesa).
#include "ls/render/context.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <vector>

#include <epoxy/egl.h>
#include <epoxy/gl.h>
// GLFW after epoxy: epoxy provides the GL declarations.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

namespace ls::render {

struct GlContext::Native {
  GLFWwindow* window = nullptr;
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  bool ownsEglInit = false;
};

struct GlContextAccess {
  static GlContext* fromWindow(GLFWwindow* w) {
    return static_cast<GlContext*>(glfwGetWindowUserPointer(w));
  }
  static void pushKey(GlContext& c, Key k) { c.keys_.push_back(k); }
  static void setSize(GlContext& c, int w, int h) {
    c.width_ = w;
    c.height_ = h;
  }
};

namespace {

// GLFW is process-global: initialised with the first window, terminated with the last.
std::mutex glfwMutex;
int glfwUsers = 0;
std::string glfwLastError;

void onGlfwError(int /*code*/, const char* description) {
  glfwLastError = description ? description : "unknown GLFW error";
}

void onKey(GLFWwindow* window, int key, int /*scancode*/, int action, int /*mods*/) {
  if (action != GLFW_PRESS && action != GLFW_REPEAT) return;
  GlContext* c = GlContextAccess::fromWindow(window);
  if (c == nullptr) return;
  Key k = Key::Other;
  switch (key) {
    case GLFW_KEY_ESCAPE: k = Key::Escape; glfwSetWindowShouldClose(window, GLFW_TRUE); break;
    case GLFW_KEY_EQUAL:
    case GLFW_KEY_KP_ADD: k = Key::Plus; break;
    case GLFW_KEY_MINUS:
    case GLFW_KEY_KP_SUBTRACT: k = Key::Minus; break;
    case GLFW_KEY_S: k = Key::S; break;
    default: break;
  }
  GlContextAccess::pushKey(*c, k);
}

void onFramebufferSize(GLFWwindow* window, int w, int h) {
  if (GlContext* c = GlContextAccess::fromWindow(window)) GlContextAccess::setSize(*c, w, h);
}

void GLAPIENTRY onDebugMessage(GLenum /*source*/, GLenum type, GLuint /*id*/, GLenum severity,
                               GLsizei /*length*/, const GLchar* message, const void* user) {
  if (type != GL_DEBUG_TYPE_ERROR) return;
  auto* count = static_cast<std::uint64_t*>(const_cast<void*>(user));
  ++*count;
  if (*count <= 5) {
    std::fprintf(stderr, "ls_render: GL error (severity 0x%x): %s\n", severity,
                 message ? message : "");
  }
}

bool hasExtension(const char* list, const char* name) {
  if (list == nullptr) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

std::string eglErrorText(const char* what) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%s failed (EGL error 0x%x)", what, eglGetError());
  return buf;
}

}  // namespace

Result<std::unique_ptr<GlContext>> GlContext::create(const ContextOptions& options) {
  if (options.width <= 0 || options.height <= 0 || options.width > 16384 ||
      options.height > 16384) {
    return Error{"bad framebuffer size " + std::to_string(options.width) + "x" +
                 std::to_string(options.height) + " (1..16384 each)"};
  }
  std::unique_ptr<GlContext> c(new GlContext());
  c->native_ = std::make_unique<Native>();
  c->headless_ = options.headless;
  c->width_ = options.width;
  c->height_ = options.height;
  Native& n = *c->native_;

  if (!options.headless) {
    const char* display = std::getenv("DISPLAY");
    const char* wayland = std::getenv("WAYLAND_DISPLAY");
    if ((display == nullptr || *display == '\0') && (wayland == nullptr || *wayland == '\0')) {
      return Error{"no display (DISPLAY unset); use --headless"};
    }
    std::lock_guard<std::mutex> lock(glfwMutex);
    glfwSetErrorCallback(onGlfwError);
    if (glfwUsers == 0 && glfwInit() != GLFW_TRUE) {
      return Error{"cannot open a window: " + glfwLastError + "; use --headless"};
    }
    ++glfwUsers;
    glfwDefaultWindowHints();
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_OPENGL_DEBUG_CONTEXT, GLFW_TRUE);
    glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
    n.window = glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr,
                                nullptr);
    if (n.window == nullptr) {
      if (--glfwUsers == 0) glfwTerminate();
      return Error{"cannot create an OpenGL 4.5 core window: " + glfwLastError};
    }
    glfwSetWindowUserPointer(n.window, c.get());
    glfwSetKeyCallback(n.window, onKey);
    glfwSetFramebufferSizeCallback(n.window, onFramebufferSize);
    glfwMakeContextCurrent(n.window);
    glfwSwapInterval(options.vsync ? 1 : 0);
    glfwGetFramebufferSize(n.window, &c->width_, &c->height_);
    c->platform_ = "window";
  } else {
    // EGL device first when an NVIDIA device is enumerated, else Mesa surfaceless, else default.
    const char* clientExt = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (hasExtension(clientExt, "EGL_EXT_platform_device") &&
        hasExtension(clientExt, "EGL_EXT_device_enumeration")) {
      EGLDeviceEXT devices[16];
      EGLint count = 0;
      if (eglQueryDevicesEXT(16, devices, &count) == EGL_TRUE) {
        for (EGLint i = 0; i < count && n.display == EGL_NO_DISPLAY; ++i) {
          const char* devExt = eglQueryDeviceStringEXT(devices[i], EGL_EXTENSIONS);
          if (hasExtension(devExt, "EGL_NV_device_cuda")) {
            n.display = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
            c->platform_ = "egl-device";
          }
        }
      }
    }
    if (n.display == EGL_NO_DISPLAY && hasExtension(clientExt, "EGL_MESA_platform_surfaceless")) {
      n.display = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY,
                                           nullptr);
      c->platform_ = "egl-surfaceless";
    }
    if (n.display == EGL_NO_DISPLAY) {
      n.display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
      c->platform_ = "egl-default";
    }
    if (n.display == EGL_NO_DISPLAY) return Error{"headless: no EGL display"};
    EGLint major = 0, minor = 0;
    if (eglInitialize(n.display, &major, &minor) != EGL_TRUE) {
      return Error{"headless: " + eglErrorText("eglInitialize")};
    }
    n.ownsEglInit = true;
    if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
      eglTerminate(n.display);
      return Error{"headless: " + eglErrorText("eglBindAPI(EGL_OPENGL_API)")};
    }
    const char* dispExt = eglQueryString(n.display, EGL_EXTENSIONS);
    EGLConfig config = nullptr;
    if (!hasExtension(dispExt, "EGL_KHR_no_config_context")) {
      const EGLint configAttribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
      EGLint num = 0;
      if (eglChooseConfig(n.display, configAttribs, &config, 1, &num) != EGL_TRUE || num < 1) {
        eglTerminate(n.display);
        return Error{"headless: no EGL config for desktop OpenGL"};
      }
    }
    const EGLint ctxAttribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                                 EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                 EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                 EGL_CONTEXT_OPENGL_DEBUG, EGL_TRUE, EGL_NONE};
    n.context = eglCreateContext(n.display, config, EGL_NO_CONTEXT, ctxAttribs);
    if (n.context == EGL_NO_CONTEXT) {
      const std::string err = eglErrorText("eglCreateContext(OpenGL 4.5 core)");
      eglTerminate(n.display);
      return Error{"headless: " + err};
    }
    if (eglMakeCurrent(n.display, EGL_NO_SURFACE, EGL_NO_SURFACE, n.context) != EGL_TRUE) {
      const std::string err = eglErrorText("eglMakeCurrent(surfaceless)");
      eglDestroyContext(n.display, n.context);
      eglTerminate(n.display);
      return Error{"headless: " + err};
    }
  }
  if (epoxy_gl_version() < 45) {
    return Error{"OpenGL 4.5 needed, the context has " + std::to_string(epoxy_gl_version() / 10) +
                 "." + std::to_string(epoxy_gl_version() % 10)};
  }
  c->vertexLayer_ = epoxy_has_gl_extension("GL_ARB_shader_viewport_layer_array") ||
                    epoxy_has_gl_extension("GL_AMD_vertex_shader_layer");
  c->installDebugCallback();
  return c;
}

void GlContext::installDebugCallback() {
  glEnable(GL_DEBUG_OUTPUT);
  glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
  glDebugMessageCallback(onDebugMessage, errors_.get());
  glDebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DONT_CARE, 0, nullptr, GL_TRUE);
}

GlContext::~GlContext() {
  if (!native_) return;
  Native& n = *native_;
  if (n.window != nullptr) {
    glfwDestroyWindow(n.window);
    std::lock_guard<std::mutex> lock(glfwMutex);
    if (--glfwUsers == 0) glfwTerminate();
  }
  if (n.display != EGL_NO_DISPLAY) {
    eglMakeCurrent(n.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (n.context != EGL_NO_CONTEXT) eglDestroyContext(n.display, n.context);
    if (n.ownsEglInit) eglTerminate(n.display);
  }
}

void GlContext::setHeadlessSize(int width, int height) {
  if (!headless_ || width <= 0 || height <= 0) return;
  width_ = width;
  height_ = height;
}

bool GlContext::shouldClose() const {
  return native_->window != nullptr && glfwWindowShouldClose(native_->window) == GLFW_TRUE;
}

void GlContext::pollEvents() {
  if (native_->window != nullptr) glfwPollEvents();
}

std::optional<Key> GlContext::takeKey() {
  if (keys_.empty()) return std::nullopt;
  const Key k = keys_.front();
  keys_.pop_front();
  return k;
}

void GlContext::swapBuffers() {
  if (native_->window != nullptr) {
    glfwSwapBuffers(native_->window);
  } else {
    glFlush();
  }
}

std::string GlContext::rendererName() const {
  const auto* s = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return s ? s : "";
}

}  // namespace ls::render
