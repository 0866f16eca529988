#pragma once
/// \file
/// Muscles built from their attachments on the generated bones (issue 24 part 1).
///
/// A landmark is a point on one bone's mesh: the vertex nearest to fractions (lateral, up,
/// front) of the bone's bounding box in frame A (bind pose, anatomical position: +y up, −z
/// anterior), "lateral" measured away from the midline on the muscle's side, so that one table
/// serves both sides and each side lands on its own bone. A muscle runs from its origin
/// landmarks (one per head) through optional via points (where a tendon turns round a
/// malleolus, or a belly wraps a bony prominence) to its insertion; its belly is a loft of
/// elliptic sections pushed clear of the bones it passes, with the architecture's section
/// shape and the tendon lengths at either end from the table (muscle_table.cpp).

#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

#include "builder.hpp"
#include "soft_shapes.hpp"

namespace anatomirror::anatomy::detail::muscles {

/// A point on a bone: fractions of its bounding box in frame A (0..1), the bone named without
/// its side ("humerus", "first rib", or a midline bone: "skull", "sacrum").
struct Landmark {
  const char* bone = "";
  double lateral = 0.5;  ///< 0 medial … 1 lateral (midline bones: 0.5 is the midline)
  double up = 0.5;       ///< 0 inferior … 1 superior
  double front = 0.5;    ///< 0 posterior … 1 anterior
};

/// Muscle architecture (Gray's Anatomy, 41st ed., ch. "Skeletal muscle": fibre arrangement).
enum class Architecture {
  Fusiform,  ///< round belly tapering to tendons
  Pennate,   ///< fibres oblique to a long tendon: flattened belly, long tendon
  Flat,      ///< a thin sheet (quadrate or triangular)
};

/// One bilateral muscle of the table.
struct MuscleSpec {
  const char* name;               ///< English name without side, as FMA/BodyParts3D spell it
  const char* fma_right;          ///< FMA id of the right muscle (or the unsided concept)
  const char* fma_left;           ///< FMA id of the left muscle (or the unsided concept)
  Architecture architecture;
  core::JointId segment_right;    ///< the segment it is skinned to (right side)
  std::vector<Landmark> origins;  ///< one per head
  std::vector<Landmark> via;      ///< in order, from origin to insertion; may be empty
  Landmark insertion;
  double half_thickness;          ///< belly, m (reference man of 1.75 m)
  double width_ratio;             ///< belly half width / half thickness (≥ 1)
  double tendon_origin;           ///< fraction of the path that is tendon at the origin
  double tendon_insertion;        ///< … at the insertion
  const char* origin_text;        ///< Gray's Anatomy's origin, in short
  const char* insertion_text;     ///< Gray's Anatomy's insertion, in short
};

/// The attachment table (muscle_table.cpp): every muscle built from its attachments.
const std::vector<MuscleSpec>& attachment_table();

/// FMA id of a muscle built by generate_muscles.cpp, by its sided name ("right biceps
/// brachii"): from the table above for the attached muscles and from kFmaOfOutlined for the
/// outlined ones; "" when unknown.
std::string fma_id(std::string_view sided_name);

/// The bones' meshes indexed by name, copied (the builder's structure list grows afterwards).
class BoneIndex {
 public:
  explicit BoneIndex(const std::vector<Structure>& structures);

  bool empty() const { return bones_.empty(); }
  /// The landmark on `side`'s bone in frame A, m; false with `error` set when the bone is not
  /// in the model.
  bool locate(const Landmark& l, Side side, Vec3& p_A, std::string& error) const;
  /// Nearest bone vertex `q` to `p` among bones whose box is within `radius` of it, and the
  /// centre of that bone's box; false if none.
  bool nearest(const Vec3& p, double radius, Vec3& q, Vec3& bone_centre) const;

 private:
  struct Bone {
    std::string name;
    Box3 box;
    std::vector<Vec3> vertices;
  };
  const Bone* find(const std::string& bone, Side side) const;
  std::vector<Bone> bones_;
};

/// Keeps the connected piece of `mesh` with the most triangles (a tendon thinner than the
/// voxels breaks into floating fragments, at light detail mostly); returns the triangles removed.
std::size_t keep_largest_piece(Mesh& mesh);

/// Half thickness of a muscle's tendons, m, for a belly of half thickness `belly_half` (m, as
/// built): a fifth of the belly's, at least 1.5 mm for a man of 1.75 m (`scale` = H / 1.75).
inline double tendon_half_thickness(double belly_half, double scale) { return std::max(0.0015 * scale, 0.22 * belly_half); }

/// The implicit shape of `spec` on `side` (frame A, m) with the belly's half thickness at the
/// fullest section, m; false with `error` naming the muscle and landmark when a bone is missing.
bool muscle_shape(const MuscleSpec& spec, Side side, const BoneIndex& bones, double scale, double bulk, Shape& shape,
                  double& belly_half_thickness, std::string& error);

}  // namespace anatomirror::anatomy::detail::muscles

namespace anatomirror::anatomy::detail {
/// generate_muscles.cpp: the muscles, those of the attachment table on the bones of
/// `bone_source` (the builder's own, or bones generated for them alone when the bone system is
/// not selected).
void add_muscles(Builder& b, const std::vector<Structure>& bone_source);
}  // namespace anatomirror::anatomy::detail
