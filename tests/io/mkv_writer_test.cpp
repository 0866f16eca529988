// The Azure Kinect writer (io/mkv_writer.hpp) against the reader (io/mkv.hpp): the calibration
// of camera models read back as the same models, recordings read back capture by capture, the
// body-tracking JSON read back as the same 25 joints, the depth padding, one test per error.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>

#include "anatomirror/core/camera.hpp"
#include "anatomirror/io/mkv.hpp"
#include "anatomirror/io/mkv_writer.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;

// Cameras as k4a_depth_camera / k4a_colour_camera give them: distortion, colour extrinsics.
core::CameraModel depth_camera(int w, int h) {
  core::CameraModel c;
  c.width = w;
  c.height = h;
  c.fx = 0.49 * 512 * w / 320.0;
  c.fy = 0.49 * 512 * w / 320.0;
  c.cx = 0.5 * w + 3.2;
  c.cy = 0.5 * h - 4.1;
  c.distortion.k1 = 0.55;
  c.distortion.k2 = -0.02;
  c.distortion.k4 = 0.89;
  c.distortion.p1 = 2e-5;
  c.distortion.p2 = -7e-5;
  c.distortion.codx = 0.01;
  c.distortion.max_radius = 1.74;
  return c;
}

core::CameraModel colour_camera() {
  core::CameraModel c;
  c.width = 1280;
  c.height = 720;
  c.fx = 612.0;
  c.fy = 611.5;
  c.cx = 641.3;
  c.cy = 365.9;
  c.distortion.k1 = 0.33;
  c.distortion.k2 = -2.49;
  c.distortion.p1 = -1.6e-4;
  c.distortion.p2 = 1.3e-4;
  c.distortion.max_radius = 1.7;
  c.R_KD = Eigen::AngleAxisd(0.086, Eigen::Vector3d::UnitX()).toRotationMatrix();
  c.t_KD = Eigen::Vector3d(0.032, -0.0022, 0.0039);
  return c;
}

void expect_same_camera(const core::CameraModel& a, const core::CameraModel& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_NEAR(a.fx, b.fx, 1e-9);
  EXPECT_NEAR(a.fy, b.fy, 1e-9);
  EXPECT_NEAR(a.cx, b.cx, 1e-9);
  EXPECT_NEAR(a.cy, b.cy, 1e-9);
  EXPECT_NEAR(a.distortion.k1, b.distortion.k1, 1e-12);
  EXPECT_NEAR(a.distortion.k2, b.distortion.k2, 1e-12);
  EXPECT_NEAR(a.distortion.k4, b.distortion.k4, 1e-12);
  EXPECT_NEAR(a.distortion.p1, b.distortion.p1, 1e-12);
  EXPECT_NEAR(a.distortion.p2, b.distortion.p2, 1e-12);
  EXPECT_NEAR(a.distortion.codx, b.distortion.codx, 1e-12);
  EXPECT_NEAR(a.distortion.max_radius, b.distortion.max_radius, 1e-12);
  EXPECT_LT((a.R_KD - b.R_KD).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((a.t_KD - b.t_KD).cwiseAbs().maxCoeff(), 1e-12);
  // And so they project alike.
  const Eigen::Vector3d p(0.3, -0.2, 2.1);
  const auto ua = a.project(p), ub = b.project(p);
  ASSERT_TRUE(ua && ub);
  EXPECT_LT((*ua - *ub).norm(), 1e-9);
}

TEST(K4aCalibrationJson, ReadsBackAsTheSameCameras) {
  for (K4aDepthMode mode : {K4aDepthMode::Nfov2x2Binned, K4aDepthMode::NfovUnbinned, K4aDepthMode::Wfov2x2Binned}) {
    const Eigen::Vector2i size = k4a_depth_size(mode);
    const core::CameraModel d = depth_camera(size.x(), size.y());
    const core::CameraModel c = colour_camera();
    Result<std::string> text = k4a_calibration_json(d, mode, c, K4aColourResolution::R720p);
    ASSERT_TRUE(text.ok()) << text.error().message;
    Result<K4aCalibration> cal = parse_k4a_calibration(*text, "written");
    ASSERT_TRUE(cal.ok()) << cal.error().message;
    Result<core::CameraModel> d2 = k4a_depth_camera(*cal, mode);
    Result<core::CameraModel> c2 = k4a_colour_camera(*cal, K4aColourResolution::R720p);
    ASSERT_TRUE(d2.ok() && c2.ok());
    SCOPED_TRACE(std::string(k4a_depth_mode_name(mode)));
    expect_same_camera(d, *d2);
    expect_same_camera(c, *c2);
  }
}

TEST(K4aDepthPadding, TheSmallestModeThatHoldsTheImage) {
  const auto kinect = k4a_depth_padding(512, 424);
  ASSERT_TRUE(kinect.has_value());
  EXPECT_EQ(kinect->mode, K4aDepthMode::Wfov2x2Binned);
  EXPECT_EQ(kinect->left, 0);
  EXPECT_EQ(kinect->top, 44);
  const auto small = k4a_depth_padding(320, 288);
  ASSERT_TRUE(small.has_value());
  EXPECT_EQ(small->mode, K4aDepthMode::Nfov2x2Binned);
  EXPECT_EQ(small->top, 0);
  EXPECT_FALSE(k4a_depth_padding(2000, 100).has_value());
  // The padded camera sees a point on the same pixel, moved by the padding.
  core::CameraModel c = core::kinect_v2_depth();
  const core::CameraModel p = padded_camera(c, *kinect);
  EXPECT_EQ(p.height, 512);
  const Eigen::Vector3d x(0.2, 0.4, 2.0);
  EXPECT_LT((*p.project(x) - *c.project(x) - Eigen::Vector2d(0, 44)).norm(), 1e-9);
}

MkvWriterOptions small_options() {
  MkvWriterOptions o;
  o.depth_mode = K4aDepthMode::Nfov2x2Binned;
  o.colour = K4aColourResolution::R720p;
  o.start_offset_us = 200000;
  o.calibration_json = *k4a_calibration_json(depth_camera(320, 288), o.depth_mode, colour_camera(), o.colour);
  return o;
}

MkvCapture capture(int k) {
  MkvCapture c;
  c.timestamp_us = 200000 + 33333 * k;
  c.depth.resize(320, 288);
  c.ir.resize(320, 288);
  for (std::size_t i = 0; i < c.depth.mm.size(); ++i) {
    c.depth.mm[i] = static_cast<std::uint16_t>(500 + (i * 7 + static_cast<std::size_t>(k)) % 3000);
    c.ir.mm[i] = static_cast<std::uint16_t>((i * 13) % 65536);
  }
  c.colour.resize(1280, 720);
  for (int v = 0; v < 720; ++v) {
    for (int u = 0; u < 1280; ++u) {
      std::uint8_t* px = &c.colour.rgb[(static_cast<std::size_t>(v) * 1280 + u) * 3];
      px[0] = static_cast<std::uint8_t>(u / 5);  // smooth, so the JPEG keeps it
      px[1] = static_cast<std::uint8_t>(v / 3);
      px[2] = static_cast<std::uint8_t>(40 * k);
    }
  }
  return c;
}

TEST(MkvWriter, ARecordingReadsBackCaptureByCapture) {
  const fs::path file = test::scratch_dir("mkv_writer") / "recording.mkv";
  const MkvWriterOptions o = small_options();
  {
    Result<MkvWriter> w = MkvWriter::open(file, o);
    ASSERT_TRUE(w.ok()) << w.error().message;
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(w->write(capture(k)).ok());
    EXPECT_FALSE(fs::exists(file));  // written under .partial until finish
    ASSERT_TRUE(w->finish().ok());
    EXPECT_EQ(w->captures_written(), 3);
  }
  ASSERT_TRUE(fs::exists(file));
  EXPECT_FALSE(fs::exists(file.string() + ".partial"));
  Result<MkvReader> r = MkvReader::open(file);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const MkvInfo& info = r->info();
  EXPECT_EQ(info.depth_mode, K4aDepthMode::Nfov2x2Binned);
  EXPECT_TRUE(info.has_depth && info.has_ir && info.has_colour);
  EXPECT_EQ(info.colour_format, "MJPG");
  EXPECT_EQ(info.colour_mode, "MJPG_720P");
  EXPECT_EQ(info.start_offset_us, 200000);
  EXPECT_EQ(info.serial, "virtual");
  EXPECT_DOUBLE_EQ(info.nominal_fps, 30.0);
  MkvCapture got;
  for (int k = 0; k < 3; ++k) {
    Result<bool> more = r->next(got);
    ASSERT_TRUE(more.ok()) << more.error().message;
    ASSERT_TRUE(*more);
    const MkvCapture want = capture(k);
    EXPECT_LE(std::abs(got.timestamp_us - want.timestamp_us), 500) << "capture " << k;  // ms block times
    EXPECT_EQ(got.depth.mm, want.depth.mm) << "capture " << k;
    EXPECT_EQ(got.ir.mm, want.ir.mm) << "capture " << k;
    ASSERT_EQ(got.colour.width, 1280);
    double err = 0;
    for (std::size_t i = 0; i < got.colour.rgb.size(); ++i) err += std::abs(got.colour.rgb[i] - want.colour.rgb[i]);
    EXPECT_LT(err / static_cast<double>(got.colour.rgb.size()), 3.0) << "capture " << k << ": mean colour error";
  }
  Result<bool> end = r->next(got);
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(*end);
}

TEST(MkvWriter, AnUnfinishedRecordingLeavesNothing) {
  const fs::path file = test::scratch_dir("mkv_writer") / "recording.mkv";
  {
    Result<MkvWriter> w = MkvWriter::open(file, small_options());
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE(w->write(capture(0)).ok());
  }
  EXPECT_FALSE(fs::exists(file));
  EXPECT_FALSE(fs::exists(file.string() + ".partial"));
}

TEST(K4abtJson, ReadsBackAsTheSame25Joints) {
  core::BodyStream s;
  s.source = "test";
  for (int f = 0; f < 3; ++f) {
    core::BodyFrame frame;
    frame.timestamp_us = 100000 + 33333 * f;
    if (f > 0) {
      core::Body b;
      b.id = 72057594037927937ull;
      for (int j = 0; j < core::kJointCount; ++j) {
        b.joints[j].p_D = Eigen::Vector3d(0.011 * j - 0.12, 0.9 - 0.07 * j + 0.001 * f, 2.4 + 0.003 * j);
        b.joints[j].state = core::TrackingState::Tracked;
      }
      b[core::JointId::ShoulderLeft].p_D.x() = -0.2;  // shoulders apart, as a person's
      b[core::JointId::ShoulderRight].p_D.x() = 0.2;
      frame.bodies = {b};
    }
    s.frames.push_back(frame);
  }
  const std::string text = k4abt_json(s);
  Result<core::BodyStream> back = parse_k4abt_json(text, "written.json");
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->frames.size(), 3u);
  EXPECT_TRUE(back->frames[0].bodies.empty());
  for (int f = 1; f < 3; ++f) {
    EXPECT_EQ(back->frames[f].timestamp_us, s.frames[f].timestamp_us);
    ASSERT_EQ(back->frames[f].bodies.size(), 1u);
    EXPECT_EQ(back->frames[f].bodies[0].id, 72057594037927937ull);
    for (int j = 0; j < core::kJointCount; ++j) {
      EXPECT_LT((back->frames[f].bodies[0].joints[j].p_D - s.frames[f].bodies[0].joints[j].p_D).norm(), 1e-9)
          << "frame " << f << " joint " << core::joint_name(core::joint_at(j));
    }
  }
}

// Errors, one per documented check.

TEST(MkvWriter, RejectsOptionsNamingTheField) {
  MkvWriterOptions o = small_options();
  o.depth_mode = K4aDepthMode::Off;
  o.colour = K4aColourResolution::Off;
  EXPECT_NE(o.validate().error().message.find("both Off"), std::string::npos);
  o = small_options();
  o.fps = 25;
  EXPECT_NE(o.validate().error().message.find("fps = 25"), std::string::npos);
  o = small_options();
  o.jpeg_quality = 0;
  EXPECT_NE(o.validate().error().message.find("jpeg_quality = 0"), std::string::npos);
  o = small_options();
  o.calibration_json = "{}";
  EXPECT_NE(o.validate().error().message.find("CalibrationInformation"), std::string::npos);
  o = small_options();
  o.depth_mode = K4aDepthMode::PassiveIr;
  EXPECT_NE(o.validate().error().message.find("PASSIVE_IR"), std::string::npos);
}

TEST(MkvWriter, RejectsAnImageOfTheWrongSizeNamingTheCapture) {
  const fs::path file = test::scratch_dir("mkv_writer") / "recording.mkv";
  Result<MkvWriter> w = MkvWriter::open(file, small_options());
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE(w->write(capture(0)).ok());
  MkvCapture c = capture(1);
  c.depth.resize(512, 512);
  Status s = w->write(c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("capture 1: depth image is 512 x 512 (expected 320 x 288"), std::string::npos)
      << s.error().message;
  c = capture(1);
  c.colour = {};
  s = w->write(c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("colour image is 0 x 0"), std::string::npos) << s.error().message;
}

TEST(MkvWriter, RejectsTimeGoingBackwards) {
  const fs::path file = test::scratch_dir("mkv_writer") / "recording.mkv";
  Result<MkvWriter> w = MkvWriter::open(file, small_options());
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE(w->write(capture(1)).ok());
  const Status s = w->write(capture(0));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("more than the last capture's"), std::string::npos) << s.error().message;
  MkvCapture early = capture(0);
  early.timestamp_us = 5;  // before the start offset
  EXPECT_FALSE(w->write(early).ok());
}

TEST(K4aCalibrationJson, RejectsACameraOfTheWrongSize) {
  Result<std::string> r =
      k4a_calibration_json(core::kinect_v2_depth(), K4aDepthMode::NfovUnbinned, colour_camera(), K4aColourResolution::R720p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("512 x 424 px (expected 640 x 576"), std::string::npos) << r.error().message;
  r = k4a_calibration_json(depth_camera(320, 288), K4aDepthMode::Nfov2x2Binned, colour_camera(),
                           K4aColourResolution::R1080p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("colour camera is 1280 x 720"), std::string::npos) << r.error().message;
  core::CameraModel moved = depth_camera(320, 288);
  moved.t_KD.x() = 0.01;
  r = k4a_calibration_json(moved, K4aDepthMode::Nfov2x2Binned, colour_camera(), K4aColourResolution::R720p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("extrinsics"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace anatomirror::io
