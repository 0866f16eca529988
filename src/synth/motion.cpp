/// \file
/// The motion library of synth/motion.hpp: scripted motions written as joint angles in the
/// tracker's own parametrisation (track/joint_limits.hpp: swing s1 about the lateral axis,
/// s2 about r × x, twist about the bone), so every pose is inside default_joint_limits() by
/// construction and the true joints are forward_kinematics(pose, skeleton) exactly.
///
/// Angle conventions used below (right side; the left mirrors s2 and twist):
///   shoulder  s1 + flexion (arm forward), s2 + abduction, twist + external rotation
///   elbow     s1 + flexion;                knee s1 − flexion (the shank swings back)
///   hip       s1 + flexion, s2 + abduction; ankle s1 + dorsiflexion
///   spine     s1 − flexion (forward lean), neck s1 + extension (head up)
///
/// Timing: each motion is a list of phases; keyframe phases follow the minimum-jerk profile
/// 10s³ − 15s⁴ + 6s⁵ of human point-to-point movements (Flash & Hogan 1985, J. Neurosci. 5),
/// which starts and ends at rest, so positions, velocities and accelerations are continuous
/// across phases and motions. Walking in place uses (4τ(1 − τ))³ bumps per step (C2 too).
///
/// Feet: a phase names the ankle(s) that stay planted (their horizontal position is that of
/// the neutral stance; the spine base moves to keep them there, as in scripted_motion's
/// squat), or none (turning: the whole body pivots about the vertical through the spine
/// base). Then the floor rule: SpineBase height such that the lower ankle sits
/// `ankle_height_m` above the floor, and no ball of a foot (Foot joint) below its neutral
/// height (only BVH clips reach that: a toe-off then stands on the toes instead of sinking
/// them into the floor). The rule sets the height in every frame, so `root_height_m` only
/// places the rest stance before it: options whose root_height_m − ankle_height_m equals the
/// skeleton's spine-base-to-ankle drop put the spine base at root_height_m exactly.
///
/// BVH clips: read_bvh at fps / speed, the clip's own skeleton estimated
/// (estimate_skeleton_model), each frame solved with solve_pose(constrain = true, the previous
/// frame's twists as hint) so that every rotation is inside the limits and straight limbs do
/// not flip their twist, and the joint *angles* (not quaternions: the ankle's twist axis is
/// the foot's rest direction, which differs between skeletons) put on the subject's skeleton.
/// The root path is the clip's, scaled by the leg-length ratio about the middle of the path
/// (which read_bvh puts at `distance_m`). The subject glides in the neutral stance from the
/// rest stance to where and how the clip starts, blends into it, plays it whole, blends out
/// and glides back: the glides slide the feet, the clip itself is not distorted.

#include "anatomirror/synth/motion.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <functional>
#include <numbers>
#include <string_view>
#include <tuple>
#include <utility>

#include "anatomirror/core/rotation.hpp"
#include "anatomirror/io/readers.hpp"
#include "anatomirror/track/joint_limits.hpp"

namespace anatomirror::synth {
namespace {

using core::JointId;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using track::JointAngles;

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kPause_s = 0.5;               // neutral stance between motions
constexpr double kNeutralAbduction_deg = 10;   // arms clear of the thighs

struct NamedKind {
  std::string_view name;
  MotionKind kind;
};
constexpr std::array<NamedKind, 12> kNames{{
    {"calibration", MotionKind::Calibration},
    {"t_pose", MotionKind::TPose},
    {"elbow_flexion", MotionKind::ElbowFlexion},
    {"knee_flexion", MotionKind::KneeFlexion},
    {"squat", MotionKind::Squat},
    {"hand_crossing", MotionKind::HandCrossing},
    {"arm_raises", MotionKind::ArmRaises},
    {"turn_profile", MotionKind::TurnProfile},
    {"turn_three_quarter", MotionKind::TurnThreeQuarter},
    {"walk_in_place", MotionKind::WalkInPlace},
    {"sitting", MotionKind::Sitting},
    {"bvh", MotionKind::Bvh},
}};

std::string known_names() {
  std::string s;
  for (const NamedKind& n : kNames) {
    if (!s.empty()) s += ", ";
    s += n.name;
    if (n.kind == MotionKind::Bvh) s += ":<file>";
  }
  return s;
}

std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return ec == std::errc{} ? std::string(buf.data(), end) : std::string("?");
}

std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// ---------------------------------------------------------------------------------------
// Segments and their twist axes, as track/pose.cpp measures them.

bool has_segment(JointId j) {
  for (JointId c : core::topological_order()) {
    if (core::parent(c) == j) return true;
  }
  return false;
}

// The axis u of the segment starting at j (its twist axis, the a2 = u × x of its swing), in
// the parent segment's frame: the single child's rest direction, or for the segments with
// several children the one pose.cpp twists about.
Vector3d twist_axis(JointId j, const track::SkeletonModel& m) {
  switch (j) {
    case JointId::SpineBase: return m.rest_dir[core::index(JointId::SpineMid)];
    case JointId::SpineShoulder: return m.rest_dir[core::index(JointId::SpineShoulder)];
    case JointId::HandLeft: return m.rest_dir[core::index(JointId::HandTipLeft)];
    case JointId::HandRight: return m.rest_dir[core::index(JointId::HandTipRight)];
    default: break;
  }
  for (JointId c : core::topological_order()) {
    if (core::parent(c) == j) return m.rest_dir[core::index(c)];
  }
  return Vector3d::UnitY();
}

Quaterniond rotation_of(const JointAngles& a, const Vector3d& u) {
  const Vector3d a1 = Vector3d::UnitX(), a2 = u.cross(a1);
  return (core::from_rotation_vector((a.s1_deg * a1 + a.s2_deg * a2) * kDeg) * core::axis_angle(u, a.twist_deg * kDeg))
      .normalized();
}

JointAngles angles_of(const Quaterniond& q, const Vector3d& u) {
  const core::SwingTwist st = core::swing_twist(q, u);
  const Vector3d s = core::rotation_vector(st.swing);
  const Vector3d a1 = Vector3d::UnitX(), a2 = u.cross(a1);
  return JointAngles{s.dot(a1) / kDeg, s.dot(a2) / kDeg, st.twist_rad / kDeg};
}

bool is_free(JointId j) { return track::default_joint_limits()[j].dof == track::JointDof::Free; }

// ---------------------------------------------------------------------------------------
// Postures: what a motion sets at one instant.

enum class Plant { Both, Left, Right, None };

struct Posture {
  Quaterniond q_root = Quaterniond::Identity();  ///< pelvis in D (identity: facing the sensor)
  Vector3d offset = Vector3d::Zero();            ///< SpineBase from the rest stance (x, z; Plant::None only)
  std::array<JointAngles, core::kJointCount> a{};  ///< limited segments, deg
  std::array<Quaterniond, core::kJointCount> q;    ///< Free segments (hands), relative to the parent
  Plant plant = Plant::Both;
  Posture() { q.fill(Quaterniond::Identity()); }
};

JointAngles lerp(const JointAngles& a, const JointAngles& b, double s) {
  return JointAngles{a.s1_deg + s * (b.s1_deg - a.s1_deg), a.s2_deg + s * (b.s2_deg - a.s2_deg),
                     a.twist_deg + s * (b.twist_deg - a.twist_deg)};
}

// Linear in the joint angles: each joint's valid set is convex in (s1, s2, twist) (an
// elliptic quadrant per side, ranges), so a blend of two valid postures is valid.
Posture lerp(const Posture& a, const Posture& b, double s) {
  Posture r = b;
  r.q_root = a.q_root.slerp(s, b.q_root).normalized();
  r.offset = a.offset + s * (b.offset - a.offset);
  for (int j = 0; j < core::kJointCount; ++j) {
    r.a[j] = lerp(a.a[j], b.a[j], s);
    r.q[j] = a.q[j].slerp(s, b.q[j]).normalized();
  }
  return r;
}

enum class Side { Left, Right };
double sign(Side s) { return s == Side::Right ? 1.0 : -1.0; }
JointId on(Side s, JointId left) { return s == Side::Left ? left : core::mirror(left); }

/// Upper limb, anatomical angles (deg; the left side's s2 and twist are mirrored here).
void set_arm(Posture& p, Side side, double flexion, double abduction, double external_rotation, double elbow) {
  p.a[core::index(on(side, JointId::ShoulderLeft))] = {flexion, sign(side) * abduction, sign(side) * external_rotation};
  p.a[core::index(on(side, JointId::ElbowLeft))] = {elbow, 0, 0};
}
/// Lower limb, anatomical angles (deg): knee flexion positive here (s1 = −knee).
void set_leg(Posture& p, Side side, double hip_flexion, double hip_abduction, double knee, double dorsiflexion) {
  p.a[core::index(on(side, JointId::HipLeft))] = {hip_flexion, sign(side) * hip_abduction, 0};
  p.a[core::index(on(side, JointId::KneeLeft))] = {-knee, 0, 0};
  p.a[core::index(on(side, JointId::AnkleLeft))] = {dorsiflexion, 0, 0};
}

Posture neutral_posture() {
  Posture p;
  set_arm(p, Side::Left, 0, kNeutralAbduction_deg, 0, 0);
  set_arm(p, Side::Right, 0, kNeutralAbduction_deg, 0, 0);
  return p;
}

Posture with_yaw(Posture p, double yaw_deg) {
  p.q_root = core::axis_angle(Vector3d::UnitY(), yaw_deg * kDeg);
  return p;
}

/// Shoulder and elbow angles that put the wrist at `target` (m, thorax frame: relative to
/// SpineShoulder, thorax at rest) with the elbow `swivel_deg` out of the lowest position on
/// its circle (positive: lateral). Closed-form two-link IK; the twist is the one that puts
/// the forearm into the elbow's hinge plane, as solve_pose measures it (§3.2).
void reach(Posture& p, const track::SkeletonModel& m, Side side, const Vector3d& target, double swivel_deg) {
  const JointId sh = on(side, JointId::ShoulderLeft), el = on(side, JointId::ElbowLeft),
                wr = on(side, JointId::WristLeft);
  const Vector3d S = m.rest_offset(sh);
  const double Lu = m.length_m[core::index(el)], Lf = m.length_m[core::index(wr)];
  const Vector3d v = target - S;
  const double d = std::clamp(v.norm(), std::abs(Lu - Lf) + 0.2 * std::min(Lu, Lf), 0.97 * (Lu + Lf));
  const Vector3d n = v.normalized();
  const double cos_b = std::clamp((Lu * Lu + d * d - Lf * Lf) / (2 * Lu * d), -1.0, 1.0);
  const double sin_b = std::sqrt(1 - cos_b * cos_b);
  const double flex = std::numbers::pi - std::acos(std::clamp((Lu * Lu + Lf * Lf - d * d) / (2 * Lu * Lf), -1.0, 1.0));
  const Vector3d down(0, -1, 0);
  Vector3d ref = down - down.dot(n) * n;
  if (ref.norm() < 1e-6) ref = Vector3d(0, 0, -1) - n.z() * n;
  ref.normalize();
  Vector3d lateral = n.cross(ref);
  if (lateral.x() * sign(side) < 0) lateral = -lateral;
  const double phi = swivel_deg * kDeg;
  const Vector3d e = cos_b * n + sin_b * (std::cos(phi) * ref + std::sin(phi) * lateral);
  const Vector3d E = S + Lu * e;
  const Vector3d f = (S + d * n - E).normalized();

  const Vector3d u = m.rest_dir[core::index(el)];
  const Vector3d a1 = Vector3d::UnitX(), a2 = u.cross(a1);
  const Quaterniond swing = core::minimal_rotation(u, e);
  auto angle_about_u = [&](const Vector3d& x) {
    const Vector3d perp = x - x.dot(u) * u;
    return std::atan2(perp.dot(a2), perp.dot(a1));
  };
  const Vector3d w = swing.conjugate() * f;
  const Vector3d f0 = core::axis_angle(a1, flex) * m.rest_dir[core::index(wr)];
  const double tau = core::wrap_pi(angle_about_u(w) - angle_about_u(f0));
  const Vector3d s = core::rotation_vector(swing);
  p.a[core::index(sh)] = {s.dot(a1) / kDeg, s.dot(a2) / kDeg, tau / kDeg};
  p.a[core::index(el)] = {flex / kDeg, 0, 0};
}

// ---------------------------------------------------------------------------------------
// Scripts: phases in motion time (s at speed 1).

struct Phase {
  double duration_s = 0;
  std::function<Posture(double)> at;  ///< posture at progress s ∈ [0, 1]
  Plant plant = Plant::Both;
  bool held = false;
  bool linear = false;  ///< progress linear in time (else minimum jerk)
};

double minimum_jerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10 + s * (-15 + 6 * s));
}

/// (4τ(1 − τ))³: 0 → 1 → 0 with zero slope and curvature at both ends (C2 across steps).
double bump(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double v = 4 * tau * (1 - tau);
  return v * v * v;
}

class Script {
 public:
  explicit Script(Posture start) : last_(std::move(start)) {}
  Script& move(const Posture& to, double duration_s, Plant plant = Plant::Both, bool held = false) {
    const Posture from = last_;
    phases_.push_back({duration_s, [from, to](double s) { return lerp(from, to, s); }, plant, held, false});
    last_ = to;
    return *this;
  }
  Script& hold(double duration_s, bool held = false, Plant plant = Plant::Both) {
    return move(last_, duration_s, plant, held);
  }
  /// A path from the current posture (f(0) must be it) to f(1).
  Script& path(double duration_s, std::function<Posture(double)> f, Plant plant, bool linear = false) {
    last_ = f(1.0);
    phases_.push_back({duration_s, std::move(f), plant, false, linear});
    return *this;
  }
  std::vector<Phase> phases() && { return std::move(phases_); }

 private:
  Posture last_;
  std::vector<Phase> phases_;
};

Posture t_pose() {
  Posture p = neutral_posture();
  set_arm(p, Side::Left, 0, 90, 0, 0);
  set_arm(p, Side::Right, 0, 90, 0, 0);
  return p;
}

std::vector<Phase> script_t_pose() {
  Script s(neutral_posture());
  s.move(t_pose(), 1.2).hold(2.5, true).move(neutral_posture(), 1.2);
  return std::move(s).phases();
}

// From the T-pose the upper arms rotate externally and the elbows flex 90° in the frontal
// plane, forearms up ("goal post"). External rotation 88° of the 90° range keeps a margin
// from the limit; the forearm then leans 2° forward of vertical.
std::vector<Phase> script_elbow_flexion() {
  Posture flexed = neutral_posture();
  set_arm(flexed, Side::Left, 0, 90, 88, 90);
  set_arm(flexed, Side::Right, 0, 90, 88, 90);
  Script s(neutral_posture());
  s.move(t_pose(), 1.2).hold(0.3).move(flexed, 1.0).hold(2.0, true).move(t_pose(), 1.0).move(neutral_posture(), 1.2);
  return std::move(s).phases();
}

// Knee lift on one leg: the weight moves over the stance foot (both legs tilt, the pelvis
// level), hip 80°, knee 90°, so the shank hangs 10° off vertical in front of the body, its
// whole length visible to a frontal camera.
Posture knee_lift(Side lifted, double weight_shift_deg) {
  Posture p = neutral_posture();
  set_leg(p, lifted, 80, 0, 90, 10);  // dorsiflexion 10° = knee − hip: the foot lifts flat
  // Pelvis over the stance foot: both legs tilt in the frontal plane (s2 alike on both sides),
  // their feet toward the lifted side.
  const double tilt = lifted == Side::Right ? weight_shift_deg : -weight_shift_deg;
  p.a[core::index(JointId::HipLeft)].s2_deg += tilt;
  p.a[core::index(JointId::HipRight)].s2_deg += tilt;
  return p;
}

std::vector<Phase> script_knee_flexion(const track::SkeletonModel& m) {
  // 3 cm weight shift over the stance foot.
  const double leg = m.length_m[core::index(JointId::KneeLeft)] + m.length_m[core::index(JointId::AnkleLeft)];
  const double shift_deg = std::asin(std::min(0.03 / leg, 0.2)) / kDeg;
  Script s(neutral_posture());
  s.move(knee_lift(Side::Right, shift_deg), 1.0, Plant::Left)
      .hold(1.5, true, Plant::Left)
      .move(neutral_posture(), 1.0, Plant::Left)
      .hold(0.3)
      .move(knee_lift(Side::Left, shift_deg), 1.0, Plant::Right)
      .hold(1.5, true, Plant::Right)
      .move(neutral_posture(), 1.0, Plant::Right);
  return std::move(s).phases();
}

// Squat: the pelvis tilts 10° forward, hips flex 90° on it (the thighs 80° from vertical),
// knees 98°, ankles dorsiflex 18° = knee − thigh angle so the feet stay flat (the drop and
// backward shift of the pelvis follow from the planted feet); the trunk leans on (35° lumbar,
// 10° thoracic), the head comes up 40°, and the arms reach 135° forward: near horizontal.
std::vector<Phase> script_squat() {
  Posture deep = neutral_posture();
  deep.q_root = core::axis_angle(Vector3d::UnitX(), -10 * kDeg);
  set_leg(deep, Side::Left, 90, 0, 98, 18);
  set_leg(deep, Side::Right, 90, 0, 98, 18);
  deep.a[core::index(JointId::SpineMid)] = {-35, 0, 0};
  deep.a[core::index(JointId::SpineShoulder)] = {-10, 0, 0};
  deep.a[core::index(JointId::Neck)] = {40, 0, 0};
  set_arm(deep, Side::Left, 135, 5, 0, 10);
  set_arm(deep, Side::Right, 135, 5, 0, 10);
  Script s(neutral_posture());
  s.move(deep, 1.6).hold(0.8).move(neutral_posture(), 1.6);
  return std::move(s).phases();
}

// Hands across the body (paper §5.4's self-occlusion): the right hand to the left shoulder,
// the left over it to the right shoulder (forearms crossed on the chest), release; then both
// hands to the opposite hips, crossing in front of the belly. Wrist targets in the thorax
// frame, sized by the subject's shoulder width and upper arm; the second arm passes 6 cm in
// front of the first.
std::vector<Phase> script_hand_crossing(const track::SkeletonModel& m) {
  const Vector3d S_r = m.rest_offset(JointId::ShoulderRight), S_l = m.rest_offset(JointId::ShoulderLeft);
  const double Lu = m.length_m[core::index(JointId::ElbowRight)];
  const double trunk = m.length_m[core::index(JointId::SpineShoulder)] + m.length_m[core::index(JointId::SpineMid)];
  auto chest = [&](Side to_side_of, double forward) {
    const Vector3d S = to_side_of == Side::Left ? S_l : S_r;
    return Vector3d(0.35 * S.x(), S.y() - 0.15 * Lu, -forward);
  };
  auto belly = [&](Side to_side_of, double forward) {
    const Vector3d S = to_side_of == Side::Left ? S_l : S_r;
    return Vector3d(0.3 * S.x(), -0.85 * trunk, -forward);
  };
  Posture right_on_chest = neutral_posture();
  reach(right_on_chest, m, Side::Right, chest(Side::Left, 0.45 * Lu), 0);
  Posture crossed = right_on_chest;
  reach(crossed, m, Side::Left, chest(Side::Right, 0.45 * Lu + 0.06), 10);
  Posture hips = neutral_posture();
  reach(hips, m, Side::Right, belly(Side::Left, 0.5 * Lu), 15);
  reach(hips, m, Side::Left, belly(Side::Right, 0.5 * Lu + 0.06), 15);
  Script s(neutral_posture());
  s.move(right_on_chest, 1.0)
      .move(crossed, 1.0)
      .hold(0.8)
      .move(neutral_posture(), 1.0)
      .move(hips, 1.1)
      .hold(0.8)
      .move(neutral_posture(), 1.1);
  return std::move(s).phases();
}

// Front raise of the right arm to 150°, side raise of the left to 120°, then both arms front
// and both to the side.
std::vector<Phase> script_arm_raises() {
  const Posture n = neutral_posture();
  auto raised = [&n](bool left, bool right, bool front) {
    Posture p = n;
    for (Side side : {Side::Left, Side::Right}) {
      if ((side == Side::Left && !left) || (side == Side::Right && !right)) continue;
      if (front) set_arm(p, side, 150, 0, 0, 0);
      else set_arm(p, side, 0, 120, 0, 0);
    }
    return p;
  };
  Script s(n);
  for (const auto& [l, r, front] : {std::tuple{false, true, true}, std::tuple{true, false, false},
                                     std::tuple{true, true, true}, std::tuple{true, true, false}}) {
    s.move(raised(l, r, front), 0.9).hold(0.15).move(n, 0.9);
  }
  return std::move(s).phases();
}

// Turning in place: the whole body yaws about the vertical through the spine base (the feet
// pivot with it). Positive yaw turns the subject's front toward −x, its right side to the
// sensor.
std::vector<Phase> script_turn_profile() {
  Script s(neutral_posture());
  s.move(with_yaw(neutral_posture(), 90), 1.6, Plant::None)
      .hold(1.0, false, Plant::None)
      .move(neutral_posture(), 1.6, Plant::None);
  return std::move(s).phases();
}

std::vector<Phase> script_turn_three_quarter() {
  Script s(neutral_posture());
  s.move(with_yaw(neutral_posture(), 45), 1.1, Plant::None)
      .hold(0.8, false, Plant::None)
      .move(neutral_posture(), 1.1, Plant::None)
      .hold(0.3, false, Plant::None)
      .move(with_yaw(neutral_posture(), -45), 1.1, Plant::None)
      .hold(0.8, false, Plant::None)
      .move(neutral_posture(), 1.1, Plant::None);
  return std::move(s).phases();
}

// Marching in place: 8 steps of 0.7 s (86 steps/min), right first. The swing leg lifts the
// knee (hip 55°, knee 70°, toes down 15°), the pelvis sways 3 cm over the stance foot, which
// stays planted; the opposite arm swings forward 25° (elbow 30°), the same-side arm back 15°.
std::vector<Phase> script_walk_in_place(const track::SkeletonModel& m) {
  const double leg = m.length_m[core::index(JointId::KneeLeft)] + m.length_m[core::index(JointId::AnkleLeft)];
  const double sway_deg = std::asin(std::min(0.03 / leg, 0.2)) / kDeg;
  const Posture n = neutral_posture();
  Script s(n);
  for (int step = 0; step < 8; ++step) {
    const Side swing = step % 2 == 0 ? Side::Right : Side::Left;
    const Side stance = swing == Side::Right ? Side::Left : Side::Right;
    auto at = [n, swing, stance, sway_deg](double tau) {
      const double b = bump(tau);
      Posture p = n;
      // Ankle: first dorsiflexed as the shank tilts back (the foot lifts flat, the toes clear
      // the floor), toes down 15° at the top.
      set_leg(p, swing, 55 * b, 0, 70 * b, 15 * b - 30 * b * b);
      const double tilt = (swing == Side::Right ? 1.0 : -1.0) * sway_deg * b;
      p.a[core::index(JointId::HipLeft)].s2_deg += tilt;
      p.a[core::index(JointId::HipRight)].s2_deg += tilt;
      set_arm(p, stance, 25 * b, kNeutralAbduction_deg, 0, 30 * b);
      set_arm(p, swing, -15 * b, kNeutralAbduction_deg, 0, 10 * b);
      return p;
    };
    s.path(0.7, at, stance == Side::Left ? Plant::Left : Plant::Right, true);
  }
  return std::move(s).phases();
}

// Sitting onto a chair of knee height and standing up. Down (2 s): hip 0 → 90°, knee 0 → 90°
// with 15° more in the middle (the shank leans forward, ankle dorsiflexion = knee − hip keeps
// the feet flat), the trunk leans forward up to 30° and the arms reach forward 30° for
// balance; seated: thighs horizontal, shanks vertical, the pelvis lowered and moved back by
// about a thigh length; the trunk straightens, holds 1.5 s, leans again and the subject
// stands up the same way.
std::vector<Phase> script_sitting() {
  const Posture n = neutral_posture();
  auto down = [n](double s) {
    const double mid = 4 * s * (1 - s);
    const double hip = 90 * s, knee = 90 * s + 15 * mid;
    Posture p = n;
    set_leg(p, Side::Left, hip, 0, knee, knee - hip);
    set_leg(p, Side::Right, hip, 0, knee, knee - hip);
    p.a[core::index(JointId::SpineMid)] = {-(10 * s + 22 * mid), 0, 0};
    set_arm(p, Side::Left, 30 * mid, kNeutralAbduction_deg, 0, 10 * mid);
    set_arm(p, Side::Right, 30 * mid, kNeutralAbduction_deg, 0, 10 * mid);
    return p;
  };
  Posture upright = down(1.0);
  upright.a[core::index(JointId::SpineMid)] = {0, 0, 0};
  Script s(n);
  s.path(2.0, down, Plant::Both)
      .move(upright, 0.6)
      .hold(1.5)
      .move(down(1.0), 0.6)
      .path(2.0, [down](double s) { return down(1.0 - s); }, Plant::Both);
  return std::move(s).phases();
}

// ---------------------------------------------------------------------------------------
// Sampling and the final pose.

struct Context {
  const track::SkeletonModel& skeleton;
  const MotionOptions& options;
  std::array<Vector3d, core::kJointCount> axis;  ///< twist axis per segment
  Vector3d rest_root;                            ///< SpineBase in the rest stance before the floor rule
  Vector3d ankle_rest[2];                        ///< left, right ankles in the neutral stance
  double ball_rest_y = -1e9;                     ///< the lower Foot joint's height then (D)
};

track::Pose to_pose(const Posture& in, const Context& c) {
  track::Pose pose;
  for (JointId j : core::topological_order()) {
    const int ji = core::index(j);
    const auto par = core::parent(j);
    if (!par) {
      pose.q_local[ji] = in.q_root.normalized();
    } else if (!has_segment(j)) {
      pose.q_local[ji] = Quaterniond::Identity();
    } else {
      pose.q_local[ji] = is_free(j) ? in.q[ji].normalized() : rotation_of(in.a[ji], c.axis[ji]);
    }
    pose.q_world[ji] = par ? (pose.q_world[core::index(*par)] * pose.q_local[ji]).normalized() : pose.q_local[ji];
    if (has_segment(j)) {
      pose.angles[ji] = angles_of(pose.q_local[ji], c.axis[ji]);
      if (track::violates(track::default_joint_limits()[j], pose.angles[ji])) ++pose.violations;
    }
  }
  pose.p_root = c.rest_root + Vector3d(in.offset.x(), 0, in.offset.z());
  const core::JointPositions p = track::forward_kinematics(pose, c.skeleton);
  const Vector3d& l = p[core::index(JointId::AnkleLeft)];
  const Vector3d& r = p[core::index(JointId::AnkleRight)];
  Vector3d shift = Vector3d::Zero();
  switch (in.plant) {
    case Plant::Left: shift = c.ankle_rest[0] - l; break;
    case Plant::Right: shift = c.ankle_rest[1] - r; break;
    case Plant::Both: shift = 0.5 * (c.ankle_rest[0] - l + c.ankle_rest[1] - r); break;
    case Plant::None: break;
  }
  pose.p_root.x() += shift.x();
  pose.p_root.z() += shift.z();
  // The floor rule: the lower ankle at ankle_height_m above the floor (y = −sensor_height_m),
  // unless that would put the ball of a foot (the Foot joint) below its height in the neutral
  // stance: then the body stands on that ball (a BVH clip's toe-off, tiptoes, or a jump whose
  // feet the rule puts back on the floor). The scripted motions never use the second case.
  const double floor_y = -c.options.sensor_height_m;
  const double ball_y = std::min(p[core::index(JointId::FootLeft)].y(), p[core::index(JointId::FootRight)].y());
  pose.p_root.y() += std::max(floor_y + c.options.ankle_height_m - std::min(l.y(), r.y()), c.ball_rest_y - ball_y);
  return pose;
}

struct Sampled {
  std::string name;
  std::vector<Posture> postures;
  std::vector<bool> held;
};

/// Frames of a script: n = round(duration · fps / speed) samples at t_k = k · duration / n;
/// t = duration is the next motion's first (neutral) frame.
Sampled sample(std::string name, const std::vector<Phase>& phases, const MotionOptions& o) {
  double total = 0;
  for (const Phase& ph : phases) total += ph.duration_s;
  const auto n = std::max<long long>(1, std::llround(total * o.fps / o.speed));
  Sampled out;
  out.name = std::move(name);
  out.postures.reserve(static_cast<std::size_t>(n));
  std::size_t i = 0;
  double start = 0;
  for (long long k = 0; k < n; ++k) {
    const double t = total * static_cast<double>(k) / static_cast<double>(n);
    while (i + 1 < phases.size() && t >= start + phases[i].duration_s) start += phases[i++].duration_s;
    const Phase& ph = phases[i];
    const double s = std::clamp((t - start) / ph.duration_s, 0.0, 1.0);
    Posture p = ph.at(ph.linear ? s : minimum_jerk(s));
    p.plant = ph.plant;
    out.postures.push_back(std::move(p));
    out.held.push_back(ph.held);
  }
  return out;
}

Sampled neutral_pause(const MotionOptions& o) {
  Script s(neutral_posture());
  s.hold(kPause_s);
  return sample("neutral", std::move(s).phases(), o);
}

/// A BVH clip as postures on the subject (see the file comment), blended in from and out to
/// the neutral stance.
Result<Sampled> retarget_bvh(const std::filesystem::path& file, const Context& c) {
  const MotionOptions& o = c.options;
  io::BvhOptions bo;
  bo.target_fps = std::min(o.fps / o.speed, 1000.0);  // one clip frame per output frame
  bo.distance_m = o.distance_m;
  bo.sensor_height_m = o.sensor_height_m;
  bo.face_sensor = true;
  auto stream = io::read_bvh(file, bo);
  if (!stream) return stream.error();
  if (stream->frames.empty() || stream->frames.front().bodies.empty()) {
    return make_error(file.string(), ": BVH clip has no frames");
  }
  const std::uint64_t id = stream->frames.front().bodies.front().id;
  auto clip = track::estimate_skeleton_model(*stream, id, 1);
  if (!clip) return make_error("bvh motion: ", clip.error().message);
  const auto& L = clip->length_m;
  const auto& Ls = c.skeleton.length_m;
  auto leg = [](const auto& l) {  // thigh + shank, both sides averaged
    return 0.5 * (l[core::index(JointId::KneeLeft)] + l[core::index(JointId::AnkleLeft)] +
                  l[core::index(JointId::KneeRight)] + l[core::index(JointId::AnkleRight)]);
  };
  const double clip_leg = leg(L), subject_leg = leg(Ls);
  const double k = subject_leg / clip_leg;
  std::array<Vector3d, core::kJointCount> clip_axis;
  for (int j = 0; j < core::kJointCount; ++j) clip_axis[j] = twist_axis(core::joint_at(j), *clip);

  const Vector3d centre(0, 0, o.distance_m);  // read_bvh puts the middle of the path here
  std::vector<Posture> frames;
  frames.reserve(stream->frames.size());
  std::array<double, core::kJointCount> twists{};
  track::PoseSolveOptions so;
  so.constrain = true;
  for (const core::BodyFrame& f : stream->frames) {
    const core::Body* body = nullptr;
    for (const core::Body& b : f.bodies) {
      if (b.id == id) body = &b;
    }
    if (!body) return make_error(file.string(), ": BVH frame without the clip's body");
    const track::Pose clip_pose = track::solve_pose(core::positions_of(*body), *clip, track::default_joint_limits(), so);
    Posture p;
    p.plant = Plant::None;
    p.q_root = clip_pose.q_local[core::index(JointId::SpineBase)];
    const Vector3d d = clip_pose.p_root - centre;
    p.offset = Vector3d(k * d.x(), 0, k * d.z());  // the rest stance is at the centre too
    for (JointId j : core::topological_order()) {
      const int ji = core::index(j);
      if (!core::parent(j) || !has_segment(j)) continue;
      p.q[ji] = clip_pose.q_local[ji];
      // The clamped rotation's angles (solve_pose's `angles` are those observed).
      p.a[ji] = angles_of(clip_pose.q_local[ji], clip_axis[ji]);
      twists[ji] = p.a[ji].twist_deg;
    }
    so.twist_hint = &twists;
    frames.push_back(std::move(p));
  }

  // Times below are motion time (s at speed 1, the clip's own seconds), as in the scripts;
  // clip frame i is at i · dt.
  const double dt = 1.0 / bo.target_fps;
  const double clip_s = static_cast<double>(frames.size() - 1) * dt;
  auto clip_at = [&frames, dt](double c) {
    const double x = std::clamp(c / dt, 0.0, static_cast<double>(frames.size() - 1));
    const auto i = static_cast<std::size_t>(x);
    Posture p = i + 1 < frames.size() ? lerp(frames[i], frames[i + 1], x - static_cast<double>(i)) : frames.back();
    p.plant = Plant::None;
    return p;
  };
  // The neutral stance where and as (heading only) a clip frame stands.
  auto standing_at = [](const Posture& clip) {
    const Vector3d x = clip.q_root * Vector3d::UnitX();
    Posture p = with_yaw(neutral_posture(), std::atan2(-x.z(), x.x()) / kDeg);
    p.offset = clip.offset;
    p.plant = Plant::None;
    return p;
  };
  Posture home = neutral_posture();
  home.plant = Plant::None;
  const Posture start = standing_at(frames.front()), end = standing_at(frames.back());
  // Glides: at most 0.6 m/s and 90°/s, at least 0.5 s.
  auto glide_s = [](const Posture& a, const Posture& b) {
    const double d = std::hypot(b.offset.x() - a.offset.x(), b.offset.z() - a.offset.z());
    const double turn = core::angular_distance(a.q_root, b.q_root) / kDeg;
    return std::max({0.5, d / 0.6, turn / 90.0});
  };
  // Blends of 1 s: the clip's clock eases in (its rate rises from 0 to 1 along the minimum-jerk
  // profile, so it advances 0.5 s) while its weight rises from 0 to 1 the same way, so the
  // velocity is continuous; the end mirrors it. A clip shorter than 1 s runs at one lower rate
  // through both blends.
  constexpr double kBlend_s = 1.0;
  const double rate = std::min(1.0, clip_s / kBlend_s);
  const double middle_s = std::max(0.0, clip_s - kBlend_s);
  // ∫₀ˣ minimum_jerk = 2.5x⁴ − 3x⁵ + x⁶ (1/2 at x = 1).
  auto eased = [](double x) { return x * x * x * x * (2.5 + x * (-3 + x)); };
  std::vector<Phase> phases;
  phases.push_back({glide_s(home, start), [home, start](double s) { return lerp(home, start, s); }, Plant::None});
  phases.push_back({kBlend_s,
                    [=](double x) { return lerp(start, clip_at(rate * kBlend_s * eased(x)), minimum_jerk(x)); },
                    Plant::None, false, true});
  if (middle_s > 0) {
    phases.push_back({middle_s, [=](double x) { return clip_at(0.5 * kBlend_s + x * middle_s); }, Plant::None,
                      false, true});
  }
  phases.push_back({kBlend_s,
                    [=](double x) {
                      const double c = rate * 0.5 * kBlend_s + middle_s + rate * kBlend_s * (x - eased(x));
                      return lerp(clip_at(c), end, minimum_jerk(x));
                    },
                    Plant::None, false, true});
  phases.push_back({glide_s(end, home), [home, end](double s) { return lerp(end, home, s); }, Plant::None});
  return sample("bvh:" + file.filename().string(), phases, o);
}

Result<Sampled> motion_frames(const MotionSpec& spec, MotionKind kind, const Context& c) {
  const MotionOptions& o = c.options;
  const track::SkeletonModel& m = c.skeleton;
  switch (kind) {
    case MotionKind::TPose: return sample(motion_name(kind), script_t_pose(), o);
    case MotionKind::ElbowFlexion: return sample(motion_name(kind), script_elbow_flexion(), o);
    case MotionKind::KneeFlexion: return sample(motion_name(kind), script_knee_flexion(m), o);
    case MotionKind::Squat: return sample(motion_name(kind), script_squat(), o);
    case MotionKind::HandCrossing: return sample(motion_name(kind), script_hand_crossing(m), o);
    case MotionKind::ArmRaises: return sample(motion_name(kind), script_arm_raises(), o);
    case MotionKind::TurnProfile: return sample(motion_name(kind), script_turn_profile(), o);
    case MotionKind::TurnThreeQuarter: return sample(motion_name(kind), script_turn_three_quarter(), o);
    case MotionKind::WalkInPlace: return sample(motion_name(kind), script_walk_in_place(m), o);
    case MotionKind::Sitting: return sample(motion_name(kind), script_sitting(), o);
    case MotionKind::Bvh: return retarget_bvh(spec.bvh, c);
    case MotionKind::Calibration: break;  // expanded by the caller
  }
  return make_error("make_session: motion ", motion_name(kind), " has no script");
}

}  // namespace

std::string motion_name(MotionKind kind) {
  for (const NamedKind& n : kNames) {
    if (n.kind == kind) return std::string(n.name);
  }
  return "unknown";
}

Result<std::vector<MotionSpec>> parse_motions(const std::string& list) {
  if (trim(list).empty()) {
    return make_error("motion list is empty (expected a comma-separated list of: ", known_names(), ")");
  }
  std::vector<MotionSpec> out;
  std::string_view rest(list);
  int entry = 0;
  while (true) {
    ++entry;
    const auto comma = rest.find(',');
    const std::string_view item = trim(rest.substr(0, comma));
    if (item.empty()) {
      return make_error("motion list \"", list, "\": entry ", entry, " is empty (expected one of: ", known_names(),
                        ")");
    }
    MotionSpec spec;
    bool found = false;
    if (item == "bvh" || item.starts_with("bvh:")) {
      const std::string_view path = item.size() > 4 ? trim(item.substr(4)) : std::string_view{};
      if (path.empty()) {
        return make_error("motion list \"", list, "\": entry ", entry, " \"", std::string(item),
                          "\" has no path (expected bvh:<file>)");
      }
      spec.kind = MotionKind::Bvh;
      spec.bvh = std::filesystem::path(std::string(path));
      found = true;
    } else {
      for (const NamedKind& n : kNames) {
        if (n.kind != MotionKind::Bvh && item == n.name) {
          spec.kind = n.kind;
          found = true;
        }
      }
    }
    if (!found) {
      return make_error("motion list \"", list, "\": unknown motion \"", std::string(item), "\" (entry ", entry,
                        "; known: ", known_names(), ")");
    }
    out.push_back(std::move(spec));
    if (comma == std::string_view::npos) break;
    rest = rest.substr(comma + 1);
  }
  return out;
}

Status MotionOptions::validate() const {
  auto violated = [](const char* name, double value, const std::string& constraint) {
    return make_error("MotionOptions::", name, " = ", shortest(value), ". Violated constraint: ", constraint);
  };
  if (!(fps > 0 && fps <= 1000)) return violated("fps", fps, "0 < fps <= 1000");
  if (!(distance_m >= 0.5 && distance_m <= 8)) return violated("distance_m", distance_m, "0.5 <= distance_m <= 8");
  if (!(sensor_height_m >= 0 && sensor_height_m <= 3)) {
    return violated("sensor_height_m", sensor_height_m, "0 <= sensor_height_m <= 3");
  }
  if (!(ankle_height_m > 0 && ankle_height_m <= 0.3)) {
    return violated("ankle_height_m", ankle_height_m, "0 < ankle_height_m <= 0.3");
  }
  if (!(root_height_m > ankle_height_m && root_height_m <= 2)) {
    return violated("root_height_m", root_height_m,
                    "ankle_height_m (" + shortest(ankle_height_m) + ") < root_height_m <= 2");
  }
  if (!(speed >= 0.1 && speed <= 10)) return violated("speed", speed, "0.1 <= speed <= 10");
  return {};
}

Result<PoseTrack> make_session(const std::vector<MotionSpec>& specs, const track::SkeletonModel& skeleton,
                               const MotionOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  if (Status s = skeleton.validate(); !s) return make_error("make_session: subject skeleton: ", s.error().message);
  if (specs.empty()) return make_error("make_session: no motions (expected at least one)");

  Context c{skeleton, options, {}, Vector3d(0, options.root_height_m - options.sensor_height_m, options.distance_m), {}, -1e9};
  for (int j = 0; j < core::kJointCount; ++j) c.axis[j] = twist_axis(core::joint_at(j), skeleton);
  {
    Posture n = neutral_posture();
    n.plant = Plant::None;
    const track::Pose rest = to_pose(n, c);
    const core::JointPositions p = track::forward_kinematics(rest, skeleton);
    c.ankle_rest[0] = p[core::index(JointId::AnkleLeft)];
    c.ankle_rest[1] = p[core::index(JointId::AnkleRight)];
    c.ball_rest_y = std::min(p[core::index(JointId::FootLeft)].y(), p[core::index(JointId::FootRight)].y());
  }

  std::vector<Sampled> parts;
  parts.push_back(neutral_pause(options));
  for (const MotionSpec& spec : specs) {
    std::vector<MotionKind> kinds{spec.kind};
    if (spec.kind == MotionKind::Calibration) {
      kinds = {MotionKind::TPose, MotionKind::ElbowFlexion, MotionKind::KneeFlexion};
    }
    for (MotionKind kind : kinds) {
      auto frames = motion_frames(spec, kind, c);
      if (!frames) return frames.error();
      parts.push_back(std::move(frames.value()));
      parts.push_back(neutral_pause(options));
    }
  }

  PoseTrack track;
  track.fps = options.fps;
  for (const Sampled& part : parts) {
    for (std::size_t k = 0; k < part.postures.size(); ++k) {
      track.poses.push_back(to_pose(part.postures[k], c));
      track.motion.push_back(part.name);
      track.held.push_back(part.held[k]);
    }
  }
  return track;
}

}  // namespace anatomirror::synth
