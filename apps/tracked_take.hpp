#pragma once
// The first step `render` and the model view of `view` share: read a recording (or the
// built-in motion), track every frame (paper §3; causal unless asked otherwise) and name the
// main body.
#include <cstdint>
#include <string>
#include <unistd.h>
#include <vector>

#include "anatomirror/core/result.hpp"
#include <map>
#include <optional>
#include <memory>

#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/io/mkv.hpp"
#include "anatomirror/io/ntu.hpp"
#include "anatomirror/io/readers.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/synth/scripted_motion.hpp"
#include "anatomirror/track/tracker.hpp"
#include "progress.hpp"

namespace anatomirror::apps {

/// Opens any input as a FrameSource: a recording folder, a skeleton file, "builtin[:…]" (the
/// virtual Kinect, kinect/session.hpp) or "scripted" (the GL-free scripted skeleton motion).
/// `bodies`: a body-tracking JSON for an Azure Kinect / Femto .mkv (io/mkv.hpp); empty: found
/// beside it, or none. `colour`: an NTU file's RGB video (io/ntu.hpp); empty: `<name>_rgb.avi`
/// beside it, or none.
inline Result<std::unique_ptr<io::FrameSource>> open_input(const std::string& input, const std::string& bodies = {},
                                                           const std::string& colour = {}) {
  if (!colour.empty()) {
    if (std::filesystem::path(input).extension() != ".skeleton") {
      return make_error("--colour ", colour, ": a colour video goes with an NTU .skeleton file, not ", input);
    }
    return io::open_ntu_with_video(input, colour);
  }
  if (!bodies.empty()) return io::open_source(input, bodies);
  if (input == "scripted") {
    auto s = synth::scripted_motion();
    if (!s) return s.error();
    return io::body_stream_source(std::move(*s));
  }
  return kinect::open_any_source(input);
}

/// Every body frame of a source, without decoding its images where it can.
inline Result<core::BodyStream> bodies_of(io::FrameSource& source) {
  if (auto b = source.body_stream()) return std::move(*b);
  return io::read_bodies(source);
}

/// Frames each body id appears in.
inline std::map<std::uint64_t, int> frames_per_body(const core::BodyStream& stream) {
  std::map<std::uint64_t, int> seen;
  for (const auto& f : stream.frames) {
    for (const auto& b : f.bodies) ++seen[b.id];
  }
  return seen;
}

/// The body seen in most frames (ties: the lower id), the user (docs/RELIABILITY.md, "Two
/// bodies"); nullopt for a stream with nobody in it.
inline std::optional<std::uint64_t> most_seen_body(const core::BodyStream& stream) {
  std::optional<std::uint64_t> user;
  int most = 0;
  for (const auto& [id, count] : frames_per_body(stream)) {
    if (count > most) user = id, most = count;
  }
  return user;
}

struct TrackedTake {
  std::unique_ptr<io::FrameSource> source;  ///< the input, for its images
  core::BodyStream input;
  std::vector<track::TrackedFrame> frames;  ///< one per input frame
  std::uint64_t main_id = 0;
  track::SkeletonModel skeleton;  ///< the main body's
  /// The main body in frame i, or nullptr where it was not tracked.
  const track::TrackedBody* main_body(std::size_t i) const {
    for (const auto& b : frames[i].bodies) {
      if (b.body.id == main_id) return &b;
    }
    return nullptr;
  }
};

/// `source`: the input (see open_input). At most `max_frames` frames (0: all).
/// A progress bar unless `quiet` (and only on a terminal or for long takes).
/// `user_skeleton` (may be null): the user's calibrated skeleton, tracked with for every body
/// (paper §3.1's fixed bone lengths) instead of an estimate.
/// Causal by default: each body's skeleton is estimated online from its first frames, as the
/// live mirror does (track::TrackerOptions::online_warmup_frames), so a frame's tracked
/// skeleton never depends on later frames. `offline`: the skeletons are estimated from the
/// whole take first (Tracker::prepare), an explicit choice of the caller.
inline Result<TrackedTake> track_take(std::unique_ptr<io::FrameSource> source, const track::TrackerOptions& options,
                                      int max_frames = 0, bool quiet = true,
                                      const track::SkeletonModel* user_skeleton = nullptr, bool offline = false) {
  Result<core::BodyStream> loaded = bodies_of(*source);
  if (!loaded) return loaded.error();
  TrackedTake t;
  t.source = std::move(source);
  t.input = std::move(*loaded);
  if (max_frames > 0 && t.input.frames.size() > static_cast<std::size_t>(max_frames)) {
    t.input.frames.resize(static_cast<std::size_t>(max_frames));
  }
  if (t.input.frames.empty()) return make_error(t.input.source, ": no frames");
  track::Tracker tracker(options);
  if (offline) {
    if (const auto user = most_seen_body(t.input); user && user_skeleton) tracker.set_model(*user, *user_skeleton);
    if (auto s = tracker.prepare(t.input); !s) return s.error();
  }
  const std::size_t n = t.input.frames.size();
  const bool show = !quiet && (isatty(STDERR_FILENO) || n > 300);
  t.frames.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (user_skeleton != nullptr && !offline) {
      for (const core::Body& b : t.input.frames[i].bodies) {
        if (tracker.model(b.id) == nullptr) tracker.set_model(b.id, *user_skeleton);
      }
    }
    t.frames.push_back(tracker.update(t.input.frames[i]));
    if (i % 50 == 0 || i + 1 == n) progress("tracking ", i, n, show);
  }
  const auto main_id = tracker.main_body();
  if (!main_id) return make_error(t.input.source, ": no body could be tracked");
  t.main_id = *main_id;
  t.skeleton = tracker.bodies().at(*main_id).model();
  return t;
}

inline Result<TrackedTake> track_take(const std::string& input, const track::TrackerOptions& options,
                                      int max_frames = 0, bool quiet = true,
                                      const track::SkeletonModel* user_skeleton = nullptr, bool offline = false) {
  auto source = open_input(input);
  if (!source) return source.error();
  return track_take(std::move(*source), options, max_frames, quiet, user_skeleton, offline);
}

}  // namespace anatomirror::apps
