#include "anatomirror/render/gl_context.hpp"

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>
#define EGL_EGLEXT_PROTOTYPES
#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <cstdio>
#include <cstring>
#include <mutex>

namespace anatomirror::render {

namespace {

std::string egl_error_name(EGLint e) {
  switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    default: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "0x%04x", static_cast<unsigned>(e));
      return buf;
    }
  }
}

bool has_extension(const char* list, const char* ext) {
  if (list == nullptr) return false;
  const std::size_t n = std::strlen(ext);
  for (const char* p = list; (p = std::strstr(p, ext)) != nullptr; p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

std::string gl_string(GLenum name) {
  const GLubyte* s = glGetString(name);
  return s != nullptr ? reinterpret_cast<const char*>(s) : std::string("(no current GL context)");
}

// GLFW is process-global: initialised on the first window, terminated after the last.
std::mutex glfw_mutex;
int glfw_windows = 0;
std::string glfw_last_error;
std::mutex egl_mutex;
int egl_displays = 0;  // live headless contexts (all on the one surfaceless display)

void glfw_error_callback(int code, const char* description) {
  glfw_last_error = std::to_string(code) + ": " + (description != nullptr ? description : "");
}

// GLVND keeps one current context per thread across EGL and GLX: making one API's context
// current while the other's is fails (GLX answers BadAccess), so release the other first.
void release_current_egl() {
  if (eglGetCurrentContext() != EGL_NO_CONTEXT) {
    eglMakeCurrent(eglGetCurrentDisplay(), EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
}

void release_current_glfw() {
  std::lock_guard lock(glfw_mutex);
  if (glfw_windows > 0 && glfwGetCurrentContext() != nullptr) glfwMakeContextCurrent(nullptr);
}

}  // namespace

bool has_current_context() {
  if (eglGetCurrentContext() != EGL_NO_CONTEXT) return true;
  std::lock_guard lock(glfw_mutex);
  return glfw_windows > 0 && glfwGetCurrentContext() != nullptr;
}

struct GlContext::Impl {
  // Headless (EGL)
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  bool terminate_display = false;
  // Window (GLFW)
  GLFWwindow* window = nullptr;

  ~Impl() {
    if (context != EGL_NO_CONTEXT) {
      if (eglGetCurrentContext() == context) {
        eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      }
      eglDestroyContext(display, context);
    }
    if (terminate_display && display != EGL_NO_DISPLAY) {
      // One EGLDisplay is shared by every headless context: terminate it with the last one.
      std::lock_guard lock(egl_mutex);
      if (--egl_displays == 0) eglTerminate(display);
    }
    if (window != nullptr) {
      std::lock_guard lock(glfw_mutex);
      glfwDestroyWindow(window);
      if (--glfw_windows == 0) glfwTerminate();
    }
  }
};

GlContext::GlContext(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GlContext::~GlContext() = default;

Result<std::unique_ptr<GlContext>> GlContext::create_headless() {
  release_current_glfw();
  auto impl = std::make_unique<Impl>();
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (has_extension(client_ext, "EGL_MESA_platform_surfaceless")) {
    impl->display = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  }
  if (impl->display == EGL_NO_DISPLAY) impl->display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (impl->display == EGL_NO_DISPLAY) {
    return make_error("GlContext::create_headless: no EGL display (EGL_MESA_platform_surfaceless ",
                      has_extension(client_ext, "EGL_MESA_platform_surfaceless") ? "present" : "absent",
                      ", ", egl_error_name(eglGetError()), ")");
  }
  EGLint major = 0;
  EGLint minor = 0;
  if (eglInitialize(impl->display, &major, &minor) != EGL_TRUE) {
    const EGLint e = eglGetError();
    impl->display = EGL_NO_DISPLAY;
    return make_error("GlContext::create_headless: eglInitialize failed (", egl_error_name(e), ")");
  }
  impl->terminate_display = true;
  {
    std::lock_guard lock(egl_mutex);
    ++egl_displays;
  }
  const char* display_ext = eglQueryString(impl->display, EGL_EXTENSIONS);
  if (!has_extension(display_ext, "EGL_KHR_surfaceless_context")) {
    return make_error("GlContext::create_headless: EGL ", major, ".", minor,
                      " lacks EGL_KHR_surfaceless_context");
  }
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
    return make_error("GlContext::create_headless: eglBindAPI(EGL_OPENGL_API) failed (",
                      egl_error_name(eglGetError()), ")");
  }
  EGLConfig config = nullptr;
  if (!has_extension(display_ext, "EGL_KHR_no_config_context")) {
    const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLint n = 0;
    if (eglChooseConfig(impl->display, attribs, &config, 1, &n) != EGL_TRUE || n < 1) {
      return make_error("GlContext::create_headless: no EGL config with EGL_OPENGL_BIT (",
                        egl_error_name(eglGetError()), ")");
    }
  }
  const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                    EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                    EGL_NONE};
  impl->context = eglCreateContext(impl->display, config, EGL_NO_CONTEXT, context_attribs);
  if (impl->context == EGL_NO_CONTEXT) {
    return make_error("GlContext::create_headless: eglCreateContext (OpenGL 3.3 core) failed (",
                      egl_error_name(eglGetError()), ")");
  }
  if (eglMakeCurrent(impl->display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl->context) != EGL_TRUE) {
    return make_error("GlContext::create_headless: eglMakeCurrent failed (", egl_error_name(eglGetError()), ")");
  }
  if (glGetString(GL_VERSION) == nullptr) {
    return make_error("GlContext::create_headless: the context is current but glGetString(GL_VERSION) "
                      "returned null (libOpenGL not dispatching to the EGL vendor?)");
  }
  return std::unique_ptr<GlContext>(new GlContext(std::move(impl)));
}

Result<std::unique_ptr<GlContext>> GlContext::create_window(int width, int height, std::string title) {
  if (width <= 0 || height <= 0) {
    return make_error("GlContext::create_window: size ", width, " x ", height, ", expected both > 0");
  }
  release_current_egl();
  std::lock_guard lock(glfw_mutex);
  glfwSetErrorCallback(glfw_error_callback);
  if (glfw_windows == 0 && glfwInit() != GLFW_TRUE) {
    return make_error("GlContext::create_window: glfwInit failed (no display?): ", glfw_last_error);
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  GLFWwindow* window = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (window == nullptr) {
    if (glfw_windows == 0) glfwTerminate();
    return make_error("GlContext::create_window: glfwCreateWindow(", width, ", ", height,
                      ", OpenGL 3.3 core) failed: ", glfw_last_error);
  }
  ++glfw_windows;
  glfwMakeContextCurrent(window);
  auto impl = std::make_unique<Impl>();
  impl->window = window;
  return std::unique_ptr<GlContext>(new GlContext(std::move(impl)));
}

Status GlContext::make_current() {
  if (impl_->window != nullptr) {
    release_current_egl();
    glfwMakeContextCurrent(impl_->window);
    return {};
  }
  release_current_glfw();
  if (eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl_->context) != EGL_TRUE) {
    return make_error("GlContext::make_current: eglMakeCurrent failed (", egl_error_name(eglGetError()), ")");
  }
  return {};
}

GLFWwindow* GlContext::window() const { return impl_->window; }
std::string GlContext::renderer_name() const { return gl_string(GL_RENDERER); }
std::string GlContext::version() const { return gl_string(GL_VERSION); }

}  // namespace anatomirror::render
