#include "anatomirror/core/camera.hpp"

#include <Eigen/LU>
#include <cmath>
#include <limits>

namespace anatomirror::core {
namespace {

// The distorted point of xy and its 2 × 2 Jacobian d(distorted)/d(xy); the SDK's
// transformation_project_internal (Brown–Conrady branch) term by term.
struct Distorted {
  Eigen::Vector2d xy_d;
  Eigen::Matrix2d J;
};

std::optional<Distorted> distort_with_jacobian(const BrownConrady& m, const Eigen::Vector2d& xy) {
  const double xp = xy.x() - m.codx, yp = xy.y() - m.cody;
  const double rs = xp * xp + yp * yp;
  if (m.max_radius > 0 && rs > m.max_radius * m.max_radius) return std::nullopt;
  const double rss = rs * rs, rsc = rss * rs;
  const double a = 1 + m.k1 * rs + m.k2 * rss + m.k3 * rsc;
  const double b = 1 + m.k4 * rs + m.k5 * rss + m.k6 * rsc;
  const double bi = b != 0 ? 1 / b : 1;  // as the SDK: a zero denominator leaves a undivided
  const double d = a * bi;
  Distorted out;
  out.xy_d.x() = xp * d + (rs + 2 * xp * xp) * m.p2 + 2 * xp * yp * m.p1 + m.codx;
  out.xy_d.y() = yp * d + (rs + 2 * yp * yp) * m.p1 + 2 * xp * yp * m.p2 + m.cody;
  const double da = m.k1 + 2 * m.k2 * rs + 3 * m.k3 * rss;
  const double db = m.k4 + 2 * m.k5 * rs + 3 * m.k6 * rss;
  const double dd = (da * b - a * db) * bi * bi;  // d(d)/d(r²)
  out.J(0, 0) = d + 2 * xp * xp * dd + 6 * xp * m.p2 + 2 * yp * m.p1;
  out.J(0, 1) = 2 * xp * yp * dd + 2 * yp * m.p2 + 2 * xp * m.p1;
  out.J(1, 0) = 2 * xp * yp * dd + 2 * xp * m.p1 + 2 * yp * m.p2;
  out.J(1, 1) = d + 2 * yp * yp * dd + 6 * yp * m.p1 + 2 * xp * m.p2;
  return out;
}

}  // namespace

bool BrownConrady::is_identity() const {
  return k1 == 0 && k2 == 0 && k3 == 0 && k4 == 0 && k5 == 0 && k6 == 0 && p1 == 0 && p2 == 0 &&
         codx == 0 && cody == 0 && max_radius == 0;
}

std::optional<Eigen::Vector2d> BrownConrady::distort(const Eigen::Vector2d& xy) const {
  const auto d = distort_with_jacobian(*this, xy);
  if (!d) return std::nullopt;
  return d->xy_d;
}

std::optional<Eigen::Vector2d> BrownConrady::undistort(const Eigen::Vector2d& xy_d, double fx,
                                                       double fy) const {
  // First guess (the SDK's transformation_unproject_internal): divide out the radial factor
  // at the distorted radius, then subtract the tangential terms once.
  const double xp_d = xy_d.x() - codx, yp_d = xy_d.y() - cody;
  const double rs = xp_d * xp_d + yp_d * yp_d, rss = rs * rs, rsc = rss * rs;
  const double a = 1 + k1 * rs + k2 * rss + k3 * rsc;
  const double b = 1 + k4 * rs + k5 * rss + k6 * rsc;
  const double di = (a != 0 ? 1 / a : 1) * b;
  Eigen::Vector2d xy(xp_d * di, yp_d * di);
  const double two_xy = 2 * xy.x() * xy.y(), xx = xy.x() * xy.x(), yy = xy.y() * xy.y();
  xy.x() -= (yy + 3 * xx) * p2 + two_xy * p1;
  xy.y() -= (xx + 3 * yy) * p1 + two_xy * p2;
  xy += Eigen::Vector2d(codx, cody);
  // Gauss–Newton on the pixel residual, keeping the best point (the SDK's
  // transformation_iterative_unproject, 20 passes).
  const Eigen::Vector2d scale(fx, fy);
  Eigen::Vector2d best = xy;
  double best_err = std::numeric_limits<double>::infinity();
  for (int pass = 0; pass < 20; ++pass) {
    const auto d = distort_with_jacobian(*this, xy);
    if (!d) return std::nullopt;
    const Eigen::Vector2d err = (xy_d - d->xy_d).cwiseProduct(scale);
    const double e = err.squaredNorm();
    if (!(e < best_err)) break;  // also stops on NaN
    best_err = e;
    best = xy;
    if (e < 1e-22) break;
    const Eigen::Matrix2d J = scale.asDiagonal() * d->J;
    const double det = J.determinant();
    if (!(std::abs(det) > 0)) break;
    xy += J.inverse() * err;
  }
  if (!(best_err <= 1e-6)) return std::nullopt;
  return best;
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& p_D) const {
  const Eigen::Vector3d p_K = R_KD * p_D + t_KD;
  if (!(p_K.z() > 1e-3)) return std::nullopt;
  if (distortion.is_identity()) {  // the pinhole, bit for bit as before distortion existed
    return Eigen::Vector2d(fx * p_K.x() / p_K.z() + cx, -fy * p_K.y() / p_K.z() + cy);
  }
  const auto xy_d = distortion.distort(Eigen::Vector2d(p_K.x() / p_K.z(), -p_K.y() / p_K.z()));
  if (!xy_d) return std::nullopt;
  return Eigen::Vector2d(fx * xy_d->x() + cx, fy * xy_d->y() + cy);
}

std::optional<Eigen::Vector3d> CameraModel::try_unproject(const Eigen::Vector2d& uv,
                                                          double z) const {
  if (distortion.is_identity()) {
    const Eigen::Vector3d p_K((uv.x() - cx) / fx * z, -(uv.y() - cy) / fy * z, z);
    return R_KD.transpose() * (p_K - t_KD);
  }
  const auto xy = distortion.undistort(Eigen::Vector2d((uv.x() - cx) / fx, (uv.y() - cy) / fy), fx, fy);
  if (!xy) return std::nullopt;
  const Eigen::Vector3d p_K(xy->x() * z, -xy->y() * z, z);
  return R_KD.transpose() * (p_K - t_KD);
}

Eigen::Vector3d CameraModel::unproject(const Eigen::Vector2d& uv, double z) const {
  if (const auto p = try_unproject(uv, z)) return *p;
  // Where the distortion does not invert: the pinhole answer, as without distortion.
  const Eigen::Vector3d p_K((uv.x() - cx) / fx * z, -(uv.y() - cy) / fy * z, z);
  return R_KD.transpose() * (p_K - t_KD);
}

bool CameraModel::contains(const Eigen::Vector2d& uv) const {
  return uv.x() >= 0 && uv.y() >= 0 && uv.x() < width && uv.y() < height;
}

CameraModel kinect_v2_depth() {
  CameraModel c;
  c.width = 512;
  c.height = 424;
  c.fx = 364.8;
  c.fy = 368.0;
  c.cx = 257.7;
  c.cy = 208.7;
  return c;
}

CameraModel kinect_v2_color() {
  CameraModel c;
  c.width = 1920;
  c.height = 1080;
  c.fx = 1055.2;
  c.fy = 1040.3;
  c.cx = 976.4;
  c.cy = 562.4;
  return c;
}

std::optional<Eigen::Vector2d> depth_to_color(const CameraModel& depth, const CameraModel& color,
                                              const Eigen::Vector2d& uv_D, double z_D) {
  const auto p_D = depth.try_unproject(uv_D, z_D);
  if (!p_D) return std::nullopt;
  return color.project(*p_D);
}

}  // namespace anatomirror::core
