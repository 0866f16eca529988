// The image-space correction (paper §5) and the whole per-frame pipeline, on a virtual-Kinect
// squat frame (standard-detail generic anatomy fitted to the tracked skeleton):
//   BM_Correct/t/e       Corrector::correct alone (contours, features, splines, cages, warps
//                        and η at 512 × 424), one core, OpenCV threads off (t = 1), the end
//                        search on (e = 1) or off. The bar: ≤ 5 ms.
//   BM_PipelineFrame/c/d track + skin/render + correct + composite at 1920 × 1080 (c = 1) or
//                        without correction (c = 0), standard (d = 1) or light (d = 0) anatomy;
//                        counters give each stage's ms. Bar: ≥ 30 fps.
#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/correct/overlay_pipeline.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/render/composite.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/track/tracker.hpp"

namespace {

using namespace anatomirror;

struct Scene {
  std::unique_ptr<render::GlContext> context;
  core::BodyStream stream;
  std::vector<core::SensorFrame> frames;  // the last few, for the pipeline
  std::unique_ptr<track::Tracker> tracker;
  std::uint64_t main_id = 0;
  anatomy::AnatomyModel model, light;
  io::SourceInfo info;
  std::vector<track::TrackedBody> tracked;  // per kept frame
};

constexpr int kFirst = 40, kKept = 20;

Scene* scene() {
  static std::unique_ptr<Scene> s = []() -> std::unique_ptr<Scene> {
    auto sc = std::make_unique<Scene>();
    auto c = render::GlContext::create_headless();
    if (!c) return nullptr;
    sc->context = std::move(*c);
    auto src = kinect::open_any_source("builtin:seed=1;motion=squat");
    if (!src) {
      std::fprintf(stderr, "correct_bench: %s\n", src.error().message.c_str());
      return nullptr;
    }
    sc->info = (*src)->info();
    auto bs = (*src)->body_stream();
    if (!bs) return nullptr;
    sc->stream = std::move(*bs);
    sc->tracker = std::make_unique<track::Tracker>(track::TrackerOptions{});
    if (!sc->tracker->prepare(sc->stream)) return nullptr;
    std::map<std::uint64_t, int> seen;
    for (const auto& f : sc->stream.frames) {
      for (const auto& b : f.bodies) ++seen[b.id];
    }
    for (const auto& [id, n] : seen) {
      if (n > seen[sc->main_id]) sc->main_id = id;
    }
    const track::SkeletonModel* sk = sc->tracker->model(sc->main_id);
    if (!sk) return nullptr;
    auto m = anatomy::generate_anatomy(anatomy::BodyParameters{}, anatomy::GenerateOptions{}, *sk);
    if (!m) return nullptr;
    sc->model = std::move(*m);
    anatomy::GenerateOptions light;
    light.detail = anatomy::Detail::Light;
    auto ml = anatomy::generate_anatomy(anatomy::BodyParameters{}, light, *sk);
    if (!ml) return nullptr;
    sc->light = std::move(*ml);
    core::SensorFrame f;
    for (int i = 0; i < kFirst + kKept; ++i) {
      auto got = (*src)->next(f);
      if (!got || !*got) return nullptr;
      const auto tf = sc->tracker->update(sc->stream.frames[i]);
      if (i < kFirst) continue;
      for (const auto& b : tf.bodies) {
        if (b.body.id == sc->main_id) sc->tracked.push_back(b);
      }
      if (sc->tracked.size() != sc->frames.size() + 1) return nullptr;
      sc->frames.push_back(f);
    }
    (void)sc->context->make_current();
    return sc;
  }();
  if (s) (void)s->context->make_current();
  return s.get();
}

std::uint8_t slot_of(const core::SensorFrame& f, std::uint64_t id, const core::Body** raw) {
  for (std::size_t b = 0; b < f.bodies.bodies.size(); ++b) {
    if (f.bodies.bodies[b].id != id) continue;
    *raw = &f.bodies.bodies[b];
    return b < f.body_slot.size() ? f.body_slot[b] : 0;
  }
  *raw = nullptr;
  return 0;
}

/// OpenCV's own worker threads for the benchmark's run: 1 (off, what `anatomirror` sets at
/// start-up) or 0 (OpenCV's default, a thread per core); restored to the default afterwards.
struct OpenCvThreads {
  explicit OpenCvThreads(std::int64_t arg) { cv::setNumThreads(arg == 1 ? 1 : -1); }
  ~OpenCvThreads() { cv::setNumThreads(-1); }
};

void BM_Correct(benchmark::State& state) {
  Scene* s = scene();
  if (!s) return state.SkipWithError("no GL context or scene");
  const OpenCvThreads cv_threads(state.range(0));
  render::RenderSettings settings;
  settings.camera = s->info.colour_camera;
  correct::CorrectionOptions o;
  o.skip_eta = 2.0;  // warp every region: the worst case
  if (state.range(1) == 0) o.end_search_px = 0;
  auto p = correct::OverlayPipeline::create(s->model, settings, s->info.depth_camera, o);
  if (!p) return state.SkipWithError(p.error().message.c_str());
  // The depth-grid layers of each kept frame, rendered once.
  std::vector<std::array<render::ImageRGBA8, anatomy::kRegionCount>> layers;
  render::ImageRGBA8 overlay;
  correct::CorrectionResult result;
  correct::StageTimes times;
  for (std::size_t k = 0; k < s->frames.size(); ++k) {
    const core::Body* raw = nullptr;
    const std::uint8_t slot = slot_of(s->frames[k], s->main_id, &raw);
    const auto X = anatomy::skinning_transforms(s->model, s->tracked[k].pose);
    if (!p->frame(X, core::positions_of(s->tracked[k].body), raw, s->frames[k].depth, s->frames[k].body_index, slot,
                  false, overlay, result, times)) {
      return state.SkipWithError("pipeline frame failed");
    }
    layers.push_back(p->depth_layers());
  }
  correct::Corrector corrector(s->info.depth_camera, correct::region_radii(s->model), o);
  std::array<render::ImageRGBA8, anatomy::kRegionCount> warped;
  std::size_t k = 0;
  long warped_regions = 0, frames = 0;
  for (auto _ : state) {
    const core::Body* raw = nullptr;
    const std::uint8_t slot = slot_of(s->frames[k], s->main_id, &raw);
    correct::CorrectionInput in;
    in.layers = &layers[k];
    in.depth = &s->frames[k].depth;
    in.body_index = &s->frames[k].body_index;
    in.slot = slot;
    in.anatomy_joints = core::positions_of(s->tracked[k].body);
    in.kinect_body = raw;
    if (!corrector.correct(in, result, warped)) return state.SkipWithError("correct failed");
    warped_regions += result.regions_warped;
    ++frames;
    k = (k + 1) % layers.size();
  }
  state.counters["regions_warped"] = static_cast<double>(warped_regions) / std::max(1L, frames);
}
// Args: OpenCV's threads, 1 (off) or 0 (its default); the end search on (1, the default) or off.
BENCHMARK(BM_Correct)->Args({1, 1})->Args({1, 0})->Args({0, 1})->Unit(benchmark::kMillisecond);

void BM_PipelineFrame(benchmark::State& state) {
  Scene* s = scene();
  if (!s) return state.SkipWithError("no GL context or scene");
  const bool correct = state.range(0) != 0;
  const anatomy::AnatomyModel& model = state.range(1) != 0 ? s->model : s->light;
  const OpenCvThreads cv_threads(state.range(2));
  render::RenderSettings settings;
  settings.camera = s->info.colour_camera;
  auto p = correct::OverlayPipeline::create(model, settings, s->info.depth_camera, correct::CorrectionOptions{});
  if (!p) return state.SkipWithError(p.error().message.c_str());
  render::ImageRGBA8 overlay;
  render::ImageRGB8 background, composed;
  correct::CorrectionResult result;
  correct::StageTimes times, sum;
  double track_ms = 0, composite_cpu_ms = 0;
  long frames = 0;
  std::size_t k = 0;
  track::Tracker tracker{track::TrackerOptions{}};
  tracker.set_model(s->main_id, *s->tracker->model(s->main_id));
  for (auto _ : state) {
    const core::SensorFrame& f = s->frames[k];
    const core::Body* raw = nullptr;
    const std::uint8_t slot = slot_of(f, s->main_id, &raw);
    auto t0 = std::chrono::steady_clock::now();
    const auto tf = tracker.update(s->stream.frames[kFirst + k]);
    track_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const track::TrackedBody* tb = tf.bodies.empty() ? &s->tracked[k] : &tf.bodies[0];
    const auto X = anatomy::skinning_transforms(model, tb->pose);
    if (!p->frame(X, core::positions_of(tb->body), raw, f.depth, f.body_index, slot, correct, overlay, result, times)) {
      return state.SkipWithError("pipeline frame failed");
    }
    background.resize(f.colour.width, f.colour.height);
    std::copy(f.colour.rgb.begin(), f.colour.rgb.end(), background.rgb.begin());
    t0 = std::chrono::steady_clock::now();
    if (!render::composite_over(background, overlay, 0.85f, composed)) return state.SkipWithError("composite failed");
    composite_cpu_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    sum.skin_render_ms += times.skin_render_ms;
    sum.correct_ms += times.correct_ms;
    sum.composite_ms += times.composite_ms;
    sum.frame_ms += times.frame_ms;
    ++frames;
    k = (k + 1) % s->frames.size();
  }
  const double n = static_cast<double>(std::max(1L, frames));
  state.counters["track_ms"] = track_ms / n;
  state.counters["skin_render_ms"] = sum.skin_render_ms / n;
  state.counters["correct_ms"] = sum.correct_ms / n;
  state.counters["composite_ms"] = (sum.composite_ms + composite_cpu_ms) / n;
  // The stages overlap (the correction runs beside the colour render): the frame's wall time.
  const double total = (track_ms + sum.frame_ms + composite_cpu_ms) / n;
  state.counters["pipeline_ms"] = total;
  state.counters["pipeline_fps"] = 1000.0 / total;
  state.counters["triangles"] = static_cast<double>(model.triangle_count());
}
// Args: correction off/on, light (0) or standard (1) detail, OpenCV's threads 1 (off, as in
// `anatomirror`) or 0 (its default).
BENCHMARK(BM_PipelineFrame)
    ->Args({0, 1, 1})
    ->Args({1, 1, 1})
    ->Args({0, 0, 1})
    ->Args({1, 0, 1})
    ->Args({1, 1, 0})
    ->Args({1, 0, 0})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(60);

}  // namespace
