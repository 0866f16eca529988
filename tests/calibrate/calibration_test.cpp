// The calibration's parts on streams and frames built here with known answers: pose detection,
// the bones' sphere fits, the silhouette's height and breadths.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/calibrate/body_size.hpp"
#include "anatomirror/calibrate/calibration.hpp"
#include "anatomirror/calibrate/poses.hpp"
#include "anatomirror/calibrate/user_calibration.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/track/pose.hpp"

namespace anatomirror::calibrate {
namespace {

using core::JointId;
using Eigen::AngleAxisd;
using Eigen::Quaterniond;
using Eigen::Vector3d;

enum class Arms { Down, T, Flexed };
enum class Knee { None, Left, Right };

/// Joints of a 1.75 m template in the given pose, facing the sensor 2.5 m away.
core::JointPositions pose_joints(Arms arms, Knee knee, double abduction_deg = 90) {
  static const track::SkeletonModel model = [] {
    anatomy::BodyParameters b;
    b.stature_m = 1.75;
    return anatomy::skeleton_for(b);
  }();
  track::Pose pose;
  const double a = abduction_deg * M_PI / 180;
  if (arms != Arms::Down) {
    pose.q_local[core::index(JointId::ShoulderRight)] = Quaterniond(AngleAxisd(a, Vector3d::UnitZ()));
    pose.q_local[core::index(JointId::ShoulderLeft)] = Quaterniond(AngleAxisd(-a, Vector3d::UnitZ()));
  }
  if (arms == Arms::Flexed) {
    pose.q_local[core::index(JointId::ElbowRight)] = Quaterniond(AngleAxisd(M_PI / 2, Vector3d::UnitZ()));
    pose.q_local[core::index(JointId::ElbowLeft)] = Quaterniond(AngleAxisd(-M_PI / 2, Vector3d::UnitZ()));
  }
  if (knee != Knee::None) {
    const JointId k = knee == Knee::Left ? JointId::KneeLeft : JointId::KneeRight;
    pose.q_local[core::index(k)] = Quaterniond(AngleAxisd(-M_PI / 2, Vector3d::UnitX()));
  }
  for (JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    pose.q_world[core::index(j)] = par ? pose.q_world[core::index(*par)] * pose.q_local[core::index(j)]
                                       : pose.q_local[core::index(j)];
  }
  pose.p_root = Vector3d(0, 0.2, 2.5);
  return track::forward_kinematics(pose, model);
}

/// A stream of `segments` (pose, frames), with a constant offset per joint and white jitter.
core::BodyStream stream_of(const std::vector<std::tuple<Arms, Knee, int>>& segments, double offset_m = 0.02,
                           double jitter_m = 0.004, unsigned seed = 3) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::array<Vector3d, core::kJointCount> offset;
  for (auto& o : offset) o = offset_m * Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
  core::BodyStream s;
  s.nominal_fps = 30;
  std::int64_t t = 0;
  for (const auto& [arms, knee, frames] : segments) {
    const core::JointPositions p = pose_joints(arms, knee);
    for (int i = 0; i < frames; ++i) {
      core::BodyFrame f;
      f.timestamp_us = t;
      t += 33333;
      core::Body b;
      b.id = 7;
      for (int j = 0; j < core::kJointCount; ++j) {
        b.joints[j].p_D = p[j] + offset[j] + jitter_m * Vector3d(n01(rng), n01(rng), n01(rng));
        b.joints[j].state = core::TrackingState::Tracked;
      }
      f.bodies.push_back(b);
      s.frames.push_back(f);
    }
  }
  return s;
}

TEST(CalibrationPoses, TheFourPosesAreFoundInOrder) {
  const auto s = stream_of({{Arms::Down, Knee::None, 30},
                            {Arms::T, Knee::None, 45},
                            {Arms::Flexed, Knee::None, 45},
                            {Arms::Down, Knee::Left, 45},
                            {Arms::Down, Knee::Right, 45},
                            {Arms::Down, Knee::None, 30}});
  const PoseDetection d = detect_poses(s, 7);
  EXPECT_TRUE(d.problems().empty()) << d.problems().front();
  ASSERT_EQ(d.holds.size(), 4u);
  EXPECT_EQ(d.holds[0].pose, CalibrationPose::TPose);
  EXPECT_EQ(d.holds[1].pose, CalibrationPose::ElbowFlexion);
  EXPECT_EQ(d.holds[2].pose, CalibrationPose::KneeFlexionLeft);
  EXPECT_EQ(d.holds[3].pose, CalibrationPose::KneeFlexionRight);
  // Still is judged over a few frames either side, so a hold is a little shorter than the pose.
  EXPECT_GT(d.holds[0].seconds, 1.1);
  EXPECT_LE(d.holds[0].seconds, 1.5);
  EXPECT_EQ(d.pose_of_frame[10], -1);  // standing, arms down
  EXPECT_EQ(d.pose_of_frame[50], static_cast<int>(CalibrationPose::TPose));
}

TEST(CalibrationPoses, MissingAndBriefPosesAreNamed) {
  const auto s = stream_of({{Arms::T, Knee::None, 45}, {Arms::Flexed, Knee::None, 24}, {Arms::Down, Knee::None, 30}});
  const PoseDetection d = detect_poses(s, 7);
  EXPECT_TRUE(d.found(CalibrationPose::TPose));
  EXPECT_FALSE(d.found(CalibrationPose::ElbowFlexion));
  const auto p = d.problems();
  ASSERT_EQ(p.size(), 3u);
  EXPECT_NE(p[0].find("elbow flexion was held still for 0.6 s only (from frame 48)"), std::string::npos) << p[0];
  EXPECT_NE(p[1].find("no left knee flexion was found"), std::string::npos) << p[1];
  // Another body's id: nothing at all.
  EXPECT_EQ(detect_poses(s, 8).problems().size(), 4u);
}

TEST(CalibrationPoses, ArmsPassingThroughTheTPoseAreNotAHold) {
  // Abduction sweeping 40° → 140° and back over 1 s each, several times: the arms are in the
  // T band for about 0.5 s at a time and moving fast.
  core::BodyStream s;
  s.nominal_fps = 30;
  for (int i = 0; i < 240; ++i) {
    const double a = 90 + 50 * std::sin(i * M_PI / 30);
    const core::JointPositions p = pose_joints(Arms::T, Knee::None, a);
    core::BodyFrame f;
    f.timestamp_us = i * 33333;
    core::Body b;
    b.id = 1;
    for (int j = 0; j < core::kJointCount; ++j) {
      b.joints[j].p_D = p[j];
      b.joints[j].state = core::TrackingState::Tracked;
    }
    f.bodies.push_back(b);
    s.frames.push_back(f);
  }
  const PoseDetection d = detect_poses(s, 1);
  EXPECT_FALSE(d.found(CalibrationPose::TPose)) << d.longest_s[0];
}

TEST(BoneFit, TheSphereFitRemovesTheKinectsOffset) {
  // The forearm hanging, abducted and up (the calibration's three directions), both ends 2 cm
  // off the truth in fixed directions: the median length is biased, the fit is not.
  const auto s = stream_of({{Arms::Down, Knee::None, 150}, {Arms::T, Knee::None, 150}, {Arms::Flexed, Knee::None, 150}},
                           0.025, 0.006, 11);
  const core::Bone forearm{JointId::ElbowRight, JointId::WristRight};
  const double truth = (pose_joints(Arms::Down, Knee::None)[core::index(JointId::WristRight)] -
                        pose_joints(Arms::Down, Knee::None)[core::index(JointId::ElbowRight)])
                           .norm();
  const BoneFit f = fit_bone(s, 7, forearm, {});
  std::vector<double> lengths;
  for (const auto& fr : s.frames) {
    lengths.push_back((fr.bodies[0][JointId::WristRight].p_D - fr.bodies[0][JointId::ElbowRight].p_D).norm());
  }
  std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
  const double median = lengths[lengths.size() / 2];
  EXPECT_NEAR(f.length_m, truth, 0.004);
  EXPECT_GT(std::abs(median - truth), 2 * std::abs(f.length_m - truth));
  EXPECT_TRUE(f.reliable);
  EXPECT_GT(f.samples, 890);  // both forearms, a few trimmed
  EXPECT_LE(f.samples, 900);
  EXPECT_LT(f.sd_m, 0.005);
}

TEST(BoneFit, ABoneThatDoesNotTurnIsUncertain) {
  const auto s = stream_of({{Arms::Down, Knee::None, 300}});
  const BoneFit f = fit_bone(s, 7, {JointId::HipRight, JointId::KneeRight}, {});
  EXPECT_FALSE(f.reliable);
  EXPECT_GT(f.sd_m, 0.02);  // the offset along the bone is not observable
  EXPECT_EQ(fit_bone(s, 99, {JointId::HipRight, JointId::KneeRight}, {}).samples, 0);
}

/// A frame with a person drawn as rectangles on the depth grid at depth z, and the skeleton
/// that goes with it.
struct BoxPerson {
  core::SensorFrame frame;
  core::Body body;
  int top = 80, bottom = 380, left = 226, right = 286;  // the torso+legs column, px inclusive
};

BoxPerson box_person(const core::CameraModel& cam, double z = 2.5) {
  BoxPerson p;
  auto& f = p.frame;
  f.depth.resize(cam.width, cam.height);
  f.body_index.resize(cam.width, cam.height);
  std::fill(f.depth.mm.begin(), f.depth.mm.end(), 4000);
  std::fill(f.body_index.index.begin(), f.body_index.index.end(), core::BodyIndexImage::kNoBody);
  auto fill = [&](int u0, int u1, int v0, int v1) {
    for (int v = v0; v <= v1; ++v) {
      for (int u = u0; u <= u1; ++u) {
        f.depth.mm[static_cast<std::size_t>(v) * cam.width + u] = static_cast<std::uint16_t>(z * 1000);
        f.body_index.index[static_cast<std::size_t>(v) * cam.width + u] = 2;
      }
    }
  };
  fill(p.left, p.right, 110, p.bottom);   // torso and legs
  fill(246, 266, p.top, 109);             // head
  fill(150, 362, 115, 125);               // arms, abducted
  f.body_slot = {2};
  auto at = [&](double u, double v) { return cam.unproject(Eigen::Vector2d(u, v), z); };
  p.body.id = 1;
  for (auto& j : p.body.joints) j.state = core::TrackingState::Tracked;
  p.body[JointId::SpineBase].p_D = at(256, 230);
  p.body[JointId::SpineShoulder].p_D = at(256, 120);
  p.body[JointId::ShoulderRight].p_D = at(290, 120);
  p.body[JointId::ElbowRight].p_D = at(320, 120);
  p.body[JointId::WristRight].p_D = at(350, 120);
  p.body[JointId::ShoulderLeft].p_D = at(222, 120);
  p.body[JointId::ElbowLeft].p_D = at(192, 120);
  p.body[JointId::WristLeft].p_D = at(162, 120);
  p.body[JointId::HipRight].p_D = at(266, 230);
  p.body[JointId::KneeRight].p_D = at(266, 300);
  p.body[JointId::AnkleRight].p_D = at(266, 370);
  p.body[JointId::HipLeft].p_D = at(246, 230);
  p.body[JointId::KneeLeft].p_D = at(246, 300);
  p.body[JointId::AnkleLeft].p_D = at(246, 370);
  return p;
}

TEST(Silhouette, HeightAndBreadthsComeFromTheEdgesAndTheDepth) {
  const core::CameraModel cam = core::kinect_v2_depth();
  const double z = 2.5;
  BoxPerson p = box_person(cam, z);
  auto s = measure_silhouette(p.frame, p.body, 2, cam);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const double px_m = z / cam.fy;
  EXPECT_NEAR(s->height_m, (p.bottom - p.top + 1) * px_m, 1.0 * px_m);
  const double width = (p.right - p.left + 1) * z / cam.fx;
  EXPECT_NEAR(s->waist_m, width, 1.0 * z / cam.fx);
  EXPECT_NEAR(s->hips_m, width, 1.0 * z / cam.fx);
  // The upper arms: 11 px thick, scanned across.
  int arms = 0;
  for (const auto& k : s->key_points) {
    if (k.link == "ShoulderRight-ElbowRight" || k.link == "ShoulderLeft-ElbowLeft") {
      ++arms;
      EXPECT_TRUE(k.reliable);
      EXPECT_NEAR(k.width_m, 11 * px_m, 1.0 * px_m) << k.link;
    }
    // The two legs are one column here: a thigh's scan runs into the other thigh.
    if (k.link == "HipRight-KneeRight") {
      EXPECT_FALSE(k.reliable);
    }
  }
  EXPECT_EQ(arms, 2);
  // Holes inside the body (dropped depth, a body-index speckle) do not end the scan.
  for (int u = 240; u < 242; ++u) p.frame.body_index.index[static_cast<std::size_t>(175) * cam.width + u] = 255;
  auto holed = measure_silhouette(p.frame, p.body, 2, cam);
  ASSERT_TRUE(holed.ok());
  EXPECT_NEAR(holed->waist_m, s->waist_m, 1e-9);
}

TEST(Silhouette, AUserHalfOutOfViewOrWithoutImagesIsAnError) {
  const core::CameraModel cam = core::kinect_v2_depth();
  BoxPerson p = box_person(cam);
  for (int v = 300; v < cam.height; ++v) {  // the legs run off the bottom of the image
    for (int u = p.left; u <= p.right; ++u) p.frame.body_index.index[static_cast<std::size_t>(v) * cam.width + u] = 2;
  }
  auto cut = measure_silhouette(p.frame, p.body, 2, cam);
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.error().message.find("half out of view"), std::string::npos) << cut.error().message;
  BoxPerson q = box_person(cam);
  q.frame.depth = {};
  auto none = measure_silhouette(q.frame, q.body, 2, cam);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("no depth"), std::string::npos);
  BoxPerson r = box_person(cam);
  r.frame.depth.resize(256, 212);
  auto wrong = measure_silhouette(r.frame, r.body, 2, cam);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().message.find("differ in size"), std::string::npos);
}

TEST(Calibration, TheTemplatesStatureIsTheGenerators) {
  for (double H : {1.52, 1.75, 1.94}) {
    anatomy::BodyParameters b;
    b.stature_m = H;
    b.sex = anatomy::Sex::Female;
    EXPECT_NEAR(anatomy::stature_of(anatomy::skeleton_for(b)), H, 1e-6);
  }
  EXPECT_TRUE(clothing_allowance("loose").has_value());
  EXPECT_GT(clothing_allowance("loose")->first, clothing_allowance("tight")->first);
  EXPECT_FALSE(clothing_allowance("wetsuit").has_value());
}

}  // namespace
}  // namespace anatomirror::calibrate

namespace anatomirror::calibrate {
namespace {

TEST(Calibration, TheTemplatesTorsoBreadthsAreMeasured) {
  anatomy::BodyParameters b;
  b.stature_m = 1.75;
  anatomy::GenerateOptions go;
  go.detail = anatomy::Detail::Light;
  go.systems = {true, false, false, false};
  go.rig = false;
  auto m = anatomy::generate_anatomy(b, go);
  ASSERT_TRUE(m.ok()) << m.error().message;
  const TorsoBreadths t = torso_breadths(*m);
  // ANSUR-proportioned male of 1.75 m: waist breadth about 0.186 H, hips about 0.197 H.
  EXPECT_NEAR(t.waist_m, 0.186 * 1.75, 0.05);
  EXPECT_NEAR(t.hips_m, 0.197 * 1.75, 0.06);
  EXPECT_GT(t.chest_m, 0.2);
  b.girth = 1.2;
  auto wide = anatomy::generate_anatomy(b, go);
  ASSERT_TRUE(wide.ok());
  EXPECT_GT(torso_breadths(*wide).waist_m, 1.1 * t.waist_m);
}

}  // namespace
}  // namespace anatomirror::calibrate

#include "anatomirror/calibrate/bone_check.hpp"

namespace anatomirror::calibrate {
namespace {

anatomy::Mesh cube(const Eigen::Vector3f& c, float half) {
  anatomy::Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.push_back(c + half * Eigen::Vector3f(i & 1 ? 1.f : -1.f, i & 2 ? 1.f : -1.f, i & 4 ? 1.f : -1.f));
  }
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

TEST(BoneCheck, GapsAtJointsAndBonesInsideBonesAreMeasured) {
  anatomy::AnatomyModel m;
  auto bone = [&](const std::string& name, JointId segment, const Eigen::Vector3f& c, float half) {
    anatomy::Structure s;
    s.name = name;
    s.system = anatomy::System::Bone;
    s.segment = segment;
    s.mesh = cube(c, half);
    m.structures.push_back(s);
  };
  // Upper arm (segment ShoulderRight) 1 cm below the scapula (segment SpineShoulder): the joint
  // ShoulderRight has a 10 mm gap. A second bone of the scapula's segment, a small cube, sits
  // 4 mm deep inside the upper arm's cube.
  bone("scapula", JointId::SpineShoulder, {0, 0.10f, 0}, 0.05f);
  bone("humerus", JointId::ShoulderRight, {0, -0.01f, 0}, 0.05f);  // top at 0.04, scapula bottom 0.05
  bone("sesamoid", JointId::SpineShoulder, {0.0f, -0.04f, 0.0f}, 0.004f);
  anatomy::Structure skin;
  skin.system = anatomy::System::Skin;
  skin.mesh = cube({0, 0, 0}, 0.5f);
  m.structures.push_back(skin);  // not a bone: ignored
  const BoneCheck c = check_bones(m);
  ASSERT_EQ(c.joints.size(), 1u);
  EXPECT_EQ(c.joints[0].joint, JointId::ShoulderRight);
  // Gaps are between vertices (the meshes are dense; these cubes are not): still the 10 mm.
  EXPECT_NEAR(c.joints[0].gap_mm, 10.0, 0.01);
  EXPECT_EQ(c.vertices, 24);
  EXPECT_EQ(c.vertices_inside, 8);  // the sesamoid's corners, inside the humerus
  EXPECT_EQ(c.pairs_interpenetrating, 1);
  EXPECT_EQ(c.worst_pair, "sesamoid in humerus");
  // Without the sesamoid: a clean 10 mm gap and nothing inside.
  m.structures.erase(m.structures.begin() + 2);
  const BoneCheck d = check_bones(m);
  ASSERT_EQ(d.joints.size(), 1u);
  EXPECT_NEAR(d.joints[0].gap_mm, 10.0, 0.01);
  EXPECT_EQ(d.vertices_inside, 0);
  EXPECT_EQ(d.pairs_interpenetrating, 0);
}

}  // namespace
}  // namespace anatomirror::calibrate

namespace anatomirror::calibrate {
namespace {

TEST(LimbGirth, ScalingALimbThickensItsSoftTissueAndLeavesTheBones) {
  anatomy::BodyParameters b;
  b.stature_m = 1.70;
  anatomy::GenerateOptions go;
  go.detail = anatomy::Detail::Light;
  auto m = anatomy::generate_anatomy(b, go);
  ASSERT_TRUE(m.ok()) << m.error().message;
  const double r0 = limb_radius(*m, Limb::Forearm), w0 = limb_width(*m, Limb::Forearm);
  const double thigh0 = limb_radius(*m, Limb::Thigh);
  ASSERT_GT(r0, 0.02);
  EXPECT_NEAR(w0, 2 * r0, 0.3 * w0);  // roughly round
  std::vector<anatomy::Structure> before = m->structures;
  scale_limbs(*m, {1.0, 1.2, 1.0, 1.0});
  EXPECT_NEAR(limb_radius(*m, Limb::Forearm), 1.2 * r0, 0.02 * r0);
  EXPECT_NEAR(limb_width(*m, Limb::Forearm), 1.2 * w0, 0.05 * w0);
  EXPECT_NEAR(limb_radius(*m, Limb::Thigh), thigh0, 1e-9);
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (before[i].system != anatomy::System::Bone) continue;
    EXPECT_EQ(before[i].mesh.positions, m->structures[i].mesh.positions) << before[i].name;
  }
  // The forearm's muscles stay inside its skin: none reaches further from the bone's axis.
  const Vector3d e = m->joints_A[core::index(JointId::ElbowRight)];
  const Vector3d u = (m->joints_A[core::index(JointId::WristRight)] - e).normalized();
  auto radius = [&](const Eigen::Vector3f& p) {
    const Vector3d d = p.cast<double>() - e;
    return (d - d.dot(u) * u).norm();
  };
  double skin_max = 0, muscle_max = 0;
  for (const auto& s : m->structures) {
    for (std::size_t v = 0; v < s.mesh.positions.size(); ++v) {
      const double along = (s.mesh.positions[v].cast<double>() - e).dot(u);
      if (along < 0.1 || along > 0.15 || s.weights[v].joint[0] != core::index(JointId::ElbowRight)) continue;
      const double r = radius(s.mesh.positions[v]);
      if (s.system == anatomy::System::Skin) skin_max = std::max(skin_max, r);
      if (s.system == anatomy::System::Muscle) muscle_max = std::max(muscle_max, r);
    }
  }
  ASSERT_GT(skin_max, 0);
  ASSERT_GT(muscle_max, 0);
  EXPECT_LT(muscle_max, skin_max);
}

}  // namespace
}  // namespace anatomirror::calibrate

namespace anatomirror::calibrate {
namespace {

// The calibration inside a live session (user_calibration.hpp): the guide walks through the
// poses in order as they are held, only the T-pose's images are kept, another user starts
// over, and calibrating before every pose is held says what is missing.
TEST(SessionCalibrator, GuidesThroughThePosesAndKeepsOnlyTheTPosesImages) {
  const auto s = stream_of({{Arms::Down, Knee::None, 30},
                            {Arms::T, Knee::None, 45},
                            {Arms::Flexed, Knee::None, 45},
                            {Arms::Down, Knee::Left, 45},
                            {Arms::Down, Knee::Right, 45},
                            {Arms::Down, Knee::None, 30}});
  SessionCalibrator sc;
  EXPECT_FALSE(sc.guide().complete());
  ASSERT_TRUE(sc.guide().next.has_value());
  EXPECT_EQ(*sc.guide().next, CalibrationPose::TPose);
  std::vector<CalibrationPose> asked;
  core::SensorFrame f;
  f.depth.resize(8, 8);  // stand-in images: what is kept, not what they show
  f.body_index.resize(8, 8);
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    f.index = static_cast<std::int64_t>(i);
    f.bodies = s.frames[i];
    f.body_slot = {0};
    const PoseGuide& g = sc.add(f, std::uint64_t{7});
    if (g.next && (asked.empty() || asked.back() != *g.next)) asked.push_back(*g.next);
    if (i == 60) {
      EXPECT_EQ(*g.next, CalibrationPose::TPose);
      EXPECT_GT(g.held_s, 0.3);
      EXPECT_LT(g.held_s, g.needed_s);
      ASSERT_FALSE(sc.calibrate(io::SourceInfo{}).ok());  // not every pose held yet
    }
  }
  EXPECT_TRUE(sc.guide().complete());
  EXPECT_EQ(asked, (std::vector<CalibrationPose>{CalibrationPose::TPose, CalibrationPose::ElbowFlexion,
                                                 CalibrationPose::KneeFlexionLeft, CalibrationPose::KneeFlexionRight}));
  for (bool d : sc.guide().done) EXPECT_TRUE(d);
  EXPECT_TRUE(sc.guide().missing.empty());
  // The T-pose was held for 45 frames: its frames' images are kept, and those of the last
  // frames, whose pose is not settled yet (53 frames: 1.5 s of hold and 8 neighbours).
  EXPECT_GT(sc.frames_with_images(), 30u + 53u);
  EXPECT_LT(sc.frames_with_images(), 45u + 53u + 1u);
  // Another user in view starts over.
  f.bodies.bodies[0].id = 8;
  sc.add(f, std::uint64_t{8});
  EXPECT_FALSE(sc.guide().complete());
  EXPECT_EQ(sc.guide().frames, 1);
  // No user: nothing is collected.
  sc.add(f, std::nullopt);
  EXPECT_EQ(sc.guide().frames, 1);
}

TEST(SessionCalibrator, CalibratingWithoutAUserOrPosesSaysWhatIsMissing) {
  SessionCalibrator sc;
  io::SourceInfo info;
  info.source = "the test";
  auto r = sc.calibrate(info);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("no user"), std::string::npos) << r.error().message;
  const auto s = stream_of({{Arms::T, Knee::None, 45}});
  core::SensorFrame f;
  for (const auto& bf : s.frames) {
    f.bodies = bf;
    sc.add(f, std::uint64_t{7});
  }
  r = sc.calibrate(info);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("elbow flexion"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace anatomirror::calibrate
