#pragma once
/// \file
/// A guard every JSON reader calls before parsing: nlohmann's dump() (used in messages) and
/// tinygltf recurse once per nesting level, so a hostile file nested ~20000 deep overflowed the
/// stack (found by fuzz/). The project's JSON files nest at most a few levels.

#include <cstddef>
#include <string_view>

#include "anatomirror/core/result.hpp"

namespace anatomirror::io {

/// Far beyond any of the project's JSON documents, far below what overflows a stack.
inline constexpr std::size_t kMaxJsonDepth = 256;

/// Deepest nesting of arrays and objects in JSON text (strings skipped), counted without recursion.
std::size_t json_depth(std::string_view text);

/// Fails, naming `source` and the depth, when `text` nests deeper than kMaxJsonDepth.
Status check_json_depth(std::string_view text, std::string_view source);

}  // namespace anatomirror::io
