#pragma once
/// \file
/// The virtual Kinect v2 sensor: renders a subject's dressed surface, posed, into what the
/// real sensor delivers (depth 512 × 424 mm with ToF noise, flying pixels and holes; colour
/// 1920 × 1080 from a camera 52 mm beside the depth camera; body index with ±1 px edge jitter),
/// and reports the truth of each frame (true joints, the noiseless silhouette, which joints are
/// hidden behind the body). The skeleton noise (kinect_noise) is added per session
/// (kinect/session.hpp), because its bursts and swaps span frames.
///
/// Depth model (per pixel, independent per frame, seeded by (seed, frame)): axial noise
/// σ(z) = 0.8 mm + 0.25 mm·(z/m)² (Fankhauser et al. 2015 measured 1–3 mm up to 3 m);
/// flying pixels: each body/background edge pixel with probability `flying_pixel_rate` takes a
/// depth between both sides; holes: `hole_rate` of the pixels, and everything outside
/// 0.5–4.5 m, read 0. The room: a wall `wall_distance_m` away and the floor
/// `sensor_height`-below the sensor, both in depth and (textured) in colour.
///
/// Needs a current OpenGL context (render/gl_context.hpp) for its whole life.

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/core/sensor_frame.hpp"
#include "anatomirror/kinect/subject.hpp"
#include "anatomirror/track/pose.hpp"

namespace anatomirror::kinect {

/// The colour camera the virtual Kinect renders with: the project's fit to real NTU files
/// (core::kinect_v2_color, which folds the colour–depth baseline into its intrinsics) with the
/// baseline made explicit: optical centre 52 mm toward +x of the depth camera (t_KD =
/// (0.052, 0, 0) m), cx chosen so both agree exactly at 3 m. Nearer, they differ by the
/// parallax the fit cannot express (≈ 9 px at 1.5 m).
core::CameraModel virtual_colour_camera();

struct SensorOptions {
  std::uint64_t seed = 1;
  bool depth = true;                  ///< render depth and body index
  bool colour = true;                 ///< render the colour image
  double depth_noise_scale = 1.0;     ///< × σ(z)
  double flying_pixel_rate = 0.5;     ///< per silhouette edge pixel
  double hole_rate = 0.002;           ///< per pixel
  double edge_jitter_rate = 0.5;      ///< per body-index edge pixel: grow or shrink by 1 px
  double wall_distance_m = 4.0;       ///< the room's back wall, along z
  double sensor_height_m = 0.6;       ///< sensor above the floor
  /// A joint is hidden (→ Inferred in the skeleton) when the surface seen at its pixel is
  /// this much nearer than the body's own surface over the joint would be (m).
  double occlusion_margin_m = 0.10;
  core::CameraModel depth_camera = core::kinect_v2_depth();
  core::CameraModel colour_camera = virtual_colour_camera();
  Status validate() const;
};

/// The subject's true anatomy (bones, muscles and organs, the systems `run` shows by default)
/// drawn at the true pose on the depth grid and measured as `run` measures the user's
/// (correct/eta.hpp: pixels at least half covered, inside the body index / all): the η a
/// perfect tracker and a perfect calibration would have before any correction. It is below 1
/// because the anatomy reaches the edge of the body where the skin is thin and the sensor's
/// body index jitters there. NaN: not measured (VirtualKinect::enable_true_anatomy_eta).
struct TrueAnatomyEta {
  static constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();
  double body_index = kNotMeasured;  ///< all regions, against the sensor's (noisy) body index
  double silhouette = kNotMeasured;  ///< all regions, against the noiseless silhouette
  /// Per region (anatomy::Region order), against the body index; NaN where it drew nothing.
  std::array<double, anatomy::kRegionCount> region{kNotMeasured, kNotMeasured, kNotMeasured, kNotMeasured,
                                                   kNotMeasured};
  bool measured() const { return !std::isnan(body_index); }
};

/// The truth of one frame.
struct FrameTruth {
  core::JointPositions p_D{};                   ///< true joint centres, m, camera space
  core::BodyIndexImage silhouette;              ///< noiseless body index on the depth grid (0 or kNoBody)
  std::array<bool, core::kJointCount> hidden{};  ///< joint hidden by another part of the body
  TrueAnatomyEta true_anatomy_eta;              ///< when enabled, and the frame has depth
};

class VirtualKinect {
 public:
  /// Uploads the subject's observed surface; builds the room's depth and colour once.
  static Result<VirtualKinect> create(const Subject& subject, const SensorOptions& options);
  VirtualKinect(VirtualKinect&&) noexcept;
  VirtualKinect& operator=(VirtualKinect&&) noexcept;
  ~VirtualKinect();

  /// Renders frame `index` of the subject in `pose` (a pose of subject.anatomy.skeleton) into
  /// `frame` (depth, colour, body index as enabled; frame.index set; bodies untouched) and, if
  /// given, its truth. Storage in `frame` and `truth` is reused.
  Status capture(const track::Pose& pose, std::int64_t index, core::SensorFrame& frame, FrameTruth* truth);

  /// From the next capture() with a truth on, also measures the true anatomy's η
  /// (TrueAnatomyEta): one more render per frame, of `true_anatomy` (the subject's
  /// Subject::anatomy, copied) on the depth grid.
  Status enable_true_anatomy_eta(const anatomy::AnatomyModel& true_anatomy);

  /// Only the truth (joints, silhouette, hidden joints): a cheaper depth-only render.
  Status truth_only(const track::Pose& pose, FrameTruth& truth);

  const SensorOptions& options() const;
  struct Impl;

 private:
  explicit VirtualKinect(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace anatomirror::kinect
