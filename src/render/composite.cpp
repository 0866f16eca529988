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
  // rounded. All in 32-bit integers so the loop vectorises.
  const std::uint32_t o8 = static_cast<std::uint32_t>(std::lround(opacity * 256.0f));
  const std::uint8_t* __restrict f = colour_frame.rgb.data();
  const std::uint8_t* __restrict o = overlay.rgba.data();
  std::uint8_t* dst = out.rgb.data();
  constexpr std::uint32_t kScale = 255u * 256u;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t a = o[4 * i + 3];
    const std::uint32_t keep = kScale - o8 * a;
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t v = f[3 * i + c] * keep + o8 * 255u * o[4 * i + c] + kScale / 2;
      dst[3 * i + c] = static_cast<std::uint8_t>(std::min<std::uint32_t>(v / kScale, 255u));
    }
  }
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
