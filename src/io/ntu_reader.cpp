// NTU RGB+D `.skeleton` reader. Format: ../shared/data/ntu_skeleton/README.md and the
// official MATLAB reader `read_skeleton_file.m` (github.com/shahroudy/NTURGB-D):
//
//   <frameCount>
//   repeat frameCount times:
//     <bodyCount>
//     repeat bodyCount times:
//       bodyID clippedEdges handLeftConfidence handLeftState handRightConfidence
//         handRightState isRestricted leanX leanY trackingState
//       <jointCount = 25>
//       repeat 25 times:
//         x y z depthX depthY colorX colorY orientationW orientationX orientationY
//           orientationZ trackingState
//
// The file is read line by line (each record above is one line in every known file), so a
// record with a value missing is reported on its own line instead of shifting every value
// after it. Blank lines are skipped. Positions are already metres in Kinect v2 camera space.

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "anatomirror/io/ntu.hpp"
#include "anatomirror/io/readers.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using detail::Record;

// The Kinect v2 SDK tracks at most six people.
constexpr int kMaxBodies = 6;
constexpr double kNtuFps = 30.0;
// The frame count only sizes a reservation; a lying header must not allocate gigabytes.
constexpr std::int64_t kMaxReserve = 100000;

constexpr std::size_t kBodyFields = 10;
constexpr std::string_view kBodyLayout =
    "10: bodyID clippedEdges handLeftConfidence handLeftState handRightConfidence "
    "handRightState isRestricted leanX leanY trackingState";
constexpr std::size_t kJointFields = 12;
constexpr std::string_view kJointLayout =
    "12: x y z depthX depthY colorX colorY orientationW orientationX orientationY "
    "orientationZ trackingState";

class NtuParser {
 public:
  /// `pixels`: where to keep every joint line's depth and colour pixels; null to drop them.
  NtuParser(fs::path file, std::string_view text, std::vector<NtuJointPixels>* pixels = nullptr)
      : file_(std::move(file)), lines_(detail::split_lines(text)), pixels_(pixels) {}

  core::BodyStream parse() {
    if (!has_more()) {
      detail::fail(file_, 1, "file is empty", lines_.empty() ? "0 bytes" : "only whitespace",
                   "a frame count on line 1");
    }
    const Record header = next(1, "the frame count", "1: the frame count");
    const std::int64_t frame_count = detail::integer_field(file_, header, 0, "frame count");
    if (frame_count < 0) {
      detail::fail(file_, header.line, "frame count is negative", std::to_string(frame_count),
                   "0 or more");
    }
    declared_ = "line " + std::to_string(header.line) + " declares " + std::to_string(frame_count) +
                (frame_count == 1 ? " frame" : " frames");

    core::BodyStream stream;
    stream.source = file_.string() + " (NTU RGB+D .skeleton)";
    stream.nominal_fps = kNtuFps;
    stream.frames.reserve(static_cast<std::size_t>(std::min(frame_count, kMaxReserve)));
    for (std::int64_t f = 0; f < frame_count; ++f) stream.frames.push_back(parse_frame(f));

    if (has_more()) {
      const detail::Line& extra = lines_[pos_];
      detail::fail(file_, extra.number, "data after the last frame", detail::quote(extra.text),
                   "end of file, since " + declared_);
    }
    return stream;
  }

 private:
  core::BodyFrame parse_frame(std::int64_t f) {
    const std::string where = "frame " + std::to_string(f);
    const Record count_rec = next(1, "the body count of " + where, "1: the body count");
    const std::int64_t body_count =
        detail::integer_field(file_, count_rec, 0, where + ", body count");
    if (body_count < 0 || body_count > kMaxBodies) {
      detail::fail(file_, count_rec.line, where + ", body count is out of range",
                   std::to_string(body_count), "0 to " + std::to_string(kMaxBodies));
    }
    core::BodyFrame frame;
    frame.timestamp_us = std::llround(static_cast<double>(f) * 1e6 / kNtuFps);
    frame.bodies.reserve(static_cast<std::size_t>(body_count));
    for (std::int64_t b = 0; b < body_count; ++b) {
      frame_ = f;
      body_ = static_cast<int>(b);
      frame.bodies.push_back(parse_body(where + ", body " + std::to_string(b)));
    }
    return frame;
  }

  core::Body parse_body(const std::string& where) {
    const Record info = next(kBodyFields, "the body line of " + where, kBodyLayout);
    core::Body body;
    const std::optional<std::uint64_t> id = detail::parse_uint(info.fields[0]);
    if (!id) {
      detail::fail(file_, info.line, where + ", bodyID is not an unsigned integer",
                   detail::quote(info.fields[0]), "a 64-bit tracking id");
    }
    body.id = *id;
    // clippedEdges, hand confidences and states, isRestricted: unused, but must be integers.
    static constexpr std::array<std::string_view, 6> kIntFields = {
        "clippedEdges",        "handLeftConfidence", "handLeftState",
        "handRightConfidence", "handRightState",     "isRestricted"};
    for (std::size_t i = 0; i < kIntFields.size(); ++i) {
      detail::integer_field(file_, info, i + 1, where + ", " + std::string(kIntFields[i]));
    }
    detail::finite_field(file_, info, 7, where + ", leanX");
    detail::finite_field(file_, info, 8, where + ", leanY");
    detail::integer_field(file_, info, 9, where + ", trackingState");

    const Record count_rec = next(1, "the joint count of " + where, "1: the joint count");
    const std::int64_t joint_count =
        detail::integer_field(file_, count_rec, 0, where + ", joint count");
    if (joint_count != core::kJointCount) {
      detail::fail(file_, count_rec.line,
                   where + ", joint count is not " + std::to_string(core::kJointCount),
                   std::to_string(joint_count),
                   std::to_string(core::kJointCount) + " (Kinect v2 joints)");
    }
    for (int j = 0; j < core::kJointCount; ++j) {
      const core::JointId id_j = core::joint_at(j);
      body[id_j] = parse_joint(where + ", joint " + std::string(core::joint_name(id_j)), id_j);
    }
    return body;
  }

  core::Joint parse_joint(const std::string& where, core::JointId id) {
    const Record rec = next(kJointFields, "the line of " + where, kJointLayout);
    static constexpr std::array<std::string_view, 11> kNames = {"x",
                                                                "y",
                                                                "z",
                                                                "depthX",
                                                                "depthY",
                                                                "colorX",
                                                                "colorY",
                                                                "orientationW",
                                                                "orientationX",
                                                                "orientationY",
                                                                "orientationZ"};
    std::array<double, 11> v{};
    for (std::size_t i = 0; i < v.size(); ++i) {
      v[i] = detail::finite_field(file_, rec, i, where + " " + std::string(kNames[i]));
    }
    core::Joint joint;
    joint.state = detail::state_field(file_, rec, 11, where + " trackingState");
    joint.p_D = Eigen::Vector3d(v[0], v[1], v[2]);
    if (auto bad = detail::check_position(joint.p_D, joint.state, 1.0, "m")) {
      detail::fail(file_, rec.line, where + " " + bad->what, bad->got, bad->expected);
    }
    double norm = 0;
    // The file order is W X Y Z.
    const auto q = detail::quaternion_from_wxyz(v[7], v[8], v[9], v[10], norm);
    if (!q) {
      detail::fail(file_, rec.line, where + " orientation is not a unit quaternion",
                   "|q| = " + detail::format_brief(norm),
                   "|q| = 1 within " + detail::format_brief(detail::kUnitQuaternionTolerance) +
                       ", or all zeros");
    }
    joint.q_DJ = *q;
    if (pixels_ != nullptr) {
      pixels_->push_back(NtuJointPixels{frame_, body_, id, joint.state, joint.p_D,
                                        Eigen::Vector2d(v[3], v[4]), Eigen::Vector2d(v[5], v[6])});
    }
    return joint;
  }

  bool has_more() {
    while (pos_ < lines_.size() && detail::is_blank(lines_[pos_].text)) ++pos_;
    return pos_ < lines_.size();
  }

  // The next non-blank line, which must hold `count` fields (`layout` lists them). At the
  // end of the file, fails on the last line read, naming what was sought.
  Record next(std::size_t count, const std::string& sought, std::string_view layout) {
    if (!has_more()) {
      std::string expected = sought;
      if (!declared_.empty()) expected += " (" + declared_ + ")";
      detail::fail(file_, last_line_, "file ends too early", "end of file", expected);
    }
    const detail::Line& line = lines_[pos_++];
    last_line_ = line.number;
    Record rec{line.number, detail::split_whitespace(line.text)};
    if (rec.fields.size() != count) {
      detail::fail(file_, rec.line, "wrong number of values for " + sought,
                   std::to_string(rec.fields.size()), std::string(layout));
    }
    return rec;
  }

  fs::path file_;
  std::vector<detail::Line> lines_;
  std::size_t pos_ = 0;
  int last_line_ = 1;
  std::string declared_;
  std::vector<NtuJointPixels>* pixels_ = nullptr;
  std::int64_t frame_ = 0;  // where parse_joint is, for pixels_
  int body_ = 0;
};

}  // namespace

Result<core::BodyStream> read_ntu_skeleton(const fs::path& file) {
  return detail::guarded(file, [&]() -> Result<core::BodyStream> {
    Result<std::string> text = detail::read_file(file);
    if (!text) return text.error();
    return NtuParser(file, *text).parse();
  });
}

Result<NtuSkeletonFile> read_ntu_skeleton_with_pixels(const fs::path& file) {
  return detail::guarded(file, [&]() -> Result<NtuSkeletonFile> {
    Result<std::string> text = detail::read_file(file);
    if (!text) return text.error();
    NtuSkeletonFile out;
    out.stream = NtuParser(file, *text, &out.pixels).parse();
    return out;
  });
}

}  // namespace anatomirror::io
