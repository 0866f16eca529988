/// \file
/// Corrector stages (corrector_stages.hpp): the anatomy and Kinect 2D skeletons, the work box,
/// η before and the regions' triage.

#include <algorithm>
#include <cmath>
#include <optional>

#include "correct/corrector_stages.hpp"

namespace anatomirror::correct::detail {

Landmarks2d project_landmarks(const core::CameraModel& camera, const CorrectionInput& in,
                              const CorrectionOptions& options) {
  const int W = camera.width, H = camera.height;
  const double view = options.landmark_view_factor;
  Landmarks2d lm;
  for (int j = 0; j < core::kJointCount; ++j) {
    const auto uv = in.anatomy_joints[j].allFinite() ? camera.project(in.anatomy_joints[j]) : std::nullopt;
    lm.anatomy_ok[j] = uv.has_value() && std::abs(uv->x()) < view * W && std::abs(uv->y()) < view * H;
    lm.anatomy[j] = lm.anatomy_ok[j] ? *uv : Vec2(kNaN, kNaN);
  }
  for (int j = 0; j < core::kJointCount; ++j) {
    lm.kinect[j] = lm.anatomy[j];
    if (in.kinect_body == nullptr) continue;
    const core::Joint& kj = in.kinect_body->joints[j];
    if (kj.state != core::TrackingState::Tracked || !kj.p_D.allFinite()) continue;
    const auto uv = camera.project(kj.p_D);
    if (!uv || std::abs(uv->x()) > view * W || std::abs(uv->y()) > view * H) continue;
    lm.kinect_ok[j] = true;
    lm.kinect[j] = *uv;
  }
  return lm;
}

PixelBox work_box(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                  const core::BodyIndexImage& body_index, std::uint8_t slot, int margin_px) {
  const int W = body_index.width, H = body_index.height;
  PixelBox box{W, H, -1, -1};
  const auto grow = [&box](int u, int v) {
    box.u0 = std::min(box.u0, u), box.u1 = std::max(box.u1, u);
    box.v0 = std::min(box.v0, v), box.v1 = std::max(box.v1, v);
  };
  const std::uint8_t* bix = body_index.index.data();
  for (int v = 0; v < H; ++v) {
    const std::uint8_t* row = bix + static_cast<std::size_t>(v) * W;
    int first = -1, last = -1;
    for (int u = 0; u < W; ++u) {
      if (row[u] == slot) {
        if (first < 0) first = u;
        last = u;
      }
    }
    // The anatomy only matters where it reaches past the user's span on the row.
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
  const int m = margin_px;
  if (!box.empty()) {
    box = {std::max(0, box.u0 - m), std::max(0, box.v0 - m), std::min(W - 1, box.u1 + m), std::min(H - 1, box.v1 + m)};
  }
  return box;
}

Result<EtaBefore> eta_before(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                             const core::BodyIndexImage* body_index, std::uint8_t slot, int W, int H,
                             const CorrectionOptions& options) {
  EtaBefore out;
  if (body_index == nullptr || body_index->empty()) {
    out.eta.eta.fill(kNaN);
    out.eta.eta_all = out.eta.coverage = kNaN;
    for (int r = 0; r < anatomy::kRegionCount; ++r) {  // the anatomy is there all the same
      const auto& rgba = layers[r].rgba;
      for (std::size_t i = 3; i < rgba.size(); i += 4) out.eta.anatomy_pixels[r] += rgba[i] >= kCoveredAlpha;
    }
    return out;
  }
  if (body_index->width != W || body_index->height != H) {
    return make_error("Corrector::correct: body index is ", body_index->width, " x ", body_index->height,
                      " px, the depth camera ", W, " x ", H);
  }
  out.box = work_box(layers, *body_index, slot, 2 * options.cage.cell_px + options.work_box_pad_px);
  auto e = measure_eta(layers, *body_index, slot, kCoveredAlpha, &out.box);
  if (!e) return e.error();
  out.eta = *e;
  return out;
}

void triage_regions(const EtaFrame& before, const Landmarks2d& landmarks, const FrameAvailability& have,
                    const CorrectionOptions& options, std::array<RegionCorrection, anatomy::kRegionCount>& regions) {
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    RegionCorrection& rc = regions[r];
    rc.eta_before = rc.eta_after = before.eta[r];
    rc.pixels_before = rc.pixels_after = before.anatomy_pixels[r];
    if (rc.pixels_before == 0) {
      rc.skipped = SkipReason::NoAnatomy;
    } else if (!have.user || !have.depth || before.user_pixels == 0) {
      rc.skipped = SkipReason::NoUser;
    } else if (!have.kinect_body) {
      rc.skipped = SkipReason::NoKinectBody;
    } else if (std::isfinite(rc.eta_before) && rc.eta_before >= options.skip_eta) {
      rc.skipped = SkipReason::EtaAboveThreshold;
    } else {
      for (const RegionLink& l : region_links(static_cast<anatomy::Region>(r))) {
        if (!landmarks.anatomy_ok[core::index(l.a)] || !landmarks.anatomy_ok[core::index(l.b)]) {
          rc.skipped = SkipReason::OutOfView;
        }
      }
    }
  }
}

}  // namespace anatomirror::correct::detail
