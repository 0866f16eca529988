// `anatomirror track`: the enhanced body tracking of paper §3 on a recorded stream, with the
// quality report of docs/formats.md (raw and filtered side by side). With --out-dir, batch
// mode: several inputs or folders of them, one tracked stream and report each, a summary
// (docs/RELIABILITY.md, "Batch mode"). SIGINT/SIGTERM stop at the next frame ("Interrupts").
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "anatomirror/io/mkv.hpp"
#include "anatomirror/io/readers.hpp"
#include "anatomirror/metrics/stream_metrics.hpp"
#include "anatomirror/synth/kinect_noise.hpp"
#include "anatomirror/synth/scripted_motion.hpp"
#include "anatomirror/track/tracker.hpp"
#include "batch_inputs.hpp"
#include "camera_json.hpp"
#include "commands.hpp"
#include "write_file.hpp"
#include "interrupt.hpp"
#include "osc_report.hpp"
#include "progress.hpp"
#include "report_html.hpp"
#include "tracked_take.hpp"

namespace anatomirror::apps {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct TrackArgs {
  std::vector<std::string> inputs;  // one, or with out_dir any number (files, folders, builtin…)
  std::string out_dir;              // batch mode
  std::string out = "tracked.json";
  std::string report = "report.json";
  std::string html;
  std::string eta;  // render --eta's JSON, plotted in the HTML page
  std::string bodies;  // --bodies: an Azure Kinect .mkv's body-tracking JSON (io/mkv.hpp)
  std::string filter = "kalman";
  std::string holt_preset = "default";
  double kalman_accel_scale = -1;
  double kalman_lead_ms = 0.0;
  double kalman_adapt = -1;
  double oneeuro_min_cutoff = -1, oneeuro_beta = -1;
  double kalman_gate = -1;
  double noise_offset_scale = 1.0;
  double noise_swap_rate = -1;
  bool no_constraints = false;
  bool no_fixed_lengths = false;
  bool no_swap_repair = false;
  bool no_pre_constrain = true;  // the default (TrackerOptions::pre_constrain); --pre-constrain turns it on
  bool online = false;
  std::string kalman_preset = "balanced";
  bool add_noise = false;
  std::uint64_t noise_seed = 1;
  bool quiet = false;
  double idle_timeout = -1;  // --idle-timeout: an osc:// input ends after this many silent seconds
};


json quality_json(const metrics::StreamQuality& q) {
  json by_joint = json::object();
  for (int i = 0; i < core::kJointCount; ++i) {
    if (q.violations_by_joint[i]) by_joint[std::string(core::joint_name(core::joint_at(i)))] = q.violations_by_joint[i];
  }
  return json{{"frames", q.frames},
              {"limit_violations_by_joint", by_joint},
              {"bone_length_cv_max", q.bone_length_cv_max},
              {"bone_length_cv_max_bone", q.bone_length_cv_max_bone},
              {"jitter_mm_median", q.jitter_mm_median},
              {"bone_length_cv_median", q.bone_length_cv_median},
              {"jitter_mm_robust", q.jitter_mm_robust},
              {"inferred_fraction", q.inferred_fraction},
              {"limit_violations", q.limit_violations},
              {"joint_frames_checked", q.joint_frames_checked}};
}

json truth_json(const metrics::TruthComparison& c) {
  json by_joint = json::object();
  for (int i = 0; i < core::kJointCount; ++i) {
    by_joint[std::string(core::joint_name(core::joint_at(i)))] = c.position_error_mm_by_joint[i];
  }
  return json{{"position_error_mm_mean", c.position_error_mm_mean},
              {"position_error_mm_by_joint", by_joint},
              {"position_error_mm_median", c.position_error_mm_median},
              {"position_error_mm_p95", c.position_error_mm_p95},
              {"lag_ms", c.lag_ms},
              {"samples", c.samples}};
}

json vec3(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }


// The tracker's options from the arguments (the same for every input of a batch).
Result<track::TrackerOptions> tracker_options(const TrackArgs& a) {
  track::TrackerOptions options;
  auto kind = track::filter_from_name(a.filter);
  if (!kind) return kind.error();
  options.filter.kind = *kind;
  auto holt = track::HoltOptions::preset(a.holt_preset);
  if (!holt) return holt.error();
  options.filter.holt = *holt;
  if (a.kalman_preset == "smooth") options.filter.kalman.accel_scale = 0.3;
  else if (a.kalman_preset == "balanced") options.filter.kalman.accel_scale = 1.0;
  else if (a.kalman_preset == "responsive") options.filter.kalman.accel_scale = 4.0;
  else return make_error("unknown Kalman preset '", a.kalman_preset, "' (expected smooth, balanced or responsive)");
  if (a.kalman_accel_scale >= 0) options.filter.kalman.accel_scale = a.kalman_accel_scale;
  options.filter.kalman.lead_s = a.kalman_lead_ms * 1e-3;
  if (a.kalman_adapt >= 0) options.filter.kalman.adapt_rate = a.kalman_adapt;
  if (a.oneeuro_min_cutoff >= 0) options.filter.one_euro.min_cutoff_hz = a.oneeuro_min_cutoff;
  if (a.oneeuro_beta >= 0) options.filter.one_euro.beta = a.oneeuro_beta;
  if (a.kalman_gate >= 0) options.filter.kalman.gate_chi2 = a.kalman_gate;
  options.fixed_lengths = !a.no_fixed_lengths;
  options.joint_limits = !a.no_constraints && !a.no_fixed_lengths;
  options.swaps.enabled = !a.no_swap_repair;
  options.pre_constrain = !a.no_pre_constrain;
  if (auto s = options.validate(); !s) return s.error();
  return options;
}

Result<synth::NoiseOptions> noise_options(const TrackArgs& a) {
  synth::NoiseOptions no;
  no.seed = a.noise_seed;
  no.offset_scale = a.noise_offset_scale;
  if (a.noise_swap_rate >= 0) no.swap_rate = a.noise_swap_rate;
  if (auto s = no.validate(); !s) return s.error();
  return no;
}

// What tracking one input came to: for the single form's exit code and batch's summary.
struct TrackOutcome {
  enum class Kind { Ok, Failed, Interrupted } kind = Kind::Ok;
  std::string error;               // Failed
  std::string source;              // the input as its reader names it
  std::size_t frames = 0;          // frames in the input
  std::size_t frames_tracked = 0;  // frames tracked and written (fewer when interrupted)
  std::size_t bodies = 0;
  std::string main_body;
  bool written = false;            // the outputs were written
};

TrackOutcome failed(std::string message) {
  TrackOutcome o;
  o.kind = TrackOutcome::Kind::Failed;
  o.error = std::move(message);
  return o;
}

// Tracks `input` into `out` and `report` (and `html` unless empty). `verbose`: print the
// figures on stdout as the single form does. Interrupted (interrupt.hpp): stops at the next
// frame and writes the frames tracked so far, or nothing if none were.
TrackOutcome track_one(const TrackArgs& a, const track::TrackerOptions& options, const std::string& input_name,
                       const fs::path& out_path, const fs::path& report_path, const std::string& html, bool verbose) {
  auto fail = [](const std::string& msg) { return failed(msg); };
  auto stopped = [](std::size_t frames) {
    TrackOutcome o;
    o.kind = TrackOutcome::Kind::Interrupted;
    o.frames = frames;
    return o;
  };
  // Input: a file or folder, or "builtin" (the project's scripted motion, anchors §5 body).
  const bool osc = a.idle_timeout >= 0 && io::is_osc_url(input_name);
  auto source = !a.bodies.empty() ? io::open_source(input_name, a.bodies)
                : open_input(osc ? io::osc_url_with(input_name, "idle_timeout", std::to_string(a.idle_timeout)) : input_name);
  if (!source) return fail(source.error().message);
  Result<core::BodyStream> loaded = bodies_of(**source);
  if (!loaded) return fail(loaded.error().message);
  log_osc_end("track", **source);
  if (interrupted()) return stopped(loaded->frames.size());
  core::BodyStream truth = std::move(*loaded);
  core::BodyStream input = truth;
  // Ground truth: --add-noise makes the input the truth; a virtual-Kinect recording brings its own.
  std::optional<kinect::GroundTruth> ground_truth;
  if (const fs::path gt_file = kinect::ground_truth_beside(input_name); !a.add_noise && !gt_file.empty()) {
    auto gt = kinect::read_ground_truth(gt_file);
    if (!gt) return fail(gt.error().message);
    if (gt->joints.frames.size() != input.frames.size()) {
      return fail(gt->joints.source + ": " + std::to_string(gt->joints.frames.size()) + " frames, the recording " +
                  std::to_string(input.frames.size()));
    }
    truth = gt->joints;
    ground_truth = std::move(*gt);
  }
  // The virtual Kinect played live ("builtin…") holds its true joints (not its bone lengths).
  bool live_truth = false;
  if (!a.add_noise && !ground_truth) {
    if (auto live = kinect::live_ground_truth(**source); live && live->joints.frames.size() == input.frames.size()) {
      truth = std::move(live->joints);
      live_truth = true;
    }
  }
  const bool has_truth = a.add_noise || ground_truth.has_value() || live_truth;
  synth::NoiseLog noise_log;
  if (a.add_noise) {
    auto no = noise_options(a);
    if (!no) return fail(no.error().message);
    input = synth::add_kinect_noise(truth, *no, &noise_log);
    input.source = truth.source + " + Kinect noise (seed " + std::to_string(a.noise_seed) + ")";
  }

  track::Tracker tracker(options);
  if (!a.online) {
    if (auto s = tracker.prepare(input); !s) return fail(s.error().message);
  }
  if (interrupted()) return stopped(input.frames.size());

  // Track, keeping the output as a stream of the same shape.
  core::BodyStream output;
  output.source = input.source;
  output.nominal_fps = input.nominal_fps;
  output.frames.reserve(input.frames.size());
  const bool show = !a.quiet && (isatty(STDERR_FILENO) || input.frames.size() > 300);
  int body_frames = 0;
  // Stream faults the tracker met (track::TrackStatus, SkippedBody), counted over all bodies.
  std::map<std::string, int> continuity_counts, skipped_counts;
  int non_finite_joints = 0;
  const std::size_t total = input.frames.size();
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < total; ++i) {
    if (interrupted()) break;
    const track::TrackedFrame tf = tracker.update(input.frames[i]);
    core::BodyFrame f;
    f.timestamp_us = tf.timestamp_us;
    for (const auto& b : tf.bodies) {
      f.bodies.push_back(b.body);
      if (b.status.continuity != track::TrackStatus::Continuity::Continued) {
        ++continuity_counts[std::string(track::continuity_name(b.status.continuity))];
      }
      non_finite_joints += b.status.non_finite;
    }
    for (const auto& sk : tf.skipped) ++skipped_counts[std::string(track::skip_reason_name(sk.reason))];
    body_frames += static_cast<int>(f.bodies.size());
    output.frames.push_back(std::move(f));
    if (i % 50 == 0 || i + 1 == total) progress("tracking", i, total, show);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Interrupted: the frames so far are the take (offline, the skeleton still comes from the
  // whole take, so they are exactly what a full run gives for them); none: nothing written.
  const std::size_t done = output.frames.size();
  const bool cut = done < total;
  if (cut) {
    if (show) std::fprintf(stderr, "\n");
    if (done == 0) return stopped(total);
    input.frames.resize(done);
    if (truth.frames.size() > done) truth.frames.resize(done);
    if (noise_log.swapped.size() > done) noise_log.swapped.resize(done);
  }
  const auto main_id = tracker.main_body();
  if (!main_id) {
    if (cut) return stopped(total);
    return fail(input.source + ": no body could be tracked");
  }

  // Report: every body, raw vs filtered; the main body's figures also at the top level.
  json report;
  report["source"] = input.source;
  report["software_version"] = ANATOMIRROR_VERSION;
  report["frames"] = input.frames.size();
  if (const auto* osc_source = io::as_osc_source(**source)) report["osc"] = osc_stats_json(*osc_source);
  report["colour_camera"] = colour_camera_json((*source)->info());
  report["depth_camera"] = depth_camera_json((*source)->info());
  if (cut) {
    report["interrupted"] = true;
    report["frames_in_input"] = total;
  }
  report["filter"] = a.filter;
  report["constraints"] = options.joint_limits;
  report["fixed_lengths"] = options.fixed_lengths;
  report["main_body"] = std::to_string(*main_id);
  report["body_frames"] = body_frames;
  report["us_per_frame"] = body_frames ? seconds * 1e6 / body_frames : 0.0;
  report["stream_faults"] = {{"body_frames", continuity_counts},
                             {"non_finite_joints", non_finite_joints},
                             {"skipped_body_frames", skipped_counts}};
  report["bodies"] = json::array();
  for (const auto& [id, bt] : tracker.bodies()) {
    const auto raw = metrics::series_of(input, id);
    const auto out = metrics::series_of(output, id);
    json b;
    b["id"] = std::to_string(id);
    b["main"] = id == *main_id;
    b["frames"] = tracker.frames_seen().at(id);
    b["raw"] = quality_json(metrics::measure_quality(raw, *tracker.model_as_given(id)));
    b["filtered"] = quality_json(metrics::measure_quality(out, bt.model()));
    b["swaps_detected"] = bt.swap_events();
    b["flips_detected"] = bt.flip_events() + (tracker.back_facing(id) ? 1 : 0);
    b["back_facing"] = tracker.back_facing(id);
    b["swapped_frames"] = bt.swapped_frames();
    b["outliers_rejected"] = bt.rejected_measurements();
    b["outliers_demoted"] = bt.demoted_measurements();
    json lengths;
    for (const core::Bone& bone : core::bones()) {
      lengths[std::string(core::joint_name(bone.child))] = bt.model().length_m[core::index(bone.child)];
    }
    b["bone_lengths_m"] = lengths;
    if (has_truth) {
      const auto gt = metrics::series_of(truth, id);
      const double period = 1.0 / input.nominal_fps;
      b["truth"] = {{"raw", truth_json(metrics::compare_to_truth(raw, gt, period))},
                    {"filtered", truth_json(metrics::compare_to_truth(out, gt, period))}};
      int injected = 0;
      for (size_t i = 0; i < noise_log.swapped.size(); ++i) {
        injected += noise_log.swapped[i] && (i == 0 || !noise_log.swapped[i - 1]);
      }
      b["truth"]["swaps_injected"] = injected;
      if (ground_truth) {
        json bl = json::object();
        double sum = 0.0, worst = 0.0;
        for (const core::Bone& bone : core::bones()) {
          const double t = ground_truth->bone_length_m[core::index(bone.child)];
          const double e = bt.model().length_m[core::index(bone.child)];
          const double pct = 100.0 * std::abs(e - t) / t;
          sum += pct;
          worst = std::max(worst, pct);
          bl[kinect::bone_name(bone)] = {{"true_m", t}, {"estimated_m", e}, {"error_pct", pct}};
        }
        b["truth"]["bone_lengths"] = bl;
        b["truth"]["bone_length_error_pct_mean"] = sum / core::kBoneCount;
        b["truth"]["bone_length_error_pct_max"] = worst;
        b["truth"]["stature_m"] = ground_truth->stature_m;
      }
    }
    if (id == *main_id) {
      for (const char* key : {"raw", "filtered", "swaps_detected", "flips_detected", "swapped_frames",
                              "outliers_rejected", "outliers_demoted", "back_facing"}) {
        report[key] = b[key];
      }
      if (has_truth) report["truth"] = b["truth"];
    }
    report["bodies"].push_back(b);
  }

  // Tracked stream.
  json tracked;
  tracked["format"] = "anatomirror-tracked";
  tracked["version"] = 1;
  tracked["software_version"] = ANATOMIRROR_VERSION;
  tracked["source"] = input.source;
  tracked["filter"] = a.filter;
  tracked["constraints"] = options.joint_limits;
  tracked["main_body"] = std::to_string(*main_id);
  tracked["units"] = {{"position", "m"}, {"time", "us"},
                      {"frame", "Kinect v2 camera space: +x toward a facing person's right, +y up, +z away from the sensor"},
                      {"orientation", "segment frame in camera space, quaternion w x y z; identity = rest pose facing the sensor"}};
  tracked["joints"] = json::array();
  for (int i = 0; i < core::kJointCount; ++i) tracked["joints"].push_back(core::joint_name(core::joint_at(i)));
  tracked["frames"] = json::array();
  for (const auto& f : output.frames) {
    json jf{{"timestamp_us", f.timestamp_us}, {"bodies", json::array()}};
    for (const auto& b : f.bodies) {
      json pos = json::array(), rot = json::array(), st = json::array();
      for (const auto& j : b.joints) {
        pos.push_back(vec3(j.p_D));
        rot.push_back(json::array({j.q_DJ.w(), j.q_DJ.x(), j.q_DJ.y(), j.q_DJ.z()}));
        st.push_back(static_cast<int>(j.state));
      }
      jf["bodies"].push_back({{"id", std::to_string(b.id)}, {"positions", pos}, {"orientations_wxyz", rot}, {"states", st}});
    }
    tracked["frames"].push_back(jf);
  }
  if (cut) tracked["interrupted"] = true;
  if (auto s = write_atomically(out_path, tracked.dump()); !s) return fail(s.error().message);
  if (auto s = write_atomically(report_path, report.dump(2) + "\n"); !s) return fail(s.error().message);
  if (!html.empty()) {
    std::optional<json> eta;
    if (!a.eta.empty()) {
      std::ifstream in(a.eta, std::ios::binary);
      if (!in) return fail(a.eta + ": cannot open (--eta: the JSON `render --eta` or `run --report` writes)");
      try {
        eta = json::parse(in);
      } catch (const json::exception& e) {
        return fail(a.eta + ": invalid JSON: " + e.what());
      }
    }
    const std::string page =
        report_html(report, input, output, has_truth ? truth : core::BodyStream{}, *main_id, eta ? &*eta : nullptr);
    if (auto s = write_atomically(html, page); !s) return fail(s.error().message);
  }

  TrackOutcome outcome;
  outcome.kind = cut ? TrackOutcome::Kind::Interrupted : TrackOutcome::Kind::Ok;
  outcome.source = input.source;
  outcome.frames = total;
  outcome.frames_tracked = done;
  outcome.bodies = tracker.bodies().size();
  outcome.main_body = std::to_string(*main_id);
  outcome.written = true;
  if (!verbose) return outcome;
  const json& r = report;
  if (cut) std::cout << "interrupted (" << interrupt_name() << ") after " << done << " of " << total << " frames\n";
  std::cout << "tracked " << input.frames.size() << " frames of " << input.source << " (" << tracker.bodies().size()
            << " bod" << (tracker.bodies().size() == 1 ? "y" : "ies") << ", main " << *main_id << ")\n"
            << "  bone length CV max: raw " << r["raw"]["bone_length_cv_max"].get<double>() << ", filtered "
            << r["filtered"]["bone_length_cv_max"].get<double>() << "\n"
            << "  jitter median (mm): raw " << r["raw"]["jitter_mm_median"].get<double>() << ", filtered "
            << r["filtered"]["jitter_mm_median"].get<double>() << "\n"
            << "  limit violations:   raw " << r["raw"]["limit_violations"].get<int>() << ", filtered "
            << r["filtered"]["limit_violations"].get<int>() << "\n"
            << "  swaps repaired: " << r["swaps_detected"].get<int>() << ", " << r["us_per_frame"].get<double>()
            << " us per body-frame\n";
  if (has_truth) {
    std::cout << "  position error vs truth (mm, mean): raw " << r["truth"]["raw"]["position_error_mm_mean"].get<double>()
              << ", filtered " << r["truth"]["filtered"]["position_error_mm_mean"].get<double>() << "; lag (ms) "
              << r["truth"]["filtered"]["lag_ms"].get<double>() << "\n";
  }
  std::cout << "wrote " << out_path.string() << " and " << report_path.string() << "\n";
  return outcome;
}

// ---- batch mode ----------------------------------------------------------------------------

int run_batch(const TrackArgs& a, const track::TrackerOptions& options) {
  auto usage = [](const std::string& msg) {
    std::cerr << "anatomirror track: error: " << msg << "\n";
    return 1;
  };
  const fs::path dir(a.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    return usage("--out-dir " + a.out_dir + ": cannot create the folder" + (ec ? " (" + ec.message() + ")" : ""));
  }
  const std::vector<BatchItem> items = expand_inputs(a.inputs);
  struct Row {
    const BatchItem* item;
    TrackOutcome outcome;
    bool skipped = false;  // not started: interrupted before
  };
  std::vector<Row> rows;
  for (std::size_t k = 0; k < items.size(); ++k) {
    const BatchItem& it = items[k];
    Row row{&it, {}};
    if (interrupted()) {
      row.skipped = true;
    } else if (!it.error.empty()) {
      row.outcome = failed(it.error);
    } else {
      if (!a.quiet) std::fprintf(stderr, "[%zu/%zu] %s\n", k + 1, items.size(), it.input.c_str());
      row.outcome = track_one(a, options, it.input, dir / (it.name + ".tracked.json"), dir / (it.name + ".report.json"),
                              "", false);
    }
    if (row.outcome.kind == TrackOutcome::Kind::Failed) {
      std::cerr << "anatomirror track: error: " << row.outcome.error << "\n";
    }
    rows.push_back(std::move(row));
  }

  // Summary: a table on stdout and summary.json in the output folder.
  int ok = 0, bad = 0, cut = 0, skipped = 0;
  json files = json::array();
  std::size_t width = 4;
  for (const Row& r : rows) width = std::max(width, r.item->input.size());
  width = std::min<std::size_t>(width, 60);
  std::printf("%-*s  %7s  %6s  %s\n", static_cast<int>(width), "file", "frames", "bodies", "status");
  for (const Row& r : rows) {
    json f{{"input", r.item->input}, {"name", r.item->name}};
    std::string frames = "-", bodies = "-", status;
    if (r.skipped) {
      ++skipped;
      status = "skipped (interrupted before)";
      f["status"] = "skipped";
    } else if (r.outcome.kind == TrackOutcome::Kind::Failed) {
      ++bad;
      status = "error: " + r.outcome.error;
      f["status"] = "failed";
      f["error"] = r.outcome.error;
    } else {
      const bool interrupted_here = r.outcome.kind == TrackOutcome::Kind::Interrupted;
      if (interrupted_here) {
        ++cut;
      } else {
        ++ok;
      }
      f["status"] = interrupted_here ? "interrupted" : "ok";
      f["frames"] = r.outcome.frames;
      f["frames_tracked"] = r.outcome.frames_tracked;
      frames = std::to_string(r.outcome.frames_tracked);
      if (r.outcome.written) {
        f["source"] = r.outcome.source;
        f["bodies"] = r.outcome.bodies;
        f["main_body"] = r.outcome.main_body;
        f["tracked"] = r.item->name + ".tracked.json";
        f["report"] = r.item->name + ".report.json";
        bodies = std::to_string(r.outcome.bodies);
      }
      status = interrupted_here ? "interrupted after " + std::to_string(r.outcome.frames_tracked) + " of " +
                                      std::to_string(r.outcome.frames) + " frames" +
                                      (r.outcome.written ? "" : ", nothing written")
                                : "ok";
    }
    files.push_back(f);
    std::printf("%-*s  %7s  %6s  %s\n", static_cast<int>(width), r.item->input.c_str(), frames.c_str(), bodies.c_str(),
                status.c_str());
  }
  json summary{{"format", "anatomirror-track-batch"},
               {"version", 1},
               {"software_version", ANATOMIRROR_VERSION},
               {"filter", a.filter},
               {"online", a.online},
               {"files", files},
               {"ok", ok},
               {"failed", bad},
               {"interrupted", cut + skipped > 0}};
  const fs::path summary_path = dir / "summary.json";
  const Status written = write_atomically(summary_path, summary.dump(2) + "\n");
  std::string tally = std::to_string(ok) + " of " + std::to_string(rows.size()) + " tracked, " + std::to_string(bad) +
                      " failed";
  if (cut + skipped > 0) tally += ", " + std::to_string(cut + skipped) + " interrupted or skipped";
  std::printf("%s; %s %s\n", tally.c_str(), written ? "wrote" : "could not write", summary_path.string().c_str());
  if (!written) std::cerr << "anatomirror track: error: " << written.error().message << "\n";
  if (cut + skipped > 0) return kInterruptedExitCode;
  return bad > 0 || !written ? 1 : 0;
}

int run_track(const TrackArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror track: error: " << msg << "\n";
    return 1;
  };
  install_interrupt_handler();
  auto options = tracker_options(a);
  if (!options) return fail(options.error().message);
  if (a.add_noise) {
    if (auto no = noise_options(a); !no) return fail(no.error().message);
  }
  if (!a.out_dir.empty()) {
    if (!a.html.empty()) return fail("--html names one page: it does not go with --out-dir (batch mode)");
    return run_batch(a, *options);
  }
  if (a.inputs.size() != 1) {
    return fail(std::to_string(a.inputs.size()) + " inputs: several inputs need --out-dir DIR (batch mode)");
  }
  const TrackOutcome o = track_one(a, *options, a.inputs[0], a.out, a.report, a.html, true);
  switch (o.kind) {
    case TrackOutcome::Kind::Ok: return 0;
    case TrackOutcome::Kind::Failed: return fail(o.error);
    case TrackOutcome::Kind::Interrupted:
      if (!o.written) {
        std::cerr << "anatomirror track: interrupted (" << interrupt_name() << ") before any frame was tracked; "
                  << "nothing written\n";
      }
      return kInterruptedExitCode;
  }
  return 1;
}

}  // namespace

void register_track(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<TrackArgs>();
  CLI::App* cmd = app.add_subcommand("track", "Track a body stream with fixed bone lengths, Kalman filtering and "
                                              "anatomical joint limits (paper §3)");
  cmd->add_option("input", args->inputs,
                  "NTU .skeleton, .bvh, Azure Kinect .csv, a recording folder, 'builtin[:seed=N;...]' (the virtual "
                  "Kinect, live) or 'scripted' (the GL-free scripted skeleton motion); with --out-dir several, and "
                  "folders of them")
      ->required();
  CLI::Option* out_dir = cmd->add_option("--out-dir", args->out_dir,
                                         "batch mode: track every input (a folder: its recordings and skeleton files, "
                                         "sorted) into DIR/<name>.tracked.json and DIR/<name>.report.json, go on past "
                                         "bad files, write DIR/summary.json; exit 1 if any failed");
  cmd->add_option("--out", args->out, "tracked stream (JSON)")->excludes(out_dir);
  cmd->add_option("--report", args->report, "quality report (JSON, docs/formats.md)")->excludes(out_dir);
  cmd->add_option("--html", args->html, "also write the report as an HTML page with plots");
  cmd->add_option("--bodies", args->bodies,
                  "an Azure Kinect .mkv input's body-tracking JSON (offline processor); default: found beside it");
  cmd->add_option("--eta", args->eta, "with --html: plot eta over time from this JSON (render --eta's, or run's report)");
  cmd->add_option("--filter", args->filter, "position filter: kalman, holt, oneeuro or none");
  cmd->add_option("--holt-preset", args->holt_preset, "Holt preset: default, smoothed, very-smooth, v2-port");
  cmd->add_flag("--no-constraints", args->no_constraints, "skip the anatomical joint limits (§3.2)");
  cmd->add_flag("--no-fixed-lengths", args->no_fixed_lengths, "filter positions only (no hierarchical skeleton)");
  cmd->add_flag("--no-swap-repair", args->no_swap_repair, "keep left/right as measured");
  cmd->add_flag("--no-pre-constrain{true}", args->no_pre_constrain,
                "constrain only after the filter, as the paper does (the default)");
  cmd->add_flag("--pre-constrain{false}", args->no_pre_constrain,
                "also constrain the measurement before the filter (more joint error on the CMU clips)");
  cmd->add_flag("--add-noise", args->add_noise,
                "treat the input as ground truth, add Kinect v2 noise (anchors §2), track and compare");
  cmd->add_option("--noise-seed", args->noise_seed, "seed of --add-noise");
  cmd->add_option("--noise-offsets", args->noise_offset_scale,
                  "scale of --add-noise's systematic per-subject joint offsets (0 = none)");
  cmd->add_option("--noise-swap-rate", args->noise_swap_rate,
                  "per-frame chance that --add-noise starts a left/right swap (default 0.003)");
  cmd->add_option("--kalman-preset", args->kalman_preset,
                  "Kalman: smooth, balanced (default) or responsive (less lag, more jitter)");
  cmd->add_option("--kalman-lead-ms", args->kalman_lead_ms,
                  "Kalman: report the state this many ms ahead (latency compensation)");
  cmd->add_option("--oneeuro-min-cutoff", args->oneeuro_min_cutoff, "One Euro: minimum cutoff, Hz");
  cmd->add_option("--oneeuro-beta", args->oneeuro_beta, "One Euro: speed coefficient β, s/m");
  cmd->add_option("--kalman-adapt", args->kalman_adapt, "Kalman: measurement-noise learning rate (0: off)");
  cmd->add_option("--kalman-gate", args->kalman_gate, "Kalman: outlier gate, squared Mahalanobis distance");
  cmd->add_option("--kalman-accel", args->kalman_accel_scale,
                  "Kalman: scale of the per-joint white acceleration, overrides the preset");
  cmd->add_flag("--online", args->online,
                "process as a live stream would: each body's skeleton from its first second, not the whole take");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress display");
  cmd->add_option("--idle-timeout", args->idle_timeout,
                  "osc://... input: the stream ends after this many seconds without a frame (default 10; 0: never)");
  cmd->callback([args, exit_code]() { *exit_code = run_track(*args); });
}

}  // namespace anatomirror::apps
