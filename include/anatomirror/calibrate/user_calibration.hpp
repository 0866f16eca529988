#pragma once
/// \file
/// The whole calibration of paper §2, in the library: the body size (§2.1, calibration.hpp),
/// the user's anatomy built around it, the limbs' thickness from the silhouette, the skin
/// registered to the key frame's point cloud and key points (§2.2), the inner anatomy
/// transferred into the registered skin (§2.3), and the checks of rules R04–R05 (bones
/// connected, none through another). `calibrate` is a thin wrapper around calibrate_user.
///
/// SessionCalibrator does the same inside a live session, as the paper's mirror did: it
/// watches the frames as they come, tells which pose to hold next and how long it has been
/// held, keeps the images of the T-pose frames only (the silhouette is measured there), and
/// calibrates once every pose has been held.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/calibrate/anatomy_transfer.hpp"
#include "anatomirror/calibrate/bone_check.hpp"
#include "anatomirror/calibrate/calibration.hpp"
#include "anatomirror/calibrate/skin_registration.hpp"
#include "anatomirror/core/sensor_frame.hpp"

namespace anatomirror::calibrate {

struct UserCalibrationOptions {
  CalibrationOptions calibration;
  anatomy::GenerateOptions generate;  ///< the user's anatomy (detail, systems)
  bool skin_registration = true;      ///< §2.2 and the transfer of §2.3 (off: the size only)
};

struct UserCalibration {
  Calibration calibration;       ///< §2.1: poses, bones, silhouette, body size
  anatomy::AnatomyModel anatomy; ///< the user's, rigged to the calibrated skeleton
  LimbFit limbs;
  std::array<double, kLimbCount> radius_before{}, radius_after{}, radius_registered{};  ///< m
  TorsoBreadths breadths_before, breadths_after;  ///< before and after the skin registration
  std::optional<SkinRegistration> registration;
  std::optional<TransferReport> transfer;
  BoneCheck check;
};

/// Calibrates body `body_id` of `stream` (the body stream of `source`, whose images are read
/// for the silhouette and the point cloud). Errors name what is missing (a pose, images) or
/// the stage that failed, with the source and frame.
Result<UserCalibration> calibrate_user(io::FrameSource& source, const core::BodyStream& stream, std::uint64_t body_id,
                                       const UserCalibrationOptions& options = {}, const StageProgress& progress = {});

/// What the session's user is asked to do now.
struct PoseGuide {
  std::optional<CalibrationPose> next = CalibrationPose::TPose;  ///< the pose to hold now; nullopt: all held
  double held_s = 0;       ///< how long it has been held still so far (its longest hold), s
  double needed_s = 1.0;   ///< how long it must be held, s
  std::array<bool, kCalibrationPoseCount> done{};  ///< each pose held long enough
  std::vector<std::string> missing;  ///< PoseDetection::problems(): what is still missing
  std::int64_t frames = 0;           ///< frames of the user seen
  bool complete() const {
    for (bool d : done) {
      if (!d) return false;
    }
    return frames > 0;
  }
};

/// Collects a live session's frames for the calibration (see the file comment). Memory: the
/// body frames, plus depth and body index of the frames held in a T-pose (and of the last
/// few frames, until they are classified).
class SessionCalibrator {
 public:
  explicit SessionCalibrator(const UserCalibrationOptions& options = {});
  ~SessionCalibrator();
  SessionCalibrator(const SessionCalibrator&) = delete;
  SessionCalibrator& operator=(const SessionCalibrator&) = delete;

  /// One frame of the session, `user` the mirror's user in it (nullopt: none). Returns the
  /// guide after it. A frame whose user differs from the one collected so far starts over.
  const PoseGuide& add(const core::SensorFrame& frame, std::optional<std::uint64_t> user);
  const PoseGuide& guide() const;
  /// The calibration over the frames collected (once guide().complete(); else the error says
  /// which pose is missing). `info`: the source's (cameras, which images it has).
  Result<UserCalibration> calibrate(const io::SourceInfo& info, const StageProgress& progress = {}) const;
  std::size_t frames_with_images() const;  ///< the memory held, in frames of depth + body index

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace anatomirror::calibrate
