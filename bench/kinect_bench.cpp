// The virtual Kinect's cost per frame at the real sizes (depth 512 × 424, colour 1920 × 1080)
// with the standard-detail subject: rendering + depth noise + body index, and with the frame
// written to a recording (PNG depth and body index, mp4v colour). The bar: a 10 s
// session (300 frames) at >= 30 frames per second of output. BM_LongSessionMemory plays a
// session of N frames and reports the resident set size after the first 300 and at the end.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/kinect/sensor.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/render/gl_context.hpp"

namespace {

using namespace anatomirror;

render::GlContext* context() {
  static std::unique_ptr<render::GlContext> c = [] {
    auto r = render::GlContext::create_headless();
    return r ? std::move(*r) : std::unique_ptr<render::GlContext>();
  }();
  if (c) (void)c->make_current();
  return c.get();
}

const kinect::Session* session() {
  static std::unique_ptr<kinect::Session> s = []() -> std::unique_ptr<kinect::Session> {
    if (!context()) return nullptr;
    kinect::SessionOptions o;
    o.seed = 1;
    auto r = kinect::plan_session(o);
    if (!r) {
      std::fprintf(stderr, "kinect_bench: %s\n", r.error().message.c_str());
      return nullptr;
    }
    return std::make_unique<kinect::Session>(std::move(*r));
  }();
  return s.get();
}

double rss_mb() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return static_cast<double>(resident) * 4096.0 / (1024.0 * 1024.0);
}

void BM_VirtualKinectCapture(benchmark::State& state) {
  const kinect::Session* s = session();
  if (!s) return state.SkipWithError("no GL context or session");
  kinect::SensorOptions o = s->options.sensor;
  o.colour = state.range(0) != 0;
  auto sensor = kinect::VirtualKinect::create(s->subject, o);
  if (!sensor) return state.SkipWithError(sensor.error().message.c_str());
  core::SensorFrame frame;
  std::size_t k = 0;
  for (auto _ : state) {
    if (auto st = sensor->capture(s->poses.poses[k % s->poses.poses.size()], static_cast<std::int64_t>(k), frame, nullptr); !st) {
      return state.SkipWithError(st.error().message.c_str());
    }
    benchmark::DoNotOptimize(frame.depth.mm.data());
    ++k;
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_VirtualKinectCapture)->ArgName("colour")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

/// A whole 10-second session written as a recording: what `anatomirror synth` does after planning.
void BM_Session10sWritten(benchmark::State& state) {
  const kinect::Session* s = session();
  if (!s) return state.SkipWithError("no GL context or session");
  kinect::Session ten = *s;
  const std::size_t n = std::min<std::size_t>(300, ten.poses.poses.size());
  ten.poses.poses.resize(n);
  ten.poses.motion.resize(n);
  ten.poses.held.resize(n);
  ten.truth.frames.resize(n);
  ten.measured.frames.resize(n);
  ten.hidden.resize(n);
  const std::string dir = "/tmp/anatomirror_bench_session";
  kinect::WriteOptions w;
  w.write_anatomy = false;
  w.write_silhouettes = state.range(0) != 0;
  for (auto _ : state) {
    if (auto st = kinect::write_session(ten, dir, w); !st) return state.SkipWithError(st.error().message.c_str());
  }
  state.counters["frames"] = static_cast<double>(n);
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(n) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Session10sWritten)->ArgName("silhouettes")->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

/// Live playback of the default session over and over for range(0) frames: resident memory
/// after 300 frames and at the end (flat means no growth per frame).
void BM_LongSessionMemory(benchmark::State& state) {
  const kinect::Session* s = session();
  if (!s) return state.SkipWithError("no GL context or session");
  auto sensor = kinect::VirtualKinect::create(s->subject, s->options.sensor);
  if (!sensor) return state.SkipWithError(sensor.error().message.c_str());
  core::SensorFrame frame;
  const auto frames = static_cast<std::size_t>(state.range(0));
  double after_300 = 0;
  for (auto _ : state) {
    for (std::size_t k = 0; k < frames; ++k) {
      if (auto st = sensor->capture(s->poses.poses[k % s->poses.poses.size()], static_cast<std::int64_t>(k), frame, nullptr);
          !st) {
        return state.SkipWithError(st.error().message.c_str());
      }
      if (k + 1 == 300) after_300 = rss_mb();
    }
  }
  state.counters["rss_mb_after_300"] = after_300;
  state.counters["rss_mb_end"] = rss_mb();
  state.counters["frames"] = static_cast<double>(frames);
}
BENCHMARK(BM_LongSessionMemory)->Arg(900)->Arg(9000)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
