/// \file
/// NTU RGB+D as a FrameSource (io/ntu.hpp): the per-file cameras fitted to the joints' own
/// pixels, and colour frames from the file's RGB video (cv::VideoCapture, FFmpeg backend),
/// decoded straight into the caller's SensorFrame storage.

#include <algorithm>
#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <string>
#include <system_error>
#include <utility>

#include "anatomirror/io/ntu.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;

// NTU's videos: the Kinect v2 colour stream, 1920 × 1080. The colorX/Y pixels are on this grid.
constexpr int kNtuVideoWidth = 1920;
constexpr int kNtuVideoHeight = 1080;

std::string size_text(int w, int h) { return std::to_string(w) + " x " + std::to_string(h); }

// The colour camera for a video of w × h that shows the 1920 × 1080 image scaled: pixel
// centres map as (u + 0.5)·s − 0.5.
core::CameraModel scaled(core::CameraModel c, int w, int h) {
  const double s = static_cast<double>(w) / c.width;
  c.fx *= s;
  c.fy *= s;
  c.cx = (c.cx + 0.5) * s - 0.5;
  c.cy = (c.cy + 0.5) * s - 0.5;
  c.width = w;
  c.height = h;
  return c;
}

void clear_images(core::SensorFrame& frame) {
  frame.depth.width = frame.depth.height = 0;
  frame.depth.mm.clear();
  frame.body_index.width = frame.body_index.height = 0;
  frame.body_index.index.clear();
  frame.body_slot.clear();
}

class NtuSource final : public FrameSource {
 public:
  NtuSource(fs::path skeleton, NtuSkeletonFile file, fs::path video)
      : skeleton_(std::move(skeleton)), stream_(std::move(file.stream)), video_file_(std::move(video)) {
    const NtuCameras cameras = fit_ntu_cameras(file.pixels);
    info_.source = stream_.source;
    info_.nominal_fps = stream_.nominal_fps;
    info_.frame_count = static_cast<std::int64_t>(stream_.frames.size());
    info_.depth_camera = cameras.depth.camera;
    info_.colour_camera = cameras.colour.camera;
    info_.depth_fit = cameras.depth;
    info_.colour_fit = cameras.colour;
  }

  // Opens the video and checks it against the skeleton: frame count, size.
  Status open_video() {
    if (video_file_.empty()) return {};
    video_.release();
    std::error_code ec;
    if (!fs::is_regular_file(video_file_, ec)) {
      return make_error(video_file_.string(), ": no such video file (the colour video of ",
                        skeleton_.string(), ")");
    }
    if (!video_.open(video_file_.string(), cv::CAP_FFMPEG) || !video_.isOpened()) {
      return make_error(video_file_.string(),
                        ": cannot open the colour video (expected a video OpenCV's FFmpeg backend "
                        "reads, such as NTU's H.264 _rgb.avi)");
    }
    const int w = static_cast<int>(video_.get(cv::CAP_PROP_FRAME_WIDTH));
    const int h = static_cast<int>(video_.get(cv::CAP_PROP_FRAME_HEIGHT));
    if (w <= 0 || h <= 0 || static_cast<long>(w) * kNtuVideoHeight != static_cast<long>(h) * kNtuVideoWidth) {
      return make_error(video_file_.string(), ": colour video is ", size_text(w, h),
                        " (expected 1920 x 1080, or that scaled: the skeleton's colour pixels are "
                        "on the 1920 x 1080 grid)");
    }
    const auto frames = static_cast<std::int64_t>(std::llround(video_.get(cv::CAP_PROP_FRAME_COUNT)));
    if (frames != info_.frame_count) {
      return make_error(video_file_.string(), ": colour video has ", std::to_string(frames),
                        " frames, the skeleton ", skeleton_.string(), " ",
                        std::to_string(info_.frame_count),
                        " (expected the same: NTU's skeleton frame i is video frame i)");
    }
    if (!colour_sized_) {
      if (w != kNtuVideoWidth) info_.colour_camera = scaled(info_.colour_camera, w, h);
      colour_sized_ = true;
    }
    info_.has_colour = true;
    width_ = w;
    height_ = h;
    next_video_ = 0;
    return {};
  }

  const SourceInfo& info() const override { return info_; }
  std::optional<core::BodyStream> body_stream() const override { return stream_; }

  Result<bool> next(core::SensorFrame& frame) override {
    if (error_) return *error_;
    if (next_ >= stream_.frames.size()) return false;
    const std::size_t f = next_++;
    frame.index = static_cast<std::int64_t>(f);
    frame.bodies = stream_.frames[f];
    clear_images(frame);
    if (video_file_.empty()) {
      frame.colour.width = frame.colour.height = 0;
      frame.colour.rgb.clear();
      return true;
    }
    if (Status s = read_colour(static_cast<std::int64_t>(f), frame.colour); !s) {
      error_ = s.error();  // the video is out of step now: stay failed until rewind
      return s.error();
    }
    return true;
  }

  Status rewind() override {
    error_.reset();
    next_ = 0;
    if (video_file_.empty() || (video_.isOpened() && next_video_ == 0)) return {};
    return open_video();
  }

 private:
  Status read_colour(std::int64_t f, core::ColourImage& c) {
    return detail::guarded(video_file_, [&]() -> Status {
      if (!video_.isOpened()) {
        if (Status s = open_video(); !s) return s;
      }
      c.resize(width_, height_);
      cv::Mat dst(c.height, c.width, CV_8UC3, c.rgb.data());
      ++next_video_;
      if (!video_.read(dst) || dst.empty()) {
        return make_error(video_file_.string(), ": frame ", std::to_string(f),
                          " colour video ends early (got ", std::to_string(f), " frames, expected ",
                          std::to_string(info_.frame_count), ", the skeleton's)");
      }
      if (dst.data != c.rgb.data() || dst.type() != CV_8UC3) {
        return make_error(video_file_.string(), ": frame ", std::to_string(f),
                          " has the wrong size or type (got ", size_text(dst.cols, dst.rows),
                          ", expected ", size_text(width_, height_), ", 8-bit, 3 channels)");
      }
      cv::cvtColor(dst, dst, cv::COLOR_BGR2RGB);  // in place, no new buffer
      return {};
    });
  }

  fs::path skeleton_;
  core::BodyStream stream_;
  fs::path video_file_;
  SourceInfo info_;
  cv::VideoCapture video_;
  int width_ = 0, height_ = 0;
  bool colour_sized_ = false;
  std::size_t next_ = 0;
  std::int64_t next_video_ = 0;  // frames read from the open video
  std::optional<Error> error_;
};

}  // namespace

core::CameraModel ntu_default_colour_camera() {
  core::CameraModel c = core::kinect_v2_color();
  c.t_KD = Eigen::Vector3d(0.052, 0.0, 0.0);
  c.cx -= c.fx * 0.052 / 3.0;
  return c;
}

std::vector<CameraPoint> ntu_camera_points(std::span<const NtuJointPixels> pixels, NtuImage image) {
  std::vector<CameraPoint> out;
  out.reserve(pixels.size());
  for (const NtuJointPixels& p : pixels) {
    if (p.state == core::TrackingState::NotTracked) continue;
    out.push_back({p.p_D, image == NtuImage::Depth ? p.uv_depth : p.uv_colour});
  }
  return out;
}

NtuCameras fit_ntu_cameras(std::span<const NtuJointPixels> pixels) {
  NtuCameras out;
  CameraFitOptions depth_options;
  depth_options.fit_extrinsics = false;
  // Default options are valid and the fallbacks have image sizes: these cannot fail.
  out.depth = *fit_camera(ntu_camera_points(pixels, NtuImage::Depth), core::kinect_v2_depth(), depth_options);
  out.colour = *fit_camera(ntu_camera_points(pixels, NtuImage::Colour), ntu_default_colour_camera());
  return out;
}

fs::path find_ntu_video(const fs::path& skeleton) {
  std::error_code ec;
  fs::path video = skeleton;
  video.replace_filename(skeleton.stem().string() + "_rgb.avi");
  return fs::is_regular_file(video, ec) ? video : fs::path();
}

Result<std::unique_ptr<FrameSource>> open_ntu_with_video(const fs::path& skeleton, const fs::path& video) {
  Result<NtuSkeletonFile> file = read_ntu_skeleton_with_pixels(skeleton);
  if (!file) return file.error();
  return detail::guarded(video.empty() ? skeleton : video, [&]() -> Result<std::unique_ptr<FrameSource>> {
    auto source = std::make_unique<NtuSource>(skeleton, std::move(*file), video);
    if (Status s = source->open_video(); !s) return s.error();
    return std::unique_ptr<FrameSource>(std::move(source));
  });
}

Result<std::unique_ptr<FrameSource>> open_ntu(const fs::path& skeleton) {
  return open_ntu_with_video(skeleton, find_ntu_video(skeleton));
}

}  // namespace anatomirror::io
