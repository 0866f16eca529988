#include "anatomirror/metrics/stream_metrics.hpp"

#include <algorithm>
#include <cmath>

#include "anatomirror/track/pose.hpp"

namespace anatomirror::metrics {
namespace {

using core::TrackingState;

bool present(const core::Joint& j) { return j.state != TrackingState::NotTracked && j.p_D.allFinite(); }

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

}  // namespace

BodySeries series_of(const core::BodyStream& stream, std::uint64_t id) {
  BodySeries s(stream.frames.size());
  for (size_t i = 0; i < stream.frames.size(); ++i) {
    for (const auto& b : stream.frames[i].bodies) {
      if (b.id == id) {
        s[i] = b;
        break;
      }
    }
  }
  return s;
}

StreamQuality measure_quality(const BodySeries& series, const track::SkeletonModel& model,
                              const track::JointLimits& limits) {
  StreamQuality q;
  std::array<double, core::kJointCount> sum{}, sum2{};
  std::array<int, core::kJointCount> n{};
  std::array<double, core::kJointCount> acc2{};
  std::array<int, core::kJointCount> acc_n{};
  track::PoseSolveOptions po;
  po.constrain = false;
  std::array<std::vector<double>, core::kJointCount> second_diff;
  long present_samples = 0, inferred_samples = 0;
  for (size_t t = 0; t < series.size(); ++t) {
    if (!series[t]) continue;
    const core::Body& b = *series[t];
    ++q.frames;
    for (const core::Joint& j : b.joints) {
      present_samples += present(j);
      inferred_samples += j.state == core::TrackingState::Inferred;
    }
    for (const core::Bone& bone : core::bones()) {
      if (!present(b[bone.parent]) || !present(b[bone.child])) continue;
      const double l = (b[bone.child].p_D - b[bone.parent].p_D).norm();
      const int i = core::index(bone.child);
      sum[i] += l;
      sum2[i] += l * l;
      ++n[i];
    }
    if (t >= 2 && series[t - 1] && series[t - 2]) {
      for (int i = 0; i < core::kJointCount; ++i) {
        const core::Joint &a = series[t - 2]->joints[i], &m = series[t - 1]->joints[i], &c = b.joints[i];
        if (!present(a) || !present(m) || !present(c)) continue;
        acc2[i] += (c.p_D - 2 * m.p_D + a.p_D).squaredNorm();
        ++acc_n[i];
        second_diff[static_cast<std::size_t>(i)].push_back((c.p_D - 2 * m.p_D + a.p_D).norm());
      }
    }
    const track::Pose pose = track::solve_pose(core::positions_of(b), model, limits, po);
    q.limit_violations += pose.violations;
    for (int i = 0; i < core::kJointCount; ++i) {
      q.violations_by_joint[i] += track::violates(limits[core::joint_at(i)], pose.angles[i], po.tolerance_deg);
    }
    for (const auto& l : limits.all()) q.joint_frames_checked += l.dof != track::JointDof::Free;
  }
  for (const core::Bone& bone : core::bones()) {
    const int i = core::index(bone.child);
    if (n[i] < 2) continue;
    const double mean = sum[i] / n[i];
    const double var = std::max(0.0, sum2[i] / n[i] - mean * mean);
    // Below ~1e-9 relative, the variance is rounding in the formula above, not the data.
    const double cv = mean > 0 ? std::sqrt(var) / mean : 0.0;
    if (cv > q.bone_length_cv_max) {
      q.bone_length_cv_max = cv;
      q.bone_length_cv_max_bone = std::string(core::joint_name(bone.child));
    }
  }
  std::vector<double> jitter, robust, cvs;
  for (int i = 0; i < core::kJointCount; ++i) {
    if (acc_n[i] > 0) jitter.push_back(std::sqrt(acc2[i] / acc_n[i]) * 1000.0);
    if (!second_diff[static_cast<std::size_t>(i)].empty()) {
      robust.push_back(median_of(second_diff[static_cast<std::size_t>(i)]) * 1000.0);
    }
  }
  for (const core::Bone& bone : core::bones()) {
    const int i = core::index(bone.child);
    if (n[i] < 2) continue;
    const double mean = sum[i] / n[i];
    const double var = std::max(0.0, sum2[i] / n[i] - mean * mean);
    if (mean > 0) cvs.push_back(std::sqrt(var) / mean);
  }
  q.jitter_mm_median = median_of(jitter);
  q.jitter_mm_robust = median_of(robust);
  q.bone_length_cv_median = median_of(cvs);
  q.inferred_fraction = present_samples > 0 ? static_cast<double>(inferred_samples) / present_samples : 0.0;
  return q;
}

TruthComparison compare_to_truth(const BodySeries& s, const BodySeries& truth, double period) {
  TruthComparison c;
  std::vector<double> err;
  std::array<double, core::kJointCount> sum_j{};
  std::array<int, core::kJointCount> n_j{};
  const size_t T = std::min(s.size(), truth.size());
  for (size_t t = 0; t < T; ++t) {
    if (!s[t] || !truth[t]) continue;
    for (int i = 0; i < core::kJointCount; ++i) {
      if (!s[t]->joints[i].p_D.allFinite()) continue;
      err.push_back((s[t]->joints[i].p_D - truth[t]->joints[i].p_D).norm() * 1000.0);
      sum_j[i] += err.back();
      ++n_j[i];
    }
  }
  c.samples = static_cast<int>(err.size());
  for (int i = 0; i < core::kJointCount; ++i) c.position_error_mm_by_joint[i] = n_j[i] ? sum_j[i] / n_j[i] : 0.0;
  if (err.empty()) return c;
  double total = 0;
  for (double e : err) total += e;
  c.position_error_mm_mean = total / err.size();
  c.position_error_mm_median = median_of(err);
  c.position_error_mm_p95 = percentile(err, 0.95);

  // Lag: the shift k that best aligns the stream with truth delayed by k frames, on positions
  // with each joint's mean removed (so constant sensor offsets do not count):
  // E(k) = mean |(x(t) − x̄) − (g(t − k) − ḡ)|² over joints and frames.
  std::array<Eigen::Vector3d, core::kJointCount> mean_s{}, mean_g{};
  std::array<int, core::kJointCount> n_mean{};
  for (auto& m : mean_s) m.setZero();
  for (auto& m : mean_g) m.setZero();
  for (size_t t = 0; t < T; ++t) {
    if (!s[t] || !truth[t]) continue;
    for (int i = 0; i < core::kJointCount; ++i) {
      if (!s[t]->joints[i].p_D.allFinite()) continue;
      mean_s[i] += s[t]->joints[i].p_D;
      mean_g[i] += truth[t]->joints[i].p_D;
      ++n_mean[i];
    }
  }
  for (int i = 0; i < core::kJointCount; ++i) {
    if (n_mean[i]) {
      mean_s[i] /= n_mean[i];
      mean_g[i] /= n_mean[i];
    }
  }
  constexpr int kMin = -10, kMax = 20;
  std::vector<double> E;
  for (int k = kMin; k <= kMax; ++k) {
    double sum = 0;
    int n = 0;
    for (size_t t = 0; t < T; ++t) {
      const long tt = static_cast<long>(t) - k;
      if (tt < 0 || tt >= static_cast<long>(T) || !s[t] || !truth[tt]) continue;
      for (int i = 0; i < core::kJointCount; ++i) {
        const Eigen::Vector3d& a = s[t]->joints[i].p_D;
        if (!a.allFinite()) continue;
        sum += ((a - mean_s[i]) - (truth[tt]->joints[i].p_D - mean_g[i])).squaredNorm();
        ++n;
      }
    }
    E.push_back(n ? sum / n : 1e300);
  }
  const size_t best = std::min_element(E.begin(), E.end()) - E.begin();
  double shift = kMin + static_cast<double>(best);
  if (best > 0 && best + 1 < E.size()) {
    const double a = E[best - 1], b = E[best], d = E[best + 1];
    const double den = a - 2 * b + d;
    if (den > 0) shift += 0.5 * (a - d) / den;
  }
  c.lag_ms = shift * period * 1000.0;
  return c;
}

}  // namespace anatomirror::metrics
