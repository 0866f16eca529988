#pragma once
/// \file
/// Segment lengths as fractions of stature, computed from anthropometric survey data (ANSUR II,
/// surface landmarks; ../shared/reference/anchors.md §5 lists the same ratios), so the
/// synthetic subjects and, later, the generic anatomy are proportioned from measured people.

#include <string>
#include <vector>

#include "anatomirror/core/result.hpp"
#include "anatomirror/io/ansur.hpp"

namespace anatomirror::synth {

/// One segment: how it is measured and its ratio to stature over a population.
struct SegmentRatio {
  std::string name;        ///< e.g. "upper arm"
  std::string definition;  ///< the ANSUR dimensions used, e.g. "acromionradialelength"
  double mean = 0.0;       ///< fraction of stature
  double sd = 0.0;
  int n = 0;
};

/// The anchors.md §5 segments (upper arm, forearm, hand, thigh, shank, foot, trunk, biacromial
/// breadth, hip breadth, acromial height) for the subjects whose `gender` matches
/// ("Male", "Female"). Fails when no subject matches.
Result<std::vector<SegmentRatio>> segment_ratios(const std::vector<io::AnsurSubject>& subjects,
                                                 const std::string& gender);

}  // namespace anatomirror::synth
