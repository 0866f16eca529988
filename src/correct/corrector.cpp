/// \file
/// The per-frame image-space correction (correct/corrector.hpp): Corrector::correct runs the
/// stages of paper §5 in order (src/correct/corrector_stages.hpp, one file per group of them:
/// corrector_landmarks, corrector_contours, corrector_limbs, corrector_features,
/// corrector_warp); here too the options' checks, the regions' links and radii, and the
/// occlusion layering.

#include "anatomirror/correct/corrector.hpp"

#include "correct/corrector_stages.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Geometry>

namespace anatomirror::correct {

namespace {

using detail::segment_distance;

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
  if (!(kalman_q_px2 > 0)) return bad("kalman_q_px2", kalman_q_px2, "> 0");
  if (!(kalman_r_px2 > 0)) return bad("kalman_r_px2", kalman_r_px2, "> 0");
  if (!(kalman_gate_px > 0)) return bad("kalman_gate_px", kalman_gate_px, "> 0");
  if (kalman_max_gap_frames < 0) return bad("kalman_max_gap_frames", kalman_max_gap_frames, ">= 0");
  if (!(landmark_view_factor >= 1)) return bad("landmark_view_factor", landmark_view_factor, ">= 1");
  if (work_box_pad_px < 0) return bad("work_box_pad_px", work_box_pad_px, ">= 0");
  if (!(depth_level_mm > 0)) return bad("depth_level_mm", depth_level_mm, "> 0");
  if (median_px < 3 || median_px > 15 || median_px % 2 == 0) return bad("median_px", median_px, "odd, 3..15");
  if (!(ray_step_px > 0 && ray_step_px <= max_ray_px)) return bad("ray_step_px", ray_step_px, "(0, max_ray_px]");
  if (!(min_ray_link_px >= 0)) return bad("min_ray_link_px", min_ray_link_px, ">= 0");
  if (!(min_silhouette_px >= 0)) return bad("min_silhouette_px", min_silhouette_px, ">= 0");
  if (!(cap_gap_factor >= 1)) return bad("cap_gap_factor", cap_gap_factor, ">= 1");
  if (!(anchor_weight_factor > 0 && anchor_weight_factor <= 1)) {
    return bad("anchor_weight_factor", anchor_weight_factor, "(0, 1]");
  }
  if (min_constraints < 3) return bad("min_constraints", min_constraints, ">= 3");
  if (!(min_pair_width_px > 0)) return bad("min_pair_width_px", min_pair_width_px, "> 0");
  if (limb_sample_stride < 1 || limb_sample_stride > 8) return bad("limb_sample_stride", limb_sample_stride, "1..8");
  if (limb_min_pixels < 1) return bad("limb_min_pixels", limb_min_pixels, ">= 1");
  if (!(limb_search_step_deg > 0)) return bad("limb_search_step_deg", limb_search_step_deg, "> 0");
  if (!(search_min_gain >= 0 && search_min_gain < 1)) return bad("search_min_gain", search_min_gain, "[0, 1)");
  if (!(end_search_min_link_px > 0)) return bad("end_search_min_link_px", end_search_min_link_px, "> 0");
  if (end_search_coarse_px < 1) return bad("end_search_coarse_px", end_search_coarse_px, ">= 1");
  if (Status s = tps.validate(); !s) return s;
  return cage.validate();
}

// The stages' state between frames and their reused buffers.
struct Corrector::Stages {
  explicit Stages(int subdivisions) : filter(subdivisions) {}
  detail::FeatureFilter filter;
  detail::DepthContours contours;
  detail::UserLabels labels;
  detail::LimbSearch limbs;
  detail::LimbPlacement limb;
  std::array<detail::RegionConstraints, anatomy::kRegionCount> constraints;
  std::vector<std::uint8_t> mask;
};

Corrector::Corrector(const core::CameraModel& depth_camera,
                     const std::array<double, anatomy::kRegionCount>& region_radius_m, const CorrectionOptions& options)
    : camera_(depth_camera),
      radius_m_(region_radius_m),
      options_(options),
      stages_(std::make_unique<Stages>(options_.subdivisions)) {}

Corrector::~Corrector() = default;
Corrector::Corrector(const Corrector& other)
    : camera_(other.camera_),
      radius_m_(other.radius_m_),
      options_(other.options_),
      stages_(std::make_unique<Stages>(*other.stages_)) {}
Corrector& Corrector::operator=(const Corrector& other) {
  if (this != &other) {
    camera_ = other.camera_;
    radius_m_ = other.radius_m_;
    options_ = other.options_;
    stages_ = std::make_unique<Stages>(*other.stages_);
  }
  return *this;
}
Corrector::Corrector(Corrector&&) noexcept = default;
Corrector& Corrector::operator=(Corrector&&) noexcept = default;

void Corrector::reset() { stages_->filter.reset(); }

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
  Stages& st = *stages_;
  st.filter.next_frame();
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
  const detail::Landmarks2d lm = detail::project_landmarks(camera_, in, options_);
  out.anatomy_2d = lm.anatomy;
  out.kinect_2d = lm.kinect;
  out.updated_2d = lm.anatomy;

  // ---- η before (and the frames that cannot be corrected at all) ----
  auto before = detail::eta_before(layers, in.body_index, in.slot, W, H, options_);
  if (!before) return before.error();
  out.eta_before = before->eta;
  const PixelBox box = before->box;
  detail::FrameAvailability have;
  have.user = in.body_index != nullptr && !in.body_index->empty() && in.body_index->width == W &&
              in.body_index->height == H;
  have.depth = in.depth != nullptr && !in.depth->empty() && in.depth->width == W && in.depth->height == H;
  have.kinect_body = in.kinect_body != nullptr;
  if (in.depth != nullptr && !in.depth->empty() && !have.depth) {
    return make_error("Corrector::correct: depth is ", in.depth->width, " x ", in.depth->height,
                      " px, the depth camera ", W, " x ", H);
  }
  detail::triage_regions(out.eta_before, lm, have, options_, out.regions);
  const auto to_warp = [](const RegionCorrection& rc) { return rc.skipped == SkipReason::None; };
  if (std::none_of(out.regions.begin(), out.regions.end(), to_warp)) {
    out.eta_after = out.eta_before;
    out.reason = "no region to warp";
    return {};
  }

  // ---- contours and labels ----
  const std::vector<detail::LabelLink> links = detail::label_links(lm, in.anatomy_joints, camera_, radius_m_);
  // Only the limb search (with its limb shift and end search) asks which part of the user a
  // pixel is, and only for a limb to warp (the regions after the head and torso).
  if (options_.limb_search_deg > 0 && std::any_of(out.regions.begin() + 1, out.regions.end(), to_warp)) {
    st.labels.label(*in.body_index, in.slot, W, box, links);
  }
  const double z_ref_mm = 1000.0 * in.anatomy_joints[core::index(JointId::SpineMid)].z();
  st.contours.find(in, W, H, box, z_ref_mm, links, options_, out.depth_contours);

  // ---- per region: limb search / shift / end search, features, the TPS ----
  const detail::FrameView view{in, camera_, options_, lm, box, W, H};
  detail::RegionMaps maps;
  for (auto& c : st.constraints) c.clear();
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = out.regions[r];
    if (rc.skipped != SkipReason::None) continue;
    st.limbs.place(view, r, st.labels, st.limb);
    rc.limb_shift_px = st.limb.limb_shift;
    rc.end_shift_px = st.limb.end_shift;
    detail::find_features(view, r, st.limb, st.contours, links, st.filter, st.constraints[r], out.features);
    maps[r] = detail::fit_region_map(st.constraints[r], st.limb, options_, rc);
  }

  // ---- the updated 2D skeleton: shared landmarks averaged over the corrected regions ----
  out.updated_2d = detail::average_landmarks(maps, out.regions, out.anatomy_2d);
  if (detail::drop_large_shifts(maps, out.anatomy_2d, out.updated_2d, options_, out.regions)) {
    out.updated_2d = detail::average_landmarks(maps, out.regions, out.anatomy_2d);
  }

  // ---- cages: each corrected region's, from the anatomy to the updated 2D skeleton ----
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = out.regions[r];
    if (!maps[r] || rc.skipped != SkipReason::None) continue;
    detail::cage_links(r, *maps[r], st.constraints[r], out.anatomy_2d, out.updated_2d, options_, rc);
    if (detail::warp_region(layers[r], box, options_, st.mask, rc, warped[r])) ++out.regions_warped;
  }

  // ---- η after; a warp that does not help is undone ----
  if (Status s = detail::eta_after(layers, *in.body_index, in.slot, box, options_, warped, out); !s) return s;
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
