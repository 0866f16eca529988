// libFuzzer target for the recording folder, version 2 (docs/formats.md): the input is the
// files of a small recording, joined by fuzz::kSectionSeparator, in this order:
//   0 manifest.json   1 bodies.csv   2 body_slots.csv
//   3 depth PNG       4 body-index PNG   5 colour JPEG
// Each section present is written (the images as frames 0 and 1, under the paths the writer
// uses: depth/%06d.png, body_index/%06d.png, color/%06d.jpg); a missing one leaves its file
// out. The folder is played the way every command plays it: io::open_source, next() over all
// frames, rewind(), next() again, and read_bodies. The seeds (make_seeds) are valid recordings
// written by io::RecordingWriter, so mutations start deep in the frame readers.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "anatomirror/io/frame_source.hpp"
#include "fuzz_common.hpp"

namespace {

namespace fs = std::filesystem;
using namespace anatomirror;

constexpr std::size_t kSections = 6;

// Plays at most `limit` frames; stops at the end or the first error.
void play(io::FrameSource& source, core::SensorFrame& frame, int limit) {
  for (int i = 0; i < limit; ++i) {
    const Result<bool> more = source.next(frame);
    if (!more || !*more) return;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::vector<std::string_view> s = fuzz::split_sections(input, kSections);
  const fs::path dir = fuzz::scratch() / "take";
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  const std::array<const char*, 3> names = {"manifest.json", "bodies.csv", "body_slots.csv"};
  for (std::size_t i = 0; i < names.size() && i < s.size(); ++i) fuzz::write_file(dir / names[i], s[i]);
  struct Image {
    std::size_t section;
    const char* folder;
    const char* extension;
  };
  for (const Image& image : {Image{3, "depth", ".png"}, Image{4, "body_index", ".png"}, Image{5, "color", ".jpg"}}) {
    if (image.section >= s.size()) break;
    fs::create_directories(dir / image.folder);
    for (const char* frame : {"000000", "000001"})
      fuzz::write_file(dir / image.folder / (std::string(frame) + image.extension), s[image.section]);
  }

  Result<std::unique_ptr<io::FrameSource>> source = io::open_source(dir);
  if (!source) return 0;
  io::FrameSource& src = **source;
  (void)src.info();
  (void)src.body_stream();
  // frame_count is bounded by the rows of bodies.csv, so by the input's size.
  const int limit = static_cast<int>(std::min<std::int64_t>(src.info().frame_count, 1 << 16)) + 1;
  core::SensorFrame frame;
  play(src, frame, limit);
  (void)src.next(frame);  // after the end, or after an error
  if (!src.rewind()) return 0;
  play(src, frame, limit);
  (void)io::read_bodies(src);
  return 0;
}
