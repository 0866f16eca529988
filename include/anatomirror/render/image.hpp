#pragma once
/// \file
/// Simple owning images exchanged with the renderer. Row 0 is the image top (the camera's
/// v = 0), pixels are row-major, tightly packed. Callers keep them across frames: readbacks and
/// composites reuse the storage when the size matches (no per-frame allocation).

#include <cstdint>
#include <vector>

namespace anatomirror::render {

/// 8-bit RGBA, **premultiplied alpha** (rgb already multiplied by a, as blending on the GPU
/// produces it); a = 0 where nothing was drawn. width·height·4 bytes.
struct ImageRGBA8 {
  int width = 0;   ///< px
  int height = 0;  ///< px
  std::vector<std::uint8_t> rgba;

  /// Resizes to w × h (keeps the allocation when the size is unchanged).
  void resize(int w, int h) {
    width = w;
    height = h;
    rgba.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4);
  }
  std::uint8_t* at(int u, int v) { return rgba.data() + (static_cast<std::size_t>(v) * width + u) * 4; }
  const std::uint8_t* at(int u, int v) const { return rgba.data() + (static_cast<std::size_t>(v) * width + u) * 4; }
};

/// 8-bit RGB (e.g. a Kinect colour frame converted from BGR). width·height·3 bytes.
struct ImageRGB8 {
  int width = 0;   ///< px
  int height = 0;  ///< px
  std::vector<std::uint8_t> rgb;

  void resize(int w, int h) {
    width = w;
    height = h;
    rgb.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
  }
  std::uint8_t* at(int u, int v) { return rgb.data() + (static_cast<std::size_t>(v) * width + u) * 3; }
  const std::uint8_t* at(int u, int v) const { return rgb.data() + (static_cast<std::size_t>(v) * width + u) * 3; }
};

/// Metric depth, m, along the rendering camera's optical axis (its z), +inf where empty.
struct DepthImage {
  int width = 0;   ///< px
  int height = 0;  ///< px
  std::vector<float> depth_m;

  void resize(int w, int h) {
    width = w;
    height = h;
    depth_m.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  }
  float at(int u, int v) const { return depth_m[static_cast<std::size_t>(v) * width + u]; }
};

}  // namespace anatomirror::render
