#pragma once
/// \file
/// The anatomical model the whole method starts from (paper §2 intro): named structures (skin,
/// bones, muscles, organs), each a triangle mesh in the anatomy frame A with skinning weights
/// over the 25 segments of the tracking skeleton, plus the skeleton and the bind pose the
/// meshes were built in.
///
/// Frame A (anatomy/model space): metres; x toward the subject's right, y up, z toward the
/// subject's back: the axes of the tracker's rest frames (track/skeleton_model.hpp), so a
/// segment frame that is the identity in D is the identity in A. Origin on the floor below
/// the spine base (SpineBase at (0, h, 0)).
///
/// Posing: segment j's skinning transform is X_DA,j = X_D,J(pose) · X_A,J(bind)⁻¹, mapping
/// a bind-pose point in A to camera space D (skinning_transforms below).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/track/pose.hpp"
#include "anatomirror/track/skeleton_model.hpp"

namespace anatomirror::anatomy {

/// The body systems a user can choose to show (paper Table 2, "anatomy choice").
enum class System : std::uint8_t { Skin = 0, Bone = 1, Muscle = 2, Organ = 3 };
inline constexpr int kSystemCount = 4;

enum class Side : std::uint8_t { None = 0, Left = 1, Right = 2 };

/// The paper's five anatomy regions of §5 (image-space correction works per region).
enum class Region : std::uint8_t { HeadTorso = 0, LeftArm = 1, RightArm = 2, LeftLeg = 3, RightLeg = 4 };
inline constexpr int kRegionCount = 5;

std::string_view name(System s);   ///< "skin", "bone", "muscle", "organ"
std::string_view name(Side s);     ///< "none", "left", "right"
std::string_view name(Region r);   ///< "head_torso", "left_arm", "right_arm", "left_leg", "right_leg"
std::optional<System> parse_system(std::string_view s);  ///< also accepts "skeleton", "muscles", "organs"
std::optional<Side> parse_side(std::string_view s);      ///< also "L"/"R"/"l"/"r"
std::optional<Region> parse_region(std::string_view s);

/// The region a segment belongs to (arms from the shoulder, legs from the hip, the rest head
/// and torso). The clavicle and scapula ride the thorax segment and so are head-and-torso.
Region region_of(core::JointId segment);

/// Parses "bone,muscle,organ" (or "all") into a mask indexed by System; fails on unknown names.
Result<std::array<bool, kSystemCount>> parse_system_list(std::string_view list);

/// A triangle mesh, metres, frame A. Normals are per vertex, unit.
struct Mesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;
  std::vector<std::array<std::uint32_t, 3>> triangles;

  /// Area-weighted vertex normals from the triangles.
  void compute_normals();
  /// Appends `other` (indices shifted).
  void append(const Mesh& other);
  /// Fails when an index is out of range, a position is not finite, or normals mismatch.
  Status validate() const;
  Eigen::AlignedBox3f bounds() const;
};

inline constexpr int kMaxInfluences = 4;

/// Up to four segments (JointId values) and weights per vertex; weights sum to one, unused
/// slots have weight 0.
struct VertexWeights {
  std::array<std::uint8_t, kMaxInfluences> joint{};
  std::array<float, kMaxInfluences> weight{1.0f, 0.0f, 0.0f, 0.0f};
};

struct Structure {
  std::string name;       ///< English anatomical name, e.g. "right femur"
  std::string fma_id;     ///< FMA concept id where known (e.g. "FMA24474"), else empty
  System system = System::Bone;
  Side side = Side::None;
  Region region = Region::HeadTorso;
  /// The segment it rides on: for a bone the one it follows rigidly (paper §2.3: each bone
  /// follows its own joint frame), for soft tissue the main influence.
  core::JointId segment = core::JointId::SpineBase;
  bool rigid = true;  ///< all vertices weighted 1 to `segment`
  Mesh mesh;
  std::vector<VertexWeights> weights;  ///< one per mesh vertex (empty until rigged)
  /// Optional per-vertex anatomy region (Region values), for rigging a structure that spans
  /// regions (the skin): each vertex is weighted within its own region (rig.hpp). Empty: every
  /// vertex is in `region`.
  std::vector<std::uint8_t> vertex_region;
};

/// Sex of the generated body ("f" or "m").
enum class Sex : std::uint8_t { Female = 0, Male = 1 };
std::string_view name(Sex s);  ///< "f", "m"
std::optional<Sex> parse_sex(std::string_view s);  ///< "f", "female", "m", "male"

struct AnatomyModel {
  Sex sex = Sex::Male;
  double stature_m = 1.75;
  std::string source = "generated";  ///< "generated", "bodyparts3d", or the imported file
  /// Bone lengths and rest directions (track's convention, so a tracked model can be used).
  track::SkeletonModel skeleton;
  /// The pose the meshes are built in (anatomical position: arms slightly abducted, palms
  /// forward); root at `joints_A[SpineBase]`.
  track::Pose bind_pose;
  /// forward_kinematics(bind_pose, skeleton): joint positions in A, m.
  core::JointPositions joints_A{};
  std::vector<Structure> structures;

  std::size_t vertex_count() const;
  std::size_t triangle_count() const;
  /// Index of the structure with this name, or -1.
  int find(std::string_view structure_name) const;
  /// Fails when a mesh is invalid, weights are missing, not normalised or name a bad joint,
  /// or the skeleton is invalid.
  Status validate() const;
};

/// Segment j's bind frame in A: rotation bind_pose.q_world[j] at joints_A[j].
Eigen::Isometry3d bind_frame(const AnatomyModel& model, core::JointId j);

/// Skinning transforms X_DA,j (bind-pose A → posed D) for `pose` of `model.skeleton`
/// (positions from forward_kinematics(pose, model.skeleton)).
std::array<Eigen::Isometry3d, core::kJointCount> skinning_transforms(const AnatomyModel& model,
                                                                     const track::Pose& pose);

enum class Skinning : std::uint8_t { Linear = 0, DualQuaternion = 1 };

/// CPU reference skinning of one structure (the shaders are tested against it): posed
/// positions in D, m.
std::vector<Eigen::Vector3f> skin_structure(const Structure& s,
                                            const std::array<Eigen::Isometry3d, core::kJointCount>& X_DA,
                                            Skinning method);

}  // namespace anatomirror::anatomy
