#pragma once
/// \file
/// Mesh simplification for the bones: surface nets give a uniform vertex density, which spends
/// most of the budget on the long flat faces of ribs and bone shafts. Repeated shortest-edge
/// collapse to the midpoint (Hoppe et al. 1993's edge collapse, ordered by length instead of
/// by quadric error), keeping the mesh manifold (link condition: an interior edge's ends share
/// exactly two neighbours) and rejecting collapses that turn a triangle by more than ~75°.

#include <algorithm>
#include <cstdint>
#include <queue>
#include <vector>

#include "anatomirror/anatomy/model.hpp"

namespace anatomirror::anatomy::detail::bones {

inline void decimate(Mesh& mesh, std::size_t target) {
  const std::size_t nv = mesh.positions.size();
  if (nv <= target || mesh.triangles.empty()) return;
  auto& P = mesh.positions;
  auto& T = mesh.triangles;
  std::vector<std::vector<std::uint32_t>> vt(nv);  // vertex → incident triangles
  for (std::uint32_t t = 0; t < T.size(); ++t)
    for (auto v : T[t]) vt[v].push_back(t);
  std::vector<char> tri_alive(T.size(), 1), v_alive(nv, 1);
  std::vector<std::uint32_t> version(nv, 0);
  struct Edge {
    float len;
    std::uint32_t a, b, va, vb;
    bool operator>(const Edge& o) const { return len > o.len; }
  };
  std::priority_queue<Edge, std::vector<Edge>, std::greater<Edge>> heap;
  auto push = [&](std::uint32_t a, std::uint32_t b) {
    heap.push({(P[a] - P[b]).norm(), a, b, version[a], version[b]});
  };
  for (const auto& t : T)
    for (int e = 0; e < 3; ++e)
      if (t[e] < t[(e + 1) % 3]) push(t[e], t[(e + 1) % 3]);
  auto normal = [&](const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c) {
    return Eigen::Vector3f((b - a).cross(c - a));
  };
  auto neighbours = [&](std::uint32_t v, std::vector<std::uint32_t>& out) {
    out.clear();
    for (auto t : vt[v]) {
      if (!tri_alive[t]) continue;
      for (auto w : T[t])
        if (w != v) out.push_back(w);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  };
  std::size_t alive = nv;
  std::vector<std::uint32_t> na, nb, common;
  while (alive > target && !heap.empty()) {
    const Edge e = heap.top();
    heap.pop();
    if (!v_alive[e.a] || !v_alive[e.b] || version[e.a] != e.va || version[e.b] != e.vb) continue;
    neighbours(e.a, na);
    if (!std::binary_search(na.begin(), na.end(), e.b)) continue;  // edge gone
    neighbours(e.b, nb);
    common.clear();
    std::set_intersection(na.begin(), na.end(), nb.begin(), nb.end(), std::back_inserter(common));
    if (common.size() != 2) continue;  // would pinch the surface
    const Eigen::Vector3f m = 0.5f * (P[e.a] + P[e.b]);
    bool ok = true;
    for (std::uint32_t v : {e.a, e.b}) {
      for (auto t : vt[v]) {
        if (!tri_alive[t]) continue;
        const auto& tr = T[t];
        const bool has_a = tr[0] == e.a || tr[1] == e.a || tr[2] == e.a;
        const bool has_b = tr[0] == e.b || tr[1] == e.b || tr[2] == e.b;
        if (has_a && has_b) continue;  // removed by the collapse
        Eigen::Vector3f q[3];
        for (int k = 0; k < 3; ++k) q[k] = tr[k] == v ? m : P[tr[k]];
        const Eigen::Vector3f n0 = normal(P[tr[0]], P[tr[1]], P[tr[2]]), n1 = normal(q[0], q[1], q[2]);
        const float l0 = n0.norm(), l1 = n1.norm();
        if (l1 <= 1e-14f || (l0 > 0 && n0.dot(n1) < 0.25f * l0 * l1)) {
          ok = false;
          break;
        }
      }
      if (!ok) break;
    }
    if (!ok) continue;
    P[e.a] = m;
    for (auto t : vt[e.b]) {
      if (!tri_alive[t]) continue;
      auto& tr = T[t];
      const bool has_a = tr[0] == e.a || tr[1] == e.a || tr[2] == e.a;
      if (has_a) {
        tri_alive[t] = 0;
        continue;
      }
      for (auto& w : tr)
        if (w == e.b) w = e.a;
      vt[e.a].push_back(t);
    }
    vt[e.b].clear();
    v_alive[e.b] = 0;
    --alive;
    ++version[e.a];
    std::erase_if(vt[e.a], [&](std::uint32_t t) { return !tri_alive[t]; });
    neighbours(e.a, na);
    for (auto w : na) push(e.a, w);
  }
  // Compact.
  std::vector<std::uint32_t> remap(nv, 0xffffffffu);
  Mesh out;
  for (std::size_t t = 0; t < T.size(); ++t) {
    if (!tri_alive[t]) continue;
    std::array<std::uint32_t, 3> tr{};
    for (int k = 0; k < 3; ++k) {
      const auto v = T[t][k];
      if (remap[v] == 0xffffffffu) {
        remap[v] = static_cast<std::uint32_t>(out.positions.size());
        out.positions.push_back(P[v]);
      }
      tr[k] = remap[v];
    }
    out.triangles.push_back(tr);
  }
  out.compute_normals();
  mesh = std::move(out);
}

}  // namespace anatomirror::anatomy::detail::bones
