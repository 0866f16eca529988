// Key points and breadths on the user's silhouette (calibrate/body_size.hpp, paper §2.1).
#include <algorithm>
#include <cmath>

#include "anatomirror/calibrate/body_size.hpp"
#include "stats.hpp"

namespace anatomirror::calibrate {

using core::JointId;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

// Fractions along SpineBase → SpineShoulder of the three torso levels: the hips at the hip
// joints, the waist half-way, the chest below the armpits of a T-pose.
constexpr double kHipsT = 0.0, kWaistT = 0.5, kChestT = 0.7;
// The waist is the narrowest breadth over this span (so a level found from the Kinect's joints,
// centimetres off, still finds it), in steps of kWaistStep.
constexpr double kWaistFrom = 0.3, kWaistTo = 0.7, kWaistStep = 0.05;

struct Grid {
  const core::SensorFrame& f;
  std::uint8_t slot;
  bool user(int u, int v) const {
    return u >= 0 && v >= 0 && u < f.body_index.width && v < f.body_index.height && f.body_index.at(u, v) == slot;
  }
  double depth_m(int u, int v) const { return f.depth.at(u, v) * 1e-3; }
};

struct Edge {
  Vector2d uv;
  double z = 0;
  bool ok = false;
  int steps = 0;
};

/// Walks from `start` along `dir` (unit, pixels) in half-pixel steps (a Bresenham-like march)
/// to the silhouette edge: the last user sample before `run` consecutive outside samples.
/// The edge's depth is the median of the last user samples within `window` of `z_link`.
Edge scan(const Grid& g, const Vector2d& start, const Vector2d& dir, double z_link, int run, double window,
          int max_steps) {
  Edge e;
  int outside = 0;
  Vector2d last_in = start;
  std::vector<double> zs;
  for (int k = 0; k < max_steps; ++k) {
    const Vector2d p = start + 0.5 * k * dir;
    const int u = static_cast<int>(std::floor(p.x())), v = static_cast<int>(std::floor(p.y()));
    if (u < 0 || v < 0 || u >= g.f.body_index.width || v >= g.f.body_index.height) return e;  // off the image
    if (g.user(u, v)) {
      outside = 0;
      last_in = p;
      e.steps = k;
      const double z = g.depth_m(u, v);
      if (z > 0 && std::abs(z - z_link) < window) {
        zs.push_back(z);
        if (zs.size() > 6) zs.erase(zs.begin());
      }
    } else if (++outside >= 2 * run) {
      e.uv = last_in + 0.25 * dir;  // the edge lies between the last user sample and the next
      e.z = zs.empty() ? z_link : detail::median(zs);
      e.ok = true;
      return e;
    }
  }
  return e;  // ran too far
}

std::optional<Vector2d> pixel(const core::CameraModel& cam, const Vector3d& p_D) { return cam.project(p_D); }

/// Whether segment p0–p1 crosses segment q0–q1 (image plane).
bool crosses(const Vector2d& p0, const Vector2d& p1, const Vector2d& q0, const Vector2d& q1) {
  auto cross = [](const Vector2d& a, const Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); };
  const Vector2d r = p1 - p0, s = q1 - q0;
  const double d = cross(r, s);
  if (std::abs(d) < 1e-9) return false;
  const double t = cross(q0 - p0, s) / d, u = cross(q0 - p0, r) / d;
  return t >= 0 && t <= 1 && u >= 0 && u <= 1;
}

}  // namespace

Result<SilhouetteSample> measure_silhouette(const core::SensorFrame& frame, const core::Body& body, std::uint8_t slot,
                                            const core::CameraModel& cam, const SilhouetteOptions& o) {
  if (frame.depth.empty() || frame.body_index.empty()) {
    return make_error("frame ", frame.index, ": no ", frame.depth.empty() ? "depth" : "body index", " image");
  }
  if (frame.depth.width != frame.body_index.width || frame.depth.height != frame.body_index.height) {
    return make_error("frame ", frame.index, ": depth ", frame.depth.width, "x", frame.depth.height,
                      " and body index ", frame.body_index.width, "x", frame.body_index.height, " differ in size");
  }
  const Grid g{frame, slot};
  const int W = frame.body_index.width, H = frame.body_index.height;
  int v_top = -1, v_bottom = -1, count = 0;
  for (int v = 0; v < H; ++v) {
    int row = 0;
    for (int u = 0; u < W; ++u) {
      if (!g.user(u, v)) continue;
      ++row;
      if (u == 0 || u == W - 1 || v == 0 || v == H - 1) {
        return make_error("frame ", frame.index, ": the user touches the image border at pixel (", u, ", ", v,
                          "): half out of view");
      }
    }
    count += row;
    if (row >= 2) {
      if (v_top < 0) v_top = v;
      v_bottom = v;
    }
  }
  if (count < 200 || v_top < 0) return make_error("frame ", frame.index, ": the user has ", count, " pixels");
  SilhouetteSample s;
  // Height: the top row of the head and the bottom row of the feet, each at the median depth of
  // the user's pixels near it (edge pixels mix with the background, so not their own depth).
  auto band_depth = [&](int v0, int v1, double& u_mean) {
    std::vector<double> zs;
    double us = 0;
    int n = 0;
    for (int v = std::max(0, v0); v <= std::min(H - 1, v1); ++v) {
      for (int u = 0; u < W; ++u) {
        if (!g.user(u, v)) continue;
        us += u;
        ++n;
        if (frame.depth.at(u, v) > 0) zs.push_back(g.depth_m(u, v));
      }
    }
    u_mean = n > 0 ? us / n : 0.0;
    return detail::median(zs);
  };
  double u_top = 0, u_bottom = 0;
  const double z_top = band_depth(v_top, v_top + 15, u_top);
  const double z_bottom = band_depth(v_bottom - 8, v_bottom, u_bottom);
  if (z_top > 0 && z_bottom > 0) {
    const Vector3d top = cam.unproject(Vector2d(u_top, v_top - 0.5), z_top);
    const Vector3d bottom = cam.unproject(Vector2d(u_bottom, v_bottom + 0.5), z_bottom);
    s.height_m = top.y() - bottom.y();
  }

  // Scans perpendicular to a link from a point on it.
  auto scan_link = [&](const std::string& link, const Vector3d& a_D, const Vector3d& b_D, double t,
                       const std::optional<std::pair<Vector2d, Vector2d>>& other) -> std::optional<KeyPoint> {
    const Vector3d m_D = a_D + t * (b_D - a_D);
    const auto ua = pixel(cam, a_D), ub = pixel(cam, b_D), um = pixel(cam, m_D);
    // A joint far off (an outlier, a joint near the sensor) can project anywhere: the scan
    // starts only from inside the image.
    if (!ua || !ub || !um || !cam.contains(*um) || !ua->allFinite() || !ub->allFinite()) return std::nullopt;
    Vector2d d = *ub - *ua;
    if (d.norm() < 2.0) return std::nullopt;
    d.normalize();
    const Vector2d n(-d.y(), d.x());
    const int max_steps = 2 * static_cast<int>(0.4 * W);
    const Edge e1 = scan(g, *um, n, m_D.z(), o.edge_run_px, o.depth_window_m, max_steps);
    const Edge e2 = scan(g, *um, -n, m_D.z(), o.edge_run_px, o.depth_window_m, max_steps);
    KeyPoint k;
    k.link = link;
    if (!e1.ok || !e2.ok) {
      k.reliable = false;
      return k;
    }
    k.uv_a = e1.uv;
    k.uv_b = e2.uv;
    k.p_a_D = cam.unproject(e1.uv, e1.z);
    k.p_b_D = cam.unproject(e2.uv, e2.z);
    k.width_m = (k.p_a_D - k.p_b_D).norm();
    // A scan that starts outside the user, or runs into the other limb, does not measure this one.
    k.reliable = g.user(static_cast<int>(um->x()), static_cast<int>(um->y()));
    if (other && crosses(k.uv_a, k.uv_b, other->first, other->second)) k.reliable = false;
    return k;
  };
  auto P = [&](JointId j) { return body[j].p_D; };
  auto line_of = [&](JointId a, JointId b) -> std::optional<std::pair<Vector2d, Vector2d>> {
    const auto pa = pixel(cam, P(a)), pb = pixel(cam, P(b));
    if (!pa || !pb) return std::nullopt;
    return std::pair{*pa, *pb};
  };
  const std::string torso = "SpineBase-SpineShoulder";
  if (auto k = scan_link(torso, P(JointId::SpineBase), P(JointId::SpineShoulder), kWaistT, std::nullopt)) {
    s.key_points.push_back(*k);
  }
  for (double t = kWaistFrom; t <= kWaistTo + 1e-9; t += kWaistStep) {
    auto k = scan_link(torso, P(JointId::SpineBase), P(JointId::SpineShoulder), t, std::nullopt);
    if (k && k->reliable && k->width_m > 0 && (s.waist_m == 0 || k->width_m < s.waist_m)) s.waist_m = k->width_m;
  }
  // The hips are a key point too (beyond the paper's 18), so the skin registration shapes the
  // trunk at two heights. The chest is not: in the T-pose its scan takes in the armpits' folds.
  if (auto k = scan_link(torso, P(JointId::SpineBase), P(JointId::SpineShoulder), kChestT, std::nullopt)) {
    if (k->reliable) s.chest_m = k->width_m;
  }
  if (auto k = scan_link(torso, P(JointId::SpineBase), P(JointId::SpineShoulder), kHipsT, std::nullopt)) {
    if (k->reliable) s.hips_m = k->width_m;
    s.key_points.push_back(*k);
  }
  const std::array<std::pair<JointId, JointId>, 4> limbs{{{JointId::ShoulderRight, JointId::ElbowRight},
                                                          {JointId::ElbowRight, JointId::WristRight},
                                                          {JointId::HipRight, JointId::KneeRight},
                                                          {JointId::KneeRight, JointId::AnkleRight}}};
  for (const auto& [a, b] : limbs) {
    for (int side = 0; side < 2; ++side) {
      const JointId ja = side == 0 ? core::mirror(a) : a, jb = side == 0 ? core::mirror(b) : b;
      const JointId oa = core::mirror(ja), ob = core::mirror(jb);
      const std::string link = std::string(core::joint_name(ja)) + "-" + std::string(core::joint_name(jb));
      if (auto k = scan_link(link, P(ja), P(jb), 0.5, line_of(oa, ob))) s.key_points.push_back(*k);
    }
  }
  return s;
}

TorsoBreadths torso_breadths(const anatomy::AnatomyModel& model) {
  TorsoBreadths out;
  const anatomy::Structure* skin = nullptr;
  for (const auto& st : model.structures) {
    if (st.system == anatomy::System::Skin) skin = &st;
  }
  if (!skin) return out;
  const Vector3d a = model.joints_A[core::index(JointId::SpineBase)];
  const Vector3d b = model.joints_A[core::index(JointId::SpineShoulder)];
  // The exact cross-section: every triangle the level's plane cuts, its crossing points' x.
  auto breadth = [&](double t) {
    const double y = a.y() + t * (b.y() - a.y());
    double lo = 1e9, hi = -1e9;
    auto region_of = [&](std::uint32_t v) {
      return skin->vertex_region.empty() ? skin->region : static_cast<anatomy::Region>(skin->vertex_region[v]);
    };
    for (const auto& tri : skin->mesh.triangles) {
      bool torso = true;
      for (int k = 0; k < 3; ++k) {
        const auto r = region_of(tri[k]);
        // Arms are not torso; at the hips both legs are (the silhouette of legs together).
        if (r != anatomy::Region::HeadTorso &&
            !(t == kHipsT && (r == anatomy::Region::LeftLeg || r == anatomy::Region::RightLeg))) {
          torso = false;
        }
      }
      if (!torso) continue;
      for (int k = 0; k < 3; ++k) {
        const Vector3d p = skin->mesh.positions[tri[k]].cast<double>();
        const Vector3d q = skin->mesh.positions[tri[(k + 1) % 3]].cast<double>();
        if ((p.y() - y) * (q.y() - y) > 0 || p.y() == q.y()) continue;
        const double x = p.x() + (y - p.y()) / (q.y() - p.y()) * (q.x() - p.x());
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
    }
    return hi > lo ? hi - lo : 0.0;
  };
  out.chest_m = breadth(kChestT);
  for (double t = kWaistFrom; t <= kWaistTo + 1e-9; t += kWaistStep) {
    const double w = breadth(t);
    if (w > 0 && (out.waist_m == 0 || w < out.waist_m)) out.waist_m = w;
  }
  out.hips_m = breadth(kHipsT);
  return out;
}

}  // namespace anatomirror::calibrate
