/// \file
/// The per-frame image-space correction (correct/corrector.hpp): depth contours, features,
/// landmark correction, cage warping, η.

#include "anatomirror/correct/corrector.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Geometry>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace anatomirror::correct {

namespace {

constexpr int kMaxLinks = 8;  // links per region, at most (head and torso)
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uint8_t kCoveredAlpha = 128;  // a pixel at least half covered is anatomy (eta.hpp)

using Vec2 = Eigen::Vector2d;

Vec2 perp(const Vec2& d) { return {-d.y(), d.x()}; }

/// Distance from p to segment a–b and the parameter t ∈ [0, 1] of the closest point.
double segment_distance(const Vec2& p, const Vec2& a, const Vec2& b, double* t_out = nullptr) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 1e-12 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  if (t_out != nullptr) *t_out = t;
  return (p - (a + t * ab)).norm();
}

double segment_distance3(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 1e-12 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

}  // namespace

const std::vector<RegionLink>& region_links(anatomy::Region region) {
  using J = JointId;
  static const std::array<std::vector<RegionLink>, anatomy::kRegionCount> links{{
      {{J::SpineBase, J::SpineMid, true},
       {J::SpineMid, J::SpineShoulder, true},
       {J::SpineShoulder, J::Neck, false},
       {J::Neck, J::Head, true, 2.0, true},
       {J::SpineShoulder, J::ShoulderLeft, true},
       {J::SpineShoulder, J::ShoulderRight, true},
       {J::SpineBase, J::HipLeft, false},
       {J::SpineBase, J::HipRight, false}},
      {{J::ShoulderLeft, J::ElbowLeft, true}, {J::ElbowLeft, J::WristLeft, true}, {J::WristLeft, J::HandLeft, true},
       {J::HandLeft, J::HandTipLeft, true}},
      {{J::ShoulderRight, J::ElbowRight, true}, {J::ElbowRight, J::WristRight, true},
       {J::WristRight, J::HandRight, true}, {J::HandRight, J::HandTipRight, true}},
      {{J::HipLeft, J::KneeLeft, true}, {J::KneeLeft, J::AnkleLeft, true, 1.0, true}, {J::AnkleLeft, J::FootLeft, false}},
      {{J::HipRight, J::KneeRight, true}, {J::KneeRight, J::AnkleRight, true, 1.0, true}, {J::AnkleRight, J::FootRight, false}},
  }};
  return links[static_cast<int>(region)];
}

const std::vector<JointId>& region_joints(anatomy::Region region) {
  static const std::array<std::vector<JointId>, anatomy::kRegionCount> joints = [] {
    std::array<std::vector<JointId>, anatomy::kRegionCount> out;
    for (int r = 0; r < anatomy::kRegionCount; ++r) {
      std::array<bool, core::kJointCount> seen{};
      for (const RegionLink& l : region_links(static_cast<anatomy::Region>(r))) {
        for (JointId j : {l.a, l.b}) {
          if (!seen[core::index(j)]) out[r].push_back(j);
          seen[core::index(j)] = true;
        }
      }
    }
    return out;
  }();
  return joints[static_cast<int>(region)];
}

std::string_view name(SkipReason r) {
  switch (r) {
    case SkipReason::None: return "warped";
    case SkipReason::EtaAboveThreshold: return "eta_above_threshold";
    case SkipReason::NoAnatomy: return "no_anatomy";
    case SkipReason::NoUser: return "no_user_pixels";
    case SkipReason::NoKinectBody: return "no_kinect_body";
    case SkipReason::TooFewFeatures: return "too_few_features";
    case SkipReason::FitFailed: return "fit_failed";
    case SkipReason::ShiftTooLarge: return "shift_too_large";
    case SkipReason::OutOfView: return "out_of_view";
    case SkipReason::Disabled: return "correction_off";
    case SkipReason::NoImprovement: return "no_improvement";
  }
  return "unknown";
}

Status CorrectionOptions::validate() const {
  auto bad = [](const char* field, double v, const char* rule) {
    return make_error("correction options: ", field, " = ", v, ". Violated constraint: ", rule);
  };
  if (subdivisions < 1 || subdivisions > 32) return bad("subdivisions", subdivisions, "1..32");
  if (!(max_ray_px > 0)) return bad("max_ray_px", max_ray_px, "> 0");
  if (!(margin_px >= 0)) return bad("margin_px", margin_px, ">= 0");
  if (!(max_link_angle_deg > 0 && max_link_angle_deg <= 90)) return bad("max_link_angle_deg", max_link_angle_deg, "(0, 90]");
  if (!(min_foreshortening >= 0 && min_foreshortening < 1)) return bad("min_foreshortening", min_foreshortening, "[0, 1)");
  if (!(max_feature_gap_px > 0)) return bad("max_feature_gap_px", max_feature_gap_px, "> 0");
  if (!(landmark_weight > 0)) return bad("landmark_weight", landmark_weight, "> 0");
  if (!(landmark_gate_px > 0)) return bad("landmark_gate_px", landmark_gate_px, "> 0");
  if (!(max_shift_px > 0)) return bad("max_shift_px", max_shift_px, "> 0");
  if (!(min_link_px >= 0)) return bad("min_link_px", min_link_px, ">= 0");
  if (!(max_turn_deg >= 0 && max_turn_deg <= 180)) return bad("max_turn_deg", max_turn_deg, "[0, 180]");
  if (!(max_stretch >= 1)) return bad("max_stretch", max_stretch, ">= 1");
  if (!(min_shrink > 0 && min_shrink <= 1)) return bad("min_shrink", min_shrink, "in (0, 1]");
  if (!(min_area_ratio >= 0 && min_area_ratio <= 1)) return bad("min_area_ratio", min_area_ratio, "[0, 1]");
  if (!(limb_search_deg >= 0 && limb_search_deg <= 90)) return bad("limb_search_deg", limb_search_deg, "[0, 90]");
  if (!(limb_shift_px >= 0 && limb_shift_px <= 64)) return bad("limb_shift_px", limb_shift_px, "[0, 64]");
  if (!(end_search_px >= 0 && end_search_px <= 64)) return bad("end_search_px", end_search_px, "[0, 64]");
  if (!(limb_shift_depth_m > 0)) return bad("limb_shift_depth_m", limb_shift_depth_m, "> 0");
  if (!(lateral_min > 0 && lateral_min <= 1 && lateral_max >= 1)) {
    return bad("lateral_min", lateral_min, "0 < lateral_min <= 1 <= lateral_max");
  }
  if (!(skip_eta >= 0)) return bad("skip_eta", skip_eta, ">= 0");
  if (canny_low < 1 || canny_high < canny_low) return bad("canny_low", canny_low, "1 <= canny_low <= canny_high");
  if (!(kalman_q_px2 > 0) || !(kalman_r_px2 > 0) || !(kalman_gate_px > 0)) {
    return bad("kalman_q_px2", kalman_q_px2, "kalman q, r and gate > 0");
  }
  if (Status s = tps.validate(); !s) return s;
  return cage.validate();
}

Corrector::Corrector(const core::CameraModel& depth_camera,
                     const std::array<double, anatomy::kRegionCount>& region_radius_m, const CorrectionOptions& options)
    : camera_(depth_camera), radius_m_(region_radius_m), options_(options) {
  // Two per sub-landmark of every link (its sides), then one per link for its end (caps).
  filters_.resize(static_cast<std::size_t>(anatomy::kRegionCount) * kMaxLinks * (options_.subdivisions * 2 + 1));
}

void Corrector::reset() {
  for (Filter& f : filters_) f = Filter{};
  frame_ = 0;
}

Status Corrector::correct(const CorrectionInput& in, CorrectionResult& out,
                          std::array<render::ImageRGBA8, anatomy::kRegionCount>& warped) {
  if (Status s = options_.validate(); !s) return s;
  if (in.layers == nullptr) return make_error("Corrector::correct: no region layers");
  const int W = camera_.width, H = camera_.height;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    const auto& L = (*in.layers)[r];
    if (L.width != W || L.height != H) {
      return make_error("Corrector::correct: region layer ", r, " is ", L.width, " x ", L.height,
                        " px, the depth camera ", W, " x ", H);
    }
  }
  ++frame_;
  const auto& layers = *in.layers;
  for (int r = 0; r < anatomy::kRegionCount; ++r) warped[r] = layers[r];
  out.reason.clear();
  out.regions_warped = 0;
  out.features.anatomy.clear();
  out.features.depth.clear();
  out.features.target.clear();
  out.features.region.clear();
  for (auto& c : out.depth_contours) c.clear();
  for (auto& rc : out.regions) {
    rc.skipped = SkipReason::None;
    rc.features = rc.landmarks = 0;
    rc.residual_px = rc.max_shift_px = 0.0;
    rc.limb_shift_px.setZero();
    rc.end_shift_px.setZero();
    rc.from.clear();
    rc.to.clear();
    rc.source_link.clear();
    rc.lateral.clear();
    rc.cage.src.clear();
    rc.cage.dst.clear();
    rc.cage.triangles.clear();
  }

  // ---- landmarks: the anatomy and Kinect 2D skeletons ----
  std::array<bool, core::kJointCount> anatomy_ok{};
  for (int j = 0; j < core::kJointCount; ++j) {
    const auto uv = in.anatomy_joints[j].allFinite() ? camera_.project(in.anatomy_joints[j]) : std::nullopt;
    anatomy_ok[j] = uv.has_value() && std::abs(uv->x()) < 4.0 * W && std::abs(uv->y()) < 4.0 * H;
    out.anatomy_2d[j] = anatomy_ok[j] ? *uv : Vec2(kNaN, kNaN);
  }
  std::array<bool, core::kJointCount> kinect_ok{};
  for (int j = 0; j < core::kJointCount; ++j) {
    out.kinect_2d[j] = out.anatomy_2d[j];
    if (in.kinect_body == nullptr) continue;
    const core::Joint& kj = in.kinect_body->joints[j];
    if (kj.state != core::TrackingState::Tracked || !kj.p_D.allFinite()) continue;
    const auto uv = camera_.project(kj.p_D);
    if (!uv || std::abs(uv->x()) > 4.0 * W || std::abs(uv->y()) > 4.0 * H) continue;
    kinect_ok[j] = true;
    out.kinect_2d[j] = *uv;
  }
  out.updated_2d = out.anatomy_2d;

  // ---- η before (and the frames that cannot be corrected at all) ----
  const bool have_user = in.body_index != nullptr && !in.body_index->empty() && in.body_index->width == W &&
                         in.body_index->height == H;
  if (in.body_index == nullptr || in.body_index->empty()) {
    out.eta_before = EtaFrame{};
    out.eta_before.eta.fill(kNaN);
    out.eta_before.eta_all = out.eta_before.coverage = kNaN;
    for (int r = 0; r < anatomy::kRegionCount; ++r) {  // the anatomy is there all the same
      const auto& rgba = layers[r].rgba;
      for (std::size_t i = 3; i < rgba.size(); i += 4) out.eta_before.anatomy_pixels[r] += rgba[i] >= kCoveredAlpha;
    }
  } else if (in.body_index->width != W || in.body_index->height != H) {
    return make_error("Corrector::correct: body index is ", in.body_index->width, " x ", in.body_index->height,
                      " px, the depth camera ", W, " x ", H);
  } else {
    // The box holding every user and anatomy pixel, grown by a margin for the warps: all the
    // per-pixel work below looks only inside it.
    roi_ = PixelBox{W, H, -1, -1};
    const auto grow = [this](int u, int v) {
      roi_.u0 = std::min(roi_.u0, u), roi_.u1 = std::max(roi_.u1, u);
      roi_.v0 = std::min(roi_.v0, v), roi_.v1 = std::max(roi_.v1, v);
    };
    const std::uint8_t* bix = in.body_index->index.data();
    for (int v = 0; v < H; ++v) {
      const std::uint8_t* row = bix + static_cast<std::size_t>(v) * W;
      int first = -1, last = -1;
      for (int u = 0; u < W; ++u) {
        if (row[u] == in.slot) {
          if (first < 0) first = u;
          last = u;
        }
      }
      for (int r = 0; r < anatomy::kRegionCount && (first > 0 || last < W - 1); ++r) {
        const std::uint8_t* a = layers[r].rgba.data() + static_cast<std::size_t>(v) * W * 4 + 3;
        for (int u = 0; u < (first < 0 ? W : first); ++u) {
          if (a[4 * u] != 0) {
            first = u;
            if (last < 0) last = u;
            break;
          }
        }
        for (int u = W - 1; u > std::max(last, 0); --u) {
          if (a[4 * u] != 0) {
            last = u;
            break;
          }
        }
      }
      if (first >= 0) grow(first, v), grow(last, v);
    }
    const int m = 2 * options_.cage.cell_px + 4;
    if (!roi_.empty()) {
      roi_ = {std::max(0, roi_.u0 - m), std::max(0, roi_.v0 - m), std::min(W - 1, roi_.u1 + m), std::min(H - 1, roi_.v1 + m)};
    }
    auto e = measure_eta(layers, *in.body_index, in.slot, kCoveredAlpha, &roi_);
    if (!e) return e.error();
    out.eta_before = *e;
  }
  const bool have_depth = in.depth != nullptr && !in.depth->empty() && in.depth->width == W && in.depth->height == H;
  if (in.depth != nullptr && !in.depth->empty() && !have_depth) {
    return make_error("Corrector::correct: depth is ", in.depth->width, " x ", in.depth->height,
                      " px, the depth camera ", W, " x ", H);
  }
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = out.regions[r];
    rc.eta_before = rc.eta_after = out.eta_before.eta[r];
    rc.pixels_before = rc.pixels_after = out.eta_before.anatomy_pixels[r];
    if (rc.pixels_before == 0) {
      rc.skipped = SkipReason::NoAnatomy;
    } else if (!have_user || !have_depth || out.eta_before.user_pixels == 0) {
      rc.skipped = SkipReason::NoUser;
    } else if (in.kinect_body == nullptr) {
      rc.skipped = SkipReason::NoKinectBody;
    } else if (std::isfinite(rc.eta_before) && rc.eta_before >= options_.skip_eta) {
      rc.skipped = SkipReason::EtaAboveThreshold;
    } else {
      for (const RegionLink& l : region_links(static_cast<anatomy::Region>(r))) {
        if (!anatomy_ok[core::index(l.a)] || !anatomy_ok[core::index(l.b)]) rc.skipped = SkipReason::OutOfView;
      }
    }
  }
  auto any_to_warp = [&out] {
    return std::any_of(out.regions.begin(), out.regions.end(),
                       [](const RegionCorrection& rc) { return rc.skipped == SkipReason::None; });
  };
  if (!any_to_warp()) {
    out.eta_after = out.eta_before;
    out.reason = "no region to warp";
    return {};
  }

  const auto& bi = in.body_index->index;
  const auto& mm = in.depth->mm;
  const std::size_t n = static_cast<std::size_t>(W) * H;

  // ---- depth contours: Canny on the user's depth, contours, each point to a region ----
  // The user's depth as 8 bit, 8 mm per level about the torso's depth, 0 off the user (so the
  // silhouette is a strong edge); pixels of the user without a reading take the last reading
  // on their row, and a 5 × 5 median removes flying pixels and small holes.
  depth8_.assign(n, 0);
  const double z_ref_mm = 1000.0 * in.anatomy_joints[core::index(JointId::SpineMid)].z();
  for (int v = roi_.v0; v <= roi_.v1; ++v) {
    std::uint8_t last = 128;
    for (int u = roi_.u0; u <= roi_.u1; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      if (bi[i] != in.slot) continue;
      if (mm[i] == 0) {
        depth8_[i] = last;
        continue;
      }
      const double level = 128.0 + (mm[i] - z_ref_mm) / 8.0;
      last = static_cast<std::uint8_t>(std::clamp(level, 1.0, 255.0));
      depth8_[i] = last;
    }
  }
  blurred_.resize(n);
  edges_.resize(n);
  std::fill(edges_.begin(), edges_.end(), std::uint8_t{0});
  const cv::Rect box(roi_.u0, roi_.v0, roi_.u1 - roi_.u0 + 1, roi_.v1 - roi_.v0 + 1);
  cv::Mat d8 = cv::Mat(H, W, CV_8UC1, depth8_.data())(box), bl = cv::Mat(H, W, CV_8UC1, blurred_.data())(box),
          ed = cv::Mat(H, W, CV_8UC1, edges_.data())(box);
  cv::medianBlur(d8, bl, 5);
  cv::Canny(bl, ed, options_.canny_low, options_.canny_high, 3, false);
  std::vector<std::vector<cv::Point>> contours;
  // RETR_LIST, not only the outermost: a hand in front of the torso has a closed depth contour
  // inside the silhouette's.
  cv::findContours(ed, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE, cv::Point(roi_.u0, roi_.v0));
  // Every link of the Kinect 2D skeleton (the anatomy's where a joint is not tracked).
  struct LabelLink {
    Vec2 a, b;
    std::uint8_t region;
    double inv_radius2;  // 1 / (the region's cross-section radius, radius_m_, in px at the link's depth)²
    Vec2 ab;             // b − a
    double inv_len2;     // 1 / |b − a|² (0 for a point)
  };
  std::vector<LabelLink> label_links;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    for (const RegionLink& l : region_links(static_cast<anatomy::Region>(r))) {
      const int ia = core::index(l.a), ib = core::index(l.b);
      if (!anatomy_ok[ia] || !anatomy_ok[ib]) continue;
      const double z = 0.5 * (in.anatomy_joints[ia].z() + in.anatomy_joints[ib].z());
      const double radius_px = z > 0 ? radius_m_[r] * camera_.fx / z : 1.0;
      const double rp = std::max(1.0, radius_px);
      const Vec2 ab = out.kinect_2d[ib] - out.kinect_2d[ia];
      label_links.push_back({out.kinect_2d[ia], out.kinect_2d[ib], static_cast<std::uint8_t>(r), 1.0 / (rp * rp), ab,
                             ab.squaredNorm() > 1e-12 ? 1.0 / ab.squaredNorm() : 0.0});
    }
  }
  auto region_at = [&label_links](const Vec2& p) -> int {
    double best = std::numeric_limits<double>::infinity();
    int region = -1;
    for (const LabelLink& l : label_links) {
      const double d = segment_distance(p, l.a, l.b);
      if (d < best) {
        best = d;
        region = l.region;
      }
    }
    return region;
  };
  // Which part of the user each user pixel is, a bit per region: within the region's
  // cross-section radius of one of its Kinect links, or nearest to its links in radii (a pixel
  // 35 px from the spine and 15 px from a hanging arm is the trunk's). 0 off the user.
  // Row by row over the user's span, link by link, in float (a loop without branches, for the
  // compiler to vectorise).
  // Only the limb search (with its limb shift and end search) asks, and only for a limb to warp
  // (the regions after the head and torso).
  const auto to_warp = [](const RegionCorrection& rc) { return rc.skipped == SkipReason::None; };
  const bool limbs_searched =
      options_.limb_search_deg > 0 && std::any_of(out.regions.begin() + 1, out.regions.end(), to_warp);
  if (limbs_searched) {
    user_region_.assign(n, 0);
    for (int v = roi_.v0; v <= roi_.v1; ++v) {
      const std::uint8_t* row = bi.data() + static_cast<std::size_t>(v) * W;
      int u0 = roi_.u0, u1 = roi_.u1;
      while (u0 <= u1 && row[u0] != in.slot) ++u0;
      while (u1 >= u0 && row[u1] != in.slot) --u1;
      if (u0 > u1) continue;
      const int m = u1 - u0 + 1;
      label_best_.assign(static_cast<std::size_t>(m), std::numeric_limits<float>::infinity());
      label_bits_.assign(static_cast<std::size_t>(m), 0);
      label_nearest_.assign(static_cast<std::size_t>(m), 0);
      float* __restrict best = label_best_.data();
      std::uint32_t* __restrict bits = label_bits_.data();
      std::uint32_t* __restrict nearest = label_nearest_.data();
      for (const LabelLink& l : label_links) {
        const float ax = static_cast<float>(l.a.x()), abx = static_cast<float>(l.ab.x()), aby = static_cast<float>(l.ab.y());
        const float dy = static_cast<float>(v - l.a.y()), il2 = static_cast<float>(l.inv_len2);
        const float ir2 = static_cast<float>(l.inv_radius2);
        const std::uint32_t bit = 1u << l.region, one_plus = l.region + 1u;
        const float fu0 = static_cast<float>(u0) - ax;
        for (int k = 0; k < m; ++k) {
          const float dx = fu0 + static_cast<float>(k);
          const float t = std::min(1.0f, std::max(0.0f, (dx * abx + dy * aby) * il2));
          const float ex = dx - t * abx, ey = dy - t * aby;
          const float d2 = (ex * ex + ey * ey) * ir2;  // (distance / radius)²
          bits[k] |= d2 <= 1.0f ? bit : 0u;
          const bool nearer = d2 < best[k];
          best[k] = nearer ? d2 : best[k];
          nearest[k] = nearer ? one_plus : nearest[k];
        }
      }
      std::uint8_t* out_row = user_region_.data() + static_cast<std::size_t>(v) * W;
      for (int k = 0; k < m; ++k) {
        const int u = u0 + k;
        if (row[u] != in.slot) continue;
        out_row[u] = static_cast<std::uint8_t>(bits[k] | (nearest[k] > 0 ? 1u << (nearest[k] - 1) : 0u));
      }
    }
  }
  auto own_user = [&](std::size_t i, int r) { return ((user_region_[i] >> r) & 1u) != 0; };
  edge_region_.assign(n, 0);
  for (const auto& c : contours) {
    for (const cv::Point& p : c) {
      const int r = region_at(Vec2(p.x, p.y));
      if (r < 0) continue;
      edge_region_[static_cast<std::size_t>(p.y) * W + p.x] = static_cast<std::uint8_t>(r + 1);
      out.depth_contours[r].emplace_back(p.x, p.y);
    }
  }

  // ---- features and landmark correction, per region ----
  const int S = options_.subdivisions;
  const double step = 0.5;
  // Distance along `dir` from p to where the region's anatomy ends (p inside it), or nullopt.
  auto march_anatomy = [&](const render::ImageRGBA8& layer, const Vec2& p, const Vec2& dir) -> std::optional<double> {
    auto inside = [&](const Vec2& q) {
      const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
      if (u < 0 || v < 0 || u >= W || v >= H) return false;
      return layer.rgba[(static_cast<std::size_t>(v) * W + u) * 4 + 3] != 0;
    };
    if (!inside(p)) return std::nullopt;
    for (double s = step; s <= options_.max_ray_px; s += step) {
      if (!inside(p + s * dir)) return s - 0.5 * step;
    }
    return std::nullopt;
  };
  // Distance along `dir` from p (on the user) to the region's depth contour, or nullopt when
  // the ray leaves the image, meets another region's contour first, or finds nothing.
  auto march_depth = [&](int region, const Vec2& p, const Vec2& dir) -> std::optional<double> {
    const int u0 = static_cast<int>(std::lround(p.x())), v0 = static_cast<int>(std::lround(p.y()));
    if (u0 < 0 || v0 < 0 || u0 >= W || v0 >= H || bi[static_cast<std::size_t>(v0) * W + u0] != in.slot) {
      return std::nullopt;
    }
    for (double s = step; s <= options_.max_ray_px; s += step) {
      const Vec2 q = p + s * dir;
      const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
      if (u < 0 || v < 0 || u >= W || v >= H) return std::nullopt;
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      if (edge_region_[i] != 0) {
        if (edge_region_[i] == region + 1) return s;
        return std::nullopt;
      }
      if (bi[i] != in.slot) {
        if (region_at(q) == region) return s - 0.5 * step;
        return std::nullopt;
      }
    }
    return std::nullopt;
  };
  auto filtered = [&](std::size_t id, double measured) {
    Filter& f = filters_[id];
    if (frame_ - f.last_frame > 3) {
      f.s = measured;
      f.p = options_.kalman_r_px2;
    } else {
      f.p += options_.kalman_q_px2 * static_cast<double>(frame_ - f.last_frame);
      const double y = measured - f.s;
      if (std::abs(y) > options_.kalman_gate_px) {
        f.s = measured;
        f.p = options_.kalman_r_px2;
      } else {
        const double k = f.p / (f.p + options_.kalman_r_px2);
        f.s += k * y;
        f.p *= (1.0 - k);
      }
    }
    f.last_frame = frame_;
    return f.s;
  };

  std::array<std::optional<Tps2d>, anatomy::kRegionCount> maps;
  // Per region and link, the anatomy feature pairs (for the scale across the link).
  struct Pair {
    int link;
    Vec2 lo, hi;  // anatomy feature points, − and + side
  };
  std::vector<Vec2> src, dst;
  std::vector<double> weight;
  std::array<std::vector<Pair>, anatomy::kRegionCount> pairs;
  // Per region and link, the anatomy end its cap feature found (the top of the skull).
  std::array<std::array<std::optional<Vec2>, kMaxLinks>, anatomy::kRegionCount> cap_end;
  const double cos_limit = std::cos(options_.max_link_angle_deg * M_PI / 180.0);
  // One feature of region r: the anatomy point, its depth feature (NaN: none) and its target.
  auto add_feature = [&](int r, const Vec2& anatomy_pt, const Vec2& depth_pt, const Vec2& target) {
    src.push_back(anatomy_pt);
    dst.push_back(target);
    weight.push_back(1.0);
    out.features.anatomy.push_back(anatomy_pt);
    out.features.depth.push_back(depth_pt);
    out.features.target.push_back(target);
    out.features.region.push_back(static_cast<std::uint8_t>(r));
  };
  // A link pointing so far toward or away from the camera that its image is shorter than
  // min_foreshortening of its length (its normals say nothing about its outline).
  auto foreshortened = [&](const RegionLink& l) {
    const Eigen::Vector3d& A = in.anatomy_joints[core::index(l.a)];
    const Eigen::Vector3d& B = in.anatomy_joints[core::index(l.b)];
    const double z = 0.5 * (A.z() + B.z());
    const double full_px = z > 0 ? (A - B).norm() * camera_.fx / z : 0.0;
    const double image_px = (out.anatomy_2d[core::index(l.b)] - out.anatomy_2d[core::index(l.a)]).norm();
    return !(full_px > 0) || image_px < options_.min_foreshortening * full_px;
  };
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = out.regions[r];
    if (rc.skipped != SkipReason::None) continue;
    const auto& links = region_links(static_cast<anatomy::Region>(r));
    src.clear();
    dst.clear();
    weight.clear();
    int feature_points = 0;
    // Limb search (beyond the paper): a limb that moved fast is drawn where the lagging
    // skeleton was, often beside its silhouette, too far for features. Each limb link in turn
    // (upper arm, forearm, hand; thigh, shank, foot) is turned about its proximal joint, with everything
    // distal to it, to the angle that puts most of those anatomy pixels on the user; the turned
    // joints become constraints of the spline and the origins of the depth rays.
    std::array<Vec2, core::kJointCount> searched = out.anatomy_2d;
    std::array<bool, core::kJointCount> moved{};
    if (r != static_cast<int>(anatomy::Region::HeadTorso) && options_.limb_search_deg > 0) {
      const render::ImageRGBA8& L = layers[r];
      // The region's anatomy pixels, each with its nearest link.
      limb_px_.clear();
      limb_link_.clear();
      // Every second pixel each way: a quarter of them score a turn as well as all of them.
      for (int v = roi_.v0; v <= roi_.v1; v += 2) {
        for (int u = roi_.u0; u <= roi_.u1; u += 2) {
          if (L.rgba[(static_cast<std::size_t>(v) * W + u) * 4 + 3] < kCoveredAlpha) continue;
          const Vec2 p(u, v);
          double best = 1e18;
          int bl = 0;
          for (std::size_t li = 0; li < links.size(); ++li) {
            const double d = segment_distance(p, out.anatomy_2d[core::index(links[li].a)],
                                              out.anatomy_2d[core::index(links[li].b)]);
            if (d < best) best = d, bl = static_cast<int>(li);
          }
          limb_px_.push_back(p);
          limb_link_.push_back(bl);
        }
      }
      // On the user, and on the limb's part of the user (user_region_): an arm hanging beside
      // the torso is not turned onto the torso to be "on the user".
      auto user_at = [&](const Vec2& q) {
        const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
        return u >= 0 && v >= 0 && u < W && v < H && own_user(static_cast<std::size_t>(v) * W + u, r);
      };
      Eigen::Rotation2Dd total(0.0);
      std::array<double, kMaxLinks> link_turn{};  // rad, each link's turn so far
      for (std::size_t li = 0; li < 3 && li < links.size(); ++li) {
        const Vec2 a0 = out.anatomy_2d[core::index(links[li].a)];
        const Vec2 a = searched[core::index(links[li].a)];
        // The pixels of this link and the ones after it, as the turns so far have placed them.
        std::vector<Vec2> pts;
        for (std::size_t k = 0; k < limb_px_.size(); ++k) {
          if (static_cast<std::size_t>(limb_link_[k]) < li) continue;
          pts.push_back(total * (limb_px_[k] - a0) + a);
        }
        if (pts.size() < 8) break;
        // A link seen nearly end-on has no direction to turn (as in the cage, min_link_px).
        if ((out.anatomy_2d[core::index(links[li].b)] - a0).norm() < options_.min_link_px) continue;
        const double step_deg = 2.0;
        const int n_steps = static_cast<int>(options_.limb_search_deg / step_deg);
        long best_inside = -1, inside0 = 0;
        int best_k = 0;
        for (int k = -n_steps; k <= n_steps; ++k) {
          const Eigen::Rotation2Dd R(k * step_deg * M_PI / 180.0);
          long inside = 0;
          for (const Vec2& p : pts) inside += user_at(R * (p - a) + a);
          if (k == 0) inside0 = inside;
          // Strictly better, or as good and a smaller turn.
          if (inside > best_inside || (inside == best_inside && std::abs(k) < std::abs(best_k))) {
            best_inside = inside;
            best_k = k;
          }
        }
        // Turn only for a clear gain (not to chase the silhouette's noise).
        if (best_k == 0 || best_inside - inside0 < 0.03 * static_cast<double>(pts.size())) continue;
        const Eigen::Rotation2Dd R(best_k * step_deg * M_PI / 180.0);
        for (std::size_t lj = li; lj < links.size(); ++lj) {
          const int ib = core::index(links[lj].b);
          searched[ib] = R * (searched[ib] - a) + a;
          moved[ib] = true;
          link_turn[lj] += R.angle();
        }
        total = R * total;
      }
      // Anatomy pixel k as the turns (and end moves) so far have placed it.
      auto placed = [&](std::size_t k) {
        const auto lk = static_cast<std::size_t>(limb_link_[k]);
        const int ia = core::index(links[lk].a);
        return Vec2(searched[ia] + Eigen::Rotation2Dd(link_turn[lk]) * (limb_px_[k] - out.anatomy_2d[ia]));
      };
      // The end search (CorrectionOptions::end_search_px): the second link's end first (wrist,
      // ankle), then the third's (hand, foot).
      const int max_end = static_cast<int>(options_.end_search_px);
      for (std::size_t li = 1; max_end > 0 && li <= 2 && li < links.size(); ++li) {
        const Vec2 A = searched[core::index(links[li].a)];
        const Vec2 AB = searched[core::index(links[li].b)] - A;
        // The searched link's pixels first (n_link of them), then those of the links beyond it.
        std::vector<Vec2>& pts = shift_px_;
        pts.clear();
        for (std::size_t k = 0; k < limb_px_.size(); ++k) {
          if (static_cast<std::size_t>(limb_link_[k]) == li) pts.push_back(placed(k));
        }
        const std::size_t n_link = pts.size();
        for (std::size_t k = 0; k < limb_px_.size(); ++k) {
          if (static_cast<std::size_t>(limb_link_[k]) > li) pts.push_back(placed(k));
        }
        if (pts.size() < 8 || AB.norm() < 4.0) continue;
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
              on += user_at(pts[k] + d);
              continue;
            }
            const Vec2 q = pts[k] - A;
            on += user_at(A + R * Vec2(stretch * q.dot(along) * along + q.dot(across) * across));
          }
          return on;
        };
        const long on0 = score(Vec2::Zero());
        // Kept only for a clear gain, as the turns; too few pixels off the user to reach it:
        // nothing to search.
        const double needed = 0.03 * static_cast<double>(pts.size());
        if (static_cast<double>(pts.size() - static_cast<std::size_t>(on0)) < needed) continue;
        long best = on0;
        Vec2 best_d = Vec2::Zero();
        auto consider = [&](const Vec2& d) {
          // Within the disc, not shorter than the cage allows (min_shrink), not folded back.
          if (d.squaredNorm() > double(max_end) * max_end || d == Vec2::Zero()) return;
          if ((AB + d).norm() < options_.min_shrink * AB.norm() || (AB + d).dot(AB) <= 0) return;
          const long on = score(d);
          if (on > best || (on == best && d.squaredNorm() < best_d.squaredNorm())) {
            best = on;
            best_d = d;
          }
        };
        // Coarse to fine: 3 px steps over the disc, then 1 px about the best.
        for (int dv = -max_end; dv <= max_end; dv += 3) {
          for (int du = -max_end; du <= max_end; du += 3) consider(Vec2(du, dv));
        }
        const Vec2 coarse = best_d;
        for (int dv = -2; dv <= 2; ++dv) {
          for (int du = -2; du <= 2; ++du) consider(coarse + Vec2(du, dv));
        }
        if (best_d == Vec2::Zero() || best - on0 < needed) continue;
        const Vec2 AB2 = AB + best_d;
        link_turn[li] += std::atan2(AB2.y(), AB2.x()) - std::atan2(AB.y(), AB.x());
        for (std::size_t lj = li; lj < links.size(); ++lj) {
          searched[core::index(links[lj].b)] += best_d;
          moved[core::index(links[lj].b)] = true;
        }
        if (li == 1) rc.end_shift_px = best_d;
      }
      // The limb shift (see CorrectionOptions::limb_shift_px): the pixels as the turns placed
      // them, each with the depth of its link's axis where it lies nearest.
      const bool any_foreshortened = std::any_of(links.begin(), links.end(), [&](const RegionLink& l) {
        return l.rays && foreshortened(l);
      });
      const int max_shift = static_cast<int>(options_.limb_shift_px);
      if (any_foreshortened && max_shift > 0 && limb_px_.size() >= 8) {
        std::vector<Vec2>& pts = shift_px_;
        std::vector<double>& z_max_mm = shift_z_max_mm_;
        pts.clear();
        z_max_mm.clear();
        for (std::size_t k = 0; k < limb_px_.size(); ++k) {
          const RegionLink& l = links[static_cast<std::size_t>(limb_link_[k])];
          const int ia = core::index(l.a), ib = core::index(l.b);
          double t = 0;
          segment_distance(limb_px_[k], out.anatomy_2d[ia], out.anatomy_2d[ib], &t);
          const double z = (1 - t) * in.anatomy_joints[ia].z() + t * in.anatomy_joints[ib].z();
          z_max_mm.push_back(1000.0 * (z + options_.limb_shift_depth_m));
          pts.push_back(placed(k));
        }
        // On the user, and not behind the limb (a reading of 0 is a hole: it counts).
        auto score = [&](int du, int dv) {
          long on = 0;
          for (std::size_t k = 0; k < pts.size(); ++k) {
            const int u = static_cast<int>(std::lround(pts[k].x())) + du;
            const int v = static_cast<int>(std::lround(pts[k].y())) + dv;
            if (u < 0 || v < 0 || u >= W || v >= H) continue;
            const std::size_t i = static_cast<std::size_t>(v) * W + u;
            on += own_user(i, r) && (mm[i] == 0 || mm[i] <= z_max_mm[k]);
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
        if ((best_du != 0 || best_dv != 0) && best - on0 >= 0.03 * static_cast<double>(pts.size())) {
          const Vec2 shift(best_du, best_dv);
          for (JointId j : region_joints(static_cast<anatomy::Region>(r))) {
            searched[core::index(j)] += shift;
            moved[core::index(j)] = true;
          }
          rc.limb_shift_px = shift;
        }
      }
    }
    for (int j = 0; j < core::kJointCount; ++j) {
      if (!moved[j]) continue;
      src.push_back(out.anatomy_2d[j]);
      dst.push_back(searched[j]);
      weight.push_back(1.0);
    }
    for (std::size_t li = 0; li < links.size(); ++li) {
      const RegionLink& l = links[li];
      if (!l.rays) continue;
      const int ia = core::index(l.a), ib = core::index(l.b);
      const Vec2 a = out.anatomy_2d[ia], b = out.anatomy_2d[ib];
      const bool searched_link = moved[ia] || moved[ib];
      const bool kinect_link = !searched_link && kinect_ok[ia] && kinect_ok[ib];
      const Vec2 ka = searched_link ? searched[ia] : kinect_link ? out.kinect_2d[ia] : a;
      const Vec2 kb = searched_link ? searched[ib] : kinect_link ? out.kinect_2d[ib] : b;
      if ((b - a).norm() < 2.0 || (kb - ka).norm() < 2.0) continue;
      if (foreshortened(l)) continue;  // its normals do not cross its outline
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
        const auto am = march_anatomy(layers[r], pa, -na), ap = march_anatomy(layers[r], pa, na);
        if (!am && !ap) continue;
        const auto dm = am ? march_depth(r, pk, -nk) : std::nullopt;
        const auto dp = ap ? march_depth(r, pk, nk) : std::nullopt;
        if (!dm && !dp) continue;
        const double t_lo = am ? -*am : kNaN, t_hi = ap ? *ap : kNaN;
        const std::size_t id = ((static_cast<std::size_t>(r) * kMaxLinks + li) * S + k) * 2;
        // Depth features in the anatomy ray's coordinate (signed distance along na from pa).
        std::optional<double> s_lo, s_hi;
        if (dm) s_lo = filtered(id, (pk - *dm * nk - pa).dot(na));
        if (dp) s_hi = filtered(id + 1, (pk + *dp * nk - pa).dot(na));
        // A depth feature far from its anatomy feature belongs to something else (another
        // limb's outline, the silhouette seen past a gap in the contour).
        if (s_lo && std::abs(*s_lo - t_lo) > options_.max_feature_gap_px) s_lo.reset();
        if (s_hi && std::abs(*s_hi - t_hi) > options_.max_feature_gap_px) s_hi.reset();
        if (!s_lo && !s_hi) continue;
        double g_lo = t_lo, g_hi = t_hi;  // targets
        const double m = options_.margin_px;
        if (s_lo && s_hi) {
          const double lo = *s_lo + m, hi = *s_hi - m;
          const double width = t_hi - t_lo, silhouette = *s_hi - *s_lo;
          if (silhouette < 2.0) continue;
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
          add_feature(r, pa + tf * na, sd ? Vec2(pa + *sd * na) : Vec2(kNaN, kNaN), pa + (hi_side ? g_hi : g_lo) * na);
          ++feature_points;
        }
        if (am && ap) pairs[r].push_back({static_cast<int>(li), pa + t_lo * na, pa + t_hi * na});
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
        const auto ae = march_anatomy(layers[r], pa, d);
        const auto de = ae ? march_depth(r, pk, dk) : std::nullopt;
        if (ae && de) {
          const std::size_t id = static_cast<std::size_t>(anatomy::kRegionCount) * kMaxLinks * S * 2 +  // past the rays'
                                 static_cast<std::size_t>(r) * kMaxLinks + li;
          const double se = filtered(id, (pk + *de * dk - pa).dot(d));
          // Ends are farther apart than sides when the limb is foreshortened (a squat's shank).
          if (std::abs(se - *ae) <= 2.0 * options_.max_feature_gap_px) {
            const double g = std::min(*ae, se - options_.margin_px);
            cap_end[r][li] = pa + *ae * d;
            // Along the link to inside the silhouette, and across it with the cross-sections
            // near the end (a head offset sideways moves as a whole).
            add_feature(r, pa + *ae * d, pa + se * d, pa + g * d + end_shift * na);
            ++feature_points;
          }
        }
      }
    }
    // Landmarks: anatomy → Kinect as soft constraints (gated against outliers and swaps);
    // a landmark without a usable Kinect one anchors the map where it is, weakly.
    for (JointId j : region_joints(static_cast<anatomy::Region>(r))) {
      const int i = core::index(j);
      const Vec2& a2 = out.anatomy_2d[i];
      if (moved[i]) continue;  // constrained by the limb search already
      if (kinect_ok[i] && (out.kinect_2d[i] - a2).norm() <= options_.landmark_gate_px) {
        src.push_back(a2);
        dst.push_back(out.kinect_2d[i]);
        weight.push_back(options_.landmark_weight);
        ++rc.landmarks;
      } else {
        src.push_back(a2);
        dst.push_back(a2);
        weight.push_back(0.1 * options_.landmark_weight);
      }
    }
    rc.features = feature_points;
    int moved_count = 0;
    for (bool m : moved) moved_count += m;
    if (feature_points + 2 * moved_count < 4) {
      rc.skipped = SkipReason::TooFewFeatures;
      continue;
    }
    auto t = fit_tps(src, dst, weight, options_.tps);
    if (!t && rc.limb_shift_px != Vec2::Zero()) {
      // A limb seen end-on has its joints within a few px of each other, too close for a
      // spline: the shift alone is the map.
      Tps2d shift;
      shift.kind = Tps2d::Kind::Similarity;
      shift.a0 = rc.limb_shift_px;
      t = std::move(shift);
    }
    if (!t) {
      rc.skipped = SkipReason::FitFailed;
      continue;
    }
    rc.residual_px = tps_residual_px(*t, src, dst);
    maps[r] = std::move(*t);
  }

  // ---- the updated 2D skeleton: shared landmarks averaged over the corrected regions ----
  auto average_landmarks = [&] {
    std::array<Vec2, core::kJointCount> sum;
    std::array<int, core::kJointCount> count{};
    for (auto& s : sum) s.setZero();
    for (int r = 0; r < anatomy::kRegionCount; ++r) {
      if (!maps[r] || out.regions[r].skipped != SkipReason::None) continue;
      for (JointId j : region_joints(static_cast<anatomy::Region>(r))) {
        sum[core::index(j)] += (*maps[r])(out.anatomy_2d[core::index(j)]);
        ++count[core::index(j)];
      }
    }
    for (int i = 0; i < core::kJointCount; ++i) {
      out.updated_2d[i] = count[i] > 0 ? Vec2(sum[i] / count[i]) : out.anatomy_2d[i];
    }
  };
  average_landmarks();
  bool dropped = false;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = out.regions[r];
    if (!maps[r] || rc.skipped != SkipReason::None) continue;
    for (JointId j : region_joints(static_cast<anatomy::Region>(r))) {
      const int i = core::index(j);
      rc.max_shift_px = std::max(rc.max_shift_px, (out.updated_2d[i] - out.anatomy_2d[i]).norm());
    }
    if (rc.max_shift_px > options_.max_shift_px) {
      rc.skipped = SkipReason::ShiftTooLarge;
      dropped = true;
    }
  }
  if (dropped) average_landmarks();

  // ---- warping: each corrected region's cage, from the anatomy to the updated 2D skeleton ----
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = out.regions[r];
    if (!maps[r] || rc.skipped != SkipReason::None) continue;
    const auto& links = region_links(static_cast<anatomy::Region>(r));
    // The cage's links: the region's links, plus each extended link's continuation past its
    // end joint (the top of the head), whose end is mapped through the spline directly.
    struct CageLink {
      std::size_t link;
      Link2d from, to;
    };
    std::vector<CageLink> cage_links;
    for (std::size_t li = 0; li < links.size(); ++li) {
      const int ia = core::index(links[li].a), ib = core::index(links[li].b);
      cage_links.push_back({li, {out.anatomy_2d[ia], out.anatomy_2d[ib]}, {out.updated_2d[ia], out.updated_2d[ib]}});
      if (links[li].extent > 1.0) {
        // To the region's end where the cap found it (the spline maps it onto its target).
        const Vec2 a = out.anatomy_2d[ia], b = out.anatomy_2d[ib];
        const Vec2 tip = cap_end[r][li] ? *cap_end[r][li] : Vec2(b + (links[li].extent - 1.0) * (b - a));
        cage_links.push_back({li, {b, tip}, {out.updated_2d[ib], (*maps[r])(tip)}});
      }
    }
    for (CageLink& cl : cage_links) {
      const std::size_t li = cl.link;
      const Link2d from = cl.from;
      Link2d to = cl.to;
      // A short link (a limb pointing at the camera, the foot, the neck) has an unstable
      // direction: it is moved, not turned or stretched. A longer one is turned and stretched
      // within limits.
      const Vec2 d0 = from.b - from.a, d1 = to.b - to.a;
      const Vec2 mid = 0.5 * (to.a + to.b);
      if (d0.norm() < options_.min_link_px || d1.norm() < options_.min_link_px) {
        const Vec2 shift = mid - 0.5 * (from.a + from.b);
        to = {from.a + shift, from.b + shift};
      } else {
        double angle = std::atan2(d0.x() * d1.y() - d0.y() * d1.x(), d0.dot(d1));
        const double max_turn = options_.max_turn_deg * M_PI / 180.0;
        angle = std::clamp(angle, -max_turn, max_turn);
        const double len = d0.norm() * std::clamp(d1.norm() / d0.norm(), options_.min_shrink, options_.max_stretch);
        const Vec2 dir = Eigen::Rotation2Dd(angle) * d0.normalized();
        to = {mid - 0.5 * len * dir, mid + 0.5 * len * dir};
      }
      rc.from.push_back(from);
      rc.to.push_back(to);
      rc.source_link.push_back(static_cast<int>(li));
      // Scale across the link: the median over its feature pairs of mapped / original width.
      std::vector<double> ratios;
      for (const Pair& p : pairs[r]) {
        if (p.link != static_cast<int>(li)) continue;
        const double w0 = (p.hi - p.lo).norm();
        if (w0 < 1.0) continue;
        ratios.push_back(((*maps[r])(p.hi) - (*maps[r])(p.lo)).norm() / w0);
      }
      double lateral = 1.0;
      if (!ratios.empty()) {
        std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
        lateral = std::clamp(ratios[ratios.size() / 2], options_.lateral_min, options_.lateral_max);
      }
      rc.lateral.push_back(lateral);
    }
    mask_.resize(n);
    const auto& rgba = layers[r].rgba;
    std::fill(mask_.begin(), mask_.end(), std::uint8_t{0});
    for (int v = roi_.v0; v <= roi_.v1; ++v) {
      for (int u = roi_.u0; u <= roi_.u1; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        mask_[i] = rgba[i * 4 + 3] != 0;
      }
    }
    const CageLinks cl{rc.from, rc.to, rc.lateral};
    if (Status s = build_cage(mask_, W, H, cl, options_.cage, rc.cage); !s) {
      rc.skipped = SkipReason::FitFailed;
      continue;
    }
    warp_rgba(rc.cage, layers[r], warped[r]);
    ++out.regions_warped;
  }

  // ---- η after; a warp that does not help is undone ----
  // The box grows to wherever the cages moved anatomy (they may take it past the margin).
  PixelBox after_box = roi_;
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
  auto e = measure_eta(warped, *in.body_index, in.slot, kCoveredAlpha, &after_box);
  if (!e) return e.error();
  bool undone = false;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = out.regions[r];
    if (!rc.warped()) continue;
    const bool worse = e->eta[r] < rc.eta_before;
    const bool shrunk = static_cast<double>(e->anatomy_pixels[r]) < options_.min_area_ratio * rc.pixels_before;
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
    e = measure_eta(warped, *in.body_index, in.slot, kCoveredAlpha, &after_box);
    if (!e) return e.error();
  }
  out.eta_after = *e;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    out.regions[r].eta_after = out.eta_after.eta[r];
    out.regions[r].pixels_after = out.eta_after.anatomy_pixels[r];
  }
  if (out.regions_warped == 0) out.reason = "no region could be warped";
  return {};
}

std::array<double, anatomy::kRegionCount> region_radii(const anatomy::AnatomyModel& model) {
  std::array<std::vector<double>, anatomy::kRegionCount> d;
  for (const anatomy::Structure& s : model.structures) {
    if (s.system == anatomy::System::Skin) continue;
    const int r = static_cast<int>(s.region);
    const auto& links = region_links(s.region);
    for (std::size_t v = 0; v < s.mesh.positions.size(); v += 3) {  // every third vertex is plenty
      const Eigen::Vector3d p = s.mesh.positions[v].cast<double>();
      double best = std::numeric_limits<double>::infinity();
      for (const RegionLink& l : links) {
        best = std::min(best, segment_distance3(p, model.joints_A[core::index(l.a)], model.joints_A[core::index(l.b)]));
      }
      d[r].push_back(best);
    }
  }
  std::array<double, anatomy::kRegionCount> radius{0.15, 0.05, 0.05, 0.07, 0.07};  // used where a region is empty
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    if (d[r].empty()) continue;
    const std::size_t k = static_cast<std::size_t>(0.95 * (d[r].size() - 1));
    std::nth_element(d[r].begin(), d[r].begin() + k, d[r].end());
    radius[r] = std::max(0.01, d[r][k]);
  }
  return radius;
}

std::array<std::vector<double>, anatomy::kRegionCount> link_radii(const anatomy::AnatomyModel& model) {
  std::array<std::vector<std::vector<double>>, anatomy::kRegionCount> d;
  for (int r = 0; r < anatomy::kRegionCount; ++r) d[r].resize(region_links(static_cast<anatomy::Region>(r)).size());
  for (const anatomy::Structure& s : model.structures) {
    if (s.system == anatomy::System::Skin) continue;
    const int r = static_cast<int>(s.region);
    const auto& links = region_links(s.region);
    for (std::size_t v = 0; v < s.mesh.positions.size(); v += 3) {
      const Eigen::Vector3d p = s.mesh.positions[v].cast<double>();
      double best = std::numeric_limits<double>::infinity();
      std::size_t best_link = 0;
      for (std::size_t l = 0; l < links.size(); ++l) {
        const double dist =
            segment_distance3(p, model.joints_A[core::index(links[l].a)], model.joints_A[core::index(links[l].b)]);
        if (dist < best) best = dist, best_link = l;
      }
      d[r][best_link].push_back(best);
    }
  }
  const auto region = region_radii(model);
  std::array<std::vector<double>, anatomy::kRegionCount> radius;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    for (auto& v : d[r]) {
      if (v.size() < 10) {
        radius[r].push_back(region[r]);
        continue;
      }
      const std::size_t k = static_cast<std::size_t>(0.95 * (v.size() - 1));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      radius[r].push_back(std::max(0.01, v[k]));
    }
  }
  return radius;
}

double synthetic_depth(const RegionCylinders& c, const Eigen::Vector2d& p, double focal_px) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < c.links.size(); ++i) {
    double t = 0.0;
    const double d = segment_distance(p, c.links[i].a, c.links[i].b, &t);
    const double z = c.z_m[i].first + t * (c.z_m[i].second - c.z_m[i].first);
    if (!(z > 0)) continue;
    const double R = i < c.link_radius_m.size() ? c.link_radius_m[i] : c.radius_m;
    const double r_px = R * focal_px / z;
    const double depth = d < r_px ? z - R * std::sqrt(1.0 - (d / r_px) * (d / r_px))
                                  : z + (d - r_px) * z / focal_px;
    best = std::min(best, depth);
  }
  return best;
}

std::array<RegionCylinders, anatomy::kRegionCount> region_cylinders(
    const CorrectionResult& r, const core::JointPositions& anatomy_joints, const core::CameraModel& camera,
    const std::array<double, anatomy::kRegionCount>& radius_m,
    const std::array<std::vector<double>, anatomy::kRegionCount>* link_radius_m) {
  std::array<RegionCylinders, anatomy::kRegionCount> c;
  auto depth_of = [&](int j) { return (camera.R_KD * anatomy_joints[j] + camera.t_KD).z(); };
  for (int g = 0; g < anatomy::kRegionCount; ++g) {
    c[g].radius_m = radius_m[g];
    for (const RegionLink& l : region_links(static_cast<anatomy::Region>(g))) {
      const int ia = core::index(l.a), ib = core::index(l.b);
      if (!r.updated_2d[ia].allFinite() || !r.updated_2d[ib].allFinite()) continue;
      c[g].links.push_back({r.updated_2d[ia], r.updated_2d[ib]});
      c[g].z_m.emplace_back(depth_of(ia), depth_of(ib));
      if (link_radius_m != nullptr) {
        const auto& lr = (*link_radius_m)[g];
        const std::size_t li = static_cast<std::size_t>(&l - region_links(static_cast<anatomy::Region>(g)).data());
        c[g].link_radius_m.push_back(li < lr.size() ? lr[li] : radius_m[g]);
      }
    }
  }
  return c;
}

Status layer_regions(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                     const std::array<RegionCylinders, anatomy::kRegionCount>& cylinders, double focal_px,
                     render::ImageRGBA8& out, std::vector<std::uint8_t>* owner) {
  const int W = layers[0].width, H = layers[0].height;
  for (int r = 1; r < anatomy::kRegionCount; ++r) {
    if (layers[r].width != W || layers[r].height != H) {
      return make_error("layer_regions: region ", r, " is ", layers[r].width, " x ", layers[r].height, ", region 0 ",
                        W, " x ", H);
    }
  }
  if (!(focal_px > 0)) return make_error("layer_regions: focal length ", focal_px, " px. Violated constraint: > 0");
  out.resize(W, H);
  if (owner != nullptr) owner->assign(static_cast<std::size_t>(W) * H, 255);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      int best = -1, valid = 0;
      for (int r = 0; r < anatomy::kRegionCount; ++r) {
        if (layers[r].rgba[i * 4 + 3] == 0) continue;
        ++valid;
        if (best < 0) best = r;
      }
      if (valid > 1) {
        double best_z = std::numeric_limits<double>::infinity();
        for (int r = 0; r < anatomy::kRegionCount; ++r) {
          if (layers[r].rgba[i * 4 + 3] == 0) continue;
          const double z = synthetic_depth(cylinders[r], Eigen::Vector2d(u, v), focal_px);
          if (z < best_z) {
            best_z = z;
            best = r;
          }
        }
      }
      std::uint8_t* o = out.rgba.data() + i * 4;
      if (best < 0) {
        o[0] = o[1] = o[2] = o[3] = 0;
      } else {
        const std::uint8_t* s = layers[best].rgba.data() + i * 4;
        o[0] = s[0], o[1] = s[1], o[2] = s[2], o[3] = s[3];
        if (owner != nullptr) (*owner)[i] = static_cast<std::uint8_t>(best);
      }
    }
  }
  return {};
}

}  // namespace anatomirror::correct
