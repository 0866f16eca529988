#pragma once
/// \file
/// Image-space corrective registration of paper §5, per frame, on the depth grid (512 × 424):
///
///   1. depth contours: Canny on the user's depth (the user cut out of the room by the body
///      index), contours traced with OpenCV (Suzuki 1985), each contour point assigned to the
///      nearest link of the Kinect 2D skeleton and so to a region;
///   1b. limb search (beyond the paper): each limb's links turned, about their proximal joint,
///      to where most of their anatomy pixels lie on the user's silhouette (a fast limb is
///      drawn where the lagging skeleton was);
///   2. features: normals at sub-landmarks (each feature link subdivided, 6 by default) of the
///      anatomy 2D skeleton, intersected with the region's anatomy contour (the anatomy
///      features S), and the same normals of the Kinect 2D skeleton intersected with the
///      region's depth contour (the depth features D), paired one-to-one by (link,
///      sub-landmark, side); the depth features Kalman-filtered (a scalar random-walk filter per
///      feature, restarted by its gate or a gap: track's joint filters, 3D and constant-velocity,
///      are not the same model and would change every frame's result);
///   3. landmark correction: per region, a regularised thin-plate spline (correct/tps.hpp) from
///      S and the anatomy landmarks to the targets and the Kinect landmarks (soft constraints);
///      the anatomy landmarks mapped through it give the updated 2D skeleton, shared landmarks
///      (shoulders, hips) averaged over the regions that were corrected;
///   4. warping: each region's cage deformed by 2D dual-quaternion skinning from the anatomy to
///      the updated 2D skeleton (correct/cage_warp.hpp);
///   5. occlusion: a synthetic depth per region from cylinders around its links (radius: the
///      region's largest cross-section), the nearest valid region winning per pixel;
///   6. η per region before and after (correct/eta.hpp), and the threshold skip: a region whose
///      η before is at least `skip_eta` is not warped; a warp that lowers the region's η or
///      shrinks it below `min_area_ratio` of its pixels is undone.
///
/// Targets: the paper maps the anatomy features onto the depth features, which inflates the
/// anatomy to the clothing's outline and puts its edge on the sensor's noisiest pixels. Here
/// each anatomy cross-section is moved (the least distance) to lie inside the depth
/// cross-section less `margin_px` on each side; where it fits only without the margin it is
/// centred on the silhouette; only where it is wider than the user's silhouette itself is it
/// narrowed, to that width: aligned, never inflated, shrunk only where it cannot fit (so that
/// coverage of the user is kept; run.json reports it beside η).
///
/// The implementation runs these as typed stages, one function or small class each
/// (src/correct/corrector_stages.hpp); every tuning constant is a CorrectionOptions field.
///
/// Everything is on the depth grid in px (u right, v down, pixel centres at integers). Frames
/// that cannot be corrected (no body, no depth, no user pixels, tracking lost, too few
/// features) pass through unwarped with a reason per region.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/correct/cage_warp.hpp"
#include "anatomirror/correct/eta.hpp"
#include "anatomirror/correct/tps.hpp"
#include "anatomirror/render/image.hpp"

namespace anatomirror::correct {

using core::JointId;

/// One link of a region's 2D skeleton; `rays`: whether features are sought along it, at
/// sub-landmarks a + t·(b − a) for t in (0, `extent`) (the head's link is extended past the
/// Head joint, which the Kinect puts at the head's centre, so that the skull has features).
struct RegionLink {
  JointId a;
  JointId b;
  bool rays;            ///< features along normals at its sub-landmarks
  double extent = 1.0;  ///< the sub-landmarks span a + [0, extent]·(b − a) (the head: past the joint)
  bool cap = false;     ///< also a feature at the region's end along the link (the top of the skull)
};
/// The links of each region (head and torso: spine, neck, head, clavicles and hips; arms:
/// upper arm, forearm, hand; legs: thigh, shank, foot).
const std::vector<RegionLink>& region_links(anatomy::Region region);
/// The joints of a region's links, each once, in link order.
const std::vector<core::JointId>& region_joints(anatomy::Region region);

struct CorrectionOptions {
  int subdivisions = 6;        ///< sub-landmarks per feature link (≥ 1)
  double max_ray_px = 40.0;    ///< longest normal searched, px (> 0)
  double margin_px = 3.0;      ///< how far inside the depth contour the anatomy is kept, px (≥ 0)
  double max_link_angle_deg = 30.0;  ///< anatomy and Kinect link directions further apart: no features on it
  /// A link pointing so far toward or away from the camera that its image is shorter than this
  /// fraction of its length (foreshortened: its normals say nothing about its outline) gets no features.
  double min_foreshortening = 0.35;
  double max_feature_gap_px = 16.0;  ///< a depth feature further than this from its anatomy feature is dropped
  double landmark_weight = 0.05;     ///< κ of a Kinect landmark constraint (features have 1; > 0)
  double landmark_gate_px = 20.0;    ///< Kinect landmarks further from the anatomy's are outliers (> 0)
  double max_shift_px = 60.0;        ///< an updated landmark moved further: the region is not warped
  double lateral_min = 0.75, lateral_max = 1.1;  ///< clamp of the scale across a link
  double min_link_px = 12.0;   ///< a link shorter than this is only moved (its direction is noise)
  double max_turn_deg = 30.0;  ///< most a link is turned
  double max_stretch = 1.15;   ///< most a link is lengthened
  /// Least length a link is shortened to, as a fraction: a limb turned toward the camera (a
  /// squat's thigh and shank) looks much shorter than it is, never longer. In (0, 1].
  double min_shrink = 0.6;
  /// A warp is kept only when it does not lower the region's η and keeps at least this share of
  /// its pixels (no "alignment" by shrinking); otherwise the region is shown as rendered.
  double min_area_ratio = 0.7;
  /// Limb search: each limb's first three links turned by up to this much (2° steps)
  /// to lie on the user's silhouette before the features are sought (0: off; beyond the paper).
  /// A link under min_link_px long is not turned. The turns, the limb shift and the end search
  /// count only the limb's part of the user: its pixels within the region's cross-section radius
  /// of the limb's Kinect links, or nearer to them than to any other region's links measured in
  /// each region's radii. An arm hanging beside the torso is not turned onto the torso.
  double limb_search_deg = 40.0;
  /// Limb shift: a limb with a link foreshortened (pointing at the camera: a squat's arms
  /// reaching forward), as the limb search placed it, is moved by the 2D shift of up to this
  /// many px (1 px steps) that puts most of its pixels on the user at a depth no farther than
  /// its own plus `limb_shift_depth_m` (so it is not slid onto the trunk behind it). 0: off.
  double limb_shift_px = 8.0;
  double limb_shift_depth_m = 0.10;
  /// End search: after the turns, the distal joint of each limb's second link (wrist, ankle),
  /// then of its third (hand, foot), is moved by the 2D step of up to this many px that puts
  /// most of that link's and the following ones' pixels on the user: the link turned and
  /// stretched or shortened along its length with it (not below min_shrink; its width is the
  /// features' to set), what lies beyond carried along (a
  /// squat's shank drawn too long below the knee, a foot the tracker put low). 0: off.
  double end_search_px = 18.0;
  double skip_eta = 0.995;     ///< η before ≥ this: the region is not warped (paper: 0.9); > 1 warps all
  int canny_low = 20, canny_high = 40;  ///< Canny thresholds on the 8-bit user depth (8 mm per level)
  double kalman_q_px2 = 0.3;   ///< process noise of the depth-feature filter, px² per frame (> 0)
  double kalman_r_px2 = 1.5;   ///< measurement noise, px² (> 0)
  double kalman_gate_px = 6.0; ///< innovation beyond this restarts the filter, px (> 0)
  /// A depth feature unseen for more than this many frames restarts from its measurement (its
  /// old estimate belongs to another pose). ≥ 0.
  int kalman_max_gap_frames = 3;

  // ---- the stages' finer constants (each with its unit and reason) ----
  /// A landmark projecting farther than this many image widths (heights) from the image origin
  /// is out of view: a joint near the camera plane projects to huge, meaningless px. ≥ 1.
  double landmark_view_factor = 4.0;
  /// The work box (every user and anatomy pixel) is grown by 2 cage cells plus this, px, so
  /// that the warps' moves stay inside it. ≥ 0.
  int work_box_pad_px = 4;
  /// The user's depth for Canny: mm per 8-bit level about the torso's depth (8 mm: ±1 m fits
  /// in 255 levels, a hand 5 cm in front of the chest is 6 levels, above canny_low). > 0.
  double depth_level_mm = 8.0;
  /// Median filter of the 8-bit depth before Canny, px: removes flying pixels and small holes.
  /// Odd, 3 to 15.
  int median_px = 5;
  /// Step of the marches along the feature normals, px (half a pixel: no pixel skipped on a
  /// diagonal). In (0, max_ray_px].
  double ray_step_px = 0.5;
  /// A feature link shorter than this in either skeleton gets no features: its normal is noise, px. ≥ 0.
  double min_ray_link_px = 2.0;
  /// A depth cross-section narrower than this has no target (the two contour points are one
  /// edge seen twice), px. ≥ 0.
  double min_silhouette_px = 2.0;
  /// A cap's depth feature is kept within this many × max_feature_gap_px of its anatomy
  /// feature: ends lie farther apart than sides when a limb is foreshortened (a squat's shank). ≥ 1.
  double cap_gap_factor = 2.0;
  /// κ of an anchor (a landmark without a usable Kinect landmark holds the map where it is) as a
  /// fraction of landmark_weight: weak, so features win. In (0, 1].
  double anchor_weight_factor = 0.1;
  /// Fewer constraints (feature points + 2 per joint moved by the limb search): the region is
  /// not warped (TooFewFeatures); a spline needs at least 3 points, a useful one more. ≥ 3.
  int min_constraints = 4;
  /// A feature pair narrower than this gives no sample of the scale across its link, px. > 0.
  double min_pair_width_px = 1.0;
  /// The limb search scores every n-th anatomy pixel each way (2: a quarter of them score a
  /// turn as well as all of them). 1 to 8.
  int limb_sample_stride = 2;
  /// A limb with fewer (sampled) anatomy pixels than this is not searched: too few to score. ≥ 1.
  int limb_min_pixels = 8;
  /// Angle step of the limb search's turns, degrees. > 0.
  double limb_search_step_deg = 2.0;
  /// A turn, end move or limb shift is kept only if it puts at least this fraction of the
  /// scored pixels more on the user (not to chase the silhouette's noise). In [0, 1).
  double search_min_gain = 0.03;
  /// The end search leaves a link shorter than this alone (no direction to stretch), px. > 0.
  double end_search_min_link_px = 4.0;
  /// The end search's coarse grid step, px; the fine pass covers ± (this − 1) px about the
  /// coarse best in 1 px steps, so every offset in the disc can be reached. ≥ 1.
  int end_search_coarse_px = 3;
  TpsOptions tps;
  CageOptions cage;
  Status validate() const;
};

/// The inputs of one frame, all on the depth grid. Pointers are borrowed for the call.
struct CorrectionInput {
  /// Per region, the anatomy rendered with the depth camera (alpha > 0 = anatomy).
  const std::array<render::ImageRGBA8, anatomy::kRegionCount>* layers = nullptr;
  const core::DepthImage16* depth = nullptr;
  const core::BodyIndexImage* body_index = nullptr;
  std::uint8_t slot = 0;  ///< the user's value in body_index
  /// The tracked skeleton the anatomy was rendered with (m, depth frame D): anatomy landmarks.
  core::JointPositions anatomy_joints{};
  /// The sensor's raw skeleton of the user this frame: Kinect landmarks; nullptr = none.
  const core::Body* kinect_body = nullptr;
};

/// Why a region was not warped this frame.
enum class SkipReason : std::uint8_t {
  None = 0,         ///< warped
  EtaAboveThreshold,
  NoAnatomy,        ///< the region drew no pixels
  NoUser,           ///< no user pixels or no depth
  NoKinectBody,     ///< no raw skeleton this frame
  TooFewFeatures,
  FitFailed,        ///< the spline could not be fitted (degenerate points)
  ShiftTooLarge,
  OutOfView,        ///< a landmark of the region outside the image or behind the camera
  Disabled,         ///< correction switched off (run --no-correct)
  NoImprovement,    ///< warped, but η fell or the region shrank below min_area_ratio: undone
};
std::string_view name(SkipReason r);

struct RegionCorrection {
  SkipReason skipped = SkipReason::NoAnatomy;
  double eta_before = 0.0;  ///< NaN where the region drew nothing
  double eta_after = 0.0;   ///< = eta_before when not warped
  long pixels_before = 0, pixels_after = 0;
  int features = 0;          ///< feature points in the fit (anatomy side)
  int landmarks = 0;         ///< Kinect landmark constraints in the fit
  double residual_px = 0.0;  ///< RMS fit residual
  double max_shift_px = 0.0; ///< largest landmark update
  Eigen::Vector2d limb_shift_px = Eigen::Vector2d::Zero();  ///< the limb shift applied (0: none)
  Eigen::Vector2d end_shift_px = Eigen::Vector2d::Zero();   ///< the end search's move of the wrist or ankle (0: none)
  /// The cage's links, anatomy and updated 2D skeleton: the region's links in region_links
  /// order, each extended one followed by its continuation past its end joint.
  std::vector<Link2d> from, to;
  std::vector<int> source_link;  ///< the region_links index each cage link comes from
  std::vector<double> lateral;   ///< scale across each link
  Cage cage;                 ///< empty when not warped
  bool warped() const { return skipped == SkipReason::None; }
};

/// Debug and test view of the features of one frame (px).
struct FeatureSet {
  std::vector<Eigen::Vector2d> anatomy, depth, target;  ///< paired by index
  std::vector<std::uint8_t> region;                     ///< Region per pair
};

struct CorrectionResult {
  std::array<RegionCorrection, anatomy::kRegionCount> regions{};
  std::array<Eigen::Vector2d, core::kJointCount> anatomy_2d{};  ///< anatomy landmarks, px
  std::array<Eigen::Vector2d, core::kJointCount> kinect_2d{};   ///< Kinect landmarks, px (anatomy's where absent)
  std::array<Eigen::Vector2d, core::kJointCount> updated_2d{};  ///< the updated 2D skeleton, px
  EtaFrame eta_before, eta_after;
  int regions_warped = 0;
  /// Depth contour points per region (px) and the paired features, for reports and tests.
  std::array<std::vector<Eigen::Vector2i>, anatomy::kRegionCount> depth_contours;
  FeatureSet features;
  std::string reason;  ///< why nothing was warped, when nothing was
};

/// Per-frame corrector. Holds the buffers and the depth-feature filters between frames: one per
/// user stream. Allocation happens in the first frames only.
class Corrector {
 public:
  /// `region_radius_m`: each region's largest cross-section radius (region_radii).
  Corrector(const core::CameraModel& depth_camera, const std::array<double, anatomy::kRegionCount>& region_radius_m,
            const CorrectionOptions& options = {});
  ~Corrector();
  Corrector(const Corrector& other);  ///< copies the filters' state too
  Corrector& operator=(const Corrector& other);
  Corrector(Corrector&&) noexcept;
  Corrector& operator=(Corrector&&) noexcept;

  /// Corrects one frame: fills `out` (storage reused) and the warped layers (`warped[r]` is the
  /// layer itself, copied, where region r was not warped). Fails only on programming errors
  /// (missing inputs, size mismatches); frames that cannot be corrected pass through with a
  /// reason in `out`.
  Status correct(const CorrectionInput& in, CorrectionResult& out,
                 std::array<render::ImageRGBA8, anatomy::kRegionCount>& warped);

  /// Forgets the filters (a new take, or the user lost).
  void reset();

  const CorrectionOptions& options() const { return options_; }
  const core::CameraModel& camera() const { return camera_; }
  const std::array<double, anatomy::kRegionCount>& region_radius_m() const { return radius_m_; }

 private:
  // The stages' state between frames (the depth-feature filters) and their reused buffers
  // (src/correct/corrector_stages.hpp).
  struct Stages;
  core::CameraModel camera_;
  std::array<double, anatomy::kRegionCount> radius_m_;
  CorrectionOptions options_;
  std::unique_ptr<Stages> stages_;
};

/// Each region's largest cross-section radius, m: the 95th percentile over the region's
/// bone, muscle and organ vertices (bind pose) of their distance to the nearest link of the
/// region.
std::array<double, anatomy::kRegionCount> region_radii(const anatomy::AnatomyModel& model);
/// Each link's cross-section radius, m (region_links order): the 95th percentile of the
/// distance of the region's bone, muscle and organ vertices whose nearest link it is.
std::array<std::vector<double>, anatomy::kRegionCount> link_radii(const anatomy::AnatomyModel& model);

// ---- occlusion (paper §5.3) ----

/// One region's cylinders for the synthetic depth: 2D links (px) with the depth of their ends
/// (m, along the camera axis) and the region's radius (m). `focal_px`: the camera's fx.
struct RegionCylinders {
  std::vector<Link2d> links;
  std::vector<std::pair<double, double>> z_m;  ///< depth at a and b
  double radius_m = 0.1;
  /// Per link, its own bone's cross-section radius (m); empty: `radius_m` for every link (the
  /// paper's one radius per region, which puts the clavicles' cylinders 15 cm in front of the
  /// shoulder and so over the arm).
  std::vector<double> link_radius_m;
};
/// The synthetic depth (m) of a region at pixel p: the front of the nearest of its cylinders;
/// beyond every cylinder's radius, the axis depth plus the distance past the radius.
double synthetic_depth(const RegionCylinders& c, const Eigen::Vector2d& p, double focal_px);

/// The cylinders of every region around the updated 2D skeleton, with the depths of the
/// anatomy joints; per-link radii when given (link_radii), else one per region.
std::array<RegionCylinders, anatomy::kRegionCount> region_cylinders(const CorrectionResult& r,
                                                                    const core::JointPositions& anatomy_joints,
                                                                    const core::CameraModel& camera,
                                                                    const std::array<double, anatomy::kRegionCount>& radius_m,
                                                                    const std::array<std::vector<double>, anatomy::kRegionCount>* link_radius_m = nullptr);

/// Layers the (warped) region images into one: per pixel, of the regions with alpha > 0 the
/// one of least synthetic depth. `owner` (optional) gets the winning region per pixel, or 255.
/// `out` and `owner` are resized (storage reused). Fails on size mismatches.
Status layer_regions(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                     const std::array<RegionCylinders, anatomy::kRegionCount>& cylinders, double focal_px,
                     render::ImageRGBA8& out, std::vector<std::uint8_t>* owner = nullptr);

}  // namespace anatomirror::correct
