#pragma once
/// \file
/// The project's own recording format (docs/formats.md): a folder with `manifest.json`
/// (format, version, units, cameras, joint names, source, software version, streams) and
/// `bodies.csv` (one row per body per frame). The manifest reserves entries for depth,
/// colour and body-index frames that later stages add.

#include <filesystem>
#include <string>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::io {

inline constexpr int kRecordingFormatVersion = 1;

/// Writes `stream` into `folder` (created if missing; existing manifest and bodies replaced).
Status write_recording(const std::filesystem::path& folder, const core::BodyStream& stream);

/// Reads a recording folder written by write_recording (or by hand, following docs/formats.md).
Result<core::BodyStream> read_recording(const std::filesystem::path& folder);

}  // namespace anatomirror::io
