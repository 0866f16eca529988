#include "anatomirror/metrics/truth_observer.hpp"

#include <algorithm>

namespace anatomirror::metrics {

double MeanSd::sd() const {
  if (n < 2) return std::numeric_limits<double>::quiet_NaN();
  const double m = mean();
  return std::sqrt(std::max(0.0, sum2 / static_cast<double>(n) - m * m));
}

FrameTruthError TruthObserver::observe(const correct::CorrectionResult& result, bool corrected, std::uint64_t user,
                                       const core::BodyFrame* truth, const TrueEta* te) {
  FrameTruthError out;
  if (eta_comparable_ && te != nullptr && te->measured()) {
    true_eta.add(te->body_index);
    true_eta_silhouette.add(te->silhouette);
    for (int r = 0; r < anatomy::kRegionCount; ++r) true_eta_region[r].add(te->region[r]);
    out.true_eta = te->body_index;
  }
  // The joints are compared where the correction ran: it gives the updated 2D skeleton.
  if (!corrected || truth == nullptr) return out;
  const core::Body* tj = nullptr;
  for (const core::Body& b : truth->bodies) {
    if (b.id == user) tj = &b;
  }
  if (tj == nullptr) return out;
  double sb = 0, sa = 0;
  int count = 0;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    double rb = 0, ra = 0;
    int rn = 0;
    for (core::JointId j : correct::region_joints(static_cast<anatomy::Region>(r))) {
      const int k = core::index(j);
      const auto uv = tj->joints[k].p_D.allFinite() ? depth_camera_.project(tj->joints[k].p_D) : std::nullopt;
      if (!uv || !result.anatomy_2d[k].allFinite() || !result.updated_2d[k].allFinite()) continue;
      rb += (result.anatomy_2d[k] - *uv).norm();
      ra += (result.updated_2d[k] - *uv).norm();
      ++rn;
    }
    if (rn == 0) continue;
    region_before[r].add(rb / rn);
    region_after[r].add(ra / rn);
    sb += rb, sa += ra, count += rn;
  }
  if (count > 0) {
    all_before.add(sb / count);
    all_after.add(sa / count);
    out.joints_before_px = sb / count;
    out.joints_after_px = sa / count;
  }
  return out;
}

}  // namespace anatomirror::metrics
