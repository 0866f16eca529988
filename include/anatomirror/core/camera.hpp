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

/// Pinhole camera with the SDK's mirrored image axes: u = fx·x/z + cx, v = −fy·y/z + cy,
/// where (x, y, z) = R_KD·p_D + t_KD is the point in this camera's frame K.
struct CameraModel {
  int width = 0;             ///< px
  int height = 0;            ///< px
  double fx = 0, fy = 0;     ///< px per unit of x/z, y/z
  double cx = 0, cy = 0;     ///< px
  Eigen::Matrix3d R_KD = Eigen::Matrix3d::Identity();  ///< rotation depth → this camera
  Eigen::Vector3d t_KD = Eigen::Vector3d::Zero();      ///< m, depth origin in this camera

  /// Pixel of a camera-space point; nullopt when behind the camera (z ≤ 1 mm).
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_D) const;
  /// Camera-space point (depth frame D) at pixel uv and depth z (m, along this camera's axis).
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv, double z) const;
  /// True when uv lies inside the image.
  bool contains(const Eigen::Vector2d& uv) const;
};

/// Kinect v2 depth camera, 512 × 424 (anchors.md §2 fit).
CameraModel kinect_v2_depth();
/// Kinect v2 colour camera, 1920 × 1080 (anchors.md §2 fit).
CameraModel kinect_v2_color();

/// Depth-to-colour mapping: the colour pixel of the depth pixel uv_D at depth z_D (m).
std::optional<Eigen::Vector2d> depth_to_color(const CameraModel& depth, const CameraModel& color,
                                              const Eigen::Vector2d& uv_D, double z_D);

}  // namespace anatomirror::core
