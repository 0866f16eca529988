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
Result<EtaFrame> measure_eta(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                             const core::BodyIndexImage& body_index, std::uint8_t slot, std::uint8_t min_alpha = 1);

}  // namespace anatomirror::correct
