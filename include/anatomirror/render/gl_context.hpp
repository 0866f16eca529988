#pragma once
/// \file
/// An OpenGL context the renderer draws with: headless (EGL surfaceless, e.g. Mesa llvmpipe
/// on a machine without a display or GPU) or a GLFW window. No GL or window headers here
/// (../shared/STYLE.md: only render's .cpp files include them).

#include <memory>
#include <string>

#include "anatomirror/core/result.hpp"

struct GLFWwindow;

namespace anatomirror::render {

/// Owns one GL context (and, for a window, the GLFW window). Move-only through unique_ptr;
/// destroying it releases the context. Not thread-safe: use it on the thread that made it.
class GlContext {
 public:
  /// An offscreen OpenGL ≥ 3.3 core context on EGL's surfaceless platform (Mesa), current on
  /// return. Renders into framebuffer objects only. Fails, with the EGL error, when EGL has no
  /// usable display, config or context (never crashes).
  static Result<std::unique_ptr<GlContext>> create_headless();

  /// A GLFW window of `width` × `height` screen pixels (> 0) with an OpenGL 3.3 core context,
  /// current on return. Fails when there is no display (e.g. no $DISPLAY) or GLFW cannot open
  /// the window.
  static Result<std::unique_ptr<GlContext>> create_window(int width, int height, std::string title);

  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  /// Makes this context current on the calling thread.
  Status make_current();
  /// The GLFW window, or nullptr for a headless context.
  GLFWwindow* window() const;
  /// GL_RENDERER (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"), queried from the current context.
  std::string renderer_name() const;
  /// GL_VERSION, queried from the current context.
  std::string version() const;

  struct Impl;

 private:
  explicit GlContext(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// True when the calling thread has a current GL context (a GlContext's, headless or window).
bool has_current_context();

}  // namespace anatomirror::render
