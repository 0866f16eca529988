// `anatomirror render INPUT --out overlay.mp4`: tracks INPUT (paper §3), fits the generic
// anatomy to the tracked bone lengths, skins it to every tracked pose on the GPU and composites
// it over the colour frames (or, without colour, a neutral background with the tracked
// skeleton): the AR mirror image of paper Fig. 12/15, offline. Writes the video and a contact
// sheet PNG of a few frames. SIGINT/SIGTERM stop at the next frame: the video of the frames so
// far is finished and renamed into place, with its sheet (docs/RELIABILITY.md, "Interrupts").
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <unistd.h>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/composite.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/track/tracker.hpp"
#include "commands.hpp"
#include "anatomirror/pipeline/mirror_pipeline.hpp"
#include "eta_meter.hpp"
#include "interrupt.hpp"
#include "progress.hpp"
#include "tracked_take.hpp"

namespace anatomirror::apps {
namespace {

namespace fs = std::filesystem;

struct RenderArgs {
  std::string input;
  std::string out = "overlay.mp4";
  std::string sheet;  // default: <out stem>_sheet.png
  std::string systems = "bone,muscle,organ";
  std::string model_path;
  std::string sex = "m";
  std::string detail = "standard";
  std::string skinning = "dqs";
  std::string filter = "kalman";
  double opacity = 0.85;
  double scale = 1.0;
  bool no_mirror = false;
  bool no_skeleton = false;
  bool skeleton = false;
  std::string eta;  // η report (JSON); empty: none
  int max_frames = 0;
  int warmup_frames = track::TrackerOptions{}.online_warmup_frames;
  bool offline = false;  // skeletons estimated from the whole take first (not causal)
  bool quiet = false;
};


/// A neutral studio background: a dark vertical gradient, RGB.
void neutral_background(render::ImageRGB8& img, int w, int h) {
  img.resize(w, h);
  for (int v = 0; v < h; ++v) {
    const auto g = static_cast<std::uint8_t>(70 - 40 * v / std::max(1, h - 1));
    for (int u = 0; u < w; ++u) {
      std::uint8_t* p = img.at(u, v);
      p[0] = g;
      p[1] = static_cast<std::uint8_t>(g + 4);
      p[2] = static_cast<std::uint8_t>(g + 10);
    }
  }
}

int run_render(const RenderArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror render: error: " << msg << "\n";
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
  if (a.skinning != "dqs" && a.skinning != "lbs") return fail("--skinning '" + a.skinning + "' (expected dqs or lbs)");
  if (a.detail != "standard" && a.detail != "light") return fail("--detail '" + a.detail + "' (expected standard or light)");
  const fs::path out_path(a.out);
  if (out_path.extension() != ".mp4") return fail("--out " + a.out + ": expected a .mp4 file name");
  const fs::path sheet_path =
      a.sheet.empty() ? out_path.parent_path() / (out_path.stem().string() + "_sheet.png") : fs::path(a.sheet);
  if (!out_path.parent_path().empty() && !fs::is_directory(out_path.parent_path())) {
    return fail("--out " + a.out + ": folder " + out_path.parent_path().string() + " does not exist");
  }

  // A given model is read first: a bad file fails before any tracking work.
  anatomy::AnatomyModel model;
  if (!a.model_path.empty()) {
    auto m = anatomy::read_gltf(a.model_path);
    if (!m) return fail(m.error().message);
    model = std::move(*m);
  }

  // ---- input and tracking (paper §3) ----
  track::TrackerOptions options;
  auto kind = track::filter_from_name(a.filter);
  if (!kind) return fail(kind.error().message);
  options.filter.kind = *kind;
  if (a.warmup_frames < 1) return fail("--warmup-frames must be at least 1");
  options.online_warmup_frames = a.warmup_frames;
  auto take = track_take(a.input, options, a.max_frames, a.quiet, nullptr, a.offline);
  if (!take) return fail(take.error().message);
  const core::BodyStream& input = take->input;
  const std::vector<track::TrackedFrame>& tracked = take->frames;
  const bool show = !a.quiet && (isatty(STDERR_FILENO) || input.frames.size() > 300);

  // ---- the anatomy: a given model, or the generic one fitted to the tracked bone lengths ----
  if (a.model_path.empty()) {
    anatomy::BodyParameters body;
    body.sex = *sex;
    anatomy::GenerateOptions go;
    go.detail = a.detail == "light" ? anatomy::Detail::Light : anatomy::Detail::Standard;
    go.systems = *systems;
    go.systems[static_cast<int>(anatomy::System::Skin)] = true;  // cheap, and toggled at render time
    auto m = anatomy::generate_anatomy(body, go, take->skeleton);
    if (!m) return fail("generating the anatomy: " + m.error().message);
    model = std::move(*m);
  }

  // ---- GPU ----
  auto context = render::GlContext::create_headless();
  if (!context) return fail(context.error().message);
  io::FrameSource& source = *take->source;
  const bool has_colour = source.info().has_colour;
  // The recording's own colour camera (the virtual Kinect's has its baseline explicit).
  const core::CameraModel colour_camera = has_colour ? source.info().colour_camera : core::kinect_v2_color();
  const int width = std::max(16, static_cast<int>(std::lround(colour_camera.width * a.scale)) / 2 * 2);
  const int height = std::max(16, static_cast<int>(std::lround(colour_camera.height * a.scale)) / 2 * 2);
  auto renderer = render::AnatomyRenderer::create(model, width, height);
  if (!renderer) return fail(renderer.error().message);
  render::RenderSettings settings;
  settings.systems = *systems;
  settings.skinning = a.skinning == "lbs" ? anatomy::Skinning::Linear : anatomy::Skinning::DualQuaternion;
  settings.camera = render::scale_camera(colour_camera, width, height);
  settings.mirror = !a.no_mirror;
  // The per-region layers feed the image-space correction (paper §5, a later stage); until it
  // runs here only the combined image is needed, which saves one geometry pass per frame.
  settings.draw_layers = false;
  if (auto s = settings.validate(); !s) return fail(s.error().message);
  // Without colour frames: a neutral background with the tracked skeleton (unless told
  // otherwise); over colour frames the anatomy alone, as the mirror shows it (--skeleton adds it).
  const bool draw_skeleton = has_colour ? a.skeleton : !a.no_skeleton;
  // η against the sensor's body index (paper §5), on the depth grid.
  std::optional<EtaMeter> eta;
  if (!a.eta.empty()) {
    if (!source.info().has_body_index) {
      return fail("--eta: " + source.info().source + " has no body index (recordings of the virtual Kinect or a sensor have)");
    }
    auto m = EtaMeter::create(model, source.info().depth_camera, settings.systems, settings.skinning);
    if (!m) return fail("--eta: " + m.error().message);
    eta.emplace(std::move(*m));
  }
  const bool read_frames = has_colour || eta.has_value();
  if (read_frames) {
    if (auto s = source.rewind(); !s) return fail(s.error().message);
  }
  core::SensorFrame sensor_frame;

  // ---- output, written under a temporary name and renamed when complete ----
  const fs::path tmp_video = out_path.parent_path() / (out_path.stem().string() + ".part.mp4");
  const double fps = input.nominal_fps > 0 ? input.nominal_fps : 30.0;
  cv::VideoWriter writer(tmp_video.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, cv::Size(width, height));
  if (!writer.isOpened()) return fail(a.out + ": cannot open the video for writing (OpenCV videoio, mp4v)");
  // Interrupted before a single frame: no video (an empty MP4 plays nowhere), nothing written.
  auto stop_before_any = [&] {
    writer.release();
    std::error_code ignored;
    fs::remove(tmp_video, ignored);
    std::fprintf(stderr, "anatomirror render: interrupted (%s) before the first frame; nothing written\n",
                 interrupt_name());
    return kInterruptedExitCode;
  };
  if (interrupted()) return stop_before_any();

  render::ImageRGB8 background, composed;
  render::ImageRGBA8 overlay;
  neutral_background(background, width, height);
  cv::Mat bgr(height, width, CV_8UC3);
  const std::size_t total = tracked.size();
  std::size_t n = total;  // frames rendered: fewer when interrupted
  std::vector<std::size_t> sheet_frames;
  for (int k = 0; k < 6; ++k) sheet_frames.push_back(std::min(n - 1, (2 * k + 1) * n / 12));
  std::vector<cv::Mat> sheet_tiles;
  std::vector<std::size_t> sheet_labels;
  Eigen::AlignedBox2d body_box;  // the body's extent over the sheet's frames, px
  int body_frames = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < n; ++i) {
    if (interrupted()) {  // keep the frames so far: the video ends here
      n = i;
      if (show) std::fprintf(stderr, "\n");
      break;
    }
    const track::TrackedBody* tb = take->main_body(i);
    if (read_frames) {
      auto got = source.next(sensor_frame);
      if (!got) return fail(got.error().message);
      if (!*got) return fail(source.info().source + ": ended after " + std::to_string(i) + " colour frames");
      if (auto s = (*context)->make_current(); !s) return fail(s.error().message);  // the source may render too
      if (has_colour) {  // else the neutral background made before the loop stays
        if (!pipeline::take_colour(sensor_frame.colour, width, height, background)) neutral_background(background, width, height);
        if (a.no_mirror) render::flip_horizontal(background);
      }
    }
    if (tb) {
      ++body_frames;
      const auto X_DA = anatomy::skinning_transforms(model, tb->pose);
      if (eta && !sensor_frame.body_index.empty()) {
        std::uint8_t slot = 0;
        for (std::size_t b = 0; b < sensor_frame.bodies.bodies.size() && b < sensor_frame.body_slot.size(); ++b) {
          if (sensor_frame.bodies.bodies[b].id == take->main_id) slot = sensor_frame.body_slot[b];
        }
        const double t_s = (tracked[i].timestamp_us - tracked[0].timestamp_us) * 1e-6;
        if (auto s = eta->measure(X_DA, sensor_frame.body_index, slot, t_s); !s) {
          return fail("frame " + std::to_string(i) + ": eta: " + s.error().message);
        }
      }
      renderer->set_pose(X_DA);
      if (auto s = renderer->render(settings); !s) return fail("frame " + std::to_string(i) + ": " + s.error().message);
      if (draw_skeleton) {
        if (auto s = renderer->draw_skeleton(core::positions_of(tb->body)); !s) return fail(s.error().message);
      }
      if (auto s = renderer->read_combined(overlay); !s) return fail(s.error().message);
      if (auto s = render::composite_over(background, overlay, static_cast<float>(a.opacity), composed); !s) {
        return fail(s.error().message);
      }
    } else {
      composed = background;  // a frame without the user: the background alone
    }
    cv::Mat rgb(height, width, CV_8UC3, composed.rgb.data());
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!tb) {
      cv::putText(bgr, "no body tracked", cv::Point(20, 40), cv::FONT_HERSHEY_SIMPLEX, 1.0, cv::Scalar(200, 200, 200), 2);
    }
    writer.write(bgr);
    if (std::find(sheet_frames.begin(), sheet_frames.end(), i) != sheet_frames.end() &&
        sheet_tiles.size() < sheet_frames.size()) {
      sheet_tiles.push_back(bgr.clone());
      sheet_labels.push_back(i);
      if (tb) {
        for (const auto& joint : tb->body.joints) {
          if (auto uv = settings.camera.project(joint.p_D)) body_box.extend(*uv);
        }
      }
    }
    if (i % 10 == 0 || i + 1 == n) progress("rendering", i, n, show);
  }
  if (n == 0) return stop_before_any();
  if (n < total && sheet_tiles.size() < sheet_frames.size() && (sheet_labels.empty() || sheet_labels.back() != n - 1)) {
    // Interrupted before the sheet's later frames: the last frame drawn is on it too.
    sheet_tiles.push_back(bgr.clone());
    sheet_labels.push_back(n - 1);
    if (const track::TrackedBody* tb = take->main_body(n - 1)) {
      for (const auto& joint : tb->body.joints) {
        if (auto uv = settings.camera.project(joint.p_D)) body_box.extend(*uv);
      }
    }
  }
  writer.release();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (eta) {
    const nlohmann::json eta_report = eta->report();
    const fs::path eta_path(a.eta), tmp = eta_path.string() + ".tmp";
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << eta_report.dump(1) << "\n";
    out.close();
    std::error_code ec;
    if (!out) return fail(a.eta + ": cannot write");
    fs::rename(tmp, eta_path, ec);
    if (ec) return fail(a.eta + ": " + ec.message());
    const auto& r = eta_report;
    std::printf("eta (before correction) %.4f +- %.4f over %zu frames, anatomy covers %.1f %% of the silhouette; wrote %s\n",
                r["eta_before_mean"].get<double>(), r["eta_before_std"].get<double>(), eta->frames(),
                100 * r["coverage_mean"].get<double>(), a.eta.c_str());
  }
  std::error_code ec;
  fs::rename(tmp_video, out_path, ec);
  if (ec) return fail(a.out + ": cannot move the finished video into place: " + ec.message());

  // Contact sheet: six frames spread over the take, 3 × 2, cropped to the body (with a margin
  // for the limbs' surface) so that it can be judged at a glance.
  cv::Rect crop(0, 0, width, height);
  if (!body_box.isEmpty()) {
    const Eigen::Vector2d c = body_box.center();
    const double h = std::clamp(1.3 * body_box.sizes().y() + 0.1 * height, 0.2 * height, 1.0 * height);
    const double w = std::min(1.0 * width, h * 3.0 / 4.0 + 0.5 * body_box.sizes().x());
    const int x0 = std::clamp(static_cast<int>(c.x() - w / 2), 0, width - static_cast<int>(w));
    const int y0 = std::clamp(static_cast<int>(c.y() - h / 2), 0, height - static_cast<int>(h));
    crop = cv::Rect(x0, y0, static_cast<int>(w), static_cast<int>(h)) & cv::Rect(0, 0, width, height);
  }
  const int tile_h = 400;
  const int tile_w = std::max(16, tile_h * crop.width / std::max(1, crop.height));
  std::vector<cv::Mat> tiles;
  for (std::size_t k = 0; k < sheet_tiles.size(); ++k) {
    cv::Mat tile;
    cv::resize(sheet_tiles[k](crop), tile, cv::Size(tile_w, tile_h), 0, 0, cv::INTER_AREA);
    char label[64];
    std::snprintf(label, sizeof label, "frame %zu  t = %.2f s", sheet_labels[k],
                  (tracked[sheet_labels[k]].timestamp_us - tracked[0].timestamp_us) * 1e-6);
    cv::putText(tile, label, cv::Point(8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1);
    tiles.push_back(tile);
  }
  while (tiles.size() < 6) tiles.push_back(cv::Mat::zeros(tile_h, tile_w, CV_8UC3));
  cv::Mat row0, row1, sheet;
  cv::hconcat(std::vector<cv::Mat>{tiles[0], tiles[1], tiles[2]}, row0);
  cv::hconcat(std::vector<cv::Mat>{tiles[3], tiles[4], tiles[5]}, row1);
  cv::vconcat(row0, row1, sheet);
  const fs::path tmp_sheet = sheet_path.parent_path() / (sheet_path.stem().string() + ".part.png");
  if (!cv::imwrite(tmp_sheet.string(), sheet)) return fail(sheet_path.string() + ": cannot write the contact sheet");
  fs::rename(tmp_sheet, sheet_path, ec);
  if (ec) return fail(sheet_path.string() + ": " + ec.message());

  if (n < total) std::printf("interrupted (%s) after %zu of %zu frames: the video has those\n", interrupt_name(), n, total);
  std::printf("%s: %zu frames (%d with the tracked body), model %s with %zu structures, %zu vertices, %zu triangles\n",
              input.source.c_str(), n, body_frames, model.source.c_str(), model.structures.size(), model.vertex_count(),
              model.triangle_count());
  std::printf("rendered %dx%d on %s in %.1f s (%.1f ms per frame incl. video encoding)\n", width, height,
              (*context)->renderer_name().c_str(), seconds, 1e3 * seconds / static_cast<double>(n));
  std::printf("wrote %s\nwrote %s\n", fs::absolute(out_path).string().c_str(), fs::absolute(sheet_path).string().c_str());
  return n < total ? kInterruptedExitCode : 0;
}

}  // namespace

void register_render(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render", "Track a recording and render the anatomy over it: overlay video (MP4) and a contact sheet (PNG)");
  cmd->add_option("input", args->input, "recording folder, NTU .skeleton, .bvh, Azure Kinect .csv, 'builtin[:seed=N;...]' (the "
                                    "virtual Kinect) or 'scripted'")
      ->required();
  cmd->add_option("--out", args->out, "output video (.mp4)")->capture_default_str();
  cmd->add_option("--sheet", args->sheet, "contact sheet PNG (default: <out>_sheet.png)");
  cmd->add_option("--systems", args->systems, "systems to show: skin,bone,muscle,organ or all")->capture_default_str();
  cmd->add_option("--model", args->model_path, "anatomy model (.glb/.gltf from 'anatomirror model'); default: the "
                                                "generic model fitted to the tracked bone lengths");
  cmd->add_option("--sex", args->sex, "sex of the generic model: f or m")->capture_default_str();
  cmd->add_option("--detail", args->detail, "generic model detail: standard or light")->capture_default_str();
  cmd->add_option("--skinning", args->skinning, "dqs (dual quaternion, Kavan 2008) or lbs (linear blend)")
      ->capture_default_str();
  cmd->add_option("--filter", args->filter, "tracking filter: kalman, holt, oneeuro or none")->capture_default_str();
  cmd->add_option("--opacity", args->opacity, "overlay opacity in [0, 1]")->capture_default_str();
  cmd->add_option("--scale", args->scale, "output size relative to the 1920x1080 colour camera, in [0.1, 1]")
      ->capture_default_str();
  cmd->add_flag("--no-mirror", args->no_mirror, "show the true camera view instead of the mirror view");
  cmd->add_flag("--no-skeleton", args->no_skeleton, "do not draw the tracked skeleton (input without colour)");
  cmd->add_flag("--skeleton", args->skeleton, "draw the tracked skeleton over colour frames too");
  cmd->add_option("--max-frames", args->max_frames, "render at most this many frames (0: all)");
  cmd->add_option("--warmup-frames", args->warmup_frames,
                  "each body's skeleton is measured from its first this many frames, which show no anatomy (causal)")
      ->capture_default_str();
  cmd->add_flag("--offline", args->offline,
                "measure each body's skeleton from the whole take first: every frame shows the anatomy, but a frame's "
                "output then depends on later frames");
  cmd->add_option("--eta", args->eta, "also measure eta (paper 5) per region against the input's body index: JSON");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress display");
  cmd->callback([args, exit_code] { *exit_code = run_render(*args); });
}

}  // namespace anatomirror::apps
