#pragma once
// The HTML page `track --html` writes beside report.json: the figures a user looks at first
// (bone lengths true vs estimated, position error and jitter before and after tracking, a
// joint's trajectory raw / tracked / true), as inline SVG, no scripts, no downloads.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatomirror/core/body.hpp"

namespace anatomirror::apps {

namespace html_detail {

inline std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

inline std::string num(double v, int digits = 1) {
  if (!std::isfinite(v)) return "–";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

struct Series {
  std::string name, colour;
  std::vector<double> values;
};

/// Grouped horizontal bars: one group per label, one bar per series.
inline std::string bars(const std::vector<std::string>& labels, const std::vector<Series>& series,
                        const std::string& unit, int digits) {
  const int row = 8 * static_cast<int>(series.size()) + 8, left = 200, width = 460;
  const int height = row * static_cast<int>(labels.size()) + 40;
  double vmax = 1e-12;
  for (const auto& s : series) {
    for (double v : s.values) {
      if (std::isfinite(v)) vmax = std::max(vmax, v);
    }
  }
  std::string o = "<svg xmlns='http://www.w3.org/2000/svg' width='" + std::to_string(left + width + 80) + "' height='" +
                  std::to_string(height) + "' font-family='sans-serif' font-size='11'>";
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const int y0 = 10 + row * static_cast<int>(i);
    o += "<text x='" + std::to_string(left - 6) + "' y='" + std::to_string(y0 + row / 2 + 2) +
         "' text-anchor='end'>" + esc(labels[i]) + "</text>";
    for (std::size_t k = 0; k < series.size(); ++k) {
      const double v = i < series[k].values.size() ? series[k].values[i] : NAN;
      if (!std::isfinite(v)) continue;
      const int w = static_cast<int>(width * v / vmax);
      const int y = y0 + 2 + 8 * static_cast<int>(k);
      o += "<rect x='" + std::to_string(left) + "' y='" + std::to_string(y) + "' width='" + std::to_string(w) +
           "' height='7' fill='" + series[k].colour + "'><title>" + esc(series[k].name) + ": " + num(v, digits) + " " +
           unit + "</title></rect>";
      o += "<text x='" + std::to_string(left + w + 4) + "' y='" + std::to_string(y + 7) + "' font-size='9'>" +
           num(v, digits) + "</text>";
    }
  }
  int x = left;
  for (const auto& s : series) {
    o += "<rect x='" + std::to_string(x) + "' y='" + std::to_string(height - 18) + "' width='10' height='10' fill='" +
         s.colour + "'/><text x='" + std::to_string(x + 14) + "' y='" + std::to_string(height - 9) + "'>" + esc(s.name) +
         " (" + unit + ")</text>";
    x += 170;
  }
  return o + "</svg>";
}

/// Lines over time (seconds on x).
inline std::string lines(const std::vector<double>& t_s, const std::vector<Series>& series, const std::string& unit) {
  const int left = 50, width = 760, height = 240, top = 10, bottom = 40;
  double lo = 1e300, hi = -1e300;
  for (const auto& s : series) {
    for (double v : s.values) {
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
  }
  if (!(hi > lo)) {
    lo -= 1;
    hi += 1;
  }
  const double t0 = t_s.empty() ? 0 : t_s.front(), t1 = t_s.empty() ? 1 : std::max(t_s.back(), t0 + 1e-6);
  auto X = [&](double t) { return left + width * (t - t0) / (t1 - t0); };
  auto Y = [&](double v) { return top + (height - top - bottom) * (hi - v) / (hi - lo); };
  std::string o = "<svg xmlns='http://www.w3.org/2000/svg' width='" + std::to_string(left + width + 20) + "' height='" +
                  std::to_string(height) + "' font-family='sans-serif' font-size='11'>";
  o += "<rect x='" + std::to_string(left) + "' y='" + std::to_string(top) + "' width='" + std::to_string(width) +
       "' height='" + std::to_string(height - top - bottom) + "' fill='none' stroke='#999'/>";
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + (hi - lo) * k / 4.0;
    o += "<text x='" + std::to_string(left - 4) + "' y='" + num(Y(v) + 4, 0) + "' text-anchor='end'>" + num(v, 2) +
         "</text>";
    const double t = t0 + (t1 - t0) * k / 4.0;
    o += "<text x='" + num(X(t), 0) + "' y='" + std::to_string(height - bottom + 14) + "' text-anchor='middle'>" +
         num(t, 1) + " s</text>";
  }
  int lx = left;
  for (const auto& s : series) {
    std::string path;
    bool pen = false;
    for (std::size_t i = 0; i < s.values.size() && i < t_s.size(); ++i) {
      if (!std::isfinite(s.values[i])) {
        pen = false;
        continue;
      }
      path += (pen ? " L" : " M") + num(X(t_s[i]), 1) + " " + num(Y(s.values[i]), 1);
      pen = true;
    }
    o += "<path d='" + path + "' fill='none' stroke='" + s.colour + "' stroke-width='1.2'/>";
    o += "<rect x='" + std::to_string(lx) + "' y='" + std::to_string(height - 16) + "' width='10' height='10' fill='" +
         s.colour + "'/><text x='" + std::to_string(lx + 14) + "' y='" + std::to_string(height - 7) + "'>" + esc(s.name) +
         " (" + unit + ")</text>";
    lx += 150;
  }
  return o + "</svg>";
}

/// Joint `j` coordinate `c` of body `id` per frame (NaN where absent).
inline std::vector<double> track_of(const core::BodyStream& s, std::uint64_t id, core::JointId j, int c) {
  std::vector<double> v;
  v.reserve(s.frames.size());
  for (const auto& f : s.frames) {
    double x = NAN;
    for (const auto& b : f.bodies) {
      if (b.id == id && b[j].state != core::TrackingState::NotTracked) x = b[j].p_D[c];
    }
    v.push_back(x);
  }
  return v;
}

}  // namespace html_detail

/// The page for `report` (the track report JSON), with `raw`, `tracked` and (if not empty)
/// `truth` streams of the main body `main_id`.
inline std::string report_html(const nlohmann::json& report, const core::BodyStream& raw, const core::BodyStream& tracked,
                               const core::BodyStream& truth, std::uint64_t main_id,
                               const nlohmann::json* eta = nullptr) {
  using namespace html_detail;
  const bool has_truth = report.contains("truth");
  std::string o =
      "<!DOCTYPE html><html><head><meta charset='utf-8'><title>anatomirror report</title><style>"
      "body{font-family:sans-serif;max-width:900px;margin:2em auto;color:#222}table{border-collapse:collapse}"
      "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eee}td:first-child{text-align:left}"
      "</style></head><body><h1>anatomirror: tracking report</h1>";
  o += "<p>Input: " + esc(report.value("source", std::string())) + "<br>Frames: " +
       std::to_string(report.value("frames", 0)) + ", filter " + esc(report.value("filter", std::string())) +
       ", anatomirror " + esc(report.value("software_version", std::string())) + "</p>";
  const auto& r = report;
  o += "<h2>Summary</h2><table><tr><th>figure</th><th>raw (sensor)</th><th>tracked</th></tr>";
  auto row = [&](const std::string& label, double a, double b, int d) {
    o += "<tr><td>" + esc(label) + "</td><td>" + num(a, d) + "</td><td>" + num(b, d) + "</td></tr>";
  };
  row("bone length CV, worst bone (%)", 100 * r["raw"].value("bone_length_cv_max", NAN),
      100 * r["filtered"].value("bone_length_cv_max", NAN), 2);
  row("jitter, median over joints (mm)", r["raw"].value("jitter_mm_median", NAN),
      r["filtered"].value("jitter_mm_median", NAN), 2);
  row("jitter, robust: median over joints of the median |second difference| (mm)",
      r["raw"].value("jitter_mm_robust", NAN), r["filtered"].value("jitter_mm_robust", NAN), 2);
  row("Inferred joint samples (%)", 100 * r["raw"].value("inferred_fraction", NAN),
      100 * r["filtered"].value("inferred_fraction", NAN), 1);
  row("joint-limit violations", r["raw"].value("limit_violations", 0), r["filtered"].value("limit_violations", 0), 0);
  if (has_truth) {
    const auto& t = r["truth"];
    row("position error vs truth, mean (mm)", t["raw"].value("position_error_mm_mean", NAN),
        t["filtered"].value("position_error_mm_mean", NAN), 1);
    row("position error vs truth, 95th percentile (mm)", t["raw"].value("position_error_mm_p95", NAN),
        t["filtered"].value("position_error_mm_p95", NAN), 1);
    row("lag behind truth (ms)", t["raw"].value("lag_ms", NAN), t["filtered"].value("lag_ms", NAN), 0);
  }
  o += "</table>";
  if (has_truth && r["truth"].contains("bone_lengths")) {
    const auto& bl = r["truth"]["bone_lengths"];
    o += "<h2>Bone lengths: true vs estimated</h2><p>Mean error " +
         num(r["truth"].value("bone_length_error_pct_mean", NAN), 2) + " %, worst " +
         num(r["truth"].value("bone_length_error_pct_max", NAN), 2) + " %; true stature " +
         num(r["truth"].value("stature_m", NAN), 3) + " m.</p>";
    std::vector<std::string> labels;
    Series t{"true", "#4a7", {}}, e{"estimated", "#d64", {}};
    for (auto it = bl.begin(); it != bl.end(); ++it) {
      labels.push_back(it.key());
      t.values.push_back(1000 * it.value().value("true_m", NAN));
      e.values.push_back(1000 * it.value().value("estimated_m", NAN));
    }
    o += bars(labels, {t, e}, "mm", 0);
  }
  if (has_truth) {
    o += "<h2>Position error per joint, before and after tracking</h2>";
    std::vector<std::string> labels;
    Series a{"raw", "#d64", {}}, b{"tracked", "#47c", {}};
    for (int j = 0; j < core::kJointCount; ++j) {
      const std::string name(core::joint_name(core::joint_at(j)));
      labels.push_back(name);
      a.values.push_back(r["truth"]["raw"]["position_error_mm_by_joint"].value(name, NAN));
      b.values.push_back(r["truth"]["filtered"]["position_error_mm_by_joint"].value(name, NAN));
    }
    o += bars(labels, {a, b}, "mm", 0);
  }
  o += "<h2>Right wrist height over time</h2>";
  std::vector<double> t_s;
  for (const auto& f : raw.frames) t_s.push_back((f.timestamp_us - raw.frames.front().timestamp_us) * 1e-6);
  std::vector<Series> s{{"raw", "#d64", track_of(raw, main_id, core::JointId::WristRight, 1)},
                        {"tracked", "#47c", track_of(tracked, main_id, core::JointId::WristRight, 1)}};
  if (!truth.frames.empty()) s.push_back({"true", "#4a7", track_of(truth, main_id, core::JointId::WristRight, 1)});
  o += lines(t_s, s, "m");
  if (eta != nullptr && eta->contains("per_frame") && eta->contains("region_names")) {
    // render --eta (before only) or run --report (before and after the image-space correction).
    const bool corrected = eta->value("correction", false);
    o += std::string("<h2>&eta; over time, per region") + (corrected ? ", before and after the image-space correction" : " (before correction)") +
         "</h2><p>&eta; = anatomy pixels inside the user's silhouette / anatomy pixels (paper &sect;5, Fig. 24), on "
         "the depth grid. Before: " + num(eta->value("eta_before_mean", NAN), 4) + " &plusmn; " +
         num(eta->value("eta_before_std", NAN), 4);
    if (corrected) {
      o += "; after: " + num(eta->value("eta_after_mean", NAN), 4) + " &plusmn; " + num(eta->value("eta_after_std", NAN), 4) +
           ". The anatomy covers " + num(100 * eta->value("coverage_before_mean", NAN), 1) + " % of the user's silhouette "
           "before and " + num(100 * eta->value("coverage_after_mean", NAN), 1) + " % after (a correction that only "
           "shrank the anatomy would lower it).</p>";
    } else {
      o += "; the anatomy covers " + num(100 * eta->value("coverage_mean", NAN), 1) + " % of the user's silhouette on average.</p>";
    }
    const std::array<const char*, 5> colours{"#555", "#d64", "#e9a23b", "#47c", "#4a7"};
    for (const char* key : {"eta_before", "eta_after", "eta"}) {
      std::vector<double> t;
      std::vector<Series> regions(5);
      for (int r = 0; r < 5; ++r) {
        regions[r].name = (*eta)["region_names"][static_cast<std::size_t>(r)].get<std::string>();
        regions[r].colour = colours[static_cast<std::size_t>(r)];
      }
      bool any = false;
      for (const auto& f : (*eta)["per_frame"]) {
        if (!f.contains(key) || !f[key].is_array() || f[key].size() < 5) continue;
        any = true;
        t.push_back(f.value("t_s", 0.0));
        for (int r = 0; r < 5; ++r) {
          const auto& v = f[key][static_cast<std::size_t>(r)];
          regions[r].values.push_back(v.is_number() ? v.get<double>() : NAN);
        }
      }
      if (!any) continue;
      if (std::string(key) == "eta_before") o += "<h3>before</h3>";
      if (std::string(key) == "eta_after") o += "<h3>after</h3>";
      o += lines(t, regions, "eta");
    }
  }
  o += "<p>Every figure here is computed by anatomirror from this input; report.json has them all.</p></body></html>\n";
  return o;
}

}  // namespace anatomirror::apps
