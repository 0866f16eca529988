#include "anatomirror/track/joint_limits.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace anatomirror::track {
namespace {

using core::JointId;

RangeDeg negated(const RangeDeg& r) { return RangeDeg{-r.hi, -r.lo}; }

// Excess of v over a one-sided radius, for the elliptic test. A zero radius locks the side.
double normalised(double v, const RangeDeg& r) {
  const double rho = v >= 0 ? r.hi : -r.lo;
  if (rho <= 0) return v == 0 ? 0.0 : std::numeric_limits<double>::infinity();
  return v / rho;
}

JointLimit make(JointId j, JointDof dof, RangeDeg s1, RangeDeg s2, RangeDeg twist, std::string motion,
                std::string source) {
  return JointLimit{j, dof, s1, s2, twist, std::move(motion), std::move(source)};
}

std::array<std::optional<JointLimit>, core::kJointCount> default_table() {
  std::array<std::optional<JointLimit>, core::kJointCount> t{};
  auto set = [&t](JointLimit l) { t[core::index(l.joint)] = std::move(l); };
  // Trunk. The thoracolumbar range (anchors §4: flexion 80, extension 25, lateral 35,
  // rotation 45 [R]) bounds each of the two Kinect spine links; the Kinect spine has no
  // vertebrae, so this is looser than the anatomy, never tighter.
  set(make(JointId::SpineMid, JointDof::Swing2, {-80, 25}, {-35, 35}, {0, 0},
           "s1 extension+/flexion-, s2 lateral flexion (to the right +)", "anchors.md §4 thoracolumbar [R]"));
  set(make(JointId::SpineShoulder, JointDof::Ball, {-80, 25}, {-35, 35}, {-45, 45},
           "s1 extension+/flexion-, s2 lateral flexion, twist axial rotation (thorax on the lower spine link)",
           "anchors.md §4 thoracolumbar [R]"));
  // Cervical: flexion/extension 45/45, lateral 45 [R]; axial rotation (60) is not observable
  // from the Neck→Head link, so the twist is locked.
  set(make(JointId::Neck, JointDof::Swing2, {-45, 45}, {-45, 45}, {0, 0},
           "s1 extension+/flexion-, s2 lateral flexion", "anchors.md §4 cervical [R]"));
  // Upper limb, AAOS (Norkin & White, App. A) [V]. Adduction across the body is not in the
  // table: 75 [E] keeps hand-crossing (paper §5.4) reachable.
  set(make(JointId::ShoulderRight, JointDof::Ball, {-60, 180}, {-75, 180}, {-70, 90},
           "s1 flexion+/extension-, s2 abduction+/adduction-, twist lateral+/medial- rotation",
           "anchors.md §4 shoulder [V]; adduction 75 [E]"));
  // Elbow hinge 0–150 [V]. Pronation cannot be placed along the forearm from 25 joints, so
  // the forearm does not twist; the hand carries pronation (below).
  set(make(JointId::ElbowRight, JointDof::Hinge, {0, 150}, {0, 0}, {0, 0}, "s1 flexion+",
           "anchors.md §4 elbow [V]"));
  // Wrist: flexion 80 / extension 70 [V]. Radial/ulnar deviation is 20/30 [V] only in the
  // unpronated frame; with pronation in the hand segment, a pronated hand's flexion shows up
  // as s2 here, so s2 is bounded by the largest wrist motion, 80 [E].
  set(make(JointId::WristRight, JointDof::Swing2, {-70, 80}, {-80, 80}, {0, 0},
           "s1 flexion+/extension-, s2 deviation or flexion of a pronated hand",
           "anchors.md §4 wrist [V]; s2 80 [E]"));
  // Hand centre → hand tip and thumb: not limited. They are the Kinect's noisiest joints
  // (anchors §2: 10–25 mm) only 5–10 cm from the hand centre, so a limit there would act on
  // noise, not anatomy (measured in docs/BENCHMARKS.md: limiting them doubled their error).
  // Lower limb [R].
  set(make(JointId::HipRight, JointDof::Ball, {-30, 120}, {-30, 45}, {-45, 45},
           "s1 flexion+/extension-, s2 abduction+/adduction-, twist external+/internal- rotation",
           "anchors.md §4 hip [R]"));
  set(make(JointId::KneeRight, JointDof::Hinge, {-140, 0}, {0, 0}, {0, 0},
           "s1 flexion- (the shank swings back)", "anchors.md §4 knee [R]"));
  // Ankle: dorsiflexion 20 / plantarflexion 50 [R]. The 25-joint skeleton has one foot vector,
  // so inversion/eversion (35/15) is not observable; its second axis is the foot's toe-out
  // deflection, bounded by ±30 [E].
  set(make(JointId::AnkleRight, JointDof::Swing2, {-50, 20}, {-30, 30}, {0, 0},
           "s1 dorsiflexion+/plantarflexion-, s2 toe-out+", "anchors.md §4 ankle [R]; s2 [E]"));
  set(make(JointId::SpineBase, JointDof::Free, {-180, 180}, {-180, 180}, {-180, 180}, "root", "-"));
  return t;
}

}  // namespace

JointLimit mirrored(const JointLimit& right, JointId left_joint) {
  JointLimit l = right;
  l.joint = left_joint;
  l.s2 = negated(right.s2);
  l.twist = negated(right.twist);
  l.source = right.source + " (mirrored)";
  return l;
}

Result<JointLimits> JointLimits::from_right_side(
    const std::array<std::optional<JointLimit>, core::kJointCount>& table) {
  JointLimits out;
  for (int i = 0; i < core::kJointCount; ++i) {
    out.limits_[i].joint = core::joint_at(i);  // Free by default (leaves, root)
  }
  for (int i = 0; i < core::kJointCount; ++i) {
    const JointId j = core::joint_at(i);
    if (!table[i]) continue;
    const JointLimit& l = *table[i];
    for (const auto& [name, r] : {std::pair{"s1", l.s1}, std::pair{"s2", l.s2}, std::pair{"twist", l.twist}}) {
      if (!(std::isfinite(r.lo) && std::isfinite(r.hi)) || r.lo > 0 || r.hi < 0 || r.lo < -180 || r.hi > 180) {
        return make_error("JointLimits[", std::string(core::joint_name(j)), "].", name, " = [", r.lo, ", ",
                          r.hi, "] deg. Violated constraint: -180 <= lo <= 0 <= hi <= 180");
      }
    }
    out.limits_[i] = l;
    out.limits_[i].joint = j;
    const JointId m = core::mirror(j);
    if (m != j && !table[core::index(m)]) out.limits_[core::index(m)] = mirrored(l, m);
  }
  return out;
}

const JointLimits& default_joint_limits() {
  static const JointLimits limits = JointLimits::from_right_side(default_table()).value();
  return limits;
}

bool violates(const JointLimit& limit, const JointAngles& a, double tol_deg) {
  switch (limit.dof) {
    case JointDof::Free:
      return false;
    case JointDof::Hinge:
      return !limit.s1.contains(a.s1_deg, tol_deg) || std::abs(a.s2_deg) > tol_deg ||
             !limit.twist.contains(a.twist_deg, tol_deg);
    case JointDof::Swing2:
    case JointDof::Ball: {
      // Tolerance applied as a relaxed radius on each side.
      RangeDeg s1{limit.s1.lo - tol_deg, limit.s1.hi + tol_deg};
      RangeDeg s2{limit.s2.lo - tol_deg, limit.s2.hi + tol_deg};
      const double u = normalised(a.s1_deg, s1), v = normalised(a.s2_deg, s2);
      return u * u + v * v > 1.0 || !limit.twist.contains(a.twist_deg, tol_deg);
    }
  }
  return false;
}

JointAngles clamp_to_limit(const JointLimit& limit, const JointAngles& a) {
  JointAngles out = a;
  out.twist_deg = std::clamp(a.twist_deg, limit.twist.lo, limit.twist.hi);
  switch (limit.dof) {
    case JointDof::Free:
      return a;
    case JointDof::Hinge:
      out.s2_deg = 0.0;
      out.s1_deg = std::clamp(a.s1_deg, limit.s1.lo, limit.s1.hi);
      return out;
    case JointDof::Swing2:
    case JointDof::Ball: {
      double s1 = a.s1_deg, s2 = a.s2_deg;
      // A locked side (zero radius) takes that component to 0 first.
      if ((s1 > 0 && limit.s1.hi <= 0) || (s1 < 0 && limit.s1.lo >= 0)) s1 = 0;
      if ((s2 > 0 && limit.s2.hi <= 0) || (s2 < 0 && limit.s2.lo >= 0)) s2 = 0;
      const double u = normalised(s1, limit.s1), v = normalised(s2, limit.s2);
      const double f = u * u + v * v;
      if (f > 1.0) {
        const double k = 1.0 / std::sqrt(f);
        s1 *= k;
        s2 *= k;
      }
      out.s1_deg = s1;
      out.s2_deg = s2;
      return out;
    }
  }
  return out;
}

}  // namespace anatomirror::track
