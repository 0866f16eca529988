#pragma once
/// \file
/// The fixed-length hierarchical skeleton of paper §3.1: per bone a length (m) and a rest
/// direction (unit, in the parent segment's frame), from the spine base to the leaves.
///
/// Segment frames: the segment that starts at joint j carries the bones to j's children.
/// In the rest pose (anatomical position, facing the sensor) every segment frame equals the
/// camera axes: x toward the subject's right, y up, z toward the subject's back. Limb rest
/// directions are anatomical (arms and legs hang down, the foot points forward and down, the
/// thumb to the side: palm forward), with the foot's and thumb's angles measured from the stream;
/// the offsets of the hips (pelvis frame: spine link and hip line), shoulders and neck
/// (thorax frame: shoulder line and upper spine link) are measured
/// from the stream, because the Kinect places them differently from the anatomy.

#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::track {

struct SkeletonModel {
  /// Length of the bone ending at each joint (m); 0 for the root.
  std::array<double, core::kJointCount> length_m{};
  /// Unit rest direction of the bone ending at each joint, in its parent segment's frame.
  std::array<Eigen::Vector3d, core::kJointCount> rest_dir{};
  /// Frames that contributed to the estimate (0 when given, not estimated).
  int frames_used = 0;

  /// Rest offset of joint j from its parent, m, parent segment frame.
  Eigen::Vector3d rest_offset(core::JointId j) const {
    return length_m[core::index(j)] * rest_dir[core::index(j)];
  }
  /// Fails when a length is not finite and positive or a direction is not unit.
  Status validate() const;
};

/// Anatomical rest directions with the given lengths; the hip, shoulder and neck offsets
/// default to a symmetric, typical Kinect layout. Used for given (calibrated) lengths.
SkeletonModel model_from_lengths(const std::array<double, core::kJointCount>& length_m);

/// Robust estimate from a stream (paper §2.1): per bone the median length over frames where
/// both ends are Tracked (Inferred ends are used only if a bone has fewer than
/// `min_frames` such frames); left and right averaged; hip, shoulder and neck offsets the
/// median in the pelvis and thorax frames, per side; the shank–foot and
/// hand-tip–thumb angles the median over the stream.
/// `body_id` selects the body; fails when it has fewer than `min_frames` usable frames.
Result<SkeletonModel> estimate_skeleton_model(const core::BodyStream& stream, std::uint64_t body_id,
                                              int min_frames = 5);

}  // namespace anatomirror::track
