#pragma once
/// \file
/// Synthetic subjects for the virtual Kinect: people drawn from ANSUR II statistics (sex,
/// stature, body mass, widths, segment proportions), built by the anatomy generator around
/// their own skeleton, then varied in ways the generator's parameters cannot express (per-segment
/// soft-tissue offsets, a few millimetres of left/right asymmetry in bone lengths and girth,
/// fat distribution) and dressed (tight, normal or loose clothes offset the observed surface and
/// silhouette, paper §2.1). Reproducible from a seed.
///
/// Frames: everything in the anatomy frame A (anatomy/model.hpp), metres.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"

namespace anatomirror::kinect {

enum class Clothing : std::uint8_t { Tight = 0, Normal = 1, Loose = 2 };
std::string_view name(Clothing c);                       ///< "tight", "normal", "loose"
std::optional<Clothing> parse_clothing(std::string_view s);

inline constexpr double kMinStature_m = 1.50;
inline constexpr double kMaxStature_m = 1.95;

/// The ANSUR II statistics subjects are drawn from (subject.cpp's table; a test checks them
/// against ../shared/data/ansur2 when present). Stature in m, BMI in kg/m², the rest are
/// coefficients of variation (SD / mean) of segment-to-stature ratios.
struct Population {
  double stature_mean, stature_sd, bmi_mean, bmi_sd;
  double upper_arm_cv, forearm_cv, hand_cv, thigh_cv, shank_cv, foot_cv, trunk_cv;
  double shoulder_cv, hip_cv;
};
const Population& population(anatomy::Sex sex);

struct SubjectOptions {
  std::uint64_t seed = 1;
  std::optional<anatomy::Sex> sex;       ///< drawn 50/50 when absent
  std::optional<double> stature_m;       ///< drawn from ANSUR II (clamped to 1.50–1.95 m) when absent
  std::optional<Clothing> clothing;      ///< drawn when absent
  anatomy::Detail detail = anatomy::Detail::Standard;
  Status validate() const;               ///< stature in [1.50, 1.95] m
};

/// One garment of the observed surface.
struct Garment {
  std::string name;          ///< "skin", "shirt", "trousers", "shoes"
  render::Rgba colour{};     ///< straight RGBA, opaque
  double thickness_m = 0.0;  ///< mean offset of the garment over the skin
};

struct Subject {
  std::uint64_t seed = 1;
  anatomy::BodyParameters body;  ///< the generator parameters drawn
  double mass_kg = 0.0;          ///< from the drawn BMI and stature
  double bmi = 0.0;
  Clothing clothing = Clothing::Normal;
  /// Per bone (indexed by its child joint): the drawn length factor over the ANSUR mean
  /// proportions, asymmetry included (1 for the root).
  std::array<double, core::kJointCount> bone_scale{};
  /// Per segment: soft-tissue offset applied to the skin along its normals, m (local shape).
  std::array<double, core::kJointCount> tissue_offset_m{};
  /// The true anatomy: skeleton, bones, muscles, organs and the subject's (varied) skin.
  anatomy::AnatomyModel anatomy;
  /// What the sensor sees: the skin offset by the clothes, split into garment pieces (one
  /// structure per garment, System::Skin, weights of the skin), with their colours.
  anatomy::AnatomyModel observed;
  std::vector<Garment> garments;  ///< one per structure of `observed`
  double stature_m() const { return anatomy.stature_m; }
};

/// Draws and builds a subject (≈4 s at Standard detail on a 2-core machine).
Result<Subject> make_subject(const SubjectOptions& options);

/// The garment colours of `subject.observed`, in structure order, for RenderSettings.
std::vector<render::Rgba> garment_colours(const Subject& subject);

}  // namespace anatomirror::kinect
