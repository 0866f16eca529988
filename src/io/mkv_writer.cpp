// Azure Kinect recordings written with libavformat's Matroska muxer (io/mkv_writer.hpp): the
// k4arecorder's tracks (COLOR MJPEG, DEPTH and IR 16-bit big-endian b16g), its tags and the
// calibration.json attachment (the SDK's record/internal/matroska_write.cpp lays them out so);
// the calibration of camera models as the SDK's calibration.json; the offline processor's JSON.
//
// Differences from the recorder's files: libavformat writes colour as V_MJPEG (the recorder:
// V_MS/VFW/FOURCC with MJPG; depth and IR are V_MS/VFW/FOURCC b16g in both), and it keeps
// block times in ms (see the header).

#include "anatomirror/io/mkv_writer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/avutil.h>
}

#include "io/azure_joints.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;

// k4a_camera_calibration_mode_info_t (the SDK's mode_specific_calibration.c), as
// k4a_calibration.cpp reads them: binned size, crop, output size.
struct ModeInfo {
  int binned_w, binned_h, crop_x, crop_y, out_w, out_h;
};

ModeInfo depth_info(K4aDepthMode mode) {
  switch (mode) {
    case K4aDepthMode::Nfov2x2Binned: return {512, 512, 96, 90, 320, 288};
    case K4aDepthMode::NfovUnbinned: return {1024, 1024, 192, 180, 640, 576};
    case K4aDepthMode::Wfov2x2Binned: return {512, 512, 0, 0, 512, 512};
    case K4aDepthMode::WfovUnbinned:
    case K4aDepthMode::PassiveIr: return {1024, 1024, 0, 0, 1024, 1024};
    case K4aDepthMode::Off: break;
  }
  return {0, 0, 0, 0, 0, 0};
}

ModeInfo colour_info(K4aColourResolution r) {
  switch (r) {
    case K4aColourResolution::R720p: return {1280, 960, 0, 120, 1280, 720};
    case K4aColourResolution::R1080p: return {1920, 1440, 0, 180, 1920, 1080};
    case K4aColourResolution::R1440p: return {2560, 1920, 0, 240, 2560, 1440};
    case K4aColourResolution::R1536p: return {2048, 1536, 0, 0, 2048, 1536};
    case K4aColourResolution::R2160p: return {3840, 2880, 0, 360, 3840, 2160};
    case K4aColourResolution::R3072p: return {4096, 3072, 0, 0, 4096, 3072};
    case K4aColourResolution::Off: break;
  }
  return {0, 0, 0, 0, 0, 0};
}

std::string colour_mode_tag(K4aColourResolution r) {
  switch (r) {
    case K4aColourResolution::R720p: return "MJPG_720P";
    case K4aColourResolution::R1080p: return "MJPG_1080P";
    case K4aColourResolution::R1440p: return "MJPG_1440P";
    case K4aColourResolution::R1536p: return "MJPG_1536P";
    case K4aColourResolution::R2160p: return "MJPG_2160P";
    case K4aColourResolution::R3072p: return "MJPG_3072P";
    case K4aColourResolution::Off: break;
  }
  return "OFF";
}

const Eigen::Matrix3d kF = Eigen::Vector3d(-1, -1, 1).asDiagonal();  // R_DA, its own inverse

// One camera of calibration.json: the inverse of k4a_calibration.cpp's mode_camera.
nlohmann::json camera_json(const core::CameraModel& c, const ModeInfo& m, int sensor_w, int sensor_h,
                           const char* location, const char* purpose, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  const double cx_A = (m.out_w - 1) - c.cx;  // un-mirrored, pixel-centred
  const double cx_n = (cx_A + m.crop_x + 0.5) / m.binned_w;
  const double cy_n = (c.cy + m.crop_y + 0.5) / m.binned_h;
  const core::BrownConrady& d = c.distortion;
  // ModelParameters: cx, cy, fx, fy, k1–k6, codx, cody, p2, p1 (the SDK's order); mirrored x
  // negates codx and p2.
  nlohmann::json params = nlohmann::json::array(
      {cx_n, cy_n, c.fx / m.binned_w, c.fy / m.binned_h, d.k1, d.k2, d.k3, d.k4, d.k5, d.k6, -d.codx, d.cody, -d.p2, d.p1});
  nlohmann::json rotation = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) rotation.push_back(R(i, k));
  }
  return {{"Intrinsics", {{"ModelParameterCount", 14},
                          {"ModelType", "CALIBRATION_LensDistortionModelBrownConrady"},
                          {"ModelParameters", params}}},
          {"Location", location},
          {"Purpose", purpose},
          {"MetricRadius", d.max_radius},
          {"Rt", {{"Rotation", rotation}, {"Translation", {t.x(), t.y(), t.z()}}}},
          {"SensorHeight", sensor_h},
          {"SensorWidth", sensor_w},
          {"Shutter", "CALIBRATION_ShutterTypeUndefined"},
          {"ThermalAdjustmentParams", {{"Params", std::vector<double>(24, 0.0)}}}};
}

std::string av_error_text(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

constexpr std::uint32_t kB16g = static_cast<std::uint32_t>('b') | (static_cast<std::uint32_t>('1') << 8) |
                                (static_cast<std::uint32_t>('6') << 16) | (static_cast<std::uint32_t>('g') << 24);

}  // namespace

Status MkvWriterOptions::validate() const {
  if (depth_mode == K4aDepthMode::Off && colour == K4aColourResolution::Off) {
    return make_error("MkvWriterOptions: depth_mode and colour are both Off. Violated constraint: at least one track");
  }
  if (depth_mode == K4aDepthMode::PassiveIr) {
    return make_error("MkvWriterOptions::depth_mode = PASSIVE_IR. Violated constraint: a depth mode (the writer writes DEPTH)");
  }
  if (!(jpeg_quality >= 1 && jpeg_quality <= 100)) {
    return make_error("MkvWriterOptions::jpeg_quality = ", jpeg_quality, ". Violated constraint: 1 <= jpeg_quality <= 100");
  }
  if (fps != 5.0 && fps != 15.0 && fps != 30.0) {
    return make_error("MkvWriterOptions::fps = ", fps, ". Violated constraint: 5, 15 or 30 (k4a_fps_t)");
  }
  if (start_offset_us < 0) {
    return make_error("MkvWriterOptions::start_offset_us = ", start_offset_us, ". Violated constraint: >= 0");
  }
  Result<K4aCalibration> cal = parse_k4a_calibration(calibration_json, "MkvWriterOptions::calibration_json");
  if (!cal) return cal.error();
  return {};
}

Result<std::string> k4a_calibration_json(const core::CameraModel& depth, K4aDepthMode mode,
                                         const core::CameraModel& colour, K4aColourResolution resolution) {
  const ModeInfo dm = depth_info(mode), cm = colour_info(resolution);
  if (mode == K4aDepthMode::Off || depth.width != dm.out_w || depth.height != dm.out_h) {
    return make_error("k4a calibration: depth camera is ", depth.width, " x ", depth.height, " px (expected ", dm.out_w,
                      " x ", dm.out_h, " for depth mode ", k4a_depth_mode_name(mode), ")");
  }
  if (resolution == K4aColourResolution::Off || colour.width != cm.out_w || colour.height != cm.out_h) {
    return make_error("k4a calibration: colour camera is ", colour.width, " x ", colour.height, " px (expected ",
                      cm.out_w, " x ", cm.out_h, " for its colour resolution)");
  }
  if (!depth.R_KD.isIdentity(1e-12) || !depth.t_KD.isZero(1e-12)) {
    return make_error("k4a calibration: the depth camera has extrinsics (expected R_KD identity, t_KD zero: the depth "
                      "camera is the calibration's reference)");
  }
  // p_colour_A = R · p_depth_A + t with R = F·R_KD·F, t = F·t_KD (the reader's inverse).
  const Eigen::Matrix3d R = kF * colour.R_KD * kF;
  const Eigen::Vector3d t = kF * colour.t_KD;
  nlohmann::json doc;
  doc["CalibrationInformation"]["Cameras"] = nlohmann::json::array(
      {camera_json(depth, dm, 1024, 1024, "CALIBRATION_CameraLocationD0", "CALIBRATION_CameraPurposeDepth",
                   Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()),
       camera_json(colour, cm, 4096, 3072, "CALIBRATION_CameraLocationPV0", "CALIBRATION_CameraPurposePhotoVideo", R, t)});
  doc["CalibrationInformation"]["Metadata"] = {{"SerialId", "virtual"}, {"Version", {{"Major", 1}, {"Minor", 2}}}};
  return doc.dump(1, '\t');
}

std::optional<K4aDepthPadding> k4a_depth_padding(int width, int height) {
  for (K4aDepthMode m : {K4aDepthMode::Nfov2x2Binned, K4aDepthMode::Wfov2x2Binned, K4aDepthMode::NfovUnbinned,
                         K4aDepthMode::WfovUnbinned}) {
    const ModeInfo i = depth_info(m);
    if (width > 0 && height > 0 && width <= i.out_w && height <= i.out_h) {
      return K4aDepthPadding{m, (i.out_w - width) / 2, (i.out_h - height) / 2};
    }
  }
  return std::nullopt;
}

core::CameraModel padded_camera(const core::CameraModel& camera, const K4aDepthPadding& padding) {
  const ModeInfo i = depth_info(padding.mode);
  core::CameraModel c = camera;
  // The image is mirrored, so padding.left columns are added on the mirrored image's left too.
  c.cx += padding.left;
  c.cy += padding.top;
  c.width = i.out_w;
  c.height = i.out_h;
  return c;
}

// ---------------------------------------------------------------------------------------
// The writer

struct MkvWriter::Impl {
  fs::path file, partial;
  MkvWriterOptions options;
  AVFormatContext* out = nullptr;
  AVStream* colour = nullptr;
  AVStream* depth = nullptr;
  AVStream* ir = nullptr;
  bool finished = false;
  std::int64_t written = 0;
  std::int64_t last_us = -1;
  std::vector<std::uint8_t> bytes;

  ~Impl() {
    close();
    if (!finished) {
      std::error_code ec;
      fs::remove(partial, ec);
    }
  }
  void close() {
    if (out != nullptr) {
      if (out->pb != nullptr) avio_closep(&out->pb);
      avformat_free_context(out);
      out = nullptr;
    }
  }
  Error error(const std::string& what) const { return make_error(file.string(), ": ", what); }

  Status packet(AVStream* s, const std::uint8_t* data, std::size_t size, std::int64_t t_us) {
    AVPacket* p = av_packet_alloc();
    if (p == nullptr) return error("out of memory");
    int rc = av_new_packet(p, static_cast<int>(size));
    if (rc >= 0) {
      std::copy(data, data + size, p->data);
      p->stream_index = s->index;
      p->pts = p->dts = av_rescale_q(t_us - options.start_offset_us, AVRational{1, 1000000}, s->time_base);
      p->duration = av_rescale_q(static_cast<std::int64_t>(1e6 / options.fps), AVRational{1, 1000000}, s->time_base);
      p->flags |= AV_PKT_FLAG_KEY;
      rc = av_interleaved_write_frame(out, p);
    }
    av_packet_free(&p);
    if (rc < 0) return error("cannot write capture " + std::to_string(written) + " (libavformat: " + av_error_text(rc) + ")");
    return {};
  }

  Status write_16(AVStream* s, const core::DepthImage16& img, const char* track, std::int64_t t_us) {
    const AVCodecParameters* par = s->codecpar;
    if (img.width != par->width || img.height != par->height || img.mm.size() != static_cast<std::size_t>(img.width) * img.height) {
      return error("capture " + std::to_string(written) + ": " + track + " image is " + std::to_string(img.width) + " x " +
                   std::to_string(img.height) + " (expected " + std::to_string(par->width) + " x " +
                   std::to_string(par->height) + ", the depth mode's size)");
    }
    const auto W = static_cast<std::size_t>(img.width), H = static_cast<std::size_t>(img.height);
    bytes.resize(W * H * 2);
    for (std::size_t v = 0; v < H; ++v) {
      const std::uint16_t* row = img.mm.data() + v * W;
      std::uint8_t* dst = bytes.data() + v * W * 2;
      for (std::size_t u = 0; u < W; ++u) {  // un-mirrored, big-endian
        const std::uint16_t x = row[W - 1 - u];
        dst[2 * u] = static_cast<std::uint8_t>(x >> 8);
        dst[2 * u + 1] = static_cast<std::uint8_t>(x & 0xff);
      }
    }
    return packet(s, bytes.data(), bytes.size(), t_us);
  }
};

MkvWriter::MkvWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MkvWriter::MkvWriter(MkvWriter&&) noexcept = default;
MkvWriter& MkvWriter::operator=(MkvWriter&&) noexcept = default;
MkvWriter::~MkvWriter() = default;

Result<MkvWriter> MkvWriter::open(const fs::path& file, const MkvWriterOptions& options) {
  if (Status s = options.validate(); !s) return make_error(file.string(), ": ", s.error().message);
  auto impl = std::make_unique<Impl>();
  impl->file = file;
  impl->partial = file.string() + ".partial";
  impl->options = options;
  Impl& m = *impl;
  int rc = avformat_alloc_output_context2(&m.out, nullptr, "matroska", m.partial.c_str());
  if (rc < 0 || m.out == nullptr) return m.error("cannot start a Matroska file (libavformat: " + av_error_text(rc) + ")");
  const AVRational rate{static_cast<int>(options.fps), 1};
  auto video = [&](const char* title, AVCodecID codec, int w, int h, std::uint32_t tag) {
    AVStream* s = avformat_new_stream(m.out, nullptr);
    if (s == nullptr) return s;
    s->codecpar->codec_type = AVMEDIA_TYPE_VIDEO;
    s->codecpar->codec_id = codec;
    s->codecpar->codec_tag = tag;
    s->codecpar->width = w;
    s->codecpar->height = h;
    if (codec == AV_CODEC_ID_RAWVIDEO) s->codecpar->format = AV_PIX_FMT_GRAY16BE;
    s->time_base = AVRational{1, 1000000};
    s->avg_frame_rate = rate;
    av_dict_set(&s->metadata, "title", title, 0);
    return s;
  };
  if (options.colour != K4aColourResolution::Off) {
    const ModeInfo c = colour_info(options.colour);
    m.colour = video("COLOR", AV_CODEC_ID_MJPEG, c.out_w, c.out_h, 0);
    if (m.colour == nullptr) return m.error("out of memory");
    av_dict_set(&m.colour->metadata, "K4A_COLOR_TRACK", "1", 0);
  }
  if (options.depth_mode != K4aDepthMode::Off) {
    const ModeInfo d = depth_info(options.depth_mode);
    m.depth = video("DEPTH", AV_CODEC_ID_RAWVIDEO, d.out_w, d.out_h, kB16g);
    if (m.depth == nullptr) return m.error("out of memory");
    av_dict_set(&m.depth->metadata, "K4A_DEPTH_TRACK", "1", 0);
    if (options.ir) {
      m.ir = video("IR", AV_CODEC_ID_RAWVIDEO, d.out_w, d.out_h, kB16g);
      if (m.ir == nullptr) return m.error("out of memory");
      av_dict_set(&m.ir->metadata, "K4A_IR_TRACK", "1", 0);
    }
  }
  AVStream* att = avformat_new_stream(m.out, nullptr);
  if (att == nullptr) return m.error("out of memory");
  att->codecpar->codec_type = AVMEDIA_TYPE_ATTACHMENT;
  att->codecpar->codec_id = AV_CODEC_ID_BIN_DATA;
  const std::string& cal = options.calibration_json;
  att->codecpar->extradata = static_cast<std::uint8_t*>(av_mallocz(cal.size() + AV_INPUT_BUFFER_PADDING_SIZE));
  if (att->codecpar->extradata == nullptr) return m.error("out of memory");
  std::copy(cal.begin(), cal.end(), att->codecpar->extradata);
  att->codecpar->extradata_size = static_cast<int>(cal.size());
  av_dict_set(&att->metadata, "filename", "calibration.json", 0);
  av_dict_set(&att->metadata, "mimetype", "application/octet-stream", 0);
  av_dict_set(&att->metadata, "K4A_CALIBRATION_FILE", "calibration.json", 0);
  AVDictionary*& tags = m.out->metadata;
  av_dict_set(&tags, "K4A_DEPTH_MODE", std::string(k4a_depth_mode_name(options.depth_mode)).c_str(), 0);
  av_dict_set(&tags, "K4A_COLOR_MODE", colour_mode_tag(options.colour).c_str(), 0);
  av_dict_set(&tags, "K4A_IR_MODE", options.ir && options.depth_mode != K4aDepthMode::Off ? "ACTIVE" : "OFF", 0);
  av_dict_set(&tags, "K4A_DEPTH_DELAY_NS", "0", 0);
  av_dict_set(&tags, "K4A_START_OFFSET_NS", std::to_string(options.start_offset_us * 1000).c_str(), 0);
  av_dict_set(&tags, "K4A_DEVICE_SERIAL_NUMBER", options.serial.c_str(), 0);
  av_dict_set(&tags, "K4A_COLOR_FIRMWARE_VERSION", "virtual", 0);
  av_dict_set(&tags, "K4A_DEPTH_FIRMWARE_VERSION", "virtual", 0);
  rc = avio_open(&m.out->pb, m.partial.c_str(), AVIO_FLAG_WRITE);
  if (rc < 0) return m.error("cannot create " + m.partial.string() + " (" + av_error_text(rc) + ")");
  // Raw 16-bit images as V_MS/VFW/FOURCC with a BITMAPINFOHEADER, as the recorder writes them.
  AVDictionary* mux = nullptr;
  av_dict_set(&mux, "allow_raw_vfw", "1", 0);
  rc = avformat_init_output(m.out, &mux);
  av_dict_free(&mux);
  if (rc < 0) return m.error("cannot start the Matroska header (libavformat: " + av_error_text(rc) + ")");
  // init_output clears a rawvideo FOURCC it has no table entry for; the header needs b16g.
  for (AVStream* s : {m.depth, m.ir}) {
    if (s != nullptr) s->codecpar->codec_tag = kB16g;
  }
  rc = avformat_write_header(m.out, nullptr);
  if (rc < 0) return m.error("cannot write the Matroska header (libavformat: " + av_error_text(rc) + ")");
  return MkvWriter(std::move(impl));
}

Status MkvWriter::write(const MkvCapture& c) {
  if (!impl_) return make_error("MKV writer: used after being moved from");
  Impl& m = *impl_;
  if (m.finished) return m.error("write after finish");
  if (c.timestamp_us < m.options.start_offset_us || c.timestamp_us <= m.last_us) {
    return m.error("capture " + std::to_string(m.written) + ": timestamp " + std::to_string(c.timestamp_us) +
                   " µs (expected at least the start offset " + std::to_string(m.options.start_offset_us) +
                   " and more than the last capture's " + std::to_string(m.last_us) + ")");
  }
  if (m.colour != nullptr) {
    const AVCodecParameters* par = m.colour->codecpar;
    if (c.colour.width != par->width || c.colour.height != par->height ||
        c.colour.rgb.size() != static_cast<std::size_t>(c.colour.width) * c.colour.height * 3) {
      return m.error("capture " + std::to_string(m.written) + ": colour image is " + std::to_string(c.colour.width) + " x " +
                     std::to_string(c.colour.height) + " (expected " + std::to_string(par->width) + " x " +
                     std::to_string(par->height) + ", the colour resolution)");
    }
    const cv::Mat rgb(c.colour.height, c.colour.width, CV_8UC3, const_cast<std::uint8_t*>(c.colour.rgb.data()));
    cv::Mat bgr, flipped;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    cv::flip(bgr, flipped, 1);  // un-mirrored, as the device sees
    std::vector<std::uint8_t> jpeg;
    if (!cv::imencode(".jpg", flipped, jpeg, {cv::IMWRITE_JPEG_QUALITY, m.options.jpeg_quality})) {
      return m.error("capture " + std::to_string(m.written) + ": cannot encode the colour image as JPEG");
    }
    if (Status s = m.packet(m.colour, jpeg.data(), jpeg.size(), c.timestamp_us); !s) return s;
  }
  if (m.depth != nullptr) {
    if (Status s = m.write_16(m.depth, c.depth, "depth", c.timestamp_us); !s) return s;
  }
  if (m.ir != nullptr) {
    if (Status s = m.write_16(m.ir, c.ir, "IR", c.timestamp_us); !s) return s;
  }
  m.last_us = c.timestamp_us;
  ++m.written;
  return {};
}

Status MkvWriter::finish() {
  if (!impl_) return make_error("MKV writer: used after being moved from");
  Impl& m = *impl_;
  if (m.finished) return {};
  const int rc = av_write_trailer(m.out);
  if (rc < 0) return m.error("cannot finish the Matroska file (libavformat: " + av_error_text(rc) + ")");
  m.close();
  std::error_code ec;
  fs::rename(m.partial, m.file, ec);
  if (ec) return m.error("cannot rename " + m.partial.string() + " into place: " + ec.message());
  m.finished = true;
  return {};
}

std::int64_t MkvWriter::captures_written() const { return impl_ ? impl_->written : 0; }

// ---------------------------------------------------------------------------------------
// The offline processor's JSON

std::string k4abt_json(const core::BodyStream& stream) {
  using J = core::JointId;
  nlohmann::json doc;
  doc["k4abt_sdk_version"] = "1.1.2";
  doc["source_file"] = stream.source;
  doc["start_offset_usec"] = 0;
  doc["joint_names"] = nlohmann::json::array();
  for (std::string_view n : detail::kAzureJointNames) doc["joint_names"].push_back(std::string(n));
  doc["frames"] = nlohmann::json::array();
  std::int64_t frame_id = 0;
  for (const core::BodyFrame& f : stream.frames) {
    nlohmann::json frame;
    frame["timestamp_usec"] = f.timestamp_us;
    frame["frame_id"] = frame_id++;
    frame["num_bodies"] = f.bodies.size();
    frame["bodies"] = nlohmann::json::array();
    for (const core::Body& b : f.bodies) {
      std::array<Eigen::Vector3d, detail::kAzureJointCount> p_D;
      auto at = [&](J j) { return b[j].p_D; };
      for (const detail::AzureSource& s : detail::kAzureMapping) {
        if (s.b.empty()) p_D[static_cast<std::size_t>(*detail::azure_joint_index(s.a))] = at(s.kinect);
      }
      // Clavicles either side of SpineShoulder toward the shoulders: their midpoint is it.
      const Eigen::Vector3d half_shoulders = 0.5 * (at(J::ShoulderLeft) - at(J::ShoulderRight));
      const Eigen::Vector3d spine_shoulder = at(J::SpineShoulder);
      auto set = [&](const char* name, const Eigen::Vector3d& p) {
        p_D[static_cast<std::size_t>(*detail::azure_joint_index(name))] = p;
      };
      set("CLAVICLE_LEFT", spine_shoulder + 0.2 * half_shoulders);
      set("CLAVICLE_RIGHT", spine_shoulder - 0.2 * half_shoulders);
      set("SPINE_CHEST", 0.5 * (at(J::SpineMid) + spine_shoulder));
      const Eigen::Vector3d head = at(J::Head);
      const Eigen::Vector3d side = half_shoulders.normalized();
      const Eigen::Vector3d up = (head - at(J::Neck)).normalized();
      const Eigen::Vector3d front = side.cross(up).normalized();  // toward the sensor for a facing person
      set("NOSE", head + 0.09 * front);
      set("EYE_LEFT", head + 0.03 * side + 0.07 * front + 0.03 * up);
      set("EYE_RIGHT", head - 0.03 * side + 0.07 * front + 0.03 * up);
      set("EAR_LEFT", head + 0.075 * side);
      set("EAR_RIGHT", head - 0.075 * side);
      nlohmann::json positions = nlohmann::json::array(), orientations = nlohmann::json::array();
      for (const Eigen::Vector3d& p : p_D) {
        const Eigen::Vector3d p_A = kF * p * 1000.0;  // m in D → mm in A
        positions.push_back({p_A.x(), p_A.y(), p_A.z()});
        orientations.push_back({1.0, 0.0, 0.0, 0.0});
      }
      frame["bodies"].push_back({{"body_id", static_cast<std::int64_t>(b.id & 0x7fffffffffffffffULL)},
                                 {"joint_positions", positions},
                                 {"joint_orientations", orientations}});
    }
    doc["frames"].push_back(std::move(frame));
  }
  return doc.dump();
}

}  // namespace anatomirror::io
