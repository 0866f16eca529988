#include "anatomirror/core/body.hpp"

#include <algorithm>

namespace anatomirror::core {
namespace {

constexpr std::array<std::string_view, kJointCount> kNames = {
    "SpineBase",  "SpineMid",     "Neck",       "Head",         "ShoulderLeft",
    "ElbowLeft",  "WristLeft",    "HandLeft",   "ShoulderRight", "ElbowRight",
    "WristRight", "HandRight",    "HipLeft",    "KneeLeft",     "AnkleLeft",
    "FootLeft",   "HipRight",     "KneeRight",  "AnkleRight",   "FootRight",
    "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight",
};

// Parent index per joint, -1 for the root (Kinect v2 SDK hierarchy).
constexpr std::array<int, kJointCount> kParent = {
    -1, 0, 20, 2,   // SpineBase, SpineMid, Neck, Head
    20, 4, 5, 6,    // left arm
    20, 8, 9, 10,   // right arm
    0, 12, 13, 14,  // left leg
    0, 16, 17, 18,  // right leg
    1,              // SpineShoulder
    7, 7,           // HandTipLeft, ThumbLeft
    11, 11,         // HandTipRight, ThumbRight
};

constexpr std::array<int, kJointCount> kMirror = {
    0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7, 16, 17, 18, 19, 12, 13, 14, 15, 20, 23, 24, 21, 22,
};

std::array<JointId, kJointCount> make_order() {
  std::array<JointId, kJointCount> order{};
  std::array<bool, kJointCount> placed{};
  int n = 0;
  while (n < kJointCount) {
    for (int i = 0; i < kJointCount; ++i) {
      if (!placed[i] && (kParent[i] < 0 || placed[kParent[i]])) {
        placed[i] = true;
        order[n++] = joint_at(i);
      }
    }
  }
  return order;
}

std::array<Bone, kBoneCount> make_bones() {
  std::array<Bone, kBoneCount> out{};
  int n = 0;
  for (JointId j : topological_order()) {
    if (auto p = parent(j)) out[n++] = Bone{*p, j};
  }
  return out;
}

}  // namespace

std::string_view joint_name(JointId j) { return kNames[index(j)]; }

std::optional<JointId> joint_from_name(std::string_view name) {
  auto it = std::find(kNames.begin(), kNames.end(), name);
  if (it == kNames.end()) return std::nullopt;
  return joint_at(static_cast<int>(it - kNames.begin()));
}

std::optional<JointId> parent(JointId j) {
  int p = kParent[index(j)];
  if (p < 0) return std::nullopt;
  return joint_at(p);
}

JointId mirror(JointId j) { return joint_at(kMirror[index(j)]); }

const std::array<JointId, kJointCount>& topological_order() {
  static const std::array<JointId, kJointCount> order = make_order();
  return order;
}

const std::array<Bone, kBoneCount>& bones() {
  static const std::array<Bone, kBoneCount> b = make_bones();
  return b;
}

JointPositions positions_of(const Body& body) {
  JointPositions p;
  for (int i = 0; i < kJointCount; ++i) p[i] = body.joints[i].p_D;
  return p;
}

}  // namespace anatomirror::core
