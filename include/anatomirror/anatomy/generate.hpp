#pragma once
/// \file
/// The project's own parametric human anatomy (skin, named bones, muscles, organs), built
/// around a 25-joint skeleton in anatomical position and proportioned from anthropometric data
/// (ANSUR II segment ratios, ../shared/reference/anchors.md §5).

#include <array>
#include <optional>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/track/skeleton_model.hpp"

namespace anatomirror::anatomy {

enum class Detail : std::uint8_t { Light = 0, Standard = 1 };

/// Who to build. Scales are relative to the sex's population mean at this stature.
struct BodyParameters {
  Sex sex = Sex::Male;
  double stature_m = 1.75;        ///< 1.2 .. 2.3
  double shoulder_width = 1.0;    ///< biacromial breadth scale
  double hip_width = 1.0;         ///< hip breadth scale
  double girth = 1.0;             ///< soft-tissue thickness scale (skin and muscles)
  double muscle_bulk = 1.0;       ///< muscle cross-section scale
  Status validate() const;        ///< ranges, with the value in the message
};

struct GenerateOptions {
  Detail detail = Detail::Standard;   ///< Standard ≈ the paper's 49k-vertex model; Light ≈ ¼
  std::array<bool, kSystemCount> systems{true, true, true, true};
  bool rig = true;                    ///< compute skinning weights (rig_model)
};

/// The skeleton (lengths, rest directions) of a body with these parameters, from the ANSUR
/// segment ratios of its sex scaled to its stature.
track::SkeletonModel skeleton_for(const BodyParameters& body);

/// Stature of a skeleton in the generator's convention (bind_pose_for): the head joint to the
/// foot joint at rest, over 0.936 − 0.014 (the head joint sits 0.064 H below the vertex, the
/// foot's 0.014 H above the floor), m.
double stature_of(const track::SkeletonModel& skeleton);

/// The anatomy around `skeleton` (e.g. one estimated by the tracker, to fit the generic model to
/// a user's bone lengths), or around skeleton_for(body) when none is given.
Result<AnatomyModel> generate_anatomy(const BodyParameters& body, const GenerateOptions& options = {},
                                      const std::optional<track::SkeletonModel>& skeleton = std::nullopt);

}  // namespace anatomirror::anatomy
