// `anatomirror inspect INPUT --frame N --out frame.png`: one frame of a recording (or the live
// virtual Kinect) as a picture: the colour image, the depth (colour-mapped, holes black), the
// IR image of an Azure Kinect recording (.mkv), and the body index with the skeleton drawn on
// the depth grid, side by side. `--bodies FILE.json` gives an .mkv its body-tracking JSON.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "anatomirror/io/ntu.hpp"
#include "anatomirror/io/mkv.hpp"
#include "commands.hpp"
#include "tracked_take.hpp"

namespace anatomirror::apps {
namespace {

struct InspectArgs {
  std::string input;
  std::string out = "frame.png";
  std::string colour;  // --colour: an NTU skeleton's RGB video
  std::string bodies;  // --bodies: the body-tracking JSON of an Azure Kinect .mkv
  long long frame = 0;
};

// The IR image of capture `frame` of an Azure Kinect recording, scaled for display (the 99th
// percentile of the unsaturated pixels white); empty when the recording has none.
Result<cv::Mat> mkv_ir_tile(const std::string& file, long long frame) {
  auto reader = io::MkvReader::open(file);
  if (!reader) return reader.error();
  if (!reader->info().has_ir) return cv::Mat();
  io::MkvCapture c;
  for (long long k = 0; k <= frame; ++k) {
    auto got = reader->next(c, k == frame);
    if (!got) return got.error();
    if (!*got) return make_error(file, ": has ", std::to_string(k), " captures, no capture ", std::to_string(frame));
  }
  if (c.ir.empty()) return cv::Mat();
  // Saturated pixels (65535, specular glints) left out of the scale.
  std::vector<std::uint16_t> sorted;
  sorted.reserve(c.ir.mm.size());
  for (std::uint16_t v : c.ir.mm) {
    if (v > 0 && v < 65535) sorted.push_back(v);
  }
  double white = 1.0;
  if (!sorted.empty()) {
    const auto p99 = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() * 99 / 100);
    std::nth_element(sorted.begin(), p99, sorted.end());
    white = std::max<double>(1.0, *p99);
  }
  cv::Mat ir(c.ir.height, c.ir.width, CV_16UC1, c.ir.mm.data()), grey, bgr;
  ir.convertTo(grey, CV_8UC1, 255.0 / white);
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

int run_inspect(const InspectArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror inspect: error: " << msg << "\n";
    return 1;
  };
  if (a.frame < 0) return fail("--frame " + std::to_string(a.frame) + ": expected >= 0");
  Result<std::unique_ptr<io::FrameSource>> source = make_error("");
  const bool mkv = io::is_mkv_path(a.input);
  if (!a.bodies.empty() && !mkv) return fail("--bodies " + a.bodies + ": only an Azure Kinect .mkv takes a body-tracking JSON (got " + a.input + ")");
  if (mkv && !a.colour.empty()) return fail("--colour " + a.colour + ": an Azure Kinect .mkv brings its own colour track");
  if (mkv) {
    source = io::open_source(a.input, a.bodies);
  } else if (!a.colour.empty()) {
    // The colour video of an NTU skeleton (io/ntu.hpp); other inputs bring their own colour.
    const auto format = io::detect_format(a.input);
    if (!format) return fail(format.error().message);
    if (*format != io::StreamFormat::NtuSkeleton) {
      return fail("--colour " + a.colour + ": only an NTU .skeleton takes a colour video (got " + a.input + ")");
    }
    source = io::open_ntu_with_video(a.input, a.colour);
  } else {
    source = open_input(a.input);
  }
  if (!source) return fail(source.error().message);
  io::FrameSource& src = **source;
  core::SensorFrame f;
  for (long long k = 0; k <= a.frame; ++k) {
    auto got = src.next(f);
    if (!got) return fail(got.error().message);
    if (!*got) return fail(src.info().source + ": has " + std::to_string(k) + " frames, no frame " + std::to_string(a.frame));
  }
  const int H = 424;
  std::vector<cv::Mat> tiles;
  if (!f.colour.empty()) {
    cv::Mat rgb(f.colour.height, f.colour.width, CV_8UC3, f.colour.rgb.data()), bgr, small;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    cv::resize(bgr, small, cv::Size(H * f.colour.width / f.colour.height, H), 0, 0, cv::INTER_AREA);
    // The skeleton through the source's colour camera (NTU: fitted to the file), at tile scale.
    const core::CameraModel& C = src.info().colour_camera;
    const double s = static_cast<double>(H) / f.colour.height;
    auto at = [&](const Eigen::Vector3d& p) -> std::optional<cv::Point2d> {
      const auto uv = C.project(p);
      if (!uv) return std::nullopt;
      return cv::Point2d((uv->x() + 0.5) * s - 0.5, (uv->y() + 0.5) * s - 0.5);
    };
    for (const core::Body& b : f.bodies.bodies) {
      for (const core::Bone& bone : core::bones()) {
        const auto p = at(b[bone.parent].p_D), c = at(b[bone.child].p_D);
        if (p && c) cv::line(small, *p, *c, cv::Scalar(0, 160, 255), 1, cv::LINE_AA);
      }
      for (const core::Joint& j : b.joints) {
        const auto uv = at(j.p_D);
        const cv::Scalar c = j.state == core::TrackingState::Tracked ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255);
        if (uv) cv::circle(small, *uv, 2, c, -1, cv::LINE_AA);
      }
    }
    tiles.push_back(small);
  }
  const core::CameraModel& D = src.info().depth_camera;
  if (!f.depth.empty()) {
    cv::Mat mm(f.depth.height, f.depth.width, CV_16UC1, f.depth.mm.data()), grey, jet;
    mm.convertTo(grey, CV_8UC1, 255.0 / 4500.0);
    cv::applyColorMap(255 - grey, jet, cv::COLORMAP_JET);
    jet.setTo(cv::Scalar(0, 0, 0), mm == 0);
    if (jet.rows != H) cv::resize(jet, jet, cv::Size(jet.cols * H / jet.rows, H), 0, 0, cv::INTER_NEAREST);
    tiles.push_back(jet);
  }
  bool has_ir = false;
  if (mkv) {
    auto ir = mkv_ir_tile(a.input, a.frame);
    if (!ir) return fail(ir.error().message);
    if (!ir->empty()) {
      if (ir->rows != H) cv::resize(*ir, *ir, cv::Size(ir->cols * H / ir->rows, H), 0, 0, cv::INTER_AREA);
      tiles.push_back(*ir);
      has_ir = true;
    }
  }
  cv::Mat index_tile(D.height > 0 ? D.height : H, D.width > 0 ? D.width : 512, CV_8UC3, cv::Scalar(30, 30, 30));
  if (!f.body_index.empty()) {
    cv::Mat idx(f.body_index.height, f.body_index.width, CV_8UC1, f.body_index.index.data());
    cv::resize(index_tile, index_tile, idx.size());
    index_tile.setTo(cv::Scalar(200, 200, 200), idx != core::BodyIndexImage::kNoBody);
  }
  for (const core::Body& b : f.bodies.bodies) {
    for (const core::Bone& bone : core::bones()) {
      const auto p = D.project(b[bone.parent].p_D), c = D.project(b[bone.child].p_D);
      if (p && c) cv::line(index_tile, cv::Point2d(p->x(), p->y()), cv::Point2d(c->x(), c->y()), cv::Scalar(0, 160, 255), 1);
    }
    for (const core::Joint& j : b.joints) {
      const auto uv = D.project(j.p_D);
      if (!uv) continue;
      const cv::Scalar c = j.state == core::TrackingState::Tracked ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255);
      cv::circle(index_tile, cv::Point2d(uv->x(), uv->y()), 3, c, -1);
    }
  }
  if (index_tile.rows != H) cv::resize(index_tile, index_tile, cv::Size(index_tile.cols * H / index_tile.rows, H));
  tiles.push_back(index_tile);
  cv::Mat sheet;
  cv::hconcat(tiles, sheet);
  char label[128];
  std::snprintf(label, sizeof label, "frame %lld  t = %.3f s  bodies %zu", a.frame, f.bodies.timestamp_us * 1e-6,
                f.bodies.bodies.size());
  cv::putText(sheet, label, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1);
  if (!cv::imwrite(a.out, sheet)) return fail(a.out + ": cannot write");
  std::printf("wrote %s (%s%s%sbody index and skeleton: green Tracked, red Inferred)\n", a.out.c_str(),
              f.colour.empty() ? "" : "colour, ", f.depth.empty() ? "" : "depth 0-4.5 m, ", has_ir ? "IR, " : "");
  return 0;
}

}  // namespace

void register_inspect(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<InspectArgs>();
  CLI::App* cmd = app.add_subcommand("inspect", "One frame of a recording as a PNG: colour, depth, body index, skeleton");
  cmd->add_option("input", args->input, "recording folder, Azure Kinect .mkv, skeleton file, 'builtin[:...]' or 'scripted'")->required();
  cmd->add_option("--frame", args->frame, "frame number, from 0")->capture_default_str();
  cmd->add_option("--out", args->out, "output PNG")->capture_default_str();
  cmd->add_option("--bodies", args->bodies,
                  "body-tracking JSON (Azure Kinect offline processor) of an .mkv input; default: found beside it");
  cmd->add_option("--colour", args->colour,
                  "an NTU .skeleton's RGB video (default: <name>_rgb.avi beside the skeleton, if there); the "
                  "skeleton is drawn over it with the file's fitted colour camera");
  cmd->callback([args, exit_code] { *exit_code = run_inspect(*args); });
}

}  // namespace anatomirror::apps
