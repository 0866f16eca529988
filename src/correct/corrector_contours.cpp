/// \file
/// Corrector stages (corrector_stages.hpp), paper §5.1: the depth contours, each point
/// assigned to a region, and which part of the user each user pixel is.

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "correct/corrector_stages.hpp"

namespace anatomirror::correct::detail {

std::vector<LabelLink> label_links(const Landmarks2d& landmarks, const core::JointPositions& anatomy_joints,
                                   const core::CameraModel& camera,
                                   const std::array<double, anatomy::kRegionCount>& radius_m) {
  std::vector<LabelLink> out;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    for (const RegionLink& l : region_links(static_cast<anatomy::Region>(r))) {
      const int ia = core::index(l.a), ib = core::index(l.b);
      if (!landmarks.anatomy_ok[ia] || !landmarks.anatomy_ok[ib]) continue;
      const double z = 0.5 * (anatomy_joints[ia].z() + anatomy_joints[ib].z());
      const double radius_px = z > 0 ? radius_m[r] * camera.fx / z : 1.0;
      const double rp = std::max(1.0, radius_px);
      const Vec2 ab = landmarks.kinect[ib] - landmarks.kinect[ia];
      out.push_back({landmarks.kinect[ia], landmarks.kinect[ib], static_cast<std::uint8_t>(r), 1.0 / (rp * rp), ab,
                     ab.squaredNorm() > 1e-12 ? 1.0 / ab.squaredNorm() : 0.0});
    }
  }
  return out;
}

void DepthContours::find(const CorrectionInput& in, int W, int H, const PixelBox& box, double z_ref_mm,
                         const std::vector<LabelLink>& links, const CorrectionOptions& options,
                         std::array<std::vector<Eigen::Vector2i>, anatomy::kRegionCount>& contours) {
  const auto& bi = in.body_index->index;
  const auto& mm = in.depth->mm;
  const std::size_t n = static_cast<std::size_t>(W) * H;
  // The user's depth as 8 bit, depth_level_mm per level about z_ref_mm, 0 off the user (so the
  // silhouette is a strong edge); pixels of the user without a reading take the last reading
  // on their row, and a median removes flying pixels and small holes.
  depth8_.assign(n, 0);
  for (int v = box.v0; v <= box.v1; ++v) {
    std::uint8_t last = 128;
    for (int u = box.u0; u <= box.u1; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      if (bi[i] != in.slot) continue;
      if (mm[i] == 0) {
        depth8_[i] = last;
        continue;
      }
      const double level = 128.0 + (mm[i] - z_ref_mm) / options.depth_level_mm;
      last = static_cast<std::uint8_t>(std::clamp(level, 1.0, 255.0));
      depth8_[i] = last;
    }
  }
  blurred_.resize(n);
  edges_.resize(n);
  std::fill(edges_.begin(), edges_.end(), std::uint8_t{0});
  const cv::Rect roi(box.u0, box.v0, box.u1 - box.u0 + 1, box.v1 - box.v0 + 1);
  cv::Mat d8 = cv::Mat(H, W, CV_8UC1, depth8_.data())(roi), bl = cv::Mat(H, W, CV_8UC1, blurred_.data())(roi),
          ed = cv::Mat(H, W, CV_8UC1, edges_.data())(roi);
  cv::medianBlur(d8, bl, options.median_px);
  cv::Canny(bl, ed, options.canny_low, options.canny_high, 3, false);
  std::vector<std::vector<cv::Point>> traced;
  cv::findContours(ed, traced, cv::RETR_LIST, cv::CHAIN_APPROX_NONE, cv::Point(box.u0, box.v0));
  edge_region_.assign(n, 0);
  for (const auto& c : traced) {
    for (const cv::Point& p : c) {
      const int r = region_at(links, Vec2(p.x, p.y));
      if (r < 0) continue;
      edge_region_[static_cast<std::size_t>(p.y) * W + p.x] = static_cast<std::uint8_t>(r + 1);
      contours[r].emplace_back(p.x, p.y);
    }
  }
}

void UserLabels::label(const core::BodyIndexImage& body_index, std::uint8_t slot, int W, const PixelBox& box,
                       const std::vector<LabelLink>& links) {
  // Row by row over the user's span, link by link, in float (a loop without branches, for the
  // compiler to vectorise).
  const auto& bi = body_index.index;
  bits_.assign(static_cast<std::size_t>(W) * body_index.height, 0);
  for (int v = box.v0; v <= box.v1; ++v) {
    const std::uint8_t* row = bi.data() + static_cast<std::size_t>(v) * W;
    int u0 = box.u0, u1 = box.u1;
    while (u0 <= u1 && row[u0] != slot) ++u0;
    while (u1 >= u0 && row[u1] != slot) --u1;
    if (u0 > u1) continue;
    const int m = u1 - u0 + 1;
    best_.assign(static_cast<std::size_t>(m), std::numeric_limits<float>::infinity());
    row_bits_.assign(static_cast<std::size_t>(m), 0);
    nearest_.assign(static_cast<std::size_t>(m), 0);
    float* __restrict best = best_.data();
    std::uint32_t* __restrict bits = row_bits_.data();
    std::uint32_t* __restrict nearest = nearest_.data();
    for (const LabelLink& l : links) {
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
    std::uint8_t* out_row = bits_.data() + static_cast<std::size_t>(v) * W;
    for (int k = 0; k < m; ++k) {
      const int u = u0 + k;
      if (row[u] != slot) continue;
      out_row[u] = static_cast<std::uint8_t>(bits[k] | (nearest[k] > 0 ? 1u << (nearest[k] - 1) : 0u));
    }
  }
}

}  // namespace anatomirror::correct::detail
