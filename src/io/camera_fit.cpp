/// \file
/// Pinhole + extrinsics fit to 3D ↔ 2D pairs (io/camera_fit.hpp): normalised DLT (Hartley &
/// Zisserman 2003, alg. 7.1), Levenberg–Marquardt on the reprojection error, one outlier trim,
/// and a ladder of constraints for what the points cannot determine.
///
/// Parameters, in this order: fx, fy, cx, cy (px), δω (rad, a left rotation update:
/// R_KD ← exp([δω]×)·R_KD), t_KD (m). Residuals are px: (u_model − u, v_model − v).

#include "anatomirror/io/camera_fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

namespace anatomirror::io {
namespace {

constexpr int kParams = 10;
// The usable points' pixels must span this fraction of the image's diagonal.
constexpr double kMinSpread = 0.05;
using Matrix10 = Eigen::Matrix<double, kParams, kParams>;
using Vector10 = Eigen::Matrix<double, kParams, 1>;

std::string num(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// What a rung of the constraint ladder holds fixed.
struct Hold {
  bool principal_point = false;  // cx, cy at the fallback's
  bool equal_focal = false;      // fx = fy
  bool translation = false;      // t_KD at the fallback's
  bool rotation = false;         // R_KD at the fallback's
  bool extrinsics_by_option = false;  // R_KD, t_KD held because fit_extrinsics is false: not said

  std::string describe() const {
    std::string s;
    auto add = [&s](const char* what) {
      if (!s.empty()) s += "; ";
      s += what;
    };
    if (principal_point) add("principal point fixed at the fallback's");
    if (equal_focal) add("fx = fy");
    if (translation && !extrinsics_by_option) add("t_KD fixed at the fallback's");
    if (rotation && !extrinsics_by_option) add("R_KD fixed at the fallback's");
    return s;
  }
};

// The free parameters as columns of the full ones: full step = S · reduced step.
Eigen::MatrixXd selection(const Hold& h) {
  std::vector<Vector10> cols;
  auto unit = [](std::initializer_list<int> idx) {
    Vector10 c = Vector10::Zero();
    for (int i : idx) c[i] = 1.0;
    return c;
  };
  if (h.equal_focal) {
    cols.push_back(unit({0, 1}));
  } else {
    cols.push_back(unit({0}));
    cols.push_back(unit({1}));
  }
  if (!h.principal_point) {
    cols.push_back(unit({2}));
    cols.push_back(unit({3}));
  }
  if (!h.rotation) {
    for (int i = 4; i < 7; ++i) cols.push_back(unit({i}));
  }
  if (!h.translation) {
    for (int i = 7; i < 10; ++i) cols.push_back(unit({i}));
  }
  Eigen::MatrixXd s(kParams, static_cast<Eigen::Index>(cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k) s.col(static_cast<Eigen::Index>(k)) = cols[k];
  return s;
}

Eigen::Matrix3d skew(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return m;
}

Eigen::Matrix3d exp_rotation(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity() + skew(w);
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

core::CameraModel apply_step(const core::CameraModel& c, const Vector10& d) {
  core::CameraModel n = c;
  n.fx += d[0];
  n.fy += d[1];
  n.cx += d[2];
  n.cy += d[3];
  n.R_KD = exp_rotation(d.segment<3>(4)) * c.R_KD;
  // Re-orthonormalise so round-off never builds up over the iterations.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(n.R_KD, Eigen::ComputeFullU | Eigen::ComputeFullV);
  n.R_KD = svd.matrixU() * svd.matrixV().transpose();
  n.t_KD += d.segment<3>(7);
  return n;
}

// Residuals (2 per point) and their Jacobian in the full parameters; false when a point is
// behind the camera (z ≤ 1 mm), where the model is not defined.
bool residuals(const core::CameraModel& c, std::span<const CameraPoint> pts, Eigen::VectorXd& r,
               Eigen::MatrixXd* jac) {
  const auto n = static_cast<Eigen::Index>(pts.size());
  r.resize(2 * n);
  if (jac) jac->setZero(2 * n, kParams);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d rp = c.R_KD * pts[static_cast<std::size_t>(i)].p_D;
    const Eigen::Vector3d q = rp + c.t_KD;
    if (!(q.z() > 1e-3)) return false;
    const double iz = 1.0 / q.z();
    const double a = q.x() * iz, b = q.y() * iz;
    const Eigen::Vector2d& uv = pts[static_cast<std::size_t>(i)].uv;
    r[2 * i] = c.fx * a + c.cx - uv.x();
    r[2 * i + 1] = -c.fy * b + c.cy - uv.y();
    if (!jac) continue;
    auto ju = jac->row(2 * i);
    auto jv = jac->row(2 * i + 1);
    ju[0] = a;
    ju[2] = 1.0;
    jv[1] = -b;
    jv[3] = 1.0;
    const Eigen::RowVector3d du_dq(c.fx * iz, 0.0, -c.fx * a * iz);
    const Eigen::RowVector3d dv_dq(0.0, -c.fy * iz, c.fy * b * iz);
    const Eigen::Matrix3d dq_dw = -skew(rp);  // d(exp([δω]×)·R·p)/dδω at 0
    ju.segment<3>(4) = du_dq * dq_dw;
    jv.segment<3>(4) = dv_dq * dq_dw;
    ju.segment<3>(7) = du_dq;
    jv.segment<3>(7) = dv_dq;
  }
  return true;
}

double cost(const core::CameraModel& c, std::span<const CameraPoint> pts) {
  Eigen::VectorXd r;
  if (!residuals(c, pts, r, nullptr)) return std::numeric_limits<double>::infinity();
  return r.squaredNorm();
}

// Levenberg–Marquardt (Marquardt 1963; diagonal scaling as in Moré 1978) over the columns of S.
core::CameraModel refine(core::CameraModel c, std::span<const CameraPoint> pts,
                         const Eigen::MatrixXd& s, int max_iterations) {
  Eigen::VectorXd r;
  Eigen::MatrixXd jac;
  if (!residuals(c, pts, r, &jac)) return c;
  double current = r.squaredNorm();
  double lambda = 1e-3;
  for (int it = 0; it < max_iterations; ++it) {
    const Eigen::MatrixXd j = jac * s;
    const Eigen::MatrixXd jtj = j.transpose() * j;
    const Eigen::VectorXd g = j.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 12 && !improved; ++tries) {
      Eigen::MatrixXd a = jtj;
      a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-12);
      const Eigen::VectorXd step = -a.ldlt().solve(g);
      if (!step.allFinite()) {
        lambda *= 10;
        continue;
      }
      const core::CameraModel trial = apply_step(c, s * step);
      const double trial_cost = cost(trial, pts);
      if (trial_cost < current) {
        const double gain = current - trial_cost;
        c = trial;
        current = trial_cost;
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
        if (gain <= 1e-14 * (1 + current)) return c;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
    if (!residuals(c, pts, r, &jac)) break;
  }
  return c;
}

// Condition number of the Jacobian over S with unit-norm columns (scale-free sensitivity).
double condition(const core::CameraModel& c, std::span<const CameraPoint> pts,
                 const Eigen::MatrixXd& s) {
  Eigen::VectorXd r;
  Eigen::MatrixXd jac;
  if (!residuals(c, pts, r, &jac)) return std::numeric_limits<double>::infinity();
  Eigen::MatrixXd j = jac * s;
  for (Eigen::Index k = 0; k < j.cols(); ++k) {
    const double n = j.col(k).norm();
    if (!(n > 0)) return std::numeric_limits<double>::infinity();
    j.col(k) /= n;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(j);
  const auto& sv = svd.singularValues();
  const double smallest = sv[sv.size() - 1];
  return smallest > 0 ? sv[0] / smallest : std::numeric_limits<double>::infinity();
}

// Normalised DLT (Hartley & Zisserman alg. 7.1) decomposed into this model. nullopt when the
// points are too close to a plane (or a line) for a 3 × 4 projection.
std::optional<core::CameraModel> dlt(std::span<const CameraPoint> pts, const core::CameraModel& base) {
  const auto n = static_cast<Eigen::Index>(pts.size());
  Eigen::Vector3d m3 = Eigen::Vector3d::Zero();
  Eigen::Vector2d m2 = Eigen::Vector2d::Zero();
  for (const CameraPoint& p : pts) {
    m3 += p.p_D;
    m2 += p.uv;
  }
  m3 /= static_cast<double>(n);
  m2 /= static_cast<double>(n);
  double s3 = 0, s2 = 0;
  for (const CameraPoint& p : pts) {
    s3 += (p.p_D - m3).norm();
    s2 += (p.uv - m2).norm();
  }
  s3 = std::sqrt(3.0) * static_cast<double>(n) / s3;
  s2 = std::sqrt(2.0) * static_cast<double>(n) / s2;
  if (!std::isfinite(s3) || !std::isfinite(s2)) return std::nullopt;
  Eigen::MatrixXd a(2 * n, 12);
  for (Eigen::Index i = 0; i < n; ++i) {
    const CameraPoint& p = pts[static_cast<std::size_t>(i)];
    Eigen::Vector4d x;
    x << s3 * (p.p_D - m3), 1.0;
    const Eigen::Vector2d uv = s2 * (p.uv - m2);
    a.row(2 * i) << x.transpose(), Eigen::RowVector4d::Zero(), -uv.x() * x.transpose();
    a.row(2 * i + 1) << Eigen::RowVector4d::Zero(), x.transpose(), -uv.y() * x.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const auto& sv = svd.singularValues();
  // A second null direction (coplanar points) makes the projection undetermined.
  if (!(sv[10] > 1e-6 * sv[0])) return std::nullopt;
  const Eigen::VectorXd h = svd.matrixV().col(11);
  Eigen::Matrix<double, 3, 4> pn;
  pn << h.segment<4>(0).transpose(), h.segment<4>(4).transpose(), h.segment<4>(8).transpose();
  Eigen::Matrix3d t2 = Eigen::Matrix3d::Identity();  // pixel normalisation, inverted
  t2(0, 0) = t2(1, 1) = 1.0 / s2;
  t2.block<2, 1>(0, 2) = m2;
  Eigen::Matrix4d t3 = Eigen::Matrix4d::Identity();  // point normalisation
  t3.block<3, 3>(0, 0) *= s3;
  t3.block<3, 1>(0, 3) = -s3 * m3;
  Eigen::Matrix<double, 3, 4> p = t2 * pn * t3;
  // p ∝ K⁺·F·[R | t] with F = diag(1, −1, 1) (the SDK's mirrored v) and K⁺ upper triangular with
  // a positive diagonal: det(p's left 3 × 3) < 0, and the points in front (z > 0).
  if (p.leftCols<3>().determinant() > 0) p = -p;
  const Eigen::Matrix3d m = p.leftCols<3>();
  // M·Mᵀ = K⁺·K⁺ᵀ: a Cholesky of the reversed matrix gives the upper triangle (RQ).
  Eigen::Matrix3d rev = Eigen::Matrix3d::Zero();
  rev(0, 2) = rev(1, 1) = rev(2, 0) = 1.0;
  const Eigen::LLT<Eigen::Matrix3d> llt(rev * m * m.transpose() * rev);
  if (llt.info() != Eigen::Success) return std::nullopt;
  Eigen::Matrix3d k = rev * Eigen::Matrix3d(llt.matrixL()) * rev;
  const Eigen::Matrix3d r_mirrored = k.inverse() * m;
  const double scale = k(2, 2);
  if (!(scale > 0)) return std::nullopt;
  k /= scale;
  Eigen::Matrix3d f = Eigen::Matrix3d::Identity();
  f(1, 1) = -1;
  core::CameraModel c = base;
  c.fx = k(0, 0);
  c.fy = k(1, 1);
  c.cx = k(0, 2);
  c.cy = k(1, 2);
  c.R_KD = f * r_mirrored;
  const Eigen::JacobiSVD<Eigen::Matrix3d> rs(c.R_KD, Eigen::ComputeFullU | Eigen::ComputeFullV);
  c.R_KD = rs.matrixU() * rs.matrixV().transpose();
  c.t_KD = f * (k.inverse() * p.col(3) / scale);
  if (!(c.R_KD.determinant() > 0) || !std::isfinite(c.fx) || !std::isfinite(c.fy)) return std::nullopt;
  return c;
}

// The fallback's R_KD and t_KD with fx, cx and fy, cy solved by linear least squares (u, v are
// linear in them once the point's direction in K is fixed).
core::CameraModel linear_intrinsics(std::span<const CameraPoint> pts, const core::CameraModel& base) {
  const auto n = static_cast<Eigen::Index>(pts.size());
  Eigen::MatrixXd au(n, 2), av(n, 2);
  Eigen::VectorXd bu(n), bv(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const CameraPoint& p = pts[static_cast<std::size_t>(i)];
    const Eigen::Vector3d q = base.R_KD * p.p_D + base.t_KD;
    au.row(i) << q.x() / q.z(), 1.0;
    av.row(i) << -q.y() / q.z(), 1.0;
    bu[i] = p.uv.x();
    bv[i] = p.uv.y();
  }
  core::CameraModel c = base;
  const Eigen::Vector2d xu = au.colPivHouseholderQr().solve(bu);
  const Eigen::Vector2d xv = av.colPivHouseholderQr().solve(bv);
  if (xu.allFinite() && xv.allFinite() && xu[0] > 0 && xv[0] > 0) {
    c.fx = xu[0];
    c.cx = xu[1];
    c.fy = xv[0];
    c.cy = xv[1];
  }
  return c;
}

// The start of a rung: the free parameters from `start`, the held ones from the fallback.
core::CameraModel constrain(core::CameraModel c, const core::CameraModel& fallback, const Hold& h) {
  if (h.principal_point) {
    c.cx = fallback.cx;
    c.cy = fallback.cy;
  }
  if (h.equal_focal) c.fx = c.fy = 0.5 * (c.fx + c.fy);
  if (h.translation) c.t_KD = fallback.t_KD;
  if (h.rotation) c.R_KD = fallback.R_KD;
  return c;
}

// A pinhole a Kinect-like sensor could have: focal lengths within a factor 2 of the fallback's,
// the principal point inside the image, the cameras within 0.5 m and 30° of the fallback's.
bool plausible(const core::CameraModel& c, const core::CameraModel& fallback) {
  auto within = [](double v, double ref) { return v > 0.5 * ref && v < 2.0 * ref; };
  const double angle = Eigen::AngleAxisd(c.R_KD * fallback.R_KD.transpose()).angle();
  return within(c.fx, fallback.fx) && within(c.fy, fallback.fy) && c.cx > 0 && c.cx < c.width &&
         c.cy > 0 && c.cy < c.height && (c.t_KD - fallback.t_KD).norm() < 0.5 &&
         angle < 30.0 * EIGEN_PI / 180.0;
}

CameraFit fall_back(CameraFit fit, const core::CameraModel& fallback, std::string why) {
  fit.camera = fallback;
  fit.fitted = false;
  fit.constraints.clear();
  fit.warning = std::move(why);
  return fit;
}

}  // namespace

Status CameraFitOptions::validate() const {
  auto bad = [](const char* name, double v, const char* constraint) {
    return make_error("CameraFitOptions::", name, " = ", num(v), ". Violated constraint: ", constraint);
  };
  if (min_points < 8) return bad("min_points", min_points, "min_points >= 8");
  if (!(std::isfinite(outlier_px) && outlier_px > 0)) return bad("outlier_px", outlier_px, "outlier_px > 0");
  if (!(std::isfinite(max_median_px) && max_median_px > 0))
    return bad("max_median_px", max_median_px, "max_median_px > 0");
  if (!(std::isfinite(max_condition) && max_condition > 1))
    return bad("max_condition", max_condition, "max_condition > 1");
  if (max_iterations < 1) return bad("max_iterations", max_iterations, "max_iterations >= 1");
  return {};
}

std::vector<double> reprojection_errors(const core::CameraModel& camera,
                                        std::span<const CameraPoint> points) {
  std::vector<double> e;
  e.reserve(points.size());
  for (const CameraPoint& p : points) {
    const auto uv = camera.project(p.p_D);
    e.push_back(uv ? (*uv - p.uv).norm() : std::numeric_limits<double>::infinity());
  }
  return e;
}

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

Result<CameraFit> fit_camera(std::span<const CameraPoint> points, const core::CameraModel& fallback,
                             const CameraFitOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  if (fallback.width <= 0 || fallback.height <= 0 || !(fallback.fx > 0) || !(fallback.fy > 0)) {
    return make_error("fit_camera: the fallback camera has no image size or focal length (got ",
                      std::to_string(fallback.width), " x ", std::to_string(fallback.height), ", fx ",
                      num(fallback.fx), ", fy ", num(fallback.fy),
                      "; expected a model such as core::kinect_v2_color())");
  }
  // Usable: finite, in front of the fallback, seen inside the image (the SDK writes 0 or −inf
  // style values for joints it could not map; those are not pixels).
  std::vector<CameraPoint> usable;
  usable.reserve(points.size());
  for (const CameraPoint& p : points) {
    if (!p.p_D.allFinite() || !p.uv.allFinite() || !(p.p_D.z() > 0.1)) continue;
    if (!fallback.contains(p.uv) || p.uv.isZero()) continue;
    usable.push_back(p);
  }
  CameraFit fit;
  fit.points = static_cast<int>(usable.size());
  auto summarise = [&](CameraFit& f, std::span<const CameraPoint> used) {
    const std::vector<double> e = reprojection_errors(f.camera, used);
    const std::vector<double> e0 = reprojection_errors(fallback, used);
    f.inliers = static_cast<int>(used.size());
    f.median_px = quantile(e, 0.5);
    f.p95_px = quantile(e, 0.95);
    f.max_px = e.empty() ? 0.0 : *std::max_element(e.begin(), e.end());
    f.fallback_median_px = quantile(e0, 0.5);
    f.fallback_p95_px = quantile(e0, 0.95);
  };
  if (fit.points < options.min_points) {
    fit = fall_back(fit, fallback,
                    std::to_string(fit.points) + " usable points, fewer than the " +
                        std::to_string(options.min_points) + " a fit needs; the default camera is used");
    summarise(fit, usable);
    return fit;
  }

  // Points bunched at one spot leave every parameter to the held ones: not a calibration.
  Eigen::Vector2d lo = usable.front().uv, hi = lo;
  for (const CameraPoint& p : usable) {
    lo = lo.cwiseMin(p.uv);
    hi = hi.cwiseMax(p.uv);
  }
  const double diagonal = std::hypot(fallback.width, fallback.height);
  if ((hi - lo).norm() < kMinSpread * diagonal) {
    fit = fall_back(fit, fallback,
                    "the points cover only " + num(hi.x() - lo.x()) + " x " + num(hi.y() - lo.y()) +
                        " px, less than 5 % of the image's diagonal; the default camera is used");
    summarise(fit, usable);
    return fit;
  }

  std::vector<Hold> ladder;
  if (options.fit_extrinsics) {
    // At one distance t_x, t_y shift the image exactly as cx, cy do and t_z scales it as fx, fy
    // do, so the extrinsics (a Kinect's are mechanical, near the fallback's) are held first.
    ladder = {Hold{}, Hold{false, false, true}, Hold{false, false, true, true},
              Hold{true, false, true, true}, Hold{true, true, true, true}};
  } else {
    ladder = {Hold{false, false, true, true, true}, Hold{true, false, true, true, true},
              Hold{true, true, true, true, true}};
  }
  std::optional<core::CameraModel> start;
  if (options.fit_extrinsics) start = dlt(usable, fallback);
  if (!start || !plausible(*start, fallback)) start = linear_intrinsics(usable, fallback);

  std::string last_problem;
  for (const Hold& hold : ladder) {
    const Eigen::MatrixXd s = selection(hold);
    core::CameraModel c = refine(constrain(*start, fallback, hold), usable, s, options.max_iterations);
    // One trim of the outliers, then the fit again on the rest.
    const std::vector<double> e = reprojection_errors(c, usable);
    const double limit = std::max(options.outlier_px, 5.0 * quantile(e, 0.5));
    std::vector<CameraPoint> inliers;
    for (std::size_t i = 0; i < usable.size(); ++i) {
      if (e[i] <= limit) inliers.push_back(usable[i]);
    }
    if (static_cast<int>(inliers.size()) < options.min_points) {
      last_problem = std::to_string(inliers.size()) + " of " + std::to_string(usable.size()) +
                     " points within " + num(limit) + " px of the fit";
      continue;
    }
    if (inliers.size() < usable.size()) c = refine(c, inliers, s, options.max_iterations);
    const double cond = condition(c, inliers, s);
    if (!(cond <= options.max_condition)) {
      last_problem = "the points cannot separate the parameters (condition number " + num(cond) +
                     " with " + (hold.describe().empty() ? "all free" : hold.describe()) + ")";
      continue;
    }
    if (!plausible(c, fallback)) {
      last_problem = "the fit is not a plausible camera (fx " + num(c.fx) + ", fy " + num(c.fy) +
                     ", cx " + num(c.cx) + ", cy " + num(c.cy) + ")";
      continue;
    }
    CameraFit candidate = fit;
    candidate.camera = c;
    candidate.fitted = true;
    candidate.constraints = hold.describe();
    summarise(candidate, inliers);
    if (!(candidate.median_px <= options.max_median_px)) {
      last_problem = "the best fit still misses by " + num(candidate.median_px) +
                     " px (median), more than max_median_px " + num(options.max_median_px);
      continue;
    }
    return candidate;
  }
  fit = fall_back(fit, fallback, "no camera fitted (" + last_problem + "); the default camera is used");
  summarise(fit, usable);
  return fit;
}

}  // namespace anatomirror::io
