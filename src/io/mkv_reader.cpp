// Azure Kinect / Orbbec Femto recordings (the k4arecorder's Matroska files) read with Debian's
// libavformat, without the Azure SDK; and the FrameSource over them.
//
// The layout is the Azure Kinect SDK's (docs "Azure Kinect recording file format", its
// src/record/internal/matroska_read.cpp): tracks named COLOR, DEPTH, IR (legacy DEPTH_IR) and
// IMU; tags K4A_DEPTH_MODE, K4A_COLOR_MODE, K4A_IR_MODE, K4A_DEPTH_DELAY_NS, K4A_START_OFFSET_NS,
// K4A_DEVICE_SERIAL_NUMBER; the attachment tagged K4A_CALIBRATION_FILE (or named
// calibration.json). Images are V_MS/VFW/FOURCC blocks: MJPG, NV12, YUY2, BGRA colour, and b16g
// depth and IR, 16-bit big-endian (libavformat's gray16be; the shared real file's depth reads
// 165–3690 mm that way and nonsense the other). Block times plus the start offset are the
// device timestamps; the recorder delays colour blocks by K4A_DEPTH_DELAY_NS when positive
// (depth and IR when negative), and a capture is the blocks whose times, less those delays,
// lie within half a frame period of each other, one per track, as the SDK's playback groups them.
//
// Bad input. libavformat reports truncated and corrupt files through its log (a truncated
// cluster ends the packets with "File ended prematurely", nothing else), so its error-level
// messages are collected while this reader calls it and any of them fails the read with the
// message; every image is checked against its track's size before it is used; a JPEG without
// its end-of-image marker is truncated (libjpeg would fill it with grey and succeed).

#include <algorithm>
#include <array>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/avutil.h>
#include <libavutil/log.h>
}

#include "anatomirror/io/depth_silhouette.hpp"
#include "anatomirror/io/mkv.hpp"
#include "anatomirror/io/readers.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;

constexpr std::int64_t kBodyMatchTolerance_us = 1000;  // JSON µs vs block ns / 1000, rounding
constexpr std::size_t kMaxAttachmentBytes = 1 << 20;   // calibration.json is about 4 kB

// ---------------------------------------------------------------------------------------
// libavformat's log: error-level messages go to the reader running on this thread.

thread_local std::string* g_log_sink = nullptr;

void log_callback(void* /*avcl*/, int level, const char* fmt, va_list args) {
  if (level > AV_LOG_ERROR || g_log_sink == nullptr || !g_log_sink->empty()) return;
  char line[512];
  va_list copy;
  va_copy(copy, args);
  std::vsnprintf(line, sizeof line, fmt, copy);
  va_end(copy);
  std::string s(line);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  *g_log_sink = s.empty() ? "libavformat error" : s;
}

void install_log_callback() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_callback(log_callback); });
}

// Routes libavformat's errors into `sink` for the lifetime of the guard.
class LogCapture {
 public:
  explicit LogCapture(std::string& sink) : previous_(g_log_sink) { g_log_sink = &sink; }
  ~LogCapture() { g_log_sink = previous_; }
  LogCapture(const LogCapture&) = delete;
  LogCapture& operator=(const LogCapture&) = delete;

 private:
  std::string* previous_;
};

std::string av_error_text(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

std::string fourcc_text(std::uint32_t tag) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((tag >> (8 * i)) & 0xff);
    s += (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

constexpr std::uint32_t fourcc(char a, char b, char c, char d) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(a)) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b)) << 8) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(c)) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(d)) << 24);
}

const char* tag_of(AVDictionary* dict, const char* key) {
  const AVDictionaryEntry* e = av_dict_get(dict, key, nullptr, 0);
  return e != nullptr ? e->value : nullptr;
}

// Memory input for open_bytes.
struct MemoryInput {
  std::string bytes;
  std::int64_t pos = 0;

  static int read(void* opaque, std::uint8_t* buf, int size) {
    auto* m = static_cast<MemoryInput*>(opaque);
    const std::int64_t left = static_cast<std::int64_t>(m->bytes.size()) - m->pos;
    if (left <= 0) return AVERROR_EOF;
    const int n = static_cast<int>(std::min<std::int64_t>(left, size));
    std::memcpy(buf, m->bytes.data() + m->pos, static_cast<std::size_t>(n));
    m->pos += n;
    return n;
  }
  static std::int64_t seek(void* opaque, std::int64_t offset, int whence) {
    auto* m = static_cast<MemoryInput*>(opaque);
    const auto size = static_cast<std::int64_t>(m->bytes.size());
    if ((whence & AVSEEK_SIZE) != 0) return size;
    std::int64_t target = 0;
    switch (whence & ~AVSEEK_FORCE) {
      case SEEK_SET: target = offset; break;
      case SEEK_CUR: target = m->pos + offset; break;
      case SEEK_END: target = size + offset; break;
      default: return AVERROR(EINVAL);
    }
    if (target < 0) return AVERROR(EINVAL);
    m->pos = target;
    return target;
  }
};

enum class Track { Colour = 0, Depth = 1, Ir = 2 };
constexpr std::array<const char*, 3> kTrackNames = {"COLOR", "DEPTH", "IR"};

enum class ColourFormat { None, Mjpg, Nv12, Yuy2, Bgra };

}  // namespace

// ---------------------------------------------------------------------------------------
// The reader

struct MkvReader::Impl {
  std::string name;                    // file path or the label of the bytes, for messages
  fs::path file;                       // empty for bytes
  std::unique_ptr<MemoryInput> memory;  // for bytes
  AVFormatContext* fmt = nullptr;
  AVIOContext* avio = nullptr;  // ours, for bytes
  AVPacket* packet = nullptr;
  bool pending = false;  // `packet` holds the first block of the next capture
  std::array<int, 3> stream{-1, -1, -1};
  std::array<std::int64_t, 3> sync_delay_us{0, 0, 0};
  ColourFormat colour_format = ColourFormat::None;
  std::int64_t period_us = 33333;
  MkvInfo info;
  std::int64_t next_index = 0;
  std::int64_t last_timestamp_us = 0;
  std::optional<Error> failed;  // a read failed: stays failed until rewind
  std::string log;              // libavformat's first error-level message
  std::vector<std::uint8_t> jpeg_scratch;

  ~Impl() { close(); }

  void close() {
    if (packet != nullptr) av_packet_free(&packet);
    if (fmt != nullptr) avformat_close_input(&fmt);
    if (avio != nullptr) {
      av_freep(&avio->buffer);
      avio_context_free(&avio);
    }
    pending = false;
  }

  Error error(std::string_view what) const { return make_error(name, ": ", what); }

  Status open_context();
  Status read_header();
  Result<bool> read_capture(MkvCapture& capture, bool decode);
  Status decode(Track track, const AVPacket& p, MkvCapture& capture);
};

Status MkvReader::Impl::open_context() {
  close();
  log.clear();
  LogCapture capture(log);
  fmt = avformat_alloc_context();
  if (fmt == nullptr) return error("out of memory opening the recording");
  if (memory) {
    memory->pos = 0;
    constexpr int kBuffer = 1 << 16;
    auto* buffer = static_cast<unsigned char*>(av_malloc(kBuffer));
    if (buffer == nullptr) return error("out of memory opening the recording");
    avio = avio_alloc_context(buffer, kBuffer, 0, memory.get(), &MemoryInput::read, nullptr, &MemoryInput::seek);
    if (avio == nullptr) {
      av_free(buffer);
      return error("out of memory opening the recording");
    }
    fmt->pb = avio;
    fmt->flags |= AVFMT_FLAG_CUSTOM_IO;
  }
  const AVInputFormat* matroska = av_find_input_format("matroska");
  const int rc = avformat_open_input(&fmt, memory ? "" : name.c_str(), matroska, nullptr);
  if (rc < 0) {
    fmt = nullptr;  // freed by avformat_open_input
    return error("not a readable Matroska recording (libavformat: " + av_error_text(rc) +
                 (log.empty() ? "" : ", " + log) + "; expected an Azure Kinect .mkv)");
  }
  if (!log.empty()) return error("truncated or corrupt Matroska header (libavformat: " + log + ")");
  packet = av_packet_alloc();
  if (packet == nullptr) return error("out of memory opening the recording");
  return {};
}

Status MkvReader::Impl::read_header() {
  MkvInfo& in = info;
  in.file = name;
  const AVRational us{1, 1000000};
  std::string calibration;
  std::string tracks_seen;
  for (unsigned i = 0; i < fmt->nb_streams; ++i) {
    const AVStream* s = fmt->streams[i];
    const AVCodecParameters* par = s->codecpar;
    if (par->codec_type == AVMEDIA_TYPE_ATTACHMENT) {
      const char* file_name = tag_of(s->metadata, "filename");
      const bool tagged = tag_of(s->metadata, "K4A_CALIBRATION_FILE") != nullptr;
      if (calibration.empty() && (tagged || (file_name != nullptr && std::string_view(file_name) == "calibration.json"))) {
        if (par->extradata == nullptr || par->extradata_size <= 0) {
          return error("the calibration.json attachment is empty (expected the device's calibration JSON)");
        }
        if (static_cast<std::size_t>(par->extradata_size) > kMaxAttachmentBytes) {
          return error("the calibration.json attachment has " + std::to_string(par->extradata_size) +
                       " bytes (expected at most 1 MiB)");
        }
        calibration.assign(reinterpret_cast<const char*>(par->extradata), static_cast<std::size_t>(par->extradata_size));
      }
      continue;
    }
    const char* title = tag_of(s->metadata, "title");
    const std::string t = title != nullptr ? title : "";
    if (!tracks_seen.empty()) tracks_seen += ", ";
    tracks_seen += t.empty() ? "(unnamed)" : t;
    int slot = -1;
    if (t == "COLOR") slot = static_cast<int>(Track::Colour);
    if (t == "DEPTH") slot = static_cast<int>(Track::Depth);
    if (t == "IR" || t == "DEPTH_IR") slot = static_cast<int>(Track::Ir);
    if (slot < 0) continue;  // IMU and custom tracks
    if (stream[static_cast<std::size_t>(slot)] >= 0) {
      return error(std::string("two ") + kTrackNames[static_cast<std::size_t>(slot)] + " tracks (expected one)");
    }
    if (par->codec_type != AVMEDIA_TYPE_VIDEO) {
      return error(std::string(kTrackNames[static_cast<std::size_t>(slot)]) + " track is not a video track (got " +
                   av_get_media_type_string(par->codec_type) + ")");
    }
    if (par->width <= 0 || par->height <= 0 || par->width > 8192 || par->height > 8192) {
      return error(std::string(kTrackNames[static_cast<std::size_t>(slot)]) + " track has an image size of " +
                   std::to_string(par->width) + " x " + std::to_string(par->height) + " (expected 1 to 8192 px a side)");
    }
    stream[static_cast<std::size_t>(slot)] = static_cast<int>(i);
    if (s->avg_frame_rate.num > 0 && s->avg_frame_rate.den > 0) {
      const double fps = av_q2d(s->avg_frame_rate);
      if (fps >= 1 && fps <= 120) in.nominal_fps = fps;
    }
    (void)us;
  }
  const int colour = stream[0], depth = stream[1], ir = stream[2];
  if (colour < 0 && depth < 0 && ir < 0) {
    return error("no COLOR, DEPTH or IR track (got tracks: " + (tracks_seen.empty() ? std::string("none") : tracks_seen) +
                 "; expected an Azure Kinect recording)");
  }
  auto tag = [&](const char* key, int preferred) -> const char* {
    if (preferred >= 0) {
      if (const char* v = tag_of(fmt->streams[preferred]->metadata, key)) return v;
    }
    if (const char* v = tag_of(fmt->metadata, key)) return v;
    for (unsigned i = 0; i < fmt->nb_streams; ++i) {
      if (const char* v = tag_of(fmt->streams[i]->metadata, key)) return v;
    }
    return nullptr;
  };
  auto integer_tag = [&](const char* key, std::int64_t& out) -> Status {
    const char* v = tag(key, -1);
    if (v == nullptr) return {};
    const std::optional<std::int64_t> n = detail::parse_int(v);
    if (!n || *n < -(std::int64_t{1} << 52) || *n > (std::int64_t{1} << 52)) {
      return error(std::string("tag ") + key + " is not an integer (got " + detail::quote(v) + ", expected nanoseconds)");
    }
    out = *n / 1000;
    return {};
  };
  if (Status s = integer_tag("K4A_START_OFFSET_NS", in.start_offset_us); !s) return s;
  if (Status s = integer_tag("K4A_DEPTH_DELAY_NS", in.depth_delay_us); !s) return s;
  if (const char* serial = tag("K4A_DEVICE_SERIAL_NUMBER", -1)) in.serial = serial;
  if (in.depth_delay_us > 0) sync_delay_us[0] = in.depth_delay_us;
  if (in.depth_delay_us < 0) sync_delay_us[1] = sync_delay_us[2] = -in.depth_delay_us;

  if (depth >= 0 || ir >= 0) {
    const char* mode = tag("K4A_DEPTH_MODE", depth >= 0 ? depth : ir);
    if (mode == nullptr) {
      return error("tag K4A_DEPTH_MODE is missing (expected NFOV_UNBINNED, NFOV_2X2BINNED, WFOV_UNBINNED, "
                   "WFOV_2X2BINNED or PASSIVE_IR with a DEPTH or IR track)");
    }
    const auto m = k4a_depth_mode_from_tag(mode);
    if (!m || *m == K4aDepthMode::Off) {
      return error(std::string("tag K4A_DEPTH_MODE is not a depth mode (got ") + detail::quote(mode) +
                   ", expected NFOV_UNBINNED, NFOV_2X2BINNED, WFOV_UNBINNED, WFOV_2X2BINNED or PASSIVE_IR)");
    }
    in.depth_mode = *m;
    const Eigen::Vector2i size = k4a_depth_size(*m);
    for (int slot : {1, 2}) {
      const int si = stream[static_cast<std::size_t>(slot)];
      if (si < 0) continue;
      const AVCodecParameters* par = fmt->streams[si]->codecpar;
      const char* track = kTrackNames[static_cast<std::size_t>(slot)];
      if (par->codec_id != AV_CODEC_ID_RAWVIDEO || par->codec_tag != fourcc('b', '1', '6', 'g')) {
        return error(std::string(track) + " track is not 16-bit depth (got codec " + avcodec_get_name(par->codec_id) +
                     ", FOURCC " + fourcc_text(par->codec_tag) + ", expected FOURCC b16g)");
      }
      if (par->width != size.x() || par->height != size.y()) {
        return error(std::string(track) + " track size does not match K4A_DEPTH_MODE " + mode + " (got " +
                     std::to_string(par->width) + " x " + std::to_string(par->height) + ", expected " +
                     std::to_string(size.x()) + " x " + std::to_string(size.y()) + ")");
      }
    }
    in.has_depth = depth >= 0 && *m != K4aDepthMode::PassiveIr;
    in.has_ir = ir >= 0;
    if (depth >= 0 && *m == K4aDepthMode::PassiveIr) {
      return error("a DEPTH track with K4A_DEPTH_MODE PASSIVE_IR (expected IR only in passive IR mode)");
    }
  }
  if (colour >= 0) {
    const AVCodecParameters* par = fmt->streams[colour]->codecpar;
    const std::uint32_t t = par->codec_tag;
    if (par->codec_id == AV_CODEC_ID_MJPEG) {
      colour_format = ColourFormat::Mjpg;
      in.colour_format = "MJPG";
    } else if (par->codec_id == AV_CODEC_ID_RAWVIDEO && (t == fourcc('N', 'V', '1', '2') || par->format == AV_PIX_FMT_NV12)) {
      colour_format = ColourFormat::Nv12;
      in.colour_format = "NV12";
    } else if (par->codec_id == AV_CODEC_ID_RAWVIDEO && (t == fourcc('Y', 'U', 'Y', '2') || par->format == AV_PIX_FMT_YUYV422)) {
      colour_format = ColourFormat::Yuy2;
      in.colour_format = "YUY2";
    } else if (par->codec_id == AV_CODEC_ID_RAWVIDEO && (t == fourcc('B', 'G', 'R', 'A') || par->format == AV_PIX_FMT_BGRA)) {
      colour_format = ColourFormat::Bgra;
      in.colour_format = "BGRA";
    } else {
      return error(std::string("COLOR track format is not supported (got codec ") + avcodec_get_name(par->codec_id) +
                   ", FOURCC " + fourcc_text(t) + ", expected MJPG, NV12, YUY2 or BGRA)");
    }
    if ((colour_format == ColourFormat::Nv12 || colour_format == ColourFormat::Yuy2) &&
        (par->width % 2 != 0 || par->height % 2 != 0)) {
      return error("COLOR track " + in.colour_format + " needs an even image size (got " + std::to_string(par->width) +
                   " x " + std::to_string(par->height) + ")");
    }
    in.colour_width = par->width;
    in.colour_height = par->height;
    in.has_colour = true;
    if (const char* m = tag("K4A_COLOR_MODE", colour)) in.colour_mode = m;
    if (!k4a_colour_resolution_of(par->width, par->height)) {
      return error("COLOR track size is not an Azure Kinect colour resolution (got " + std::to_string(par->width) +
                   " x " + std::to_string(par->height) +
                   ", expected 1280 x 720, 1920 x 1080, 2560 x 1440, 2048 x 1536, 3840 x 2160 or 4096 x 3072)");
    }
  }
  if (calibration.empty()) {
    return error("no calibration.json attachment (expected the attachment tagged K4A_CALIBRATION_FILE, which "
                 "the recorder writes: without it the cameras are unknown)");
  }
  Result<K4aCalibration> cal = parse_k4a_calibration(calibration, name + ": calibration.json attachment");
  if (!cal) return cal.error();
  in.calibration = *cal;
  in.calibration_json = std::move(calibration);
  period_us = static_cast<std::int64_t>(1e6 / in.nominal_fps);
  return {};
}

Status MkvReader::Impl::decode(Track track, const AVPacket& p, MkvCapture& c) {
  const auto slot = static_cast<std::size_t>(track);
  const AVCodecParameters* par = fmt->streams[stream[slot]]->codecpar;
  const int w = par->width, h = par->height;
  const std::string where = "capture " + std::to_string(c.index) + ": " + kTrackNames[slot] + " image";
  const auto bytes = static_cast<std::size_t>(p.size);
  auto wrong_size = [&](std::size_t expected) {
    return error(where + " has " + std::to_string(bytes) + " bytes (expected " + std::to_string(expected) + " for " +
                 std::to_string(w) + " x " + std::to_string(h) + "; truncated or corrupt)");
  };
  const auto W = static_cast<std::size_t>(w), H = static_cast<std::size_t>(h);
  if (track != Track::Colour) {
    if (bytes != W * H * 2) return wrong_size(W * H * 2);
    core::DepthImage16& out = track == Track::Depth ? c.depth : c.ir;
    out.resize(w, h);
    const std::uint8_t* in = p.data;
    for (std::size_t v = 0; v < H; ++v) {
      const std::uint8_t* row = in + v * W * 2;
      std::uint16_t* dst = out.mm.data() + v * W;
      for (std::size_t u = 0; u < W; ++u) {  // big-endian, mirrored
        dst[W - 1 - u] = static_cast<std::uint16_t>((row[2 * u] << 8) | row[2 * u + 1]);
      }
    }
    return {};
  }
  c.colour.resize(w, h);
  cv::Mat rgb(h, w, CV_8UC3, c.colour.rgb.data());
  cv::Mat converted;
  switch (colour_format) {
    case ColourFormat::Mjpg: {
      // The end-of-image marker, allowing padding after it: without it the JPEG is cut short.
      bool eoi = false;
      for (std::size_t k = bytes; k >= 2 && k + 64 >= bytes; --k) {
        if (p.data[k - 2] == 0xFF && p.data[k - 1] == 0xD9) {
          eoi = true;
          break;
        }
      }
      if (!eoi) return error(where + " is a JPEG without its end marker (truncated or corrupt)");
      const cv::Mat buf(1, p.size, CV_8UC1, const_cast<std::uint8_t*>(p.data));
      cv::Mat bgr;
      try {
        bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
      } catch (const cv::Exception& e) {
        return error(where + " is not a readable JPEG (" + e.what() + ")");
      }
      if (bgr.empty()) return error(where + " is not a readable JPEG (corrupt)");
      if (bgr.cols != w || bgr.rows != h) {
        return error(where + " is " + std::to_string(bgr.cols) + " x " + std::to_string(bgr.rows) + " (expected " +
                     std::to_string(w) + " x " + std::to_string(h) + ", the track's size)");
      }
      cv::cvtColor(bgr, converted, cv::COLOR_BGR2RGB);
      break;
    }
    case ColourFormat::Nv12: {
      if (bytes != W * H * 3 / 2) return wrong_size(W * H * 3 / 2);
      const cv::Mat yuv(h * 3 / 2, w, CV_8UC1, const_cast<std::uint8_t*>(p.data));
      cv::cvtColor(yuv, converted, cv::COLOR_YUV2RGB_NV12);
      break;
    }
    case ColourFormat::Yuy2: {
      if (bytes != W * H * 2) return wrong_size(W * H * 2);
      const cv::Mat yuv(h, w, CV_8UC2, const_cast<std::uint8_t*>(p.data));
      cv::cvtColor(yuv, converted, cv::COLOR_YUV2RGB_YUY2);
      break;
    }
    case ColourFormat::Bgra: {
      if (bytes != W * H * 4) return wrong_size(W * H * 4);
      const cv::Mat bgra(h, w, CV_8UC4, const_cast<std::uint8_t*>(p.data));
      cv::cvtColor(bgra, converted, cv::COLOR_BGRA2RGB);
      break;
    }
    case ColourFormat::None:
      return error(where + ": no colour format (internal)");
  }
  cv::flip(converted, rgb, 1);  // mirrored, as the Kinect v2 SDK's images
  return {};
}

Result<bool> MkvReader::Impl::read_capture(MkvCapture& c, bool decode_images) {
  LogCapture capture(log);
  c.colour.width = c.colour.height = 0;
  c.colour.rgb.clear();
  c.depth.width = c.depth.height = 0;
  c.depth.mm.clear();
  c.ir.width = c.ir.height = 0;
  c.ir.mm.clear();
  c.index = next_index;
  std::array<bool, 3> have{false, false, false};
  std::array<std::int64_t, 3> time_us{0, 0, 0};
  bool any = false;
  std::int64_t sync0 = 0;
  while (true) {
    if (!pending) {
      const int rc = av_read_frame(fmt, packet);
      if (rc == AVERROR_EOF) {
        if (!log.empty()) return error("truncated or corrupt after capture " + std::to_string(next_index - 1) +
                                       " (libavformat: " + log + ")");
        break;
      }
      if (rc < 0) {
        return error("cannot read capture " + std::to_string(next_index) + " (libavformat: " + av_error_text(rc) +
                     (log.empty() ? "" : ", " + log) + "; truncated or corrupt)");
      }
      if (!log.empty()) {
        const std::string msg = log;
        av_packet_unref(packet);
        return error("corrupt data at capture " + std::to_string(next_index) + " (libavformat: " + msg + ")");
      }
      pending = true;
    }
    int slot = -1;
    for (int k = 0; k < 3; ++k) {
      if (stream[static_cast<std::size_t>(k)] == packet->stream_index) slot = k;
    }
    if (slot < 0) {  // IMU, custom tracks
      av_packet_unref(packet);
      pending = false;
      continue;
    }
    const auto s = static_cast<std::size_t>(slot);
    if (packet->pts == AV_NOPTS_VALUE) {
      av_packet_unref(packet);
      pending = false;
      return error("capture " + std::to_string(next_index) + ": a " + kTrackNames[s] + " block has no timestamp");
    }
    const std::int64_t t = av_rescale_q(packet->pts, fmt->streams[packet->stream_index]->time_base, AVRational{1, 1000000});
    const std::int64_t sync = t - sync_delay_us[s];
    if (any && (have[s] || std::abs(sync - sync0) > period_us / 2)) break;  // the next capture's
    if (!any) sync0 = sync;
    any = true;
    have[s] = true;
    time_us[s] = t;
    if (decode_images) {
      const Status st = decode(static_cast<Track>(slot), *packet, c);
      if (!st) {
        av_packet_unref(packet);
        pending = false;
        return st.error();
      }
    }
    av_packet_unref(packet);
    pending = false;
  }
  if (!any) return false;
  const std::int64_t file_t = have[1] ? time_us[1] : have[2] ? time_us[2] : time_us[0] - sync_delay_us[0];
  c.timestamp_us = file_t + info.start_offset_us;
  if (next_index > 0 && c.timestamp_us <= last_timestamp_us) {
    return error("capture " + std::to_string(next_index) + ": time goes backwards (got " + std::to_string(c.timestamp_us) +
                 " µs, expected more than capture " + std::to_string(next_index - 1) + "'s " +
                 std::to_string(last_timestamp_us) + ")");
  }
  last_timestamp_us = c.timestamp_us;
  ++next_index;
  return true;
}

MkvReader::MkvReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MkvReader::MkvReader(MkvReader&&) noexcept = default;
MkvReader& MkvReader::operator=(MkvReader&&) noexcept = default;
MkvReader::~MkvReader() = default;

Result<MkvReader> MkvReader::open(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return make_error(file.string(), ": no such file");
  if (fs::is_directory(file, ec)) return make_error(file.string(), ": is a directory (expected an .mkv file)");
  auto impl = std::make_unique<Impl>();
  impl->name = file.string();
  impl->file = file;
  return open_impl(std::move(impl));
}

Result<MkvReader> MkvReader::open_bytes(std::string bytes, const std::string& name) {
  auto impl = std::make_unique<Impl>();
  impl->name = name;
  impl->memory = std::make_unique<MemoryInput>();
  impl->memory->bytes = std::move(bytes);
  return open_impl(std::move(impl));
}

Result<MkvReader> MkvReader::open_impl(std::unique_ptr<Impl> impl) {
  install_log_callback();
  const std::string name = impl->name;
  return detail::guarded(name, [&]() -> Result<MkvReader> {
    if (Status s = impl->open_context(); !s) return s.error();
    if (Status s = impl->read_header(); !s) return s.error();
    return MkvReader(std::move(impl));
  });
}

const MkvInfo& MkvReader::info() const { return impl_->info; }

Result<bool> MkvReader::next(MkvCapture& capture, bool decode) {
  if (!impl_) return make_error("MKV reader: used after being moved from");
  if (impl_->failed) return *impl_->failed;
  Result<bool> r = detail::guarded(impl_->name, [&]() -> Result<bool> { return impl_->read_capture(capture, decode); });
  if (!r) impl_->failed = r.error();
  return r;
}

Status MkvReader::rewind() {
  if (!impl_) return make_error("MKV reader: used after being moved from");
  return detail::guarded(impl_->name, [&]() -> Status {
    impl_->failed.reset();
    impl_->next_index = 0;
    impl_->last_timestamp_us = 0;
    const MkvInfo keep = impl_->info;
    if (Status s = impl_->open_context(); !s) {
      impl_->failed = s.error();
      return s;
    }
    impl_->info = keep;
    return {};
  });
}

// ---------------------------------------------------------------------------------------
// Paths

bool is_mkv_path(const fs::path& input) {
  std::string ext = input.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext == ".mkv";
}

fs::path find_bodies_beside(const fs::path& mkv) {
  const fs::path dir = mkv.parent_path();
  const std::string stem = mkv.stem().string();
  std::error_code ec;
  for (const std::string& n : {stem + ".json", stem + "_bodies.json", stem + "_body_tracking.json",
                               std::string("body_tracking.json")}) {
    const fs::path p = dir / n;
    if (fs::is_regular_file(p, ec)) return p;
  }
  return {};
}

// ---------------------------------------------------------------------------------------
// FrameSource

namespace {

// The capture each body frame belongs to: every body frame on a capture's depth time.
Result<core::BodyStream> align_bodies(const core::BodyStream& json, const fs::path& json_file,
                                      const std::vector<std::int64_t>& times, const std::string& mkv) {
  core::BodyStream out;
  out.source = json.source;
  out.nominal_fps = json.nominal_fps;
  out.frames.resize(times.size());
  for (std::size_t i = 0; i < times.size(); ++i) out.frames[i].timestamp_us = times[i];
  std::size_t c = 0;
  for (std::size_t f = 0; f < json.frames.size(); ++f) {
    const std::int64_t t = json.frames[f].timestamp_us;
    while (c < times.size() && times[c] < t - kBodyMatchTolerance_us) ++c;
    if (c == times.size() || std::abs(times[c] - t) > kBodyMatchTolerance_us) {
      const std::string range = times.empty() ? std::string("none")
                                              : std::to_string(times.front()) + " to " + std::to_string(times.back()) + " µs";
      return make_error(json_file.string(), ": frame ", std::to_string(f), " (timestamp_usec ", std::to_string(t),
                        ") falls on no capture of ", mkv, " (captures ", range,
                        "; expected the body-tracking JSON made from this recording)");
    }
    out.frames[c].bodies = json.frames[f].bodies;
    ++c;
  }
  return out;
}

class MkvSource final : public FrameSource {
 public:
  MkvSource(MkvReader reader, core::BodyStream bodies, SourceInfo info)
      : reader_(std::move(reader)), bodies_(std::move(bodies)), info_(std::move(info)) {}

  const SourceInfo& info() const override { return info_; }
  std::optional<core::BodyStream> body_stream() const override { return bodies_; }

  Result<bool> next(core::SensorFrame& frame) override {
    // Decode into the caller's storage: swap it in, swap the images back out.
    std::swap(capture_.colour, frame.colour);
    std::swap(capture_.depth, frame.depth);
    Result<bool> more = reader_.next(capture_, true);
    std::swap(capture_.colour, frame.colour);
    std::swap(capture_.depth, frame.depth);
    if (!more) return more.error();
    if (!*more) return false;
    const auto i = static_cast<std::size_t>(capture_.index);
    if (i >= bodies_.frames.size() || bodies_.frames[i].timestamp_us != capture_.timestamp_us) {
      return make_error(info_.source, ": capture ", std::to_string(capture_.index),
                        " differs from the one read at open (file changed while open?)");
    }
    frame.index = capture_.index;
    frame.bodies = bodies_.frames[i];
    frame.body_index.width = frame.body_index.height = 0;
    frame.body_index.index.clear();
    frame.body_slot.clear();
    return true;
  }

  Status rewind() override { return reader_.rewind(); }

 private:
  MkvReader reader_;
  core::BodyStream bodies_;
  SourceInfo info_;
  MkvCapture capture_;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> open_mkv_source(const fs::path& mkv, const fs::path& bodies_json) {
  Result<MkvReader> reader = MkvReader::open(mkv);
  if (!reader) return reader.error();
  const MkvInfo& m = reader->info();
  SourceInfo info;
  info.source = mkv.string() + " (Azure Kinect recording, " + std::string(k4a_depth_mode_name(m.depth_mode)) +
                (m.has_colour ? ", " + m.colour_format + " " + std::to_string(m.colour_width) + "x" +
                                    std::to_string(m.colour_height)
                              : std::string()) +
                ")";
  info.nominal_fps = m.nominal_fps;
  info.has_depth = m.has_depth;
  info.has_colour = m.has_colour;
  info.has_body_index = false;
  if (m.has_depth || m.has_ir) {
    Result<core::CameraModel> d = k4a_depth_camera(m.calibration, m.depth_mode);
    if (!d) return make_error(mkv.string(), ": ", d.error().message);
    info.depth_camera = *d;
  }
  if (m.has_colour) {
    Result<core::CameraModel> c =
        k4a_colour_camera(m.calibration, *k4a_colour_resolution_of(m.colour_width, m.colour_height));
    if (!c) return make_error(mkv.string(), ": ", c.error().message);
    info.colour_camera = *c;
  }
  // Every capture's time, without decoding: the frame count, and where the bodies go.
  std::vector<std::int64_t> times;
  MkvCapture capture;
  while (true) {
    Result<bool> more = reader->next(capture, false);
    if (!more) return more.error();
    if (!*more) break;
    times.push_back(capture.timestamp_us);
  }
  if (Status s = reader->rewind(); !s) return s.error();
  info.frame_count = static_cast<std::int64_t>(times.size());
  const fs::path json = bodies_json.empty() ? find_bodies_beside(mkv) : bodies_json;
  core::BodyStream bodies;
  if (json.empty()) {
    bodies.source = info.source;
    bodies.nominal_fps = info.nominal_fps;
    bodies.frames.resize(times.size());
    for (std::size_t i = 0; i < times.size(); ++i) bodies.frames[i].timestamp_us = times[i];
  } else {
    Result<core::BodyStream> read = read_k4abt_json(json);
    if (!read) return read.error();
    Result<core::BodyStream> aligned = align_bodies(*read, json, times, mkv.string());
    if (!aligned) return aligned.error();
    bodies = std::move(*aligned);
    bodies.source = info.source + " with bodies from " + json.string();
    info.source = bodies.source;
  }
  bodies.nominal_fps = info.nominal_fps;
  // No body index in the file: estimated from depth and the skeleton (io/depth_silhouette.hpp).
  return with_body_index_from_depth(
      std::make_unique<MkvSource>(std::move(*reader), std::move(bodies), std::move(info)));
}

Result<std::unique_ptr<FrameSource>> open_source(const fs::path& input, const fs::path& bodies_json) {
  if (bodies_json.empty()) return open_source(input);
  if (!is_mkv_path(input)) {
    return make_error(bodies_json.string(), ": a body-tracking JSON is only read with an Azure Kinect .mkv (got input ",
                      input.string(), ")");
  }
  return open_mkv_source(input, bodies_json);
}

}  // namespace anatomirror::io
