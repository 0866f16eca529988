#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "anatomirror/core/camera.hpp"
#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/io/ntu.hpp"
#include "anatomirror/io/readers.hpp"
#include "io/io_fixtures.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using core::JointId;
using core::TrackingState;
using test::expect_error;
using test::ntu_text;
using test::replace_line;
using test::write_text;

fs::path ntu_dir() { return test::shared_data() / "ntu_skeleton"; }

struct NtuFile {
  const char* name;
  int frames;
  int bodies;  // in every frame
  bool crlf;
};

// The table in ../shared/data/ntu_skeleton/README.md.
const std::vector<NtuFile>& ntu_files() {
  static const std::vector<NtuFile> files = {
      {"S001C001P001R001A001.skeleton", 103, 1, false},
      {"S001C001P001R001A011.skeleton", 82, 1, true},
      {"S004C002P003R001A017.skeleton", 124, 1, true},
      {"S001C001P001R001A050.skeleton", 74, 2, false},
      {"S017C003P020R002A054.skeleton", 42, 2, false},
      {"S017C003P020R002A056.skeleton", 80, 2, false},
      {"S017C003P020R002A057.skeleton", 76, 2, false},
      {"S001C003P008R002A058.skeleton", 70, 2, true},
      {"S001C001P002R001A008.skeleton", 65, 1, false},
      {"S001C001P008R001A024.skeleton", 56, 1, false},
  };
  return files;
}

// The raw numbers of every joint line of a real file, read independently of the reader
// (whitespace tokens in file order), to cross-check it.
struct RawJoint {
  double x, y, z, depth_x, depth_y, colour_x, colour_y;
  int state;
};
std::vector<RawJoint> raw_joints(const fs::path& file) {
  std::istringstream in(test::read_text(file));
  std::vector<RawJoint> out;
  long frames = 0;
  in >> frames;
  for (long f = 0; f < frames; ++f) {
    int bodies = 0;
    in >> bodies;
    for (int b = 0; b < bodies; ++b) {
      std::string skip;
      for (int i = 0; i < 10; ++i) in >> skip;
      int joints = 0;
      in >> joints;
      for (int j = 0; j < joints; ++j) {
        RawJoint r{};
        double ignored = 0;
        in >> r.x >> r.y >> r.z >> r.depth_x >> r.depth_y >> r.colour_x >> r.colour_y;
        for (int i = 0; i < 4; ++i) in >> ignored;
        in >> r.state;
        out.push_back(r);
      }
    }
  }
  return out;
}

TEST(NtuSkeleton, EverySharedFileParsesWithItsFrameAndBodyCounts) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  for (const NtuFile& f : ntu_files()) {
    SCOPED_TRACE(f.name);
    const fs::path path = ntu_dir() / f.name;
    ASSERT_EQ(test::read_text(path).find("\r\n") != std::string::npos, f.crlf)
        << "line ends as in README";
    const Result<core::BodyStream> s = read_ntu_skeleton(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_EQ(static_cast<int>(s->frames.size()), f.frames);
    EXPECT_DOUBLE_EQ(s->nominal_fps, 30.0);
    EXPECT_NE(s->source.find(f.name), std::string::npos);
    std::set<std::uint64_t> ids;
    for (std::size_t i = 0; i < s->frames.size(); ++i) {
      const core::BodyFrame& frame = s->frames[i];
      ASSERT_EQ(static_cast<int>(frame.bodies.size()), f.bodies) << "frame " << i;
      EXPECT_EQ(frame.timestamp_us, std::llround(static_cast<double>(i) * 1e6 / 30.0));
      for (const core::Body& b : frame.bodies) {
        ids.insert(b.id);
        // Head above SpineBase in these upright recordings.
        EXPECT_GT(b[JointId::Head].p_D.y(), b[JointId::SpineBase].p_D.y());
      }
    }
    // The same people throughout: one tracking id per body.
    EXPECT_EQ(static_cast<int>(ids.size()), f.bodies);
  }
}

TEST(NtuSkeleton, TwoBodyFileKeepsBothTrackingIds) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  const Result<core::BodyStream> s = read_ntu_skeleton(ntu_dir() / "S001C001P001R001A050.skeleton");
  ASSERT_TRUE(s.ok()) << s.error().message;
  for (const core::BodyFrame& f : s->frames) {
    ASSERT_EQ(f.bodies.size(), 2u);
    // In file order, which is not id order.
    EXPECT_EQ(f.bodies[0].id, 72057594037932185ULL);
    EXPECT_EQ(f.bodies[1].id, 72057594037932127ULL);
  }
}

TEST(NtuSkeleton, SpotCheckedValuesAndQuaternionOrder) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  const Result<core::BodyStream> s = read_ntu_skeleton(ntu_dir() / "S001C001P001R001A001.skeleton");
  ASSERT_TRUE(s.ok()) << s.error().message;
  // Line 5: 0.2181153 0.1725972 3.785547 277.419 191.8218 1036.233 519.1677
  //         -0.2059419 0.05349901 0.9692109 -0.1239193 2
  const core::Joint& base = s->frames[0].bodies[0][JointId::SpineBase];
  EXPECT_EQ(base.p_D, Eigen::Vector3d(0.2181153, 0.1725972, 3.785547));
  EXPECT_NEAR(base.q_DJ.w(), -0.2059419, 1e-6);
  EXPECT_NEAR(base.q_DJ.x(), 0.05349901, 1e-6);
  EXPECT_NEAR(base.q_DJ.y(), 0.9692109, 1e-6);
  EXPECT_NEAR(base.q_DJ.z(), -0.1239193, 1e-6);
  EXPECT_EQ(base.state, TrackingState::Tracked);
  EXPECT_EQ(s->frames[0].bodies[0].id, 72057594037931101ULL);
}

TEST(NtuSkeleton, LeafOrientationsAreIdentity) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  const Result<core::BodyStream> s = read_ntu_skeleton(ntu_dir() / "S001C003P008R002A058.skeleton");
  ASSERT_TRUE(s.ok()) << s.error().message;
  for (const core::BodyFrame& f : s->frames) {
    for (const core::Body& b : f.bodies) {
      for (JointId leaf :
           {JointId::Head, JointId::FootLeft, JointId::FootRight, JointId::HandTipLeft,
            JointId::ThumbLeft, JointId::HandTipRight, JointId::ThumbRight}) {
        EXPECT_EQ(b[leaf].q_DJ.coeffs(), Eigen::Quaterniond::Identity().coeffs());
      }
      EXPECT_NEAR(b[JointId::SpineBase].q_DJ.norm(), 1.0, 1e-12);
    }
  }
}

// The depth pixels the SDK wrote agree with the library's depth camera model: the README's
// least-squares fit has residuals up to 5.5 px.
TEST(NtuSkeleton, DepthPixelsAgreeWithTheKinectV2DepthModel) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  const core::CameraModel depth = core::kinect_v2_depth();
  int checked = 0;
  for (const NtuFile& f : ntu_files()) {
    SCOPED_TRACE(f.name);
    const fs::path path = ntu_dir() / f.name;
    const Result<core::BodyStream> s = read_ntu_skeleton(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    const std::vector<RawJoint> raw = raw_joints(path);
    std::size_t k = 0;
    for (const core::BodyFrame& frame : s->frames) {
      for (const core::Body& b : frame.bodies) {
        for (const core::Joint& j : b.joints) {
          ASSERT_LT(k, raw.size());
          const RawJoint& r = raw[k++];
          ASSERT_EQ(j.p_D, Eigen::Vector3d(r.x, r.y, r.z));
          ASSERT_EQ(static_cast<int>(j.state), r.state);
          if (j.state != TrackingState::Tracked) continue;
          const auto uv = depth.project(j.p_D);
          ASSERT_TRUE(uv);
          EXPECT_LT((*uv - Eigen::Vector2d(r.depth_x, r.depth_y)).norm(), 6.0);
          ++checked;
        }
      }
    }
    EXPECT_EQ(k, raw.size());
  }
  EXPECT_GT(checked, 20000);
}

TEST(NtuSkeleton, LfAndCrlfGiveTheSameStream) {
  const fs::path dir = test::scratch_dir("ntu_eol");
  const auto lf = read_ntu_skeleton(write_text(dir / "lf.skeleton", ntu_text({1, 2})));
  const auto crlf = read_ntu_skeleton(write_text(dir / "crlf.skeleton", ntu_text({1, 2}, "\r\n")));
  ASSERT_TRUE(lf.ok()) << lf.error().message;
  ASSERT_TRUE(crlf.ok()) << crlf.error().message;
  ASSERT_EQ(lf->frames.size(), crlf->frames.size());
  for (std::size_t f = 0; f < lf->frames.size(); ++f) {
    ASSERT_EQ(lf->frames[f].bodies.size(), crlf->frames[f].bodies.size());
    for (std::size_t b = 0; b < lf->frames[f].bodies.size(); ++b) {
      for (int j = 0; j < core::kJointCount; ++j) {
        EXPECT_EQ(lf->frames[f].bodies[b].joints[j].p_D, crlf->frames[f].bodies[b].joints[j].p_D);
      }
    }
  }
}

TEST(NtuSkeleton, SyntheticFileConvertsOrientationStateAndTime) {
  const fs::path dir = test::scratch_dir("ntu_synthetic");
  const auto s = read_ntu_skeleton(write_text(dir / "a.skeleton", ntu_text({1, 1, 1})));
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->frames.size(), 3u);
  EXPECT_EQ(s->frames[1].timestamp_us, 33333);
  EXPECT_EQ(s->frames[2].timestamp_us, 66667);
  const core::Body& b = s->frames[0].bodies[0];
  EXPECT_EQ(b.id, test::ntu_body_id(0));
  // File order W X Y Z = 0.9 0.3 0.3 0.1.
  EXPECT_DOUBLE_EQ(b[JointId::SpineBase].q_DJ.w(), 0.9);
  EXPECT_DOUBLE_EQ(b[JointId::SpineBase].q_DJ.x(), 0.3);
  EXPECT_DOUBLE_EQ(b[JointId::SpineBase].q_DJ.z(), 0.1);
  EXPECT_EQ(b[JointId::Head].q_DJ.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  EXPECT_EQ(b[JointId::HandLeft].state, TrackingState::Inferred);
  EXPECT_EQ(b[JointId::HandRight].state, TrackingState::Tracked);
}

TEST(NtuSkeleton, FramesWithNoBodyAreKept) {
  const fs::path dir = test::scratch_dir("ntu_nobody");
  const auto s = read_ntu_skeleton(write_text(dir / "a.skeleton", ntu_text({0, 1, 0, 2, 0})));
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->frames.size(), 5u);
  EXPECT_TRUE(s->frames[0].bodies.empty());
  EXPECT_EQ(s->frames[1].bodies.size(), 1u);
  EXPECT_TRUE(s->frames[4].bodies.empty());
  EXPECT_EQ(s->frames[3].bodies.size(), 2u);
  EXPECT_EQ(s->frames[4].timestamp_us, 133333);

  const auto none = read_ntu_skeleton(write_text(dir / "zero.skeleton", "0\n"));
  ASSERT_TRUE(none.ok()) << none.error().message;
  EXPECT_TRUE(none->frames.empty());
}

TEST(NtuSkeleton, NotTrackedJointMayBeAllZero) {
  const fs::path dir = test::scratch_dir("ntu_zero_joint");
  const std::string text = replace_line(ntu_text({1}), 5 + 7, "0 0 0 0 0 0 0 0 0 0 0 0");
  const auto s = read_ntu_skeleton(write_text(dir / "a.skeleton", text));
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->frames[0].bodies[0][JointId::HandLeft].state, TrackingState::NotTracked);
}

// ---- The files' own cameras (io/ntu.hpp) ------------------------------------------------

TEST(NtuPixels, EveryJointLineKeepsItsDepthAndColourPixels) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  const fs::path path = ntu_dir() / "S001C001P001R001A050.skeleton";  // two bodies per frame
  const Result<NtuSkeletonFile> file = read_ntu_skeleton_with_pixels(path);
  ASSERT_TRUE(file.ok()) << file.error().message;
  const std::vector<RawJoint> raw = raw_joints(path);
  ASSERT_EQ(file->pixels.size(), raw.size());
  ASSERT_EQ(file->stream.frames.size(), 74u);
  for (std::size_t k = 0; k < raw.size(); ++k) {
    const NtuJointPixels& p = file->pixels[k];
    ASSERT_EQ(p.frame, static_cast<std::int64_t>(k / 50));
    ASSERT_EQ(p.body, static_cast<int>(k / 25 % 2));
    ASSERT_EQ(core::index(p.joint), static_cast<int>(k % 25));
    ASSERT_EQ(p.p_D, Eigen::Vector3d(raw[k].x, raw[k].y, raw[k].z));
    ASSERT_EQ(p.uv_depth, Eigen::Vector2d(raw[k].depth_x, raw[k].depth_y));
    ASSERT_EQ(p.uv_colour, Eigen::Vector2d(raw[k].colour_x, raw[k].colour_y));
    ASSERT_EQ(static_cast<int>(p.state), raw[k].state);
    ASSERT_EQ(p.p_D, file->stream.frames[p.frame].bodies[p.body].joints[k % 25].p_D);
  }
  // The same errors as read_ntu_skeleton.
  const fs::path bad = test::scratch_dir("ntu_pixels") / "bad.skeleton";
  write_text(bad, replace_line(ntu_text({1}), 4, "24"));
  expect_error(read_ntu_skeleton_with_pixels(bad), bad, 4, "joint count is not 25");
}

// Issue 21's "done when": each file's fitted colour camera puts its joints on the SDK's colour
// pixels within 1 px (median), where the fixed Kinect v2 model misses by more.
TEST(NtuCameras, FittedCamerasMatchEverySharedFileWithinAPixel) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  for (const NtuFile& f : ntu_files()) {
    SCOPED_TRACE(f.name);
    const Result<NtuSkeletonFile> file = read_ntu_skeleton_with_pixels(ntu_dir() / f.name);
    ASSERT_TRUE(file.ok()) << file.error().message;
    const NtuCameras cams = fit_ntu_cameras(file->pixels);
    for (const CameraFit* fit : {&cams.depth, &cams.colour}) {
      ASSERT_TRUE(fit->fitted) << fit->warning;
      EXPECT_LE(fit->median_px, 1.0);
      EXPECT_LE(fit->p95_px, 1.0);
      EXPECT_GT(fit->fallback_median_px, fit->median_px + 0.3);
      EXPECT_GT(fit->inliers, 1000);
    }
    EXPECT_GT(cams.colour.fallback_median_px, 2.0);
    // A Kinect v2: colour camera about 5 cm beside the depth camera, nearly parallel.
    EXPECT_NEAR(cams.colour.camera.t_KD.x(), 0.052, 0.005);
    EXPECT_LT(Eigen::AngleAxisd(cams.colour.camera.R_KD).angle(), 0.02);
    EXPECT_EQ(cams.depth.camera.R_KD, Eigen::Matrix3d::Identity());
  }
}

// Fitted on the first half of a file's frames, the camera explains the second half as well.
TEST(NtuCameras, HoldOutHalfOfTheFrames) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  for (const NtuFile& f : ntu_files()) {
    SCOPED_TRACE(f.name);
    const Result<NtuSkeletonFile> file = read_ntu_skeleton_with_pixels(ntu_dir() / f.name);
    ASSERT_TRUE(file.ok()) << file.error().message;
    const std::int64_t half = static_cast<std::int64_t>(file->stream.frames.size()) / 2;
    std::vector<NtuJointPixels> first, second;
    for (const NtuJointPixels& p : file->pixels) (p.frame < half ? first : second).push_back(p);
    const NtuCameras cams = fit_ntu_cameras(first);
    ASSERT_TRUE(cams.colour.fitted) << cams.colour.warning;
    const auto e = reprojection_errors(cams.colour.camera, ntu_camera_points(second, NtuImage::Colour));
    EXPECT_LE(quantile(e, 0.5), 1.0);
  }
}

TEST(NtuCameras, OpenSourceDeliversTheFittedCameras) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  const auto source = open_source(ntu_dir() / "S004C002P003R001A017.skeleton");
  ASSERT_TRUE(source.ok()) << source.error().message;
  const SourceInfo& info = (*source)->info();
  EXPECT_FALSE(info.has_colour);  // no video beside it
  EXPECT_EQ(info.frame_count, 124);
  ASSERT_TRUE(info.colour_fit && info.depth_fit);
  EXPECT_TRUE(info.colour_fit->fitted);
  EXPECT_EQ(info.colour_camera.fx, info.colour_fit->camera.fx);
  EXPECT_EQ(info.colour_camera.t_KD, info.colour_fit->camera.t_KD);
  EXPECT_EQ(info.depth_camera.cx, info.depth_fit->camera.cx);
  core::SensorFrame frame;
  const Result<bool> got = (*source)->next(frame);
  ASSERT_TRUE(got.ok() && *got);
  EXPECT_TRUE(frame.colour.empty());
  EXPECT_EQ(frame.bodies.bodies.size(), 1u);
}

TEST(NtuCameras, TooFewJointsFallBackToTheDefaultWithAWarning) {
  // Two frames of one body: 50 joint lines, of which the synthetic pixels are not a camera.
  const fs::path file = write_text(test::scratch_dir("ntu_fallback") / "a.skeleton", ntu_text({1}));
  const auto source = open_source(file);
  ASSERT_TRUE(source.ok()) << source.error().message;
  const SourceInfo& info = (*source)->info();
  ASSERT_TRUE(info.colour_fit);
  EXPECT_FALSE(info.colour_fit->fitted);
  EXPECT_NE(info.colour_fit->warning.find("the default camera is used"), std::string::npos)
      << info.colour_fit->warning;
  EXPECT_EQ(info.colour_camera.fx, ntu_default_colour_camera().fx);
  EXPECT_EQ(info.colour_camera.t_KD, ntu_default_colour_camera().t_KD);
  EXPECT_FALSE(info.depth_fit->fitted);
  EXPECT_EQ(info.depth_camera.fx, core::kinect_v2_depth().fx);
}

fs::path ntu_video() { return test::shared_data() / "ntu_rgb" / "S001C001P001R001A001_rgb.avi"; }

// <name>_rgb.avi beside <name>.skeleton is found, and its frames are the skeleton's, 1:1.
TEST(NtuVideo, FoundBesideTheSkeletonAndDeliveredFrameByFrame) {
  ANATOMIRROR_REQUIRE_DATA(ntu_video());
  const fs::path dir = test::scratch_dir("ntu_video");
  fs::create_symlink(ntu_dir() / "S001C001P001R001A001.skeleton", dir / "S001C001P001R001A001.skeleton");
  fs::create_symlink(ntu_video(), dir / "S001C001P001R001A001_rgb.avi");
  EXPECT_EQ(find_ntu_video(dir / "S001C001P001R001A001.skeleton"), dir / "S001C001P001R001A001_rgb.avi");
  EXPECT_EQ(find_ntu_video(ntu_dir() / "S001C001P001R001A001.skeleton"), fs::path());
  const auto source = open_source(dir / "S001C001P001R001A001.skeleton");
  ASSERT_TRUE(source.ok()) << source.error().message;
  const SourceInfo& info = (*source)->info();
  EXPECT_TRUE(info.has_colour);
  EXPECT_EQ(info.frame_count, 103);
  EXPECT_EQ(info.colour_camera.width, 1920);
  core::SensorFrame frame;
  int frames = 0;
  while (true) {
    const Result<bool> got = (*source)->next(frame);
    ASSERT_TRUE(got.ok()) << got.error().message;
    if (!*got) break;
    ASSERT_EQ(frame.index, frames);
    ASSERT_EQ(frame.colour.width, 1920);
    ASSERT_EQ(frame.colour.height, 1080);
    ASSERT_EQ(frame.colour.rgb.size(), 1920u * 1080u * 3u);
    ASSERT_EQ(frame.bodies.bodies.size(), 1u);
    ++frames;
  }
  EXPECT_EQ(frames, 103);
  // Rewound, the first frame again, with its colour.
  ASSERT_TRUE((*source)->rewind().ok());
  const Result<bool> again = (*source)->next(frame);
  ASSERT_TRUE(again.ok() && *again);
  EXPECT_EQ(frame.index, 0);
  EXPECT_EQ(frame.colour.width, 1920);
}

TEST(NtuVideoErrors, FrameCountDiffersFromTheSkeleton) {
  ANATOMIRROR_REQUIRE_DATA(ntu_video());
  const fs::path skeleton = ntu_dir() / "S001C001P001R001A011.skeleton";  // 82 frames
  const auto r = open_ntu_with_video(skeleton, ntu_video());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find(ntu_video().string() + ": colour video has 103 frames, the skeleton " +
                                   skeleton.string() + " 82"),
            std::string::npos)
      << r.error().message;
}

TEST(NtuVideoErrors, NotAVideo) {
  ANATOMIRROR_REQUIRE_DATA(ntu_video());
  const fs::path dir = test::scratch_dir("ntu_not_video");
  const fs::path video = write_text(dir / "a_rgb.avi", "not a video\n");
  const auto r = open_ntu_with_video(ntu_dir() / "S001C001P001R001A001.skeleton", video);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find(video.string() + ": cannot open the colour video"), std::string::npos)
      << r.error().message;
}

TEST(NtuVideoErrors, MissingVideo) {
  ANATOMIRROR_REQUIRE_DATA(ntu_dir());
  const fs::path video = test::scratch_dir("ntu_missing_video") / "nope_rgb.avi";
  const auto r = open_ntu_with_video(ntu_dir() / "S001C001P001R001A001.skeleton", video);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find(video.string() + ": no such video file"), std::string::npos)
      << r.error().message;
}

TEST(NtuVideoErrors, BadSkeletonIsReportedFirst) {
  const fs::path dir = test::scratch_dir("ntu_bad_with_video");
  const fs::path skeleton = write_text(dir / "a.skeleton", replace_line(ntu_text({1}), 1, "-2"));
  expect_error(open_ntu_with_video(skeleton, dir / "a_rgb.avi"), skeleton, 1, "frame count is negative");
}

// ---- One test per documented error -------------------------------------------------------

class NtuErrors : public ::testing::Test {
 protected:
  // Writes `text` as bad.skeleton in a fresh folder and reads it.
  Result<core::BodyStream> read(const std::string& text) {
    file_ = write_text(
        test::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name()) /
            "bad.skeleton",
        text);
    return read_ntu_skeleton(file_);
  }
  fs::path file_;
  const std::string good_ = ntu_text({1, 1});  // frame 1's joint j is on line 5 + 27 + 1 + j
};

TEST_F(NtuErrors, MissingFile) {
  const fs::path missing = test::scratch_dir("ntu_missing") / "nope.skeleton";
  expect_error(read_ntu_skeleton(missing), missing, 0, "no such file or directory");
}

TEST_F(NtuErrors, EmptyFile) {
  expect_error(read(""), file_, 1, "file is empty");
  expect_error(read(" \n\r\n"), file_, 1, "file is empty");
}

TEST_F(NtuErrors, TruncatedFileNamesTheLastLine) {
  // Cut inside frame 0's joint list: lines 1-10 survive (joints up to ElbowLeft).
  const auto r = read(test::first_lines(good_, 10));
  expect_error(r, file_, 10, "file ends too early");
  EXPECT_NE(r.error().message.find("joint WristLeft"), std::string::npos) << r.error().message;
  // Cut mid-line: the last joint line loses values.
  const std::string cut = good_.substr(0, good_.size() - 12);
  expect_error(read(cut), file_, 57, "wrong number of values");
}

TEST_F(NtuErrors, FrameCountLargerThanTheData) {
  const auto r = read(replace_line(good_, 1, "3"));
  expect_error(r, file_, 57, "file ends too early");
  EXPECT_NE(r.error().message.find("line 1 declares 3 frames"), std::string::npos)
      << r.error().message;
}

TEST_F(NtuErrors, FrameCountSmallerThanTheData) {
  expect_error(read(replace_line(good_, 1, "1")), file_, 30, "data after the last frame");
}

TEST_F(NtuErrors, TrailingGarbage) {
  expect_error(read(good_ + "garbage\n"), file_, 58, "data after the last frame");
}

TEST_F(NtuErrors, GarbageTokenNamesLineAndToken) {
  const auto r = read(replace_line(good_, 8, "0.1 0.2 abc 1 2 3 4 0.9 0.3 0.3 0.1 2"));
  expect_error(r, file_, 8, "is not a number");
  EXPECT_NE(r.error().message.find("'abc'"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("Head z"), std::string::npos) << r.error().message;
  expect_error(read(replace_line(good_, 2, "one")), file_, 2, "body count is not an integer");
  expect_error(read(replace_line(good_, 3, "7205759403793110x 0 1 1 1 1 0 0.02 0.05 2")), file_, 3,
               "bodyID is not an unsigned integer");
}

TEST_F(NtuErrors, NanAndInfinity) {
  expect_error(read(replace_line(good_, 6, "nan 0.2 3 1 2 3 4 0.9 0.3 0.3 0.1 2")), file_, 6,
               "is not finite");
  expect_error(read(replace_line(good_, 6, "0.1 -inf 3 1 2 3 4 0.9 0.3 0.3 0.1 2")), file_, 6,
               "is not finite");
  expect_error(read(replace_line(good_, 6, "0.1 0.2 1e999 1 2 3 4 0.9 0.3 0.3 0.1 2")), file_, 6,
               "is not finite");
}

TEST_F(NtuErrors, WrongJointCount) {
  expect_error(read(replace_line(good_, 4, "24")), file_, 4, "joint count is not 25");
}

TEST_F(NtuErrors, BodyCountOutOfRange) {
  expect_error(read(replace_line(good_, 2, "-1")), file_, 2, "body count is out of range");
  expect_error(read(replace_line(good_, 2, "7")), file_, 2, "body count is out of range");
}

TEST_F(NtuErrors, NegativeFrameCount) {
  expect_error(read(replace_line(good_, 1, "-2")), file_, 1, "frame count is negative");
}

TEST_F(NtuErrors, BadTrackingState) {
  const auto r = read(replace_line(good_, 9, "0.1 0.2 3 1 2 3 4 0.9 0.3 0.3 0.1 3"));
  expect_error(r, file_, 9, "is not a tracking state");
  EXPECT_NE(r.error().message.find("got 3"), std::string::npos) << r.error().message;
}

TEST_F(NtuErrors, AbsurdPositions) {
  expect_error(read(replace_line(good_, 6, "11 0.2 3 1 2 3 4 0.9 0.3 0.3 0.1 2")), file_, 6,
               "x is out of range");
  expect_error(read(replace_line(good_, 6, "0.1 -12 3 1 2 3 4 0.9 0.3 0.3 0.1 2")), file_, 6,
               "y is out of range");
  expect_error(read(replace_line(good_, 6, "0.1 0.2 0 1 2 3 4 0.9 0.3 0.3 0.1 2")), file_, 6,
               "z is not in front of the sensor");
  expect_error(read(replace_line(good_, 6, "0.1 0.2 -1 1 2 3 4 0.9 0.3 0.3 0.1 1")), file_, 6,
               "z is not in front of the sensor");
  expect_error(read(replace_line(good_, 6, "0.1 0.2 10.5 1 2 3 4 0.9 0.3 0.3 0.1 2")), file_, 6,
               "z is out of range");
}

TEST_F(NtuErrors, NonUnitOrientation) {
  expect_error(read(replace_line(good_, 6, "0.1 0.2 3 1 2 3 4 0.5 0.3 0.3 0.1 2")), file_, 6,
               "not a unit quaternion");
}

TEST_F(NtuErrors, WrongNumberOfValuesOnALine) {
  expect_error(read(replace_line(good_, 6, "0.1 0.2 3 1 2 3 4 0.9 0.3 0.3 2")), file_, 6,
               "wrong number of values");
  expect_error(read(replace_line(good_, 3, "72057594037931101 0 1 1 1 1 0 0.02 2")), file_, 3,
               "wrong number of values");
  expect_error(read(replace_line(good_, 1, "2 2")), file_, 1, "wrong number of values");
}

}  // namespace
}  // namespace anatomirror::io
