#include "render/gl_util.hpp"

#include "render/shaders.hpp"

namespace anatomirror::render::detail {

namespace {

constexpr std::string_view kVersion = "#version 330 core\n";

Result<GLuint> compile(GLenum stage, std::string_view file, std::initializer_list<std::string_view> prelude) {
  std::vector<std::string_view> parts{kVersion};
  std::string names;
  for (std::string_view p : prelude) {
    const std::string_view src = shader_source(p);
    if (src.empty()) return make_error("shader '", std::string(p), "' is not embedded");
    parts.push_back(src);
    names += std::string(p) + " + ";
  }
  const std::string_view src = shader_source(file);
  if (src.empty()) return make_error("shader '", std::string(file), "' is not embedded");
  parts.push_back(src);
  names += std::string(file);

  std::vector<const GLchar*> strings;
  std::vector<GLint> lengths;
  for (std::string_view p : parts) {
    strings.push_back(p.data());
    lengths.push_back(static_cast<GLint>(p.size()));
  }
  const GLuint shader = glCreateShader(stage);
  if (shader == 0) return make_error("glCreateShader failed for ", names, " (no current GL context?)");
  glShaderSource(shader, static_cast<GLsizei>(strings.size()), strings.data(), lengths.data());
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint n = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &n);
    std::string log(static_cast<std::size_t>(std::max(n, 1)), '\0');
    glGetShaderInfoLog(shader, n, nullptr, log.data());
    glDeleteShader(shader);
    return make_error("compiling ", names, " failed: ", log.c_str());
  }
  return shader;
}

}  // namespace

Result<Program> build_program(std::string_view vertex_file, std::string_view fragment_file,
                              std::initializer_list<std::string_view> prelude,
                              const std::vector<const char*>& feedback) {
  auto vs = compile(GL_VERTEX_SHADER, vertex_file, prelude);
  if (!vs) return vs.error();
  GLuint fs = 0;
  if (!fragment_file.empty()) {
    auto f = compile(GL_FRAGMENT_SHADER, fragment_file, {});
    if (!f) {
      glDeleteShader(*vs);
      return f.error();
    }
    fs = *f;
  }
  Program program(glCreateProgram());
  glAttachShader(program.get(), *vs);
  if (fs != 0) glAttachShader(program.get(), fs);
  if (!feedback.empty()) {
    glTransformFeedbackVaryings(program.get(), static_cast<GLsizei>(feedback.size()), feedback.data(),
                                GL_INTERLEAVED_ATTRIBS);
  }
  glLinkProgram(program.get());
  glDeleteShader(*vs);
  if (fs != 0) glDeleteShader(fs);
  GLint ok = GL_FALSE;
  glGetProgramiv(program.get(), GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint n = 0;
    glGetProgramiv(program.get(), GL_INFO_LOG_LENGTH, &n);
    std::string log(static_cast<std::size_t>(std::max(n, 1)), '\0');
    glGetProgramInfoLog(program.get(), n, nullptr, log.data());
    return make_error("linking ", std::string(vertex_file), " + ", std::string(fragment_file),
                      " failed: ", log.c_str());
  }
  return program;
}

std::string gl_errors() {
  std::string out;
  for (GLenum e = glGetError(); e != GL_NO_ERROR; e = glGetError()) {
    if (!out.empty()) out += ", ";
    switch (e) {
      case GL_INVALID_ENUM: out += "GL_INVALID_ENUM"; break;
      case GL_INVALID_VALUE: out += "GL_INVALID_VALUE"; break;
      case GL_INVALID_OPERATION: out += "GL_INVALID_OPERATION"; break;
      case GL_INVALID_FRAMEBUFFER_OPERATION: out += "GL_INVALID_FRAMEBUFFER_OPERATION"; break;
      case GL_OUT_OF_MEMORY: out += "GL_OUT_OF_MEMORY"; break;
      default: out += std::to_string(e);
    }
    if (out.size() > 200) break;
  }
  return out;
}

}  // namespace anatomirror::render::detail
