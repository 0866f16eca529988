#pragma once
/// \file
/// Skin registration (paper §2.2): the user's skin, built around the calibrated skeleton
/// (body_size.hpp, anatomy/generate.hpp), fitted to one T-pose frame of the Kinect.
///
/// First the frame's pose is refined (articulated ICP: the root's shift and each joint's
/// rotation, the skin rigid on its bones, against the key points and the cloud below): the
/// Kinect skeleton that poses the model sits centimetres and degrees off the body, and fitting
/// the shape to it as it is would bake that error into the skin.
///
/// Then the skin is rigged with one control frame at each of the 25 joints, each a 9-DOF
/// scalable rigid (translation, rotation, three scales: along the bone, across it in the image,
/// across it in depth), blended per vertex by linear blend skinning with Voronoi-like weights:
/// the model's own skinning weight on a segment, shared between the frames at the segment's two
/// ends by the vertex's position along it. The frames minimise, by Gauss–Newton with
/// Levenberg–Marquardt damping (E_skeleton + E_keypoint first, then all three, as Fig. 5),
///
///   E_skeleton   zero-length springs from the frames' origins to the user's joints;
///   E_keypoint   the skin's outline in each of the silhouette's key-point slices to the key
///                point (the silhouette's edge), across the link in the image plane (not in
///                depth: the key point's depth is that of the pixels just inside the edge, in
///                front of the outline by most of a limb's radius);
///   E_cloudpoint ICP to the Kinect point cloud: each visible skin vertex to its nearest cloud
///                point (a k-d tree, nanoflann), point to plane, the correspondences
///                re-evaluated at every iteration; pairs with a point on the cloud's edge are
///                dropped (a skin point beyond the edge would be pulled in to it);
///
/// plus weak priors on the frames' rotations and scales and a small rigid placement of the
/// whole body.
///
/// Clothes: the cloud and the key points are the clothes' surface; the skin is drawn to the
/// garment's allowance beneath it (the shirt on the trunk and upper arms, the trousers on the
/// pelvis and legs; the head, forearms, hands and feet bare). Tried and measured on the 12
/// virtual subjects (docs/BENCHMARKS.md): a band beneath the garment in which the skin is free
/// (0 to 2 allowances) left the same user in tight and in loose clothes 5.1 % apart in torso
/// breadths, against 2.0 % with the allowance itself.
///
/// Frames: the fit runs in camera space D (m) on the skin posed by the frame's Kinect skeleton
/// (linear blend skinning); the result is mapped back through each vertex's blend to the model's
/// bind pose in frame A, so the user's model keeps its rig.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/calibrate/body_size.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"

namespace anatomirror::calibrate {

/// What the skin is registered to: one frame's user points, key points and skeleton.
struct SkinTarget {
  std::vector<Eigen::Vector3d> cloud_D;   ///< the user's depth pixels in camera space, m
  std::vector<Eigen::Vector3d> normal_D;  ///< their surface normals, unit, toward the camera
  /// 1 where the point lies within 2 px of the silhouette's edge (or of a depth jump): the ICP
  /// does not pair skin points with these. Empty: no point is an edge point.
  std::vector<std::uint8_t> edge;
  std::vector<KeyPoint> key_points;       ///< the silhouette's key points of that frame
  core::Body body;                        ///< the Kinect skeleton that poses the model
};

/// The target from one frame: every depth pixel of `slot` in `body_index` with a valid depth,
/// its normal from the neighbouring pixels (none across a depth jump of more than 3 cm). Fails
/// when the images' sizes differ from the camera's or the user has fewer than 500 pixels.
Result<SkinTarget> skin_target(const core::DepthImage16& depth, const core::BodyIndexImage& body_index,
                               std::uint8_t slot, const core::CameraModel& depth_camera, const core::Body& body,
                               const std::vector<KeyPoint>& key_points);

struct SkinRegistrationOptions {
  double skeleton_sd_m = 0.005;   ///< E_skeleton's spring, as an SD of the frames' origins
  double keypoint_sd_m = 0.008;   ///< E_keypoint: ~1 depth pixel at 2.5 m
  double cloud_sd_m = 0.01;       ///< E_cloudpoint, per vertex (the sensor's noise and the clothes' folds)
  double rotation_sd_rad = 0.05;  ///< prior on each frame's rotation (the pose is refined apart)
  double log_scale_sd = 0.12;     ///< prior on each trunk, neck and head frame's log scales across its bone
  double limb_log_scale_sd = 0.12;   ///< the same for the limbs' frames, in the image plane
  /// Whether the limbs' frames are fitted too. Off by default: measured on the 12 virtual
  /// subjects (docs/BENCHMARKS.md) the fit took the limbs' skin further from the truth than the
  /// key points' radial fit (calibrate/limb_girth.hpp) had left it; the trunk, neck and head
  /// are fitted, and the pose of every segment.
  bool fit_limbs = false;
  double log_scale_along_sd = 0.02;  ///< along it (the skeleton's lengths are calibrated)
  /// Across the bone in depth: one view sees only the front, and does not tell a thicker body
  /// farther back from a thinner one nearer, so the depth keeps the generated model's
  /// proportions. Measured on the 12 virtual subjects (docs/BENCHMARKS.md): with the trunk's
  /// depth fitted from the front, its back moved in unseen and pushed the scapulae out through
  /// the skin (inner vertices outside it 900 → 955, against 900 → 917 held).
  double log_scale_depth_sd = 0.02;
  /// Per side, m: the shirt (trunk, upper arms) and the trousers (pelvis, legs); clothing_allowance().
  double shirt_allowance_m = 0.010, trousers_allowance_m = 0.014;
  double max_correspondence_m = 0.05;  ///< farther cloud points are not paired
  /// The pose refined first: prior SDs of each joint's correction and of the root's shift.
  double pose_rotation_sd_rad = 0.1, pose_shift_sd_m = 0.05;
  int pose_iterations = 6;
  int keypoint_iterations = 8;         ///< stage (b): E_skeleton + E_keypoint
  int cloud_iterations = 12;           ///< stage (c): all three
};

/// Each energy's residual after a stage: RMS of the springs' lengths, mm.
struct EnergyResiduals {
  /// "skeleton" (as posed by the Kinect skeleton), "pose" (the pose refined), "keypoint",
  /// "cloudpoint" (paper Fig. 5 a–c, after each energy is added).
  std::string stage;
  double skeleton_mm = 0.0, keypoint_mm = 0.0, cloud_mm = 0.0;
  int keypoints = 0, cloud_pairs = 0;  ///< springs used
};

struct FrameChange {
  core::JointId joint = core::JointId::SpineBase;
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();  ///< along the segment's x, y, z
  double translation_mm = 0.0, rotation_deg = 0.0;
};

struct SkinRegistration {
  std::vector<Eigen::Vector3f> skin_A;  ///< the registered skin at the bind pose, frame A, m (skin vertices in model order)
  std::vector<EnergyResiduals> stages;  ///< before, after the pose, after (b), after (c)
  double pose_shift_mm = 0.0, pose_rotation_deg_max = 0.0;  ///< the key frame's pose correction
  std::vector<FrameChange> frames;      ///< the 25 control frames' final values
  double mean_displacement_mm = 0.0, max_displacement_mm = 0.0;  ///< of the skin, bind pose
  int iterations = 0;
  double seconds = 0.0;
};

/// Registers the skin of `model` (its System::Skin structures, rigged) to `target`. Fails when
/// the model has no rigged skin, or the target has no points or a non-finite value.
Result<SkinRegistration> register_skin(const anatomy::AnatomyModel& model, const SkinTarget& target,
                                       const SkinRegistrationOptions& options = {});

/// Replaces the skin positions of `model` by `skin_A` (as register_skin returns them) and
/// recomputes the skin's normals. Fails on a count mismatch.
Status apply_skin(anatomy::AnatomyModel& model, const std::vector<Eigen::Vector3f>& skin_A);

}  // namespace anatomirror::calibrate
