#pragma once
/// \file
/// The mirror's per-frame loop, in one place for every command (`run`, `view`, `render`):
///
///   SensorFrame → track (paper §3) → the main user → [the anatomy, once: the user's
///   calibration, or the generic model fitted to the skeleton estimated online] → skin and
///   render the region layers (§4) → image-space correction and layering (§5) → composite over
///   the colour image → FrameResult (image, correction, η, ms per stage).
///
/// Causal: a frame's result depends on that frame and the frames before it only. Nothing reads
/// ahead in the source. Without a calibration, the tracker estimates each body's skeleton from
/// its first frames (track::TrackerOptions::online_warmup_frames; those frames show no anatomy)
/// and keeps it; the anatomy is generated once, from the first main user's skeleton.
///
/// The main user (docs/RELIABILITY.md, "Two bodies" and "The user walks out"): the user stays
/// the user while tracked; when they are not tracked in a frame, the tracked body seen in most
/// frames so far takes over. A second person who walks through does not take over from a user
/// in view; a user who comes back under a new id is picked up again as soon as nobody else is.
///
/// Evaluation against a recording's truth is not here: metrics::TruthObserver watches the
/// results beside the pipeline.
///
/// Needs a current GL context for its whole life when it renders (PipelineOptions::render).
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/correct/corrector.hpp"
#include "anatomirror/correct/overlay_pipeline.hpp"
#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/render/image.hpp"
#include "anatomirror/render/warp_compositor.hpp"
#include "anatomirror/track/tracker.hpp"

namespace anatomirror::pipeline {

struct PipelineOptions {
  track::TrackerOptions tracker;
  /// The generic anatomy (used when no calibrated user is given).
  anatomy::BodyParameters body;
  anatomy::GenerateOptions generate;
  /// The systems drawn (and measured: η is measured on what is shown).
  std::array<bool, anatomy::kSystemCount> systems = render::RenderSettings{}.systems;
  correct::CorrectionOptions correction;
  /// Image-space correction (§5); needs depth and body index (else frames pass through with
  /// the reason "no depth or body index").
  bool correct = true;
  render::Occlusion occlusion = render::Occlusion::LayerDepth;
  double opacity = 0.85;   ///< of the anatomy over the colour image, [0, 1]
  /// The composited image, px: the colour camera scaled by `scale` (even sizes, ≥ 16).
  double scale = 1.0;      ///< (0.1, 1]
  /// False: track only (no anatomy, no GL, no image); for `track --online`-style use.
  bool render = true;
  /// The generic anatomy is generated on a second thread while the frames go on (they show
  /// NoAnatomy::PreparingAnatomy meanwhile): for live sources, which cannot wait seconds.
  /// Off (offline), the frame that first needs it waits, so the output does not depend on timing.
  bool async_anatomy = false;
  Status validate() const;
};

/// Wall time of one frame's stages, ms. The correction overlaps the colour layers' drawing
/// (correct::StageTimes), so `total` is less than the sum of the stages.
struct StageMs {
  double track = 0;
  double anatomy = 0;      ///< generating the user's anatomy and uploading it (one frame only)
  double skin_render = 0;
  double correct = 0;
  double composite = 0;    ///< GPU warp + layering, and the CPU blend over the colour image
  double total = 0;        ///< process(), start to end
};

/// Why a frame shows no anatomy.
enum class NoAnatomy : std::uint8_t {
  None = 0,        ///< the anatomy is drawn
  NoBody,          ///< nobody in view
  WarmingUp,       ///< bodies in view, their skeletons still being estimated
  UserNotTracked,  ///< bodies in view, none of them tracked in this frame
  PreparingAnatomy,  ///< the user is tracked; the generic anatomy is being generated (async_anatomy)
  NotRendering,    ///< the user is tracked, but PipelineOptions::render is off
};
/// "", "no body in view", "warming up", "user not tracked", "not rendering", "preparing the anatomy".
std::string_view describe(NoAnatomy why);

/// One frame's result. References stay valid until the next process().
struct FrameResult {
  std::int64_t index = 0;          ///< the sensor frame's index
  std::int64_t timestamp_us = 0;
  track::TrackedFrame tracked;     ///< every body
  std::optional<std::uint64_t> user;  ///< the main user's id (may be out of view)
  const track::TrackedBody* user_body = nullptr;  ///< the user in this frame; nullptr: not tracked
  std::uint8_t slot = core::BodyIndexImage::kNoBody;  ///< the user's body-index slot
  NoAnatomy why = NoAnatomy::None;
  bool drawn() const { return why == NoAnatomy::None; }
  bool corrected = false;          ///< the correction ran (it may still have skipped regions)
  correct::CorrectionResult correction;  ///< valid when drawn()
  const render::ImageRGB8* image = nullptr;  ///< composited (colour or grey background); nullptr when not rendering
  StageMs ms;
};

class MirrorPipeline {
 public:
  /// `info`: the source's cameras and which images it has. `user`: the user's calibrated
  /// anatomy (from `calibrate`; its skeleton is tracked with, paper §3.1's fixed lengths), or
  /// nullopt for the generic one fitted online. `context` (may be null: then the caller keeps
  /// a context current): made current at the start of every process(), since a source may
  /// render in its own (the virtual Kinect); it must outlive the pipeline. Fails on bad
  /// options or a bad model.
  static Result<std::unique_ptr<MirrorPipeline>> create(const PipelineOptions& options, const io::SourceInfo& info,
                                                        std::optional<anatomy::AnatomyModel> user = std::nullopt,
                                                        render::GlContext* context = nullptr);
  ~MirrorPipeline();
  MirrorPipeline(const MirrorPipeline&) = delete;
  MirrorPipeline& operator=(const MirrorPipeline&) = delete;

  /// One frame, in order. The frame's colour buffer may be taken over (swapped) for the
  /// image; the source refills it. An error (GL, a bad frame's images) names the frame.
  Result<const FrameResult*> process(core::SensorFrame& frame);

  /// The anatomy drawn; nullptr until it exists (the user's at once, the generic one once the
  /// first user's skeleton is known).
  const anatomy::AnatomyModel* anatomy() const;
  const track::Tracker& tracker() const;
  /// The overlay pipeline (nullptr until the anatomy exists): its layers, renderer, corrector.
  correct::OverlayPipeline* overlay();
  /// The last frame's colour image at the output size (grey where the source has none),
  /// before the anatomy: what a paused window redraws over.
  const render::ImageRGB8& background() const;
  int width() const;   ///< of the composited image, px
  int height() const;
  bool can_correct() const;  ///< the source has depth and body index

  /// Switches, from the next frame on (the window's controls).
  void set_correct(bool on);
  void set_systems(const std::array<bool, anatomy::kSystemCount>& systems);
  void set_opacity(double opacity);
  /// Replaces the anatomy with the user's calibrated one (a calibration finished in the
  /// session): from the next frame on, the tracker keeps its skeleton for the user (and for
  /// bodies seen later) and it is drawn. Needs the GL context current (or given at create).
  Status set_user(anatomy::AnatomyModel user);

  struct Impl;

 private:
  explicit MirrorPipeline(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// The frame's colour image as the background at width × height px (storage reused): its
/// buffer is taken over when the sizes match (`colour` keeps the old background's buffer; a
/// source refills it on its next frame), else it is resized (INTER_AREA). False, `background`
/// untouched, when the frame has no colour.
bool take_colour(core::ColourImage& colour, int width, int height, render::ImageRGB8& background);

/// The main user, chosen causally (see the file comment).
class UserSelector {
 public:
  /// The user after `frame` has been tracked by `tracker`.
  std::optional<std::uint64_t> update(const track::TrackedFrame& frame, const track::Tracker& tracker);
  std::optional<std::uint64_t> user() const { return user_; }
  void reset() { user_.reset(); }

 private:
  std::optional<std::uint64_t> user_;
};

}  // namespace anatomirror::pipeline
