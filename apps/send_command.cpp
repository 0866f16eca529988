// `anatomirror send INPUT --to osc://HOST:PORT [--schema anatomirror|kinectv2] [--speed X]`:
// plays any input's skeletons over OSC in real time, at its timestamps, as a tracker would
// send them (io/osc.hpp; docs/formats.md, "OSC skeleton streams"). SIGINT/SIGTERM stop at the
// next frame.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "anatomirror/io/osc.hpp"
#include "commands.hpp"
#include "interrupt.hpp"
#include "tracked_take.hpp"

namespace anatomirror::apps {
namespace {

struct SendArgs {
  std::string input;
  std::string to = "osc://127.0.0.1:12345";
  std::string schema = "anatomirror";
  double speed = 1.0;
  int repeat = 1;
  bool quiet = false;
};

int run_send(const SendArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror send: error: " << msg << "\n";
    return 1;
  };
  install_interrupt_handler();
  if (!std::isfinite(a.speed) || a.speed < 0) {
    return fail("--speed " + std::to_string(a.speed) + ": expected ≥ 0 (1: real time, 0: as fast as possible)");
  }
  if (a.repeat < 1) return fail("--repeat " + std::to_string(a.repeat) + ": expected ≥ 1");
  const bool kinect = a.schema == "kinectv2";
  if (!kinect && a.schema != "anatomirror") {
    return fail("--schema " + a.schema + ": expected anatomirror (one message per body) or kinectv2 (one per joint)");
  }
  auto target = io::parse_osc_url(a.to);
  if (!target) return fail("--to: " + target.error().message);
  auto sender = io::OscSender::open(target->host, target->port);
  if (!sender) return fail(sender.error().message);
  auto source = open_input(a.input);
  if (!source) return fail(source.error().message);
  if (io::as_osc_source(**source) != nullptr) return fail(a.input + ": send plays a recorded input, not an osc:// stream");
  Result<core::BodyStream> loaded = bodies_of(**source);
  if (!loaded) return fail(loaded.error().message);
  const core::BodyStream& stream = *loaded;
  if (stream.frames.empty()) return fail(stream.source + ": no frames to send");
  const io::SourceInfo& info = (*source)->info();

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::int64_t frames = 0, number = 0;
  const std::int64_t t_first = stream.frames.front().timestamp_us;
  const std::int64_t period_us = static_cast<std::int64_t>(std::llround(1e6 / stream.nominal_fps));
  std::int64_t t_offset = 0;  // timeline of the repeats: each continues after the last
  for (int r = 0; r < a.repeat && !interrupted(); ++r) {
    for (const core::BodyFrame& f : stream.frames) {
      if (interrupted()) break;
      core::BodyFrame out = f;
      out.timestamp_us = f.timestamp_us - t_first + t_offset;
      if (a.speed > 0) {
        std::this_thread::sleep_until(start + std::chrono::microseconds(
                                                  static_cast<std::int64_t>(std::llround(out.timestamp_us / a.speed))));
      }
      // The compact schema carries the cameras, once a second (UDP may lose one).
      if (!kinect && number % std::max<std::int64_t>(1, std::llround(stream.nominal_fps)) == 0) {
        if (Status s = sender->send(io::encode_compact_camera(info.depth_camera, false)); !s) return fail(s.error().message);
        if (Status s = sender->send(io::encode_compact_camera(info.colour_camera, true)); !s) return fail(s.error().message);
      }
      const auto datagrams = kinect ? io::encode_kinectv2_frame(out) : io::encode_compact_frame(out, number);
      for (const auto& d : datagrams) {
        if (Status s = sender->send(d); !s) return fail(s.error().message);
      }
      ++frames;
      ++number;
    }
    t_offset += stream.frames.back().timestamp_us - t_first + period_us;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (!a.quiet) {
    std::printf("sent %lld frames (%lld datagrams, %s schema) of %s to %s in %.2f s\n", static_cast<long long>(frames),
                static_cast<long long>(sender->sent()), a.schema.c_str(), stream.source.c_str(), a.to.c_str(), seconds);
  }
  if (interrupted()) {
    std::cerr << "anatomirror send: interrupted (" << interrupt_name() << ") after " << frames << " frames\n";
    return kInterruptedExitCode;
  }
  return 0;
}

}  // namespace

void register_send(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<SendArgs>();
  CLI::App* cmd = app.add_subcommand("send", "Play an input's skeletons over OSC in real time (to track, run or view "
                                             "osc://... on this or another machine)");
  cmd->add_option("input", args->input, "any input track takes: NTU .skeleton, .bvh, Azure Kinect .csv, a recording, "
                                        "'builtin[:...]' or 'scripted'")
      ->required();
  cmd->add_option("--to", args->to, "receiver, osc://HOST:PORT (default osc://127.0.0.1:12345)");
  cmd->add_option("--schema", args->schema,
                  "anatomirror (one message per body and frame, with states, timestamps and cameras) or kinectv2 "
                  "(KinectV2-OSC: one datagram per joint)");
  cmd->add_option("--speed", args->speed, "playback speed (1: real time at the input's timestamps; 0: no pacing)");
  cmd->add_option("--repeat", args->repeat, "play the input this many times, one after the other");
  cmd->add_flag("-q,--quiet", args->quiet, "no summary line");
  cmd->callback([args, exit_code]() { *exit_code = run_send(*args); });
}

}  // namespace anatomirror::apps
