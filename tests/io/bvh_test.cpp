// Tests of read_bvh: analytic forward kinematics on small hand-written clips, the shared CMU
// clips in ../shared/data/bvh, one test per documented error, and a seeded mutation fuzzer.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "anatomirror/io/readers.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {

using core::JointId;
using Eigen::Vector3d;
namespace fs = std::filesystem;

constexpr double kCmuUnit_m = 0.056444;

// ---------------------------------------------------------------------------------------
// A small MB-named skeleton written as BVH text, with frames set per joint and channel.

class TestClip {
 public:
  struct Joint {
    std::string name;
    int parent;
    Vector3d offset;
    std::string order;           // rotation channel order, e.g. "ZYX"
    std::optional<Vector3d> end;  // End Site offset
  };

  /// The MB (CMU MotionBuilder) names read_bvh needs, in CMU units (leg 15 units ≈ 0.85 m).
  TestClip() {
    const int hips = add("Hips", -1, {0, 0, 0});
    for (double s : {1.0, -1.0}) {
      const std::string S = s > 0 ? "Left" : "Right";
      int j = add(S + "UpLeg", hips, {s * 1.5, -1.5, 0});
      j = add(S + "Leg", j, {0, -7.5, 0});
      j = add(S + "Foot", j, {0, -7.5, 0});
      add(S + "ToeBase", j, {0, -1.0, 2.0}, Vector3d(0, 0, 1.0));
    }
    int spine = add("Spine", hips, {0, 2, 0});
    const int spine1 = add("Spine1", spine, {0, 2, 0});
    const int neck1 = add("Neck1", spine1, {0, 2, 0});
    add("Head", neck1, {0, 1.5, 0}, Vector3d(0, 1.5, 0));
    for (double s : {1.0, -1.0}) {
      const std::string S = s > 0 ? "Left" : "Right";
      int j = add(S + "Arm", spine1, {s * 3, 1.5, 0});
      j = add(S + "ForeArm", j, {s * 5, 0, 0});
      const int hand = add(S + "Hand", j, {s * 3.5, 0, 0});
      add(S + "HandIndex1", hand, {s * 0.7, 0, 0}, Vector3d(s * 0.5, 0, 0));
      add(std::string(s > 0 ? "L" : "R") + "Thumb", hand, {0, 0, 0}, Vector3d(s * 0.5, 0, 0.5));
    }
  }

  int add(const std::string& name, int parent, Vector3d offset, std::optional<Vector3d> end = {}) {
    joints_.push_back(Joint{name, parent, offset, "ZYX", end});
    return static_cast<int>(joints_.size()) - 1;
  }
  Joint& joint(const std::string& name) {
    for (Joint& j : joints_) {
      if (j.name == name) return j;
    }
    ADD_FAILURE() << "no joint " << name;
    return joints_.front();
  }

  int channel_count() const { return 3 + 3 * static_cast<int>(joints_.size()); }

  /// One frame: rotations (degrees) by joint name and axis, root position in file units.
  struct Frame {
    Vector3d root = {0, 17.0, 0};
    std::map<std::string, Vector3d> rot;  // joint → (X, Y, Z) degrees
  };

  std::string text(const std::vector<Frame>& frames, double frame_time = 1.0 / 120) const {
    std::ostringstream out;
    out.precision(17);
    out << "HIERARCHY\n";
    emit(out, 0, 0);
    out << "MOTION\nFrames: " << frames.size() << "\nFrame Time: " << frame_time << "\n";
    for (const Frame& f : frames) out << frame_line(f) << "\n";
    return out.str();
  }

  std::string frame_line(const Frame& f) const {
    std::ostringstream out;
    out.precision(17);
    out << f.root.x() << ' ' << f.root.y() << ' ' << f.root.z();
    for (const Joint& j : joints_) {
      const auto it = f.rot.find(j.name);
      const Vector3d r = it == f.rot.end() ? Vector3d::Zero() : it->second;
      for (char axis : j.order) out << ' ' << r[axis - 'X'];
    }
    return out.str();
  }

 private:
  void emit(std::ostringstream& out, int i, int depth) const {
    const Joint& j = joints_[i];
    const std::string pad(depth * 2, ' ');
    out << pad << (j.parent < 0 ? "ROOT " : "JOINT ") << j.name << "\n" << pad << "{\n";
    out << pad << "  OFFSET " << j.offset.x() << ' ' << j.offset.y() << ' ' << j.offset.z() << "\n";
    out << pad << "  CHANNELS " << (j.parent < 0 ? "6 Xposition Yposition Zposition" : "3");
    for (char axis : j.order) out << ' ' << axis << "rotation";
    out << "\n";
    for (std::size_t c = 0; c < joints_.size(); ++c) {
      if (joints_[c].parent == i) emit(out, static_cast<int>(c), depth + 1);
    }
    if (j.end) {
      out << pad << "  End Site\n" << pad << "  {\n"
          << pad << "    OFFSET " << j.end->x() << ' ' << j.end->y() << ' ' << j.end->z() << "\n"
          << pad << "  }\n";
    }
    out << pad << "}\n";
  }

  std::vector<Joint> joints_;
};

fs::path write_text(const std::string& dir, const std::string& name, const std::string& text) {
  const fs::path path = test::scratch_dir(dir) / name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

Result<core::BodyStream> read_text(const std::string& dir, const std::string& text,
                                   const BvhOptions& options = {}) {
  return read_bvh(write_text(dir, "clip.bvh", text), options);
}

/// 1-based number of the first line containing `needle`.
int line_of(const std::string& text, const std::string& needle, int skip = 0) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find(needle) != std::string::npos && skip-- == 0) return n;
  }
  return -1;
}

Vector3d at(const core::BodyStream& s, std::size_t frame, JointId j) {
  return s.frames.at(frame).bodies.at(0)[j].p_D;
}

BvhOptions unturned() {
  BvhOptions o;
  o.face_sensor = false;
  return o;
}

// ---------------------------------------------------------------------------------------
// Analytic forward kinematics

TEST(BvhAnalytic, RestPoseMapsAxesToCameraSpace) {
  TestClip clip;
  auto s = read_text("bvh_rest", clip.text({{}}), unturned());
  ASSERT_TRUE(s.ok()) << s.error().message;
  // BVH: +x is the character's left, +z its front; camera space: its left at −x, front −z.
  const Vector3d arm = at(*s, 0, JointId::ElbowLeft) - at(*s, 0, JointId::ShoulderLeft);
  EXPECT_TRUE(arm.isApprox(Vector3d(-5 * kCmuUnit_m, 0, 0), 1e-12)) << arm.transpose();
  const Vector3d toe = at(*s, 0, JointId::FootLeft) - at(*s, 0, JointId::AnkleLeft);
  EXPECT_TRUE(toe.isApprox(kCmuUnit_m * Vector3d(0, -1, -2), 1e-12)) << toe.transpose();
  // Placement: SpineBase (hip midpoint, 15.5 units up) at x = 0, z = distance; the lowest
  // point, the toe base and its End Site at 17 − 1.5 − 15 − 1 = −0.5 units, on the floor.
  const Vector3d base = at(*s, 0, JointId::SpineBase);
  EXPECT_NEAR(base.x(), 0.0, 1e-12);
  EXPECT_NEAR(base.z(), 2.5, 1e-12);
  EXPECT_NEAR(base.y(), -0.6 + 16.0 * kCmuUnit_m, 1e-12);
  EXPECT_NEAR(at(*s, 0, JointId::FootLeft).y(), -0.6, 1e-12);
  // Derived Kinect joints: Head = mid(Head, Head_end), Neck = mid(Neck1, Head).
  // BVH heights (units): hips 15.5, Spine1 21, Neck1 23, Head 24.5, Head_end 26.
  EXPECT_NEAR(at(*s, 0, JointId::Head).y() - base.y(), kCmuUnit_m * 9.75, 1e-12);
  EXPECT_NEAR(at(*s, 0, JointId::Neck).y() - base.y(), kCmuUnit_m * 8.25, 1e-12);
  EXPECT_NEAR(at(*s, 0, JointId::SpineShoulder).y() - base.y(), kCmuUnit_m * 7.5, 1e-12);
}

TEST(BvhAnalytic, NinetyDegreesAboutZRaisesTheForearm) {
  TestClip clip;
  TestClip::Frame f;
  f.rot["LeftArm"] = {0, 0, 90};
  auto s = read_text("bvh_rotz", clip.text({f}), unturned());
  ASSERT_TRUE(s.ok()) << s.error().message;
  // Rz(90°)·(5, 0, 0) = (0, 5, 0): the elbow goes straight up, the wrist too.
  const Vector3d shoulder = at(*s, 0, JointId::ShoulderLeft);
  EXPECT_TRUE((at(*s, 0, JointId::ElbowLeft) - shoulder).isApprox(Vector3d(0, 5 * kCmuUnit_m, 0), 1e-12));
  EXPECT_TRUE((at(*s, 0, JointId::WristLeft) - shoulder).isApprox(Vector3d(0, 8.5 * kCmuUnit_m, 0), 1e-12));
}

TEST(BvhAnalytic, HipFlexionMovesTheKneeTowardTheSensor) {
  TestClip clip;
  TestClip::Frame f;
  f.rot["LeftUpLeg"] = {-90, 0, 0};
  f.rot["LeftLeg"] = {90, 0, 0};  // knee flexed back to vertical
  auto s = read_text("bvh_hipflex", clip.text({f}), unturned());
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Vector3d hip = at(*s, 0, JointId::HipLeft);
  EXPECT_TRUE((at(*s, 0, JointId::KneeLeft) - hip).isApprox(Vector3d(0, 0, -7.5 * kCmuUnit_m), 1e-12));
  EXPECT_TRUE((at(*s, 0, JointId::AnkleLeft) - hip).isApprox(Vector3d(0, -7.5, -7.5) * kCmuUnit_m, 1e-12));
}

TEST(BvhAnalytic, RotationOrderIsReadPerJoint) {
  // Same values X = 90°, Y = 90°: ZYX gives R = Ry·Rx, ZXY gives R = Rx·Ry.
  // Ry(90)·Rx(90)·(5,0,0) = (0,0,−5); Rx(90)·Ry(90)·(5,0,0) = (0,5,0).
  TestClip::Frame f;
  f.rot["LeftArm"] = {90, 90, 0};
  TestClip zyx;
  TestClip zxy;
  zxy.joint("LeftArm").order = "ZXY";
  auto a = read_text("bvh_zyx", zyx.text({f}), unturned());
  auto b = read_text("bvh_zxy", zxy.text({f}), unturned());
  ASSERT_TRUE(a.ok()) << a.error().message;
  ASSERT_TRUE(b.ok()) << b.error().message;
  const Vector3d da = at(*a, 0, JointId::ElbowLeft) - at(*a, 0, JointId::ShoulderLeft);
  const Vector3d db = at(*b, 0, JointId::ElbowLeft) - at(*b, 0, JointId::ShoulderLeft);
  // Camera space flips x and z.
  EXPECT_TRUE(da.isApprox(Vector3d(0, 0, 5 * kCmuUnit_m), 1e-12)) << da.transpose();
  EXPECT_TRUE(db.isApprox(Vector3d(0, 5 * kCmuUnit_m, 0), 1e-12)) << db.transpose();
}

TEST(BvhAnalytic, RootTranslationAndRotationCompose) {
  TestClip clip;
  TestClip::Frame f0;
  TestClip::Frame f1;
  f1.root = {2, 17, -3};         // moves 2 left, 3 back (BVH)
  f1.rot["Hips"] = {0, 90, 0};   // and turns to its left
  auto s = read_text("bvh_root", clip.text({f0, f1}, 1.0 / 30), unturned());
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->frames.size(), 2u);
  const Vector3d move = at(*s, 1, JointId::SpineBase) - at(*s, 0, JointId::SpineBase);
  // Hip midpoint sits at (0, −1.5, 0) below the root and turns with it; the root moves by
  // (2, 0, −3) units → camera (−2, 0, 3).
  EXPECT_TRUE(move.isApprox(kCmuUnit_m * Vector3d(-2, 0, 3), 1e-12)) << move.transpose();
  // Ry(90) takes the left hip (+1.5, 0, 0) to (0, 0, −1.5): behind, i.e. camera +z.
  const Vector3d hip = at(*s, 1, JointId::HipLeft) - at(*s, 1, JointId::SpineBase);
  EXPECT_TRUE(hip.isApprox(kCmuUnit_m * Vector3d(0, 0, 1.5), 1e-12)) << hip.transpose();
}

TEST(BvhAnalytic, FaceSensorTurnsFrameZeroToFaceTheSensor) {
  TestClip clip;
  TestClip::Frame f;
  f.rot["Hips"] = {0, 135, 0};  // its back three-quarters to the sensor
  auto turned = read_text("bvh_face", clip.text({f}));
  auto kept = read_text("bvh_noface", clip.text({f}), unturned());
  ASSERT_TRUE(turned.ok()) << turned.error().message;
  ASSERT_TRUE(kept.ok()) << kept.error().message;
  const Vector3d l = at(*turned, 0, JointId::HipLeft);
  const Vector3d r = at(*turned, 0, JointId::HipRight);
  EXPECT_GT(r.x(), l.x());
  EXPECT_NEAR(r.z(), l.z(), 1e-12);
  // Facing −z: the toes are nearer the sensor than the ankles.
  EXPECT_LT(at(*turned, 0, JointId::FootLeft).z(), at(*turned, 0, JointId::AnkleLeft).z());
  EXPECT_LT(at(*kept, 0, JointId::HipRight).x(), at(*kept, 0, JointId::HipLeft).x());
}

TEST(BvhAnalytic, ResamplesByNearestFrameWithMicrosecondTimestamps) {
  TestClip clip;
  std::vector<TestClip::Frame> frames(13);  // 12 intervals at 120 fps = 0.1 s
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i].root.x() = static_cast<double>(i);
  auto s = read_text("bvh_resample", clip.text(frames, 1.0 / 120));
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->frames.size(), 4u);  // 0, 1/30, 2/30, 3/30 s
  EXPECT_EQ(s->nominal_fps, 30.0);
  const std::array<std::int64_t, 4> t = {0, 33333, 66667, 100000};
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(s->frames[k].timestamp_us, t[k]);
    // Source frame 4k moved by 4k units (camera −x).
    const double dx = at(*s, k, JointId::SpineBase).x() - at(*s, 0, JointId::SpineBase).x();
    EXPECT_NEAR(dx, -4.0 * static_cast<double>(k) * kCmuUnit_m, 1e-12);
    const core::Body& b = s->frames[k].bodies.at(0);
    EXPECT_EQ(b.id, 1u);
    for (const core::Joint& j : b.joints) {
      EXPECT_EQ(j.state, core::TrackingState::Tracked);
      EXPECT_TRUE(j.q_DJ.isApprox(Eigen::Quaterniond::Identity()));
    }
  }
  BvhOptions all;
  all.target_fps = 0;
  auto k = read_text("bvh_keep", clip.text(frames, 1.0 / 120), all);
  ASSERT_TRUE(k.ok()) << k.error().message;
  EXPECT_EQ(k->frames.size(), 13u);
  EXPECT_EQ(k->frames[3].timestamp_us, 25000);
  EXPECT_DOUBLE_EQ(k->nominal_fps, 120.0);
}

TEST(BvhAnalytic, ToleratesCrlfTabsAndBracesOnTheNameLine) {
  TestClip clip;
  std::string text = clip.text({{}, {}});
  std::string crlf;
  for (char c : text) {
    if (c == '\n') crlf += "\r\n";
    else if (c == ' ') crlf += '\t';
    else crlf += c;
  }
  auto a = read_text("bvh_crlf", crlf);
  ASSERT_TRUE(a.ok()) << a.error().message;
  std::string same_line = text;
  for (std::size_t p; (p = same_line.find("Spine1\n  {")) != std::string::npos;) {
    same_line.replace(p, 10, "Spine1 {");
  }
  auto b = read_text("bvh_brace", same_line);
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_TRUE(at(*a, 0, JointId::Head).isApprox(at(*b, 0, JointId::Head), 1e-12));
}

TEST(BvhAnalytic, DerivesMissingEndSitesAndThumbs) {
  // 02_01 writes zero End Site OFFSETs: head top, finger tip and thumb are then derived.
  TestClip clip;
  for (const char* j : {"Head", "LeftHandIndex1", "LThumb"}) clip.joint(j).end = Vector3d::Zero();
  auto s = read_text("bvh_derived", clip.text({{}}), unturned());
  ASSERT_TRUE(s.ok()) << s.error().message;
  const double u = kCmuUnit_m;
  // Head = Head + 0.5 (Head − Neck1); HandTip = Index1 + 0.8 (Index1 − Hand).
  EXPECT_NEAR((at(*s, 0, JointId::Head) - at(*s, 0, JointId::SpineShoulder)).y(), 2.25 * u, 1e-12);
  EXPECT_TRUE((at(*s, 0, JointId::HandTipLeft) - at(*s, 0, JointId::HandLeft))
                  .isApprox(Vector3d(-0.56 * u, 0, 0), 1e-12));
  // Thumb: the 13_29 End Site offset (0.505, 0, 0.505) in the thumb frame.
  EXPECT_TRUE((at(*s, 0, JointId::ThumbLeft) - at(*s, 0, JointId::WristLeft))
                  .isApprox(Vector3d(-0.505, 0, -0.505) * u, 1e-12));
}

TEST(BvhAnalytic, DetectsMetreUnitsFromTheLegLength) {
  // The same skeleton exported in metres (leg 0.85 m): CMU units would make it 5 cm tall.
  TestClip clip;
  std::string text = clip.text({{}});
  std::string scaled;
  // Scale every number of the hierarchy and the root position by 0.056444.
  std::istringstream in(text);
  std::string line;
  bool motion = false;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string w, out;
    bool first = true;
    bool offset = line.find("OFFSET") != std::string::npos;
    int n = 0;
    while (words >> w) {
      std::string piece = w;
      const bool frame_position = motion && n < 3 && line.find(':') == std::string::npos;
      if ((offset && w != "OFFSET") || frame_position) {
        std::ostringstream v;
        v.precision(17);
        v << std::stod(w) * kCmuUnit_m;
        piece = v.str();
      }
      out += (first ? "" : " ") + piece;
      first = false;
      ++n;
    }
    if (line.rfind("Frame Time", 0) == 0) motion = true;
    scaled += out + "\n";
  }
  auto cmu = read_text("bvh_cmu_units", text, unturned());
  auto metres = read_text("bvh_metres", scaled, unturned());
  ASSERT_TRUE(cmu.ok()) << cmu.error().message;
  ASSERT_TRUE(metres.ok()) << metres.error().message;
  for (int j = 0; j < core::kJointCount; ++j) {
    EXPECT_TRUE(at(*cmu, 0, core::joint_at(j)).isApprox(at(*metres, 0, core::joint_at(j)), 1e-9))
        << core::joint_name(core::joint_at(j));
  }
}

// ---------------------------------------------------------------------------------------
// The shared CMU clips

struct SharedClip {
  const char* file;
  const char* variant;
  double frames;      // in the file
  double frame_time;  // s
};
constexpr std::array<SharedClip, 8> kShared = {{
    {"02_01.bvh", "MB", 343, 0.008333},
    {"13_29.bvh", "MB", 4593, 0.0083333},
    {"131_01.bvh", "MAX", 994, 0.0083333},
    {"131_03.bvh", "MAX", 1102, 0.0083333},
    {"10_01.bvh", "DAZ", 802, 0.00833333},
    {"11_01.bvh", "DAZ", 598, 0.00833333},
    {"02_03.bvh", "HYB", 174, 0.04},
    {"49_04.bvh", "HYB", 252, 0.04},
}};

void PrintTo(const SharedClip& c, std::ostream* os) { *os << c.file; }

class SharedBvh : public ::testing::TestWithParam<SharedClip> {
 protected:
  void SetUp() override {
    path_ = test::shared_data() / "bvh" / GetParam().file;
    ANATOMIRROR_REQUIRE_DATA(path_);
    auto r = read_bvh(path_, options_);
    ASSERT_TRUE(r.ok()) << r.error().message;
    stream_ = std::move(r.value());
  }
  double length(std::size_t f, JointId a, JointId b) const {
    return (at(stream_, f, a) - at(stream_, f, b)).norm();
  }
  fs::path path_;
  BvhOptions options_;
  core::BodyStream stream_;
};

TEST_P(SharedBvh, ReadsWithTheExpectedFrameCountAndTimestamps) {
  const double duration = GetParam().frames * GetParam().frame_time;
  EXPECT_NEAR(static_cast<double>(stream_.frames.size()), duration * 30.0, 1.0);
  EXPECT_EQ(stream_.source, "bvh:" + path_.string());
  EXPECT_EQ(stream_.nominal_fps, 30.0);
  for (std::size_t k = 0; k < stream_.frames.size(); ++k) {
    ASSERT_EQ(stream_.frames[k].bodies.size(), 1u);
    EXPECT_EQ(stream_.frames[k].timestamp_us, std::llround(static_cast<double>(k) * 1e6 / 30.0));
  }
}

TEST_P(SharedBvh, LimbBonesAreRigidAndAnatomical) {
  struct Limb {
    JointId a, b;
    double lo, hi;  // m
  };
  const std::array<Limb, 8> limbs = {{
      {JointId::HipLeft, JointId::KneeLeft, 0.30, 0.60},
      {JointId::HipRight, JointId::KneeRight, 0.30, 0.60},
      {JointId::KneeLeft, JointId::AnkleLeft, 0.30, 0.60},
      {JointId::KneeRight, JointId::AnkleRight, 0.30, 0.60},
      {JointId::ShoulderLeft, JointId::ElbowLeft, 0.20, 0.40},
      {JointId::ShoulderRight, JointId::ElbowRight, 0.20, 0.40},
      {JointId::ElbowLeft, JointId::WristLeft, 0.15, 0.35},
      {JointId::ElbowRight, JointId::WristRight, 0.15, 0.35},
  }};
  for (const Limb& limb : limbs) {
    const double l0 = length(0, limb.a, limb.b);
    EXPECT_GE(l0, limb.lo) << core::joint_name(limb.a) << "–" << core::joint_name(limb.b);
    EXPECT_LE(l0, limb.hi) << core::joint_name(limb.a) << "–" << core::joint_name(limb.b);
    double worst = 0;
    for (std::size_t f = 0; f < stream_.frames.size(); ++f) {
      worst = std::max(worst, std::abs(length(f, limb.a, limb.b) - l0) / l0);
    }
    EXPECT_LT(worst, 1e-6) << core::joint_name(limb.a) << "–" << core::joint_name(limb.b);
  }
}

TEST_P(SharedBvh, StandsOnTheFloorFacingTheSensor) {
  const double floor = -options_.sensor_height_m;
  const Vector3d base = at(stream_, 0, JointId::SpineBase);
  // The middle of the pelvis path is at x = 0, z = distance; every clip stays in front.
  double lo_x = 1e9, hi_x = -1e9, lo_z = 1e9, hi_z = -1e9;
  for (std::size_t f = 0; f < stream_.frames.size(); ++f) {
    const Vector3d b = at(stream_, f, JointId::SpineBase);
    lo_x = std::min(lo_x, b.x()), hi_x = std::max(hi_x, b.x());
    lo_z = std::min(lo_z, b.z()), hi_z = std::max(hi_z, b.z());
  }
  // (over the source frames; resampling to 30 fps keeps most of them)
  EXPECT_NEAR(0.5 * (lo_x + hi_x), 0.0, 0.05);
  EXPECT_NEAR(0.5 * (lo_z + hi_z), options_.distance_m, 0.05);
  EXPECT_GT(lo_z, 0.0);
  EXPECT_GT(at(stream_, 0, JointId::HipRight).x(), at(stream_, 0, JointId::HipLeft).x());
  EXPECT_NEAR(at(stream_, 0, JointId::HipRight).z(), at(stream_, 0, JointId::HipLeft).z(), 1e-9);
  // Head well above the pelvis at the start; stature plausible (head centre 1.3–1.8 m).
  const double head = at(stream_, 0, JointId::Head).y();
  EXPECT_GT(head - base.y(), 0.4);
  EXPECT_GT(head - floor, 1.3);
  EXPECT_LT(head - floor, 1.8);
  // Feet: never below the floor, and the lowest foot touches it within 8 cm.
  double lowest_foot = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < stream_.frames.size(); ++f) {
    for (JointId j : {JointId::FootLeft, JointId::FootRight, JointId::AnkleLeft, JointId::AnkleRight}) {
      lowest_foot = std::min(lowest_foot, at(stream_, f, j).y());
    }
  }
  EXPECT_GE(lowest_foot, floor - 1e-9);
  EXPECT_LT(lowest_foot, floor + 0.08);
}

TEST_P(SharedBvh, EveryJointIsFiniteAndStartsInFrontOfTheSensor) {
  // Walks and runs travel several metres, toward and past the sensor: only frame 0 is
  // required in front of it.
  double near = std::numeric_limits<double>::infinity();
  double far = -near;
  for (std::size_t f = 0; f < stream_.frames.size(); ++f) {
    for (const core::Joint& j : stream_.frames[f].bodies.at(0).joints) {
      ASSERT_TRUE(j.p_D.allFinite());
      if (f == 0) {
        EXPECT_GT(j.p_D.z(), 1.5);
      }
      near = std::min(near, j.p_D.z());
      far = std::max(far, j.p_D.z());
    }
  }
  RecordProperty("z_min_mm", static_cast<int>(std::lround(near * 1000)));
  RecordProperty("z_max_mm", static_cast<int>(std::lround(far * 1000)));
}

INSTANTIATE_TEST_SUITE_P(Clips, SharedBvh, ::testing::ValuesIn(kShared),
                         [](const auto& info) {
                           std::string n = std::string(info.param.variant) + "_" + info.param.file;
                           std::replace_if(n.begin(), n.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)); }, '_');
                           return n;
                         });

// ---------------------------------------------------------------------------------------
// Documented errors: each fails with the file, the line and the key phrase.

class BvhErrors : public ::testing::Test {
 protected:
  std::string good_ = TestClip().text({{}, {}});

  /// Reads `text` and expects an error containing every piece (the file name is checked).
  void expect_error(const std::string& text, const std::vector<std::string>& pieces,
                    const BvhOptions& options = {}) {
    const fs::path path = write_text("bvh_errors", "bad.bvh", text);
    auto r = read_bvh(path, options);
    ASSERT_FALSE(r.ok()) << "expected failure";
    const std::string& m = r.error().message;
    // Option errors name the option, not the file.
    if (options.validate().ok()) {
      EXPECT_EQ(m.rfind(path.string(), 0), 0u) << m;
    }
    for (const std::string& p : pieces) EXPECT_NE(m.find(p), std::string::npos) << "'" << p << "' not in: " << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  static std::string replace(std::string s, const std::string& from, const std::string& to, int skip = 0) {
    std::size_t p = s.find(from);
    while (skip-- > 0 && p != std::string::npos) p = s.find(from, p + 1);
    if (p == std::string::npos) {
      ADD_FAILURE() << "no '" << from << "'";
      return s;
    }
    return s.replace(p, from.size(), to);
  }
  std::string at_line(const std::string& text, const std::string& needle, int skip = 0) {
    return ":" + std::to_string(line_of(text, needle, skip)) + ":";
  }
};

TEST_F(BvhErrors, MissingFile) {
  auto r = read_bvh(test::scratch_dir("bvh_missing") / "nope.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("nope.bvh: no such file"), std::string::npos) << r.error().message;
}

TEST_F(BvhErrors, EmptyFile) { expect_error("", {"empty file"}); }
TEST_F(BvhErrors, BlankFile) { expect_error("  \n\n\t\n", {"empty file"}); }

TEST_F(BvhErrors, MissingHierarchy) {
  expect_error(replace(good_, "HIERARCHY", "HIERARCHIE"), {":1: missing HIERARCHY", "'HIERARCHIE'"});
}

TEST_F(BvhErrors, BadChannelsCount) {
  const std::string t = replace(good_, "CHANNELS 3 Z", "CHANNELS 7 Z");
  expect_error(t, {at_line(t, "CHANNELS 7"), "bad CHANNELS count of LeftUpLeg", "got '7'", "0 to 6"});
  const std::string u = replace(good_, "CHANNELS 3 Z", "CHANNELS 2 Z");
  expect_error(u, {at_line(u, "CHANNELS 2"), "do not match the count", "got 3 names, expected 2"});
}

TEST_F(BvhErrors, BadChannelsName) {
  const std::string t = replace(good_, "Yrotation", "Wrotation", 2);
  expect_error(t, {at_line(t, "Wrotation"), "bad CHANNELS name", "'Wrotation'", "Xposition"});
  const std::string u = replace(good_, "Yrotation Xrotation", "Xrotation Xrotation", 1);
  expect_error(u, {at_line(u, "Xrotation Xrotation"), "listed twice"});
}

TEST_F(BvhErrors, UnbalancedBraces) {
  const std::string extra = replace(good_, "MOTION", "}\nMOTION");
  expect_error(extra, {":" + std::to_string(line_of(extra, "MOTION") - 1) + ":", "unbalanced braces",
                       "'}' without a matching '{'"});
  const std::string missing = replace(good_, "}\nMOTION", "MOTION");
  expect_error(missing, {at_line(missing, "MOTION"), "unbalanced braces", "1 unclosed '{'"});
  const std::string eof = good_.substr(0, good_.find("  JOINT Spine\n"));
  expect_error(eof, {"unbalanced braces", "hierarchy ends inside Hips"});
}

TEST_F(BvhErrors, MissingMotion) {
  const std::string t = good_.substr(0, good_.find("MOTION"));
  expect_error(t, {"missing MOTION section", "got end of file"});
}

TEST_F(BvhErrors, MissingOffsetAndBadOffset) {
  const std::string t = replace(good_, "OFFSET 0 -7.5 0", "OFFSET 0 -7.5");
  expect_error(t, {at_line(t, "OFFSET 0 -7.5"), "bad OFFSET of LeftLeg", "got 2 values, expected 3"});
  const std::string u = replace(good_, "OFFSET 0 -7.5 0", "OFFSET 0 x 0");
  expect_error(u, {at_line(u, "OFFSET 0 x 0"), "not a finite number", "'x'"});
}

TEST_F(BvhErrors, WrongNumberOfFrameValues) {
  const std::string line1 = TestClip().frame_line({});
  const std::string t = replace(good_, line1 + "\n", line1 + " 1\n", 1);
  const int n = line_of(t, "Frame Time") + 2;
  expect_error(t, {":" + std::to_string(n) + ":", "frame 1 has the wrong number of values",
                   "got 73, expected 72"});
}

TEST_F(BvhErrors, NanInAFrame) {
  const std::string line1 = TestClip().frame_line({});
  const std::string t = replace(good_, line1 + "\n", "nan" + line1.substr(1) + "\n", 0);
  const int n = line_of(t, "Frame Time") + 1;
  expect_error(t, {":" + std::to_string(n) + ":", "frame 0, column 1 is not a finite number", "got 'nan'"});
}

TEST_F(BvhErrors, TruncatedMotion) {
  const std::string t = replace(good_, "Frames: 2", "Frames: 3");
  expect_error(t, {"truncated motion", "got 2 frames, expected 3"});
  const std::string cut = good_.substr(0, good_.rfind('\n', good_.size() - 2) + 1);
  expect_error(cut, {"truncated motion", "got 1 frames, expected 2"});
}

TEST_F(BvhErrors, MoreFramesThanDeclared) {
  const std::string t = replace(good_, "Frames: 2", "Frames: 1");
  expect_error(t, {":" + std::to_string(line_of(t, "Frame Time") + 2) + ":",
                   "more frame lines than 'Frames:' declares", "got frame 2, expected 1 frames"});
}

TEST_F(BvhErrors, BadFrameCountAndFrameTime) {
  const std::string t = replace(good_, "Frames: 2", "Frames: -2");
  expect_error(t, {at_line(t, "Frames:"), "bad frame count", "'-2'"});
  const std::string zero = TestClip().text({{}, {}}, 0.0);
  expect_error(zero, {at_line(zero, "Frame Time"), "Frame Time must be positive", "got 0,"});
  const std::string hour = TestClip().text({{}, {}}, 3600);
  expect_error(hour, {at_line(hour, "Frame Time"), "Frame Time too long", "got 3600, expected at most 60 s"});
  const std::string neg = TestClip().text({{}, {}}, -0.01);
  expect_error(neg, {at_line(neg, "Frame Time"), "Frame Time must be positive", "got -0.01,"});
}

TEST_F(BvhErrors, UnknownSkeleton) {
  const std::string t = replace(good_, "JOINT LeftArm", "JOINT LeftUpperArm");
  expect_error(t, {":2:", "unknown skeleton", "no joint for Kinect ShoulderLeft", "tried LeftArm",
                   "root 'Hips'"});
}

TEST_F(BvhErrors, UnexpectedWordInHierarchy) {
  const std::string t = replace(good_, "JOINT Spine\n", "JOINTS Spine\n");
  expect_error(t, {at_line(t, "JOINTS"), "unexpected word in HIERARCHY", "'JOINTS'"});
}

TEST_F(BvhErrors, InvalidOptions) {
  BvhOptions o;
  o.distance_m = -1;
  expect_error(good_, {"BvhOptions::distance_m = -1. Violated constraint: 0 < distance_m <= 100"}, o);
}

TEST(BvhOptionsTest, Validate) {
  EXPECT_TRUE(BvhOptions{}.validate().ok());
  BvhOptions o;
  o.target_fps = std::nan("");
  ASSERT_FALSE(o.validate().ok());
  EXPECT_NE(o.validate().error().message.find("BvhOptions::target_fps = nan. Violated constraint"),
            std::string::npos)
      << o.validate().error().message;
  o = {};
  o.distance_m = 0;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.sensor_height_m = std::numeric_limits<double>::infinity();
  ASSERT_FALSE(o.validate().ok());
  EXPECT_NE(o.validate().error().message.find("sensor_height_m = inf"), std::string::npos);
  o = {};
  o.target_fps = -1;  // keeps the clip's rate
  EXPECT_TRUE(o.validate().ok());
}

// ---------------------------------------------------------------------------------------
// Fuzzer: seeded mutations must fail cleanly or read, never crash.

TEST(BvhFuzz, SeededMutationsNeverCrash) {
  TestClip clip;
  std::vector<TestClip::Frame> frames(4);
  frames[2].rot["LeftArm"] = {10, 20, 30};
  const std::string good = clip.text(frames);
  std::mt19937_64 rng(20240611);
  const fs::path dir = test::scratch_dir("bvh_fuzz");
  const std::string alphabet = "{}0123456789.-eE \n\tJOINTEndSiteCHANNELSOFFSETnaif:";
  int failed = 0;
  int read = 0;
  for (int i = 0; i < 400; ++i) {
    std::string t = good;
    const int kind = static_cast<int>(rng() % 5);
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !t.empty(); ++e) {
      const std::size_t p = rng() % t.size();
      switch (kind) {
        case 0: t.resize(p); break;                                                  // truncate
        case 1: t[p] = static_cast<char>(t[p] ^ (1u << (rng() % 8))); break;            // flip a bit
        case 2: t[p] = alphabet[rng() % alphabet.size()]; break;                       // swap a byte
        case 3: t.erase(p, 1 + rng() % 20); break;                                     // delete a run
        default: t.insert(p, t.substr(rng() % t.size(), 1 + rng() % 40)); break;       // duplicate
      }
    }
    const fs::path path = dir / ("m" + std::to_string(i) + ".bvh");
    std::ofstream(path, std::ios::binary) << t;
    auto r = read_bvh(path);
    if (r.ok()) {
      ++read;
      for (const core::BodyFrame& f : r->frames) {
        for (const core::Joint& j : f.bodies.at(0).joints) ASSERT_TRUE(j.p_D.allFinite());
      }
    } else {
      ++failed;
      EXPECT_EQ(r.error().message.rfind(path.string(), 0), 0u) << r.error().message;
    }
    fs::remove(path);
  }
  EXPECT_GT(failed, 0);
  RecordProperty("read", read);
  RecordProperty("failed", failed);
}

TEST(BvhFuzz, SeededMutationsOfARealClipNeverCrash) {
  const fs::path real = test::shared_data() / "bvh" / "131_01.bvh";  // MAX: mixed ZYX/ZXY
  ANATOMIRROR_REQUIRE_DATA(real);
  std::ifstream in(real, std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::mt19937_64 rng(7);
  const fs::path dir = test::scratch_dir("bvh_fuzz_real");
  for (int i = 0; i < 40; ++i) {
    std::string t = good;
    // Mutations aimed at the hierarchy (first 6 kB) and anywhere.
    for (int e = 0; e < 3; ++e) {
      const std::size_t p = rng() % (i % 2 ? t.size() : std::min<std::size_t>(t.size(), 6000));
      if (rng() % 3 == 0) {
        t.erase(p, 1 + rng() % 8);
      } else {
        t[p] = static_cast<char>(t[p] ^ (1u << (rng() % 8)));
      }
    }
    const fs::path path = dir / "m.bvh";
    std::ofstream(path, std::ios::binary) << t;
    auto r = read_bvh(path);
    if (!r.ok()) {
      EXPECT_EQ(r.error().message.rfind(path.string(), 0), 0u) << r.error().message;
    }
  }
}

}  // namespace
}  // namespace anatomirror::io
