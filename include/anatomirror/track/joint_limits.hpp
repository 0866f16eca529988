#pragma once
/// \file
/// Anatomical joint DOFs and range-of-motion limits, kept as data with units and sources
/// (paper §3.2; ../shared/reference/anchors.md §4). Checked once when built (validate()).
///
/// Parametrisation: each segment's rotation relative to its parent segment, q = swing · twist,
/// with the twist about the segment's rest bone direction r (frame: the parent segment,
/// see track/pose.hpp) and the swing written as a rotation vector s ⟂ r with components
/// s1 = s·a1 about the joint's first axis a1 (always the body's lateral x axis: flexion or
/// extension) and s2 = s·a2 about a2 = r × a1 (abduction, deviation or lateral bending).
/// A swing–twist split, not Euler angles, because Euler angles lock at 90° shoulder abduction
/// (the calibration T-pose of paper §2.1, Fig. 2a).
///
/// Ranges are written for the RIGHT side in degrees, signed about the axes above for a
/// subject in the rest pose (anatomical position facing the sensor: x toward the subject's
/// right, y up, z toward the subject's back). Left-side ranges are their mirror image
/// (s2 and twist negate), made by mirrored().

#include <array>
#include <optional>
#include <string>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::track {

/// How a joint may move.
enum class JointDof {
  Free,    ///< not constrained (the root)
  Hinge,   ///< 1 DOF swing about a1; s2 held to its (small) range, 0 for a strict hinge; optional twist range
  Swing2,  ///< 2 DOF swing inside an elliptic region; twist locked to 0
  Ball,    ///< 2 DOF swing inside an elliptic region plus twist in a range
};

/// A closed interval in degrees.
struct RangeDeg {
  double lo = 0.0;
  double hi = 0.0;
  bool contains(double v, double tol = 0.0) const { return v >= lo - tol && v <= hi + tol; }
};

/// The limits of the rotation of the segment that starts at `joint` relative to its parent
/// segment (e.g. `ShoulderRight` limits the upper arm relative to the thorax).
struct JointLimit {
  core::JointId joint = core::JointId::SpineBase;
  JointDof dof = JointDof::Free;
  RangeDeg s1{-180, 180};     ///< swing about a1 (lateral axis), deg
  RangeDeg s2{-180, 180};     ///< swing about a2 = r × a1, deg
  RangeDeg twist{-180, 180};  ///< twist about the bone, deg
  std::string motion;         ///< what s1/s2/twist are anatomically, e.g. "flexion+/extension-"
  std::string source;         ///< where the numbers come from ([V]/[R]/[E] as in anchors.md)
};

/// The per-joint limits of the 25-joint skeleton, indexed by JointId.
class JointLimits {
 public:
  /// Builds from limits for the right side and mid-line; left ones are mirrored.
  /// Fails when a range is empty or excludes 0 (the rest pose must be valid).
  static Result<JointLimits> from_right_side(const std::array<std::optional<JointLimit>, core::kJointCount>& right_and_mid);

  const JointLimit& operator[](core::JointId j) const { return limits_[core::index(j)]; }
  const std::array<JointLimit, core::kJointCount>& all() const { return limits_; }

 private:
  std::array<JointLimit, core::kJointCount> limits_{};
};

/// The mirror image of a right-side limit for the left side.
JointLimit mirrored(const JointLimit& right, core::JointId left_joint);

/// The default limits (anchors.md §4: AAOS / Norkin & White for the upper limb; lower limb
/// and spine from the literature; [E] estimates where the 25-joint skeleton needs a range the
/// table lacks). Always valid.
const JointLimits& default_joint_limits();

/// Where a rotation sits in a joint's parametrisation, degrees.
struct JointAngles {
  double s1_deg = 0.0;
  double s2_deg = 0.0;
  double twist_deg = 0.0;
};

/// True when `angles` violate `limit` by more than `tol_deg` (elliptic swing test for
/// Swing2/Ball: (s1/ρ1)² + (s2/ρ2)² ≤ 1 with ρ the range end on each side).
bool violates(const JointLimit& limit, const JointAngles& angles, double tol_deg = 1e-3);

/// The closest valid angles under the parametrisation: a hinge drops s2 and clamps s1; an
/// elliptic swing region is entered by radial projection in swing-vector space; the twist is
/// clamped. Identity when already valid.
JointAngles clamp_to_limit(const JointLimit& limit, const JointAngles& angles);

}  // namespace anatomirror::track
