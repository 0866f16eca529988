// Format detection and dispatch for every body-stream input the library reads.

#include <algorithm>
#include <cctype>
#include <fstream>
#include <string>
#include <system_error>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/io/recording.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;

// Enough for the header of an Azure Kinect CSV (about 2 kB for 32 joints).
constexpr std::size_t kMaxHeaderBytes = 64 * 1024;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// The first line of a file (at most kMaxHeaderBytes); empty when it cannot be read.
std::string first_line(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  if (!in) return line;
  line.resize(kMaxHeaderBytes);
  in.read(line.data(), static_cast<std::streamsize>(line.size()));
  line.resize(static_cast<std::size_t>(in.gcount()));
  return line.substr(0, line.find('\n'));
}

Error unknown_format(const fs::path& input) {
  return make_error(input.string(),
                    ": unknown input format (expected .skeleton, .bvh, Azure Kinect .csv or a "
                    "recording folder)");
}

}  // namespace

Result<StreamFormat> detect_format(const fs::path& input) {
  return detail::guarded(input, [&]() -> Result<StreamFormat> {
    std::error_code ec;
    const fs::file_status st = fs::status(input, ec);
    if (!fs::exists(st)) return make_error(input.string(), ": no such file or directory");
    if (fs::is_directory(st)) {
      if (fs::is_regular_file(input / "manifest.json", ec)) return StreamFormat::Recording;
      return unknown_format(input);
    }
    const std::string ext = lower(input.extension().string());
    if (ext == ".skeleton") return StreamFormat::NtuSkeleton;
    if (ext == ".bvh") return StreamFormat::Bvh;
    if (ext == ".csv" && first_line(input).find("timestamp;body_idx") != std::string::npos) {
      return StreamFormat::AzureKinectCsv;
    }
    return unknown_format(input);
  });
}

Result<core::BodyStream> read_any(const fs::path& input) {
  const Result<StreamFormat> format = detect_format(input);
  if (!format) return format.error();
  switch (*format) {
    case StreamFormat::NtuSkeleton:
      return read_ntu_skeleton(input);
    case StreamFormat::Bvh:
      return read_bvh(input);
    case StreamFormat::AzureKinectCsv:
      return read_azure_kinect_csv(input);
    case StreamFormat::Recording:
      return read_recording(input);
  }
  return make_error(input.string(), ": internal error: unhandled stream format");
}

}  // namespace anatomirror::io
