#pragma once
/// \file
/// Fitting a camera model to a sensor's own 3D ↔ 2D pairs: camera-space points `p_D` (m, depth
/// frame D) and the pixels `uv` (column, row) the sensor's coordinate mapper put them at. NTU
/// RGB+D files carry such pairs for every joint (colorX/Y, depthX/Y), so each file's own colour
/// camera can be recovered instead of assuming one Kinect v2 for all (issue 21).
///
/// The model is core::CameraModel's: u = fx·x/z + cx, v = −fy·y/z + cy with
/// (x, y, z) = R_KD·p_D + t_KD. The fit (Hartley & Zisserman 2003, §7.1 DLT, §7.2 gold standard):
///  1. a linear start: the normalised DLT of the 3 × 4 projection, decomposed into K·[R | t];
///     where the points are too close to a plane for it, the fallback's R_KD, t_KD with the
///     intrinsics solved linearly (u and v are linear in fx, cx and fy, cy once R, t are fixed);
///  2. Levenberg–Marquardt on the reprojection error (Marquardt 1963), rotation updated on the
///     left by a rotation vector;
///  3. points further than max(outlier_px, 5 × the median residual) dropped, and step 2 again.
/// Parameters the points cannot separate are held fixed, in this order, until the remaining ones
/// are determined (column-normalised Jacobian condition number ≤ max_condition): t_KD at the
/// fallback's, then R_KD too, then the principal point, then fx = fy. Points at one distance
/// cannot tell t_x, t_y from cx, cy (both shift the image) nor t_z from fx, fy (both scale it).
/// `CameraFit::constraints` says which were held. Too few points, points whose pixels span less
/// than 5 % of the image's diagonal, no rung determined and plausible (focal lengths within a
/// factor 2 of the fallback's, principal point in the image, within 0.5 m and 30° of the
/// fallback), or a result that still misses by more than max_median_px, falls back to the given model with a warning: a fallback is data,
/// not an error.

#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::io {

/// A camera-space point and the pixel where the sensor saw it.
struct CameraPoint {
  Eigen::Vector3d p_D = Eigen::Vector3d::Zero();  ///< m, depth camera frame D
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();   ///< px (column, row) in the fitted camera's image
};

struct CameraFitOptions {
  /// false: R_KD and t_KD stay the fallback's and only fx, fy, cx, cy are fitted (the depth
  /// camera, whose frame D is the points' own).
  bool fit_extrinsics = true;
  int min_points = 30;          ///< fewer usable points: fall back (≥ 8)
  double outlier_px = 3.0;      ///< px; points further than max(outlier_px, 5 × median) are dropped (> 0)
  double max_median_px = 2.0;   ///< px; a fit with a larger median residual falls back (> 0)
  double max_condition = 1e5;   ///< largest accepted condition number of the column-normalised Jacobian (> 1)
  int max_iterations = 100;     ///< Levenberg–Marquardt iterations per solve (≥ 1)
  /// Ceres-style: "CameraFitOptions::min_points = 3. Violated constraint: min_points >= 8".
  Status validate() const;
};

/// A fitted camera and how well it explains its points.
struct CameraFit {
  core::CameraModel camera;  ///< the fitted model; the fallback when !fitted
  bool fitted = false;
  /// What was held fixed because the points could not determine it, e.g. "t_KD fixed
  /// at the fallback's"; empty when every parameter was fitted.
  std::string constraints;
  std::string warning;   ///< why the fit fell back; empty when fitted
  int points = 0;        ///< usable points given (finite, in front of the camera, inside the image)
  int inliers = 0;       ///< points the final fit used (points less outliers)
  double median_px = 0;  ///< reprojection error of `camera` over the inliers, px
  double p95_px = 0;
  double max_px = 0;
  double fallback_median_px = 0;  ///< the fallback model's error over the same points, px
  double fallback_p95_px = 0;
};

/// Fits `fallback`'s kind of camera (its image size) to `points`. Errors only for invalid
/// options or a fallback without an image size; too few or degenerate points give a CameraFit
/// with fitted = false, camera = fallback and a warning.
Result<CameraFit> fit_camera(std::span<const CameraPoint> points, const core::CameraModel& fallback,
                             const CameraFitOptions& options = {});

/// Reprojection errors |project(p_D) − uv| of `camera` on `points`, px; a point behind the
/// camera counts as +infinity.
std::vector<double> reprojection_errors(const core::CameraModel& camera,
                                        std::span<const CameraPoint> points);

/// The q-quantile (0..1, linear interpolation) of `values`; 0 when empty.
double quantile(std::vector<double> values, double q);

}  // namespace anatomirror::io
