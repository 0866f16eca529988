#pragma once
/// \file
/// The user's silhouette from depth and the skeleton, for sources that have depth and bodies
/// but no body index (Azure Kinect / Femto recordings, depth-only devices): a body index
/// (core::BodyIndexImage, one slot per body) estimated per frame.
///
/// Method (seeded region growing, Adams & Bischof 1994, "Seeded region growing", IEEE PAMI
/// 16(6), with the floor found by RANSAC, Fischler & Bolles 1981, CACM 24(6)):
/// 1. Every depth pixel becomes a point p_D (m) through the depth camera's rays (distortion
///    included, computed once per camera).
/// 2. The floor: RANSAC planes through three points, kept only when the plane's normal lies
///    within `floor_max_tilt_rad` of the skeleton's up direction (feet → head) and the plane
///    lies within `floor_foot_margin_m` below the lowest foot joint; the plane with the most
///    inliers (within `floor_inlier_m`) wins and is refined by least squares. Points within
///    `floor_margin_m` above it (or below) are floor. Last frame's plane is tried first.
/// 3. Seeds: each body's joints and points along its bones, projected to the depth grid; a
///    seed pixel must have a depth near the skeleton's (`seed_depth_window_m`), searched in a
///    small window when the joint's own pixel misses (the skeleton lags the image and is noisy).
/// 4. Growth: breadth-first over 4-neighbours whose depths differ by at most
///    `edge_abs_m + edge_rel · z` (a depth edge stops it), which are not floor, and whose point
///    lies within the body's bone capsules: distance to the nearest bone segment at most that
///    bone's radius plus `capsule_margin_m`. Several bodies grow at once, one slot each; a
///    pixel belongs to the body that reaches it first.
/// 4b. The rim: a pixel of mixed depth (a ToF flying pixel, between the body and what lies
///    behind it) or none, held by a body on 2 of its 4 sides, joins it (`rim_passes` times).
/// 5. Holes: pixels without a reading (0) enclosed by a body on at least 3 of 4 sides join it.
/// The result is on the depth grid; pixels of no body are core::BodyIndexImage::kNoBody.

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/io/frame_source.hpp"

namespace anatomirror::io {

/// Defaults chosen on virtual-Kinect recordings of seeds 1–4 (squat, hand crossing, calibration;
/// docs/BENCHMARKS.md, "Silhouette from depth") and checked on a held-out seed.
struct DepthSilhouetteOptions {
  double edge_abs_m = 0.04;          ///< depth step always allowed between neighbours, m
  double edge_rel = 0.01;            ///< plus this fraction of the depth (noise grows with z)
  double capsule_margin_m = 0.15;    ///< added to every bone's radius (skeleton lag, noise, clothing)
  double seed_depth_window_m = 0.25; ///< a seed's depth within ± this of its joint's z, m
  int seed_search_px = 4;            ///< half-size of the window searched for a seed pixel
  double floor_inlier_m = 0.02;      ///< RANSAC inlier distance, m
  double floor_margin_m = 0.008;     ///< points this close to the floor are removed, m (the soles stay)
  double floor_max_tilt_rad = 0.5;   ///< floor normal vs the skeleton's up, rad
  double floor_foot_margin_m = 0.25; ///< floor at most this far below the lowest foot joint, m
  int floor_iterations = 200;        ///< RANSAC hypotheses per frame
  int floor_stride_px = 4;           ///< subsampling of the points RANSAC sees
  int rim_passes = 2;                ///< passes of the rim step (4b in the file comment)
  std::uint64_t seed = 1;            ///< RANSAC's random seed (fixed: the same frame, the same result)
  /// Checks every field; the error names it, its value and the allowed range.
  Status validate() const;
};

/// A floor plane n·p_D + d = 0 with |n| = 1 and n pointing up (toward the skeleton's head).
struct FloorPlane {
  Eigen::Vector3d n = Eigen::Vector3d::UnitY();
  double d = 0.0;  ///< m
  int inliers = 0; ///< RANSAC inliers among the subsampled points
};

/// What one frame's segmentation found.
struct DepthSilhouetteStats {
  std::optional<FloorPlane> floor;  ///< nullopt: no plane met the constraints (no floor removed)
  std::vector<int> pixels;          ///< per body (frame order): pixels labelled
  std::vector<int> seeds;           ///< per body: seed pixels found (0: the body got no pixels)
};

/// Segments the bodies of frames from one depth camera. Stateful: keeps the camera's rays and
/// last frame's floor (tried first, so the floor is steady); reset() forgets the floor.
class DepthSilhouette {
 public:
  /// `depth_camera` is the camera the depth images come from (size, intrinsics, distortion).
  static Result<DepthSilhouette> create(const core::CameraModel& depth_camera,
                                        const DepthSilhouetteOptions& options = {});

  /// The body index of `depth` (mm, depth_camera's size) for `bodies`: body i (of
  /// bodies.bodies) gets slot i; `body_slot` is set to 0, 1, ... (one per body). Bodies beyond
  /// 6 (the Kinect's slots) are left out. A depth image of the wrong size is an error naming
  /// both sizes; no bodies give an image of kNoBody.
  Status segment(const core::DepthImage16& depth, const core::BodyFrame& bodies, core::BodyIndexImage& body_index,
                 std::vector<std::uint8_t>& body_slot, DepthSilhouetteStats* stats = nullptr);

  void reset();
  const DepthSilhouetteOptions& options() const;
  const core::CameraModel& camera() const;

  DepthSilhouette(DepthSilhouette&&) noexcept;
  DepthSilhouette& operator=(DepthSilhouette&&) noexcept;
  ~DepthSilhouette();
  struct Impl;

 private:
  explicit DepthSilhouette(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// Radius of a bone's capsule before the margin, m: a generous adult's half-girth (trunk
/// 0.20, head and neck 0.13, upper arm 0.08, forearm 0.06, hand 0.06, thigh 0.11, shank 0.08,
/// foot 0.07), by the bone's child joint.
double bone_capsule_radius_m(core::JointId child);

/// `source` with its body index estimated from depth (DepthSilhouette over its depth camera):
/// when it has depth and no body index, a source that fills SensorFrame::body_index and
/// body_slot each frame, with info().has_body_index and body_index_from_depth true; any other
/// source is returned as it is. A frame whose depth does not match the camera fails naming it.
Result<std::unique_ptr<FrameSource>> with_body_index_from_depth(std::unique_ptr<FrameSource> source,
                                                                const DepthSilhouetteOptions& options = {});

/// Agreement of an estimated body index with a true one (same size): any slot counts as body.
struct SilhouetteAgreement {
  double iou = 0.0;              ///< |A ∩ B| / |A ∪ B|; 1 when both are empty
  double boundary_mean_px = 0.0; ///< mean distance of A's boundary pixels to B's boundary and back (symmetric), px
  double boundary_p95_px = 0.0;  ///< its 95th percentile, px
  int estimated_pixels = 0, true_pixels = 0;
};
/// Compares `estimated` against `truth`; sizes must match (error naming both).
Result<SilhouetteAgreement> compare_silhouettes(const core::BodyIndexImage& estimated,
                                                const core::BodyIndexImage& truth);

}  // namespace anatomirror::io
