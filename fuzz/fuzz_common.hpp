#pragma once
/// \file
/// What the libFuzzer targets (fuzz/*_fuzz.cpp) and their seed generator (fuzz/make_seeds.cpp)
/// share: a scratch folder per process, writing bytes to a file, and the layout of a fuzz
/// input that stands for several files (sections joined by kSectionSeparator).

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <unistd.h>

namespace anatomirror::fuzz {

namespace fs = std::filesystem;

/// Joins the files of a multi-file input (recording_fuzz). Long and unlike JSON, CSV, PNG or
/// JPEG bytes, so mutations rarely make or break one; the seeds carry it.
inline constexpr std::string_view kSectionSeparator = "\n--anatomirror-fuzz-section--\n";

/// A folder of this process, removed at exit: under $TMPDIR when set, else in /dev/shm when
/// there is one (every execution writes files; memory is faster than a disk), else /tmp.
inline const fs::path& scratch() {
  static const fs::path dir = [] {
    std::error_code ec;
    const fs::path base = std::getenv("TMPDIR") == nullptr && fs::is_directory("/dev/shm", ec)
                              ? fs::path("/dev/shm")
                              : fs::temp_directory_path();
    return base / ("anatomirror_fuzz_" + std::to_string(::getpid()));
  }();
  static const bool created = [] {
    fs::create_directories(dir);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(dir, ec);
    });
    return true;
  }();
  (void)created;
  return dir;
}

/// Writes `size` bytes to `p` (replacing it).
inline void write_file(const fs::path& p, const void* data, std::size_t size) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
}

inline void write_file(const fs::path& p, std::string_view bytes) { write_file(p, bytes.data(), bytes.size()); }

/// The input cut at each kSectionSeparator, at most `max_sections` pieces (the last keeps any
/// further separators).
inline std::vector<std::string_view> split_sections(std::string_view input, std::size_t max_sections) {
  std::vector<std::string_view> out;
  while (out.size() + 1 < max_sections) {
    const std::size_t at = input.find(kSectionSeparator);
    if (at == std::string_view::npos) break;
    out.push_back(input.substr(0, at));
    input.remove_prefix(at + kSectionSeparator.size());
  }
  out.push_back(input);
  return out;
}

/// The inverse of split_sections.
inline std::string join_sections(const std::vector<std::string>& sections) {
  std::string out;
  for (std::size_t i = 0; i < sections.size(); ++i) {
    if (i > 0) out += kSectionSeparator;
    out += sections[i];
  }
  return out;
}

}  // namespace anatomirror::fuzz
