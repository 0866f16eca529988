// Tests of the motion library (synth/motion.hpp): parsing and options, then per motion the
// properties every pose track must have (exact bones, limits, smoothness, floor, neutral ends)
// and what each motion is for (T-pose arms horizontal, forearms vertical, crossed wrists,
// planted feet, 90° yaw, …), sessions and determinism, and BVH retargeting on the shared CMU
// clips (skipped when ../shared/data is absent).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "anatomirror/core/rotation.hpp"
#include "anatomirror/io/readers.hpp"
#include "anatomirror/synth/motion.hpp"
#include "anatomirror/synth/scripted_motion.hpp"
#include "anatomirror/track/joint_limits.hpp"
#include "support/data.hpp"

namespace anatomirror::synth {
namespace {

using core::JointId;
using Eigen::Vector3d;
namespace fs = std::filesystem;

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kL = 0, kR = 1;

int idx(JointId j) { return core::index(j); }

// The 1.75 m subject of scripted_motion, measured the way the tracker measures a user.
const track::SkeletonModel& subject() {
  static const track::SkeletonModel m = [] {
    auto stream = scripted_motion();
    auto model = track::estimate_skeleton_model(stream.value(), 1);
    return model.value();
  }();
  return m;
}

// A smaller subject (about 1.60 m) with the default Kinect offsets, lengths set by hand.
track::SkeletonModel small_subject() {
  std::array<double, core::kJointCount> L{};
  auto set = [&L](JointId j, double v) {
    L[idx(j)] = v;
    L[idx(core::mirror(j))] = v;
  };
  set(JointId::SpineMid, 0.27);
  set(JointId::SpineShoulder, 0.20);
  set(JointId::Neck, 0.06);
  set(JointId::Head, 0.13);
  set(JointId::ShoulderLeft, 0.16);
  set(JointId::ElbowLeft, 0.28);
  set(JointId::WristLeft, 0.23);
  set(JointId::HandLeft, 0.07);
  set(JointId::HandTipLeft, 0.09);
  set(JointId::ThumbLeft, 0.05);
  set(JointId::HipLeft, 0.08);
  set(JointId::KneeLeft, 0.39);
  set(JointId::AnkleLeft, 0.38);
  set(JointId::FootLeft, 0.11);
  return track::model_from_lengths(L);
}

PoseTrack session(const std::string& list, const track::SkeletonModel& m = subject(), const MotionOptions& o = {}) {
  auto specs = parse_motions(list);
  EXPECT_TRUE(specs.ok()) << specs.error().message;
  if (!specs) return {};
  auto t = make_session(*specs, m, o);
  EXPECT_TRUE(t.ok()) << t.error().message;
  return t.ok() ? std::move(t.value()) : PoseTrack{};
}

std::vector<core::JointPositions> positions(const PoseTrack& t, const track::SkeletonModel& m) {
  std::vector<core::JointPositions> p;
  for (const track::Pose& pose : t.poses) p.push_back(track::forward_kinematics(pose, m));
  return p;
}

std::vector<std::size_t> frames_of(const PoseTrack& t, const std::string& name) {
  std::vector<std::size_t> f;
  for (std::size_t k = 0; k < t.motion.size(); ++k) {
    if (t.motion[k] == name) f.push_back(k);
  }
  return f;
}

// Runs of consecutive held frames, as (first, count).
std::vector<std::pair<std::size_t, std::size_t>> held_runs(const PoseTrack& t) {
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  for (std::size_t k = 0; k < t.held.size(); ++k) {
    if (!t.held[k]) continue;
    if (runs.empty() || runs.back().first + runs.back().second != k) runs.push_back({k, 0});
    ++runs.back().second;
  }
  return runs;
}

double angle_deg(const Vector3d& a, const Vector3d& b) { return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg; }

Vector3d dir(const core::JointPositions& p, JointId from, JointId to) { return (p[idx(to)] - p[idx(from)]).normalized(); }

// Heading of the pelvis: the angle its x axis (the subject's right) has turned about +y.
double yaw_deg(const track::Pose& pose) {
  const Vector3d x = pose.q_local[idx(JointId::SpineBase)] * Vector3d::UnitX();
  return std::atan2(-x.z(), x.x()) / kDeg;
}

// Knee flexion from positions: the angle between thigh and shank.
double knee_deg(const core::JointPositions& p, int side) {
  const JointId hip = side == kL ? JointId::HipLeft : JointId::HipRight;
  const JointId knee = side == kL ? JointId::KneeLeft : JointId::KneeRight;
  const JointId ankle = side == kL ? JointId::AnkleLeft : JointId::AnkleRight;
  return angle_deg(p[idx(knee)] - p[idx(hip)], p[idx(ankle)] - p[idx(knee)]);
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) ma += a[i] / n, mb += b[i] / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

// Do the 2D segments ab and cd cross?
bool segments_cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, const Eigen::Vector2d& d) {
  auto orient = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
    return (q.x() - p.x()) * (r.y() - p.y()) - (q.y() - p.y()) * (r.x() - p.x());
  };
  return orient(a, b, c) * orient(a, b, d) < 0 && orient(c, d, a) * orient(c, d, b) < 0;
}
// Pinhole projection onto the sensor's image plane (scale irrelevant).
Eigen::Vector2d project(const Vector3d& p) { return Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()); }

// ---------------------------------------------------------------------------------------
// Names, parsing, options.

TEST(MotionNames, EveryKindHasItsCommandLineNameAndParsesBack) {
  const std::vector<std::pair<MotionKind, std::string>> names = {
      {MotionKind::Calibration, "calibration"},   {MotionKind::TPose, "t_pose"},
      {MotionKind::ElbowFlexion, "elbow_flexion"}, {MotionKind::KneeFlexion, "knee_flexion"},
      {MotionKind::Squat, "squat"},               {MotionKind::HandCrossing, "hand_crossing"},
      {MotionKind::ArmRaises, "arm_raises"},       {MotionKind::TurnProfile, "turn_profile"},
      {MotionKind::TurnThreeQuarter, "turn_three_quarter"}, {MotionKind::WalkInPlace, "walk_in_place"},
      {MotionKind::Sitting, "sitting"},           {MotionKind::Bvh, "bvh"}};
  for (const auto& [kind, name] : names) {
    EXPECT_EQ(motion_name(kind), name);
    if (kind == MotionKind::Bvh) continue;
    auto r = parse_motions(name);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_EQ(r->size(), 1u);
    EXPECT_EQ(r->front().kind, kind);
  }
}

TEST(ParseMotions, ListsInOrderWithBvhPaths) {
  auto r = parse_motions("calibration,squat,hand_crossing");
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ((*r)[0].kind, MotionKind::Calibration);
  EXPECT_EQ((*r)[1].kind, MotionKind::Squat);
  EXPECT_EQ((*r)[2].kind, MotionKind::HandCrossing);

  r = parse_motions("t_pose,bvh:/path/clip.bvh");
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].kind, MotionKind::TPose);
  EXPECT_EQ((*r)[1].kind, MotionKind::Bvh);
  EXPECT_EQ((*r)[1].bvh, fs::path("/path/clip.bvh"));

  r = parse_motions(" squat , sitting ");  // spaces around entries are forgiven
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->size(), 2u);
}

TEST(ParseMotions, UnknownNameIsNamedAndTheKnownOnesListed) {
  auto r = parse_motions("squat,dance");
  ASSERT_FALSE(r.ok());
  const std::string& m = r.error().message;
  EXPECT_NE(m.find("unknown motion \"dance\""), std::string::npos) << m;
  for (const char* known : {"calibration", "t_pose", "elbow_flexion", "knee_flexion", "squat", "hand_crossing",
                            "arm_raises", "turn_profile", "turn_three_quarter", "walk_in_place", "sitting",
                            "bvh:<file>"}) {
    EXPECT_NE(m.find(known), std::string::npos) << known << " missing from: " << m;
  }
  EXPECT_FALSE(parse_motions("Squat").ok());  // names are case-sensitive
}

TEST(ParseMotions, EmptyListOrEntryFails) {
  for (const char* list : {"", "   "}) {
    auto r = parse_motions(list);
    ASSERT_FALSE(r.ok()) << list;
    EXPECT_NE(r.error().message.find("motion list is empty"), std::string::npos) << r.error().message;
  }
  auto r = parse_motions("squat,,sitting");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("entry 2 is empty"), std::string::npos) << r.error().message;
  r = parse_motions("squat,");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("entry 2 is empty"), std::string::npos) << r.error().message;
}

TEST(ParseMotions, BvhWithoutPathFails) {
  for (const char* list : {"bvh", "bvh:", "squat,bvh: "}) {
    auto r = parse_motions(list);
    ASSERT_FALSE(r.ok()) << list;
    EXPECT_NE(r.error().message.find("has no path (expected bvh:<file>)"), std::string::npos) << r.error().message;
  }
}

TEST(MotionOptions, DefaultsAreValidAndEachBadFieldIsNamed) {
  EXPECT_TRUE(MotionOptions{}.validate().ok());
  struct Case {
    void (*set)(MotionOptions&);
    const char* message;
  };
  const Case cases[] = {
      {[](MotionOptions& o) { o.fps = 0; }, "MotionOptions::fps = 0. Violated constraint: 0 < fps <= 1000"},
      {[](MotionOptions& o) { o.distance_m = 0.2; },
       "MotionOptions::distance_m = 0.2. Violated constraint: 0.5 <= distance_m <= 8"},
      {[](MotionOptions& o) { o.sensor_height_m = -1; },
       "MotionOptions::sensor_height_m = -1. Violated constraint: 0 <= sensor_height_m <= 3"},
      {[](MotionOptions& o) { o.ankle_height_m = 0; },
       "MotionOptions::ankle_height_m = 0. Violated constraint: 0 < ankle_height_m <= 0.3"},
      {[](MotionOptions& o) { o.root_height_m = 0.05; },
       "MotionOptions::root_height_m = 0.05. Violated constraint: ankle_height_m (0.08) < root_height_m <= 2"},
      {[](MotionOptions& o) { o.speed = 0; }, "MotionOptions::speed = 0. Violated constraint: 0.1 <= speed <= 10"},
      {[](MotionOptions& o) { o.speed = std::nan(""); }, "MotionOptions::speed = nan. Violated constraint"},
  };
  for (const Case& c : cases) {
    MotionOptions o;
    c.set(o);
    const Status s = o.validate();
    ASSERT_FALSE(s.ok()) << c.message;
    EXPECT_NE(s.error().message.find(c.message), std::string::npos) << s.error().message;
    // make_session checks them too, with the same message.
    auto t = make_session({MotionSpec{MotionKind::Squat, {}}}, subject(), o);
    ASSERT_FALSE(t.ok());
    EXPECT_EQ(t.error().message, s.error().message);
  }
}

TEST(MakeSession, RejectsAnInvalidSkeletonAndAnEmptyList) {
  track::SkeletonModel bad = subject();
  bad.length_m[idx(JointId::KneeLeft)] = 0;
  auto t = make_session({MotionSpec{MotionKind::Squat, {}}}, bad);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().message.find("subject skeleton: SkeletonModel.length_m[KneeLeft] = 0"), std::string::npos)
      << t.error().message;
  t = make_session({}, subject());
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().message.find("no motions"), std::string::npos) << t.error().message;
}

// ---------------------------------------------------------------------------------------
// Properties every scripted motion has.

class EveryMotion : public ::testing::TestWithParam<MotionKind> {
 protected:
  void SetUp() override {
    track_ = session(motion_name(GetParam()));
    p_ = positions(track_, subject());
    frames_ = frames_of(track_, motion_name(GetParam()));
  }
  PoseTrack track_;
  std::vector<core::JointPositions> p_;
  std::vector<std::size_t> frames_;
};

TEST_P(EveryMotion, LastsAUserRealisticThreeToEightSecondsAmidNeutralPauses) {
  ASSERT_EQ(track_.poses.size(), track_.motion.size());
  ASSERT_EQ(track_.poses.size(), track_.held.size());
  EXPECT_EQ(track_.fps, 30.0);
  EXPECT_GE(frames_.size(), 3u * 30u);
  EXPECT_LE(frames_.size(), 8u * 30u);
  // One contiguous run between a 0.5 s neutral pause before and after.
  ASSERT_FALSE(frames_.empty());
  EXPECT_EQ(frames_.back() - frames_.front() + 1, frames_.size());
  EXPECT_EQ(frames_.front(), 15u);
  EXPECT_EQ(track_.poses.size(), frames_.size() + 30u);
  for (std::size_t k = 0; k < track_.motion.size(); ++k) {
    if (k < frames_.front() || k > frames_.back()) {
      EXPECT_EQ(track_.motion[k], "neutral") << k;
    }
  }
}

TEST_P(EveryMotion, BoneLengthsAreTheSkeletonsExactly) {
  const track::SkeletonModel& m = subject();
  for (std::size_t k = 0; k < p_.size(); ++k) {
    for (const core::Bone& b : core::bones()) {
      ASSERT_NEAR((p_[k][idx(b.child)] - p_[k][idx(b.parent)]).norm(), m.length_m[idx(b.child)], 1e-9)
          << core::joint_name(b.child) << " frame " << k;
    }
  }
}

TEST_P(EveryMotion, EveryRotationIsInsideTheDefaultJointLimits) {
  const auto& limits = track::default_joint_limits();
  for (std::size_t k = 0; k < track_.poses.size(); ++k) {
    const track::Pose& pose = track_.poses[k];
    ASSERT_EQ(pose.violations, 0) << "frame " << k;
    for (int j = 0; j < core::kJointCount; ++j) {
      ASSERT_FALSE(track::violates(limits[core::joint_at(j)], pose.angles[j]))
          << core::joint_name(core::joint_at(j)) << " frame " << k << ": " << pose.angles[j].s1_deg << ", "
          << pose.angles[j].s2_deg << ", " << pose.angles[j].twist_deg;
      // q_world is the chain of q_local.
      const auto par = core::parent(core::joint_at(j));
      const Eigen::Quaterniond expect =
          par ? pose.q_world[idx(*par)] * pose.q_local[j] : pose.q_local[j];
      ASSERT_LT(core::angular_distance(expect, pose.q_world[j]), 1e-9);
    }
    // The tracker's own measurement of the true joints agrees (paper §3.2 solver, constrained).
    const track::Pose solved = track::solve_pose(p_[k], subject(), limits, {});
    ASSERT_EQ(solved.violations, 0) << "frame " << k;
  }
}

TEST_P(EveryMotion, IsSmoothWithPlausibleVelocitiesAndAccelerations) {
  const double fps = track_.fps;
  double v_max = 0, a_max = 0;
  for (std::size_t k = 1; k + 1 < p_.size(); ++k) {
    for (int j = 0; j < core::kJointCount; ++j) {
      v_max = std::max(v_max, (p_[k + 1][j] - p_[k][j]).norm() * fps);
      a_max = std::max(a_max, (p_[k + 1][j] - 2 * p_[k][j] + p_[k - 1][j]).norm() * fps * fps);
    }
  }
  EXPECT_LT(v_max, 6.0);   // m/s: a fast arm raise's hand tip
  EXPECT_LT(a_max, 60.0);  // m/s²: no velocity jump (one would be ≥ v·fps)
}

TEST_P(EveryMotion, FeetStayOnTheFloorTheLowerAnkleAtItsHeight) {
  const MotionOptions o;
  const double floor = -o.sensor_height_m;
  for (std::size_t k = 0; k < p_.size(); ++k) {
    const double ankle = std::min(p_[k][idx(JointId::AnkleLeft)].y(), p_[k][idx(JointId::AnkleRight)].y());
    ASSERT_NEAR(ankle, floor + o.ankle_height_m, 1e-9) << "frame " << k;
    for (JointId j : {JointId::FootLeft, JointId::FootRight}) {
      ASSERT_GT(p_[k][idx(j)].y(), floor) << core::joint_name(j) << " frame " << k;
    }
  }
}

TEST_P(EveryMotion, StartsAndEndsInTheNeutralStance) {
  ASSERT_FALSE(frames_.empty());
  const core::JointPositions& rest = p_.front();
  auto near_rest = [&](std::size_t k, double tol) {
    double worst = 0;
    for (int j = 0; j < core::kJointCount; ++j) worst = std::max(worst, (p_[k][j] - rest[j]).norm());
    return worst < tol;
  };
  EXPECT_TRUE(near_rest(frames_.front(), 1e-9));
  EXPECT_TRUE(near_rest(frames_.back(), 0.01));  // one frame before the end at rest
  EXPECT_TRUE(near_rest(frames_.back() + 1, 1e-9));
  EXPECT_TRUE(near_rest(p_.size() - 1, 1e-9));
}

TEST_P(EveryMotion, HeldOnlyInCalibrationPoses) {
  const MotionKind k = GetParam();
  const bool calibration = k == MotionKind::TPose || k == MotionKind::ElbowFlexion || k == MotionKind::KneeFlexion;
  bool any = false;
  for (std::size_t f = 0; f < track_.held.size(); ++f) {
    if (track_.held[f]) {
      any = true;
      EXPECT_EQ(track_.motion[f], motion_name(k));
    }
  }
  EXPECT_EQ(any, calibration);
}

TEST_P(EveryMotion, WorksOnASmallerSubjectToo) {
  const track::SkeletonModel m = small_subject();
  const PoseTrack t = session(motion_name(GetParam()), m);
  const auto p = positions(t, m);
  const MotionOptions o;
  double a_max = 0;
  for (std::size_t k = 0; k < t.poses.size(); ++k) {
    ASSERT_EQ(t.poses[k].violations, 0) << k;
    ASSERT_EQ(track::solve_pose(p[k], m, track::default_joint_limits(), {}).violations, 0) << k;
    ASSERT_NEAR(std::min(p[k][idx(JointId::AnkleLeft)].y(), p[k][idx(JointId::AnkleRight)].y()),
                o.ankle_height_m - o.sensor_height_m, 1e-9);
    if (k > 0 && k + 1 < p.size()) {
      for (int j = 0; j < core::kJointCount; ++j) {
        a_max = std::max(a_max, (p[k + 1][j] - 2 * p[k][j] + p[k - 1][j]).norm() * 900);
      }
    }
  }
  EXPECT_LT(a_max, 60.0);
}

INSTANTIATE_TEST_SUITE_P(Motions, EveryMotion,
                         ::testing::Values(MotionKind::TPose, MotionKind::ElbowFlexion, MotionKind::KneeFlexion,
                                           MotionKind::Squat, MotionKind::HandCrossing, MotionKind::ArmRaises,
                                           MotionKind::TurnProfile, MotionKind::TurnThreeQuarter,
                                           MotionKind::WalkInPlace, MotionKind::Sitting),
                         [](const auto& info) { return motion_name(info.param); });

// ---------------------------------------------------------------------------------------
// What each motion is for.

TEST(NeutralStance, FacesTheSensorArmsTenDegreesOutPalmsForward) {
  const MotionOptions o;
  const PoseTrack t = session("squat");
  const core::JointPositions p = track::forward_kinematics(t.poses.front(), subject());
  const Vector3d base = p[idx(JointId::SpineBase)];
  EXPECT_NEAR(base.x(), 0, 1e-12);
  EXPECT_NEAR(base.z(), o.distance_m, 1e-12);
  EXPECT_NEAR(yaw_deg(t.poses.front()), 0, 1e-9);
  for (int side : {kL, kR}) {
    const JointId sh = side == kL ? JointId::ShoulderLeft : JointId::ShoulderRight;
    const JointId el = side == kL ? JointId::ElbowLeft : JointId::ElbowRight;
    const JointId wr = side == kL ? JointId::WristLeft : JointId::WristRight;
    const JointId hand = side == kL ? JointId::HandLeft : JointId::HandRight;
    const JointId thumb = side == kL ? JointId::ThumbLeft : JointId::ThumbRight;
    const double out = side == kL ? -1 : 1;
    EXPECT_NEAR(angle_deg(dir(p, sh, el), Vector3d(0, -1, 0)), 10, 1e-6);
    EXPECT_GT(dir(p, sh, el).x() * out, 0);      // abducted, not adducted
    EXPECT_NEAR(angle_deg(dir(p, sh, el), dir(p, el, wr)), 0, 1e-6);  // elbow straight
    EXPECT_GT((p[idx(thumb)] - p[idx(hand)]).x() * out, 0);  // thumb lateral: palm forward
  }
}

TEST(NeutralStance, SpineBaseAtRootHeightWhenTheOptionsFitTheSkeleton) {
  // The floor rule decides the height; options consistent with the skeleton's legs put the
  // spine base exactly at root_height_m.
  const track::SkeletonModel& m = subject();
  const double leg_drop = -(m.rest_offset(JointId::HipLeft).y() + m.rest_offset(JointId::KneeLeft).y() +
                            m.rest_offset(JointId::AnkleLeft).y());
  MotionOptions o;
  o.distance_m = 3.2;
  o.sensor_height_m = 0.8;
  o.ankle_height_m = 0.09;
  o.root_height_m = o.ankle_height_m + leg_drop;
  const PoseTrack t = session("t_pose", m, o);
  const Vector3d base = t.poses.front().p_root;
  EXPECT_NEAR(base.x(), 0, 1e-12);
  EXPECT_NEAR(base.y(), o.root_height_m - o.sensor_height_m, 1e-9);
  EXPECT_NEAR(base.z(), 3.2, 1e-12);
}

TEST(TPose, ArmsHorizontalHeldAtLeastTwoSeconds) {
  const PoseTrack t = session("t_pose");
  const auto p = positions(t, subject());
  const auto runs = held_runs(t);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_GE(static_cast<double>(runs[0].second) / t.fps, 2.0);
  for (std::size_t k = runs[0].first; k < runs[0].first + runs[0].second; ++k) {
    EXPECT_EQ(t.motion[k], "t_pose");
    for (auto [sh, el, wr, out] : {std::tuple{JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft, -1.0},
                                   std::tuple{JointId::ShoulderRight, JointId::ElbowRight, JointId::WristRight, 1.0}}) {
      EXPECT_LT(angle_deg(dir(p[k], sh, el), Vector3d(out, 0, 0)), 5.0) << k;
      EXPECT_LT(angle_deg(dir(p[k], el, wr), Vector3d(out, 0, 0)), 5.0) << k;
    }
  }
  // Nothing below the arms moves: the ankles stay put.
  for (const auto& q : p) {
    EXPECT_LT((q[idx(JointId::AnkleLeft)] - p[0][idx(JointId::AnkleLeft)]).norm(), 0.01);
    EXPECT_LT((q[idx(JointId::AnkleRight)] - p[0][idx(JointId::AnkleRight)]).norm(), 0.01);
  }
}

TEST(ElbowFlexion, ForearmsVerticalInTheFrontalPlaneFromTheTPose) {
  const PoseTrack t = session("elbow_flexion");
  const auto p = positions(t, subject());
  const auto runs = held_runs(t);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_GE(static_cast<double>(runs[0].second) / t.fps, 1.5);
  for (std::size_t k = runs[0].first; k < runs[0].first + runs[0].second; ++k) {
    for (auto [sh, el, wr, out] : {std::tuple{JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft, -1.0},
                                   std::tuple{JointId::ShoulderRight, JointId::ElbowRight, JointId::WristRight, 1.0}}) {
      EXPECT_LT(angle_deg(dir(p[k], sh, el), Vector3d(out, 0, 0)), 5.0) << k;   // upper arm as in the T-pose
      EXPECT_LT(angle_deg(dir(p[k], el, wr), Vector3d(0, 1, 0)), 10.0) << k;   // forearm up
      EXPECT_NEAR(angle_deg(dir(p[k], sh, el), dir(p[k], el, wr)), 90, 1.0) << k;
    }
  }
  // It starts from a T-pose: arms horizontal before the elbows bend.
  const auto f = frames_of(t, "elbow_flexion");
  bool t_pose_seen = false;
  for (std::size_t k : f) {
    if (k >= runs[0].first) break;
    if (angle_deg(dir(p[k], JointId::ShoulderRight, JointId::WristRight), Vector3d::UnitX()) < 1.0) t_pose_seen = true;
  }
  EXPECT_TRUE(t_pose_seen);
}

TEST(KneeFlexion, EachKneeInTurnShankVisibleStanceFootPlanted) {
  const PoseTrack t = session("knee_flexion");
  const auto p = positions(t, subject());
  const auto runs = held_runs(t);
  ASSERT_EQ(runs.size(), 2u);
  for (int r = 0; r < 2; ++r) {
    EXPECT_GE(static_cast<double>(runs[r].second) / t.fps, 1.0);
    const int lifted = r == 0 ? kR : kL;  // right knee first
    const JointId knee = lifted == kL ? JointId::KneeLeft : JointId::KneeRight;
    const JointId ankle = lifted == kL ? JointId::AnkleLeft : JointId::AnkleRight;
    for (std::size_t k = runs[r].first; k < runs[r].first + runs[r].second; ++k) {
      EXPECT_NEAR(knee_deg(p[k], lifted), 90, 10) << k;
      EXPECT_LT(knee_deg(p[k], 1 - lifted), 1) << k;
      // The shank nearly in the image plane: a frontal camera sees its length.
      EXPECT_LT(std::abs(dir(p[k], knee, ankle).z()), std::sin(20 * kDeg)) << k;
      EXPECT_GT(p[k][idx(ankle)].y() - p[0][idx(ankle)].y(), 0.2) << k;  // the foot is well off the floor
    }
  }
  // The stance ankle never moves: whichever ankle is lower stays where it stood.
  for (std::size_t k = 0; k < p.size(); ++k) {
    const int stance = p[k][idx(JointId::AnkleLeft)].y() <= p[k][idx(JointId::AnkleRight)].y() ? kL : kR;
    const JointId a = stance == kL ? JointId::AnkleLeft : JointId::AnkleRight;
    ASSERT_LT((p[k][idx(a)] - p[0][idx(a)]).norm(), 0.01) << k;
  }
}

TEST(Squat, HipsKneesAndTrunkAsInASquatHeelsDown) {
  const PoseTrack t = session("squat");
  const auto p = positions(t, subject());
  const auto f = frames_of(t, "squat");
  std::size_t deepest = f.front();
  for (std::size_t k : f) {
    if (p[k][idx(JointId::SpineBase)].y() < p[deepest][idx(JointId::SpineBase)].y()) deepest = k;
  }
  const core::JointPositions& q = p[deepest];
  for (int side : {kL, kR}) {
    EXPECT_NEAR(knee_deg(q, side), 100, 5);
    const JointId hip = side == kL ? JointId::HipLeft : JointId::HipRight;
    const JointId knee = side == kL ? JointId::KneeLeft : JointId::KneeRight;
    const double thigh = angle_deg(dir(q, hip, knee), Vector3d(0, -1, 0));  // near horizontal
    EXPECT_GE(thigh, 75);
    EXPECT_LE(thigh, 90);
    EXPECT_LT(dir(q, hip, knee).z(), -0.9);  // … and forward
    // Hip flexion relative to the pelvis (the trunk–thigh angle as a goniometer reads it).
    const double hip_flexion = t.poses[deepest].angles[idx(hip)].s1_deg;
    EXPECT_GE(hip_flexion, 80);
    EXPECT_LE(hip_flexion, 90);
  }
  // Leaning forward: the pelvis a little, the chest (SpineMid → SpineShoulder) much more.
  const Vector3d pelvis = dir(q, JointId::SpineBase, JointId::SpineMid);
  const Vector3d chest = dir(q, JointId::SpineMid, JointId::SpineShoulder);
  EXPECT_GT(angle_deg(pelvis, Vector3d::UnitY()), 5);
  EXPECT_GT(angle_deg(chest, Vector3d::UnitY()), 35);
  EXPECT_LT(pelvis.z(), 0);
  EXPECT_LT(chest.z(), 0);
  for (JointId w : {JointId::WristLeft, JointId::WristRight}) {
    EXPECT_LT(q[idx(w)].z(), q[idx(JointId::SpineShoulder)].z() - 0.4);  // arms forward
  }
  EXPECT_LT(q[idx(JointId::SpineBase)].y(), p[0][idx(JointId::SpineBase)].y() - 0.3);
  EXPECT_GT(q[idx(JointId::SpineBase)].z(), p[0][idx(JointId::SpineBase)].z() + 0.2);  // hips back
  // Heels down: ankles and feet do not move at all.
  for (const auto& r : p) {
    for (JointId j : {JointId::AnkleLeft, JointId::AnkleRight, JointId::FootLeft, JointId::FootRight}) {
      ASSERT_LT((r[idx(j)] - p[0][idx(j)]).norm(), 0.01) << core::joint_name(j);
    }
  }
}

TEST(Sitting, PelvisLoweredAndBackOntoAKneeHighChairFeetPlanted) {
  const PoseTrack t = session("sitting");
  const auto p = positions(t, subject());
  const auto f = frames_of(t, "sitting");
  std::size_t seated = f.front();
  for (std::size_t k : f) {
    if (p[k][idx(JointId::SpineBase)].y() < p[seated][idx(JointId::SpineBase)].y()) seated = k;
  }
  const core::JointPositions& q = p[seated];
  for (int side : {kL, kR}) {
    EXPECT_NEAR(knee_deg(q, side), 90, 5);
    const JointId hip = side == kL ? JointId::HipLeft : JointId::HipRight;
    const JointId knee = side == kL ? JointId::KneeLeft : JointId::KneeRight;
    EXPECT_NEAR(angle_deg(dir(q, hip, knee), Vector3d(0, 0, -1)), 0, 10);  // thigh horizontal, forward
    EXPECT_NEAR(q[idx(hip)].y(), q[idx(knee)].y(), 0.05);                  // seat at knee height
  }
  EXPECT_LT(q[idx(JointId::SpineBase)].y(), p[0][idx(JointId::SpineBase)].y() - 0.3);
  EXPECT_GT(q[idx(JointId::SpineBase)].z(), p[0][idx(JointId::SpineBase)].z() + 0.3);
  EXPECT_LT(angle_deg(dir(q, JointId::SpineBase, JointId::SpineShoulder), Vector3d::UnitY()), 5);  // sits upright
  for (const auto& r : p) {
    for (JointId j : {JointId::AnkleLeft, JointId::AnkleRight}) {
      ASSERT_LT((r[idx(j)] - p[0][idx(j)]).norm(), 0.01) << core::joint_name(j);
    }
  }
}

TEST(HandCrossing, WristsCrossTheMidlineAndTheForearmsOccludeEachOther) {
  const PoseTrack t = session("hand_crossing");
  const auto p = positions(t, subject());
  int crossed = 0, forearms_cross_in_image = 0, right_only = 0;
  for (std::size_t k : frames_of(t, "hand_crossing")) {
    const core::JointPositions& q = p[k];
    const bool r_crossed = q[idx(JointId::WristRight)].x() < -0.02, l_crossed = q[idx(JointId::WristLeft)].x() > 0.02;
    if (r_crossed && !l_crossed) ++right_only;  // the right hand goes first
    if (!(r_crossed && l_crossed)) continue;
    ++crossed;
    // In front of the trunk, as the sensor sees it.
    for (JointId w : {JointId::WristLeft, JointId::WristRight}) {
      EXPECT_LT(q[idx(w)].z(), q[idx(JointId::SpineMid)].z() - 0.1) << k;
    }
    if (segments_cross(project(q[idx(JointId::ElbowLeft)]), project(q[idx(JointId::WristLeft)]),
                       project(q[idx(JointId::ElbowRight)]), project(q[idx(JointId::WristRight)]))) {
      ++forearms_cross_in_image;
    }
  }
  EXPECT_GT(crossed, 30);  // two holds of 0.8 s and more
  EXPECT_GT(forearms_cross_in_image, 20);
  EXPECT_GT(right_only, 5);
  // Both crossings, at the chest and at the belly: the wrists cross at two heights.
  double high = -1e9, low = 1e9;
  for (std::size_t k : frames_of(t, "hand_crossing")) {
    if (p[k][idx(JointId::WristRight)].x() < -0.02 && p[k][idx(JointId::WristLeft)].x() > 0.02) {
      high = std::max(high, p[k][idx(JointId::WristRight)].y());
      low = std::min(low, p[k][idx(JointId::WristRight)].y());
    }
  }
  EXPECT_GT(high, 0.5 * (p[0][idx(JointId::SpineMid)].y() + p[0][idx(JointId::SpineShoulder)].y()));  // chest
  EXPECT_LT(low, p[0][idx(JointId::SpineMid)].y());          // belly
}

TEST(ArmRaises, FrontAndSideOneArmThenBoth) {
  const PoseTrack t = session("arm_raises");
  const auto p = positions(t, subject());
  bool right_front = false, left_side = false, both_front = false, both_side = false;
  for (std::size_t k : frames_of(t, "arm_raises")) {
    const core::JointPositions& q = p[k];
    const double head = q[idx(JointId::Head)].y();
    const bool r_up = q[idx(JointId::WristRight)].y() > head, l_up = q[idx(JointId::WristLeft)].y() > head;
    const bool r_front = r_up && q[idx(JointId::WristRight)].z() < q[idx(JointId::ShoulderRight)].z() - 0.2;
    const bool l_front = l_up && q[idx(JointId::WristLeft)].z() < q[idx(JointId::ShoulderLeft)].z() - 0.2;
    const bool r_side = r_up && q[idx(JointId::WristRight)].x() > q[idx(JointId::ShoulderRight)].x() + 0.3;
    const bool l_side = l_up && q[idx(JointId::WristLeft)].x() < q[idx(JointId::ShoulderLeft)].x() - 0.3;
    right_front |= r_front && !l_up;
    left_side |= l_side && !r_up;
    both_front |= r_front && l_front;
    both_side |= r_side && l_side;
  }
  EXPECT_TRUE(right_front);
  EXPECT_TRUE(left_side);
  EXPECT_TRUE(both_front);
  EXPECT_TRUE(both_side);
}

TEST(TurnProfile, YawsToNinetyDegreesAndBackFeetTurningWithTheBody) {
  const PoseTrack t = session("turn_profile");
  const auto p = positions(t, subject());
  double yaw_max = 0;
  for (std::size_t k = 0; k < t.poses.size(); ++k) {
    yaw_max = std::max(yaw_max, yaw_deg(t.poses[k]));
    // The feet turn with the pelvis: the ankle line stays parallel to the hip line.
    const Vector3d hips = p[k][idx(JointId::HipRight)] - p[k][idx(JointId::HipLeft)];
    const Vector3d ankles = p[k][idx(JointId::AnkleRight)] - p[k][idx(JointId::AnkleLeft)];
    EXPECT_LT(angle_deg(hips, ankles), 1.0) << k;
  }
  EXPECT_GE(yaw_max, 85);
  EXPECT_LE(yaw_max, 95);
  EXPECT_NEAR(yaw_deg(t.poses.back()), 0, 1e-9);
}

TEST(TurnThreeQuarter, YawsFortyFiveDegreesBothWays) {
  const PoseTrack t = session("turn_three_quarter");
  double lo = 0, hi = 0;
  for (const track::Pose& pose : t.poses) {
    lo = std::min(lo, yaw_deg(pose));
    hi = std::max(hi, yaw_deg(pose));
  }
  EXPECT_NEAR(hi, 45, 2);
  EXPECT_NEAR(lo, -45, 2);
}

TEST(WalkInPlace, AlternatingKneeLiftsArmSwingStanceFootPlanted) {
  const PoseTrack t = session("walk_in_place");
  const auto p = positions(t, subject());
  const auto f = frames_of(t, "walk_in_place");
  // Lifts per side: runs of frames with that ankle 10 cm up.
  int lifts[2] = {0, 0};
  bool up[2] = {false, false};
  int opposite_arm_forward = 0, lifted_frames = 0;
  for (std::size_t k : f) {
    for (int side : {kL, kR}) {
      const JointId a = side == kL ? JointId::AnkleLeft : JointId::AnkleRight;
      const bool now = p[k][idx(a)].y() - p[0][idx(a)].y() > 0.1;
      if (now && !up[side]) ++lifts[side];
      up[side] = now;
    }
    ASSERT_FALSE(up[kL] && up[kR]) << k;  // never both feet off the floor
    if (up[kR]) {
      ++lifted_frames;
      if (p[k][idx(JointId::WristLeft)].z() < p[k][idx(JointId::WristRight)].z() - 0.1) ++opposite_arm_forward;
    }
  }
  EXPECT_EQ(lifts[kL], 4);
  EXPECT_EQ(lifts[kR], 4);
  EXPECT_EQ(opposite_arm_forward, lifted_frames);
  // The lower ankle is always where it stood.
  for (std::size_t k = 0; k < p.size(); ++k) {
    const int stance = p[k][idx(JointId::AnkleLeft)].y() <= p[k][idx(JointId::AnkleRight)].y() ? kL : kR;
    const JointId a = stance == kL ? JointId::AnkleLeft : JointId::AnkleRight;
    ASSERT_LT((p[k][idx(a)] - p[0][idx(a)]).norm(), 0.01) << k;
  }
}

// ---------------------------------------------------------------------------------------
// Sessions.

TEST(Session, CalibrationIsTPoseElbowThenKneeFlexionJoinedByNeutralPauses) {
  const PoseTrack t = session("calibration,squat");
  std::vector<std::string> order;
  std::vector<std::size_t> length;
  for (std::size_t k = 0; k < t.motion.size(); ++k) {
    if (order.empty() || order.back() != t.motion[k]) {
      order.push_back(t.motion[k]);
      length.push_back(0);
    }
    ++length.back();
  }
  const std::vector<std::string> expect = {"neutral", "t_pose", "neutral", "elbow_flexion", "neutral",
                                           "knee_flexion", "neutral", "squat", "neutral"};
  EXPECT_EQ(order, expect);
  for (std::size_t i = 0; i < order.size(); i += 2) EXPECT_EQ(length[i], 15u) << i;  // 0.5 s at 30 fps
  // Four held runs: the T-pose, the flexed elbows, each knee.
  const auto runs = held_runs(t);
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(t.motion[runs[0].first], "t_pose");
  EXPECT_GE(runs[0].second, 60u);
  EXPECT_EQ(t.motion[runs[1].first], "elbow_flexion");
  EXPECT_EQ(t.motion[runs[2].first], "knee_flexion");
  EXPECT_EQ(t.motion[runs[3].first], "knee_flexion");
}

TEST(Session, ChainedMotionsStaySmoothAcrossTheirJoins) {
  const PoseTrack t = session("t_pose,squat,walk_in_place,turn_profile,hand_crossing");
  const auto p = positions(t, subject());
  double a_max = 0;
  for (std::size_t k = 1; k + 1 < p.size(); ++k) {
    for (int j = 0; j < core::kJointCount; ++j) {
      a_max = std::max(a_max, (p[k + 1][j] - 2 * p[k][j] + p[k - 1][j]).norm() * 900);
    }
  }
  EXPECT_LT(a_max, 60.0);
}

TEST(Session, SpeedAndFrameRateScaleTime) {
  auto count = [](const PoseTrack& t, const std::string& name) { return frames_of(t, name).size(); };
  MotionOptions o;
  const std::size_t base = count(session("squat", subject(), o), "squat");
  o.speed = 2;
  const PoseTrack fast = session("squat", subject(), o);
  EXPECT_NEAR(static_cast<double>(count(fast, "squat")), base / 2.0, 1.0);
  EXPECT_NEAR(static_cast<double>(count(fast, "neutral")), 2 * 15 / 2.0, 1.0);
  o.speed = 0.5;
  EXPECT_NEAR(static_cast<double>(count(session("squat", subject(), o), "squat")), base * 2.0, 1.0);
  o.speed = 1;
  o.fps = 60;
  const PoseTrack hi = session("squat", subject(), o);
  EXPECT_EQ(hi.fps, 60.0);
  EXPECT_NEAR(static_cast<double>(count(hi, "squat")), base * 2.0, 1.0);
  // The same motion: the deepest squat is as deep at either rate.
  auto deepest = [](const PoseTrack& t) {
    double y = 1e9;
    for (const track::Pose& pose : t.poses) y = std::min(y, pose.p_root.y());
    return y;
  };
  EXPECT_NEAR(deepest(hi), deepest(session("squat")), 1e-3);
}

TEST(Session, IsDeterministic) {
  const std::string list = "calibration,hand_crossing,walk_in_place";
  const PoseTrack a = session(list), b = session(list);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  EXPECT_EQ(a.motion, b.motion);
  EXPECT_EQ(a.held, b.held);
  for (std::size_t k = 0; k < a.poses.size(); ++k) {
    ASSERT_EQ(a.poses[k].p_root, b.poses[k].p_root) << k;
    for (int j = 0; j < core::kJointCount; ++j) {
      ASSERT_EQ(a.poses[k].q_local[j].coeffs(), b.poses[k].q_local[j].coeffs()) << k;
    }
  }
}

// ---------------------------------------------------------------------------------------
// BVH clips retargeted to the subject.

fs::path bvh_dir() { return test::shared_data() / "bvh"; }

TEST(BvhMotion, UnreadableFileGivesTheReadersError) {
  const fs::path missing = "/nonexistent/clip.bvh";
  auto t = make_session({MotionSpec{MotionKind::Bvh, missing}}, subject());
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().message, io::read_bvh(missing).error().message);

  const fs::path junk = test::scratch_dir("bvh") / "junk.bvh";
  std::ofstream(junk) << "HIERARCHY\nROOT Hips\n{\n";
  t = make_session(parse_motions("t_pose,bvh:" + junk.string()).value(), subject());
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().message, io::read_bvh(junk).error().message);
}

TEST(BvhMotion, WalkIsRetargetedOnTheSubjectsBonesInsideTheLimitsOnTheFloor) {
  const fs::path clip_file = bvh_dir() / "02_01.bvh";
  ANATOMIRROR_REQUIRE_DATA(clip_file);
  const MotionOptions o;
  const track::SkeletonModel& m = subject();
  const PoseTrack t = session("bvh:" + clip_file.string(), m, o);
  const auto p = positions(t, m);
  const auto f = frames_of(t, "bvh:02_01.bvh");
  auto clip = io::read_bvh(clip_file);
  ASSERT_TRUE(clip.ok()) << clip.error().message;
  ASSERT_GT(f.size(), clip->frames.size());  // the clip plus its blends
  EXPECT_EQ(f.size() + 30u, t.poses.size());

  const double floor = -o.sensor_height_m;
  const double ball_rest = p[0][idx(JointId::FootLeft)].y();
  double a_max = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    ASSERT_EQ(t.poses[k].violations, 0) << k;
    for (const core::Bone& b : core::bones()) {
      ASSERT_NEAR((p[k][idx(b.child)] - p[k][idx(b.parent)]).norm(), m.length_m[idx(b.child)], 1e-9);
    }
    // On the floor: the lower ankle at its height, or (toe-off) the lower ball at its own.
    const double ankle = std::min(p[k][idx(JointId::AnkleLeft)].y(), p[k][idx(JointId::AnkleRight)].y());
    const double ball = std::min(p[k][idx(JointId::FootLeft)].y(), p[k][idx(JointId::FootRight)].y());
    ASSERT_GE(ankle, floor + o.ankle_height_m - 1e-9) << k;
    ASSERT_GE(ball, ball_rest - 1e-9) << k;
    ASSERT_TRUE(std::abs(ankle - floor - o.ankle_height_m) < 1e-9 || std::abs(ball - ball_rest) < 1e-9) << k;
    if (k > 0 && k + 1 < p.size()) {
      a_max = std::max(a_max, (p[k + 1][idx(JointId::SpineBase)] - 2 * p[k][idx(JointId::SpineBase)] +
                               p[k - 1][idx(JointId::SpineBase)]).norm() * 900);
    }
  }
  EXPECT_LT(a_max, 30.0);  // the blends keep the velocity: the clip starts walking smoothly
  EXPECT_NEAR(yaw_deg(t.poses[f.front()]), 0, 1e-9);
  EXPECT_NEAR(yaw_deg(t.poses.back()), 0, 1e-9);

  // The same motion: the subject's knee angles follow the clip's (best lag, the blends).
  std::vector<double> clip_knee, subject_knee;
  for (const core::BodyFrame& fr : clip->frames) clip_knee.push_back(knee_deg(core::positions_of(fr.bodies[0]), kR));
  for (std::size_t k : f) subject_knee.push_back(knee_deg(p[k], kR));
  double best = -1;
  for (std::size_t lag = 0; lag + clip_knee.size() <= subject_knee.size(); ++lag) {
    const std::vector<double> window(subject_knee.begin() + lag, subject_knee.begin() + lag + clip_knee.size());
    best = std::max(best, pearson(window, clip_knee));
  }
  EXPECT_GT(best, 0.95);

  // The root path is the clip's scaled by the leg-length ratio, about the same centre.
  auto clip_model = track::estimate_skeleton_model(*clip, 1, 1);
  ASSERT_TRUE(clip_model.ok());
  const double k_leg = (m.length_m[idx(JointId::KneeLeft)] + m.length_m[idx(JointId::AnkleLeft)]) /
                       (clip_model->length_m[idx(JointId::KneeLeft)] + clip_model->length_m[idx(JointId::AnkleLeft)]);
  double clip_lo = 1e9, clip_hi = -1e9, sub_lo = 1e9, sub_hi = -1e9;
  for (const core::BodyFrame& fr : clip->frames) {
    clip_lo = std::min(clip_lo, fr.bodies[0][JointId::SpineBase].p_D.z());
    clip_hi = std::max(clip_hi, fr.bodies[0][JointId::SpineBase].p_D.z());
  }
  for (std::size_t k : f) {
    sub_lo = std::min(sub_lo, t.poses[k].p_root.z());
    sub_hi = std::max(sub_hi, t.poses[k].p_root.z());
  }
  EXPECT_GT(clip_hi - clip_lo, 0.5);  // it walks
  EXPECT_NEAR(sub_hi - sub_lo, k_leg * (clip_hi - clip_lo), 0.02);
  EXPECT_NEAR(0.5 * (sub_lo + sub_hi), o.distance_m, 0.02);
}

TEST(BvhMotion, ConstrainedRetargetKeepsClipsInsideTheLimits) {
  // The joint limits contain real people (issue 23: every shared clip's truth is inside them,
  // track/joint_limits.cpp), so the CMU kick is inside them as recorded; retargeted to another
  // body with constrain = true it stays inside, frame by frame.
  const fs::path clip_file = bvh_dir() / "10_01.bvh";
  ANATOMIRROR_REQUIRE_DATA(clip_file);
  auto clip = io::read_bvh(clip_file);
  ASSERT_TRUE(clip.ok()) << clip.error().message;
  auto clip_model = track::estimate_skeleton_model(*clip, 1, 1);
  ASSERT_TRUE(clip_model.ok());
  int outside = 0;
  for (const core::BodyFrame& fr : clip->frames) {
    track::PoseSolveOptions so;
    so.constrain = false;
    if (track::solve_pose(core::positions_of(fr.bodies[0]), *clip_model, track::default_joint_limits(), so).violations > 0) {
      ++outside;
    }
  }
  EXPECT_EQ(outside, 0);
  const PoseTrack t = session("bvh:" + clip_file.string());
  const auto p = positions(t, subject());
  for (std::size_t k = 0; k < t.poses.size(); ++k) {
    ASSERT_EQ(t.poses[k].violations, 0) << k;
    ASSERT_EQ(track::solve_pose(p[k], subject(), track::default_joint_limits(), {}).violations, 0) << k;
  }
}

TEST(BvhMotion, SpeedPlaysTheClipFaster) {
  const fs::path clip_file = bvh_dir() / "02_01.bvh";
  ANATOMIRROR_REQUIRE_DATA(clip_file);
  MotionOptions o;
  const std::size_t base = frames_of(session("bvh:" + clip_file.string(), subject(), o), "bvh:02_01.bvh").size();
  o.speed = 2;
  const std::size_t fast = frames_of(session("bvh:" + clip_file.string(), subject(), o), "bvh:02_01.bvh").size();
  EXPECT_NEAR(static_cast<double>(fast), base / 2.0, 2.0);
}

}  // namespace
}  // namespace anatomirror::synth
