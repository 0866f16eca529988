#include "anatomirror/anatomy/rig.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace anatomirror::anatomy {

using core::JointId;
using Eigen::Vector3d;

namespace {

/// A segment that carries bones, with its links (joint → each child) in the bind pose.
struct Carrier {
  int joint;
  std::vector<std::pair<Vector3d, Vector3d>> links;
};

std::vector<Carrier> carriers(const AnatomyModel& m) {
  std::vector<Carrier> out;
  for (int j = 0; j < core::kJointCount; ++j) {
    Carrier c{j, {}};
    for (const core::Bone& b : core::bones()) {
      if (core::index(b.parent) == j) c.links.emplace_back(m.joints_A[j], m.joints_A[core::index(b.child)]);
    }
    if (!c.links.empty()) out.push_back(std::move(c));
  }
  return out;
}

double distance_to_link(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

}  // namespace

Status RigOptions::validate() const {
  if (!(blend_fraction > 0 && blend_fraction <= 4)) {
    return make_error("RigOptions::blend_fraction = ", blend_fraction, ". Violated constraint: 0 < blend_fraction <= 4");
  }
  if (!(min_blend_m > 0 && min_blend_m <= 0.5)) {
    return make_error("RigOptions::min_blend_m = ", min_blend_m, ". Violated constraint: 0 < min_blend_m <= 0.5");
  }
  return {};
}

void rig_structure(const AnatomyModel& model, Structure& s, const RigOptions& options) {
  s.weights.assign(s.mesh.positions.size(), VertexWeights{});
  const auto seg = static_cast<std::uint8_t>(core::index(s.segment));
  if (s.rigid) {
    for (auto& w : s.weights) {
      w.joint = {seg, seg, seg, seg};
      w.weight = {1.0f, 0.0f, 0.0f, 0.0f};
    }
    return;
  }
  // Voronoi shape functions in the spirit of Faure et al. 2011 (paper §2.2): each segment's
  // cell is the set of points nearest its bone axis; a point's weight on a segment falls from
  // 1 on its own cell's border side to 0 at `band` beyond it, (1 − x)³, then normalised.
  // The band grows with the distance to the nearest axis (the local body radius), so thick
  // parts blend over a longer stretch, as the elastic frames of Gilles et al. do.
  const std::vector<Carrier> cs = carriers(model);
  std::vector<double> d(cs.size());
  std::vector<std::pair<double, int>> w(cs.size());
  for (std::size_t v = 0; v < s.mesh.positions.size(); ++v) {
    const Vector3d p = s.mesh.positions[v].cast<double>();
    double d_min = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < cs.size(); ++c) {
      double best = std::numeric_limits<double>::infinity();
      for (const auto& [a, b] : cs[c].links) best = std::min(best, distance_to_link(p, a, b));
      d[c] = best;
      d_min = std::min(d_min, best);
    }
    const double band = std::max(options.min_blend_m, options.blend_fraction * d_min);
    for (std::size_t c = 0; c < cs.size(); ++c) {
      const double x = (d[c] - d_min) / band;
      const double f = x < 1 ? (1 - x) * (1 - x) * (1 - x) : 0.0;
      w[c] = {f, cs[c].joint};
    }
    std::partial_sort(w.begin(), w.begin() + std::min<std::size_t>(kMaxInfluences + 1, w.size()), w.end(),
                      [](const auto& a, const auto& b) { return a.first > b.first; });
    // Subtracting the fifth weight keeps the truncation to four continuous.
    const double fifth = w.size() > kMaxInfluences ? w[kMaxInfluences].first : 0.0;
    double sum = 0;
    for (int k = 0; k < kMaxInfluences && k < static_cast<int>(w.size()); ++k) sum += std::max(0.0, w[k].first - fifth);
    VertexWeights out;
    for (int k = 0; k < kMaxInfluences; ++k) {
      const bool used = k < static_cast<int>(w.size()) && sum > 0;
      out.joint[k] = used ? static_cast<std::uint8_t>(w[k].second) : seg;
      out.weight[k] = used ? static_cast<float>(std::max(0.0, w[k].first - fifth) / sum) : (k == 0 && sum <= 0 ? 1.0f : 0.0f);
    }
    s.weights[v] = out;
  }
}

Status rig_model(AnatomyModel& model, const RigOptions& options) {
  if (Status st = options.validate(); !st) return st;
  if (Status st = model.skeleton.validate(); !st) return make_error("skeleton: ", st.error().message);
  for (auto& s : model.structures) rig_structure(model, s, options);
  return {};
}

}  // namespace anatomirror::anatomy
