#pragma once
/// \file
/// Regularised, weighted thin-plate spline in the image plane (paper §5.2.2, Eq. 1–4; Bookstein
/// 1989): the map T(p) = a0 + A·p + Σᵢ wᵢ·U(|p − cᵢ|), U(r) = r²·log r, fitted from source
/// points sᵢ (anatomy features and landmarks) to targets dᵢ (depth features and Kinect
/// landmarks) by minimising Σᵢ κᵢ·|T(sᵢ) − dᵢ|² + λ·(bending energy).
///
/// Units: points in image px. λ is scale-free: the points are centred and divided by their RMS
/// distance from the centroid before the fit (so λ = 0.01, the paper's value, means the same
/// smoothing at 512×424 as at 1920×1080); T maps px to px.
///
/// Degenerate sets (OpenCV's TPS fails silently on them; ../shared/reference/anchors.md §6):
/// points closer than `merge_px` are merged (weights added, targets averaged); fewer than 3
/// distinct points fail; a collinear set (second singular value of the centred points below
/// `collinear_ratio` times the first) falls back to the best similarity transform
/// (rotation, uniform scale, translation) and says so in `Tps2d::kind`.

#include <span>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/core/result.hpp"

namespace anatomirror::correct {

struct TpsOptions {
  double lambda = 0.01;          ///< regularisation (≥ 0) on the normalised points; see the file comment
  double merge_px = 0.5;         ///< points closer than this are merged, px (> 0)
  double collinear_ratio = 0.02; ///< σ₂/σ₁ below this: collinear, similarity fallback (∈ (0, 1))
  /// Fails on negative λ or a bad merge_px / collinear_ratio, naming the field.
  Status validate() const;
};

/// A fitted map, px → px. Evaluating it allocates nothing.
struct Tps2d {
  enum class Kind { Spline, Similarity };
  Kind kind = Kind::Spline;
  // Normalisation: q = (p − centre) / scale; T(p) = centre_out + scale·(a0 + A q + Σ wᵢ U(|q − cᵢ|)),
  // so that the spline's coefficients stay in normalised units.
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double scale = 1.0;
  Eigen::Vector2d a0 = Eigen::Vector2d::Zero();
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  std::vector<Eigen::Vector2d> centres;  ///< cᵢ, normalised (empty for a similarity)
  std::vector<Eigen::Vector2d> w;        ///< wᵢ, normalised
  int merged = 0;                        ///< how many input points were merged into others

  Eigen::Vector2d operator()(const Eigen::Vector2d& p_px) const;
};

/// Fits T with T(src[i]) ≈ dst[i]. `weight` (κᵢ > 0, the data term's weight per point; empty:
/// all 1) has src.size() entries. Fails on size mismatches, non-finite or non-positive input,
/// or fewer than 3 distinct points, with the reason.
Result<Tps2d> fit_tps(std::span<const Eigen::Vector2d> src, std::span<const Eigen::Vector2d> dst,
                      std::span<const double> weight, const TpsOptions& options = {});

/// RMS of |T(src[i]) − dst[i]| over the points, px.
double tps_residual_px(const Tps2d& t, std::span<const Eigen::Vector2d> src, std::span<const Eigen::Vector2d> dst);

}  // namespace anatomirror::correct
