#pragma once
// Writing a command's text outputs (reports, pages): through a temporary name beside the file
// and a rename, so that a failure or an interrupt leaves any old file as it was.
#include <filesystem>
#include <fstream>
#include <string>

#include "anatomirror/core/result.hpp"

namespace anatomirror::apps {

/// Writes `text` to `path` via `path.part`; errors name the file.
inline Status write_atomically(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".part";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return make_error(path.string(), ": cannot open for writing");
    out << text;
    out.flush();
    if (!out) return make_error(path.string(), ": write failed (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return make_error(path.string(), ": cannot replace: ", ec.message());
  return {};
}

}  // namespace anatomirror::apps
