// `anatomirror synth --out DIR`: a virtual-Kinect session written as a recording (depth PNG,
// colour video or JPEG, body index, the SDK-like skeleton) with its ground truth
// (kinect/session.hpp, docs/formats.md). SIGINT/SIGTERM stop at the next frame and remove the
// unfinished recording (docs/RELIABILITY.md, "Interrupts").
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <unistd.h>

#include "anatomirror/kinect/session.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "commands.hpp"
#include "interrupt.hpp"
#include "progress.hpp"

namespace anatomirror::apps {
namespace {

namespace fs = std::filesystem;

struct SynthArgs {
  std::string out;
  std::uint64_t seed = 1;
  std::optional<std::uint64_t> noise_seed;
  std::string sex;
  double stature = 0.0;
  std::string clothing;
  std::string motion = kinect::kDefaultMotions;
  double distance = 2.5;
  double speed = 1.0;
  std::string detail = "standard";
  std::string colour = "mp4";
  std::string format = "native";
  bool no_silhouettes = false;
  bool no_anatomy = false;
  bool skeleton_only = false;
  bool quiet = false;
};

/// Fails early (before seconds of work) when `folder` cannot be created where it is asked.
Status check_writable(const fs::path& folder) {
  const fs::path parent = fs::absolute(folder).parent_path();
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) return make_error(folder.string(), ": parent folder ", parent.string(), " does not exist");
  const fs::path probe = parent / (".anatomirror-write-test-" + std::to_string(::getpid()));
  if (!fs::create_directory(probe, ec) || ec) {
    return make_error(folder.string(), ": cannot write in ", parent.string(), " (", ec ? ec.message() : "exists", ")");
  }
  fs::remove(probe, ec);
  if (fs::exists(folder, ec) && !fs::is_directory(folder, ec)) {
    return make_error(folder.string(), ": exists and is not a folder");
  }
  return {};
}

int run_synth(const SynthArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror synth: error: " << msg << "\n";
    return 1;
  };
  install_interrupt_handler();
  kinect::SessionOptions o;
  o.seed = a.seed;
  if (a.noise_seed) o.noise_seed = *a.noise_seed;
  if (!a.sex.empty()) {
    auto sex = anatomy::parse_sex(a.sex);
    if (!sex) return fail("--sex '" + a.sex + "': expected f or m");
    o.subject.sex = *sex;
  }
  if (a.stature != 0.0) o.subject.stature_m = a.stature;
  if (!a.clothing.empty()) {
    auto c = kinect::parse_clothing(a.clothing);
    if (!c) return fail("--clothing '" + a.clothing + "': expected tight, normal or loose");
    o.subject.clothing = *c;
  }
  if (a.detail == "light") o.subject.detail = anatomy::Detail::Light;
  else if (a.detail != "standard") return fail("--detail '" + a.detail + "': expected standard or light");
  auto motions = synth::parse_motions(a.motion);
  if (!motions) return fail("--motion: " + motions.error().message);
  o.motions = motions.value();
  for (const synth::MotionSpec& m : o.motions) {
    std::error_code ec;
    if (m.kind == synth::MotionKind::Bvh && !fs::is_regular_file(m.bvh, ec)) {
      return fail("--motion bvh:" + m.bvh.string() + ": no such file");
    }
  }
  o.distance_m = a.distance;
  o.speed = a.speed;
  if (Status s = o.validate(); !s) return fail(s.error().message);
  kinect::WriteOptions w;
  if (a.format == "k4a") w.format = kinect::RecordingFormat::K4a;
  else if (a.format != "native") return fail("--format '" + a.format + "': expected native or k4a");
  if (w.format == kinect::RecordingFormat::K4a && a.skeleton_only) {
    return fail("--format k4a writes images: it cannot be combined with --skeleton-only");
  }
  if (a.colour == "jpeg") w.recording.colour = io::ColourEncoding::Jpeg;
  else if (a.colour != "mp4") return fail("--colour '" + a.colour + "': expected mp4 or jpeg");
  w.write_silhouettes = !a.no_silhouettes;
  w.write_anatomy = !a.no_anatomy;
  w.skeleton_only = a.skeleton_only;
  if (Status s = w.recording.validate(); !s) return fail(s.error().message);
  if (Status s = check_writable(a.out); !s) return fail(s.error().message);

  auto context = render::GlContext::create_headless();
  if (!context) return fail("OpenGL: " + context.error().message);
  const bool show = !a.quiet;
  if (show) std::fprintf(stderr, "building the subject and planning the session (seed %llu) ...\n",
                         static_cast<unsigned long long>(a.seed));
  auto session = kinect::plan_session(o);
  if (!session) return fail(session.error().message);
  if (interrupted()) {
    std::fprintf(stderr, "anatomirror synth: interrupted (%s) while planning the session; nothing written\n",
                 interrupt_name());
    return kInterruptedExitCode;
  }
  const kinect::Subject& subject = session.value().subject;
  const auto n = static_cast<std::size_t>(session.value().poses.poses.size());
  auto progress_cb = [&](std::int64_t done, std::int64_t total) {
    // From frame 3 on the encoder has written frame 0, which creates the stream folders, so
    // none is created again after the partial folder is gone. At the last frame only the
    // ground truth is left to write: the recording is finished.
    if (done % 30 == 0 || done == total) progress("rendering", static_cast<std::size_t>(done - 1), static_cast<std::size_t>(total), show);
    return !interrupted();
  };
  if (Status s = kinect::write_session(session.value(), a.out, w, progress_cb); !s) {
    if (interrupted()) {
      // The unfinished <out>.partial was removed by the writer; an existing recording at <out> is untouched.
      std::fprintf(stderr, "\nanatomirror synth: interrupted (%s): %s\n", interrupt_name(), s.error().message.c_str());
      return kInterruptedExitCode;
    }
    return fail(s.error().message);
  }
  if (interrupted()) {  // after the last frame: the recording is complete and kept
    std::fprintf(stderr, "anatomirror synth: interrupted (%s) after the last frame; the recording is complete\n",
                 interrupt_name());
  }
  std::printf("subject: %s, %.3f m, %.1f kg, %s clothing; %zu frames (%.1f s) of %s\n",
              std::string(anatomy::name(subject.body.sex)).c_str(), subject.stature_m(), subject.mass_kg,
              std::string(kinect::name(subject.clothing)).c_str(), n, static_cast<double>(n) / 30.0, a.motion.c_str());
  std::printf("wrote %s (%s + ground_truth.json)\n", fs::absolute(a.out).string().c_str(),
              w.format == kinect::RecordingFormat::K4a ? "recording.mkv, body_tracking.json" : "recording");
  return interrupted() ? kInterruptedExitCode : 0;
}

}  // namespace

void register_synth(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Virtual Kinect v2: a synthetic subject and session written as a recording with ground truth");
  cmd->add_option("--out", args->out, "output recording folder")->required();
  cmd->add_option("--seed", args->seed, "random seed: the same seed gives the same recording")->capture_default_str();
  cmd->add_option("--noise-seed", args->noise_seed,
                  "seed of the sensor's and skeleton's noise (default: from --seed): the same subject with other noise");
  cmd->add_option("--sex", args->sex, "f or m (default: drawn)");
  cmd->add_option("--stature", args->stature, "stature in m, 1.50 to 1.95 (default: drawn from ANSUR II)");
  cmd->add_option("--clothing", args->clothing, "tight, normal or loose (default: drawn)");
  cmd->add_option("--motion", args->motion,
                  "comma-separated motions: calibration, t_pose, elbow_flexion, knee_flexion, squat, hand_crossing, "
                  "arm_raises, turn_profile, turn_three_quarter, walk_in_place, sitting, bvh:FILE")
      ->capture_default_str();
  cmd->add_option("--distance", args->distance, "subject's distance from the sensor, m (1 to 4)")->capture_default_str();
  cmd->add_option("--speed", args->speed, "motion speed factor (0.25 to 4)")->capture_default_str();
  cmd->add_option("--detail", args->detail, "subject mesh detail: standard or light")->capture_default_str();
  cmd->add_option("--colour", args->colour, "colour stream: mp4 (one video) or jpeg (one file per frame)")
      ->capture_default_str();
  cmd->add_option("--format", args->format,
                  "native (the recording folder) or k4a (DIR/recording.mkv as the Azure Kinect recorder writes it, "
                  "DIR/body_tracking.json as its offline body tracker; docs/formats.md)")
      ->capture_default_str();
  cmd->add_flag("--no-silhouettes", args->no_silhouettes, "do not write the true silhouettes (truth/silhouette/)");
  cmd->add_flag("--no-anatomy", args->no_anatomy, "do not write the subject's true anatomy (truth/subject.glb)");
  cmd->add_flag("--skeleton-only", args->skeleton_only,
                "write only the skeleton stream and the ground truth (no depth, colour or body index)");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress display");
  cmd->callback([args, exit_code] { *exit_code = run_synth(*args); });
}

}  // namespace anatomirror::apps
