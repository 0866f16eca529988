#pragma once
/// \file
/// Readers of body-tracking streams. Each validates its input and converts to the library's
/// units and frame once, here at the edge: metres, Kinect v2 camera space (`p_D`, +y up,
/// +z away from the sensor, +x toward a facing person's right), microseconds.
/// Errors name the file and the line (text formats) or frame, the value and what was expected.

#include <filesystem>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::io {

/// NTU RGB+D `.skeleton` text (Kinect v2 SDK output): LF or CRLF, 0..n bodies per frame,
/// all-zero leaf orientations (→ identity). Timestamps are frame index × 1/30 s.
Result<core::BodyStream> read_ntu_skeleton(const std::filesystem::path& file);

/// Options for turning a BVH clip into a 25-joint Kinect-style stream.
struct BvhOptions {
  double target_fps = 30.0;        ///< resample to this rate (nearest frame); ≤ 0 keeps all frames
  double distance_m = 2.5;         ///< the middle of the subject's path: this far in front of the sensor
  double sensor_height_m = 0.6;    ///< sensor above the floor (paper §3: 60 cm)
  bool face_sensor = true;         ///< rotate about the vertical so the subject starts facing the sensor
  Status validate() const;
};

/// A BVH clip mapped onto the Kinect v2 topology (CMU MB, MAX, DAZ and MocapNET hybrid
/// skeletons; joint names matched by table). All joints are Tracked; orientations identity.
Result<core::BodyStream> read_bvh(const std::filesystem::path& file, const BvhOptions& options = {});

/// Azure Kinect body tracking CSV (`timestamp;body_idx;NAME (c);NAME (x);…`, 32 joints, mm,
/// +y down) mapped onto the 25-joint topology; confidence 2 → Tracked, 1 → Inferred,
/// 0 → NotTracked. If `azure_orientations.csv` sits beside a `*positions.csv` file, it is
/// not needed: orientations are left identity.
Result<core::BodyStream> read_azure_kinect_csv(const std::filesystem::path& file);

/// Input formats `read_any` knows.
enum class StreamFormat { NtuSkeleton, Bvh, AzureKinectCsv, Recording };

/// Detects the format from the path (folder with manifest.json, extension, CSV header).
Result<StreamFormat> detect_format(const std::filesystem::path& input);

/// Reads any supported input (see StreamFormat); BVH uses default BvhOptions.
Result<core::BodyStream> read_any(const std::filesystem::path& input);

}  // namespace anatomirror::io
