// anatomirror_silhouette_check: the silhouette estimated from depth and the skeleton
// (io/depth_silhouette.hpp) against the virtual Kinect's true silhouette, one row per recording,
// as the markdown table of docs/BENCHMARKS.md ("Silhouette from depth"). Not part of the user CLI.
//
//   anatomirror_silhouette_check [--every N] RECORDING...
//
// RECORDING is a folder `synth` wrote (native: the depth images, bodies.csv) or its k4a form
// (DIR/recording.mkv; the source then estimates the body index itself). The true silhouettes are
// DIR/truth/silhouette/%06d.png. The skeleton used is the recording's (the SDK-like one: noisy,
// two frames late), as a real device's. Per recording: frames, IoU (median, 5th percentile,
// minimum), boundary error (mean of the per-frame symmetric mean, median of the per-frame p95),
// and the same for the sensor's own body index where the recording has one (the noisy one the
// virtual Kinect simulates), and the time per frame.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "anatomirror/io/depth_silhouette.hpp"
#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/io/mkv.hpp"

using namespace anatomirror;
namespace fs = std::filesystem;

namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

struct Column {
  std::vector<double> iou, mean_px, p95_px;
  void add(const io::SilhouetteAgreement& a) {
    iou.push_back(a.iou);
    mean_px.push_back(a.boundary_mean_px);
    p95_px.push_back(a.boundary_p95_px);
  }
  std::string row() const {
    if (iou.empty()) return "– | – | – | –";
    double m = 0;
    for (double x : mean_px) m += x;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%.4f | %.4f | %.4f | %.2f / %.2f", quantile(iou, 0.5), quantile(iou, 0.05),
                  *std::min_element(iou.begin(), iou.end()), m / static_cast<double>(mean_px.size()),
                  quantile(p95_px, 0.5));
    return buf;
  }
};

}  // namespace

int main(int argc, char** argv) {
  int every = 1;
  std::vector<std::string> inputs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--every" && i + 1 < argc) {
      every = std::max(1, std::atoi(argv[++i]));
    } else {
      inputs.push_back(a);
    }
  }
  if (inputs.empty()) {
    std::fprintf(stderr, "usage: anatomirror_silhouette_check [--every N] RECORDING...\n");
    return 2;
  }
  std::printf("| recording | frames | IoU median | IoU p5 | IoU min | boundary mean / p95 px | sensor body index: "
              "IoU median | p5 | min | boundary px | ms/frame |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  int status = 0;
  for (const std::string& input : inputs) {
    const fs::path in(input);
    const fs::path dir = io::is_mkv_path(in) ? in.parent_path() : in;
    auto source = io::open_source(in);
    if (!source) {
      std::fprintf(stderr, "%s\n", source.error().message.c_str());
      status = 1;
      continue;
    }
    io::FrameSource& src = **source;
    auto seg = io::DepthSilhouette::create(src.info().depth_camera);
    if (!seg) {
      std::fprintf(stderr, "%s: %s\n", input.c_str(), seg.error().message.c_str());
      status = 1;
      continue;
    }
    const bool estimated_by_source = io::is_mkv_path(in);
    Column est, sensor;
    core::SensorFrame frame;
    core::BodyIndexImage mine, truth;
    std::vector<std::uint8_t> slots;
    double seconds = 0;
    int frames = 0;
    while (true) {
      auto more = src.next(frame);
      if (!more) {
        std::fprintf(stderr, "%s\n", more.error().message.c_str());
        status = 1;
        break;
      }
      if (!*more) break;
      if (frame.index % every != 0 || frame.depth.empty()) continue;
      char name[32];
      std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(frame.index));
      const cv::Mat t = cv::imread((dir / "truth" / "silhouette" / name).string(), cv::IMREAD_UNCHANGED);
      if (t.empty() || t.type() != CV_8UC1) {
        std::fprintf(stderr, "%s: no true silhouette %s\n", input.c_str(), name);
        status = 1;
        break;
      }
      truth.resize(t.cols, t.rows);
      std::copy(t.datastart, t.dataend, truth.index.begin());
      const auto t0 = std::chrono::steady_clock::now();
      if (estimated_by_source) {
        mine = frame.body_index;
      } else {
        if (Status s = seg->segment(frame.depth, frame.bodies, mine, slots); !s) {
          std::fprintf(stderr, "%s: frame %lld: %s\n", input.c_str(), static_cast<long long>(frame.index),
                       s.error().message.c_str());
          status = 1;
          break;
        }
        if (!frame.body_index.empty()) {
          auto a = io::compare_silhouettes(frame.body_index, truth);
          if (a) sensor.add(*a);
        }
      }
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      auto a = io::compare_silhouettes(mine, truth);
      if (!a) {
        std::fprintf(stderr, "%s: frame %lld: %s\n", input.c_str(), static_cast<long long>(frame.index),
                     a.error().message.c_str());
        status = 1;
        break;
      }
      est.add(*a);
      ++frames;
    }
    std::printf("| %s | %d | %s | %s | %.1f |\n", fs::path(input).filename().string().c_str(), frames, est.row().c_str(),
                sensor.row().c_str(), frames > 0 && !estimated_by_source ? 1e3 * seconds / frames : 0.0);
    std::fflush(stdout);
  }
  return status;
}
