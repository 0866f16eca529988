#pragma once
/// \file
/// How frames reach the mirror from a source: as fast as the pipeline takes them (offline:
/// every frame, in order), or in real time (the source played at its own timestamps, as the
/// sensor delivered it). In real time a frame that the pipeline is too busy to take before the
/// next one arrives is dropped, never queued: the mirror always shows the newest frame.
///
/// Real time uses a reader thread that decodes the next frame while the pipeline works on
/// the current one and hands it over at its arrival time (a one-frame mailbox: a newer frame
/// replaces an untaken one, which counts as dropped). A source whose frames must be read on
/// the opening thread (io::SourceInfo::thread_bound: the virtual Kinect renders with GL) is
/// read on the caller's thread instead: a frame that is already more than one frame period
/// late when read is dropped.
///
/// Latency is measured from a frame's arrival (when the sensor would have delivered it) to
/// the moment the caller reports the frame done (Feed::done).
#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/io/frame_source.hpp"

namespace anatomirror::pipeline {

using Clock = std::chrono::steady_clock;

struct FeedOptions {
  bool realtime = false;  ///< at the source's timestamps, dropping frames the pipeline cannot take
  double speed = 1.0;     ///< real time only: timestamps divided by this, (0, 16]
  std::int64_t max_frames = 0;  ///< frames read from the source at most (0: all)
  Status validate() const;
};

/// Latency percentiles, ms (nearest rank).
struct LatencySummary {
  std::int64_t frames = 0;
  double p50_ms = 0, p95_ms = 0, max_ms = 0;
};
LatencySummary summarise_latency(std::vector<double> latencies_ms);

class Feed {
 public:
  /// `source` must outlive the feed and not be used by anyone else meanwhile.
  static Result<std::unique_ptr<Feed>> create(io::FrameSource& source, const FeedOptions& options);
  ~Feed();
  Feed(const Feed&) = delete;
  Feed& operator=(const Feed&) = delete;

  /// The next frame to process into `frame` (storage reused): true; false when the source has
  /// ended (or max_frames were read). An error is the source's (naming the file and frame);
  /// the frames given before it stay valid.
  Result<bool> next(core::SensorFrame& frame);
  /// The frame last given by next() is done (its image composited): records its latency.
  void done();
  /// Arrival of the frame last given by next().
  Clock::time_point arrival() const;
  std::int64_t frames_read() const;    ///< from the source
  std::int64_t frames_dropped() const; ///< read but never given out (real time only)
  const std::vector<double>& latencies_ms() const;
  bool realtime() const;

  struct Impl;

 private:
  explicit Feed(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace anatomirror::pipeline
