#pragma once
// Pieces of a sensor frame the per-frame commands (`render`, `run`, `view`) take the same way:
// the colour image as the background of the overlay, and the main user's raw skeleton with its
// body-index slot.
#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/render/image.hpp"

namespace anatomirror::apps {

/// The frame's colour image as the background at width × height px (storage reused): its buffer
/// is taken over when the sizes match (`colour` keeps the old background's buffer; a source
/// refills it on its next frame), else it is resized (INTER_AREA). False, `background`
/// untouched, when the frame has no colour.
inline bool take_colour(core::ColourImage& colour, int width, int height, render::ImageRGB8& background) {
  if (colour.empty()) return false;
  background.resize(width, height);
  if (colour.width == width && colour.height == height) {
    std::swap(background.rgb, colour.rgb);
  } else {
    const cv::Mat src(colour.height, colour.width, CV_8UC3, colour.rgb.data());
    cv::Mat dst(height, width, CV_8UC3, background.rgb.data());
    cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);
  }
  return true;
}

/// The raw skeleton of body `id` in a sensor frame and its slot in the frame's body index.
struct RawBody {
  const core::Body* body = nullptr;                   ///< nullptr: not in this frame
  std::uint8_t slot = core::BodyIndexImage::kNoBody;  ///< kNoBody: not in the body index
};
inline RawBody raw_body(const core::SensorFrame& frame, std::uint64_t id) {
  RawBody r;
  for (std::size_t b = 0; b < frame.bodies.bodies.size(); ++b) {
    if (frame.bodies.bodies[b].id != id) continue;
    r.body = &frame.bodies.bodies[b];
    if (b < frame.body_slot.size()) r.slot = frame.body_slot[b];
  }
  return r;
}

}  // namespace anatomirror::apps
