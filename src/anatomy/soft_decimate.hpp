#pragma once
/// \file
/// Mesh simplification for the soft tissues: the surface-nets meshes of thin sheets (muscles,
/// diaphragm) and of the whole skin need a fine voxel to stay closed, which gives far more
/// vertices than their shape needs. Edge collapse ordered by the quadric error metric
/// (Garland & Heckbert 1997, "Surface simplification using quadric error metrics"), each
/// collapse to the best of its two end points and their midpoint, refused when it would make
/// the mesh non-manifold (the link condition, Dey et al. 1999) or flip a triangle; the result is
/// snapped back onto the implicit surface and its normals taken from the field.

#include <algorithm>
#include <array>
#include <cstdint>
#include <queue>
#include <vector>

#include "builder.hpp"
#include "sdf.hpp"

namespace anatomirror::anatomy::detail::soft {

namespace decimate_detail {

using Quadric = Eigen::Matrix4d;

inline double quadric_error(const Quadric& Q, const Vec3& p) {
  const Eigen::Vector4d h(p.x(), p.y(), p.z(), 1.0);
  return h.dot(Q * h);
}

struct Candidate {
  double cost;
  std::uint32_t a, b;
  std::uint32_t stamp_a, stamp_b;
  bool operator<(const Candidate& o) const { return cost > o.cost; }  // min-heap
};

}  // namespace decimate_detail

/// Collapses edges of `mesh` (closed, from mesh_shape) until at most `target_vertices` remain,
/// then projects the vertices onto `shape`'s surface and sets normals from its gradient.
inline void decimate(Mesh& mesh, std::size_t target_vertices, const Shape& shape, double h) {
  using namespace decimate_detail;
  const std::size_t nv = mesh.positions.size();
  if (nv <= target_vertices || mesh.triangles.empty()) return;
  std::vector<Vec3> p(nv);
  for (std::size_t i = 0; i < nv; ++i) p[i] = mesh.positions[i].cast<double>();
  std::vector<std::array<std::uint32_t, 3>> tri = mesh.triangles;
  std::vector<bool> tri_dead(tri.size(), false);
  std::vector<std::vector<std::uint32_t>> vt(nv);  // triangles around each vertex
  std::vector<Quadric> Q(nv, Quadric::Zero());
  for (std::uint32_t t = 0; t < tri.size(); ++t) {
    const Vec3 n = (p[tri[t][1]] - p[tri[t][0]]).cross(p[tri[t][2]] - p[tri[t][0]]);
    const double area2 = n.norm();
    for (auto v : tri[t]) vt[v].push_back(t);
    if (area2 < 1e-20) continue;
    const Vec3 u = n / area2;
    const Eigen::Vector4d plane(u.x(), u.y(), u.z(), -u.dot(p[tri[t][0]]));
    const Quadric K = plane * plane.transpose() * (0.5 * area2);
    for (auto v : tri[t]) Q[v] += K;
  }
  std::vector<std::uint32_t> stamp(nv, 0);
  std::vector<bool> dead(nv, false);
  std::priority_queue<Candidate> heap;

  auto best_position = [&](std::uint32_t a, std::uint32_t b, double* cost) {
    const Quadric q = Q[a] + Q[b];
    const Vec3 options[3] = {p[a], p[b], 0.5 * (p[a] + p[b])};
    int best = 2;
    double c = quadric_error(q, options[2]);
    for (int k = 0; k < 2; ++k) {
      const double e = quadric_error(q, options[k]);
      if (e < c) {
        c = e;
        best = k;
      }
    }
    *cost = c + 1e-9 * (p[a] - p[b]).squaredNorm();  // ties: shortest edge first
    return options[best];
  };
  auto neighbours = [&](std::uint32_t v, std::vector<std::uint32_t>& out) {
    out.clear();
    for (auto t : vt[v]) {
      if (tri_dead[t]) continue;
      for (auto w : tri[t])
        if (w != v) out.push_back(w);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  };
  // Each edge once: from its lower end at the start, from the surviving end after a collapse.
  std::vector<std::uint32_t> ring;
  auto push_edges_of = [&](std::uint32_t v, bool only_higher) {
    neighbours(v, ring);
    for (auto w : ring) {
      if (only_higher && w < v) continue;
      double cost;
      best_position(v, w, &cost);
      heap.push({cost, v, w, stamp[v], stamp[w]});
    }
  };
  for (std::uint32_t v = 0; v < nv; ++v) push_edges_of(v, true);

  std::size_t alive = nv;
  std::vector<std::uint32_t> na, nb, common;
  while (alive > target_vertices && !heap.empty()) {
    const Candidate c = heap.top();
    heap.pop();
    if (dead[c.a] || dead[c.b] || stamp[c.a] != c.stamp_a || stamp[c.b] != c.stamp_b) continue;
    // Link condition: an interior edge of a closed manifold has exactly two common neighbours.
    neighbours(c.a, na);
    neighbours(c.b, nb);
    if (!std::binary_search(na.begin(), na.end(), c.b)) continue;
    common.clear();
    std::set_intersection(na.begin(), na.end(), nb.begin(), nb.end(), std::back_inserter(common));
    if (common.size() != 2 || na.size() <= 3 || nb.size() <= 3) continue;
    double cost;
    const Vec3 target = best_position(c.a, c.b, &cost);
    // No triangle that survives may flip or collapse to a sliver.
    bool ok = true;
    for (std::uint32_t v : {c.a, c.b}) {
      for (auto t : vt[v]) {
        if (tri_dead[t]) continue;
        const auto& T = tri[t];
        const bool has_a = T[0] == c.a || T[1] == c.a || T[2] == c.a;
        const bool has_b = T[0] == c.b || T[1] == c.b || T[2] == c.b;
        if (has_a && has_b) continue;
        Vec3 q[3];
        for (int k = 0; k < 3; ++k) q[k] = (T[k] == c.a || T[k] == c.b) ? target : p[T[k]];
        const Vec3 before = (p[T[1]] - p[T[0]]).cross(p[T[2]] - p[T[0]]);
        const Vec3 after = (q[1] - q[0]).cross(q[2] - q[0]);
        if (after.norm() < 1e-14 || before.normalized().dot(after.normalized()) < 0.3) {
          ok = false;
          break;
        }
      }
      if (!ok) break;
    }
    if (!ok) continue;
    // Collapse b into a.
    p[c.a] = target;
    Q[c.a] += Q[c.b];
    dead[c.b] = true;
    --alive;
    for (auto t : vt[c.b]) {
      if (tri_dead[t]) continue;
      auto& T = tri[t];
      const bool has_a = T[0] == c.a || T[1] == c.a || T[2] == c.a;
      if (has_a) {
        tri_dead[t] = true;
        continue;
      }
      for (auto& v : T)
        if (v == c.b) v = c.a;
      vt[c.a].push_back(t);
    }
    vt[c.b].clear();
    std::erase_if(vt[c.a], [&](std::uint32_t t) { return tri_dead[t]; });
    // Only the edges at a changed (new quadric, new position): the stamp retires its old ones.
    ++stamp[c.a];
    push_edges_of(c.a, false);
  }

  // Compact, snap onto the surface, normals from the field.
  Mesh out;
  std::vector<std::int64_t> remap(nv, -1);
  auto gradient = [&](const Vec3& x) {
    const double e = 0.5 * h;
    const Vec3 g(shape->eval(x + Vec3(e, 0, 0)) - shape->eval(x - Vec3(e, 0, 0)),
                 shape->eval(x + Vec3(0, e, 0)) - shape->eval(x - Vec3(0, e, 0)),
                 shape->eval(x + Vec3(0, 0, e)) - shape->eval(x - Vec3(0, 0, e)));
    const double n = g.norm();
    return n > 0 ? Vec3(g / n) : Vec3(0, 1, 0);
  };
  for (std::uint32_t t = 0; t < tri.size(); ++t) {
    if (tri_dead[t]) continue;
    std::array<std::uint32_t, 3> T{};
    for (int k = 0; k < 3; ++k) {
      const auto v = tri[t][k];
      if (remap[v] < 0) {
        remap[v] = static_cast<std::int64_t>(out.positions.size());
        Vec3 x = p[v];
        const double f = shape->eval(x);
        if (std::abs(f) < h) x -= f * gradient(x);
        out.positions.push_back(x.cast<float>());
        out.normals.push_back(gradient(x).cast<float>());
      }
      T[k] = static_cast<std::uint32_t>(remap[v]);
    }
    out.triangles.push_back(T);
  }
  mesh = std::move(out);
}

/// The mirror image of a right-side structure through the mid-sagittal plane (x → −x, the
/// winding reversed so it still faces out), as its left twin: the trunk is symmetric, so the
/// left sheet muscles need not be meshed again.
inline Structure mirrored_left(const Structure& right, const std::string& left_name, core::JointId left_segment,
                               Region left_region) {
  Structure s = right;
  s.name = left_name;
  s.side = Side::Left;
  s.segment = left_segment;
  s.region = left_region;
  for (auto& p : s.mesh.positions) p.x() = -p.x();
  for (auto& n : s.mesh.normals) n.x() = -n.x();
  for (auto& t : s.mesh.triangles) std::swap(t[1], t[2]);
  return s;
}

/// Builder::add with the mesh at voxel `h` decimated to at most `max_vertices`.
inline bool add_simplified(Builder& b, const std::string& name, System system, Side side, core::JointId segment,
                           const Shape& shape, double h, std::size_t max_vertices, const std::string& fma_id = "",
                           std::optional<Region> region = std::nullopt) {
  // Builder::add meshes at Builder::voxel(thickness), a sixth of it: six voxels of h.
  if (!b.add(name, system, side, segment, shape, 6.0 * h, /*rigid=*/false, fma_id, region)) return false;
  // Light detail keeps a quarter, as GenerateOptions promises.
  const std::size_t budget = b.detail() == Detail::Light ? max_vertices / 4 : max_vertices;
  decimate(b.structures().back().mesh, budget, shape, b.voxel(6.0 * h));
  return true;
}

}  // namespace anatomirror::anatomy::detail::soft
