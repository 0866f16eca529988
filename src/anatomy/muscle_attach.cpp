#include "muscle_attach.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <limits>
#include <numbers>

namespace anatomirror::anatomy::detail::muscles {

BoneIndex::BoneIndex(const std::vector<Structure>& structures) {
  for (const Structure& s : structures) {
    if (s.system != System::Bone || s.mesh.positions.empty()) continue;
    Bone b;
    b.name = s.name;
    b.vertices.reserve(s.mesh.positions.size());
    for (const auto& p : s.mesh.positions) {
      b.vertices.push_back(p.cast<double>());
      b.box.extend(b.vertices.back());
    }
    bones_.push_back(std::move(b));
  }
}

const BoneIndex::Bone* BoneIndex::find(const std::string& bone, Side side) const {
  const std::string sided = std::string(side == Side::Left ? "left " : "right ") + bone;
  const Bone* bare = nullptr;
  for (const Bone& b : bones_) {
    if (b.name == sided) return &b;
    if (b.name == bone) bare = &b;
  }
  return bare;
}

bool BoneIndex::locate(const Landmark& l, Side side, Vec3& p_A, std::string& error) const {
  const Bone* b = find(l.bone, side);
  if (b == nullptr) {
    error = std::string("no bone \"") + l.bone + "\" on the " + (side == Side::Left ? "left" : "right") + " side";
    return false;
  }
  const Vec3 lo = b->box.min(), hi = b->box.max();
  // Lateral is +x on the right, −x on the left; anterior is −z.
  const double x = side == Side::Left ? hi.x() - l.lateral * (hi.x() - lo.x()) : lo.x() + l.lateral * (hi.x() - lo.x());
  const Vec3 target(x, lo.y() + l.up * (hi.y() - lo.y()), hi.z() - l.front * (hi.z() - lo.z()));
  double best = std::numeric_limits<double>::infinity();
  for (const Vec3& v : b->vertices) {
    const double d = (v - target).squaredNorm();
    if (d < best) {
      best = d;
      p_A = v;
    }
  }
  return true;
}

bool BoneIndex::nearest(const Vec3& p, double radius, Vec3& q, Vec3& bone_centre) const {
  double best = radius * radius;
  bool found = false;
  for (const Bone& b : bones_) {
    if (b.box.exteriorDistance(p) > radius) continue;
    for (const Vec3& v : b.vertices) {
      const double d = (v - p).squaredNorm();
      if (d < best) {
        best = d;
        q = v;
        bone_centre = b.box.center();
        found = true;
      }
    }
  }
  return found;
}

std::size_t keep_largest_piece(Mesh& mesh) {
  const std::size_t n = mesh.positions.size();
  std::vector<std::uint32_t> parent(n);
  for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<std::uint32_t>(i);
  auto root = [&parent](std::uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const auto& t : mesh.triangles) {
    const std::uint32_t a = root(t[0]);
    for (int k = 1; k < 3; ++k) {
      const std::uint32_t b = root(t[k]);
      if (a != b) parent[b] = a;
    }
  }
  std::vector<std::size_t> count(n, 0);
  for (const auto& t : mesh.triangles) ++count[root(t[0])];
  const std::size_t best = static_cast<std::size_t>(std::max_element(count.begin(), count.end()) - count.begin());
  if (count.empty() || count[best] == mesh.triangles.size()) return 0;
  std::vector<std::int64_t> remap(n, -1);
  Mesh out;
  for (const auto& t : mesh.triangles) {
    if (root(t[0]) != best) continue;
    std::array<std::uint32_t, 3> u{};
    for (int k = 0; k < 3; ++k) {
      if (remap[t[k]] < 0) {
        remap[t[k]] = static_cast<std::int64_t>(out.positions.size());
        out.positions.push_back(mesh.positions[t[k]]);
        if (t[k] < mesh.normals.size()) out.normals.push_back(mesh.normals[t[k]]);
      }
      u[k] = static_cast<std::uint32_t>(remap[t[k]]);
    }
    out.triangles.push_back(u);
  }
  if (out.normals.size() != out.positions.size()) out.normals.clear();
  const std::size_t removed = mesh.triangles.size() - out.triangles.size();
  mesh = std::move(out);
  return removed;
}

namespace {

/// Point at arc-length fraction t of a polyline.
Vec3 along(const std::vector<Vec3>& path, const std::vector<double>& cumulative, double t) {
  const double s = t * cumulative.back();
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    if (s <= cumulative[i + 1] || i + 2 == path.size()) {
      const double seg = std::max(cumulative[i + 1] - cumulative[i], 1e-12);
      return path[i] + std::clamp((s - cumulative[i]) / seg, 0.0, 1.0) * (path[i + 1] - path[i]);
    }
  }
  return path.back();
}

/// Section scale along the path: tendon at the ends, belly between (the fusiform belly's sine
/// profile; a flat sheet keeps its breadth to its attachments).
double belly_profile(const MuscleSpec& m, double t) {
  const double t0 = m.tendon_origin, t1 = 1.0 - m.tendon_insertion;
  if (t < t0 || t > t1) return 0.0;
  const double u = (t - t0) / std::max(t1 - t0, 1e-6);
  const double s = std::pow(std::sin(std::numbers::pi * u), 0.6);
  return m.architecture == Architecture::Flat ? 0.45 + 0.55 * s : 0.3 + 0.7 * s;
}

}  // namespace

bool muscle_shape(const MuscleSpec& m, Side side, const BoneIndex& bones, double scale, double bulk, Shape& shape,
                  double& belly_half_thickness, std::string& error) {
  const double hb = m.half_thickness * scale * bulk;
  const double ht = tendon_half_thickness(hb, scale);
  const double flat_tendon = m.architecture == Architecture::Fusiform ? 1.3 : 2.0;  // aponeuroses are broad
  belly_half_thickness = hb;
  Vec3 insertion;
  if (!bones.locate(m.insertion, side, insertion, error)) {
    error = std::string(m.name) + " insertion: " + error;
    return false;
  }
  std::vector<Vec3> via;
  for (const Landmark& l : m.via) {
    Vec3 p;
    if (!bones.locate(l, side, p, error)) {
      error = std::string(m.name) + " via point: " + error;
      return false;
    }
    via.push_back(p);
  }
  std::vector<Shape> heads;
  for (const Landmark& o : m.origins) {
    Vec3 origin;
    if (!bones.locate(o, side, origin, error)) {
      error = std::string(m.name) + " origin: " + error;
      return false;
    }
    std::vector<Vec3> path{origin};
    path.insert(path.end(), via.begin(), via.end());
    path.push_back(insertion);
    std::vector<double> cumulative{0.0};
    for (std::size_t i = 1; i < path.size(); ++i) cumulative.push_back(cumulative.back() + (path[i] - path[i - 1]).norm());
    if (cumulative.back() < 1e-4) {
      error = std::string(m.name) + ": origin and insertion coincide";
      return false;
    }
    // Stations: evenly spaced, plus the via points, plus the belly's ends.
    std::vector<double> ts;
    constexpr int kStations = 8;
    for (int k = 0; k <= kStations; ++k) ts.push_back(static_cast<double>(k) / kStations);
    for (std::size_t i = 1; i + 1 < path.size(); ++i) ts.push_back(cumulative[i] / cumulative.back());
    for (double t : {m.tendon_origin, 1.0 - m.tendon_insertion}) {
      if (t > 0.0 && t < 1.0) ts.push_back(t);
    }
    std::sort(ts.begin(), ts.end());
    ts.erase(std::unique(ts.begin(), ts.end(), [](double a, double b) { return b - a < 0.02; }), ts.end());

    std::vector<Vec3> centre(ts.size()), normal(ts.size(), Vec3::Zero());
    std::vector<double> half_b(ts.size()), half_a(ts.size());
    for (std::size_t k = 0; k < ts.size(); ++k) {
      centre[k] = along(path, cumulative, ts[k]);
      const double f = belly_profile(m, ts[k]);
      half_b[k] = f > 0 ? std::max(ht, f * hb) : ht;
      half_a[k] = f > 0 ? std::max(flat_tendon * ht, f * hb * m.width_ratio) : flat_tendon * ht;
    }
    // Push every section clear of the bones (the belly lies on them, it does not pass through):
    // along the direction away from the nearest bone vertex, until the section's half
    // thickness plus 1 mm separates them. The attachments sit on the bone and are lifted by
    // their own half thickness.
    const double search = 0.08 * scale;
    for (int iteration = 0; iteration < 4; ++iteration) {
      for (std::size_t k = 0; k < ts.size(); ++k) {
        Vec3 q, c;
        if (!bones.nearest(centre[k], search, q, c)) continue;
        Vec3 d = centre[k] - q;
        const double gap = d.norm();
        double dn = gap;
        if (dn < 1e-6) {
          // On a vertex (an attachment): lift away from the bone's centre, across the path.
          const Vec3 along_path = (path.back() - path.front()).normalized();
          d = centre[k] - c;
          d -= d.dot(along_path) * along_path;
          dn = d.norm();
          if (dn < 1e-6) continue;
        }
        normal[k] = d / dn;
        const double need = half_b[k] + 0.001 * scale;
        if (gap < need) centre[k] += (need - gap) * normal[k];
      }
    }
    std::vector<soft::Section> sections;
    for (std::size_t k = 0; k < ts.size(); ++k) {
      const Vec3 dir =
          (k + 1 < ts.size() ? centre[k + 1] - centre[k] : centre[k] - centre[k - 1]).normalized();
      Vec3 n = normal[k].squaredNorm() > 0.5 ? normal[k] : dir.unitOrthogonal();
      Vec3 u = n.cross(dir);  // tangent to the bone: the section's width lies along it
      if (u.norm() < 1e-6) u = dir.unitOrthogonal();
      sections.push_back({centre[k], half_a[k], half_b[k], u.normalized()});
    }
    // One two-section loft per piece, united: the union culls pieces by their boxes, so a
    // long diagonal muscle costs about one piece per grid point rather than all of them.
    std::vector<Shape> pieces;
    for (std::size_t k = 0; k + 1 < sections.size(); ++k) pieces.push_back(soft::loft({sections[k], sections[k + 1]}));
    heads.push_back(soft::merge(std::move(pieces), 0.003 * scale));
  }
  shape = soft::merge(std::move(heads), 0.4 * hb);
  return true;
}

}  // namespace anatomirror::anatomy::detail::muscles
