#include "anatomirror/calibrate/poses.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

namespace anatomirror::calibrate {

using core::JointId;
using Eigen::Vector3d;

std::string pose_label(CalibrationPose pose) {
  switch (pose) {
    case CalibrationPose::TPose: return "T-pose";
    case CalibrationPose::ElbowFlexion: return "elbow flexion";
    case CalibrationPose::KneeFlexionLeft: return "left knee flexion";
    case CalibrationPose::KneeFlexionRight: return "right knee flexion";
  }
  return "?";
}

std::string pose_key(CalibrationPose pose) {
  switch (pose) {
    case CalibrationPose::TPose: return "t_pose";
    case CalibrationPose::ElbowFlexion: return "elbow_flexion";
    case CalibrationPose::KneeFlexionLeft: return "knee_flexion_left";
    case CalibrationPose::KneeFlexionRight: return "knee_flexion_right";
  }
  return "?";
}

namespace {

const core::Body* find_body(const core::BodyFrame& f, std::uint64_t id) {
  for (const auto& b : f.bodies) {
    if (b.id == id) return &b;
  }
  return nullptr;
}

bool usable(const core::Body& b, JointId j) {
  const auto& joint = b[j];
  return joint.state != core::TrackingState::NotTracked && joint.p_D.allFinite();
}

std::optional<Vector3d> direction(const core::Body& b, JointId from, JointId to) {
  if (!usable(b, from) || !usable(b, to)) return std::nullopt;
  const Vector3d d = b[to].p_D - b[from].p_D;
  const double n = d.norm();
  if (!(n > 1e-4)) return std::nullopt;
  return d / n;
}

double angle(const Vector3d& a, const Vector3d& b) { return std::acos(std::clamp(a.dot(b), -1.0, 1.0)); }

/// The pose body `b` is in (not yet whether it is still), or -1.
int classify(const core::Body& b, const PoseOptions& o) {
  const Vector3d up = Vector3d::UnitY();
  auto arm = [&](JointId shoulder, JointId elbow, JointId wrist, double side_sign) -> int {
    const auto ua = direction(b, shoulder, elbow), fa = direction(b, elbow, wrist);
    if (!ua || !fa) return -1;
    const bool lateral = std::abs(std::asin(std::clamp(ua->y(), -1.0, 1.0))) < o.horizontal_tolerance_rad &&
                         side_sign * ua->x() > std::cos(o.horizontal_tolerance_rad + 0.35);
    if (!lateral) return -1;
    if (angle(*ua, *fa) < o.straight_tolerance_rad) return 0;  // extended: T
    if (angle(*fa, up) < o.up_tolerance_rad) return 1;         // forearm up: elbow flexion
    return -1;
  };
  // Camera x points to the right of a subject who faces the sensor (track/skeleton_model.hpp):
  // the right arm abducted points to +x, the left to -x.
  const int left = arm(JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft, -1.0);
  const int right = arm(JointId::ShoulderRight, JointId::ElbowRight, JointId::WristRight, 1.0);
  if (left >= 0 && left == right) return left == 0 ? static_cast<int>(CalibrationPose::TPose)
                                                   : static_cast<int>(CalibrationPose::ElbowFlexion);
  auto knee_flexed = [&](JointId hip, JointId knee, JointId ankle) -> std::optional<bool> {
    const auto th = direction(b, hip, knee), sh = direction(b, knee, ankle);
    if (!th || !sh) return std::nullopt;
    return angle(*th, *sh) > o.knee_flexion_min_rad;
  };
  const auto kl = knee_flexed(JointId::HipLeft, JointId::KneeLeft, JointId::AnkleLeft);
  const auto kr = knee_flexed(JointId::HipRight, JointId::KneeRight, JointId::AnkleRight);
  if (kl && kr && *kl != *kr) {
    return static_cast<int>(*kl ? CalibrationPose::KneeFlexionLeft : CalibrationPose::KneeFlexionRight);
  }
  return -1;
}

}  // namespace

PoseDetection detect_poses(const core::BodyStream& stream, std::uint64_t body_id, const PoseOptions& o) {
  PoseDetection d;
  d.min_hold_s = o.min_hold_s;
  const std::size_t n = stream.frames.size();
  d.pose_of_frame.assign(n, -1);
  std::vector<int> pose(n, -1);
  std::vector<bool> still(n, false);
  std::vector<const core::Body*> body(n, nullptr);
  for (std::size_t i = 0; i < n; ++i) {
    body[i] = find_body(stream.frames[i], body_id);
    if (body[i]) pose[i] = classify(*body[i], o);
  }
  // Still: the wrists and ankles, each the per-axis median of the 5 frames before and of the 5
  // after (the Kinect's jitter and outliers are several cm per frame at the hands), moved less
  // than still_speed over the time between them.
  constexpr int kHalf = 5;
  auto window_median = [&](std::size_t from, std::size_t to, JointId j, Vector3d& out) {
    std::array<std::vector<double>, 3> axis;
    for (std::size_t k = from; k < to; ++k) {
      if (!body[k] || !usable(*body[k], j)) continue;
      for (int c = 0; c < 3; ++c) axis[c].push_back((*body[k])[j].p_D[c]);
    }
    if (axis[0].size() < kHalf / 2) return false;
    for (int c = 0; c < 3; ++c) {
      auto mid = axis[c].begin() + static_cast<std::ptrdiff_t>(axis[c].size() / 2);
      std::nth_element(axis[c].begin(), mid, axis[c].end());
      out[c] = *mid;
    }
    return true;
  };
  for (std::size_t i = kHalf; i + kHalf < n; ++i) {
    if (!body[i]) continue;
    const double dt = static_cast<double>(stream.frames[i + kHalf].timestamp_us - stream.frames[i - kHalf].timestamp_us) *
                      1e-6 * static_cast<double>(kHalf + 1) / static_cast<double>(2 * kHalf);
    if (!(dt > 0)) continue;
    bool ok = true;
    for (JointId j : {JointId::WristLeft, JointId::WristRight, JointId::AnkleLeft, JointId::AnkleRight}) {
      Vector3d before, after;
      if (!window_median(i - kHalf, i, j, before) || !window_median(i + 1, i + 1 + kHalf, j, after)) continue;
      if ((after - before).norm() / dt >= o.still_speed_mps) ok = false;
    }
    still[i] = ok;
  }
  // Runs of one pose held still. A single noisy frame (an outlier, a flicker of the
  // classification) does not end a run: gaps of up to 5 frames are bridged.
  const double fps = stream.nominal_fps > 0 ? stream.nominal_fps : 30.0;
  std::size_t i = 0;
  while (i < n) {
    if (pose[i] < 0 || !still[i]) {
      ++i;
      continue;
    }
    const int p = pose[i];
    std::size_t last = i, j = i + 1, gap = 0;
    for (; j < n; ++j) {
      if (pose[j] == p && still[j]) {
        last = j;
        gap = 0;
      } else if (++gap > 5) {
        break;
      }
    }
    const double seconds = static_cast<double>(last - i + 1) / fps;
    if (seconds > d.longest_s[p]) {
      d.longest_s[p] = seconds;
      d.longest_first[p] = i;
    }
    if (seconds >= o.min_hold_s) {
      d.holds.push_back({static_cast<CalibrationPose>(p), i, last, seconds});
      for (std::size_t k = i; k <= last; ++k) d.pose_of_frame[k] = p;
    }
    i = last + 1;
  }
  return d;
}

std::vector<std::string> PoseDetection::problems() const {
  std::vector<std::string> out;
  for (int p = 0; p < kCalibrationPoseCount; ++p) {
    if (longest_s[p] >= min_hold_s) continue;
    char buf[256];
    if (longest_s[p] <= 0) {
      std::snprintf(buf, sizeof buf, "no %s was found", pose_label(static_cast<CalibrationPose>(p)).c_str());
    } else {
      std::snprintf(buf, sizeof buf, "the %s was held still for %.1f s only (from frame %zu); hold it for %.1f s",
                    pose_label(static_cast<CalibrationPose>(p)).c_str(), longest_s[p], longest_first[p], min_hold_s);
    }
    out.emplace_back(buf);
  }
  return out;
}

}  // namespace anatomirror::calibrate
