// JSON nesting guard (io/json_limits.hpp).

#include "anatomirror/io/json_limits.hpp"

#include <algorithm>
#include <string>

namespace anatomirror::io {

std::size_t json_depth(std::string_view text) {
  std::size_t depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}

Status check_json_depth(std::string_view text, std::string_view source) {
  if (const std::size_t depth = json_depth(text); depth > kMaxJsonDepth) {
    return make_error(std::string(source), ": JSON is nested too deeply (got ", depth, " levels, expected at most ",
                      kMaxJsonDepth, ")");
  }
  return {};
}

}  // namespace anatomirror::io
