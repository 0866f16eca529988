// Joint gaps and interpenetration of the bones (calibrate/bone_check.hpp).
#include "anatomirror/calibrate/bone_check.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

namespace anatomirror::calibrate {

using core::JointId;
using Eigen::Vector3f;

namespace {

struct Box {
  Vector3f lo = Vector3f::Constant(std::numeric_limits<float>::max());
  Vector3f hi = Vector3f::Constant(std::numeric_limits<float>::lowest());
  void add(const Vector3f& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  bool contains(const Vector3f& p, float margin) const {
    return (p.array() >= lo.array() - margin).all() && (p.array() <= hi.array() + margin).all();
  }
  bool overlaps(const Box& o, float margin) const {
    return (lo.array() - margin <= o.hi.array()).all() && (o.lo.array() - margin <= hi.array()).all();
  }
};

/// Whether p is inside the closed mesh: the parity of the crossings of a ray from p along a
/// slightly tilted +x (so it does not run along edges of axis-aligned grids), Möller–Trumbore.
bool inside(const anatomy::Mesh& m, const Vector3f& p) {
  const Vector3f d = Vector3f(1.0f, 1e-3f, 2e-3f).normalized();
  int crossings = 0;
  for (const auto& t : m.triangles) {
    const Vector3f& a = m.positions[t[0]];
    const Vector3f e1 = m.positions[t[1]] - a, e2 = m.positions[t[2]] - a;
    const Vector3f h = d.cross(e2);
    const float det = e1.dot(h);
    if (std::abs(det) < 1e-12f) continue;
    const float inv = 1.0f / det;
    const Vector3f s = p - a;
    const float u = inv * s.dot(h);
    if (u < 0.0f || u > 1.0f) continue;
    const Vector3f q = s.cross(e1);
    const float v = inv * d.dot(q);
    if (v < 0.0f || u + v > 1.0f) continue;
    if (inv * e2.dot(q) > 0.0f) ++crossings;
  }
  return crossings % 2 == 1;
}

double nearest(const anatomy::Mesh& m, const Vector3f& p) {
  float best = std::numeric_limits<float>::max();
  for (const auto& q : m.positions) best = std::min(best, (q - p).squaredNorm());
  return std::sqrt(static_cast<double>(best));
}

}  // namespace

BoneCheck check_bones(const anatomy::AnatomyModel& model) {
  BoneCheck out;
  std::vector<const anatomy::Structure*> bones;
  for (const auto& s : model.structures) {
    if (s.system == anatomy::System::Bone && !s.mesh.positions.empty()) bones.push_back(&s);
  }
  if (bones.empty()) return out;
  std::vector<Box> box(bones.size());
  for (std::size_t i = 0; i < bones.size(); ++i) {
    for (const auto& p : bones[i]->mesh.positions) box[i].add(p);
    out.vertices += static_cast<int>(bones[i]->mesh.positions.size());
  }

  // Gaps: at each joint, the bones riding on its parent's segment against those on its own.
  constexpr float kReach = 0.05f;  // gaps beyond 5 cm are reported as 50 mm
  double gap_sum = 0;
  for (JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    if (!par) continue;
    JointGap g;
    g.joint = j;
    double best = std::numeric_limits<double>::infinity();
    bool any_parent = false, any_child = false;
    for (std::size_t c = 0; c < bones.size(); ++c) {
      if (bones[c]->segment != j) continue;
      any_child = true;
      for (std::size_t p = 0; p < bones.size(); ++p) {
        if (bones[p]->segment != *par) continue;
        any_parent = true;
        if (!box[c].overlaps(box[p], kReach)) continue;
        for (const auto& v : bones[c]->mesh.positions) {
          if (!box[p].contains(v, kReach)) continue;
          const double d = nearest(bones[p]->mesh, v);
          if (d < best) {
            best = d;
            g.child_bone = bones[c]->name;
            g.parent_bone = bones[p]->name;
          }
        }
      }
    }
    if (!any_parent || !any_child) continue;
    g.gap_mm = 1000.0 * std::min(best, static_cast<double>(kReach));
    gap_sum += g.gap_mm;
    if (g.gap_mm > out.max_gap_mm || out.worst_joint.empty()) {
      out.max_gap_mm = g.gap_mm;
      out.worst_joint = std::string(core::joint_name(j));
    }
    out.joints.push_back(g);
  }
  if (!out.joints.empty()) out.mean_gap_mm = gap_sum / static_cast<double>(out.joints.size());

  // Interpenetration: vertices of one bone inside another, for pairs whose boxes overlap.
  std::vector<bool> counted(static_cast<std::size_t>(out.vertices), false);
  std::vector<int> first(bones.size(), 0);
  for (std::size_t i = 1; i < bones.size(); ++i) {
    first[i] = first[i - 1] + static_cast<int>(bones[i - 1]->mesh.positions.size());
  }
  std::vector<std::vector<bool>> penetrating(bones.size(), std::vector<bool>(bones.size(), false));
  for (std::size_t a = 0; a < bones.size(); ++a) {
    for (std::size_t b = 0; b < bones.size(); ++b) {
      if (a == b || !box[a].overlaps(box[b], 0.0f)) continue;
      if (a < b) ++out.pairs_checked;
      bool any = false;
      const auto& pa = bones[a]->mesh.positions;
      for (std::size_t v = 0; v < pa.size(); ++v) {
        if (!box[b].contains(pa[v], 0.0f) || !inside(bones[b]->mesh, pa[v])) continue;
        any = true;
        const std::size_t k = static_cast<std::size_t>(first[a]) + v;
        if (!counted[k]) {
          counted[k] = true;
          ++out.vertices_inside;
        }
        const double depth = 1000.0 * nearest(bones[b]->mesh, pa[v]);
        if (depth > out.max_depth_mm) {
          out.max_depth_mm = depth;
          out.worst_pair = bones[a]->name + " in " + bones[b]->name;
        }
      }
      if (any) penetrating[std::min(a, b)][std::max(a, b)] = true;
    }
  }
  for (const auto& row : penetrating) out.pairs_interpenetrating += static_cast<int>(std::count(row.begin(), row.end(), true));
  return out;
}

}  // namespace anatomirror::calibrate
