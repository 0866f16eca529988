// The user's silhouette from depth and the skeleton (io/depth_silhouette.hpp): a floor found by
// RANSAC (Fischler & Bolles 1981) under the skeleton's feet, then seeded region growing (Adams &
// Bischof 1994) from the joints over depth-continuous neighbours, bounded by the bones' capsules.
//
// Why each bound: depth edges alone separate the person from the wall behind, but the feet stand
// on the floor with no depth step, so the floor is removed as a plane; the capsules stop growth
// where a hand touches a table or the floor meets the feet within the margin of the plane; the
// seed depth window keeps a lagging joint that projects onto the wall from seeding the wall.

#include "anatomirror/io/depth_silhouette.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <random>
#include <string>

#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace anatomirror::io {
namespace {

constexpr int kMaxSlots = 6;  // the Kinect's body-index slots
constexpr double kFootBelowFloor_m = 0.15;  // the lowest joint may read this far under the floor

struct Segment {
  Eigen::Vector3d a, b;
  double radius = 0;  // with the margin
};

// Distance to the nearest capsule's surface (negative inside), over a body's bones.
double capsule_excess(const std::vector<Segment>& bones, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Segment& s : bones) {
    const Eigen::Vector3d ab = s.b - s.a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - s.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d = (s.a + t * ab - p).norm() - s.radius;
    best = std::min(best, d);
  }
  return best;
}

bool usable(const core::Joint& j) {
  return j.state != core::TrackingState::NotTracked && j.p_D.allFinite() && j.p_D.z() > 0.1;
}

}  // namespace

Status DepthSilhouetteOptions::validate() const {
  auto range = [](const char* name, double v, double lo, double hi) -> Status {
    if (!(v >= lo && v <= hi)) {
      return make_error("DepthSilhouetteOptions::", name, " = ", v, ". Violated constraint: ", lo, " <= ", name,
                        " <= ", hi);
    }
    return {};
  };
  for (Status s : {range("edge_abs_m", edge_abs_m, 0.001, 1.0), range("edge_rel", edge_rel, 0.0, 0.5),
                   range("capsule_margin_m", capsule_margin_m, 0.0, 1.0),
                   range("seed_depth_window_m", seed_depth_window_m, 0.01, 2.0),
                   range("seed_search_px", seed_search_px, 0, 64), range("floor_inlier_m", floor_inlier_m, 0.001, 0.5),
                   range("floor_margin_m", floor_margin_m, 0.0, 0.5),
                   range("floor_max_tilt_rad", floor_max_tilt_rad, 0.0, 1.5),
                   range("floor_foot_margin_m", floor_foot_margin_m, 0.0, 2.0),
                   range("floor_iterations", floor_iterations, 0, 100000),
                   range("floor_stride_px", floor_stride_px, 1, 64), range("rim_passes", rim_passes, 0, 8)}) {
    if (!s) return s;
  }
  return {};
}

double bone_capsule_radius_m(core::JointId child) {
  using J = core::JointId;
  switch (child) {
    case J::SpineMid: case J::SpineShoulder: case J::ShoulderLeft: case J::ShoulderRight:
    case J::HipLeft: case J::HipRight: return 0.20;
    case J::Neck: case J::Head: return 0.13;
    case J::ElbowLeft: case J::ElbowRight: return 0.08;
    case J::WristLeft: case J::WristRight: return 0.06;
    case J::HandLeft: case J::HandRight: case J::HandTipLeft: case J::HandTipRight:
    case J::ThumbLeft: case J::ThumbRight: return 0.06;
    case J::KneeLeft: case J::KneeRight: return 0.11;
    case J::AnkleLeft: case J::AnkleRight: return 0.08;
    case J::FootLeft: case J::FootRight: return 0.07;
    case J::SpineBase: break;
  }
  return 0.20;
}

struct DepthSilhouette::Impl {
  core::CameraModel camera;
  DepthSilhouetteOptions options;
  std::vector<Eigen::Vector3f> rays;  // p_D at z = 1 m per pixel; NaN where it cannot be inverted
  std::optional<FloorPlane> last_floor;
  std::vector<Eigen::Vector3f> points;  // per pixel, m; z = 0 where no reading
  std::vector<std::uint8_t> floor;       // per pixel
  std::mt19937_64 rng;

  std::optional<FloorPlane> find_floor(const core::DepthImage16& depth, const std::vector<const core::Body*>& bodies);
};

DepthSilhouette::DepthSilhouette(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DepthSilhouette::DepthSilhouette(DepthSilhouette&&) noexcept = default;
DepthSilhouette& DepthSilhouette::operator=(DepthSilhouette&&) noexcept = default;
DepthSilhouette::~DepthSilhouette() = default;

Result<DepthSilhouette> DepthSilhouette::create(const core::CameraModel& depth_camera,
                                                const DepthSilhouetteOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  if (depth_camera.width <= 0 || depth_camera.height <= 0 || depth_camera.width > 8192 || depth_camera.height > 8192) {
    return make_error("depth silhouette: depth camera size ", depth_camera.width, " x ", depth_camera.height,
                      " (expected 1 to 8192 px a side)");
  }
  if (!(depth_camera.fx > 0 && depth_camera.fy > 0)) {
    return make_error("depth silhouette: depth camera focal length ", depth_camera.fx, ", ", depth_camera.fy,
                      " (expected > 0 px)");
  }
  auto impl = std::make_unique<Impl>();
  impl->camera = depth_camera;
  impl->options = options;
  const int w = depth_camera.width, h = depth_camera.height;
  impl->rays.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const auto p = depth_camera.try_unproject(Eigen::Vector2d(u, v), 1.0);
      impl->rays[static_cast<std::size_t>(v) * w + u] =
          p ? Eigen::Vector3f(static_cast<float>(p->x() / p->z()), static_cast<float>(p->y() / p->z()), 1.0f)
            : Eigen::Vector3f(nan, nan, nan);
    }
  }
  impl->rng.seed(options.seed);
  return DepthSilhouette(std::move(impl));
}

void DepthSilhouette::reset() {
  impl_->last_floor.reset();
  impl_->rng.seed(impl_->options.seed);
}
const DepthSilhouetteOptions& DepthSilhouette::options() const { return impl_->options; }
const core::CameraModel& DepthSilhouette::camera() const { return impl_->camera; }

std::optional<FloorPlane> DepthSilhouette::Impl::find_floor(const core::DepthImage16& depth,
                                                           const std::vector<const core::Body*>& bodies) {
  using J = core::JointId;
  // Up: from the feet to the head, averaged over bodies; the lowest foot along it.
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const core::Body* b : bodies) {
    Eigen::Vector3d top = Eigen::Vector3d::Zero(), bottom = Eigen::Vector3d::Zero();
    int nt = 0, nb = 0;
    for (J j : {J::Head, J::Neck, J::SpineShoulder}) {
      if (usable((*b)[j])) top += (*b)[j].p_D, ++nt;
    }
    for (J j : {J::AnkleLeft, J::AnkleRight, J::FootLeft, J::FootRight}) {
      if (usable((*b)[j])) bottom += (*b)[j].p_D, ++nb;
    }
    if (nt > 0 && nb > 0) up += (top / nt - bottom / nb).normalized();
  }
  if (up.norm() < 1e-6) return std::nullopt;  // no body with both head and feet: no floor constraint
  up.normalize();
  double lowest = std::numeric_limits<double>::infinity();
  for (const core::Body* b : bodies) {
    for (const core::Joint& j : b->joints) {
      if (usable(j)) lowest = std::min(lowest, up.dot(j.p_D));
    }
  }
  const DepthSilhouetteOptions& o = options;
  // Candidates: subsampled points in a band around the lowest joint's height.
  std::vector<Eigen::Vector3d> cand;
  const int w = depth.width, h = depth.height;
  for (int v = 0; v < h; v += o.floor_stride_px) {
    for (int u = 0; u < w; u += o.floor_stride_px) {
      const Eigen::Vector3f& p = points[static_cast<std::size_t>(v) * w + u];
      if (p.z() <= 0) continue;
      const double height = up.dot(p.cast<double>()) - lowest;
      if (height >= -o.floor_foot_margin_m - o.floor_inlier_m && height <= 0.15) cand.push_back(p.cast<double>());
    }
  }
  if (cand.size() < 3) return std::nullopt;
  auto count = [&](const Eigen::Vector3d& n, double d) {
    int c = 0;
    for (const Eigen::Vector3d& p : cand) c += std::abs(n.dot(p) + d) < o.floor_inlier_m ? 1 : 0;
    return c;
  };
  auto admissible = [&](Eigen::Vector3d& n, double& d) {
    if (n.dot(up) < 0) n = -n, d = -d;
    if (std::acos(std::clamp(n.dot(up), -1.0, 1.0)) > o.floor_max_tilt_rad) return false;
    // Signed height of the lowest joint above the plane, along the plane's normal (not along
    // `up`: in a squat the feet-to-head line leans).
    double foot_height = std::numeric_limits<double>::infinity();
    for (const core::Body* b : bodies) {
      for (const core::Joint& j : b->joints) {
        if (usable(j)) foot_height = std::min(foot_height, n.dot(j.p_D) + d);
      }
    }
    // A noisy or lagging skeleton puts a foot a little below the floor at times.
    return foot_height >= -kFootBelowFloor_m && foot_height <= o.floor_foot_margin_m;
  };
  std::optional<FloorPlane> best;
  if (last_floor) {
    Eigen::Vector3d n = last_floor->n;
    double d = last_floor->d;
    if (admissible(n, d)) best = FloorPlane{n, d, count(n, d)};
  }
  std::uniform_int_distribution<std::size_t> pick(0, cand.size() - 1);
  for (int it = 0; it < o.floor_iterations; ++it) {
    const Eigen::Vector3d& a = cand[pick(rng)];
    const Eigen::Vector3d& b = cand[pick(rng)];
    const Eigen::Vector3d& c = cand[pick(rng)];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    double d = -n.dot(a);
    if (!admissible(n, d)) continue;
    const int k = count(n, d);
    if (!best || k > best->inliers) best = FloorPlane{n, d, k};
  }
  if (!best || best->inliers < 50) return std::nullopt;
  // Least-squares refinement over the inliers (smallest eigenvector of their covariance).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> in;
  for (const Eigen::Vector3d& p : cand) {
    if (std::abs(best->n.dot(p) + best->d) < o.floor_inlier_m) in.push_back(p), mean += p;
  }
  mean /= static_cast<double>(in.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : in) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d n = eig.eigenvectors().col(0);
  double d = -n.dot(mean);
  if (admissible(n, d)) best = FloorPlane{n, d, count(n, d)};
  return best;
}

Status DepthSilhouette::segment(const core::DepthImage16& depth, const core::BodyFrame& frame,
                                core::BodyIndexImage& out, std::vector<std::uint8_t>& body_slot,
                                DepthSilhouetteStats* stats) {
  Impl& m = *impl_;
  const int w = m.camera.width, h = m.camera.height;
  if (depth.width != w || depth.height != h || depth.mm.size() != static_cast<std::size_t>(w) * h) {
    return make_error("depth silhouette: depth image is ", depth.width, " x ", depth.height, " (expected ", w, " x ", h,
                      ", the depth camera's size)");
  }
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  out.resize(w, h);
  std::fill(out.index.begin(), out.index.end(), core::BodyIndexImage::kNoBody);
  body_slot.clear();
  if (stats != nullptr) *stats = DepthSilhouetteStats{};
  std::vector<const core::Body*> bodies;
  for (const core::Body& b : frame.bodies) {
    if (static_cast<int>(bodies.size()) == kMaxSlots) break;
    bodies.push_back(&b);
    body_slot.push_back(static_cast<std::uint8_t>(bodies.size() - 1));
  }
  if (stats != nullptr) {
    stats->pixels.assign(bodies.size(), 0);
    stats->seeds.assign(bodies.size(), 0);
  }
  if (bodies.empty()) return {};
  const DepthSilhouetteOptions& o = m.options;

  m.points.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint16_t z = depth.mm[i];
    const Eigen::Vector3f& r = m.rays[i];
    m.points[i] = (z == 0 || !std::isfinite(r.x())) ? Eigen::Vector3f(Eigen::Vector3f::Zero())
                                                    : Eigen::Vector3f(r * (static_cast<float>(z) * 1e-3f));
  }
  const std::optional<FloorPlane> floor = m.find_floor(depth, bodies);
  if (floor) m.last_floor = floor;
  if (stats != nullptr) stats->floor = floor;
  m.floor.assign(n, 0);
  if (floor) {
    const Eigen::Vector3f fn = floor->n.cast<float>();
    const auto fd = static_cast<float>(floor->d);
    const auto margin = static_cast<float>(o.floor_margin_m);
    for (std::size_t i = 0; i < n; ++i) {
      if (m.points[i].z() > 0 && fn.dot(m.points[i]) + fd < margin) m.floor[i] = 1;
    }
  }
  // Capsules per body.
  std::vector<std::vector<Segment>> capsules(bodies.size());
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    for (const core::Bone& bone : core::bones()) {
      const core::Joint& pa = (*bodies[b])[bone.parent];
      const core::Joint& ch = (*bodies[b])[bone.child];
      if (!usable(pa) || !usable(ch)) continue;
      capsules[b].push_back({pa.p_D, ch.p_D, bone_capsule_radius_m(bone.child) + o.capsule_margin_m});
    }
  }
  auto inside = [&](std::size_t b, std::size_t i) {
    return m.points[i].z() > 0 && m.floor[i] == 0 && capsule_excess(capsules[b], m.points[i].cast<double>()) <= 0;
  };
  // Seeds: joints and points along the bones.
  std::deque<std::size_t> queue;
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    std::vector<Eigen::Vector3d> at;
    for (const core::Joint& j : bodies[b]->joints) {
      if (usable(j)) at.push_back(j.p_D);
    }
    for (const Segment& s : capsules[b]) {
      for (int k = 1; k < 4; ++k) at.push_back(s.a + (s.b - s.a) * (k / 4.0));
    }
    for (const Eigen::Vector3d& p : at) {
      const auto uv = m.camera.project(p);
      if (!uv) continue;
      const int u0 = static_cast<int>(std::lround(uv->x())), v0 = static_cast<int>(std::lround(uv->y()));
      std::size_t chosen = n;
      int best_r2 = std::numeric_limits<int>::max();
      for (int dv = -o.seed_search_px; dv <= o.seed_search_px; ++dv) {
        for (int du = -o.seed_search_px; du <= o.seed_search_px; ++du) {
          const int u = u0 + du, v = v0 + dv;
          if (u < 0 || v < 0 || u >= w || v >= h) continue;
          const std::size_t i = static_cast<std::size_t>(v) * w + u;
          const int r2 = du * du + dv * dv;
          if (r2 >= best_r2 || out.index[i] != core::BodyIndexImage::kNoBody) continue;
          if (!inside(b, i) || std::abs(m.points[i].z() - p.z()) > o.seed_depth_window_m) continue;
          chosen = i;
          best_r2 = r2;
        }
      }
      if (chosen == n) continue;
      out.index[chosen] = static_cast<std::uint8_t>(b);
      queue.push_back(chosen);
      if (stats != nullptr) ++stats->seeds[b];
    }
  }
  // Growth.
  const auto edge_abs = static_cast<float>(o.edge_abs_m), edge_rel = static_cast<float>(o.edge_rel);
  while (!queue.empty()) {
    const std::size_t i = queue.front();
    queue.pop_front();
    const std::uint8_t b = out.index[i];
    const int u = static_cast<int>(i % static_cast<std::size_t>(w)), v = static_cast<int>(i / static_cast<std::size_t>(w));
    const float z = m.points[i].z();
    const std::array<std::array<int, 2>, 4> nb{{{u - 1, v}, {u + 1, v}, {u, v - 1}, {u, v + 1}}};
    for (const auto& q : nb) {
      if (q[0] < 0 || q[1] < 0 || q[0] >= w || q[1] >= h) continue;
      const std::size_t k = static_cast<std::size_t>(q[1]) * w + q[0];
      if (out.index[k] != core::BodyIndexImage::kNoBody) continue;
      const float zk = m.points[k].z();
      if (zk <= 0 || std::abs(zk - z) > edge_abs + edge_rel * z) continue;
      if (!inside(b, k)) continue;
      out.index[k] = b;
      queue.push_back(k);
    }
  }
  // The rim: an edge pixel whose depth is neither the body's nor the background's (a ToF
  // "flying pixel", mixing both) joins a body that holds it on 2 of its 4 sides. On a straight
  // edge a background pixel never has 2 body neighbours, a body pixel has its inner one and
  // mostly one along the edge; only pixels with such a mixed depth (or none) are candidates.
  for (int pass = 0; pass < o.rim_passes; ++pass) {
    std::vector<std::size_t> fill;
    std::vector<std::uint8_t> fill_slot;
    for (int v = 1; v + 1 < h; ++v) {
      for (int u = 1; u + 1 < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * w + u;
        if (out.index[i] != core::BodyIndexImage::kNoBody || m.floor[i] != 0) continue;
        std::array<int, kMaxSlots> votes{};
        float z_body = 0, z_far = 0;
        int nb_body = 0;
        for (std::size_t k : {i - 1, i + 1, i - static_cast<std::size_t>(w), i + static_cast<std::size_t>(w)}) {
          if (out.index[k] < kMaxSlots) {
            ++votes[out.index[k]];
            z_body += m.points[k].z();
            ++nb_body;
          } else {
            z_far = std::max(z_far, m.points[k].z());
          }
        }
        if (nb_body < 2) continue;
        z_body /= static_cast<float>(nb_body);
        const float zi = m.points[i].z();
        const float thr = edge_abs + edge_rel * z_body;
        // Mixed: behind the body by more than an edge, and in front of the far side by more than one.
        const bool mixed = zi <= 0 || (zi > z_body && (z_far <= 0 || zi < z_far - thr));
        if (!mixed) continue;
        for (int s = 0; s < kMaxSlots; ++s) {
          if (votes[static_cast<std::size_t>(s)] >= 2) {
            fill.push_back(i);
            fill_slot.push_back(static_cast<std::uint8_t>(s));
            break;
          }
        }
      }
    }
    for (std::size_t k = 0; k < fill.size(); ++k) out.index[fill[k]] = fill_slot[k];
  }
  // Holes: no reading, enclosed by one body on 3 of 4 sides.
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::size_t> fill;
    std::vector<std::uint8_t> fill_slot;
    for (int v = 1; v + 1 < h; ++v) {
      for (int u = 1; u + 1 < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * w + u;
        if (depth.mm[i] != 0 || out.index[i] != core::BodyIndexImage::kNoBody) continue;
        std::array<int, kMaxSlots> votes{};
        for (std::size_t k : {i - 1, i + 1, i - static_cast<std::size_t>(w), i + static_cast<std::size_t>(w)}) {
          if (out.index[k] < kMaxSlots) ++votes[out.index[k]];
        }
        for (int s = 0; s < kMaxSlots; ++s) {
          if (votes[static_cast<std::size_t>(s)] >= 3) {
            fill.push_back(i);
            fill_slot.push_back(static_cast<std::uint8_t>(s));
          }
        }
      }
    }
    for (std::size_t k = 0; k < fill.size(); ++k) out.index[fill[k]] = fill_slot[k];
  }
  if (stats != nullptr) {
    for (std::size_t i = 0; i < n; ++i) {
      if (out.index[i] < bodies.size()) ++stats->pixels[out.index[i]];
    }
  }
  return {};
}

namespace {

class DepthSilhouetteSource final : public FrameSource {
 public:
  DepthSilhouetteSource(std::unique_ptr<FrameSource> inner, DepthSilhouette segmenter)
      : inner_(std::move(inner)), segmenter_(std::move(segmenter)), info_(inner_->info()) {
    info_.has_body_index = true;
    info_.body_index_from_depth = true;
  }
  const SourceInfo& info() const override { return info_; }
  std::optional<core::BodyStream> body_stream() const override { return inner_->body_stream(); }
  Status rewind() override {
    segmenter_.reset();
    return inner_->rewind();
  }
  Result<bool> next(core::SensorFrame& frame) override {
    Result<bool> more = inner_->next(frame);
    if (!more || !*more) return more;
    if (frame.depth.empty()) {  // a capture without depth: no body index either
      frame.body_index.width = frame.body_index.height = 0;
      frame.body_index.index.clear();
      frame.body_slot.clear();
      return true;
    }
    if (Status s = segmenter_.segment(frame.depth, frame.bodies, frame.body_index, frame.body_slot); !s) {
      return make_error(info_.source, ": frame ", frame.index, ": ", s.error().message);
    }
    return true;
  }

 private:
  std::unique_ptr<FrameSource> inner_;
  DepthSilhouette segmenter_;
  SourceInfo info_;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> with_body_index_from_depth(std::unique_ptr<FrameSource> source,
                                                                const DepthSilhouetteOptions& options) {
  if (!source) return make_error("with_body_index_from_depth: no source");
  const SourceInfo& info = source->info();
  if (!info.has_depth || info.has_body_index) return source;
  Result<DepthSilhouette> seg = DepthSilhouette::create(info.depth_camera, options);
  if (!seg) return make_error(info.source, ": ", seg.error().message);
  return std::unique_ptr<FrameSource>(std::make_unique<DepthSilhouetteSource>(std::move(source), std::move(*seg)));
}

Result<SilhouetteAgreement> compare_silhouettes(const core::BodyIndexImage& estimated, const core::BodyIndexImage& truth) {
  if (estimated.width != truth.width || estimated.height != truth.height) {
    return make_error("silhouette comparison: estimated body index is ", estimated.width, " x ", estimated.height,
                      ", the true one ", truth.width, " x ", truth.height, " (expected the same size)");
  }
  const int w = truth.width, h = truth.height;
  SilhouetteAgreement a;
  if (w == 0 || h == 0) {
    a.iou = 1.0;
    return a;
  }
  cv::Mat ea(h, w, CV_8UC1), ta(h, w, CV_8UC1);
  int inter = 0, uni = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const bool e = estimated.at(u, v) != core::BodyIndexImage::kNoBody;
      const bool t = truth.at(u, v) != core::BodyIndexImage::kNoBody;
      ea.at<std::uint8_t>(v, u) = e ? 255 : 0;
      ta.at<std::uint8_t>(v, u) = t ? 255 : 0;
      inter += (e && t) ? 1 : 0;
      uni += (e || t) ? 1 : 0;
      a.estimated_pixels += e ? 1 : 0;
      a.true_pixels += t ? 1 : 0;
    }
  }
  a.iou = uni == 0 ? 1.0 : static_cast<double>(inter) / uni;
  // Boundaries: body pixels with a 4-neighbour outside (the image border counts as outside).
  auto boundary = [&](const cv::Mat& mask) {
    cv::Mat eroded;
    cv::erode(mask, eroded, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)), cv::Point(-1, -1), 1,
              cv::BORDER_CONSTANT, cv::Scalar(0));
    return mask - eroded;
  };
  const cv::Mat eb = boundary(ea), tb = boundary(ta);
  if (cv::countNonZero(eb) == 0 || cv::countNonZero(tb) == 0) {
    const bool same = cv::countNonZero(eb) == cv::countNonZero(tb);
    a.boundary_mean_px = a.boundary_p95_px = same ? 0.0 : std::numeric_limits<double>::infinity();
    return a;
  }
  auto distances_to = [&](const cv::Mat& from, const cv::Mat& to, std::vector<float>& d) {
    cv::Mat inv = 255 - to, dist;
    cv::distanceTransform(inv, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        if (from.at<std::uint8_t>(v, u) != 0) d.push_back(dist.at<float>(v, u));
      }
    }
  };
  std::vector<float> d;
  distances_to(eb, tb, d);
  distances_to(tb, eb, d);
  double sum = 0;
  for (float x : d) sum += x;
  a.boundary_mean_px = sum / static_cast<double>(d.size());
  const std::size_t k = std::min(d.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(d.size())));
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
  a.boundary_p95_px = d[k];
  return a;
}

}  // namespace anatomirror::io
