#pragma once
/// \file
/// The per-frame AR overlay with image-space correction (paper §4 + §5), GPU and CPU together,
/// with no disk round trip and every buffer reused:
///
///   anatomy skinned once → region layers on the depth grid (512 × 424, for the correction and η)
///   → Corrector (contours, features, splines, cages; η before and after), on a second thread
///     while the region layers in the colour camera are drawn
///   → cages and cylinders mapped to the colour camera
///   → WarpCompositor (cage warps + occlusion layering)
///   → the overlay image (premultiplied RGBA) for render::composite_over.
///
/// Without correction (`correct = false`) the overlay is the renderer's combined image (true
/// depth order), and η before is still measured.
///
/// Mapping between the grids: a cage vertex at depth pixel uv is given the depth z of the
/// region's nearest link (interpolated between the tracked joints' depths), unprojected from
/// the depth camera and projected into the colour camera; a target vertex uses the same z.
/// The error is the parallax of the body's thickness (a few colour px), the "small projective
/// errors" of paper §5.1.
///
/// Needs a current GL context for its whole life.

#include <array>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <memory>
#include <optional>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/correct/corrector.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/warp_compositor.hpp"

namespace anatomirror::correct {

/// Wall time of one frame's stages, ms (after glFinish, so GPU work is counted where it runs).
/// The correction runs on a second thread while the colour camera's layers are drawn, so the
/// stages overlap: frame_ms is less than their sum.
struct StageTimes {
  double skin_render_ms = 0;  ///< skinning, both grids' layers and the depth-grid readback (GL thread)
  double correct_ms = 0;      ///< Corrector::correct (η included) and the mapping to colour
  double composite_ms = 0;    ///< warp + layering on the GPU and the readback
  double frame_ms = 0;        ///< wall time of the whole frame()
};

class OverlayPipeline {
 public:
  /// `settings`: what and how the overlay is drawn (its camera: the colour camera at the
  /// output size). `depth_camera`: the sensor's (the correction's grid).
  static Result<OverlayPipeline> create(const anatomy::AnatomyModel& model, const render::RenderSettings& settings,
                                        const core::CameraModel& depth_camera, const CorrectionOptions& options);

  /// One frame. `X_DA`: skinning transforms of the tracked pose; `anatomy_joints`: its joint
  /// positions (m, D); `kinect_body`: the raw skeleton (nullptr: none); depth and body index
  /// may be empty (the frame then passes through uncorrected, with a reason). `overlay` gets
  /// the image to composite; `result` the correction's account of the frame.
  Status frame(const std::array<Eigen::Isometry3d, core::kJointCount>& X_DA, const core::JointPositions& anatomy_joints,
               const core::Body* kinect_body, const core::DepthImage16& depth, const core::BodyIndexImage& body_index,
               std::uint8_t slot, bool correct, render::ImageRGBA8& overlay, CorrectionResult& result,
               StageTimes& times);

  /// The corrected layers of the last frame on the depth grid (for tests and reports).
  const std::array<render::ImageRGBA8, anatomy::kRegionCount>& depth_layers() const { return depth_layers_; }
  const std::array<render::ImageRGBA8, anatomy::kRegionCount>& warped_depth_layers() const { return warped_; }
  Corrector& corrector() { return *corrector_; }
  /// How the corrected regions are layered (render/warp_compositor.hpp); default: their own
  /// rendered depth.
  void set_occlusion(render::Occlusion o) { occlusion_ = o; }
  render::AnatomyRenderer& colour_renderer() { return *colour_; }
  /// The systems drawn, on both grids (η is measured on what is shown); from the next frame().
  void set_systems(const std::array<bool, anatomy::kSystemCount>& systems) {
    settings_.systems = systems;
    depth_settings_.systems = systems;
  }
  const std::array<bool, anatomy::kSystemCount>& systems() const { return settings_.systems; }

 private:
  OverlayPipeline() = default;
  /// The correction's thread, kept for the pipeline's life (a thread per frame left its
  /// allocations in ever new malloc arenas): runs one job at a time, handed over by frame().
  class Worker {
   public:
    Worker();
    ~Worker();
    Worker(const Worker&) = delete;
    Worker& operator=(const Worker&) = delete;
    void post(std::function<void()> job);  ///< starts `job` on the worker thread
    void wait();                           ///< until the posted job has finished
   private:
    std::mutex mutex_;
    std::condition_variable cv_;
    std::function<void()> job_;
    bool pending_ = false, stop_ = false;
    std::thread thread_;
  };
  std::unique_ptr<Worker> worker_ = std::make_unique<Worker>();
  std::optional<render::AnatomyRenderer> colour_;  // with the depth grid as its secondary layers
  std::optional<render::WarpCompositor> compositor_;
  std::optional<Corrector> corrector_;
  render::RenderSettings settings_, depth_settings_;
  core::CameraModel depth_camera_;
  std::array<double, anatomy::kRegionCount> radius_m_{};
  std::array<std::vector<double>, anatomy::kRegionCount> link_radius_m_;
  render::Occlusion occlusion_ = render::Occlusion::LayerDepth;
  std::array<render::ImageRGBA8, anatomy::kRegionCount> depth_layers_, warped_;
  std::array<render::RegionWarp, anatomy::kRegionCount> warps_;
  core::DepthImage16 no_depth_;
  core::BodyIndexImage no_index_;
};

}  // namespace anatomirror::correct
