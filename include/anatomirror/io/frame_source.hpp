#pragma once
/// \file
/// One interface for every input a command plays: a recording folder with depth, colour and
/// body-index frames, a skeleton-only file (NTU, BVH, Azure CSV) or, in the kinect module, the
/// live virtual Kinect. Downstream code sees `FrameSource` only, never which one it is.
///
/// The recording writer writes the same frames back (docs/formats.md, recording version 2):
/// depth as 16-bit PNG, body index as 8-bit PNG, colour as an MP4 (mp4v) or one JPEG per
/// frame, the bodies as bodies.csv, all under a temporary folder renamed into place by
/// finish(), so an interrupted write never leaves a half recording under the final name.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/io/camera_fit.hpp"

namespace anatomirror::io {

struct SourceInfo {
  std::string source;           ///< what it is, for messages and reports (path and format)
  double nominal_fps = 30.0;    ///< Hz
  std::int64_t frame_count = -1;  ///< frames it will give; -1 when unknown
  bool has_depth = false;
  bool has_colour = false;
  bool has_body_index = false;
  /// The body index is estimated by the source from depth and the skeleton
  /// (io/depth_silhouette.hpp: sources with depth and bodies but no sensor body index, e.g.
  /// Azure Kinect recordings), not the sensor's own; has_body_index is then true too.
  bool body_index_from_depth = false;
  core::CameraModel depth_camera = core::kinect_v2_depth();
  core::CameraModel colour_camera = core::kinect_v2_color();
  /// Where the cameras were fitted to the source's own pixels (NTU files, io/ntu.hpp): how
  /// well, and what was held fixed or why it fell back; nullopt for cameras read or assumed.
  std::optional<CameraFit> depth_fit;
  std::optional<CameraFit> colour_fit;
  /// A sensor running by itself (a device, a network stream): always played in real time
  /// (pipeline::Feed), its frames dropped when the mirror falls behind.
  bool live = false;
  /// next() must be called on the thread that opened the source (the virtual Kinect renders
  /// each frame with GL in its own context).
  bool thread_bound = false;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual const SourceInfo& info() const = 0;
  /// Fills `frame` with the next frame (storage reused); false after the last one. An error
  /// names the file and the frame; a recording then fails the same way until rewind().
  virtual Result<bool> next(core::SensorFrame& frame) = 0;
  /// Back to the first frame.
  virtual Status rewind() = 0;
  /// The whole body stream at once, when the source holds it without decoding images
  /// (recordings, skeleton files, the virtual Kinect); nullopt otherwise. read_bodies uses it.
  virtual std::optional<core::BodyStream> body_stream() const { return std::nullopt; }
};

/// A skeleton-only source over a stream already in memory (frames numbered from 0).
std::unique_ptr<FrameSource> body_stream_source(core::BodyStream stream);

/// Any input io::detect_format knows: a recording folder (with or without images) or a
/// skeleton file. Fails with the reader's message.
Result<std::unique_ptr<FrameSource>> open_source(const std::filesystem::path& input);

/// Every body frame of the source (rewinds first and after). Fails on the first bad frame.
/// A recording's bodies come from its bodies.csv, checked at open, without decoding images.
Result<core::BodyStream> read_bodies(FrameSource& source);

enum class ColourEncoding : std::uint8_t { Mp4v = 0, Jpeg = 1 };

struct RecordingWriterOptions {
  ColourEncoding colour = ColourEncoding::Mp4v;
  int jpeg_quality = 90;        ///< 1..100
  int png_compression = 1;      ///< 0..9 (zlib level; 1 is fast)
  std::string source;           ///< manifest `source`
  double nominal_fps = 30.0;
  /// The cameras the frames were taken with, written to the manifest (with R_KD, t_KD).
  core::CameraModel depth_camera = core::kinect_v2_depth();
  core::CameraModel colour_camera = core::kinect_v2_color();
  Status validate() const;
};

/// Writes a recording frame by frame. `open` creates `<folder>.partial` (removing a stale
/// one); `finish` writes bodies.csv and manifest.json there and renames it to `folder`
/// (replacing an existing recording). Destroying an unfinished writer removes the partial folder.
class RecordingWriter {
 public:
  static Result<RecordingWriter> open(const std::filesystem::path& folder, const RecordingWriterOptions& options);
  RecordingWriter(RecordingWriter&&) noexcept;
  RecordingWriter& operator=(RecordingWriter&&) noexcept;
  ~RecordingWriter();
  /// Appends one frame. The first frame fixes which images the recording has and their
  /// sizes; later frames must have the same (else an error naming the frame).
  Status write(const core::SensorFrame& frame);
  /// Folder where files beside the recording can be written before finish (e.g. ground truth).
  const std::filesystem::path& partial_folder() const;
  Status finish();
  std::int64_t frames_written() const;
  struct Impl;
 private:
  explicit RecordingWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace anatomirror::io
