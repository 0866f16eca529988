#pragma once
/// \file
/// CPU compositing of the rendered anatomy over the camera's colour frame (paper §2: the
/// augmented mirror image), and the horizontal flip behind RenderSettings::mirror.

#include "anatomirror/core/result.hpp"
#include "anatomirror/render/image.hpp"

namespace anatomirror::render {

/// Porter–Duff "over" of a premultiplied overlay on an opaque frame, per channel:
/// out = frame·(1 − o·a) + o·rgb, with o = `opacity` ∈ [0, 1] and a, rgb the overlay's
/// premultiplied values (all in [0, 1]; o is applied in steps of 1/256, results are rounded to
/// the nearest 8-bit value). Fast where the overlay is empty (runs of a = 0 are copied).
/// `colour_frame` and `overlay` must have the same size (> 0); `out` is resized to it (its
/// storage reused) and may be `colour_frame` itself. Fails on a size mismatch or an opacity
/// outside [0, 1], naming the values.
Status composite_over(const ImageRGB8& colour_frame, const ImageRGBA8& overlay, float opacity, ImageRGB8& out);

/// Mirrors an image left–right in place: u ↦ width − 1 − u. With RenderSettings::mirror =
/// false the renderer produces the true camera view, so the Kinect frame (itself a mirror
/// view) must be flipped with this before compositing.
void flip_horizontal(ImageRGB8& image);
void flip_horizontal(ImageRGBA8& image);

}  // namespace anatomirror::render
