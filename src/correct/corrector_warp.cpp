/// \file
/// Corrector stages (corrector_stages.hpp), paper §5.2–5.4: the updated 2D skeleton, the cages'
/// links, and η after with the undoing of warps that do not help.

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "correct/corrector_stages.hpp"

namespace anatomirror::correct::detail {

JointPx average_landmarks(const RegionMaps& maps, const std::array<RegionCorrection, anatomy::kRegionCount>& regions,
                          const JointPx& anatomy_2d) {
  std::array<Vec2, core::kJointCount> sum;
  std::array<int, core::kJointCount> count{};
  for (auto& s : sum) s.setZero();
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    if (!maps[r] || regions[r].skipped != SkipReason::None) continue;
    for (JointId j : region_joints(static_cast<anatomy::Region>(r))) {
      sum[core::index(j)] += (*maps[r])(anatomy_2d[core::index(j)]);
      ++count[core::index(j)];
    }
  }
  JointPx updated;
  for (int i = 0; i < core::kJointCount; ++i) updated[i] = count[i] > 0 ? Vec2(sum[i] / count[i]) : anatomy_2d[i];
  return updated;
}

bool drop_large_shifts(const RegionMaps& maps, const JointPx& anatomy_2d, const JointPx& updated_2d,
                       const CorrectionOptions& options, std::array<RegionCorrection, anatomy::kRegionCount>& regions) {
  bool dropped = false;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = regions[r];
    if (!maps[r] || rc.skipped != SkipReason::None) continue;
    for (JointId j : region_joints(static_cast<anatomy::Region>(r))) {
      const int i = core::index(j);
      rc.max_shift_px = std::max(rc.max_shift_px, (updated_2d[i] - anatomy_2d[i]).norm());
    }
    if (rc.max_shift_px > options.max_shift_px) {
      rc.skipped = SkipReason::ShiftTooLarge;
      dropped = true;
    }
  }
  return dropped;
}

void cage_links(int r, const Tps2d& map, const RegionConstraints& c, const JointPx& anatomy_2d,
                const JointPx& updated_2d, const CorrectionOptions& options, RegionCorrection& rc) {
  const auto& links = region_links(static_cast<anatomy::Region>(r));
  // The cage's links: the region's links, plus each extended link's continuation past its
  // end joint (the top of the head), whose end is mapped through the spline directly.
  struct CageLink {
    std::size_t link;
    Link2d from, to;
  };
  std::vector<CageLink> cage;
  for (std::size_t li = 0; li < links.size(); ++li) {
    const int ia = core::index(links[li].a), ib = core::index(links[li].b);
    cage.push_back({li, {anatomy_2d[ia], anatomy_2d[ib]}, {updated_2d[ia], updated_2d[ib]}});
    if (links[li].extent > 1.0) {
      // To the region's end where the cap found it (the spline maps it onto its target).
      const Vec2 a = anatomy_2d[ia], b = anatomy_2d[ib];
      const Vec2 tip = c.cap_end[li] ? *c.cap_end[li] : Vec2(b + (links[li].extent - 1.0) * (b - a));
      cage.push_back({li, {b, tip}, {updated_2d[ib], map(tip)}});
    }
  }
  std::vector<double> ratios;
  for (CageLink& cl : cage) {
    const std::size_t li = cl.link;
    const Link2d from = cl.from;
    Link2d to = cl.to;
    // A short link (a limb pointing at the camera, the foot, the neck) has an unstable
    // direction: it is moved, not turned or stretched. A longer one is turned and stretched
    // within limits.
    const Vec2 d0 = from.b - from.a, d1 = to.b - to.a;
    const Vec2 mid = 0.5 * (to.a + to.b);
    if (d0.norm() < options.min_link_px || d1.norm() < options.min_link_px) {
      const Vec2 shift = mid - 0.5 * (from.a + from.b);
      to = {from.a + shift, from.b + shift};
    } else {
      double angle = std::atan2(d0.x() * d1.y() - d0.y() * d1.x(), d0.dot(d1));
      const double max_turn = options.max_turn_deg * M_PI / 180.0;
      angle = std::clamp(angle, -max_turn, max_turn);
      const double len = d0.norm() * std::clamp(d1.norm() / d0.norm(), options.min_shrink, options.max_stretch);
      const Vec2 dir = Eigen::Rotation2Dd(angle) * d0.normalized();
      to = {mid - 0.5 * len * dir, mid + 0.5 * len * dir};
    }
    rc.from.push_back(from);
    rc.to.push_back(to);
    rc.source_link.push_back(static_cast<int>(li));
    // Scale across the link: the median over its feature pairs of mapped / original width.
    ratios.clear();
    for (const FeaturePair& p : c.pairs) {
      if (p.link != static_cast<int>(li)) continue;
      const double w0 = (p.hi - p.lo).norm();
      if (w0 < options.min_pair_width_px) continue;
      ratios.push_back((map(p.hi) - map(p.lo)).norm() / w0);
    }
    double lateral = 1.0;
    if (!ratios.empty()) {
      std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
      lateral = std::clamp(ratios[ratios.size() / 2], options.lateral_min, options.lateral_max);
    }
    rc.lateral.push_back(lateral);
  }
}

bool warp_region(const render::ImageRGBA8& layer, const PixelBox& box, const CorrectionOptions& options,
                 std::vector<std::uint8_t>& mask, RegionCorrection& rc, render::ImageRGBA8& warped) {
  const int W = layer.width, H = layer.height;
  mask.resize(static_cast<std::size_t>(W) * H);
  const auto& rgba = layer.rgba;
  std::fill(mask.begin(), mask.end(), std::uint8_t{0});
  for (int v = box.v0; v <= box.v1; ++v) {
    for (int u = box.u0; u <= box.u1; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      mask[i] = rgba[i * 4 + 3] != 0;
    }
  }
  const CageLinks cl{rc.from, rc.to, rc.lateral};
  if (Status s = build_cage(mask, W, H, cl, options.cage, rc.cage); !s) {
    rc.skipped = SkipReason::FitFailed;
    return false;
  }
  warp_rgba(rc.cage, layer, warped);
  return true;
}

Status eta_after(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers, const core::BodyIndexImage& body_index,
                 std::uint8_t slot, const PixelBox& box, const CorrectionOptions& options,
                 std::array<render::ImageRGBA8, anatomy::kRegionCount>& warped, CorrectionResult& out) {
  // The box grows to wherever the cages moved anatomy (they may take it past the margin).
  PixelBox after_box = box;
  for (const RegionCorrection& rc : out.regions) {
    if (!rc.warped()) continue;
    for (const Eigen::Vector2f& q : rc.cage.dst) {
      if (!q.allFinite()) continue;
      after_box.u0 = std::min(after_box.u0, static_cast<int>(std::floor(q.x())) - 1);
      after_box.v0 = std::min(after_box.v0, static_cast<int>(std::floor(q.y())) - 1);
      after_box.u1 = std::max(after_box.u1, static_cast<int>(std::ceil(q.x())) + 1);
      after_box.v1 = std::max(after_box.v1, static_cast<int>(std::ceil(q.y())) + 1);
    }
  }
  auto e = measure_eta(warped, body_index, slot, kCoveredAlpha, &after_box);
  if (!e) return e.error();
  bool undone = false;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = out.regions[r];
    if (!rc.warped()) continue;
    const bool worse = e->eta[r] < rc.eta_before;
    const bool shrunk = static_cast<double>(e->anatomy_pixels[r]) < options.min_area_ratio * rc.pixels_before;
    if (!worse && !shrunk) continue;
    rc.skipped = SkipReason::NoImprovement;
    rc.cage.src.clear();
    rc.cage.dst.clear();
    rc.cage.triangles.clear();
    warped[r] = layers[r];
    --out.regions_warped;
    undone = true;
  }
  if (undone) {
    e = measure_eta(warped, body_index, slot, kCoveredAlpha, &after_box);
    if (!e) return e.error();
  }
  out.eta_after = *e;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    out.regions[r].eta_after = out.eta_after.eta[r];
    out.regions[r].pixels_after = out.eta_after.anatomy_pixels[r];
  }
  return {};
}

}  // namespace anatomirror::correct::detail
