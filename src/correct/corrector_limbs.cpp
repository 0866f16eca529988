/// \file
/// Corrector stages (corrector_stages.hpp), beyond the paper: the limb search (turns), the end
/// search and the limb shift, which put a limb that moved fast back on its silhouette before the
/// features are sought.

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "correct/corrector_stages.hpp"

namespace anatomirror::correct::detail {

namespace {

/// On the user, and on the limb's part of the user (UserLabels): an arm hanging beside the
/// torso is not turned onto the torso to be "on the user".
inline bool user_at(const FrameView& f, const UserLabels& labels, int r, const Vec2& q) {
  const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
  return u >= 0 && v >= 0 && u < f.W && v < f.H && labels.owns(static_cast<std::size_t>(v) * f.W + u, r);
}

}  // namespace

bool foreshortened(const RegionLink& l, const core::JointPositions& anatomy_joints, const JointPx& anatomy_2d,
                   const core::CameraModel& camera, const CorrectionOptions& options) {
  const Eigen::Vector3d& A = anatomy_joints[core::index(l.a)];
  const Eigen::Vector3d& B = anatomy_joints[core::index(l.b)];
  const double z = 0.5 * (A.z() + B.z());
  const double full_px = z > 0 ? (A - B).norm() * camera.fx / z : 0.0;
  const double image_px = (anatomy_2d[core::index(l.b)] - anatomy_2d[core::index(l.a)]).norm();
  return !(full_px > 0) || image_px < options.min_foreshortening * full_px;
}

void LimbSearch::place(const FrameView& f, int r, const UserLabels& labels, LimbPlacement& out) {
  out.searched = f.landmarks.anatomy;
  out.moved = {};
  out.limb_shift.setZero();
  out.end_shift.setZero();
  if (r == static_cast<int>(anatomy::Region::HeadTorso) || !(f.options.limb_search_deg > 0)) return;
  const auto& links = region_links(static_cast<anatomy::Region>(r));
  const render::ImageRGBA8& L = (*f.in.layers)[r];
  const JointPx& anatomy_2d = f.landmarks.anatomy;
  // The region's anatomy pixels, each with its nearest link.
  px_.clear();
  link_.clear();
  const int stride = f.options.limb_sample_stride;
  for (int v = f.box.v0; v <= f.box.v1; v += stride) {
    for (int u = f.box.u0; u <= f.box.u1; u += stride) {
      if (L.rgba[(static_cast<std::size_t>(v) * f.W + u) * 4 + 3] < kCoveredAlpha) continue;
      const Vec2 p(u, v);
      double best = 1e18;
      int bl = 0;
      for (std::size_t li = 0; li < links.size(); ++li) {
        const double d = segment_distance(p, anatomy_2d[core::index(links[li].a)], anatomy_2d[core::index(links[li].b)]);
        if (d < best) best = d, bl = static_cast<int>(li);
      }
      px_.push_back(p);
      link_.push_back(bl);
    }
  }
  link_turn_.fill(0.0);
  turn_links(f, r, labels, out);
  search_ends(f, r, labels, out);
  shift_limb(f, r, labels, out);
}

void LimbSearch::turn_links(const FrameView& f, int r, const UserLabels& labels, LimbPlacement& out) {
  // Each limb link in turn (upper arm, forearm, hand; thigh, shank, foot) is turned about its
  // proximal joint, with everything distal to it, to the angle that puts most of those anatomy
  // pixels on the user.
  const auto& links = region_links(static_cast<anatomy::Region>(r));
  const JointPx& anatomy_2d = f.landmarks.anatomy;
  const CorrectionOptions& o = f.options;
  Eigen::Rotation2Dd total(0.0);
  for (std::size_t li = 0; li < 3 && li < links.size(); ++li) {
    const Vec2 a0 = anatomy_2d[core::index(links[li].a)];
    const Vec2 a = out.searched[core::index(links[li].a)];
    // The pixels of this link and the ones after it, as the turns so far have placed them.
    std::vector<Vec2>& pts = pts_;
    pts.clear();
    for (std::size_t k = 0; k < px_.size(); ++k) {
      if (static_cast<std::size_t>(link_[k]) < li) continue;
      pts.push_back(total * (px_[k] - a0) + a);
    }
    if (pts.size() < static_cast<std::size_t>(o.limb_min_pixels)) break;
    // A link seen nearly end-on has no direction to turn (as in the cage, min_link_px).
    if ((anatomy_2d[core::index(links[li].b)] - a0).norm() < o.min_link_px) continue;
    const double step_deg = o.limb_search_step_deg;
    const int n_steps = static_cast<int>(o.limb_search_deg / step_deg);
    long best_inside = -1, inside0 = 0;
    int best_k = 0;
    for (int k = -n_steps; k <= n_steps; ++k) {
      const Eigen::Rotation2Dd R(k * step_deg * M_PI / 180.0);
      long inside = 0;
      for (const Vec2& p : pts) inside += user_at(f, labels, r, R * (p - a) + a);
      if (k == 0) inside0 = inside;
      // Strictly better, or as good and a smaller turn.
      if (inside > best_inside || (inside == best_inside && std::abs(k) < std::abs(best_k))) {
        best_inside = inside;
        best_k = k;
      }
    }
    // Turn only for a clear gain (not to chase the silhouette's noise).
    if (best_k == 0 || best_inside - inside0 < o.search_min_gain * static_cast<double>(pts.size())) continue;
    const Eigen::Rotation2Dd R(best_k * step_deg * M_PI / 180.0);
    for (std::size_t lj = li; lj < links.size(); ++lj) {
      const int ib = core::index(links[lj].b);
      out.searched[ib] = R * (out.searched[ib] - a) + a;
      out.moved[ib] = true;
      link_turn_[lj] += R.angle();
    }
    total = R * total;
  }
}

Vec2 LimbSearch::placed(const FrameView& f, int r, std::size_t k, const LimbPlacement& out) const {
  // Anatomy pixel k as the turns (and end moves) so far have placed it.
  const auto& links = region_links(static_cast<anatomy::Region>(r));
  const auto lk = static_cast<std::size_t>(link_[k]);
  const int ia = core::index(links[lk].a);
  return Vec2(out.searched[ia] + Eigen::Rotation2Dd(link_turn_[lk]) * (px_[k] - f.landmarks.anatomy[ia]));
}

void LimbSearch::search_ends(const FrameView& f, int r, const UserLabels& labels, LimbPlacement& out) {
  // The second link's end first (wrist, ankle), then the third's (hand, foot).
  const auto& links = region_links(static_cast<anatomy::Region>(r));
  const CorrectionOptions& o = f.options;
  const int max_end = static_cast<int>(o.end_search_px);
  const int coarse_px = o.end_search_coarse_px;
  for (std::size_t li = 1; max_end > 0 && li <= 2 && li < links.size(); ++li) {
    const Vec2 A = out.searched[core::index(links[li].a)];
    const Vec2 AB = out.searched[core::index(links[li].b)] - A;
    // The searched link's pixels first (n_link of them), then those of the links beyond it.
    std::vector<Vec2>& pts = pts_;
    pts.clear();
    for (std::size_t k = 0; k < px_.size(); ++k) {
      if (static_cast<std::size_t>(link_[k]) == li) pts.push_back(placed(f, r, k, out));
    }
    const std::size_t n_link = pts.size();
    for (std::size_t k = 0; k < px_.size(); ++k) {
      if (static_cast<std::size_t>(link_[k]) > li) pts.push_back(placed(f, r, k, out));
    }
    if (pts.size() < static_cast<std::size_t>(o.limb_min_pixels) || AB.norm() < o.end_search_min_link_px) continue;
    const Vec2 along = AB.normalized(), across = perp(along);
    auto score = [&](const Vec2& d) {
      // The link's own pixels turned about A and stretched along it so that its end B goes
      // to B + d (not across it: the cage keeps the width, which the features set).
      const Vec2 AB2 = AB + d;
      const double stretch = AB2.norm() / AB.norm();
      const Eigen::Rotation2Dd R(std::atan2(AB2.y(), AB2.x()) - std::atan2(AB.y(), AB.x()));
      long on = 0;
      for (std::size_t k = 0; k < pts.size(); ++k) {
        if (k >= n_link) {
          on += user_at(f, labels, r, pts[k] + d);
          continue;
        }
        const Vec2 q = pts[k] - A;
        on += user_at(f, labels, r, A + R * Vec2(stretch * q.dot(along) * along + q.dot(across) * across));
      }
      return on;
    };
    const long on0 = score(Vec2::Zero());
    // Kept only for a clear gain, as the turns; too few pixels off the user to reach it:
    // nothing to search.
    const double needed = o.search_min_gain * static_cast<double>(pts.size());
    if (static_cast<double>(pts.size() - static_cast<std::size_t>(on0)) < needed) continue;
    long best = on0;
    Vec2 best_d = Vec2::Zero();
    auto consider = [&](const Vec2& d) {
      // Within the disc, not shorter than the cage allows (min_shrink), not folded back.
      if (d.squaredNorm() > double(max_end) * max_end || d == Vec2::Zero()) return;
      if ((AB + d).norm() < o.min_shrink * AB.norm() || (AB + d).dot(AB) <= 0) return;
      const long on = score(d);
      if (on > best || (on == best && d.squaredNorm() < best_d.squaredNorm())) {
        best = on;
        best_d = d;
      }
    };
    // Coarse to fine: coarse_px steps over the disc, then 1 px about the best.
    for (int dv = -max_end; dv <= max_end; dv += coarse_px) {
      for (int du = -max_end; du <= max_end; du += coarse_px) consider(Vec2(du, dv));
    }
    const Vec2 coarse = best_d;
    const int fine = coarse_px - 1;
    for (int dv = -fine; dv <= fine; ++dv) {
      for (int du = -fine; du <= fine; ++du) consider(coarse + Vec2(du, dv));
    }
    if (best_d == Vec2::Zero() || best - on0 < needed) continue;
    const Vec2 AB2 = AB + best_d;
    link_turn_[li] += std::atan2(AB2.y(), AB2.x()) - std::atan2(AB.y(), AB.x());
    for (std::size_t lj = li; lj < links.size(); ++lj) {
      out.searched[core::index(links[lj].b)] += best_d;
      out.moved[core::index(links[lj].b)] = true;
    }
    if (li == 1) out.end_shift = best_d;
  }
}

void LimbSearch::shift_limb(const FrameView& f, int r, const UserLabels& labels, LimbPlacement& out) {
  // The pixels as the turns placed them, each with the depth of its link's axis where it lies
  // nearest.
  const auto& links = region_links(static_cast<anatomy::Region>(r));
  const CorrectionOptions& o = f.options;
  const JointPx& anatomy_2d = f.landmarks.anatomy;
  const bool any_foreshortened = std::any_of(links.begin(), links.end(), [&](const RegionLink& l) {
    return l.rays && foreshortened(l, f.in.anatomy_joints, anatomy_2d, f.camera, o);
  });
  const int max_shift = static_cast<int>(o.limb_shift_px);
  if (!any_foreshortened || max_shift <= 0 || px_.size() < static_cast<std::size_t>(o.limb_min_pixels)) return;
  std::vector<Vec2>& pts = pts_;
  std::vector<double>& z_max_mm = z_max_mm_;
  pts.clear();
  z_max_mm.clear();
  for (std::size_t k = 0; k < px_.size(); ++k) {
    const RegionLink& l = links[static_cast<std::size_t>(link_[k])];
    const int ia = core::index(l.a), ib = core::index(l.b);
    double t = 0;
    segment_distance(px_[k], anatomy_2d[ia], anatomy_2d[ib], &t);
    const double z = (1 - t) * f.in.anatomy_joints[ia].z() + t * f.in.anatomy_joints[ib].z();
    z_max_mm.push_back(1000.0 * (z + o.limb_shift_depth_m));
    pts.push_back(placed(f, r, k, out));
  }
  const auto& mm = f.in.depth->mm;
  const int W = f.W, H = f.H;
  // On the user, and not behind the limb (a reading of 0 is a hole: it counts).
  auto score = [&](int du, int dv) {
    long on = 0;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const int u = static_cast<int>(std::lround(pts[k].x())) + du;
      const int v = static_cast<int>(std::lround(pts[k].y())) + dv;
      if (u < 0 || v < 0 || u >= W || v >= H) continue;
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      on += labels.owns(i, r) && (mm[i] == 0 || mm[i] <= z_max_mm[k]);
    }
    return on;
  };
  const long on0 = score(0, 0);
  long best = on0;
  int best_du = 0, best_dv = 0;
  for (int dv = -max_shift; dv <= max_shift; ++dv) {
    for (int du = -max_shift; du <= max_shift; ++du) {
      if (du * du + dv * dv > max_shift * max_shift) continue;
      const long on = score(du, dv);
      // Strictly better, or as good and a smaller shift.
      if (on > best || (on == best && du * du + dv * dv < best_du * best_du + best_dv * best_dv)) {
        best = on;
        best_du = du;
        best_dv = dv;
      }
    }
  }
  // Only for a clear gain, as the turns.
  if ((best_du != 0 || best_dv != 0) && best - on0 >= o.search_min_gain * static_cast<double>(pts.size())) {
    const Vec2 shift(best_du, best_dv);
    for (JointId j : region_joints(static_cast<anatomy::Region>(r))) {
      out.searched[core::index(j)] += shift;
      out.moved[core::index(j)] = true;
    }
    out.limb_shift = shift;
  }
}

}  // namespace anatomirror::correct::detail
