#include "anatomirror/track/joint_limits.hpp"

#include <gtest/gtest.h>

#include <random>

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
  // anchors §4: shoulder flexion 180 / extension 60, elbow 0–150, knee 140.
  EXPECT_EQ(L[JointId::ShoulderRight].s1.hi, 180);
  EXPECT_EQ(L[JointId::ShoulderRight].s1.lo, -60);
  EXPECT_EQ(L[JointId::ElbowLeft].s1.hi, 150);
  EXPECT_EQ(L[JointId::KneeRight].s1.lo, -140);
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
  EXPECT_DOUBLE_EQ(c.s1_deg, 0.0);
  EXPECT_DOUBLE_EQ(c.s2_deg, 0.0);
  EXPECT_DOUBLE_EQ(c.twist_deg, 0.0);
  EXPECT_EQ(default_joint_limits()[JointId::HandRight].dof, JointDof::Free);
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
  EXPECT_FALSE(violates(hip, {120, 0, 0}));
  EXPECT_TRUE(violates(hip, {121, 0, 0}));
  EXPECT_FALSE(violates(hip, {0, 45, 0}));
  EXPECT_TRUE(violates(hip, {0, 46, 0}));
  EXPECT_FALSE(violates(hip, {-30, 0, 0}));
  EXPECT_TRUE(violates(hip, {-31, 0, 0}));
  // Diagonal: (60/120)² + (30/45)² = 0.694 inside; (100/120)² + (40/45)² > 1 outside.
  EXPECT_FALSE(violates(hip, {60, 30, 0}));
  EXPECT_TRUE(violates(hip, {100, 40, 0}));
}

}  // namespace anatomirror::track
