/// \file
/// Corrector stages (corrector_stages.hpp), paper §5.1–5.2: the depth-feature filter, the
/// anatomy and depth features with their targets, the landmarks, and the region's spline.

#include <algorithm>
#include <cmath>
#include <optional>

#include "correct/corrector_stages.hpp"

namespace anatomirror::correct::detail {

namespace {

/// Distance along `dir` from p to where the region's anatomy ends (p inside it), or nullopt.
inline std::optional<double> march_anatomy(const FrameView& f, const render::ImageRGBA8& layer, const Vec2& p,
                                           const Vec2& dir) {
  const int W = f.W, H = f.H;
  auto inside = [&](const Vec2& q) {
    const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
    if (u < 0 || v < 0 || u >= W || v >= H) return false;
    return layer.rgba[(static_cast<std::size_t>(v) * W + u) * 4 + 3] != 0;
  };
  if (!inside(p)) return std::nullopt;
  const double step = f.options.ray_step_px;
  for (double s = step; s <= f.options.max_ray_px; s += step) {
    if (!inside(p + s * dir)) return s - 0.5 * step;
  }
  return std::nullopt;
}

/// Distance along `dir` from p (on the user) to the region's depth contour, or nullopt when
/// the ray leaves the image, meets another region's contour first, or finds nothing.
inline std::optional<double> march_depth(const FrameView& f, const DepthContours& contours,
                                         const std::vector<LabelLink>& links, int region, const Vec2& p,
                                         const Vec2& dir) {
  const int W = f.W, H = f.H;
  const auto& bi = f.in.body_index->index;
  const auto& edge_region = contours.edge_region();
  const int u0 = static_cast<int>(std::lround(p.x())), v0 = static_cast<int>(std::lround(p.y()));
  if (u0 < 0 || v0 < 0 || u0 >= W || v0 >= H || bi[static_cast<std::size_t>(v0) * W + u0] != f.in.slot) {
    return std::nullopt;
  }
  const double step = f.options.ray_step_px;
  for (double s = step; s <= f.options.max_ray_px; s += step) {
    const Vec2 q = p + s * dir;
    const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
    if (u < 0 || v < 0 || u >= W || v >= H) return std::nullopt;
    const std::size_t i = static_cast<std::size_t>(v) * W + u;
    if (edge_region[i] != 0) {
      if (edge_region[i] == region + 1) return s;
      return std::nullopt;
    }
    if (bi[i] != f.in.slot) {
      if (region_at(links, q) == region) return s - 0.5 * step;
      return std::nullopt;
    }
  }
  return std::nullopt;
}

}  // namespace

FeatureFilter::FeatureFilter(int subdivisions)
    // Two per sub-landmark of every link (its sides), then one per link for its end (caps).
    : states_(static_cast<std::size_t>(anatomy::kRegionCount) * kMaxLinks * (subdivisions * 2 + 1)) {}

double FeatureFilter::update(std::size_t id, double measured_px, const CorrectionOptions& options) {
  State& f = states_[id];
  if (frame_ - f.last_frame > options.kalman_max_gap_frames) {
    f.s = measured_px;
    f.p = options.kalman_r_px2;
  } else {
    f.p += options.kalman_q_px2 * static_cast<double>(frame_ - f.last_frame);
    const double y = measured_px - f.s;
    if (std::abs(y) > options.kalman_gate_px) {
      f.s = measured_px;
      f.p = options.kalman_r_px2;
    } else {
      const double k = f.p / (f.p + options.kalman_r_px2);
      f.s += k * y;
      f.p *= (1.0 - k);
    }
  }
  f.last_frame = frame_;
  return f.s;
}

void FeatureFilter::reset() {
  for (State& s : states_) s = State{};
  frame_ = 0;
}

void RegionConstraints::clear() {
  src.clear();
  dst.clear();
  weight.clear();
  pairs.clear();
  cap_end.fill(std::nullopt);
  feature_points = 0;
  landmarks = 0;
}

void find_features(const FrameView& f, int r, const LimbPlacement& limb, const DepthContours& contours,
                   const std::vector<LabelLink>& label, FeatureFilter& filter, RegionConstraints& out,
                   FeatureSet& features) {
  const CorrectionOptions& o = f.options;
  const Landmarks2d& lm = f.landmarks;
  const render::ImageRGBA8& layer = (*f.in.layers)[r];
  const auto& links = region_links(static_cast<anatomy::Region>(r));
  const int S = o.subdivisions;
  const double cos_limit = std::cos(o.max_link_angle_deg * M_PI / 180.0);
  // One feature of region r: the anatomy point, its depth feature (NaN: none) and its target.
  auto add_feature = [&](const Vec2& anatomy_pt, const Vec2& depth_pt, const Vec2& target) {
    out.src.push_back(anatomy_pt);
    out.dst.push_back(target);
    out.weight.push_back(1.0);
    features.anatomy.push_back(anatomy_pt);
    features.depth.push_back(depth_pt);
    features.target.push_back(target);
    features.region.push_back(static_cast<std::uint8_t>(r));
    ++out.feature_points;
  };
  // The limb search's joints: constraints of the spline, and the origins of the depth rays.
  for (int j = 0; j < core::kJointCount; ++j) {
    if (!limb.moved[j]) continue;
    out.src.push_back(lm.anatomy[j]);
    out.dst.push_back(limb.searched[j]);
    out.weight.push_back(1.0);
  }
  for (std::size_t li = 0; li < links.size(); ++li) {
    const RegionLink& l = links[li];
    if (!l.rays) continue;
    const int ia = core::index(l.a), ib = core::index(l.b);
    const Vec2 a = lm.anatomy[ia], b = lm.anatomy[ib];
    const bool searched_link = limb.moved[ia] || limb.moved[ib];
    const bool kinect_link = !searched_link && lm.kinect_ok[ia] && lm.kinect_ok[ib];
    const Vec2 ka = searched_link ? limb.searched[ia] : kinect_link ? lm.kinect[ia] : a;
    const Vec2 kb = searched_link ? limb.searched[ib] : kinect_link ? lm.kinect[ib] : b;
    if ((b - a).norm() < o.min_ray_link_px || (kb - ka).norm() < o.min_ray_link_px) continue;
    if (foreshortened(l, f.in.anatomy_joints, lm.anatomy, f.camera, o)) continue;  // its normals do not cross its outline
    const Vec2 na = perp(b - a).normalized();
    Vec2 nk = perp(kb - ka).normalized();
    const double c = na.dot(nk);
    if (std::abs(c) < cos_limit) continue;
    if (c < 0) nk = -nk;
    double end_shift = 0.0;  // the across-link shift of the cross-section nearest the link's end
    for (int k = 0; k < S; ++k) {
      const double t = l.extent * (k + 0.5) / S;
      const Vec2 pa = a + t * (b - a), pk = ka + t * (kb - ka);
      // Anatomy features: where the region ends on either side of the link. A side that runs
      // on past the longest ray (the torso below a clavicle) has none; the other is kept.
      const auto am = march_anatomy(f, layer, pa, -na), ap = march_anatomy(f, layer, pa, na);
      if (!am && !ap) continue;
      const auto dm = am ? march_depth(f, contours, label, r, pk, -nk) : std::nullopt;
      const auto dp = ap ? march_depth(f, contours, label, r, pk, nk) : std::nullopt;
      if (!dm && !dp) continue;
      const double t_lo = am ? -*am : kNaN, t_hi = ap ? *ap : kNaN;
      // Depth features in the anatomy ray's coordinate (signed distance along na from pa).
      std::optional<double> s_lo, s_hi;
      if (dm) s_lo = filter.update(FeatureFilter::ray_id(r, li, S, k, 0), (pk - *dm * nk - pa).dot(na), o);
      if (dp) s_hi = filter.update(FeatureFilter::ray_id(r, li, S, k, 1), (pk + *dp * nk - pa).dot(na), o);
      // A depth feature far from its anatomy feature belongs to something else (another
      // limb's outline, the silhouette seen past a gap in the contour).
      if (s_lo && std::abs(*s_lo - t_lo) > o.max_feature_gap_px) s_lo.reset();
      if (s_hi && std::abs(*s_hi - t_hi) > o.max_feature_gap_px) s_hi.reset();
      if (!s_lo && !s_hi) continue;
      double g_lo = t_lo, g_hi = t_hi;  // targets
      const double m = o.margin_px;
      if (s_lo && s_hi) {
        const double lo = *s_lo + m, hi = *s_hi - m;
        const double width = t_hi - t_lo, silhouette = *s_hi - *s_lo;
        if (silhouette < o.min_silhouette_px) continue;
        if (width <= hi - lo) {  // fits with the margin: moved the least distance into it
          const double shift = std::max(0.0, lo - t_lo) - std::max(0.0, t_hi - hi);
          g_lo += shift;
          g_hi += shift;
        } else if (width <= silhouette) {  // fits only without it: centred, not narrowed
          const double shift = 0.5 * (*s_lo + *s_hi) - 0.5 * (t_lo + t_hi);
          g_lo += shift;
          g_hi += shift;
        } else {  // wider than the user: narrowed to the silhouette
          g_lo = *s_lo;
          g_hi = *s_hi;
        }
      } else if (s_hi) {
        const double shift = std::min(0.0, (*s_hi - m) - t_hi);
        g_lo += shift;
        g_hi += shift;
      } else {
        const double shift = std::max(0.0, (*s_lo + m) - t_lo);
        g_lo += shift;
        g_hi += shift;
      }
      // Each anatomy side found gives a constraint (a side without one moves with the map).
      for (const bool hi_side : {false, true}) {
        const double tf = hi_side ? t_hi : t_lo;
        if (!std::isfinite(tf)) continue;
        const std::optional<double>& sd = hi_side ? s_hi : s_lo;
        add_feature(pa + tf * na, sd ? Vec2(pa + *sd * na) : Vec2(kNaN, kNaN), pa + (hi_side ? g_hi : g_lo) * na);
      }
      if (am && ap) out.pairs.push_back({static_cast<int>(li), pa + t_lo * na, pa + t_hi * na});
      end_shift = std::isfinite(t_lo) && std::isfinite(t_hi) ? 0.5 * ((g_lo - t_lo) + (g_hi - t_hi))
                  : std::isfinite(t_lo)                      ? g_lo - t_lo
                                                             : g_hi - t_hi;
    }
    if (l.cap) {
      // The end of the region along the link (the top of the skull past the head joint, the
      // sole past the ankle): pulled inside the user's silhouette if it is beyond it, else
      // kept where it is. The ray starts inside the anatomy, at the middle of the extended
      // head link or three quarters down the shank.
      const double t = l.extent > 1.0 ? 0.5 * l.extent : 0.75;
      const Vec2 d = (b - a).normalized(), dk = (kb - ka).normalized();
      const Vec2 pa = a + t * (b - a), pk = ka + t * (kb - ka);
      const auto ae = march_anatomy(f, layer, pa, d);
      const auto de = ae ? march_depth(f, contours, label, r, pk, dk) : std::nullopt;
      if (ae && de) {
        const double se = filter.update(FeatureFilter::cap_id(r, li, S), (pk + *de * dk - pa).dot(d), o);
        // Ends are farther apart than sides when the limb is foreshortened (a squat's shank).
        if (std::abs(se - *ae) <= o.cap_gap_factor * o.max_feature_gap_px) {
          const double g = std::min(*ae, se - o.margin_px);
          out.cap_end[li] = pa + *ae * d;
          // Along the link to inside the silhouette, and across it with the cross-sections
          // near the end (a head offset sideways moves as a whole).
          add_feature(pa + *ae * d, pa + se * d, pa + g * d + end_shift * na);
        }
      }
    }
  }
  // Landmarks: anatomy → Kinect as soft constraints (gated against outliers and swaps);
  // a landmark without a usable Kinect one anchors the map where it is, weakly.
  for (JointId j : region_joints(static_cast<anatomy::Region>(r))) {
    const int i = core::index(j);
    const Vec2& a2 = lm.anatomy[i];
    if (limb.moved[i]) continue;  // constrained by the limb search already
    if (lm.kinect_ok[i] && (lm.kinect[i] - a2).norm() <= o.landmark_gate_px) {
      out.src.push_back(a2);
      out.dst.push_back(lm.kinect[i]);
      out.weight.push_back(o.landmark_weight);
      ++out.landmarks;
    } else {
      out.src.push_back(a2);
      out.dst.push_back(a2);
      out.weight.push_back(o.anchor_weight_factor * o.landmark_weight);
    }
  }
}

std::optional<Tps2d> fit_region_map(const RegionConstraints& c, const LimbPlacement& limb,
                                    const CorrectionOptions& options, RegionCorrection& rc) {
  rc.features = c.feature_points;
  rc.landmarks = c.landmarks;
  if (c.feature_points + 2 * limb.moved_count() < options.min_constraints) {
    rc.skipped = SkipReason::TooFewFeatures;
    return std::nullopt;
  }
  auto t = fit_tps(c.src, c.dst, c.weight, options.tps);
  if (!t && limb.limb_shift != Vec2::Zero()) {
    // A limb seen end-on has its joints within a few px of each other, too close for a
    // spline: the shift alone is the map.
    Tps2d shift;
    shift.kind = Tps2d::Kind::Similarity;
    shift.a0 = limb.limb_shift;
    t = std::move(shift);
  }
  if (!t) {
    rc.skipped = SkipReason::FitFailed;
    return std::nullopt;
  }
  rc.residual_px = tps_residual_px(*t, c.src, c.dst);
  return std::move(*t);
}

}  // namespace anatomirror::correct::detail
