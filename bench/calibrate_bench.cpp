// The calibration's stages (paper §2.1, calibrate/calibration.hpp) on a virtual-Kinect
// calibration take (seed 204, 627 frames): finding the poses, the 24 bones' sphere fits, one
// T-pose frame's silhouette (depth grid 512 × 424), the template's torso breadths, and the
// user's anatomy built around the result (light and standard detail), which is the largest
// part of `anatomirror calibrate`. The bar: the whole calibration in 10 s.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/calibrate/anatomy_transfer.hpp"
#include "anatomirror/calibrate/calibration.hpp"
#include "anatomirror/calibrate/skin_registration.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/render/gl_context.hpp"

namespace {

using namespace anatomirror;

kinect::SessionOptions take_options() {
  kinect::SessionOptions o;
  o.seed = 204;
  o.subject.sex = anatomy::Sex::Male;
  o.subject.stature_m = 1.66;
  o.subject.clothing = kinect::Clothing::Tight;
  o.subject.detail = anatomy::Detail::Light;
  o.motions = {synth::MotionSpec{synth::MotionKind::Calibration, {}}};
  return o;
}

struct Take {
  std::unique_ptr<io::FrameSource> source;
  core::BodyStream stream;
  std::uint64_t id = 0;
  calibrate::PoseDetection poses;
  core::SensorFrame tpose_frame;
  std::size_t tpose_body = 0;
};

Take* take() {
  static std::unique_ptr<Take> t = []() -> std::unique_ptr<Take> {
    auto src = kinect::open_session_source(take_options());
    if (!src) {
      std::fprintf(stderr, "calibrate_bench: %s\n", src.error().message.c_str());
      return nullptr;
    }
    auto out = std::make_unique<Take>();
    out->source = std::move(*src);
    auto s = out->source->body_stream();
    if (!s || s->frames.size() <= 100 || s->frames[100].bodies.empty()) return nullptr;
    out->stream = std::move(*s);
    out->id = out->stream.frames[100].bodies.front().id;
    out->poses = calibrate::detect_poses(out->stream, out->id);
    // The middle of the first T-pose hold.
    for (const auto& h : out->poses.holds) {
      if (h.pose != calibrate::CalibrationPose::TPose) continue;
      const std::size_t target = (h.first + h.last) / 2;
      for (std::size_t i = 0; i <= target; ++i) {
        auto more = out->source->next(out->tpose_frame);
        if (!more || !*more) return nullptr;
      }
      return out;
    }
    return nullptr;
  }();
  return t.get();
}

void BM_CalibratePoses(benchmark::State& state) {
  Take* t = take();
  if (!t) return state.SkipWithError("no virtual-Kinect take (GL context?)");
  for (auto _ : state) benchmark::DoNotOptimize(calibrate::detect_poses(t->stream, t->id));
  state.counters["frames"] = static_cast<double>(t->stream.frames.size());
}
BENCHMARK(BM_CalibratePoses)->Unit(benchmark::kMillisecond);

void BM_CalibrateBoneFits(benchmark::State& state) {
  Take* t = take();
  if (!t) return state.SkipWithError("no virtual-Kinect take (GL context?)");
  for (auto _ : state) {
    for (const core::Bone& b : core::bones()) {
      if (core::mirror(b.child) != b.child && core::index(core::mirror(b.child)) < core::index(b.child)) continue;
      benchmark::DoNotOptimize(calibrate::fit_bone(t->stream, t->id, b, {}));
    }
  }
}
BENCHMARK(BM_CalibrateBoneFits)->Unit(benchmark::kMillisecond);

void BM_CalibrateSilhouetteFrame(benchmark::State& state) {
  Take* t = take();
  if (!t) return state.SkipWithError("no virtual-Kinect take (GL context?)");
  const core::SensorFrame& f = t->tpose_frame;
  if (f.bodies.bodies.empty() || f.body_slot.empty()) return state.SkipWithError("no body in the T-pose frame");
  const core::CameraModel cam = t->source->info().depth_camera;
  for (auto _ : state) {
    auto s = calibrate::measure_silhouette(f, f.bodies.bodies[0], f.body_slot[0], cam);
    if (!s) return state.SkipWithError(s.error().message.c_str());
    benchmark::DoNotOptimize(s->height_m);
  }
}
BENCHMARK(BM_CalibrateSilhouetteFrame)->Unit(benchmark::kMicrosecond);

void BM_CalibrateTemplateBreadths(benchmark::State& state) {
  for (auto _ : state) {
    anatomy::BodyParameters b;
    b.stature_m = 1.66;
    anatomy::GenerateOptions go;
    go.detail = anatomy::Detail::Light;
    go.systems = {true, false, false, false};
    go.rig = false;
    auto m = anatomy::generate_anatomy(b, go);
    if (!m) return state.SkipWithError(m.error().message.c_str());
    benchmark::DoNotOptimize(calibrate::torso_breadths(*m));
  }
}
BENCHMARK(BM_CalibrateTemplateBreadths)->Unit(benchmark::kMillisecond);

/// Argument: 0 light, 1 standard detail.
void BM_CalibrateUserAnatomy(benchmark::State& state) {
  anatomy::BodyParameters b;
  b.stature_m = 1.66;
  b.girth = 1.2;
  const track::SkeletonModel s = anatomy::skeleton_for(b);
  anatomy::GenerateOptions go;
  go.detail = state.range(0) == 0 ? anatomy::Detail::Light : anatomy::Detail::Standard;
  for (auto _ : state) {
    auto m = anatomy::generate_anatomy(b, go, s);
    if (!m) return state.SkipWithError(m.error().message.c_str());
    benchmark::DoNotOptimize(m->structures.size());
  }
}
BENCHMARK(BM_CalibrateUserAnatomy)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(2);

/// The skin registration (paper §2.2) of the T-pose frame: the target (point cloud, normals)
/// and the fit (pose, key points, cloud). Argument: 0 light, 1 standard skin.
void BM_CalibrateSkinRegistration(benchmark::State& state) {
  Take* t = take();
  if (!t) return state.SkipWithError("no virtual-Kinect take (GL context?)");
  const core::SensorFrame& f = t->tpose_frame;
  if (f.bodies.bodies.empty() || f.body_slot.empty()) return state.SkipWithError("no body in the T-pose frame");
  const core::CameraModel cam = t->source->info().depth_camera;
  auto sample = calibrate::measure_silhouette(f, f.bodies.bodies[0], f.body_slot[0], cam);
  if (!sample) return state.SkipWithError(sample.error().message.c_str());
  anatomy::BodyParameters b;
  b.sex = anatomy::Sex::Male;
  b.stature_m = 1.66;
  anatomy::GenerateOptions go;
  go.detail = state.range(0) == 0 ? anatomy::Detail::Light : anatomy::Detail::Standard;
  go.systems = {true, false, false, false};
  auto m = anatomy::generate_anatomy(b, go);
  if (!m) return state.SkipWithError(m.error().message.c_str());
  int pairs = 0;
  for (auto _ : state) {
    auto target = calibrate::skin_target(f.depth, f.body_index, f.body_slot[0], cam, f.bodies.bodies[0], sample->key_points);
    if (!target) return state.SkipWithError(target.error().message.c_str());
    auto r = calibrate::register_skin(*m, *target);
    if (!r) return state.SkipWithError(r.error().message.c_str());
    pairs = r->stages.back().cloud_pairs;
  }
  state.counters["skin_vertices"] = static_cast<double>(m->structures.front().mesh.positions.size());
  state.counters["cloud_pairs"] = pairs;
}
BENCHMARK(BM_CalibrateSkinRegistration)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

/// The inner anatomy's transfer (paper §2.3) after the skin grew 3 % about the spine base: the
/// harmonic fields, the elastic bone model, the soft tissue. Argument: 0 light, 1 standard.
void BM_CalibrateAnatomyTransfer(benchmark::State& state) {
  anatomy::BodyParameters b;
  b.stature_m = 1.66;
  anatomy::GenerateOptions go;
  go.detail = state.range(0) == 0 ? anatomy::Detail::Light : anatomy::Detail::Standard;
  auto m = anatomy::generate_anatomy(b, go);
  if (!m) return state.SkipWithError(m.error().message.c_str());
  const Eigen::Vector3f c = m->joints_A[core::index(core::JointId::SpineBase)].cast<float>();
  std::vector<Eigen::Vector3f> skin;
  for (const auto& st : m->structures) {
    if (st.system != anatomy::System::Skin) continue;
    for (const auto& p : st.mesh.positions) skin.push_back(c + 1.03f * (p - c));
  }
  for (auto _ : state) {
    state.PauseTiming();
    anatomy::AnatomyModel copy = *m;
    state.ResumeTiming();
    auto r = calibrate::transfer_anatomy(copy, skin);
    if (!r) return state.SkipWithError(r.error().message.c_str());
    state.counters["grid_unknowns"] = r->grid_unknowns;
  }
}
BENCHMARK(BM_CalibrateAnatomyTransfer)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
