/// \file
/// Regularised, weighted thin-plate spline (correct/tps.hpp; Bookstein 1989, paper §5.2.2).
///
/// The fit, in normalised coordinates q = (p − centre) / scale (centre: the centroid of the
/// merged source points, scale: their RMS distance from it), with the targets normalised by the
/// *same* centre and scale (so `Tps2d::centre` is both the header's `centre` and `centre_out`):
///
///   [ K + λ·diag(1/κ)   P ] [ w ]   [ e ]        K_ij = U(|q_i − q_j|), U(r) = r² log r
///   [ Pᵀ                0 ] [ a ] = [ 0 ]        P_i  = [1, q_i.x, q_i.y], e_i = normalised d_i
///
/// which minimises Σ κ_i |T(q_i) − e_i|² + λ·(bending energy) (Wahba 1990, §2.4; the usual
/// 8π factor of the bending energy is absorbed into λ). Because both λ and the coefficients
/// live in normalised units, fitting a configuration scaled by s gives exactly the scaled map.

#include "anatomirror/correct/tps.hpp"

#include <cmath>
#include <sstream>
#include <string>

#include <Eigen/Dense>

namespace anatomirror::correct {
namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(8);
  s << v;
  return s.str();
}

std::string point(const Eigen::Vector2d& p) {
  std::ostringstream s;
  s.precision(8);
  s << '(' << p.x() << ", " << p.y() << ')';
  return s.str();
}

// U(r) = r² log r from r² (avoids a sqrt): ½ r² log r²; U(0) = 0 (its limit).
inline double kernel_from_sq(double r2) { return r2 > 0.0 ? 0.5 * r2 * std::log(r2) : 0.0; }

struct MergedPoint {
  Eigen::Vector2d src_sum = Eigen::Vector2d::Zero();  // Σ κ·s, px
  Eigen::Vector2d dst_sum = Eigen::Vector2d::Zero();  // Σ κ·d, px
  Eigen::Vector2d first = Eigen::Vector2d::Zero();    // the cluster's first source point, px
  double weight = 0.0;                                // Σ κ
};

// Weighted least-squares similarity q ↦ s·R·q + t (no reflection) in normalised units
// (the closed form of Umeyama 1991 restricted to 2D: A = [[α, −β], [β, α]]).
void fit_similarity(const std::vector<Eigen::Vector2d>& q, const std::vector<Eigen::Vector2d>& e,
                    const std::vector<double>& kappa, Tps2d& t) {
  double wsum = 0.0;
  Eigen::Vector2d qm = Eigen::Vector2d::Zero(), em = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < q.size(); ++i) {
    wsum += kappa[i];
    qm += kappa[i] * q[i];
    em += kappa[i] * e[i];
  }
  qm /= wsum;
  em /= wsum;
  double sqq = 0.0, dot = 0.0, cross = 0.0;
  for (std::size_t i = 0; i < q.size(); ++i) {
    const Eigen::Vector2d a = q[i] - qm, b = e[i] - em;
    sqq += kappa[i] * a.squaredNorm();
    dot += kappa[i] * a.dot(b);
    cross += kappa[i] * (a.x() * b.y() - a.y() * b.x());
  }
  // sqq > 0: at least 3 distinct points, so not all at the weighted mean.
  const double alpha = dot / sqq, beta = cross / sqq;
  t.A << alpha, -beta, beta, alpha;
  t.a0 = em - t.A * qm;
  t.centres.clear();
  t.w.clear();
  t.kind = Tps2d::Kind::Similarity;
}

}  // namespace

Status TpsOptions::validate() const {
  if (!std::isfinite(lambda) || lambda < 0.0) {
    return make_error("TpsOptions::lambda = ", num(lambda), ". Violated constraint: lambda >= 0 and finite");
  }
  if (!std::isfinite(merge_px) || merge_px <= 0.0) {
    return make_error("TpsOptions::merge_px = ", num(merge_px), ". Violated constraint: merge_px > 0 and finite");
  }
  if (!(collinear_ratio > 0.0 && collinear_ratio < 1.0)) {
    return make_error("TpsOptions::collinear_ratio = ", num(collinear_ratio),
                      ". Violated constraint: 0 < collinear_ratio < 1");
  }
  return {};
}

Eigen::Vector2d Tps2d::operator()(const Eigen::Vector2d& p_px) const {
  const Eigen::Vector2d q = (p_px - centre) / scale;
  Eigen::Vector2d r = a0 + A * q;
  const std::size_t n = std::min(centres.size(), w.size());
  for (std::size_t i = 0; i < n; ++i) r += w[i] * kernel_from_sq((q - centres[i]).squaredNorm());
  return centre + scale * r;
}

Result<Tps2d> fit_tps(std::span<const Eigen::Vector2d> src, std::span<const Eigen::Vector2d> dst,
                      std::span<const double> weight, const TpsOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  if (src.size() != dst.size()) {
    return make_error("fit_tps: ", src.size(), " source points but ", dst.size(),
                      " targets. Violated constraint: equal sizes");
  }
  if (!weight.empty() && weight.size() != src.size()) {
    return make_error("fit_tps: ", weight.size(), " weights for ", src.size(),
                      " points. Violated constraint: one weight per point, or none");
  }
  for (std::size_t i = 0; i < src.size(); ++i) {
    if (!src[i].allFinite()) return make_error("fit_tps: source point ", i, " = ", point(src[i]), " is not finite");
    if (!dst[i].allFinite()) return make_error("fit_tps: target ", i, " = ", point(dst[i]), " is not finite");
    if (!weight.empty() && !(std::isfinite(weight[i]) && weight[i] > 0.0)) {
      return make_error("fit_tps: weight ", i, " = ", num(weight[i]), ". Violated constraint: weight > 0 and finite");
    }
  }

  // Merge source points closer than merge_px to a cluster's first point: a TPS cannot
  // interpolate two targets at (nearly) one source point, and K is singular there. The merged
  // point's source and target are the κ-weighted means (the plain average for equal weights),
  // its κ the sum: the least-squares data term of the cluster, up to a constant.
  std::vector<MergedPoint> merged;
  merged.reserve(src.size());
  for (std::size_t i = 0; i < src.size(); ++i) {
    const double k = weight.empty() ? 1.0 : weight[i];
    MergedPoint* into = nullptr;
    for (MergedPoint& m : merged) {
      if ((m.first - src[i]).norm() < options.merge_px) {
        into = &m;
        break;
      }
    }
    if (into == nullptr) {
      merged.emplace_back();
      into = &merged.back();
      into->first = src[i];
    }
    into->src_sum += k * src[i];
    into->dst_sum += k * dst[i];
    into->weight += k;
  }
  const std::size_t n = merged.size();
  if (n < 3) {
    return make_error("fit_tps: ", n, " distinct point(s) after merging ", src.size(), " input point(s) closer than merge_px = ",
                      num(options.merge_px), " px. Violated constraint: at least 3 distinct points");
  }

  Tps2d t;
  t.merged = static_cast<int>(src.size() - n);
  std::vector<Eigen::Vector2d> s_px(n), d_px(n);
  std::vector<double> kappa(n);
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    s_px[i] = merged[i].src_sum / merged[i].weight;
    d_px[i] = merged[i].dst_sum / merged[i].weight;
    kappa[i] = merged[i].weight;
    centre += s_px[i];
  }
  centre /= static_cast<double>(n);
  double ms = 0.0;
  for (const Eigen::Vector2d& s : s_px) ms += (s - centre).squaredNorm();
  const double scale = std::sqrt(ms / static_cast<double>(n));
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    return make_error("fit_tps: the source points' RMS spread is ", num(scale), " px. Violated constraint: > 0 and finite");
  }
  t.centre = centre;
  t.scale = scale;

  std::vector<Eigen::Vector2d> q(n), e(n);
  Eigen::MatrixX2d centred(n, 2);
  for (std::size_t i = 0; i < n; ++i) {
    q[i] = (s_px[i] - centre) / scale;
    e[i] = (d_px[i] - centre) / scale;
    centred.row(static_cast<Eigen::Index>(i)) = q[i].transpose();
  }

  // Collinear (or nearly): the affine part is undetermined across the line; fall back to the
  // similarity, which a line's points do determine.
  const Eigen::JacobiSVD<Eigen::MatrixX2d> svd(centred);
  const Eigen::Vector2d sigma = svd.singularValues();
  if (sigma(1) < options.collinear_ratio * sigma(0)) {
    fit_similarity(q, e, kappa, t);
    return t;
  }

  const Eigen::Index N = static_cast<Eigen::Index>(n);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(N + 3, N + 3);
  Eigen::MatrixX2d rhs = Eigen::MatrixX2d::Zero(N + 3, 2);
  for (Eigen::Index i = 0; i < N; ++i) {
    for (Eigen::Index j = i + 1; j < N; ++j) {
      const double u = kernel_from_sq((q[i] - q[j]).squaredNorm());
      L(i, j) = u;
      L(j, i) = u;
    }
    L(i, i) = options.lambda / kappa[i];
    L(i, N) = 1.0;
    L(i, N + 1) = q[i].x();
    L(i, N + 2) = q[i].y();
    L(N, i) = 1.0;
    L(N + 1, i) = q[i].x();
    L(N + 2, i) = q[i].y();
    rhs.row(i) = e[i].transpose();
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(L);
  const Eigen::MatrixX2d x = qr.solve(rhs);
  // Backward error of the solve: ~1e-16 for a regular system, O(1) for an inconsistent one.
  const double rel = (L * x - rhs).norm() / (L.norm() * x.norm() + rhs.norm());
  if (!x.allFinite() || !(rel < 1e-9)) {
    return make_error("fit_tps: the spline system of ", n, " points is singular (relative residual ", num(rel),
                      "); the points may be nearly collinear (sigma2 / sigma1 = ", num(sigma(1) / sigma(0)),
                      ", collinear_ratio = ", num(options.collinear_ratio), ")");
  }
  t.kind = Tps2d::Kind::Spline;
  t.centres = std::move(q);
  t.w.resize(n);
  for (Eigen::Index i = 0; i < N; ++i) t.w[static_cast<std::size_t>(i)] = x.row(i).transpose();
  t.a0 = x.row(N).transpose();
  // T(q) = a0 + A q: column c of A is the coefficient of q's coordinate c.
  t.A.col(0) = x.row(N + 1).transpose();
  t.A.col(1) = x.row(N + 2).transpose();
  return t;
}

double tps_residual_px(const Tps2d& t, std::span<const Eigen::Vector2d> src, std::span<const Eigen::Vector2d> dst) {
  const std::size_t n = std::min(src.size(), dst.size());
  if (n == 0) return 0.0;
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) sum += (t(src[i]) - dst[i]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(n));
}

}  // namespace anatomirror::correct
