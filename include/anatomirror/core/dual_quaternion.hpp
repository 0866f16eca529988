#pragma once
/// \file
/// Unit dual quaternions for rigid transforms and dual-quaternion skinning (Kavan, Collins,
/// Žára, O'Sullivan, "Geometric skinning with approximate dual quaternion blending", ACM TOG
/// 2008). The CPU reference that the renderer's skinning shaders are tested against.
///
/// A default-constructed DualQuaternion is the identity (real = 1, dual = 0): SOFA's all-zero
/// default is the trap named in ../shared/STYLE.md.

#include <span>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace anatomirror::core {

struct DualQuaternion {
  Eigen::Quaterniond real = Eigen::Quaterniond::Identity();  ///< rotation q
  Eigen::Quaterniond dual = Eigen::Quaterniond(0, 0, 0, 0);  ///< ½ t q

  /// The rigid transform p ↦ R p + t with R from unit `rotation`, t in metres.
  static DualQuaternion from_rotation_translation(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& t);
  static DualQuaternion from_isometry(const Eigen::Isometry3d& X);

  Eigen::Quaterniond rotation() const;
  Eigen::Vector3d translation() const;
  Eigen::Isometry3d to_isometry() const;
  /// Applies the (unit) transform to a point.
  Eigen::Vector3d transform_point(const Eigen::Vector3d& p) const;
  /// Composition: (a * b) applies b first, then a.
  DualQuaternion operator*(const DualQuaternion& b) const;
};

/// Dual-quaternion linear blending (Kavan 2008, DLB): Σ wᵢ·sᵢ·dqᵢ normalised, where sᵢ = ±1
/// flips each dqᵢ into the hemisphere of the first one (the antipodality check: q and −q are
/// the same rotation but blend to different results). Weights need not sum to one; an empty
/// or zero-weight input gives the identity.
DualQuaternion blend(std::span<const DualQuaternion> transforms, std::span<const double> weights);

/// Linear blend skinning of one point: Σ wᵢ (Xᵢ p), the reference the DQS result is compared
/// with (it collapses under twists: the candy-wrapper artefact).
Eigen::Vector3d blend_linear(std::span<const Eigen::Isometry3d> transforms, std::span<const double> weights,
                             const Eigen::Vector3d& p);

}  // namespace anatomirror::core
