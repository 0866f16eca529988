#pragma once
/// \file
/// The stages of Corrector::correct (correct/corrector.hpp), in the order of paper §5, each a
/// function (or, where it keeps buffers or filters between frames, a small class) with named
/// input and output types. Private to the correct module; the tests include it to test a stage
/// alone.
///
///   project_landmarks      CorrectionInput → Landmarks2d           (§5: the 2D skeletons)
///   work_box, eta_before   layers + body index → PixelBox, EtaFrame (§5.4: η before)
///   triage_regions         EtaFrame + Landmarks2d → SkipReason per region
///   DepthContours          user depth → Canny contours, each point to a region (§5.1)
///   UserLabels             user pixels → a bit per region (the limb search's "own" pixels)
///   LimbSearch             anatomy pixels → LimbPlacement (turns, end search, limb shift; beyond the paper)
///   FeatureFilter          depth features over time (the scalar Kalman filter of §5.1)
///   find_features          → RegionConstraints (anatomy and depth features, targets, landmarks; §5.1–5.2)
///   fit_region_map         RegionConstraints → the region's TPS (§5.2)
///   average_landmarks,     the maps → the updated 2D skeleton (§5.2), a region moved too far dropped
///   drop_large_shifts
///   cage_links             the map + updated skeleton → the cage's links and lateral scales (§5.3)
///   eta_after              the warped layers → η after; a warp that does not help undone (§5.4)
///
/// Everything is on the depth grid in px (u right, v down, pixel centres at integers).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/correct/corrector.hpp"

namespace anatomirror::correct::detail {

constexpr int kMaxLinks = 8;  // links per region, at most (head and torso)
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uint8_t kCoveredAlpha = 128;  // a pixel at least half covered is anatomy (eta.hpp)

using Vec2 = Eigen::Vector2d;
using JointPx = std::array<Vec2, core::kJointCount>;
using JointFlags = std::array<bool, core::kJointCount>;

inline Vec2 perp(const Vec2& d) { return {-d.y(), d.x()}; }

/// Distance from p to segment a–b and the parameter t ∈ [0, 1] of the closest point.
inline double segment_distance(const Vec2& p, const Vec2& a, const Vec2& b, double* t_out = nullptr) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 1e-12 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  if (t_out != nullptr) *t_out = t;
  return (p - (a + t * ab)).norm();
}

// ---- landmarks: the anatomy and Kinect 2D skeletons ----

/// Both 2D skeletons of a frame, px. `kinect` holds the anatomy's landmark where the Kinect's
/// is absent (not tracked, not finite, out of view); `*_ok` says which are real.
struct Landmarks2d {
  JointPx anatomy{}, kinect{};
  JointFlags anatomy_ok{}, kinect_ok{};
};
/// Projects the anatomy joints (in.anatomy_joints, m, frame D) and the raw Kinect skeleton
/// (in.kinect_body, Tracked joints only) with the depth camera. A landmark projecting more than
/// `options.landmark_view_factor` image widths (heights) from the origin is out of view (a joint
/// near the camera plane); an anatomy landmark out of view is NaN.
Landmarks2d project_landmarks(const core::CameraModel& camera, const CorrectionInput& in,
                              const CorrectionOptions& options);

// ---- η before ----

/// The box of every user pixel (body index == slot) and every anatomy pixel (alpha > 0) of any
/// region, grown by `margin_px` and clipped to the image; empty when there are none. All the
/// per-pixel work of the frame looks only inside it.
PixelBox work_box(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                  const core::BodyIndexImage& body_index, std::uint8_t slot, int margin_px);

/// η before and the box it was measured in.
struct EtaBefore {
  EtaFrame eta;
  PixelBox box{0, 0, -1, -1};
};
/// η per region before any warp (correct/eta.hpp), inside work_box. Without a body index: η NaN,
/// the anatomy's pixels counted all the same. Fails on a body index of another size than the
/// layers (W × H).
Result<EtaBefore> eta_before(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                             const core::BodyIndexImage* body_index, std::uint8_t slot, int W, int H,
                             const CorrectionOptions& options);

/// What the frame offers the correction, for triage_regions.
struct FrameAvailability {
  bool user = false;         ///< a body index of the camera's size
  bool depth = false;        ///< a depth map of the camera's size
  bool kinect_body = false;  ///< a raw skeleton
};
/// Sets each region's η and pixels before (= after until warped) and why it is not warped:
/// nothing drawn, no user or depth, no raw skeleton, η already at skip_eta, a landmark out of
/// view; SkipReason::None for the regions to correct.
void triage_regions(const EtaFrame& before, const Landmarks2d& landmarks, const FrameAvailability& have,
                    const CorrectionOptions& options, std::array<RegionCorrection, anatomy::kRegionCount>& regions);

// ---- contours and labels ----

/// A link of the Kinect 2D skeleton (the anatomy's where a joint is not tracked), for labelling
/// pixels with regions.
struct LabelLink {
  Vec2 a, b;
  std::uint8_t region;
  double inv_radius2;  // 1 / (the region's cross-section radius in px at the link's depth)²
  Vec2 ab;             // b − a
  double inv_len2;     // 1 / |b − a|² (0 for a point)
};
/// Every link of every region whose anatomy landmarks are in view; radius_m: region_radii.
std::vector<LabelLink> label_links(const Landmarks2d& landmarks, const core::JointPositions& anatomy_joints,
                                   const core::CameraModel& camera,
                                   const std::array<double, anatomy::kRegionCount>& radius_m);
/// The region of the link nearest to p (px), or −1 when there are no links.
inline int region_at(const std::vector<LabelLink>& links, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  int region = -1;
  for (const LabelLink& l : links) {
    const double d = segment_distance(p, l.a, l.b);
    if (d < best) {
      best = d;
      region = l.region;
    }
  }
  return region;
}

/// Paper §5.1, depth contours: Canny on the user's depth, contours traced (RETR_LIST: a hand in
/// front of the torso has a closed depth contour inside the silhouette's), each contour point
/// assigned to the region of its nearest label link. Keeps its buffers between frames.
class DepthContours {
 public:
  /// `z_ref_mm`: the depth the 8-bit user depth is centred on (the torso's), mm. Fills
  /// `contours` (cleared by the caller) with each region's contour points.
  void find(const CorrectionInput& in, int W, int H, const PixelBox& box, double z_ref_mm,
            const std::vector<LabelLink>& links, const CorrectionOptions& options,
            std::array<std::vector<Eigen::Vector2i>, anatomy::kRegionCount>& contours);
  /// Per pixel, the region + 1 of the contour point there, 0 where there is none.
  const std::vector<std::uint8_t>& edge_region() const { return edge_region_; }

 private:
  std::vector<std::uint8_t> depth8_, blurred_, edges_, edge_region_;
};

/// Which part of the user each user pixel is, a bit per region: within the region's
/// cross-section radius of one of its label links, or nearest to its links in radii (a pixel
/// 35 px from the spine and 15 px from a hanging arm is the trunk's); 0 off the user.
class UserLabels {
 public:
  void label(const core::BodyIndexImage& body_index, std::uint8_t slot, int W, const PixelBox& box,
             const std::vector<LabelLink>& links);
  /// Whether pixel i (row-major) is part of region r; label() must have run this frame.
  bool owns(std::size_t i, int r) const { return ((bits_[i] >> r) & 1u) != 0; }

 private:
  std::vector<std::uint8_t> bits_;
  std::vector<float> best_;                     // one row's nearest (distance / radius)² so far
  std::vector<std::uint32_t> row_bits_, nearest_;  // its regions (a bit each), its nearest + 1
};

// ---- limb search, limb shift, end search ----

/// Whether a link points so far toward or away from the camera that its image is shorter than
/// min_foreshortening of its length (its normals say nothing about its outline).
bool foreshortened(const RegionLink& l, const core::JointPositions& anatomy_joints, const JointPx& anatomy_2d,
                   const core::CameraModel& camera, const CorrectionOptions& options);

/// Where the limb search put a region's joints: `searched` is the anatomy landmark where
/// `moved` is false.
struct LimbPlacement {
  JointPx searched{};
  JointFlags moved{};
  Vec2 limb_shift = Vec2::Zero();  ///< the limb shift applied, px (0: none)
  Vec2 end_shift = Vec2::Zero();   ///< the end search's move of the wrist or ankle, px (0: none)
  int moved_count() const {
    int n = 0;
    for (bool m : moved) n += m;
    return n;
  }
};

/// The frame as the per-region stages see it (borrowed for the call).
struct FrameView {
  const CorrectionInput& in;
  const core::CameraModel& camera;
  const CorrectionOptions& options;
  const Landmarks2d& landmarks;
  PixelBox box;  ///< work_box
  int W = 0, H = 0;
};

/// Limb search (CorrectionOptions::limb_search_deg, beyond the paper): a limb that moved fast is
/// drawn where the lagging skeleton was. Its first three links turned in turn about their
/// proximal joint, then the end search (end_search_px) and the limb shift (limb_shift_px), each
/// kept only for a gain of search_min_gain of the limb's pixels on its own part of the user.
/// Keeps its buffers between frames.
class LimbSearch {
 public:
  /// Region r (a limb); the head and torso, or limb_search_deg = 0, leave `out` at the anatomy.
  void place(const FrameView& f, int r, const UserLabels& labels, LimbPlacement& out);

 private:
  void turn_links(const FrameView& f, int r, const UserLabels& labels, LimbPlacement& out);
  void search_ends(const FrameView& f, int r, const UserLabels& labels, LimbPlacement& out);
  void shift_limb(const FrameView& f, int r, const UserLabels& labels, LimbPlacement& out);
  Vec2 placed(const FrameView& f, int r, std::size_t k, const LimbPlacement& out) const;

  std::vector<Vec2> px_;  // the region's anatomy pixels (sampled) and their nearest link
  std::vector<int> link_;
  std::array<double, kMaxLinks> link_turn_{};  // rad, each link's turn so far
  std::vector<Vec2> pts_;                      // the pixels a step scores, as placed so far
  std::vector<double> z_max_mm_;               // and, for the limb shift, the farthest depth each may land on
};

// ---- features ----

/// Paper §5.1: the depth features, each a scalar (its signed distance along its anatomy ray),
/// filtered over frames by a random-walk Kalman filter with a gate that restarts it, and a
/// restart after `kalman_max_gap_frames` frames unseen. (track's filters are per joint, 3D,
/// constant-velocity and clamp outliers rather than restart: they cannot reproduce this one.)
class FeatureFilter {
 public:
  /// One filter per (region, link, sub-landmark, side) and one per (region, link) for the caps.
  explicit FeatureFilter(int subdivisions);
  /// Starts a new frame (the frame count the gap is measured in).
  void next_frame() { ++frame_; }
  /// The filtered value of feature `id` given this frame's measurement (px).
  double update(std::size_t id, double measured_px, const CorrectionOptions& options);
  /// Forgets every feature (a new take, or the user lost).
  void reset();
  /// The id of a ray feature: side 0 the − side, 1 the + side.
  static std::size_t ray_id(int region, std::size_t link, int subdivisions, int k, int side) {
    return ((static_cast<std::size_t>(region) * kMaxLinks + link) * subdivisions + k) * 2 + side;
  }
  /// The id of a link's cap feature (past every ray's).
  static std::size_t cap_id(int region, std::size_t link, int subdivisions) {
    return static_cast<std::size_t>(anatomy::kRegionCount) * kMaxLinks * subdivisions * 2 +
           static_cast<std::size_t>(region) * kMaxLinks + link;
  }

 private:
  struct State {
    double s = 0, p = 0;
    long last_frame = -1000;
  };
  long frame_ = 0;
  std::vector<State> states_;
};

/// A feature pair across a link: the anatomy's points on the − and + side (for the lateral scale).
struct FeaturePair {
  int link;
  Vec2 lo, hi;
};
/// The spline's constraints of one region: source and target points with their weights (the
/// limb search's joints, then the features, then the landmarks), and what the cage needs.
struct RegionConstraints {
  std::vector<Vec2> src, dst;
  std::vector<double> weight;
  std::vector<FeaturePair> pairs;
  std::array<std::optional<Vec2>, kMaxLinks> cap_end{};  ///< the anatomy end a cap feature found, per link
  int feature_points = 0;
  int landmarks = 0;  ///< Kinect landmark constraints
  void clear();
};

/// Paper §5.1–5.2 for region r: the limb search's joints as constraints; the anatomy features
/// (along each feature link's normals at its sub-landmarks, where the anatomy ends) paired with
/// the depth features (the same normals of the Kinect or searched link, to the region's depth
/// contour), filtered, gated, and their targets (the anatomy's cross-section moved inside the
/// depth cross-section less margin_px); the caps; the landmarks (anatomy → Kinect, soft). Each
/// feature is also appended to `features` (the debug view).
void find_features(const FrameView& f, int r, const LimbPlacement& limb, const DepthContours& contours,
                   const std::vector<LabelLink>& links, FeatureFilter& filter, RegionConstraints& out,
                   FeatureSet& features);

// ---- the TPS ----

/// Paper §5.2: the region's regularised thin-plate spline through its constraints (correct/tps.hpp).
/// Too few (feature points + 2 × joints moved by the limb search < min_constraints): nullopt,
/// rc.skipped = TooFewFeatures. A fit that fails on a limb moved by the limb shift alone is the
/// shift (a limb seen end-on has its joints too close for a spline); otherwise FitFailed.
/// Sets rc.features and rc.residual_px.
std::optional<Tps2d> fit_region_map(const RegionConstraints& c, const LimbPlacement& limb,
                                    const CorrectionOptions& options, RegionCorrection& rc);

// ---- the updated skeleton ----

using RegionMaps = std::array<std::optional<Tps2d>, anatomy::kRegionCount>;
/// The updated 2D skeleton: each landmark through the maps of the regions still to warp that
/// hold it, averaged (the shoulders, the hips); the anatomy's where none does.
JointPx average_landmarks(const RegionMaps& maps, const std::array<RegionCorrection, anatomy::kRegionCount>& regions,
                          const JointPx& anatomy_2d);
/// Sets each warped region's max_shift_px; a region whose landmarks moved more than
/// options.max_shift_px is skipped (ShiftTooLarge). Returns whether any was.
bool drop_large_shifts(const RegionMaps& maps, const JointPx& anatomy_2d, const JointPx& updated_2d,
                       const CorrectionOptions& options, std::array<RegionCorrection, anatomy::kRegionCount>& regions);

// ---- cages ----

/// Paper §5.3: the cage's links of region r (rc.from, rc.to, rc.source_link, rc.lateral): each
/// region link from the anatomy to the updated skeleton, an extended link's continuation to the
/// cap's end; a link shorter than min_link_px only moved, a longer one turned and stretched
/// within max_turn_deg, min_shrink, max_stretch; the scale across it the median of its feature
/// pairs' mapped / original widths, clamped to [lateral_min, lateral_max].
void cage_links(int r, const Tps2d& map, const RegionConstraints& c, const JointPx& anatomy_2d,
                const JointPx& updated_2d, const CorrectionOptions& options, RegionCorrection& rc);

/// Paper §5.3: a region's cage (correct/cage_warp.hpp) built over its anatomy pixels (inside
/// `box`) from rc.from/to/lateral, and its layer warped into `warped`. `mask`: a reused buffer.
/// Returns false (rc.skipped = FitFailed, `warped` untouched) when the cage cannot be built.
bool warp_region(const render::ImageRGBA8& layer, const PixelBox& box, const CorrectionOptions& options,
                 std::vector<std::uint8_t>& mask, RegionCorrection& rc, render::ImageRGBA8& warped);

// ---- η after ----

/// Paper §5.4: η after the warps, in `box` grown to wherever the cages moved anatomy; a region
/// whose η fell or that shrank below min_area_ratio of its pixels is undone (NoImprovement,
/// warped[r] = layers[r]). Fills out.eta_after and each region's η and pixels after.
Status eta_after(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers, const core::BodyIndexImage& body_index,
                 std::uint8_t slot, const PixelBox& box, const CorrectionOptions& options,
                 std::array<render::ImageRGBA8, anatomy::kRegionCount>& warped, CorrectionResult& out);

}  // namespace anatomirror::correct::detail
