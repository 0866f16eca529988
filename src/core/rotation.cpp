#include "anatomirror/core/rotation.hpp"

#include <cmath>

namespace anatomirror::core {

Eigen::Quaterniond minimal_rotation(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (!(na > 1e-12) || !(nb > 1e-12)) return Eigen::Quaterniond::Identity();
  const Eigen::Vector3d ua = a / na, ub = b / nb;
  const double c = ua.dot(ub);
  if (c < -1.0 + 1e-12) {
    // Opposite: rotate π about any axis ⟂ a; pick the one from the least aligned basis axis.
    Eigen::Vector3d axis = ua.cross(Eigen::Vector3d::UnitX());
    if (axis.squaredNorm() < 1e-6) axis = ua.cross(Eigen::Vector3d::UnitY());
    return Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, axis.normalized()));
  }
  // Half-way quaternion: q = (1 + c, a × b) normalised; exact and stable away from c = −1.
  const Eigen::Vector3d v = ua.cross(ub);
  Eigen::Quaterniond q(1.0 + c, v.x(), v.y(), v.z());
  q.normalize();
  return q;
}

Eigen::Quaterniond axis_angle(const Eigen::Vector3d& axis, double angle_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, axis));
}

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // angle in [0, π]
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();  // small-angle limit
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() / s * angle;
}

Eigen::Quaterniond from_rotation_vector(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-12) {
    Eigen::Quaterniond q(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z());
    return q.normalized();
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle));
}

SwingTwist swing_twist(const Eigen::Quaterniond& q_in, const Eigen::Vector3d& u) {
  const Eigen::Quaterniond q = q_in.normalized();
  const double p = q.vec().dot(u);
  SwingTwist out;
  if (std::abs(p) < 1e-15 && std::abs(q.w()) < 1e-15) {
    // Pure 180° swing about an axis ⟂ u: no twist.
    out.swing = q;
    out.twist_rad = 0.0;
    return out;
  }
  out.twist_rad = wrap_pi(2.0 * std::atan2(p, q.w()));
  out.swing = q * axis_angle(u, -out.twist_rad);
  out.swing.normalize();
  return out;
}

bool frame_from_two(const Eigen::Vector3d& a, const Eigen::Vector3d& b, Eigen::Matrix3d* frame,
                    double min_norm) {
  const double na = a.norm();
  if (!(na > min_norm)) return false;
  const Eigen::Vector3d e1 = a / na;
  const Eigen::Vector3d b_perp = b - b.dot(e1) * e1;
  const double nb = b_perp.norm();
  if (!(nb > min_norm)) return false;
  const Eigen::Vector3d e2 = b_perp / nb;
  frame->col(0) = e1;
  frame->col(1) = e2;
  frame->col(2) = e1.cross(e2);
  return true;
}

double angular_distance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  // atan2 form: accurate near 0, where acos(|a·b|) loses half the digits.
  const Eigen::Quaterniond d = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

double wrap_pi(double angle_rad) {
  double a = std::fmod(angle_rad + M_PI, 2.0 * M_PI);
  if (a <= 0) a += 2.0 * M_PI;
  return a - M_PI;
}

}  // namespace anatomirror::core
