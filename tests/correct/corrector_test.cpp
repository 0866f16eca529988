// The per-frame image-space correction (correct/corrector.hpp) on synthetic depth-grid scenes
// (an arm whose anatomy is drawn beside the user's silhouette), its pass-through of faulty
// frames, the occlusion layering, and (with GL) the layering of a hand crossing in front of the
// torso checked against the true depth order of the rendered anatomy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/correct/corrector.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/render/warp_compositor.hpp"
#include "anatomirror/synth/motion.hpp"
#include "anatomirror/track/pose.hpp"

namespace anatomirror::correct {
namespace {

using core::JointId;
using Layers = std::array<render::ImageRGBA8, anatomy::kRegionCount>;

constexpr double kZ = 2.5;  // m
const std::array<double, anatomy::kRegionCount> kRadii{0.15, 0.05, 0.05, 0.07, 0.07};
constexpr int kArm = static_cast<int>(anatomy::Region::LeftArm);

/// What every scene on the depth grid holds: the region layers, depth, body index and both
/// skeletons, empty (no anatomy, no user) until a scene draws them.
struct DepthGridScene {
  core::CameraModel camera = core::kinect_v2_depth();
  Layers layers;
  core::DepthImage16 depth;
  core::BodyIndexImage body_index;
  core::Body kinect;
  core::JointPositions anatomy_joints{};

  DepthGridScene() {
    for (auto& L : layers) {
      L.resize(camera.width, camera.height);
      std::fill(L.rgba.begin(), L.rgba.end(), std::uint8_t{0});
    }
    depth.resize(camera.width, camera.height);
    body_index.resize(camera.width, camera.height);
    kinect.id = 1;
  }

  CorrectionInput input() const {
    CorrectionInput in;
    in.layers = &layers;
    in.depth = &depth;
    in.body_index = &body_index;
    in.slot = 0;
    in.anatomy_joints = anatomy_joints;
    in.kinect_body = &kinect;
    return in;
  }

  /// The scene corrected by `o` with every region warped whatever its η (skip_eta overridden).
  CorrectionResult correct_all(CorrectionOptions o = {}) const {
    o.skip_eta = 2.0;
    Corrector c(camera, kRadii, o);
    CorrectionResult r;
    Layers warped;
    EXPECT_TRUE(c.correct(input(), r, warped));
    return r;
  }
};

/// A vertical left arm on the depth grid: the user's silhouette is `width_px` wide centred on
/// column `user_u`; its anatomy (the left-arm layer) is `anatomy_width_px` wide centred on
/// `anatomy_u`, rows v0..v1. The Kinect skeleton lies on the user, the anatomy skeleton on the
/// anatomy.
struct ArmScene : DepthGridScene {
  ArmScene(double user_u, double anatomy_u, int width_px = 20, int anatomy_width_px = 14, int v0 = 100, int v1 = 300) {
    const int W = camera.width, H = camera.height;
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        const bool user = v >= v0 && v < v1 + 10 && std::abs(u - user_u) < width_px / 2.0;
        body_index.index[i] = user ? 0 : core::BodyIndexImage::kNoBody;
        depth.mm[i] = user ? 2500 : 4000;
        const bool arm = v >= v0 + 5 && v < v1 && std::abs(u - anatomy_u) < anatomy_width_px / 2.0;
        if (arm) {
          std::uint8_t* p = layers[static_cast<int>(anatomy::Region::LeftArm)].at(u, v);
          p[0] = 200, p[1] = 40, p[2] = 40, p[3] = 255;
        }
      }
    }
    // Every joint somewhere sensible (the other regions draw nothing); the arm's on its line.
    for (int j = 0; j < core::kJointCount; ++j) {
      anatomy_joints[j] = camera.unproject({user_u + 60, 200}, kZ);
      kinect.joints[j].p_D = anatomy_joints[j];
      kinect.joints[j].state = core::TrackingState::Tracked;
    }
    const std::pair<JointId, double> arm[] = {{JointId::ShoulderLeft, v0},
                                              {JointId::ElbowLeft, v0 + 0.35 * (v1 - v0)},
                                              {JointId::WristLeft, v0 + 0.7 * (v1 - v0)},
                                              {JointId::HandLeft, v0 + 0.85 * (v1 - v0)},
                                              {JointId::HandTipLeft, static_cast<double>(v1)}};
    for (auto [j, v] : arm) {
      anatomy_joints[core::index(j)] = camera.unproject({anatomy_u, v}, kZ);
      kinect.joints[core::index(j)].p_D = camera.unproject({user_u, v}, kZ);
    }
  }
};

TEST(Corrector, MovesAnArmDrawnBesideTheUserOntoIt) {
  ArmScene scene(200, 207);
  Corrector c(scene.camera, kRadii);
  CorrectionResult r;
  Layers warped;
  ASSERT_TRUE(c.correct(scene.input(), r, warped));
  const RegionCorrection& arm = r.regions[kArm];
  EXPECT_EQ(arm.skipped, SkipReason::None) << name(arm.skipped);
  EXPECT_LT(arm.eta_before, 0.8);
  EXPECT_GT(arm.eta_after, 0.97);
  EXPECT_GT(arm.features, 20);
  // Aligned, not shrunk to fit: the arm keeps its size (it is narrower than the user).
  EXPECT_NEAR(static_cast<double>(arm.pixels_after) / arm.pixels_before, 1.0, 0.08);
  EXPECT_GT(r.eta_after.coverage, 0.9 * r.eta_before.coverage);
  // The updated 2D skeleton moved toward the user's line (column 200).
  EXPECT_LT(std::abs(r.updated_2d[core::index(JointId::ElbowLeft)].x() - 200), 4.0);
  // Regions without anatomy are left alone, with that reason.
  EXPECT_EQ(r.regions[0].skipped, SkipReason::NoAnatomy);
  EXPECT_EQ(r.regions_warped, 1);
}

TEST(Corrector, AnArmAlreadyInsideStaysWhereItIs) {
  ArmScene scene(200, 200);
  CorrectionOptions o;
  o.skip_eta = 2.0;  // warp it anyway
  Corrector c(scene.camera, kRadii, o);
  CorrectionResult r;
  Layers warped;
  ASSERT_TRUE(c.correct(scene.input(), r, warped));
  EXPECT_GE(r.regions[kArm].eta_after, 0.999);
  EXPECT_LT(r.regions[kArm].max_shift_px, 1.0);
}

TEST(Corrector, AWideAnatomyIsNarrowedToFitNotInflatedWhenNarrow) {
  ArmScene wide(200, 200, 20, 30);  // anatomy wider than the user
  CorrectionOptions o;
  o.skip_eta = 2.0;
  Corrector c(wide.camera, kRadii, o);
  CorrectionResult r;
  Layers warped;
  ASSERT_TRUE(c.correct(wide.input(), r, warped));
  EXPECT_GT(r.regions[kArm].eta_after, r.regions[kArm].eta_before + 0.05);
  EXPECT_LT(r.regions[kArm].pixels_after, r.regions[kArm].pixels_before);
}

/// A left arm pointing at the camera, seen end-on: the user's arm is a disc of radius 9 px at
/// (200, 145), 1.95 m away, above a trunk 2.5 m away (rows 175 on); the arm's anatomy is the same
/// disc drawn at `anatomy_uv`, its five joints 2 px apart there, 0.1 m apart in depth
/// from 2.3 m (the shoulder) to 1.9 m (the hand tip), so every link is foreshortened. The
/// Kinect arm is on the user's (or at `kinect_uv`).
struct EndOnArmScene : DepthGridScene {
  explicit EndOnArmScene(Eigen::Vector2d anatomy_uv, bool with_arm = true,
                         std::optional<Eigen::Vector2d> kinect_uv = std::nullopt) {
    const int W = camera.width, H = camera.height;
    const Eigen::Vector2d arm_uv(200, 145);
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        const bool arm = with_arm && (Eigen::Vector2d(u, v) - arm_uv).norm() <= 9.0;
        const bool trunk = v >= 175 && v < 330 && std::abs(u - 200) <= 40;
        body_index.index[i] = arm || trunk ? 0 : core::BodyIndexImage::kNoBody;
        depth.mm[i] = arm ? 1950 : trunk ? 2500 : 4000;
        if ((Eigen::Vector2d(u, v) - anatomy_uv).norm() <= 9.0) {
          std::uint8_t* p = layers[static_cast<int>(anatomy::Region::LeftArm)].at(u, v);
          p[0] = 200, p[1] = 40, p[2] = 40, p[3] = 255;
        }
      }
    }
    for (int j = 0; j < core::kJointCount; ++j) {
      anatomy_joints[j] = camera.unproject({420, 200}, kZ);
      kinect.joints[j].p_D = anatomy_joints[j];
      kinect.joints[j].state = core::TrackingState::Tracked;
    }
    const JointId arm_joints[] = {JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft, JointId::HandLeft,
                                  JointId::HandTipLeft};
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector2d d(1.5 * k, -1.5 * k);
      anatomy_joints[core::index(arm_joints[k])] = camera.unproject(anatomy_uv + d, 2.3 - 0.1 * k);
      kinect.joints[core::index(arm_joints[k])].p_D = camera.unproject(kinect_uv.value_or(arm_uv) + d, 2.3 - 0.1 * k);
    }
  }
};

TEST(Corrector, AnArmPointingAtTheCameraIsMovedOntoItsOutline) {
  // Drawn 4 px right and 6 px below the user's arm: its normals find nothing (every link is
  // foreshortened), so only the limb shift can move it.
  EndOnArmScene scene({204, 151});
  CorrectionResult r = scene.correct_all();
  const RegionCorrection& arm = r.regions[kArm];
  ASSERT_EQ(arm.skipped, SkipReason::None) << name(arm.skipped) << " shift " << arm.limb_shift_px.transpose()
                                           << " eta " << arm.eta_before;
  EXPECT_EQ(arm.features, 0);
  EXPECT_LT(arm.eta_before, 0.6);
  EXPECT_GT(arm.eta_after, 0.95);
  EXPECT_NEAR(arm.limb_shift_px.x(), -4.0, 1.0);
  EXPECT_NEAR(arm.limb_shift_px.y(), -6.0, 1.0);
  // Moved, not shrunk.
  EXPECT_NEAR(static_cast<double>(arm.pixels_after) / arm.pixels_before, 1.0, 0.05);

  // Off: the same arm stays where it was drawn (nothing else can move it).
  CorrectionOptions o;
  o.limb_shift_px = 0;
  r = scene.correct_all(o);
  EXPECT_EQ(r.regions[kArm].limb_shift_px, Eigen::Vector2d::Zero());
  EXPECT_LT(r.regions[kArm].eta_after, 0.6);
}

TEST(Corrector, AnArmPointingAtTheCameraIsNotSlidOntoTheTrunkBehindIt) {
  // The user's arm is not seen (out of the body index), and the Kinect puts it over the top of
  // the trunk, which lies 0.5 m behind the arm; its anatomy is drawn just above the trunk.
  // Moving it down would put it "inside" the silhouette, on the part of the user nearest the
  // arm's Kinect links.
  EndOnArmScene scene({200, 170}, /*with_arm=*/false, Eigen::Vector2d(200, 183));
  CorrectionResult r = scene.correct_all();
  EXPECT_EQ(r.regions[kArm].limb_shift_px, Eigen::Vector2d::Zero());
  // Without the depth test it would be slid onto the trunk: the test above is what stops it.
  CorrectionOptions o;
  o.limb_shift_depth_m = 10.0;
  r = scene.correct_all(o);
  EXPECT_GT(r.regions[kArm].limb_shift_px.y(), 3.0);
}

/// A vertical left arm whose anatomy reaches 15 px below the user's: the user's arm ends at row
/// 285, the anatomy's forearm and hand run on to row 300 (the tracker put the wrist low). Its
/// sides are on the user's, so no normal and no turn can shorten it.
struct LongArmScene : DepthGridScene {
  LongArmScene() {
    const int W = camera.width, H = camera.height;
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        const bool user = v >= 100 && v < 285 && std::abs(u - 200) < 10;
        body_index.index[i] = user ? 0 : core::BodyIndexImage::kNoBody;
        depth.mm[i] = user ? 2500 : 4000;
        if (v >= 105 && v < 300 && std::abs(u - 200) < 7) {
          std::uint8_t* p = layers[kArm].at(u, v);
          p[0] = 200, p[1] = 40, p[2] = 40, p[3] = 255;
        }
      }
    }
    for (int j = 0; j < core::kJointCount; ++j) {
      anatomy_joints[j] = camera.unproject({260, 200}, kZ);
      kinect.joints[j].p_D = anatomy_joints[j];
      kinect.joints[j].state = core::TrackingState::Tracked;
    }
    const std::pair<JointId, double> arm[] = {{JointId::ShoulderLeft, 100}, {JointId::ElbowLeft, 170},
                                              {JointId::WristLeft, 240}, {JointId::HandLeft, 270},
                                              {JointId::HandTipLeft, 300}};
    for (auto [j, v] : arm) {
      anatomy_joints[core::index(j)] = camera.unproject({200, v}, kZ);
      kinect.joints[core::index(j)].p_D = anatomy_joints[core::index(j)];
    }
  }
};

TEST(Corrector, AnArmDrawnTooLongIsShortenedOntoTheUser) {
  LongArmScene scene;
  CorrectionResult r = scene.correct_all();
  const RegionCorrection& arm = r.regions[kArm];
  ASSERT_EQ(arm.skipped, SkipReason::None) << name(arm.skipped);
  EXPECT_LT(arm.eta_before, 0.93);
  EXPECT_GT(arm.eta_after, 0.98);
  // The wrist moved up by what hangs below (15 px), not sideways; the arm kept what lies on
  // the user.
  EXPECT_NEAR(arm.end_shift_px.y(), -15.0, 3.0);
  EXPECT_GT(static_cast<double>(arm.pixels_after) / arm.pixels_before, 0.88);
  EXPECT_LT(std::abs(arm.end_shift_px.x()), 2.0);
  // Off: the same arm keeps what hangs below the user.
  CorrectionOptions o;
  o.end_search_px = 0;
  r = scene.correct_all(o);
  EXPECT_EQ(r.regions[kArm].end_shift_px, Eigen::Vector2d::Zero());
  EXPECT_LT(r.regions[kArm].eta_after, 0.95);
}

/// A left arm hanging beside the torso at the same depth, so the two are one silhouette
/// (columns 150–229 the torso, 230–245 the arm, rows 100–319). The anatomy's arm is wider than
/// the user's (24 px), hangs from the shoulder at (238, 105) and is turned 10° outward, so its
/// lower part lies off the user. The Kinect skeleton is on the user: its spine down column 190.
struct ArmBesideTorsoScene : DepthGridScene {
  static constexpr double kTurn = 10.0 * M_PI / 180.0;  // outward, about the shoulder
  Eigen::Vector2d shoulder{238, 105};
  Eigen::Vector2d down{std::sin(kTurn), std::cos(kTurn)};  // the anatomy arm's direction

  ArmBesideTorsoScene() {
    const int W = camera.width, H = camera.height;
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        const bool user = v >= 100 && v < 320 && u >= 150 && u < 246;
        body_index.index[i] = user ? 0 : core::BodyIndexImage::kNoBody;
        depth.mm[i] = user ? 2500 : 4000;
        const Eigen::Vector2d d = Eigen::Vector2d(u, v) - shoulder;
        const double along = d.dot(down), across = d.x() * down.y() - d.y() * down.x();
        if (along >= 0 && along < 190 && std::abs(across) < 12) {
          std::uint8_t* p = layers[kArm].at(u, v);
          p[0] = 200, p[1] = 40, p[2] = 40, p[3] = 255;
        }
      }
    }
    for (int j = 0; j < core::kJointCount; ++j) {  // the joints not placed below: far off
      anatomy_joints[j] = camera.unproject({420, 400}, kZ);
      kinect.joints[j].p_D = anatomy_joints[j];
      kinect.joints[j].state = core::TrackingState::Tracked;
    }
    const std::pair<JointId, Eigen::Vector2d> trunk[] = {
        {JointId::SpineBase, {190, 305}}, {JointId::SpineMid, {190, 210}}, {JointId::SpineShoulder, {190, 110}},
        {JointId::Neck, {190, 95}},       {JointId::Head, {190, 70}},      {JointId::ShoulderRight, {150, 105}},
        {JointId::HipLeft, {210, 310}},   {JointId::HipRight, {170, 310}}};
    for (auto [j, uv] : trunk) {
      anatomy_joints[core::index(j)] = camera.unproject(uv, kZ);
      kinect.joints[core::index(j)].p_D = anatomy_joints[core::index(j)];
    }
    const std::pair<JointId, double> arm[] = {{JointId::ShoulderLeft, 0},  {JointId::ElbowLeft, 70},
                                              {JointId::WristLeft, 140}, {JointId::HandLeft, 165},
                                              {JointId::HandTipLeft, 190}};
    for (auto [j, along] : arm) {
      anatomy_joints[core::index(j)] = camera.unproject(shoulder + along * down, kZ);
      kinect.joints[core::index(j)].p_D = camera.unproject(shoulder + Eigen::Vector2d(0, along), kZ);
    }
  }
};

TEST(Corrector, AnArmBesideTheTorsoIsNotTurnedOntoTheTorso) {
  // Turned inward far enough, the whole arm would lie on the user's torso: every pixel "on the
  // user". The limb search counts only the part of the user nearest the arm's Kinect links, so
  // the arm comes back onto the user's arm, the wrist near its Kinect landmark.
  ArmBesideTorsoScene scene;
  const CorrectionResult r = scene.correct_all();
  const RegionCorrection& arm = r.regions[kArm];
  ASSERT_EQ(arm.skipped, SkipReason::None) << name(arm.skipped);
  const Eigen::Vector2d wrist = r.updated_2d[core::index(JointId::WristLeft)];
  const Eigen::Vector2d kinect_wrist = r.kinect_2d[core::index(JointId::WristLeft)];
  EXPECT_LT((r.anatomy_2d[core::index(JointId::WristLeft)] - kinect_wrist).norm(), 30.0);  // drawn 24 px out
  EXPECT_LT((wrist - kinect_wrist).norm(), 8.0) << "wrist at " << wrist.transpose();
  EXPECT_GT(wrist.x(), 230.0);  // not on the torso
  EXPECT_GT(arm.eta_after, arm.eta_before);
}

/// Head and torso on the depth grid: the user's silhouette where `user(u, v)`, the head-and-torso
/// layer where `anatomy(u, v)`; the `placed` joints (px) for both skeletons, the others off to
/// the side. Corrected with every region warped whatever its η.
struct TorsoScene : DepthGridScene {
  Layers warped;
  CorrectionResult result;

  template <class User, class Anatomy>
  TorsoScene(User user, Anatomy anatomy, std::initializer_list<std::pair<JointId, Eigen::Vector2d>> placed) {
    const int W = camera.width, H = camera.height;
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        body_index.index[i] = user(u, v) ? 0 : core::BodyIndexImage::kNoBody;
        depth.mm[i] = user(u, v) ? 2500 : 4000;
        if (anatomy(u, v)) {
          std::uint8_t* p = layers[static_cast<int>(anatomy::Region::HeadTorso)].at(u, v);
          p[0] = 200, p[1] = 200, p[2] = 200, p[3] = 255;
        }
      }
    }
    for (int j = 0; j < core::kJointCount; ++j) anatomy_joints[j] = camera.unproject({420, 200}, kZ);
    for (auto [j, uv] : placed) anatomy_joints[core::index(j)] = camera.unproject(uv, kZ);
    for (int j = 0; j < core::kJointCount; ++j) {
      kinect.joints[j].p_D = anatomy_joints[j];
      kinect.joints[j].state = core::TrackingState::Tracked;
    }
  }

  Status correct() {
    CorrectionOptions o;
    o.skip_eta = 2.0;  // warp it whatever its eta
    Corrector corrector(camera, kRadii, o);
    return corrector.correct(input(), result, warped);
  }
  const RegionCorrection& head() const { return result.regions[static_cast<int>(anatomy::Region::HeadTorso)]; }
};

TEST(Corrector, TheTopOfTheHeadIsPulledIntoTheSilhouette) {
  // Head and torso as one upright bar, 40 px wide: the user's from row 100, the anatomy's from
  // row 92, so the skull pokes 8 px out of the top of the silhouette. The side features see a
  // bar that fits; only the feature at the end of the head link (its cap) sees the top.
  const int u0 = 190, u1 = 230;
  const double c = 0.5 * (u0 + u1);
  TorsoScene scene([&](int u, int v) { return v >= 100 && v < 400 && u >= u0 - 1 && u < u1 + 1; },
                   [&](int u, int v) { return v >= 92 && v < 390 && u >= u0 && u < u1; },
                   {{JointId::Head, {c, 130}},
                    {JointId::Neck, {c, 150}},
                    {JointId::SpineShoulder, {c, 160}},
                    {JointId::SpineMid, {c, 250}},
                    {JointId::SpineBase, {c, 340}},
                    {JointId::ShoulderLeft, {c - 15, 165}},
                    {JointId::ShoulderRight, {c + 15, 165}},
                    {JointId::HipLeft, {c - 10, 340}},
                    {JointId::HipRight, {c + 10, 340}}});
  ASSERT_TRUE(scene.correct());
  const RegionCorrection& head = scene.head();
  ASSERT_EQ(head.skipped, SkipReason::None) << name(head.skipped);
  auto above_the_user = [&](const render::ImageRGBA8& L) {
    long n = 0;
    for (int v = 0; v < 100; ++v) {
      for (int u = 0; u < L.width; ++u) n += L.at(u, v)[3] >= 128;
    }
    return n;
  };
  const long before = above_the_user(scene.layers[0]), after = above_the_user(scene.warped[0]);
  EXPECT_EQ(before, 8 * (u1 - u0));
  EXPECT_LT(after, before / 3) << "anatomy pixels above the silhouette: " << before << " -> " << after;
  EXPECT_GT(head.eta_after, head.eta_before);
  // Pulled in, not shrunk away: the bar keeps most of its pixels.
  EXPECT_GT(static_cast<double>(head.pixels_after) / head.pixels_before, 0.95);
}

TEST(Corrector, AHeadDrawnBesideTheUsersMovesOntoIt) {
  // The user: a torso 40 px wide (rows 160..399) under a head 20 px wide (rows 100..159). The
  // anatomy: the same torso, its head 6 px to the right. The head's side features (and its
  // end feature, which follows them across) move it onto the user's.
  const int dx = 6;
  auto body = [](int u, int v, int shift) {
    if (v >= 160 && v < 400) return u >= 190 && u < 230;
    return v >= 100 && v < 160 && u >= 200 + shift && u < 220 + shift;
  };
  TorsoScene scene([&](int u, int v) { return body(u, v, 0) || body(u + 1, v, 0) || body(u - 1, v, 0); },  // a pixel wider
                   [&](int u, int v) { return v < 390 && body(u, v, dx); },
                   {{JointId::Head, {210.0 + dx, 128}},
                    {JointId::Neck, {210.0 + dx / 2.0, 158}},
                    {JointId::SpineShoulder, {210, 168}},
                    {JointId::SpineMid, {210, 260}},
                    {JointId::SpineBase, {210, 350}},
                    {JointId::ShoulderLeft, {195, 172}},
                    {JointId::ShoulderRight, {225, 172}},
                    {JointId::HipLeft, {200, 350}},
                    {JointId::HipRight, {220, 350}}});
  ASSERT_TRUE(scene.correct());
  const RegionCorrection& head = scene.head();
  ASSERT_EQ(head.skipped, SkipReason::None) << name(head.skipped);
  auto outside_in_head_rows = [&](const render::ImageRGBA8& L) {
    long n = 0;
    for (int v = 90; v < 160; ++v) {
      for (int u = 0; u < L.width; ++u) {
        n += L.at(u, v)[3] >= 128 && scene.body_index.index[static_cast<std::size_t>(v) * L.width + u] != 0;
      }
    }
    return n;
  };
  const long before = outside_in_head_rows(scene.layers[0]), after = outside_in_head_rows(scene.warped[0]);
  EXPECT_GT(before, 200);
  EXPECT_LT(after, before / 2) << "head pixels outside the user: " << before << " -> " << after;
  EXPECT_GT(head.eta_after, head.eta_before);
}

TEST(Corrector, SkipsRegionsAboveTheEtaThreshold) {
  ArmScene scene(200, 207);
  CorrectionOptions o;
  o.skip_eta = 0.5;
  Corrector c(scene.camera, kRadii, o);
  CorrectionResult r;
  Layers warped;
  ASSERT_TRUE(c.correct(scene.input(), r, warped));
  EXPECT_EQ(r.regions[kArm].skipped, SkipReason::EtaAboveThreshold);
  EXPECT_EQ(warped[kArm].rgba, scene.layers[kArm].rgba);
  EXPECT_EQ(r.regions[kArm].eta_after, r.regions[kArm].eta_before);
}

TEST(Corrector, FaultyFramesPassThroughWithAReason) {
  Layers warped;
  CorrectionResult r;
  {  // no body index (a recording without one, or a frame that lost it)
    ArmScene s(200, 207);
    Corrector c(s.camera, kRadii);
    s.body_index = core::BodyIndexImage{};
    ASSERT_TRUE(c.correct(s.input(), r, warped));
    EXPECT_EQ(r.regions[kArm].skipped, SkipReason::NoUser);
    EXPECT_EQ(warped[kArm].rgba, s.layers[kArm].rgba);
    EXPECT_FALSE(r.reason.empty());
  }
  {  // nobody in the body index
    ArmScene s(200, 207);
    Corrector c(s.camera, kRadii);
    std::fill(s.body_index.index.begin(), s.body_index.index.end(), core::BodyIndexImage::kNoBody);
    ASSERT_TRUE(c.correct(s.input(), r, warped));
    EXPECT_EQ(r.regions[kArm].skipped, SkipReason::NoUser);
  }
  {  // no raw skeleton
    ArmScene s(200, 207);
    Corrector c(s.camera, kRadii);
    CorrectionInput in = s.input();
    in.kinect_body = nullptr;
    ASSERT_TRUE(c.correct(in, r, warped));
    EXPECT_EQ(r.regions[kArm].skipped, SkipReason::NoKinectBody);
  }
  {  // a depth map full of holes: no crash; corrected from the silhouette alone or passed through
    ArmScene s(200, 207);
    Corrector c(s.camera, kRadii);
    std::fill(s.depth.mm.begin(), s.depth.mm.end(), std::uint16_t{0});
    ASSERT_TRUE(c.correct(s.input(), r, warped));
    EXPECT_TRUE(std::isfinite(r.regions[kArm].eta_after));
  }
  {  // NaN anatomy joints: out of view, passed through
    ArmScene s(200, 207);
    Corrector c(s.camera, kRadii);
    s.anatomy_joints[core::index(JointId::ElbowLeft)].x() = std::numeric_limits<double>::quiet_NaN();
    ASSERT_TRUE(c.correct(s.input(), r, warped));
    EXPECT_EQ(r.regions[kArm].skipped, SkipReason::OutOfView);
    EXPECT_EQ(warped[kArm].rgba, s.layers[kArm].rgba);
  }
  {  // all raw joints inferred: no landmarks and no Kinect rays; anatomy rays still find the depth contour
    ArmScene s(200, 207);
    Corrector c(s.camera, kRadii);
    for (auto& j : s.kinect.joints) j.state = core::TrackingState::Inferred;
    ASSERT_TRUE(c.correct(s.input(), r, warped));
    EXPECT_EQ(r.regions[kArm].landmarks, 0);
    EXPECT_GE(r.regions[kArm].eta_after, r.regions[kArm].eta_before);
  }
  {  // the user partly out of the image (the arm runs off the bottom)
    ArmScene s(200, 207, 20, 14, 300, 440);
    Corrector c(s.camera, kRadii);
    ASSERT_TRUE(c.correct(s.input(), r, warped));
    EXPECT_TRUE(std::isfinite(r.regions[kArm].eta_after));
  }
  {  // empty contours: the user's depth constant and nothing around it either
    ArmScene s(200, 207);
    Corrector c(s.camera, kRadii);
    std::fill(s.depth.mm.begin(), s.depth.mm.end(), std::uint16_t{2500});
    std::fill(s.body_index.index.begin(), s.body_index.index.end(), std::uint8_t{0});
    ASSERT_TRUE(c.correct(s.input(), r, warped));
    EXPECT_TRUE(std::isfinite(r.regions[kArm].eta_after));
  }
}

TEST(Corrector, WrongSizesAreErrors) {
  ArmScene s(200, 207);
  Corrector c(s.camera, kRadii);
  CorrectionResult r;
  Layers warped;
  s.layers[2].resize(100, 100);
  const Status st = c.correct(s.input(), r, warped);
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("100 x 100"), std::string::npos) << st.error().message;
  ArmScene t(200, 207);
  t.body_index.resize(256, 212);
  EXPECT_FALSE(c.correct(t.input(), r, warped));
}

TEST(Corrector, IsDeterministic) {
  ArmScene s(200, 207);
  Corrector a(s.camera, kRadii), b(s.camera, kRadii);
  CorrectionResult ra, rb;
  Layers wa, wb;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(a.correct(s.input(), ra, wa));
    ASSERT_TRUE(b.correct(s.input(), rb, wb));
    ASSERT_EQ(wa[kArm].rgba, wb[kArm].rgba);
    ASSERT_EQ(ra.regions[kArm].eta_after, rb.regions[kArm].eta_after);
  }
}

TEST(Corrector, BadOptionsAreNamed) {
  CorrectionOptions o;
  o.subdivisions = 0;
  ASSERT_FALSE(o.validate());
  EXPECT_NE(o.validate().error().message.find("subdivisions"), std::string::npos);
  o = {};
  o.tps.lambda = -1;
  EXPECT_FALSE(o.validate());
  o = {};
  o.canny_high = 1;
  EXPECT_FALSE(o.validate());
  for (double shift : {-1.0, 100.0, std::numeric_limits<double>::quiet_NaN()}) {
    o = {};
    o.limb_shift_px = shift;
    ASSERT_FALSE(o.validate()) << shift;
    EXPECT_NE(o.validate().error().message.find("limb_shift_px"), std::string::npos);
  }
  o = {};
  o.limb_shift_depth_m = 0;
  EXPECT_FALSE(o.validate());
  for (double shrink : {0.0, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    o = {};
    o.min_shrink = shrink;
    ASSERT_FALSE(o.validate()) << shrink;
    EXPECT_NE(o.validate().error().message.find("min_shrink"), std::string::npos);
  }
}

TEST(Occlusion, TheNearerCylinderWins) {
  RegionCylinders torso, arm;
  torso.links = {{{100, 50}, {100, 250}}};
  torso.z_m = {{2.5, 2.5}};
  torso.radius_m = 0.15;
  arm.links = {{{60, 150}, {140, 150}}};  // across the torso, 30 cm in front
  arm.z_m = {{2.2, 2.2}};
  arm.radius_m = 0.05;
  const double f = 365.0;
  EXPECT_LT(synthetic_depth(arm, {100, 150}, f), synthetic_depth(torso, {100, 150}, f));
  // Beyond its radius a cylinder's depth grows with the distance.
  EXPECT_GT(synthetic_depth(arm, {100, 190}, f), synthetic_depth(arm, {100, 160}, f));
  Layers layers;
  for (auto& L : layers) {
    L.resize(200, 300);
    std::fill(L.rgba.begin(), L.rgba.end(), std::uint8_t{0});
  }
  for (int v = 50; v < 250; ++v) {
    for (int u = 70; u < 130; ++u) layers[0].at(u, v)[3] = 255;
  }
  for (int v = 140; v < 160; ++v) {
    for (int u = 50; u < 150; ++u) layers[kArm].at(u, v)[3] = 255;
  }
  std::array<RegionCylinders, anatomy::kRegionCount> cyl;
  cyl[0] = torso;
  cyl[kArm] = arm;
  render::ImageRGBA8 out;
  std::vector<std::uint8_t> owner;
  ASSERT_TRUE(layer_regions(layers, cyl, f, out, &owner));
  EXPECT_EQ(owner[150 * 200 + 100], kArm);  // the arm over the torso
  EXPECT_EQ(owner[100 * 200 + 100], 0);     // the torso alone
  EXPECT_EQ(owner[10 * 200 + 10], 255);     // nothing
}

// ---- with GL: a hand crossing in front of the torso, against the true depth order ----

render::GlContext* context() {
  static std::unique_ptr<render::GlContext> c = [] {
    auto r = render::GlContext::create_headless();
    return r ? std::move(*r) : std::unique_ptr<render::GlContext>();
  }();
  if (c) (void)c->make_current();
  return c.get();
}

TEST(Occlusion, HandCrossingIsLayeredInTheTrueDepthOrder) {
  if (!context()) GTEST_SKIP() << "no headless GL";
  anatomy::GenerateOptions go;
  go.detail = anatomy::Detail::Light;
  auto model = anatomy::generate_anatomy(anatomy::BodyParameters{}, go);
  ASSERT_TRUE(model) << model.error().message;
  auto specs = synth::parse_motions("hand_crossing");
  ASSERT_TRUE(specs);
  auto track = synth::make_session(*specs, model->skeleton);
  ASSERT_TRUE(track) << track.error().message;
  // The frame where the right hand is furthest across the body (smallest x in camera space,
  // the mirror image's left).
  const core::CameraModel cam = core::kinect_v2_depth();
  std::size_t best = 0;
  double best_x = 1e9;
  for (std::size_t i = 0; i < track->poses.size(); ++i) {
    const auto p = track::forward_kinematics(track->poses[i], model->skeleton);
    const double x = p[core::index(JointId::HandRight)].x() - p[core::index(JointId::SpineMid)].x();
    if (x < best_x) best_x = x, best = i;
  }
  const track::Pose& pose = track->poses[best];
  const auto joints = track::forward_kinematics(pose, model->skeleton);
  ASSERT_LT(joints[core::index(JointId::HandRight)].x(), joints[core::index(JointId::SpineMid)].x())
      << "the hand does not cross the mid-line";
  auto renderer = render::AnatomyRenderer::create(*model, cam.width, cam.height);
  ASSERT_TRUE(renderer) << renderer.error().message;
  renderer->set_pose(anatomy::skinning_transforms(*model, pose));
  render::RenderSettings rs;
  rs.camera = cam;
  rs.draw_combined = false;
  ASSERT_TRUE(renderer->render(rs));
  Layers layers;
  std::array<render::DepthImage, anatomy::kRegionCount> depth;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    ASSERT_TRUE(renderer->read_layer(static_cast<anatomy::Region>(r), layers[r], &depth[r]));
  }
  // The layering by cylinders around the (uncorrected) 2D skeleton.
  CorrectionResult cr;
  for (int j = 0; j < core::kJointCount; ++j) cr.updated_2d[j] = *cam.project(joints[j]);
  const auto link_r = link_radii(*model);
  const auto cylinders = region_cylinders(cr, joints, cam, region_radii(*model), &link_r);
  render::ImageRGBA8 out;
  std::vector<std::uint8_t> owner;
  ASSERT_TRUE(layer_regions(layers, cylinders, cam.fx, out, &owner));
  // Where the right forearm and hand overlap the torso (the hand crossing in front of it): the
  // true front region is the one of least rendered depth. (Around the shoulder, where the upper
  // arm and the torso overlap at nearly the same depth, cylinders cannot tell: counted apart.)
  const int arm = static_cast<int>(anatomy::Region::RightArm);
  long overlap = 0, agree = 0, torso_on_top_agrees = 0, shoulder = 0, shoulder_agree = 0;
  for (std::size_t i = 0; i < owner.size(); ++i) {
    if (layers[arm].rgba[i * 4 + 3] == 0 || layers[0].rgba[i * 4 + 3] == 0) continue;
    const Eigen::Vector2d p(static_cast<double>(i % cam.width), static_cast<double>(i / cam.width));
    const int truth = depth[arm].depth_m[i] < depth[0].depth_m[i] ? arm : 0;
    // Nearest arm link: 0 is the upper arm (shoulder to elbow).
    std::size_t nearest = 0;
    double best = 1e9;
    for (std::size_t l = 0; l < cylinders[arm].links.size(); ++l) {
      const auto& L = cylinders[arm].links[l];
      const Eigen::Vector2d ab = L.b - L.a;
      const double t = std::clamp((p - L.a).dot(ab) / std::max(1e-9, ab.squaredNorm()), 0.0, 1.0);
      const double d = (p - (L.a + t * ab)).norm();
      if (d < best) best = d, nearest = l;
    }
    if (nearest == 0) {
      ++shoulder;
      shoulder_agree += owner[i] == truth;
      continue;
    }
    ++overlap;
    agree += owner[i] == truth;
    torso_on_top_agrees += truth == 0;
  }
  ASSERT_GT(overlap, 100) << "the forearm does not overlap the torso in the image";
  const double agreement = static_cast<double>(agree) / overlap;
  // A fixed order (torso on top) would get most of them wrong.
  EXPECT_LT(static_cast<double>(torso_on_top_agrees) / overlap, 0.5);
  // The paper's cylinders: better than a fixed order, far from right (the forearm lies 1-2 cm
  // in front of the chest). A measurement for docs/BENCHMARKS.md, with a floor.
  EXPECT_GT(agreement, 0.5);
  std::printf("hand crossing, cylinder layering: forearm and hand %ld of %ld pixels right (%.1f %%), upper arm %ld of %ld\n",
              agree, overlap, 100.0 * agreement, shoulder_agree, shoulder);

  // The GPU compositor, regions unwarped, against the renderer's depth-tested combined image.
  render::RenderSettings both = rs;
  both.draw_combined = true;
  ASSERT_TRUE(renderer->render(both));
  render::ImageRGBA8 combined;
  ASSERT_TRUE(renderer->read_combined(combined));
  auto comp = render::WarpCompositor::create(cam.width, cam.height);
  ASSERT_TRUE(comp) << comp.error().message;
  std::array<render::RegionWarp, anatomy::kRegionCount> warps;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    auto& g = warps[r];
    g.warp = true;  // identity: the whole image, src = dst
    const float x1 = cam.width - 0.5f, y1 = cam.height - 0.5f;
    g.src = {{-0.5f, -0.5f}, {x1, -0.5f}, {x1, y1}, {-0.5f, y1}};
    g.dst = g.src;
    g.triangles = {{0, 1, 2}, {0, 2, 3}};
    for (std::size_t l = 0; l < cylinders[r].links.size(); ++l) {
      const auto& L = cylinders[r].links[l];
      g.links.emplace_back(L.a.x(), L.a.y(), L.b.x(), L.b.y());
      g.z_m.emplace_back(cylinders[r].z_m[l].first, cylinders[r].z_m[l].second);
      g.radius_m.push_back(static_cast<float>(cylinders[r].link_radius_m[l]));
    }
  }
  for (auto mode : {render::Occlusion::LayerDepth, render::Occlusion::Cylinders}) {
    render::ImageRGBA8 composed;
    ASSERT_TRUE(comp->compose(*renderer, warps, static_cast<float>(cam.fx), composed, mode));
    long n = 0, same = 0;
    for (std::size_t i = 0; i < owner.size(); ++i) {
      if (layers[arm].rgba[i * 4 + 3] == 0 || layers[0].rgba[i * 4 + 3] == 0) continue;
      ++n;
      bool eq = true;
      for (int k = 0; k < 4; ++k) eq &= std::abs(int(composed.rgba[i * 4 + k]) - int(combined.rgba[i * 4 + k])) <= 2;
      same += eq;
    }
    const double share = static_cast<double>(same) / std::max(1L, n);
    std::printf("hand crossing, GPU layering by %s: %ld of %ld overlap pixels as the true depth order (%.1f %%)\n",
                mode == render::Occlusion::LayerDepth ? "layer depth" : "cylinders", same, n, 100.0 * share);
    if (mode == render::Occlusion::LayerDepth) {
      EXPECT_GT(share, 0.97);
    }
  }
}

}  // namespace
}  // namespace anatomirror::correct
