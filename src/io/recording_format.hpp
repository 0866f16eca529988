#pragma once
/// \file
/// Private pieces of the recording format (docs/formats.md) shared by recording.cpp
/// (write_recording, read_recording) and frame_source.cpp (RecordingWriter, open_source):
/// the manifest as parsed, bodies.csv text in both directions, and the checks the writers
/// apply before a byte is written.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::io::detail {

inline constexpr std::string_view kManifestName = "manifest.json";
inline constexpr std::string_view kBodiesName = "bodies.csv";

/// One image stream of a version-2 recording. `path` is as written in the manifest, relative
/// to the folder: a per-frame pattern with one "%06d" ("depth/%06d.png") or, for colour, one
/// video file ("color.mp4"). Empty when the recording has no such stream.
struct ImageStream {
  std::string path;
  int width = 0;   ///< px
  int height = 0;  ///< px
  bool present() const { return !path.empty(); }
  /// True for a single video file, false for one image file per frame.
  bool is_video() const;
};

/// What a manifest says, checked (docs/formats.md, manifest.json).
struct RecordingManifest {
  int version = 0;
  std::string source;
  double nominal_fps = 30.0;
  std::int64_t frame_count = 0;
  std::filesystem::path bodies;      ///< relative to the folder
  ImageStream depth;                 ///< version 2: 16-bit grey PNG, mm
  ImageStream colour;                ///< version 2: MP4 or 8-bit JPEG/PNG per frame
  ImageStream body_index;            ///< version 2: 8-bit grey PNG, slot or 255
  std::filesystem::path body_slots;  ///< version 2, relative; empty when absent
  /// The cameras (version 2 reads them, with the extrinsics R_KD/t_KD if given; version 1's
  /// are informational and these stay the Kinect v2 defaults).
  core::CameraModel depth_camera = core::kinect_v2_depth();
  core::CameraModel colour_camera = core::kinect_v2_color();
};

/// Reads and checks `folder`/manifest.json: a missing folder or manifest, invalid JSON and
/// every documented manifest error. Throws ParseError: call inside `guarded`.
RecordingManifest read_manifest(const std::filesystem::path& folder);

/// Reads and checks the body stream `folder`/`manifest.bodies`. Throws ParseError.
core::BodyStream read_bodies_csv(const std::filesystem::path& folder,
                                 const RecordingManifest& manifest);

/// Everything read_bodies_csv would reject in one frame (non-finite values, a timestamp not
/// after `previous`'s, non-unit orientations, invalid states), named "<where>, body b, joint J".
/// `previous` is null for the first frame.
Status validate_body_frame(std::string_view where, const core::BodyFrame& frame,
                           const core::BodyFrame* previous);

/// bodies.csv text for `stream` (header, one row per body per frame, one per empty frame).
std::string bodies_csv(const core::BodyStream& stream);

/// manifest.json text for `stream` with `layout`'s version and, for version 2, its image
/// streams and body slots (the layout's source, rate and frame count are the stream's).
std::string manifest_text(const core::BodyStream& stream, const RecordingManifest& layout);

/// Writes `text` to `file` through `<file>.tmp` and a rename, so a reader never sees half a file.
Status write_text(const std::filesystem::path& file, std::string_view text);

/// The file of frame `index` of a per-frame pattern ("depth/%06d.png" → "depth/000012.png").
std::string frame_file_name(std::string_view pattern, std::int64_t index);

}  // namespace anatomirror::io::detail
