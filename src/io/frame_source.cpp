// FrameSource over recordings and skeleton files, and the version-2 recording writer
// (docs/formats.md, "Recording folder"). The images are read lazily, one frame at a time, and
// decoded straight into the caller's SensorFrame storage (cv::imdecode through an allocator
// that hands it that storage, cv::VideoCapture::read into a cv::Mat wrapping it), so a played
// recording touches no fresh full-size memory per frame; the writer likewise converts RGB to
// BGR into one buffer allocated at the first frame.

#include "anatomirror/io/frame_source.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "anatomirror/io/ntu.hpp"
#include "anatomirror/io/osc.hpp"
#include "anatomirror/io/mkv.hpp"
#include "anatomirror/io/readers.hpp"
#include "anatomirror/io/recording.hpp"
#include "io/recording_format.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using detail::ImageStream;
using detail::RecordingManifest;

constexpr std::string_view kDepthPattern = "depth/%06d.png";
constexpr std::string_view kBodyIndexPattern = "body_index/%06d.png";
constexpr std::string_view kColourVideo = "color.mp4";
constexpr std::string_view kColourPattern = "color/%06d.jpg";
constexpr std::string_view kBodySlotsName = "body_slots.csv";
constexpr std::string_view kBodySlotsHeader = "frame,body_id,slot";
constexpr int kBodySlots = 6;  // Kinect v2 tracks up to six bodies, slots 0..5
// A 16384² 16-bit PNG stored raw is 512 MiB; larger files are not frame images.
constexpr std::uintmax_t kMaxImageFileBytes = std::uintmax_t{1} << 29;

int fourcc_mp4v() { return cv::VideoWriter::fourcc('m', 'p', '4', 'v'); }

std::string size_text(int width, int height) {
  return std::to_string(width) + " x " + std::to_string(height);
}

// "64 x 48, 8-bit, 3 channels": what an image turned out to be, for messages.
std::string describe(const cv::Mat& m) {
  static constexpr std::array<const char*, 8> kDepths = {
      "8-bit",         "8-bit signed", "16-bit",       "16-bit signed",
      "32-bit signed", "32-bit float", "64-bit float", "16-bit float"};
  const int c = m.channels();
  return size_text(m.cols, m.rows) + ", " + kDepths[static_cast<std::size_t>(m.depth() & 7)] +
         ", " + std::to_string(c) + (c == 1 ? " channel" : " channels");
}

std::string describe(int width, int height, int bits, int channels) {
  return size_text(width, height) + ", " + std::to_string(bits) + "-bit, " +
         std::to_string(channels) + (channels == 1 ? " channel" : " channels");
}

// Reads `file` whole into `bytes` (storage reused); the OS error in `why` when it cannot.
bool read_bytes(const fs::path& file, std::vector<unsigned char>& bytes, std::string& why) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) {
    why = ec.message();
    return false;
  }
  if (size > kMaxImageFileBytes) {
    why = std::to_string(size) + " bytes, more than any frame image";
    return false;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    why = "cannot open for reading";
    return false;
  }
  bytes.resize(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
  if (!in) {
    why = "read error";
    return false;
  }
  return true;
}

// The first pixel of a body index that is neither a slot nor kNoBody; -1 when none.
std::ptrdiff_t bad_body_index_pixel(const std::uint8_t* index, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    if (index[i] >= kBodySlots && index[i] != core::BodyIndexImage::kNoBody)
      return static_cast<std::ptrdiff_t>(i);
  }
  return -1;
}

// Hands a decoder the caller's storage when the image it is about to decode has the expected
// type and size, and fresh memory otherwise (the caller then reports the mismatch). OpenCV
// 4.6's imdecode(buf, flags, &dst) leaves a preallocated dst untouched when it finds no decoder
// or cannot read the header, which would pass for success; an empty dst that only this
// allocator fills tells the two apart, and still decodes in place.
class IntoStorage final : public cv::MatAllocator {
 public:
  IntoStorage(void* target, std::size_t bytes, int type)
      : target_(static_cast<uchar*>(target)), bytes_(bytes), type_(type) {}

  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data0, std::size_t* step,
                         cv::AccessFlag /*flags*/, cv::UMatUsageFlags /*usage*/) const override {
    std::size_t total = CV_ELEM_SIZE(type);
    for (int i = dims - 1; i >= 0; --i) {
      if (step != nullptr) step[i] = total;  // continuous rows
      total *= static_cast<std::size_t>(sizes[i]);
    }
    const bool into_target = data0 == nullptr && type == type_ && total == bytes_;
    auto* u = new cv::UMatData(this);
    u->data = u->origdata = into_target
                                ? target_
                                : (data0 != nullptr ? static_cast<uchar*>(data0)
                                                    : static_cast<uchar*>(cv::fastMalloc(total)));
    u->size = total;
    if (into_target || data0 != nullptr) u->flags |= cv::UMatData::USER_ALLOCATED;
    return u;
  }
  bool allocate(cv::UMatData* u, cv::AccessFlag /*flags*/,
                cv::UMatUsageFlags /*usage*/) const override {
    return u != nullptr;
  }
  void deallocate(cv::UMatData* u) const override {
    if (u == nullptr) return;
    if ((u->flags & cv::UMatData::USER_ALLOCATED) == 0) cv::fastFree(u->origdata);
    delete u;
  }

 private:
  uchar* target_;
  std::size_t bytes_;
  int type_;
};

template <typename Image>
void clear_image(Image& image) {
  image.width = 0;
  image.height = 0;
}

void clear_images(core::SensorFrame& frame) {
  clear_image(frame.depth);
  frame.depth.mm.clear();  // keeps the capacity for a later frame
  clear_image(frame.colour);
  frame.colour.rgb.clear();
  clear_image(frame.body_index);
  frame.body_index.index.clear();
  frame.body_slot.clear();
}

// ---------------------------------------------------------------------------------------
// Skeleton-only source

class BodyStreamSource final : public FrameSource {
 public:
  /// `label` is SourceInfo::source; the stream's own source when empty.
  explicit BodyStreamSource(core::BodyStream stream, std::string label = {})
      : stream_(std::move(stream)) {
    info_.source = label.empty() ? stream_.source : std::move(label);
    info_.nominal_fps = stream_.nominal_fps;
    info_.frame_count = static_cast<std::int64_t>(stream_.frames.size());
  }

  const SourceInfo& info() const override { return info_; }
  std::optional<core::BodyStream> body_stream() const override { return stream_; }

  Result<bool> next(core::SensorFrame& frame) override {
    if (next_ >= stream_.frames.size()) return false;
    frame.index = static_cast<std::int64_t>(next_);
    frame.bodies = stream_.frames[next_];
    clear_images(frame);
    ++next_;
    return true;
  }

  Status rewind() override {
    next_ = 0;
    return {};
  }

 private:
  core::BodyStream stream_;
  SourceInfo info_;
  std::size_t next_ = 0;
};

// ---------------------------------------------------------------------------------------
// Recording (version 2) source

// body_slots.csv, checked against the bodies: one row per body, in bodies.csv's order.
std::vector<std::vector<std::uint8_t>> read_body_slots(const fs::path& file,
                                                       const core::BodyStream& bodies) {
  Result<std::string> text = detail::read_file(file);
  if (!text) throw detail::ParseError{text.error()};
  const std::vector<detail::Line> lines = detail::split_lines(*text);
  auto it = std::find_if(lines.begin(), lines.end(),
                         [](const detail::Line& l) { return !detail::is_blank(l.text); });
  if (it == lines.end()) {
    detail::fail(file, 1, "file is empty", lines.empty() ? "0 bytes" : "only whitespace",
                 "the header '" + std::string(kBodySlotsHeader) + "'");
  }
  if (detail::split_on(it->text, ',') !=
      std::vector<std::string_view>{"frame", "body_id", "slot"}) {
    detail::fail(file, it->number, "header does not match", detail::quote(it->text),
                 detail::quote(kBodySlotsHeader));
  }
  int last_line = it->number;
  ++it;
  std::vector<std::vector<std::uint8_t>> slots(bodies.frames.size());
  for (std::size_t f = 0; f < bodies.frames.size(); ++f) {
    const std::vector<core::Body>& frame_bodies = bodies.frames[f].bodies;
    for (const core::Body& body : frame_bodies) {
      while (it != lines.end() && detail::is_blank(it->text)) ++it;
      const std::string want = "frame " + std::to_string(f) + ", body " + std::to_string(body.id);
      if (it == lines.end()) {
        detail::fail(file, last_line, "file ends before the slot of " + want, "end of file",
                     "one row per body of bodies.csv");
      }
      const detail::Record row{it->number, detail::split_on(it->text, ',')};
      last_line = row.line;
      ++it;
      if (row.fields.size() != 3) {
        detail::fail(file, row.line, "wrong number of columns", std::to_string(row.fields.size()),
                     "3 (frame, body_id, slot)");
      }
      const std::int64_t row_frame = detail::integer_field(file, row, 0, "frame");
      const std::optional<std::uint64_t> id = detail::parse_uint(row.fields[1]);
      if (row_frame != static_cast<std::int64_t>(f) || !id || *id != body.id) {
        detail::fail(file, row.line, "row does not follow bodies.csv",
                     "frame " + std::to_string(row_frame) + ", body " + std::string(row.fields[1]),
                     want);
      }
      const std::int64_t slot = detail::integer_field(file, row, 2, "slot");
      if (slot < 0 || slot >= kBodySlots) {
        detail::fail(file, row.line, want + " slot is out of range", std::to_string(slot),
                     "0 to " + std::to_string(kBodySlots - 1));
      }
      if (std::find(slots[f].begin(), slots[f].end(), slot) != slots[f].end()) {
        detail::fail(file, row.line, want + " slot is already taken in this frame",
                     std::to_string(slot), "a different slot for each body of a frame");
      }
      slots[f].push_back(static_cast<std::uint8_t>(slot));
    }
  }
  while (it != lines.end() && detail::is_blank(it->text)) ++it;
  if (it != lines.end()) {
    detail::fail(file, it->number, "row after the last body", detail::quote(it->text),
                 "one row per body of bodies.csv");
  }
  return slots;
}

// SourceInfo::source of a recording: the folder, and where its frames came from.
std::string recording_label(const fs::path& folder, const RecordingManifest& m) {
  return folder.string() + " (anatomirror recording, version " + std::to_string(m.version) +
         (m.source.empty() ? "" : ", from " + m.source) + ")";
}

class RecordingSource final : public FrameSource {
 public:
  RecordingSource(fs::path folder, RecordingManifest manifest, core::BodyStream bodies,
                  std::vector<std::vector<std::uint8_t>> slots)
      : folder_(std::move(folder)),
        m_(std::move(manifest)),
        bodies_(std::move(bodies)),
        slots_(std::move(slots)) {
    info_.source = recording_label(folder_, m_);
    info_.nominal_fps = m_.nominal_fps;
    info_.frame_count = m_.frame_count;
    info_.has_depth = m_.depth.present();
    info_.has_colour = m_.colour.present();
    info_.has_body_index = m_.body_index.present();
    info_.depth_camera = m_.depth_camera;
    info_.colour_camera = m_.colour_camera;
    if (m_.colour.is_video()) video_file_ = folder_ / m_.colour.path;
  }

  const core::BodyStream& bodies() const { return bodies_; }
  const SourceInfo& info() const override { return info_; }
  std::optional<core::BodyStream> body_stream() const override { return bodies_; }

  Status open_video() {
    if (video_file_.empty()) return {};
    video_.release();
    std::error_code ec;
    if (!fs::is_regular_file(video_file_, ec)) {
      return make_error(video_file_.string(), ": colour video is missing (expected a video of ",
                        std::to_string(m_.frame_count), " frames, frame_count)");
    }
    if (!video_.open(video_file_.string(), cv::CAP_FFMPEG) || !video_.isOpened()) {
      return make_error(
          video_file_.string(),
          ": cannot open the colour video (expected an MP4 OpenCV's FFmpeg backend reads)");
    }
    return {};
  }

  Result<bool> next(core::SensorFrame& frame) override {
    if (error_) return *error_;
    if (next_ >= m_.frame_count) return false;
    const std::int64_t f = next_++;
    const Status s = detail::guarded(folder_, [&]() { return read_frame(f, frame); });
    if (!s) {
      // The streams may now be out of step (the video advanced, a PNG did not): stay failed
      // until rewind.
      error_ = s.error();
      return s.error();
    }
    return true;
  }

  Status rewind() override {
    error_.reset();
    if (next_ == 0 && (video_file_.empty() || video_.isOpened())) return {};
    next_ = 0;
    return open_video();
  }

 private:
  Error frame_error(const fs::path& file, std::int64_t f, std::string_view what,
                    std::string_view got, std::string_view expected) const {
    return make_error(file.string(), ": frame ", std::to_string(f), " ", what, " (got ", got,
                      ", expected ", expected, ")");
  }

  // Decodes frame f of `stream` into `data` (width × height × channels of `cv_type`).
  Status read_image(const ImageStream& stream, std::int64_t f, std::string_view what, int cv_type,
                    void* data) {
    const fs::path file = folder_ / detail::frame_file_name(stream.path, f);
    const int bits = CV_MAT_DEPTH(cv_type) == CV_16U ? 16 : 8;
    const int channels = CV_MAT_CN(cv_type);
    const std::string expected = describe(stream.width, stream.height, bits, channels);
    std::string why;
    if (!read_bytes(file, bytes_, why)) {
      return frame_error(file, f, std::string(what) + " cannot be read", why,
                         "one image per frame, " + expected);
    }
    if (bytes_.empty())
      return frame_error(file, f, std::string(what) + " is empty", "0 bytes", expected);
    const std::size_t size = static_cast<std::size_t>(stream.width) *
                             static_cast<std::size_t>(stream.height) * CV_ELEM_SIZE(cv_type);
    IntoStorage into(data, size, cv_type);
    cv::Mat decoded;  // empty until the decoder has read a header it understands
    decoded.allocator = &into;
    cv::imdecode(bytes_, cv::IMREAD_UNCHANGED, &decoded);
    if (decoded.empty()) {
      return frame_error(file, f, std::string(what) + " is not a readable image",
                         std::to_string(bytes_.size()) + " bytes that do not decode", expected);
    }
    if (decoded.data != data || decoded.type() != cv_type || decoded.rows != stream.height ||
        decoded.cols != stream.width) {
      return frame_error(file, f, std::string(what) + " has the wrong size or type",
                         describe(decoded), expected + " (manifest.json \"images\")");
    }
    return {};
  }

  Status read_frame(std::int64_t f, core::SensorFrame& frame) {
    frame.index = f;
    frame.bodies = bodies_.frames[static_cast<std::size_t>(f)];
    // Present streams keep their storage (same size every frame: resize is a no-op, nothing
    // is cleared or zero-filled); absent ones are emptied.
    frame.body_slot.clear();
    if (m_.depth.present()) {
      frame.depth.resize(m_.depth.width, m_.depth.height);
      if (Status s = read_image(m_.depth, f, "depth image", CV_16UC1, frame.depth.mm.data()); !s)
        return s;
    } else {
      clear_image(frame.depth);
      frame.depth.mm.clear();
    }
    if (m_.body_index.present()) {
      core::BodyIndexImage& bi = frame.body_index;
      bi.resize(m_.body_index.width, m_.body_index.height);
      if (Status s = read_image(m_.body_index, f, "body-index image", CV_8UC1, bi.index.data()); !s)
        return s;
      const std::ptrdiff_t bad = bad_body_index_pixel(bi.index.data(), bi.index.size());
      if (bad >= 0) {
        const fs::path file = folder_ / detail::frame_file_name(m_.body_index.path, f);
        return frame_error(file, f,
                           "body-index pixel (" + std::to_string(bad % bi.width) + ", " +
                               std::to_string(bad / bi.width) + ") is not a body slot",
                           std::to_string(bi.index[static_cast<std::size_t>(bad)]),
                           "0 to 5, or 255 for no body");
      }
      if (!slots_.empty()) {
        const std::vector<std::uint8_t>& s = slots_[static_cast<std::size_t>(f)];
        frame.body_slot.assign(s.begin(), s.end());
      }
    } else {
      clear_image(frame.body_index);
      frame.body_index.index.clear();
    }
    if (m_.colour.present()) {
      core::ColourImage& c = frame.colour;
      c.resize(m_.colour.width, m_.colour.height);
      if (m_.colour.is_video()) {
        if (Status s = read_video_frame(f, c); !s) return s;
      } else if (Status s = read_image(m_.colour, f, "colour image", CV_8UC3, c.rgb.data()); !s) {
        return s;
      }
      cv::Mat rgb(c.height, c.width, CV_8UC3, c.rgb.data());
      cv::cvtColor(rgb, rgb, cv::COLOR_BGR2RGB);  // OpenCV decodes BGR; in place, no new buffer
    } else {
      clear_image(frame.colour);
      frame.colour.rgb.clear();
    }
    return {};
  }

  Status read_video_frame(std::int64_t f, core::ColourImage& c) {
    if (!video_.isOpened()) {
      if (Status s = open_video(); !s) return s;
    }
    cv::Mat dst(c.height, c.width, CV_8UC3, c.rgb.data());
    if (!video_.read(dst) || dst.empty()) {
      return frame_error(video_file_, f, "colour video ends early", std::to_string(f) + " frames",
                         "frame_count " + std::to_string(m_.frame_count) + " frames");
    }
    if (dst.data != c.rgb.data() || dst.type() != CV_8UC3 || dst.rows != c.height ||
        dst.cols != c.width) {
      return frame_error(video_file_, f, "colour video frame has the wrong size or type",
                         describe(dst),
                         describe(c.width, c.height, 8, 3) + " (manifest.json \"images\")");
    }
    return {};
  }

  fs::path folder_;
  RecordingManifest m_;
  core::BodyStream bodies_;
  std::vector<std::vector<std::uint8_t>> slots_;  // per frame, per body; empty when unknown
  SourceInfo info_;
  std::int64_t next_ = 0;
  std::optional<Error> error_;
  std::vector<unsigned char> bytes_;  // the encoded file of the current image, reused
  fs::path video_file_;
  cv::VideoCapture video_;
};

// ---------------------------------------------------------------------------------------
// Writing helpers

// A folder finish() may replace: a recording (has manifest.json) or an empty folder.
bool replaceable(const fs::path& folder, std::error_code& ec) {
  return fs::is_regular_file(folder / detail::kManifestName, ec) || fs::is_empty(folder, ec);
}

// Fails when `folder` exists and is not a folder finish() may replace.
Status check_target(const fs::path& folder) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(folder, ec);
  if (!fs::exists(st)) return {};
  if (!fs::is_directory(fs::status(folder, ec))) {
    return make_error(folder.string(),
                      ": exists and is not a folder; not replaced by the recording (expected a "
                      "recording folder, an empty folder or no such path)");
  }
  if (!replaceable(folder, ec)) {
    return make_error(folder.string(), ": exists and is not a recording (no ",
                      detail::kManifestName,
                      ") nor empty; not replaced (expected a recording folder, an empty folder or "
                      "no such path)");
  }
  return {};
}

// An image is absent when its width is 0 (sensor_frame.hpp), whatever its storage holds.
template <typename Image>
Status check_image_storage(std::string_view where, std::string_view what, const Image& image,
                           std::size_t stored, std::size_t per_pixel) {
  if (image.width == 0) return {};
  if (image.width < 0 || image.height <= 0) {
    return make_error(where, ": ", what, " has an invalid size (got ",
                      size_text(image.width, image.height),
                      ", expected both sides > 0, or width 0 for no image)");
  }
  const std::size_t want =
      static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * per_pixel;
  if (stored != want) {
    return make_error(where, ": ", what, " holds ", std::to_string(stored), " values for ",
                      size_text(image.width, image.height), " (expected ", std::to_string(want),
                      ")");
  }
  return {};
}

// A later frame's image against the first frame's (`fixed`, absent when its path is empty).
Status check_same_image(std::string_view where, std::string_view what, int width, int height,
                        const ImageStream& fixed) {
  const bool has = width > 0;
  if (has != fixed.present()) {
    return make_error(where, ": ", what,
                      has ? " is present but frame 0 had none" : " is missing but frame 0 had one",
                      " (expected the images of frame 0 in every frame)");
  }
  if (has && (width != fixed.width || height != fixed.height)) {
    return make_error(where, ": ", what, " size differs from frame 0 (got ",
                      size_text(width, height), ", expected ", size_text(fixed.width, fixed.height),
                      ")");
  }
  return {};
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Sources

std::unique_ptr<FrameSource> body_stream_source(core::BodyStream stream) {
  return std::make_unique<BodyStreamSource>(std::move(stream));
}

Result<std::unique_ptr<FrameSource>> open_source(const fs::path& input) {
  // An Azure Kinect / Femto recording (io/mkv.hpp), with the body-tracking JSON beside it.
  if (is_mkv_path(input)) return open_mkv_source(input);
  // osc://HOST:PORT: a live skeleton stream (io/osc.hpp).
  if (is_osc_url(input.string())) {
    auto options = parse_osc_url(input.string());
    if (!options) return options.error();
    auto osc = open_osc_source(*options);
    if (!osc) return osc.error();
    return std::unique_ptr<FrameSource>(std::move(*osc));
  }
  const Result<StreamFormat> format = detect_format(input);
  if (!format) return format.error();
  // NTU: the file's own cameras, and its RGB video when it lies beside (io/ntu.hpp).
  if (*format == StreamFormat::NtuSkeleton) return open_ntu(input);
  if (*format != StreamFormat::Recording) {
    Result<core::BodyStream> stream = read_any(input);
    if (!stream) return stream.error();
    return body_stream_source(std::move(*stream));
  }
  return detail::guarded(input, [&]() -> Result<std::unique_ptr<FrameSource>> {
    RecordingManifest manifest = detail::read_manifest(input);
    core::BodyStream bodies = detail::read_bodies_csv(input, manifest);
    if (manifest.version < 2) {
      std::string label = recording_label(input, manifest);
      return std::unique_ptr<FrameSource>(
          std::make_unique<BodyStreamSource>(std::move(bodies), std::move(label)));
    }
    std::vector<std::vector<std::uint8_t>> slots;
    if (!manifest.body_slots.empty()) slots = read_body_slots(input / manifest.body_slots, bodies);
    auto source = std::make_unique<RecordingSource>(input, std::move(manifest), std::move(bodies),
                                                    std::move(slots));
    if (Status s = source->open_video(); !s) return s.error();
    return std::unique_ptr<FrameSource>(std::move(source));
  });
}

Result<core::BodyStream> read_bodies(FrameSource& source) {
  if (Status s = source.rewind(); !s) return s.error();
  core::BodyStream out;
  out.source = source.info().source;
  out.nominal_fps = source.info().nominal_fps;
  if (const auto* recording = dynamic_cast<const RecordingSource*>(&source)) {
    // bodies.csv was read and checked at open: no need to decode every image.
    out.frames = recording->bodies().frames;
  } else {
    core::SensorFrame frame;
    while (true) {
      Result<bool> more = source.next(frame);
      if (!more) return more.error();
      if (!*more) break;
      out.frames.push_back(frame.bodies);
    }
  }
  if (Status s = source.rewind(); !s) return s.error();
  return out;
}

// ---------------------------------------------------------------------------------------
// Writer

Status RecordingWriterOptions::validate() const {
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return make_error("recording writer options: jpeg_quality is out of range (got ",
                      std::to_string(jpeg_quality), ", expected 1 to 100)");
  }
  if (png_compression < 0 || png_compression > 9) {
    return make_error("recording writer options: png_compression is out of range (got ",
                      std::to_string(png_compression), ", expected 0 to 9)");
  }
  if (!std::isfinite(nominal_fps) || !(nominal_fps > 0)) {
    return make_error("recording writer options: nominal_fps is not a positive rate (got ",
                      detail::format_brief(nominal_fps), ", expected a finite rate in Hz > 0)");
  }
  if (colour != ColourEncoding::Mp4v && colour != ColourEncoding::Jpeg) {
    return make_error("recording writer options: colour is not an encoding (got ",
                      static_cast<int>(colour), ", expected Mp4v or Jpeg)");
  }
  return {};
}

struct RecordingWriter::Impl {
  fs::path folder;
  fs::path partial;
  RecordingWriterOptions options;
  RecordingManifest layout;  // version 2; the image streams are fixed by frame 0
  core::BodyStream bodies;
  std::string slots_csv;  // body_slots.csv rows so far
  cv::VideoWriter video;
  cv::Mat bgr;  // colour frame as OpenCV writes it, allocated once
  std::vector<int> png_params;
  std::vector<int> jpeg_params;
  bool closed = false;    // finish() began: no more frames
  bool finished = false;  // renamed into place
  bool failed = false;    // a write failed half way: the recording cannot be completed

  ~Impl() {
    if (finished) return;
    video.release();
    std::error_code ec;
    fs::remove_all(partial, ec);
  }

  Status check(const core::SensorFrame& frame, std::string_view where) const;
  Status start(const core::SensorFrame& frame);
  Status write_images(const core::SensorFrame& frame, std::int64_t f);
};

Status RecordingWriter::Impl::check(const core::SensorFrame& frame, std::string_view where) const {
  const core::BodyFrame* previous = bodies.frames.empty() ? nullptr : &bodies.frames.back();
  if (Status s = detail::validate_body_frame(where, frame.bodies, previous); !s) return s;
  if (Status s = check_image_storage(where, "depth image", frame.depth, frame.depth.mm.size(), 1);
      !s)
    return s;
  if (Status s =
          check_image_storage(where, "colour image", frame.colour, frame.colour.rgb.size(), 3);
      !s)
    return s;
  if (Status s = check_image_storage(where, "body-index image", frame.body_index,
                                     frame.body_index.index.size(), 1);
      !s)
    return s;
  const core::BodyIndexImage& bi = frame.body_index;
  if (!bodies.frames.empty()) {
    if (Status s = check_same_image(where, "depth image", frame.depth.width, frame.depth.height,
                                    layout.depth);
        !s)
      return s;
    if (Status s = check_same_image(where, "colour image", frame.colour.width, frame.colour.height,
                                    layout.colour);
        !s)
      return s;
    if (Status s =
            check_same_image(where, "body-index image", bi.width, bi.height, layout.body_index);
        !s)
      return s;
  } else if (!bi.empty() && !frame.depth.empty() &&
             (bi.width != frame.depth.width || bi.height != frame.depth.height)) {
    return make_error(where, ": body-index image size differs from the depth image (got ",
                      size_text(bi.width, bi.height), ", expected ",
                      size_text(frame.depth.width, frame.depth.height),
                      ": the body index lies on the depth grid)");
  }
  if (bi.empty()) return {};
  if (frame.body_slot.size() != frame.bodies.bodies.size()) {
    return make_error(where, ": body_slot has ", std::to_string(frame.body_slot.size()),
                      " entries for ", std::to_string(frame.bodies.bodies.size()),
                      " bodies (expected one body-index slot per body)");
  }
  for (std::size_t b = 0; b < frame.body_slot.size(); ++b) {
    const int slot = frame.body_slot[b];
    if (slot >= kBodySlots) {
      return make_error(where, ", body ", std::to_string(b), ": body slot is out of range (got ",
                        std::to_string(slot), ", expected 0 to ", std::to_string(kBodySlots - 1),
                        ")");
    }
    for (std::size_t o = 0; o < b; ++o) {
      if (frame.body_slot[o] == slot) {
        return make_error(where, ", body ", std::to_string(b), ": body slot ", std::to_string(slot),
                          " is also body ", std::to_string(o),
                          "'s (expected a different slot for each body)");
      }
    }
  }
  const std::ptrdiff_t bad = bad_body_index_pixel(bi.index.data(), bi.index.size());
  if (bad >= 0) {
    return make_error(where, ": body-index pixel (", std::to_string(bad % bi.width), ", ",
                      std::to_string(bad / bi.width), ") is not a body slot (got ",
                      std::to_string(bi.index[static_cast<std::size_t>(bad)]),
                      ", expected 0 to 5, or 255 for no body)");
  }
  return {};
}

// Frame 0 fixes the streams: their folders, the video, the conversion buffer.
Status RecordingWriter::Impl::start(const core::SensorFrame& frame) {
  auto make_folder = [this](std::string_view pattern) -> Status {
    const fs::path dir = partial / fs::path(pattern).parent_path();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return make_error(dir.string(), ": cannot create (", ec.message(), ")");
    return {};
  };
  if (!frame.depth.empty()) {
    layout.depth = {std::string(kDepthPattern), frame.depth.width, frame.depth.height};
    if (Status s = make_folder(kDepthPattern); !s) return s;
  }
  if (!frame.body_index.empty()) {
    layout.body_index = {std::string(kBodyIndexPattern), frame.body_index.width,
                         frame.body_index.height};
    layout.body_slots = kBodySlotsName;
    slots_csv = std::string(kBodySlotsHeader) + "\n";
    if (Status s = make_folder(kBodyIndexPattern); !s) return s;
  }
  if (!frame.colour.empty()) {
    const int w = frame.colour.width, h = frame.colour.height;
    bgr.create(h, w, CV_8UC3);
    if (options.colour == ColourEncoding::Jpeg) {
      layout.colour = {std::string(kColourPattern), w, h};
      if (Status s = make_folder(kColourPattern); !s) return s;
    } else {
      layout.colour = {std::string(kColourVideo), w, h};
      const fs::path file = partial / kColourVideo;
      if (!video.open(file.string(), cv::CAP_FFMPEG, fourcc_mp4v(), options.nominal_fps,
                      cv::Size(w, h), true) ||
          !video.isOpened()) {
        return make_error(file.string(), ": cannot open the colour video for writing (got ",
                          size_text(w, h), " at ", detail::format_brief(options.nominal_fps),
                          " fps, expected OpenCV's FFmpeg backend to encode mp4v)");
      }
    }
  }
  return {};
}

Status RecordingWriter::Impl::write_images(const core::SensorFrame& frame, std::int64_t f) {
  auto write_png = [&](const ImageStream& stream, int cv_type, const void* data) -> Status {
    const fs::path file = partial / detail::frame_file_name(stream.path, f);
    const cv::Mat image(stream.height, stream.width, cv_type, const_cast<void*>(data));
    if (!cv::imwrite(file.string(), image, png_params)) {
      return make_error(file.string(), ": cannot write frame ", std::to_string(f),
                        " (disk full or not writable?)");
    }
    return {};
  };
  if (layout.depth.present()) {
    if (Status s = write_png(layout.depth, CV_16UC1, frame.depth.mm.data()); !s) return s;
  }
  if (layout.body_index.present()) {
    if (Status s = write_png(layout.body_index, CV_8UC1, frame.body_index.index.data()); !s)
      return s;
  }
  if (layout.colour.present()) {
    const core::ColourImage& c = frame.colour;
    const cv::Mat rgb(c.height, c.width, CV_8UC3, const_cast<std::uint8_t*>(c.rgb.data()));
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);  // into the buffer allocated at frame 0
    if (layout.colour.is_video()) {
      video.write(bgr);
    } else {
      const fs::path file = partial / detail::frame_file_name(layout.colour.path, f);
      if (!cv::imwrite(file.string(), bgr, jpeg_params)) {
        return make_error(file.string(), ": cannot write frame ", std::to_string(f),
                          " (disk full or not writable?)");
      }
    }
  }
  return {};
}

RecordingWriter::RecordingWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RecordingWriter::RecordingWriter(RecordingWriter&&) noexcept = default;
RecordingWriter& RecordingWriter::operator=(RecordingWriter&&) noexcept = default;
RecordingWriter::~RecordingWriter() = default;

Result<RecordingWriter> RecordingWriter::open(const fs::path& folder,
                                              const RecordingWriterOptions& options) {
  if (Status valid = options.validate(); !valid) {
    return make_error(folder.string(), ": ", valid.error().message);
  }
  return detail::guarded(folder, [&]() -> Result<RecordingWriter> {
    fs::path target = folder;
    if (!target.has_filename()) target = target.parent_path();  // "take_01/"
    if (target.empty() || target.filename() == "." || target.filename() == "..") {
      return make_error(folder.string(),
                        ": not a folder name for a recording (expected e.g. \"take_01\")");
    }
    if (Status s = check_target(target); !s) return s.error();
    auto impl = std::make_unique<Impl>();
    impl->folder = target;
    impl->partial = target;
    impl->partial += ".partial";
    impl->options = options;
    impl->layout.version = kRecordingFormatVersion;
    impl->layout.bodies = detail::kBodiesName;
    impl->layout.depth_camera = options.depth_camera;
    impl->layout.colour_camera = options.colour_camera;
    impl->bodies.source = options.source;
    impl->bodies.nominal_fps = options.nominal_fps;
    impl->png_params = {cv::IMWRITE_PNG_COMPRESSION, options.png_compression};
    impl->jpeg_params = {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality};
    std::error_code ec;
    if (fs::exists(fs::symlink_status(impl->partial, ec))) {
      fs::remove_all(impl->partial, ec);
      if (ec) {
        impl->finished = true;  // not ours to remove again
        return make_error(target.string(), ": cannot remove the stale ",
                          impl->partial.filename().string(), " (", ec.message(), ")");
      }
    }
    fs::create_directories(impl->partial, ec);
    if (ec) {
      impl->finished = true;
      return make_error(target.string(), ": cannot create the recording's temporary folder ",
                        impl->partial.string(), " (", ec.message(), ")");
    }
    return RecordingWriter(std::move(impl));
  });
}

Status RecordingWriter::write(const core::SensorFrame& frame) {
  if (!impl_) return make_error("recording writer: used after being moved from");
  Impl& w = *impl_;
  const std::int64_t f = static_cast<std::int64_t>(w.bodies.frames.size());
  const std::string where = w.folder.string() + ": frame " + std::to_string(f);
  if (w.closed)
    return make_error(where, ": written after finish (expected no frames after finish)");
  if (w.failed) {
    return make_error(where,
                      ": an earlier frame failed to write; the recording cannot be completed");
  }
  return detail::guarded(w.folder, [&]() -> Status {
    // Checked before a byte is written, so a refused frame leaves the recording as it was.
    if (Status s = w.check(frame, where); !s) return s;
    w.failed = true;  // until every file of this frame is written
    if (f == 0) {
      if (Status s = w.start(frame); !s) return s;
    }
    if (Status s = w.write_images(frame, f); !s) return s;
    w.bodies.frames.push_back(frame.bodies);
    if (w.layout.body_index.present()) {
      for (std::size_t b = 0; b < frame.bodies.bodies.size(); ++b) {
        w.slots_csv += std::to_string(f) + ',' + std::to_string(frame.bodies.bodies[b].id) + ',' +
                       std::to_string(static_cast<int>(frame.body_slot[b])) + '\n';
      }
    }
    w.failed = false;
    return {};
  });
}

const fs::path& RecordingWriter::partial_folder() const {
  static const fs::path kNone;
  return impl_ ? impl_->partial : kNone;
}

std::int64_t RecordingWriter::frames_written() const {
  return impl_ ? static_cast<std::int64_t>(impl_->bodies.frames.size()) : 0;
}

Status RecordingWriter::finish() {
  if (!impl_) return make_error("recording writer: used after being moved from");
  Impl& w = *impl_;
  if (w.finished) return make_error(w.folder.string(), ": recording already finished");
  if (w.failed) {
    return make_error(w.folder.string(),
                      ": an earlier frame failed to write; the recording cannot be completed");
  }
  return detail::guarded(w.folder, [&]() -> Status {
    w.closed = true;
    w.video.release();  // writes the MP4's index
    if (Status s =
            detail::write_text(w.partial / detail::kBodiesName, detail::bodies_csv(w.bodies));
        !s)
      return s;
    if (!w.layout.body_slots.empty()) {
      if (Status s = detail::write_text(w.partial / w.layout.body_slots, w.slots_csv); !s) return s;
    }
    // The manifest last: a folder whose manifest is present is complete.
    if (Status s = detail::write_text(w.partial / detail::kManifestName,
                                      detail::manifest_text(w.bodies, w.layout));
        !s)
      return s;
    if (Status s = check_target(w.folder); !s) return s;
    std::error_code ec;
    if (fs::exists(fs::symlink_status(w.folder, ec))) {
      fs::remove_all(w.folder, ec);
      if (ec) {
        return make_error(w.folder.string(), ": cannot remove the old recording (", ec.message(),
                          ")");
      }
    }
    fs::rename(w.partial, w.folder, ec);
    if (ec) {
      return make_error(w.folder.string(), ": cannot rename ", w.partial.filename().string(),
                        " into place (", ec.message(), ")");
    }
    w.finished = true;
    return {};
  });
}

}  // namespace anatomirror::io
