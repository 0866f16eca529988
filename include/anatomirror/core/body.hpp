#pragma once
/// \file
/// The Kinect v2 25-joint body topology and the body-tracking frame types.
///
/// Frames and units: positions are `p_D`, metres in Kinect v2 camera space (the depth
/// camera D: right-handed, origin at the depth sensor, +y up, +z away from the sensor,
/// +x toward the sensor's left, i.e. toward the right side of a person facing it).
/// Timestamps are microseconds. Orientations are `q_DJ`, the joint frame J in D.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace anatomirror::core {

/// Kinect v2 SDK `JointType`, in SDK order (the order of NTU RGB+D files).
enum class JointId : int {
  SpineBase = 0,
  SpineMid = 1,
  Neck = 2,
  Head = 3,
  ShoulderLeft = 4,
  ElbowLeft = 5,
  WristLeft = 6,
  HandLeft = 7,
  ShoulderRight = 8,
  ElbowRight = 9,
  WristRight = 10,
  HandRight = 11,
  HipLeft = 12,
  KneeLeft = 13,
  AnkleLeft = 14,
  FootLeft = 15,
  HipRight = 16,
  KneeRight = 17,
  AnkleRight = 18,
  FootRight = 19,
  SpineShoulder = 20,
  HandTipLeft = 21,
  ThumbLeft = 22,
  HandTipRight = 23,
  ThumbRight = 24,
};

inline constexpr int kJointCount = 25;

constexpr int index(JointId j) { return static_cast<int>(j); }
constexpr JointId joint_at(int i) { return static_cast<JointId>(i); }

/// SDK name of a joint, e.g. "ShoulderLeft".
std::string_view joint_name(JointId j);
/// Joint from its SDK name; nullopt if unknown.
std::optional<JointId> joint_from_name(std::string_view name);
/// Parent in the SDK hierarchy rooted at SpineBase; nullopt for SpineBase.
std::optional<JointId> parent(JointId j);
/// The joint with left and right exchanged (itself for joints on the mid-line).
JointId mirror(JointId j);
/// Joints in an order where every parent comes before its children (SpineBase first).
const std::array<JointId, kJointCount>& topological_order();

/// A bone: the link from a joint's parent to the joint. There are 24, one per non-root joint.
struct Bone {
  JointId parent;
  JointId child;
};
inline constexpr int kBoneCount = kJointCount - 1;
/// The 24 bones, in topological order of their child joint.
const std::array<Bone, kBoneCount>& bones();

/// Kinect SDK `TrackingState` values (also the NTU file encoding).
enum class TrackingState : std::uint8_t { NotTracked = 0, Inferred = 1, Tracked = 2 };

struct Joint {
  Eigen::Vector3d p_D = Eigen::Vector3d::Zero();                  ///< position, m, camera space
  Eigen::Quaterniond q_DJ = Eigen::Quaterniond::Identity();       ///< orientation; identity if unknown
  TrackingState state = TrackingState::NotTracked;
};

/// One tracked person in one frame.
struct Body {
  std::uint64_t id = 0;  ///< tracking id, stable while the sensor keeps the person
  std::array<Joint, kJointCount> joints{};

  Joint& operator[](JointId j) { return joints[index(j)]; }
  const Joint& operator[](JointId j) const { return joints[index(j)]; }
};

/// All bodies seen at one instant.
struct BodyFrame {
  std::int64_t timestamp_us = 0;
  std::vector<Body> bodies;  ///< may be empty: a frame with nobody in view
};

/// A recorded or synthesised body-tracking stream.
struct BodyStream {
  std::vector<BodyFrame> frames;
  std::string source;          ///< where it came from, e.g. file path and format
  double nominal_fps = 30.0;   ///< sensor rate the timestamps follow
};

/// Position of every joint of a body, m, camera space (convenience for numeric code).
using JointPositions = std::array<Eigen::Vector3d, kJointCount>;
JointPositions positions_of(const Body& body);

}  // namespace anatomirror::core
