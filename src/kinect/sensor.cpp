/// \file
/// The virtual Kinect v2 sensor (kinect/sensor.hpp).

#include "anatomirror/kinect/sensor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/correct/eta.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/composite.hpp"
#include "kinect/random.hpp"

namespace anatomirror::kinect {
namespace {

using core::JointId;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kMinRange_m = 0.5;
constexpr double kMaxRange_m = 4.5;
constexpr double kFlyingJump_m = 0.10;  ///< depth step that makes an edge (m)
constexpr int kNormalTable = 4096;
constexpr std::uint8_t kCoveredAlpha = 128;  ///< an anatomy pixel at least half covered, as run counts it

/// Half the body's depth over each joint for a 1.75 m person (m): the surface over a joint is
/// about this much nearer the sensor than the joint centre when nothing is in front of it.
double half_depth_m(JointId j) {
  switch (j) {
    case JointId::SpineBase: case JointId::SpineMid: case JointId::SpineShoulder: return 0.12;
    case JointId::Neck: return 0.07;
    case JointId::Head: return 0.10;
    case JointId::ShoulderLeft: case JointId::ShoulderRight: return 0.07;
    case JointId::HipLeft: case JointId::HipRight: return 0.10;
    case JointId::ElbowLeft: case JointId::ElbowRight: return 0.045;
    case JointId::KneeLeft: case JointId::KneeRight: return 0.06;
    case JointId::WristLeft: case JointId::WristRight: return 0.035;
    case JointId::AnkleLeft: case JointId::AnkleRight: return 0.045;
    default: return 0.03;  // hands, hand tips, thumbs, feet
  }
}

/// A per-pixel, per-frame hash: independent of the order pixels are visited.
inline std::uint64_t pixel_hash(std::uint64_t frame_key, std::uint64_t pixel) {
  return detail::splitmix64(frame_key ^ (pixel * 0x9e3779b97f4a7c15ULL));
}
inline double unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

}  // namespace

core::CameraModel virtual_colour_camera() {
  core::CameraModel c = core::kinect_v2_color();
  c.t_KD = Vector3d(0.052, 0.0, 0.0);
  c.cx = c.cx - c.fx * 0.052 / 3.0;
  return c;
}

Status SensorOptions::validate() const {
  auto bad = [](const char* name, double v, const char* constraint) {
    return make_error("SensorOptions::", name, " = ", v, ". Violated constraint: ", constraint);
  };
  auto unit_ok = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 1.0; };
  if (!(std::isfinite(depth_noise_scale) && depth_noise_scale >= 0 && depth_noise_scale <= 10)) {
    return bad("depth_noise_scale", depth_noise_scale, "0 <= depth_noise_scale <= 10");
  }
  if (!unit_ok(flying_pixel_rate)) return bad("flying_pixel_rate", flying_pixel_rate, "in [0, 1]");
  if (!unit_ok(hole_rate)) return bad("hole_rate", hole_rate, "in [0, 1]");
  if (!unit_ok(edge_jitter_rate)) return bad("edge_jitter_rate", edge_jitter_rate, "in [0, 1]");
  if (!(std::isfinite(wall_distance_m) && wall_distance_m >= 1.0 && wall_distance_m <= 20.0)) {
    return bad("wall_distance_m", wall_distance_m, "1 <= wall_distance_m <= 20");
  }
  if (!(std::isfinite(sensor_height_m) && sensor_height_m >= 0.0 && sensor_height_m <= 3.0)) {
    return bad("sensor_height_m", sensor_height_m, "0 <= sensor_height_m <= 3");
  }
  if (!(std::isfinite(occlusion_margin_m) && occlusion_margin_m >= 0.0 && occlusion_margin_m <= 1.0)) {
    return bad("occlusion_margin_m", occlusion_margin_m, "0 <= occlusion_margin_m <= 1");
  }
  for (const core::CameraModel* c : {&depth_camera, &colour_camera}) {
    if (c->width <= 0 || c->height <= 0 || !(c->fx > 0) || !(c->fy > 0)) {
      return make_error("SensorOptions: camera ", c->width, " x ", c->height, " px, fx ", c->fx, ", fy ", c->fy,
                        ". Violated constraint: all > 0");
    }
  }
  return {};
}

struct VirtualKinect::Impl {
  SensorOptions options;
  anatomy::AnatomyModel observed;  // a copy: the renderer's model must outlive nothing else
  std::optional<render::AnatomyRenderer> depth_renderer;
  std::optional<render::AnatomyRenderer> colour_renderer;
  anatomy::AnatomyModel true_anatomy;  // a copy, for its renderer (TrueAnatomyEta)
  std::optional<render::AnatomyRenderer> anatomy_renderer;  // the true anatomy, depth grid
  render::RenderSettings anatomy_settings;
  std::array<render::ImageRGBA8, anatomy::kRegionCount> anatomy_layers;
  render::RenderSettings depth_settings;
  render::RenderSettings colour_settings;
  std::vector<float> room_depth_m;    // depth grid, m along the axis
  render::ImageRGB8 room_colour;      // colour grid
  std::array<double, kNormalTable> normals{};
  // Per-frame storage, reused.
  render::ImageRGBA8 depth_rgba, colour_rgba;
  render::DepthImage body_depth;
  render::ImageRGB8 composite;
  std::vector<float> z_m;
  FrameTruth scratch_truth;  // when the caller wants no truth: its silhouette storage reused
  double stature_scale = 1.0;

  void build_room() {
    const core::CameraModel& D = options.depth_camera;
    const double floor_y = -options.sensor_height_m;
    auto room_hit = [&](const core::CameraModel& cam, int u, int v, Vector3d* p_hit) {
      const Vector3d a = cam.unproject(Vector2d(u, v), 1.0);
      const Vector3d b = cam.unproject(Vector2d(u, v), 2.0);
      const Vector3d d = b - a;  // direction with unit step along the camera axis
      const Vector3d c = a - d;  // the camera centre in D
      double t = (options.wall_distance_m - c.z()) / d.z();
      if (d.y() < 0) t = std::min(t, (floor_y - c.y()) / d.y());
      *p_hit = c + t * d;
      return t;  // depth along this camera's axis
    };
    room_depth_m.resize(static_cast<std::size_t>(D.width) * D.height);
    for (int v = 0; v < D.height; ++v) {
      for (int u = 0; u < D.width; ++u) {
        Vector3d p;
        room_depth_m[static_cast<std::size_t>(v) * D.width + u] = static_cast<float>(room_hit(D, u, v, &p));
      }
    }
    const core::CameraModel& C = options.colour_camera;
    room_colour.resize(C.width, C.height);
    detail::Random rng(options.seed, 0x700b);
    const Vector3d wall(rng.uniform(0.70, 0.88), rng.uniform(0.68, 0.85), rng.uniform(0.62, 0.80));
    const Vector3d wood(rng.uniform(0.45, 0.62), rng.uniform(0.32, 0.42), rng.uniform(0.20, 0.28));
    for (int v = 0; v < C.height; ++v) {
      for (int u = 0; u < C.width; ++u) {
        Vector3d p;
        room_hit(C, u, v, &p);
        Vector3d rgb;
        if (p.y() <= floor_y + 1e-6) {  // floor: planks along z, darker far away
          const double plank = std::floor(p.x() / 0.14);
          const double shade = 0.85 + 0.15 * unit(detail::splitmix64(static_cast<std::uint64_t>(plank + 1000)));
          const double seam = std::abs(p.x() / 0.14 - plank) < 0.04 ? 0.7 : 1.0;
          rgb = wood * shade * seam * (1.0 - 0.05 * (p.z() - 1.0));
        } else {  // wall: a gentle gradient, a skirting board at the bottom
          const double h = p.y() - floor_y;
          rgb = h < 0.10 ? Vector3d(0.92, 0.92, 0.90) : wall * (0.92 + 0.08 * std::min(1.0, h / 2.5));
          rgb *= 1.0 + 0.02 * std::sin(37.0 * p.x()) * std::sin(29.0 * p.y());
        }
        std::uint8_t* px = room_colour.at(u, v);
        for (int c = 0; c < 3; ++c) px[c] = static_cast<std::uint8_t>(std::clamp(rgb[c], 0.0, 1.0) * 255.0 + 0.5);
      }
    }
  }

  Status render_depth(const track::Pose& pose) {
    const auto X_DA = anatomy::skinning_transforms(observed, pose);
    depth_renderer->set_pose(X_DA);
    if (Status s = depth_renderer->render(depth_settings); !s) return s;
    return depth_renderer->read_combined(depth_rgba, &body_depth);
  }

  Status measure_true_anatomy(const track::Pose& pose, const core::BodyIndexImage& body_index, FrameTruth& truth) {
    anatomy_renderer->set_pose(anatomy::skinning_transforms(true_anatomy, pose));
    if (Status s = anatomy_renderer->render(anatomy_settings); !s) return s;
    for (int r = 0; r < anatomy::kRegionCount; ++r) {
      if (Status s = anatomy_renderer->read_layer(static_cast<anatomy::Region>(r), anatomy_layers[r]); !s) return s;
    }
    auto seen = correct::measure_eta(anatomy_layers, body_index, 0, kCoveredAlpha);
    if (!seen) return seen.error();
    auto clean = correct::measure_eta(anatomy_layers, truth.silhouette, 0, kCoveredAlpha);
    if (!clean) return clean.error();
    TrueAnatomyEta& e = truth.true_anatomy_eta;
    e.body_index = seen->eta_all;
    e.silhouette = clean->eta_all;
    e.region = seen->eta;
    return {};
  }

  void fill_truth(const track::Pose& pose, FrameTruth& truth) {
    const core::CameraModel& D = options.depth_camera;
    truth.p_D = track::forward_kinematics(pose, observed.skeleton);
    truth.true_anatomy_eta = TrueAnatomyEta{};
    truth.silhouette.resize(D.width, D.height);
    for (std::size_t i = 0; i < body_depth.depth_m.size(); ++i) {
      truth.silhouette.index[i] = std::isfinite(body_depth.depth_m[i]) ? 0 : core::BodyIndexImage::kNoBody;
    }
    for (int j = 0; j < core::kJointCount; ++j) {
      const Vector3d& p = truth.p_D[j];
      const auto uv = D.project(p);
      if (!uv || !D.contains(*uv)) {
        truth.hidden[j] = true;
        continue;
      }
      const int u = std::clamp(static_cast<int>(std::lround(uv->x())), 0, D.width - 1);
      const int v = std::clamp(static_cast<int>(std::lround(uv->y())), 0, D.height - 1);
      const float z_seen = body_depth.at(u, v);
      const double z_joint = (D.R_KD * p + D.t_KD).z();
      const double expected = z_joint - half_depth_m(core::joint_at(j)) * stature_scale;
      truth.hidden[j] = std::isfinite(z_seen) && z_seen < expected - options.occlusion_margin_m;
    }
  }
};

VirtualKinect::VirtualKinect(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VirtualKinect::VirtualKinect(VirtualKinect&&) noexcept = default;
VirtualKinect& VirtualKinect::operator=(VirtualKinect&&) noexcept = default;
VirtualKinect::~VirtualKinect() = default;

const SensorOptions& VirtualKinect::options() const { return impl_->options; }

Status VirtualKinect::enable_true_anatomy_eta(const anatomy::AnatomyModel& true_anatomy) {
  Impl& r = *impl_;
  const core::CameraModel& D = r.options.depth_camera;
  r.anatomy_renderer.reset();
  r.true_anatomy = true_anatomy;
  auto renderer = render::AnatomyRenderer::create(r.true_anatomy, D.width, D.height);
  if (!renderer) return make_error("virtual Kinect: true anatomy renderer: ", renderer.error().message);
  r.anatomy_renderer.emplace(std::move(renderer.value()));
  // As `run` draws the user's on the depth grid (correct/overlay_pipeline.cpp): the default
  // systems and colours, the sensor's own (mirrored) grid, the five region layers only.
  r.anatomy_settings = render::RenderSettings{};
  r.anatomy_settings.camera = D;
  r.anatomy_settings.mirror = true;
  r.anatomy_settings.draw_layers = true;
  r.anatomy_settings.draw_combined = false;
  return {};
}

Result<VirtualKinect> VirtualKinect::create(const Subject& subject, const SensorOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->observed = subject.observed;
  impl->stature_scale = subject.stature_m() / 1.75;
  render::RenderSettings base;
  base.systems = {true, false, false, false};
  base.colours[static_cast<int>(anatomy::System::Skin)][3] = 1.0f;  // opaque
  base.structure_colours = garment_colours(subject);
  base.draw_layers = false;
  base.draw_combined = true;
  base.mirror = true;  // the SDK's images
  base.near_m = 0.3;
  base.far_m = 12.0;
  impl->depth_settings = base;
  impl->depth_settings.camera = options.depth_camera;
  impl->colour_settings = base;
  impl->colour_settings.camera = options.colour_camera;
  auto depth = render::AnatomyRenderer::create(impl->observed, options.depth_camera.width, options.depth_camera.height);
  if (!depth) return make_error("virtual Kinect: depth renderer: ", depth.error().message);
  impl->depth_renderer.emplace(std::move(depth.value()));
  if (options.colour) {
    auto colour =
        render::AnatomyRenderer::create(impl->observed, options.colour_camera.width, options.colour_camera.height);
    if (!colour) return make_error("virtual Kinect: colour renderer: ", colour.error().message);
    impl->colour_renderer.emplace(std::move(colour.value()));
  }
  detail::Random rng(options.seed, 0xde97);
  for (double& n : impl->normals) n = rng.normal();
  impl->build_room();
  return VirtualKinect(std::move(impl));
}

Status VirtualKinect::truth_only(const track::Pose& pose, FrameTruth& truth) {
  if (Status s = impl_->render_depth(pose); !s) return s;
  impl_->fill_truth(pose, truth);
  return {};
}

Status VirtualKinect::capture(const track::Pose& pose, std::int64_t index, core::SensorFrame& frame,
                              FrameTruth* truth) {
  Impl& r = *impl_;
  const SensorOptions& o = r.options;
  frame.index = index;
  FrameTruth& t = truth ? *truth : r.scratch_truth;
  if (Status s = r.render_depth(pose); !s) return s;
  r.fill_truth(pose, t);

  if (o.depth) {
    const core::CameraModel& D = o.depth_camera;
    const int W = D.width, H = D.height;
    const std::size_t n = static_cast<std::size_t>(W) * H;
    const std::uint64_t key = detail::splitmix64(o.seed * 0x2545f4914f6cdd1dULL + static_cast<std::uint64_t>(index));
    r.z_m.resize(n);
    for (std::size_t i = 0; i < n; ++i) r.z_m[i] = std::min(r.body_depth.depth_m[i], r.room_depth_m[i]);
    frame.depth.resize(W, H);
    frame.body_index.resize(W, H);
    const std::uint8_t* truth_mask = t.silhouette.index.data();
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        std::uint64_t h = pixel_hash(key, i);
        double z = r.z_m[i];
        // Edges: the largest depth step to a 4-neighbour; the body-index edge.
        double step = 0.0, z_other = z;
        bool body_edge = false;
        const bool body = truth_mask[i] == 0;
        auto look = [&](std::size_t k) {
          const double dz = static_cast<double>(r.z_m[k]) - z;
          if (std::abs(dz) > std::abs(step)) {
            step = dz;
            z_other = r.z_m[k];
          }
          body_edge = body_edge || ((truth_mask[k] == 0) != body);
        };
        if (u > 0) look(i - 1);
        if (u + 1 < W) look(i + 1);
        if (v > 0) look(i - W);
        if (v + 1 < H) look(i + W);
        bool in_body = body;
        if (body_edge && unit(h) < o.edge_jitter_rate) in_body = !in_body;
        h = detail::splitmix64(h);
        if (std::abs(step) > kFlyingJump_m && unit(h) < o.flying_pixel_rate) {
          z = z + (0.15 + 0.7 * unit(detail::splitmix64(h + 1))) * (z_other - z);
        }
        h = detail::splitmix64(h);
        const double sigma_m = (0.0008 + 0.00025 * z * z) * o.depth_noise_scale;
        z += sigma_m * r.normals[h & (kNormalTable - 1)];
        h = detail::splitmix64(h);
        const bool hole = unit(h) < o.hole_rate || !(z >= kMinRange_m && z <= kMaxRange_m);
        frame.depth.mm[i] = hole ? 0 : static_cast<std::uint16_t>(std::lround(z * 1000.0));
        frame.body_index.index[i] = in_body ? 0 : core::BodyIndexImage::kNoBody;
      }
    }
  } else {
    frame.depth = {};
    frame.body_index = {};
  }

  if (truth != nullptr && o.depth && r.anatomy_renderer) {  // else left unmeasured by fill_truth
    if (Status s = r.measure_true_anatomy(pose, frame.body_index, t); !s) return s;
  }

  if (o.colour && r.colour_renderer) {
    const auto X_DA = anatomy::skinning_transforms(r.observed, pose);
    r.colour_renderer->set_pose(X_DA);
    if (Status s = r.colour_renderer->render(r.colour_settings); !s) return s;
    if (Status s = r.colour_renderer->read_combined(r.colour_rgba); !s) return s;
    if (Status s = render::composite_over(r.room_colour, r.colour_rgba, 1.0f, r.composite); !s) return s;
    frame.colour.width = r.composite.width;
    frame.colour.height = r.composite.height;
    std::swap(frame.colour.rgb, r.composite.rgb);
    r.composite.width = 0;  // its storage now belongs to the frame; the next swap returns it
  } else {
    frame.colour = {};
  }
  return {};
}

}  // namespace anatomirror::kinect
