// FrameSource and the version-2 recording (docs/formats.md): round trips through
// RecordingWriter and open_source, the sources over v1 folders and skeleton files, the
// writer's folder handling, and one test per documented error.

#include "anatomirror/io/frame_source.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/io/recording.hpp"
#include "io/io_fixtures.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using test::expect_error;
using test::read_text;
using test::write_text;

constexpr std::uint64_t kId0 = 72057594037931101ULL;

// Frame f of a synthetic take: bodies in frames f % 3 = 1 (one) and 2 (two, slots 3 and 0),
// none when f % 3 = 0; depth a ramp with a no-reading corner and one 65535 pixel; body index
// with a block per body; colour smooth (as sensor images are) so lossy codecs stay close.
core::SensorFrame make_frame(int f, int dw, int dh, int cw, int ch) {
  core::SensorFrame s;
  s.index = f;
  s.bodies.timestamp_us = 1000 + 33333LL * f;
  const int bodies = f % 3;
  const std::uint8_t slots[2] = {3, 0};
  for (int b = 0; b < bodies; ++b) {
    core::Body body;
    body.id = kId0 + static_cast<std::uint64_t>(b);
    for (int j = 0; j < core::kJointCount; ++j) {
      core::Joint& joint = body.joints[static_cast<std::size_t>(j)];
      joint.p_D = Eigen::Vector3d(0.1 * j - 1.2 + 0.5 * b, 0.5 - 0.01 * j, 2.5 + 0.001 * f);
      joint.q_DJ = Eigen::Quaterniond(0.9, 0.3, 0.3, 0.1 * b).normalized();
      joint.state = j == 7 ? core::TrackingState::Inferred : core::TrackingState::Tracked;
    }
    s.bodies.bodies.push_back(body);
    s.body_slot.push_back(slots[b]);
  }
  if (dw > 0) {
    s.depth.resize(dw, dh);
    s.body_index.resize(dw, dh);
    for (int v = 0; v < dh; ++v) {
      for (int u = 0; u < dw; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * dw + u;
        s.depth.mm[i] = static_cast<std::uint16_t>(500 + 10 * u + 20 * v + f);
        s.body_index.index[i] = core::BodyIndexImage::kNoBody;
        for (int b = 0; b < bodies; ++b) {
          if (u >= 4 + 20 * b && u < 16 + 20 * b && v >= 8 && v < 40)
            s.body_index.index[i] = slots[b];
        }
      }
    }
    for (int v = 0; v < 4; ++v)
      for (int u = 0; u < 4; ++u) s.depth.mm[static_cast<std::size_t>(v) * dw + u] = 0;
    s.depth.mm.back() = 65535;
  }
  if (cw > 0) {
    s.colour.resize(cw, ch);
    for (int v = 0; v < ch; ++v) {
      for (int u = 0; u < cw; ++u) {
        std::uint8_t* p = &s.colour.rgb[(static_cast<std::size_t>(v) * cw + u) * 3];
        p[0] = static_cast<std::uint8_t>(255 * u / cw);
        p[1] = static_cast<std::uint8_t>(255 * v / ch);
        p[2] = static_cast<std::uint8_t>(128 + 60 * std::sin((u + v + 5.0 * f) / 10.0));
      }
    }
  }
  return s;
}

std::vector<core::SensorFrame> make_take(int frames, int dw = 64, int dh = 48, int cw = 64,
                                         int ch = 48) {
  std::vector<core::SensorFrame> take;
  for (int f = 0; f < frames; ++f) take.push_back(make_frame(f, dw, dh, cw, ch));
  return take;
}

Status write_take(const fs::path& folder, const std::vector<core::SensorFrame>& take,
                  RecordingWriterOptions options = {}) {
  if (options.source.empty()) options.source = "synthetic take";
  Result<RecordingWriter> w = RecordingWriter::open(folder, options);
  if (!w) return w.error();
  for (const core::SensorFrame& f : take) {
    if (Status s = w->write(f); !s) return s;
  }
  return w->finish();
}

Result<std::vector<core::SensorFrame>> read_all(FrameSource& source) {
  std::vector<core::SensorFrame> out;
  core::SensorFrame frame;
  while (true) {
    Result<bool> more = source.next(frame);
    if (!more) return more.error();
    if (!*more) break;
    out.push_back(frame);
  }
  return out;
}

double mean_abs_error(const core::ColourImage& a, const core::ColourImage& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
  return sum / static_cast<double>(a.rgb.size());
}

void expect_same_bodies(const core::BodyFrame& a, const core::BodyFrame& b) {
  ASSERT_EQ(a.timestamp_us, b.timestamp_us);
  ASSERT_EQ(a.bodies.size(), b.bodies.size());
  for (std::size_t i = 0; i < a.bodies.size(); ++i) {
    EXPECT_EQ(a.bodies[i].id, b.bodies[i].id);
    for (int j = 0; j < core::kJointCount; ++j) {
      EXPECT_EQ(a.bodies[i].joints[j].p_D, b.bodies[i].joints[j].p_D);
      EXPECT_EQ(a.bodies[i].joints[j].state, b.bodies[i].joints[j].state);
      EXPECT_NEAR(std::abs(a.bodies[i].joints[j].q_DJ.dot(b.bodies[i].joints[j].q_DJ)), 1.0, 1e-12);
    }
  }
}

// Frames read back equal the written ones: bodies, depth and body index exactly, colour
// within `max_colour_error` mean absolute levels; returns the worst colour error.
double expect_same_take(const std::vector<core::SensorFrame>& written,
                        const std::vector<core::SensorFrame>& read, double max_colour_error) {
  EXPECT_EQ(written.size(), read.size());
  double worst = 0;
  for (std::size_t f = 0; f < std::min(written.size(), read.size()); ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const core::SensorFrame& w = written[f];
    const core::SensorFrame& r = read[f];
    EXPECT_EQ(r.index, static_cast<std::int64_t>(f));
    expect_same_bodies(w.bodies, r.bodies);
    EXPECT_EQ(r.depth.width, w.depth.width);
    EXPECT_EQ(r.depth.height, w.depth.height);
    EXPECT_TRUE(r.depth.mm == w.depth.mm) << "depth must round-trip exactly";
    EXPECT_EQ(r.body_index.width, w.body_index.width);
    EXPECT_TRUE(r.body_index.index == w.body_index.index) << "body index must round-trip exactly";
    EXPECT_EQ(r.body_slot, w.body_slot);
    EXPECT_EQ(r.colour.width, w.colour.width);
    EXPECT_EQ(r.colour.height, w.colour.height);
    if (r.colour.rgb.size() == w.colour.rgb.size() && !w.colour.empty()) {
      const double e = mean_abs_error(w.colour, r.colour);
      EXPECT_LT(e, max_colour_error);
      worst = std::max(worst, e);
    }
  }
  return worst;
}

// ---- Round trips -------------------------------------------------------------------------

TEST(RecordingV2, RoundTripWithMp4Colour) {
  const fs::path dir = test::scratch_dir("v2_mp4") / "take";
  const auto take = make_take(6);
  const Status w = write_take(dir, take);
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_TRUE(fs::is_regular_file(dir / "color.mp4"));
  EXPECT_TRUE(fs::is_regular_file(dir / "depth" / "000005.png"));
  EXPECT_TRUE(fs::is_regular_file(dir / "body_index" / "000000.png"));
  EXPECT_FALSE(fs::exists(dir.string() + ".partial"));

  auto source = open_source(dir);
  ASSERT_TRUE(source.ok()) << source.error().message;
  const SourceInfo& info = (*source)->info();
  EXPECT_EQ(info.frame_count, 6);
  EXPECT_TRUE(info.has_depth);
  EXPECT_TRUE(info.has_colour);
  EXPECT_TRUE(info.has_body_index);
  EXPECT_EQ(info.nominal_fps, 30.0);
  EXPECT_NE(info.source.find(dir.string()), std::string::npos) << info.source;
  EXPECT_NE(info.source.find("synthetic take"), std::string::npos) << info.source;
  const auto frames = read_all(**source);
  ASSERT_TRUE(frames.ok()) << frames.error().message;
  const double e = expect_same_take(take, *frames, 6.0);
  std::printf("mp4v colour, 64 x 48: worst mean abs error %.2f levels\n", e);
}

TEST(RecordingV2, RoundTripWithJpegColour) {
  const fs::path dir = test::scratch_dir("v2_jpeg") / "take";
  const auto take = make_take(4);
  RecordingWriterOptions options;
  options.colour = ColourEncoding::Jpeg;
  options.jpeg_quality = 95;
  options.png_compression = 9;
  options.nominal_fps = 15;
  const Status w = write_take(dir, take, options);
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_TRUE(fs::is_regular_file(dir / "color" / "000003.jpg"));
  EXPECT_FALSE(fs::exists(dir / "color.mp4"));
  auto source = open_source(dir);
  ASSERT_TRUE(source.ok()) << source.error().message;
  EXPECT_EQ((*source)->info().nominal_fps, 15.0);
  const auto frames = read_all(**source);
  ASSERT_TRUE(frames.ok()) << frames.error().message;
  const double e = expect_same_take(take, *frames, 3.0);
  std::printf("JPEG colour q95, 64 x 48: worst mean abs error %.2f levels\n", e);
}

TEST(RecordingV2, ImagesAreOptionalAndFixedByTheFirstFrame) {
  const fs::path root = test::scratch_dir("v2_optional");
  // Depth only (no body index, no colour), and colour only.
  const auto depth_only = [] {
    auto t = make_take(3, 32, 24, 0, 0);
    for (auto& f : t) {
      f.body_index = {};
      f.body_slot.clear();
    }
    return t;
  }();
  ASSERT_TRUE(write_take(root / "depth", depth_only).ok());
  auto s = open_source(root / "depth");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE((*s)->info().has_depth);
  EXPECT_FALSE((*s)->info().has_colour);
  EXPECT_FALSE((*s)->info().has_body_index);
  const auto frames = read_all(**s);
  ASSERT_TRUE(frames.ok()) << frames.error().message;
  expect_same_take(depth_only, *frames, 0);
  EXPECT_FALSE(fs::exists(root / "depth" / "body_slots.csv"));

  const auto colour_only = make_take(3, 0, 0, 32, 24);
  ASSERT_TRUE(write_take(root / "colour", colour_only).ok());
  s = open_source(root / "colour");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_FALSE((*s)->info().has_depth);
  EXPECT_TRUE((*s)->info().has_colour);
  const auto colour_frames = read_all(**s);
  ASSERT_TRUE(colour_frames.ok()) << colour_frames.error().message;
  EXPECT_EQ((*colour_frames)[1].body_slot.size(), 0u) << "no body index: no slots";

  // No images at all: a version-2 body stream.
  auto bodies_only = make_take(4, 0, 0, 0, 0);
  ASSERT_TRUE(write_take(root / "bodies", bodies_only).ok());
  const auto m = nlohmann::json::parse(read_text(root / "bodies" / "manifest.json"));
  EXPECT_EQ(m["version"], 2);
  EXPECT_TRUE(m["streams"]["depth"].is_null());
  EXPECT_TRUE(m["images"].empty());
  const auto r = read_recording(root / "bodies");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->frames.size(), 4u);
}

TEST(RecordingV2, ManifestDescribesTheStreams) {
  const fs::path dir = test::scratch_dir("v2_manifest") / "take";
  ASSERT_TRUE(write_take(dir, make_take(3, 64, 48, 80, 60)).ok());
  const auto m = nlohmann::json::parse(read_text(dir / "manifest.json"));
  EXPECT_EQ(m["format"], "anatomirror-recording");
  EXPECT_EQ(m["version"], kRecordingFormatVersion);
  EXPECT_EQ(m["version"], 2);
  EXPECT_EQ(m["frame_count"], 3);
  EXPECT_EQ(m["source"], "synthetic take");
  EXPECT_EQ(m["streams"]["bodies"], "bodies.csv");
  EXPECT_EQ(m["streams"]["depth"], "depth/%06d.png");
  EXPECT_EQ(m["streams"]["body_index"], "body_index/%06d.png");
  EXPECT_EQ(m["streams"]["color"], "color.mp4");
  EXPECT_EQ(m["streams"]["body_slots"], "body_slots.csv");
  EXPECT_EQ(m["images"]["depth"]["width"], 64);
  EXPECT_EQ(m["images"]["depth"]["height"], 48);
  EXPECT_EQ(m["images"]["body_index"]["width"], 64);
  EXPECT_EQ(m["images"]["color"]["width"], 80);
  EXPECT_EQ(m["images"]["color"]["height"], 60);
  // Frames 1 and 2 have one and two bodies: three slot rows.
  EXPECT_EQ(read_text(dir / "body_slots.csv"), "frame,body_id,slot\n1," + std::to_string(kId0) +
                                                   ",3\n2," + std::to_string(kId0) + ",3\n2," +
                                                   std::to_string(kId0 + 1) + ",0\n");
  // The PNGs are what the format says: 16-bit and 8-bit grey.
  const cv::Mat depth = cv::imread((dir / "depth" / "000001.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(depth.type(), CV_16UC1);
  EXPECT_EQ(depth.at<std::uint16_t>(10, 10), 500 + 100 + 200 + 1);
  const cv::Mat index =
      cv::imread((dir / "body_index" / "000001.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(index.type(), CV_8UC1);
  EXPECT_EQ(index.at<std::uint8_t>(10, 10), 3);
}

TEST(RecordingV2, StorageIsReusedAndRewindRestarts) {
  const fs::path dir = test::scratch_dir("v2_rewind") / "take";
  const auto take = make_take(5);
  ASSERT_TRUE(write_take(dir, take).ok());
  auto source = open_source(dir);
  ASSERT_TRUE(source.ok()) << source.error().message;
  FrameSource& s = **source;
  core::SensorFrame frame;
  ASSERT_TRUE(s.next(frame).value());
  const void* depth = frame.depth.mm.data();
  const void* colour = frame.colour.rgb.data();
  const void* index = frame.body_index.index.data();
  std::vector<core::SensorFrame> first;
  first.push_back(frame);
  while (s.next(frame).value()) {
    EXPECT_EQ(frame.depth.mm.data(), depth) << "decoded into the caller's storage";
    EXPECT_EQ(frame.colour.rgb.data(), colour);
    EXPECT_EQ(frame.body_index.index.data(), index);
    first.push_back(frame);
  }
  EXPECT_EQ(first.size(), 5u);
  EXPECT_FALSE(s.next(frame).value()) << "stays at the end";

  ASSERT_TRUE(s.rewind().ok());
  const auto again = read_all(s);
  ASSERT_TRUE(again.ok()) << again.error().message;
  ASSERT_EQ(again->size(), 5u);
  for (std::size_t f = 0; f < 5; ++f) {
    EXPECT_TRUE((*again)[f].colour.rgb == first[f].colour.rgb) << "frame " << f;
    EXPECT_TRUE((*again)[f].depth.mm == first[f].depth.mm) << "frame " << f;
  }
  // Rewinding halfway, too.
  ASSERT_TRUE(s.rewind().ok());
  ASSERT_TRUE(s.next(frame).value());
  ASSERT_TRUE(s.next(frame).value());
  ASSERT_TRUE(s.rewind().ok());
  ASSERT_TRUE(s.next(frame).value());
  EXPECT_EQ(frame.index, 0);
  EXPECT_TRUE(frame.colour.rgb == first[0].colour.rgb);
}

TEST(RecordingV2, ReadBodiesAndReadRecordingGiveTheBodies) {
  const fs::path dir = test::scratch_dir("v2_bodies") / "take";
  const auto take = make_take(7);
  ASSERT_TRUE(write_take(dir, take).ok());
  auto source = open_source(dir);
  ASSERT_TRUE(source.ok()) << source.error().message;
  core::SensorFrame frame;
  ASSERT_TRUE((*source)->next(frame).value());  // read_bodies rewinds first
  const auto bodies = read_bodies(**source);
  ASSERT_TRUE(bodies.ok()) << bodies.error().message;
  ASSERT_EQ(bodies->frames.size(), 7u);
  EXPECT_EQ(bodies->source, (*source)->info().source);
  for (std::size_t f = 0; f < 7; ++f) expect_same_bodies(take[f].bodies, bodies->frames[f]);
  ASSERT_TRUE((*source)->next(frame).value());  // and after
  EXPECT_EQ(frame.index, 0);

  // read_recording (and so read_any) reads version 2's bodies and ignores the images.
  fs::remove_all(dir / "depth");
  const auto r = read_recording(dir);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->source, "synthetic take");
  ASSERT_EQ(r->frames.size(), 7u);
  for (std::size_t f = 0; f < 7; ++f) expect_same_bodies(take[f].bodies, r->frames[f]);
}

TEST(RecordingV2, KinectSizes) {
  const fs::path dir = test::scratch_dir("v2_kinect") / "take";
  const auto take = make_take(3, 512, 424, 1920, 1080);
  const auto t0 = std::chrono::steady_clock::now();
  const Status w = write_take(dir, take);
  ASSERT_TRUE(w.ok()) << w.error().message;
  const auto t1 = std::chrono::steady_clock::now();
  auto source = open_source(dir);
  ASSERT_TRUE(source.ok()) << source.error().message;
  const auto frames = read_all(**source);
  ASSERT_TRUE(frames.ok()) << frames.error().message;
  const auto t2 = std::chrono::steady_clock::now();
  const double e = expect_same_take(take, *frames, 6.0);
  using ms = std::chrono::duration<double, std::milli>;
  std::printf(
      "512 x 424 + 1920 x 1080 mp4v, 3 frames: write %.0f ms, read %.0f ms, worst colour "
      "mean abs error %.2f levels\n",
      ms(t1 - t0).count(), ms(t2 - t1).count(), e);
}

// ---- Other sources -------------------------------------------------------------------------

TEST(OpenSource, VersionOneFolderGivesBodiesOnly) {
  const fs::path dir = test::scratch_dir("v1_source") / "rec";
  core::BodyStream stream;
  stream.source = "hand made";
  for (const auto& f : make_take(4, 0, 0, 0, 0)) stream.frames.push_back(f.bodies);
  ASSERT_TRUE(write_recording(dir, stream).ok());
  // A version-1 manifest as version 1 wrote it: no "images", no body slots, and the reserved
  // image streams ignored whatever they hold.
  auto m = nlohmann::json::parse(read_text(dir / "manifest.json"));
  EXPECT_EQ(m["version"], 2);
  m["version"] = 1;
  m.erase("images");
  m["streams"].erase("body_slots");
  m["streams"]["depth"] = "reserved in version 1";
  write_text(dir / "manifest.json", m.dump(2));
  const auto direct = read_recording(dir);
  ASSERT_TRUE(direct.ok()) << direct.error().message;
  EXPECT_EQ(direct->frames.size(), 4u);
  auto source = open_source(dir);
  ASSERT_TRUE(source.ok()) << source.error().message;
  EXPECT_EQ((*source)->info().frame_count, 4);
  EXPECT_FALSE((*source)->info().has_depth);
  EXPECT_NE((*source)->info().source.find(dir.string() +
                                          " (anatomirror recording, version 1, from hand made)"),
            std::string::npos)
      << (*source)->info().source;
  core::SensorFrame frame = make_frame(1, 8, 8, 8, 8);  // images left from elsewhere are cleared
  ASSERT_TRUE((*source)->next(frame).value());
  EXPECT_EQ(frame.index, 0);
  EXPECT_TRUE(frame.depth.empty());
  EXPECT_TRUE(frame.colour.empty());
  EXPECT_TRUE(frame.body_index.empty());
  EXPECT_TRUE(frame.body_slot.empty());
  const auto bodies = read_bodies(**source);
  ASSERT_TRUE(bodies.ok()) << bodies.error().message;
  ASSERT_EQ(bodies->frames.size(), 4u);
  for (std::size_t f = 0; f < 4; ++f) expect_same_bodies(stream.frames[f], bodies->frames[f]);
}

TEST(OpenSource, SkeletonFile) {
  const fs::path dir = test::scratch_dir("skeleton_source");
  const fs::path ntu = write_text(dir / "a.skeleton", test::ntu_text({1, 0, 2}));
  const auto direct = read_ntu_skeleton(ntu);
  ASSERT_TRUE(direct.ok()) << direct.error().message;
  auto source = open_source(ntu);
  ASSERT_TRUE(source.ok()) << source.error().message;
  EXPECT_EQ((*source)->info().source, direct->source);
  EXPECT_EQ((*source)->info().frame_count, 3);
  EXPECT_FALSE((*source)->info().has_colour);
  const auto frames = read_all(**source);
  ASSERT_TRUE(frames.ok()) << frames.error().message;
  ASSERT_EQ(frames->size(), 3u);
  for (std::size_t f = 0; f < 3; ++f) {
    EXPECT_EQ((*frames)[f].index, static_cast<std::int64_t>(f));
    expect_same_bodies(direct->frames[f], (*frames)[f].bodies);
  }
  const auto bodies = read_bodies(**source);
  ASSERT_TRUE(bodies.ok());
  EXPECT_EQ(bodies->frames.size(), 3u);

  // The readers' errors pass through.
  const fs::path bad = write_text(dir / "bad.skeleton", "");
  EXPECT_EQ(open_source(bad).error().message, read_ntu_skeleton(bad).error().message);
  expect_error(open_source(dir / "nothing.bvh"), dir / "nothing.bvh", 0, "no such file");
  expect_error(open_source(dir), dir, 0, "unknown input format");
}

TEST(OpenSource, BodyStreamSourceNumbersFrames) {
  core::BodyStream stream;
  stream.nominal_fps = 25;
  for (const auto& f : make_take(3, 0, 0, 0, 0)) stream.frames.push_back(f.bodies);
  auto source = body_stream_source(stream);
  EXPECT_EQ(source->info().nominal_fps, 25);
  EXPECT_EQ(source->info().frame_count, 3);
  const auto frames = read_all(*source);
  ASSERT_TRUE(frames.ok());
  ASSERT_EQ(frames->size(), 3u);
  EXPECT_EQ((*frames)[2].index, 2);
  core::SensorFrame frame;
  EXPECT_FALSE(source->next(frame).value());
  ASSERT_TRUE(source->rewind().ok());
  EXPECT_TRUE(source->next(frame).value());
  EXPECT_EQ(frame.index, 0);
}

// ---- The writer's folders --------------------------------------------------------------------

TEST(RecordingWriter, WritesUnderPartialAndCleansUpWhenUnfinished) {
  const fs::path root = test::scratch_dir("writer_partial");
  const fs::path dir = root / "take";
  const fs::path partial = root / "take.partial";
  {
    auto w = RecordingWriter::open(dir, {});
    ASSERT_TRUE(w.ok()) << w.error().message;
    EXPECT_EQ(w->partial_folder(), partial);
    EXPECT_TRUE(fs::is_directory(partial));
    ASSERT_TRUE(w->write(make_frame(0, 16, 16, 16, 16)).ok());
    EXPECT_EQ(w->frames_written(), 1);
    EXPECT_TRUE(fs::exists(partial / "depth" / "000000.png"));
    EXPECT_FALSE(fs::exists(dir));
    // Moving keeps one owner of the partial folder.
    RecordingWriter moved = std::move(*w);
    EXPECT_EQ(moved.partial_folder(), partial);
    EXPECT_FALSE(w->write(make_frame(1, 16, 16, 16, 16)).ok());
  }
  EXPECT_FALSE(fs::exists(partial)) << "an unfinished writer removes its partial folder";
  EXPECT_FALSE(fs::exists(dir));

  // A stale partial folder (a crash) is replaced; files put in partial_folder() are kept.
  fs::create_directories(partial / "junk");
  write_text(partial / "junk" / "old.txt", "x");
  auto w = RecordingWriter::open(dir, {});
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_FALSE(fs::exists(partial / "junk"));
  write_text(w->partial_folder() / "truth.json", "{}");
  ASSERT_TRUE(w->write(make_frame(0, 16, 16, 0, 0)).ok());
  ASSERT_TRUE(w->finish().ok());
  EXPECT_TRUE(fs::exists(dir / "truth.json"));
  EXPECT_FALSE(fs::exists(partial));
  EXPECT_FALSE(w->write(make_frame(1, 16, 16, 0, 0)).ok()) << "no frames after finish";
  EXPECT_FALSE(w->finish().ok());
}

TEST(RecordingWriter, ReplacesARecordingButNotOtherFolders) {
  const fs::path root = test::scratch_dir("writer_replace");
  // An old version-1 recording and an empty folder are replaced.
  core::BodyStream old;
  old.frames.resize(9);
  for (std::size_t f = 0; f < old.frames.size(); ++f)
    old.frames[f].timestamp_us = static_cast<std::int64_t>(f);
  ASSERT_TRUE(write_recording(root / "rec", old).ok());
  write_text(root / "rec" / "notes.txt", "part of the old recording");
  ASSERT_TRUE(write_take(root / "rec", make_take(2)).ok());
  const auto r = read_recording(root / "rec");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->frames.size(), 2u);
  EXPECT_FALSE(fs::exists(root / "rec" / "notes.txt"));
  fs::create_directories(root / "empty");
  ASSERT_TRUE(write_take(root / "empty", make_take(2)).ok());
  EXPECT_TRUE(fs::exists(root / "empty" / "manifest.json"));

  // A folder of someone's files is never deleted: refused at open...
  fs::create_directories(root / "photos");
  write_text(root / "photos" / "cat.jpg", "meow");
  const auto refused = RecordingWriter::open(root / "photos", {});
  expect_error(refused, root / "photos", 0, "is not a recording (no manifest.json) nor empty");
  EXPECT_TRUE(fs::exists(root / "photos" / "cat.jpg"));
  // ...and at finish, when it appeared while recording.
  auto w = RecordingWriter::open(root / "late", {});
  ASSERT_TRUE(w.ok()) << w.error().message;
  ASSERT_TRUE(w->write(make_frame(0, 16, 16, 16, 16)).ok());
  fs::create_directories(root / "late");
  write_text(root / "late" / "thesis.tex", "important");
  expect_error(w->finish(), root / "late", 0, "not replaced");
  EXPECT_TRUE(fs::exists(root / "late" / "thesis.tex"));
  // A file of that name is not replaced either.
  write_text(root / "file", "data");
  expect_error(RecordingWriter::open(root / "file", {}), root / "file", 0,
               "exists and is not a folder");
  EXPECT_EQ(read_text(root / "file"), "data");
}

TEST(RecordingWriter, ParentIsAFile) {
  const auto r = RecordingWriter::open("/dev/null/take", {});
  expect_error(r, "/dev/null/take", 0,
               "cannot create the recording's temporary folder /dev/null/take.partial");
  EXPECT_NE(r.error().message.find("Not a directory"), std::string::npos) << r.error().message;
}

TEST(RecordingWriter, ParentIsReadOnly) {
  if (::geteuid() == 0) GTEST_SKIP() << "root writes into read-only folders";
  const fs::path root = test::scratch_dir("writer_readonly");
  fs::permissions(root, fs::perms::owner_read | fs::perms::owner_exec);
  const auto ro = RecordingWriter::open(root / "take", {});
  fs::permissions(root, fs::perms::owner_all);
  expect_error(ro, root / "take", 0, "cannot create the recording's temporary folder");
  EXPECT_NE(ro.error().message.find("Permission denied"), std::string::npos) << ro.error().message;
}

TEST(RecordingWriter, RefusesWhatTheReaderWould) {
  const fs::path root = test::scratch_dir("writer_refuses");
  auto w = RecordingWriter::open(root / "take", {});
  ASSERT_TRUE(w.ok()) << w.error().message;
  ASSERT_TRUE(w->write(make_frame(0, 32, 24, 32, 24)).ok());
  const std::string frame1 = (root / "take").string() + ": frame 1";

  core::SensorFrame f = make_frame(1, 32, 24, 32, 24);
  f.bodies.bodies[0].joints[5].p_D.x() = std::numeric_limits<double>::quiet_NaN();
  Status s = w->write(f);
  expect_error(s, frame1 + ", body 0, joint ElbowLeft", 0, "not finite");

  f = make_frame(1, 32, 24, 32, 24);
  f.bodies.timestamp_us = 0;
  expect_error(w->write(f), frame1, 0, "timestamp does not increase");

  f = make_frame(1, 32, 24, 48, 24);
  expect_error(w->write(f), frame1, 0,
               "colour image size differs from frame 0 (got 48 x 24, expected 32 x 24)");
  f = make_frame(1, 32, 24, 0, 0);
  expect_error(w->write(f), frame1, 0, "colour image is missing but frame 0 had one");
  f = make_frame(1, 32, 32, 32, 24);
  expect_error(w->write(f), frame1, 0, "depth image size differs from frame 0");

  f = make_frame(1, 32, 24, 32, 24);
  f.depth.mm.pop_back();
  expect_error(w->write(f), frame1, 0, "depth image holds 767 values for 32 x 24");
  f = make_frame(1, 32, 24, 32, 24);
  f.body_slot.clear();
  expect_error(w->write(f), frame1, 0, "body_slot has 0 entries for 1 bodies");
  f = make_frame(1, 32, 24, 32, 24);
  f.body_slot[0] = 6;
  expect_error(w->write(f), frame1 + ", body 0", 0,
               "body slot is out of range (got 6, expected 0 to 5)");
  f = make_frame(1, 32, 24, 32, 24);
  f.body_index.index[33] = 7;
  expect_error(w->write(f), frame1, 0, "body-index pixel (1, 1) is not a body slot (got 7");
  f = make_frame(2, 32, 24, 32, 24);
  f.body_slot[1] = f.body_slot[0];
  f.bodies.timestamp_us = make_frame(1, 0, 0, 0, 0).bodies.timestamp_us;
  expect_error(w->write(f), frame1 + ", body 1", 0, "body slot 3 is also body 0's");

  // A refused frame changes nothing: the take goes on and reads back.
  ASSERT_TRUE(w->write(make_frame(1, 32, 24, 32, 24)).ok());
  ASSERT_TRUE(w->finish().ok());
  auto source = open_source(root / "take");
  ASSERT_TRUE(source.ok()) << source.error().message;
  const auto frames = read_all(**source);
  ASSERT_TRUE(frames.ok()) << frames.error().message;
  EXPECT_EQ(frames->size(), 2u);

  // Body index and depth share the depth grid.
  auto w2 = RecordingWriter::open(root / "grid", {});
  ASSERT_TRUE(w2.ok());
  f = make_frame(0, 32, 24, 0, 0);
  f.body_index.resize(16, 12);
  expect_error(w2->write(f), (root / "grid").string() + ": frame 0", 0,
               "body-index image size differs from the depth image");
}

TEST(RecordingWriter, OptionsAreValidated) {
  const fs::path dir = test::scratch_dir("writer_options") / "take";
  RecordingWriterOptions o;
  EXPECT_TRUE(o.validate().ok());
  o.jpeg_quality = 0;
  expect_error(RecordingWriter::open(dir, o), dir, 0,
               "jpeg_quality is out of range (got 0, expected 1 to 100)");
  o = {};
  o.png_compression = 10;
  expect_error(o.validate(), "recording writer options", 0,
               "png_compression is out of range (got 10");
  o = {};
  o.nominal_fps = 0;
  expect_error(o.validate(), "recording writer options", 0, "nominal_fps is not a positive rate");
  EXPECT_FALSE(fs::exists(dir.string() + ".partial"));
}

// ---- One test per documented reading error ----------------------------------------------------

class RecordingV2Errors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::scratch_dir("take") / "take";
    ASSERT_TRUE(write_take(dir_, make_take(4), options_).ok());
    manifest_ = nlohmann::json::parse(read_text(dir_ / "manifest.json"));
  }
  // Plays the whole take; the first error.
  Status play() {
    auto source = open_source(dir_);
    if (!source) return source.error();
    auto frames = read_all(**source);
    if (!frames) return frames.error();
    return {};
  }
  Status play_with_manifest(const nlohmann::json& m) {
    write_text(dir_ / "manifest.json", m.dump(2));
    return play();
  }
  fs::path depth(int f) const { return dir_ / "depth" / ("00000" + std::to_string(f) + ".png"); }
  fs::path index(int f) const {
    return dir_ / "body_index" / ("00000" + std::to_string(f) + ".png");
  }

  RecordingWriterOptions options_;
  fs::path dir_;
  nlohmann::json manifest_;
};

TEST_F(RecordingV2Errors, SetUpIsValid) {
  const Status s = play();
  EXPECT_TRUE(s.ok()) << s.error().message;
}

TEST_F(RecordingV2Errors, MissingPng) {
  fs::remove(depth(2));
  const Status s = play();
  expect_error(s, depth(2), 0, "frame 2 depth image cannot be read (got No such file or directory");
  // Frames before the bad one play; the error stays until rewind.
  auto source = open_source(dir_);
  ASSERT_TRUE(source.ok());
  core::SensorFrame frame;
  EXPECT_TRUE((*source)->next(frame).value());
  EXPECT_TRUE((*source)->next(frame).value());
  EXPECT_FALSE((*source)->next(frame).ok());
  EXPECT_FALSE((*source)->next(frame).ok());
  ASSERT_TRUE((*source)->rewind().ok());
  EXPECT_TRUE((*source)->next(frame).value());
  EXPECT_EQ(frame.index, 0);
}

TEST_F(RecordingV2Errors, UnreadablePng) {
  write_text(index(1), "not a png at all");
  expect_error(play(), index(1), 0, "frame 1 body-index image is not a readable image");
  write_text(index(1), "\x89PNG\r\n\x1a\n and then garbage");
  expect_error(play(), index(1), 0, "frame 1 body-index image is not a readable image");
  write_text(index(1), "");
  expect_error(play(), index(1), 0, "frame 1 body-index image is empty");
  // A truncated PNG.
  const std::string png = read_text(depth(0));
  write_text(depth(0), png.substr(0, png.size() / 2));
  expect_error(play(), depth(0), 0, "frame 0 depth image is not a readable image");
}

TEST_F(RecordingV2Errors, WrongImageType) {
  cv::imwrite(depth(1).string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(7)));
  expect_error(play(), depth(1), 0,
               "frame 1 depth image has the wrong size or type (got 64 x 48, 8-bit, 1 channel, "
               "expected 64 x 48, 16-bit, 1 channel");
  cv::imwrite(depth(1).string(), cv::Mat(40, 64, CV_16UC1, cv::Scalar(7)));
  expect_error(play(), depth(1), 0, "(got 64 x 40, 16-bit, 1 channel");
  cv::imwrite(depth(1).string(), cv::Mat(48, 64, CV_16UC1, cv::Scalar(7)));
  ASSERT_TRUE(play().ok());
  cv::imwrite(index(3).string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(7, 7, 7)));
  expect_error(
      play(), index(3), 0,
      "frame 3 body-index image has the wrong size or type (got 64 x 48, 8-bit, 3 channels");
}

TEST_F(RecordingV2Errors, BodyIndexSlotOutOfRange) {
  cv::Mat bad(48, 64, CV_8UC1, cv::Scalar(255));
  bad.at<std::uint8_t>(5, 9) = 6;
  cv::imwrite(index(2).string(), bad);
  expect_error(
      play(), index(2), 0,
      "frame 2 body-index pixel (9, 5) is not a body slot (got 6, expected 0 to 5, or 255");
}

TEST_F(RecordingV2Errors, BodySlotsFile) {
  const fs::path slots = dir_ / "body_slots.csv";
  const std::string good = read_text(slots);
  const std::string id0 = std::to_string(kId0);
  write_text(slots, "frame,body_id,slot\n1," + id0 + ",3\n2," + id0 + ",3\n2," +
                        std::to_string(kId0 + 1) + ",6\n");
  expect_error(play(), slots, 4, "slot is out of range (got 6, expected 0 to 5)");
  write_text(slots, "frame,body_id,slot\n1," + id0 + ",3\n2," + id0 + ",3\n2," +
                        std::to_string(kId0 + 1) + ",3\n");
  expect_error(play(), slots, 4, "slot is already taken in this frame (got 3");
  write_text(slots, "frame,body_id,slot\n1," + id0 + ",3\n2," + id0 + ",3\n");
  expect_error(play(), slots, 3,
               "file ends before the slot of frame 2, body " + std::to_string(kId0 + 1));
  write_text(slots, good + "3," + id0 + ",1\n");
  expect_error(play(), slots, 5, "row after the last body");
  write_text(slots, "frame,body_id,slot\n1,17,3\n");
  expect_error(
      play(), slots, 2,
      "row does not follow bodies.csv (got frame 1, body 17, expected frame 1, body " + id0);
  write_text(slots, "frame,slot\n");
  expect_error(play(), slots, 1, "header does not match");
  // Without the file the slots are unknown: body_slot stays empty.
  manifest_["streams"]["body_slots"] = nullptr;
  auto m = manifest_;
  write_text(dir_ / "manifest.json", m.dump(2));
  auto source = open_source(dir_);
  ASSERT_TRUE(source.ok()) << source.error().message;
  core::SensorFrame frame;
  ASSERT_TRUE((*source)->next(frame).value());
  ASSERT_TRUE((*source)->next(frame).value());
  EXPECT_EQ(frame.bodies.bodies.size(), 1u);
  EXPECT_TRUE(frame.body_slot.empty());
  EXPECT_FALSE(frame.body_index.empty());
}

TEST_F(RecordingV2Errors, VideoShorterThanTheTake) {
  const fs::path other = dir_.parent_path() / "short";
  ASSERT_TRUE(write_take(other, make_take(2)).ok());
  fs::copy_file(other / "color.mp4", dir_ / "color.mp4", fs::copy_options::overwrite_existing);
  expect_error(play(), dir_ / "color.mp4", 0,
               "frame 2 colour video ends early (got 2 frames, expected frame_count 4 frames)");
}

TEST_F(RecordingV2Errors, VideoOfAnotherSize) {
  const fs::path other = dir_.parent_path() / "big";
  ASSERT_TRUE(write_take(other, make_take(4, 64, 48, 96, 64)).ok());
  fs::copy_file(other / "color.mp4", dir_ / "color.mp4", fs::copy_options::overwrite_existing);
  expect_error(play(), dir_ / "color.mp4", 0,
               "frame 0 colour video frame has the wrong size or type (got 96 x 64");
}

TEST_F(RecordingV2Errors, VideoMissingOrBroken) {
  fs::remove(dir_ / "color.mp4");
  expect_error(play(), dir_ / "color.mp4", 0, "colour video is missing");
  write_text(dir_ / "color.mp4", "not a video");
  expect_error(play(), dir_ / "color.mp4", 0, "cannot open the colour video");
}

TEST_F(RecordingV2Errors, JpegOfAnotherSize) {
  dir_ = dir_.parent_path() / "jpeg";
  RecordingWriterOptions o;
  o.colour = ColourEncoding::Jpeg;
  ASSERT_TRUE(write_take(dir_, make_take(3), o).ok());
  ASSERT_TRUE(play().ok());
  const fs::path jpg = dir_ / "color" / "000001.jpg";
  cv::imwrite(jpg.string(), cv::Mat(60, 80, CV_8UC3, cv::Scalar(1, 2, 3)));
  expect_error(play(), jpg, 0,
               "frame 1 colour image has the wrong size or type (got 80 x 60, 8-bit, 3 channels, "
               "expected 64 x 48, 8-bit, 3 channels");
  cv::imwrite(jpg.string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(1)));
  expect_error(play(), jpg, 0, "(got 64 x 48, 8-bit, 1 channel");
  fs::remove(jpg);
  expect_error(play(), jpg, 0, "frame 1 colour image cannot be read");
}

TEST_F(RecordingV2Errors, PathsStayInsideTheFolder) {
  const fs::path mf = dir_ / "manifest.json";
  for (const char* key : {"depth", "body_index", "color"}) {
    for (const char* path : {"../depth/%06d.png", "/tmp/%06d.png", "a/../../%06d.png"}) {
      auto m = manifest_;
      m["streams"][key] = path;
      expect_error(
          play_with_manifest(m), mf, 0,
          "\"streams\".\"" + std::string(key) + "\" is not a file inside the recording folder");
    }
  }
  auto m = manifest_;
  m["streams"]["body_slots"] = "../slots.csv";
  expect_error(play_with_manifest(m), mf, 0, "\"streams\".\"body_slots\" is not a file inside");
  m = manifest_;
  m["streams"]["bodies"] = "/etc/passwd";
  expect_error(play_with_manifest(m), mf, 0, "\"streams\".\"bodies\" is not a file inside");
}

TEST_F(RecordingV2Errors, StreamPatternsAndSizes) {
  const fs::path mf = dir_ / "manifest.json";
  for (const char* bad :
       {"depth/frame.png", "depth/%06d.jpg", "depth/%06d_%06d.png", "%06d/x.png", "depth/%d.png"}) {
    auto m = manifest_;
    m["streams"]["depth"] = bad;
    expect_error(play_with_manifest(m), mf, 0,
                 "\"streams\".\"depth\" is not a supported file pattern");
  }
  auto m = manifest_;
  m["streams"]["color"] = 3;
  expect_error(play_with_manifest(m), mf, 0, "\"streams\".\"color\" is not a file name");
  m = manifest_;
  m["images"].erase("depth");
  expect_error(play_with_manifest(m), mf, 0, "\"depth\" is missing");
  m = manifest_;
  m.erase("images");
  expect_error(play_with_manifest(m), mf, 0, "\"images\" is missing");
  m = manifest_;
  m["images"]["color"]["width"] = 0;
  expect_error(play_with_manifest(m), mf, 0,
               "\"images\".\"color\".\"width\" is not an image size (got 0");
  m = manifest_;
  m["images"]["body_index"]["height"] = 40;
  expect_error(play_with_manifest(m), mf, 0,
               "\"images\".\"body_index\" differs in size from the depth images");
  m = manifest_;
  m["streams"]["body_index"] = nullptr;
  expect_error(play_with_manifest(m), mf, 0,
               "\"streams\".\"body_slots\" is given without a body index");
  // The manifest's sizes are what frames are checked against.
  m = manifest_;
  m["images"]["depth"]["width"] = 32;
  m["images"]["body_index"]["width"] = 32;
  expect_error(play_with_manifest(m), depth(0), 0,
               "(got 64 x 48, 16-bit, 1 channel, expected 32 x 48");
}

TEST_F(RecordingV2Errors, UnsupportedVersion) {
  auto m = manifest_;
  m["version"] = 3;
  expect_error(play_with_manifest(m), dir_ / "manifest.json", 0,
               "\"version\" is not supported (got 3, expected 1 or 2)");
  expect_error(read_recording(dir_), dir_ / "manifest.json", 0, "\"version\" is not supported");
}

}  // namespace
}  // namespace anatomirror::io
