// The virtual Kinect: subjects, the rendered sensor frames and their ground truth, sessions.
// Rendering needs a headless GL context (Mesa llvmpipe here); those tests skip without one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numeric>

#include <nlohmann/json.hpp>

#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/kinect/sensor.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/kinect/subject.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/synth/motion.hpp"
#include "anatomirror/track/pose.hpp"

namespace anatomirror::kinect {
namespace {

namespace fs = std::filesystem;
using core::JointId;

render::GlContext* context() {
  static std::unique_ptr<render::GlContext> c = [] {
    auto r = render::GlContext::create_headless();
    return r ? std::move(*r) : std::unique_ptr<render::GlContext>();
  }();
  if (c) (void)c->make_current();
  return c.get();
}
#define REQUIRE_GL() \
  if (context() == nullptr) GTEST_SKIP() << "no headless OpenGL context here"

SubjectOptions light(std::uint64_t seed) {
  SubjectOptions o;
  o.seed = seed;
  o.detail = anatomy::Detail::Light;
  return o;
}

const Subject& subject_1() {
  static const Subject s = [] {
    auto r = make_subject(light(1));
    EXPECT_TRUE(r.ok()) << (r ? "" : r.error().message);
    return r ? std::move(*r) : Subject{};
  }();
  return s;
}

fs::path scratch(const std::string& name) {
  const fs::path p = fs::path(ANATOMIRROR_TEST_TMP) / "kinect" / name;
  fs::remove_all(p);
  fs::create_directories(p.parent_path());
  return p;
}

/// The rest stance posed in front of the sensor (arms as in the bind pose).
track::Pose stance(const Subject& s, double distance = 2.5, double sensor_height = 0.6) {
  track::Pose p = s.anatomy.bind_pose;
  p.p_root = s.anatomy.joints_A[core::index(JointId::SpineBase)] + Eigen::Vector3d(0, -sensor_height, distance);
  return p;
}

// ---------------------------------------------------------------------------------------------
// Subjects

TEST(Subject, SameSeedSameSubjectOtherSeedOtherSubject) {
  auto a = make_subject(light(7)), b = make_subject(light(7)), c = make_subject(light(8));
  ASSERT_TRUE(a && b && c);
  EXPECT_EQ(a->stature_m(), b->stature_m());
  EXPECT_EQ(a->anatomy.skeleton.length_m, b->anatomy.skeleton.length_m);
  ASSERT_EQ(a->observed.structures.size(), b->observed.structures.size());
  for (std::size_t i = 0; i < a->observed.structures.size(); ++i) {
    EXPECT_EQ(a->observed.structures[i].mesh.positions, b->observed.structures[i].mesh.positions);
  }
  EXPECT_NE(a->anatomy.skeleton.length_m, c->anatomy.skeleton.length_m);
}

TEST(Subject, OverridesAreHonoured) {
  SubjectOptions o = light(3);
  o.sex = anatomy::Sex::Female;
  o.stature_m = 1.58;
  o.clothing = Clothing::Loose;
  auto s = make_subject(o);
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->body.sex, anatomy::Sex::Female);
  EXPECT_NEAR(s->stature_m(), 1.58, 0.005);
  EXPECT_EQ(s->clothing, Clothing::Loose);
}

TEST(Subject, BadStatureIsRefusedWithTheRange) {
  SubjectOptions o = light(1);
  o.stature_m = 3.0;
  auto s = make_subject(o);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("stature 3 m"), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find("1.5"), std::string::npos) << s.error().message;
}

TEST(Subject, VariesBeyondTheGeneratorAndIsAsymmetric) {
  const Subject& s = subject_1();
  // Left/right bone lengths differ by a few millimetres, not more.
  for (auto [l, r] : {std::pair{JointId::ElbowLeft, JointId::ElbowRight}, std::pair{JointId::KneeLeft, JointId::KneeRight}}) {
    const double d = std::abs(s.anatomy.skeleton.length_m[core::index(l)] - s.anatomy.skeleton.length_m[core::index(r)]);
    EXPECT_LE(d, 0.0065);
  }
  double asym = 0;
  for (auto [l, r] : {std::pair{JointId::ElbowLeft, JointId::ElbowRight}, std::pair{JointId::WristLeft, JointId::WristRight},
                      std::pair{JointId::KneeLeft, JointId::KneeRight}, std::pair{JointId::AnkleLeft, JointId::AnkleRight}}) {
    asym += std::abs(s.anatomy.skeleton.length_m[core::index(l)] - s.anatomy.skeleton.length_m[core::index(r)]);
  }
  EXPECT_GT(asym, 0.0005) << "no asymmetry at all";
  // Soft tissue differs per segment (not one girth for all).
  const auto [mn, mx] = std::minmax_element(s.tissue_offset_m.begin(), s.tissue_offset_m.end());
  EXPECT_GT(*mx - *mn, 0.002);
}

TEST(Subject, LooseClothesLieFurtherOutThanTight) {
  SubjectOptions o = light(5);
  o.clothing = Clothing::Tight;
  auto tight = make_subject(o);
  o.clothing = Clothing::Loose;
  auto loose = make_subject(o);
  ASSERT_TRUE(tight && loose);
  auto mean_radius = [](const Subject& s) {  // of the shirt's trunk (not the sleeves) about the vertical axis
    const double shoulder_x = std::abs(s.anatomy.joints_A[core::index(core::JointId::ShoulderRight)].x());
    for (const auto& st : s.observed.structures) {
      if (st.name != "shirt") continue;
      double sum = 0;
      int n = 0;
      for (const auto& p : st.mesh.positions) {
        if (std::abs(p.x()) > 0.8 * shoulder_x) continue;
        sum += std::hypot(p.x(), p.z() - s.anatomy.joints_A[1].z());
        ++n;
      }
      return n > 0 ? sum / n : 0.0;
    }
    return 0.0;
  };
  // The garments differ by about 3 cm along the normals; about the vertical axis, over the
  // trunk's top and sides, that is 1.4 cm (measured: 13.9 mm with the 25° bind pose, 14.3 mm with 10°).
  EXPECT_GT(mean_radius(*loose) - mean_radius(*tight), 0.010);
  // Same body underneath.
  EXPECT_EQ(tight->anatomy.skeleton.length_m, loose->anatomy.skeleton.length_m);
}

TEST(Subject, ObservedSurfaceCoversTheWholeSkin) {
  const Subject& s = subject_1();
  std::size_t skin_triangles = 0, observed = 0;
  for (const auto& st : s.anatomy.structures) {
    if (st.system == anatomy::System::Skin) skin_triangles += st.mesh.triangles.size();
  }
  for (const auto& st : s.observed.structures) observed += st.mesh.triangles.size();
  EXPECT_EQ(observed, skin_triangles);
  EXPECT_EQ(s.garments.size(), s.observed.structures.size());
  EXPECT_TRUE(s.observed.validate());
}

// ---------------------------------------------------------------------------------------------
// The sensor

TEST(Sensor, TrueJointsFallInsideTheBodyIndexAndNearTheDepth) {
  REQUIRE_GL();
  const Subject& s = subject_1();
  auto sensor = VirtualKinect::create(s, SensorOptions{});
  ASSERT_TRUE(sensor) << sensor.error().message;
  core::SensorFrame frame;
  FrameTruth truth;
  ASSERT_TRUE(sensor->capture(stance(s), 0, frame, &truth));
  ASSERT_EQ(frame.depth.width, 512);
  ASSERT_EQ(frame.depth.height, 424);
  ASSERT_EQ(frame.colour.width, 1920);
  ASSERT_EQ(frame.colour.height, 1080);
  ASSERT_EQ(frame.body_index.width, 512);
  const core::CameraModel D = core::kinect_v2_depth();
  int inside = 0, near_depth = 0, checked = 0;
  for (int j = 0; j < core::kJointCount; ++j) {
    const auto uv = D.project(truth.p_D[j]);
    ASSERT_TRUE(uv && D.contains(*uv)) << core::joint_name(core::joint_at(j));
    const int u = static_cast<int>(std::lround(uv->x())), v = static_cast<int>(std::lround(uv->y()));
    ++checked;
    // Hand tips and thumb tips are the ends of the fingers: on the silhouette's edge.
    const JointId id = core::joint_at(j);
    const bool tip = id == JointId::HandTipLeft || id == JointId::HandTipRight || id == JointId::ThumbLeft ||
                     id == JointId::ThumbRight;
    const int r = tip ? 2 : 1;  // within 1 px (edge jitter), 2 px for the tips
    bool in = false, in_truth = false;
    for (int dv = -r; dv <= r; ++dv) {
      for (int du = -r; du <= r; ++du) {
        in = in || frame.body_index.at(u + du, v + dv) == 0;
        in_truth = in_truth || (truth.silhouette.at(u + du, v + dv) == 0 && (tip || (du == 0 && dv == 0)));
      }
    }
    inside += in;
    EXPECT_TRUE(in_truth) << core::joint_name(id) << " outside the true silhouette";
    if (tip) {
      ++near_depth;  // no depth test at the very edge
      continue;
    }
    const double z = frame.depth.at(u, v) * 1e-3;
    const double z_joint = truth.p_D[j].z();
    // The surface over a joint: in front of it by less than the body's half depth.
    if (z > 0 && z < z_joint + 0.01 && z > z_joint - 0.20) ++near_depth;
    EXPECT_FALSE(truth.hidden[j]) << core::joint_name(core::joint_at(j)) << " hidden in the rest stance";
  }
  EXPECT_EQ(inside, checked);
  EXPECT_GE(near_depth, checked - 2);  // a hole or a flying pixel may hit one or two
}

TEST(Sensor, SameSeedSameFramesOtherSeedOtherNoise) {
  REQUIRE_GL();
  const Subject& s = subject_1();
  SensorOptions o;
  o.colour = false;
  auto a = VirtualKinect::create(s, o);
  o.seed = 2;
  auto b = VirtualKinect::create(s, o);
  ASSERT_TRUE(a && b);
  core::SensorFrame f1, f2, f3;
  ASSERT_TRUE(a->capture(stance(s), 5, f1, nullptr));
  ASSERT_TRUE(a->capture(stance(s), 5, f2, nullptr));
  ASSERT_TRUE(b->capture(stance(s), 5, f3, nullptr));
  EXPECT_EQ(f1.depth.mm, f2.depth.mm);
  EXPECT_EQ(f1.body_index.index, f2.body_index.index);
  EXPECT_NE(f1.depth.mm, f3.depth.mm);
}

TEST(Sensor, DepthNoiseHolesAndEdgesMatchTheConfiguration) {
  REQUIRE_GL();
  const Subject& s = subject_1();
  SensorOptions o;
  o.colour = false;
  o.hole_rate = 0.01;
  auto sensor = VirtualKinect::create(s, o);
  ASSERT_TRUE(sensor);
  // Two frames of the same scene differ by noise only: on the wall (z = 4 m) the difference
  // has σ = √2 · (0.8 + 0.25·16) mm.
  core::SensorFrame a, b;
  FrameTruth truth;
  ASSERT_TRUE(sensor->capture(stance(s), 0, a, &truth));
  ASSERT_TRUE(sensor->capture(stance(s), 1, b, nullptr));
  double sum = 0, sum2 = 0;
  int n = 0, holes = 0, wall = 0;
  for (int v = 20; v < 120; ++v) {  // the upper image: wall only
    for (int u = 20; u < 150; ++u) {
      const int za = a.depth.at(u, v), zb = b.depth.at(u, v);
      ++wall;
      holes += za == 0;
      if (za == 0 || zb == 0) continue;
      const double d = za - zb;
      sum += d;
      sum2 += d * d;
      ++n;
    }
  }
  ASSERT_GT(n, 1000);
  const double sd = std::sqrt(sum2 / n - (sum / n) * (sum / n));
  // The wall's depth along the axis is 4 m everywhere on it.
  const double expected = std::sqrt(2.0) * (0.8 + 0.25 * 16.0);
  EXPECT_NEAR(sd, expected, 0.15 * expected);
  EXPECT_NEAR(static_cast<double>(holes) / wall, 0.01, 0.004);
  // The body index differs from the truth only on the silhouette's edge.
  int differ = 0, off_edge = 0;
  for (int v = 1; v < 423; ++v) {
    for (int u = 1; u < 511; ++u) {
      if ((a.body_index.at(u, v) == 0) == (truth.silhouette.at(u, v) == 0)) continue;
      ++differ;
      bool edge = false;
      const int t = truth.silhouette.at(u, v) == 0;
      for (auto [du, dv] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
        edge = edge || (truth.silhouette.at(u + du, v + dv) == 0) != t;
      }
      off_edge += !edge;
    }
  }
  EXPECT_GT(differ, 50);
  EXPECT_EQ(off_edge, 0);
}

TEST(Sensor, HandInFrontOfTheChestHidesTheSpine) {
  REQUIRE_GL();
  const Subject& s = subject_1();
  auto sensor = VirtualKinect::create(s, SensorOptions{});
  ASSERT_TRUE(sensor);
  FrameTruth truth;
  // Right upper arm forward and across, elbow flexed: the forearm lies in front of the chest.
  track::Pose p = stance(s);
  p.q_local[core::index(JointId::ShoulderRight)] =
      Eigen::AngleAxisd(-0.6, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitX());
  p.q_local[core::index(JointId::ElbowRight)] = Eigen::AngleAxisd(1.4, Eigen::Vector3d::UnitX());
  for (JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    p.q_world[core::index(j)] = par ? Eigen::Quaterniond(p.q_world[core::index(*par)] * p.q_local[core::index(j)])
                                    : p.q_local[core::index(j)];
  }
  ASSERT_TRUE(sensor->truth_only(p, truth));
  int hidden = 0;
  for (bool h : truth.hidden) hidden += h;
  EXPECT_GE(hidden, 1) << "an arm across the body hides nothing";
  EXPECT_FALSE(truth.hidden[core::index(JointId::Head)]);
}

// ---------------------------------------------------------------------------------------------
// Sessions

SessionOptions short_session(std::uint64_t seed) {
  SessionOptions o;
  o.seed = seed;
  o.subject.detail = anatomy::Detail::Light;
  o.motions = synth::parse_motions("t_pose").value();
  o.speed = 4.0;
  return o;
}

TEST(Session, PlansTruthAndANoisySkeletonThatLags) {
  REQUIRE_GL();
  auto s = plan_session(short_session(1));
  ASSERT_TRUE(s) << s.error().message;
  const std::size_t n = s->poses.poses.size();
  ASSERT_GT(n, 10u);
  ASSERT_EQ(s->truth.frames.size(), n);
  ASSERT_EQ(s->measured.frames.size(), n);
  EXPECT_TRUE(s->measured.frames[0].bodies.empty());  // the SDK's latency
  EXPECT_TRUE(s->measured.frames[1].bodies.empty());
  ASSERT_FALSE(s->measured.frames[2].bodies.empty());
  // Jitter and offsets: the measured joints are near, not at, the true joints of 2 frames before.
  double err = 0;
  int m = 0;
  for (std::size_t k = 2; k < n; ++k) {
    for (int j = 0; j < core::kJointCount; ++j) {
      err += (s->measured.frames[k].bodies[0].joints[j].p_D - s->truth.frames[k - 2].bodies[0].joints[j].p_D).norm();
      ++m;
    }
  }
  err /= m;
  EXPECT_GT(err, 0.015);
  EXPECT_LT(err, 0.15);
  // Bone lengths of the truth are the subject's.
  const auto& b = s->truth.frames[n / 2].bodies[0];
  for (const core::Bone& bone : core::bones()) {
    EXPECT_NEAR((b[bone.child].p_D - b[bone.parent].p_D).norm(), s->subject.anatomy.skeleton.length_m[core::index(bone.child)],
                1e-9);
  }
}

TEST(Session, ANoiseSeedGivesTheSameSubjectOtherNoise) {
  REQUIRE_GL();
  SessionOptions a = short_session(4), b = short_session(4);
  b.noise_seed = 77;
  auto sa = plan_session(a), sb = plan_session(b);
  ASSERT_TRUE(sa && sb);
  EXPECT_EQ(sa->subject.anatomy.skeleton.length_m, sb->subject.anatomy.skeleton.length_m);
  ASSERT_EQ(sa->truth.frames.size(), sb->truth.frames.size());
  const std::size_t k = sa->truth.frames.size() / 2;
  ASSERT_FALSE(sa->measured.frames[k].bodies.empty());
  ASSERT_FALSE(sb->measured.frames[k].bodies.empty());
  EXPECT_EQ(sa->truth.frames[k].bodies[0].joints[3].p_D, sb->truth.frames[k].bodies[0].joints[3].p_D);
  EXPECT_NE(sa->measured.frames[k].bodies[0].joints[3].p_D, sb->measured.frames[k].bodies[0].joints[3].p_D);
}

TEST(Session, WritesARecordingThatPlaysBackWithItsGroundTruth) {
  REQUIRE_GL();
  auto s = plan_session(short_session(2));
  ASSERT_TRUE(s) << s.error().message;
  const fs::path dir = scratch("session");
  WriteOptions w;
  w.write_anatomy = false;
  ASSERT_TRUE(write_session(*s, dir, w));
  EXPECT_TRUE(fs::exists(dir / "ground_truth.json"));
  EXPECT_TRUE(fs::exists(dir / "truth" / "silhouette" / "000000.png"));
  auto gt = read_ground_truth(dir / "ground_truth.json");
  ASSERT_TRUE(gt) << gt.error().message;
  EXPECT_EQ(gt->joints.frames.size(), s->poses.poses.size());
  EXPECT_DOUBLE_EQ(gt->stature_m, s->subject.stature_m());
  for (const core::Bone& bone : core::bones()) {
    EXPECT_DOUBLE_EQ(gt->bone_length_m[core::index(bone.child)], s->subject.anatomy.skeleton.length_m[core::index(bone.child)]);
  }
  auto src = io::open_source(dir);
  ASSERT_TRUE(src) << src.error().message;
  const io::SourceInfo& info = (*src)->info();
  EXPECT_TRUE(info.has_depth && info.has_colour && info.has_body_index);
  EXPECT_EQ(info.frame_count, static_cast<std::int64_t>(s->poses.poses.size()));
  core::SensorFrame f;
  auto got = (*src)->next(f);
  ASSERT_TRUE(got && *got);
  EXPECT_EQ(f.depth.width, 512);
  EXPECT_EQ(f.colour.width, 1920);
}

TEST(Session, TheGroundTruthHasTheTrueAnatomysEtaPerFrame) {
  // The subject's own anatomy at its true pose lies inside its silhouette (the skin and the
  // clothes are outside it): its η is near 1 against the noiseless silhouette, and a little
  // lower against the jittered body index.
  REQUIRE_GL();
  auto s = plan_session(short_session(2));
  ASSERT_TRUE(s) << s.error().message;
  const fs::path dir = scratch("true_eta");
  WriteOptions w;
  w.write_anatomy = false;
  w.write_silhouettes = false;
  ASSERT_TRUE(write_session(*s, dir, w));
  auto gt = read_ground_truth(dir / "ground_truth.json");
  ASSERT_TRUE(gt) << gt.error().message;
  ASSERT_EQ(gt->true_anatomy_eta.size(), s->poses.poses.size());
  for (std::size_t k = 0; k < gt->true_anatomy_eta.size(); ++k) {
    const TrueAnatomyEta& e = gt->true_anatomy_eta[k];
    ASSERT_TRUE(e.measured()) << "frame " << k;
    EXPECT_GT(e.silhouette, 0.99) << "frame " << k;
    EXPECT_GT(e.body_index, 0.98) << "frame " << k;
    EXPECT_LE(e.body_index, 1.0);
    for (int r = 0; r < anatomy::kRegionCount; ++r) EXPECT_GT(e.region[r], 0.95) << "frame " << k << " region " << r;
  }
  // Values that are not fractions, or in the wrong shape: errors naming the file and frame.
  {
    std::ifstream in(dir / "ground_truth.json");
    const nlohmann::json good = nlohmann::json::parse(in);
    auto read_with = [&](const std::function<void(nlohmann::json&)>& edit) {
      nlohmann::json j = good;
      edit(j);
      std::ofstream(dir / "bad.json") << j.dump();
      return read_ground_truth(dir / "bad.json");
    };
    auto e1 = read_with([](nlohmann::json& j) { j["frames"][1]["true_anatomy_eta"] = "high"; });
    ASSERT_FALSE(e1);
    EXPECT_NE(e1.error().message.find("bad.json: frame 1: true_anatomy_eta is string"), std::string::npos) << e1.error().message;
    auto e2 = read_with([](nlohmann::json& j) { j["frames"][0]["true_anatomy_eta"]["regions"] = {1.0, 1.0}; });
    ASSERT_FALSE(e2);
    EXPECT_NE(e2.error().message.find("frame 0: true_anatomy_eta.regions must hold 5"), std::string::npos) << e2.error().message;
    auto e3 = read_with([](nlohmann::json& j) { j["frames"][0]["true_anatomy_eta"]["regions"][2] = -0.5; });
    ASSERT_FALSE(e3);
    EXPECT_NE(e3.error().message.find("true_anatomy_eta.regions[2] = -0.5"), std::string::npos) << e3.error().message;
    auto e4 = read_with([](nlohmann::json& j) { j["frames"][0]["true_anatomy_eta"].erase("silhouette"); });
    ASSERT_FALSE(e4);
    EXPECT_NE(e4.error().message.find("has no \"silhouette\""), std::string::npos) << e4.error().message;
    // Older recordings have none: read as not measured.
    auto old = read_with([](nlohmann::json& j) {
      for (auto& f : j["frames"]) f.erase("true_anatomy_eta");
    });
    ASSERT_TRUE(old) << old.error().message;
    EXPECT_FALSE(old->true_anatomy_eta[0].measured());
  }
  // Not measured unless enabled.
  auto sensor = VirtualKinect::create(s->subject, s->options.sensor);
  ASSERT_TRUE(sensor);
  core::SensorFrame f;
  FrameTruth t;
  ASSERT_TRUE(sensor->capture(s->poses.poses[0], 0, f, &t));
  EXPECT_FALSE(t.true_anatomy_eta.measured());
  ASSERT_TRUE(sensor->enable_true_anatomy_eta(s->subject.anatomy));
  ASSERT_TRUE(sensor->capture(s->poses.poses[0], 0, f, &t));
  EXPECT_TRUE(t.true_anatomy_eta.measured());
  EXPECT_DOUBLE_EQ(t.true_anatomy_eta.body_index, gt->true_anatomy_eta[0].body_index);
  // A truth-only render measures nothing (and leaves no stale value behind).
  ASSERT_TRUE(sensor->truth_only(s->poses.poses[0], t));
  EXPECT_FALSE(t.true_anatomy_eta.measured());
}

TEST(Session, LiveSourceAndRecordingGiveTheSameFrames) {
  REQUIRE_GL();
  SessionOptions o = short_session(3);
  auto live = open_session_source(o);
  ASSERT_TRUE(live) << live.error().message;
  auto planned = plan_session(o);
  ASSERT_TRUE(planned);
  const fs::path dir = scratch("same");
  WriteOptions w;
  w.write_anatomy = false;
  w.write_silhouettes = false;
  ASSERT_TRUE(write_session(*planned, dir, w));
  auto rec = io::open_source(dir);
  ASSERT_TRUE(rec);
  core::SensorFrame a, b;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE((*live)->next(a).value());
    ASSERT_TRUE((*rec)->next(b).value());
    EXPECT_EQ(a.depth.mm, b.depth.mm) << "frame " << k;  // PNG is lossless
    EXPECT_EQ(a.body_index.index, b.body_index.index);
    ASSERT_EQ(a.bodies.bodies.size(), b.bodies.bodies.size());
  }
}

TEST(Session, BuiltinSpecsParseAndBadOnesSayWhy) {
  auto o = parse_builtin("builtin:seed=4;clothing=loose;sex=f;stature=1.6;motion=squat");
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_EQ(o->seed, 4u);
  EXPECT_EQ(o->subject.clothing, Clothing::Loose);
  EXPECT_EQ(o->subject.sex, anatomy::Sex::Female);
  EXPECT_DOUBLE_EQ(*o->subject.stature_m, 1.6);
  for (const auto& [spec, why] : std::vector<std::pair<std::string, std::string>>{
           {"builtin:seed=x", "seed"}, {"builtin:colour=red", "unknown key 'colour'"}, {"builtin:stature=3", "stature"},
           {"builtin:motion=dance", "dance"}, {"builtin:clothing=wet", "clothing"}, {"builtin:seed", "key=value"}}) {
    auto r = parse_builtin(spec);
    ASSERT_FALSE(r) << spec;
    EXPECT_NE(r.error().message.find(why), std::string::npos) << spec << ": " << r.error().message;
  }
}

TEST(Session, UnreadableBvhIsReported) {
  REQUIRE_GL();
  SessionOptions o = short_session(1);
  o.motions = {{synth::MotionKind::Bvh, "/nonexistent/clip.bvh"}};
  auto s = plan_session(o);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("clip.bvh"), std::string::npos) << s.error().message;
}

}  // namespace
}  // namespace anatomirror::kinect

#include "anatomirror/io/ansur.hpp"
#include "anatomirror/synth/anthropometry.hpp"
#include "support/data.hpp"

namespace anatomirror::kinect {
namespace {

TEST(Subject, PopulationStatisticsAreAnsurIIs) {
  const fs::path dir = test::shared_data() / "ansur2";
  ANATOMIRROR_REQUIRE_DATA(dir);
  for (const auto& [file, sex, gender] : {std::tuple{"ANSUR_II_MALE_Public.csv", anatomy::Sex::Male, "Male"},
                                          std::tuple{"ANSUR_II_FEMALE_Public.csv", anatomy::Sex::Female, "Female"}}) {
    auto subjects = io::read_ansur_csv(dir / file);
    ASSERT_TRUE(subjects) << subjects.error().message;
    double sum = 0, sum2 = 0;
    for (const auto& s : *subjects) {
      const double h = s.dimension_m.at("stature");
      sum += h;
      sum2 += h * h;
    }
    const double n = static_cast<double>(subjects->size());
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const Population& p = population(sex);
    EXPECT_NEAR(p.stature_mean, mean, 0.001) << gender;
    EXPECT_NEAR(p.stature_sd, sd, 0.001) << gender;
    auto ratios = synth::segment_ratios(*subjects, gender);
    ASSERT_TRUE(ratios) << ratios.error().message;
    for (const auto& r : *ratios) {
      double cv = -1;
      if (r.name == "upper arm") cv = p.upper_arm_cv;
      if (r.name == "forearm") cv = p.forearm_cv;
      if (r.name == "hand") cv = p.hand_cv;
      if (r.name == "thigh") cv = p.thigh_cv;
      if (r.name == "shank") cv = p.shank_cv;
      if (r.name == "foot") cv = p.foot_cv;
      if (r.name == "trunk") cv = p.trunk_cv;
      if (r.name == "biacromial breadth") cv = p.shoulder_cv;
      if (r.name == "hip breadth") cv = p.hip_cv;
      if (cv < 0) continue;
      EXPECT_NEAR(cv, r.sd / r.mean, 0.004) << gender << " " << r.name;
    }
  }
}

TEST(Session, SkeletonNoiseHasTheConfiguredSizes) {
  REQUIRE_GL();
  SessionOptions o = short_session(4);
  o.speed = 1.0;  // a T-pose held 2.5 s
  o.skeleton_noise.swap_rate = 0.0;
  auto s = plan_session(o);
  ASSERT_TRUE(s) << s.error().message;
  const std::size_t n = s->poses.poses.size(), L = static_cast<std::size_t>(o.latency_frames);
  // Per joint: the error e_k = measured_k − truth_{k−L}. Its mean over frames is the joint's
  // systematic offset (U(20, 60) mm × offset_scale; hips U(40, 80) mm × offset_scale); its
  // spread, robustly, the jitter σ (spine 3 mm × jitter_scale, ×√3 for the 3-D norm).
  const double scale = o.skeleton_noise.offset_scale;
  for (JointId j : {JointId::SpineMid, JointId::SpineShoulder, JointId::Neck, JointId::HipLeft, JointId::ShoulderRight}) {
    std::vector<Eigen::Vector3d> e;
    for (std::size_t k = L; k < n; ++k) {
      const core::Joint& m = s->measured.frames[k].bodies[0][j];
      if (m.state != core::TrackingState::Tracked) continue;
      e.push_back(m.p_D - s->truth.frames[k - L].bodies[0][j].p_D);
    }
    ASSERT_GT(e.size(), 100u);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& v : e) mean += v;
    mean /= static_cast<double>(e.size());
    const bool hip = j == JointId::HipLeft;
    EXPECT_GE(mean.norm(), (hip ? 0.040 : 0.020) * scale - 0.002) << core::joint_name(j);
    EXPECT_LE(mean.norm(), (hip ? 0.080 : 0.060) * scale + 0.002) << core::joint_name(j);
    std::vector<double> dev;
    for (const auto& v : e) dev.push_back(std::abs((v - mean).x()));
    std::nth_element(dev.begin(), dev.begin() + static_cast<long>(dev.size() / 2), dev.end());
    const double sigma = 1.4826 * dev[dev.size() / 2];  // MAD → σ
    const double expected = 0.003 * o.skeleton_noise.jitter_scale;
    EXPECT_NEAR(sigma, expected, 0.35 * expected) << core::joint_name(j);
  }
}

}  // namespace
}  // namespace anatomirror::kinect

namespace anatomirror::kinect {
namespace {

// read_ground_truth refuses what its fuzz target found: numbers of the wrong kind where
// integers are expected (a float seed or timestamp was cast, undefined behaviour) and
// nesting deep enough to overflow the stack.
TEST(GroundTruth, WrongNumberKindsAndDeepNestingAreErrors) {
  const fs::path dir = scratch("gt_bad");
  fs::create_directories(dir);
  auto read_text = [&](const std::string& name, const std::string& text) {
    const fs::path f = dir / name;
    std::ofstream(f) << text;
    return read_ground_truth(f);
  };
  const std::string head = R"({"format": "anatomirror-ground-truth", "version": 1, )";
  auto seed = read_text("seed.json", head + R"("seed": 1e30, "stature_m": 1.7})");
  ASSERT_FALSE(seed);
  EXPECT_NE(seed.error().message.find("expected an unsigned integer"), std::string::npos) << seed.error().message;
  auto version = read_text("version.json", R"({"format": "anatomirror-ground-truth", "version": 1.5})");
  ASSERT_FALSE(version);
  EXPECT_NE(version.error().message.find("version"), std::string::npos) << version.error().message;
  auto deep = read_text("deep.json", std::string(20000, '[') + std::string(20000, ']'));
  ASSERT_FALSE(deep);
  EXPECT_NE(deep.error().message.find("nested too deeply"), std::string::npos) << deep.error().message;
}

}  // namespace
}  // namespace anatomirror::kinect
