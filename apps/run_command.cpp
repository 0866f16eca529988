// `anatomirror run INPUT --out overlay.mp4 --report run.json [--user user.glb] [--no-correct]`:
// the whole per-frame pipeline of the mirror, as it runs live: track (paper §3), skin and render
// the anatomy (§4), correct it in image space and layer it (§5), composite it over the colour
// frame. run.json gives η before and after per region, the regions warped, and the time of every
// stage. SIGINT/SIGTERM stop at the next frame with what was done (docs/RELIABILITY.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/calibrate/user_calibration.hpp"
#include "anatomirror/correct/overlay_pipeline.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/metrics/truth_observer.hpp"
#include "anatomirror/pipeline/feed.hpp"
#include "anatomirror/pipeline/mirror_pipeline.hpp"
#include "anatomirror/render/composite.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/track/tracker.hpp"
#include "batch_inputs.hpp"
#include "commands.hpp"
#include "write_file.hpp"
#include "interrupt.hpp"
#include "progress.hpp"
#include "report_html.hpp"
#include "tracked_take.hpp"

using anatomirror::apps::html_detail::esc;
using anatomirror::apps::html_detail::lines;
using anatomirror::apps::html_detail::num;
using anatomirror::apps::html_detail::Series;

namespace anatomirror::apps {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

struct RunArgs {
  std::vector<std::string> inputs;  // one, or with out_dir any number (recordings, folders of them, builtin…)
  std::string out_dir;              // batch mode
  std::string input;
  std::string out = "overlay.mp4";
  std::string report = "run.json";
  std::string html;
  std::string user;  // user-specific model (.glb); empty: the generic one fitted to the tracked skeleton
  std::string systems = "bone,muscle,organ";
  std::string sex = "m";
  std::string detail = "standard";
  std::string filter = "kalman";
  double opacity = 0.85;
  double scale = 1.0;
  double skip_eta = correct::CorrectionOptions{}.skip_eta;
  double lambda = correct::TpsOptions{}.lambda;
  double margin_px = correct::CorrectionOptions{}.margin_px;
  double landmark_weight = correct::CorrectionOptions{}.landmark_weight;
  double end_search_px = correct::CorrectionOptions{}.end_search_px;
  bool no_correct = false;
  std::string occlusion = "depth";
  int max_frames = 0;
  bool no_video = false;
  bool realtime = false;   // play the input at its timestamps, dropping what the pipeline cannot take
  double speed = 1.0;
  std::string tracked;     // tracked.json of every frame (track's format); empty: none
  int warmup_frames = track::TrackerOptions{}.online_warmup_frames;
  bool calibrate = false;  // calibrate the user in the session (paper §2) and switch to their anatomy
  std::string bodies;      // an .mkv's body-tracking JSON
  std::string colour;      // an NTU file's RGB video
  std::string user_out;    // with --calibrate: write the user's anatomy (.glb) here
  bool quiet = false;
  bool no_per_frame = false;  // a long session: keep no per-frame records
  int debug_frame = -1;    // frame whose correction is drawn into debug_out
  std::string debug_out;   // PNG
};

/// The correction of one frame drawn on the depth grid, 2x: the user's silhouette (grey), each
/// region before (tinted fill) and after (white outline), anatomy off the silhouette (red), the anatomy 2D skeleton (yellow), the Kinect one
/// (magenta), the updated one (white), anatomy features (blue) → targets (green), depth
/// features (red).
cv::Mat debug_image(const correct::CorrectionResult& r, const core::BodyIndexImage& bi, std::uint8_t slot,
                    const std::array<render::ImageRGBA8, anatomy::kRegionCount>& before,
                    const std::array<render::ImageRGBA8, anatomy::kRegionCount>& after) {
  const int W = bi.width, H = bi.height, k = 4;
  cv::Mat img(H * k, W * k, CV_8UC3, cv::Scalar(0, 0, 0));
  static const cv::Vec3b colours[anatomy::kRegionCount] = {{160, 160, 160}, {60, 60, 230}, {230, 120, 40}, {40, 160, 230}, {60, 200, 60}};
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      cv::Vec3f c = bi.index[i] == slot ? cv::Vec3f(70, 70, 70) : cv::Vec3f(0, 0, 0);
      auto edge_of = [&](const render::ImageRGBA8& L) {
        if (L.width != W || L.rgba[i * 4 + 3] == 0) return false;
        return u == 0 || v == 0 || u == W - 1 || v == H - 1 || L.rgba[(i - 1) * 4 + 3] == 0 ||
               L.rgba[(i + 1) * 4 + 3] == 0 || L.rgba[(i - W) * 4 + 3] == 0 || L.rgba[(i + W) * 4 + 3] == 0;
      };
      for (int g = 0; g < anatomy::kRegionCount; ++g) {
        if (before[g].width == W && before[g].rgba[i * 4 + 3] != 0) c = 0.6f * c + 0.4f * cv::Vec3f(colours[g]);
      }
      for (int g = 0; g < anatomy::kRegionCount; ++g) {
        if (edge_of(after[g])) c = cv::Vec3f(255, 255, 255);
      }
      // Anatomy outside the user's silhouette (what lowers eta): after the correction bright
      // red, before it only dark red.
      if (bi.index[i] != slot) {
        bool out_before = false, out_after = false;
        for (int g = 0; g < anatomy::kRegionCount; ++g) {
          out_before |= before[g].width == W && before[g].rgba[i * 4 + 3] >= 128;
          out_after |= after[g].width == W && after[g].rgba[i * 4 + 3] >= 128;
        }
        if (out_after) c = cv::Vec3f(0, 0, 255);
        else if (out_before) c = cv::Vec3f(0, 0, 110);
      }
      img(cv::Rect(u * k, v * k, k, k)).setTo(cv::Scalar(c[0], c[1], c[2]));
    }
  }
  auto P = [k](const Eigen::Vector2d& p) { return cv::Point(static_cast<int>(k * p.x() + 0.5 * k), static_cast<int>(k * p.y() + 0.5 * k)); };
  for (const core::Bone& b : core::bones()) {
    const int a = core::index(b.parent), c = core::index(b.child);
    cv::line(img, P(r.kinect_2d[a]), P(r.kinect_2d[c]), cv::Scalar(255, 0, 255), 1);
    cv::line(img, P(r.anatomy_2d[a]), P(r.anatomy_2d[c]), cv::Scalar(0, 230, 255), 1);
    cv::line(img, P(r.updated_2d[a]), P(r.updated_2d[c]), cv::Scalar(255, 255, 255), 1);
  }
  for (std::size_t i = 0; i < r.features.anatomy.size(); ++i) {
    cv::line(img, P(r.features.anatomy[i]), P(r.features.target[i]), cv::Scalar(0, 255, 0), 1);
    cv::circle(img, P(r.features.anatomy[i]), 3, cv::Scalar(255, 80, 0), -1);
    if (r.features.depth[i].allFinite()) cv::circle(img, P(r.features.depth[i]), 3, cv::Scalar(0, 0, 255), -1);
  }
  // Cropped to the user (with a margin).
  int u0 = W, u1 = -1, v0 = H, v1 = -1;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      if (bi.index[static_cast<std::size_t>(v) * W + u] != slot) continue;
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
  }
  if (u1 < 0) return img;
  const cv::Rect crop = cv::Rect(k * (u0 - 15), k * (v0 - 15), k * (u1 - u0 + 31), k * (v1 - v0 + 31)) &
                        cv::Rect(0, 0, img.cols, img.rows);
  return img(crop).clone();
}

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

/// Resident set size, MB (Linux /proc/self/statm); NaN where unknown.
double rss_mb() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  if (!(f >> pages >> resident)) return NAN;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

/// Peak resident set size of the process so far (VmHWM), MB; NaN where /proc does not say.
double peak_rss_mb() {
  std::ifstream f("/proc/self/status");
  std::string key;
  while (f >> key) {
    if (key == "VmHWM:") {
      double kb = NAN;
      f >> kb;
      return kb / 1024.0;
    }
    f.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  return NAN;
}

json finite_or_null(double x) { return std::isfinite(x) ? json(x) : json(); }


std::string last_error;  // the last run_pipeline failure, for the batch summary

/// The truth of a virtual-Kinect input, for the observer beside the pipeline: a recording's
/// ground_truth.json, or the live session's. Absent for any other input.
struct InputTruth {
  std::optional<core::BodyStream> joints;
  std::vector<kinect::TrueAnatomyEta> true_eta;  ///< per frame (a recording's)
  std::string file;                              ///< for messages
};
Result<InputTruth> truth_of(const std::string& input, io::FrameSource& source) {
  InputTruth t;
  if (const fs::path file = kinect::ground_truth_beside(input); !file.empty()) {
    auto gt = kinect::read_ground_truth(file);
    if (!gt) return gt.error();
    t.joints = std::move(gt->joints);
    t.true_eta = std::move(gt->true_anatomy_eta);
    t.file = file.string();
    const std::int64_t n = source.info().frame_count;
    if (n >= 0 && static_cast<std::int64_t>(t.joints->frames.size()) != n) {
      return make_error(t.file, ": ", t.joints->frames.size(), " frames of true joints, the recording ", n);
    }
  } else if (auto live = kinect::live_ground_truth(source)) {
    t.joints = std::move(live->joints);
    t.file = source.info().source;
  }
  return t;
}

metrics::TrueEta to_metrics(const kinect::TrueAnatomyEta& te) {
  metrics::TrueEta m;
  m.body_index = te.body_index;
  m.silhouette = te.silhouette;
  m.region = te.region;
  return m;
}

/// What run.json says of the frames with the user drawn: η before and after per region, the
/// regions warped and why not, the stage times, the long-session records.
struct RunStats {
  using MeanSd = metrics::MeanSd;
  MeanSd t_track, t_skin, t_correct, t_composite, t_read, t_write, t_pipeline, t_anatomy;
  MeanSd eta_before, eta_after, cov_before, cov_after;
  std::array<MeanSd, anatomy::kRegionCount> reg_before, reg_after;
  std::array<long, anatomy::kRegionCount> reg_frames{}, reg_warped{};
  std::array<double, anatomy::kRegionCount> reg_px_before{}, reg_px_after{};
  std::array<double, anatomy::kRegionCount> reg_out_before{}, reg_out_after{};  // anatomy px off the user
  std::map<std::string, long> reasons;
  json per_frame = json::array();
  json memory = json::array();  // resident memory, frame time and bone lengths once a minute of input
  MeanSd win_pipeline, win_eta_after;  // this minute's frames
  std::array<double, core::kBoneCount> first_bone_m{};  // the user's tracked bone lengths, first frame
  bool have_first_bones = false;
  double win_bone_change_m = 0;  // largest |length - first length| of any bone this minute
  std::vector<double> plot_t;
  std::array<std::vector<double>, anatomy::kRegionCount> plot_before, plot_after;
  long body_frames = 0;
  bool plot = false, keep_per_frame = true;

  /// One drawn frame into `fr` (its per-frame record) and the sums.
  void add_drawn(const pipeline::FrameResult& r, double t_s, json& fr) {
    ++body_frames;
    const correct::CorrectionResult& result = r.correction;
    t_skin.add(r.ms.skin_render);
    t_correct.add(r.ms.correct);
    t_composite.add(r.ms.composite);
    t_pipeline.add(r.ms.total - r.ms.track - r.ms.anatomy);
    win_pipeline.add(r.ms.total - r.ms.anatomy);
    win_eta_after.add(result.eta_after.eta_all);
    for (int b = 0; b < core::kBoneCount; ++b) {
      const auto& bone = core::bones()[b];
      const double len = (r.user_body->body[bone.child].p_D - r.user_body->body[bone.parent].p_D).norm();
      if (!have_first_bones) first_bone_m[b] = len;
      win_bone_change_m = std::max(win_bone_change_m, std::abs(len - first_bone_m[b]));
    }
    have_first_bones = true;
    eta_before.add(result.eta_before.eta_all);
    eta_after.add(result.eta_after.eta_all);
    cov_before.add(result.eta_before.coverage);
    cov_after.add(result.eta_after.coverage);
    json eb = json::array(), ea = json::array(), wr = json::array(), why = json::array();
    if (plot) plot_t.push_back(t_s);
    for (int g = 0; g < anatomy::kRegionCount; ++g) {
      const auto& rc = result.regions[g];
      reg_before[g].add(rc.eta_before);
      reg_after[g].add(rc.eta_after);
      if (plot) {
        plot_before[g].push_back(rc.eta_before);
        plot_after[g].push_back(rc.eta_after);
      }
      if (rc.pixels_before > 0) {
        ++reg_frames[g];
        reg_warped[g] += rc.warped();
        reg_px_before[g] += static_cast<double>(rc.pixels_before);
        reg_px_after[g] += static_cast<double>(rc.pixels_after);
        if (std::isfinite(rc.eta_before)) reg_out_before[g] += (1.0 - rc.eta_before) * static_cast<double>(rc.pixels_before);
        if (std::isfinite(rc.eta_after)) reg_out_after[g] += (1.0 - rc.eta_after) * static_cast<double>(rc.pixels_after);
        ++reasons[std::string(correct::name(rc.skipped))];
      }
      eb.push_back(finite_or_null(rc.eta_before));
      ea.push_back(finite_or_null(rc.eta_after));
      wr.push_back(rc.warped());
      why.push_back(correct::name(rc.skipped));
    }
    fr["eta_before"] = eb;
    fr["eta_after"] = ea;
    fr["eta_all_before"] = finite_or_null(result.eta_before.eta_all);
    fr["eta_all_after"] = finite_or_null(result.eta_after.eta_all);
    fr["coverage_before"] = finite_or_null(result.eta_before.coverage);
    fr["coverage_after"] = finite_or_null(result.eta_after.coverage);
    fr["warped"] = wr;
    fr["region_status"] = why;
    fr["ms"] = {{"skin_render", r.ms.skin_render}, {"correct", r.ms.correct}, {"composite", r.ms.composite},
                {"frame", r.ms.total - r.ms.track - r.ms.anatomy}};
  }

  /// Once a minute of input (1800 frames) and at the end: memory, time, drift.
  void add_memory_record(std::int64_t frames, double t_s) {
    memory.push_back({{"frame", frames},
                      {"t_s", t_s},
                      {"rss_mb", rss_mb()},
                      {"peak_rss_mb", finite_or_null(peak_rss_mb())},
                      {"pipeline_ms_mean_so_far", finite_or_null(t_pipeline.mean() + t_track.mean())},
                      {"pipeline_ms_mean", finite_or_null(win_pipeline.mean())},
                      {"eta_after_mean", finite_or_null(win_eta_after.mean())},
                      {"bone_length_max_change_mm", have_first_bones ? json(win_bone_change_m * 1000.0) : json()}});
    win_pipeline = MeanSd{};
    win_eta_after = MeanSd{};
    win_bone_change_m = 0;
  }
};

/// The tracked skeletons of every frame, written as `track`'s tracked.json (docs/formats.md).
struct TrackedWriter {
  json frames = json::array();
  std::map<std::uint64_t, long> user_frames;  // frames each body was the user in
  void add(const pipeline::FrameResult& r) {
    json jf{{"timestamp_us", r.tracked.timestamp_us}, {"bodies", json::array()}};
    for (const auto& b : r.tracked.bodies) {
      json pos = json::array(), rot = json::array(), st = json::array();
      for (const auto& j : b.body.joints) {
        pos.push_back({j.p_D.x(), j.p_D.y(), j.p_D.z()});
        rot.push_back({j.q_DJ.w(), j.q_DJ.x(), j.q_DJ.y(), j.q_DJ.z()});
        st.push_back(static_cast<int>(j.state));
      }
      jf["bodies"].push_back({{"id", std::to_string(b.body.id)}, {"positions", pos}, {"orientations_wxyz", rot}, {"states", st}});
    }
    if (r.user_body != nullptr) ++user_frames[*r.user];
    frames.push_back(std::move(jf));
  }
  Status write(const fs::path& path, const std::string& source, const std::string& filter, bool constraints,
               bool interrupted) {
    std::optional<std::uint64_t> main;
    for (const auto& [id, n] : user_frames) {
      if (!main || n > user_frames[*main]) main = id;
    }
    json t{{"format", "anatomirror-tracked"}, {"version", 1}, {"software_version", ANATOMIRROR_VERSION},
           {"source", source}, {"filter", filter}, {"constraints", constraints},
           {"main_body", main ? json(std::to_string(*main)) : json()},
           {"units", {{"position", "m"}, {"time", "us"},
                      {"frame", "Kinect v2 camera space: +x toward a facing person's right, +y up, +z away from the sensor"},
                      {"orientation", "segment frame in camera space, quaternion w x y z; identity = rest pose facing the sensor"}}},
           {"causal", true}};
    t["joints"] = json::array();
    for (int i = 0; i < core::kJointCount; ++i) t["joints"].push_back(core::joint_name(core::joint_at(i)));
    t["frames"] = std::move(frames);
    if (interrupted) t["interrupted"] = true;
    return write_atomically(path, t.dump());
  }
};

void print_debug_frame(int frame, const correct::CorrectionResult& result) {
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    const auto& rc = result.regions[r];
    std::fprintf(stderr, "debug frame %d region %s: %s, eta %.4f -> %.4f, px %ld -> %ld, %d features, %d landmarks, "
                 "residual %.2f px, max shift %.2f px, limb shift (%.0f, %.0f) px, end shift (%.0f, %.0f) px\n", frame,
                 std::string(anatomy::name(static_cast<anatomy::Region>(r))).c_str(),
                 std::string(correct::name(rc.skipped)).c_str(), rc.eta_before, rc.eta_after, rc.pixels_before,
                 rc.pixels_after, rc.features, rc.landmarks, rc.residual_px, rc.max_shift_px,
                 rc.limb_shift_px.x(), rc.limb_shift_px.y(), rc.end_shift_px.x(), rc.end_shift_px.y());
    for (std::size_t l = 0; l < rc.from.size(); ++l) {
      std::fprintf(stderr, "  link %zu: (%.1f %.1f)-(%.1f %.1f) -> (%.1f %.1f)-(%.1f %.1f), lateral %.3f\n", l,
                   rc.from[l].a.x(), rc.from[l].a.y(), rc.from[l].b.x(), rc.from[l].b.y(), rc.to[l].a.x(),
                   rc.to[l].a.y(), rc.to[l].b.x(), rc.to[l].b.y(), rc.lateral[l]);
    }
  }
}

/// The options of the pipeline from the command line; errors name the option.
Result<pipeline::PipelineOptions> pipeline_options(const RunArgs& a) {
  pipeline::PipelineOptions o;
  auto systems = anatomy::parse_system_list(a.systems);
  if (!systems) return make_error("--systems: ", systems.error().message);
  if (!(a.opacity >= 0 && a.opacity <= 1)) return make_error("--opacity ", a.opacity, " is outside [0, 1]");
  if (!(a.scale >= 0.1 && a.scale <= 1.0)) return make_error("--scale ", a.scale, " is outside [0.1, 1]");
  auto sex = anatomy::parse_sex(a.sex);
  if (!sex) return make_error("--sex '", a.sex, "' (expected f or m)");
  if (a.detail != "standard" && a.detail != "light") return make_error("--detail '", a.detail, "' (expected standard or light)");
  if (a.occlusion != "depth" && a.occlusion != "cylinders") {
    return make_error("--occlusion '", a.occlusion, "' (expected depth or cylinders)");
  }
  auto kind = track::filter_from_name(a.filter);
  if (!kind) return kind.error();
  o.tracker.filter.kind = *kind;
  if (a.warmup_frames < 1) return make_error("--warmup-frames ", a.warmup_frames, ": at least 1");
  o.tracker.online_warmup_frames = a.warmup_frames;
  o.systems = *systems;
  o.body.sex = *sex;
  o.generate.detail = a.detail == "light" ? anatomy::Detail::Light : anatomy::Detail::Standard;
  o.generate.systems = *systems;
  o.correction.skip_eta = a.skip_eta;
  o.correction.tps.lambda = a.lambda;
  o.correction.margin_px = a.margin_px;
  o.correction.landmark_weight = a.landmark_weight;
  o.correction.end_search_px = a.end_search_px;
  if (Status s = o.correction.validate(); !s) return s.error();
  o.correct = !a.no_correct;
  o.occlusion = a.occlusion == "cylinders" ? render::Occlusion::Cylinders : render::Occlusion::LayerDepth;
  o.opacity = a.opacity;
  o.scale = a.scale;
  return o;
}

int run_pipeline(const RunArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror run: error: " << msg << "\n";
    last_error = msg;
    return 1;
  };
  install_interrupt_handler();
  // ---- arguments, checked before any work ----
  auto options_r = pipeline_options(a);
  if (!options_r) return fail(options_r.error().message);
  const pipeline::PipelineOptions& options = *options_r;
  pipeline::FeedOptions feed_options;
  feed_options.realtime = a.realtime;
  feed_options.speed = a.speed;
  feed_options.max_frames = a.max_frames > 0 ? a.max_frames : 0;
  if (Status s = feed_options.validate(); !s) return fail("--speed: " + s.error().message);
  const fs::path out_path(a.out), report_path(a.report), tracked_path(a.tracked);
  if (!a.no_video && out_path.extension() != ".mp4") return fail("--out " + a.out + ": expected a .mp4 file name");
  for (const fs::path& p : {out_path, report_path, tracked_path}) {
    if (!p.parent_path().empty() && !fs::is_directory(p.parent_path())) {
      return fail(p.string() + ": folder " + p.parent_path().string() + " does not exist");
    }
  }
  if (a.calibrate && !a.user.empty()) return fail("--calibrate and --user: the session calibrates the user itself");
  if (!a.user_out.empty() && !a.calibrate) return fail("--user-out needs --calibrate");
  if (!a.user_out.empty() && fs::path(a.user_out).extension() != ".glb") return fail("--user-out " + a.user_out + ": expected a .glb file name");
  std::optional<anatomy::AnatomyModel> user;
  if (!a.user.empty()) {
    auto m = anatomy::read_gltf(a.user);
    if (!m) return fail(m.error().message);
    user = std::move(*m);
  }

  // ---- input, and its truth for the observer beside the pipeline ----
  auto source_r = open_input(a.input, a.bodies, a.colour);
  if (!source_r) return fail(source_r.error().message);
  io::FrameSource& source = **source_r;
  const io::SourceInfo info = source.info();
  if (options.correct && (!info.has_depth || !info.has_body_index)) {
    return fail(info.source + " has no " + (info.has_depth ? "body index" : "depth") +
                " images: the image-space correction needs both (a recording of the virtual Kinect or a sensor); "
                "run it with --no-correct");
  }
  auto truth_r = truth_of(a.input, source);
  if (!truth_r) return fail(truth_r.error().message);
  InputTruth& truth = *truth_r;
  // The true anatomy's η is comparable only when the same systems are drawn as the virtual
  // Kinect measured. Played live, the virtual Kinect measures it frame by frame.
  const bool true_eta_comparable = options.systems == render::RenderSettings{}.systems;
  if (true_eta_comparable && truth.true_eta.empty()) {
    if (auto on = kinect::enable_true_anatomy_eta(source); !on) return fail(on.error().message);
  }
  metrics::TruthObserver observer(info.depth_camera, true_eta_comparable);

  // ---- the pipeline ----
  auto context = render::GlContext::create_headless();
  if (!context) return fail(context.error().message);
  // Played in real time, the frames go on while the generic anatomy is generated.
  pipeline::PipelineOptions live_options = options;
  live_options.async_anatomy = feed_options.realtime || info.live;
  auto pipeline_r = pipeline::MirrorPipeline::create(live_options, info, std::move(user), context->get());
  if (!pipeline_r) return fail(pipeline_r.error().message);
  pipeline::MirrorPipeline& mirror = **pipeline_r;
  const int width = mirror.width(), height = mirror.height();
  auto feed_r = pipeline::Feed::create(source, feed_options);
  if (!feed_r) return fail(feed_r.error().message);
  pipeline::Feed& feed = **feed_r;

  // ---- outputs, under temporary names, renamed when complete ----
  const fs::path tmp_video = out_path.parent_path() / (out_path.stem().string() + ".part.mp4");
  const double fps = info.nominal_fps > 0 ? info.nominal_fps : 30.0;
  cv::VideoWriter writer;
  if (!a.no_video) {
    writer.open(tmp_video.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, cv::Size(width, height));
    if (!writer.isOpened()) return fail(a.out + ": cannot open the video for writing (OpenCV videoio, mp4v)");
  }
  auto drop_video = [&] {
    writer.release();
    std::error_code ignored;
    fs::remove(tmp_video, ignored);
  };
  const std::int64_t total = feed_options.max_frames > 0 && info.frame_count >= 0
                                 ? std::min<std::int64_t>(info.frame_count, feed_options.max_frames)
                                 : info.frame_count;
  const bool show = !a.quiet && (isatty(STDERR_FILENO) || total > 300);

  core::SensorFrame frame;
  cv::Mat bgr(height, width, CV_8UC3);
  RunStats stats;
  stats.plot = !a.html.empty();
  stats.keep_per_frame = !a.no_per_frame;
  TrackedWriter tracked;
  std::vector<double> drawn_latency_ms;  // the frames with the anatomy drawn
  // The calibration inside the session (paper §2, as the paper's mirror did it): the frames
  // are watched as they come; once every pose has been held, the user is calibrated and the
  // mirror switches to their anatomy.
  calibrate::UserCalibrationOptions calib_options;
  calib_options.generate = options.generate;
  calib_options.generate.systems = {true, true, true, true};  // the skin is registered (§2.2); --systems picks what is drawn
  std::optional<calibrate::SessionCalibrator> session_calibrator;
  if (a.calibrate) session_calibrator.emplace(calib_options);
  json session_calibration;
  int guide_shown = -2;  // the pose last announced on the console
  std::optional<std::int64_t> t0_us;
  std::int64_t n = 0;
  double t_s = 0;
  std::string stopped;  // why the source stopped early, if it did
  const auto t_start = Clock::now();
  while (!interrupted()) {
    auto t0 = Clock::now();
    auto got = feed.next(frame);
    if (!got) {
      // A source that fails mid-take (a truncated file, a device gone): what was done is kept.
      if (n == 0) {
        drop_video();
        return fail(got.error().message);
      }
      stopped = got.error().message;
      std::fprintf(stderr, "anatomirror run: the input stopped: %s; keeping the %lld frames done\n", stopped.c_str(),
                   static_cast<long long>(n));
      break;
    }
    if (!*got) break;
    stats.t_read.add(ms_since(t0));
    if (truth.joints && frame.index >= static_cast<std::int64_t>(truth.joints->frames.size())) {
      drop_video();
      return fail(truth.file + ": " + std::to_string(truth.joints->frames.size()) +
                  " frames of true joints, the input has frame " + std::to_string(frame.index));
    }
    auto result_r = mirror.process(frame);
    if (!result_r) {
      drop_video();
      return fail(result_r.error().message);
    }
    feed.done();  // the composited image exists: the frame's latency ends here
    const pipeline::FrameResult& r = **result_r;
    if (r.drawn()) drawn_latency_ms.push_back(feed.latencies_ms().back());
    if (!t0_us) t0_us = r.timestamp_us;
    t_s = static_cast<double>(r.timestamp_us - *t0_us) * 1e-6;
    stats.t_track.add(r.ms.track);
    if (r.ms.anatomy > 0) stats.t_anatomy.add(r.ms.anatomy);
    if (!a.tracked.empty()) tracked.add(r);
    json fr = {{"frame", r.index}, {"t_s", t_s}};
    if (r.drawn()) {
      stats.add_drawn(r, t_s, fr);
      const kinect::TrueAnatomyEta* te =
          r.index < static_cast<std::int64_t>(truth.true_eta.size()) ? &truth.true_eta[r.index]
                                                                      : kinect::last_true_anatomy_eta(source);
      const metrics::TrueEta mte = te ? to_metrics(*te) : metrics::TrueEta{};
      const metrics::FrameTruthError e = observer.observe(
          r.correction, r.corrected, *r.user, truth.joints ? &truth.joints->frames[r.index] : nullptr, te ? &mte : nullptr);
      if (e.true_eta) fr["true_anatomy_eta"] = *e.true_eta;
      if (e.joints_before_px) {
        fr["truth_joint_error_px_before"] = *e.joints_before_px;
        fr["truth_joint_error_px_after"] = *e.joints_after_px;
      }
      if (r.index == a.debug_frame && !a.debug_out.empty() && mirror.overlay() != nullptr) {
        const cv::Mat dbg = debug_image(r.correction, frame.body_index, r.slot, mirror.overlay()->depth_layers(),
                                        mirror.overlay()->warped_depth_layers());
        if (!cv::imwrite(a.debug_out, dbg)) return fail(a.debug_out + ": cannot write");
        print_debug_frame(a.debug_frame, r.correction);
        cv::Mat rgb(height, width, CV_8UC3, const_cast<std::uint8_t*>(r.image->rgb.data())), out_bgr;
        cv::cvtColor(rgb, out_bgr, cv::COLOR_RGB2BGR);
        const fs::path dp(a.debug_out);
        const fs::path overlay_png = dp.parent_path() / (dp.stem().string() + "_overlay.png");
        if (!cv::imwrite(overlay_png.string(), out_bgr)) return fail(overlay_png.string() + ": cannot write");
      }
    } else {
      fr["reason"] = std::string(pipeline::describe(r.why));
      ++stats.reasons[r.why == pipeline::NoAnatomy::WarmingUp          ? "warming_up"
                      : r.why == pipeline::NoAnatomy::PreparingAnatomy ? "preparing_anatomy"
                                                                         : "no_body"];
    }
    if (session_calibrator && session_calibration.empty()) {
      const calibrate::PoseGuide& g = session_calibrator->add(frame, r.user);
      const int next = g.next ? static_cast<int>(*g.next) : -1;
      if (next != guide_shown && !a.quiet) {
        if (g.next) std::fprintf(stderr, "calibration: hold the %s (frame %lld)\n", calibrate::pose_label(*g.next).c_str(), static_cast<long long>(r.index));
        guide_shown = next;
      }
      if (g.complete()) {
        if (!a.quiet) std::fprintf(stderr, "calibration: every pose held; calibrating (frame %lld)\n", static_cast<long long>(r.index));
        const auto tc = Clock::now();
        auto uc = session_calibrator->calibrate(info);
        const double secs = std::chrono::duration<double>(Clock::now() - tc).count();
        if (!uc) {
          session_calibration = {{"complete", false}, {"frame", r.index}, {"error", uc.error().message}};
          std::fprintf(stderr, "anatomirror run: the session's calibration failed: %s; the generic anatomy stays\n",
                       uc.error().message.c_str());
        } else {
          const calibrate::BodySize& size = uc->calibration.size;
          session_calibration = {{"complete", true}, {"frame", r.index}, {"seconds", secs},
                                 {"stature_m", size.stature_m}, {"shoulder_width_m", size.shoulder_width_m},
                                 {"hip_width_m", size.hip_width_m}, {"frames_with_images", session_calibrator->frames_with_images()}};
          if (!a.user_out.empty()) {
            const fs::path out(a.user_out), part = out.parent_path() / (out.stem().string() + ".part.glb");
            if (Status s = anatomy::write_gltf(uc->anatomy, part.string()); !s) return fail(s.error().message);
            std::error_code ec;
            fs::rename(part, out, ec);
            if (ec) return fail(a.user_out + ": cannot move it into place: " + ec.message());
          }
          if (Status s = mirror.set_user(std::move(uc->anatomy)); !s) return fail(s.error().message);
          fr["calibrated"] = true;
          if (!a.quiet) std::fprintf(stderr, "calibration: done in %.1f s; the mirror shows the user's anatomy\n", secs);
        }
      }
    }
    if (stats.keep_per_frame) stats.per_frame.push_back(std::move(fr));
    ++n;
    if (n % 1800 == 0) stats.add_memory_record(n, t_s);
    if (!a.no_video) {
      t0 = Clock::now();
      cv::Mat rgb(height, width, CV_8UC3, const_cast<std::uint8_t*>(r.image->rgb.data()));
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      if (!r.drawn()) {
        cv::putText(bgr, std::string(pipeline::describe(r.why)), cv::Point(20, 40), cv::FONT_HERSHEY_SIMPLEX, 1.0,
                    cv::Scalar(200, 200, 200), 2);
      }
      writer.write(bgr);
      stats.t_write.add(ms_since(t0));
    }
    if (n % 10 == 0) progress("running", static_cast<std::size_t>(n), static_cast<std::size_t>(std::max<std::int64_t>(total, n)), show);
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  if (show) std::fprintf(stderr, "\n");
  if (n == 0) {
    drop_video();
    if (interrupted()) {
      std::fprintf(stderr, "anatomirror run: interrupted (%s) before the first frame; nothing written\n", interrupt_name());
      return kInterruptedExitCode;
    }
    return fail(info.source + ": no frames");
  }
  if (n % 1800 != 0) stats.add_memory_record(n, t_s);
  const bool cut = interrupted() || !stopped.empty();

  // ---- report ----
  const pipeline::LatencySummary latency = pipeline::summarise_latency(feed.latencies_ms());
  const anatomy::AnatomyModel* model = mirror.anatomy();
  json rep;
  rep["input"] = info.source;
  rep["frames"] = n;
  rep["frames_total"] = total >= 0 ? json(total) : json(feed.frames_read());
  rep["frames_read"] = feed.frames_read();
  rep["frames_with_body"] = stats.body_frames;
  rep["interrupted"] = cut;
  if (!stopped.empty()) rep["stopped"] = stopped;
  rep["correction"] = options.correct;
  rep["realtime"] = feed.realtime();
  if (feed.realtime()) rep["speed"] = a.speed;
  rep["dropped_frames"] = feed.frames_dropped();
  rep["latency_ms"] = {{"what", "from a frame's arrival (its timestamp, played in real time; offline: when it was read) "
                                "to its composited image"},
                       {"p50", latency.p50_ms}, {"p95", latency.p95_ms}, {"max", latency.max_ms}, {"frames", latency.frames}};
  const pipeline::LatencySummary drawn_latency = pipeline::summarise_latency(drawn_latency_ms);
  rep["latency_ms_with_anatomy"] = {{"what", "latency_ms over the frames with the anatomy drawn only"},
                                    {"p50", drawn_latency.p50_ms}, {"p95", drawn_latency.p95_ms},
                                    {"max", drawn_latency.max_ms}, {"frames", drawn_latency.frames}};
  if (model != nullptr) {
    rep["model"] = {{"source", model->source}, {"structures", model->structures.size()}, {"vertices", model->vertex_count()},
                    {"triangles", model->triangle_count()}};
  }
  if (stats.t_anatomy.n > 0) rep["anatomy_ms"] = stats.t_anatomy.mean();
  if (session_calibrator) {
    if (session_calibration.empty()) {
      const calibrate::PoseGuide& g = session_calibrator->guide();
      session_calibration = {{"complete", false}, {"missing", g.missing}};
    }
    rep["session_calibration"] = session_calibration;
  }
  rep["output_size"] = {width, height};
  rep["options"] = {{"occlusion", a.occlusion}, {"skip_eta", options.correction.skip_eta},
                    {"lambda", options.correction.tps.lambda}, {"subdivisions", options.correction.subdivisions},
                    {"margin_px", options.correction.margin_px}, {"landmark_weight", options.correction.landmark_weight},
                    {"end_search_px", options.correction.end_search_px},
                    {"online_warmup_frames", options.tracker.online_warmup_frames}};
  rep["what"] = "eta (paper 5): anatomy pixels inside the user's body index / anatomy pixels, on the depth grid, "
                "before and after the image-space correction; coverage: user pixels under the anatomy / user pixels; "
                "area_ratio: anatomy pixels after / before (a correction that shrinks the anatomy shows below 1)";
  rep["eta_before_mean"] = finite_or_null(stats.eta_before.mean());
  rep["eta_before_std"] = finite_or_null(stats.eta_before.sd());
  rep["eta_after_mean"] = finite_or_null(stats.eta_after.mean());
  rep["eta_after_std"] = finite_or_null(stats.eta_after.sd());
  rep["coverage_before_mean"] = finite_or_null(stats.cov_before.mean());
  rep["coverage_after_mean"] = finite_or_null(stats.cov_after.mean());
  double px_b = 0, px_a = 0;
  long frames_all = 0, warped_all = 0;
  json regions = json::object();
  for (int g = 0; g < anatomy::kRegionCount; ++g) {
    px_b += stats.reg_px_before[g];
    px_a += stats.reg_px_after[g];
    frames_all += stats.reg_frames[g];
    warped_all += stats.reg_warped[g];
    const long rf = stats.reg_frames[g];
    json rg = {{"eta_before_mean", finite_or_null(stats.reg_before[g].mean())},
               {"eta_before_std", finite_or_null(stats.reg_before[g].sd())},
               {"eta_after_mean", finite_or_null(stats.reg_after[g].mean())},
               {"eta_after_std", finite_or_null(stats.reg_after[g].sd())},
               {"warped_fraction", rf ? json(static_cast<double>(stats.reg_warped[g]) / rf) : json()},
               {"area_ratio", stats.reg_px_before[g] > 0 ? json(stats.reg_px_after[g] / stats.reg_px_before[g]) : json()},
               {"outside_px_before_mean", rf ? json(stats.reg_out_before[g] / rf) : json()},
               {"outside_px_after_mean", rf ? json(stats.reg_out_after[g] / rf) : json()}};
    if (observer.true_eta_region[g].n > 0) rg["true_anatomy_eta_mean"] = finite_or_null(observer.true_eta_region[g].mean());
    if (observer.region_before[g].n > 0) {
      rg["truth_joint_error_px"] = {{"before_mean", observer.region_before[g].mean()},
                                    {"after_mean", observer.region_after[g].mean()}};
    }
    regions[std::string(anatomy::name(static_cast<anatomy::Region>(g)))] = rg;
  }
  if (observer.all_before.n > 0) {
    rep["truth_joint_error_px"] = {
        {"what", "mean distance, depth px, of the regions' joints in the anatomy's 2D skeleton (before) and the "
                 "updated 2D skeleton (after the correction) from the virtual Kinect's true joints, projected"},
        {"before_mean", observer.all_before.mean()},
        {"before_std", finite_or_null(observer.all_before.sd())},
        {"after_mean", observer.all_after.mean()},
        {"after_std", finite_or_null(observer.all_after.sd())}};
  }
  if (observer.true_eta.n > 0) {
    rep["true_anatomy_eta"] = {
        {"what", "eta of the virtual Kinect subject's true anatomy (bone, muscle, organ) drawn at its true pose, "
                 "against the body index (mean, std) and the noiseless silhouette: what a perfect tracker and "
                 "calibration would have before any correction"},
        {"mean", finite_or_null(observer.true_eta.mean())},
        {"std", finite_or_null(observer.true_eta.sd())},
        {"silhouette_mean", finite_or_null(observer.true_eta_silhouette.mean())},
        {"frames", observer.true_eta.n}};
  }
  rep["area_ratio"] = px_b > 0 ? json(px_a / px_b) : json();
  rep["regions"] = regions;
  rep["regions_warped_fraction"] = frames_all ? json(static_cast<double>(warped_all) / frames_all) : json();
  rep["region_status_counts"] = stats.reasons;
  const double pipeline_ms = stats.t_pipeline.mean() + stats.t_track.mean();
  rep["ms_per_frame"] = {{"track", finite_or_null(stats.t_track.mean())},
                         {"skin_render", finite_or_null(stats.t_skin.mean())},
                         {"correct", finite_or_null(stats.t_correct.mean())},
                         {"composite", finite_or_null(stats.t_composite.mean())},
                         {"pipeline", finite_or_null(pipeline_ms)},
                         {"read_input", finite_or_null(stats.t_read.mean())},
                         {"write_video", finite_or_null(stats.t_write.mean())}};
  rep["pipeline_fps"] = finite_or_null(1000.0 / pipeline_ms);
  rep["wall_s"] = seconds;
  rep["renderer"] = (*context)->renderer_name();
  rep["region_names"] = json::array();
  for (int g = 0; g < anatomy::kRegionCount; ++g) rep["region_names"].push_back(anatomy::name(static_cast<anatomy::Region>(g)));
  rep["memory"] = std::move(stats.memory);
  if (!a.no_per_frame) rep["per_frame"] = std::move(stats.per_frame);
  if (Status s = write_atomically(report_path, rep.dump(1) + "\n"); !s) return fail(s.error().message);
  if (!a.tracked.empty()) {
    if (Status s = tracked.write(tracked_path, info.source, a.filter, options.tracker.joint_limits, cut); !s) {
      return fail(s.error().message);
    }
  }
  if (!a.html.empty()) {
    static const char* colours[anatomy::kRegionCount] = {"#555", "#c33", "#36c", "#c80", "#393"};
    std::string page = "<!doctype html><meta charset=utf-8><title>anatomirror run</title>"
                       "<style>body{font:14px sans-serif;max-width:980px;margin:2em auto}</style>";
    page += "<h1>Image-space correction: η per region</h1><p>" + esc(info.source) + ", " + std::to_string(n) +
            " frames. η before " + num(stats.eta_before.mean(), 4) + " ± " + num(stats.eta_before.sd(), 4) + ", after " +
            num(stats.eta_after.mean(), 4) + " ± " + num(stats.eta_after.sd(), 4) + "; coverage of the user " +
            num(100 * stats.cov_before.mean(), 1) + " % → " + num(100 * stats.cov_after.mean(), 1) + " %.</p>";
    if (observer.true_eta.n > 0) {
      page += "<p>The subject's true anatomy at its true pose (a perfect tracker and calibration): η " +
              num(observer.true_eta.mean(), 4) + " ± " + num(observer.true_eta.sd(), 4) + " (" +
              num(observer.true_eta_silhouette.mean(), 4) + " against the noiseless silhouette).</p>";
    }
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<Series> series;
      for (int g = 0; g < anatomy::kRegionCount; ++g) {
        series.push_back({std::string(anatomy::name(static_cast<anatomy::Region>(g))), colours[g],
                          pass == 0 ? stats.plot_before[g] : stats.plot_after[g]});
      }
      page += std::string("<h2>") + (pass == 0 ? "Before correction" : "After correction") + "</h2>";
      page += lines(stats.plot_t, series, "η");
    }
    if (Status s = write_atomically(a.html, page); !s) return fail(s.error().message);
  }
  if (!a.no_video) {
    writer.release();
    std::error_code ec;
    fs::rename(tmp_video, out_path, ec);
    if (ec) return fail(a.out + ": cannot move the finished video into place: " + ec.message());
  }
  std::printf("%s: %lld frames (%ld with the user), correction %s\n", info.source.c_str(), static_cast<long long>(n),
              stats.body_frames, options.correct ? "on" : "off");
  std::printf("eta before %.4f +- %.4f, after %.4f +- %.4f; coverage %.1f %% -> %.1f %%; regions warped %.1f %%\n",
              stats.eta_before.mean(), stats.eta_before.sd(), stats.eta_after.mean(), stats.eta_after.sd(),
              100 * stats.cov_before.mean(), 100 * stats.cov_after.mean(),
              frames_all ? 100.0 * warped_all / frames_all : 0.0);
  if (observer.true_eta.n > 0) {
    std::printf("the true anatomy at the true pose (a perfect tracker and calibration): eta %.4f +- %.4f "
                "(%.4f against the noiseless silhouette)\n",
                observer.true_eta.mean(), observer.true_eta.sd(), observer.true_eta_silhouette.mean());
  }
  std::printf("ms per frame: track %.2f, skin+render %.2f, correct %.2f (beside the render), composite %.2f; "
              "frame %.1f ms (%.1f fps); input %.1f, video %.1f\n",
              stats.t_track.mean(), stats.t_skin.mean(), stats.t_correct.mean(), stats.t_composite.mean(), pipeline_ms,
              1000.0 / pipeline_ms, stats.t_read.mean(), stats.t_write.mean());
  std::printf("latency %.1f ms p50, %.1f ms p95, %.1f ms max (with the anatomy drawn: %.1f, %.1f, %.1f); %lld frames "
              "dropped%s\n", latency.p50_ms, latency.p95_ms, latency.max_ms, drawn_latency.p50_ms, drawn_latency.p95_ms,
              drawn_latency.max_ms, static_cast<long long>(feed.frames_dropped()), feed.realtime() ? " (real time)" : "");
  if (!a.no_video) std::printf("wrote %s\n", fs::absolute(out_path).string().c_str());
  std::printf("wrote %s\n", fs::absolute(report_path).string().c_str());
  if (!a.tracked.empty()) std::printf("wrote %s\n", fs::absolute(tracked_path).string().c_str());
  if (interrupted()) {
    std::printf("interrupted (%s) after %lld frames: the outputs have those\n", interrupt_name(), static_cast<long long>(n));
    return kInterruptedExitCode;
  }
  return stopped.empty() ? 0 : 1;
}

// Batch mode: every input (a folder that is not a recording: its recordings), each to
// DIR/<name>.overlay.mp4 and DIR/<name>.run.json; past a bad one with its error in
// DIR/summary.json; exit 1 if any failed (130 when interrupted).
int run_batch(const RunArgs& a) {
  const fs::path dir(a.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    std::cerr << "anatomirror run: error: --out-dir " << a.out_dir << ": cannot create the folder\n";
    return 1;
  }
  const std::vector<BatchItem> items = expand_inputs(a.inputs);
  json files = json::array();
  int ok = 0, bad = 0, cut = 0;
  for (std::size_t k = 0; k < items.size(); ++k) {
    const BatchItem& it = items[k];
    json f{{"input", it.input}, {"name", it.name}};
    if (interrupted()) {
      f["status"] = "skipped";
      ++cut;
      files.push_back(f);
      continue;
    }
    int code = 1;
    last_error.clear();
    if (!it.error.empty()) {
      last_error = it.error;
      std::cerr << "anatomirror run: error: " << it.error << "\n";
    } else {
      if (!a.quiet) std::fprintf(stderr, "[%zu/%zu] %s\n", k + 1, items.size(), it.input.c_str());
      RunArgs one = a;
      one.input = it.input;
      one.out = (dir / (it.name + ".overlay.mp4")).string();
      one.report = (dir / (it.name + ".run.json")).string();
      one.html.clear();
      one.debug_out.clear();
      code = run_pipeline(one);
    }
    if (code == 0) {
      ++ok;
      f["status"] = "ok";
      f["report"] = it.name + ".run.json";
      if (!a.no_video) f["video"] = it.name + ".overlay.mp4";
      std::ifstream in(dir / (it.name + ".run.json"));
      const json r = json::parse(in, nullptr, false);
      if (!r.is_discarded()) {
        for (const char* key : {"frames", "eta_before_mean", "eta_after_mean", "pipeline_fps"}) f[key] = r[key];
      }
    } else if (code == kInterruptedExitCode) {
      ++cut;
      f["status"] = "interrupted";
    } else {
      ++bad;
      f["status"] = "failed";
      f["error"] = last_error;
    }
    files.push_back(f);
  }
  const json summary{{"format", "anatomirror-run-batch"}, {"version", 1}, {"software_version", ANATOMIRROR_VERSION},
                     {"files", files}, {"ok", ok}, {"failed", bad}, {"interrupted", cut > 0}};
  const fs::path summary_path = dir / "summary.json";
  const Status written = write_atomically(summary_path, summary.dump(2) + "\n");
  std::printf("%d of %zu run, %d failed%s; %s %s\n", ok, items.size(), bad, cut ? ", some interrupted or skipped" : "",
              written ? "wrote" : "could not write", summary_path.string().c_str());
  if (cut > 0) return kInterruptedExitCode;
  return bad > 0 || !written ? 1 : 0;
}

int run_command(RunArgs a) {
  if (!a.out_dir.empty()) {
    if (!a.html.empty() || !a.debug_out.empty()) {
      std::cerr << "anatomirror run: error: --html and --debug-out name one file: they do not go with --out-dir\n";
      return 1;
    }
    return run_batch(a);
  }
  if (a.inputs.size() != 1) {
    std::cerr << "anatomirror run: error: " << a.inputs.size() << " inputs: several inputs need --out-dir DIR (batch mode)\n";
    return 1;
  }
  a.input = a.inputs[0];
  return run_pipeline(a);
}

}  // namespace

void register_run(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand(
      "run", "The whole mirror pipeline per frame: track, render, image-space correction (paper 5), composite");
  cmd->add_option("input", args->inputs, "recording folder with depth and body index, or 'builtin[:seed=N;...]'; "
                                         "with --out-dir any number of them, or folders of recordings")
      ->required();
  CLI::Option* out_dir = cmd->add_option("--out-dir", args->out_dir,
                                         "batch mode: run every input, write DIR/<name>.overlay.mp4 and .run.json, go on "
                                         "past bad ones, write DIR/summary.json; exit 1 if any failed");
  cmd->add_option("--out", args->out, "output video (.mp4)")->capture_default_str()->excludes(out_dir);
  cmd->add_option("--report", args->report, "run report (JSON)")->capture_default_str()->excludes(out_dir);
  cmd->add_option("--html", args->html, "also a page with eta over time per region, before and after");
  cmd->add_option("--user", args->user, "user-specific model (.glb from 'anatomirror calibrate' or 'model'): its anatomy, "
                                        "and its skeleton as the tracker's fixed bone lengths; default: the generic model "
                                        "fitted to the skeleton estimated from the stream");
  cmd->add_flag("--no-correct", args->no_correct, "no image-space correction (eta is still measured)");
  cmd->add_option("--occlusion", args->occlusion, "layering of the corrected regions: depth (each region's rendered "
                                                  "depth, warped with it) or cylinders (the paper's synthetic depth)")
      ->capture_default_str();
  cmd->add_option("--skip-eta", args->skip_eta, "regions with eta at least this are not warped (paper: 0.9; > 1: warp all)")
      ->capture_default_str();
  cmd->add_option("--lambda", args->lambda, "thin-plate spline regularisation")->capture_default_str();
  cmd->add_option("--margin", args->margin_px, "how far inside the depth contour the anatomy is kept, depth px")
      ->capture_default_str();
  cmd->add_option("--end-search", args->end_search_px,
                  "limbs' end search: wrists and ankles, then hands and feet, moved up to this many depth px onto the user (0: off)")
      ->capture_default_str();
  cmd->add_option("--landmark-weight", args->landmark_weight, "weight of the Kinect landmarks against the features (1)")
      ->capture_default_str();
  cmd->add_option("--systems", args->systems, "systems to show: skin,bone,muscle,organ or all")->capture_default_str();
  cmd->add_option("--sex", args->sex, "sex of the generic model: f or m")->capture_default_str();
  cmd->add_option("--detail", args->detail, "generic model detail: standard or light")->capture_default_str();
  cmd->add_option("--filter", args->filter, "tracking filter: kalman, holt, oneeuro or none")->capture_default_str();
  cmd->add_option("--opacity", args->opacity, "overlay opacity in [0, 1]")->capture_default_str();
  cmd->add_option("--scale", args->scale, "output size relative to the colour camera, in [0.1, 1]")->capture_default_str();
  cmd->add_option("--max-frames", args->max_frames, "at most this many frames (0: all)");
  cmd->add_flag("--no-video", args->no_video, "no video, only the report");
  cmd->add_flag("--realtime", args->realtime,
                "play the input at its own timestamps, as the sensor delivered it: frames the pipeline cannot take in "
                "time are dropped (run.json: dropped_frames, latency_ms); live sources always run so");
  cmd->add_option("--speed", args->speed, "with --realtime: the timestamps divided by this")->capture_default_str();
  cmd->add_option("--warmup-frames", args->warmup_frames,
                  "without --user: each body's skeleton is measured from its first this many frames, which show no "
                  "anatomy (the pipeline is causal: nothing reads ahead)")
      ->capture_default_str();
  cmd->add_option("--colour", args->colour, "an NTU .skeleton: its RGB video (default: <name>_rgb.avi beside it)");
  cmd->add_option("--bodies", args->bodies, "an Azure Kinect / Femto .mkv: the Body Tracking SDK's JSON (default: found beside it)");
  cmd->add_flag("--calibrate", args->calibrate,
                "calibrate the user inside the session (paper 2): once the T-pose, the elbow flexion and each knee "
                "flexion have been held, switch to the user's anatomy");
  cmd->add_option("--user-out", args->user_out, "with --calibrate: also write the user's anatomy (.glb)");
  cmd->add_option("--tracked", args->tracked, "also write the tracked skeletons (track's tracked.json format)");
  cmd->add_flag("--no-per-frame", args->no_per_frame, "no per-frame records in the report (long sessions)");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress display");
  cmd->add_option("--debug-frame", args->debug_frame, "draw this frame's correction (depth grid) into --debug-out");
  cmd->add_option("--debug-out", args->debug_out, "PNG for --debug-frame (and <name>_overlay.png: the composited frame)");
  cmd->callback([args, exit_code] { *exit_code = run_command(*args); });
}

}  // namespace anatomirror::apps
