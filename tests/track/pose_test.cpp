#include "anatomirror/track/pose.hpp"

#include <gtest/gtest.h>

#include <random>

#include "anatomirror/core/rotation.hpp"

namespace anatomirror::track {
namespace {

using core::JointId;

// A typical adult (lengths in m by child joint).
SkeletonModel test_model() {
  std::array<double, core::kJointCount> L{};
  auto set = [&L](JointId j, double v) {
    L[core::index(j)] = v;
    L[core::index(core::mirror(j))] = v;
  };
  set(JointId::SpineMid, 0.25);
  set(JointId::SpineShoulder, 0.22);
  set(JointId::Neck, 0.07);
  set(JointId::Head, 0.15);
  set(JointId::ShoulderLeft, 0.17);
  set(JointId::ElbowLeft, 0.28);
  set(JointId::WristLeft, 0.25);
  set(JointId::HandLeft, 0.07);
  set(JointId::HandTipLeft, 0.08);
  set(JointId::ThumbLeft, 0.05);
  set(JointId::HipLeft, 0.08);
  set(JointId::KneeLeft, 0.42);
  set(JointId::AnkleLeft, 0.40);
  set(JointId::FootLeft, 0.12);
  return model_from_lengths(L);
}

Eigen::Quaterniond rot(const JointAngles& a, const Eigen::Vector3d& u) {
  const Eigen::Vector3d a1 = Eigen::Vector3d::UnitX(), a2 = u.cross(a1);
  return core::from_rotation_vector((a.s1_deg * a1 + a.s2_deg * a2) * M_PI / 180) *
         core::axis_angle(u, a.twist_deg * M_PI / 180);
}

// The twist axis of the segment starting at j (its single child's rest direction, or the
// multi-child axes of pose.cpp).
Eigen::Vector3d twist_axis(JointId j, const SkeletonModel& m) {
  switch (j) {
    case JointId::SpineShoulder: return m.rest_dir[core::index(JointId::SpineShoulder)];
    case JointId::HandLeft: return m.rest_dir[core::index(JointId::HandTipLeft)];
    case JointId::HandRight: return m.rest_dir[core::index(JointId::HandTipRight)];
    case JointId::SpineMid: return m.rest_dir[core::index(JointId::SpineShoulder)];
    case JointId::Neck: return m.rest_dir[core::index(JointId::Head)];
    default: break;
  }
  for (JointId c : core::topological_order()) {
    if (core::parent(c) == j) return m.rest_dir[core::index(c)];
  }
  return Eigen::Vector3d::UnitY();
}

struct Generated {
  Pose pose;
  std::array<JointAngles, core::kJointCount> angles{};
};

// A random pose whose twists the solver can recover uniquely (see the header of pose.hpp):
// bent elbows and knees.
Generated random_pose(std::mt19937& rng, const SkeletonModel& m) {
  std::uniform_real_distribution<double> U(0, 1);
  auto in = [&](double lo, double hi) { return lo + (hi - lo) * U(rng); };
  const JointLimits& L = default_joint_limits();
  Generated g;
  g.pose.p_root = Eigen::Vector3d(in(-0.5, 0.5), in(-0.3, 0.3), in(2, 4));
  g.pose.q_local[0] = core::axis_angle(Eigen::Vector3d::UnitY(), in(-1, 1)) *
                      core::axis_angle(Eigen::Vector3d::UnitX(), in(-0.3, 0.3));
  for (JointId j : core::topological_order()) {
    const JointLimit& lim = L[j];
    if (lim.dof == JointDof::Free) continue;
    JointAngles a;
    switch (j) {
      case JointId::ElbowLeft: case JointId::ElbowRight:
        a = {in(25, 145), 0, 0};
        break;
      case JointId::KneeLeft: case JointId::KneeRight:
        a = {in(-135, -25), 0, 0};
        break;
      default: {
        // Inside the ellipse at ≤ 70 % of each radius.
        const double r = 0.7 * std::sqrt(U(rng)), t = in(0, 2 * M_PI);
        const double c = std::cos(t), s = std::sin(t);
        a.s1_deg = r * c * (c >= 0 ? lim.s1.hi : -lim.s1.lo);
        a.s2_deg = r * s * (s >= 0 ? lim.s2.hi : -lim.s2.lo);
        a.twist_deg = lim.dof == JointDof::Ball ? in(0.7 * lim.twist.lo, 0.7 * lim.twist.hi) : 0.0;
      }
    }
    Eigen::Quaterniond q = rot(a, twist_axis(j, m));
    if (j == JointId::SpineShoulder) {
      // The thorax rolls with the spine link (pose.cpp): project onto that family of rotations.
      const Eigen::Vector3d a_rest = m.rest_offset(JointId::ShoulderRight) - m.rest_offset(JointId::ShoulderLeft);
      const Eigen::Vector3d up = m.rest_dir[core::index(JointId::SpineShoulder)];
      Eigen::Matrix3d F, F0;
      core::frame_from_two(q * a_rest, up, &F);
      core::frame_from_two(a_rest, up, &F0);
      q = Eigen::Quaterniond(Eigen::Matrix3d(F * F0.transpose()));
      const core::SwingTwist st = core::swing_twist(q, up);
      const Eigen::Vector3d sv = core::rotation_vector(st.swing);
      a = {sv.x() * 180 / M_PI, sv.dot(up.cross(Eigen::Vector3d::UnitX())) * 180 / M_PI, st.twist_rad * 180 / M_PI};
    }
    g.angles[core::index(j)] = a;
    g.pose.q_local[core::index(j)] = q;
  }
  for (JointId j : core::topological_order()) {
    const auto p = core::parent(j);
    g.pose.q_world[core::index(j)] = p ? g.pose.q_world[core::index(*p)] * g.pose.q_local[core::index(j)]
                                       : g.pose.q_local[core::index(j)];
  }
  return g;
}

}  // namespace

TEST(Pose, RestPoseSolvesToIdentity) {
  const SkeletonModel m = test_model();
  ASSERT_TRUE(m.validate().ok());
  Pose rest;
  rest.p_root = Eigen::Vector3d(0, 0, 2.5);
  const core::JointPositions p = forward_kinematics(rest, m);
  const Pose solved = solve_pose(p, m, default_joint_limits());
  EXPECT_EQ(solved.violations, 0);
  for (int i = 0; i < core::kJointCount; ++i) {
    EXPECT_LT(core::angular_distance(solved.q_world[i], Eigen::Quaterniond::Identity()), 1e-9)
        << core::joint_name(core::joint_at(i));
  }
  // Arms hang down, the head is above the spine base, the right hand at larger x.
  EXPECT_LT(p[core::index(JointId::HandLeft)].y(), p[core::index(JointId::ShoulderLeft)].y());
  EXPECT_GT(p[core::index(JointId::Head)].y(), p[0].y());
  EXPECT_GT(p[core::index(JointId::HandRight)].x(), p[core::index(JointId::HandLeft)].x());
}

TEST(Pose, SolveInvertsForwardKinematicsOnValidPoses) {
  const SkeletonModel m = test_model();
  std::mt19937 rng(42);
  for (int trial = 0; trial < 300; ++trial) {
    const Generated g = random_pose(rng, m);
    const core::JointPositions p = forward_kinematics(g.pose, m);
    const Pose solved = solve_pose(p, m, default_joint_limits());
    EXPECT_EQ(solved.violations, 0) << "trial " << trial;
    if (solved.violations) {
      for (JointId j : core::topological_order()) {
        const int i = core::index(j);
        if (violates(default_joint_limits()[j], solved.angles[i]))
          ADD_FAILURE() << core::joint_name(j) << " solved " << solved.angles[i].s1_deg << " " << solved.angles[i].s2_deg << " "
                    << solved.angles[i].twist_deg << ", generated " << g.angles[i].s1_deg << " " << g.angles[i].s2_deg << " "
                    << g.angles[i].twist_deg;
      }
    }
    const core::JointPositions back = forward_kinematics(solved, m);
    for (int i = 0; i < core::kJointCount; ++i) {
      ASSERT_LT((back[i] - p[i]).norm(), 1e-9) << "trial " << trial << " " << core::joint_name(core::joint_at(i));
    }
    for (JointId j : core::topological_order()) {
      const int i = core::index(j);
      if (default_joint_limits()[j].dof == JointDof::Free) continue;
      EXPECT_NEAR(solved.angles[i].s1_deg, g.angles[i].s1_deg, 1e-6) << core::joint_name(j);
      EXPECT_NEAR(solved.angles[i].s2_deg, g.angles[i].s2_deg, 1e-6) << core::joint_name(j);
      EXPECT_NEAR(solved.angles[i].twist_deg, g.angles[i].twist_deg, 1e-6) << core::joint_name(j);
    }
  }
}

TEST(Pose, BoneLengthsAreExactWhateverTheInput) {
  const SkeletonModel m = test_model();
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 0.3);
  for (int trial = 0; trial < 100; ++trial) {
    core::JointPositions p;
    for (auto& x : p) x = Eigen::Vector3d(n(rng), n(rng), 3 + n(rng));
    const core::JointPositions out = forward_kinematics(solve_pose(p, m, default_joint_limits()), m);
    for (const core::Bone& b : core::bones()) {
      const double len = (out[core::index(b.child)] - out[core::index(b.parent)]).norm();
      EXPECT_NEAR(len, m.length_m[core::index(b.child)], 1e-12);
    }
  }
}

TEST(Pose, ConstrainedOutputHasNoViolationsOnGarbageInput) {
  // Random joint clouds violate every limit; the constrained pose, re-measured, violates none.
  const SkeletonModel m = test_model();
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0, 0.4);
  int violations_in = 0;
  for (int trial = 0; trial < 300; ++trial) {
    core::JointPositions p;
    for (auto& x : p) x = Eigen::Vector3d(n(rng), n(rng), 3 + n(rng));
    core::JointPositions out;
    const Pose pose = constrain_pose(p, m, default_joint_limits(), {}, &out);
    violations_in += pose.violations;
    PoseSolveOptions measure;
    measure.constrain = false;
    const Pose check = solve_pose(out, m, default_joint_limits(), measure);
    EXPECT_EQ(check.violations, 0) << "trial " << trial;
    for (JointId j : core::topological_order()) {
      const auto& a = check.angles[core::index(j)];
      if (violates(default_joint_limits()[j], a))
        ADD_FAILURE() << "trial " << trial << ": " << core::joint_name(j) << " measured " << a.s1_deg << " " << a.s2_deg
                      << " " << a.twist_deg << " deg after constraining";
    }
  }
  EXPECT_GT(violations_in, 300);
}

TEST(Pose, HyperextendedElbowIsProjectedToTheClosestValidDirection) {
  // Oracle: brute force over the hinge's valid range for the forearm direction closest to the
  // observed one, with the upper arm fixed.
  const SkeletonModel m = test_model();
  Pose rest;
  rest.p_root = Eigen::Vector3d(0, 0, 2.5);
  core::JointPositions p = forward_kinematics(rest, m);
  const int s = core::index(JointId::ShoulderRight), e = core::index(JointId::ElbowRight),
            w = core::index(JointId::WristRight);
  // Bend the right forearm backwards by 30° (hyperextension), in the sagittal plane.
  const Eigen::Vector3d fore = Eigen::Vector3d(0, -std::cos(M_PI / 6), std::sin(M_PI / 6));
  const Eigen::Vector3d delta = p[e] + 0.25 * fore - p[w];
  for (JointId j : {JointId::WristRight, JointId::HandRight, JointId::HandTipRight, JointId::ThumbRight}) {
    p[core::index(j)] += delta;
  }
  PoseSolveOptions measure;
  measure.constrain = false;
  EXPECT_GT(solve_pose(p, m, default_joint_limits(), measure).violations, 0);
  const core::JointPositions out = forward_kinematics(solve_pose(p, m, default_joint_limits()), m);
  const Eigen::Vector3d got = (out[w] - out[e]).normalized();
  double best = 1e9;
  Eigen::Vector3d best_dir;
  const Eigen::Vector3d upper = (out[e] - out[s]).normalized();
  const RangeDeg tw = default_joint_limits()[JointId::ShoulderRight].twist;
  for (double twist = tw.lo * M_PI / 180; twist <= tw.hi * M_PI / 180; twist += M_PI / 180) {
    for (double flex = 0; flex <= 150; flex += 0.5) {
      // Candidate forearm: the upper arm direction rotated by `flex` about an axis ⟂ it.
      const Eigen::Vector3d axis = core::axis_angle(upper, twist) * Eigen::Vector3d::UnitX();
      const Eigen::Vector3d d = core::axis_angle(axis, flex * M_PI / 180) * upper;
      const double ang = std::acos(std::clamp(d.dot(fore), -1.0, 1.0));
      if (ang < best) {
        best = ang;
        best_dir = d;
      }
    }
  }
  EXPECT_NEAR(std::acos(std::clamp(got.dot(fore), -1.0, 1.0)), best, 1.0 * M_PI / 180);
}

}  // namespace anatomirror::track

namespace anatomirror::track {

// On a nearly straight knee the hinge plane is noise: a few mm of ankle jitter turn it by
// tens of degrees. The thigh's twist then follows the foot (pose.cpp, choose_twist), so the
// foot keeps pointing forward and the knee stays inside its play, instead of the twist
// following the noisy plane and turning the foot outside the ankle's range.
TEST(Pose, StraightKneeTwistFollowsTheFoot) {
  const SkeletonModel m = test_model();
  Pose g;
  g.p_root = Eigen::Vector3d(0, 0, 2.5);
  const int hip = core::index(JointId::HipRight), knee = core::index(JointId::KneeRight);
  const int ankle = core::index(JointId::AnkleRight);
  g.q_local[hip] = rot({10, 0, 20}, twist_axis(JointId::HipRight, m));
  g.q_local[knee] = rot({-0.3, 0, 0}, twist_axis(JointId::KneeRight, m));
  g.q_local[ankle] = rot({-10, 0, 0}, twist_axis(JointId::AnkleRight, m));
  for (JointId j : core::topological_order()) {
    const auto p = core::parent(j);
    g.q_world[core::index(j)] = p ? g.q_world[core::index(*p)] * g.q_local[core::index(j)] : g.q_local[core::index(j)];
  }
  core::JointPositions p = forward_kinematics(g, m);
  // 10 mm of ankle noise across the (barely bent) hinge plane, the foot moved with it: the
  // plane turns by about 78 deg, which would turn the foot beyond the ankle's toe-out range.
  const Eigen::Vector3d side = g.q_world[hip] * Eigen::Vector3d::UnitX() * 0.010;
  p[ankle] += side;
  p[core::index(JointId::FootRight)] += side;
  PoseSolveOptions po;
  po.constrain = false;
  const Pose s = solve_pose(p, m, default_joint_limits(), po);
  EXPECT_EQ(s.violations, 0);
  EXPECT_NEAR(s.angles[hip].twist_deg, 20.0, 5.0);
  EXPECT_LT(std::abs(s.angles[core::index(JointId::AnkleRight)].s2_deg), 10.0);
}

}  // namespace anatomirror::track
