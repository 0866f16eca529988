#pragma once
/// \file
/// The generator's shared context: the body's joints in the bind pose (frame A), its
/// anthropometric dimensions, and `add()`, which meshes a shape into a named structure.
/// The parts of the anatomy are built by generate_bones.cpp, generate_muscles.cpp,
/// generate_organs.cpp and generate_skin.cpp, each from these joints and dimensions only, so
/// the same code fits any skeleton (a generated one or a user's tracked one).

#include <string>
#include <vector>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/model.hpp"
#include "sdf.hpp"

namespace anatomirror::anatomy::detail {

/// Surface measures of the body, m (skin, not bone), from ANSUR II means of dimension / stature
/// for the sex (men n 4082, women n 1986; scripts/ansur_body_ratios.py reproduces them and
/// tests/anatomy/generate_test.cpp checks them against ../shared/data/ansur2 when present),
/// times stature and the BodyParameters scales.
struct BodyDimensions {
  double stature;
  double chest_breadth, chest_depth;    ///< at the nipples
  double waist_breadth, waist_depth;    ///< at the omphalion
  double hip_breadth, buttock_depth;    ///< at the buttocks
  double bideltoid_breadth;             ///< across the deltoids
  double neck_circumference;
  double head_breadth, head_length;     ///< head length glabella–opisthocranion (front–back)
  double biceps_circumference, forearm_circumference, wrist_circumference;
  double thigh_circumference, lower_thigh_circumference, calf_circumference, ankle_circumference;
  double hand_breadth, foot_breadth;
  double bicristal_breadth;             ///< iliac crests (bone)
  double tenth_rib_height, iliocristale_height, crotch_height;  ///< above the floor
};

BodyDimensions body_dimensions(const BodyParameters& body);

class Builder {
 public:
  Builder(const BodyParameters& body, const GenerateOptions& options, const core::JointPositions& joints_A,
          const std::array<Eigen::Quaterniond, core::kJointCount>& q_bind);

  const BodyParameters& body() const { return body_; }
  const BodyDimensions& dims() const { return dims_; }
  double stature() const { return body_.stature_m; }
  bool female() const { return body_.sex == Sex::Female; }

  /// Joint position in A (bind pose), m.
  Vec3 j(core::JointId id) const { return joints_[core::index(id)]; }
  /// The joint on `side` given its right-side id (ShoulderRight → ShoulderLeft for Left).
  static core::JointId sided(core::JointId right_joint, Side side);
  /// Lateral sign: +1 right (+x), −1 left.
  static double sx(Side side) { return side == Side::Left ? -1.0 : 1.0; }
  /// Bind frame rotation of a segment (columns: its x, y, z axes in A).
  Mat3 R(core::JointId id) const { return q_bind_[core::index(id)].toRotationMatrix(); }

  /// Voxel size for a structure whose thinnest part is `thickness` m (about six voxels across
  /// it at Standard detail, clamped to 1.5–9 mm; Light doubles it).
  double voxel(double thickness) const;

  /// Meshes `shape` and appends the structure. `region` defaults to region_of(segment).
  /// Skipped when its system is not selected. Returns false when the mesh came out empty.
  bool add(const std::string& name, System system, Side side, core::JointId segment, const Shape& shape,
           double thickness, bool rigid, const std::string& fma_id = "", std::optional<Region> region = std::nullopt);

  /// Like add(), for one soft structure made of parts that lie in different anatomy regions
  /// (the skin): the parts are united with smoothing `k` (m) and every vertex is labelled with
  /// the region of the part whose surface is nearest (Structure::vertex_region), so rigging
  /// keeps each vertex's weights within its own region.
  bool add_regions(const std::string& name, System system, core::JointId segment,
                   const std::vector<std::pair<Shape, Region>>& parts, double k, double thickness);

  /// Labels every vertex of `s` with the region of the part whose surface is nearest to it.
  static void label_regions(Structure& s, const std::vector<std::pair<Shape, Region>>& parts);

  std::vector<Structure>& structures() { return structures_; }
  bool wants(System s) const { return options_.systems[static_cast<int>(s)]; }
  Detail detail() const { return options_.detail; }

 private:
  BodyParameters body_;
  GenerateOptions options_;
  BodyDimensions dims_;
  core::JointPositions joints_;
  std::array<Eigen::Quaterniond, core::kJointCount> q_bind_;
  std::vector<Structure> structures_;
};

/// The parts, each in its own file. Each adds its structures to `b`.
void add_bones(Builder& b);    ///< generate_bones.cpp
void add_muscles(Builder& b);  ///< generate_muscles.cpp
void add_organs(Builder& b);   ///< generate_organs.cpp
void add_skin(Builder& b);     ///< generate_skin.cpp

}  // namespace anatomirror::anatomy::detail
