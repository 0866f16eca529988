#include "anatomirror/track/joint_limits.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/track/pose.hpp"
#include "anatomirror/track/skeleton_model.hpp"
#include "support/data.hpp"

namespace anatomirror::track {

using core::JointId;

TEST(JointLimits, DefaultsAreValidAndMirrored) {
  const JointLimits& L = default_joint_limits();
  EXPECT_EQ(L[JointId::ElbowRight].dof, JointDof::Hinge);
  EXPECT_EQ(L[JointId::KneeLeft].dof, JointDof::Hinge);
  EXPECT_EQ(L[JointId::WristLeft].dof, JointDof::Swing2);
  EXPECT_EQ(L[JointId::HipLeft].dof, JointDof::Ball);
  EXPECT_EQ(L[JointId::SpineBase].dof, JointDof::Free);
  EXPECT_EQ(L[JointId::Head].dof, JointDof::Free);  // a leaf: no segment
  // anchors §4 (shoulder flexion 180, elbow 150 with hyperextension 10), widened where the
  // CMU clips go further (shoulder extension 85, knee flexion 160; joint_limits.cpp).
  EXPECT_EQ(L[JointId::ShoulderRight].s1.hi, 180);
  EXPECT_EQ(L[JointId::ShoulderRight].s1.lo, -85);
  EXPECT_EQ(L[JointId::ElbowLeft].s1.hi, 150);
  EXPECT_EQ(L[JointId::ElbowLeft].s1.lo, -10);
  EXPECT_EQ(L[JointId::KneeRight].s1.lo, -160);
  // Left is the mirror image: s2 and twist negate, s1 stays.
  const JointLimit &r = L[JointId::HipRight], &l = L[JointId::HipLeft];
  EXPECT_EQ(l.s1.lo, r.s1.lo);
  EXPECT_EQ(l.s2.lo, -r.s2.hi);
  EXPECT_EQ(l.s2.hi, -r.s2.lo);
  EXPECT_EQ(l.twist.lo, -r.twist.hi);
  for (const auto& j : L.all()) {
    if (j.dof != JointDof::Free) EXPECT_FALSE(j.source.empty()) << core::joint_name(j.joint);
  }
}

TEST(JointLimits, RejectsARangeThatExcludesTheRestPose) {
  std::array<std::optional<JointLimit>, core::kJointCount> t{};
  JointLimit bad;
  bad.joint = JointId::ElbowRight;
  bad.dof = JointDof::Hinge;
  bad.s1 = {10, 150};
  t[core::index(JointId::ElbowRight)] = bad;
  auto r = JointLimits::from_right_side(t);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("JointLimits[ElbowRight].s1"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("Violated constraint"), std::string::npos);
}

TEST(JointLimits, HingeClampIsTheClosestValidAngle) {
  const JointLimit& elbow = default_joint_limits()[JointId::ElbowRight];
  EXPECT_FALSE(violates(elbow, {90, 0, 0}));
  EXPECT_TRUE(violates(elbow, {160, 0, 0}));
  EXPECT_TRUE(violates(elbow, {90, 5, 0}));  // off the hinge axis
  EXPECT_TRUE(violates(elbow, {90, 0, 20}));  // the forearm does not twist
  const JointAngles c = clamp_to_limit(elbow, {-20, 7, -170});
  EXPECT_DOUBLE_EQ(c.s1_deg, -10.0);
  EXPECT_DOUBLE_EQ(c.s2_deg, 0.0);
  EXPECT_DOUBLE_EQ(c.twist_deg, 0.0);
  EXPECT_EQ(default_joint_limits()[JointId::HandRight].dof, JointDof::Free);
  // The knee keeps 2 deg of play off its plane (a straight knee's plane is noise): inside it
  // is kept, beyond it clamped to the play.
  const JointLimit& knee = default_joint_limits()[JointId::KneeLeft];
  EXPECT_FALSE(violates(knee, {-90, 1.5, 0}));
  EXPECT_TRUE(violates(knee, {-90, 2.5, 0}));
  EXPECT_DOUBLE_EQ(clamp_to_limit(knee, {-90, 1.5, 0}).s2_deg, 1.5);
  EXPECT_DOUBLE_EQ(clamp_to_limit(knee, {-90, -9, 0}).s2_deg, -2.0);
}

TEST(JointLimits, EllipticClampLandsInsideAndKeepsValidAngles) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> a(-200, 200);
  for (const JointId j : {JointId::ShoulderLeft, JointId::HipRight, JointId::WristRight, JointId::AnkleLeft,
                          JointId::SpineShoulder, JointId::Neck}) {
    const JointLimit& lim = default_joint_limits()[j];
    for (int i = 0; i < 2000; ++i) {
      const JointAngles in{a(rng), a(rng), a(rng)};
      const JointAngles c = clamp_to_limit(lim, in);
      EXPECT_FALSE(violates(lim, c, 1e-9)) << core::joint_name(j);
      if (!violates(lim, in, 0.0)) {
        EXPECT_DOUBLE_EQ(c.s1_deg, in.s1_deg);
        EXPECT_DOUBLE_EQ(c.s2_deg, in.s2_deg);
        EXPECT_DOUBLE_EQ(c.twist_deg, in.twist_deg);
      }
      // Idempotent.
      const JointAngles cc = clamp_to_limit(lim, c);
      EXPECT_NEAR(cc.s1_deg, c.s1_deg, 1e-9);
      EXPECT_NEAR(cc.s2_deg, c.s2_deg, 1e-9);
    }
  }
}

TEST(JointLimits, EllipseBoundaryMatchesTheRangeEnds) {
  const JointLimit& hip = default_joint_limits()[JointId::HipRight];
  EXPECT_FALSE(violates(hip, {125, 0, 0}));
  EXPECT_TRUE(violates(hip, {126, 0, 0}));
  EXPECT_FALSE(violates(hip, {0, 130, 0}));
  EXPECT_TRUE(violates(hip, {0, 131, 0}));
  EXPECT_FALSE(violates(hip, {-35, 0, 0}));
  EXPECT_TRUE(violates(hip, {-36, 0, 0}));
  EXPECT_FALSE(violates(hip, {0, -50, 0}));
  EXPECT_TRUE(violates(hip, {0, -51, 0}));
  // Diagonal: (60/125)² + (100/130)² = 0.82 inside (13_29's squat, joint_limits.cpp);
  // (110/125)² + (70/130)² = 1.06 outside.
  EXPECT_FALSE(violates(hip, {60, 100, 0}));
  EXPECT_TRUE(violates(hip, {110, 70, 0}));
}

// Real people fit the limits: the noise-free truth of every CMU clip in ../shared/data/bvh
// (Vicon mocap), measured as `track CLIP --filter none` measures it (the skeleton estimated
// from the clip, unconstrained solve), has no joint outside its range (issue 23).
TEST(JointLimitsOnMocap, EveryClipsTruthIsInside) {
  const auto dir = test::shared_data() / "bvh";
  ANATOMIRROR_REQUIRE_DATA(dir);
  int clips = 0;
  PoseSolveOptions po;
  po.constrain = false;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".bvh") continue;
    ++clips;
    auto s = io::read_bvh(e.path());
    ASSERT_TRUE(s.ok()) << s.error().message;
    const std::uint64_t id = s->frames.front().bodies.front().id;
    auto m = estimate_skeleton_model(*s, id);
    ASSERT_TRUE(m.ok()) << m.error().message;
    int bad = 0;
    for (std::size_t f = 0; f < s->frames.size(); ++f) {
      const Pose pose = solve_pose(core::positions_of(s->frames[f].bodies.front()), *m, default_joint_limits(), po);
      for (const JointLimit& l : default_joint_limits().all()) {
        const JointAngles& a = pose.angles[core::index(l.joint)];
        if (violates(l, a, po.tolerance_deg) && ++bad <= 3) {
          ADD_FAILURE() << e.path().filename() << " frame " << f << " " << core::joint_name(l.joint) << ": s1 "
                        << a.s1_deg << ", s2 " << a.s2_deg << ", twist " << a.twist_deg;
        }
      }
      EXPECT_EQ(pose.violations, 0) << e.path().filename() << " frame " << f;
    }
  }
  EXPECT_GE(clips, 8);
}

}  // namespace anatomirror::track
