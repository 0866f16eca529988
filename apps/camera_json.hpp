#pragma once
// A source's cameras in a command's report (docs/formats.md, "Track report"): the model in the
// recording manifest's convention (core::CameraModel::project), and, where it was fitted to the
// source's own pixels (NTU files), how well.
#include <nlohmann/json.hpp>

#include "anatomirror/core/camera.hpp"
#include "anatomirror/io/frame_source.hpp"

namespace anatomirror::apps {

/// {width, height, fx, fy, cx, cy (px), R_KD (9, row-major), t_KD_m (3, m)}, plus the
/// distortion-free pinhole's fit: fitted, residual_px {median, p95, max}, points, inliers,
/// default_residual_px {median, p95} (the fallback model on the same points), constraints and
/// warning when there are any.
inline nlohmann::json camera_json(const core::CameraModel& c, const io::CameraFit* fit = nullptr) {
  nlohmann::json j{{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}};
  nlohmann::json r = nlohmann::json::array();
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) r.push_back(c.R_KD(row, col));
  }
  j["R_KD"] = r;
  j["t_KD_m"] = {c.t_KD.x(), c.t_KD.y(), c.t_KD.z()};
  if (fit == nullptr) {
    j["fitted"] = false;
    return j;
  }
  j["fitted"] = fit->fitted;
  j["residual_px"] = {{"median", fit->median_px}, {"p95", fit->p95_px}, {"max", fit->max_px}};
  j["points"] = fit->points;
  j["inliers"] = fit->inliers;
  j["default_residual_px"] = {{"median", fit->fallback_median_px}, {"p95", fit->fallback_p95_px}};
  if (!fit->constraints.empty()) j["constraints"] = fit->constraints;
  if (!fit->warning.empty()) j["warning"] = fit->warning;
  return j;
}

/// The source's colour camera: camera_json with SourceInfo::colour_fit.
inline nlohmann::json colour_camera_json(const io::SourceInfo& info) {
  return camera_json(info.colour_camera, info.colour_fit ? &*info.colour_fit : nullptr);
}

/// The source's depth camera: camera_json with SourceInfo::depth_fit.
inline nlohmann::json depth_camera_json(const io::SourceInfo& info) {
  return camera_json(info.depth_camera, info.depth_fit ? &*info.depth_fit : nullptr);
}

}  // namespace anatomirror::apps
