// Azure Kinect recordings (io/mkv.hpp): the lens model against the SDK's formulas, the
// per-mode cameras, the real device file in ../shared/data/azure_mkv, and every documented
// error on broken copies of it (made in the test: truncated, patched in place).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "anatomirror/core/camera.hpp"
#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/io/mkv.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using Eigen::Vector2d;
using Eigen::Vector3d;

fs::path mkv_dir() { return test::shared_data() / "azure_mkv"; }
fs::path real_mkv() { return mkv_dir() / "recording.mkv"; }

// ---------------------------------------------------------------------------------------
// The SDK's formulas, written out again independently in its own axes (Azure pixel u_A, +y down)
// as the oracle: transformation_project_internal (Brown–Conrady) and the mode scaling.

struct SdkCamera {
  double cx, cy, fx, fy, k1, k2, k3, k4, k5, k6, codx, cody, p1, p2, radius;
};

SdkCamera sdk_mode_camera(const K4aCameraCalibration& c, int binned_w, int binned_h, int crop_x, int crop_y) {
  return {c.cx * binned_w - crop_x - 0.5, c.cy * binned_h - crop_y - 0.5, c.fx * binned_w, c.fy * binned_h,
          c.k1, c.k2, c.k3, c.k4, c.k5, c.k6, c.codx, c.cody, c.p1, c.p2, c.metric_radius};
}

std::optional<Vector2d> sdk_project(const SdkCamera& k, const Vector3d& p) {
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double xp = x - k.codx, yp = y - k.cody;
  const double xp2 = xp * xp, yp2 = yp * yp, xyp = xp * yp, rs = xp2 + yp2;
  if (rs > k.radius * k.radius) return std::nullopt;
  const double rss = rs * rs, rsc = rss * rs;
  const double a = 1 + k.k1 * rs + k.k2 * rss + k.k3 * rsc;
  const double b = 1 + k.k4 * rs + k.k5 * rss + k.k6 * rsc;
  const double d = a / b;
  double xd = xp * d, yd = yp * d;
  xd += (rs + 2 * xp2) * k.p2 + 2 * xyp * k.p1;
  yd += (rs + 2 * yp2) * k.p1 + 2 * xyp * k.p2;
  return Vector2d((xd + k.codx) * k.fx + k.cx, (yd + k.cody) * k.fy + k.cy);
}

Vector3d azure_of(const Vector3d& p_D) { return Vector3d(-p_D.x(), -p_D.y(), p_D.z()); }

K4aCalibration real_calibration() {
  Result<K4aCalibration> c = read_k4a_calibration(mkv_dir() / "calibration.json");
  EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.error().message);
  return c.ok() ? *c : K4aCalibration{};
}

// A synthetic calibration with strong tangential terms and an off-centre distortion centre, so
// a sign error in the mirroring shows.
K4aCalibration synthetic_calibration() {
  K4aCalibration c;
  c.depth = {1024, 1024, 0.51, 0.52, 0.49, 0.50, 0.4, -0.05, 0.01, 0.7, 0.05, -0.01, 0.02, -0.015, 0.003, -0.002, 1.7,
             Eigen::Matrix3d::Identity(), Vector3d::Zero()};
  c.colour = {4096, 3072, 0.49, 0.51, 0.48, 0.64, 0.33, -2.4, 1.4, 0.2, -2.3, 1.3, -0.01, 0.02, -0.0013, 0.0016, 1.7,
              Eigen::AngleAxisd(0.09, Vector3d::UnitX()).toRotationMatrix() *
                  Eigen::AngleAxisd(-0.01, Vector3d::UnitY()).toRotationMatrix(),
              Vector3d(-0.032, -0.0022, 0.0039)};
  return c;
}

TEST(Distortion, DefaultIsTheIdentityAndThePinholeIsUnchanged) {
  core::CameraModel cam = core::kinect_v2_depth();
  EXPECT_TRUE(cam.distortion.is_identity());
  const Vector3d p(0.3, -0.2, 2.0);
  const auto uv = cam.project(p);
  ASSERT_TRUE(uv);
  EXPECT_EQ(uv->x(), cam.fx * p.x() / p.z() + cam.cx);
  EXPECT_EQ(uv->y(), -cam.fy * p.y() / p.z() + cam.cy);
  EXPECT_TRUE(cam.unproject(*uv, 2.0).isApprox(p, 1e-12));
}

TEST(Distortion, MirroredDepthCameraMatchesTheSdkProjectionInEveryMode) {
  const K4aCalibration cal = synthetic_calibration();
  struct Mode {
    K4aDepthMode mode;
    int bw, bh, cx, cy, w, h;
  };
  for (const Mode m : {Mode{K4aDepthMode::NfovUnbinned, 1024, 1024, 192, 180, 640, 576},
                       Mode{K4aDepthMode::Nfov2x2Binned, 512, 512, 96, 90, 320, 288},
                       Mode{K4aDepthMode::WfovUnbinned, 1024, 1024, 0, 0, 1024, 1024},
                       Mode{K4aDepthMode::Wfov2x2Binned, 512, 512, 0, 0, 512, 512},
                       Mode{K4aDepthMode::PassiveIr, 1024, 1024, 0, 0, 1024, 1024}}) {
    const Result<core::CameraModel> cam = k4a_depth_camera(cal, m.mode);
    ASSERT_TRUE(cam.ok());
    EXPECT_EQ(cam->width, m.w);
    EXPECT_EQ(cam->height, m.h);
    const SdkCamera sdk = sdk_mode_camera(cal.depth, m.bw, m.bh, m.cx, m.cy);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> xy(-1.2, 1.2), z(0.5, 4.0);
    int compared = 0;
    for (int i = 0; i < 500; ++i) {
      const double depth = z(rng);
      const Vector3d p_D(xy(rng) * depth, xy(rng) * depth, depth);
      const auto want_A = sdk_project(sdk, azure_of(p_D));
      const auto got = cam->project(p_D);
      ASSERT_EQ(static_cast<bool>(want_A), static_cast<bool>(got)) << "point " << p_D.transpose();
      if (!got) continue;
      // The project's pixel is the Azure pixel mirrored: u = W − 1 − u_A.
      EXPECT_NEAR(got->x(), (m.w - 1) - want_A->x(), 1e-9);
      EXPECT_NEAR(got->y(), want_A->y(), 1e-9);
      ++compared;
    }
    EXPECT_GT(compared, 300);
  }
}

TEST(Distortion, UnprojectInvertsProjectOverTheRealDepthImage) {
  ANATOMIRROR_REQUIRE_DATA(mkv_dir() / "calibration.json");
  const Result<core::CameraModel> cam = k4a_depth_camera(real_calibration(), K4aDepthMode::NfovUnbinned);
  ASSERT_TRUE(cam.ok());
  int inverted = 0;
  for (int v = 0; v < cam->height; v += 36) {
    for (int u = 0; u < cam->width; u += 40) {
      const auto p = cam->try_unproject(Vector2d(u, v), 1.5);
      if (!p) continue;
      ++inverted;
      EXPECT_NEAR(p->z(), 1.5, 1e-12);
      const auto uv = cam->project(*p);
      ASSERT_TRUE(uv);
      EXPECT_NEAR(uv->x(), u, 1e-3);
      EXPECT_NEAR(uv->y(), v, 1e-3);
    }
  }
  EXPECT_GT(inverted, 200);  // of 256: the NFOV image's corners lie outside the lens model
}

TEST(Distortion, DepthToColourIsTheSdks2dTo2d) {
  const K4aCalibration cal = synthetic_calibration();
  const Result<core::CameraModel> D = k4a_depth_camera(cal, K4aDepthMode::NfovUnbinned);
  const Result<core::CameraModel> C = k4a_colour_camera(cal, K4aColourResolution::R720p);
  ASSERT_TRUE(D.ok() && C.ok());
  const SdkCamera sdk_d = sdk_mode_camera(cal.depth, 1024, 1024, 192, 180);
  const SdkCamera sdk_c = sdk_mode_camera(cal.colour, 1280, 960, 0, 120);
  int mapped = 0;
  for (int v = 40; v < 576; v += 50) {
    for (int u = 40; u < 640; u += 50) {
      const double z = 1.0 + 0.002 * u;
      const auto uv_C = core::depth_to_color(*D, *C, Vector2d(u, v), z);
      if (!uv_C) continue;
      // The oracle: the point the depth pixel sees (found with the model under test, then
      // checked to project back onto the SDK's depth pixel), moved by the raw extrinsics and
      // projected with the SDK's colour formula, all in Azure axes.
      const Vector3d p_D = D->unproject(Vector2d(u, v), z);
      const auto back_A = sdk_project(sdk_d, azure_of(p_D));
      ASSERT_TRUE(back_A);
      EXPECT_NEAR((639 - back_A->x()), u, 1e-6);
      EXPECT_NEAR(back_A->y(), v, 1e-6);
      const Vector3d p_C = cal.colour.R * azure_of(p_D) + cal.colour.t_m;
      const auto want = sdk_project(sdk_c, p_C);
      ASSERT_TRUE(want);
      EXPECT_NEAR(uv_C->x(), 1279 - want->x(), 1e-6);
      EXPECT_NEAR(uv_C->y(), want->y(), 1e-6);
      ++mapped;
    }
  }
  EXPECT_GT(mapped, 100);
}

TEST(Calibration, LegacySixteenByNineColourIsBroughtToFourByThree) {
  K4aCalibration four_three = synthetic_calibration();
  K4aCalibration legacy = four_three;
  legacy.colour.sensor_width = 4096;
  legacy.colour.sensor_height = 2304;
  legacy.colour.cy = (four_three.colour.cy * 3072 - 384) / 2304;
  legacy.colour.fy = four_three.colour.fy * 3072 / 2304;
  const auto a = k4a_colour_camera(four_three, K4aColourResolution::R1080p);
  const auto b = k4a_colour_camera(legacy, K4aColourResolution::R1080p);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR(a->cy, b->cy, 1e-9);
  EXPECT_NEAR(a->fy, b->fy, 1e-9);
  EXPECT_NEAR(a->cx, b->cx, 1e-9);
}

// ---------------------------------------------------------------------------------------
// The calibration JSON's errors, one per documented check.

std::string real_calibration_text() { return test::read_bytes(mkv_dir() / "calibration.json"); }

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

void expect_calibration_error(const std::string& text, const std::string& needle) {
  const Result<K4aCalibration> c = parse_k4a_calibration(text, "cal.json");
  ASSERT_FALSE(c.ok()) << "expected an error containing: " << needle;
  EXPECT_NE(c.error().message.find("cal.json"), std::string::npos) << c.error().message;
  EXPECT_NE(c.error().message.find(needle), std::string::npos) << c.error().message;
}

TEST(Calibration, RealFileAndAttachmentAgree) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  const K4aCalibration file = real_calibration();
  Result<MkvReader> r = MkvReader::open(real_mkv());
  ASSERT_TRUE(r.ok()) << r.error().message;
  const K4aCalibration& att = r->info().calibration;
  EXPECT_NEAR(att.depth.fx, file.depth.fx, 1e-12);
  EXPECT_NEAR(att.colour.p1, file.colour.p1, 1e-12);
  EXPECT_TRUE(att.colour.R.isApprox(file.colour.R, 1e-12));
  // The file's numbers (README): depth fx 0.4927808940410614 of 1024, colour t −32.08 mm in x.
  EXPECT_NEAR(file.depth.fx, 0.4927808940410614, 1e-15);
  EXPECT_NEAR(file.colour.t_m.x(), -0.032083429396152496, 1e-15);
  EXPECT_NEAR(file.colour.p2, -0.00012944525224156678, 1e-15);  // ModelParameters[12] is p2
  EXPECT_NEAR(file.colour.metric_radius, 1.7, 1e-12);           // 0 in the file: the SDK's default
}

TEST(Calibration, BadJsonIsAnErrorNamingTheFile) {
  ANATOMIRROR_REQUIRE_DATA(mkv_dir() / "calibration.json");
  const std::string good = real_calibration_text();
  expect_calibration_error("{", "not valid calibration JSON");
  expect_calibration_error("[]", "not a JSON object");
  expect_calibration_error("{}", "CalibrationInformation is missing");
  expect_calibration_error(replaced(good, "\"CALIBRATION_CameraLocationD0\"", "\"CALIBRATION_CameraLocationXX\""),
                           "no depth camera");
  expect_calibration_error(replaced(good, "\"CALIBRATION_CameraLocationPV0\"", "\"CALIBRATION_CameraLocationXXX\""),
                           "no colour camera");
  expect_calibration_error(replaced(good, "\"ModelParameterCount\": 14", "\"ModelParameterCount\": 13"),
                           "ModelParameterCount");
  expect_calibration_error(replaced(good, "CALIBRATION_LensDistortionModelBrownConrady",
                                    "CALIBRATION_LensDistortionModelTheta"),
                           "ModelType is not supported");
  expect_calibration_error(replaced(good, "0.51296979188919067", "1e999"), "number overflow");
  expect_calibration_error(replaced(good, "0.4927808940410614", "-0.4927808940410614"), "focal length");
  expect_calibration_error(replaced(good, "0.99999922513961792", "1.5"), "not a rotation");
  expect_calibration_error(replaced(good, "-0.032083429396152496", "-32.083429396152496"), "too far");
  expect_calibration_error(replaced(good, "\"SensorHeight\": 1024", "\"SensorHeight\": 1000"), "sensor size");
  expect_calibration_error(replaced(good, "\"MetricRadius\": 1.7399997711181641", "\"MetricRadius\": \"big\""),
                           "MetricRadius is not a number");
  expect_calibration_error(std::string(300, '[') + std::string(300, ']'), "deep");
}

// ---------------------------------------------------------------------------------------
// The real device file.

TEST(MkvReader, ReadsTheRealRecording) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  Result<MkvReader> r = MkvReader::open(real_mkv());
  ASSERT_TRUE(r.ok()) << r.error().message;
  const MkvInfo& m = r->info();
  EXPECT_EQ(m.depth_mode, K4aDepthMode::NfovUnbinned);
  EXPECT_EQ(m.colour_mode, "MJPG_720P");
  EXPECT_EQ(m.colour_format, "MJPG");
  EXPECT_TRUE(m.has_colour && m.has_depth && m.has_ir);
  EXPECT_EQ(m.start_offset_us, 336277);
  EXPECT_EQ(m.serial, "001514394512");
  MkvCapture c;
  Result<bool> got = r->next(c);
  ASSERT_TRUE(got.ok()) << got.error().message;
  ASSERT_TRUE(*got);
  EXPECT_EQ(c.timestamp_us, 463945 + 336277);  // block time + K4A_START_OFFSET_NS
  EXPECT_EQ(c.colour.width, 1280);
  EXPECT_EQ(c.colour.height, 720);
  ASSERT_EQ(c.depth.width, 640);
  ASSERT_EQ(c.depth.height, 576);
  EXPECT_EQ(c.ir.width, 640);
  // README: depth values 165–3690 mm when read big-endian.
  std::uint16_t lo = 65535, hi = 0;
  for (std::uint16_t d : c.depth.mm) {
    if (d > 0) lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  EXPECT_EQ(lo, 165);
  EXPECT_EQ(hi, 3690);
  got = r->next(c);
  ASSERT_TRUE(got.ok());
  EXPECT_FALSE(*got);
  ASSERT_TRUE(r->rewind().ok());
  got = r->next(c, false);
  ASSERT_TRUE(got.ok() && *got);
  EXPECT_TRUE(c.depth.empty());  // timestamps only
}

TEST(MkvReader, DepthAndColourLineUpThroughTheCalibration) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  // Depth edges (the mug against the wall, > 150 mm steps) mapped into the colour image land on
  // colour edges: the colour gradient there is much stronger than 25 px beside them, where a
  // mirroring or extrinsics mistake would put them.
  Result<std::unique_ptr<FrameSource>> s = open_source(real_mkv());
  ASSERT_TRUE(s.ok()) << s.error().message;
  core::SensorFrame f;
  ASSERT_TRUE((*s)->next(f).ok());
  const core::CameraModel& D = (*s)->info().depth_camera;
  const core::CameraModel& C = (*s)->info().colour_camera;
  const auto luma = [&](int u, int v) {
    const std::size_t i = (static_cast<std::size_t>(v) * f.colour.width + static_cast<std::size_t>(u)) * 3;
    return (f.colour.rgb[i] + f.colour.rgb[i + 1] + f.colour.rgb[i + 2]) / 3.0;
  };
  const auto gradient = [&](double x, double y) -> std::optional<double> {
    const int u = static_cast<int>(std::lround(x)), v = static_cast<int>(std::lround(y));
    if (u < 2 || v < 2 || u + 2 >= f.colour.width || v + 2 >= f.colour.height) return std::nullopt;
    return std::hypot(luma(u + 2, v) - luma(u - 2, v), luma(u, v + 2) - luma(u, v - 2));
  };
  double on = 0, beside = 0;
  int n = 0;
  for (int v = 4; v + 4 < f.depth.height; ++v) {
    for (int u = 4; u + 4 < f.depth.width; ++u) {
      // The near side of a step: this pixel, and 4 px on one side a pixel > 150 mm farther.
      const int a = f.depth.at(u - 4, v), b = f.depth.at(u + 4, v), here = f.depth.at(u, v);
      if (here == 0 || !((a > here + 150) || (b > here + 150))) continue;
      const auto uv = core::depth_to_color(D, C, Vector2d(u, v), here * 1e-3);
      if (!uv) continue;
      const auto g = gradient(uv->x(), uv->y());
      const auto g1 = gradient(uv->x() + 25, uv->y()), g2 = gradient(uv->x() - 25, uv->y());
      if (!g || !g1 || !g2) continue;
      on += *g;
      beside += 0.5 * (*g1 + *g2);
      ++n;
    }
  }
  ASSERT_GT(n, 100);
  EXPECT_GT(on / beside, 1.5) << "mean gradient on the mapped depth edges " << on / n << ", 25 px beside " << beside / n
                              << " (" << n << " edge pixels)";
  std::printf("depth edges mapped into colour: gradient %.1f on, %.1f 25 px beside (%d edge pixels)\n", on / n, beside / n, n);
}

TEST(MkvSource, TheRealRecordingIsAFrameSource) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  Result<std::unique_ptr<FrameSource>> s = open_source(real_mkv());
  ASSERT_TRUE(s.ok()) << s.error().message;
  const SourceInfo& info = (*s)->info();
  EXPECT_EQ(info.frame_count, 1);
  EXPECT_TRUE(info.has_depth && info.has_colour);
  // No body index in the file: the source estimates it from depth (io/depth_silhouette.hpp).
  EXPECT_TRUE(info.has_body_index);
  EXPECT_TRUE(info.body_index_from_depth);
  EXPECT_EQ(info.depth_camera.width, 640);
  EXPECT_EQ(info.colour_camera.width, 1280);
  EXPECT_FALSE(info.colour_camera.distortion.is_identity());
  core::SensorFrame f;
  Result<bool> got = (*s)->next(f);
  ASSERT_TRUE(got.ok() && *got);
  EXPECT_EQ(f.depth.width, 640);
  EXPECT_EQ(f.colour.width, 1280);
  // Nobody in the real file: an image of no body.
  ASSERT_EQ(f.body_index.width, 640);
  EXPECT_EQ(std::count(f.body_index.index.begin(), f.body_index.index.end(), core::BodyIndexImage::kNoBody),
            640 * 576);
  EXPECT_TRUE(f.body_slot.empty());
  EXPECT_TRUE(f.bodies.bodies.empty());
  EXPECT_EQ(f.bodies.timestamp_us, 800222);
  got = (*s)->next(f);
  ASSERT_TRUE(got.ok());
  EXPECT_FALSE(*got);
}

// ---------------------------------------------------------------------------------------
// Broken copies of the real file.

fs::path write_copy(const std::string& bytes, const std::string& name) {
  const fs::path p = test::scratch_dir("mkv") / name;
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

std::string patched(std::string bytes, const std::string& from, const std::string& to) {
  EXPECT_EQ(from.size(), to.size());
  std::size_t at = 0;
  int n = 0;
  while ((at = bytes.find(from, at)) != std::string::npos) {
    bytes.replace(at, from.size(), to);
    at += to.size();
    ++n;
  }
  EXPECT_GT(n, 0) << from;
  return bytes;
}

// Opening and reading every capture of `file` must fail with a message naming it and `needle`.
void expect_mkv_error(const fs::path& file, const std::string& needle) {
  std::string message;
  Result<std::unique_ptr<FrameSource>> s = open_source(file);
  if (!s.ok()) {
    message = s.error().message;
  } else {
    core::SensorFrame f;
    while (true) {
      Result<bool> got = (*s)->next(f);
      if (!got.ok()) {
        message = got.error().message;
        break;
      }
      if (!*got) break;
    }
  }
  ASSERT_FALSE(message.empty()) << file << ": expected an error containing: " << needle;
  EXPECT_NE(message.find(file.string()), std::string::npos) << message;
  EXPECT_NE(message.find(needle), std::string::npos) << message;
}

TEST(MkvErrors, TruncatedFilesAreErrorsNeverCrashes) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  const std::string bytes = test::read_bytes(real_mkv());
  for (std::size_t n : {std::size_t{0}, std::size_t{40}, std::size_t{1000}, std::size_t{5000}, std::size_t{100000},
                        std::size_t{300000}, std::size_t{1000000}, bytes.size() - 1000, bytes.size() - 1}) {
    SCOPED_TRACE(n);
    const fs::path f = write_copy(bytes.substr(0, n), "cut_" + std::to_string(n) + ".mkv");
    std::string message;
    Result<std::unique_ptr<FrameSource>> s = open_source(f);
    if (s.ok()) {
      core::SensorFrame frame;
      for (Result<bool> got = (*s)->next(frame);; got = (*s)->next(frame)) {
        if (!got.ok()) {
          message = got.error().message;
          break;
        }
        if (!*got) break;
      }
    } else {
      message = s.error().message;
    }
    EXPECT_FALSE(message.empty()) << "a truncated file read as complete";
    EXPECT_NE(message.find(f.string()), std::string::npos) << message;
  }
}

TEST(MkvErrors, NotMatroska) {
  const fs::path f = write_copy("timestamp;body_idx\n1;2\n", "text.mkv");
  expect_mkv_error(f, "not a readable Matroska recording");
  expect_mkv_error(test::scratch_dir("mkv") / "absent.mkv", "no such file");
}

TEST(MkvErrors, CorruptClusterIsAnError) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  std::string bytes = test::read_bytes(real_mkv());
  // The JPEG's end marker and tail overwritten: the colour image is cut short.
  // The colour block ends before the DEPTH block (at byte 224671, libavformat's packet position).
  const std::size_t jpeg_end = bytes.rfind("\xFF\xD9", 224671) + 2;
  ASSERT_GT(jpeg_end, 200000u);
  std::fill(bytes.begin() + static_cast<std::ptrdiff_t>(jpeg_end - 64), bytes.begin() + static_cast<std::ptrdiff_t>(jpeg_end), '\0');
  expect_mkv_error(write_copy(bytes, "jpeg_cut.mkv"), "JPEG without its end marker");
}

TEST(MkvErrors, MissingTracks) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  std::string bytes = test::read_bytes(real_mkv());
  // The TrackName elements (ID 0x536E, then the size): COLOR, DEPTH, IR.
  bytes = patched(bytes, "\x53\x6e\x85" "COLOR", "\x53\x6e\x85" "CXLXR");
  bytes = patched(bytes, "\x53\x6e\x85" "DEPTH", "\x53\x6e\x85" "DXPTX");
  bytes = patched(bytes, "\x53\x6e\x82" "IR", "\x53\x6e\x82" "XX");
  expect_mkv_error(write_copy(bytes, "no_tracks.mkv"), "no COLOR, DEPTH or IR track");
  // Without DEPTH alone the recording still reads, with no depth.
  const fs::path colour_ir = write_copy(patched(test::read_bytes(real_mkv()), "\x53\x6e\x85" "DEPTH", "\x53\x6e\x85" "DXPTX"), "no_depth.mkv");
  Result<std::unique_ptr<FrameSource>> s = open_source(colour_ir);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_FALSE((*s)->info().has_depth);
  EXPECT_TRUE((*s)->info().has_colour);
}

TEST(MkvErrors, MissingOrMalformedCalibration) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  const std::string bytes = test::read_bytes(real_mkv());
  std::string none = patched(bytes, "K4A_CALIBRATION_FILE", "K4A_CALIBRATION_FILX");
  none = patched(none, "calibration.json", "calibratiox.json");
  expect_mkv_error(write_copy(none, "no_calibration.mkv"), "no calibration.json attachment");
  expect_mkv_error(write_copy(patched(bytes, "\"ModelParameterCount\":14", "\"ModelParameterCount\":15"), "bad_count.mkv"),
                   "calibration.json attachment: Cameras[0]");
  expect_mkv_error(write_copy(patched(bytes, "{\"CalibrationInformation\"", "[\"CalibrationInformation\""), "bad_json.mkv"),
                   "not valid calibration JSON");
}

TEST(MkvErrors, UnknownDepthMode) {
  ANATOMIRROR_REQUIRE_DATA(real_mkv());
  expect_mkv_error(write_copy(patched(test::read_bytes(real_mkv()), "NFOV_UNBINNED", "NFOV_UNBINNEX"), "mode.mkv"),
                   "K4A_DEPTH_MODE is not a depth mode");
  expect_mkv_error(write_copy(patched(test::read_bytes(real_mkv()), "NFOV_UNBINNED", "WFOV_UNBINNED"), "size.mkv"),
                   "does not match K4A_DEPTH_MODE");
}

TEST(MkvErrors, BodiesOnlyWithAnMkv) {
  const Result<std::unique_ptr<FrameSource>> s = open_source("take.skeleton", "bodies.json");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("only read with an Azure Kinect .mkv"), std::string::npos) << s.error().message;
}

}  // namespace
}  // namespace anatomirror::io
