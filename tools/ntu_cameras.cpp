// anatomirror_ntu_cameras: how well camera models explain NTU RGB+D files' own joint pixels
// (io/ntu.hpp), one row per file, as the markdown table of docs/BENCHMARKS.md ("NTU colour
// cameras"): the fixed Kinect v2 colour models against each file's fitted pinhole + extrinsics,
// a hold-out check (fitted on the first half of the frames, measured on the second), the depth
// camera, the fitted parameters and the fit's time. Not part of the user CLI.
//
//   anatomirror_ntu_cameras ../shared/data/ntu_skeleton/*.skeleton
//
// With --picture, one frame of the file's RGB video with its skeleton drawn through the fitted
// colour camera (green) and through the fixed core::kinect_v2_color() (red), cropped around
// the person (docs/images/ntu_fitted_camera.png):
//
//   anatomirror_ntu_cameras --picture FILE.skeleton VIDEO FRAME OUT.png
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "anatomirror/io/ntu.hpp"

using namespace anatomirror;

namespace {

struct Miss {
  double median = 0, p95 = 0;
};

Miss miss(const core::CameraModel& c, const std::vector<io::CameraPoint>& pts) {
  // Only the points the fits use: inside the image, not zero.
  std::vector<io::CameraPoint> used;
  for (const auto& p : pts) {
    if (c.contains(p.uv) && !p.uv.isZero()) used.push_back(p);
  }
  const auto e = io::reprojection_errors(c, used);
  return {io::quantile(e, 0.5), io::quantile(e, 0.95)};
}

int picture(const std::filesystem::path& skeleton, const std::filesystem::path& video, int frame,
            const std::string& out) {
  auto source = io::open_ntu_with_video(skeleton, video);
  if (!source) {
    std::fprintf(stderr, "%s\n", source.error().message.c_str());
    return 1;
  }
  core::SensorFrame f;
  for (int k = 0; k <= frame; ++k) {
    auto got = (*source)->next(f);
    if (!got || !*got) {
      std::fprintf(stderr, "%s: no frame %d\n", skeleton.c_str(), frame);
      return 1;
    }
  }
  cv::Mat rgb(f.colour.height, f.colour.width, CV_8UC3, f.colour.rgb.data()), bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  const core::CameraModel fitted = (*source)->info().colour_camera;
  const core::CameraModel fixed = core::kinect_v2_color();
  cv::Rect box;
  for (const core::Body& b : f.bodies.bodies) {
    for (const auto* cam : {&fixed, &fitted}) {
      const cv::Scalar colour = cam == &fitted ? cv::Scalar(60, 220, 60) : cv::Scalar(60, 60, 255);
      for (const core::Bone& bone : core::bones()) {
        const auto p = cam->project(b[bone.parent].p_D), c = cam->project(b[bone.child].p_D);
        if (p && c) cv::line(bgr, cv::Point2d(p->x(), p->y()), cv::Point2d(c->x(), c->y()), colour, 2, cv::LINE_AA);
      }
      for (const core::Joint& j : b.joints) {
        const auto uv = cam->project(j.p_D);
        if (!uv) continue;
        cv::circle(bgr, cv::Point2d(uv->x(), uv->y()), 4, colour, -1, cv::LINE_AA);
        const cv::Rect r(static_cast<int>(uv->x()) - 1, static_cast<int>(uv->y()) - 1, 2, 2);
        box = box.empty() ? r : (box | r);
      }
    }
  }
  const int margin = 90;
  box = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) &
        cv::Rect(0, 0, bgr.cols, bgr.rows);
  cv::Mat crop = bgr(box).clone();
  cv::putText(crop, "fitted camera", cv::Point(8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(60, 220, 60), 2);
  cv::putText(crop, "fixed Kinect v2 model", cv::Point(8, 46), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(60, 60, 255), 2);
  if (!cv::imwrite(out, crop)) {
    std::fprintf(stderr, "%s: cannot write\n", out.c_str());
    return 1;
  }
  std::printf("wrote %s (frame %d, %d x %d crop at (%d, %d) of the 1920 x 1080 frame)\n", out.c_str(), frame,
              crop.cols, crop.rows, box.x, box.y);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 6 && std::string(argv[1]) == "--picture") return picture(argv[2], argv[3], std::atoi(argv[4]), argv[5]);
  if (argc < 2) {
    std::fprintf(stderr, "usage: anatomirror_ntu_cameras FILE.skeleton...\n");
    return 2;
  }
  std::printf("| file | joints | fixed colour model, median / p95 px | fixed + 52 mm, median / p95 px | fitted, median / p95 px "
              "| hold-out, median / p95 px | held fixed | fx, fy, cx, cy | t_KD mm, angle of R_KD | depth fixed / fitted, "
              "median px | fit ms |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  std::vector<double> fixed_medians, fixed52_medians, fitted_medians, holdout_medians;
  int failures = 0;
  for (int a = 1; a < argc; ++a) {
    const std::filesystem::path path = argv[a];
    const auto file = io::read_ntu_skeleton_with_pixels(path);
    if (!file) {
      std::fprintf(stderr, "%s\n", file.error().message.c_str());
      ++failures;
      continue;
    }
    const auto colour_points = io::ntu_camera_points(file->pixels, io::NtuImage::Colour);
    const auto t0 = std::chrono::steady_clock::now();
    const io::NtuCameras cams = io::fit_ntu_cameras(file->pixels);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const std::int64_t half = static_cast<std::int64_t>(file->stream.frames.size()) / 2;
    std::vector<io::NtuJointPixels> first, second;
    for (const auto& p : file->pixels) (p.frame < half ? first : second).push_back(p);
    const io::NtuCameras held = io::fit_ntu_cameras(first);
    const Miss fixed = miss(core::kinect_v2_color(), colour_points);
    const Miss fixed52 = miss(io::ntu_default_colour_camera(), colour_points);
    const Miss holdout = miss(held.colour.camera, io::ntu_camera_points(second, io::NtuImage::Colour));
    const io::CameraFit& c = cams.colour;
    const core::CameraModel& k = c.camera;
    fixed_medians.push_back(fixed.median);
    fixed52_medians.push_back(fixed52.median);
    fitted_medians.push_back(c.median_px);
    holdout_medians.push_back(holdout.median);
    std::printf("| %s | %d | %.1f / %.1f | %.1f / %.1f | %.3f / %.3f%s | %.3f / %.3f | %s | %.1f, %.1f, %.1f, %.1f | "
                "(%.1f, %.1f, %.1f), %.2f° | %.2f / %.3f | %.0f |\n",
                path.stem().c_str(), c.points, fixed.median, fixed.p95, fixed52.median, fixed52.p95, c.median_px,
                c.p95_px, c.fitted ? "" : (" (fell back: " + c.warning + ")").c_str(), holdout.median, holdout.p95,
                c.constraints.empty() ? "nothing" : c.constraints.c_str(), k.fx, k.fy, k.cx, k.cy, 1e3 * k.t_KD.x(),
                1e3 * k.t_KD.y(), 1e3 * k.t_KD.z(), Eigen::AngleAxisd(k.R_KD).angle() * 180.0 / 3.14159265358979323846,
                cams.depth.fallback_median_px, cams.depth.median_px, ms);
  }
  if (!fitted_medians.empty()) {
    std::printf("\nmedian over files of the per-file medians: fixed %.1f px, fixed + 52 mm %.1f px, fitted %.3f px, "
                "hold-out %.3f px; worst fitted %.3f px, worst hold-out %.3f px\n",
                io::quantile(fixed_medians, 0.5), io::quantile(fixed52_medians, 0.5), io::quantile(fitted_medians, 0.5),
                io::quantile(holdout_medians, 0.5), *std::max_element(fitted_medians.begin(), fitted_medians.end()),
                *std::max_element(holdout_medians.begin(), holdout_medians.end()));
  }
  return failures == 0 ? 0 : 1;
}
