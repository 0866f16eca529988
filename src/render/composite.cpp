#include "anatomirror/render/composite.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace anatomirror::render {

Status composite_over(const ImageRGB8& colour_frame, const ImageRGBA8& overlay, float opacity, ImageRGB8& out) {
  if (colour_frame.width != overlay.width || colour_frame.height != overlay.height || colour_frame.width <= 0 ||
      colour_frame.height <= 0) {
    return make_error("composite_over: colour frame ", colour_frame.width, " x ", colour_frame.height, ", overlay ",
                      overlay.width, " x ", overlay.height, ". Violated constraint: equal sizes > 0");
  }
  const std::size_t n = static_cast<std::size_t>(colour_frame.width) * static_cast<std::size_t>(colour_frame.height);
  if (colour_frame.rgb.size() != n * 3 || overlay.rgba.size() != n * 4) {
    return make_error("composite_over: pixel buffers hold ", colour_frame.rgb.size(), " and ", overlay.rgba.size(),
                      " bytes for ", n, " pixels");
  }
  if (!(opacity >= 0.0f && opacity <= 1.0f)) {
    return make_error("composite_over: opacity = ", opacity, ". Violated constraint: 0 <= opacity <= 1");
  }
  if (&out != &colour_frame) out.resize(colour_frame.width, colour_frame.height);
  // Fixed point: o8 = opacity in 0..256; out = (frame·(255·256 − o8·a) + o8·255·rgb) / (255·256),
  // rounded, in 32-bit integers. The overlay is mostly empty (the body covers a fraction of the
  // frame): runs of 8 transparent pixels are detected with one 64-bit test per 2 pixels and
  // copied (or skipped in place), so the per-pixel arithmetic runs only under the body.
  const std::uint32_t o8 = static_cast<std::uint32_t>(std::lround(opacity * 256.0f));
  const std::uint8_t* f = colour_frame.rgb.data();
  const std::uint8_t* o = overlay.rgba.data();
  std::uint8_t* dst = out.rgb.data();
  const bool in_place = dst == f;
  constexpr std::uint32_t kScale = 255u * 256u;
  constexpr std::uint64_t kAlpha = 0xFF000000FF000000ull;  // alpha bytes of two RGBA pixels
  auto blend = [&](std::size_t i) {
    const std::uint32_t a = o[4 * i + 3];
    const std::uint32_t keep = kScale - o8 * a;
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t v = f[3 * i + c] * keep + o8 * 255u * o[4 * i + c] + kScale / 2;
      dst[3 * i + c] = static_cast<std::uint8_t>(std::min<std::uint32_t>(v / kScale, 255u));
    }
  };
  std::size_t i = 0;
  if (o8 == 0) {
    if (!in_place) std::memcpy(dst, f, n * 3);
    return {};
  }
  for (; i + 8 <= n; i += 8) {
    std::uint64_t w[4];
    std::memcpy(w, o + 4 * i, sizeof w);
    if (((w[0] | w[1] | w[2] | w[3]) & kAlpha) == 0) {
      if (!in_place) std::memcpy(dst + 3 * i, f + 3 * i, 24);
      continue;
    }
    for (std::size_t k = i; k < i + 8; ++k) blend(k);
  }
  for (; i < n; ++i) blend(i);
  return {};
}

namespace {

template <int kChannels>
void flip_rows(std::uint8_t* data, int width, int height) {
  for (int v = 0; v < height; ++v) {
    std::uint8_t* row = data + static_cast<std::size_t>(v) * width * kChannels;
    for (int a = 0, b = width - 1; a < b; ++a, --b) {
      for (int c = 0; c < kChannels; ++c) std::swap(row[a * kChannels + c], row[b * kChannels + c]);
    }
  }
}

}  // namespace

void flip_horizontal(ImageRGB8& image) { flip_rows<3>(image.rgb.data(), image.width, image.height); }

void flip_horizontal(ImageRGBA8& image) {
  // Whole pixels as 32-bit words.
  for (int v = 0; v < image.height; ++v) {
    std::uint8_t* row = image.rgba.data() + static_cast<std::size_t>(v) * image.width * 4;
    for (int a = 0, b = image.width - 1; a < b; ++a, --b) {
      std::uint32_t pa;
      std::uint32_t pb;
      std::memcpy(&pa, row + 4 * a, 4);
      std::memcpy(&pb, row + 4 * b, 4);
      std::memcpy(row + 4 * a, &pb, 4);
      std::memcpy(row + 4 * b, &pa, 4);
    }
  }
}

}  // namespace anatomirror::render
