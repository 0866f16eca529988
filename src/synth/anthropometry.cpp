#include "anatomirror/synth/anthropometry.hpp"

#include <cmath>
#include <functional>

namespace anatomirror::synth {
namespace {

struct Definition {
  const char* name;
  const char* text;
  std::function<double(const std::map<std::string, double>&)> length_m;
};

double at(const std::map<std::string, double>& d, const char* key) {
  auto it = d.find(key);
  return it == d.end() ? std::nan("") : it->second;
}

const std::vector<Definition>& definitions() {
  // Surface landmarks of ANSUR II, as in anchors.md §5.
  static const std::vector<Definition> defs = {
      {"upper arm", "acromionradialelength", [](const auto& d) { return at(d, "acromionradialelength"); }},
      {"forearm", "radialestylionlength", [](const auto& d) { return at(d, "radialestylionlength"); }},
      {"hand", "handlength", [](const auto& d) { return at(d, "handlength"); }},
      {"thigh", "trochanterionheight - lateralfemoralepicondyleheight",
       [](const auto& d) { return at(d, "trochanterionheight") - at(d, "lateralfemoralepicondyleheight"); }},
      {"shank", "tibialheight - lateralmalleolusheight",
       [](const auto& d) { return at(d, "tibialheight") - at(d, "lateralmalleolusheight"); }},
      {"foot", "footlength", [](const auto& d) { return at(d, "footlength"); }},
      {"trunk", "suprasternaleheight - trochanterionheight",
       [](const auto& d) { return at(d, "suprasternaleheight") - at(d, "trochanterionheight"); }},
      {"biacromial breadth", "biacromialbreadth", [](const auto& d) { return at(d, "biacromialbreadth"); }},
      {"hip breadth", "hipbreadth", [](const auto& d) { return at(d, "hipbreadth"); }},
      {"acromial height", "acromialheight", [](const auto& d) { return at(d, "acromialheight"); }},
  };
  return defs;
}

}  // namespace

Result<std::vector<SegmentRatio>> segment_ratios(const std::vector<io::AnsurSubject>& subjects,
                                                 const std::string& gender) {
  std::vector<SegmentRatio> out;
  for (const Definition& def : definitions()) {
    SegmentRatio r;
    r.name = def.name;
    r.definition = def.text;
    double sum = 0, sum2 = 0;
    for (const io::AnsurSubject& s : subjects) {
      if (s.gender != gender) continue;
      const double stature = at(s.dimension_m, "stature");
      const double len = def.length_m(s.dimension_m);
      if (!(stature > 0) || !std::isfinite(len)) continue;
      const double ratio = len / stature;
      sum += ratio;
      sum2 += ratio * ratio;
      ++r.n;
    }
    if (r.n == 0) return make_error("no ", gender, " subject with ", def.text, " and stature");
    r.mean = sum / r.n;
    r.sd = r.n > 1 ? std::sqrt(std::max(0.0, (sum2 - r.n * r.mean * r.mean) / (r.n - 1))) : 0.0;
    out.push_back(r);
  }
  return out;
}

}  // namespace anatomirror::synth
