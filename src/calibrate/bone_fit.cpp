// Bone lengths by sphere fit (calibrate/body_size.hpp).
#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "anatomirror/calibrate/body_size.hpp"
#include "stats.hpp"

namespace anatomirror::calibrate {

using core::JointId;
using Eigen::Vector3d;

std::string name(LengthSource s) {
  switch (s) {
    case LengthSource::SphereFit: return "sphere_fit";
    case LengthSource::Template: return "template";
    case LengthSource::Stature: return "stature";
  }
  return "?";
}

namespace {

struct Sample {
  Vector3d v;    // child - parent, m
  int side;      // 0 the bone, 1 its mirror
  double w = 1;  // weight: 1 with both ends Tracked
};

}  // namespace

BoneFit fit_bone(const core::BodyStream& stream, std::uint64_t body_id, const core::Bone& bone,
                 const std::vector<bool>& use_frame, const BoneFitOptions& o) {
  const core::Bone mirrored{core::mirror(bone.parent), core::mirror(bone.child)};
  const bool two_sides = mirrored.child != bone.child;
  std::vector<Sample> samples;
  samples.reserve(stream.frames.size() * 2);
  for (std::size_t i = 0; i < stream.frames.size(); ++i) {
    if (!use_frame.empty() && (i >= use_frame.size() || !use_frame[i])) continue;
    for (const auto& b : stream.frames[i].bodies) {
      if (b.id != body_id) continue;
      for (int side = 0; side < (two_sides ? 2 : 1); ++side) {
        const core::Bone& bb = side == 0 ? bone : mirrored;
        const auto& p = b[bb.parent];
        const auto& c = b[bb.child];
        // An Inferred joint is "calculated from surrounding joint data" (SDK): typically drawn
        // toward its parent, which shortens the bone it ends but moves the bone it starts
        // sideways. So an Inferred child end is not used, an Inferred parent end counts for
        // less; it is often the one that shows the bone turned (the hip behind a raised thigh).
        if (p.state == core::TrackingState::NotTracked || c.state != core::TrackingState::Tracked) continue;
        const Vector3d v = c.p_D - p.p_D;
        if (!v.allFinite() || v.norm() < 1e-3) continue;
        const bool inferred = p.state == core::TrackingState::Inferred;
        samples.push_back({v, side, inferred ? o.inferred_weight : 1.0});
      }
    }
  }
  BoneFit fit;
  if (samples.empty()) return fit;
  std::vector<double> lengths;
  lengths.reserve(samples.size());
  for (const auto& s : samples) lengths.push_back(s.v.norm());
  double L = detail::median(lengths);
  std::array<Vector3d, 2> delta{Vector3d::Zero(), Vector3d::Zero()};
  std::vector<bool> inlier(samples.size(), true);
  double sigma = 0.01;  // residual SD, m; re-estimated each iteration
  const int nparams = two_sides ? 7 : 4;
  for (int iter = 0; iter < 12; ++iter) {
    // Robust scale and inliers from the current fit.
    std::vector<double> abs_r;
    abs_r.reserve(samples.size());
    for (const auto& s : samples) abs_r.push_back(std::abs((s.v - delta[s.side]).norm() - L));
    std::vector<double> tracked_r;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      if (samples[k].w >= 1.0) tracked_r.push_back(abs_r[k]);
    }
    sigma = std::max(0.003, 1.4826 * detail::median(tracked_r.empty() ? abs_r : tracked_r));
    for (std::size_t k = 0; k < samples.size(); ++k) inlier[k] = abs_r[k] <= o.outlier_sigmas * sigma;
    // Gauss-Newton step on (L, δ0[, δ1]) with the prior δ ~ N(0, σ_δ² I): the prior's weight
    // relative to a sample is σ² / σ_δ².
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nparams, nparams);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(nparams);
    for (std::size_t k = 0; k < samples.size(); ++k) {
      if (!inlier[k]) continue;
      const Sample& s = samples[k];
      const Vector3d w = s.v - delta[s.side];
      const double n = w.norm();
      if (n < 1e-6) continue;
      const double r = n - L;
      Eigen::VectorXd J = Eigen::VectorXd::Zero(nparams);
      J(0) = -1.0;
      J.segment<3>(1 + 3 * s.side) = -w / n;
      H += s.w * J * J.transpose();
      g += s.w * J * r;
    }
    // The Kinect's errors are correlated over frames (one offset per pose, AR(1) jitter), so the
    // samples are not independent: the prior counts as if there were only `independent_samples`.
    double n_used = 0;
    for (std::size_t k = 0; k < samples.size(); ++k) n_used += inlier[k] ? samples[k].w : 0.0;
    const double prior = std::max(1.0, n_used / o.independent_samples) * (sigma * sigma) /
                         (o.offset_prior_sd_m * o.offset_prior_sd_m);
    for (int side = 0; side < (two_sides ? 2 : 1); ++side) {
      H.block<3, 3>(1 + 3 * side, 1 + 3 * side) += prior * Eigen::Matrix3d::Identity();
      g.segment<3>(1 + 3 * side) += prior * delta[side];
    }
    const Eigen::VectorXd step = H.ldlt().solve(-g);
    // Posterior SD of L: the Gauss-Newton covariance, inflated for the correlated samples.
    const Eigen::MatrixXd cov = H.ldlt().solve(Eigen::MatrixXd::Identity(nparams, nparams));
    fit.sd_m = sigma * std::sqrt(std::max(0.0, cov(0, 0)) * std::max(1.0, n_used / o.independent_samples));
    if (!step.allFinite()) break;
    L += step(0);
    for (int side = 0; side < (two_sides ? 2 : 1); ++side) delta[side] += step.segment<3>(1 + 3 * side);
    if (step.norm() < 1e-6) break;
  }
  // Report: residual, samples, spread of the directions used.
  double ss = 0;
  int used = 0, tracked = 0;
  std::vector<Vector3d> dirs;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    if (!inlier[k]) continue;
    const Vector3d w = samples[k].v - delta[samples[k].side];
    if (samples[k].w >= 1.0) {
      ss += std::pow(w.norm() - L, 2);
      ++tracked;
    }
    ++used;
    dirs.push_back(w.normalized());
  }
  // How far the bone turned: the second eigenvalue of the directions' scatter (0 for one
  // direction, 0.5 for two equally used directions at right angles), as an angle.
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& d : dirs) scatter += d * d.transpose();
  double spread = 0;
  if (!dirs.empty()) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter / static_cast<double>(dirs.size()));
    spread = std::asin(std::sqrt(std::clamp(es.eigenvalues()(1), 0.0, 1.0)));
  }
  // Jitter across the bone lengthens every observed vector: E|v| ≈ L + σ²/L for a per-axis σ of
  // the difference (two perpendicular axes, σ²/(2L) each). The radial residual estimates σ.
  const double sigma_r = tracked > 0 ? std::sqrt(ss / tracked) : 0.0;
  if (L > 2 * sigma_r) L -= sigma_r * sigma_r / L;
  fit.length_m = L;
  fit.samples = used;
  fit.residual_mm = 1000.0 * sigma_r;
  fit.spread_rad = spread;
  fit.offset_mm = 1000.0 * (two_sides ? 0.5 * (delta[0].norm() + delta[1].norm()) : delta[0].norm());
  fit.reliable = used >= o.min_samples && spread >= o.min_spread_rad && std::isfinite(L) && L > 0.005;
  return fit;
}

}  // namespace anatomirror::calibrate
