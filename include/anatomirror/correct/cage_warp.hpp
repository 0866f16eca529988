#pragma once
/// \file
/// Image warping of one anatomy region (paper §5.2.3): an anatomy cage around the region's
/// links is deformed by 2D dual-quaternion skinning driven by the 2D skeleton (Kavan 2008 in the
/// image plane) from the anatomy 2D skeleton to the updated 2D skeleton; the cage is
/// triangulated and each triangle is warped affinely, pixels sampled bilinearly.
///
/// The cage: a lattice of `cell_px` square cells over the region's anatomy (cells that hold an
/// anatomy pixel, grown by `grow_cells`), two triangles per cell, so every anatomy pixel lies in
/// the cage however the region is shaped (hands and head included). Each cage vertex is skinned
/// to the region's links with smooth, normalised weights that fall off with the distance to each
/// link segment.
///
/// Per link l (from a→b in the source to a'→b' in the target): first a scale in the link's
/// frame, `axial` = |b'−a'|/|b−a| along it and `lateral[l]` across it, about a; then the planar
/// rigid motion taking a to a' and the direction a→b to a'→b', as a dual quaternion. The scaled
/// points are blended linearly, the rigid parts by DQ blending (with the hemisphere check).
///
/// Warp direction: a forward map of the cage (source vertex → target vertex), rasterised in
/// the target: each target pixel centre p inside a target triangle takes the bilinear sample of
/// the source image at the source point with the same barycentric coordinates, i.e.
/// dst(p) = src(A⁻¹·p) for that triangle's affine map A. Pixels outside every triangle are 0.
/// Pixel (u, v) has its centre at (u, v) (the renderer's convention, render/image.hpp).

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/core/result.hpp"
#include "anatomirror/render/image.hpp"

namespace anatomirror::correct {

/// A 2D link of a skeleton in an image, px: from joint `a` to joint `b`.
struct Link2d {
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
};

struct CageOptions {
  int cell_px = 8;        ///< lattice cell size, px (≥ 2)
  int grow_cells = 1;     ///< cells added around the anatomy (≥ 0)
  /// Weight of link l at distance d (px) from its segment: 1 / (1 + (d / falloff_px)²)^2,
  /// normalised over the links; `falloff_px` > 0.
  double falloff_px = 12.0;
  Status validate() const;
};

/// A triangulated cage. `src` and `dst` have one entry per vertex (px); each triangle indexes
/// three vertices. `dst` is `src` deformed by the skinning.
struct Cage {
  std::vector<Eigen::Vector2f> src;
  std::vector<Eigen::Vector2f> dst;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  bool empty() const { return triangles.empty(); }
};

/// One region's links: `from` (anatomy 2D skeleton) and `to` (updated 2D skeleton), paired by
/// index; `lateral` (> 0, one per link, empty: all 1) the scale across each link.
struct CageLinks {
  std::span<const Link2d> from;
  std::span<const Link2d> to;
  std::span<const double> lateral;
};

/// Builds the cage over the pixels of `mask` (non-zero = anatomy; width × height, row-major)
/// and skins its vertices from `links.from` to `links.to`. Storage of `cage` is reused. An
/// empty mask gives an empty cage (not an error). Fails on size mismatches, no links, a link
/// shorter than 1 px in `from`, or non-finite input.
Status build_cage(std::span<const std::uint8_t> mask, int width, int height, const CageLinks& links,
                  const CageOptions& options, Cage& cage);

/// The deformation alone, for one point (px): what build_cage applies to each vertex.
Eigen::Vector2d skin_point(const Eigen::Vector2d& p, const CageLinks& links, const CageOptions& options);

/// Warps `src` (premultiplied RGBA) through the cage into `dst` (resized to src's size, storage
/// reused; cleared to 0 first). Triangles are rasterised with a top-left fill rule, so a pixel
/// on a shared edge is written once.
void warp_rgba(const Cage& cage, const render::ImageRGBA8& src, render::ImageRGBA8& dst);

}  // namespace anatomirror::correct
