// Azure Kinect calibration JSON (the k4arecorder's calibration.json attachment, the device's
// factory calibration) and the per-mode camera models the Azure Kinect SDK derives from it.
//
// Parsing follows the SDK's calibration.c (fill_in_camera_cal_data): the cameras are found by
// `Location` (CALIBRATION_CameraLocationD0 depth, CALIBRATION_CameraLocationPV0 colour); the 14
// model parameters are k4a_calibration_intrinsic_parameters_t's order, cx, cy, fx, fy, k1–k6,
// codx, cody, p2, p1 (p2 before p1); `Rt` is world → camera with the depth camera the world
// (identity), translation in metres; a MetricRadius ≤ 1e-4 means "not estimated" and becomes
// 1.7 (about 120° of view), as in the SDK.
//
// Modes follow mode_specific_calibration.c: the stored intrinsics are for the full sensor,
// normalised, with (0, 0) at the top-left pixel's corner; a mode scales them to its binned
// resolution, subtracts its crop offset, and moves the origin to the top-left pixel's centre
// (−½). A legacy 16:9 colour calibration is first brought to 4:3. Then the image is mirrored
// for this project (include/anatomirror/io/mkv.hpp): u = W − 1 − u_A, which is the same
// Brown–Conrady model with codx and p2 negated (x → −x in x_d = x'd + (r² + 2x'²)p2 + 2x'y'p1).

#include <array>
#include <cmath>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "anatomirror/io/json_limits.hpp"
#include "anatomirror/io/mkv.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {
using nlohmann::json;

constexpr std::string_view kDepthLocation = "CALIBRATION_CameraLocationD0";
constexpr std::string_view kColourLocation = "CALIBRATION_CameraLocationPV0";
constexpr std::string_view kBrownConrady = "CALIBRATION_LensDistortionModelBrownConrady";
constexpr int kModelParameters = 14;

// A calibration error: "<source>: <where>: <what> (got <got>, expected <expected>)".
struct CalibrationError {
  Error error;
};

[[noreturn]] void fail(const std::string& source, std::string_view where, std::string_view what,
                       std::string_view got, std::string_view expected) {
  throw CalibrationError{make_error(source, ": ", where, ": ", what, " (got ", got, ", expected ",
                                    expected, ")")};
}

std::string kind(const json& j) {
  return j.is_null() ? "null" : std::string(j.type_name());
}

const json& member(const std::string& source, std::string_view where, const json& object,
                   const char* name, std::string_view expected) {
  auto it = object.find(name);
  if (it == object.end()) fail(source, where, std::string(name) + " is missing", "no such member", expected);
  return *it;
}

double number(const std::string& source, std::string_view where, const json& j, const std::string& name) {
  if (!j.is_number()) fail(source, where, name + " is not a number", kind(j), "a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(source, where, name + " is not finite", detail::format_brief(v), "a finite number");
  return v;
}

std::vector<double> numbers(const std::string& source, std::string_view where, const json& j,
                            const std::string& name, std::size_t at_least, std::size_t at_most) {
  if (!j.is_array()) fail(source, where, name + " is not an array", kind(j), "an array of numbers");
  if (j.size() < at_least || j.size() > at_most) {
    fail(source, where, name + " has the wrong length", std::to_string(j.size()) + " numbers",
         at_least == at_most ? std::to_string(at_least) : std::to_string(at_least) + " to " + std::to_string(at_most));
  }
  std::vector<double> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    out.push_back(number(source, where, j[i], name + "[" + std::to_string(i) + "]"));
  }
  return out;
}

int sensor_size(const std::string& source, std::string_view where, const json& camera, const char* name) {
  const double v = number(source, where, member(source, where, camera, name, "the sensor size in px"), name);
  if (v != std::floor(v) || v < 1 || v > 16384) {
    fail(source, where, std::string(name) + " is not a sensor size", detail::format_brief(v),
         "a whole number of px, 1 to 16384");
  }
  return static_cast<int>(v);
}

K4aCameraCalibration parse_camera(const std::string& source, const std::string& where, const json& camera) {
  K4aCameraCalibration c;
  const json& intrinsics = member(source, where, camera, "Intrinsics", "an object with the lens model");
  if (!intrinsics.is_object()) fail(source, where, "Intrinsics is not an object", kind(intrinsics), "an object");
  const json& type = member(source, where, intrinsics, "ModelType", std::string(kBrownConrady));
  if (!type.is_string() || type.get<std::string>() != kBrownConrady) {
    fail(source, where, "Intrinsics.ModelType is not supported",
         type.is_string() ? detail::quote(type.get<std::string>()) : kind(type), kBrownConrady);
  }
  const double count = number(source, where, member(source, where, intrinsics, "ModelParameterCount", "14"),
                              "Intrinsics.ModelParameterCount");
  if (count != kModelParameters) {
    fail(source, where, "Intrinsics.ModelParameterCount is not the Brown-Conrady model's", detail::format_brief(count),
         "14");
  }
  const std::vector<double> p =
      numbers(source, where, member(source, where, intrinsics, "ModelParameters", "14 numbers"),
              "Intrinsics.ModelParameters", kModelParameters, kModelParameters);
  c.cx = p[0], c.cy = p[1], c.fx = p[2], c.fy = p[3];
  c.k1 = p[4], c.k2 = p[5], c.k3 = p[6], c.k4 = p[7], c.k5 = p[8], c.k6 = p[9];
  c.codx = p[10], c.cody = p[11], c.p2 = p[12], c.p1 = p[13];
  if (!(c.fx > 0 && c.fy > 0 && c.fx < 10 && c.fy < 10)) {
    fail(source, where, "focal length (ModelParameters[2], [3]) is out of range",
         detail::format_brief(c.fx) + ", " + detail::format_brief(c.fy), "0 < fx, fy < 10 (normalised by the sensor size)");
  }
  if (!(std::abs(c.cx) < 10 && std::abs(c.cy) < 10)) {
    fail(source, where, "principal point (ModelParameters[0], [1]) is out of range",
         detail::format_brief(c.cx) + ", " + detail::format_brief(c.cy), "|cx|, |cy| < 10 (normalised by the sensor size)");
  }
  const double radius = number(source, where, member(source, where, camera, "MetricRadius", "a number"), "MetricRadius");
  if (radius < 0 || radius > 100) fail(source, where, "MetricRadius is out of range", detail::format_brief(radius), "0 to 100");
  c.metric_radius = radius <= 1e-4 ? 1.7 : radius;  // the SDK's default for "not estimated"
  const json& rt = member(source, where, camera, "Rt", "an object with Rotation and Translation");
  if (!rt.is_object()) fail(source, where, "Rt is not an object", kind(rt), "an object");
  const std::vector<double> r = numbers(source, where, member(source, where, rt, "Rotation", "9 numbers"), "Rt.Rotation", 9, 9);
  const std::vector<double> t =
      numbers(source, where, member(source, where, rt, "Translation", "3 numbers (m)"), "Rt.Translation", 3, 3);
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) c.R(i, k) = r[static_cast<std::size_t>(3 * i + k)];
  }
  const double orthonormality = (c.R * c.R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(orthonormality < 1e-3) || !(c.R.determinant() > 0)) {
    fail(source, where, "Rt.Rotation is not a rotation",
         "|R Rᵀ − I| up to " + detail::format_brief(orthonormality) + ", det " + detail::format_brief(c.R.determinant()),
         "an orthonormal matrix with det +1, row-major");
  }
  c.t_m = Eigen::Vector3d(t[0], t[1], t[2]);
  if (!(c.t_m.norm() < 1.0)) {
    fail(source, where, "Rt.Translation is too far from the depth camera", detail::format_brief(c.t_m.norm()) + " m",
         "less than 1 m (the file's unit is metres)");
  }
  c.sensor_width = sensor_size(source, where, camera, "SensorWidth");
  c.sensor_height = sensor_size(source, where, camera, "SensorHeight");
  return c;
}

// k4a_camera_calibration_mode_info_t: binned resolution, crop offset, output resolution.
struct ModeInfo {
  int binned_w, binned_h, crop_x, crop_y, out_w, out_h;
};

ModeInfo depth_mode_info(K4aDepthMode mode) {
  switch (mode) {
    case K4aDepthMode::Nfov2x2Binned: return {512, 512, 96, 90, 320, 288};
    case K4aDepthMode::NfovUnbinned: return {1024, 1024, 192, 180, 640, 576};
    case K4aDepthMode::Wfov2x2Binned: return {512, 512, 0, 0, 512, 512};
    case K4aDepthMode::WfovUnbinned:
    case K4aDepthMode::PassiveIr: return {1024, 1024, 0, 0, 1024, 1024};
    case K4aDepthMode::Off: break;
  }
  return {0, 0, 0, 0, 0, 0};
}

ModeInfo colour_mode_info(K4aColourResolution r) {
  switch (r) {
    case K4aColourResolution::R720p: return {1280, 960, 0, 120, 1280, 720};
    case K4aColourResolution::R1080p: return {1920, 1440, 0, 180, 1920, 1080};
    case K4aColourResolution::R1440p: return {2560, 1920, 0, 240, 2560, 1440};
    case K4aColourResolution::R1536p: return {2048, 1536, 0, 0, 2048, 1536};
    case K4aColourResolution::R2160p: return {3840, 2880, 0, 360, 3840, 2160};
    case K4aColourResolution::R3072p: return {4096, 3072, 0, 0, 4096, 3072};
    case K4aColourResolution::Off: break;
  }
  return {0, 0, 0, 0, 0, 0};
}

// The mode's pixel camera, mirrored, in this camera's own frame (R_KD, t_KD left to the caller).
core::CameraModel mode_camera(const K4aCameraCalibration& c, const ModeInfo& m) {
  core::CameraModel cam;
  cam.width = m.out_w;
  cam.height = m.out_h;
  cam.fx = c.fx * m.binned_w;
  cam.fy = c.fy * m.binned_h;
  const double cx_A = c.cx * m.binned_w - m.crop_x - 0.5;  // pixel-centred, Azure's u axis
  cam.cx = (m.out_w - 1) - cx_A;                            // mirrored
  cam.cy = c.cy * m.binned_h - m.crop_y - 0.5;
  core::BrownConrady& d = cam.distortion;
  d.k1 = c.k1, d.k2 = c.k2, d.k3 = c.k3, d.k4 = c.k4, d.k5 = c.k5, d.k6 = c.k6;
  d.p1 = c.p1;
  d.p2 = -c.p2;      // mirrored x
  d.codx = -c.codx;  // mirrored x
  d.cody = c.cody;
  d.max_radius = c.metric_radius;
  return cam;
}

}  // namespace

std::optional<K4aDepthMode> k4a_depth_mode_from_tag(std::string_view tag) {
  if (tag == "OFF") return K4aDepthMode::Off;
  if (tag == "NFOV_2X2BINNED" || tag == "NFOV_2x2BINNED") return K4aDepthMode::Nfov2x2Binned;
  if (tag == "NFOV_UNBINNED") return K4aDepthMode::NfovUnbinned;
  if (tag == "WFOV_2X2BINNED" || tag == "WFOV_2x2BINNED") return K4aDepthMode::Wfov2x2Binned;
  if (tag == "WFOV_UNBINNED") return K4aDepthMode::WfovUnbinned;
  if (tag == "PASSIVE_IR") return K4aDepthMode::PassiveIr;
  return std::nullopt;
}

std::string_view k4a_depth_mode_name(K4aDepthMode mode) {
  switch (mode) {
    case K4aDepthMode::Off: return "OFF";
    case K4aDepthMode::Nfov2x2Binned: return "NFOV_2X2BINNED";
    case K4aDepthMode::NfovUnbinned: return "NFOV_UNBINNED";
    case K4aDepthMode::Wfov2x2Binned: return "WFOV_2X2BINNED";
    case K4aDepthMode::WfovUnbinned: return "WFOV_UNBINNED";
    case K4aDepthMode::PassiveIr: return "PASSIVE_IR";
  }
  return "OFF";
}

Eigen::Vector2i k4a_depth_size(K4aDepthMode mode) {
  const ModeInfo m = depth_mode_info(mode);
  return {m.out_w, m.out_h};
}

std::optional<K4aColourResolution> k4a_colour_resolution_of(int width, int height) {
  for (K4aColourResolution r : {K4aColourResolution::R720p, K4aColourResolution::R1080p, K4aColourResolution::R1440p,
                                K4aColourResolution::R1536p, K4aColourResolution::R2160p, K4aColourResolution::R3072p}) {
    const ModeInfo m = colour_mode_info(r);
    if (m.out_w == width && m.out_h == height) return r;
  }
  return std::nullopt;
}

Result<K4aCalibration> parse_k4a_calibration(std::string_view text, const std::string& source) {
  if (Status s = check_json_depth(text, source); !s) return s.error();
  try {
    const json doc = json::parse(text.begin(), text.end());
    const std::string top = "CalibrationInformation";
    if (!doc.is_object()) fail(source, "top level", "not a JSON object", kind(doc), "{\"CalibrationInformation\": ...}");
    const json& info = member(source, "top level", doc, "CalibrationInformation", "the Azure Kinect calibration object");
    if (!info.is_object()) fail(source, top, "not an object", kind(info), "an object with Cameras");
    const json& cameras = member(source, top, info, "Cameras", "an array of cameras");
    if (!cameras.is_array()) fail(source, top, "Cameras is not an array", kind(cameras), "an array of cameras");
    K4aCalibration out;
    bool depth = false, colour = false;
    for (std::size_t i = 0; i < cameras.size(); ++i) {
      const std::string where = "Cameras[" + std::to_string(i) + "]";
      const json& camera = cameras[i];
      if (!camera.is_object()) fail(source, where, "not an object", kind(camera), "a camera object");
      const json& location = member(source, where, camera, "Location", "a camera location string");
      if (!location.is_string()) fail(source, where, "Location is not a string", kind(location), "a string");
      const std::string loc = location.get<std::string>();
      if (loc == kDepthLocation && !depth) {
        out.depth = parse_camera(source, where + " (depth, " + loc + ")", camera);
        depth = true;
      } else if (loc == kColourLocation && !colour) {
        out.colour = parse_camera(source, where + " (colour, " + loc + ")", camera);
        colour = true;
      }
    }
    if (!depth) {
      fail(source, top + ".Cameras", "no depth camera", std::to_string(cameras.size()) + " cameras",
           "one with Location " + std::string(kDepthLocation));
    }
    if (!colour) {
      fail(source, top + ".Cameras", "no colour camera", std::to_string(cameras.size()) + " cameras",
           "one with Location " + std::string(kColourLocation));
    }
    if (out.depth.sensor_width != 1024 || out.depth.sensor_height != 1024) {
      fail(source, "depth camera", "sensor size is not the Azure Kinect depth sensor's",
           std::to_string(out.depth.sensor_width) + " x " + std::to_string(out.depth.sensor_height), "1024 x 1024");
    }
    const int w = out.colour.sensor_width, h = out.colour.sensor_height;
    if (w * 3 / 4 != h && w * 9 / 16 != h) {
      fail(source, "colour camera", "sensor size is neither 4:3 nor 16:9", std::to_string(w) + " x " + std::to_string(h),
           "4096 x 3072 (or a legacy 16:9 calibration)");
    }
    return out;
  } catch (const CalibrationError& e) {
    return e.error;
  } catch (const json::exception& e) {
    return make_error(source, ": not valid calibration JSON (", e.what(), ")");
  } catch (const std::bad_alloc&) {
    return make_error(source, ": out of memory while reading the calibration");
  }
}

Result<K4aCalibration> read_k4a_calibration(const std::filesystem::path& file) {
  Result<std::string> text = detail::read_file(file);
  if (!text) return text.error();
  return parse_k4a_calibration(*text, file.string());
}

Result<core::CameraModel> k4a_depth_camera(const K4aCalibration& calibration, K4aDepthMode mode) {
  if (mode == K4aDepthMode::Off) return make_error("depth camera: the depth mode is OFF (expected a depth mode)");
  return mode_camera(calibration.depth, depth_mode_info(mode));
}

Result<core::CameraModel> k4a_colour_camera(const K4aCalibration& calibration, K4aColourResolution resolution) {
  if (resolution == K4aColourResolution::Off) return make_error("colour camera: the colour resolution is OFF");
  K4aCameraCalibration c = calibration.colour;
  if (c.sensor_width * 9 / 16 == c.sensor_height) {
    // Legacy 16:9 calibration → 4:3, still normalised (mode info {4096, 2304}, {0, −384},
    // {4096, 3072} without pixel centring).
    c.cy = (c.cy * 2304 + 384) / 3072;
    c.fy = c.fy * 2304 / 3072;
  }
  core::CameraModel cam = mode_camera(c, colour_mode_info(resolution));
  // Depth → colour as the SDK's transformation_get_extrinsic_transformation: both Rt are
  // world → camera, and the world is the depth camera (its Rt is the identity in every file
  // seen, composed anyway).
  const K4aCameraCalibration& d = calibration.depth;
  const Eigen::Matrix3d R_cd = c.R * d.R.transpose();
  const Eigen::Vector3d t_cd = c.t_m - R_cd * d.t_m;
  const Eigen::Matrix3d F = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  cam.R_KD = F * R_cd * F;
  cam.t_KD = F * t_cd;
  return cam;
}

}  // namespace anatomirror::io
