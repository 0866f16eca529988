#pragma once
/// \file
/// Evaluation beside the mirror's pipeline, never inside it: what a frame's result is against
/// a recording's truth (the virtual Kinect's ground_truth.json, or the live session's). The
/// apps attach it; pipeline::MirrorPipeline knows nothing of it.
///
/// Two figures per frame, on the depth grid (px) as the correction works:
/// - how far the regions' joints of the anatomy's 2D skeleton (before the correction) and of
///   the updated 2D skeleton (after, paper §5.3) are from the true joints, projected;
/// - the η of the subject's true anatomy at its true pose (what a perfect tracker and
///   calibration would have), as the virtual Kinect measured it, beside η before.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/correct/corrector.hpp"

namespace anatomirror::metrics {

/// Mean and standard deviation of the finite values added.
struct MeanSd {
  double sum = 0, sum2 = 0;
  long n = 0;
  void add(double x) {
    if (!std::isfinite(x)) return;
    sum += x;
    sum2 += x * x;
    ++n;
  }
  double mean() const { return n ? sum / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN(); }
  double sd() const;  ///< population SD; NaN below two values
};

/// The true anatomy's η of one frame (the virtual Kinect's kinect::TrueAnatomyEta).
struct TrueEta {
  double body_index = std::numeric_limits<double>::quiet_NaN();  ///< against the sensor's body index
  double silhouette = std::numeric_limits<double>::quiet_NaN();  ///< against the noiseless silhouette
  std::array<double, anatomy::kRegionCount> region{};            ///< per region; NaN where nothing drawn
  bool measured() const { return !std::isnan(body_index); }
};

/// One frame against its truth: what observe() adds.
struct FrameTruthError {
  std::optional<double> joints_before_px;  ///< mean over the regions' joints; nullopt: no truth
  std::optional<double> joints_after_px;
  std::optional<double> true_eta;          ///< the true anatomy's η against the body index
};

class TruthObserver {
 public:
  /// `depth_camera`: the recording's, for projecting the true joints. `eta_comparable`: the
  /// systems drawn are those the virtual Kinect measured the true η with (else it is ignored).
  TruthObserver(const core::CameraModel& depth_camera, bool eta_comparable)
      : depth_camera_(depth_camera), eta_comparable_(eta_comparable) {}

  /// One frame the pipeline drew: `result` its correction (`corrected`: the correction ran),
  /// `user` the user's id, `truth` the true bodies of the frame (nullptr: none), `true_eta`
  /// the true anatomy's η of the frame (nullptr: none).
  FrameTruthError observe(const correct::CorrectionResult& result, bool corrected, std::uint64_t user,
                          const core::BodyFrame* truth, const TrueEta* true_eta);

  std::array<MeanSd, anatomy::kRegionCount> region_before, region_after;  ///< joint error, px
  MeanSd all_before, all_after;                                           ///< joint error, px
  MeanSd true_eta, true_eta_silhouette;
  std::array<MeanSd, anatomy::kRegionCount> true_eta_region;

 private:
  core::CameraModel depth_camera_;
  bool eta_comparable_ = true;
};

}  // namespace anatomirror::metrics
