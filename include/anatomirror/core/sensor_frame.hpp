#pragma once
/// \file
/// One instant of an RGB-D body-tracking sensor (Kinect v2): the body frame plus, when the
/// source has them, the depth, colour and body-index images of the same instant.
///
/// Image convention: row 0 is the image top, pixels row-major and tightly packed, pixel (u, v)
/// centred at the continuous coordinate core::CameraModel::project returns. The images are the
/// SDK's (already mirrored: u grows with +x). An image with width 0 is absent in this frame.
/// Storage is reused across frames: FrameSource::next fills a caller-owned SensorFrame.

#include <cstdint>
#include <vector>

#include "anatomirror/core/body.hpp"

namespace anatomirror::core {

/// Depth along the depth camera's axis, mm; 0 where the sensor gave no reading.
struct DepthImage16 {
  int width = 0;   ///< px (Kinect v2: 512)
  int height = 0;  ///< px (Kinect v2: 424)
  std::vector<std::uint16_t> mm;
  void resize(int w, int h) { width = w; height = h; mm.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h)); }
  std::uint16_t at(int u, int v) const { return mm[static_cast<std::size_t>(v) * width + u]; }
  bool empty() const { return width == 0; }
};

/// 8-bit RGB colour (Kinect v2: 1920 × 1080), R first.
struct ColourImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
  void resize(int w, int h) { width = w; height = h; rgb.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3); }
  bool empty() const { return width == 0; }
};

/// Body index on the depth grid: the body's slot 0..5, or kNoBody.
struct BodyIndexImage {
  static constexpr std::uint8_t kNoBody = 255;
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> index;
  void resize(int w, int h) { width = w; height = h; index.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h)); }
  std::uint8_t at(int u, int v) const { return index[static_cast<std::size_t>(v) * width + u]; }
  bool empty() const { return width == 0; }
};

struct SensorFrame {
  std::int64_t index = 0;  ///< frame number in its stream, from 0
  BodyFrame bodies;        ///< skeletons; bodies.timestamp_us is the frame's time
  DepthImage16 depth;      ///< empty when the source has no depth
  ColourImage colour;      ///< empty when the source has no colour
  BodyIndexImage body_index;  ///< empty when the source has none
  /// Slot in body_index of each body in `bodies` (same order); empty when no body index.
  std::vector<std::uint8_t> body_slot;
};

}  // namespace anatomirror::core
