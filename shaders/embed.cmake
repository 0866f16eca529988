# Embeds the GLSL sources of shaders/ into a C++ file (run with cmake -P at build time):
#   cmake -DOUTPUT=<file.cpp> -DSHADERS="a.vert;b.frag;..." -P embed.cmake
# Each file becomes a raw string literal, looked up by file name (src/render/shaders.hpp).
set(body "")
set(table "")
set(i 0)
foreach(path IN LISTS SHADERS)
  file(READ "${path}" text)
  get_filename_component(name "${path}" NAME)
  string(APPEND body "const char kShader${i}[] = R\"glsl_embed(${text})glsl_embed\";\n")
  string(APPEND table "    {\"${name}\", kShader${i}},\n")
  math(EXPR i "${i} + 1")
endforeach()
file(WRITE "${OUTPUT}.tmp" "// Generated from shaders/ by shaders/embed.cmake: do not edit.
#include \"render/shaders.hpp\"

#include <array>
#include <utility>

namespace anatomirror::render::detail {
namespace {
${body}
}  // namespace

std::string_view shader_source(std::string_view name) {
  static const std::pair<std::string_view, const char*> kTable[] = {
${table}  };
  for (const auto& [n, s] : kTable) {
    if (n == name) return s;
  }
  return {};
}

}  // namespace anatomirror::render::detail
")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
