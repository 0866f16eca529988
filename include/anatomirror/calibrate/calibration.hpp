#pragma once
/// \file
/// The calibration of paper §2.1 over a recording: find the calibration poses, fit the bones,
/// measure the silhouette in the T-pose, and combine them with the template into the user's
/// body size (body_size.hpp). The user-specific anatomy is then the generic model built around
/// that skeleton and those widths (anatomy/generate.hpp).

#include <functional>
#include <optional>
#include <string>

#include "anatomirror/calibrate/body_size.hpp"
#include "anatomirror/calibrate/limb_girth.hpp"
#include "anatomirror/calibrate/poses.hpp"
#include "anatomirror/io/frame_source.hpp"

namespace anatomirror::calibrate {

struct CalibrationOptions {
  std::optional<anatomy::Sex> sex;  ///< the template's sex; estimated from the widths when absent
  PoseOptions poses;
  BoneFitOptions bones;
  SilhouetteOptions silhouette;
  /// Between-person spread of a bone's length at a given stature (anchors.md §5: 3–7 %): how
  /// much the template's length is trusted against a fitted one.
  double template_cv = 0.04;
  /// The same for the trunk (ANSUR II suprasternale–trochanterion: 0.015 / 0.306 ≈ 5 %).
  double trunk_cv = 0.05;
  /// SD of the silhouette's stature, as a fraction of it (±1 px at 2.5 m, the hair and soles).
  double stature_sd_fraction = 0.004;
  /// What the clothes add to the silhouette on each side, m: the shirt at the waist, the
  /// trousers at the hips (clothing_allowance() gives the presets).
  double shirt_allowance_m = 0.010, trousers_allowance_m = 0.014;
  /// Limbs whose thickness fit_limbs takes from the silhouette (upper arm, forearm, thigh,
  /// shank). Only the forearm by default: bare and seen clean across in the T-pose. Measured on
  /// virtual subjects (docs/BENCHMARKS.md), the upper arm's T-pose width includes the deltoid
  /// and the fold of the raised shoulder and made it worse; the legs are under the trousers
  /// (better when they are tight or normal, worse when loose: `calibrate --fit-limbs auto`).
  std::array<bool, kLimbCount> fit_limb{false, true, false, false};
  /// Fail when a calibration pose is missing (otherwise only noted).
  bool require_poses = true;
};

/// Per-side allowance (shirt, trousers) for "tight", "normal" or "loose" clothing, m; nullopt
/// for another name. Typical garment thicknesses: a T-shirt and jeans about 1 cm, loose
/// clothes 3–4 cm, tight sportswear a few mm.
std::optional<std::pair<double, double>> clothing_allowance(const std::string& clothing);

/// Stage name and fraction done (0..1), for a progress display.
using StageProgress = std::function<void(const std::string& stage, double fraction)>;

struct Calibration {
  PoseDetection poses;
  BodySize size;
  std::uint64_t body_id = 0;
  /// The middle frame of the longest T-pose hold and its measurements (for the report).
  std::size_t key_frame = 0;
  SilhouetteSample key_sample;
  core::BodyIndexImage key_body_index;  ///< that frame's body index (depth grid)
  core::DepthImage16 key_depth;         ///< that frame's depth (the skin registration's point cloud)
  std::uint8_t key_slot = 0;            ///< the user's value in it
  core::Body key_body;                  ///< the user's raw skeleton in that frame
  /// Seconds per stage: "poses", "bones", "silhouette", "template".
  std::vector<std::pair<std::string, double>> stage_s;
};

/// Calibrates body `body_id` of `stream` (the body stream of `source`), reading the images of
/// `source` for the silhouette. Fails with what is missing: a calibration pose (when
/// require_poses), depth or body index images, a T-pose frame with the whole user in view.
Result<Calibration> calibrate_body(io::FrameSource& source, const core::BodyStream& stream, std::uint64_t body_id,
                                   const CalibrationOptions& options = {}, const StageProgress& progress = {});

/// What fitting the limbs' thickness to the silhouette did (fit_limbs).
struct LimbFit {
  std::array<double, kLimbCount> silhouette_m{};  ///< the T-pose's width, clothes' allowance taken off
  std::array<double, kLimbCount> model_m{};       ///< the model's width before
  std::array<double, kLimbCount> scale{};         ///< applied to the limb's soft tissue (1: none)
};

/// Scales each limb of `model` chosen by options.fit_limb (the anatomy built around
/// size.skeleton) so its skin's width matches the silhouette's (less the clothes: the shirt on
/// the upper arm, the trousers on the legs, the forearm bare), within 0.75–1.35; limbs not
/// chosen or not measured keep their width.
LimbFit fit_limbs(anatomy::AnatomyModel& model, const BodySize& size, const CalibrationOptions& options);


}  // namespace anatomirror::calibrate
