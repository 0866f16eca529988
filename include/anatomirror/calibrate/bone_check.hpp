#pragma once
/// \file
/// Checks of the user's skeleton after the anatomy is built around the calibrated skeleton
/// (paper §2.3, rules R04–R05: "no bone passing through another, no bone head disconnected"):
/// the gap between the bones that meet at each joint, and the bones that pass into one another.
/// Geometry in the model's frame A at the bind pose, metres; reported in millimetres.

#include <string>
#include <vector>

#include "anatomirror/anatomy/model.hpp"

namespace anatomirror::calibrate {

struct JointGap {
  core::JointId joint = core::JointId::SpineBase;
  double gap_mm = 0.0;  ///< nearest distance between the bones of the two segments meeting there
  std::string parent_bone, child_bone;  ///< the two structures nearest each other
};

struct BoneCheck {
  std::vector<JointGap> joints;   ///< every joint with bones on both sides
  double max_gap_mm = 0.0, mean_gap_mm = 0.0;
  std::string worst_joint;
  int pairs_checked = 0;          ///< bone pairs whose boxes overlap
  int pairs_interpenetrating = 0; ///< pairs with a vertex of one inside the other
  int vertices_inside = 0;        ///< of all bones' vertices, those inside another bone
  int vertices = 0;               ///< all bones' vertices
  double max_depth_mm = 0.0;      ///< deepest such vertex: its distance to the other bone's nearest vertex
  std::string worst_pair;
};

/// Both checks on the bones (System::Bone) of `model`; empty when it has none.
BoneCheck check_bones(const anatomy::AnatomyModel& model);

}  // namespace anatomirror::calibrate
