#include "anatomirror/io/recording.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "anatomirror/io/readers.hpp"
#include "io/io_fixtures.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using core::JointId;
using core::TrackingState;
using test::expect_error;
using test::read_text;
using test::replace_line;
using test::write_text;

// A seeded stream with awkward values: empty frames, two bodies, 64-bit ids, random
// positions and orientations, every tracking state.
core::BodyStream random_stream(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  core::BodyStream s;
  s.source = "synthetic, seed " + std::to_string(seed) + ", with \"quotes\" and ünïcode";
  s.nominal_fps = 29.97;
  std::int64_t t = -5000;
  for (int f = 0; f < 12; ++f) {
    core::BodyFrame frame;
    t += 33333 + static_cast<std::int64_t>(rng() % 50);
    frame.timestamp_us = t;
    const int bodies = f % 4 == 0 ? 0 : 1 + f % 2;
    for (int b = 0; b < bodies; ++b) {
      core::Body body;
      body.id = b == 0 ? std::numeric_limits<std::uint64_t>::max() : 72057594037931101ULL;
      for (core::Joint& j : body.joints) {
        j.p_D = Eigen::Vector3d(u(rng), u(rng), 2.5 + u(rng)) * (1 + 1e-7 * u(rng));
        j.q_DJ = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
        j.state = static_cast<TrackingState>(rng() % 3);
      }
      frame.bodies.push_back(body);
    }
    s.frames.push_back(frame);
  }
  return s;
}

void expect_same(const core::BodyStream& a, const core::BodyStream& b) {
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.nominal_fps, b.nominal_fps);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t f = 0; f < a.frames.size(); ++f) {
    ASSERT_EQ(a.frames[f].timestamp_us, b.frames[f].timestamp_us);
    ASSERT_EQ(a.frames[f].bodies.size(), b.frames[f].bodies.size()) << "frame " << f;
    for (std::size_t i = 0; i < a.frames[f].bodies.size(); ++i) {
      const core::Body& x = a.frames[f].bodies[i];
      const core::Body& y = b.frames[f].bodies[i];
      EXPECT_EQ(x.id, y.id);
      for (int j = 0; j < core::kJointCount; ++j) {
        EXPECT_EQ(x.joints[j].p_D, y.joints[j].p_D) << "positions must round-trip exactly";
        EXPECT_EQ(x.joints[j].state, y.joints[j].state);
        // Same rotation up to sign; stored unnormalised values may differ in the last bit.
        EXPECT_NEAR(std::abs(x.joints[j].q_DJ.dot(y.joints[j].q_DJ)), 1.0, 1e-12);
        EXPECT_LT((x.joints[j].q_DJ.coeffs() - y.joints[j].q_DJ.coeffs()).norm(), 1e-12);
      }
    }
  }
}

TEST(Recording, RoundTripIsExact) {
  const fs::path dir = test::scratch_dir("recording_round_trip") / "rec";
  const core::BodyStream s = random_stream(42);
  const Status w = write_recording(dir, s);
  ASSERT_TRUE(w.ok()) << w.error().message;
  const Result<core::BodyStream> r = read_recording(dir);
  ASSERT_TRUE(r.ok()) << r.error().message;
  expect_same(s, *r);
  EXPECT_TRUE(r->frames[0].bodies.empty());
  EXPECT_TRUE(r->frames[8].bodies.empty());
  EXPECT_EQ(r->frames[1].bodies.size(), 2u);
}

TEST(Recording, EmptyStreamRoundTrips) {
  const fs::path dir = test::scratch_dir("recording_empty");
  core::BodyStream s;
  ASSERT_TRUE(write_recording(dir, s).ok());
  const auto r = read_recording(dir);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_TRUE(r->frames.empty());
}

TEST(Recording, RealNtuFileRoundTrips) {
  const fs::path ntu = test::shared_data() / "ntu_skeleton" / "S001C003P008R002A058.skeleton";
  ANATOMIRROR_REQUIRE_DATA(ntu);
  const auto s = read_ntu_skeleton(ntu);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const fs::path dir = test::scratch_dir("recording_ntu");
  ASSERT_TRUE(write_recording(dir, *s).ok());
  const auto r = read_recording(dir);
  ASSERT_TRUE(r.ok()) << r.error().message;
  expect_same(*s, *r);
}

TEST(Recording, RewritingReplacesTheOldRecording) {
  const fs::path dir = test::scratch_dir("recording_rewrite");
  ASSERT_TRUE(write_recording(dir, random_stream(1)).ok());
  const core::BodyStream second = random_stream(2);
  ASSERT_TRUE(write_recording(dir, second).ok());
  const auto r = read_recording(dir);
  ASSERT_TRUE(r.ok()) << r.error().message;
  expect_same(second, *r);
  EXPECT_FALSE(fs::exists(dir / "bodies.csv.tmp"));
}

TEST(Recording, ManifestDescribesTheFolder) {
  const fs::path dir = test::scratch_dir("recording_manifest");
  ASSERT_TRUE(write_recording(dir, random_stream(3)).ok());
  const nlohmann::json m = nlohmann::json::parse(read_text(dir / "manifest.json"));
  EXPECT_EQ(m["format"], "anatomirror-recording");
  EXPECT_EQ(m["version"], kRecordingFormatVersion);
  EXPECT_TRUE(m["software_version"].is_string());
  EXPECT_FALSE(m["software_version"].get<std::string>().empty());
  EXPECT_EQ(m["frame_count"], 12);
  EXPECT_EQ(m["nominal_fps"], 29.97);
  EXPECT_EQ(m["units"]["position"], "m");
  EXPECT_EQ(m["units"]["time"], "us");
  EXPECT_EQ(m["cameras"]["depth"]["width"], 512);
  EXPECT_EQ(m["cameras"]["depth"]["fx"], core::kinect_v2_depth().fx);
  EXPECT_EQ(m["cameras"]["color"]["height"], 1080);
  ASSERT_EQ(m["joints"].size(), 25u);
  for (int j = 0; j < core::kJointCount; ++j) {
    EXPECT_EQ(m["joints"][j], std::string(core::joint_name(core::joint_at(j))));
  }
  EXPECT_EQ(m["streams"]["bodies"], "bodies.csv");
  EXPECT_TRUE(m["streams"]["depth"].is_null());
  EXPECT_TRUE(m["streams"]["color"].is_null());
  EXPECT_TRUE(m["streams"]["body_index"].is_null());
  // bodies.csv: header, then one row per body per frame, one row per empty frame.
  const auto lines = test::lines_of(read_text(dir / "bodies.csv"));
  EXPECT_EQ(lines[0].substr(0, 44), "frame,timestamp_us,body_id,SpineBase_x,Spine");
  EXPECT_EQ(lines.size(), 1u + 3 /*empty*/ + 3 * 1 + 6 * 2);
}

TEST(Recording, WriterRejectsWhatTheReaderWould) {
  const fs::path dir = test::scratch_dir("recording_writer");
  core::BodyStream s = random_stream(4);
  s.frames[3].bodies[0].joints[5].p_D.x() = std::nan("");
  const Status nan = write_recording(dir / "a", s);
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.error().message.find("frame 3, body 0, joint ElbowLeft"), std::string::npos)
      << nan.error().message;
  EXPECT_FALSE(fs::exists(dir / "a" / "manifest.json"));

  s = random_stream(4);
  s.frames[5].timestamp_us = s.frames[4].timestamp_us;
  const Status time = write_recording(dir / "b", s);
  ASSERT_FALSE(time.ok());
  EXPECT_NE(time.error().message.find("timestamp does not increase"), std::string::npos)
      << time.error().message;

  s = random_stream(4);
  s.frames[1].bodies[1].joints[0].q_DJ.coeffs() *= 2.0;
  const Status q = write_recording(dir / "c", s);
  ASSERT_FALSE(q.ok());
  EXPECT_NE(q.error().message.find(
                "frame 1, body 1, joint SpineBase: orientation is not a unit quaternion"),
            std::string::npos)
      << q.error().message;

  write_text(dir / "file", "x");
  const Status not_folder = write_recording(dir / "file", random_stream(4));
  ASSERT_FALSE(not_folder.ok());
  EXPECT_NE(not_folder.error().message.find("cannot create the recording folder"),
            std::string::npos);
}

// ---- One test per documented error -------------------------------------------------------

class RecordingErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::scratch_dir(std::string("rec_") +
                             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    core::BodyStream s = random_stream(9);
    s.frames.resize(3);  // frame 0 empty (line 2), frame 1 two bodies (3, 4), frame 2 one body (5)
    ASSERT_TRUE(write_recording(dir_, s).ok());
    manifest_ = nlohmann::json::parse(read_text(dir_ / "manifest.json"));
    bodies_ = read_text(dir_ / "bodies.csv");
  }
  Result<core::BodyStream> with_manifest(const nlohmann::json& m) {
    write_text(dir_ / "manifest.json", m.dump(2));
    return read_recording(dir_);
  }
  Result<core::BodyStream> with_bodies(const std::string& text) {
    write_text(dir_ / "bodies.csv", text);
    return read_recording(dir_);
  }
  std::string with_field(int line, std::size_t k, const std::string& value) {
    return replace_line(
        bodies_, line,
        test::replace_field(test::lines_of(bodies_)[static_cast<std::size_t>(line - 1)], k, value,
                            ','));
  }
  fs::path manifest_file() const { return dir_ / "manifest.json"; }
  fs::path bodies_file() const { return dir_ / "bodies.csv"; }

  fs::path dir_;
  nlohmann::json manifest_;
  std::string bodies_;
};

TEST_F(RecordingErrors, SetUpIsValid) {
  const auto r = read_recording(dir_);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->frames.size(), 3u);
}

TEST_F(RecordingErrors, MissingFolder) {
  expect_error(read_recording(dir_ / "nope"), dir_ / "nope", 0, "no such file or directory");
  expect_error(read_recording(dir_ / "bodies.csv"), dir_ / "bodies.csv", 0,
               "not a recording folder");
}

TEST_F(RecordingErrors, MissingManifest) {
  fs::remove(manifest_file());
  expect_error(read_recording(dir_), manifest_file(), 0, "missing");
}

TEST_F(RecordingErrors, MissingBodies) {
  fs::remove(bodies_file());
  expect_error(read_recording(dir_), bodies_file(), 0, "no such file or directory");
}

TEST_F(RecordingErrors, InvalidJsonGivesTheBytePosition) {
  write_text(manifest_file(), "{\"format\": \"anatomirror-recording\",, }");
  const auto r = read_recording(dir_);
  expect_error(r, manifest_file(), 0, "invalid JSON at byte 36");
  write_text(manifest_file(), "");
  expect_error(read_recording(dir_), manifest_file(), 0, "invalid JSON at byte");
}

TEST_F(RecordingErrors, WrongFormatName) {
  manifest_["format"] = "something-else";
  expect_error(with_manifest(manifest_), manifest_file(), 0,
               "\"format\" is not an anatomirror recording");
  manifest_.erase("format");
  expect_error(with_manifest(manifest_), manifest_file(), 0, "\"format\" is missing");
  expect_error(with_manifest(nlohmann::json::array()), manifest_file(), 0, "not a JSON object");
}

TEST_F(RecordingErrors, UnsupportedVersion) {
  manifest_["version"] = 3;
  const auto r = with_manifest(manifest_);
  expect_error(r, manifest_file(), 0, "\"version\" is not supported (got 3, expected 1 or 2)");
  manifest_["version"] = "1";
  expect_error(with_manifest(manifest_), manifest_file(), 0, "\"version\" is not supported");
}

TEST_F(RecordingErrors, JointNamesMustMatch) {
  manifest_["joints"][3] = "Hed";
  expect_error(with_manifest(manifest_), manifest_file(), 0,
               "\"joints\"[3] does not match (got \"Hed\", expected \"Head\")");
  manifest_["joints"].erase(3);
  expect_error(with_manifest(manifest_), manifest_file(), 0,
               "\"joints\" is not a list of 25 names");
}

TEST_F(RecordingErrors, UnsupportedUnits) {
  manifest_["units"]["position"] = "mm";
  expect_error(with_manifest(manifest_), manifest_file(), 0,
               "\"units\".\"position\" is not supported");
}

TEST_F(RecordingErrors, BodiesPathMustStayInTheFolder) {
  manifest_["streams"]["bodies"] = "../elsewhere.csv";
  expect_error(with_manifest(manifest_), manifest_file(), 0,
               "is not a file inside the recording folder");
}

TEST_F(RecordingErrors, FrameCountMismatch) {
  manifest_["frame_count"] = 4;
  expect_error(with_manifest(manifest_), bodies_file(), 5,
               "frame count differs from manifest.json");
}

TEST_F(RecordingErrors, EmptyBodies) {
  expect_error(with_bodies(""), bodies_file(), 1, "file is empty");
}

TEST_F(RecordingErrors, HeaderMismatch) {
  expect_error(with_bodies(with_field(1, 4, "SpineBase_why")), bodies_file(), 1,
               "header column 5 does not match");
}

TEST_F(RecordingErrors, BadRows) {
  expect_error(with_bodies(with_field(3, 3, "0.5x")), bodies_file(), 3,
               "SpineBase_x is not a number");
  expect_error(with_bodies(with_field(4, 2, "-1")), bodies_file(), 4,
               "body_id is not an unsigned integer");
  const std::string row = test::lines_of(bodies_)[2];
  expect_error(with_bodies(replace_line(bodies_, 3, row.substr(0, row.rfind(',')))), bodies_file(),
               3, "wrong number of columns");
  expect_error(with_bodies(bodies_.substr(0, bodies_.size() - 20)), bodies_file(), 5,
               "wrong number of columns");
  expect_error(with_bodies(with_field(2, 5, "1")), bodies_file(), 2,
               "row without body_id has a value");
  expect_error(with_bodies(with_field(4, 0, "3")), bodies_file(), 4, "frame index out of sequence");
}

TEST_F(RecordingErrors, NanValue) {
  expect_error(with_bodies(with_field(3, 4, "nan")), bodies_file(), 3, "SpineBase_y is not finite");
}

TEST_F(RecordingErrors, BadState) {
  expect_error(with_bodies(with_field(3, 10, "7")), bodies_file(), 3,
               "SpineBase_state is not a tracking state");
}

TEST_F(RecordingErrors, NonUnitOrientation) {
  expect_error(with_bodies(with_field(3, 6, "5")), bodies_file(), 3,
               "SpineBase orientation is not a unit quaternion");
}

TEST_F(RecordingErrors, TimestampsMustIncrease) {
  const std::string t0 = test::replace_field(test::lines_of(bodies_)[1], 1, "0", ',');
  std::string text = replace_line(bodies_, 2, t0);
  const std::string frame1 = test::lines_of(bodies_)[2];
  text = replace_line(text, 3, test::replace_field(frame1, 1, "0", ','));
  expect_error(with_bodies(text), bodies_file(), 3, "timestamp_us does not increase");
  expect_error(with_bodies(with_field(4, 1, "1")), bodies_file(), 4,
               "timestamp_us differs within frame 1");
}

}  // namespace
}  // namespace anatomirror::io
