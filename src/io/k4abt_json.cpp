// The Azure Kinect Body Tracking SDK offline processor's JSON (Azure-Kinect-Samples,
// body-tracking-samples/offline_processor/main.cpp): top-level `frames`, each
// {"timestamp_usec", "frame_id", "num_bodies", "bodies": [{"body_id", "joint_positions": 32 × [x, y, z]
// mm, "joint_orientations": 32 × [w, x, y, z]}]}, and `joint_names` (the 32 names of
// k4abt_joint_id_t, in that order), `bone_list`, `k4abt_sdk_version`, `source_file`, and in later
// versions `start_offset_usec`. `timestamp_usec` is the depth image's device timestamp
// (k4abt_frame_get_device_timestamp_usec), the same clock as the recording's captures.
//
// The joints map onto the 25 through io/azure_joints.hpp (the CSV reader's mapping). The file
// has no confidences: every joint is Tracked. Azure's joint frames differ from Kinect v2's, so
// orientations are checked and left identity, as the CSV reader does.

#include <array>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatomirror/io/json_limits.hpp"
#include "anatomirror/io/mkv.hpp"
#include "io/azure_joints.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {
using nlohmann::json;
using detail::kAzureJointCount;

struct JsonError {
  Error error;
};

std::string kind(const json& j) { return j.is_null() ? "null" : std::string(j.type_name()); }

class K4abtParser {
 public:
  K4abtParser(std::string source, const K4abtJsonOptions& options) : source_(std::move(source)), options_(options) {}

  core::BodyStream parse(const json& doc) {
    if (!doc.is_object()) fail("top level", "not a JSON object", kind(doc), "the offline processor's {\"frames\": ...}");
    parse_joint_names(doc);
    auto frames = doc.find("frames");
    if (frames == doc.end()) fail("top level", "frames is missing", "no such member", "an array of frames");
    if (!frames->is_array()) fail("top level", "frames is not an array", kind(*frames), "an array of frames");
    core::BodyStream stream;
    stream.source = source_ + " (Azure Kinect body tracking JSON)";
    stream.frames.reserve(frames->size());
    for (std::size_t f = 0; f < frames->size(); ++f) stream.frames.push_back(parse_frame((*frames)[f], f, stream));
    stream.nominal_fps = detail::azure_nominal_fps(stream.frames);
    return stream;
  }

 private:
  [[noreturn]] void fail(std::string_view where, std::string_view what, std::string_view got,
                         std::string_view expected) const {
    throw JsonError{make_error(source_, ": ", where, ": ", what, " (got ", got, ", expected ", expected, ")")};
  }

  // Index in the file's per-body arrays of each of the 32 SDK joints.
  void parse_joint_names(const json& doc) {
    for (int i = 0; i < kAzureJointCount; ++i) column_[static_cast<std::size_t>(i)] = i;
    auto names = doc.find("joint_names");
    if (names == doc.end()) return;  // the SDK's order
    if (!names->is_array()) fail("joint_names", "not an array", kind(*names), "the 32 joint names of k4abt_joint_id_t");
    if (names->size() != kAzureJointCount) {
      fail("joint_names", "wrong joint count", std::to_string(names->size()) + " names",
           "32 (k4abt_joint_id_t: PELVIS ... EAR_RIGHT)");
    }
    std::array<bool, kAzureJointCount> seen{};
    for (std::size_t k = 0; k < names->size(); ++k) {
      const json& n = (*names)[k];
      const std::string where = "joint_names[" + std::to_string(k) + "]";
      if (!n.is_string()) fail(where, "not a string", kind(n), "an Azure joint name");
      const auto id = detail::azure_joint_index(n.get<std::string>());
      if (!id) fail(where, "unknown joint name", detail::quote(n.get<std::string>()), "one of k4abt_joint_id_t's 32 names");
      if (seen[static_cast<std::size_t>(*id)]) {
        fail(where, "joint name appears twice", detail::quote(n.get<std::string>()), "each joint once");
      }
      seen[static_cast<std::size_t>(*id)] = true;
      column_[static_cast<std::size_t>(*id)] = static_cast<int>(k);
    }
  }

  std::int64_t integer(const std::string& where, const json& j, std::string_view name, std::int64_t lo) const {
    if (j.is_number_integer()) {
      if (j.is_number_unsigned() && j.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)) {
        fail(where, std::string(name) + " is too large", std::to_string(j.get<std::uint64_t>()), "at most 2^63 - 1");
      }
      const std::int64_t v = j.get<std::int64_t>();
      if (v < lo) fail(where, std::string(name) + " is out of range", std::to_string(v), "at least " + std::to_string(lo));
      return v;
    }
    if (j.is_number_float()) {
      const double v = j.get<double>();
      if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 9.007199254740992e15) {
        const auto i = static_cast<std::int64_t>(v);
        if (i < lo) fail(where, std::string(name) + " is out of range", std::to_string(i), "at least " + std::to_string(lo));
        return i;
      }
      fail(where, std::string(name) + " is not a whole number", detail::format_brief(v), "an integer");
    }
    fail(where, std::string(name) + " is not a number", kind(j), "an integer");
  }

  // `rows` × `width` finite numbers, laid out as the file's per-body arrays.
  std::vector<double> matrix(const std::string& where, const json& body, const char* name, std::size_t width,
                             std::string_view unit) const {
    auto it = body.find(name);
    if (it == body.end()) fail(where, std::string(name) + " is missing", "no such member", "32 joints");
    if (!it->is_array()) fail(where, std::string(name) + " is not an array", kind(*it), "32 joints");
    if (it->size() != kAzureJointCount) {
      fail(where, std::string(name) + ": wrong joint count", std::to_string(it->size()) + " joints",
           "32 (k4abt_joint_id_t)");
    }
    std::vector<double> out(kAzureJointCount * width);
    for (std::size_t k = 0; k < it->size(); ++k) {
      const json& row = (*it)[k];
      const std::string joint = std::string(name) + "[" + std::to_string(k) + "]";
      if (!row.is_array() || row.size() != width) {
        fail(where, joint + " is not " + std::to_string(width) + " numbers",
             row.is_array() ? std::to_string(row.size()) + " values" : kind(row), std::string(unit));
      }
      for (std::size_t c = 0; c < width; ++c) {
        const json& v = row[c];
        if (!v.is_number()) fail(where, joint + " holds a non-number", kind(v), std::string(unit));
        const double d = v.get<double>();
        // nlohmann reads NaN and Infinity only as errors, but 1e999 becomes inf.
        if (!std::isfinite(d)) fail(where, joint + " is not finite", detail::format_brief(d), std::string(unit));
        out[k * width + c] = d;
      }
    }
    return out;
  }

  core::Body parse_body(const json& b, const std::string& where) const {
    if (!b.is_object()) fail(where, "not an object", kind(b), "a body with body_id and joint_positions");
    auto id_it = b.find("body_id");
    if (id_it == b.end()) fail(where, "body_id is missing", "no such member", "an integer");
    const std::int64_t id = integer(where, *id_it, "body_id", 0);
    const std::string body_where = where + " (body_id " + std::to_string(id) + ")";
    const std::vector<double> p = matrix(body_where, b, "joint_positions", 3, "x, y, z in mm");
    if (b.contains("joint_orientations")) {
      const std::vector<double> q = matrix(body_where, b, "joint_orientations", 4, "w, x, y, z");
      for (int k = 0; k < kAzureJointCount; ++k) {
        const double* r = &q[static_cast<std::size_t>(k) * 4];
        double norm = 0;
        if (!detail::quaternion_from_wxyz(r[0], r[1], r[2], r[3], norm)) {
          fail(body_where, "joint_orientations[" + std::to_string(k) + "] is not a unit quaternion",
               "norm " + detail::format_brief(norm), "1 ± 0.01");
        }
      }
    }
    std::array<detail::AzureJoint, kAzureJointCount> joints{};
    for (int j = 0; j < kAzureJointCount; ++j) {
      const auto col = static_cast<std::size_t>(column_[static_cast<std::size_t>(j)]);
      detail::AzureJoint& a = joints[static_cast<std::size_t>(j)];
      a.p_A = Eigen::Vector3d(p[col * 3], p[col * 3 + 1], p[col * 3 + 2]);
      a.state = core::TrackingState::Tracked;
      if (auto bad = detail::check_position(a.p_A, a.state, 1e-3, "mm")) {
        fail(body_where, std::string(detail::kAzureJointNames[static_cast<std::size_t>(j)]) + " " + bad->what, bad->got,
             bad->expected);
      }
    }
    return detail::azure_body(static_cast<std::uint64_t>(id), [&](std::string_view name) -> const detail::AzureJoint& {
      return joints[static_cast<std::size_t>(*detail::azure_joint_index(name))];
    });
  }

  core::BodyFrame parse_frame(const json& frame, std::size_t f, const core::BodyStream& stream) const {
    std::string where = "frame " + std::to_string(f);
    if (!frame.is_object()) fail(where, "not an object", kind(frame), "a frame with timestamp_usec and bodies");
    auto ts = frame.find("timestamp_usec");
    if (ts == frame.end()) fail(where, "timestamp_usec is missing", "no such member", "the frame's device time in µs");
    const std::int64_t t = integer(where, *ts, "timestamp_usec", 0);
    where += " (timestamp_usec " + std::to_string(t) + ")";
    if (!stream.frames.empty()) {
      const std::int64_t previous = stream.frames.back().timestamp_us - options_.time_offset_us;
      if (t <= previous) {
        fail(where, t == previous ? "timestamp repeats" : "time goes backwards", std::to_string(t),
             "more than frame " + std::to_string(f - 1) + "'s " + std::to_string(previous));
      }
    }
    core::BodyFrame out;
    out.timestamp_us = t + options_.time_offset_us;
    auto bodies = frame.find("bodies");
    if (bodies == frame.end()) fail(where, "bodies is missing", "no such member", "an array of bodies (may be empty)");
    if (!bodies->is_array()) fail(where, "bodies is not an array", kind(*bodies), "an array of bodies");
    if (auto n = frame.find("num_bodies"); n != frame.end()) {
      const std::int64_t count = integer(where, *n, "num_bodies", 0);
      if (static_cast<std::size_t>(count) != bodies->size()) {
        fail(where, "num_bodies does not match the bodies listed", "num_bodies " + std::to_string(count),
             std::to_string(bodies->size()) + ", the length of bodies");
      }
    }
    out.bodies.reserve(bodies->size());
    for (std::size_t b = 0; b < bodies->size(); ++b) {
      core::Body body = parse_body((*bodies)[b], where + ", body " + std::to_string(b));
      for (const core::Body& other : out.bodies) {
        if (other.id == body.id) {
          fail(where + ", body " + std::to_string(b), "body_id repeats within the frame", std::to_string(body.id),
               "a different body_id for each body of a frame");
        }
      }
      out.bodies.push_back(body);
    }
    return out;
  }

  std::string source_;
  K4abtJsonOptions options_;
  std::array<int, kAzureJointCount> column_{};
};

}  // namespace

Result<core::BodyStream> parse_k4abt_json(std::string_view text, const std::string& source,
                                          const K4abtJsonOptions& options) {
  if (Status s = check_json_depth(text, source); !s) return s.error();
  try {
    const json doc = json::parse(text.begin(), text.end());
    return K4abtParser(source, options).parse(doc);
  } catch (const JsonError& e) {
    return e.error;
  } catch (const json::exception& e) {
    return make_error(source, ": not valid JSON (", e.what(), ")");
  } catch (const std::bad_alloc&) {
    return make_error(source, ": out of memory while reading");
  }
}

Result<core::BodyStream> read_k4abt_json(const std::filesystem::path& file, const K4abtJsonOptions& options) {
  Result<std::string> text = detail::read_file(file);
  if (!text) return text.error();
  return parse_k4abt_json(*text, file.string(), options);
}

}  // namespace anatomirror::io
