#include "anatomirror/track/pose.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "anatomirror/core/rotation.hpp"

namespace anatomirror::track {
namespace {

using core::JointId;
using Eigen::Quaterniond;
using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180.0;
// Cost of one degree off a hinge's plane inside its play, in degrees of violation.
constexpr double kHingePlayCost = 1e-3;

enum class Rule { None, Multi, Single };

// How the segment that starts at a joint gets its rotation from the observation.
struct SegmentRule {
  Rule rule = Rule::None;
  // Multi: primary a = p[a1] - p[a0]; secondary b = p[b1] - p[b0]; twist about the rest
  // direction of the bone to `axis`.
  JointId a0{}, a1{}, b0{}, b1{}, axis{};
  bool b_is_parent_bone = false;  // b is the solved parent bone (its rest: the bone's rest direction)
  // Single: the child, and where the twist comes from.
  JointId child{};
  std::optional<JointId> hinge_grandchild;  // put this into the child's s1 plane
  std::optional<JointId> fallback_tip;      // else align this link with its rest direction
};

std::array<SegmentRule, core::kJointCount> make_rules() {
  std::array<SegmentRule, core::kJointCount> r{};
  auto multi = [&r](JointId j, JointId a0, JointId a1, JointId b0, JointId b1, JointId axis) {
    SegmentRule s;
    s.rule = Rule::Multi;
    s.a0 = a0, s.a1 = a1, s.b0 = b0, s.b1 = b1, s.axis = axis;
    r[core::index(j)] = s;
  };
  auto single = [&r](JointId j, JointId child, std::optional<JointId> hinge = std::nullopt,
                     std::optional<JointId> fallback = std::nullopt) {
    SegmentRule s;
    s.rule = Rule::Single;
    s.child = child;
    s.hinge_grandchild = hinge;
    s.fallback_tip = fallback;
    r[core::index(j)] = s;
  };
  multi(JointId::SpineBase, JointId::SpineBase, JointId::SpineMid, JointId::HipLeft, JointId::HipRight,
        JointId::SpineMid);
  single(JointId::SpineMid, JointId::SpineShoulder);
  // The thorax: the shoulder line, then the upper spine link for its roll. The 22 cm link is
  // steadier than the 7 cm neck link; the price is that the thorax cannot flex forward on the
  // spine link (its flexion is the link's own, at SpineMid).
  multi(JointId::SpineShoulder, JointId::ShoulderLeft, JointId::ShoulderRight, JointId::SpineMid,
        JointId::SpineShoulder, JointId::SpineShoulder);
  r[core::index(JointId::SpineShoulder)].b_is_parent_bone = true;
  single(JointId::Neck, JointId::Head);
  for (bool left : {true, false}) {
    const auto J = [left](JointId l) { return left ? l : core::mirror(l); };
    single(J(JointId::ShoulderLeft), J(JointId::ElbowLeft), J(JointId::WristLeft));
    // No forearm twist: pronation is the hand's twist (the 25 joints cannot place it along
    // the forearm), so a straight wrist cannot make the forearm spin.
    single(J(JointId::ElbowLeft), J(JointId::WristLeft));
    single(J(JointId::WristLeft), J(JointId::HandLeft));
    multi(J(JointId::HandLeft), J(JointId::HandLeft), J(JointId::HandTipLeft), J(JointId::HandLeft),
          J(JointId::ThumbLeft), J(JointId::HandTipLeft));
    single(J(JointId::HipLeft), J(JointId::KneeLeft), J(JointId::AnkleLeft), J(JointId::FootLeft));
    single(J(JointId::KneeLeft), J(JointId::AnkleLeft));
    single(J(JointId::AnkleLeft), J(JointId::FootLeft));
  }
  return r;
}

const std::array<SegmentRule, core::kJointCount>& rules() {
  static const auto r = make_rules();
  return r;
}

// The rest vectors of a multi-child segment's primary and secondary directions, and its
// twist axis, in its own frame.
struct MultiRest {
  Vector3d a, b, u;
};
MultiRest multi_rest(JointId j, const SegmentRule& s, const SkeletonModel& m) {
  MultiRest r;
  r.a = m.rest_offset(s.a1) - (s.a0 == j ? Vector3d::Zero() : m.rest_offset(s.a0));
  r.b = s.b_is_parent_bone ? m.rest_dir[core::index(j)]
                           : Vector3d(m.rest_offset(s.b1) - (s.b0 == j ? Vector3d::Zero() : m.rest_offset(s.b0)));
  r.u = m.rest_dir[core::index(s.axis)];
  return r;
}

double excess(double v, const RangeDeg& r) { return v < r.lo ? r.lo - v : (v > r.hi ? v - r.hi : 0.0); }

JointAngles angles_of(const Quaterniond& swing, double twist_rad, const Vector3d& u) {
  const Vector3d a1 = Vector3d::UnitX();
  const Vector3d a2 = u.cross(a1);
  const Vector3d s = core::rotation_vector(swing);
  return JointAngles{s.dot(a1) / kDeg, s.dot(a2) / kDeg, twist_rad / kDeg};
}

Quaterniond rotation_of(const JointAngles& a, const Vector3d& u) {
  const Vector3d a1 = Vector3d::UnitX();
  const Vector3d a2 = u.cross(a1);
  return core::from_rotation_vector((a.s1_deg * a1 + a.s2_deg * a2) * kDeg) *
         core::axis_angle(u, a.twist_deg * kDeg);
}

// Signed angle of the part of v ⟂ u in the (x, u × x) basis; nullopt when that part is
// shorter than min_sin · |v|.
std::optional<double> perp_angle(const Vector3d& v, const Vector3d& u, double min_sin) {
  const Vector3d perp = v - v.dot(u) * u;
  const double n = v.norm();
  if (!(n > 1e-9) || perp.norm() < min_sin * n) return std::nullopt;
  const Vector3d a1 = Vector3d::UnitX(), a2 = u.cross(a1);
  return std::atan2(perp.dot(a2), perp.dot(a1));
}

// How far the angles are from their joint's valid set, deg (0 inside).
double violation_deg(const JointLimit& limit, const JointAngles& a) {
  const JointAngles c = clamp_to_limit(limit, a);
  return std::hypot(c.s1_deg - a.s1_deg, c.s2_deg - a.s2_deg);
}

// Twist of a single-child segment about its bone axis u (paper §3.2, Fig. 11b: the rotation
// axis follows the anatomy). Candidates: the two twists that put the grandchild into the
// child's hinge plane (elbow, knee), those clamped into this joint's
// twist range, and a reference twist (0, or for the thigh the one that points the foot
// forward, or the hint). The cost is the twist's own excess plus the child's swing violation,
// plus, when a hint is given, `preference` deg per deg away from it, so that a tracker keeps a
// nearly straight limb's twist, whose plane is noise. Without a hint (measuring) the least
// violation wins and the reference only breaks ties.
double choose_twist(const core::JointPositions& p, const Vector3d& child_pos, const SegmentRule& s, JointId j,
                    const Quaterniond& R_sw, const SkeletonModel& m, const JointLimits& limits, double preference,
                    std::optional<double> hint) {
  const Vector3d u = m.rest_dir[core::index(s.child)];
  const JointLimit& own = limits[j];
  double tau_ref = 0.0;
  if (s.fallback_tip) {
    const JointId h = *s.fallback_tip;
    const Vector3d e0 = R_sw.conjugate() * (p[core::index(h)] - p[core::index(*core::parent(h))]);
    auto phi0 = perp_angle(e0, u, 0.05);
    auto phit = perp_angle(m.rest_dir[core::index(h)], u, 0.05);
    if (phi0 && phit) tau_ref = std::clamp(core::wrap_pi(*phi0 - *phit), own.twist.lo * kDeg, own.twist.hi * kDeg);
  }
  // A tracker passes the previous frame's twist: staying near it beats the reference.
  if (hint) tau_ref = *hint;
  else preference = 1e-6;
  if (!s.hinge_grandchild) return tau_ref;
  const JointId g = *s.hinge_grandchild;
  const Vector3d e0 = R_sw.conjugate() * (p[core::index(g)] - child_pos);
  auto phi0 = perp_angle(e0, u, 1e-6);
  if (!phi0) return tau_ref;

  const Vector3d r_g = m.rest_dir[core::index(g)];
  const Vector3d a2 = r_g.cross(Vector3d::UnitX());
  const JointLimit& child = limits[s.child];
  double candidates[6];
  int n = 0;
  for (double c : {*phi0 - M_PI / 2, *phi0 + M_PI / 2}) {
    const double tau = core::wrap_pi(c);
    candidates[n++] = tau;
    candidates[n++] = std::clamp(tau, own.twist.lo * kDeg, own.twist.hi * kDeg);
  }
  candidates[n++] = tau_ref;
  double best = tau_ref, best_cost = 1e300;
  for (int i = 0; i < n; ++i) {
    const double tau = candidates[i];
    const Vector3d ec = core::axis_angle(u, -tau) * e0;
    const Vector3d sv = core::rotation_vector(core::minimal_rotation(r_g, ec));
    const JointAngles ca{sv.x() / kDeg, sv.dot(a2) / kDeg, 0.0};
    double cost = excess(tau / kDeg, own.twist) + violation_deg(child, ca) +
                  preference * std::abs(core::wrap_pi(tau - tau_ref)) / kDeg;
    // A hinge's play off its plane (the knee's, joint_limits.cpp) is for noise on a straight
    // limb: where the exact hinge plane costs nothing else, it still wins, as far as the
    // bend makes the plane evidence (sin s1: a straight limb has no plane; the reference,
    // the foot pointing forward, decides there).
    if (child.dof == JointDof::Hinge) cost += kHingePlayCost * std::abs(ca.s2_deg) * std::abs(std::sin(ca.s1_deg * kDeg));
    // The thigh's twist also turns the foot: on a nearly straight knee the hinge plane is
    // noise, and judging the twist by the knee alone can point the foot sideways (an ankle
    // "violation" of 50-150 deg on the CMU walks), so the foot link's swing at the ankle counts too.
    if (s.fallback_tip && core::parent(*s.fallback_tip) == g) {
      const JointId tip = *s.fallback_tip;
      const Quaterniond R_child = core::axis_angle(u, tau) * core::from_rotation_vector(sv);  // in R_sw's frame
      const Vector3d u_g = m.rest_dir[core::index(tip)];
      const Vector3d d_g = (R_sw * R_child).conjugate() * (p[core::index(tip)] - p[core::index(g)]);
      if (d_g.norm() > 1e-9) {
        cost += violation_deg(limits[g], angles_of(core::minimal_rotation(u_g, d_g), 0.0, u_g));
      }
    }
    if (cost < best_cost - 1e-12) {
      best = tau;
      best_cost = cost;
    }
  }
  return best;
}

}  // namespace

Pose solve_pose(const core::JointPositions& p, const SkeletonModel& m, const JointLimits& limits,
                const PoseSolveOptions& options) {
  Pose pose;
  pose.p_root = p[core::index(JointId::SpineBase)];
  const auto& rule_of = rules();
  // Where the skeleton puts each joint so far. Directions are taken from there to the observed
  // child, not between observed joints, so that a misplaced parent (a fixed length, a limit)
  // is not passed down the chain: each joint lands on the ray towards its own observation.
  // On positions that fit the skeleton both are the same (paper §3.1's link directions).
  core::JointPositions pos;
  pos[core::index(JointId::SpineBase)] = pose.p_root;

  for (JointId j : core::topological_order()) {
    const int ji = core::index(j);
    const SegmentRule& s = rule_of[ji];
    const auto par = core::parent(j);
    const Quaterniond R_p = par ? pose.q_world[core::index(*par)] : Quaterniond::Identity();
    if (par) pos[ji] = pos[core::index(*par)] + R_p * m.rest_offset(j);
    if (s.rule == Rule::None) {  // a leaf: no segment of its own
      pose.q_local[ji] = Quaterniond::Identity();
      pose.q_world[ji] = R_p;
      continue;
    }

    Quaterniond swing = Quaterniond::Identity();
    double twist = 0.0;
    Vector3d u;
    if (s.rule == Rule::Single) {
      u = m.rest_dir[core::index(s.child)];
      const Vector3d d_P = R_p.conjugate() * (p[core::index(s.child)] - pos[ji]);
      swing = core::minimal_rotation(u, d_P);
      std::optional<double> hint;
      if (options.twist_hint) hint = (*options.twist_hint)[ji] * kDeg;
      const Vector3d child_pos = pos[ji] + R_p * swing * m.rest_offset(s.child);
      twist = choose_twist(p, child_pos, s, j, R_p * swing, m, limits, options.twist_preference, hint);
    } else {
      const MultiRest rest = multi_rest(j, s, m);
      u = rest.u;
      auto at = [&](JointId k) { return k == j ? pos[ji] : p[core::index(k)]; };
      const Vector3d a = p[core::index(s.a1)] - at(s.a0);
      // The parent bone as solved, so that re-solving a rebuilt pose gives the same frame.
      const Vector3d b = s.b_is_parent_bone ? Vector3d(R_p * m.rest_dir[ji]) : Vector3d(p[core::index(s.b1)] - at(s.b0));
      Eigen::Matrix3d F_obs, F_rest;
      Quaterniond q = Quaterniond::Identity();
      if (core::frame_from_two(a, b, &F_obs) && core::frame_from_two(rest.a, rest.b, &F_rest)) {
        const Eigen::Matrix3d R_j = F_obs * F_rest.transpose();
        q = R_p.conjugate() * Quaterniond(R_j);
      }
      q.normalize();
      const core::SwingTwist st = core::swing_twist(q, u);
      swing = st.swing;
      twist = st.twist_rad;
    }

    JointAngles angles = angles_of(swing, twist, u);
    const JointLimit& limit = limits[j];
    const bool bad = violates(limit, angles, options.tolerance_deg);
    if (bad) ++pose.violations;
    pose.angles[ji] = angles;
    Quaterniond q_local = swing * core::axis_angle(u, twist);
    if (options.constrain && bad) {
      const JointAngles clamped = clamp_to_limit(limit, angles);
      q_local = rotation_of(clamped, u);
    }
    q_local.normalize();
    pose.q_local[ji] = q_local;
    pose.q_world[ji] = (R_p * q_local).normalized();
  }
  return pose;
}

Pose constrain_pose(const core::JointPositions& p_D, const SkeletonModel& model, const JointLimits& limits,
                    const PoseSolveOptions& options, core::JointPositions* out_D) {
  PoseSolveOptions o = options;
  o.constrain = true;
  Pose pose = solve_pose(p_D, model, limits, o);
  const int violations_in = pose.violations;
  core::JointPositions p = forward_kinematics(pose, model);
  // Later rounds are stateless (no hint, least violation): the output is then a fixed point
  // of the rule that measuring uses, so re-measuring it finds no violation where this found
  // none. If the first round's positions already pass, its pose is kept: same positions, and
  // its twists (held near the hint) do not flip on nearly straight limbs.
  o.twist_hint = nullptr;
  const Pose first = pose;
  for (int pass = 1; pass < options.max_passes && (pose.violations > 0 || pass == 1); ++pass) {
    pose = solve_pose(p, model, limits, o);
    if (pass == 1 && pose.violations == 0) {
      pose = first;
      break;
    }
    p = forward_kinematics(pose, model);
  }
  pose.violations = violations_in;
  if (out_D) *out_D = p;
  return pose;
}

core::JointPositions forward_kinematics(const Pose& pose, const SkeletonModel& m) {
  core::JointPositions out;
  out[core::index(JointId::SpineBase)] = pose.p_root;
  for (JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    if (!par) continue;
    const int pi = core::index(*par);
    out[core::index(j)] = out[pi] + pose.q_world[pi] * m.rest_offset(j);
  }
  return out;
}

}  // namespace anatomirror::track
