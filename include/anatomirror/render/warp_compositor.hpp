#pragma once
/// \file
/// The GPU half of the image-space correction (paper §5.2.3 and §5.3): the anatomy renderer's
/// five region layers, each drawn through its deformed cage (a forward map of the cage
/// triangles, each textured bilinearly from its original place: dst(p) = src(A⁻¹p) per
/// triangle), layered by a synthetic depth from cylinders around the region's links (the depth
/// test keeps the nearest valid region per pixel), into one premultiplied RGBA image read back
/// for compositing. A region that is not warped is drawn as rendered (an identity quad), and
/// still takes part in the layering. The depth per pixel: see Occlusion.
///
/// Needs the GL context of the AnatomyRenderer current, and the renderer's last render() to
/// have drawn its layers.

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/image.hpp"

namespace anatomirror::render {

/// One region's warp and cylinders, in px of the renderer's image.
struct RegionWarp {
  bool warp = false;  ///< false: the layer as rendered
  std::vector<Eigen::Vector2f> src, dst;                   ///< cage vertices
  std::vector<std::array<std::uint32_t, 3>> triangles;     ///< cage triangles
  std::vector<Eigen::Vector4f> links;  ///< cylinder axes (ua, va, ub, vb), px; at most 8
  std::vector<Eigen::Vector2f> z_m;    ///< depth at each axis end, m
  std::vector<float> radius_m;         ///< each cylinder's radius, m
};

/// How the regions are ordered per pixel.
enum class Occlusion : std::uint8_t {
  /// Each region's rendered depth, warped with it: the true order where nothing moved, and
  /// within the warp's displacement elsewhere (a forearm lying on the chest is 1–2 cm in front
  /// of it, closer than cylinders can tell).
  LayerDepth = 0,
  /// The paper's synthetic depth: cylinders around the region's links (paper §5.3), for
  /// layers that come without depth.
  Cylinders = 1,
};

/// A window rectangle, px: columns [x0, x1), rows [y0, y1) (image row v is window row v).
struct DrawnBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
};

/// The pixels a set of warp triangles can cover in a `width` × `height` image: the bounds of
/// their target vertices (`vertices`: (dst.x, dst.y, src.x, src.y) per vertex, px, pixel
/// centres at integers) grown by one pixel and clipped to the image; empty for no vertices,
/// the whole image when a vertex is not finite. WarpCompositor::compose clears, draws and
/// reads back only this box.
DrawnBox drawn_box(const std::vector<float>& vertices, int width, int height);

class WarpCompositor {
 public:
  /// `width` × `height`: the renderer's image size. Fails without a current context or when a
  /// shader does not compile.
  static Result<WarpCompositor> create(int width, int height);
  WarpCompositor(WarpCompositor&&) noexcept;
  WarpCompositor& operator=(WarpCompositor&&) noexcept;
  ~WarpCompositor();

  /// Draws every region through its warp into the composite and reads it into `out` (resized,
  /// storage reused; every pixel written). Only the box the warped triangles can reach
  /// (drawn_box) is cleared, drawn and read back; the rest of `out` is zeroed on the CPU.
  /// `focal_px`: the camera's fx at this size. Fails when the renderer's size differs, it drew
  /// no layers, a region has more than 8 links or a triangle indexes past its vertices, or on
  /// a GL error.
  Status compose(const AnatomyRenderer& renderer, const std::array<RegionWarp, anatomy::kRegionCount>& regions,
                 float focal_px, ImageRGBA8& out, Occlusion occlusion = Occlusion::LayerDepth);
  /// The box the last compose() cleared, drew and read back (everything outside it is zero in
  /// `out`); empty before any compose() or when nothing was drawn.
  DrawnBox last_box() const;

  struct Impl;

 private:
  explicit WarpCompositor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace anatomirror::render
