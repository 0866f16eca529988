#pragma once
/// \file
/// Joint-position filters behind one interface (paper §3, Fig. 9: Kalman filtering of joint
/// positions), with the baselines users compare against: no filter, the Kinect SDK Holt
/// double-exponential filter and its presets, and the One Euro filter.
/// All are stateful per joint, aware of tracking state, and work in m and s.

#include <array>
#include <memory>
#include <string>
#include <string_view>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::track {

/// Constant-velocity Kalman filter per joint (state: position, velocity; isotropic).
struct KalmanOptions {
  double accel_scale = 1.0;           ///< × per-joint white-acceleration σ (1–6 m/s² by joint group);
                                      ///< presets: smooth 0.3, balanced 1 (default: least joint error
                                      ///< against the truth over the CMU clips with Kinect noise,
                                      ///< scripts/tracker_table.py), responsive 4
  double noise_scale = 1.0;           ///< × per-joint measurement σ at 2 m (3–15 mm by joint group)
  double inferred_noise_factor = 4.0; ///< Inferred joints: measurement σ × this (anchors §2: ×3–5)
  double gate_chi2 = 16.27;           ///< a measurement whose squared Mahalanobis distance exceeds
                                      ///< this (χ², 3 DOF, p = 0.001) counts as if at the gate:
                                      ///< outliers (anchors §2) barely move the estimate; two
                                      ///< such in a row in the same direction are a manoeuvre
  double adapt_rate = 0.0;           ///< measurement noise learnt from the innovations at this
                                      ///< rate per frame (0: the fixed model σ only)
  double lead_s = 0.0;                ///< output the state this far ahead (s): latency compensation
  Status validate() const;
};

/// Kinect SDK `TransformSmoothParameters` (anchors.md §3), applied as in the SDK sample
/// (jitter radius, max deviation radius doubled for inferred joints).
struct HoltOptions {
  double smoothing = 0.5;
  double correction = 0.5;
  double prediction = 0.5;
  double jitter_radius_m = 0.05;
  double max_deviation_radius_m = 0.04;
  /// Presets by name: "default", "smoothed", "very-smooth", "v2-port". nullopt-like error if unknown.
  static Result<HoltOptions> preset(std::string_view name);
  Status validate() const;
};

/// One Euro filter (Casiez et al., CHI 2012): cutoff f_c = f_min + β·|ẋ|.
struct OneEuroOptions {
  double min_cutoff_hz = 1.0;
  double beta = 0.0;  ///< s/m: cutoff rises by β Hz per m/s of speed
  double d_cutoff_hz = 1.0;
  Status validate() const;
};

enum class FilterKind { None, Kalman, Holt, OneEuro };
std::string_view filter_name(FilterKind kind);
Result<FilterKind> filter_from_name(std::string_view name);

struct FilterOptions {
  FilterKind kind = FilterKind::Kalman;
  KalmanOptions kalman;
  HoltOptions holt;
  OneEuroOptions one_euro{4.0, 16.0, 1.0};  ///< the best of a sweep on the BVH benchmark (docs/BENCHMARKS.md)
  Status validate() const;
};

/// A filter over the 25 joint positions of one body.
class PositionFilter {
 public:
  virtual ~PositionFilter() = default;
  /// Filters one measurement taken `dt_s` after the previous one (ignored on the first).
  /// Joints that are NotTracked are predicted; the output marks them Inferred once the filter
  /// has seen them. Orientations are passed through.
  virtual core::Body update(const core::Body& measured, double dt_s) = 0;
  /// Predicted positions `dt_s` after the last update (for swap detection); the last output
  /// where a filter has no model of motion.
  virtual core::JointPositions predict(double dt_s) const = 0;
  /// Forgets all state (next update starts afresh).
  virtual void reset() = 0;
  /// Measurements gated as outliers so far (Kalman; 0 for the others).
  virtual int rejected() const { return 0; }
};

std::unique_ptr<PositionFilter> make_filter(const FilterOptions& options);

/// Per-joint measurement σ (m) of Kinect v2 at distance z_m (anchors.md §2 jitter model:
/// σ at 2 m by joint group, growing ∝ z² beyond 3 m).
double kinect_joint_sigma_m(core::JointId j, double z_m);

}  // namespace anatomirror::track
