#pragma once
/// \file
/// Structure-by-structure plausibility of a generated anatomy against a reference one
/// (BodyParts3D imported onto the generated skeleton, so scaled to its stature:
/// import_bodyparts3d). For each structure present in both (matched by name, case and
/// punctuation ignored): length along the main axis (PCA of the vertices), the bounding-box
/// extents along the PCA axes (sorted, largest first), the centroid in the frame of the
/// structure's segment (anatomy::bind_frame of the generated structure's segment, m), and the
/// differences.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/anatomy/model.hpp"

namespace anatomirror::anatomy {

/// Shape of one mesh: PCA axes (columns, largest variance first) and the extents along them.
struct ShapeStats {
  Eigen::Vector3d centroid_A = Eigen::Vector3d::Zero();  ///< m, frame A
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();    ///< unit columns, frame A
  Eigen::Vector3d extents_m = Eigen::Vector3d::Zero();   ///< along `axes`, sorted descending
  double length_m = 0.0;                                 ///< extents_m[0]
  /// Standard deviation of the vertices along each principal axis (m, descending; the
  /// principal axes' spreads, whatever `axes` were used).
  Eigen::Vector3d spread_m = Eigen::Vector3d::Zero();
};
/// PCA axes of the vertices, the extents along them (sorted) and the centroid; with `axes`
/// (unit columns, frame A), the extents along those instead.
ShapeStats shape_stats(const Mesh& mesh, const Eigen::Matrix3d* axes = nullptr);

/// Two principal spreads of a reference bone closer than this ratio leave its axes in their
/// plane undefined (a few vertices turn them by 45°: BodyParts3D's T4 and T6, near-square in
/// their transverse plane, σ₂/σ₁ = 0.99 and 0.98): its extents are then taken along the
/// generated bone's axes, so both are measured along the same directions.
inline constexpr double kDegenerateSpread = 0.97;

struct StructureComparison {
  std::string name;
  System system = System::Bone;
  core::JointId segment = core::JointId::SpineBase;
  ShapeStats generated, reference;
  double length_diff_pct = 0.0;                        ///< 100 (gen − ref) / ref
  Eigen::Vector3d extents_diff_pct = Eigen::Vector3d::Zero();
  Eigen::Vector3d centroid_J_generated = Eigen::Vector3d::Zero();  ///< m, segment frame
  Eigen::Vector3d centroid_J_reference = Eigen::Vector3d::Zero();
  double centroid_offset_m = 0.0;                      ///< |gen − ref|
  /// Reference structures merged into this row's reference (1, or the parts of a whole: the
  /// heads of a muscle, the liver's segments, the cranial bones of "skull"; see compare_models).
  int reference_parts = 1;
  /// The reference's extents were measured along the generated bone's axes (kDegenerateSpread).
  bool shared_axes = false;
};

struct ComparisonSummary {
  int structures = 0;              ///< compared (present in both)
  int bones = 0;
  int bones_length_within_10 = 0;  ///< |length diff| ≤ 10 %
  int bones_extents_within_10 = 0; ///< all three extents within 10 %
  int muscles = 0, organs = 0;
  double median_abs_length_diff_pct = 0.0;        ///< over all compared structures
  double median_bone_abs_length_diff_pct = 0.0;
  double median_centroid_offset_m = 0.0;
  std::vector<std::string> only_generated, only_reference;
};

struct Comparison {
  std::string generated_source, reference_source;
  std::vector<StructureComparison> rows;  ///< generated's structure order
  ComparisonSummary summary;
};

/// Compares the structures present in both models. Rows for empty meshes are left out. A
/// generated structure with no reference of its name is compared with the union of the
/// reference's parts of it: "<part> of <name>" (deltoid, biceps brachii, triceps, pectoralis
/// major, trapezius, biceps femoris, gastrocnemius), and for liver (hepatovenous segments),
/// heart (walls), small and large intestine, brain (the organs on the head) and skull (the
/// cranial and facial bones but the mandible and hyoid).
Comparison compare_models(const AnatomyModel& generated, const AnatomyModel& reference);

/// Lower case, '_' and '-' as spaces, runs of blanks collapsed: the name key matched on.
std::string comparison_key(const std::string& name);

std::string comparison_markdown(const Comparison& c);  ///< summary, then one table row per structure
std::string comparison_json(const Comparison& c);      ///< the same as JSON (indented)

}  // namespace anatomirror::anatomy
