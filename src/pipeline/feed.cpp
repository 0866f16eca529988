#include "anatomirror/pipeline/feed.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

namespace anatomirror::pipeline {

Status FeedOptions::validate() const {
  if (!(speed > 0 && speed <= 16)) return make_error("speed ", speed, " is outside (0, 16]");
  if (max_frames < 0) return make_error("max_frames ", max_frames, " is negative");
  return {};
}

LatencySummary summarise_latency(std::vector<double> v) {
  LatencySummary s;
  s.frames = static_cast<std::int64_t>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {  // nearest rank
    const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::clamp<std::size_t>(k, 1, v.size()) - 1];
  };
  s.p50_ms = rank(0.50);
  s.p95_ms = rank(0.95);
  s.max_ms = v.back();
  return s;
}

struct Feed::Impl {
  io::FrameSource* source = nullptr;
  FeedOptions options;
  bool threaded = false;
  std::int64_t read = 0, dropped = 0;
  std::vector<double> latencies;
  Clock::time_point arrival, start;
  std::optional<std::int64_t> t0_us;  // the first frame's timestamp
  double period_us = 1e6 / 30.0;

  // The reader thread's mailbox (real time, not thread-bound).
  std::mutex mutex;
  std::condition_variable cv;
  core::SensorFrame box, spare;
  bool box_full = false, ended = false, stop = false;
  Clock::time_point box_arrival;
  std::optional<Error> error;
  std::thread reader;

  bool at_limit() const { return options.max_frames > 0 && read >= options.max_frames; }

  /// When frame `ts_us` arrives on the sensor's clock.
  Clock::time_point due(std::int64_t ts_us) {
    if (!t0_us) t0_us = ts_us, start = Clock::now();
    const double dt_us = static_cast<double>(ts_us - *t0_us) / options.speed;
    return start + std::chrono::microseconds(static_cast<std::int64_t>(std::max(0.0, dt_us)));
  }

  void read_loop() {
    core::SensorFrame f;
    while (true) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (stop) return;
        if (at_limit()) break;
      }
      auto got = source->next(f);
      if (!got || !*got) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!got) error = got.error();
        break;
      }
      const Clock::time_point when = due(f.bodies.timestamp_us);
      {
        // Wait for its arrival time (or to be stopped).
        std::unique_lock<std::mutex> lock(mutex);
        cv.wait_until(lock, when, [&] { return stop; });
        if (stop) return;
        ++read;
        if (box_full) ++dropped;  // the pipeline did not take the previous one in time
        std::swap(box, f);
        box_full = true;
        box_arrival = std::max(when, Clock::now());
      }
      cv.notify_all();
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      ended = true;
    }
    cv.notify_all();
  }

  Result<bool> next_threaded(core::SensorFrame& frame) {
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait(lock, [&] { return box_full || ended; });
    if (!box_full) {
      if (error) return *error;
      return false;
    }
    std::swap(frame, box);
    box_full = false;
    arrival = box_arrival;
    return true;
  }

  Result<bool> next_inline(core::SensorFrame& frame) {
    while (true) {
      if (at_limit()) return false;
      auto got = source->next(frame);
      if (!got) return got.error();
      if (!*got) return false;
      ++read;
      if (!options.realtime) {
        arrival = Clock::now();
        return true;
      }
      const Clock::time_point when = due(frame.bodies.timestamp_us);
      const auto now = Clock::now();
      if (now < when) {
        std::this_thread::sleep_until(when);
        arrival = when;
        return true;
      }
      // Late: a newer frame has arrived meanwhile if more than a period has passed.
      const double late_us = std::chrono::duration<double, std::micro>(now - when).count();
      if (late_us > period_us / options.speed) {
        ++dropped;
        continue;
      }
      arrival = when;
      return true;
    }
  }
};

Feed::Feed(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Feed::~Feed() {
  if (impl_->reader.joinable()) {
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->stop = true;
    }
    impl_->cv.notify_all();
    impl_->reader.join();
  }
}

Result<std::unique_ptr<Feed>> Feed::create(io::FrameSource& source, const FeedOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  auto impl = std::make_unique<Impl>();
  impl->source = &source;
  impl->options = options;
  impl->options.realtime = options.realtime || source.info().live;
  if (source.info().nominal_fps > 0) impl->period_us = 1e6 / source.info().nominal_fps;
  impl->threaded = impl->options.realtime && !source.info().thread_bound;
  std::unique_ptr<Feed> feed(new Feed(std::move(impl)));
  if (feed->impl_->threaded) feed->impl_->reader = std::thread([f = feed->impl_.get()] { f->read_loop(); });
  return feed;
}

Result<bool> Feed::next(core::SensorFrame& frame) {
  return impl_->threaded ? impl_->next_threaded(frame) : impl_->next_inline(frame);
}

void Feed::done() {
  impl_->latencies.push_back(std::chrono::duration<double, std::milli>(Clock::now() - impl_->arrival).count());
}

Clock::time_point Feed::arrival() const { return impl_->arrival; }
std::int64_t Feed::frames_read() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->read;
}
std::int64_t Feed::frames_dropped() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->dropped;
}
const std::vector<double>& Feed::latencies_ms() const { return impl_->latencies; }
bool Feed::realtime() const { return impl_->options.realtime; }

}  // namespace anatomirror::pipeline
