#pragma once
/// \file
/// Pose of the hierarchical skeleton from joint positions and back (paper §3.1–3.2).
///
/// `solve_pose` walks from the spine base to the leaves. The root and the segments with
/// several children (pelvis, thorax, hands) take the frame of two directions, the primary exact
/// and the secondary in plane (the thorax: its shoulder line, then the spine link below it). A segment with one child takes
/// the smallest rotation from its rest direction to the observed one (§3.1, Fig. 10), then
/// the twist about its own axis that puts the next joint into the plane of the child's hinge
/// (elbow, knee): this is the "valid axis" correction of §3.2, Fig. 11b.
/// With `constrain`, each local rotation is replaced by the closest one inside its joint's
/// limits (track/joint_limits.hpp) before the children are solved, so they are solved in
/// their constrained parent's frame. `forward_kinematics` rebuilds positions with the fixed
/// bone lengths, so bone lengths are exact by construction.

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "anatomirror/core/body.hpp"
#include "anatomirror/track/joint_limits.hpp"
#include "anatomirror/track/skeleton_model.hpp"

namespace anatomirror::track {

struct Pose {
  Eigen::Vector3d p_root = Eigen::Vector3d::Zero();  ///< SpineBase, m, camera space D
  /// Rotation of each segment relative to its parent segment (root: relative to D).
  std::array<Eigen::Quaterniond, core::kJointCount> q_local;
  /// Rotation of each segment frame in D (leaves: their parent's).
  std::array<Eigen::Quaterniond, core::kJointCount> q_world;
  /// Each joint's angles in its limit's parametrisation (degrees), as observed.
  std::array<JointAngles, core::kJointCount> angles{};
  /// Joints whose observed rotation was outside its limits (before any clamping).
  int violations = 0;

  Pose() {
    q_local.fill(Eigen::Quaterniond::Identity());
    q_world.fill(Eigen::Quaterniond::Identity());
  }
};

struct PoseSolveOptions {
  bool constrain = true;           ///< clamp each joint into its limits (§3.2)
  double twist_preference = 0.05;  ///< with a twist hint: deg of violation that one deg of twist
                                   ///< away from the hint is worth
  double tolerance_deg = 1e-3;     ///< slack when counting violations
  int max_passes = 6;              ///< constrain_pose: solve → FK rounds at most
  /// Twists (deg, per joint) to stay near, e.g. the previous frame's: a tracker's hysteresis.
  /// Without, the reference twist (0; for the thigh the one that points the foot forward).
  const std::array<double, core::kJointCount>* twist_hint = nullptr;
};

/// The pose that reproduces the observed bone directions of `p_D` (25 positions, m, camera
/// space) on `model`, optionally constrained to `limits`. Stateless and deterministic.
Pose solve_pose(const core::JointPositions& p_D, const SkeletonModel& model, const JointLimits& limits,
                const PoseSolveOptions& options = {});

/// The §3.2 constraint as the tracker applies it: solve with constraints (and the twist hint),
/// rebuild positions, and solve them again without hint until nothing is clamped (at most
/// `max_passes` rounds), so that measuring `*out_D` with solve_pose gives the pose returned. `violations` of the result counts
/// the joints outside their limits in the input.
Pose constrain_pose(const core::JointPositions& p_D, const SkeletonModel& model, const JointLimits& limits,
                    const PoseSolveOptions& options, core::JointPositions* out_D);

/// Joint positions (m, camera space) of `pose` on `model`.
core::JointPositions forward_kinematics(const Pose& pose, const SkeletonModel& model);

}  // namespace anatomirror::track
