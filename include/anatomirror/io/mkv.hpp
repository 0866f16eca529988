#pragma once
/// \file
/// Azure Kinect and Orbbec Femto (K4A wrapper) recordings, read without the Azure SDK: the
/// k4arecorder's Matroska file (docs/formats.md, "Azure Kinect recording (.mkv)"), its
/// `calibration.json` attachment, and the Body Tracking SDK offline processor's JSON.
///
/// Conventions at the edge, converted once here:
/// - Images are delivered mirrored left–right, as the Kinect v2 SDK's are (core/sensor_frame.hpp:
///   u grows with +x of camera space D), so the Azure pixel u_A becomes u = W − 1 − u_A.
/// - Camera space D is the Azure depth camera's frame turned 180° about z (R_DA = diag(−1, −1, 1),
///   io/azure_joints.hpp); metres; timestamps are the device's, microseconds.
/// - Depth is mm along the depth camera's axis, 0 where there is no reading (as k4a).
/// The cameras follow the SDK's mode-specific calibration (its mode_specific_calibration.c) and
/// lens model (intrinsic_transformation.c), so depth maps to colour as k4a_calibration_2d_to_2d.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/io/frame_source.hpp"

namespace anatomirror::io {

/// k4a_depth_mode_t, as the recorder's K4A_DEPTH_MODE tag spells it.
enum class K4aDepthMode { Off, Nfov2x2Binned, NfovUnbinned, Wfov2x2Binned, WfovUnbinned, PassiveIr };
/// k4a_color_resolution_t.
enum class K4aColourResolution { Off, R720p, R1080p, R1440p, R1536p, R2160p, R3072p };

/// Mode from its tag text ("NFOV_UNBINNED", "WFOV_2X2BINNED", ...; the legacy "NFOV_2x2BINNED"
/// spelling too); nullopt when unknown.
std::optional<K4aDepthMode> k4a_depth_mode_from_tag(std::string_view tag);
/// The tag text of a mode ("OFF" for Off).
std::string_view k4a_depth_mode_name(K4aDepthMode mode);
/// Depth image size of a mode, px (0 × 0 for Off).
Eigen::Vector2i k4a_depth_size(K4aDepthMode mode);
/// Colour resolution of an image size (1280 × 720 → R720p, ...); nullopt for any other size.
std::optional<K4aColourResolution> k4a_colour_resolution_of(int width, int height);

/// One camera of calibration.json as stored: intrinsics normalised by the sensor size with
/// (0, 0) at the top-left pixel's corner, for the full sensor (depth 1024 × 1024, colour
/// 4096 × 3072, or a legacy 16:9 colour calibration), in the Azure camera's own axes.
struct K4aCameraCalibration {
  int sensor_width = 0, sensor_height = 0;  ///< px
  double cx = 0, cy = 0, fx = 0, fy = 0;    ///< normalised by sensor_width, sensor_height
  double k1 = 0, k2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0, codx = 0, cody = 0, p1 = 0, p2 = 0;
  double metric_radius = 1.7;  ///< normalised units; the SDK's 1.7 where the file has ≤ 1e-4
  /// Extrinsics from the depth camera (Azure axes): p_camera = R · p_depth + t.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_m = Eigen::Vector3d::Zero();  ///< m (the file's unit)
};

/// The device calibration of a recording: depth (CALIBRATION_CameraLocationD0) and colour
/// (CALIBRATION_CameraLocationPV0) cameras.
struct K4aCalibration {
  K4aCameraCalibration depth;
  K4aCameraCalibration colour;
};

/// Parses Azure Kinect calibration JSON (`CalibrationInformation.Cameras[]`, each with
/// `Intrinsics.ModelParameters` (14 numbers: cx, cy, fx, fy, k1–k6, codx, cody, p2, p1),
/// `ModelType` Brown–Conrady, `MetricRadius`, `Rt`, `SensorWidth`, `SensorHeight`, `Location`).
/// `source` names the text in errors (a file, or "recording.mkv: calibration.json attachment").
/// Errors name the camera and field, the value and what was expected.
Result<K4aCalibration> parse_k4a_calibration(std::string_view json, const std::string& source);
/// parse_k4a_calibration of a file.
Result<K4aCalibration> read_k4a_calibration(const std::filesystem::path& file);

/// The depth camera of `mode` (Off: error) in the project's conventions (mirrored, frame D):
/// R_KD identity, distortion from the file. The SDK's transformation_get_mode_specific_
/// camera_calibration: cx = cx_n · binned_w − crop_x − ½, fx = fx_n · binned_w, likewise y.
Result<core::CameraModel> k4a_depth_camera(const K4aCalibration& calibration, K4aDepthMode mode);
/// The colour camera at `resolution` in the project's conventions, with R_KD, t_KD (m) from the
/// depth camera: R_KD = F·R·F, t_KD = F·t with F = diag(−1, −1, 1).
Result<core::CameraModel> k4a_colour_camera(const K4aCalibration& calibration,
                                            K4aColourResolution resolution);

/// Options for reading the offline processor's JSON.
struct K4abtJsonOptions {
  /// Added to every `timestamp_usec` (µs); the MKV source sets nothing here (the file's
  /// timestamps are the device's, as the MKV's).
  std::int64_t time_offset_us = 0;
};

/// The Body Tracking SDK offline processor's JSON (`frames[]` with `timestamp_usec`,
/// `num_bodies`, `bodies[]` with `body_id`, `joint_positions` (32 × 3, mm, depth camera) and
/// `joint_orientations` (32 × 4, wxyz); top-level `joint_names` (optional; the SDK's order when
/// absent), `start_offset_usec`, `k4abt_sdk_version`, `source_file`, `bone_list` ignored),
/// mapped onto the 25 joints (io/azure_joints.hpp). Every joint is Tracked (the file has no
/// confidences); orientations are checked (finite, unit) and left identity, as the CSV reader's.
/// Errors name the file and the frame (and body, joint): wrong joint counts, NaNs, time going
/// backwards, num_bodies differing from the bodies listed, a repeated body_id.
Result<core::BodyStream> parse_k4abt_json(std::string_view json, const std::string& source,
                                          const K4abtJsonOptions& options = {});
/// parse_k4abt_json of a file.
Result<core::BodyStream> read_k4abt_json(const std::filesystem::path& file,
                                         const K4abtJsonOptions& options = {});

/// What a recording holds, read from its tracks, tags and attachment.
struct MkvInfo {
  std::string file;
  K4aDepthMode depth_mode = K4aDepthMode::Off;      ///< K4A_DEPTH_MODE
  std::string colour_mode;                          ///< K4A_COLOR_MODE, e.g. "MJPG_720P"
  std::string colour_format;                        ///< "MJPG", "NV12", "YUY2", "BGRA"; empty: none
  int colour_width = 0, colour_height = 0;
  bool has_depth = false, has_ir = false, has_colour = false;
  std::int64_t start_offset_us = 0;  ///< K4A_START_OFFSET_NS / 1000: device time of file time 0
  std::int64_t depth_delay_us = 0;   ///< K4A_DEPTH_DELAY_NS / 1000
  std::string serial;                ///< K4A_DEVICE_SERIAL_NUMBER
  double nominal_fps = 30.0;         ///< from the tracks' frame duration; 30 when absent
  K4aCalibration calibration;        ///< the calibration.json attachment
  std::string calibration_json;      ///< the attachment as stored
};

/// One capture: the images the recorder grouped under one instant.
struct MkvCapture {
  std::int64_t index = 0;         ///< capture number, from 0
  std::int64_t timestamp_us = 0;  ///< device time: the depth image's (colour's when no depth)
  core::ColourImage colour;       ///< RGB8, mirrored; empty when absent in this capture
  core::DepthImage16 depth;       ///< mm, mirrored; empty when absent
  core::DepthImage16 ir;          ///< IR brightness (16-bit), mirrored; empty when absent
};

/// Reads a recording capture by capture. Bad input (not Matroska, truncated, corrupt blocks,
/// missing tracks or calibration, images of the wrong size) is an error naming the file and
/// the capture; never a crash.
class MkvReader {
 public:
  /// Opens and checks the file's header, tracks, tags and calibration.
  static Result<MkvReader> open(const std::filesystem::path& file);
  /// The same from bytes in memory (fuzzing, tests); `name` labels errors.
  static Result<MkvReader> open_bytes(std::string bytes, const std::string& name);
  MkvReader(MkvReader&&) noexcept;
  MkvReader& operator=(MkvReader&&) noexcept;
  ~MkvReader();

  const MkvInfo& info() const;
  /// The next capture (storage reused); false after the last. `decode` false skips image
  /// decoding (timestamps only).
  Result<bool> next(MkvCapture& capture, bool decode = true);
  /// Back to the first capture.
  Status rewind();
  struct Impl;

 private:
  explicit MkvReader(std::unique_ptr<Impl> impl);
  static Result<MkvReader> open_impl(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// True when `input` names a Matroska recording by extension (.mkv, any case).
bool is_mkv_path(const std::filesystem::path& input);

/// The body-tracking JSON found beside `mkv` by name: `<stem>.json`, `<stem>_bodies.json`,
/// `<stem>_body_tracking.json`, then `body_tracking.json` in the same folder; empty if none.
std::filesystem::path find_bodies_beside(const std::filesystem::path& mkv);

/// A FrameSource over a recording: colour (RGB8), depth (mm), the body index estimated from
/// depth and the bodies (io/depth_silhouette.hpp; has_body_index and body_index_from_depth
/// true when the file has depth), cameras from the calibration, bodies from `bodies_json` (or the
/// JSON found beside the MKV when `bodies_json` is empty; none when there is neither). Every
/// body frame must fall on a capture's depth timestamp (± 1 ms): a JSON not made from this
/// recording is an error naming its frame. Captures without a body frame have no bodies.
Result<std::unique_ptr<FrameSource>> open_mkv_source(const std::filesystem::path& mkv,
                                                     const std::filesystem::path& bodies_json = {});

/// open_source with a body-tracking JSON for an MKV input; without one (empty path) the same
/// as open_source(input). A JSON with any other input is an error.
Result<std::unique_ptr<FrameSource>> open_source(const std::filesystem::path& input,
                                                 const std::filesystem::path& bodies_json);

}  // namespace anatomirror::io
