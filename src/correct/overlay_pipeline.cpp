/// \file
/// The per-frame corrected overlay (correct/overlay_pipeline.hpp).

#include "anatomirror/correct/overlay_pipeline.hpp"

#include <chrono>
#include <cmath>
#include <limits>

namespace anatomirror::correct {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Depth (m, along the depth camera's axis) of the region's nearest link at depth pixel p,
/// interpolated between the joints' depths.
double link_depth(const std::vector<Link2d>& links, const std::vector<std::pair<double, double>>& z,
                  const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity(), depth = z.empty() ? 2.0 : z[0].first;
  for (std::size_t i = 0; i < links.size(); ++i) {
    const Eigen::Vector2d ab = links[i].b - links[i].a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 1e-12 ? std::clamp((p - links[i].a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d = (p - (links[i].a + t * ab)).squaredNorm();
    if (d < best) {
      best = d;
      depth = z[i].first + t * (z[i].second - z[i].first);
    }
  }
  return depth;
}

}  // namespace

OverlayPipeline::Worker::Worker() {
  thread_ = std::thread([this] {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      cv_.wait(lock, [this] { return stop_ || (pending_ && job_); });
      if (stop_) return;
      std::function<void()> job = std::move(job_);
      job_ = nullptr;
      lock.unlock();
      job();
      lock.lock();
      pending_ = false;
      cv_.notify_all();
    }
  });
}

OverlayPipeline::Worker::~Worker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void OverlayPipeline::Worker::post(std::function<void()> job) {
  std::lock_guard<std::mutex> lock(mutex_);
  job_ = std::move(job);
  pending_ = true;
  cv_.notify_all();
}

void OverlayPipeline::Worker::wait() {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return !pending_; });
}

Result<OverlayPipeline> OverlayPipeline::create(const anatomy::AnatomyModel& model,
                                                const render::RenderSettings& settings,
                                                const core::CameraModel& depth_camera,
                                                const CorrectionOptions& options) {
  if (Status s = settings.validate(); !s) return s.error();
  if (Status s = options.validate(); !s) return s.error();
  OverlayPipeline p;
  auto colour = render::AnatomyRenderer::create(model, settings.camera.width, settings.camera.height);
  if (!colour) return colour.error();
  p.colour_.emplace(std::move(*colour));
  if (Status s = p.colour_->create_secondary_layers(depth_camera.width, depth_camera.height); !s) return s.error();
  auto comp = render::WarpCompositor::create(settings.camera.width, settings.camera.height);
  if (!comp) return comp.error();
  p.compositor_.emplace(std::move(*comp));
  p.settings_ = settings;
  p.depth_settings_ = settings;
  p.depth_settings_.camera = depth_camera;
  p.depth_settings_.mirror = true;  // the sensor's own grid
  p.depth_settings_.draw_layers = true;
  p.depth_settings_.draw_combined = false;
  p.depth_camera_ = depth_camera;
  p.radius_m_ = region_radii(model);
  p.link_radius_m_ = link_radii(model);
  p.corrector_.emplace(depth_camera, p.radius_m_, options);
  return p;
}

Status OverlayPipeline::frame(const std::array<Eigen::Isometry3d, core::kJointCount>& X_DA,
                              const core::JointPositions& anatomy_joints, const core::Body* kinect_body,
                              const core::DepthImage16& depth, const core::BodyIndexImage& body_index,
                              std::uint8_t slot, bool correct, render::ImageRGBA8& overlay, CorrectionResult& result,
                              StageTimes& times) {
  // ---- skin once, then the depth grid's layers (for the correction and η) ----
  const auto t_frame = Clock::now();
  auto t0 = t_frame;
  colour_->set_pose(X_DA);
  render::RenderSettings skin_only = settings_;
  skin_only.draw_layers = false;
  skin_only.draw_combined = false;
  if (Status s = colour_->render(skin_only); !s) return s;
  if (Status s = colour_->render_secondary_layers(depth_settings_); !s) return s;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    if (Status s = colour_->read_secondary_layer(static_cast<anatomy::Region>(r), depth_layers_[r]); !s) return s;
  }
  double gl_ms = ms_since(t0);

  // ---- the correction on the depth grid, on a second thread while the colour camera's
  // layers are drawn on this one (llvmpipe does vertex work on the calling thread) ----
  CorrectionInput in;
  in.layers = &depth_layers_;
  const bool depth_ok = depth.width == depth_camera_.width && depth.height == depth_camera_.height;
  const bool index_ok = body_index.width == depth_camera_.width && body_index.height == depth_camera_.height;
  // Wrong-sized images are a fault of the stream, not of the program: the frame passes through.
  in.depth = depth_ok ? &depth : &no_depth_;
  in.body_index = index_ok ? &body_index : &no_index_;
  in.slot = slot;
  in.anatomy_joints = anatomy_joints;
  in.kinect_body = kinect_body;
  Status correction_status;
  worker_->post([&]() {
    const auto tc = Clock::now();
    Status st;
    if (correct) {
      st = corrector_->correct(in, result, warped_);
    } else if (index_ok) {  // measurement only: η before, nothing warped
      auto e = measure_eta(depth_layers_, body_index, slot, 128);
      if (e) {
        result.eta_before = result.eta_after = *e;
      } else {
        st = e.error();
      }
    } else {
      result.eta_before = EtaFrame{};
      result.eta_before.eta.fill(std::numeric_limits<double>::quiet_NaN());
      result.eta_before.eta_all = result.eta_before.coverage = std::numeric_limits<double>::quiet_NaN();
      result.eta_after = result.eta_before;
    }
    times.correct_ms = ms_since(tc);
    correction_status = st;
  });
  t0 = Clock::now();
  settings_.draw_layers = correct;
  settings_.draw_combined = !correct;
  settings_.reuse_skinning = true;
  Status drawn = colour_->render(settings_);
  if (drawn) colour_->finish();
  gl_ms += ms_since(t0);
  times.skin_render_ms = gl_ms;
  worker_->wait();
  if (!correction_status) return correction_status;
  if (!drawn) return drawn;
  if (!correct) {
    result.regions_warped = 0;
    result.reason = "correction off";
    for (int r = 0; r < anatomy::kRegionCount; ++r) {
      RegionCorrection& rc = result.regions[r];
      rc.skipped = SkipReason::Disabled;
      rc.eta_before = rc.eta_after = result.eta_before.eta[r];
      rc.pixels_before = rc.pixels_after = result.eta_before.anatomy_pixels[r];
      rc.cage.triangles.clear();
    }
  }
  t0 = Clock::now();

  // Cages and cylinders into the colour camera.
  const core::CameraModel& cc = settings_.camera;
  auto to_colour = [&](const Eigen::Vector2d& uv_D, double z) -> Eigen::Vector2f {
    const Eigen::Vector3d p_D = depth_camera_.unproject(uv_D, z);
    const auto uv = cc.project(p_D);
    if (!uv) return Eigen::Vector2f(-1e4f, -1e4f);
    // The overlay flipped to the true camera view when not mirrored (RenderSettings::mirror).
    const double u = settings_.mirror ? uv->x() : cc.width - 1 - uv->x();
    return Eigen::Vector2f(static_cast<float>(u), static_cast<float>(uv->y()));
  };
  if (correct) {
    const auto cylinders = region_cylinders(result, anatomy_joints, depth_camera_, radius_m_, &link_radius_m_);
    for (int r = 0; r < anatomy::kRegionCount; ++r) {
      render::RegionWarp& g = warps_[r];
      const RegionCorrection& rc = result.regions[r];
      g.warp = rc.warped() && !rc.cage.empty();
      g.radius_m.clear();
      g.links.clear();
      g.z_m.clear();
      for (std::size_t i = 0; i < cylinders[r].links.size(); ++i) {
        const auto& l = cylinders[r].links[i];
        const auto& z = cylinders[r].z_m[i];
        const Eigen::Vector2f a = to_colour(l.a, z.first), b = to_colour(l.b, z.second);
        g.links.emplace_back(a.x(), a.y(), b.x(), b.y());
        g.radius_m.push_back(static_cast<float>(cylinders[r].link_radius_m[i]));
        // Depth along the colour camera's axis at the joints.
        g.z_m.emplace_back(static_cast<float>((cc.R_KD * depth_camera_.unproject(l.a, z.first) + cc.t_KD).z()),
                           static_cast<float>((cc.R_KD * depth_camera_.unproject(l.b, z.second) + cc.t_KD).z()));
      }
      g.src.clear();
      g.dst.clear();
      g.triangles.clear();
      if (!g.warp) {
        // Drawn as rendered, over its bounding box only (a full-screen quad per region costs
        // ~10 Mpx of fragment work at 1080p).
        const render::ImageRGBA8& L = depth_layers_[r];
        int u0 = L.width, u1 = -1, v0 = L.height, v1 = -1;
        for (int v = 0; v < L.height; ++v) {
          const std::uint8_t* row = L.rgba.data() + static_cast<std::size_t>(v) * L.width * 4;
          int first = -1, last = -1;
          for (int u = 0; u < L.width; ++u) {
            if (row[u * 4 + 3] != 0) {
              if (first < 0) first = u;
              last = u;
            }
          }
          if (first < 0) continue;
          u0 = std::min(u0, first), u1 = std::max(u1, last), v0 = std::min(v0, v), v1 = std::max(v1, v);
        }
        if (u1 < 0) continue;
        // The box's corners in the colour camera at the region's nearest and farthest joint
        // depths, grown by a margin for the parallax between the cameras.
        double zmin = 1e9, zmax = 0;
        for (const RegionLink& l : region_links(static_cast<anatomy::Region>(r))) {
          for (JointId j : {l.a, l.b}) {
            zmin = std::min(zmin, anatomy_joints[core::index(j)].z());
            zmax = std::max(zmax, anatomy_joints[core::index(j)].z());
          }
        }
        zmin = std::max(0.3, zmin - radius_m_[r]);
        zmax = std::max(zmin, zmax + radius_m_[r]);
        float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
        for (double z : {zmin, zmax}) {
          for (const Eigen::Vector2d& c : {Eigen::Vector2d(u0 - 1, v0 - 1), Eigen::Vector2d(u1 + 1, v0 - 1),
                                           Eigen::Vector2d(u0 - 1, v1 + 1), Eigen::Vector2d(u1 + 1, v1 + 1)}) {
            const Eigen::Vector2f q = to_colour(c, z);
            x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y()), x1 = std::max(x1, q.x()), y1 = std::max(y1, q.y());
          }
        }
        const float margin = 8.0f;
        x0 = std::max(-0.5f, x0 - margin), y0 = std::max(-0.5f, y0 - margin);
        x1 = std::min(cc.width - 0.5f, x1 + margin), y1 = std::min(cc.height - 0.5f, y1 + margin);
        if (x1 <= x0 || y1 <= y0) continue;
        g.warp = true;  // an identity "cage": the box, src = dst
        g.src = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
        g.dst = g.src;
        g.triangles = {{0, 1, 2}, {0, 2, 3}};
        continue;
      }
      std::vector<std::pair<double, double>> zf;
      // Joint depths of the cage's links (an extension past a joint keeps that joint's depth).
      const auto& links = region_links(static_cast<anatomy::Region>(r));
      for (std::size_t i = 0; i < rc.from.size(); ++i) {
        const RegionLink& l = links[rc.source_link[i]];
        const bool extension = i > 0 && rc.source_link[i] == rc.source_link[i - 1];
        const double za = anatomy_joints[core::index(l.a)].z(), zb = anatomy_joints[core::index(l.b)].z();
        zf.emplace_back(extension ? zb : za, zb);
      }
      g.src.reserve(rc.cage.src.size());
      g.dst.reserve(rc.cage.dst.size());
      for (std::size_t v = 0; v < rc.cage.src.size(); ++v) {
        const Eigen::Vector2d s = rc.cage.src[v].cast<double>();
        const double z = link_depth(rc.from, zf, s);
        g.src.push_back(to_colour(s, z));
        g.dst.push_back(to_colour(rc.cage.dst[v].cast<double>(), z));
      }
      g.triangles = rc.cage.triangles;
    }
  }
  times.correct_ms += ms_since(t0);

  // ---- composite: warped layers, layered, read back ----
  t0 = Clock::now();
  if (correct) {
    if (Status s = compositor_->compose(*colour_, warps_, static_cast<float>(cc.fx), overlay, occlusion_); !s) return s;
  } else {
    if (Status s = colour_->read_combined(overlay); !s) return s;
  }
  times.composite_ms = ms_since(t0);
  times.frame_ms = ms_since(t_frame);
  return {};
}

}  // namespace anatomirror::correct
