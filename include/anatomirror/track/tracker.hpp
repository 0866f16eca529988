#pragma once
/// \file
/// The enhanced body-tracking pipeline of paper §3, Fig. 9, per body:
///   measured Body → repair left/right swaps → [skeleton + limits, beyond the paper]
///   → filter joint positions (Kalman)
///   → hierarchical skeleton with fixed bone lengths, orientations recomputed from the filtered
///     positions (§3.1) → anatomical joint constraints (§3.2) → tracked Body + Pose.
/// `Tracker` runs one `BodyTracker` per body id and says which body is the main one.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string_view>
#include <vector>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/track/filters.hpp"
#include "anatomirror/track/joint_limits.hpp"
#include "anatomirror/track/pose.hpp"
#include "anatomirror/track/skeleton_model.hpp"

namespace anatomirror::track {

/// Left/right swap repair: a limb's left and right joints are exchanged when that explains
/// the measurement much better than keeping them, judged against the filter's prediction.
struct SwapRepairOptions {
  bool enabled = true;
  double max_cost_ratio = 0.25;  ///< swap when cost(swapped) < ratio · cost(kept)
  double min_error_m = 0.06;     ///< … and the kept assignment is off by more than this (RMS)
  Status validate() const;
};

/// What swap repair did to one measurement.
struct SwapRepair {
  bool arms = false;  ///< arm joints exchanged
  bool legs = false;  ///< leg joints exchanged
  bool flip() const { return arms && legs; }  ///< the whole body was mirrored
};

/// Exchanges left and right joints of `measured` in place where that fits `predicted`
/// (m, camera space) much better; returns what was exchanged.
SwapRepair repair_swaps(core::Body& measured, const core::JointPositions& predicted,
                        const SwapRepairOptions& options);

struct TrackerOptions {
  FilterOptions filter;
  bool fixed_lengths = true;  ///< hierarchical skeleton with fixed bone lengths (§3.1)
  bool joint_limits = true;   ///< anatomical constraints (§3.2); needs fixed_lengths
  /// Also constrain the measurement before the filter (beyond §3). Off by default: on the CMU
  /// clips with Kinect noise it adds joint error (47.3 against 48.0 mm, scripts/tracker_table.py),
  /// because the hard limits and fixed lengths then act on every noisy measurement.
  bool pre_constrain = false;
  /// A Tracked joint whose bones to its parent and to all its children are off their model
  /// length by more than max(tolerance, fraction × length) is demoted to Inferred (0: off).
  double outlier_bone_tolerance_m = 0.05;
  double outlier_bone_fraction = 0.25;
  SwapRepairOptions swaps;
  PoseSolveOptions pose;
  double max_gap_s = 0.5;     ///< a body unseen for longer restarts its filter
  /// Live use (Tracker::update without prepare): a new body's skeleton is estimated from its
  /// first this many frames (1 s at 30 Hz), which are then replayed; 0 drops unknown bodies.
  int online_warmup_frames = 30;
  Status validate() const;
};

/// What the tracker met in one body's measurement and what it did about it: the stream
/// faults of docs/RELIABILITY.md ("Stream faults"). A degraded frame is data, not an error:
/// the body is still output, and this says how far to trust it.
struct TrackStatus {
  /// How this frame follows the body's previous one (timestamps, TrackerOptions::max_gap_s).
  enum class Continuity : std::uint8_t {
    Continued,      ///< the track goes on, `dt_us` after the previous frame (dropped frames: a larger dt_us)
    Started,        ///< the body's first frame (or first after reset()): its filter starts here
    AfterGap,       ///< unseen for more than max_gap_s: filter restarted, skeleton model kept
    TimeBackwards,  ///< timestamp before the previous frame's (or equal, with other data): filter
                    ///< restarted, skeleton model kept
    Repeated,       ///< the previous frame again (same timestamp, same joints): its output
                    ///< repeated, the filter not updated a second time
    NoMeasurement,  ///< no joint Tracked or Inferred with a finite position: the previous output
                    ///< repeated (Tracker skips such bodies instead, SkippedBody::NoJoints)
  };
  Continuity continuity = Continuity::Started;
  std::int64_t dt_us = 0;  ///< µs since the body's previous frame (0 when Started)
  int non_finite = 0;      ///< joints measured with a NaN or infinite position: taken as NotTracked
  int not_tracked = 0;     ///< joints NotTracked (non_finite included): predicted by the filter
  int inferred = 0;        ///< joints measured Inferred: trusted less by the filter
  /// The filter (re)started in this frame.
  bool restarted() const {
    return continuity == Continuity::Started || continuity == Continuity::AfterGap ||
           continuity == Continuity::TimeBackwards;
  }
};
/// "continued", "started", "after_gap", "time_backwards", "repeated", "no_measurement".
std::string_view continuity_name(TrackStatus::Continuity c);

/// One body's tracked state for one frame.
struct TrackedBody {
  core::Body body;          ///< tracked joints: positions (m, D), segment orientations q_DJ
  Pose pose;                ///< the constrained pose (when fixed_lengths)
  int violations_in = 0;    ///< joints outside their limits before the constraint
  int outliers = 0;         ///< joints demoted to Inferred by the bone-length test
  SwapRepair swap;
  TrackStatus status;       ///< stream faults met in this frame (gaps, repeats, NaN joints, …)
};

/// The §3 pipeline for one body with a fixed skeleton model.
class BodyTracker {
 public:
  BodyTracker(const TrackerOptions& options, const SkeletonModel& model,
              const JointLimits& limits = default_joint_limits());
  /// Tracks one measurement taken at `timestamp_us`. Never fails: joints with non-finite
  /// positions count as NotTracked, and timestamp faults restart the filter or repeat the
  /// previous output; `TrackedBody::status` says which.
  TrackedBody update(const core::Body& measured, std::int64_t timestamp_us);
  void reset();

  const SkeletonModel& model() const { return model_; }
  /// Demotes joints that broke away from their bones (see TrackerOptions); returns how many.
  int demote_bone_outliers(core::Body& body) const;
  int swap_events() const { return swap_events_; }
  int flip_events() const { return flip_events_; }
  int swapped_frames() const { return swapped_frames_; }
  int rejected_measurements() const { return filter_->rejected() + rejected_before_reset_; }
  /// Joint measurements demoted to Inferred by the bone-length outlier test so far.
  int demoted_measurements() const { return demoted_; }

 private:
  TrackerOptions options_;
  SkeletonModel model_;
  const JointLimits& limits_;
  std::unique_ptr<PositionFilter> filter_;
  std::optional<std::int64_t> last_us_;
  bool was_swapped_ = false;
  std::array<double, core::kJointCount> last_twists_{};  // deg, hysteresis for the twist choice
  bool has_twists_ = false;
  std::array<double, core::kJointCount> pre_twists_{};
  bool has_pre_twists_ = false;
  bool filter_primed_ = false;
  std::optional<TrackedBody> last_out_;  // for Repeated and NoMeasurement frames
  core::Body last_measured_;             // sanitised, to tell a repeated frame from a clock fault
  int swap_events_ = 0, flip_events_ = 0, swapped_frames_ = 0, rejected_before_reset_ = 0, demoted_ = 0;

  TrackedBody track(core::Body measured, double dt_s);  // the §3 pipeline on a sanitised measurement
};

/// A body of an input frame that has no output in that frame, and why.
struct SkippedBody {
  enum class Reason : std::uint8_t {
    NoJoints,     ///< no joint Tracked or Inferred with a finite position (e.g. all NotTracked)
    WarmingUp,    ///< no skeleton model yet: its frames are collected for one (live, or too few
                  ///< usable frames for prepare)
    NoModel,      ///< no skeleton model and live warm-up off (online_warmup_frames = 0)
    DuplicateId,  ///< an earlier body of the same frame has this id: ignored
  };
  std::uint64_t id = 0;
  Reason reason = Reason::NoJoints;
};
/// "no_joints", "warming_up", "no_model", "duplicate_id".
std::string_view skip_reason_name(SkippedBody::Reason r);

/// One frame of tracked bodies. Every body of the input frame is in `bodies` (with its
/// TrackStatus) or in `skipped` (with the reason); both empty: nobody in view.
struct TrackedFrame {
  std::int64_t timestamp_us = 0;
  std::vector<TrackedBody> bodies;
  std::vector<SkippedBody> skipped;
};

/// Tracks every body of a stream. Each body id gets its own skeleton model: given, estimated
/// from the whole stream before tracking (prepare, offline), or from its first frames (live).
class Tracker {
 public:
  explicit Tracker(const TrackerOptions& options, const JointLimits& limits = default_joint_limits());
  /// Uses `model` for body `id` instead of an estimate.
  void set_model(std::uint64_t id, const SkeletonModel& model);
  /// Tracks body `id` with `model` from its next frame on (a calibration finished in the
  /// session): its filter restarts there; frames already tracked are unchanged.
  void replace_model(std::uint64_t id, const SkeletonModel& model);
  /// Estimates a model for every body id in `stream` that has none yet, and detects bodies
  /// labelled mirror-wise for the whole take (back to the sensor). Bodies with too few
  /// frames are left out (their frames are passed through untracked) and listed in the error
  /// only if no body at all can be tracked.
  Status prepare(const core::BodyStream& stream);
  /// Tracks one frame; never fails, whatever the stream does (docs/RELIABILITY.md, "Stream
  /// faults"). A body without a model (live use) appears in the output once its warm-up is
  /// complete (TrackerOptions::online_warmup_frames); until then, and for a body without a
  /// usable joint, it is listed in TrackedFrame::skipped with the reason. Bodies found
  /// back-facing have their left and right labels exchanged first.
  TrackedFrame update(const core::BodyFrame& frame);

  /// The body seen in most frames (ties: the lower id); nullopt before any. Counted are the
  /// frames a body was tracked in so far (live warm-up frames included; not frames where it
  /// was skipped, e.g. with no joints), whether or not it is still in view: a
  /// second person who enters and leaves does not take over, but one who stays in view
  /// longer than the user does; a user who comes back under a new id starts from zero.
  std::optional<std::uint64_t> main_body() const;
  const std::map<std::uint64_t, BodyTracker>& bodies() const { return trackers_; }
  const std::map<std::uint64_t, int>& frames_seen() const { return frames_seen_; }
  /// The skeleton model body `id` is tracked with (prepare's estimate, set_model's, or the live
  /// warm-up's); nullptr when it has none yet.
  const SkeletonModel* model(std::uint64_t id) const {
    auto m = models_.find(id);
    return m == models_.end() ? nullptr : &m->second;
  }
  /// Bodies whose labels prepare() found mirrored for the whole take (whole-body flips).
  bool back_facing(std::uint64_t id) const { return back_facing_.count(id) > 0; }
  /// The model estimated from the labels as measured (for measuring the raw stream); the
  /// tracking model unless the body is back-facing. nullptr for an unknown id.
  const SkeletonModel* model_as_given(std::uint64_t id) const {
    auto it = models_as_given_.find(id);
    if (it != models_as_given_.end()) return &it->second;
    auto m = models_.find(id);
    return m == models_.end() ? nullptr : &m->second;
  }

 private:
  TrackerOptions options_;
  const JointLimits& limits_;
  std::map<std::uint64_t, SkeletonModel> models_;
  std::map<std::uint64_t, BodyTracker> trackers_;
  std::map<std::uint64_t, int> frames_seen_;
  std::set<std::uint64_t> back_facing_;
  std::map<std::uint64_t, SkeletonModel> models_as_given_;
  std::map<std::uint64_t, core::BodyStream> warmup_;  // live: first frames of bodies without a model

  Status prepare_body(const core::BodyStream& stream, std::uint64_t id);
};

/// The body with left and right joint labels exchanged.
core::Body mirrored_labels(const core::Body& body);

}  // namespace anatomirror::track
