#pragma once
/// \file
/// Kinect-v2-like tracking noise added to a ground-truth stream (anchors.md §2, the
/// proposed synthetic noise model): per-subject systematic joint offsets, white jitter that
/// depends on the joint and grows with distance, outliers, inferred-joint bursts biased
/// toward the parent, and short left/right swaps. Seeded: the same seed gives the same noise.

#include <cstdint>
#include <vector>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::synth {

struct NoiseOptions {
  std::uint64_t seed = 1;
  double offset_scale = 1.0;          ///< × systematic per-subject offsets (20–60 mm, hips 40–80 mm)
  double jitter_scale = 1.0;          ///< × per-joint white jitter σ at 2 m (spine 3 mm … hand tips 15 mm)
  /// Frame-to-frame correlation ρ of the jitter, in [0, 1): AR(1) per joint and axis with the
  /// same σ. 0: white. The SDK's output is smoothed, so real jitter is correlated.
  double jitter_correlation = 0.0;
  double outlier_rate = 0.02;         ///< fraction of joint-frames replaced by an outlier (±0.1–0.3 m)
  double inferred_burst_rate = 0.01;  ///< per limb-frame chance that a 2–10 frame inferred burst starts
  double inferred_pull = 0.3;         ///< an Inferred joint moves this fraction of the way to its parent
  double swap_rate = 0.003;           ///< per-frame chance that a 1–7 frame left/right swap starts
  /// Treat joints Inferred in the truth as hidden (the virtual Kinect marks the joints the body
  /// hides so): pulled toward the parent with σ × 4, like a burst. Off: they keep their state
  /// and get the ordinary noise.
  bool inferred_in_truth_are_hidden = false;
  Status validate() const;
};

/// What the noise did, for checking detectors against truth.
struct NoiseLog {
  std::vector<bool> swapped;  ///< per frame (main body): left and right were exchanged
  int outliers = 0;
  int inferred = 0;
};

/// `truth` with noise added to every body (see NoiseOptions::inferred_in_truth_are_hidden). Frames, ids and timestamps are kept.
core::BodyStream add_kinect_noise(const core::BodyStream& truth, const NoiseOptions& options,
                                  NoiseLog* log = nullptr);

}  // namespace anatomirror::synth
