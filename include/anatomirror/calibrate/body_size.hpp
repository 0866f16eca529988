#pragma once
/// \file
/// The user's body size (paper §2.1) from what a Kinect gives: the noisy skeleton, the depth
/// image and the body index. Never the ground truth.
///
/// Bone lengths. A Kinect joint sits a few centimetres off the true joint centre, by an offset
/// that changes slowly (anchors.md §2: 20–60 mm, constant per subject and pose class), so the
/// median length of a bone is off by the offsets' difference along the bone. When the bone turns
/// (hanging arm, T-pose, forearm up; thigh hanging and raised), the observed vector
/// v = child − parent traces a sphere of the bone's length L around that difference δ:
/// v_t = L u_t + δ. Fitting the sphere (L and δ, with a weak prior on δ) removes the offset to
/// first order; the median would keep it. Left and right are fitted with one L and their own δ
/// (symmetry averaging, paper §2.1).
///
/// Bones that do not turn during the calibration (the spine, the hip and shoulder girdles, the
/// neck) are not observable this way; they come from the template (anatomy/generate.hpp, the
/// ANSUR proportions) for the user's stature, and the measured stature corrects the vertical
/// chain (trunk, neck and head, legs) by each part's uncertainty (calibration.cpp). The
/// girdles keep the template's widths: the silhouette's hip breadth was measured to be no
/// better for the hip joints (docs/BENCHMARKS.md, "Calibration").
///
/// Frames: camera space D (m, +y up); pixels on the depth grid.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/calibrate/poses.hpp"
#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/track/skeleton_model.hpp"

namespace anatomirror::calibrate {

/// How one bone's length was found.
enum class LengthSource : std::uint8_t {
  SphereFit,  ///< fitted to the turning bone (both sides together)
  Template,   ///< the template for the user's stature (and widths)
  Stature,    ///< the spine: what the stature leaves over the legs, the neck and the head
};
std::string name(LengthSource s);  ///< "sphere_fit", "template", "stature"

struct BoneFit {
  double length_m = 0.0;
  int samples = 0;            ///< frames used (both sides together)
  double residual_mm = 0.0;   ///< RMS of |v - δ| - L over the samples used
  double spread_rad = 0.0;    ///< how far the bone turned: asin √(2nd eigenvalue of the directions' scatter)
  double offset_mm = 0.0;     ///< |δ| fitted (left and right averaged)
  double sd_m = 0.0;          ///< posterior SD of the length (large when the bone did not turn)
  double weight = 0.0;        ///< its weight against the template's length in the result (0..1)
  bool reliable = false;      ///< enough samples and turning
};

struct BoneFitOptions {
  /// Prior on the offset difference δ: zero-mean, this SD per axis, m.
  double offset_prior_sd_m = 0.04;
  /// Residuals beyond this many robust SDs are dropped (outliers, swaps), per iteration.
  double outlier_sigmas = 3.0;
  /// The samples count as this many independent ones against the prior (the Kinect's errors
  /// are correlated over frames).
  double independent_samples = 60.0;
  /// Weight of a sample whose parent joint is Inferred.
  double inferred_weight = 0.25;
  int min_samples = 30;
  /// A bone turned enough to fit when spread_rad is at least this (0.25 rad: e.g. a quarter of
  /// the frames at right angles to the rest).
  double min_spread_rad = 0.25;
};

/// Fits one bone from the frames of `stream` where body `body_id` has its child joint Tracked
/// and its parent Tracked (or Inferred, with less weight), both sides when the bone has a mirror. `use_frame` (may be
/// empty) marks the frames to use; empty: every frame.
BoneFit fit_bone(const core::BodyStream& stream, std::uint64_t body_id, const core::Bone& bone,
                 const std::vector<bool>& use_frame, const BoneFitOptions& options = {});

/// Widths measured on the silhouette: the 18 key points of paper §2.1 (two per link: torso,
/// upper arms, forearms, thighs, shanks) and the torso at three levels.
struct KeyPoint {
  std::string link;                  ///< e.g. "ElbowLeft-WristLeft", "SpineBase-SpineShoulder"
  Eigen::Vector2d uv_a, uv_b;        ///< the two edge points, depth-grid pixels
  Eigen::Vector3d p_a_D, p_b_D;      ///< mapped to camera space with the depth, m
  double width_m = 0.0;
  bool reliable = true;              ///< false when the scan ran into another limb or off the image
};

/// One frame's silhouette measurements.
struct SilhouetteSample {
  double height_m = 0.0;        ///< top of the head to the soles, m (0 when not measurable)
  /// Torso breadths, m (0: not measured): the chest at 70 % of SpineBase → SpineShoulder, the
  /// waist the narrowest over 30–70 %, the hips at the SpineBase.
  double chest_m = 0.0, waist_m = 0.0, hips_m = 0.0;
  std::vector<KeyPoint> key_points;
};

struct SilhouetteOptions {
  /// The edge is where this many consecutive samples along the scan are outside the user
  /// (holes and one-pixel spurs do not end or extend it).
  int edge_run_px = 3;
  /// Depth of an edge point: user pixels on the scan within this distance of the link's depth, m.
  double depth_window_m = 0.15;
};

/// Measures one frame. `body` is the raw skeleton of the user, `slot` their body-index value.
/// Fails when the frame has no depth or body index, or the user touches the image border
/// (half out of view: the height and widths would be cut).
Result<SilhouetteSample> measure_silhouette(const core::SensorFrame& frame, const core::Body& body, std::uint8_t slot,
                                            const core::CameraModel& depth_camera,
                                            const SilhouetteOptions& options = {});

/// Torso breadths of a skin mesh (the template's) at the levels measure_silhouette uses, from
/// the vertices of the torso region: the frontal breadth (x extent) in bands around the
/// heights of the three levels. `joints_A`: the template's joints in its frame A.
struct TorsoBreadths {
  double chest_m = 0.0, waist_m = 0.0, hips_m = 0.0;
};
TorsoBreadths torso_breadths(const anatomy::AnatomyModel& model);

/// What the calibration found: the user's skeleton and generator parameters.
struct BodySize {
  anatomy::BodyParameters body;                        ///< sex, stature, widths, girth
  track::SkeletonModel skeleton;                       ///< the user's bone lengths and rest directions
  std::array<LengthSource, core::kJointCount> source{};  ///< per bone (by child joint)
  std::array<BoneFit, core::kJointCount> fit{};        ///< per bone where fitted
  double stature_m = 0.0;
  double stature_silhouette_m = 0.0;  ///< the silhouette's height (median over held frames)
  double shoulder_width_m = 0.0;      ///< ShoulderLeft–ShoulderRight joint distance
  double hip_width_m = 0.0;           ///< HipLeft–HipRight
  double chest_m = 0.0, waist_m = 0.0, hips_m = 0.0;  ///< silhouette breadths (median), m
  TorsoBreadths template_breadths;    ///< the template's at girth 1, widths 1
  /// Per limb (limb_girth.hpp: upper arm, forearm, thigh, shank), the width across it at the
  /// link's middle in the T-pose (key points, median over frames and both sides), m; 0 when no
  /// frame measured it.
  std::array<double, 4> limb_width_m{};
  std::array<int, 4> limb_width_samples{};
  int silhouette_frames = 0;
  bool sex_estimated = false;
  std::vector<std::string> notes;     ///< what was inferred and why
};

}  // namespace anatomirror::calibrate
