#pragma once
/// \file
/// A built-in ground-truth skeleton sequence the project generates itself: a person of a
/// given stature (segment lengths from anthropometric ratios, anchors.md §5) standing in
/// front of the sensor and performing a scripted motion (arm raises, elbow flexion, a squat,
/// a turn). Used by `make demo` and tests until the virtual Kinect exists.

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::synth {

struct ScriptedMotionOptions {
  double duration_s = 8.0;
  double fps = 30.0;
  double stature_m = 1.75;
  double distance_m = 2.5;       ///< subject's distance from the sensor
  double sensor_height_m = 0.6;  ///< sensor above the floor
  Status validate() const;
};

/// The noiseless sequence: one body (id 1), all joints Tracked, fixed bone lengths.
Result<core::BodyStream> scripted_motion(const ScriptedMotionOptions& options = {});

}  // namespace anatomirror::synth
