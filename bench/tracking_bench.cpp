// Tracking cost per body-frame (paper §3 pipeline), at the sensor's 25 joints and 30 Hz.
// Budget: the issue asks ≤ 50 µs per body-frame on one core; a 30 fps frame has 33 ms.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/synth/kinect_noise.hpp"
#include "anatomirror/synth/scripted_motion.hpp"
#include "anatomirror/track/tracker.hpp"

namespace {

using namespace anatomirror;

// The built-in 8 s scripted motion with the default Kinect noise (seed 1).
const core::BodyStream& noisy_stream() {
  static const core::BodyStream s = [] {
    synth::NoiseOptions o;
    o.seed = 1;
    return synth::add_kinect_noise(synth::scripted_motion().value(), o);
  }();
  return s;
}

void run_tracker(benchmark::State& state, track::TrackerOptions options) {
  const core::BodyStream& s = noisy_stream();
  const track::SkeletonModel model = track::estimate_skeleton_model(s, 1).value();
  track::BodyTracker tracker(options, model);
  size_t i = 0;
  for (auto _ : state) {
    const core::BodyFrame& f = s.frames[i];
    benchmark::DoNotOptimize(tracker.update(f.bodies[0], f.timestamp_us));
    if (++i == s.frames.size()) {
      i = 0;
      tracker.reset();
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("body-frames");
}

void BM_TrackFullPipeline(benchmark::State& state) { run_tracker(state, {}); }
BENCHMARK(BM_TrackFullPipeline)->Unit(benchmark::kMicrosecond);

void BM_TrackPaperOrder(benchmark::State& state) {
  track::TrackerOptions o;
  o.pre_constrain = false;  // paper §3: constrain only after the filter
  run_tracker(state, o);
}
BENCHMARK(BM_TrackPaperOrder)->Unit(benchmark::kMicrosecond);

void BM_KalmanOnly(benchmark::State& state) {
  track::TrackerOptions o;
  o.fixed_lengths = false;
  o.joint_limits = false;
  run_tracker(state, o);
}
BENCHMARK(BM_KalmanOnly)->Unit(benchmark::kMicrosecond);

void BM_SolvePose(benchmark::State& state) {
  const core::BodyStream& s = noisy_stream();
  const track::SkeletonModel model = track::estimate_skeleton_model(s, 1).value();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        track::solve_pose(core::positions_of(s.frames[i].bodies[0]), model, track::default_joint_limits()));
    i = (i + 1) % s.frames.size();
  }
}
BENCHMARK(BM_SolvePose)->Unit(benchmark::kMicrosecond);

void BM_ReadNtuFile(benchmark::State& state) {
  const std::filesystem::path f =
      std::filesystem::path(ANATOMIRROR_SHARED_DATA) / "ntu_skeleton" / "S001C001P001R001A050.skeleton";
  if (!std::filesystem::exists(f)) {
    state.SkipWithError("no shared NTU data");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(io::read_ntu_skeleton(f));
  state.SetLabel("74 frames, 2 bodies");
}
BENCHMARK(BM_ReadNtuFile)->Unit(benchmark::kMillisecond);

}  // namespace
