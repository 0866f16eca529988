#pragma once
/// \file
/// Writes Azure Kinect recordings (the k4arecorder's Matroska layout, docs/formats.md "Azure
/// Kinect recording (.mkv)") with libavformat, and the two documents that go with one: the
/// device calibration (`calibration.json`, the SDK's format) of given camera models, and the
/// Body Tracking SDK offline processor's JSON of a body stream. io/mkv.hpp reads all three back.
///
/// Conventions are the reader's (io/mkv.hpp): images arrive mirrored (u grows with +x of D) and
/// are written un-mirrored, as the device sees; depth and IR 16-bit big-endian (b16g); camera
/// space D is the Azure depth camera's frame turned 180° about z; timestamps are device µs.
/// Matroska via libavformat keeps block times in ms (its muxer's fixed TimestampScale of
/// 1,000,000 ns; the recorder writes 1,000 ns), so a capture's time reads back within 0.5 ms.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/io/mkv.hpp"

namespace anatomirror::io {

struct MkvWriterOptions {
  K4aDepthMode depth_mode = K4aDepthMode::NfovUnbinned;  ///< Off: no DEPTH or IR track
  bool ir = true;                                        ///< an IR track beside DEPTH
  K4aColourResolution colour = K4aColourResolution::R1080p;  ///< Off: no COLOR track
  int jpeg_quality = 90;                                 ///< the COLOR track's MJPEG, 1..100
  double fps = 30.0;                                     ///< 5, 15 or 30 (k4a_fps_t)
  std::string calibration_json;  ///< the attachment (k4a_calibration_json); required
  std::int64_t start_offset_us = 0;  ///< K4A_START_OFFSET_NS / 1000: device time of file time 0
  std::string serial = "virtual";    ///< K4A_DEVICE_SERIAL_NUMBER
  /// Checks every field (the calibration parses, the modes are not both Off, the rate); the
  /// error names the field, its value and the constraint.
  Status validate() const;
};

/// A recording written capture by capture. open() writes to `<file>.partial`, finish() renames
/// it to `file`; destroying an unfinished writer removes the partial file.
class MkvWriter {
 public:
  static Result<MkvWriter> open(const std::filesystem::path& file, const MkvWriterOptions& options);
  MkvWriter(MkvWriter&&) noexcept;
  MkvWriter& operator=(MkvWriter&&) noexcept;
  ~MkvWriter();

  /// Appends one capture: `depth` (and `ir` when options.ir) of the depth mode's size, `colour`
  /// of the colour resolution's, mirrored as the reader delivers them; an image a track needs
  /// missing or of another size is an error naming the capture. `timestamp_us` is device time
  /// (≥ start_offset_us, increasing).
  Status write(const MkvCapture& capture);
  /// Writes the trailer and renames the file into place.
  Status finish();
  std::int64_t captures_written() const;
  struct Impl;

 private:
  explicit MkvWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// The calibration.json of a depth camera in depth mode `mode` and a colour camera at
/// `resolution` (this project's conventions, as k4a_depth_camera / k4a_colour_camera return
/// them: their exact inverse, so reading it back gives the same models). Either camera's size
/// must be its mode's; the colour camera's R_KD, t_KD are its extrinsics.
Result<std::string> k4a_calibration_json(const core::CameraModel& depth, K4aDepthMode mode,
                                         const core::CameraModel& colour, K4aColourResolution resolution);

/// The depth mode a depth image of `width` × `height` px fits into: the smallest Azure depth
/// mode at least that size, padded centrally (WFOV 2×2 binned, 512 × 512, for the Kinect v2's
/// 512 × 424); nullopt when none is large enough.
struct K4aDepthPadding {
  K4aDepthMode mode = K4aDepthMode::Off;
  int left = 0, top = 0;  ///< px of no reading added left and top (the rest right and bottom)
};
std::optional<K4aDepthPadding> k4a_depth_padding(int width, int height);
/// `camera` moved onto the padded grid (size and principal point).
core::CameraModel padded_camera(const core::CameraModel& camera, const K4aDepthPadding& padding);

/// The Body Tracking SDK offline processor's JSON of `stream`: per frame `timestamp_usec`,
/// `frame_id`, `num_bodies`, `bodies[]` with `body_id`, `joint_positions` (32 × 3, mm, Azure
/// depth camera) and `joint_orientations` (32 × 4 wxyz, identity); `joint_names`. The 25 joints
/// go to the 32 through io/azure_joints.hpp's mapping, inverted: each Azure joint of a Kinect
/// v2 joint is that joint; CLAVICLE_LEFT/RIGHT lie either side of SpineShoulder toward the
/// shoulders (their midpoint is SpineShoulder, as the reader derives it); SPINE_CHEST halfway
/// up SpineMid–SpineShoulder; NOSE, EYE_*, EAR_* at the head, offset along the shoulders' line.
std::string k4abt_json(const core::BodyStream& stream);

}  // namespace anatomirror::io
