#pragma once
/// \file
/// Kinect v2 camera models: project camera-space points (`p_D`, m) to pixels `uv`
/// (column, row) of the depth (512 × 424) and colour (1920 × 1080) images.
///
/// The SDK images are horizontally mirrored relative to a pinhole view from the sensor:
/// u grows with +x. The defaults are least-squares fits over 29,169 tracked joints of real
/// NTU RGB+D files (../shared/reference/anchors.md §2); the colour fit folds the
/// colour–depth baseline into its intrinsics (residual up to ~29 px near the sensor).

#include <optional>

#include <Eigen/Core>

namespace anatomirror::core {

/// Brown–Conrady lens distortion exactly as the Azure Kinect SDK applies it
/// (`transformation_project_internal` in its intrinsic_transformation.c, model
/// K4A_CALIBRATION_LENS_DISTORTION_MODEL_BROWN_CONRADY), in this project's image-oriented
/// normalised coordinates: x = (u − cx)/fx grows with u, y = (v − cy)/fy grows with v (down).
/// Forward map, undistorted → distorted: with (x', y') = (x − codx, y − cody), r² = x'² + y'²,
///   d  = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶),
///   x_d = x' d + (r² + 2x'²) p2 + 2 x'y' p1 + codx,
///   y_d = y' d + (r² + 2y'²) p1 + 2 x'y' p2 + cody.
/// All zero (the default) is the identity: the pinhole model and its behaviour are unchanged.
struct BrownConrady {
  double k1 = 0, k2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0;  ///< radial (rational) terms
  double p1 = 0, p2 = 0;      ///< tangential terms
  double codx = 0, cody = 0;  ///< centre of distortion, normalised units
  /// Largest r (normalised units) the model is valid for (the SDK's metric radius); points
  /// beyond it do not project. 0: no limit.
  double max_radius = 0;

  /// True when every coefficient is zero (no distortion).
  bool is_identity() const;
  /// Distorted normalised point of the undistorted `xy`; nullopt beyond max_radius.
  std::optional<Eigen::Vector2d> distort(const Eigen::Vector2d& xy) const;
  /// Undistorted normalised point whose distort() is `xy_d`: the SDK's inverse (a closed-form
  /// first guess refined by up to 20 Gauss–Newton passes); nullopt when it does not converge
  /// to 1e-6 px² (with `fx`, `fy` the pixel scale the residual is measured in), as the SDK's.
  std::optional<Eigen::Vector2d> undistort(const Eigen::Vector2d& xy_d, double fx = 1.0,
                                           double fy = 1.0) const;
};

/// Pinhole camera with the SDK's mirrored image axes: u = fx·x/z + cx, v = −fy·y/z + cy,
/// where (x, y, z) = R_KD·p_D + t_KD is the point in this camera's frame K. With a
/// `distortion`, (x/z, −y/z) passes through BrownConrady::distort before fx, fy, cx, cy.
struct CameraModel {
  int width = 0;             ///< px
  int height = 0;            ///< px
  double fx = 0, fy = 0;     ///< px per unit of x/z, y/z
  double cx = 0, cy = 0;     ///< px
  Eigen::Matrix3d R_KD = Eigen::Matrix3d::Identity();  ///< rotation depth → this camera
  Eigen::Vector3d t_KD = Eigen::Vector3d::Zero();      ///< m, depth origin in this camera
  BrownConrady distortion;  ///< lens distortion; identity (none) by default

  /// Pixel of a camera-space point; nullopt when behind the camera (z ≤ 1 mm) or outside the
  /// distortion model's radius.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_D) const;
  /// Camera-space point (depth frame D) at pixel uv and depth z (m, along this camera's axis).
  /// Where the distortion cannot be inverted the closed-form first guess is used; see
  /// try_unproject to tell.
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv, double z) const;
  /// As unproject, nullopt where the distortion cannot be inverted at uv.
  std::optional<Eigen::Vector3d> try_unproject(const Eigen::Vector2d& uv, double z) const;
  /// True when uv lies inside the image.
  bool contains(const Eigen::Vector2d& uv) const;
};

/// Kinect v2 depth camera, 512 × 424 (anchors.md §2 fit).
CameraModel kinect_v2_depth();
/// Kinect v2 colour camera, 1920 × 1080 (anchors.md §2 fit).
CameraModel kinect_v2_color();

/// Depth-to-colour mapping: the colour pixel of the depth pixel uv_D at depth z_D (m). With
/// distortion this is the Azure Kinect SDK's k4a_calibration_2d_to_2d: undistort in the depth
/// camera, move into the colour camera, distort there; nullopt where either step is invalid.
std::optional<Eigen::Vector2d> depth_to_color(const CameraModel& depth, const CameraModel& color,
                                              const Eigen::Vector2d& uv_D, double z_D);

}  // namespace anatomirror::core
