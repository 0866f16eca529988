#include "anatomirror/anatomy/rig.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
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

/// The joint where a limb region meets the trunk: its root segment's joint.
JointId limb_root(Region r) {
  switch (r) {
    case Region::LeftArm: return JointId::ShoulderLeft;
    case Region::RightArm: return JointId::ShoulderRight;
    case Region::LeftLeg: return JointId::HipLeft;
    case Region::RightLeg: return JointId::HipRight;
    default: return JointId::SpineBase;
  }
}

/// How much farther than its straight-line distance segment `j` counts for a vertex at `p` of a
/// structure (or vertex) in region `r`, m; +inf where it may not influence it at all. Within a
/// region, nothing. Across regions only at the joint where they meet: the trunk segment a limb
/// hangs from for a limb vertex, the limb's root segment for a trunk vertex (a muscle inserting
/// on the humerus follows the arm there), free within `attach_m` of that joint and penalised
/// three times the excess beyond, which keeps the weights continuous. This keeps the Voronoi
/// cells of §2.2 inside the body: the side of the trunk is near the hanging arm's axis in
/// straight-line distance, but not through the volume.
double cross_region_penalty(int j, Region r, const Vector3d& p, const AnatomyModel& m, double attach_m) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const JointId joint = core::joint_at(j);
  const Region rj = region_of(joint);
  if (rj == r) return 0.0;
  JointId meet;
  if (r == Region::HeadTorso) {
    if (joint != limb_root(rj)) return kInf;
    meet = joint;
  } else {
    const bool arm = r == Region::LeftArm || r == Region::RightArm;
    if (joint != (arm ? JointId::SpineShoulder : JointId::SpineBase)) return kInf;
    meet = limb_root(r);
  }
  // The thighs touch below the crotch, so the skin there has left- and right-leg vertices side
  // by side, ~0.11 × stature from the hip joints: the pelvis reaches that far, so both sides blend
  // through it instead of jumping from one leg to the other.
  const bool leg = meet == JointId::HipLeft || meet == JointId::HipRight;
  const double reach = leg ? 1.7 * attach_m : attach_m;
  return 3.0 * std::max(0.0, (p - m.joints_A[core::index(meet)]).norm() - reach);
}

double distance_to_link(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

/// Diffuses the weights along the mesh's edges (Jacobi: each pass moves a vertex halfway to its
/// neighbours' mean), then keeps the four largest, renormalised. Where per-vertex regions meet
/// (the skin's fold between a thigh and the buttock, say) the two sides were weighted from
/// different segment sets; diffusion blends them over a few edges. It cannot leak across a gap
/// in the body (between a hanging arm and the trunk), because no edge crosses it.
void smooth_over_mesh(Structure& s, int passes, double border_m) {
  if (passes <= 0) return;
  const std::size_t n = s.mesh.positions.size();
  using Dense = std::array<float, core::kJointCount>;
  std::vector<Dense> w(n), next(n);
  for (std::size_t v = 0; v < n; ++v) {
    w[v].fill(0.0f);
    for (int k = 0; k < kMaxInfluences; ++k) w[v][s.weights[v].joint[k]] += s.weights[v].weight[k];
  }
  std::vector<std::vector<std::uint32_t>> neighbours(n);
  for (const auto& t : s.mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      neighbours[t[e]].push_back(t[(e + 1) % 3]);
      neighbours[t[(e + 1) % 3]].push_back(t[e]);
    }
  }
  // Surface distance to the nearest border between regions (Dijkstra along the edges): only
  // vertices within `border_m` of one are diffused, so long (decimated) edges cannot carry a
  // limb's weights far onto the trunk.
  std::vector<double> border(n, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (std::size_t v = 0; v < n; ++v) {
    for (auto u : neighbours[v]) {
      if (s.vertex_region[u] != s.vertex_region[v]) {
        border[v] = 0;
        queue.push({0.0, static_cast<std::uint32_t>(v)});
        break;
      }
    }
  }
  while (!queue.empty()) {
    const auto [dv, v] = queue.top();
    queue.pop();
    if (dv > border[v] || dv > border_m) continue;
    for (auto u : neighbours[v]) {
      const double du = dv + (s.mesh.positions[u] - s.mesh.positions[v]).norm();
      if (du < border[u]) {
        border[u] = du;
        queue.push({du, u});
      }
    }
  }
  for (int pass = 0; pass < passes; ++pass) {
    for (std::size_t v = 0; v < n; ++v) {
      if (neighbours[v].empty() || border[v] > border_m) {
        next[v] = w[v];
        continue;
      }
      Dense mean{};
      for (auto u : neighbours[v])
        for (int j = 0; j < core::kJointCount; ++j) mean[j] += w[u][j];
      const float inv = 1.0f / static_cast<float>(neighbours[v].size());
      for (int j = 0; j < core::kJointCount; ++j) next[v][j] = 0.5f * w[v][j] + 0.5f * mean[j] * inv;
    }
    std::swap(w, next);
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (border[v] > border_m) continue;
    std::array<std::pair<float, int>, core::kJointCount> sorted;
    for (int j = 0; j < core::kJointCount; ++j) sorted[j] = {w[v][j], j};
    std::partial_sort(sorted.begin(), sorted.begin() + kMaxInfluences + 1, sorted.end(),
                      [](const auto& a, const auto& b) { return a.first > b.first; });
    const float fifth = sorted[kMaxInfluences].first;
    float sum = 0;
    for (int k = 0; k < kMaxInfluences; ++k) sum += std::max(0.0f, sorted[k].first - fifth);
    for (int k = 0; k < kMaxInfluences; ++k) {
      s.weights[v].joint[k] = static_cast<std::uint8_t>(sorted[k].second);
      s.weights[v].weight[k] = sum > 0 ? std::max(0.0f, sorted[k].first - fifth) / sum : (k == 0 ? 1.0f : 0.0f);
    }
  }
}

}  // namespace

Status RigOptions::validate() const {
  if (!(blend_fraction > 0 && blend_fraction <= 4)) {
    return make_error("RigOptions::blend_fraction = ", blend_fraction, ". Violated constraint: 0 < blend_fraction <= 4");
  }
  if (!(attach_fraction >= 0 && attach_fraction <= 0.5)) {
    return make_error("RigOptions::attach_fraction = ", attach_fraction, ". Violated constraint: 0 <= attach_fraction <= 0.5");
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
  const double attach_m = options.attach_fraction * model.stature_m;
  // A skin spans every region: without per-vertex regions (e.g. an imported one) its cells are
  // plain straight-line Voronoi cells.
  const bool unlabelled_skin = s.system == System::Skin && s.vertex_region.size() != s.mesh.positions.size();
  std::vector<double> d(cs.size());
  std::vector<std::pair<double, int>> w(cs.size());
  for (std::size_t v = 0; v < s.mesh.positions.size(); ++v) {
    const Vector3d p = s.mesh.positions[v].cast<double>();
    const Region r = v < s.vertex_region.size() ? static_cast<Region>(s.vertex_region[v]) : s.region;
    const bool restrict_regions = !unlabelled_skin;
    double d_min = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < cs.size(); ++c) {
      double best = std::numeric_limits<double>::infinity();
      const double penalty = restrict_regions ? cross_region_penalty(cs[c].joint, r, p, model, attach_m) : 0.0;
      if (std::isinf(penalty)) {
        d[c] = best;
        continue;
      }
      for (const auto& [a, b] : cs[c].links) best = std::min(best, distance_to_link(p, a, b));
      best += penalty;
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
  if (s.vertex_region.size() == s.mesh.positions.size()) {
    smooth_over_mesh(s, options.label_smoothing_passes, options.label_border_fraction * model.stature_m);
  }
}

Status rig_model(AnatomyModel& model, const RigOptions& options) {
  if (Status st = options.validate(); !st) return st;
  if (Status st = model.skeleton.validate(); !st) return make_error("skeleton: ", st.error().message);
  for (auto& s : model.structures) rig_structure(model, s, options);
  return {};
}

}  // namespace anatomirror::anatomy
