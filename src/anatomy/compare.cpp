#include "anatomirror/anatomy/compare.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

namespace anatomirror::anatomy {
namespace {

using Eigen::Vector3d;
using json = nlohmann::json;

double pct(double gen, double ref) { return ref > 0 ? 100.0 * (gen - ref) / ref : 0.0; }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

json v3(const Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

ShapeStats shape_stats(const Mesh& mesh, const Eigen::Matrix3d* axes) {
  ShapeStats s;
  if (mesh.positions.empty()) return s;
  for (const auto& p : mesh.positions) s.centroid_A += p.cast<double>();
  s.centroid_A /= static_cast<double>(mesh.positions.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : mesh.positions) {
    const Vector3d d = p.cast<double>() - s.centroid_A;
    C += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  // Eigen sorts eigenvalues ascending: reverse so the main axis comes first.
  for (int k = 0; k < 3; ++k) {
    s.axes.col(k) = es.eigenvectors().col(2 - k);
    s.spread_m[k] = std::sqrt(std::max(0.0, es.eigenvalues()[2 - k]) / static_cast<double>(mesh.positions.size()));
  }
  if (axes != nullptr) s.axes = *axes;
  Vector3d lo = Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : mesh.positions) {
    const Vector3d q = s.axes.transpose() * (p.cast<double>() - s.centroid_A);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  s.extents_m = hi - lo;
  std::sort(s.extents_m.data(), s.extents_m.data() + 3, std::greater<>());
  s.length_m = s.extents_m[0];
  return s;
}

namespace {
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }
bool contains(const std::string& s, const std::string& w) { return s.find(w) != std::string::npos; }

/// Whether reference structure `r` (key `rk`) is a part of the generated whole called `gk`.
bool part_of(const std::string& gk, const std::string& rk, const Structure& r) {
  if (ends_with(rk, " of " + gk)) return true;  // "acromial part of right deltoid", "long head of …"
  if (gk == "liver") return starts_with(rk, "hepatovenous segment") || contains(rk, "caudate lobe");
  if (gk == "heart") return starts_with(rk, "wall of") && (contains(rk, "atrium") || contains(rk, "ventricle"));
  if (gk == "small intestine") {
    return contains(rk, "duodenum") || contains(rk, "jejunum") || contains(rk, "ileum") || contains(rk, "ileocecal");
  }
  if (gk == "large intestine") return ends_with(rk, "colon") || rk == "rectum" || contains(rk, "cecum");
  if (gk == "brain") return r.system == System::Organ && r.segment == core::JointId::Neck;
  if (gk == "skull") {
    for (const char* b : {"frontal bone", "occipital bone", "sphenoid", "ethmoid", "vomer", "parietal bone", "temporal bone",
                          "maxilla", "zygomatic bone", "nasal bone", "lacrimal bone", "palatine bone", "nasal concha"}) {
      if (contains(rk, b)) return true;
    }
  }
  return false;
}
}  // namespace

std::string comparison_key(const std::string& name_in) {
  std::string name = name_in;
  for (auto [from, to] : {std::pair<const char*, const char*>{"little toe", "fifth toe"}, {"oesophagus", "esophagus"}}) {
    for (std::size_t p = name.find(from); p != std::string::npos; p = name.find(from)) name.replace(p, std::strlen(from), to);
  }
  std::string out;
  bool blank = false;
  for (char ch : name) {
    char c = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (c == '_' || c == '-' || std::isspace(static_cast<unsigned char>(c))) {
      blank = !out.empty();
      continue;
    }
    if (blank) out += ' ';
    blank = false;
    out += c;
  }
  return out;
}

Comparison compare_models(const AnatomyModel& generated, const AnatomyModel& reference) {
  Comparison c;
  c.generated_source = generated.source;
  c.reference_source = reference.source;
  std::map<std::string, int> ref_index;
  for (std::size_t i = 0; i < reference.structures.size(); ++i) {
    if (!reference.structures[i].mesh.positions.empty()) ref_index.emplace(comparison_key(reference.structures[i].name), static_cast<int>(i));
  }
  std::map<std::string, bool> used;
  std::vector<double> all_len, bone_len, offsets;
  for (const Structure& g : generated.structures) {
    if (g.mesh.positions.empty()) continue;
    const std::string key = comparison_key(g.name);
    auto it = ref_index.find(key);
    Structure merged;
    int parts = 1;
    if (it == ref_index.end()) {
      parts = 0;
      for (const Structure& r : reference.structures) {
        const std::string rk = comparison_key(r.name);
        if (r.mesh.positions.empty() || !part_of(key, rk, r)) continue;
        merged.mesh.append(r.mesh);
        used[rk] = true;
        ++parts;
      }
      if (parts == 0) {
        c.summary.only_generated.push_back(g.name);
        continue;
      }
    } else {
      used[key] = true;
    }
    const Structure& r = parts == 1 && it != ref_index.end() ? reference.structures[it->second] : merged;
    StructureComparison row;
    row.reference_parts = parts;
    row.name = g.name;
    row.system = g.system;
    row.segment = g.segment;
    row.generated = shape_stats(g.mesh);
    row.reference = shape_stats(r.mesh);
    const Eigen::Isometry3d X_JA = bind_frame(generated, g.segment).inverse();
    const Eigen::Isometry3d X_JA_ref = bind_frame(reference, g.segment).inverse();
    const Vector3d& sr = row.reference.spread_m;
    if (g.system == System::Bone && (sr[1] >= kDegenerateSpread * sr[0] || sr[2] >= kDegenerateSpread * sr[1])) {
      // The generated bone's axes, through the segment frame, into the reference's frame A.
      // (shape_stats keeps the principal spreads whatever axes it measures along.)
      const Eigen::Matrix3d axes = X_JA_ref.linear().transpose() * X_JA.linear() * row.generated.axes;
      row.reference = shape_stats(r.mesh, &axes);
      row.shared_axes = true;
    }
    row.length_diff_pct = pct(row.generated.length_m, row.reference.length_m);
    for (int k = 0; k < 3; ++k) row.extents_diff_pct[k] = pct(row.generated.extents_m[k], row.reference.extents_m[k]);
    // Both in the generated model's segment frame: the reference sits on the same skeleton.
    row.centroid_J_generated = X_JA * row.generated.centroid_A;
    row.centroid_J_reference = X_JA_ref * row.reference.centroid_A;
    row.centroid_offset_m = (row.centroid_J_generated - row.centroid_J_reference).norm();
    ComparisonSummary& s = c.summary;
    ++s.structures;
    all_len.push_back(std::abs(row.length_diff_pct));
    offsets.push_back(row.centroid_offset_m);
    if (g.system == System::Bone) {
      ++s.bones;
      bone_len.push_back(std::abs(row.length_diff_pct));
      if (std::abs(row.length_diff_pct) <= 10.0) ++s.bones_length_within_10;
      if (row.extents_diff_pct.cwiseAbs().maxCoeff() <= 10.0) ++s.bones_extents_within_10;
    } else if (g.system == System::Muscle) {
      ++s.muscles;
    } else if (g.system == System::Organ) {
      ++s.organs;
    }
    c.rows.push_back(row);
  }
  for (const Structure& r : reference.structures) {
    const std::string key = comparison_key(r.name);
    if (!used.count(key) && !r.mesh.positions.empty()) c.summary.only_reference.push_back(r.name);
  }
  c.summary.median_abs_length_diff_pct = median(all_len);
  c.summary.median_bone_abs_length_diff_pct = median(bone_len);
  c.summary.median_centroid_offset_m = median(offsets);
  return c;
}

std::string comparison_markdown(const Comparison& c) {
  const ComparisonSummary& s = c.summary;
  std::ostringstream o;
  char buf[512];
  const std::string reference = c.reference_source == "bodyparts3d" ? "BodyParts3D" : c.reference_source;
  o << "# Generated anatomy vs " << reference << " (measured by `anatomirror model compare --markdown "
    << "docs/anatomy_comparison.md`)\n\n";
  std::snprintf(buf, sizeof buf,
                "%d structures in both (%d bones, %d muscles, %d organs); bones within 10 %%: %d/%d on length, "
                "%d/%d on all three extents; median |length diff| %.1f %% (bones %.1f %%); median centroid offset %.3f m. "
                "%zu structures only in the generated model, %zu only in the reference.\n\n",
                s.structures, s.bones, s.muscles, s.organs, s.bones_length_within_10, s.bones, s.bones_extents_within_10,
                s.bones, s.median_abs_length_diff_pct, s.median_bone_abs_length_diff_pct, s.median_centroid_offset_m,
                s.only_generated.size(), s.only_reference.size());
  o << buf;
  o << "Lengths along the main PCA axis; extents along the PCA axes, sorted; centroid in the segment frame (m); "
       "differences (generated − reference) / reference. ‡: a bone whose reference has two principal spreads "
       "within 3 % of each other (its axes in that plane undefined), measured along the generated bone's axes.\n\n";
  o << "| structure | system | segment | length gen (m) | length ref (m) | Δ length | Δ extents (%) | centroid gen (m) | "
       "centroid ref (m) | offset (m) |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const StructureComparison& r : c.rows) {
    const Vector3d& a = r.centroid_J_generated;
    const Vector3d& b = r.centroid_J_reference;
    std::snprintf(buf, sizeof buf,
                  "| %s | %s | %s | %.3f | %.3f | %+.1f %% | %+.0f / %+.0f / %+.0f | (%.3f, %.3f, %.3f) | (%.3f, %.3f, %.3f) | %.3f |\n",
                  ((r.reference_parts > 1 ? r.name + " (" + std::to_string(r.reference_parts) + " parts)" : r.name) +
                   (r.shared_axes ? " ‡" : "")).c_str(),
                  std::string(name(r.system)).c_str(), std::string(core::joint_name(r.segment)).c_str(),
                  r.generated.length_m, r.reference.length_m, r.length_diff_pct, r.extents_diff_pct[0], r.extents_diff_pct[1],
                  r.extents_diff_pct[2], a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), r.centroid_offset_m);
    o << buf;
  }
  return o.str();
}

std::string comparison_json(const Comparison& c) {
  const ComparisonSummary& s = c.summary;
  json rows = json::array();
  for (const StructureComparison& r : c.rows) {
    rows.push_back({{"name", r.name},
                    {"system", std::string(name(r.system))},
                    {"segment", std::string(core::joint_name(r.segment))},
                    {"length_generated_m", r.generated.length_m},
                    {"length_reference_m", r.reference.length_m},
                    {"length_diff_pct", r.length_diff_pct},
                    {"extents_generated_m", v3(r.generated.extents_m)},
                    {"extents_reference_m", v3(r.reference.extents_m)},
                    {"extents_diff_pct", v3(r.extents_diff_pct)},
                    {"centroid_segment_generated_m", v3(r.centroid_J_generated)},
                    {"centroid_segment_reference_m", v3(r.centroid_J_reference)},
                    {"centroid_offset_m", r.centroid_offset_m},
                    {"reference_parts", r.reference_parts},
                    {"spread_reference_m", v3(r.reference.spread_m)},
                    {"shared_axes", r.shared_axes}});
  }
  json doc = {{"generated", c.generated_source},
              {"reference", c.reference_source},
              {"summary",
               {{"structures", s.structures},
                {"bones", s.bones},
                {"muscles", s.muscles},
                {"organs", s.organs},
                {"bones_length_within_10pct", s.bones_length_within_10},
                {"bones_extents_within_10pct", s.bones_extents_within_10},
                {"median_abs_length_diff_pct", s.median_abs_length_diff_pct},
                {"median_bone_abs_length_diff_pct", s.median_bone_abs_length_diff_pct},
                {"median_centroid_offset_m", s.median_centroid_offset_m},
                {"only_generated", s.only_generated},
                {"only_reference", s.only_reference}}},
              {"rows", rows}};
  return doc.dump(2);
}

}  // namespace anatomirror::anatomy
