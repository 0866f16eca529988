// Limb thickness from the key points (calibrate/limb_girth.hpp).
#include "anatomirror/calibrate/limb_girth.hpp"

#include <algorithm>
#include <cmath>
#include <vector>
#include "stats.hpp"

namespace anatomirror::calibrate {

using core::JointId;
using Eigen::Vector3d;

std::string name(Limb limb) {
  switch (limb) {
    case Limb::UpperArm: return "upper_arm";
    case Limb::Forearm: return "forearm";
    case Limb::Thigh: return "thigh";
    case Limb::Shank: return "shank";
  }
  return "?";
}

std::pair<JointId, JointId> limb_link(Limb limb) {
  switch (limb) {
    case Limb::UpperArm: return {JointId::ShoulderRight, JointId::ElbowRight};
    case Limb::Forearm: return {JointId::ElbowRight, JointId::WristRight};
    case Limb::Thigh: return {JointId::HipRight, JointId::KneeRight};
    case Limb::Shank: return {JointId::KneeRight, JointId::AnkleRight};
  }
  return {JointId::ShoulderRight, JointId::ElbowRight};
}

namespace {

const anatomy::Structure* skin_of(const anatomy::AnatomyModel& m) {
  for (const auto& s : m.structures) {
    if (s.system == anatomy::System::Skin) return &s;
  }
  return nullptr;
}

/// The joint with the largest weight on vertex v.
int main_joint(const anatomy::Structure& s, std::size_t v) {
  const auto& w = s.weights[v];
  int best = 0;
  for (int k = 1; k < anatomy::kMaxInfluences; ++k) {
    if (w.weight[k] > w.weight[best]) best = k;
  }
  return w.joint[best];
}

/// Axis of the segment starting at `a` (to its child `b`) in A.
struct Axis {
  Vector3d c, u;
};
Axis axis(const anatomy::AnatomyModel& m, JointId a, JointId b) {
  const Vector3d c = m.joints_A[core::index(a)], d = m.joints_A[core::index(b)] - c;
  return {c, d.normalized()};
}

/// One side's link of a limb in the model: its joints, axis and length.
struct SideLink {
  JointId a, b;
  Axis ax;
  double length;
};
SideLink side_link(const anatomy::AnatomyModel& m, Limb limb, int side) {
  const auto [right_a, right_b] = limb_link(limb);
  const JointId a = side == 0 ? right_a : core::mirror(right_a), b = side == 0 ? right_b : core::mirror(right_b);
  const Axis ax = axis(m, a, b);
  return {a, b, ax, (m.joints_A[core::index(b)] - ax.c).norm()};
}

}  // namespace

double limb_width(const anatomy::AnatomyModel& m, Limb limb) {
  const anatomy::Structure* skin = skin_of(m);
  if (!skin || skin->weights.size() != skin->mesh.positions.size()) return 0.0;
  double sum = 0;
  int sides = 0;
  for (int side = 0; side < 2; ++side) {
    const auto [a, b, ax, length] = side_link(m, limb, side);
    const Vector3d mid = ax.c + 0.5 * length * ax.u;
    // In the frontal plane (x, y), perpendicular to the bone.
    Vector3d n(-ax.u.y(), ax.u.x(), 0.0);
    if (n.norm() < 1e-6) continue;
    n.normalize();
    const anatomy::Region region = anatomy::region_of(a);
    double lo = 1e9, hi = -1e9;
    for (const auto& t : skin->mesh.triangles) {
      bool on_limb = true;
      for (int k = 0; k < 3; ++k) {
        const std::size_t v = t[k];
        const auto r = skin->vertex_region.empty() ? skin->region : static_cast<anatomy::Region>(skin->vertex_region[v]);
        if (r != region) on_limb = false;
      }
      if (!on_limb) continue;
      for (int k = 0; k < 3; ++k) {
        const Vector3d p = skin->mesh.positions[t[k]].cast<double>() - mid;
        const Vector3d q = skin->mesh.positions[t[(k + 1) % 3]].cast<double>() - mid;
        const double dp = p.dot(ax.u), dq = q.dot(ax.u);
        if (dp * dq > 0 || dp == dq) continue;
        const Vector3d x = p + (dp / (dp - dq)) * (q - p);  // on the plane through mid, normal u
        // Within a limb's reach of the axis (not another part of the same region).
        if (x.norm() > 0.25 * length + 0.08) continue;
        lo = std::min(lo, x.dot(n));
        hi = std::max(hi, x.dot(n));
      }
    }
    if (hi > lo) {
      sum += hi - lo;
      ++sides;
    }
  }
  return sides > 0 ? sum / sides : 0.0;
}

double limb_radius(const anatomy::AnatomyModel& m, Limb limb) {
  const anatomy::Structure* skin = skin_of(m);
  if (!skin || skin->weights.size() != skin->mesh.positions.size()) return 0.0;
  double sum = 0;
  int sides = 0;
  for (int side = 0; side < 2; ++side) {
    const auto [a, b, ax, length] = side_link(m, limb, side);
    std::vector<double> r;
    for (std::size_t v = 0; v < skin->mesh.positions.size(); ++v) {
      if (main_joint(*skin, v) != core::index(a)) continue;
      const auto& w = skin->weights[v];
      if (*std::max_element(w.weight.begin(), w.weight.end()) < 0.9f) continue;
      const Vector3d p = skin->mesh.positions[v].cast<double>() - ax.c;
      const double along = p.dot(ax.u);
      if (along < 0.2 * length || along > 0.8 * length) continue;  // the shaft, not the joints
      r.push_back((p - along * ax.u).norm());
    }
    if (!r.empty()) {
      sum += detail::median(r);
      ++sides;
    }
  }
  return sides > 0 ? sum / sides : 0.0;
}

void scale_limbs(anatomy::AnatomyModel& m, const std::array<double, kLimbCount>& scale) {
  // Per segment (by its start joint): the axis, the factor and the skin's radius there.
  std::array<double, core::kJointCount> k{};
  k.fill(1.0);
  std::array<Axis, core::kJointCount> axes{};
  std::array<double, core::kJointCount> skin_radius{};
  for (int l = 0; l < kLimbCount; ++l) {
    const double r = limb_radius(m, static_cast<Limb>(l));
    for (int side = 0; side < 2; ++side) {
      const SideLink link = side_link(m, static_cast<Limb>(l), side);
      k[core::index(link.a)] = scale[l];
      axes[core::index(link.a)] = link.ax;
      skin_radius[core::index(link.a)] = r;
    }
  }
  for (auto& s : m.structures) {
    if (s.system == anatomy::System::Bone || s.weights.size() != s.mesh.positions.size()) continue;
    const bool skin = s.system == anatomy::System::Skin;
    for (std::size_t v = 0; v < s.mesh.positions.size(); ++v) {
      const Vector3d p = s.mesh.positions[v].cast<double>();
      Vector3d shift = Vector3d::Zero();
      for (int i = 0; i < anatomy::kMaxInfluences; ++i) {
        const int j = s.weights[v].joint[i];
        const double w = s.weights[v].weight[i];
        if (w <= 0 || k[j] == 1.0) continue;
        const Axis& ax = axes[j];
        const Vector3d rel = p - ax.c;
        const Vector3d perp = rel - rel.dot(ax.u) * ax.u;
        // The skin moves by the full factor; inner soft tissue by a share growing with its
        // distance from the axis, so it stays between the bone and the skin.
        const double share = skin || skin_radius[j] <= 0 ? 1.0 : std::clamp(perp.norm() / skin_radius[j], 0.0, 1.0);
        shift += w * (k[j] - 1.0) * share * perp;
      }
      s.mesh.positions[v] = (p + shift).cast<float>();
    }
    s.mesh.compute_normals();
  }
}

}  // namespace anatomirror::calibrate
