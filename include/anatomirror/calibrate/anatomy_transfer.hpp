#pragma once
/// \file
/// Internal anatomy transfer (paper §2.3, after Ali-Hamadi et al. 2013 "Anatomy transfer"): once
/// the skin has been registered to the user (§2.2), everything inside it follows.
///
/// 1. A harmonic displacement field on a voxel grid inside the old skin (ΔU = 0, 7-point
///    Laplacian, Dirichlet U = new − old on the voxels the skin touches), so that what is inside
///    the old skin lands inside the new one.
/// 2. The bones by a frame-based elastic bone model (Gilles et al. 2010): control frames by bone
///    type (short 1, long 2 at the heads, flat and vertebrae 3), each a 9-DOF scalable rigid
///    (rotation, 3 scales along the bone's principal axes, translation; no shear: R03) fitted to
///    the field. A long bone's heads share rotation and scales and move apart only along the
///    line between them (alignment constraint, R01). Paired left/right frames are mirror images
///    about the sagittal plane x = 0 (R04), so a one-sided change of the skin moves the bones of
///    both sides by half. Where bones of adjacent skeleton segments meet near their joint, their
///    contact patches stay put: the skeleton (model.joints_A, the bones' lengths) was calibrated
///    and stays; other touching bones stay together (R05). Bone vertices blend their bone's
///    frames with shape functions linear along its main axis (1-D Voronoi, Faure et al. 2011).
/// 3. Muscles and organs by a second harmonic field, with Dirichlet values at the new skin and
///    at the transferred bones.
///
/// Frames and units: the model's frame A at its bind pose, metres (anatomy/model.hpp).

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::calibrate {

struct TransferOptions {
  /// Grid spacing of the harmonic (Laplacian) interpolation, m: 0.01 puts ~6·10⁴ unknowns in a
  /// 1.75 m adult (about 0.1 s a solve); fingers and toes, under two voxels thick, take the
  /// displacement of their skin.
  double voxel_m = 0.01;
  /// Relative residual |r| / |b| at which the conjugate-gradient solves stop.
  double tolerance = 1e-6;
  int max_iterations = 2000;  ///< per solve and displacement component
  /// Bones nearer each other than this are joined, m: their contact patches move together, or
  /// stay put where bones of adjacent skeleton segments meet near their joint.
  double contact_reach_m = 0.02;
  Status validate() const;  ///< ranges, with the value in the message
};

/// One structure's vertices outside the skin, before and after the transfer.
struct OutsideCount {
  std::string structure;
  std::size_t before = 0, after = 0;
};

struct TransferReport {
  std::array<int, 3> grid_size{};      ///< voxels along x, y, z
  int grid_unknowns = 0;               ///< interior voxels of the skin's solve
  int solver_iterations_skin = 0;      ///< largest over the 3 components
  int solver_iterations_tissue = 0;
  int bone_frames = 0;                 ///< control frames of the elastic bone model, all bones
  int joint_pins = 0;                  ///< bone points held in place at the skeleton's joints
  int bone_contacts = 0;               ///< pairs of touching bones held together
  /// R01: largest distance of a long bone's transferred shaft (the centroids of 8 slabs between
  /// its heads) from the best affine image of its rest shaft, mm: 0 when not bent or twisted.
  double max_bone_bend_mm = 0;
  /// R04: largest left/right difference of paired frames' scales, percent, the frames refitted
  /// to the transferred bones at the right bone's rest vertices and at their mirror images.
  double max_symmetry_diff_pct = 0;
  double max_symmetry_diff_pct_fit = 0;  ///< the same of the frames fitted to the field, before mirroring
  double max_pin_drift_mm = 0;           ///< largest move of a bone point held at a joint
  std::size_t inner_vertices_outside_skin = 0;         ///< bone, muscle, organ vertices outside the new skin
  std::size_t inner_vertices_outside_skin_before = 0;  ///< the same before, against the old skin
  /// The (up to 5) structures with the most vertices newly outside the skin, most first.
  std::vector<OutsideCount> most_pushed_out;
  double seconds = 0;                                  ///< wall time of the whole transfer
};

/// Moves the skin of `model` (its System::Skin structures, bind pose, frame A) to `new_skin_A`
/// (one position per skin vertex, m, frame A, in the order of the model's skin structures'
/// vertices concatenated) and everything inside with it: bones by the elastic bone model,
/// muscles and organs by the harmonic interpolation between the transferred bones and the new
/// skin (see the file comment). The skin must be closed. Positions are replaced and normals of
/// moved meshes recomputed; names, weights and the skeleton are kept. Fails, leaving the model
/// unchanged, when an option is out of range, the model has no skin, the count of positions is
/// not the skin's vertex count, or a position is not finite.
Result<TransferReport> transfer_anatomy(anatomy::AnatomyModel& model, const std::vector<Eigen::Vector3f>& new_skin_A,
                                        const TransferOptions& options = {});

}  // namespace anatomirror::calibrate
