#pragma once
/// \file
/// The limbs' thickness from the silhouette's key points (paper §2.2's E_keypoint, for the
/// limbs' cross-sections only): the width the T-pose shows across each limb at its middle,
/// against the same width of the model's skin, scales that limb's soft tissue radially (about
/// the bone's axis). Bones keep their shape; muscles and organs follow by a radial
/// interpolation between the bone's axis (unchanged) and the skin (scaled), a 1-D stand-in for
/// the harmonic interpolation of §2.3 (Ali-Hamadi et al. 2013), which keeps every inner
/// structure inside the skin (the map r → r·(1 + (k − 1)·r/R) is increasing for k > 0.5).
///
/// Frames: the model's frame A at its bind pose, metres.

#include <array>
#include <string>

#include "anatomirror/anatomy/model.hpp"

namespace anatomirror::calibrate {

enum class Limb : std::uint8_t { UpperArm = 0, Forearm = 1, Thigh = 2, Shank = 3 };
inline constexpr int kLimbCount = 4;
std::string name(Limb limb);  ///< "upper_arm", "forearm", "thigh", "shank"
/// The link ("ShoulderRight-ElbowRight", …) of the right side; the left is its mirror.
std::pair<core::JointId, core::JointId> limb_link(Limb limb);

/// Width of the skin across the limb at the middle of its link, in the frontal plane and
/// perpendicular to the bone (what a scan across the limb in a frontal image measures), m;
/// both sides averaged. 0 when the model has no skin.
double limb_width(const anatomy::AnatomyModel& model, Limb limb);

/// Median distance of the skin's vertices that ride on the limb's segment (weight ≥ 0.9) from
/// the bone's axis, m, both sides averaged: the limb's mean radius, to compare models.
double limb_radius(const anatomy::AnatomyModel& model, Limb limb);

/// Scales each limb's soft tissue radially by `scale[limb]` (1: unchanged), both sides.
void scale_limbs(anatomy::AnatomyModel& model, const std::array<double, kLimbCount>& scale);

}  // namespace anatomirror::calibrate
