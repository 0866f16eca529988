// The anatomirror recording folder (docs/formats.md): manifest.json says what the folder
// holds and in which units and frame; bodies.csv holds one row per body per frame, and one
// row with an empty body_id for a frame with nobody in view, so empty frames survive a round
// trip. Doubles are written as the shortest text that reads back to the same bits
// (std::to_chars), so read_recording(write_recording(s)) reproduces positions exactly.
// Version 2 adds image streams to the manifest; their frames are read and written in
// frame_source.cpp, which shares the manifest and bodies.csv code here (recording_format.hpp).

#include "anatomirror/io/recording.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "anatomirror/io/json_limits.hpp"
#include "io/recording_format.hpp"
#include "io/text.hpp"

#ifndef ANATOMIRROR_VERSION
#define ANATOMIRROR_VERSION "unknown"
#endif

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using detail::kBodiesName;
using detail::kManifestName;
using detail::Record;
using detail::RecordingManifest;
using Manifest = detail::RecordingManifest;
using nlohmann::json;
using nlohmann::ordered_json;

constexpr std::string_view kFormatName = "anatomirror-recording";
constexpr std::string_view kFrameDescription =
    "Kinect v2 camera space: +x toward a facing person's right, +y up, +z away from the sensor";
// The placeholder of a per-frame file pattern: the frame index, zero-padded to six digits.
constexpr std::string_view kFramePlaceholder = "%06d";
// Image sides beyond this are not sensor frames (Kinect v2 colour is 1920 wide).
constexpr int kMaxImageSide = 16384;

// Per joint: position (m), orientation w x y z, tracking state code.
constexpr std::array<std::string_view, 8> kJointColumns = {"x",  "y",  "z",  "qw",
                                                           "qx", "qy", "qz", "state"};
constexpr std::size_t kLeadColumns = 3;  // frame, timestamp_us, body_id
constexpr std::size_t kColumnCount = kLeadColumns + core::kJointCount * kJointColumns.size();

std::vector<std::string> bodies_header() {
  std::vector<std::string> h = {"frame", "timestamp_us", "body_id"};
  for (int j = 0; j < core::kJointCount; ++j) {
    const std::string name(core::joint_name(core::joint_at(j)));
    for (std::string_view c : kJointColumns) h.push_back(name + "_" + std::string(c));
  }
  return h;
}

ordered_json camera_json(const core::CameraModel& c) {
  ordered_json R = ordered_json::array();
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) R.push_back(c.R_KD(r, k));
  }
  return ordered_json{{"width", c.width}, {"height", c.height}, {"fx", c.fx},
                      {"fy", c.fy},       {"cx", c.cx},         {"cy", c.cy},
                      {"R_KD", R},        {"t_KD_m", {c.t_KD.x(), c.t_KD.y(), c.t_KD.z()}}};
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// ---------------------------------------------------------------------------------------
// Reading


// A JSON value as a short one-line string for messages.
std::string brief(const json& v) {
  std::string s = v.dump();
  if (s.size() > 40) s = s.substr(0, 40) + "...";
  return s;
}

[[noreturn]] void manifest_fail(const fs::path& file, std::string_view what, std::string_view got,
                                std::string_view expected) {
  throw detail::ParseError{
      make_error(file.string(), ": ", what, " (got ", got, ", expected ", expected, ")")};
}

const json& member(const fs::path& file, const json& obj, const char* key,
                   std::string_view expected) {
  auto it = obj.find(key);
  if (it == obj.end())
    manifest_fail(file, "\"" + std::string(key) + "\" is missing", "nothing", expected);
  return *it;
}

// True for a relative path that stays inside the folder: no root, no "..".
bool stays_inside(const fs::path& rel) {
  if (rel.empty() || !rel.is_relative() || rel.has_root_name() || rel.has_root_directory())
    return false;
  for (const fs::path& part : rel) {
    if (part == "..") return false;
  }
  return true;
}

// A file name inside the folder from streams.<key>; `example` is quoted in the message.
fs::path stream_file(const fs::path& file, const json& streams, const char* key,
                     std::string_view example) {
  const json& value = member(file, streams, key, "a file name such as " + std::string(example));
  const fs::path rel = value.is_string() ? fs::path(value.get<std::string>()) : fs::path();
  if (!value.is_string() || !stays_inside(rel) || !rel.has_filename()) {
    manifest_fail(
        file, "\"streams\".\"" + std::string(key) + "\" is not a file inside the recording folder",
        brief(value), "a relative file name such as " + std::string(example));
  }
  return rel;
}

// The width and height of images.<key>.
void image_size(const fs::path& file, const json& j, const char* key, detail::ImageStream& s) {
  const std::string where = "\"images\".\"" + std::string(key) + "\"";
  const json& images = member(file, j, "images", "the image sizes of the streams");
  if (!images.is_object())
    manifest_fail(file, "\"images\" is not an object", brief(images), "an object");
  const json& entry = member(file, images, key, "{\"width\": ..., \"height\": ...}");
  if (!entry.is_object())
    manifest_fail(file, where + " is not an object", brief(entry), "an object");
  for (auto [name, out] : {std::pair{"width", &s.width}, std::pair{"height", &s.height}}) {
    const json& v = member(file, entry, name, "a size in px");
    if (!v.is_number_integer() || v.get<std::int64_t>() < 1 ||
        v.get<std::int64_t>() > kMaxImageSide) {
      manifest_fail(file, where + ".\"" + name + "\" is not an image size", brief(v),
                    "an integer from 1 to " + std::to_string(kMaxImageSide) + " px");
    }
    *out = static_cast<int>(v.get<std::int64_t>());
  }
}

// An image stream of version 2: null (absent) or a file pattern with one %06d in the file
// name and one of `extensions`; for colour also a single .mp4 file.
detail::ImageStream image_stream(const fs::path& file, const json& j, const json& streams,
                                 const char* key,
                                 std::initializer_list<std::string_view> extensions,
                                 bool video_allowed) {
  detail::ImageStream s;
  auto it = streams.find(key);
  if (it == streams.end() || it->is_null()) return s;
  std::string expected = std::string("null or a file pattern such as \"") + key + "/%06d" +
                         std::string(*extensions.begin()) + "\"";
  if (video_allowed) expected += " or \"color.mp4\"";
  const std::string where = "\"streams\".\"" + std::string(key) + "\"";
  if (!it->is_string()) manifest_fail(file, where + " is not a file name", brief(*it), expected);
  const std::string path = it->get<std::string>();
  const fs::path rel(path);
  if (!stays_inside(rel) || !rel.has_filename()) {
    manifest_fail(file, where + " is not a file inside the recording folder", brief(*it), expected);
  }
  const std::string ext = lower(rel.extension().string());
  s.path = path;
  if (video_allowed && ext == ".mp4" && path.find('%') == std::string::npos) {
    image_size(file, j, key, s);
    return s;
  }
  // Exactly one '%', the one of "%06d", and in the file name (the folders are fixed).
  const std::size_t pct = path.find('%');
  const bool one_placeholder =
      pct != std::string::npos &&
      path.compare(pct, kFramePlaceholder.size(), kFramePlaceholder) == 0 &&
      path.find('%', pct + 1) == std::string::npos &&
      rel.filename().string().find('%') != std::string::npos;
  const bool known_ext =
      std::find(extensions.begin(), extensions.end(), std::string_view(ext)) != extensions.end();
  if (!one_placeholder || !known_ext) {
    manifest_fail(file, where + " is not a supported file pattern", brief(*it),
                  expected + " (one %06d, in the file name)");
  }
  image_size(file, j, key, s);
  return s;
}

Manifest parse_manifest(const fs::path& file, const json& j) {
  if (!j.is_object()) manifest_fail(file, "manifest is not a JSON object", brief(j), "an object");
  Manifest m;

  const json& format = member(file, j, "format", "\"anatomirror-recording\"");
  if (!format.is_string() || format.get<std::string>() != kFormatName) {
    manifest_fail(file, "\"format\" is not an anatomirror recording", brief(format),
                  "\"anatomirror-recording\"");
  }
  const std::string versions =
      std::to_string(kRecordingOldestVersion) + " or " + std::to_string(kRecordingFormatVersion);
  const json& version = member(file, j, "version", versions);
  if (!version.is_number_integer() || version.get<std::int64_t>() < kRecordingOldestVersion ||
      version.get<std::int64_t>() > kRecordingFormatVersion) {
    manifest_fail(file, "\"version\" is not supported", brief(version), versions);
  }
  m.version = static_cast<int>(version.get<std::int64_t>());
  const json& frames = member(file, j, "frame_count", "a non-negative integer");
  if (!frames.is_number_integer() || frames.get<std::int64_t>() < 0) {
    manifest_fail(file, "\"frame_count\" is not a non-negative integer", brief(frames),
                  "0 or more");
  }
  m.frame_count = frames.get<std::int64_t>();

  if (auto it = j.find("nominal_fps"); it != j.end()) {
    if (!it->is_number() || !(it->get<double>() > 0) || !std::isfinite(it->get<double>())) {
      manifest_fail(file, "\"nominal_fps\" is not a positive number", brief(*it),
                    "a rate in Hz > 0");
    }
    m.nominal_fps = it->get<double>();
  }
  if (auto it = j.find("source"); it != j.end()) {
    if (!it->is_string()) manifest_fail(file, "\"source\" is not a string", brief(*it), "a string");
    m.source = it->get<std::string>();
  }
  if (auto it = j.find("units"); it != j.end()) {
    if (!it->is_object())
      manifest_fail(file, "\"units\" is not an object", brief(*it), "an object");
    for (auto [key, unit] : {std::pair{"position", "m"}, std::pair{"time", "us"}}) {
      auto u = it->find(key);
      if (u != it->end() && !(u->is_string() && u->get<std::string>() == unit)) {
        manifest_fail(file, "\"units\".\"" + std::string(key) + "\" is not supported", brief(*u),
                      "\"" + std::string(unit) + "\"");
      }
    }
  }

  const json& joints = member(file, j, "joints", "the 25 Kinect v2 joint names in SDK order");
  if (!joints.is_array() || joints.size() != core::kJointCount) {
    manifest_fail(file, "\"joints\" is not a list of 25 names",
                  joints.is_array() ? std::to_string(joints.size()) + " entries" : brief(joints),
                  "the 25 Kinect v2 joint names in SDK order");
  }
  for (int i = 0; i < core::kJointCount; ++i) {
    const json& name = joints[static_cast<std::size_t>(i)];
    const std::string_view want = core::joint_name(core::joint_at(i));
    if (!name.is_string() || name.get<std::string>() != want) {
      manifest_fail(file, "\"joints\"[" + std::to_string(i) + "] does not match", brief(name),
                    "\"" + std::string(want) + "\"");
    }
  }

  const json& streams = member(file, j, "streams", "an object with \"bodies\": \"bodies.csv\"");
  if (!streams.is_object())
    manifest_fail(file, "\"streams\" is not an object", brief(streams), "an object");
  m.bodies = stream_file(file, streams, "bodies", "\"bodies.csv\"");
  if (m.version < 2) return m;  // version 1 reserves the image streams: ignored

  if (auto cams = j.find("cameras"); cams != j.end()) {
    if (!cams->is_object()) manifest_fail(file, "\"cameras\" is not an object", brief(*cams), "an object");
    for (auto [key, out] : {std::pair{"depth", &m.depth_camera}, std::pair{"color", &m.colour_camera}}) {
      auto c = cams->find(key);
      if (c == cams->end()) continue;
      const std::string where = "\"cameras\".\"" + std::string(key) + "\"";
      if (!c->is_object()) manifest_fail(file, where + " is not an object", brief(*c), "an object");
      auto number = [&](const char* name, bool positive) {
        const json& v = member(file, *c, name, "a number");
        if (!v.is_number() || !std::isfinite(v.get<double>()) || (positive && !(v.get<double>() > 0))) {
          manifest_fail(file, where + ".\"" + name + "\" is not a valid number", brief(v),
                        positive ? "a finite number > 0" : "a finite number");
        }
        return v.get<double>();
      };
      // An image side, checked before the cast: a double beyond int is undefined behaviour
      // (e.g. "height": 1.08e13, found by fuzz/recording_fuzz).
      auto side = [&](const char* name) {
        const double v = number(name, true);
        if (!(v >= 1 && v <= kMaxImageSide)) {
          manifest_fail(file, where + ".\"" + name + "\" is not an image size", brief(c->at(name)),
                        "a size from 1 to " + std::to_string(kMaxImageSide) + " px");
        }
        return static_cast<int>(v);
      };
      core::CameraModel cam;
      cam.width = side("width");
      cam.height = side("height");
      cam.fx = number("fx", true);
      cam.fy = number("fy", true);
      cam.cx = number("cx", false);
      cam.cy = number("cy", false);
      if (auto R = c->find("R_KD"); R != c->end()) {
        if (!R->is_array() || R->size() != 9) manifest_fail(file, where + ".\"R_KD\" is not 9 numbers", brief(*R), "a row-major 3x3 rotation");
        for (int k = 0; k < 9; ++k) {
          const json& v = (*R)[static_cast<std::size_t>(k)];
          if (!v.is_number() || !std::isfinite(v.get<double>())) manifest_fail(file, where + ".\"R_KD\" has a non-number", brief(v), "finite numbers");
          cam.R_KD(k / 3, k % 3) = v.get<double>();
        }
        if (!((cam.R_KD * cam.R_KD.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-6)) {
          manifest_fail(file, where + ".\"R_KD\" is not a rotation", brief(*R), "an orthonormal matrix");
        }
      }
      if (auto t = c->find("t_KD_m"); t != c->end()) {
        if (!t->is_array() || t->size() != 3) manifest_fail(file, where + ".\"t_KD_m\" is not 3 numbers", brief(*t), "[x, y, z] in m");
        for (int k = 0; k < 3; ++k) {
          const json& v = (*t)[static_cast<std::size_t>(k)];
          if (!v.is_number() || !std::isfinite(v.get<double>())) manifest_fail(file, where + ".\"t_KD_m\" has a non-number", brief(v), "finite numbers");
          cam.t_KD[k] = v.get<double>();
        }
      }
      *out = cam;
    }
  }
  m.depth = image_stream(file, j, streams, "depth", {".png"}, false);
  m.colour = image_stream(file, j, streams, "color", {".jpg", ".jpeg", ".png"}, true);
  m.body_index = image_stream(file, j, streams, "body_index", {".png"}, false);
  if (auto it = streams.find("body_slots"); it != streams.end() && !it->is_null()) {
    if (!m.body_index.present()) {
      manifest_fail(file, "\"streams\".\"body_slots\" is given without a body index", brief(*it),
                    "null when \"streams\".\"body_index\" is null");
    }
    m.body_slots = stream_file(file, streams, "body_slots", "\"body_slots.csv\"");
  }
  if (m.depth.present() && m.body_index.present() &&
      (m.depth.width != m.body_index.width || m.depth.height != m.body_index.height)) {
    manifest_fail(file, "\"images\".\"body_index\" differs in size from the depth images",
                  std::to_string(m.body_index.width) + " x " + std::to_string(m.body_index.height),
                  std::to_string(m.depth.width) + " x " + std::to_string(m.depth.height) +
                      " (the body index lies on the depth grid)");
  }
  return m;
}

class BodiesParser {
 public:
  BodiesParser(fs::path file, std::string_view text, const Manifest& manifest)
      : file_(std::move(file)), lines_(detail::split_lines(text)), manifest_(manifest) {}

  core::BodyStream parse() {
    auto it = std::find_if(lines_.begin(), lines_.end(),
                           [](const detail::Line& l) { return !detail::is_blank(l.text); });
    if (it == lines_.end()) {
      detail::fail(file_, 1, "file is empty", lines_.empty() ? "0 bytes" : "only whitespace",
                   "a header line 'frame,timestamp_us,body_id,SpineBase_x,...'");
    }
    check_header(*it);
    int last_line = it->number;

    core::BodyStream stream;
    stream.source = manifest_.source;
    stream.nominal_fps = manifest_.nominal_fps;
    bool frame_is_empty = false;  // the current frame was given by an empty-frame row
    for (++it; it != lines_.end(); ++it) {
      if (detail::is_blank(it->text)) continue;
      last_line = it->number;
      Record row{it->number, detail::split_on(it->text, ',')};
      const bool empty_row = row.fields.size() >= kLeadColumns && row.fields[2].empty();
      if (row.fields.size() != kColumnCount && !(empty_row && row.fields.size() == kLeadColumns)) {
        detail::fail(
            file_, row.line, "wrong number of columns", std::to_string(row.fields.size()),
            std::to_string(kColumnCount) + " as in the header (or 3 for a frame with no body)");
      }
      const std::int64_t f = detail::integer_field(file_, row, 0, "frame");
      const std::int64_t t = detail::integer_field(file_, row, 1, "timestamp_us");
      const auto n = static_cast<std::int64_t>(stream.frames.size());
      const bool same_frame = n > 0 && f == n - 1;
      if (!same_frame && f != n) {
        detail::fail(
            file_, row.line, "frame index out of sequence", std::to_string(f),
            n == 0 ? std::string("0") : std::to_string(n - 1) + " or " + std::to_string(n));
      }
      if (same_frame) {
        if (t != stream.frames.back().timestamp_us) {
          detail::fail(file_, row.line, "timestamp_us differs within frame " + std::to_string(f),
                       std::to_string(t), std::to_string(stream.frames.back().timestamp_us));
        }
        if (empty_row || frame_is_empty) {
          detail::fail(
              file_, row.line,
              "frame " + std::to_string(f) + " has both a row without body_id and another row",
              "a second row",
              "one row without body_id for a frame with no body, or body rows only");
        }
      } else {
        if (n > 0 && t <= stream.frames.back().timestamp_us) {
          detail::fail(file_, row.line, "timestamp_us does not increase", std::to_string(t),
                       "more than " + std::to_string(stream.frames.back().timestamp_us));
        }
        stream.frames.push_back(core::BodyFrame{t, {}});
        frame_is_empty = empty_row;
      }
      if (empty_row) {
        for (std::size_t i = kLeadColumns; i < row.fields.size(); ++i) {
          if (!row.fields[i].empty()) {
            detail::fail(file_, row.line, "row without body_id has a value in column " + header_[i],
                         detail::quote(row.fields[i]), "empty columns for a frame with no body");
          }
        }
        continue;
      }
      stream.frames.back().bodies.push_back(parse_body(row));
    }
    if (static_cast<std::int64_t>(stream.frames.size()) != manifest_.frame_count) {
      detail::fail(file_, last_line, "frame count differs from manifest.json",
                   std::to_string(stream.frames.size()) + " frames",
                   "frame_count " + std::to_string(manifest_.frame_count));
    }
    return stream;
  }

 private:
  void check_header(const detail::Line& line) {
    const std::vector<std::string_view> got = detail::split_on(line.text, ',');
    for (std::size_t i = 0; i < std::max(got.size(), header_.size()); ++i) {
      const std::string_view g = i < got.size() ? got[i] : std::string_view("nothing");
      const std::string_view want =
          i < header_.size() ? std::string_view(header_[i]) : "end of line";
      if (i >= got.size() || i >= header_.size() || g != want) {
        detail::fail(file_, line.number,
                     "header column " + std::to_string(i + 1) + " does not match", detail::quote(g),
                     detail::quote(want));
      }
    }
  }

  core::Body parse_body(const Record& row) {
    core::Body body;
    const std::optional<std::uint64_t> id = detail::parse_uint(row.fields[2]);
    if (!id) {
      detail::fail(file_, row.line, "body_id is not an unsigned integer",
                   detail::quote(row.fields[2]),
                   "a tracking id, or empty for a frame with no body");
    }
    body.id = *id;
    for (int j = 0; j < core::kJointCount; ++j) {
      const std::size_t c0 = kLeadColumns + static_cast<std::size_t>(j) * kJointColumns.size();
      std::array<double, 7> v{};
      for (std::size_t k = 0; k < v.size(); ++k)
        v[k] = detail::finite_field(file_, row, c0 + k, header_[c0 + k]);
      core::Joint& joint = body.joints[static_cast<std::size_t>(j)];
      joint.p_D = Eigen::Vector3d(v[0], v[1], v[2]);
      double norm = 0;
      const auto q = detail::quaternion_from_wxyz(v[3], v[4], v[5], v[6], norm);
      if (!q) {
        detail::fail(file_, row.line,
                     std::string(core::joint_name(core::joint_at(j))) +
                         " orientation is not a unit quaternion",
                     "|q| = " + detail::format_brief(norm),
                     "|q| = 1 within " + detail::format_brief(detail::kUnitQuaternionTolerance) +
                         ", or all zeros");
      }
      joint.q_DJ = *q;
      joint.state = detail::state_field(file_, row, c0 + 7, header_[c0 + 7]);
    }
    return body;
  }

  fs::path file_;
  std::vector<detail::Line> lines_;
  const Manifest& manifest_;
  std::vector<std::string> header_ = bodies_header();
};

}  // namespace

namespace detail {

bool ImageStream::is_video() const {
  return lower(fs::path(path).extension().string()) == ".mp4" &&
         path.find('%') == std::string::npos;
}

std::string frame_file_name(std::string_view pattern, std::int64_t index) {
  const std::size_t at = pattern.find(kFramePlaceholder);
  if (at == std::string_view::npos) return std::string(pattern);
  std::string digits = std::to_string(index);
  if (digits.size() < 6) digits.insert(0, 6 - digits.size(), '0');
  std::string out(pattern.substr(0, at));
  out += digits;
  out += pattern.substr(at + kFramePlaceholder.size());
  return out;
}

// ---------------------------------------------------------------------------------------
// Writing

Status validate_body_frame(std::string_view where, const core::BodyFrame& frame,
                           const core::BodyFrame* previous) {
  if (previous != nullptr && frame.timestamp_us <= previous->timestamp_us) {
    return make_error(where, ": timestamp does not increase (got ",
                      std::to_string(frame.timestamp_us), " us, expected more than ",
                      std::to_string(previous->timestamp_us), ")");
  }
  for (std::size_t b = 0; b < frame.bodies.size(); ++b) {
    for (int j = 0; j < core::kJointCount; ++j) {
      const core::Joint& joint = frame.bodies[b].joints[static_cast<std::size_t>(j)];
      const std::string who = std::string(where) + ", body " + std::to_string(b) + ", joint " +
                              std::string(core::joint_name(core::joint_at(j)));
      if (!joint.p_D.allFinite() || !joint.q_DJ.coeffs().allFinite()) {
        return make_error(who, ": position or orientation is not finite (expected finite values)");
      }
      double norm = 0;
      const Eigen::Quaterniond& q = joint.q_DJ;
      if (!quaternion_from_wxyz(q.w(), q.x(), q.y(), q.z(), norm)) {
        return make_error(who,
                          ": orientation is not a unit quaternion (got |q| = ", format_brief(norm),
                          ", expected 1 within ", format_brief(kUnitQuaternionTolerance), ")");
      }
      if (!tracking_state_from_code(static_cast<int>(joint.state))) {
        return make_error(who, ": tracking state is invalid (got ", static_cast<int>(joint.state),
                          ", expected 0, 1 or 2)");
      }
    }
  }
  return {};
}

std::string bodies_csv(const core::BodyStream& stream) {
  std::string out;
  // About 8 fields of ~10 characters per joint.
  std::size_t rows = 0;
  for (const core::BodyFrame& f : stream.frames) rows += std::max<std::size_t>(1, f.bodies.size());
  out.reserve(4096 + rows * core::kJointCount * 80);

  const std::vector<std::string> header = bodies_header();
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (i > 0) out += ',';
    out += header[i];
  }
  out += '\n';
  for (std::size_t f = 0; f < stream.frames.size(); ++f) {
    const core::BodyFrame& frame = stream.frames[f];
    const std::string lead = std::to_string(f) + ',' + std::to_string(frame.timestamp_us) + ',';
    if (frame.bodies.empty()) {
      out += lead;
      out.append(kColumnCount - kLeadColumns, ',');
      out += '\n';
      continue;
    }
    for (const core::Body& body : frame.bodies) {
      out += lead;
      out += std::to_string(body.id);
      for (const core::Joint& j : body.joints) {
        for (double v :
             {j.p_D.x(), j.p_D.y(), j.p_D.z(), j.q_DJ.w(), j.q_DJ.x(), j.q_DJ.y(), j.q_DJ.z()}) {
          out += ',';
          out += format_double(v);
        }
        out += ',';
        out += std::to_string(static_cast<int>(j.state));
      }
      out += '\n';
    }
  }
  return out;
}

std::string manifest_text(const core::BodyStream& stream, const RecordingManifest& layout) {
  ordered_json joints = ordered_json::array();
  for (int j = 0; j < core::kJointCount; ++j)
    joints.push_back(std::string(core::joint_name(core::joint_at(j))));
  auto path_or_null = [](const std::string& p) {
    return p.empty() ? ordered_json() : ordered_json(p);
  };
  ordered_json streams = {{"bodies", layout.bodies.generic_string()},
                          {"depth", path_or_null(layout.depth.path)},
                          {"color", path_or_null(layout.colour.path)},
                          {"body_index", path_or_null(layout.body_index.path)}};
  ordered_json m{
      {"format", kFormatName},
      {"version", layout.version},
      {"software_version", ANATOMIRROR_VERSION},
      {"source", stream.source},
      {"nominal_fps", stream.nominal_fps},
      {"frame_count", stream.frames.size()},
      {"units", {{"position", "m"}, {"time", "us"}, {"frame", kFrameDescription}}},
      {"cameras",
       {{"depth", camera_json(layout.depth_camera)},
        {"color", camera_json(layout.colour_camera)}}},
      {"joints", joints},
  };
  if (layout.version >= 2) {
    streams["body_slots"] = path_or_null(layout.body_slots.generic_string());
    ordered_json images = ordered_json::object();
    for (auto [key, s] : {std::pair{"depth", &layout.depth}, std::pair{"color", &layout.colour},
                          std::pair{"body_index", &layout.body_index}}) {
      if (s->present()) images[key] = {{"width", s->width}, {"height", s->height}};
    }
    m["streams"] = streams;
    m["images"] = images;
  } else {
    m["streams"] = streams;  // version 1: the image streams are reserved, null
  }
  return m.dump(2) + "\n";
}

Status write_text(const fs::path& file, std::string_view text) {
  fs::path tmp = file;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return make_error(tmp.string(), ": cannot open for writing");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) return make_error(tmp.string(), ": write failed (disk full?)");
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) return make_error(file.string(), ": cannot replace (", ec.message(), ")");
  return {};
}

// ---------------------------------------------------------------------------------------
// Reading

RecordingManifest read_manifest(const fs::path& folder) {
  std::error_code ec;
  const fs::file_status st = fs::status(folder, ec);
  if (!fs::exists(st)) throw ParseError{make_error(folder.string(), ": no such file or directory")};
  if (!fs::is_directory(st)) {
    throw ParseError{make_error(folder.string(),
                                ": not a recording folder (expected a folder with ", kManifestName,
                                " and ", kBodiesName, ")")};
  }
  const fs::path manifest_file = folder / kManifestName;
  if (!fs::exists(manifest_file, ec)) {
    throw ParseError{make_error(manifest_file.string(),
                                ": missing (expected the manifest of an anatomirror recording)")};
  }
  Result<std::string> manifest_text = read_file(manifest_file);
  if (!manifest_text) throw ParseError{manifest_text.error()};
  if (const std::size_t depth = json_depth(*manifest_text); depth > kMaxJsonDepth) {  // io/json_limits.hpp
    manifest_fail(manifest_file, "JSON is nested too deeply", std::to_string(depth) + " levels",
                  "at most " + std::to_string(kMaxJsonDepth));
  }
  json j;
  try {
    j = json::parse(*manifest_text);
  } catch (const json::parse_error& e) {
    throw ParseError{make_error(manifest_file.string(), ": invalid JSON at byte ",
                                std::to_string(e.byte), " (", e.what(), ")")};
  }
  return parse_manifest(manifest_file, j);
}

core::BodyStream read_bodies_csv(const fs::path& folder, const RecordingManifest& manifest) {
  const fs::path bodies_file = folder / manifest.bodies;
  Result<std::string> bodies_text = read_file(bodies_file);
  if (!bodies_text) throw ParseError{bodies_text.error()};
  return BodiesParser(bodies_file, *bodies_text, manifest).parse();
}

}  // namespace detail

Status write_recording(const fs::path& folder, const core::BodyStream& stream) {
  return detail::guarded(folder, [&]() -> Status {
    for (std::size_t f = 0; f < stream.frames.size(); ++f) {
      const std::string where = folder.string() + ": frame " + std::to_string(f);
      const Status valid = detail::validate_body_frame(where, stream.frames[f],
                                                       f > 0 ? &stream.frames[f - 1] : nullptr);
      if (!valid) return valid;
    }
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (ec || !fs::is_directory(folder, ec)) {
      return make_error(folder.string(), ": cannot create the recording folder (",
                        ec ? ec.message() : std::string("a file of that name exists"), ")");
    }
    if (Status s = detail::write_text(folder / kBodiesName, detail::bodies_csv(stream)); !s)
      return s;
    RecordingManifest layout;
    layout.version = kRecordingFormatVersion;  // with every image stream absent
    layout.bodies = kBodiesName;
    // The manifest last: a folder whose manifest is present is complete.
    return detail::write_text(folder / kManifestName, detail::manifest_text(stream, layout));
  });
}

Result<core::BodyStream> read_recording(const fs::path& folder) {
  return detail::guarded(folder, [&]() -> Result<core::BodyStream> {
    const RecordingManifest manifest = detail::read_manifest(folder);
    return detail::read_bodies_csv(folder, manifest);
  });
}

}  // namespace anatomirror::io
