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
  // Each range starts from the mean active range of anchors.md §4 and is widened only where
  // real motion goes past it: the noise-free truth of the eight CMU clips in
  // ../shared/data/bvh (Vicon mocap of real people, measured on the 25-joint skeleton the
  // tracker uses, [C]). Where a clip needed more, the range is its extreme plus 5 deg, rounded
  // up to 5 deg; the clip and frame (30 Hz, as `track` reads it) are named. The anchors' means
  // are not limits (anchors.md §4: real people, athletes and dancers go past them), and a
  // limit that cuts a real pose pulls every joint below it away from the truth.
  // Swing regions are ellipses per quadrant, so a diagonal swing (flexion with abduction)
  // needs axis radii above its components; those cases are named too.
  //
  // Trunk. Thoracolumbar flexion 80, lateral 35, rotation 45 [R] bound each of the two Kinect
  // spine links (the Kinect spine has no vertebrae, so this is looser than the anatomy).
  set(make(JointId::SpineMid, JointDof::Swing2, {-80, 35}, {-35, 35}, {0, 0},
           "s1 extension+/flexion-, s2 lateral flexion (to the right +)",
           "anchors.md §4 thoracolumbar [R]; extension 35: 49_04 (leap) reaches 25.3 at frame 263 [C]"));
  set(make(JointId::SpineShoulder, JointDof::Ball, {-80, 25}, {-35, 35}, {-55, 55},
           "s1 extension+/flexion-, s2 lateral flexion, twist axial rotation (thorax on the lower spine link)",
           "anchors.md §4 thoracolumbar [R]; rotation 55: 10_01 (kick) reaches 49.4 at frame 161 [C]"));
  // Cervical: flexion 45, lateral 45 [R]; axial rotation (60) is not observable from the
  // Neck→Head link, so the twist is locked.
  set(make(JointId::Neck, JointDof::Swing2, {-60, 75}, {-45, 45}, {0, 0},
           "s1 extension+/flexion-, s2 lateral flexion",
           "anchors.md §4 cervical [R]; extension 75: 13_29 (bend over) reaches 65.5 at frame 996, flexion 60: "
           "49.6 at frame 533 [C]"));
  // Upper limb, AAOS (Norkin & White, App. A) [V]. Adduction across the body is not in the
  // table: 75 [E] keeps hand-crossing (paper §5.4) reachable. The twist is the swing–twist
  // twist, not the clinical humeral rotation: with the arm swung back (extension with
  // abduction) the same humerus needs a larger twist to put the forearm in its hinge plane.
  set(make(JointId::ShoulderRight, JointDof::Ball, {-85, 180}, {-75, 180}, {-100, 140},
           "s1 flexion+/extension-, s2 abduction+/adduction-, twist lateral+/medial- rotation",
           "anchors.md §4 shoulder [V]; adduction 75 [E]; extension 85: 49_04 reaches 76.5 at frame 260; "
           "twist -100..140: 10_01 reaches -90.4 (frame 166), 11_01 130.4 (frame 116, arm swung back) [C]"));
  // Elbow hinge 0–150, hyperextension up to 10 [V] (02_03 reaches 4.3 at frame 0 [C]).
  // Pronation cannot be placed along the forearm from 25 joints, so the forearm does not
  // twist; the hand carries pronation (below).
  set(make(JointId::ElbowRight, JointDof::Hinge, {-10, 150}, {0, 0}, {0, 0}, "s1 flexion+",
           "anchors.md §4 elbow [V] (hyperextension 10)"));
  // Wrist: flexion 80 / extension 70 [V]. Radial/ulnar deviation is 20/30 [V] only in the
  // unpronated frame; with pronation in the hand segment, a pronated hand's flexion shows up
  // as s2 here, so s2 is bounded by the largest wrist motion, widened for the diagonal.
  set(make(JointId::WristRight, JointDof::Swing2, {-80, 85}, {-100, 105}, {0, 0},
           "s1 flexion+/extension-, s2 deviation or flexion of a pronated hand",
           "anchors.md §4 wrist [V]; extension 80: 13_29 reaches 71.9 at frame 68; s2 -100..105: diagonal "
           "swings of 13_29 (frame 364: -52, 71) and 131_03 (frame 64: 67, -51) [C]"));
  // Hand centre → hand tip and thumb: not limited. They are the Kinect's noisiest joints
  // (anchors §2: 10–25 mm) only 5–10 cm from the hand centre, so a limit there would act on
  // noise, not anatomy (measured in docs/BENCHMARKS.md: limiting them doubled their error).
  // Lower limb [R]. The deep, asymmetric squats of 13_29 swing a thigh 118 deg toward
  // flexion with abduction (frame 1089: s1 59, s2 103 with the pelvis tilted back), which the
  // ellipse contains only with an abduction radius above 103.
  set(make(JointId::HipRight, JointDof::Ball, {-35, 125}, {-50, 130}, {-55, 85},
           "s1 flexion+/extension-, s2 abduction+/adduction-, twist external+/internal- rotation",
           "anchors.md §4 hip [R]; flexion 125 / abduction 130: 13_29 squats (frames 1077-1098, s1 up to 117, "
           "s2 up to 103); extension 35: 02_01 reaches 27.5; adduction 50: 13_29 31.5; twist -55..85: 13_29 "
           "frame 1089 79.4, frame 572 -50.2 [C]"));
  // Knee: flexion 140 [R]; the squats of 13_29 reach 150.2 (frame 1090) [C]. A straight knee
  // has no hinge plane, so 2 deg of play off the hinge (131_01's straight knees: 0.08) keep
  // its noise from counting as a violation.
  set(make(JointId::KneeRight, JointDof::Hinge, {-160, 5}, {-2, 2}, {0, 0},
           "s1 flexion- (the shank swings back), s2 varus/valgus play",
           "anchors.md §4 knee [R]; flexion 160: 13_29 reaches 150.2 at frame 1090; hyperextension 5, play 2: "
           "131_01 [C]"));
  // Ankle: dorsiflexion 20 / plantarflexion 50 [R], measured from the stream's median foot
  // angle, not from anatomical neutral. The 25-joint skeleton has one foot vector, so
  // inversion/eversion (35/15) is not observable; its second axis is the foot's toe-out
  // deflection, which on the walks and hops includes the forefoot and the toe marker.
  set(make(JointId::AnkleRight, JointDof::Swing2, {-75, 65}, {-65, 60}, {0, 0},
           "s1 dorsiflexion+/plantarflexion-, s2 toe-out+",
           "anchors.md §4 ankle [R]; 131_03 (hop, frame 237) plantarflexes 55.6, 13_29 (squat, frame 566) "
           "dorsiflexes 57.0 from the median; s2: 131_01 toe-out -57.2 (frame 94), 131_03 diagonal (-47, 48) [C]"));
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
      return !limit.s1.contains(a.s1_deg, tol_deg) || !limit.s2.contains(a.s2_deg, tol_deg) ||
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
      out.s2_deg = std::clamp(a.s2_deg, limit.s2.lo, limit.s2.hi);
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
