#pragma once
/// \file
/// Skinning weights for the anatomy (paper §2.2: "each skin vertex is controlled by several
/// frames, using linear blend skinning; the weights are computed using Voronoi shape functions"
/// (Faure et al. 2011)).
///
/// Cells stay inside their anatomy region (a vertex of the arm is weighted by arm segments, of
/// the trunk by trunk segments), except near the joint where a limb meets the trunk, so that
/// the side of the trunk does not follow the hanging arm it is close to in straight-line
/// distance. A structure's region applies to all its vertices unless it has per-vertex regions
/// (the skin).
///
/// Rigid structures (bones) get weight 1 on their segment. Soft structures (skin, muscles,
/// organs) get smooth weights over the segments near them: a Voronoi-like partition by
/// distance to each segment's bone axis, blended across the cell borders over a width
/// proportional to the local body radius, at most four influences, summing to one. Near a
/// twisting joint both neighbours share a vertex, and dual-quaternion skinning keeps the
/// volume (no candy-wrapper collapse; Kavan 2008).

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::anatomy {

struct RigOptions {
  /// Blend width across a Voronoi border, as a fraction of the distance to the nearest axis.
  double blend_fraction = 0.6;
  /// Minimum blend width, m.
  double min_blend_m = 0.02;
  /// Across regions (trunk ↔ limb) a segment influences only vertices within this fraction of
  /// stature of the joint where they meet (shoulder, hip): 0.07 × 1.75 m ≈ 12 cm.
  double attach_fraction = 0.07;
  /// Passes of weight diffusion along the mesh for structures with per-vertex regions (the
  /// skin), so that the weights stay continuous where two regions' vertices meet.
  int label_smoothing_passes = 60;
  /// … applied within this fraction of stature (surface distance) of a region border.
  double label_border_fraction = 0.05;
  Status validate() const;
};

/// Weights for one structure of `model` (its mesh in the bind pose, frame A).
void rig_structure(const AnatomyModel& model, Structure& structure, const RigOptions& options = {});

/// Weights for every structure; fails on invalid options or an invalid skeleton.
Status rig_model(AnatomyModel& model, const RigOptions& options = {});

}  // namespace anatomirror::anatomy
