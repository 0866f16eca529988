#pragma once
/// \file
/// Quality figures of a body-tracking stream (one body over time): bone-length stability,
/// jitter, joint-limit violations, and, against ground truth, position error and lag.
/// The report schema that carries them is in docs/formats.md.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "anatomirror/core/body.hpp"
#include "anatomirror/track/joint_limits.hpp"
#include "anatomirror/track/skeleton_model.hpp"

namespace anatomirror::metrics {

/// One body over a stream: entry i is frame i, nullopt where the body is absent.
using BodySeries = std::vector<std::optional<core::Body>>;

/// The series of body `id` in `stream`.
BodySeries series_of(const core::BodyStream& stream, std::uint64_t id);

struct StreamQuality {
  int frames = 0;                   ///< frames where the body is present
  double bone_length_cv_max = 0.0;  ///< largest CV (std/mean) of a bone's length, fraction
  std::string bone_length_cv_max_bone;  ///< that bone's child joint
  double jitter_mm_median = 0.0;    ///< median over joints of the RMS second difference, mm
  /// Robust figures, for comparing streams whose outliers differ (virtual vs real Kinect):
  double bone_length_cv_median = 0.0;  ///< median over the 24 bones of the length CV, fraction
  double jitter_mm_robust = 0.0;    ///< median over joints of the median |second difference|, mm
  double inferred_fraction = 0.0;   ///< Inferred joint samples / present joint samples
  int limit_violations = 0;         ///< joint-frames outside the anatomical limits
  int joint_frames_checked = 0;     ///< joint-frames the limits were checked on
  std::array<int, core::kJointCount> violations_by_joint{};  ///< limit_violations split by joint
};

/// Bone lengths and jitter use joints that are not NotTracked; limits are measured by
/// solving the pose of each frame on `model` without constraining it (track::solve_pose).
StreamQuality measure_quality(const BodySeries& series, const track::SkeletonModel& model,
                              const track::JointLimits& limits = track::default_joint_limits());

struct TruthComparison {
  double position_error_mm_mean = 0.0;  ///< mean joint distance to truth, mm
  double position_error_mm_median = 0.0;
  double position_error_mm_p95 = 0.0;
  double lag_ms = 0.0;  ///< delay of the stream behind truth (offset-free alignment), ms
  int samples = 0;      ///< joint-frames compared
  std::array<double, core::kJointCount> position_error_mm_by_joint{};  ///< mean per joint
};

/// Compares `series` with `truth` frame by frame (same frame indices); `frame_period_s`
/// converts the lag to ms. Lag is the shift in [−10, +20] frames that best aligns the joint
/// positions with each joint's mean removed (offset-free), refined by a parabola through the
/// best three shifts.
TruthComparison compare_to_truth(const BodySeries& series, const BodySeries& truth, double frame_period_s);

}  // namespace anatomirror::metrics
