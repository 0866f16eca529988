#pragma once
/// \file
/// The project's own recording format (docs/formats.md): a folder with `manifest.json`
/// (format, version, units, cameras, joint names, source, software version, streams) and
/// `bodies.csv` (one row per body per frame). Version 1 holds the body stream only; version 2
/// (written by io::RecordingWriter, frame_source.hpp) adds depth, colour and body-index frames.

#include <filesystem>
#include <string>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::io {

/// The recording version write_recording and io::RecordingWriter write. read_recording and
/// io::open_source read every version from kRecordingOldestVersion to this one.
inline constexpr int kRecordingFormatVersion = 2;
/// The oldest version still read: 1, the body stream alone.
inline constexpr int kRecordingOldestVersion = 1;

/// Writes `stream` into `folder` (created if missing; existing manifest and bodies replaced):
/// a version-2 recording whose image streams are all absent (null).
Status write_recording(const std::filesystem::path& folder, const core::BodyStream& stream);

/// Reads the body stream of a recording folder, version 1 or 2 (written by write_recording or
/// RecordingWriter, or by hand, following docs/formats.md). A version-2 folder's image streams
/// are checked in the manifest only and otherwise ignored; io::open_source plays them.
Result<core::BodyStream> read_recording(const std::filesystem::path& folder);

}  // namespace anatomirror::io
