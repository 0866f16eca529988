/// \file
/// Biovision BVH reader: parses the hierarchy and motion, runs forward kinematics and maps
/// the skeleton onto the Kinect v2 25-joint topology.
///
/// Format: Biovision BVH as documented by Meredith & Maddock, "Motion capture file formats
/// explained" (University of Sheffield, 2001): `HIERARCHY`, nested `ROOT`/`JOINT`/`End Site`
/// blocks with `OFFSET` and `CHANNELS`, then `MOTION`, `Frames:`, `Frame Time:` and one line
/// of channel values per frame. Forward kinematics (same source):
///   X_WJ = X_WP · T(offset + translation channels) · R(rotation channels in listed order),
/// with rotations in degrees, so `Zrotation Xrotation Yrotation` means R = Rz · Rx · Ry.
/// The order is read per joint: cgspeed's 3ds Max conversions mix ZYX and ZXY.
///
/// Skeletons (joint names compared case-insensitively; see ../shared/data/bvh/README.md):
///
/// | variant | what                                   | unit            | detected by            |
/// |---------|----------------------------------------|-----------------|------------------------|
/// | MB      | CMU, cgspeed MotionBuilder-friendly    | 0.056444 m      | LeftUpLeg, LeftArm …   |
/// | MAX     | CMU, cgspeed 3ds Max-friendly          | 0.056444 m      | LeftHip, LeftElbow …   |
/// | DAZ     | CMU, cgspeed DAZ-friendly              | 0.01 m (≈ cm)   | lThigh, lShldr …       |
/// | HYB     | MocapNET hybrid (DAZ body + MakeHuman) | 0.01 m (≈ cm)   | lhip, lshoulder …      |
///
/// A variant matches when every Kinect joint finds a recipe (table in `skeletons()`); the
/// tables are tried in the order above. The CMU unit is the ASF length unit, 1/0.45 inch =
/// 0.056444 m (CMU mocap FAQ). The variant's unit is then checked against the leg length
/// (hip → knee → ankle at frame 0): if it falls outside 0.35–1.5 m the unit among m, cm,
/// mm, inch and CMU units that gives a leg nearest 0.85 m is used instead, so rescaled
/// exports (e.g. metres) still read at human size.
///
/// Kinect joints are built from BVH points (joints, and End Sites named "<parent>_end";
/// an End Site with a zero OFFSET adds no point and is not named). Each Kinect joint has
/// recipes in priority order; a recipe is an affine combination of points, where a point
/// may carry an offset in its joint's frame (`local`, file units):
///
/// | Kinect        | MB                    | MAX                  | DAZ                  | HYB                       |
/// |---------------|-----------------------|----------------------|----------------------|---------------------------|
/// | SpineBase     | mid(L/RightUpLeg)     | mid(L/RightHip)      | mid(l/rThigh)        | mid(l/rhip)               |
/// | SpineMid      | Spine                 | Chest                | chest                | chest                     |
/// | SpineShoulder | Neck1                 | Neck                 | neck                 | neck                      |
/// | Neck          | mid(Neck1, Head)      | mid(Neck, Head)      | mid(neck, head)      | neck1                     |
/// | Head          | mid(Head, Head_end) ¹ | mid(Head, Head_end) ¹| head ⊕ (0, 8.05, 0) ² | head ⊕ (0, 3.5, 0) ²     |
/// | Shoulder      | LeftArm               | LeftShoulder         | lShldr               | lshoulder                 |
/// | Elbow         | LeftForeArm           | LeftElbow            | lForeArm             | lelbow                    |
/// | Wrist         | LeftHand              | LeftWrist            | lHand                | lhand                     |
/// | Hand          | LeftHandIndex1        | LFingers             | mid(lHand, lMid1)    | mid(lhand, finger3-1.l)   |
/// | HandTip       | LeftHandIndex1_end ³  | LFingers_end ³       | lMid2_end            | finger3-3.l_end           |
/// | Thumb         | LThumb_end ⁴          | LThumb_end ⁴         | lThumb2_end          | finger1-3.l_end           |
/// | Hip           | LeftUpLeg             | LeftHip              | lThigh               | lhip                      |
/// | Knee          | LeftLeg               | LeftKnee             | lShin                | lknee                     |
/// | Ankle         | LeftFoot              | LeftAnkle            | lFoot                | lfoot                     |
/// | Foot          | LeftToeBase           | LeftToe              | lFoot_end            | mid(toe1-1.l, toe5-1.l)   |
///
/// (right side likewise.) Why these: Kinect SpineBase is the pelvis centre at hip-joint
/// height, so the hip midpoint; Shoulder is the glenohumeral joint, i.e. the humerus root
/// (*Arm/Shldr), not the clavicle; the CMU "Neck1"/MAX "Neck" joint is the top of the lower
/// neck, level with the shoulders, which is where Kinect puts SpineShoulder; the spine
/// joint chosen for SpineMid sits 50–57% of the way from the hip midpoint to SpineShoulder,
/// as in real Kinect v2 data (NTU RGB+D medians 0.27 m and 0.20 m). Derived where the file
/// lacks the point:
///   ¹ no head End Site (02_01 writes zero End Site OFFSETs): Head + 0.5·(Head − Neck1),
///     half a neck segment above the skull base.
///   ² DAZ/HYB have no head top; the head centre is put at eye height above the skull-base
///     joint (their eyes sit 8.05 / 3.5 units above it).
///   ³ no finger End Site: the finger joint + 0.8 × (finger joint − wrist); 0.8 is the
///     End Site / finger-bone ratio of 13_29 (0.498 / 0.618). DAZ/HYB fall back to the last
///     finger joint (lMid2, finger3-3.l), thumbs to lThumb2 / finger1-3.l, HYB feet to toe2-1.
///   ⁴ no thumb End Site: the thumb joint's frame ⊕ a measured thumb End Site offset
///     (MB: 13_29's (±0.505, 0, 0.505); MAX: 131_01's (0, −0.54, 0.54), arms hanging at
///     rest), so the thumb still sits off the hand axis.
/// Duplicate joint names: the first in the file is used.
///
/// Placement in Kinect camera space (`p_D`, +y up, +z away from the sensor, +x toward a
/// facing person's right): BVH is +y up with the character facing +z and its left on +x
/// (all four variants), so the axes map by a half turn about y (x → −x, z → −z): a
/// character in its rest heading faces the sensor. With `face_sensor` a further turn about
/// the vertical makes frame 0 face the sensor exactly (HipRight.x > HipLeft.x, hip line ∥ x).
/// The middle of SpineBase's horizontal range over the clip is put at x = 0, z =
/// `distance_m`, so a walk passes in front of the sensor (a clip that travels further than
/// 2 × distance_m still leaves its range); the floor, the lowest BVH point (any joint or End
/// Site) over all frames of the clip, at y = −`sensor_height_m`.

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include "anatomirror/io/readers.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {

namespace fs = std::filesystem;
using core::JointId;
using Eigen::Vector3d;

// ---------------------------------------------------------------------------------------
// Parsed file

enum class Channel : std::uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

constexpr std::array<std::string_view, 6> kChannelNames = {
    "Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};

struct BvhJoint {
  std::string name;  ///< as written; End Sites get "<parent>_end"
  int parent = -1;   ///< index into BvhClip::joints, −1 for a root
  Vector3d offset = Vector3d::Zero();  ///< file units, in the parent's frame
  std::vector<Channel> channels;
  int first_channel = 0;  ///< index of its first value in a frame line
  bool end_site = false;
  bool has_offset = false;
  int line = 0;
};

struct BvhClip {
  std::vector<BvhJoint> joints;  ///< pre-order: a parent precedes its children
  int channel_count = 0;
  int frame_count = 0;
  double frame_time_s = 0;
  std::vector<double> values;  ///< frame_count × channel_count, row-major
  int root_line = 0;
};

// ---------------------------------------------------------------------------------------
// Tokens of the header, with their line numbers

struct Token {
  std::string_view text;  ///< empty at end of file
  int line = 0;
};

class Tokens {
 public:
  explicit Tokens(const std::vector<detail::Line>& lines) : lines_(lines) { load(); }

  /// Next token; an empty text at end of file.
  Token next() {
    while (pos_ >= current_.size()) {
      if (line_ >= lines_.size()) return Token{{}, last_line()};
      ++line_;
      load();
    }
    return Token{current_[pos_++], lines_[line_].number};
  }

  /// Tokens left on the line of the last token returned.
  std::vector<std::string_view> rest_of_line() {
    std::vector<std::string_view> out(current_.begin() + static_cast<std::ptrdiff_t>(pos_),
                                      current_.end());
    pos_ = current_.size();
    return out;
  }

  /// Index of the first line after the last token's line.
  std::size_t next_line_index() const { return line_ + 1; }

  int last_line() const { return lines_.empty() ? 1 : lines_.back().number; }

 private:
  void load() {
    current_.clear();
    pos_ = 0;
    if (line_ < lines_.size()) current_ = detail::split_whitespace(lines_[line_].text);
  }

  const std::vector<detail::Line>& lines_;
  std::size_t line_ = 0;
  std::vector<std::string_view> current_;
  std::size_t pos_ = 0;
};

std::string show(std::string_view token) {
  return token.empty() ? std::string("end of file") : detail::quote(token);
}

std::optional<Channel> channel_from_name(std::string_view name) {
  for (std::size_t i = 0; i < kChannelNames.size(); ++i) {
    if (name == kChannelNames[i]) return static_cast<Channel>(i);
  }
  return std::nullopt;
}

// Mocap runs at 24–480 fps; a frame time above a minute is a corrupt header, and would
// make resampling produce absurd frame counts.
constexpr double kMaxFrameTime_s = 60.0;
// Longest output accepted: 10 million frames (3.9 days at 30 fps).
constexpr double kMaxOutputFrames = 1e7;

// Deeper nesting than any skeleton has; the explicit stack keeps fuzzed input from
// exhausting memory with millions of open blocks.
constexpr std::size_t kMaxDepth = 1000;

/// Parses HIERARCHY … MOTION, Frames, Frame Time and the frame lines.
Result<BvhClip> parse(const fs::path& file, const std::vector<detail::Line>& lines) {
  auto err = [&file](int line, std::string_view what, std::string_view got,
                     std::string_view expected) { return detail::line_error(file, line, what, got, expected); };

  Tokens tokens(lines);
  BvhClip clip;
  Token t = tokens.next();
  if (t.text.empty()) return make_error(file.string(), ": empty file (expected a BVH HIERARCHY)");
  if (t.text != "HIERARCHY") return err(t.line, "missing HIERARCHY", show(t.text), "'HIERARCHY'");

  std::vector<int> open;  // joints whose '{' is open
  auto open_block = [&](int line) -> Status {
    if (open.size() >= kMaxDepth) {
      return err(line, "hierarchy nested too deeply", std::to_string(open.size() + 1),
                 "at most " + std::to_string(kMaxDepth) + " levels");
    }
    open.push_back(static_cast<int>(clip.joints.size()) - 1);
    return {};
  };
  bool expect_brace = false;
  bool saw_motion = false;
  while (!saw_motion) {
    t = tokens.next();
    const std::string_view w = t.text;
    if (expect_brace) {
      if (w != "{") {
        return err(t.line, "expected '{' to open " + clip.joints.back().name, show(w), "'{'");
      }
      if (Status s = open_block(t.line); !s) return s.error();
      expect_brace = false;
      continue;
    }
    if (w.empty()) {
      if (!open.empty()) {
        return err(t.line, "unbalanced braces: hierarchy ends inside " + clip.joints[open.back()].name,
                   std::to_string(open.size()) + " unclosed '{'", "0");
      }
      return err(t.line, "missing MOTION section", "end of file", "'MOTION' after the hierarchy");
    }
    if (w == "ROOT" || w == "JOINT") {
      if (w == "ROOT" && !open.empty()) {
        return err(t.line, "ROOT inside the block of " + clip.joints[open.back()].name, "'ROOT'",
                   "'JOINT' or 'End Site'");
      }
      if (w == "JOINT" && open.empty()) {
        return err(t.line, "JOINT outside any ROOT block", "'JOINT'", "'ROOT' first");
      }
      if (!open.empty() && clip.joints[open.back()].end_site) {
        return err(t.line, "joint inside an End Site", show(w), "'OFFSET' or '}'");
      }
      std::vector<std::string_view> name = tokens.rest_of_line();
      // "JOINT Spine {" (brace on the name line) is common in hand-written files.
      const bool brace_here = !name.empty() && name.back() == "{";
      if (brace_here) name.pop_back();
      if (name.empty()) {
        return err(t.line, std::string(w) + " without a name", brace_here ? "'{'" : "end of line",
                   "a joint name");
      }
      // Names with spaces are rare but legal in some exporters: keep the rest of the line.
      std::string joined(name.front());
      for (std::size_t i = 1; i < name.size(); ++i) {
        joined += ' ';
        joined += name[i];
      }
      BvhJoint j;
      j.name = std::move(joined);
      j.parent = open.empty() ? -1 : open.back();
      j.line = t.line;
      if (clip.joints.empty()) clip.root_line = t.line;
      clip.joints.push_back(std::move(j));
      if (brace_here) {
        if (Status s = open_block(t.line); !s) return s.error();
      } else {
        expect_brace = true;
      }
    } else if (w == "End") {
      const Token site = tokens.next();
      if (site.text != "Site") return err(site.line, "expected 'End Site'", show(site.text), "'Site'");
      if (open.empty()) return err(t.line, "End Site outside any joint", "'End Site'", "a JOINT block");
      if (clip.joints[open.back()].end_site) {
        return err(t.line, "End Site inside an End Site", "'End Site'", "'OFFSET' or '}'");
      }
      BvhJoint j;
      j.name = clip.joints[open.back()].name + "_end";
      j.parent = open.back();
      j.end_site = true;
      j.line = t.line;
      clip.joints.push_back(std::move(j));
      expect_brace = true;
    } else if (w == "OFFSET") {
      if (open.empty()) return err(t.line, "OFFSET outside any joint", "'OFFSET'", "a ROOT, JOINT or End Site block");
      BvhJoint& j = clip.joints[open.back()];
      if (j.has_offset) return err(t.line, "second OFFSET for " + j.name, "'OFFSET'", "one per joint");
      const std::vector<std::string_view> v = tokens.rest_of_line();
      if (v.size() != 3) {
        return err(t.line, "bad OFFSET of " + j.name, std::to_string(v.size()) + " values", "3");
      }
      for (int k = 0; k < 3; ++k) {
        const std::optional<double> d = detail::parse_double(v[k]);
        if (!d || !std::isfinite(*d)) {
          return err(t.line, "bad OFFSET of " + j.name + ": not a finite number", detail::quote(v[k]),
                     "a finite decimal number");
        }
        j.offset[k] = *d;
      }
      j.has_offset = true;
    } else if (w == "CHANNELS") {
      if (open.empty()) return err(t.line, "CHANNELS outside any joint", "'CHANNELS'", "a ROOT or JOINT block");
      BvhJoint& j = clip.joints[open.back()];
      if (j.end_site) return err(t.line, "CHANNELS in an End Site", "'CHANNELS'", "no channels in an End Site");
      if (!j.channels.empty()) return err(t.line, "second CHANNELS for " + j.name, "'CHANNELS'", "one per joint");
      const std::vector<std::string_view> v = tokens.rest_of_line();
      const std::optional<std::int64_t> n = v.empty() ? std::nullopt : detail::parse_int(v.front());
      if (!n || *n < 0 || *n > 6) {
        return err(t.line, "bad CHANNELS count of " + j.name, v.empty() ? "end of line" : detail::quote(v.front()),
                   "an integer from 0 to 6");
      }
      if (static_cast<std::int64_t>(v.size()) - 1 != *n) {
        return err(t.line, "bad CHANNELS count of " + j.name + ": the names listed do not match the count",
                   std::to_string(v.size() - 1) + " names", std::to_string(*n));
      }
      for (std::size_t i = 1; i < v.size(); ++i) {
        const std::optional<Channel> c = channel_from_name(v[i]);
        if (!c) {
          return err(t.line, "bad CHANNELS name for " + j.name, detail::quote(v[i]),
                     "Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation");
        }
        if (std::find(j.channels.begin(), j.channels.end(), *c) != j.channels.end()) {
          return err(t.line, "bad CHANNELS name for " + j.name + ": listed twice", detail::quote(v[i]),
                     "each channel once");
        }
        j.channels.push_back(*c);
      }
      j.first_channel = clip.channel_count;
      clip.channel_count += static_cast<int>(j.channels.size());
    } else if (w == "}") {
      if (open.empty()) return err(t.line, "unbalanced braces: '}' without a matching '{'", "'}'", "a block to close");
      const BvhJoint& j = clip.joints[open.back()];
      if (!j.has_offset) return err(t.line, j.name + " has no OFFSET", "'}'", "'OFFSET x y z' in the block");
      open.pop_back();
    } else if (w == "{") {
      return err(t.line, "unbalanced braces: '{' without a ROOT, JOINT or End Site", "'{'", "a block header first");
    } else if (w == "MOTION") {
      if (!open.empty()) {
        return err(t.line, "unbalanced braces: MOTION inside the block of " + clip.joints[open.back()].name,
                   std::to_string(open.size()) + " unclosed '{'", "0");
      }
      if (clip.joints.empty()) return err(t.line, "HIERARCHY without a ROOT", "'MOTION'", "'ROOT <name>'");
      saw_motion = true;
    } else {
      return err(t.line, "unexpected word in HIERARCHY", detail::quote(w),
                 "ROOT, JOINT, End Site, OFFSET, CHANNELS, '{', '}' or MOTION");
    }
  }
  if (clip.channel_count == 0) {
    return err(clip.root_line, "skeleton has no channels", "0 channels", "at least one CHANNELS entry");
  }

  // Frames: <n>
  t = tokens.next();
  if (t.text != "Frames:") return err(t.line, "expected 'Frames: <count>'", show(t.text), "'Frames:'");
  std::vector<std::string_view> v = tokens.rest_of_line();
  const std::optional<std::int64_t> frames = v.size() == 1 ? detail::parse_int(v.front()) : std::nullopt;
  if (!frames || *frames < 1 || *frames > std::numeric_limits<int>::max()) {
    return err(t.line, "bad frame count", v.empty() ? "end of line" : detail::quote(v.front()),
               "an integer >= 1 after 'Frames:'");
  }
  clip.frame_count = static_cast<int>(*frames);

  // Frame Time: <s>
  t = tokens.next();
  const Token time_word = tokens.next();
  if (t.text != "Frame" || time_word.text != "Time:") {
    return err(t.line, "expected 'Frame Time: <seconds>'", show(t.text), "'Frame Time:'");
  }
  v = tokens.rest_of_line();
  const std::optional<double> dt = v.size() == 1 ? detail::parse_double(v.front()) : std::nullopt;
  if (!dt) {
    return err(t.line, "bad Frame Time", v.empty() ? "end of line" : detail::quote(v.front()), "a number of seconds");
  }
  if (!(*dt > 0) || !std::isfinite(*dt)) {
    return err(t.line, "Frame Time must be positive", detail::format_double(*dt), "a finite value > 0 s");
  }
  if (*dt > kMaxFrameTime_s) {
    return err(t.line, "Frame Time too long", detail::format_double(*dt),
               "at most " + detail::format_double(kMaxFrameTime_s) + " s");
  }
  clip.frame_time_s = *dt;

  // One line per frame. Reserve no more than the lines that are there: the declared count
  // may be garbage.
  const std::size_t first = tokens.next_line_index();
  const std::size_t remaining = first < lines.size() ? lines.size() - first : 0;
  clip.values.reserve(std::min<std::size_t>(remaining, clip.frame_count) * clip.channel_count);
  int read = 0;
  for (std::size_t i = first; i < lines.size(); ++i) {
    const detail::Line& line = lines[i];
    if (detail::is_blank(line.text)) continue;
    const std::vector<std::string_view> f = detail::split_whitespace(line.text);
    if (read == clip.frame_count) {
      return err(line.number, "more frame lines than 'Frames:' declares", "frame " + std::to_string(read + 1),
                 std::to_string(clip.frame_count) + " frames");
    }
    if (static_cast<int>(f.size()) != clip.channel_count) {
      return err(line.number, "frame " + std::to_string(read) + " has the wrong number of values",
                 std::to_string(f.size()), std::to_string(clip.channel_count) + " (one per channel)");
    }
    for (std::size_t k = 0; k < f.size(); ++k) {
      const std::optional<double> d = detail::parse_double(f[k]);
      if (!d || !std::isfinite(*d)) {
        return err(line.number,
                   "frame " + std::to_string(read) + ", column " + std::to_string(k + 1) + " is not a finite number",
                   detail::quote(f[k]), "a finite decimal number");
      }
      clip.values.push_back(*d);
    }
    ++read;
  }
  if (read < clip.frame_count) {
    return err(tokens.last_line(), "truncated motion", std::to_string(read) + " frames",
               std::to_string(clip.frame_count) + " as declared by 'Frames:'");
  }
  return clip;
}

// ---------------------------------------------------------------------------------------
// Forward kinematics

/// X_BJ of every joint (B: the BVH world frame, file units) at one frame.
void forward_kinematics(const BvhClip& clip, int frame, std::vector<Eigen::Isometry3d>& X_BJ) {
  X_BJ.resize(clip.joints.size());
  const double* values = clip.values.data() + static_cast<std::size_t>(frame) * clip.channel_count;
  constexpr double kDeg = std::numbers::pi / 180.0;
  for (std::size_t i = 0; i < clip.joints.size(); ++i) {
    const BvhJoint& j = clip.joints[i];
    Vector3d t = j.offset;
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    for (std::size_t c = 0; c < j.channels.size(); ++c) {
      const double v = values[j.first_channel + static_cast<int>(c)];
      switch (j.channels[c]) {
        case Channel::Xposition: t.x() += v; break;
        case Channel::Yposition: t.y() += v; break;
        case Channel::Zposition: t.z() += v; break;
        case Channel::Xrotation: R = R * Eigen::AngleAxisd(v * kDeg, Vector3d::UnitX()).toRotationMatrix(); break;
        case Channel::Yrotation: R = R * Eigen::AngleAxisd(v * kDeg, Vector3d::UnitY()).toRotationMatrix(); break;
        case Channel::Zrotation: R = R * Eigen::AngleAxisd(v * kDeg, Vector3d::UnitZ()).toRotationMatrix(); break;
      }
    }
    Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();
    X_PJ.linear() = R;
    X_PJ.translation() = t;
    X_BJ[i] = j.parent < 0 ? X_PJ : X_BJ[j.parent] * X_PJ;
  }
}

// ---------------------------------------------------------------------------------------
// Skeleton tables

/// One point of a recipe: weight × (X_BJ of `joint` applied to `local`).
struct Term {
  std::string joint;
  double weight = 1.0;
  Vector3d local = Vector3d::Zero();  ///< file units, in the joint's frame
};
/// An affine combination of points (weights sum to 1).
using Recipe = std::vector<Term>;

struct Skeleton {
  std::string_view name;
  double unit_m = 0;
  std::array<std::vector<Recipe>, core::kJointCount> recipes;  ///< priority order per Kinect joint
};

Recipe at(std::string j) { return {Term{std::move(j)}}; }
Recipe mid(std::string a, std::string b) { return {Term{std::move(a), 0.5}, Term{std::move(b), 0.5}}; }
/// a + k·(a − b): beyond `a`, away from `b`.
Recipe beyond(std::string a, std::string b, double k) {
  return {Term{std::move(a), 1.0 + k}, Term{std::move(b), -k}};
}
Recipe local(std::string j, Vector3d offset) { return {Term{std::move(j), 1.0, offset}}; }

enum class Side { Left, Right };

struct SideJoints {
  JointId shoulder, elbow, wrist, hand, hand_tip, thumb, hip, knee, ankle, foot;
};
SideJoints side_joints(Side s) {
  if (s == Side::Left) {
    return {JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft, JointId::HandLeft,
            JointId::HandTipLeft, JointId::ThumbLeft, JointId::HipLeft, JointId::KneeLeft,
            JointId::AnkleLeft, JointId::FootLeft};
  }
  return {JointId::ShoulderRight, JointId::ElbowRight, JointId::WristRight, JointId::HandRight,
          JointId::HandTipRight, JointId::ThumbRight, JointId::HipRight, JointId::KneeRight,
          JointId::AnkleRight, JointId::FootRight};
}

Skeleton make_mb() {
  Skeleton s{"MB (CMU, MotionBuilder-friendly)", 0.056444, {}};
  auto& r = s.recipes;
  r[index(JointId::SpineBase)] = {mid("LeftUpLeg", "RightUpLeg")};
  r[index(JointId::SpineMid)] = {at("Spine")};
  r[index(JointId::SpineShoulder)] = {at("Neck1")};
  r[index(JointId::Neck)] = {mid("Neck1", "Head")};
  r[index(JointId::Head)] = {mid("Head", "Head_end"), beyond("Head", "Neck1", 0.5)};
  for (Side side : {Side::Left, Side::Right}) {
    const std::string S = side == Side::Left ? "Left" : "Right";
    const std::string s1 = side == Side::Left ? "L" : "R";
    const double sx = side == Side::Left ? 1.0 : -1.0;
    const SideJoints k = side_joints(side);
    r[index(k.shoulder)] = {at(S + "Arm")};
    r[index(k.elbow)] = {at(S + "ForeArm")};
    r[index(k.wrist)] = {at(S + "Hand")};
    r[index(k.hand)] = {at(S + "HandIndex1")};
    r[index(k.hand_tip)] = {at(S + "HandIndex1_end"), beyond(S + "HandIndex1", S + "Hand", 0.8)};
    r[index(k.thumb)] = {at(s1 + "Thumb_end"), local(s1 + "Thumb", Vector3d(sx * 0.505, 0, 0.505))};
    r[index(k.hip)] = {at(S + "UpLeg")};
    r[index(k.knee)] = {at(S + "Leg")};
    r[index(k.ankle)] = {at(S + "Foot")};
    r[index(k.foot)] = {at(S + "ToeBase")};
  }
  return s;
}

Skeleton make_max() {
  Skeleton s{"MAX (CMU, 3ds Max-friendly)", 0.056444, {}};
  auto& r = s.recipes;
  r[index(JointId::SpineBase)] = {mid("LeftHip", "RightHip")};
  r[index(JointId::SpineMid)] = {at("Chest")};
  r[index(JointId::SpineShoulder)] = {at("Neck")};
  r[index(JointId::Neck)] = {mid("Neck", "Head")};
  r[index(JointId::Head)] = {mid("Head", "Head_end"), beyond("Head", "Neck", 0.5)};
  for (Side side : {Side::Left, Side::Right}) {
    const std::string S = side == Side::Left ? "Left" : "Right";
    const std::string s1 = side == Side::Left ? "L" : "R";
    const SideJoints k = side_joints(side);
    r[index(k.shoulder)] = {at(S + "Shoulder")};
    r[index(k.elbow)] = {at(S + "Elbow")};
    r[index(k.wrist)] = {at(S + "Wrist")};
    r[index(k.hand)] = {at(s1 + "Fingers")};
    r[index(k.hand_tip)] = {at(s1 + "Fingers_end"), beyond(s1 + "Fingers", S + "Wrist", 0.8)};
    // At rest the MAX arms hang down, so the thumb End Site points down and forward.
    r[index(k.thumb)] = {at(s1 + "Thumb_end"), local(s1 + "Thumb", Vector3d(0, -0.54, 0.54))};
    r[index(k.hip)] = {at(S + "Hip")};
    r[index(k.knee)] = {at(S + "Knee")};
    r[index(k.ankle)] = {at(S + "Ankle")};
    r[index(k.foot)] = {at(S + "Toe")};
  }
  return s;
}

Skeleton make_daz() {
  Skeleton s{"DAZ (CMU, DAZ-friendly)", 0.01, {}};
  auto& r = s.recipes;
  r[index(JointId::SpineBase)] = {mid("lThigh", "rThigh")};
  r[index(JointId::SpineMid)] = {at("chest")};
  r[index(JointId::SpineShoulder)] = {at("neck")};
  r[index(JointId::Neck)] = {mid("neck", "head")};
  r[index(JointId::Head)] = {local("head", Vector3d(0, 8.05, 0))};
  for (Side side : {Side::Left, Side::Right}) {
    const std::string l = side == Side::Left ? "l" : "r";
    const SideJoints k = side_joints(side);
    r[index(k.shoulder)] = {at(l + "Shldr")};
    r[index(k.elbow)] = {at(l + "ForeArm")};
    r[index(k.wrist)] = {at(l + "Hand")};
    r[index(k.hand)] = {mid(l + "Hand", l + "Mid1")};
    r[index(k.hand_tip)] = {at(l + "Mid2_end"), at(l + "Mid2")};
    r[index(k.thumb)] = {at(l + "Thumb2_end"), at(l + "Thumb2")};
    r[index(k.hip)] = {at(l + "Thigh")};
    r[index(k.knee)] = {at(l + "Shin")};
    r[index(k.ankle)] = {at(l + "Foot")};
    r[index(k.foot)] = {at(l + "Foot_end")};
  }
  return s;
}

Skeleton make_hybrid() {
  Skeleton s{"HYB (MocapNET hybrid)", 0.01, {}};
  auto& r = s.recipes;
  r[index(JointId::SpineBase)] = {mid("lhip", "rhip")};
  r[index(JointId::SpineMid)] = {at("chest")};
  r[index(JointId::SpineShoulder)] = {at("neck")};
  r[index(JointId::Neck)] = {at("neck1")};
  r[index(JointId::Head)] = {local("head", Vector3d(0, 3.5, 0))};
  for (Side side : {Side::Left, Side::Right}) {
    const std::string l = side == Side::Left ? "l" : "r";
    const std::string dot = side == Side::Left ? ".l" : ".r";
    const SideJoints k = side_joints(side);
    r[index(k.shoulder)] = {at(l + "shoulder")};
    r[index(k.elbow)] = {at(l + "elbow")};
    r[index(k.wrist)] = {at(l + "hand")};
    r[index(k.hand)] = {mid(l + "hand", "finger3-1" + dot)};
    r[index(k.hand_tip)] = {at("finger3-3" + dot + "_end"), at("finger3-3" + dot)};
    r[index(k.thumb)] = {at("finger1-3" + dot + "_end"), at("finger1-3" + dot)};
    r[index(k.hip)] = {at(l + "hip")};
    r[index(k.knee)] = {at(l + "knee")};
    r[index(k.ankle)] = {at(l + "foot")};
    r[index(k.foot)] = {mid("toe1-1" + dot, "toe5-1" + dot), at("toe2-1" + dot)};
  }
  return s;
}

const std::vector<Skeleton>& skeletons() {
  static const std::vector<Skeleton> all = {make_mb(), make_max(), make_daz(), make_hybrid()};
  return all;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

/// A recipe bound to joint indices of one clip.
struct BoundTerm {
  int joint = 0;
  double weight = 1.0;
  Vector3d local = Vector3d::Zero();
};
using BoundRecipe = std::vector<BoundTerm>;

struct Mapping {
  const Skeleton* skeleton = nullptr;
  std::array<BoundRecipe, core::kJointCount> recipes;
};

/// Binds the first skeleton whose every Kinect joint has a recipe in the clip; otherwise an
/// error naming the Kinect joint the closest skeleton could not match.
Result<Mapping> bind_skeleton(const fs::path& file, const BvhClip& clip) {
  std::map<std::string, int> by_name;
  for (std::size_t i = 0; i < clip.joints.size(); ++i) {
    const BvhJoint& j = clip.joints[i];
    // A zero End Site coincides with its joint: no point of its own.
    if (j.end_site && j.offset.norm() < 1e-12) continue;
    by_name.emplace(lower(j.name), static_cast<int>(i));  // first of a duplicate name wins
  }
  auto bind = [&by_name](const Recipe& recipe) -> std::optional<BoundRecipe> {
    BoundRecipe out;
    for (const Term& term : recipe) {
      auto it = by_name.find(lower(term.joint));
      if (it == by_name.end()) return std::nullopt;
      out.push_back(BoundTerm{it->second, term.weight, term.local});
    }
    return out;
  };

  int best_matched = -1;
  const Skeleton* best = nullptr;
  JointId best_missing = JointId::SpineBase;
  for (const Skeleton& skeleton : skeletons()) {
    Mapping m;
    m.skeleton = &skeleton;
    int matched = 0;
    std::optional<JointId> missing;
    for (int k = 0; k < core::kJointCount; ++k) {
      bool found = false;
      for (const Recipe& recipe : skeleton.recipes[k]) {
        if (auto b = bind(recipe)) {
          m.recipes[k] = std::move(*b);
          found = true;
          break;
        }
      }
      if (found) {
        ++matched;
      } else if (!missing) {
        missing = core::joint_at(k);
      }
    }
    if (!missing) return m;
    if (matched > best_matched) {
      best_matched = matched;
      best = &skeleton;
      best_missing = *missing;
    }
  }
  std::string tried;
  for (const Recipe& recipe : best->recipes[index(best_missing)]) {
    if (!tried.empty()) tried += " | ";
    for (std::size_t i = 0; i < recipe.size(); ++i) tried += (i ? "+" : "") + recipe[i].joint;
  }
  return detail::line_error(
      file, clip.root_line,
      "unknown skeleton: no joint for Kinect " + std::string(core::joint_name(best_missing)) +
          " (closest variant " + std::string(best->name) + ", " + std::to_string(best_matched) +
          " of 25 Kinect joints matched; tried " + tried + ")",
      "root " + detail::quote(clip.joints.front().name) + " with " + std::to_string(clip.joints.size()) + " joints",
      "a CMU MB, MAX, DAZ or MocapNET hybrid skeleton");
}

/// Kinect joint positions, file units, BVH frame, from one frame's X_BJ.
core::JointPositions map_joints(const Mapping& m, const std::vector<Eigen::Isometry3d>& X_BJ) {
  core::JointPositions p;
  for (int k = 0; k < core::kJointCount; ++k) {
    Vector3d sum = Vector3d::Zero();
    for (const BoundTerm& t : m.recipes[k]) sum += t.weight * (X_BJ[t.joint] * t.local);
    p[k] = sum;
  }
  return p;
}

/// Metres per file unit: the variant's unit if it gives a human leg, else the candidate
/// unit whose leg is nearest 0.85 m (see the file comment).
double choose_unit(double variant_unit_m, double leg_units) {
  constexpr double kMinLeg_m = 0.35, kMaxLeg_m = 1.5, kTypicalLeg_m = 0.85;
  const double leg_m = leg_units * variant_unit_m;
  if (leg_m >= kMinLeg_m && leg_m <= kMaxLeg_m) return variant_unit_m;
  if (!(leg_units > 0)) return variant_unit_m;
  constexpr std::array<double, 5> kUnits = {1.0, 0.01, 0.001, 0.0254, 0.056444};
  double best = variant_unit_m;
  double best_err = std::numeric_limits<double>::infinity();
  for (double u : kUnits) {
    const double e = std::abs(std::log(leg_units * u / kTypicalLeg_m));
    if (e < best_err) {
      best_err = e;
      best = u;
    }
  }
  return best;
}

Result<core::BodyStream> read_bvh_impl(const fs::path& file, const BvhOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  Result<std::string> text = detail::read_file(file);
  if (!text) return text.error();
  const std::vector<detail::Line> lines = detail::split_lines(*text);
  Result<BvhClip> parsed = parse(file, lines);
  if (!parsed) return parsed.error();
  const BvhClip& clip = *parsed;
  Result<Mapping> mapping = bind_skeleton(file, clip);
  if (!mapping) return mapping.error();

  // Kinect joints of every source frame (file units, BVH frame) and the lowest point.
  std::vector<Eigen::Isometry3d> X_BJ;
  std::vector<core::JointPositions> raw(static_cast<std::size_t>(clip.frame_count));
  double lowest_y = std::numeric_limits<double>::infinity();
  for (int f = 0; f < clip.frame_count; ++f) {
    forward_kinematics(clip, f, X_BJ);
    for (const Eigen::Isometry3d& X : X_BJ) lowest_y = std::min(lowest_y, X.translation().y());
    raw[f] = map_joints(*mapping, X_BJ);
  }

  auto at0 = [&raw](JointId j) -> const Vector3d& { return raw[0][index(j)]; };
  const double leg_units = (at0(JointId::HipLeft) - at0(JointId::KneeLeft)).norm() +
                           (at0(JointId::KneeLeft) - at0(JointId::AnkleLeft)).norm();
  const double unit_m = choose_unit(mapping->skeleton->unit_m, leg_units);

  // R_DB: BVH axes → camera axes (half turn about y), then the facing turn.
  Eigen::Matrix3d R_DB = Eigen::AngleAxisd(std::numbers::pi, Vector3d::UnitY()).toRotationMatrix();
  if (options.face_sensor) {
    const Vector3d across = R_DB * (at0(JointId::HipRight) - at0(JointId::HipLeft));
    if (std::hypot(across.x(), across.z()) > 1e-9) {
      // A turn by θ about +y takes (cos θ, 0, sin θ) to +x.
      const double theta = std::atan2(across.z(), across.x());
      R_DB = Eigen::AngleAxisd(theta, Vector3d::UnitY()).toRotationMatrix() * R_DB;
    }
  }
  // The middle of SpineBase's horizontal range over the clip goes to x = 0, z = distance_m,
  // so that a walk or a run passes in front of the sensor instead of through it.
  Vector3d lo = Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const core::JointPositions& f : raw) {
    const Vector3d b = unit_m * (R_DB * f[index(JointId::SpineBase)]);
    lo = lo.cwiseMin(b);
    hi = hi.cwiseMax(b);
  }
  const Vector3d mid = 0.5 * (lo + hi);
  const Vector3d t_D(-mid.x(), -options.sensor_height_m - unit_m * lowest_y, options.distance_m - mid.z());

  // Resampling by nearest source frame.
  const double duration_s = (clip.frame_count - 1) * clip.frame_time_s;
  const bool resample = options.target_fps > 0;
  const double fps = resample ? options.target_fps : 1.0 / clip.frame_time_s;
  const double out_count = resample ? std::floor(duration_s * fps + 1e-6) + 1 : clip.frame_count;
  if (!(out_count <= kMaxOutputFrames)) {
    return make_error(file.string(), ": clip too long after resampling (got ", detail::format_double(out_count),
                      " frames, expected at most ", detail::format_double(kMaxOutputFrames), ")");
  }
  const auto out_frames = static_cast<std::size_t>(out_count);

  core::BodyStream stream;
  stream.source = "bvh:" + file.string();
  stream.nominal_fps = fps;
  stream.frames.reserve(out_frames);
  for (std::size_t k = 0; k < out_frames; ++k) {
    const double t_s = resample ? static_cast<double>(k) / fps : static_cast<double>(k) * clip.frame_time_s;
    const auto src = resample ? std::min<long long>(std::llround(t_s / clip.frame_time_s), clip.frame_count - 1)
                              : static_cast<long long>(k);
    core::BodyFrame frame;
    frame.timestamp_us = std::llround(t_s * 1e6);
    core::Body body;
    body.id = 1;
    for (int j = 0; j < core::kJointCount; ++j) {
      core::Joint& joint = body.joints[j];
      joint.p_D = unit_m * (R_DB * raw[src][j]) + t_D;
      joint.state = core::TrackingState::Tracked;
      if (!joint.p_D.allFinite()) {
        return make_error(file.string(), ": frame ", static_cast<int>(src), ": ", std::string(core::joint_name(core::joint_at(j))),
                          " is not finite after forward kinematics (got overflow, expected channel values of a human motion)");
      }
    }
    frame.bodies.push_back(body);
    stream.frames.push_back(std::move(frame));
  }
  return stream;
}

}  // namespace

Status BvhOptions::validate() const {
  auto violated = [](std::string_view name, double value, std::string_view constraint) {
    return make_error("BvhOptions::", std::string(name), " = ", detail::format_double(value),
                      ". Violated constraint: ", std::string(constraint));
  };
  // ≤ 0 keeps the clip's own rate; above 1000 fps nearest-frame resampling only duplicates.
  if (!std::isfinite(target_fps) || target_fps > 1000.0) {
    return violated("target_fps", target_fps, "target_fps <= 1000 and finite (<= 0 keeps the clip's rate)");
  }
  if (!std::isfinite(distance_m) || !(distance_m > 0) || distance_m > 100.0) {
    return violated("distance_m", distance_m, "0 < distance_m <= 100");
  }
  if (!std::isfinite(sensor_height_m) || std::abs(sensor_height_m) > 100.0) {
    return violated("sensor_height_m", sensor_height_m, "-100 <= sensor_height_m <= 100");
  }
  return {};
}

Result<core::BodyStream> read_bvh(const std::filesystem::path& file, const BvhOptions& options) {
  // The library never throws out of a reader: allocation failures on absurd input and any
  // standard-library exception become an error that names the file.
  try {
    return read_bvh_impl(file, options);
  } catch (const std::exception& e) {
    return make_error(file.string(), ": cannot read BVH (", e.what(), ")");
  } catch (...) {
    return make_error(file.string(), ": cannot read BVH (unknown failure)");
  }
}

}  // namespace anatomirror::io
