#pragma once
/// \file
/// A virtual-Kinect session: a subject (kinect/subject.hpp) performing a chain of motions
/// (synth/motion.hpp) in front of the virtual sensor (kinect/sensor.hpp), with the skeleton as
/// the Kinect SDK would report it (synth/kinect_noise.hpp: per-subject offsets, jitter,
/// outliers, left/right swaps; joints hidden by the body become Inferred; the skeleton lags
/// the images by `latency_frames`). Written as a recording (io/frame_source.hpp) plus
/// `ground_truth.json` and the true silhouettes, or played live as a FrameSource.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <optional>
#include <vector>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/kinect/sensor.hpp"
#include "anatomirror/kinect/subject.hpp"
#include "anatomirror/synth/kinect_noise.hpp"
#include "anatomirror/synth/motion.hpp"

namespace anatomirror::kinect {

/// The default session of `make demo` and `builtin`: calibration poses, squat, hand crossing.
inline constexpr const char* kDefaultMotions = "calibration,squat,hand_crossing";

/// The skeleton noise of the virtual Kinect: anchors.md §2's model (synth/kinect_noise.hpp)
/// with the jitter correlated frame to frame, as the SDK's smoothing leaves it.
inline synth::NoiseOptions virtual_kinect_noise() {
  synth::NoiseOptions o;
  o.offset_scale = 0.5;
  o.jitter_scale = 0.8;
  o.jitter_correlation = 0.85;
  o.outlier_rate = 0.002;
  o.inferred_burst_rate = 0.06;
  o.inferred_pull = 0.1;
  o.swap_rate = 0.0005;
  return o;
}

struct SessionOptions {
  std::uint64_t seed = 1;
  /// Seed of the sensor's and the skeleton's noise; absent: derived from `seed`. The same
  /// subject seen again with other noise (e.g. in other clothes: a repeatability test).
  std::optional<std::uint64_t> noise_seed;
  SubjectOptions subject;                 ///< its seed is replaced by `seed`
  std::vector<synth::MotionSpec> motions; ///< empty: kDefaultMotions
  double distance_m = 2.5;                ///< subject in front of the sensor
  double speed = 1.0;
  /// Its seed is derived from `seed`. Defaults tuned so the raw stream's statistics match the
  /// real NTU RGB+D files (scripts/realism_table.py, docs/BENCHMARKS.md): see virtual_kinect_noise().
  synth::NoiseOptions skeleton_noise = virtual_kinect_noise();
  /// Frames the skeleton lags behind depth and colour (Kinect v2: body tracking ≈ 120 ms end
  /// to end, images ≈ 60 ms, anchors.md §2: 2 frames at 30 Hz).
  int latency_frames = 2;
  SensorOptions sensor;                   ///< its seed is derived from `seed`
  Status validate() const;
};

/// Everything decided before any image is rendered.
struct Session {
  SessionOptions options;
  Subject subject;
  synth::PoseTrack poses;
  core::BodyStream truth;      ///< true joints (all Tracked), timestamps of the images
  core::BodyStream measured;   ///< what the SDK reports
  std::vector<std::array<bool, core::kJointCount>> hidden;  ///< per frame, from the rendered depth
  synth::NoiseLog noise_log;
};

/// Builds the subject and the motion, renders the depth of every frame once to find hidden
/// joints, and adds the skeleton noise. Needs a current GL context.
Result<Session> plan_session(const SessionOptions& options);

/// `progress(done, total)` is called after each frame rendered; returning false cancels the
/// write (e.g. on Ctrl-C): write_session then fails with "interrupted" and leaves nothing behind.
using Progress = std::function<bool(std::int64_t, std::int64_t)>;

/// The layout `write_session` writes.
enum class RecordingFormat {
  Native,  ///< the recording folder (docs/formats.md, "Recording folder")
  /// An Azure Kinect recording: DIR/recording.mkv (io/mkv_writer.hpp; depth padded to the
  /// smallest Azure depth mode, WFOV 2×2 binned 512 × 512 for the virtual Kinect's 512 × 424,
  /// calibration.json of the virtual Kinect's cameras attached) and DIR/body_tracking.json (the
  /// offline processor's layout), with ground_truth.json and truth/ beside (the silhouettes on
  /// the recording's padded depth grid).
  K4a,
};

struct WriteOptions {
  RecordingFormat format = RecordingFormat::Native;
  io::RecordingWriterOptions recording;
  bool write_silhouettes = true;  ///< truth/silhouette/%06d.png (the noiseless body index)
  bool write_anatomy = true;      ///< truth/subject.glb: the subject's true anatomy
  bool skeleton_only = false;     ///< no depth, colour or body index: the skeleton and the truth
};

/// Renders every frame and writes the recording to `folder` (atomically, see RecordingWriter),
/// with ground_truth.json and truth/ inside. Needs a current GL context.
Status write_session(const Session& session, const std::filesystem::path& folder, const WriteOptions& options,
                     const Progress& progress = {});

/// The ground truth document (docs/formats.md, "ground_truth.json"); `true_anatomy_eta`, when
/// given, one per frame (the frames where it was measured get a "true_anatomy_eta" object).
std::string ground_truth_json(const Session& session, const std::vector<TrueAnatomyEta>* true_anatomy_eta = nullptr);

/// What a consumer reads back from ground_truth.json.
struct GroundTruth {
  std::uint64_t seed = 0;
  double stature_m = 0.0;
  double shoulder_width_m = 0.0;  ///< ShoulderLeft–ShoulderRight joint distance
  double hip_width_m = 0.0;       ///< HipLeft–HipRight joint distance
  std::array<double, core::kJointCount> bone_length_m{};  ///< by child joint (0 for the root)
  core::BodyStream joints;        ///< true joints per frame (body id as in the recording)
  std::vector<std::string> motion;  ///< per frame
  std::vector<bool> held;           ///< per frame: a calibration pose is held
  /// Per frame, the true anatomy's η (unmeasured where the file has none: older recordings).
  std::vector<TrueAnatomyEta> true_anatomy_eta;
};

/// Reads `file` (ground_truth.json); errors name the file and the key or frame.
Result<GroundTruth> read_ground_truth(const std::filesystem::path& file);

/// Bone name of the 25-joint topology, "<parent>-<child>" in SDK names, e.g. "ShoulderLeft-ElbowLeft".
std::string bone_name(const core::Bone& bone);

/// Plays the session live, rendering each frame on demand (the `builtin` input). Creates a
/// headless GL context when none is current at open; it must stay on the opening thread.
Result<std::unique_ptr<io::FrameSource>> open_session_source(const SessionOptions& options);

/// A recording's ground_truth.json (what `synth` writes beside it): `input`/ground_truth.json
/// when `input` is a folder holding one; empty otherwise. The truth is evaluation, not sensor
/// data: it is found beside the input, never delivered by io::FrameSource.
std::filesystem::path ground_truth_beside(const std::string& input);

/// The ground truth of a live session source (open_session_source), as read_ground_truth
/// gives a recording's (without the true anatomy's η); nullopt for any other source.
std::optional<GroundTruth> live_ground_truth(const io::FrameSource& source);
/// The subject's true anatomy of a live session source (its truth/subject.glb, had it been
/// recorded); nullptr for any other source. Valid while the source lives.
const anatomy::AnatomyModel* live_true_anatomy(const io::FrameSource& source);

/// A live session source (open_session_source) measures the true anatomy's η
/// (TrueAnatomyEta) of every frame from the next on: true. Any other source: false (nothing
/// to measure), unchanged.
Result<bool> enable_true_anatomy_eta(io::FrameSource& source);
/// The true anatomy's η of the last frame such a source gave; nullptr for any other source,
/// before enable_true_anatomy_eta or before a frame.
const TrueAnatomyEta* last_true_anatomy_eta(const io::FrameSource& source);

/// `spec` "builtin" or "builtin:seed=N" (more keys: sex, stature, clothing, motion; separated
/// by ';'), e.g. "builtin:seed=3;clothing=loose". Fails naming the bad key or value.
Result<SessionOptions> parse_builtin(const std::string& spec);

/// Any input: "builtin…" through open_session_source, everything else io::open_source.
Result<std::unique_ptr<io::FrameSource>> open_any_source(const std::string& input);

}  // namespace anatomirror::kinect
