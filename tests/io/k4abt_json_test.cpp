// The Body Tracking SDK offline processor's JSON (io/mkv.hpp): the mapping onto the 25 joints
// (shared with the Azure CSV reader), one test per documented error, and a JSON beside the real
// recording.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/io/mkv.hpp"
#include "io/azure_joints.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

// A body whose Azure joint k sits at (10k, −20k − 100, 1500 + k) mm, identity orientations.
json body(int id, int joints = 32) {
  json b;
  b["body_id"] = id;
  b["joint_positions"] = json::array();
  b["joint_orientations"] = json::array();
  for (int k = 0; k < joints; ++k) {
    b["joint_positions"].push_back({10.0 * k, -20.0 * k - 100.0, 1500.0 + k});
    b["joint_orientations"].push_back({1.0, 0.0, 0.0, 0.0});
  }
  return b;
}

json frame(std::int64_t t, std::vector<json> bodies) {
  json f;
  f["timestamp_usec"] = t;
  f["frame_id"] = 0;
  f["num_bodies"] = bodies.size();
  f["bodies"] = bodies;
  return f;
}

json document(std::vector<json> frames) {
  json d;
  d["k4abt_sdk_version"] = "1.1.2";
  d["source_file"] = "recording.mkv";
  d["joint_names"] = json::array();
  for (std::string_view n : detail::kAzureJointNames) d["joint_names"].push_back(std::string(n));
  d["frames"] = frames;
  return d;
}

Result<core::BodyStream> parse(const json& d) { return parse_k4abt_json(d.dump(), "bt.json"); }

void expect_error(const std::string& text, const std::string& needle) {
  const Result<core::BodyStream> r = parse_k4abt_json(text, "bt.json");
  ASSERT_FALSE(r.ok()) << "expected an error containing: " << needle;
  EXPECT_EQ(r.error().message.rfind("bt.json: ", 0), 0u) << r.error().message;
  EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
}

TEST(K4abtJson, MapsThe32JointsOntoThe25AsTheCsvReaderDoes) {
  const Result<core::BodyStream> s = parse(document({frame(1000, {body(3)}), frame(34333, {body(3), body(4)})}));
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->frames.size(), 2u);
  EXPECT_EQ(s->frames[0].timestamp_us, 1000);
  ASSERT_EQ(s->frames[1].bodies.size(), 2u);
  const core::Body& b = s->frames[0].bodies[0];
  EXPECT_EQ(b.id, 3u);
  // PELVIS is Azure joint 0 at (0, −100, 1500) mm → D (−0, 0.1, 1.5) m.
  EXPECT_NEAR(b[core::JointId::SpineBase].p_D.x(), 0.0, 1e-12);
  EXPECT_NEAR(b[core::JointId::SpineBase].p_D.y(), 0.1, 1e-12);
  EXPECT_NEAR(b[core::JointId::SpineBase].p_D.z(), 1.5, 1e-12);
  // HEAD is Azure joint 26: (260, −620, 1526) mm → (−0.26, 0.62, 1.526) m.
  EXPECT_NEAR(b[core::JointId::Head].p_D.x(), -0.26, 1e-12);
  EXPECT_NEAR(b[core::JointId::Head].p_D.y(), 0.62, 1e-12);
  // SpineShoulder: the midpoint of CLAVICLE_LEFT (4) and CLAVICLE_RIGHT (11).
  EXPECT_NEAR(b[core::JointId::SpineShoulder].p_D.x(), -0.075, 1e-12);
  EXPECT_NEAR(b[core::JointId::SpineShoulder].p_D.z(), 1.5075, 1e-12);
  EXPECT_EQ(b[core::JointId::Head].state, core::TrackingState::Tracked);
  EXPECT_EQ(s->nominal_fps, 30.0);
}

TEST(K4abtJson, JointNamesInAnotherOrderAreFollowed) {
  json d = document({frame(0, {body(1)})});
  std::swap(d["joint_names"][0], d["joint_names"][26]);  // PELVIS ↔ HEAD columns
  const Result<core::BodyStream> s = parse(d);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_NEAR(s->frames[0].bodies[0][core::JointId::SpineBase].p_D.z(), 1.526, 1e-12);
  EXPECT_NEAR(s->frames[0].bodies[0][core::JointId::Head].p_D.z(), 1.5, 1e-12);
  json no_names = document({frame(0, {body(1)})});
  no_names.erase("joint_names");  // the SDK's order
  EXPECT_TRUE(parse(no_names).ok());
}

TEST(K4abtJson, WrongJointCounts) {
  expect_error(document({frame(0, {body(1, 31)})}).dump(), "frame 0 (timestamp_usec 0), body 0 (body_id 1): joint_positions: wrong joint count (got 31 joints");
  json d = document({frame(0, {body(1)})});
  d["joint_names"].erase(31);
  expect_error(d.dump(), "joint_names: wrong joint count (got 31 names");
  json e = document({frame(0, {body(1)})});
  e["frames"][0]["bodies"][0]["joint_positions"][5] = {1.0, 2.0};
  expect_error(e.dump(), "joint_positions[5] is not 3 numbers");
  json n = document({frame(0, {body(1)})});
  n["joint_names"][3] = "NECKLACE";
  expect_error(n.dump(), "unknown joint name");
}

TEST(K4abtJson, NaNsAndNonFiniteValues) {
  std::string text = document({frame(0, {body(1)})}).dump();
  expect_error(text.substr(0, text.find("1500.0")) + "NaN" + text.substr(text.find("1500.0") + 6), "not valid JSON");
  std::string inf = text;
  inf.replace(inf.find("1500.0"), 6, "1e999");
  expect_error(inf, "number overflow");  // nlohmann refuses it while parsing
  json far = document({frame(0, {body(1)})});
  far["frames"][0]["bodies"][0]["joint_positions"][0] = {0.0, 0.0, -5.0};
  expect_error(far.dump(), "PELVIS");
  json q = document({frame(0, {body(1)})});
  q["frames"][0]["bodies"][0]["joint_orientations"][2] = {2.0, 0.0, 0.0, 0.0};
  expect_error(q.dump(), "joint_orientations[2] is not a unit quaternion");
}

TEST(K4abtJson, TimeGoingBackwards) {
  expect_error(document({frame(5000, {}), frame(4000, {})}).dump(),
               "frame 1 (timestamp_usec 4000): time goes backwards (got 4000, expected more than frame 0's 5000)");
  expect_error(document({frame(5000, {}), frame(5000, {})}).dump(), "timestamp repeats");
  json neg = document({frame(-1, {})});
  expect_error(neg.dump(), "timestamp_usec is out of range");
}

TEST(K4abtJson, MismatchedBodyCounts) {
  json d = document({frame(0, {body(1), body(2)})});
  d["frames"][0]["num_bodies"] = 3;
  expect_error(d.dump(), "frame 0 (timestamp_usec 0): num_bodies does not match the bodies listed (got num_bodies 3, expected 2");
  expect_error(document({frame(0, {body(1), body(1)})}).dump(), "body_id repeats within the frame");
}

TEST(K4abtJson, StructuralErrors) {
  expect_error("{\"frames\": 3}", "frames is not an array");
  expect_error("{}", "frames is missing");
  expect_error("[1]", "not a JSON object");
  expect_error("{\"frames\": [{\"bodies\": []}]}", "frame 0: timestamp_usec is missing");
  expect_error("{\"frames\": [{\"timestamp_usec\": 1.5, \"bodies\": []}]}", "not a whole number");
  expect_error("{\"frames\": [{\"timestamp_usec\": 1}]}", "bodies is missing");
  expect_error(std::string(300, '[') + std::string(300, ']'), "deep");
  const Result<core::BodyStream> missing = read_k4abt_json(test::scratch_dir("k4abt") / "none.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("none.json"), std::string::npos);
}

// A JSON beside a copy of the real recording: found by name, its bodies on the capture they
// belong to; a JSON of another recording is an error naming its frame.
TEST(K4abtJson, BesideTheRealRecording) {
  const fs::path mkv = test::shared_data() / "azure_mkv" / "recording.mkv";
  ANATOMIRROR_REQUIRE_DATA(mkv);
  const fs::path dir = test::scratch_dir("k4abt");
  const fs::path copy = dir / "take.mkv";
  fs::copy_file(mkv, copy);
  std::ofstream(dir / "take.json") << document({frame(800222, {body(7)})}).dump();
  Result<std::unique_ptr<FrameSource>> s = open_source(copy);
  ASSERT_TRUE(s.ok()) << s.error().message;
  core::SensorFrame f;
  Result<bool> got = (*s)->next(f);
  ASSERT_TRUE(got.ok() && *got) << (got.ok() ? "" : got.error().message);
  ASSERT_EQ(f.bodies.bodies.size(), 1u);
  EXPECT_EQ(f.bodies.bodies[0].id, 7u);
  ASSERT_TRUE((*s)->body_stream());
  EXPECT_EQ((*s)->body_stream()->frames.size(), 1u);

  const fs::path other = dir / "other.json";
  std::ofstream(other) << document({frame(800222, {body(7)}), frame(833555, {body(7)})}).dump();
  Result<std::unique_ptr<FrameSource>> bad = open_source(copy, other);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("other.json: frame 1 (timestamp_usec 833555) falls on no capture"),
            std::string::npos)
      << bad.error().message;
  std::ofstream(dir / "broken.json") << "{\"frames\": [";
  Result<std::unique_ptr<FrameSource>> broken = open_source(copy, dir / "broken.json");
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.error().message.find("broken.json: not valid JSON"), std::string::npos) << broken.error().message;
}

}  // namespace
}  // namespace anatomirror::io
