// The OSC skeleton streams (io/osc.hpp): the decoder and the parser per schema and per malformed
// kind, the frame assembler's grouping rule, and the receiver on loopback (ephemeral ports, so
// parallel ctest runs never clash): frames complete, idle timeout, a flood of garbage with valid
// frames among it, a sender that restarts with new body ids.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/io/osc.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {

using core::JointId;

OscMessage msg(std::string address, std::string types, std::vector<OscArg> args) {
  return {std::move(address), std::move(types), std::move(args), 0};
}
OscArg f(double v) { return {'f', 0, v, {}}; }
OscArg i32(std::int64_t v) { return {'i', v, 0, {}}; }
OscArg str(std::string v) { return {'s', 0, 0, std::move(v)}; }

OscMessage kinect_joint(std::uint64_t id, std::string_view joint, double x, double y, double z,
                        std::string state = "Tracked") {
  return msg("/bodies/" + std::to_string(id) + "/joints/" + std::string(joint), "fffs", {f(x), f(y), f(z), str(state)});
}

OscEvent event_of(const OscMessage& m, OscSchema schema = OscSchema::Auto) {
  auto r = parse_osc_message(m, schema);
  if (const auto* e = std::get_if<OscParseError>(&r)) ADD_FAILURE() << e->message;
  return std::get<OscEvent>(r);
}

OscParseError refusal_of(const OscMessage& m, OscSchema schema = OscSchema::Auto) {
  auto r = parse_osc_message(m, schema);
  EXPECT_TRUE(std::holds_alternative<OscParseError>(r)) << m.address;
  return std::holds_alternative<OscParseError>(r) ? std::get<OscParseError>(r) : OscParseError{};
}

// A body whose joint j sits at (j, -j, 2 + j/100) cm, all Tracked except ThumbRight Inferred.
core::Body test_body(std::uint64_t id, double shift = 0.0) {
  core::Body b;
  b.id = id;
  for (int j = 0; j < core::kJointCount; ++j) {
    b.joints[j].p_D = {0.01 * j + shift, -0.01 * j, 2.0 + 0.0001 * j};
    b.joints[j].state = core::TrackingState::Tracked;
  }
  b[JointId::ThumbRight].state = core::TrackingState::Inferred;
  return b;
}

std::vector<OscMessage> decode(const std::vector<std::uint8_t>& d) {
  auto r = decode_osc_packet(d.data(), d.size());
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? *r : std::vector<OscMessage>{};
}

// ---- decoder ----------------------------------------------------------------------------

TEST(OscDecode, RoundTripsEveryArgumentType) {
  OscMessage m = msg("/a/b", "ihfdsSTFN",
                     {i32(-7), {'h', std::int64_t{1} << 40, 0, {}}, f(1.5), {'d', 0, 0.1, {}}, str("x"),
                      {'S', 0, 0, "sym"}, {'T', 0, 0, {}}, {'F', 0, 0, {}}, {'N', 0, 0, {}}});
  auto bytes = encode_osc_message(m);
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  const auto out = decode(*bytes);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].address, "/a/b");
  EXPECT_EQ(out[0].types, "ihfdsSTFN");
  EXPECT_EQ(out[0].args[0].i, -7);
  EXPECT_EQ(out[0].args[1].i, std::int64_t{1} << 40);
  EXPECT_EQ(out[0].args[2].f, 1.5);
  EXPECT_EQ(out[0].args[3].f, 0.1);
  EXPECT_EQ(out[0].args[4].s, "x");
  EXPECT_EQ(out[0].args[5].s, "sym");
}

TEST(OscDecode, ReadsNestedBundlesAndNumbersTheTopLevelOnes) {
  const auto a = *encode_osc_message(msg("/x", "i", {i32(1)}));
  auto bundle = [](const std::vector<std::vector<std::uint8_t>>& parts) {
    std::vector<std::uint8_t> b = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 0, 0, 0, 0, 1};
    for (const auto& p : parts) {
      const auto n = static_cast<std::uint32_t>(p.size());
      b.insert(b.end(), {std::uint8_t(n >> 24), std::uint8_t(n >> 16), std::uint8_t(n >> 8), std::uint8_t(n)});
      b.insert(b.end(), p.begin(), p.end());
    }
    return b;
  };
  const auto out = decode(bundle({a, bundle({a, a})}));
  ASSERT_EQ(out.size(), 3u);
  for (const auto& m : out) EXPECT_EQ(m.bundle, 1);
  // Nine deep is refused.
  std::vector<std::uint8_t> deep = a;
  for (int k = 0; k < 9; ++k) deep = bundle({deep});
  auto r = decode_osc_packet(deep.data(), deep.size());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("nested 9 deep"), std::string::npos) << r.error().message;
}

TEST(OscDecode, RefusesEachMalformedKindWithItsOffset) {
  auto fails = [](std::vector<std::uint8_t> d, const std::string& text) {
    auto r = decode_osc_packet(d.data(), d.size());
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.error().message.find(text), std::string::npos) << r.error().message;
  };
  fails({}, "empty datagram");
  fails({'/', 'a', 0}, "not a multiple of 4");
  fails({'x', 'y', 'z', 0}, "neither a message nor a bundle");
  fails({'#', 'b', 'u', 'n'}, "not a bundle");
  // A message whose type tag string has no terminator.
  fails({'/', 'a', 0, 0, ',', 'i', 'i', 'i'}, "not valid OSC");
  // Type tags promise an int, the data stop.
  fails({'/', 'a', 0, 0, ',', 'i', 0, 0}, "not valid OSC");
  // A bundle element longer than the bundle.
  std::vector<std::uint8_t> b = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 64};
  fails(b, "has size 64");
}

TEST(OscDecode, SeededMutationsNeverCrash) {
  core::BodyFrame frame;
  frame.bodies = {test_body(3)};
  const auto good = encode_compact_frame(frame, 5).front();
  std::mt19937 rng(22);
  int decoded = 0;
  for (int k = 0; k < 3000; ++k) {
    std::vector<std::uint8_t> d = good;
    const int edits = 1 + static_cast<int>(rng() % 8);
    for (int e = 0; e < edits; ++e) d[rng() % d.size()] = static_cast<std::uint8_t>(rng());
    if (rng() % 4 == 0) d.resize((rng() % d.size()) & ~std::size_t{3});
    auto r = decode_osc_packet(d.data(), d.size());
    if (!r.ok()) continue;
    ++decoded;
    for (const auto& m : *r) (void)parse_osc_message(m, OscSchema::Auto);
  }
  EXPECT_GT(decoded, 0);  // some mutations stay valid OSC and reach the parser
}

// ---- parser: KinectV2-OSC ----------------------------------------------------------------

TEST(OscKinectV2, ParsesAJointMessage) {
  const OscEvent e = event_of(kinect_joint(72057594037931101ull, "ElbowLeft", 0.25, -0.5, 2.0, "Inferred"));
  const auto& j = std::get<OscJointEvent>(e);
  EXPECT_EQ(j.schema, OscSchema::KinectV2);
  EXPECT_EQ(j.body_id, 72057594037931101ull);
  EXPECT_EQ(j.joint, JointId::ElbowLeft);
  EXPECT_EQ(j.p_D, Eigen::Vector3d(0.25, -0.5, 2.0));
  EXPECT_EQ(j.state, core::TrackingState::Inferred);
  // KinectV2-OSC before trackingState: fff, Tracked.
  const auto old = std::get<OscJointEvent>(event_of(msg("/bodies/1/joints/Head", "fff", {f(0), f(0), f(1)})));
  EXPECT_EQ(old.state, core::TrackingState::Tracked);
  // Hands: accepted, nothing to do.
  EXPECT_TRUE(std::holds_alternative<OscIgnoredEvent>(
      event_of(msg("/bodies/1/hands/Left", "ss", {str("Open"), str("High")}))));
}

TEST(OscKinectV2, RefusesEachInvalidKindNamingIt) {
  auto invalid = [](const OscMessage& m, const std::string& text) {
    const OscParseError e = refusal_of(m);
    EXPECT_EQ(e.kind, OscRefusal::Invalid) << e.message;
    EXPECT_NE(e.message.find(text), std::string::npos) << e.message;
  };
  invalid(kinect_joint(1, "Elbow", 0, 0, 1), "'Elbow' is not a Kinect v2 JointType");
  invalid(msg("/bodies/x1/joints/Head", "fffs", {f(0), f(0), f(1), str("Tracked")}), "body id 'x1'");
  invalid(kinect_joint(1, "Head", 0, 0, 1, "Lost"), "trackingState 'Lost'");
  invalid(msg("/bodies/1/joints/Head", "ffs", {f(0), f(0), str("Tracked")}), "expected f x, f y, f z");
  invalid(kinect_joint(1, "Head", 0, NAN, 1), "not finite");
  invalid(kinect_joint(1, "Head", 0, 0, 1e6), "beyond 100 m");
  invalid(msg("/bodies/1/hands/Middle", "ss", {str("Open"), str("High")}), "expected Left or Right");
  invalid(msg("/bodies/1/faces/Head", "f", {f(0)}), "expected joints or hands");
  invalid(msg("/bodies/1", "f", {f(0)}), "expected /bodies/{bodyId}/joints/{JointType}");
}

TEST(OscParse, RefusesUnknownAddressesAndOtherSchemas) {
  EXPECT_EQ(refusal_of(msg("/muse/eeg", "f", {f(1)})).kind, OscRefusal::UnknownAddress);
  EXPECT_EQ(refusal_of(msg("", "", {})).kind, OscRefusal::UnknownAddress);
  const OscParseError e = refusal_of(kinect_joint(1, "Head", 0, 0, 1), OscSchema::Anatomirror);
  EXPECT_EQ(e.kind, OscRefusal::UnknownAddress);
  EXPECT_NE(e.message.find("of anatomirror"), std::string::npos) << e.message;
}

// ---- parser: OSCeleton ------------------------------------------------------------------

TEST(OscOsceleton, UndoesTheDefaultNormalisation) {
  // x' = (1280 − X)/2560, y' = (1280 − Y)/2560, z' = Z·7.8125/10000 (mm): the centre at 1.28 m.
  const auto j = std::get<OscJointEvent>(event_of(msg("/joint", "sifff", {str("l_knee"), i32(3), f(0.5), f(0.5), f(1.0)})));
  EXPECT_EQ(j.schema, OscSchema::OSCeleton);
  EXPECT_EQ(j.body_id, 3u);
  EXPECT_EQ(j.joint, JointId::KneeLeft);
  EXPECT_NEAR(j.p_D.x(), 0.0, 1e-9);
  EXPECT_NEAR(j.p_D.y(), 0.0, 1e-9);
  EXPECT_NEAR(j.p_D.z(), 1.28, 1e-9);
  // Quartz Composer mode: the name and the user in the address.
  const auto q = std::get<OscJointEvent>(event_of(msg("/joint/neck/4", "fff", {f(0.25), f(0.5), f(2.0)})));
  EXPECT_EQ(q.joint, JointId::SpineShoulder);
  EXPECT_EQ(q.body_id, 4u);
  EXPECT_NEAR(q.p_D.x(), 0.64, 1e-6);
  // OpenNI joints Kinect v2 has not, and the user events: accepted, unused.
  EXPECT_TRUE(std::holds_alternative<OscIgnoredEvent>(
      event_of(msg("/joint", "sifff", {str("l_collar"), i32(1), f(0.5), f(0.5), f(1)}))));
  EXPECT_TRUE(std::holds_alternative<OscIgnoredEvent>(event_of(msg("/new_user", "i", {i32(1)}))));
}

TEST(OscOsceleton, ReadsTheKinectSdk2ForkInCentimetres) {
  OscMessage m = msg("/osceleton2/joint", "siiffffd",
                     {str("r_hand"), i32(0), i32(2), f(10), f(-20), f(150), f(0.5), {'d', 0, 1.7e12, {}}});
  const auto j = std::get<OscJointEvent>(event_of(m));
  EXPECT_EQ(j.joint, JointId::HandRight);
  EXPECT_EQ(j.body_id, 2u);
  EXPECT_NEAR(j.p_D.x(), 0.10, 1e-6);
  EXPECT_NEAR(j.p_D.y(), 0.20, 1e-6);  // y inverted
  EXPECT_NEAR(j.p_D.z(), 1.50, 1e-6);
  EXPECT_EQ(j.state, core::TrackingState::Inferred);  // confidence 0.5
}

TEST(OscOsceleton, RefusesEachInvalidKindNamingIt) {
  auto invalid = [](const OscMessage& m, const std::string& text) {
    const OscParseError e = refusal_of(m);
    EXPECT_EQ(e.kind, OscRefusal::Invalid) << e.message;
    EXPECT_NE(e.message.find(text), std::string::npos) << e.message;
  };
  invalid(msg("/joint", "sifff", {str("tail"), i32(1), f(0.5), f(0.5), f(1)}), "'tail' is not an OSCeleton joint");
  invalid(msg("/joint", "sff", {str("head0"), f(0.5), f(0.5)}), "kitchen mode");
  invalid(msg("/joint", "siff", {str("head"), i32(1), f(0.5), f(0.5)}), "expected sifff");
  invalid(msg("/joint", "sifff", {str("head"), i32(-1), f(0.5), f(0.5), f(1)}), "user -1");
  invalid(msg("/new_user", "s", {str("a")}), "expected i (user id)");
  invalid(msg("/osceleton2/joint", "siiffffd",
              {str("head"), i32(0), i32(1), f(0), f(0), f(100), f(2.0), {'d', 0, 0, {}}}),
          "confidence 2");
}

// ---- parser: the compact schema -----------------------------------------------------------

TEST(OscCompact, RoundTripsABodyWithStatesOrientationsAndTime) {
  core::BodyFrame frame;
  frame.timestamp_us = 1234567;
  frame.bodies = {test_body(72057594037931101ull), test_body(9, 1.0)};
  frame.bodies[0][JointId::WristLeft].q_DJ = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  frame.bodies[1][JointId::Head].state = core::TrackingState::NotTracked;
  const auto datagrams = encode_compact_frame(frame, 41);
  ASSERT_EQ(datagrams.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto ms = decode(datagrams[k]);
    ASSERT_EQ(ms.size(), 1u);
    const auto body = std::get<OscBodyEvent>(event_of(ms[0], OscSchema::Anatomirror));
    EXPECT_EQ(body.frame_number, 41);
    EXPECT_EQ(body.timestamp_us, 1234567);
    EXPECT_EQ(body.bodies_in_frame, 2);
    ASSERT_TRUE(body.body);
    EXPECT_EQ(body.body->id, frame.bodies[k].id);
    for (int j = 0; j < core::kJointCount; ++j) {
      EXPECT_LT((body.body->joints[j].p_D - frame.bodies[k].joints[j].p_D).norm(), 1e-6);  // float32
      EXPECT_EQ(body.body->joints[j].state, frame.bodies[k].joints[j].state);
      EXPECT_GT(std::abs(body.body->joints[j].q_DJ.dot(frame.bodies[k].joints[j].q_DJ)), 1 - 1e-6);
    }
  }
  // A frame with nobody: /anatomirror/frame.
  const auto empty = decode(encode_compact_frame(core::BodyFrame{}, 7)[0]);
  const auto e = std::get<OscBodyEvent>(event_of(empty[0]));
  EXPECT_FALSE(e.body);
  EXPECT_EQ(e.frame_number, 7);
  // The camera.
  const core::CameraModel c = core::kinect_v2_color();
  const auto cam = std::get<OscCameraEvent>(event_of(decode(encode_compact_camera(c, true))[0]));
  EXPECT_TRUE(cam.colour);
  EXPECT_EQ(cam.camera.width, c.width);
  EXPECT_NEAR(cam.camera.fx, c.fx, 1e-3);
  EXPECT_LT((cam.camera.t_KD - c.t_KD).norm(), 1e-6);
}

TEST(OscCompact, RefusesEachInvalidKindNamingIt) {
  core::BodyFrame frame;
  frame.bodies = {test_body(1)};
  const OscMessage good = decode(encode_compact_frame(frame, 1)[0])[0];
  auto invalid = [](const OscMessage& m, const std::string& text) {
    const OscParseError e = refusal_of(m);
    EXPECT_EQ(e.kind, OscRefusal::Invalid) << e.message;
    EXPECT_NE(e.message.find(text), std::string::npos) << e.message;
  };
  OscMessage m = good;
  m.args[0].i = 2;
  invalid(m, "version 2, expected 1");
  m = good;
  m.args[4].i = 0;
  invalid(m, "bodies 0");
  m = good;
  m.args[5].s = "TTT";
  invalid(m, "3 characters, expected 25");
  m = good;
  m.args[5].s[3] = 'X';
  invalid(m, "state of Head");
  m = good;
  m.args[6 + 3 * 4].f = INFINITY;
  invalid(m, "ShoulderLeft: coordinate");
  m = good;
  m.args[6 + 75].f = 10.0;  // SpineBase orientation w
  invalid(m, "SpineBase: orientation of norm");
  m = good;
  m.types.pop_back();
  m.args.pop_back();
  invalid(m, "expected ihhhis and 75 f");
  invalid(msg("/anatomirror/pose", "i", {i32(1)}), "unknown message 'pose'");
  invalid(msg("/anatomirror/frame", "ihhi", {i32(1), i32(0), i32(0), i32(2)}), "bodies 2, expected 0");
  OscMessage cam = decode(encode_compact_camera(core::kinect_v2_depth(), false))[0];
  cam.args[1].s = "infrared";
  invalid(cam, "camera 'infrared'");
}

// ---- assembler ----------------------------------------------------------------------------

void feed_kinect(OscAssembler& a, OscStats& s, const core::Body& b, std::int64_t t, int skip = -1) {
  for (int j = 0; j < core::kJointCount; ++j) {
    if (j == skip) continue;
    const auto& p = b.joints[j].p_D;
    a.add(event_of(kinect_joint(b.id, core::joint_name(core::joint_at(j)), p.x(), p.y(), p.z())), t + j, false, s);
  }
}

TEST(OscAssembler, AWholeBodyClosesItsFrameAtTheLastJoint) {
  OscAssembler a(0.010);
  OscStats s;
  feed_kinect(a, s, test_body(5), 1000);
  EXPECT_TRUE(a.ready().empty());  // the first frame: which bodies to wait for is not known yet
  a.poll(1000 + 24 + 9999, s);
  EXPECT_TRUE(a.ready().empty());
  a.poll(1000 + 24 + 10000, s);
  ASSERT_EQ(a.ready().size(), 1u);
  feed_kinect(a, s, test_body(5), 34333);
  ASSERT_EQ(a.ready().size(), 2u);  // then at its last joint, with no wait
  const core::BodyFrame& f = a.ready()[0];
  EXPECT_EQ(f.timestamp_us, 1000);  // the first datagram's arrival
  ASSERT_EQ(f.bodies.size(), 1u);
  EXPECT_NEAR(f.bodies[0][JointId::Head].p_D.x(), 0.03, 1e-6);
  EXPECT_EQ(a.ready()[1].timestamp_us, 34333);
  EXPECT_EQ(s.frames, 2);
  EXPECT_EQ(s.incomplete_bodies, 0);
}

TEST(OscAssembler, ALostDatagramClosesTheBodyWhenAJointRepeats) {
  OscAssembler a;
  OscStats s;
  feed_kinect(a, s, test_body(5), 0, core::index(JointId::Head));
  EXPECT_TRUE(a.ready().empty());
  feed_kinect(a, s, test_body(5), 33333);  // SpineBase again: the next frame began
  ASSERT_EQ(a.ready().size(), 2u);
  EXPECT_EQ(a.ready()[0].bodies[0][JointId::Head].state, core::TrackingState::NotTracked);
  EXPECT_EQ(s.incomplete_bodies, 1);
  EXPECT_LT(a.ready()[0].timestamp_us, a.ready()[1].timestamp_us);
}

TEST(OscAssembler, TwoBodiesShareAFrameOnceBothAreKnown) {
  OscAssembler a(0.010);
  OscStats s;
  for (int frame = 0; frame < 4; ++frame) {
    const std::int64_t t = frame * 33333;
    feed_kinect(a, s, test_body(1), t);
    feed_kinect(a, s, test_body(2), t + 100);
  }
  a.poll(4 * 33333 + 20000, s);
  // Each frame holds the two bodies of one sensor frame (the last one closed by the gap).
  ASSERT_EQ(a.ready().size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(a.ready()[k].bodies.size(), 2u);
    EXPECT_EQ(a.ready()[k].timestamp_us, static_cast<std::int64_t>(k) * 33333);
  }
  // A third body that shows up: one frame of its own (the known two were complete), then all
  // three share a frame, never paired with a neighbouring instant's bodies.
  a.ready().clear();
  for (std::int64_t t : {150000, 183333}) {
    feed_kinect(a, s, test_body(1), t);
    feed_kinect(a, s, test_body(2), t + 100);
    feed_kinect(a, s, test_body(3), t + 200);
  }
  a.poll(183333 + 224 + 10000, s);
  std::vector<std::size_t> sizes;
  for (const auto& f : a.ready()) sizes.push_back(f.bodies.size());
  EXPECT_EQ(sizes, (std::vector<std::size_t>{2, 1, 3}));
  EXPECT_EQ(a.ready()[1].timestamp_us, 150200);
  EXPECT_EQ(s.body_ids, 3);
  // The gap closes a frame whose body went away.
  a.ready().clear();
  feed_kinect(a, s, test_body(1), 200000);
  EXPECT_TRUE(a.ready().empty());  // body 2 is due
  ASSERT_TRUE(a.next_deadline_us());
  a.poll(*a.next_deadline_us(), s);
  ASSERT_EQ(a.ready().size(), 1u);
  EXPECT_EQ(a.ready()[0].bodies.size(), 1u);
}

TEST(OscAssembler, ABundleEndClosesTheBodiesItCarried) {
  OscAssembler a;
  OscStats s;
  for (const char* name : {"head", "neck", "torso", "l_shoulder", "r_shoulder"}) {
    a.add(event_of(msg("/joint", "sifff", {str(name), i32(1), f(0.5), f(0.4), f(1.5)})), 10, true, s);
  }
  EXPECT_TRUE(a.ready().empty());
  a.end_bundle(10, s);  // the body is whole; the first frame then waits the gap
  a.poll(10 + 12000, s);
  ASSERT_EQ(a.ready().size(), 1u);
  EXPECT_EQ(a.ready()[0].bodies[0][JointId::Head].state, core::TrackingState::Tracked);
  EXPECT_EQ(a.ready()[0].bodies[0][JointId::Neck].state, core::TrackingState::NotTracked);
  EXPECT_EQ(s.incomplete_bodies, 0);  // OSCeleton has fewer joints by design
}

TEST(OscAssembler, ASeventhBodyIsCountedAndDropped) {
  OscAssembler a;
  OscStats s;
  for (std::uint64_t id = 1; id <= 7; ++id) a.add(event_of(kinect_joint(id, "Head", 0, 0, 1)), 0, false, s);
  EXPECT_EQ(s.too_many_bodies, 1);
  EXPECT_EQ(s.body_ids, 6);
}

std::vector<OscEvent> compact_events(const core::BodyFrame& f, std::int64_t number) {
  std::vector<OscEvent> out;
  for (const auto& d : encode_compact_frame(f, number)) out.push_back(event_of(decode(d)[0]));
  return out;
}

TEST(OscAssembler, CompactFramesDropTheOutOfOrderAndFollowARestart) {
  OscAssembler a;
  OscStats s;
  auto send = [&](std::uint64_t id, std::int64_t number, std::int64_t t_sender, std::int64_t arrival) {
    core::BodyFrame f;
    f.timestamp_us = t_sender;
    f.bodies = {test_body(id)};
    for (const auto& e : compact_events(f, number)) a.add(e, arrival, false, s);
  };
  for (int k = 0; k < 40; ++k) send(1, k, k * 33333, k * 33333 + 500);
  EXPECT_EQ(a.ready().size(), 40u);
  send(1, 38, 38 * 33333, 41 * 33333);  // late: dropped
  send(1, 39, 39 * 33333, 41 * 33333);  // a repeat: dropped
  EXPECT_EQ(s.out_of_order, 2);
  EXPECT_EQ(a.ready().size(), 40u);
  // The sender restarts: frame 0, its clock from 0, a new body id. Accepted, time goes on.
  send(7, 0, 0, 60 * 33333);
  send(7, 1, 33333, 61 * 33333);
  EXPECT_EQ(s.sender_restarts, 1);
  ASSERT_EQ(a.ready().size(), 42u);
  EXPECT_EQ(a.ready()[40].bodies[0].id, 7u);
  EXPECT_GT(a.ready()[40].timestamp_us, a.ready()[39].timestamp_us);
  EXPECT_EQ(a.ready()[41].timestamp_us - a.ready()[40].timestamp_us, 33333);
  EXPECT_EQ(s.body_ids, 2);
}

// ---- receiver on loopback ---------------------------------------------------------------

OscSourceOptions loopback(double idle_s = 1.0) {
  OscSourceOptions o;
  o.port = 0;  // ephemeral: parallel tests never clash
  o.idle_timeout_s = idle_s;
  return o;
}

std::unique_ptr<OscSource> open_loopback(const OscSourceOptions& o) {
  auto s = open_osc_source(o);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
  return s.ok() ? std::move(*s) : nullptr;
}

TEST(OscSource, FramesSentPerJointArriveWhole) {
  auto src = open_loopback(loopback());
  ASSERT_TRUE(src);
  EXPECT_GT(src->port(), 0);
  EXPECT_EQ(src->info().frame_count, -1);
  std::thread sender([port = src->port()] {
    auto out = OscSender::open("127.0.0.1", port);
    ASSERT_TRUE(out.ok());
    for (int k = 0; k < 30; ++k) {
      core::BodyFrame f;
      f.bodies = {test_body(11, 0.001 * k)};
      for (const auto& d : encode_kinectv2_frame(f)) ASSERT_TRUE(out->send(d).ok());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  core::SensorFrame frame;
  int got = 0;
  std::int64_t last_t = -1;
  while (true) {
    auto more = src->next(frame);
    ASSERT_TRUE(more.ok()) << more.error().message;
    if (!*more) break;
    ASSERT_EQ(frame.bodies.bodies.size(), 1u);
    EXPECT_EQ(frame.index, got);
    EXPECT_NEAR(frame.bodies.bodies[0][JointId::SpineBase].p_D.x(), 0.001 * got, 1e-6);
    EXPECT_GT(frame.bodies.timestamp_us, last_t);
    EXPECT_TRUE(frame.depth.empty());
    last_t = frame.bodies.timestamp_us;
    ++got;
  }
  sender.join();
  EXPECT_EQ(got, 30);
  EXPECT_NE(src->end_reason().find("idle timeout) after 30 frames"), std::string::npos) << src->end_reason();
  EXPECT_EQ(src->stats().datagrams, 30 * 27);
  EXPECT_TRUE(src->rewind().ok());  // after the end
  auto again = src->next(frame);
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(*again);
}

TEST(OscSource, IdleTimeoutWithNoSenderIsAClearError) {
  auto src = open_loopback(loopback(0.2));
  ASSERT_TRUE(src);
  const auto t0 = std::chrono::steady_clock::now();
  core::SensorFrame frame;
  auto r = src->next(frame);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("no frame arrived at all"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("osc://127.0.0.1:" + std::to_string(src->port())), std::string::npos);
  EXPECT_GE(waited, 0.19);
  EXPECT_LT(waited, 2.0);
}

TEST(OscSource, AFloodOfGarbageDoesNotLoseTheValidFrames) {
  auto src = open_loopback(loopback(0.5));
  ASSERT_TRUE(src);
  std::thread sender([port = src->port()] {
    auto out = OscSender::open("127.0.0.1", port);
    ASSERT_TRUE(out.ok());
    std::mt19937 rng(7);
    const std::vector<std::uint8_t> unknown = *encode_osc_message(msg("/muse/eeg", "f", {f(1)}));
    const std::vector<std::uint8_t> bad_joint = *encode_osc_message(kinect_joint(1, "Tail", 0, 0, 1));
    for (int k = 0; k < 20; ++k) {
      for (int g = 0; g < 60; ++g) {
        std::vector<std::uint8_t> junk(4 + 4 * (rng() % 64));
        for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
        ASSERT_TRUE(out->send(junk).ok());
      }
      ASSERT_TRUE(out->send(std::vector<std::uint8_t>(20000, '/')).ok());  // oversized
      ASSERT_TRUE(out->send(unknown).ok());
      ASSERT_TRUE(out->send(bad_joint).ok());
      core::BodyFrame f;
      f.timestamp_us = k * 33333;
      f.bodies = {test_body(4)};
      for (const auto& d : encode_compact_frame(f, k)) ASSERT_TRUE(out->send(d).ok());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  core::SensorFrame frame;
  int got = 0;
  while (true) {
    auto more = src->next(frame);
    ASSERT_TRUE(more.ok()) << more.error().message;
    if (!*more) break;
    EXPECT_EQ(frame.bodies.timestamp_us, got * 33333);
    ++got;
  }
  sender.join();
  EXPECT_EQ(got, 20);
  const OscStats s = src->stats();
  EXPECT_EQ(s.oversized, 20);
  EXPECT_EQ(s.unknown_address, 20);
  EXPECT_EQ(s.invalid, 20);
  EXPECT_GT(s.malformed, 1000);  // random bytes are almost never OSC
  EXPECT_NE(s.summary().find("20 oversized"), std::string::npos) << s.summary();
}

TEST(OscSource, DatagramsOverTheRateLimitAreDropped) {
  OscSourceOptions o = loopback(0.3);
  o.max_packets_per_s = 200;  // a burst of 100
  auto src = open_loopback(o);
  ASSERT_TRUE(src);
  {
    auto out = OscSender::open("127.0.0.1", src->port());
    ASSERT_TRUE(out.ok());
    core::BodyFrame f;
    f.bodies = {test_body(4)};
    for (int k = 0; k < 1000; ++k) ASSERT_TRUE(out->send(encode_compact_frame(f, k)[0]).ok());
  }
  core::SensorFrame frame;
  int got = 0;
  while (true) {
    auto more = src->next(frame);
    ASSERT_TRUE(more.ok());
    if (!*more) break;
    ++got;
  }
  const OscStats s = src->stats();
  EXPECT_GT(s.flood, 700);
  EXPECT_EQ(got + s.flood + s.queue_full, 1000) << s.summary();
}

TEST(OscSource, ASenderRestartingWithNewIdsGoesOn) {
  auto src = open_loopback(loopback(0.5));
  ASSERT_TRUE(src);
  std::thread sender([port = src->port()] {
    for (std::uint64_t id : {100u, 200u}) {  // two runs of a sender: new socket, new id, clock from 0
      auto out = OscSender::open("127.0.0.1", port);
      ASSERT_TRUE(out.ok());
      for (int k = 0; k < 10; ++k) {
        core::BodyFrame f;
        f.timestamp_us = 5'000'000 - (id == 200u ? 5'000'000 : 0) + k * 33333;
        f.bodies = {test_body(id)};
        for (const auto& d : encode_compact_frame(f, k)) ASSERT_TRUE(out->send(d).ok());
        std::this_thread::sleep_for(std::chrono::milliseconds(3));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  core::SensorFrame frame;
  std::vector<std::uint64_t> ids;
  std::int64_t last_t = -1;
  while (true) {
    auto more = src->next(frame);
    ASSERT_TRUE(more.ok()) << more.error().message;
    if (!*more) break;
    ids.push_back(frame.bodies.bodies.at(0).id);
    EXPECT_GT(frame.bodies.timestamp_us, last_t);
    last_t = frame.bodies.timestamp_us;
  }
  sender.join();
  ASSERT_EQ(ids.size(), 20u);
  EXPECT_EQ(ids.front(), 100u);
  EXPECT_EQ(ids.back(), 200u);
  EXPECT_EQ(src->stats().sender_restarts, 1);
  EXPECT_EQ(src->stats().body_ids, 2);
}

TEST(OscSource, RewindFailsWhileLive) {
  auto src = open_loopback(loopback(0.5));
  ASSERT_TRUE(src);
  EXPECT_TRUE(src->rewind().ok());  // before the first frame
  auto out = OscSender::open("127.0.0.1", src->port());
  ASSERT_TRUE(out.ok());
  core::BodyFrame f;
  f.bodies = {test_body(4)};
  ASSERT_TRUE(out->send(encode_compact_frame(f, 0)[0]).ok());
  core::SensorFrame frame;
  ASSERT_TRUE(*src->next(frame));
  const Status s = src->rewind();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("cannot be rewound"), std::string::npos) << s.error().message;
}

TEST(OscSource, OpenSourceTakesAnOscUrl) {
  auto src = open_source("osc://127.0.0.1:0?idle_timeout=0.1&schema=kinectv2");
  ASSERT_TRUE(src.ok()) << src.error().message;
  const OscSource* osc = as_osc_source(**src);
  ASSERT_NE(osc, nullptr);
  EXPECT_NE((*src)->info().source.find("schema kinectv2"), std::string::npos);
}

TEST(OscSource, BindingAPortInUseNamesIt) {
  auto first = open_loopback(loopback());
  ASSERT_TRUE(first);
  OscSourceOptions o = loopback();
  o.port = first->port();
  auto second = open_osc_source(o);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().message.find("osc://127.0.0.1:" + std::to_string(o.port) + ": cannot listen"),
            std::string::npos)
      << second.error().message;
}

// ---- URLs and options ----------------------------------------------------------------------

TEST(OscUrl, ParsesHostPortAndQuery) {
  auto o = parse_osc_url("osc://");
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o->host, "127.0.0.1");
  EXPECT_EQ(o->port, kOscDefaultPort);
  o = parse_osc_url("osc://0.0.0.0:7110?schema=osceleton&idle_timeout=2&frame_gap_ms=5&fps=60");
  ASSERT_TRUE(o.ok()) << o.error().message;
  EXPECT_EQ(o->host, "0.0.0.0");
  EXPECT_EQ(o->port, 7110);
  EXPECT_EQ(o->schema, OscSchema::OSCeleton);
  EXPECT_EQ(o->idle_timeout_s, 2.0);
  EXPECT_DOUBLE_EQ(o->frame_gap_s, 0.005);
  EXPECT_EQ(o->nominal_fps, 60.0);
  EXPECT_EQ(osc_url_with("osc://:5?idle_timeout=3&fps=60", "idle_timeout", "2"), "osc://:5?fps=60&idle_timeout=2");
}

TEST(OscUrl, RefusesEachBadPartNamingIt) {
  auto fails = [](const std::string& url, const std::string& text) {
    auto o = parse_osc_url(url);
    ASSERT_FALSE(o.ok()) << url;
    EXPECT_NE(o.error().message.find(text), std::string::npos) << o.error().message;
  };
  fails("udp://x:1", "not an osc:// URL");
  fails("osc://127.0.0.1:70000", "port '70000'");
  fails("osc://127.0.0.1:12a", "port '12a'");
  fails("osc://127.0.0.1/path:5", "no path");
  fails("osc://:5?schema=tuio", "'tuio' is unknown");
  fails("osc://:5?colour=1", "unknown key 'colour'");
  fails("osc://:5?idle_timeout=soon", "idle_timeout='soon' is not a number");
  fails("osc://:5?idle_timeout=-1", "idle_timeout = -1. Violated constraint");
  fails("osc://:5?frame_gap_ms=5000", "frame_gap = 5000 ms");
  fails("osc://:5?max_packet_bytes=70000", "max_packet_bytes = 70000");
  fails("osc://:5?queue=0", "queue = 0");
  fails("osc://:5?max_rate=0", "max_rate = 0");
  fails("osc://:5?fps=0", "fps = 0");
  fails("osc://:5?novalue", "is not key=value");
  auto s = OscSender::open("127.0.0.1", 0);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("expected 1 to 65535"), std::string::npos);
  auto unresolved = open_osc_source([] {
    OscSourceOptions o;
    o.host = "no-such-host.invalid";
    return o;
  }());
  ASSERT_FALSE(unresolved.ok());
  EXPECT_NE(unresolved.error().message.find("cannot resolve host 'no-such-host.invalid'"), std::string::npos);
}

}  // namespace
}  // namespace anatomirror::io
