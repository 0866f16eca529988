// `anatomirror view INPUT|MODEL`: the live window (GLFW + Dear ImGui). Plays a recording with
// the anatomy overlay (tracked, fitted to the user's bone lengths, skinned on the GPU), or shows
// a model in its bind pose with an orbit camera. Toggle systems, opacity, skinning and mirror;
// click a structure to see its name and system; the frame rate is shown. `--screenshot` saves
// the whole window (with the UI) after a few frames and exits: used under xvfb-run.
//
// An input with images (a recording of the virtual Kinect or a sensor, or `builtin`) is shown
// as the mirror: the colour frames with the overlay of the whole per-frame pipeline of `run`
// (correct::OverlayPipeline), the image-space correction (paper §5) switched on and off in the
// window, and a heads-up display of η before and after, per region, and the stage times.
#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <chrono>
#include <future>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/calibrate/user_calibration.hpp"
#include "anatomirror/correct/overlay_pipeline.hpp"
#include "anatomirror/pipeline/feed.hpp"
#include "anatomirror/pipeline/mirror_pipeline.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/composite.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/track/tracker.hpp"
#include "commands.hpp"
#include "tracked_take.hpp"

namespace anatomirror::apps {
namespace {

namespace fs = std::filesystem;

struct ViewArgs {
  std::string input;
  std::string sex = "m";
  std::string detail = "standard";
  int width = 1280, height = 720;
  std::string screenshot;
  int frames = 30;
  bool no_correct = false;  ///< start with the image-space correction off
  bool model_view = false;  ///< show the renderer's own view even when the input has images
  std::string user;         ///< the user's model (.glb from `calibrate`) for a recording; empty: fitted generic
  int warmup_frames = track::TrackerOptions{}.online_warmup_frames;  ///< the mirror's skeleton warm-up
  bool calibrate = false;   ///< calibrate the user in the session (the pose guide), then show their anatomy
  std::string bodies;       ///< an .mkv's body-tracking JSON
  std::string colour;       ///< an NTU file's RGB video
  bool after_calibration = false;  ///< --frames counts from the end of the session's calibration
};

/// The mirror of an input with images: each loop step takes the next sensor frame (a
/// recording plays in order and starts again at the end; a live source in real time, frames
/// it cannot take dropped), runs the library's per-frame pipeline on it (pipeline::MirrorPipeline:
/// causal, the same as `run`) and shows the composited colour frame.
class MirrorPlayer {
 public:
  /// `scale`: the composited image relative to the colour camera. `context`: the window's,
  /// made current by the pipeline for every frame (the virtual Kinect renders in its own).
  static Result<std::unique_ptr<MirrorPlayer>> create(std::unique_ptr<io::FrameSource> source,
                                                      std::optional<anatomy::AnatomyModel> user,
                                                      pipeline::PipelineOptions options, render::GlContext& context) {
    std::unique_ptr<MirrorPlayer> p(new MirrorPlayer);
    p->source_ = std::move(source);
    p->context_ = &context;
    auto pipe = pipeline::MirrorPipeline::create(options, p->source_->info(), std::move(user), &context);
    if (!pipe) return pipe.error();
    p->pipeline_ = std::move(*pipe);
    if (Status s = p->open_feed(); !s) return s.error();
    const int width = p->pipeline_->width(), height = p->pipeline_->height();
    glGenTextures(1, &p->texture_);
    glBindTexture(GL_TEXTURE_2D, p->texture_);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, width, height, 0, GL_RGB, GL_UNSIGNED_BYTE, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glGenFramebuffers(1, &p->fbo_);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, p->fbo_);
    glFramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, p->texture_, 0);
    if (glCheckFramebufferStatus(GL_READ_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      return make_error("the mirror's framebuffer is incomplete");
    }
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    return p;
  }
  ~MirrorPlayer() {
    if (fbo_) glDeleteFramebuffers(1, &fbo_);
    if (texture_) glDeleteTextures(1, &texture_);
  }
  MirrorPlayer(const MirrorPlayer&) = delete;
  MirrorPlayer& operator=(const MirrorPlayer&) = delete;

  bool can_correct() const { return pipeline_->can_correct(); }
  std::int64_t frame_index() const { return result_ ? result_->index : 0; }
  std::int64_t frame_count() const { return source_->info().frame_count; }
  const correct::CorrectionResult& result() const { return result_ ? result_->correction : empty_; }
  const pipeline::FrameResult* frame_result() const { return result_; }
  bool body_shown() const { return result_ != nullptr && result_->drawn(); }
  std::int64_t dropped() const { return feed_->frames_dropped(); }
  /// The anatomy shown; nullptr until it exists (the generic one once the user's skeleton is known).
  const anatomy::AnatomyModel* anatomy() const { return pipeline_->anatomy(); }
  /// The structure drawn at colour pixel (u, v) before the correction; -1 for none.
  int pick(int u, int v) {
    correct::OverlayPipeline* o = pipeline_->overlay();
    return o ? o->colour_renderer().pick(u, v) : -1;
  }
  /// The source stopped (a live stream, or an error): why; empty while it plays.
  const std::string& stopped() const { return stopped_; }

  /// The calibration inside the session (paper §2): the frames are watched for the poses;
  /// once all are held the user is calibrated on a second thread (the window stays live) and
  /// the mirror switches to their anatomy.
  void start_calibration(const calibrate::UserCalibrationOptions& options) { calibrator_.emplace(options); }
  enum class Calibration { Off, Guiding, Calibrating, Done, Failed };
  Calibration calibration() const { return calibration_; }
  const calibrate::PoseGuide* guide() const { return calibrator_ ? &calibrator_->guide() : nullptr; }
  const std::string& calibration_message() const { return calibration_message_; }
  double calibrating_s() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - calibration_started_).count();
  }

  /// Takes the next frame (`advance`; otherwise redraws the current one with the current
  /// switches, when they changed) and draws the composited mirror image into the texture.
  Status step(bool advance, bool correct_on, float opacity, const std::array<bool, anatomy::kSystemCount>& systems) {
    const bool changed = correct_on != correct_on_ || opacity != opacity_ || systems != systems_;
    correct_on_ = correct_on, opacity_ = opacity, systems_ = systems;
    pipeline_->set_correct(correct_on);
    pipeline_->set_opacity(opacity);
    pipeline_->set_systems(systems);
    if (!stopped_.empty()) return {};
    if (advance || !have_frame_) {
      auto got = feed_->next(frame_);
      if (!got) {
        stopped_ = got.error().message;  // shown in the window; the last image stays
        return {};
      }
      if (!*got) {
        if (source_->info().live) {
          stopped_ = source_->info().source + ": the stream ended";
          return {};
        }
        // A recording starts again (the tracker restarts its filters: time goes backwards).
        feed_.reset();
        if (auto s = source_->rewind(); !s) return s;
        if (Status s = open_feed(); !s) return s;
        got = feed_->next(frame_);
        if (!got) return got.error();
        if (!*got) return make_error(source_->info().source, ": no frames after rewinding");
      }
      have_frame_ = true;
    } else if (changed) {
      // The same frame again (the tracker repeats its output), over its own colour image.
      const render::ImageRGB8& bg = pipeline_->background();
      frame_.colour.resize(bg.width, bg.height);
      std::copy(bg.rgb.begin(), bg.rgb.end(), frame_.colour.rgb.begin());
    } else {
      return {};
    }
    auto r = pipeline_->process(frame_);
    if (!r) return r.error();
    feed_->done();
    result_ = *r;
    if (Status s = step_calibration(advance); !s) return s;
    glBindTexture(GL_TEXTURE_2D, texture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, result_->image->width, result_->image->height, GL_RGB, GL_UNSIGNED_BYTE,
                    result_->image->rgb.data());
    return {};
  }

  /// Shows the image in the window's framebuffer, letterboxed, the right way up; `mirror`
  /// false flips it left–right (the true camera view).
  void blit(int fb_w, int fb_h, bool mirror) const {
    const int w = pipeline_->width(), h = pipeline_->height();
    const double s = std::min(static_cast<double>(fb_w) / w, static_cast<double>(fb_h) / h);
    const int dw = static_cast<int>(w * s), dh = static_cast<int>(h * s);
    const int x0 = (fb_w - dw) / 2, y0 = (fb_h - dh) / 2;
    glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    // Row 0 of the image (its top) is the texture's first row, GL's bottom: flip vertically.
    const int dx0 = mirror ? x0 : x0 + dw, dx1 = mirror ? x0 + dw : x0;
    glBlitFramebuffer(0, 0, w, h, dx0, y0 + dh, dx1, y0, GL_COLOR_BUFFER_BIT, GL_LINEAR);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  }
  /// The image pixel under window framebuffer pixel (x, y from the top), or nullopt outside it.
  std::optional<std::pair<int, int>> image_pixel(double x, double y, int fb_w, int fb_h, bool mirror) const {
    const int w = pipeline_->width(), h = pipeline_->height();
    const double s = std::min(static_cast<double>(fb_w) / w, static_cast<double>(fb_h) / h);
    const double x0 = (fb_w - w * s) / 2, y0 = (fb_h - h * s) / 2;
    int u = static_cast<int>((x - x0) / s), v = static_cast<int>((y - y0) / s);
    if (u < 0 || v < 0 || u >= w || v >= h) return std::nullopt;
    if (!mirror) u = w - 1 - u;
    return std::make_pair(u, v);
  }

 private:
  MirrorPlayer() = default;
  Status open_feed() {
    auto f = pipeline::Feed::create(*source_, pipeline::FeedOptions{});
    if (!f) return f.error();
    feed_ = std::move(*f);
    return {};
  }
  std::unique_ptr<io::FrameSource> source_;
  render::GlContext* context_ = nullptr;
  std::unique_ptr<pipeline::MirrorPipeline> pipeline_;
  std::unique_ptr<pipeline::Feed> feed_;
  core::SensorFrame frame_;
  const pipeline::FrameResult* result_ = nullptr;
  correct::CorrectionResult empty_;
  bool have_frame_ = false, correct_on_ = true;
  float opacity_ = 1.0f;
  std::array<bool, anatomy::kSystemCount> systems_{};
  std::string stopped_;
  GLuint texture_ = 0, fbo_ = 0;
  std::optional<calibrate::SessionCalibrator> calibrator_;
  Calibration calibration_ = Calibration::Off;
  std::future<Result<calibrate::UserCalibration>> calibrating_;
  std::chrono::steady_clock::time_point calibration_started_;
  std::string calibration_message_;

  Status step_calibration(bool new_frame) {
    if (!calibrator_) return {};
    if (calibration_ == Calibration::Off) calibration_ = Calibration::Guiding;
    if (calibration_ == Calibration::Guiding && new_frame) {
      if (calibrator_->add(frame_, result_->user).complete()) {
        calibration_ = Calibration::Calibrating;
        calibration_started_ = std::chrono::steady_clock::now();
        const io::SourceInfo info = source_->info();
        calibrating_ = std::async(std::launch::async, [this, info] { return calibrator_->calibrate(info); });
      }
    } else if (calibration_ == Calibration::Calibrating &&
               calibrating_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      auto uc = calibrating_.get();
      if (!uc) {
        calibration_ = Calibration::Failed;
        calibration_message_ = uc.error().message;
        std::fprintf(stderr, "anatomirror view: the calibration failed: %s\n", calibration_message_.c_str());
        return {};
      }
      char msg[160];
      std::snprintf(msg, sizeof msg, "calibrated in %.1f s: stature %.3f m, shoulders %.3f m, hips %.3f m",
                    calibrating_s(), uc->calibration.size.stature_m, uc->calibration.size.shoulder_width_m,
                    uc->calibration.size.hip_width_m);
      calibration_message_ = msg;
      std::printf("%s\n", msg);
      std::fflush(stdout);
      if (Status s = pipeline_->set_user(std::move(uc->anatomy)); !s) return s;
      calibration_ = Calibration::Done;
    }
    return {};
  }
};

/// An orbit camera around `target` (frame D = A for a model in its bind pose): yaw about +y,
/// pitch about the camera's x, at `distance` m; image axes as the Kinect's (u grows with +x).
core::CameraModel orbit_camera(int w, int h, const Eigen::Vector3d& target, double yaw, double pitch,
                               double distance) {
  core::CameraModel c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = 0.9 * h;
  c.cx = 0.5 * w - 0.5;
  c.cy = 0.5 * h - 0.5;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX())).toRotationMatrix();
  const Eigen::Vector3d eye = target + R * Eigen::Vector3d(0, 0, -distance);
  c.R_KD = R.transpose();
  c.t_KD = -c.R_KD * eye;
  return c;
}

/// The calibration's panel (paper §2 in the session): the pose to hold, its hold bar, the poses
/// held, what is missing; then the calibration's progress and its result.
void draw_pose_guide(const MirrorPlayer& player) {
  const ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos(ImVec2(io.DisplaySize.x - 10, 10), ImGuiCond_Always, ImVec2(1, 0));
  ImGui::SetNextWindowBgAlpha(0.8f);
  ImGui::Begin("Calibration", nullptr, ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoMove);
  const calibrate::PoseGuide* g = player.guide();
  switch (player.calibration()) {
    case MirrorPlayer::Calibration::Off:
    case MirrorPlayer::Calibration::Guiding:
      if (g != nullptr && g->next) {
        ImGui::Text("Hold the %s still", calibrate::pose_label(*g->next).c_str());
        char bar[32];
        std::snprintf(bar, sizeof bar, "%.1f / %.1f s", g->held_s, g->needed_s);
        ImGui::ProgressBar(static_cast<float>(std::min(1.0, g->held_s / std::max(1e-6, g->needed_s))), ImVec2(260, 0), bar);
      } else {
        ImGui::Text("Step in front of the camera");
      }
      break;
    case MirrorPlayer::Calibration::Calibrating:
      ImGui::Text("Every pose held: calibrating (%.0f s)", player.calibrating_s());
      break;
    case MirrorPlayer::Calibration::Done:
      ImGui::TextColored(ImVec4(0.5f, 1.0f, 0.5f, 1), "Showing your anatomy");
      ImGui::TextUnformatted(player.calibration_message().c_str());
      break;
    case MirrorPlayer::Calibration::Failed:
      ImGui::TextColored(ImVec4(1, 0.5f, 0.3f, 1), "The calibration failed; the generic anatomy stays");
      ImGui::TextWrapped("%s", player.calibration_message().c_str());
      break;
  }
  if (g != nullptr && player.calibration() == MirrorPlayer::Calibration::Guiding) {
    ImGui::Separator();
    for (int p = 0; p < calibrate::kCalibrationPoseCount; ++p) {
      const auto pose = static_cast<calibrate::CalibrationPose>(p);
      ImGui::Text("%s %s", g->done[p] ? "[x]" : (g->next == pose ? "[>]" : "[ ]"), calibrate::pose_label(pose).c_str());
    }
    ImGui::Text("%lld frames of you seen", static_cast<long long>(g->frames));
  }
  ImGui::End();
}

int run_view(const ViewArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror view: error: " << msg << "\n";
    return 1;
  };
  auto sex = anatomy::parse_sex(a.sex);
  if (!sex) return fail("--sex '" + a.sex + "' (expected f or m)");
  if (a.width < 64 || a.height < 64 || a.width > 7680 || a.height > 4320) {
    return fail("--width/--height must be within 64x64 .. 7680x4320");
  }
  if (a.frames < 1) return fail("--frames must be at least 1");
  if (a.warmup_frames < 1) return fail("--warmup-frames must be at least 1");
  if (a.calibrate && !a.user.empty()) return fail("--calibrate and --user: the session calibrates the user itself");

  // What to show: a model file, the generic model, an input with images as the mirror (the
  // library's causal per-frame pipeline, as `run`), or a skeleton-only input (tracked, on the
  // model fitted to it, with a frame slider).
  anatomy::AnatomyModel model;
  TrackedTake take;  // a skeleton-only input (or --model-view)
  const std::vector<track::TrackedFrame>& tracked = take.frames;
  std::unique_ptr<io::FrameSource> mirror_source;  // an input with images
  std::optional<anatomy::AnatomyModel> user;      // --user: the calibrated user's anatomy
  double fps = 30;
  const std::string ext = fs::path(a.input).extension().string();
  anatomy::BodyParameters body;
  body.sex = *sex;
  anatomy::GenerateOptions go;
  go.detail = a.detail == "light" ? anatomy::Detail::Light : anatomy::Detail::Standard;
  if (ext == ".glb" || ext == ".gltf") {
    auto m = anatomy::read_gltf(a.input);
    if (!m) return fail(m.error().message);
    model = std::move(*m);
  } else if (a.input == "generic") {
    auto m = anatomy::generate_anatomy(body, go);
    if (!m) return fail(m.error().message);
    model = std::move(*m);
  } else {
    // A user's model (--user) brings the calibrated skeleton the tracker keeps.
    if (!a.user.empty()) {
      auto m = anatomy::read_gltf(a.user);
      if (!m) return fail(m.error().message);
      user = std::move(*m);
    }
    auto source = open_input(a.input, a.bodies, a.colour);
    if (!source) return fail(source.error().message);
    const io::SourceInfo& info = (*source)->info();
    // A live skeleton stream without images (osc://) is the mirror too: the anatomy on its own.
    if ((info.has_colour || info.has_depth || info.live) && !a.model_view) {
      mirror_source = std::move(*source);
    } else {
      auto t = track_take(std::move(*source), track::TrackerOptions{}, 0, true, user ? &user->skeleton : nullptr);
      if (!t) return fail(t.error().message);
      take = std::move(*t);
      fps = take.input.nominal_fps > 0 ? take.input.nominal_fps : 30.0;
      if (user) {
        model = std::move(*user);
      } else {
        auto m = anatomy::generate_anatomy(body, go, take.skeleton);
        if (!m) return fail(m.error().message);
        model = std::move(*m);
      }
    }
  }

  auto context = render::GlContext::create_window(a.width, a.height, "anatomirror view: " + a.input);
  if (!context) return fail(context.error().message + " (no display? run under xvfb-run for a virtual one)");
  GLFWwindow* window = (*context)->window();
  int fb_w = 0, fb_h = 0;
  glfwGetFramebufferSize(window, &fb_w, &fb_h);

  // An input with images is shown as the mirror: its colour frames and the pipeline's overlay.
  std::unique_ptr<MirrorPlayer> mirror_player;
  std::optional<render::AnatomyRenderer> renderer;  // the model view's
  if (mirror_source) {
    const io::SourceInfo& info = mirror_source->info();
    const core::CameraModel cc = info.has_colour ? info.colour_camera : core::kinect_v2_color();
    pipeline::PipelineOptions po;
    po.body = body;
    po.generate = go;
    po.opacity = 1.0;
    po.correct = !a.no_correct;
    po.tracker.online_warmup_frames = a.warmup_frames;
    po.async_anatomy = info.live;  // a live stream goes on while the anatomy is generated
    po.scale = std::clamp(std::min(static_cast<double>(fb_w) / cc.width, static_cast<double>(fb_h) / cc.height), 0.1, 1.0);
    auto p = MirrorPlayer::create(std::move(mirror_source), std::move(user), po, **context);
    if (!p) return fail(p.error().message);
    mirror_player = std::move(*p);
    if (a.calibrate) {
      calibrate::UserCalibrationOptions co;
      co.generate = go;
      mirror_player->start_calibration(co);
    }
  } else {
    auto r = render::AnatomyRenderer::create(model, fb_w, fb_h);
    if (!r) return fail(r.error().message);
    renderer.emplace(std::move(*r));
  }
  bool correct_on = !a.no_correct;

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini next to the user's files
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330");

  render::RenderSettings settings;
  const auto base_colours = settings.colours;
  float opacity = 1.0f;
  bool dqs = true, show_skeleton = !tracked.empty(), playing = true, camera_view = !tracked.empty();
  double yaw = 0, pitch = 0.1, distance = 2.6 * std::max(1.0, model.stature_m / 1.75);
  const Eigen::Vector3d centre(0, 0.5 * model.stature_m, 0);
  double frame_clock = 0;
  int frame_index = 0;
  int picked = -1;
  int rendered = 0;
  bool dragging = false;
  double last_x = 0, last_y = 0;
  auto t_last = std::chrono::steady_clock::now();
  const track::Pose bind = model.bind_pose;

  while (!glfwWindowShouldClose(window)) {
    glfwPollEvents();
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - t_last).count();
    t_last = now;

    glfwGetFramebufferSize(window, &fb_w, &fb_h);
    const int W = renderer ? renderer->width() : fb_w, H = renderer ? renderer->height() : fb_h;
    const track::TrackedBody* tb = nullptr;
    if (mirror_player) {
      // The mirror: one sensor frame per window frame, in order (paused: the same one again).
      if (auto s = mirror_player->step(playing, correct_on, opacity, settings.systems); !s) {
        return fail(s.error().message);
      }
      frame_index = static_cast<int>(mirror_player->frame_index());
      tb = mirror_player->frame_result() ? mirror_player->frame_result()->user_body : nullptr;
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      glViewport(0, 0, fb_w, fb_h);
      glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
      glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      mirror_player->blit(fb_w, fb_h, settings.mirror);
    } else {
      // Pose: the current tracked frame, or the bind pose.
      if (!tracked.empty()) {
        if (playing) frame_clock += dt;
        frame_index = static_cast<int>(frame_clock * fps) % static_cast<int>(tracked.size());
        tb = take.main_body(static_cast<std::size_t>(frame_index));
      }
      renderer->set_pose(anatomy::skinning_transforms(model, tb ? tb->pose : bind));
      if (camera_view && !tracked.empty()) {
        settings.camera = render::scale_camera(core::kinect_v2_color(), W, H);
      } else {
        // Orbit around the body: in the recording's camera space the body stands at its root.
        Eigen::Vector3d target = centre;
        if (tb) target = tb->pose.p_root;
        settings.camera = orbit_camera(W, H, target, yaw, pitch, distance);
      }
      settings.skinning = dqs ? anatomy::Skinning::DualQuaternion : anatomy::Skinning::Linear;
      for (int k = 0; k < anatomy::kSystemCount; ++k) settings.colours[k][3] = base_colours[k][3] * opacity;
      if (auto s = renderer->render(settings); !s) return fail(s.error().message);
      if (show_skeleton && tb) (void)renderer->draw_skeleton(core::positions_of(tb->body));

      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      glViewport(0, 0, fb_w, fb_h);
      glClearColor(0.12f, 0.13f, 0.15f, 1.0f);
      glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      if (auto s = renderer->blit_to_window(fb_w, fb_h); !s) return fail(s.error().message);
    }

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImGuiIO& io = ImGui::GetIO();
    // Orbit with the left mouse button drag; click to pick.
    if (!io.WantCaptureMouse) {
      double mx, my;
      glfwGetCursorPos(window, &mx, &my);
      if (ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
        dragging = true;
        last_x = mx;
        last_y = my;
        int ww, wh;
        glfwGetWindowSize(window, &ww, &wh);
        if (mirror_player) {
          // The structure drawn there before the correction.
          const auto uv = mirror_player->image_pixel(mx * fb_w / std::max(1, ww), my * fb_h / std::max(1, wh), fb_w,
                                                     fb_h, settings.mirror);
          picked = uv ? mirror_player->pick(uv->first, uv->second) : -1;
        } else {
          const int u = static_cast<int>(mx * W / std::max(1, ww));
          const int v = static_cast<int>(my * H / std::max(1, wh));
          picked = renderer->pick(u, v);
        }
      }
      if (dragging && !mirror_player && ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
        yaw += 0.01 * (mx - last_x);
        pitch = std::clamp(pitch + 0.01 * (my - last_y), -1.4, 1.4);
        last_x = mx;
        last_y = my;
      }
      distance = std::clamp(distance * std::pow(0.9, io.MouseWheel), 0.5, 10.0);
    }
    if (!ImGui::IsMouseDown(ImGuiMouseButton_Left)) dragging = false;

    ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_Once);
    ImGui::Begin("anatomirror", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    ImGui::Text("%.1f fps (%.1f ms)  %s", io.Framerate, 1000.0f / std::max(io.Framerate, 1e-3f),
                (*context)->renderer_name().c_str());
    const anatomy::AnatomyModel* shown = mirror_player ? mirror_player->anatomy() : &model;
    if (shown != nullptr) {
      ImGui::Text("%zu structures, %zu vertices, %zu triangles", shown->structures.size(), shown->vertex_count(),
                  shown->triangle_count());
    } else {
      ImGui::Text("the anatomy appears once the user's skeleton is measured");
    }
    ImGui::Separator();
    ImGui::Text("Systems");
    for (int k = 0; k < anatomy::kSystemCount; ++k) {
      bool on = settings.systems[k];
      ImGui::SameLine();
      if (ImGui::Checkbox(std::string(anatomy::name(static_cast<anatomy::System>(k))).c_str(), &on)) {
        settings.systems[k] = on;
      }
    }
    ImGui::SliderFloat("opacity", &opacity, 0.05f, 1.0f);
    if (!mirror_player) {
      ImGui::Checkbox("dual-quaternion skinning", &dqs);
      ImGui::SameLine();
    }
    ImGui::Checkbox("mirror", &settings.mirror);
    if (mirror_player) {
      ImGui::SameLine();
      ImGui::Checkbox("play", &playing);
      const pipeline::FrameResult* fr = mirror_player->frame_result();
      if (mirror_player->frame_count() >= 0) {
        ImGui::Text("frame %d of %lld, %s", frame_index, static_cast<long long>(mirror_player->frame_count()),
                    tb ? "body tracked" : fr ? std::string(pipeline::describe(fr->why)).c_str() : "no frame yet");
      } else {
        ImGui::Text("frame %d (live, %lld dropped), %s", frame_index, static_cast<long long>(mirror_player->dropped()),
                    tb ? "body tracked" : fr ? std::string(pipeline::describe(fr->why)).c_str() : "no frame yet");
      }
      if (!mirror_player->stopped().empty()) ImGui::TextColored(ImVec4(1, 0.5f, 0.3f, 1), "%s", mirror_player->stopped().c_str());
      ImGui::Separator();
      if (mirror_player->can_correct()) {
        ImGui::Checkbox("image-space correction (paper 5)", &correct_on);
      } else {
        ImGui::TextDisabled("image-space correction: the input has no depth or body index");
      }
      const correct::CorrectionResult& cr = mirror_player->result();
      const pipeline::StageMs st = mirror_player->frame_result() ? mirror_player->frame_result()->ms : pipeline::StageMs{};
      if (mirror_player->body_shown()) {
        if (mirror_player->can_correct()) {
          ImGui::Text("eta %.4f -> %.4f   coverage %.3f -> %.3f", cr.eta_before.eta_all, cr.eta_after.eta_all,
                      cr.eta_before.coverage, cr.eta_after.coverage);
        }
        if (mirror_player->can_correct() && ImGui::BeginTable("regions", 4, ImGuiTableFlags_SizingFixedFit)) {
          for (const char* h : {"region", "eta before", "eta after", "status"}) ImGui::TableSetupColumn(h);
          ImGui::TableHeadersRow();
          for (int r = 0; r < anatomy::kRegionCount; ++r) {
            const auto& rc = cr.regions[r];
            ImGui::TableNextRow();
            ImGui::TableNextColumn();
            ImGui::TextUnformatted(std::string(anatomy::name(static_cast<anatomy::Region>(r))).c_str());
            ImGui::TableNextColumn();
            ImGui::Text("%.4f", rc.eta_before);
            ImGui::TableNextColumn();
            ImGui::Text("%.4f", rc.eta_after);
            ImGui::TableNextColumn();
            ImGui::TextUnformatted(rc.warped() ? "warped" : std::string(correct::name(rc.skipped)).c_str());
          }
          ImGui::EndTable();
        }
        ImGui::Text("ms: track %.1f, skin+render %.1f, correct %.1f, composite %.1f, frame %.1f", st.track,
                    st.skin_render, st.correct, st.composite, st.total);
      } else {
        ImGui::Text("eta: no body tracked in this frame");
      }
    } else if (!tracked.empty()) {
      ImGui::Checkbox("skeleton", &show_skeleton);
      ImGui::SameLine();
      ImGui::Checkbox("camera view", &camera_view);
      ImGui::SameLine();
      ImGui::Checkbox("play", &playing);
      int f = frame_index;
      if (ImGui::SliderInt("frame", &f, 0, static_cast<int>(tracked.size()) - 1)) frame_clock = f / fps;
      ImGui::Text("%s", tb ? "body tracked" : "no body in this frame");
    } else {
      ImGui::Text("drag: orbit, wheel: zoom");
    }
    ImGui::Separator();
    if (shown != nullptr && picked >= 0 && picked < static_cast<int>(shown->structures.size())) {
      const auto& s = shown->structures[picked];
      ImGui::Text("picked: %s", s.name.c_str());
      ImGui::Text("system %s, side %s, region %s", std::string(anatomy::name(s.system)).c_str(),
                  std::string(anatomy::name(s.side)).c_str(), std::string(anatomy::name(s.region)).c_str());
    } else {
      ImGui::Text("click a structure to see its name");
    }
    ImGui::End();
    if (mirror_player && mirror_player->calibration() != MirrorPlayer::Calibration::Off) draw_pose_guide(*mirror_player);
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    ++rendered;

    if (a.after_calibration && mirror_player && mirror_player->calibration() != MirrorPlayer::Calibration::Done &&
        mirror_player->calibration() != MirrorPlayer::Calibration::Failed) {
      rendered = 0;  // counting starts once the calibration has finished
    }
    if (!a.screenshot.empty() && rendered >= a.frames) {
      cv::Mat rgba(fb_h, fb_w, CV_8UC4);
      glPixelStorei(GL_PACK_ALIGNMENT, 1);
      glReadPixels(0, 0, fb_w, fb_h, GL_BGRA, GL_UNSIGNED_BYTE, rgba.data);
      cv::Mat flipped;
      cv::flip(rgba, flipped, 0);
      if (!cv::imwrite(a.screenshot, flipped)) return fail(a.screenshot + ": cannot write the screenshot");
      std::cout << "wrote " << fs::absolute(a.screenshot).string() << " after " << rendered << " frames ("
                << io.Framerate << " fps)\n";
      if (mirror_player && mirror_player->body_shown()) {
        const correct::CorrectionResult& cr = mirror_player->result();
        if (mirror_player->calibration() != MirrorPlayer::Calibration::Off) {
          static const char* names[] = {"off", "guiding", "calibrating", "done", "failed"};
          std::printf("calibration: %s\n", names[static_cast<int>(mirror_player->calibration())]);
        }
        std::printf("mirror: frame %d, correction %s, eta %.4f -> %.4f, regions warped %d\n", frame_index,
                    correct_on && mirror_player->can_correct() ? "on" : "off", cr.eta_before.eta_all,
                    cr.eta_after.eta_all, cr.regions_warped);
        std::fflush(stdout);
      }
      glfwSetWindowShouldClose(window, GLFW_TRUE);
    }
    glfwSwapBuffers(window);
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  return 0;
}

}  // namespace

void register_view(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand(
      "view", "A window (GLFW + Dear ImGui) that plays a recording with the overlay, or shows a model");
  cmd->add_option("input", args->input,
                  "recording (folder, .skeleton, .bvh, .csv, 'builtin'), a model (.glb/.gltf) or 'generic'")
      ->required();
  cmd->add_option("--sex", args->sex, "sex of the generic model: f or m")->capture_default_str();
  cmd->add_option("--detail", args->detail, "generic model detail: standard or light")->capture_default_str();
  cmd->add_option("--width", args->width, "window width, px")->capture_default_str();
  cmd->add_option("--height", args->height, "window height, px")->capture_default_str();
  cmd->add_option("--screenshot", args->screenshot, "save the window to this PNG after --frames frames and exit");
  cmd->add_option("--frames", args->frames, "frames before the screenshot")->capture_default_str();
  cmd->add_flag("--no-correct", args->no_correct,
                "start with the image-space correction off (a switch in the window turns it on)");
  cmd->add_option("--warmup-frames", args->warmup_frames,
                  "the mirror without --user: each body's skeleton is measured from its first this many frames")
      ->capture_default_str();
  cmd->add_option("--colour", args->colour, "an NTU .skeleton: its RGB video (default: <name>_rgb.avi beside it)");
  cmd->add_option("--bodies", args->bodies, "an Azure Kinect / Femto .mkv: the Body Tracking SDK's JSON (default: found beside it)");
  cmd->add_flag("--calibrate", args->calibrate,
                "the mirror: guide the user through the calibration poses (paper 2), calibrate, then show the user's "
                "anatomy without a restart");
  cmd->add_flag("--after-calibration", args->after_calibration,
                "with --calibrate and --screenshot: --frames counts from the end of the calibration");
  cmd->add_flag("--model-view", args->model_view,
                "an input with images: show the renderer's own view (orbit camera) instead of the mirror");
  cmd->add_option("--user", args->user,
                  "a recording: show the user's anatomy (.glb from 'anatomirror calibrate') instead of the generic "
                  "model fitted to the tracked skeleton");
  cmd->callback([args, exit_code] { *exit_code = run_view(*args); });
}

}  // namespace anatomirror::apps
