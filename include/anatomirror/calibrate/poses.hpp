#pragma once
/// \file
/// The calibration poses of paper §2.1 found in a body stream: the T-pose (arms abducted 90°),
/// the elbow flexion (from the T-pose, forearms up) and the knee flexion (each knee in turn).
/// The user holds each for a moment; a pose counts when it is held still for `min_hold_s`.
///
/// Classification is per frame from the raw skeleton (camera frame D, +y up): the directions of
/// the upper arms, forearms, thighs and shanks against the vertical and against each other.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "anatomirror/core/body.hpp"

namespace anatomirror::calibrate {

enum class CalibrationPose : std::uint8_t { TPose = 0, ElbowFlexion = 1, KneeFlexionLeft = 2, KneeFlexionRight = 3 };
inline constexpr int kCalibrationPoseCount = 4;
/// "T-pose", "elbow flexion", "left knee flexion", "right knee flexion".
std::string pose_label(CalibrationPose pose);
/// "t_pose", "elbow_flexion", "knee_flexion_left", "knee_flexion_right" (report keys).
std::string pose_key(CalibrationPose pose);

struct PoseOptions {
  /// A limb is "horizontal" when its direction is within this angle of the horizontal plane, rad.
  double horizontal_tolerance_rad = 25.0 * 3.14159265358979 / 180.0;
  /// The forearm is "up" when within this angle of +y, rad.
  double up_tolerance_rad = 35.0 * 3.14159265358979 / 180.0;
  /// A knee is flexed when thigh and shank are this far from straight, rad.
  double knee_flexion_min_rad = 50.0 * 3.14159265358979 / 180.0;
  /// A limb counts as extended when within this angle of straight, rad.
  double straight_tolerance_rad = 30.0 * 3.14159265358979 / 180.0;
  /// Still: the fastest of the wrists and ankles (median over 5 frames) moves less than this, m/s.
  double still_speed_mps = 0.5;
  /// A pose counts when held still this long, s.
  double min_hold_s = 1.0;
};

/// One stretch of consecutive frames in one pose, held still.
struct PoseHold {
  CalibrationPose pose = CalibrationPose::TPose;
  std::size_t first = 0, last = 0;  ///< frame indices in the stream, inclusive
  double seconds = 0.0;
};

struct PoseDetection {
  /// Per stream frame: the pose held still there, or -1.
  std::vector<int> pose_of_frame;
  /// Holds of at least min_hold_s, in stream order.
  std::vector<PoseHold> holds;
  /// Per pose: the longest still stretch seen (s), also below min_hold_s.
  std::array<double, kCalibrationPoseCount> longest_s{};
  /// Per pose: where that longest stretch starts (frame index), when longest_s > 0.
  std::array<std::size_t, kCalibrationPoseCount> longest_first{};
  double min_hold_s = 1.0;

  bool found(CalibrationPose p) const { return longest_s[static_cast<int>(p)] >= min_hold_s; }
  /// One sentence per pose that is missing or held too briefly ("no elbow flexion was held
  /// still for 1.0 s (the longest was 0.4 s, from frame 212)"); empty when all were found.
  std::vector<std::string> problems() const;
};

/// Classifies every frame of body `body_id` in `stream` and finds the holds.
PoseDetection detect_poses(const core::BodyStream& stream, std::uint64_t body_id, const PoseOptions& options = {});

}  // namespace anatomirror::calibrate
