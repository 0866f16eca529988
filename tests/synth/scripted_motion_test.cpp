// Tests of the scripted ground-truth sequence: sizes from stature, rigid bones, feet on the
// floor, in front of the sensor, smooth, deterministic, and the validate() messages.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "anatomirror/synth/scripted_motion.hpp"

namespace anatomirror::synth {
namespace {

using core::JointId;
using Eigen::Vector3d;

Vector3d at(const core::BodyStream& s, std::size_t f, JointId j) { return s.frames.at(f).bodies.at(0)[j].p_D; }

core::BodyStream make(const ScriptedMotionOptions& o = {}) {
  auto r = scripted_motion(o);
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? std::move(r.value()) : core::BodyStream{};
}

TEST(ScriptedMotion, LengthTimestampsAndStates) {
  ScriptedMotionOptions o;
  o.duration_s = 4.0;
  o.fps = 25.0;
  const core::BodyStream s = make(o);
  ASSERT_EQ(s.frames.size(), 100u);
  EXPECT_EQ(s.nominal_fps, 25.0);
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    EXPECT_EQ(s.frames[k].timestamp_us, static_cast<std::int64_t>(k) * 40000);
    ASSERT_EQ(s.frames[k].bodies.size(), 1u);
    EXPECT_EQ(s.frames[k].bodies[0].id, 1u);
    for (const core::Joint& j : s.frames[k].bodies[0].joints) {
      EXPECT_EQ(j.state, core::TrackingState::Tracked);
      EXPECT_TRUE(j.p_D.allFinite());
    }
  }
  EXPECT_EQ(make().frames.size(), 240u);  // defaults: 8 s at 30 fps
}

TEST(ScriptedMotion, BoneLengthsAreExactlyFixed) {
  const core::BodyStream s = make();
  for (const core::Bone& b : core::bones()) {
    const double l0 = (at(s, 0, b.child) - at(s, 0, b.parent)).norm();
    EXPECT_GT(l0, 0.02) << core::joint_name(b.child);
    for (std::size_t f = 0; f < s.frames.size(); ++f) {
      ASSERT_NEAR((at(s, f, b.child) - at(s, f, b.parent)).norm(), l0, 1e-9)
          << core::joint_name(b.parent) << "–" << core::joint_name(b.child) << " frame " << f;
    }
  }
}

TEST(ScriptedMotion, SegmentsFollowTheAnthropometricRatios) {
  for (double H : {1.55, 1.75, 1.95}) {
    ScriptedMotionOptions o;
    o.stature_m = H;
    const core::BodyStream s = make(o);
    auto len = [&](JointId a, JointId b) { return (at(s, 0, a) - at(s, 0, b)).norm() / H; };
    EXPECT_NEAR(len(JointId::HipLeft, JointId::KneeLeft), 0.245, 1e-12);
    EXPECT_NEAR(len(JointId::KneeRight, JointId::AnkleRight), 0.246, 1e-12);
    EXPECT_NEAR(len(JointId::ShoulderLeft, JointId::ElbowLeft), 0.186, 1e-12);
    EXPECT_NEAR(len(JointId::ElbowRight, JointId::WristRight), 0.146, 1e-12);
    EXPECT_NEAR(len(JointId::WristLeft, JointId::HandTipLeft), 0.108, 1e-12);
    EXPECT_NEAR(len(JointId::ShoulderLeft, JointId::ShoulderRight), 0.199, 1e-12);
    EXPECT_NEAR(len(JointId::HipLeft, JointId::HipRight), 0.52 * 0.191, 1e-12);
    // Stature: Head at eye height 0.936 H above the floor.
    const double floor = -o.sensor_height_m;
    EXPECT_NEAR((at(s, 0, JointId::Head).y() - floor) / 0.936, H, 1e-9);
  }
}

TEST(ScriptedMotion, StartsFacingTheSensorInTheAnatomicalPosition) {
  const ScriptedMotionOptions o;
  const core::BodyStream s = make(o);
  const Vector3d base = at(s, 0, JointId::SpineBase);
  EXPECT_NEAR(base.x(), 0, 1e-12);
  EXPECT_NEAR(base.z(), o.distance_m, 1e-12);
  EXPECT_GT(at(s, 0, JointId::HipRight).x(), at(s, 0, JointId::HipLeft).x());
  EXPECT_GT(at(s, 0, JointId::ShoulderRight).x(), at(s, 0, JointId::ShoulderLeft).x());
  EXPECT_LT(at(s, 0, JointId::FootLeft).z(), at(s, 0, JointId::AnkleLeft).z());  // toes toward the sensor
  // Thumbs lateral (palms forward), hands below the hips.
  EXPECT_LT(at(s, 0, JointId::ThumbLeft).x(), at(s, 0, JointId::HandLeft).x());
  EXPECT_GT(at(s, 0, JointId::ThumbRight).x(), at(s, 0, JointId::HandRight).x());
  EXPECT_LT(at(s, 0, JointId::HandLeft).y(), base.y());
}

TEST(ScriptedMotion, FeetStayOnOrAboveTheFloorAndJointsInFrontOfTheSensor) {
  const ScriptedMotionOptions o;
  const core::BodyStream s = make(o);
  const double floor = -o.sensor_height_m;
  double lowest = std::numeric_limits<double>::infinity();
  double nearest = lowest;
  for (std::size_t f = 0; f < s.frames.size(); ++f) {
    for (int j = 0; j < core::kJointCount; ++j) {
      const Vector3d p = s.frames[f].bodies[0].joints[j].p_D;
      lowest = std::min(lowest, p.y());
      nearest = std::min(nearest, p.z());
    }
    // Planted feet do not sink: the Foot joint sits 0.014 H above the floor at rest.
    for (JointId foot : {JointId::FootLeft, JointId::FootRight}) {
      EXPECT_GE(at(s, f, foot).y(), floor + 0.014 * o.stature_m - 1e-9) << "frame " << f;
    }
  }
  EXPECT_GE(lowest, floor);
  EXPECT_GT(nearest, 0.5);
}

TEST(ScriptedMotion, PerformsTheScriptedMotions) {
  ScriptedMotionOptions o;
  o.duration_s = 10.0;
  o.fps = 100.0;
  const core::BodyStream s = make(o);
  auto frame = [&](double u) { return static_cast<std::size_t>(std::llround(u * 1000.0)); };
  // T-pose at 0.11: hands level with the shoulders, out to the sides.
  const std::size_t t = frame(0.11);
  EXPECT_NEAR(at(s, t, JointId::WristLeft).y(), at(s, t, JointId::ShoulderLeft).y(), 1e-9);
  EXPECT_LT(at(s, t, JointId::WristLeft).x(), at(s, t, JointId::ElbowLeft).x());
  // Elbow flexion 120° at 0.24.
  const std::size_t e = frame(0.24);
  const Vector3d upper = at(s, e, JointId::ElbowRight) - at(s, e, JointId::ShoulderRight);
  const Vector3d fore = at(s, e, JointId::WristRight) - at(s, e, JointId::ElbowRight);
  EXPECT_NEAR(std::acos(upper.normalized().dot(fore.normalized())) * 180 / M_PI, 120.0, 1e-6);
  // Shoulder flexion 90° at 0.36: the arm points at the sensor.
  const std::size_t fl = frame(0.36);
  const Vector3d arm = (at(s, fl, JointId::WristLeft) - at(s, fl, JointId::ShoulderLeft)).normalized();
  EXPECT_LT(arm.z(), -0.99);
  // Squat at 0.51: pelvis down by ~0.2 m, feet where they were, knees toward the sensor.
  const std::size_t q = frame(0.51);
  EXPECT_LT(at(s, q, JointId::SpineBase).y(), at(s, 0, JointId::SpineBase).y() - 0.15);
  EXPECT_TRUE(at(s, q, JointId::AnkleLeft).isApprox(at(s, 0, JointId::AnkleLeft), 1e-12));
  EXPECT_TRUE(at(s, q, JointId::FootRight).isApprox(at(s, 0, JointId::FootRight), 1e-12));
  // The shank tilts 20° forward: the knee moves shank·sin 20° toward the sensor.
  EXPECT_NEAR(at(s, 0, JointId::KneeLeft).z() - at(s, q, JointId::KneeLeft).z(),
              0.246 * o.stature_m * std::sin(20 * M_PI / 180), 1e-9);
  // Trunk rotation: the shoulder line turns to +30° and −30° between 0.60 and 0.74.
  double most = -90, least = 90;
  for (std::size_t f = frame(0.60); f < frame(0.74); ++f) {
    const Vector3d line = at(s, f, JointId::ShoulderRight) - at(s, f, JointId::ShoulderLeft);
    const double deg = std::atan2(line.z(), line.x()) * 180 / M_PI;
    most = std::max(most, deg);
    least = std::min(least, deg);
  }
  EXPECT_NEAR(most, 30.0, 0.05);
  EXPECT_NEAR(least, -30.0, 0.05);
  // Sideways step: the body is L·sin 15° to the right at 0.86, back at 0.98.
  const double step = (0.245 + 0.246) * o.stature_m * std::sin(15 * M_PI / 180);
  EXPECT_NEAR(at(s, frame(0.86), JointId::SpineBase).x(), step, 1e-9);
  EXPECT_NEAR(at(s, frame(0.86), JointId::FootLeft).x() - at(s, 0, JointId::FootLeft).x(), step, 1e-9);
  EXPECT_NEAR(at(s, frame(0.98), JointId::SpineBase).x(), 0, 1e-9);
  EXPECT_TRUE(at(s, frame(0.999), JointId::HandTipLeft).isApprox(at(s, 0, JointId::HandTipLeft), 1e-12));
}

TEST(ScriptedMotion, MotionIsSmooth) {
  // C1 blends: at 1000 fps no joint jumps, and speed changes gradually.
  ScriptedMotionOptions o;
  o.fps = 1000;
  const core::BodyStream s = make(o);
  const double dt = 1.0 / o.fps;
  double max_speed = 0, max_accel = 0;
  for (std::size_t f = 2; f < s.frames.size(); ++f) {
    for (int j = 0; j < core::kJointCount; ++j) {
      const Vector3d a = s.frames[f - 2].bodies[0].joints[j].p_D;
      const Vector3d b = s.frames[f - 1].bodies[0].joints[j].p_D;
      const Vector3d c = s.frames[f].bodies[0].joints[j].p_D;
      max_speed = std::max(max_speed, (c - b).norm() / dt);
      max_accel = std::max(max_accel, (c - 2 * b + a).norm() / (dt * dt));
    }
  }
  EXPECT_LT(max_speed, 6.0);   // m/s: fast arm motion, no teleports
  EXPECT_LT(max_accel, 200.0);  // m/s²: bounded, so velocity is continuous
  RecordProperty("max_speed_mm_s", static_cast<int>(max_speed * 1000));
  RecordProperty("max_accel_mm_s2", static_cast<int>(max_accel * 1000));
}

TEST(ScriptedMotion, IsDeterministic) {
  const core::BodyStream a = make();
  const core::BodyStream b = make();
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t f = 0; f < a.frames.size(); ++f) {
    for (int j = 0; j < core::kJointCount; ++j) {
      ASSERT_EQ(a.frames[f].bodies[0].joints[j].p_D, b.frames[f].bodies[0].joints[j].p_D);
    }
  }
}

TEST(ScriptedMotionOptions, Validate) {
  EXPECT_TRUE(ScriptedMotionOptions{}.validate().ok());
  auto message = [](const ScriptedMotionOptions& o) {
    const Status s = o.validate();
    EXPECT_FALSE(s.ok());
    auto r = scripted_motion(o);
    EXPECT_FALSE(r.ok());
    return s.ok() ? std::string() : s.error().message;
  };
  ScriptedMotionOptions o;
  o.fps = 0;
  EXPECT_EQ(message(o), "ScriptedMotionOptions::fps = 0. Violated constraint: 0 < fps <= 1000");
  o = {};
  o.duration_s = std::nan("");
  EXPECT_EQ(message(o), "ScriptedMotionOptions::duration_s = nan. Violated constraint: 0 < duration_s <= 3600");
  o = {};
  o.duration_s = 0.001;
  EXPECT_NE(message(o).find("at least one frame"), std::string::npos);
  o = {};
  o.stature_m = 3.2;
  EXPECT_EQ(message(o), "ScriptedMotionOptions::stature_m = 3.2. Violated constraint: 0.5 <= stature_m <= 2.5");
  o = {};
  o.distance_m = 0.8;
  EXPECT_NE(message(o).find("distance_m = 0.8. Violated constraint: distance_m >= 0.55 * stature_m"), std::string::npos);
  o = {};
  o.sensor_height_m = -0.1;
  EXPECT_EQ(message(o), "ScriptedMotionOptions::sensor_height_m = -0.1. Violated constraint: 0 <= sensor_height_m <= 3");
}

}  // namespace
}  // namespace anatomirror::synth
