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
  io::DepthSilhouetteOptions opt;
  bool per_frame = false;
  std::string dump;  // --dump DIR: per frame, estimated only red, true only green, both white
  std::vector<std::string> inputs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc) {  // --set key=value: an option to try
      const std::string kv = argv[++i];
      const auto eq = kv.find('=');
      const std::string k = kv.substr(0, eq);
      const double x = std::atof(kv.c_str() + eq + 1);
      if (k == "capsule_margin_m") opt.capsule_margin_m = x;
      else if (k == "floor_margin_m") opt.floor_margin_m = x;
      else if (k == "edge_abs_m") opt.edge_abs_m = x;
      else if (k == "edge_rel") opt.edge_rel = x;
      else if (k == "rim_passes") opt.rim_passes = static_cast<int>(x);
      else if (k == "seed_depth_window_m") opt.seed_depth_window_m = x;
      else {
        std::fprintf(stderr, "--set %s: unknown option\n", kv.c_str());
        return 2;
      }
    } else if (a == "--dump" && i + 1 < argc) {
      dump = argv[++i];
    } else if (a == "--per-frame") {
      per_frame = true;
    } else if (a == "--every" && i + 1 < argc) {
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
    auto seg = io::DepthSilhouette::create(src.info().depth_camera, opt);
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
    io::DepthSilhouetteStats stats;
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
      // Frames without a skeleton (the first two: it lags the images) have nothing to grow from.
      if (frame.index % every != 0 || frame.depth.empty() || frame.bodies.bodies.empty()) continue;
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
        if (Status s = seg->segment(frame.depth, frame.bodies, mine, slots, &stats); !s) {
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
      if (!dump.empty()) {
        cv::Mat diff(truth.height, truth.width, CV_8UC3, cv::Scalar(0, 0, 0));
        for (int v = 0; v < truth.height; ++v) {
          for (int u = 0; u < truth.width; ++u) {
            const bool e = mine.at(u, v) != core::BodyIndexImage::kNoBody, t = truth.at(u, v) != core::BodyIndexImage::kNoBody;
            const int g = frame.depth.at(u, v) == 0 ? 0 : 40 + frame.depth.at(u, v) / 40;
            diff.at<cv::Vec3b>(v, u) = e && t ? cv::Vec3b(255, 255, 255) : e ? cv::Vec3b(0, 0, 255)
                                       : t    ? cv::Vec3b(0, 255, 0) : cv::Vec3b(static_cast<std::uint8_t>(std::min(g, 255)), 0, 0);
          }
        }
        cv::imwrite(dump + "/" + name, diff);
      }
      if (per_frame && stats.floor) {
        // Heights above the floor of the true-only pixels (missed), median.
        std::vector<double> hm, he;
        for (int v = 0; v < truth.height; ++v) {
          for (int u = 0; u < truth.width; ++u) {
            if (truth.at(u, v) == core::BodyIndexImage::kNoBody || mine.at(u, v) != core::BodyIndexImage::kNoBody) {
              if (truth.at(u, v) == core::BodyIndexImage::kNoBody && mine.at(u, v) != core::BodyIndexImage::kNoBody && frame.depth.at(u, v) != 0) {
                const Eigen::Vector3d p = src.info().depth_camera.unproject(Eigen::Vector2d(u, v), frame.depth.at(u, v) * 1e-3);
                he.push_back(stats.floor->n.dot(p) + stats.floor->d);
              }
              continue;
            }
            if (frame.depth.at(u, v) == 0) continue;
            const Eigen::Vector3d p = src.info().depth_camera.unproject(Eigen::Vector2d(u, v), frame.depth.at(u, v) * 1e-3);
            hm.push_back(stats.floor->n.dot(p) + stats.floor->d);
          }
        }
        std::fprintf(stderr, "  floor n %.3f %.3f %.3f d %.3f inliers %d; missed px with depth %zu, height above floor p10/p50/p90 %.3f %.3f %.3f\n",
                     stats.floor->n.x(), stats.floor->n.y(), stats.floor->n.z(), stats.floor->d, stats.floor->inliers, hm.size(),
                     quantile(hm, 0.1), quantile(hm, 0.5), quantile(hm, 0.9));
        int ex0 = 0, shown = 0;
        for (int v = 0; v < truth.height; ++v) for (int u = 0; u < truth.width; ++u) {
          if (truth.at(u, v) == core::BodyIndexImage::kNoBody && mine.at(u, v) != core::BodyIndexImage::kNoBody) {
            if (frame.depth.at(u, v) == 0) ++ex0;
            if (std::getenv("SHOW") && shown++ < 10 && v > 280) std::fprintf(stderr, "   (%d,%d) depth %d mine %d truth %d\n", u, v, frame.depth.at(u, v), mine.at(u, v), truth.at(u, v));
          }
        }
        std::fprintf(stderr, "  extra px with no depth %d\n", ex0);
        std::fprintf(stderr, "  extra px %zu, height p10/p50/p90 %.3f %.3f %.3f\n", he.size(), quantile(he, 0.1), quantile(he, 0.5), quantile(he, 0.9));
      }
      if (per_frame) {
        std::fprintf(stderr, "frame %lld: IoU %.4f, boundary %.2f / %.2f px, %d estimated, %d true px, %zu bodies\n",
                     static_cast<long long>(frame.index), a->iou, a->boundary_mean_px, a->boundary_p95_px,
                     a->estimated_pixels, a->true_pixels, frame.bodies.bodies.size());
      }
      ++frames;
    }
    std::printf("| %s | %d | %s | %s | %.1f |\n", fs::path(input).filename().string().c_str(), frames, est.row().c_str(),
                sensor.row().c_str(), frames > 0 && !estimated_by_source ? 1e3 * seconds / frames : 0.0);
    std::fflush(stdout);
  }
  return status;
}
