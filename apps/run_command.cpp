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
#include "anatomirror/correct/overlay_pipeline.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/render/composite.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/track/tracker.hpp"
#include "batch_inputs.hpp"
#include "commands.hpp"
#include "write_file.hpp"
#include "frame_parts.hpp"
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

struct MeanSd {
  double s = 0, s2 = 0;
  long n = 0;
  void add(double x) {
    if (!std::isfinite(x)) return;
    s += x;
    s2 += x * x;
    ++n;
  }
  double mean() const { return n ? s / n : NAN; }
  double sd() const { return n > 1 ? std::sqrt(std::max(0.0, s2 / n - mean() * mean())) : NAN; }
};
json finite_or_null(double x) { return std::isfinite(x) ? json(x) : json(); }


std::string last_error;  // the last run_pipeline failure, for the batch summary

int run_pipeline(const RunArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror run: error: " << msg << "\n";
    last_error = msg;
    return 1;
  };
  install_interrupt_handler();
  // ---- arguments, checked before any work ----
  auto systems = anatomy::parse_system_list(a.systems);
  if (!systems) return fail("--systems: " + systems.error().message);
  if (!(a.opacity >= 0 && a.opacity <= 1)) return fail("--opacity " + std::to_string(a.opacity) + " is outside [0, 1]");
  if (!(a.scale >= 0.1 && a.scale <= 1.0)) return fail("--scale " + std::to_string(a.scale) + " is outside [0.1, 1]");
  auto sex = anatomy::parse_sex(a.sex);
  if (!sex) return fail("--sex '" + a.sex + "' (expected f or m)");
  if (a.detail != "standard" && a.detail != "light") return fail("--detail '" + a.detail + "' (expected standard or light)");
  if (a.occlusion != "depth" && a.occlusion != "cylinders") {
    return fail("--occlusion '" + a.occlusion + "' (expected depth or cylinders)");
  }
  correct::CorrectionOptions copt;
  copt.skip_eta = a.skip_eta;
  copt.tps.lambda = a.lambda;
  copt.margin_px = a.margin_px;
  copt.landmark_weight = a.landmark_weight;
  copt.end_search_px = a.end_search_px;
  if (Status s = copt.validate(); !s) return fail(s.error().message);
  const fs::path out_path(a.out), report_path(a.report);
  if (!a.no_video && out_path.extension() != ".mp4") return fail("--out " + a.out + ": expected a .mp4 file name");
  for (const fs::path& p : {out_path, report_path}) {
    if (!p.parent_path().empty() && !fs::is_directory(p.parent_path())) {
      return fail(p.string() + ": folder " + p.parent_path().string() + " does not exist");
    }
  }
  anatomy::AnatomyModel model;
  if (!a.user.empty()) {
    auto m = anatomy::read_gltf(a.user);
    if (!m) return fail(m.error().message);
    model = std::move(*m);
  }

  // ---- input: the body stream first (the skeleton model is estimated from it, paper §2.1) ----
  auto source_r = open_input(a.input);
  if (!source_r) return fail(source_r.error().message);
  io::FrameSource& source = **source_r;
  const io::SourceInfo info = source.info();
  const bool correct = !a.no_correct;
  if (correct && (!info.has_depth || !info.has_body_index)) {
    return fail(info.source + " has no " + (info.has_depth ? "body index" : "depth") +
                " images: the image-space correction needs both (a recording of the virtual Kinect or a sensor); "
                "run it with --no-correct");
  }
  auto stream_r = bodies_of(source);
  if (!stream_r) return fail(stream_r.error().message);
  core::BodyStream stream = std::move(*stream_r);
  // The virtual Kinect's true joints (a recording's ground_truth.json, or the live session's):
  // how far the anatomy's 2D skeleton is from them, before and after the correction (the
  // alignment measured against the truth, not the silhouette).
  std::optional<core::BodyStream> truth = source.true_joints();
  // And the η of the subject's true anatomy at its true pose (the virtual Kinect measures it
  // while recording): what a perfect tracker and calibration would have, beside η before.
  std::vector<kinect::TrueAnatomyEta> true_anatomy_eta;
  if (!source.ground_truth_file().empty()) {
    auto gt = kinect::read_ground_truth(source.ground_truth_file());
    if (!gt) return fail(gt.error().message);
    truth = std::move(gt->joints);
    true_anatomy_eta = std::move(gt->true_anatomy_eta);
  }
  // Comparable only when the same systems are drawn as the virtual Kinect measured. Played
  // live, the virtual Kinect measures it frame by frame.
  const bool true_eta_comparable = *systems == render::RenderSettings{}.systems;
  if (true_eta_comparable && true_anatomy_eta.empty()) {
    if (auto on = kinect::enable_true_anatomy_eta(source); !on) return fail(on.error().message);
  }
  if (truth && truth->frames.size() != stream.frames.size()) {
    return fail((source.ground_truth_file().empty() ? info.source : source.ground_truth_file().string()) + ": " +
                std::to_string(truth->frames.size()) + " frames of true joints, the recording " +
                std::to_string(stream.frames.size()));
  }
  if (a.max_frames > 0 && stream.frames.size() > static_cast<std::size_t>(a.max_frames)) {
    stream.frames.resize(static_cast<std::size_t>(a.max_frames));
  }
  if (stream.frames.empty()) return fail(info.source + ": no frames");
  track::TrackerOptions topt;
  auto kind = track::filter_from_name(a.filter);
  if (!kind) return fail(kind.error().message);
  topt.filter.kind = *kind;
  track::Tracker tracker(topt);
  // The main user: the body seen in most frames (docs/RELIABILITY.md, "Two bodies").
  std::map<std::uint64_t, int> seen = frames_per_body(stream);
  // A user's model (--user, from `calibrate`) brings the user's skeleton: the fixed bone
  // lengths the tracker keeps (paper §3.1, measured in the calibration), not the stream's
  // median estimate.
  if (const auto user = most_seen_body(stream); user && !model.structures.empty()) {
    tracker.set_model(*user, model.skeleton);
  }
  if (Status s = tracker.prepare(stream); !s) return fail(s.error().message);
  std::optional<std::uint64_t> main_id;
  for (const auto& [id, count] : seen) {
    if (tracker.model(id) && (!main_id || count > seen[*main_id])) main_id = id;
  }
  if (!main_id) return fail(info.source + ": no body could be tracked");
  if (model.structures.empty()) {
    anatomy::BodyParameters body;
    body.sex = *sex;
    anatomy::GenerateOptions go;
    go.detail = a.detail == "light" ? anatomy::Detail::Light : anatomy::Detail::Standard;
    go.systems = *systems;
    auto m = anatomy::generate_anatomy(body, go, *tracker.model(*main_id));
    if (!m) return fail("generating the anatomy: " + m.error().message);
    model = std::move(*m);
  }

  // ---- GPU ----
  auto context = render::GlContext::create_headless();
  if (!context) return fail(context.error().message);
  const core::CameraModel colour_camera = info.has_colour ? info.colour_camera : core::kinect_v2_color();
  const int width = std::max(16, static_cast<int>(std::lround(colour_camera.width * a.scale)) / 2 * 2);
  const int height = std::max(16, static_cast<int>(std::lround(colour_camera.height * a.scale)) / 2 * 2);
  render::RenderSettings settings;
  settings.systems = *systems;
  settings.camera = render::scale_camera(colour_camera, width, height);
  auto pipeline_r = correct::OverlayPipeline::create(model, settings, info.depth_camera, copt);
  if (!pipeline_r) return fail(pipeline_r.error().message);
  correct::OverlayPipeline& pipeline = *pipeline_r;
  pipeline.set_occlusion(a.occlusion == "cylinders" ? render::Occlusion::Cylinders : render::Occlusion::LayerDepth);
  if (auto s = source.rewind(); !s) return fail(s.error().message);

  // ---- output, under temporary names, renamed when complete ----
  const fs::path tmp_video = out_path.parent_path() / (out_path.stem().string() + ".part.mp4");
  const double fps = stream.nominal_fps > 0 ? stream.nominal_fps : 30.0;
  cv::VideoWriter writer;
  if (!a.no_video) {
    writer.open(tmp_video.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, cv::Size(width, height));
    if (!writer.isOpened()) return fail(a.out + ": cannot open the video for writing (OpenCV videoio, mp4v)");
  }
  const bool show = !a.quiet && (isatty(STDERR_FILENO) || stream.frames.size() > 300);

  core::SensorFrame frame;
  render::ImageRGB8 background, composed;
  render::ImageRGBA8 overlay;
  cv::Mat bgr(height, width, CV_8UC3);
  correct::CorrectionResult result;
  correct::StageTimes times;
  MeanSd t_track, t_skin, t_correct, t_composite, t_read, t_write, t_pipeline;
  MeanSd eta_before, eta_after, cov_before, cov_after;
  std::array<MeanSd, anatomy::kRegionCount> truth_err_before, truth_err_after;  // px, per region's joints
  MeanSd truth_all_before, truth_all_after;
  MeanSd true_eta, true_eta_silhouette;  // the true anatomy at the true pose (kinect::TrueAnatomyEta)
  std::array<MeanSd, anatomy::kRegionCount> true_eta_region;
  std::array<MeanSd, anatomy::kRegionCount> reg_before, reg_after;
  std::array<long, anatomy::kRegionCount> reg_frames{}, reg_warped{};
  std::array<double, anatomy::kRegionCount> reg_px_before{}, reg_px_after{};
  std::array<double, anatomy::kRegionCount> reg_out_before{}, reg_out_after{};  // anatomy px off the user
  std::map<std::string, long> reasons;
  json per_frame = json::array();
  json memory = json::array();  // resident memory, frame time and bone lengths once a minute of input
  MeanSd win_pipeline, win_eta_after;  // this minute's frames
  std::array<double, core::kBoneCount> first_bone_m{};  // the main body's tracked bone lengths, first frame
  bool have_first_bones = false;
  double win_bone_change_m = 0;  // largest |length - first length| of any bone this minute
  std::vector<double> plot_t;
  std::array<std::vector<double>, anatomy::kRegionCount> plot_before, plot_after;
  long body_frames = 0;
  const std::size_t total = stream.frames.size();
  std::size_t n = 0;
  const auto t_start = Clock::now();
  for (std::size_t i = 0; i < total; ++i) {
    if (interrupted()) break;
    auto t0 = Clock::now();
    auto got = source.next(frame);
    if (!got) return fail(got.error().message);
    if (!*got) break;  // the source ended early: what was done is kept
    t_read.add(ms_since(t0));
    if (auto s = (*context)->make_current(); !s) return fail(s.error().message);  // the source may render too

    t0 = Clock::now();
    const track::TrackedFrame tf = tracker.update(stream.frames[i]);
    const double track_ms = ms_since(t0);
    t_track.add(track_ms);
    const track::TrackedBody* tb = nullptr;
    for (const auto& b : tf.bodies) {
      if (b.body.id == *main_id) tb = &b;
    }
    const auto [raw, slot] = raw_body(frame, *main_id);
    if (!take_colour(frame.colour, width, height, background) &&
        (background.width != width || background.height != height)) {
      background.resize(width, height);
      std::fill(background.rgb.begin(), background.rgb.end(), std::uint8_t{40});
    }
    const double t_s = (stream.frames[i].timestamp_us - stream.frames[0].timestamp_us) * 1e-6;
    json fr = {{"frame", i}, {"t_s", t_s}};
    if (tb) {
      ++body_frames;
      const auto X_DA = anatomy::skinning_transforms(model, tb->pose);
      if (Status s = pipeline.frame(X_DA, core::positions_of(tb->body), raw, frame.depth, frame.body_index, slot,
                                    correct, overlay, result, times);
          !s) {
        return fail(info.source + ": frame " + std::to_string(i) + ": " + s.error().message);
      }
      if (static_cast<int>(i) == a.debug_frame && !a.debug_out.empty()) {
        const cv::Mat dbg = debug_image(result, frame.body_index, slot, pipeline.depth_layers(), pipeline.warped_depth_layers());
        if (!cv::imwrite(a.debug_out, dbg)) return fail(a.debug_out + ": cannot write");
        for (int r = 0; r < anatomy::kRegionCount; ++r) {
          const auto& rc = result.regions[r];
          std::fprintf(stderr, "debug frame %d region %s: %s, eta %.4f -> %.4f, px %ld -> %ld, %d features, %d landmarks, "
                       "residual %.2f px, max shift %.2f px, limb shift (%.0f, %.0f) px, end shift (%.0f, %.0f) px\n", a.debug_frame, std::string(anatomy::name(static_cast<anatomy::Region>(r))).c_str(),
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
      t0 = Clock::now();
      if (auto s = render::composite_over(background, overlay, static_cast<float>(a.opacity), composed); !s) {
        return fail(s.error().message);
      }
      const double composite_cpu = ms_since(t0);
      if (static_cast<int>(i) == a.debug_frame && !a.debug_out.empty()) {  // the composited frame beside it
        cv::Mat rgb(height, width, CV_8UC3, composed.rgb.data()), out_bgr;
        cv::cvtColor(rgb, out_bgr, cv::COLOR_RGB2BGR);
        const fs::path dp(a.debug_out);
        const fs::path overlay_png = dp.parent_path() / (dp.stem().string() + "_overlay.png");
        if (!cv::imwrite(overlay_png.string(), out_bgr)) return fail(overlay_png.string() + ": cannot write");
      }
      t_skin.add(times.skin_render_ms);
      t_correct.add(times.correct_ms);
      t_composite.add(times.composite_ms + composite_cpu);
      t_pipeline.add(times.frame_ms + composite_cpu);  // the stages overlap (overlay_pipeline.hpp)
      win_pipeline.add(times.frame_ms + composite_cpu + track_ms);
      win_eta_after.add(result.eta_after.eta_all);
      for (int b = 0; b < core::kBoneCount; ++b) {
        const auto& bone = core::bones()[b];
        const double len = (tb->body[bone.child].p_D - tb->body[bone.parent].p_D).norm();
        if (!have_first_bones) first_bone_m[b] = len;
        win_bone_change_m = std::max(win_bone_change_m, std::abs(len - first_bone_m[b]));
      }
      have_first_bones = true;
      eta_before.add(result.eta_before.eta_all);
      eta_after.add(result.eta_after.eta_all);
      const kinect::TrueAnatomyEta* te_now =
          i < true_anatomy_eta.size() ? &true_anatomy_eta[i] : kinect::last_true_anatomy_eta(source);
      if (true_eta_comparable && te_now != nullptr && te_now->measured()) {
        const kinect::TrueAnatomyEta& te = *te_now;
        true_eta.add(te.body_index);
        true_eta_silhouette.add(te.silhouette);
        for (int r = 0; r < anatomy::kRegionCount; ++r) true_eta_region[r].add(te.region[r]);
        fr["true_anatomy_eta"] = te.body_index;
      }
      cov_before.add(result.eta_before.coverage);
      cov_after.add(result.eta_after.coverage);
      json eb = json::array(), ea = json::array(), wr = json::array(), why = json::array();
      const bool plot = !a.html.empty();  // the page's series, kept only when asked for
      if (plot) plot_t.push_back(t_s);
      for (int r = 0; r < anatomy::kRegionCount; ++r) {
        const auto& rc = result.regions[r];
        reg_before[r].add(rc.eta_before);
        reg_after[r].add(rc.eta_after);
        if (plot) {
          plot_before[r].push_back(rc.eta_before);
          plot_after[r].push_back(rc.eta_after);
        }
        if (rc.pixels_before > 0) {
          ++reg_frames[r];
          reg_warped[r] += rc.warped();
          reg_px_before[r] += static_cast<double>(rc.pixels_before);
          reg_px_after[r] += static_cast<double>(rc.pixels_after);
          if (std::isfinite(rc.eta_before)) reg_out_before[r] += (1.0 - rc.eta_before) * static_cast<double>(rc.pixels_before);
          if (std::isfinite(rc.eta_after)) reg_out_after[r] += (1.0 - rc.eta_after) * static_cast<double>(rc.pixels_after);
          ++reasons[std::string(correct::name(rc.skipped))];
        }
        eb.push_back(finite_or_null(rc.eta_before));
        ea.push_back(finite_or_null(rc.eta_after));
        wr.push_back(rc.warped());
        why.push_back(correct::name(rc.skipped));
      }
      if (truth && correct) {
        // The true joints of the main body (the recording's ids), projected to the depth grid.
        const core::Body* tj = nullptr;
        for (const core::Body& b : truth->frames[i].bodies) {
          if (b.id == *main_id) tj = &b;
        }
        if (tj != nullptr) {
          double sb = 0, sa = 0;
          int count = 0;
          for (int r = 0; r < anatomy::kRegionCount; ++r) {
            double rb = 0, ra = 0;
            int rn = 0;
            for (core::JointId j : correct::region_joints(static_cast<anatomy::Region>(r))) {
              const int k = core::index(j);
              const auto uv = tj->joints[k].p_D.allFinite() ? info.depth_camera.project(tj->joints[k].p_D) : std::nullopt;
              if (!uv || !result.anatomy_2d[k].allFinite() || !result.updated_2d[k].allFinite()) continue;
              rb += (result.anatomy_2d[k] - *uv).norm();
              ra += (result.updated_2d[k] - *uv).norm();
              ++rn;
            }
            if (rn == 0) continue;
            truth_err_before[r].add(rb / rn);
            truth_err_after[r].add(ra / rn);
            sb += rb, sa += ra, count += rn;
          }
          if (count > 0) {
            truth_all_before.add(sb / count);
            truth_all_after.add(sa / count);
            fr["truth_joint_error_px_before"] = sb / count;
            fr["truth_joint_error_px_after"] = sa / count;
          }
        }
      }
      fr["eta_before"] = eb;
      fr["eta_after"] = ea;
      fr["eta_all_before"] = finite_or_null(result.eta_before.eta_all);
      fr["eta_all_after"] = finite_or_null(result.eta_after.eta_all);
      fr["coverage_before"] = finite_or_null(result.eta_before.coverage);
      fr["coverage_after"] = finite_or_null(result.eta_after.coverage);
      fr["warped"] = wr;
      fr["region_status"] = why;
      fr["ms"] = {{"skin_render", times.skin_render_ms}, {"correct", times.correct_ms},
                  {"composite", times.composite_ms + composite_cpu}, {"frame", times.frame_ms + composite_cpu}};
    } else {
      composed = background;
      fr["reason"] = tf.bodies.empty() && tf.skipped.empty() ? "no body in view" : "main body not tracked";
      ++reasons["no_body"];
    }
    if (!a.no_per_frame) per_frame.push_back(std::move(fr));
    if ((i + 1) % 1800 == 0 || i + 1 == total) {
      memory.push_back({{"frame", i + 1},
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
    if (!a.no_video) {
      t0 = Clock::now();
      cv::Mat rgb(height, width, CV_8UC3, composed.rgb.data());
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      if (!tb) cv::putText(bgr, "no body tracked", cv::Point(20, 40), cv::FONT_HERSHEY_SIMPLEX, 1.0, cv::Scalar(200, 200, 200), 2);
      writer.write(bgr);
      t_write.add(ms_since(t0));
    }
    ++n;
    if (i % 10 == 0 || i + 1 == total) progress("running", i, total, show);
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  if (show) std::fprintf(stderr, "\n");
  if (n == 0) {
    writer.release();
    std::error_code ignored;
    fs::remove(tmp_video, ignored);
    if (interrupted()) {
      std::fprintf(stderr, "anatomirror run: interrupted (%s) before the first frame; nothing written\n", interrupt_name());
      return kInterruptedExitCode;
    }
    return fail(info.source + ": no frames");
  }

  // ---- report ----
  json rep;
  rep["input"] = info.source;
  rep["frames"] = n;
  rep["frames_total"] = total;
  rep["frames_with_body"] = body_frames;
  rep["interrupted"] = n < total && interrupted();
  rep["correction"] = correct;
  rep["model"] = {{"source", model.source}, {"structures", model.structures.size()}, {"vertices", model.vertex_count()},
                  {"triangles", model.triangle_count()}};
  rep["output_size"] = {width, height};
  rep["options"] = {{"occlusion", a.occlusion}, {"skip_eta", copt.skip_eta}, {"lambda", copt.tps.lambda}, {"subdivisions", copt.subdivisions},
                    {"margin_px", copt.margin_px}, {"landmark_weight", copt.landmark_weight},
                    {"end_search_px", copt.end_search_px}};
  rep["what"] = "eta (paper 5): anatomy pixels inside the user's body index / anatomy pixels, on the depth grid, "
                "before and after the image-space correction; coverage: user pixels under the anatomy / user pixels; "
                "area_ratio: anatomy pixels after / before (a correction that shrinks the anatomy shows below 1)";
  rep["eta_before_mean"] = finite_or_null(eta_before.mean());
  rep["eta_before_std"] = finite_or_null(eta_before.sd());
  rep["eta_after_mean"] = finite_or_null(eta_after.mean());
  rep["eta_after_std"] = finite_or_null(eta_after.sd());
  rep["coverage_before_mean"] = finite_or_null(cov_before.mean());
  rep["coverage_after_mean"] = finite_or_null(cov_after.mean());
  double px_b = 0, px_a = 0;
  long frames_all = 0, warped_all = 0;
  json regions = json::object();
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    px_b += reg_px_before[r];
    px_a += reg_px_after[r];
    frames_all += reg_frames[r];
    warped_all += reg_warped[r];
    regions[std::string(anatomy::name(static_cast<anatomy::Region>(r)))] = {
        {"eta_before_mean", finite_or_null(reg_before[r].mean())},
        {"eta_before_std", finite_or_null(reg_before[r].sd())},
        {"eta_after_mean", finite_or_null(reg_after[r].mean())},
        {"eta_after_std", finite_or_null(reg_after[r].sd())},
        {"warped_fraction", reg_frames[r] ? json(static_cast<double>(reg_warped[r]) / reg_frames[r]) : json()},
        {"area_ratio", reg_px_before[r] > 0 ? json(reg_px_after[r] / reg_px_before[r]) : json()},
        {"outside_px_before_mean", reg_frames[r] ? json(reg_out_before[r] / reg_frames[r]) : json()},
        {"outside_px_after_mean", reg_frames[r] ? json(reg_out_after[r] / reg_frames[r]) : json()}};
    if (true_eta_region[r].n > 0) {
      regions[std::string(anatomy::name(static_cast<anatomy::Region>(r)))]["true_anatomy_eta_mean"] =
          finite_or_null(true_eta_region[r].mean());
    }
    if (truth_err_before[r].n > 0) {
      regions[std::string(anatomy::name(static_cast<anatomy::Region>(r)))]["truth_joint_error_px"] = {
          {"before_mean", truth_err_before[r].mean()}, {"after_mean", truth_err_after[r].mean()}};
    }
  }
  if (truth_all_before.n > 0) {
    rep["truth_joint_error_px"] = {
        {"what", "mean distance, depth px, of the regions' joints in the anatomy's 2D skeleton (before) and the "
                 "updated 2D skeleton (after the correction) from the virtual Kinect's true joints, projected"},
        {"before_mean", truth_all_before.mean()},
        {"before_std", finite_or_null(truth_all_before.sd())},
        {"after_mean", truth_all_after.mean()},
        {"after_std", finite_or_null(truth_all_after.sd())}};
  }
  if (true_eta.n > 0) {
    rep["true_anatomy_eta"] = {
        {"what", "eta of the virtual Kinect subject's true anatomy (bone, muscle, organ) drawn at its true pose, "
                 "against the body index (mean, std) and the noiseless silhouette: what a perfect tracker and "
                 "calibration would have before any correction"},
        {"mean", finite_or_null(true_eta.mean())},
        {"std", finite_or_null(true_eta.sd())},
        {"silhouette_mean", finite_or_null(true_eta_silhouette.mean())},
        {"frames", true_eta.n}};
  }
  rep["area_ratio"] = px_b > 0 ? json(px_a / px_b) : json();
  rep["regions"] = regions;
  rep["regions_warped_fraction"] = frames_all ? json(static_cast<double>(warped_all) / frames_all) : json();
  rep["region_status_counts"] = reasons;
  rep["ms_per_frame"] = {{"track", finite_or_null(t_track.mean())},
                         {"skin_render", finite_or_null(t_skin.mean())},
                         {"correct", finite_or_null(t_correct.mean())},
                         {"composite", finite_or_null(t_composite.mean())},
                         {"pipeline", finite_or_null(t_pipeline.mean() + t_track.mean())},
                         {"read_input", finite_or_null(t_read.mean())},
                         {"write_video", finite_or_null(t_write.mean())}};
  rep["pipeline_fps"] = finite_or_null(1000.0 / (t_pipeline.mean() + t_track.mean()));
  rep["wall_s"] = seconds;
  rep["renderer"] = (*context)->renderer_name();
  rep["region_names"] = json::array();
  for (int r = 0; r < anatomy::kRegionCount; ++r) rep["region_names"].push_back(anatomy::name(static_cast<anatomy::Region>(r)));
  rep["memory"] = std::move(memory);
  if (!a.no_per_frame) rep["per_frame"] = std::move(per_frame);
  if (Status s = write_atomically(report_path, rep.dump(1) + "\n"); !s) return fail(s.error().message);
  if (!a.html.empty()) {
    static const char* colours[anatomy::kRegionCount] = {"#555", "#c33", "#36c", "#c80", "#393"};
    std::string page = "<!doctype html><meta charset=utf-8><title>anatomirror run</title>"
                       "<style>body{font:14px sans-serif;max-width:980px;margin:2em auto}</style>";
    page += "<h1>Image-space correction: η per region</h1><p>" + esc(info.source) + ", " + std::to_string(n) +
            " frames. η before " + num(eta_before.mean(), 4) + " ± " + num(eta_before.sd(), 4) + ", after " +
            num(eta_after.mean(), 4) + " ± " + num(eta_after.sd(), 4) + "; coverage of the user " +
            num(100 * cov_before.mean(), 1) + " % → " + num(100 * cov_after.mean(), 1) + " %.</p>";
    if (true_eta.n > 0) {
      page += "<p>The subject's true anatomy at its true pose (a perfect tracker and calibration): η " +
              num(true_eta.mean(), 4) + " ± " + num(true_eta.sd(), 4) + " (" + num(true_eta_silhouette.mean(), 4) +
              " against the noiseless silhouette).</p>";
    }
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<Series> series;
      for (int r = 0; r < anatomy::kRegionCount; ++r) {
        series.push_back({std::string(anatomy::name(static_cast<anatomy::Region>(r))), colours[r],
                          pass == 0 ? plot_before[r] : plot_after[r]});
      }
      page += std::string("<h2>") + (pass == 0 ? "Before correction" : "After correction") + "</h2>";
      page += lines(plot_t, series, "η");
    }
    if (Status s = write_atomically(a.html, page); !s) return fail(s.error().message);
  }
  if (!a.no_video) {
    writer.release();
    std::error_code ec;
    fs::rename(tmp_video, out_path, ec);
    if (ec) return fail(a.out + ": cannot move the finished video into place: " + ec.message());
  }
  std::printf("%s: %zu frames (%ld with the user), correction %s\n", info.source.c_str(), n, body_frames,
              correct ? "on" : "off");
  std::printf("eta before %.4f +- %.4f, after %.4f +- %.4f; coverage %.1f %% -> %.1f %%; regions warped %.1f %%\n",
              eta_before.mean(), eta_before.sd(), eta_after.mean(), eta_after.sd(), 100 * cov_before.mean(),
              100 * cov_after.mean(), frames_all ? 100.0 * warped_all / frames_all : 0.0);
  if (true_eta.n > 0) {
    std::printf("the true anatomy at the true pose (a perfect tracker and calibration): eta %.4f +- %.4f "
                "(%.4f against the noiseless silhouette)\n",
                true_eta.mean(), true_eta.sd(), true_eta_silhouette.mean());
  }
  std::printf("ms per frame: track %.2f, skin+render %.2f, correct %.2f (beside the render), composite %.2f; "
              "frame %.1f ms (%.1f fps); input %.1f, video %.1f\n",
              t_track.mean(), t_skin.mean(), t_correct.mean(), t_composite.mean(), t_pipeline.mean() + t_track.mean(),
              1000.0 / (t_pipeline.mean() + t_track.mean()), t_read.mean(), t_write.mean());
  if (!a.no_video) std::printf("wrote %s\n", fs::absolute(out_path).string().c_str());
  std::printf("wrote %s\n", fs::absolute(report_path).string().c_str());
  if (n < total && interrupted()) {
    std::printf("interrupted (%s) after %zu of %zu frames: the outputs have those\n", interrupt_name(), n, total);
    return kInterruptedExitCode;
  }
  return 0;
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
  cmd->add_flag("--no-per-frame", args->no_per_frame, "no per-frame records in the report (long sessions)");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress display");
  cmd->add_option("--debug-frame", args->debug_frame, "draw this frame's correction (depth grid) into --debug-out");
  cmd->add_option("--debug-out", args->debug_out, "PNG for --debug-frame (and <name>_overlay.png: the composited frame)");
  cmd->callback([args, exit_code] { *exit_code = run_command(*args); });
}

}  // namespace anatomirror::apps
