#pragma once
/// \file
/// GLSL sources embedded from shaders/ at build time (shaders/embed.cmake).

#include <string_view>

namespace anatomirror::render::detail {

/// Source of the shader file `name` (e.g. "anatomy.vert"); empty when there is none.
std::string_view shader_source(std::string_view name);

}  // namespace anatomirror::render::detail
