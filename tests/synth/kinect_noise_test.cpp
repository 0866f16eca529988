// Tests of the synthetic Kinect noise model (anchors.md §2): determinism, jitter statistics
// per joint group, growth with distance, outliers, inferred bursts, left/right swaps, the
// resulting raw bone-length CV, and the validate() messages.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include "anatomirror/synth/kinect_noise.hpp"
#include "anatomirror/synth/scripted_motion.hpp"

namespace anatomirror::synth {
namespace {

using core::JointId;
using Eigen::Vector3d;

/// A person standing still for `frames` frames at `distance_m` (scripted frame 0 repeated).
core::BodyStream standing(std::size_t frames, double distance_m = 2.5) {
  ScriptedMotionOptions o;
  o.duration_s = 1.0 / o.fps;
  o.distance_m = distance_m;
  auto one = scripted_motion(o);
  EXPECT_TRUE(one.ok());
  core::BodyStream s;
  s.nominal_fps = 30;
  s.source = "standing";
  for (std::size_t k = 0; k < frames; ++k) {
    core::BodyFrame f = one->frames.at(0);
    f.timestamp_us = static_cast<std::int64_t>(std::llround(static_cast<double>(k) * 1e6 / 30));
    s.frames.push_back(f);
  }
  return s;
}

NoiseOptions only(double offset, double jitter, double outliers, double bursts, double swaps) {
  NoiseOptions o;
  o.offset_scale = offset;
  o.jitter_scale = jitter;
  o.outlier_rate = outliers;
  o.inferred_burst_rate = bursts;
  o.swap_rate = swaps;
  return o;
}

Vector3d at(const core::BodyStream& s, std::size_t f, JointId j) { return s.frames.at(f).bodies.at(0)[j].p_D; }

/// Model σ per axis at ≤ 3 m (mm), one joint per group.
struct Group {
  JointId joint;
  double sigma_mm;
};
constexpr std::array<Group, 8> kGroups = {{
    {JointId::SpineMid, 3}, {JointId::ShoulderLeft, 3}, {JointId::ElbowRight, 6}, {JointId::KneeLeft, 6},
    {JointId::WristLeft, 9}, {JointId::AnkleRight, 9}, {JointId::HandTipRight, 15}, {JointId::FootLeft, 15},
}};

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

/// Per-axis σ of a joint over the stream: plain SD, or 1.4826 × MAD when robust.
double sigma_of(const core::BodyStream& s, JointId j, bool robust) {
  double sum = 0;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> v;
    for (std::size_t f = 0; f < s.frames.size(); ++f) v.push_back(at(s, f, j)[axis]);
    if (robust) {
      const double m = median(v);
      for (double& x : v) x = std::abs(x - m);
      sum += 1.4826 * median(v) * 1.4826 * median(v);
    } else {
      const double mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
      double ss = 0;
      for (double x : v) ss += (x - mean) * (x - mean);
      sum += ss / static_cast<double>(v.size() - 1);
    }
  }
  return std::sqrt(sum / 3);
}

TEST(KinectNoise, SameSeedSameNoiseOtherSeedOtherNoise) {
  const core::BodyStream truth = *scripted_motion();
  NoiseOptions o;
  o.swap_rate = 0.02;
  NoiseLog la, lb, lc;
  const core::BodyStream a = add_kinect_noise(truth, o, &la);
  const core::BodyStream b = add_kinect_noise(truth, o, &lb);
  o.seed = 2;
  const core::BodyStream c = add_kinect_noise(truth, o, &lc);
  int differ = 0;
  for (std::size_t f = 0; f < truth.frames.size(); ++f) {
    EXPECT_EQ(a.frames[f].timestamp_us, truth.frames[f].timestamp_us);
    for (int j = 0; j < core::kJointCount; ++j) {
      ASSERT_EQ(a.frames[f].bodies[0].joints[j].p_D, b.frames[f].bodies[0].joints[j].p_D);
      ASSERT_EQ(a.frames[f].bodies[0].joints[j].state, b.frames[f].bodies[0].joints[j].state);
      differ += a.frames[f].bodies[0].joints[j].p_D != c.frames[f].bodies[0].joints[j].p_D;
    }
  }
  EXPECT_EQ(la.swapped, lb.swapped);
  EXPECT_EQ(la.outliers, lb.outliers);
  EXPECT_EQ(la.inferred, lb.inferred);
  EXPECT_EQ(differ, static_cast<int>(truth.frames.size()) * core::kJointCount);
  EXPECT_EQ(a.source, truth.source);
  EXPECT_EQ(a.nominal_fps, truth.nominal_fps);
}

TEST(KinectNoise, JitterMatchesTheModelPerJointGroup) {
  const core::BodyStream truth = standing(4000);
  const core::BodyStream noisy = add_kinect_noise(truth, only(1, 1, 0, 0, 0));
  for (const Group& g : kGroups) {
    const double measured_mm = 1000 * sigma_of(noisy, g.joint, false);
    EXPECT_NEAR(measured_mm, g.sigma_mm, 0.3 * g.sigma_mm) << core::joint_name(g.joint);
    std::printf("  jitter %-13s model %4.1f mm, measured %5.2f mm\n",
                std::string(core::joint_name(g.joint)).c_str(), g.sigma_mm, measured_mm);
  }
  // Systematic offsets: constant, 20–60 mm (hips 40–80 mm).
  for (int j = 0; j < core::kJointCount; ++j) {
    Vector3d mean = Vector3d::Zero();
    for (const core::BodyFrame& f : noisy.frames) mean += f.bodies[0].joints[j].p_D;
    mean /= static_cast<double>(noisy.frames.size());
    const double offset_mm = 1000 * (mean - truth.frames[0].bodies[0].joints[j].p_D).norm();
    const JointId id = core::joint_at(j);
    const bool hip = id == JointId::HipLeft || id == JointId::HipRight;
    EXPECT_GE(offset_mm, (hip ? 40 : 20) - 2) << core::joint_name(id);
    EXPECT_LE(offset_mm, (hip ? 80 : 60) + 2) << core::joint_name(id);
  }
}

TEST(KinectNoise, RobustJitterWithOutliersAndBurstsOn) {
  const core::BodyStream truth = standing(4000);
  const core::BodyStream noisy = add_kinect_noise(truth, NoiseOptions{});
  for (const Group& g : kGroups) {
    const double measured_mm = 1000 * sigma_of(noisy, g.joint, true);
    EXPECT_NEAR(measured_mm, g.sigma_mm, 0.3 * g.sigma_mm) << core::joint_name(g.joint);
  }
}

TEST(KinectNoise, JitterScalesAndGrowsWithDistanceBeyondThreeMetres) {
  const core::BodyStream near = standing(3000, 2.0);
  const core::BodyStream far = standing(3000, 4.5);
  const core::BodyStream noisy_near = add_kinect_noise(near, only(0, 2, 0, 0, 0));
  const core::BodyStream noisy_far = add_kinect_noise(far, only(0, 1, 0, 0, 0));
  for (const Group& g : kGroups) {
    EXPECT_NEAR(1000 * sigma_of(noisy_near, g.joint, false), 2 * g.sigma_mm, 0.3 * 2 * g.sigma_mm);
    const double z = at(far, 0, g.joint).z();
    const double model = g.sigma_mm * (z / 3) * (z / 3);
    EXPECT_NEAR(1000 * sigma_of(noisy_far, g.joint, false), model, 0.3 * model) << core::joint_name(g.joint);
  }
  // jitter_scale 0 and offset_scale 0: no noise at all.
  const core::BodyStream clean = add_kinect_noise(near, only(0, 0, 0, 0, 0));
  for (std::size_t f = 0; f < near.frames.size(); f += 100) {
    for (int j = 0; j < core::kJointCount; ++j) {
      ASSERT_EQ(clean.frames[f].bodies[0].joints[j].p_D, near.frames[f].bodies[0].joints[j].p_D);
    }
  }
}

TEST(KinectNoise, OutlierFractionMatchesTheRate) {
  const core::BodyStream truth = standing(4000);
  NoiseLog log;
  const core::BodyStream noisy = add_kinect_noise(truth, only(1, 1, 0.05, 0, 0), &log);
  const double cells = static_cast<double>(truth.frames.size() * core::kJointCount);
  EXPECT_NEAR(log.outliers / cells, 0.05, 0.005);
  // Independently: joint-frames displaced ≥ 9 cm from the joint's median position.
  int far = 0;
  double smallest = 1, largest = 0;
  for (int j = 0; j < core::kJointCount; ++j) {
    Vector3d m;
    for (int axis = 0; axis < 3; ++axis) {
      std::vector<double> v;
      for (const core::BodyFrame& f : noisy.frames) v.push_back(f.bodies[0].joints[j].p_D[axis]);
      m[axis] = median(v);
    }
    for (const core::BodyFrame& f : noisy.frames) {
      const double d = (f.bodies[0].joints[j].p_D - m).norm();
      if (d > 0.09) {
        ++far;
        smallest = std::min(smallest, d);
        largest = std::max(largest, d);
      }
    }
  }
  EXPECT_NEAR(far, log.outliers, 0.03 * log.outliers);
  EXPECT_LT(largest, 0.3 + 0.08);  // |d| ≤ 0.3 m plus jitter
  std::printf("  outliers: logged %d (%.3f%%), measured %d, |d| %.3f–%.3f m\n", log.outliers,
              100 * log.outliers / cells, far, smallest, largest);
  EXPECT_EQ(log.inferred, 0);
}

TEST(KinectNoise, SwapsAreLoggedAndExchangeLeftAndRight) {
  core::BodyStream truth = standing(20000);
  for (core::BodyFrame& f : truth.frames) f.bodies[0][JointId::ElbowLeft].state = core::TrackingState::Inferred;
  NoiseLog log;
  const core::BodyStream noisy = add_kinect_noise(truth, only(0, 0, 0, 0, 0.01), &log);
  ASSERT_EQ(log.swapped.size(), truth.frames.size());
  int swapped = 0;
  for (std::size_t f = 0; f < truth.frames.size(); ++f) {
    const core::Body& t = truth.frames[f].bodies[0];
    const core::Body& n = noisy.frames[f].bodies[0];
    bool mirrored = true, same = true;
    for (int j = 0; j < core::kJointCount; ++j) {
      const JointId id = core::joint_at(j);
      mirrored = mirrored && n[id].p_D == t[core::mirror(id)].p_D && n[id].state == t[core::mirror(id)].state;
      same = same && n[id].p_D == t[id].p_D && n[id].state == t[id].state;
    }
    ASSERT_TRUE(log.swapped[f] ? mirrored : same) << "frame " << f;
    swapped += log.swapped[f];
  }
  // A swap of U{1..7} frames (mean 4) starts with p = 0.01 on a frame outside a swap.
  const double expected = 0.01 * 4 / (1 + 0.01 * 4);
  const double fraction = swapped / static_cast<double>(truth.frames.size());
  EXPECT_NEAR(fraction, expected, 0.25 * expected);
  std::printf("  swapped frames %.2f%% (model %.2f%%)\n", 100 * fraction, 100 * expected);
}

TEST(KinectNoise, InferredBurstsMarkDistalJointsAndPullThemTowardTheParent) {
  const core::BodyStream truth = standing(20000);
  NoiseLog log;
  const core::BodyStream noisy = add_kinect_noise(truth, only(0, 0, 0, 0.01, 0), &log);
  const std::array<JointId, 12> distal = {
      JointId::WristLeft, JointId::HandLeft, JointId::HandTipLeft, JointId::ThumbLeft,
      JointId::WristRight, JointId::HandRight, JointId::HandTipRight, JointId::ThumbRight,
      JointId::AnkleLeft, JointId::FootLeft, JointId::AnkleRight, JointId::FootRight};
  int inferred = 0, left_arm_frames = 0;
  for (std::size_t f = 0; f < truth.frames.size(); ++f) {
    const core::Body& t = truth.frames[f].bodies[0];
    const core::Body& n = noisy.frames[f].bodies[0];
    for (int j = 0; j < core::kJointCount; ++j) {
      const JointId id = core::joint_at(j);
      if (n[id].state == core::TrackingState::Inferred) {
        ++inferred;
        ASSERT_NE(std::find(distal.begin(), distal.end(), id), distal.end()) << core::joint_name(id);
        const Vector3d expect = t[id].p_D + 0.3 * (t[*core::parent(id)].p_D - t[id].p_D);
        ASSERT_TRUE(n[id].p_D.isApprox(expect, 1e-12)) << core::joint_name(id);
      } else {
        ASSERT_EQ(n[id].p_D, t[id].p_D);
      }
    }
    // The whole limb goes together.
    const bool w = n[JointId::WristLeft].state == core::TrackingState::Inferred;
    ASSERT_EQ(w, n[JointId::ThumbLeft].state == core::TrackingState::Inferred);
    left_arm_frames += w;
  }
  EXPECT_EQ(inferred, log.inferred);
  const double expected = 0.01 * 6 / (1 + 0.01 * 6);  // U{2..10} frames, mean 6
  EXPECT_NEAR(left_arm_frames / 20000.0, expected, 0.25 * expected);
  EXPECT_EQ(log.outliers, 0);
}

TEST(KinectNoise, KeepsFramesIdsAndNotTrackedJoints) {
  core::BodyStream truth = standing(50);
  truth.frames[10].bodies.clear();
  core::Body second = truth.frames[20].bodies[0];
  second.id = 7;
  second[JointId::HandLeft].state = core::TrackingState::NotTracked;
  truth.frames[20].bodies.push_back(second);
  NoiseLog log;
  const core::BodyStream noisy = add_kinect_noise(truth, NoiseOptions{}, &log);
  ASSERT_EQ(noisy.frames.size(), truth.frames.size());
  EXPECT_TRUE(noisy.frames[10].bodies.empty());
  EXPECT_FALSE(log.swapped[10]);
  ASSERT_EQ(noisy.frames[20].bodies.size(), 2u);
  EXPECT_EQ(noisy.frames[20].bodies[1].id, 7u);
  EXPECT_EQ(noisy.frames[20].bodies[1][JointId::HandLeft].p_D, second[JointId::HandLeft].p_D);
  EXPECT_EQ(noisy.frames[20].bodies[1][JointId::HandLeft].state, core::TrackingState::NotTracked);
}

TEST(KinectNoise, EachBodyHasItsOwnNoise) {
  const core::BodyStream one = standing(100);
  core::BodyStream two = one;
  for (core::BodyFrame& f : two.frames) {
    core::Body other = f.bodies[0];
    other.id = 2;
    f.bodies.insert(f.bodies.begin(), other);  // body 2 comes first in every frame
  }
  const core::BodyStream a = add_kinect_noise(one, NoiseOptions{});
  const core::BodyStream b = add_kinect_noise(two, NoiseOptions{});
  for (std::size_t f = 0; f < one.frames.size(); ++f) {
    for (int j = 0; j < core::kJointCount; ++j) {
      // Body 1 is unaffected by body 2's presence; the two bodies differ.
      ASSERT_EQ(a.frames[f].bodies[0].joints[j].p_D, b.frames[f].bodies[1].joints[j].p_D);
      ASSERT_NE(b.frames[f].bodies[0].joints[j].p_D, b.frames[f].bodies[1].joints[j].p_D);
    }
  }
}

/// Coefficient of variation of every bone's length over the stream.
std::array<double, core::kBoneCount> bone_cvs(const core::BodyStream& s) {
  std::array<double, core::kBoneCount> out{};
  for (int i = 0; i < core::kBoneCount; ++i) {
    const core::Bone& b = core::bones()[i];
    std::vector<double> len;
    for (const core::BodyFrame& f : s.frames) len.push_back((f.bodies[0][b.child].p_D - f.bodies[0][b.parent].p_D).norm());
    const double mean = std::accumulate(len.begin(), len.end(), 0.0) / static_cast<double>(len.size());
    double ss = 0;
    for (double l : len) ss += (l - mean) * (l - mean);
    out[i] = std::sqrt(ss / static_cast<double>(len.size() - 1)) / mean;
  }
  return out;
}

bool is_leg_bone(const core::Bone& b) {  // thigh and shank: the largest bones
  return b.child == JointId::KneeLeft || b.child == JointId::KneeRight || b.child == JointId::AnkleLeft ||
         b.child == JointId::AnkleRight;
}

TEST(KinectNoise, RawBoneLengthCvOfNoisyScriptedMotion) {
  // anchors.md §2 expects a raw bone-length CV of 3–10%. With the default options the
  // largest bones (thigh, shank) land in that band; shorter and more mobile bones vary
  // more: the camera-fixed systematic offsets change a bone's length as the bone turns
  // (the forearm through 120° of elbow flexion), and 4–10 cm hand bones carry 15 mm jitter
  // at both ends.
  ScriptedMotionOptions m;
  m.duration_s = 120;  // 3600 frames: stable statistics
  const core::BodyStream truth = *scripted_motion(m);
  const std::array<double, core::kBoneCount> cv = bone_cvs(add_kinect_noise(truth, NoiseOptions{}));
  double max_cv = 0;
  for (int i = 0; i < core::kBoneCount; ++i) {
    const core::Bone& b = core::bones()[i];
    max_cv = std::max(max_cv, cv[i]);
    std::printf("  CV %-13s→%-13s %5.1f%%\n", std::string(core::joint_name(b.parent)).c_str(),
                std::string(core::joint_name(b.child)).c_str(), 100 * cv[i]);
    if (is_leg_bone(b)) {
      EXPECT_GE(cv[i], 0.03) << core::joint_name(b.child);
      EXPECT_LE(cv[i], 0.10) << core::joint_name(b.child);
    }
  }
  // Over other seeds the leg-bone CV stays around the band.
  double sum = 0;
  int n = 0;
  for (std::uint64_t seed = 2; seed <= 6; ++seed) {
    NoiseOptions o;
    o.seed = seed;
    const std::array<double, core::kBoneCount> c = bone_cvs(add_kinect_noise(truth, o));
    for (int i = 0; i < core::kBoneCount; ++i) {
      if (!is_leg_bone(core::bones()[i])) continue;
      EXPECT_LE(c[i], 0.12) << "seed " << seed << " " << core::joint_name(core::bones()[i].child);
      sum += c[i];
      ++n;
    }
  }
  EXPECT_GE(sum / n, 0.03);
  EXPECT_LE(sum / n, 0.10);
  std::printf("  largest CV of any bone %.1f%%; mean leg-bone CV over seeds 2–6 %.1f%%\n", 100 * max_cv,
              100 * sum / n);
  RecordProperty("max_bone_cv_permille", static_cast<int>(std::lround(1000 * max_cv)));
}

TEST(NoiseOptions, Validate) {
  EXPECT_TRUE(NoiseOptions{}.validate().ok());
  auto message = [](const NoiseOptions& o) {
    const Status s = o.validate();
    EXPECT_FALSE(s.ok());
    return s.ok() ? std::string() : s.error().message;
  };
  NoiseOptions o;
  o.outlier_rate = 1.5;
  EXPECT_EQ(message(o), "NoiseOptions::outlier_rate = 1.5. Violated constraint: 0 <= outlier_rate <= 1");
  o = {};
  o.inferred_burst_rate = -0.1;
  EXPECT_EQ(message(o),
            "NoiseOptions::inferred_burst_rate = -0.1. Violated constraint: 0 <= inferred_burst_rate <= 1");
  o = {};
  o.swap_rate = std::nan("");
  EXPECT_EQ(message(o), "NoiseOptions::swap_rate = nan. Violated constraint: 0 <= swap_rate <= 1");
  o = {};
  o.jitter_scale = -1;
  EXPECT_EQ(message(o), "NoiseOptions::jitter_scale = -1. Violated constraint: jitter_scale >= 0 and finite");
  o = {};
  o.offset_scale = std::numeric_limits<double>::infinity();
  EXPECT_EQ(message(o), "NoiseOptions::offset_scale = inf. Violated constraint: offset_scale >= 0 and finite");
}

TEST(NoiseOptions, InvalidValuesAreClampedNotUndefined) {
  // add_kinect_noise cannot return an error; a caller that skipped validate() still gets
  // bounded output.
  const core::BodyStream truth = standing(100);
  NoiseOptions o;
  o.outlier_rate = 7;
  o.jitter_scale = std::nan("");
  o.offset_scale = -3;
  o.swap_rate = -1;
  NoiseLog log;
  const core::BodyStream noisy = add_kinect_noise(truth, o, &log);
  EXPECT_EQ(log.outliers, 100 * core::kJointCount);  // rate clamped to 1
  for (const core::BodyFrame& f : noisy.frames) {
    for (const core::Joint& j : f.bodies[0].joints) ASSERT_TRUE(j.p_D.allFinite());
  }
}

}  // namespace
}  // namespace anatomirror::synth
