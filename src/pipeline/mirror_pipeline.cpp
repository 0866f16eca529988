#include "anatomirror/pipeline/mirror_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/composite.hpp"

namespace anatomirror::pipeline {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

/// The user's raw skeleton in the frame and its body-index slot.
std::pair<const core::Body*, std::uint8_t> raw_body(const core::SensorFrame& frame, std::uint64_t id) {
  for (std::size_t b = 0; b < frame.bodies.bodies.size(); ++b) {
    if (frame.bodies.bodies[b].id != id) continue;
    const std::uint8_t slot = b < frame.body_slot.size() ? frame.body_slot[b] : core::BodyIndexImage::kNoBody;
    return {&frame.bodies.bodies[b], slot};
  }
  return {nullptr, core::BodyIndexImage::kNoBody};
}

}  // namespace

bool take_colour(core::ColourImage& colour, int width, int height, render::ImageRGB8& background) {
  if (colour.empty()) return false;
  background.resize(width, height);
  if (colour.width == width && colour.height == height) {
    std::swap(background.rgb, colour.rgb);
  } else {
    const cv::Mat src(colour.height, colour.width, CV_8UC3, colour.rgb.data());
    cv::Mat dst(height, width, CV_8UC3, background.rgb.data());
    cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);
  }
  return true;
}

Status PipelineOptions::validate() const {
  if (Status s = tracker.validate(); !s) return s;
  if (Status s = correction.validate(); !s) return s;
  if (!(opacity >= 0 && opacity <= 1)) return make_error("opacity ", opacity, " is outside [0, 1]");
  if (!(scale >= 0.1 && scale <= 1.0)) return make_error("scale ", scale, " is outside [0.1, 1]");
  return {};
}

std::string_view describe(NoAnatomy why) {
  switch (why) {
    case NoAnatomy::None: return "";
    case NoAnatomy::NoBody: return "no body in view";
    case NoAnatomy::WarmingUp: return "warming up";
    case NoAnatomy::UserNotTracked: return "user not tracked";
    case NoAnatomy::NotRendering: return "not rendering";
    case NoAnatomy::PreparingAnatomy: return "preparing the anatomy";
  }
  return "";
}

std::optional<std::uint64_t> UserSelector::update(const track::TrackedFrame& frame, const track::Tracker& tracker) {
  bool user_tracked = false;
  for (const auto& b : frame.bodies) user_tracked |= user_ && b.body.id == *user_;
  if (user_tracked) return user_;
  // The user is not tracked in this frame: the tracked body seen most so far takes over
  // (ties: the lower id, as Tracker::main_body).
  std::optional<std::uint64_t> best;
  int best_n = -1;
  for (const auto& b : frame.bodies) {
    const auto it = tracker.frames_seen().find(b.body.id);
    const int n = it == tracker.frames_seen().end() ? 0 : it->second;
    if (n > best_n || (n == best_n && best && b.body.id < *best)) best = b.body.id, best_n = n;
  }
  if (best) user_ = best;
  return user_;
}

struct MirrorPipeline::Impl {
  PipelineOptions options;
  io::SourceInfo info;
  render::GlContext* context = nullptr;
  track::Tracker tracker;
  UserSelector users;
  std::optional<anatomy::AnatomyModel> model;
  bool calibrated = false;  // the model is the user's (its skeleton is tracked with)
  std::optional<correct::OverlayPipeline> overlay;
  render::RenderSettings settings;
  int width = 0, height = 0;
  render::ImageRGB8 background, composed;
  render::ImageRGBA8 layer;
  correct::StageTimes times;
  FrameResult result;
  std::future<Result<anatomy::AnatomyModel>> generating;  // async_anatomy

  explicit Impl(const PipelineOptions& o) : options(o), tracker(o.tracker) {}

  Status make_overlay() {
    auto p = correct::OverlayPipeline::create(*model, settings, info.depth_camera, options.correction);
    if (!p) return p.error();
    overlay.emplace(std::move(*p));
    overlay->set_occlusion(options.occlusion);
    return {};
  }

  /// The generic anatomy fitted to the first user's skeleton (once). With async_anatomy it is
  /// generated on a second thread: false until it is there (then uploaded here, on the GL
  /// thread); otherwise at once.
  Result<bool> make_generic(std::uint64_t user) {
    if (!generating.valid()) {
      const track::SkeletonModel* skeleton = tracker.model(user);
      if (skeleton == nullptr) return make_error("no skeleton for body ", user);
      generating = std::async(options.async_anatomy ? std::launch::async : std::launch::deferred,
                              [body = options.body, go = options.generate, sk = *skeleton] {
                                return anatomy::generate_anatomy(body, go, sk);
                              });
    }
    if (options.async_anatomy && generating.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return false;
    auto m = generating.get();
    if (!m) return make_error("generating the anatomy: ", m.error().message);
    model = std::move(*m);
    if (Status s = make_overlay(); !s) return s.error();
    return true;
  }

  void background_of(core::SensorFrame& frame) {
    if (!take_colour(frame.colour, width, height, background) &&
        (background.width != width || background.height != height)) {
      background.resize(width, height);
      std::fill(background.rgb.begin(), background.rgb.end(), std::uint8_t{40});
    }
  }
};

MirrorPipeline::MirrorPipeline(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MirrorPipeline::~MirrorPipeline() {
  if (impl_->generating.valid() && impl_->options.async_anatomy) impl_->generating.wait();
}

Result<std::unique_ptr<MirrorPipeline>> MirrorPipeline::create(const PipelineOptions& options,
                                                               const io::SourceInfo& info,
                                                               std::optional<anatomy::AnatomyModel> user,
                                                               render::GlContext* context) {
  if (Status s = options.validate(); !s) return s.error();
  auto impl = std::make_unique<Impl>(options);
  impl->info = info;
  impl->context = context;
  const core::CameraModel colour = info.has_colour ? info.colour_camera : core::kinect_v2_color();
  impl->width = std::max(16, static_cast<int>(std::lround(colour.width * options.scale)) / 2 * 2);
  impl->height = std::max(16, static_cast<int>(std::lround(colour.height * options.scale)) / 2 * 2);
  impl->settings.systems = options.systems;
  impl->settings.camera = render::scale_camera(colour, impl->width, impl->height);
  if (user) {
    if (user->structures.empty()) return make_error(user->source, ": the user's model has no structures");
    impl->model = std::move(*user);
    impl->calibrated = true;
  }
  if (options.render && impl->model) {
    if (context != nullptr) {
      if (Status s = context->make_current(); !s) return s.error();
    }
    if (Status s = impl->make_overlay(); !s) return s.error();
  }
  return std::unique_ptr<MirrorPipeline>(new MirrorPipeline(std::move(impl)));
}

Result<const FrameResult*> MirrorPipeline::process(core::SensorFrame& frame) {
  Impl& m = *impl_;
  const auto t_start = Clock::now();
  FrameResult& r = m.result;
  r.index = frame.index;
  r.timestamp_us = frame.bodies.timestamp_us;
  r.ms = StageMs{};
  r.corrected = false;
  r.user_body = nullptr;
  r.slot = core::BodyIndexImage::kNoBody;
  r.image = nullptr;

  // ---- track (§3) ----
  auto t0 = Clock::now();
  if (m.calibrated) {
    // The user's calibrated skeleton for every body not yet known (the user may come back
    // under a new id): no warm-up, and paper §3.1's lengths from the calibration.
    for (const core::Body& b : frame.bodies.bodies) {
      if (m.tracker.model(b.id) == nullptr) m.tracker.set_model(b.id, m.model->skeleton);
    }
  }
  r.tracked = m.tracker.update(frame.bodies);
  r.user = m.users.update(r.tracked, m.tracker);
  for (const auto& b : r.tracked.bodies) {
    if (r.user && b.body.id == *r.user) r.user_body = &b;
  }
  r.ms.track = ms_since(t0);
  if (r.user_body != nullptr) {
    r.why = m.options.render ? NoAnatomy::None : NoAnatomy::NotRendering;
  } else if (frame.bodies.bodies.empty()) {
    r.why = NoAnatomy::NoBody;
  } else {
    bool warming = false;
    for (const auto& s : r.tracked.skipped) warming |= s.reason == track::SkippedBody::Reason::WarmingUp;
    r.why = warming && r.tracked.bodies.empty() ? NoAnatomy::WarmingUp : NoAnatomy::UserNotTracked;
  }
  if (!m.options.render) {
    r.ms.total = ms_since(t_start);
    return &r;
  }

  // ---- the anatomy, once ----
  if (m.context != nullptr) {
    if (Status s = m.context->make_current(); !s) return s.error();
  }
  if (r.drawn() && !m.model) {
    t0 = Clock::now();
    auto made = m.make_generic(*r.user);
    if (!made) return make_error(m.info.source, ": frame ", frame.index, ": ", made.error().message);
    if (*made) r.ms.anatomy = ms_since(t0);
    else r.why = NoAnatomy::PreparingAnatomy;
  }

  // ---- skin, render, correct (§4, §5), composite ----
  m.background_of(frame);
  if (r.drawn()) {
    const auto [raw, slot] = raw_body(frame, *r.user);
    r.slot = slot;
    const bool correct = m.options.correct && m.info.has_depth && m.info.has_body_index;
    const auto X_DA = anatomy::skinning_transforms(*m.model, r.user_body->pose);
    if (Status s = m.overlay->frame(X_DA, core::positions_of(r.user_body->body), raw, frame.depth, frame.body_index, slot,
                                    correct, m.layer, r.correction, m.times);
        !s) {
      return make_error(m.info.source, ": frame ", frame.index, ": ", s.error().message);
    }
    r.corrected = correct;
    t0 = Clock::now();
    if (Status s = render::composite_over(m.background, m.layer, static_cast<float>(m.options.opacity), m.composed); !s) {
      return make_error(m.info.source, ": frame ", frame.index, ": ", s.error().message);
    }
    const double blend_ms = ms_since(t0);
    r.ms.skin_render = m.times.skin_render_ms;
    r.ms.correct = m.times.correct_ms;
    r.ms.composite = m.times.composite_ms + blend_ms;
  } else {
    r.correction = correct::CorrectionResult{};
    m.composed.resize(m.width, m.height);
    std::copy(m.background.rgb.begin(), m.background.rgb.end(), m.composed.rgb.begin());
  }
  r.image = &m.composed;
  r.ms.total = ms_since(t_start);
  return &r;
}

const anatomy::AnatomyModel* MirrorPipeline::anatomy() const { return impl_->model ? &*impl_->model : nullptr; }
const track::Tracker& MirrorPipeline::tracker() const { return impl_->tracker; }
correct::OverlayPipeline* MirrorPipeline::overlay() { return impl_->overlay ? &*impl_->overlay : nullptr; }
const render::ImageRGB8& MirrorPipeline::background() const { return impl_->background; }
int MirrorPipeline::width() const { return impl_->width; }
int MirrorPipeline::height() const { return impl_->height; }
bool MirrorPipeline::can_correct() const { return impl_->info.has_depth && impl_->info.has_body_index; }
void MirrorPipeline::set_correct(bool on) { impl_->options.correct = on; }
void MirrorPipeline::set_systems(const std::array<bool, anatomy::kSystemCount>& systems) {
  impl_->options.systems = systems;
  impl_->settings.systems = systems;
  if (impl_->overlay) impl_->overlay->set_systems(systems);
}
Status MirrorPipeline::set_user(anatomy::AnatomyModel user) {
  Impl& m = *impl_;
  if (user.structures.empty()) return make_error(user.source, ": the user's model has no structures");
  if (m.context != nullptr) {
    if (Status s = m.context->make_current(); !s) return s;
  }
  m.overlay.reset();  // its GL objects go while the context is current
  m.model = std::move(user);
  m.calibrated = true;
  if (const auto u = m.users.user()) m.tracker.replace_model(*u, m.model->skeleton);
  if (m.options.render) return m.make_overlay();
  return {};
}

void MirrorPipeline::set_opacity(double opacity) { impl_->options.opacity = std::clamp(opacity, 0.0, 1.0); }

}  // namespace anatomirror::pipeline
