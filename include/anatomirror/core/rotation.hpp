#pragma once
/// \file
/// Rotation helpers shared by tracking, metrics and (later) skinning. Quaternions are
/// Eigen's (w, x, y, z) with active rotations; a default-constructed one is *not* the
/// identity in Eigen, so always start from `Quaterniond::Identity()`.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace anatomirror::core {

/// Smallest rotation taking direction a to direction b (paper §3.1, Fig. 10b).
/// a, b need not be unit; for opposite directions any 180° rotation about an axis ⟂ a.
/// Identity when either is (near) zero.
Eigen::Quaterniond minimal_rotation(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

/// Rotation of `angle_rad` about the unit `axis`.
Eigen::Quaterniond axis_angle(const Eigen::Vector3d& axis, double angle_rad);

/// Rotation vector (axis × angle, rad, angle in [0, π]) of q.
Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q);
/// Rotation from a rotation vector (axis × angle, rad).
Eigen::Quaterniond from_rotation_vector(const Eigen::Vector3d& v);

/// Swing–twist decomposition about unit axis u: q = swing · twist, twist a rotation about u
/// by `twist_rad` ∈ (−π, π], swing with its axis ⟂ u.
struct SwingTwist {
  Eigen::Quaterniond swing = Eigen::Quaterniond::Identity();
  double twist_rad = 0.0;
};
SwingTwist swing_twist(const Eigen::Quaterniond& q, const Eigen::Vector3d& u);

/// Orthonormal frame (columns e1, e2, e3) from a primary direction a and a secondary b:
/// e1 = â, e2 = the part of b ⟂ a, normalised, e3 = e1 × e2. Returns false when a or the
/// part of b ⟂ a is shorter than `min_norm` (the frame is then undefined).
bool frame_from_two(const Eigen::Vector3d& a, const Eigen::Vector3d& b, Eigen::Matrix3d* frame,
                    double min_norm = 1e-6);

/// Angle between two rotations, rad, in [0, π] (sign-aware: q and −q are equal).
double angular_distance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

/// Wraps an angle to (−π, π].
double wrap_pi(double angle_rad);

}  // namespace anatomirror::core
