#pragma once
/// \file
/// The alignment coefficient η of paper §5, per anatomy region and frame: the share of a
/// region's anatomy pixels that fall inside the user's silhouette (the sensor's body index).
/// η = 1 when the anatomy lies wholly on the user. Because η alone rewards shrinking the
/// anatomy, `coverage` is reported beside it: the share of the user's silhouette pixels that
/// some anatomy region covers. Both are measured on the depth grid.

#include <array>
#include <cstdint>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/render/image.hpp"

namespace anatomirror::correct {

struct EtaFrame {
  /// Per region: inside / anatomy pixels; NaN where the region drew nothing.
  std::array<double, anatomy::kRegionCount> eta{};
  std::array<long, anatomy::kRegionCount> anatomy_pixels{};
  std::array<long, anatomy::kRegionCount> inside_pixels{};
  double eta_all = 0.0;      ///< all regions' pixels together (a pixel of two regions counts twice)
  double coverage = 0.0;     ///< user pixels under some anatomy / user pixels; NaN without user pixels
  long user_pixels = 0;
};

/// `layers[r]`: region r rendered with the depth camera (alpha ≥ `min_alpha` = anatomy), each
/// the body index's size; `slot`: the user's value in `body_index`. Warped layers are sampled
/// bilinearly, which gives their outline a fringe of partly covered pixels: the corrector counts
/// a pixel when it is at least half covered (min_alpha = 128), before and after alike. Fails on
/// a size mismatch or min_alpha = 0.
/// A box of pixels, inclusive: u0..u1, v0..v1.
struct PixelBox {
  int u0 = 0, v0 = 0, u1 = -1, v1 = -1;
  bool empty() const { return u1 < u0 || v1 < v0; }
};

/// `box` (optional): the pixels to look at; every anatomy and user pixel must lie inside it
/// (the corrector passes the bounding box of both), which saves the rest of the image.
Result<EtaFrame> measure_eta(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                             const core::BodyIndexImage& body_index, std::uint8_t slot, std::uint8_t min_alpha = 1,
                             const PixelBox* box = nullptr);

}  // namespace anatomirror::correct
