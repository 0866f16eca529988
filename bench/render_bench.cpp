// Renderer stages at the Kinect v2 colour size: skinning + drawing of ~98k triangles into five
// region layers and the combined image, readback, and compositing (paper: 35 fps on a GPU; the
// budget is 33 ms per frame). Headless EGL (Mesa llvmpipe on machines without a GPU).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/composite.hpp"
#include "anatomirror/render/gl_context.hpp"

namespace {

using namespace anatomirror;
using anatomy::Region;
using anatomy::System;

render::GlContext* context() {
  static std::unique_ptr<render::GlContext> c = [] {
    auto r = render::GlContext::create_headless();
    if (!r) {
      std::fprintf(stderr, "render_bench: %s\n", r.error().message.c_str());
      return std::unique_ptr<render::GlContext>();
    }
    std::fprintf(stderr, "render_bench: GL_RENDERER %s\n", (*r)->renderer_name().c_str());
    return std::move(*r);
  }();
  return c.get();
}

/// A capped cylinder (rings × segments quads), blended along its length over four segments.
anatomy::Structure limb(const std::string& name, System system, Region region, const Eigen::Vector3f& a,
                        const Eigen::Vector3f& b, float radius, std::array<std::uint8_t, 4> joints, int rings,
                        int segments) {
  anatomy::Structure s;
  s.name = name;
  s.system = system;
  s.region = region;
  s.rigid = false;
  anatomy::Mesh& m = s.mesh;
  const Eigen::Vector3f d = (b - a).normalized();
  const Eigen::Vector3f e1 = d.unitOrthogonal();
  const Eigen::Vector3f e2 = d.cross(e1);
  for (int i = 0; i <= rings; ++i) {
    const float t = float(i) / rings;
    for (int k = 0; k < segments; ++k) {
      const float th = 2.0f * float(M_PI) * k / segments;
      m.positions.push_back(a + (b - a) * t + radius * (std::cos(th) * e1 + std::sin(th) * e2));
      anatomy::VertexWeights w;
      w.joint = joints;
      std::array<float, 4> x{(1 - t) * (1 - t), 2 * t * (1 - t), t * t, 0.1f};
      const float sum = x[0] + x[1] + x[2] + x[3];
      for (int c = 0; c < 4; ++c) w.weight[c] = x[c] / sum;
      s.weights.push_back(w);
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int k = 0; k < segments; ++k) {
      const auto p = static_cast<std::uint32_t>(i * segments + k);
      const auto q = static_cast<std::uint32_t>(i * segments + (k + 1) % segments);
      m.triangles.push_back({p, q, q + segments});
      m.triangles.push_back({p, q + segments, p + segments});
    }
  }
  for (int end = 0; end < 2; ++end) {
    const auto c = static_cast<std::uint32_t>(m.positions.size());
    m.positions.push_back(end == 0 ? a : b);
    s.weights.push_back(s.weights[end == 0 ? 0 : rings * segments]);
    const std::uint32_t ring = end == 0 ? 0 : rings * segments;
    for (int k = 0; k < segments; ++k) {
      const std::uint32_t p = ring + k, q = ring + (k + 1) % segments;
      if (end == 0) {
        m.triangles.push_back({c, q, p});
      } else {
        m.triangles.push_back({c, p, q});
      }
    }
  }
  m.compute_normals();
  return s;
}

/// ~98k triangles laid out like a body 1.7 m tall in A (origin at the pelvis): 42 structures,
/// every vertex with four influences.
const anatomy::AnatomyModel& synthetic_body() {
  static const anatomy::AnatomyModel model = [] {
    anatomy::AnatomyModel m;
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> uni(-1.0f, 1.0f);
    const System systems[3] = {System::Bone, System::Muscle, System::Organ};
    struct Part {
      Region region;
      Eigen::Vector3f from, to;
      std::array<std::uint8_t, 4> joints;
      int count;
    };
    const Part parts[5] = {
        {Region::HeadTorso, {0.0f, 0.0f, 0.0f}, {0.0f, 0.75f, 0.0f}, {0, 1, 20, 2}, 14},
        {Region::LeftArm, {-0.2f, 0.6f, 0.0f}, {-0.75f, 0.3f, -0.05f}, {4, 5, 6, 7}, 7},
        {Region::RightArm, {0.2f, 0.6f, 0.0f}, {0.75f, 0.3f, -0.05f}, {8, 9, 10, 11}, 7},
        {Region::LeftLeg, {-0.1f, -0.05f, 0.0f}, {-0.15f, -0.9f, 0.0f}, {12, 13, 14, 15}, 7},
        {Region::RightLeg, {0.1f, -0.05f, 0.0f}, {0.15f, -0.9f, 0.0f}, {16, 17, 18, 19}, 7},
    };
    for (const Part& p : parts) {
      for (int i = 0; i < p.count; ++i) {
        const Eigen::Vector3f jitter(0.06f * uni(rng), 0.03f * uni(rng), 0.06f * uni(rng));
        const float radius = p.region == Region::HeadTorso ? 0.06f + 0.04f * uni(rng) : 0.035f + 0.01f * uni(rng);
        m.structures.push_back(limb(std::string(anatomy::name(p.region)) + std::to_string(i), systems[i % 3], p.region,
                                    p.from + jitter, p.to + jitter, radius, p.joints, 48, 24));
      }
    }
    return m;
  }();
  return model;
}

std::array<Eigen::Isometry3d, 25> bench_pose() {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::array<Eigen::Isometry3d, 25> X;
  for (auto& x : X) {
    x = Eigen::Translation3d(0.0, 0.05, 2.2) *
        Eigen::AngleAxisd(0.08 * uni(rng), Eigen::Vector3d(uni(rng), uni(rng), uni(rng)).normalized()) *
        Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY());  // face the camera
  }
  return X;
}

struct Fixture {
  render::AnatomyRenderer renderer;
  render::RenderSettings settings;
};

/// One renderer per size for the whole run: creating one touches ~100 MB of fresh targets,
/// which is slow here and would otherwise repeat each time the library reruns a benchmark.
Fixture* make_fixture(benchmark::State& state, int w, int h) {
  static std::map<std::pair<int, int>, std::unique_ptr<Fixture>> fixtures;
  if (context() == nullptr) {
    state.SkipWithError("no headless GL context");
    return nullptr;
  }
  auto& f = fixtures[{w, h}];
  if (!f) {
    auto r = render::AnatomyRenderer::create(synthetic_body(), w, h);
    if (!r) {
      state.SkipWithError(r.error().message.c_str());
      return nullptr;
    }
    f = std::make_unique<Fixture>(Fixture{std::move(*r), {}});
    f->renderer.set_pose(bench_pose());
  }
  f->settings = {};
  f->settings.camera = render::scale_camera(core::kinect_v2_color(), w, h);
  f->settings.cull_back_faces = state.range(2) != 0;
  state.counters["triangles"] = double(synthetic_body().triangle_count());
  return f.get();
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// The whole per-frame renderer: skin + draw 5 layers + merge, read back combined and 5 layers
/// (colour and depth).
void BM_RenderFullFrame(benchmark::State& state) {
  const int w = int(state.range(0)), h = int(state.range(1));
  Fixture* f = make_fixture(state, w, h);
  if (!f) return;
  render::ImageRGBA8 combined;
  render::DepthImage combined_depth;
  std::array<render::ImageRGBA8, 5> layers;
  std::array<render::DepthImage, 5> layer_depth;
  double draw_ms = 0, read_ms = 0;
  auto frame = [&] {
    auto t0 = std::chrono::steady_clock::now();
    (void)f->renderer.render(f->settings);
    f->renderer.finish();
    draw_ms += ms_since(t0);
    t0 = std::chrono::steady_clock::now();
    (void)f->renderer.read_combined(combined, &combined_depth);
    for (int i = 0; i < 5; ++i) (void)f->renderer.read_layer(Region(i), layers[i], &layer_depth[i]);
    read_ms += ms_since(t0);
  };
  for (int i = 0; i < 3; ++i) frame();  // warm-up: first touch of every buffer
  draw_ms = read_ms = 0;
  for (auto _ : state) frame();
  const double n = double(state.iterations());
  state.counters["skin_draw_ms"] = draw_ms / n;
  state.counters["readback_ms"] = read_ms / n;
  state.counters["frame_ms"] = (draw_ms + read_ms) / n;
  int covered = 0;
  for (std::size_t i = 3; i < combined.rgba.size(); i += 4) covered += combined.rgba[i] > 0;
  state.counters["covered_px"] = covered;
}

/// Skinning and drawing only (layers + merged combined image), waited for with glFinish.
void BM_RenderSkinDraw(benchmark::State& state) {
  Fixture* f = make_fixture(state, int(state.range(0)), int(state.range(1)));
  if (!f) return;
  for (int i = 0; i < 3; ++i) (void)f->renderer.render(f->settings);
  f->renderer.finish();
  double ms = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    (void)f->renderer.render(f->settings);
    f->renderer.finish();
    ms += ms_since(t0);
  }
  state.counters["skin_draw_ms"] = ms / double(state.iterations());
}

/// Readback of the combined image and the 5 layers, colour only and colour + depth.
void BM_RenderReadback(benchmark::State& state) {
  Fixture* f = make_fixture(state, int(state.range(0)), int(state.range(1)));
  if (!f) return;
  const bool with_depth = state.range(3) != 0;
  (void)f->renderer.render(f->settings);
  f->renderer.finish();
  render::ImageRGBA8 im;
  render::DepthImage d;
  auto read_all = [&] {
    (void)f->renderer.read_combined(im, with_depth ? &d : nullptr);
    for (int i = 0; i < 5; ++i) (void)f->renderer.read_layer(Region(i), im, with_depth ? &d : nullptr);
  };
  read_all();
  double ms = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    read_all();
    ms += ms_since(t0);
  }
  state.counters["readback_6_images_ms"] = ms / double(state.iterations());
}

/// CPU composite of the combined overlay over a 1080p colour frame.
void BM_Composite1080p(benchmark::State& state) {
  render::ImageRGB8 frame, out;
  render::ImageRGBA8 overlay;
  frame.resize(1920, 1080);
  overlay.resize(1920, 1080);
  std::mt19937 rng(3);
  for (auto& b : frame.rgb) b = static_cast<std::uint8_t>(rng());
  // A body-sized overlay: an ellipse over ~25 % of the frame, opaque with a translucent rim.
  for (int v = 0; v < 1080; ++v) {
    for (int u = 0; u < 1920; ++u) {
      const double x = (u - 960) / 330.0, y = (v - 540) / 500.0, r2 = x * x + y * y;
      const std::uint8_t a = r2 > 1.0 ? 0 : r2 > 0.8 ? static_cast<std::uint8_t>(rng() % 256) : 255;
      std::uint8_t* p = overlay.at(u, v);
      for (int c = 0; c < 3; ++c) p[c] = static_cast<std::uint8_t>(rng() % (a + 1));
      p[3] = a;
    }
  }
  (void)render::composite_over(frame, overlay, 0.8f, out);
  double ms = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    (void)render::composite_over(frame, overlay, 0.8f, out);
    benchmark::DoNotOptimize(out.rgb.data());
    ms += ms_since(t0);
  }
  state.counters["composite_ms"] = ms / double(state.iterations());
}

void BM_FlipHorizontal1080p(benchmark::State& state) {
  render::ImageRGB8 frame;
  frame.resize(1920, 1080);
  double ms = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    render::flip_horizontal(frame);
    benchmark::DoNotOptimize(frame.rgb.data());
    ms += ms_since(t0);
  }
  state.counters["flip_ms"] = ms / double(state.iterations());
}

// Args: width, height, cull back faces, (readback) with depth.
/// The project's own anatomy (standard detail, 1.75 m male; bones, muscles and organs, the
/// systems `render` shows by default) standing 2.5 m in front of the colour camera: one frame of
/// the AR mirror as `anatomirror render` does it, per stage: pose upload, skinning + drawing
/// (combined image, and the five region layers when range(2) = 1), readback of the combined
/// colour, compositing over a 1080p-sized colour frame.
void BM_GeneratedModelFrame(benchmark::State& state) {
  const int w = int(state.range(0)), h = int(state.range(1));
  const bool layers = state.range(2) != 0;
  if (!context()) {
    state.SkipWithError("no GL context");
    return;
  }
  static const anatomy::AnatomyModel model = [] {
    anatomy::GenerateOptions o;
    o.systems = {false, true, true, true};
    auto m = anatomy::generate_anatomy(anatomy::BodyParameters{}, o);
    return m.ok() ? std::move(m).value() : anatomy::AnatomyModel{};
  }();
  auto r = render::AnatomyRenderer::create(model, w, h);
  if (!r) {
    state.SkipWithError(r.error().message.c_str());
    return;
  }
  track::Pose pose = model.bind_pose;
  pose.p_root = Eigen::Vector3d(0.0, -0.2, 2.5);  // SpineBase 2.5 m in front of the sensor
  // Arms forward 40° and a knee bent, so skinning does real work.
  for (auto [j, angle] : {std::pair{core::JointId::ShoulderRight, 0.7}, std::pair{core::JointId::KneeLeft, -0.6}}) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()));
    pose.q_local[core::index(j)] = q * pose.q_local[core::index(j)];
  }
  for (core::JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    if (par) pose.q_world[core::index(j)] = pose.q_world[core::index(*par)] * pose.q_local[core::index(j)];
  }
  render::RenderSettings settings;
  settings.camera = render::scale_camera(core::kinect_v2_color(), w, h);
  settings.draw_layers = layers;
  render::ImageRGBA8 overlay;
  render::ImageRGB8 frame, out;
  frame.resize(w, h);
  std::fill(frame.rgb.begin(), frame.rgb.end(), std::uint8_t{90});
  double pose_ms = 0, draw_ms = 0, read_ms = 0, comp_ms = 0;
  auto one = [&] {
    auto t0 = std::chrono::steady_clock::now();
    r->set_pose(anatomy::skinning_transforms(model, pose));
    pose_ms += ms_since(t0);
    t0 = std::chrono::steady_clock::now();
    (void)r->render(settings);
    r->finish();
    draw_ms += ms_since(t0);
    t0 = std::chrono::steady_clock::now();
    (void)r->read_combined(overlay);
    read_ms += ms_since(t0);
    t0 = std::chrono::steady_clock::now();
    (void)render::composite_over(frame, overlay, 0.85f, out);
    comp_ms += ms_since(t0);
  };
  for (int i = 0; i < 3; ++i) one();
  pose_ms = draw_ms = read_ms = comp_ms = 0;
  for (auto _ : state) one();
  const double n = double(state.iterations());
  state.counters["vertices"] = double(model.vertex_count());
  state.counters["triangles"] = double(model.triangle_count());
  state.counters["pose_ms"] = pose_ms / n;
  state.counters["skin_draw_ms"] = draw_ms / n;
  state.counters["readback_ms"] = read_ms / n;
  state.counters["composite_ms"] = comp_ms / n;
  state.counters["frame_ms"] = (pose_ms + draw_ms + read_ms + comp_ms) / n;
}

BENCHMARK(BM_GeneratedModelFrame)->Args({1920, 1080, 0})->Args({1920, 1080, 1})->Args({960, 540, 0})
    ->Args({960, 540, 1})->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

BENCHMARK(BM_RenderFullFrame)->Args({1920, 1080, 1, 1})->Args({960, 540, 1, 1})->Args({1920, 1080, 0, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_RenderSkinDraw)->Args({192, 108, 1, 0})->Args({1920, 1080, 1, 0})->Args({1920, 1080, 0, 0})->Args({960, 540, 1, 0})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_RenderReadback)->Args({1920, 1080, 1, 0})->Args({1920, 1080, 1, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_Composite1080p)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);
BENCHMARK(BM_FlipHorizontal1080p)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);

}  // namespace
