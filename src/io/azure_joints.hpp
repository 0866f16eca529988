#pragma once
// The one mapping from Azure Kinect Body Tracking's 32 joints (k4abt_joint_id_t) to the
// project's 25 (Kinect v2), shared by the body-tracking CSV reader (azure_reader.cpp) and the
// offline processor's JSON reader (k4abt_json.cpp).
//
// Frames. Azure positions are mm in the depth camera frame A: +x right, +y down, +z forward.
// Kinect v2 camera space D is m with +x toward the sensor's left (a facing person's right),
// +y up, +z forward. So p_D = R_DA · p_A / 1000 with R_DA = diag(−1, −1, 1), a proper
// rotation of 180° about z (no handedness change). Azure LEFT/RIGHT joints are the person's
// own sides, as in Kinect v2, so names map without a left/right swap.
//
// Joints (32 → 25). Kinect v2 joint ← Azure joint:
//   SpineBase ← PELVIS, SpineMid ← SPINE_NAVEL, Neck ← NECK, Head ← HEAD,
//   Shoulder/Elbow/Wrist/Hand/HandTip/Thumb Left|Right ← SHOULDER/ELBOW/WRIST/HAND/HANDTIP/
//   THUMB _LEFT|_RIGHT, Hip/Knee/Ankle/Foot Left|Right ← HIP/KNEE/ANKLE/FOOT _LEFT|_RIGHT,
//   SpineShoulder ← midpoint of CLAVICLE_LEFT and CLAVICLE_RIGHT.
// Kinect v2's SpineShoulder sits on the spine between the shoulders, at the top of the
// sternum, a little above the shoulder line. Azure's clavicle joints sit near the sternal
// ends of the clavicles (here 36 mm either side of the mid-line, 154 mm from the shoulder
// joints), so their midpoint is that point. Measured on the shared recording
// (../shared/data/azure_kinect_vicon, frames with all trunk joints at confidence 2, heights
// along +y as fractions of the pelvis–SpineShoulder distance): the clavicle midpoint lies
// 0.083 above the shoulder midpoint, against 0.088 for SpineShoulder in the NTU files.
// SPINE_CHEST lies 0.26 *below* the shoulder line (it is a mid-thoracic joint), and the
// shoulder midpoint is 0.09 too low. A derived joint's tracking state is the worse of its two
// sources. Unused: SPINE_CHEST, NOSE, EYE_*, EAR_*.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>
#include <string_view>

#include <Eigen/Core>

#include "anatomirror/core/body.hpp"

namespace anatomirror::io::detail {

inline constexpr int kAzureJointCount = 32;

/// The 32 joint names of k4abt_joint_id_t, in SDK order (the order of the offline processor's
/// `joint_names` and of its per-body arrays).
inline constexpr std::array<std::string_view, kAzureJointCount> kAzureJointNames = {
    "PELVIS",        "SPINE_NAVEL",    "SPINE_CHEST",   "NECK",           "CLAVICLE_LEFT",
    "SHOULDER_LEFT", "ELBOW_LEFT",     "WRIST_LEFT",    "HAND_LEFT",      "HANDTIP_LEFT",
    "THUMB_LEFT",    "CLAVICLE_RIGHT", "SHOULDER_RIGHT", "ELBOW_RIGHT",   "WRIST_RIGHT",
    "HAND_RIGHT",    "HANDTIP_RIGHT",  "THUMB_RIGHT",   "HIP_LEFT",       "KNEE_LEFT",
    "ANKLE_LEFT",    "FOOT_LEFT",      "HIP_RIGHT",     "KNEE_RIGHT",     "ANKLE_RIGHT",
    "FOOT_RIGHT",    "HEAD",           "NOSE",          "EYE_LEFT",       "EAR_LEFT",
    "EYE_RIGHT",     "EAR_RIGHT"};

/// SDK index of an Azure joint name; nullopt if it is not one of the 32.
inline std::optional<int> azure_joint_index(std::string_view name) {
  for (int i = 0; i < kAzureJointCount; ++i) {
    if (kAzureJointNames[static_cast<std::size_t>(i)] == name) return i;
  }
  return std::nullopt;
}

/// A Kinect v2 joint and the Azure joint(s) it comes from: `b` empty copies `a`, otherwise
/// the joint is the midpoint of `a` and `b`.
struct AzureSource {
  core::JointId kinect;
  std::string_view a;
  std::string_view b;
};

/// In Kinect v2 SDK order; see the file comment for why SpineShoulder is the clavicle midpoint.
inline constexpr std::array<AzureSource, core::kJointCount> kAzureMapping = {{
    {core::JointId::SpineBase, "PELVIS", ""},
    {core::JointId::SpineMid, "SPINE_NAVEL", ""},
    {core::JointId::Neck, "NECK", ""},
    {core::JointId::Head, "HEAD", ""},
    {core::JointId::ShoulderLeft, "SHOULDER_LEFT", ""},
    {core::JointId::ElbowLeft, "ELBOW_LEFT", ""},
    {core::JointId::WristLeft, "WRIST_LEFT", ""},
    {core::JointId::HandLeft, "HAND_LEFT", ""},
    {core::JointId::ShoulderRight, "SHOULDER_RIGHT", ""},
    {core::JointId::ElbowRight, "ELBOW_RIGHT", ""},
    {core::JointId::WristRight, "WRIST_RIGHT", ""},
    {core::JointId::HandRight, "HAND_RIGHT", ""},
    {core::JointId::HipLeft, "HIP_LEFT", ""},
    {core::JointId::KneeLeft, "KNEE_LEFT", ""},
    {core::JointId::AnkleLeft, "ANKLE_LEFT", ""},
    {core::JointId::FootLeft, "FOOT_LEFT", ""},
    {core::JointId::HipRight, "HIP_RIGHT", ""},
    {core::JointId::KneeRight, "KNEE_RIGHT", ""},
    {core::JointId::AnkleRight, "ANKLE_RIGHT", ""},
    {core::JointId::FootRight, "FOOT_RIGHT", ""},
    {core::JointId::SpineShoulder, "CLAVICLE_LEFT", "CLAVICLE_RIGHT"},
    {core::JointId::HandTipLeft, "HANDTIP_LEFT", ""},
    {core::JointId::ThumbLeft, "THUMB_LEFT", ""},
    {core::JointId::HandTipRight, "HANDTIP_RIGHT", ""},
    {core::JointId::ThumbRight, "THUMB_RIGHT", ""},
}};

/// One Azure joint as read, still in A (mm).
struct AzureJoint {
  Eigen::Vector3d p_A = Eigen::Vector3d::Zero();
  core::TrackingState state = core::TrackingState::NotTracked;
};

inline core::TrackingState worse(core::TrackingState s, core::TrackingState t) {
  return static_cast<std::uint8_t>(s) < static_cast<std::uint8_t>(t) ? s : t;
}

/// p_D (m) of an Azure position p_A (mm): R_DA = diag(−1, −1, 1), see the file comment.
inline Eigen::Vector3d azure_to_kinect(const Eigen::Vector3d& p_A) {
  return Eigen::Vector3d(-p_A.x(), -p_A.y(), p_A.z()) * 1e-3;
}

/// The 25-joint body of Azure joints; `joint(name)` returns the joint read for an Azure name
/// used by kAzureMapping. Orientations stay identity: Azure's joint frames are not Kinect v2's.
template <typename JointOf>
core::Body azure_body(std::uint64_t id, const JointOf& joint) {
  core::Body body;
  body.id = id;
  for (const AzureSource& m : kAzureMapping) {
    const AzureJoint& a = joint(m.a);
    core::Joint& j = body[m.kinect];
    if (m.b.empty()) {
      j.p_D = azure_to_kinect(a.p_A);
      j.state = a.state;
    } else {
      const AzureJoint& b = joint(m.b);
      j.p_D = azure_to_kinect(0.5 * (a.p_A + b.p_A));
      j.state = worse(a.state, b.state);
    }
  }
  return body;
}

/// Azure rates (k4a_fps_t): the one nearest the median frame interval of `frames` (30 when
/// there are fewer than two frames).
inline double azure_nominal_fps(const std::vector<core::BodyFrame>& frames) {
  constexpr std::array<double, 3> kAzureRates = {5.0, 15.0, 30.0};
  if (frames.size() < 2) return kAzureRates.back();
  std::vector<std::int64_t> dt;
  dt.reserve(frames.size() - 1);
  for (std::size_t i = 1; i < frames.size(); ++i) {
    dt.push_back(frames[i].timestamp_us - frames[i - 1].timestamp_us);
  }
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  const double measured = 1e6 / static_cast<double>(dt[dt.size() / 2]);
  return *std::min_element(kAzureRates.begin(), kAzureRates.end(), [&](double a, double b) {
    return std::abs(a - measured) < std::abs(b - measured);
  });
}

}  // namespace anatomirror::io::detail
