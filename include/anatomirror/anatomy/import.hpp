#pragma once
/// \file
/// Importing anatomy from other sources: BodyParts3D (Mitsuhashi et al. 2009; the curated
/// set in ../shared/data/bodyparts3d) aligned to a generated model's skeleton, and generic
/// OBJ/STL/glTF meshes described by a JSON mapping file.
///
/// Mapping file (JSON):
/// ```
/// { "units_to_m": 0.001,          // file units → metres (default 1)
///   "up": "z", "front": "-y",      // file axes: up, and the direction the subject faces
///                                  // (defaults "y", "-z": frame A itself)
///   "offset_m": [0, 0.9, 0],       // added after conversion, A (default 0)
///   "unmatched": "keep",           // pieces no rule matches: keep (classified by name) | skip | error
///   "structures": [
///     { "match": "FJ3365",         // piece name or file stem, or a glob (* ?), case-insensitive
///       "name": "right femur",     // default: the piece name
///       "system": "bone", "side": "right", "region": "right_leg", "segment": "HipRight",
///       "rigid": true, "fma_id": "FMA24474", "skip": false } ] }
/// ```
/// Rules apply in order, first match wins; a rule that matches no piece is an error naming it.
/// Fields left out are inferred from the name (classify_structure), the region from the segment.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::anatomy {

struct StructureRule {
  std::string match;
  std::string name;
  std::optional<System> system;
  std::optional<Side> side;
  std::optional<Region> region;
  std::optional<core::JointId> segment;
  std::optional<bool> rigid;
  std::string fma_id;
  bool skip = false;
};

enum class Unmatched : std::uint8_t { Keep = 0, Skip = 1, Error = 2 };

struct ImportMapping {
  double units_to_m = 1.0;
  std::string up = "y";
  std::string front = "-z";
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
  Unmatched unmatched = Unmatched::Keep;
  std::vector<StructureRule> structures;
  std::string source = "mapping";  ///< where it was read from, for messages
};

/// Parses a mapping (format above). Errors name `source`, the entry index and its match, the
/// bad value and what was expected (unknown system, side, region, segment, bad units or axes).
Result<ImportMapping> parse_mapping(const std::string& json_text, const std::string& source = "mapping");
Result<ImportMapping> read_mapping(const std::string& path);

/// Case-insensitive glob match (`*` any run, `?` one character).
bool glob_match(std::string_view pattern, std::string_view text);

/// What an English anatomical name says: system, side and the segment a part of that name
/// rides on (bones by name: femur → Hip*, tibia/fibula/patella → Knee*, humerus → Shoulder*,
/// radius/ulna → Elbow*, carpals/metacarpals → Wrist*, finger phalanges → Hand*, foot bones →
/// Ankle*, cervical vertebrae and skull → Neck, thoracic vertebrae, ribs, sternum → SpineMid,
/// clavicle/scapula → SpineShoulder, lumbar, sacrum, hip bone → SpineBase; the big muscles and
/// organs likewise). `segment` is empty when the name says nothing.
struct StructureClass {
  std::optional<System> system;
  Side side = Side::None;
  std::optional<core::JointId> segment;
};
StructureClass classify_structure(std::string_view name);

/// Imports mesh files (OBJ, STL, glTF; folders are searched for them, not recursively) with
/// `mapping`, into a model on `reference`'s skeleton, bind pose and joints (its structures are
/// not copied). Parts with no segment from rule or name get the segment whose bone passes
/// nearest their centroid. Rigged against the reference (rig_model).
Result<AnatomyModel> import_meshes(const std::vector<std::string>& inputs, const ImportMapping& mapping,
                                   const AnatomyModel& reference);

struct Bp3dImportOptions {
  bool align = true;         ///< fit the similarity onto generated.joints_A
  bool fill_missing = true;  ///< add what BodyParts3D lacks from `generated`
  bool rig = true;           ///< rig_model at the end
};

struct Bp3dImportReport {
  int parts_read = 0;        ///< OBJ files read (427 in the curated set)
  int structures = 0;        ///< after merging files that share a name
  /// Joint centres estimated from the bones, A, m, after alignment; `estimated[j]` false where
  /// none was (only the limb joints are estimated).
  core::JointPositions joint_centres_A{};
  std::array<bool, core::kJointCount> estimated{};
  std::vector<core::JointId> fit_joints;  ///< the correspondences of the fit
  /// The arms (by their shoulder joint) turned from BodyParts3D's hanging pose into the
  /// generated bind pose (upper arm about the shoulder, forearm and hand about the elbow).
  std::vector<core::JointId> arms_reposed;
  double scale = 1.0;                     ///< similarity: p ← s R p + t
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double fit_rms_m = 0.0;                 ///< residual over the fit joints
  double stature_m = 0.0;                 ///< BodyParts3D's own height (bounding box), m, before scaling
  std::vector<std::string> filled;        ///< structures taken from `generated`
};

/// BodyParts3D from `dir` (parts.csv + meshes/): OBJ units × 213.01 → mm → m; its LPS axes
/// (+x left, +y posterior, +z up) → A (x_A = −x, y_A = z, z_A = y). Parts sharing a name are
/// merged into one structure. Joint centres are estimated from the bones (femoral and humeral
/// head: sphere fits; knee: between the femoral condyles at the joint line; ankle: between the
/// malleoli; elbow: the distal humerus; wrist: between the styloids) and the set is moved by
/// the least-squares similarity (Umeyama 1991) taking the hip, knee, ankle and shoulder centres
/// onto generated.joints_A. The model takes `generated`'s skeleton and bind pose; skin, lungs,
/// rectus abdominis, latissimus dorsi and coccyx (absent from the set) come from `generated`.
Result<AnatomyModel> import_bodyparts3d(const std::string& dir, const AnatomyModel& generated,
                                        const Bp3dImportOptions& options = {}, Bp3dImportReport* report = nullptr);

}  // namespace anatomirror::anatomy
