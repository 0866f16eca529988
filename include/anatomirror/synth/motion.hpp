#pragma once
/// \file
/// The virtual Kinect's motion library: the poses a synthetic subject performs, as track::Pose
/// sequences on the subject's own skeleton (so the true joints are forward_kinematics of the
/// pose and the true skin is skinned with the same pose). Motions: the calibration poses of
/// paper §2.1 (T-pose, elbow flexion, knee flexion), squat, hand crossing, arm raises, turning
/// to profile and three-quarter, walking in place, sitting, and any BVH clip retargeted to the
/// subject. A session chains motions; each starts and ends in the neutral stance, BVH clips are
/// blended in and out of it. Every pose stays inside track::default_joint_limits().
///
/// Frames: poses are in camera space D (m), the subject standing `distance_m` in front of the
/// sensor, facing it, on a floor `sensor_height_m` below the sensor; feet stay on the floor
/// (the lower ankle at its rest height) unless a motion lifts one.

#include <filesystem>
#include <string>
#include <vector>

#include "anatomirror/core/result.hpp"
#include "anatomirror/track/pose.hpp"
#include "anatomirror/track/skeleton_model.hpp"

namespace anatomirror::synth {

enum class MotionKind {
  Calibration,   ///< TPose, then ElbowFlexion, then KneeFlexion
  TPose,         ///< arms abducted 90°, held 2 s
  ElbowFlexion,  ///< from the T-pose, both elbows flexed 90° (forearms up), held
  KneeFlexion,   ///< each knee flexed in turn, held
  Squat,
  HandCrossing,  ///< hands crossed in front of the chest and belly (self-occlusion)
  ArmRaises,     ///< front and side raises, one arm then both
  TurnProfile,   ///< turn 90° to profile and back
  TurnThreeQuarter,  ///< turn 45° and back, both ways
  WalkInPlace,
  Sitting,       ///< sit down on an (invisible) chair and stand up
  Bvh,           ///< a BVH clip retargeted to the subject
};

struct MotionSpec {
  MotionKind kind = MotionKind::Calibration;
  std::filesystem::path bvh;  ///< for MotionKind::Bvh
};

/// The name used on the command line ("calibration", "t_pose", "elbow_flexion",
/// "knee_flexion", "squat", "hand_crossing", "arm_raises", "turn_profile",
/// "turn_three_quarter", "walk_in_place", "sitting", "bvh").
std::string motion_name(MotionKind kind);

/// Parses a comma-separated list such as "calibration,squat,hand_crossing" or
/// "t_pose,bvh:/path/clip.bvh". Fails on an empty list, an unknown name (listing the known
/// ones) or a bvh: entry without a path.
Result<std::vector<MotionSpec>> parse_motions(const std::string& list);

struct MotionOptions {
  double fps = 30.0;
  double distance_m = 2.5;        ///< spine base this far in front of the sensor (rest stance)
  double sensor_height_m = 0.6;   ///< sensor above the floor
  double root_height_m = 0.95;    ///< spine base above the floor in the rest stance
  double ankle_height_m = 0.08;   ///< ankle joint centres above the floor in the rest stance
  double speed = 1.0;             ///< > 0: 2 plays every motion twice as fast
  Status validate() const;
};

/// A session: one pose per frame at options.fps, with the motion and phase of each frame.
struct PoseTrack {
  double fps = 30.0;
  std::vector<track::Pose> poses;
  /// Per frame: the motion ("t_pose", "squat", …, "bvh:<file name>", "neutral" between).
  std::vector<std::string> motion;
  /// Per frame: true while a calibration pose (t_pose, elbow_flexion, knee_flexion) is held.
  std::vector<bool> held;
};

/// The motions of `specs` in order on `skeleton`, joined by neutral stances. Fails on bad
/// options, an invalid skeleton, or a BVH that cannot be read (with the reader's message).
Result<PoseTrack> make_session(const std::vector<MotionSpec>& specs, const track::SkeletonModel& skeleton,
                               const MotionOptions& options = {});

}  // namespace anatomirror::synth
