#include "anatomirror/core/dual_quaternion.hpp"

#include <cmath>

namespace anatomirror::core {
namespace {

Eigen::Quaterniond add(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::Quaterniond(a.coeffs() + b.coeffs());
}
Eigen::Quaterniond scale(const Eigen::Quaterniond& a, double s) { return Eigen::Quaterniond(a.coeffs() * s); }

}  // namespace

DualQuaternion DualQuaternion::from_rotation_translation(const Eigen::Quaterniond& rotation,
                                                         const Eigen::Vector3d& t) {
  DualQuaternion d;
  d.real = rotation.normalized();
  const Eigen::Quaterniond tq(0, t.x(), t.y(), t.z());
  d.dual = scale(tq * d.real, 0.5);
  return d;
}

DualQuaternion DualQuaternion::from_isometry(const Eigen::Isometry3d& X) {
  return from_rotation_translation(Eigen::Quaterniond(X.rotation()), X.translation());
}

Eigen::Quaterniond DualQuaternion::rotation() const { return real.normalized(); }

Eigen::Vector3d DualQuaternion::translation() const {
  // t = 2 · dual · conj(real) for a unit dual quaternion.
  const Eigen::Quaterniond t = scale(dual * real.conjugate(), 2.0 / real.squaredNorm());
  return t.vec();
}

Eigen::Isometry3d DualQuaternion::to_isometry() const {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = rotation().toRotationMatrix();
  X.translation() = translation();
  return X;
}

Eigen::Vector3d DualQuaternion::transform_point(const Eigen::Vector3d& p) const {
  return rotation() * p + translation();
}

DualQuaternion DualQuaternion::operator*(const DualQuaternion& b) const {
  DualQuaternion out;
  out.real = real * b.real;
  out.dual = add(real * b.dual, dual * b.real);
  return out;
}

DualQuaternion blend(std::span<const DualQuaternion> dq, std::span<const double> w) {
  DualQuaternion sum;
  sum.real = Eigen::Quaterniond(0, 0, 0, 0);
  const size_t n = std::min(dq.size(), w.size());
  if (n == 0) return DualQuaternion{};
  const Eigen::Quaterniond& pivot = dq[0].real;
  for (size_t i = 0; i < n; ++i) {
    // Antipodality (hemisphere) check against the first transform (Kavan 2008 §4).
    const double s = dq[i].real.coeffs().dot(pivot.coeffs()) < 0 ? -w[i] : w[i];
    sum.real = add(sum.real, scale(dq[i].real, s));
    sum.dual = add(sum.dual, scale(dq[i].dual, s));
  }
  const double norm = sum.real.norm();
  if (!(norm > 1e-12)) return DualQuaternion{};
  sum.real = scale(sum.real, 1.0 / norm);
  sum.dual = scale(sum.dual, 1.0 / norm);
  // Make the dual part orthogonal to the real part (unit dual quaternion).
  sum.dual = add(sum.dual, scale(sum.real, -sum.real.coeffs().dot(sum.dual.coeffs())));
  return sum;
}

Eigen::Vector3d blend_linear(std::span<const Eigen::Isometry3d> X, std::span<const double> w, const Eigen::Vector3d& p) {
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  const size_t n = std::min(X.size(), w.size());
  for (size_t i = 0; i < n; ++i) out += w[i] * (X[i] * p);
  return out;
}

}  // namespace anatomirror::core
