#include "anatomirror/core/camera.hpp"

namespace anatomirror::core {

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& p_D) const {
  const Eigen::Vector3d p_K = R_KD * p_D + t_KD;
  if (!(p_K.z() > 1e-3)) return std::nullopt;
  return Eigen::Vector2d(fx * p_K.x() / p_K.z() + cx, -fy * p_K.y() / p_K.z() + cy);
}

Eigen::Vector3d CameraModel::unproject(const Eigen::Vector2d& uv, double z) const {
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
  return color.project(depth.unproject(uv_D, z_D));
}

}  // namespace anatomirror::core
