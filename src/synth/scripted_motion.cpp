/// \file
/// The built-in ground-truth sequence: a 25-joint skeleton sized from stature by
/// anthropometric ratios, posed by forward kinematics through a scripted, C1-continuous
/// sequence of motions inside the ranges of anchors.md §4.
///
/// Segment table (ratios × stature H; [V] checked in anchors.md §5, [R] recalled from Winter,
/// "Biomechanics and Motor Control of Human Movement", Fig. 4.1 after Drillis & Contini 1966,
/// [E] engineering estimate):
///
/// | quantity                               | ratio              | source                              |
/// |----------------------------------------|--------------------|-------------------------------------|
/// | hip joint centre height                | 0.530              | Winter, greater trochanter [R]      |
/// | thigh, hip – knee                      | 0.245              | Drillis & Contini [V]               |
/// | shank, knee – ankle                    | 0.246              | Drillis & Contini [V]               |
/// | ankle height                           | 0.039              | 0.530 − 0.245 − 0.246 (Winter 0.039)|
/// | Foot joint (ball): ahead of the ankle  | 0.48 × 0.152       | foot length D&C [V]; ball at 73%    |
/// |                    below the ankle     | 0.025              | of the foot from the heel [E]       |
/// | hip joint centre separation            | 0.52 × 0.191       | hip width D&C [V]; HJC 0.36 × ASIS  |
/// |                                        |                    | width from midline, ASIS ≈ 0.72 ×   |
/// |                                        |                    | hip width (Bell et al. 1990) [R]    |
/// | trunk, hip centres – base of neck      | 0.3055             | de Leva 1996 [V] → SpineShoulder    |
/// |                                        |                    | at 0.8355                           |
/// | SpineMid (chest) height                | 0.720              | Winter [R]                          |
/// | shoulder (glenohumeral) height         | 0.818              | Winter [R] (ANSUR acromial 0.820 [C])|
/// | shoulder joint separation              | 0.259 − 2 × 0.030  | shoulder width D&C [V] less the     |
/// |                                        |                    | deltoid each side [E]               |
/// | upper arm, shoulder – elbow            | 0.186              | Drillis & Contini [V]               |
/// | forearm, elbow – wrist                 | 0.146              | Drillis & Contini [V]               |
/// | hand, wrist – hand tip                 | 0.108              | Drillis & Contini [V]; Hand (palm   |
/// |                                        |                    | centre) at 0.4 of it, thumb tip 0.55|
/// |                                        |                    | down and 0.3 lateral [E]            |
/// | Neck height                            | 0.870              | Winter, chin height [R]             |
/// | Head (centre) height                   | 0.936              | Winter, eye height [R]; head top at |
/// |                                        |                    | 1.0 (de Leva head 0.1168 [V] spans  |
/// |                                        |                    | the top 0.12 H)                     |
///
/// Start pose: anatomical position (arms hanging, palms forward so the thumbs point
/// laterally, arms 6° abducted to clear the thighs), all joint centres in the frontal plane
/// except the feet; facing the sensor (subject's right at +x, front toward −z) with
/// SpineBase at x = 0, z = distance and the floor at y = −sensor_height.
///
/// Script, by fraction of the duration (each motion rises, holds and returns with smoothstep
/// blends, so positions and velocities are continuous):
///
/// | span        | motion                                                        | §4 range used     |
/// |-------------|---------------------------------------------------------------|-------------------|
/// | 0.00–0.04   | stand still                                                   |                   |
/// | 0.04–0.18   | both arms abduct to 90° (T-pose) and back                     | abduction 180     |
/// | 0.18–0.30   | both elbows flex to 120° and back                             | flexion 150       |
/// | 0.30–0.42   | both shoulders flex forward to 90° and back                   | flexion 180       |
/// | 0.42–0.60   | squat: hip 80°, knee 100°, ankle dorsiflexion 20°, trunk lean | hip 120, knee 135,|
/// |             | 30°, arms forward 60°; the pelvis lowers and moves back so    | dorsiflexion 20,  |
/// |             | the feet stay flat on the floor (knee = hip + ankle angle)     | trunk flexion 80  |
/// | 0.60–0.74   | trunk rotation +30°, −30°, back to 0                           | rotation 45       |
/// | 0.74–0.86   | sideways step to the right (lift, plant, follow)              | hip abduction 45, |
/// | 0.86–0.98   | sideways step back to the left                                | ankle inversion 35|
/// | 0.98–1.00   | stand still                                                   |                   |
///
/// The step keeps both legs straight in the frontal plane: the stance foot stays planted
/// (the pelvis height follows it), the swing foot never goes below the floor, and the feet
/// stay flat (ankle inversion/eversion equals the leg's tilt, at most 15°).

#include "anatomirror/synth/scripted_motion.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <string>

namespace anatomirror::synth {
namespace {

using core::JointId;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kDeg = std::numbers::pi / 180.0;

/// Segment geometry in metres (body frame B: x subject's right, y up, z subject's back;
/// origin on the floor below SpineBase in the start pose).
struct Segments {
  explicit Segments(double H) {
    hip_height = 0.530 * H;
    thigh = 0.245 * H;
    shank = 0.246 * H;
    foot_ahead = 0.48 * 0.152 * H;
    foot_below = 0.025 * H;
    hip_half = 0.5 * 0.52 * 0.191 * H;
    spine_mid_height = 0.720 * H;
    spine_shoulder_height = (0.530 + 0.3055) * H;
    shoulder_height = 0.818 * H;
    shoulder_half = 0.5 * (0.259 - 2 * 0.030) * H;
    upper_arm = 0.186 * H;
    forearm = 0.146 * H;
    hand = 0.108 * H;
    neck_height = 0.870 * H;
    head_height = 0.936 * H;
  }
  double hip_height, thigh, shank, foot_ahead, foot_below, hip_half;
  double spine_mid_height, spine_shoulder_height, shoulder_height, shoulder_half;
  double upper_arm, forearm, hand, neck_height, head_height;
  double leg() const { return thigh + shank; }
};

/// Joint angles (rad) and pelvis displacement (m, frame B) of one instant. Index 0 is the
/// left side, 1 the right.
struct Pose {
  Vector3d pelvis = Vector3d::Zero();  ///< SpineBase displacement from the start pose
  double trunk_yaw = 0;                ///< axial rotation of the trunk about +y
  double trunk_lean = 0;               ///< forward flexion of the trunk
  std::array<double, 2> shoulder_abduction{6 * kDeg, 6 * kDeg};
  std::array<double, 2> shoulder_flexion{};
  std::array<double, 2> elbow_flexion{};
  std::array<double, 2> leg_tilt{};  ///< frontal-plane leg angle, + toward +x (rad)
  std::array<double, 2> hip_flexion{};
  std::array<double, 2> knee_flexion{};
};

Matrix3d rot_x(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitX()).toRotationMatrix(); }
Matrix3d rot_y(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitY()).toRotationMatrix(); }
Matrix3d rot_z(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitZ()).toRotationMatrix(); }

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

/// Position of u in [a, b) as a fraction in [0, 1]; −1 outside.
double phase(double u, double a, double b) { return u >= a && u < b ? (u - a) / (b - a) : -1.0; }

/// 0 → 1 → 0: rise over the first 35%, hold, fall over the last 35%; C1.
double bump(double t) {
  if (t < 0.35) return smoothstep(t / 0.35);
  if (t < 0.65) return 1.0;
  return smoothstep((1.0 - t) / 0.35);
}

/// The sideways step to +x (see the file comment): pelvis x and drop, leg tilts.
struct Step {
  double x = 0, drop = 0;
  std::array<double, 2> tilt{};  // left, right
};
Step step_right(double t, double L) {
  const double tilt_max = 15 * kDeg;
  const double delta = 0.5 * L * std::sin(tilt_max);  // half the step length
  Step s;
  double height = L;
  if (t < 0.3) {  // lift the right leg out
    s.tilt[1] = tilt_max * smoothstep(t / 0.3);
  } else if (t < 0.6) {  // shift over the midpoint and plant the right foot
    s.x = delta * smoothstep((t - 0.3) / 0.3);
    s.tilt[0] = std::asin(-s.x / L);
    height = L * std::cos(s.tilt[0]);
    s.tilt[1] = std::asin((2 * delta - s.x) / L);
  } else {  // move over the right foot; the left foot follows
    const double a = smoothstep((t - 0.6) / 0.4);
    s.x = delta * (1 + a);
    s.tilt[1] = std::asin((2 * delta - s.x) / L);
    height = L * std::cos(s.tilt[1]);
    s.tilt[0] = std::asin((2 * delta * a * a - s.x) / L);  // a² ≤ a keeps it off the floor
  }
  s.drop = height - L;
  return s;
}
double step_length(double L) { return L * std::sin(15 * kDeg); }

Pose pose_at(double u, const Segments& seg) {
  Pose p;
  double t;
  if ((t = phase(u, 0.04, 0.18)) >= 0) {
    for (double& a : p.shoulder_abduction) a = (6 + (90 - 6) * bump(t)) * kDeg;
  } else if ((t = phase(u, 0.18, 0.30)) >= 0) {
    for (double& a : p.elbow_flexion) a = 120 * kDeg * bump(t);
  } else if ((t = phase(u, 0.30, 0.42)) >= 0) {
    for (double& a : p.shoulder_flexion) a = 90 * kDeg * bump(t);
  } else if ((t = phase(u, 0.42, 0.60)) >= 0) {
    const double s = bump(t);
    const double hip = 80 * kDeg * s, ankle = 20 * kDeg * s;
    for (int k = 0; k < 2; ++k) {
      p.hip_flexion[k] = hip;
      p.knee_flexion[k] = hip + ankle;  // flat foot, upright pelvis
      p.shoulder_flexion[k] = 60 * kDeg * s;
    }
    p.trunk_lean = 30 * kDeg * s;
    // Hip relative to the planted ankle (frame B, −z forward).
    p.pelvis = Vector3d(0, seg.shank * std::cos(ankle) + seg.thigh * std::cos(hip) - seg.leg(),
                        seg.thigh * std::sin(hip) - seg.shank * std::sin(ankle));
  } else if ((t = phase(u, 0.60, 0.74)) >= 0) {
    p.trunk_yaw = 30 * kDeg * std::sin(2 * std::numbers::pi * smoothstep(t));
  } else if ((t = phase(u, 0.74, 0.86)) >= 0) {
    const Step s = step_right(t, seg.leg());
    p.pelvis = Vector3d(s.x, s.drop, 0);
    p.leg_tilt = s.tilt;
  } else if ((t = phase(u, 0.86, 0.98)) >= 0) {
    // The mirror image of the step to the right, starting from where it ended.
    const Step s = step_right(t, seg.leg());
    p.pelvis = Vector3d(step_length(seg.leg()) - s.x, s.drop, 0);
    p.leg_tilt = {-s.tilt[1], -s.tilt[0]};
  }
  return p;
}

/// Forward kinematics: joint positions in frame B.
core::JointPositions pose_joints(const Pose& pose, const Segments& seg) {
  core::JointPositions p;
  auto at = [&p](JointId j) -> Vector3d& { return p[index(j)]; };
  const Vector3d base = Vector3d(0, seg.hip_height, 0) + pose.pelvis;
  at(JointId::SpineBase) = base;

  // Trunk: yaw about the vertical, then forward lean (−z is forward: lean is −x rotation).
  const Matrix3d R_trunk = rot_y(pose.trunk_yaw) * rot_x(-pose.trunk_lean);
  auto trunk = [&](double height, double x) -> Vector3d {  // a value, not a dangling Eigen expression
    return base + R_trunk * Vector3d(x, height - seg.hip_height, 0);
  };
  at(JointId::SpineMid) = trunk(seg.spine_mid_height, 0);
  at(JointId::SpineShoulder) = trunk(seg.spine_shoulder_height, 0);
  at(JointId::Neck) = trunk(seg.neck_height, 0);
  at(JointId::Head) = trunk(seg.head_height, 0);

  struct Arm { JointId shoulder, elbow, wrist, hand, tip, thumb; };
  const std::array<Arm, 2> arms = {{
      {JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft, JointId::HandLeft, JointId::HandTipLeft, JointId::ThumbLeft},
      {JointId::ShoulderRight, JointId::ElbowRight, JointId::WristRight, JointId::HandRight, JointId::HandTipRight, JointId::ThumbRight},
  }};
  struct Leg { JointId hip, knee, ankle, foot; };
  const std::array<Leg, 2> legs = {{
      {JointId::HipLeft, JointId::KneeLeft, JointId::AnkleLeft, JointId::FootLeft},
      {JointId::HipRight, JointId::KneeRight, JointId::AnkleRight, JointId::FootRight},
  }};
  const Vector3d down(0, -1, 0);
  for (int k = 0; k < 2; ++k) {
    const double side = k == 0 ? -1.0 : 1.0;  // subject's left is −x
    const Arm& a = arms[k];
    at(a.shoulder) = trunk(seg.shoulder_height, side * seg.shoulder_half);
    // Abduction about the front–back axis, then flexion about the left–right axis.
    const Matrix3d R_arm = R_trunk * rot_z(side * pose.shoulder_abduction[k]) * rot_x(pose.shoulder_flexion[k]);
    at(a.elbow) = at(a.shoulder) + R_arm * (seg.upper_arm * down);
    const Matrix3d R_fore = R_arm * rot_x(pose.elbow_flexion[k]);
    at(a.wrist) = at(a.elbow) + R_fore * (seg.forearm * down);
    at(a.hand) = at(a.wrist) + R_fore * (0.4 * seg.hand * down);
    at(a.tip) = at(a.wrist) + R_fore * (seg.hand * down);
    at(a.thumb) = at(a.wrist) + R_fore * Vector3d(side * 0.3 * seg.hand, -0.55 * seg.hand, 0);

    const Leg& l = legs[k];
    at(l.hip) = base + Vector3d(side * seg.hip_half, 0, 0);
    const Matrix3d R_thigh = rot_z(pose.leg_tilt[k]) * rot_x(pose.hip_flexion[k]);
    at(l.knee) = at(l.hip) + R_thigh * (seg.thigh * down);
    const Matrix3d R_shank = R_thigh * rot_x(-pose.knee_flexion[k]);
    at(l.ankle) = at(l.knee) + R_shank * (seg.shank * down);
    // The foot stays flat: the ankle undoes the leg's rotation.
    at(l.foot) = at(l.ankle) + Vector3d(0, -seg.foot_below, -seg.foot_ahead);
  }
  return p;
}

std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return ec == std::errc{} ? std::string(buf.data(), end) : std::string("?");
}

}  // namespace

Status ScriptedMotionOptions::validate() const {
  auto violated = [](const char* name, double value, const std::string& constraint) {
    return make_error("ScriptedMotionOptions::", name, " = ", shortest(value),
                      ". Violated constraint: ", constraint);
  };
  if (!(duration_s > 0 && duration_s <= 3600)) return violated("duration_s", duration_s, "0 < duration_s <= 3600");
  if (!(fps > 0 && fps <= 1000)) return violated("fps", fps, "0 < fps <= 1000");
  if (!(std::llround(duration_s * fps) >= 1)) {
    return violated("duration_s", duration_s, "duration_s * fps >= 0.5 (at least one frame)");
  }
  if (!(stature_m >= 0.5 && stature_m <= 2.5)) return violated("stature_m", stature_m, "0.5 <= stature_m <= 2.5");
  if (!(distance_m >= 0.5 && distance_m <= 8)) return violated("distance_m", distance_m, "0.5 <= distance_m <= 8");
  // The arms reach 0.45 × stature forward of the shoulders (0.186 + 0.146 + 0.108).
  if (!(distance_m >= 0.55 * stature_m)) {
    return violated("distance_m", distance_m,
                    "distance_m >= 0.55 * stature_m (" + shortest(0.55 * stature_m) + " m), so the hands stay in front of the sensor");
  }
  if (!(sensor_height_m >= 0 && sensor_height_m <= 3)) {
    return violated("sensor_height_m", sensor_height_m, "0 <= sensor_height_m <= 3");
  }
  return {};
}

Result<core::BodyStream> scripted_motion(const ScriptedMotionOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  const Segments seg(options.stature_m);
  // Frame B → camera space D: subject faces −z already; move the floor and the distance.
  const Vector3d t_DB(0, -options.sensor_height_m, options.distance_m);
  const auto n = static_cast<std::size_t>(std::llround(options.duration_s * options.fps));

  core::BodyStream stream;
  stream.source = "scripted_motion:stature=" + shortest(options.stature_m) + "m";
  stream.nominal_fps = options.fps;
  stream.frames.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t_s = static_cast<double>(k) / options.fps;
    const core::JointPositions joints = pose_joints(pose_at(t_s / options.duration_s, seg), seg);
    core::BodyFrame frame;
    frame.timestamp_us = std::llround(t_s * 1e6);
    core::Body body;
    body.id = 1;
    for (int j = 0; j < core::kJointCount; ++j) {
      body.joints[j].p_D = joints[j] + t_DB;
      body.joints[j].state = core::TrackingState::Tracked;
    }
    frame.bodies.push_back(body);
    stream.frames.push_back(std::move(frame));
  }
  return stream;
}

}  // namespace anatomirror::synth
