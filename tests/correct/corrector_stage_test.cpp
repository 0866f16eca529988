// The stages of Corrector::correct alone (src/correct/corrector_stages.hpp): the landmarks,
// the work box, the depth-feature filter against its closed form, the spline's triage, the
// updated skeleton, the cage's links; CorrectionOptions' checks, one per documented error; and a
// copied Corrector carrying its filters' state.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "correct/corrector_stages.hpp"

namespace anatomirror::correct {
namespace {

using core::JointId;
using detail::Vec2;
using Layers = std::array<render::ImageRGBA8, anatomy::kRegionCount>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- landmarks ----

TEST(CorrectorStages, LandmarksMarkWhatIsOutOfViewOrUntracked) {
  const core::CameraModel camera = core::kinect_v2_depth();
  CorrectionInput in;
  core::Body kinect;
  for (int j = 0; j < core::kJointCount; ++j) {
    in.anatomy_joints[j] = camera.unproject({200, 150}, 2.5);
    kinect.joints[j].p_D = camera.unproject({210, 150}, 2.5);
    kinect.joints[j].state = core::TrackingState::Tracked;
  }
  in.kinect_body = &kinect;
  const int behind = core::index(JointId::HandLeft), near_plane = core::index(JointId::HandRight);
  const int inferred = core::index(JointId::KneeLeft);
  in.anatomy_joints[behind] = {0.1, 0.0, -1.0};         // behind the camera
  in.anatomy_joints[near_plane] = {1.0, 0.0, 1e-3};     // projects ~ 365 000 px from the centre
  kinect.joints[inferred].state = core::TrackingState::Inferred;
  const detail::Landmarks2d lm = detail::project_landmarks(camera, in, CorrectionOptions{});
  EXPECT_FALSE(lm.anatomy_ok[behind]);
  EXPECT_TRUE(std::isnan(lm.anatomy[behind].x()));
  EXPECT_FALSE(lm.anatomy_ok[near_plane]);
  EXPECT_TRUE(lm.anatomy_ok[inferred]);
  EXPECT_NEAR(lm.anatomy[inferred].x(), 200.0, 1e-9);
  // The inferred Kinect joint falls back to the anatomy's landmark, the tracked ones are theirs.
  EXPECT_FALSE(lm.kinect_ok[inferred]);
  EXPECT_EQ(lm.kinect[inferred], lm.anatomy[inferred]);
  const int spine = core::index(JointId::SpineMid);
  EXPECT_TRUE(lm.kinect_ok[spine]);
  EXPECT_NEAR(lm.kinect[spine].x(), 210.0, 1e-9);
  // No raw skeleton: no Kinect landmark at all.
  in.kinect_body = nullptr;
  const detail::Landmarks2d none = detail::project_landmarks(camera, in, CorrectionOptions{});
  for (int j = 0; j < core::kJointCount; ++j) EXPECT_FALSE(none.kinect_ok[j]);
}

// ---- the work box and η before ----

TEST(CorrectorStages, WorkBoxHoldsUserAndAnatomyGrownAndClipped) {
  const int W = 64, H = 48;
  core::BodyIndexImage bi;
  bi.resize(W, H);
  std::fill(bi.index.begin(), bi.index.end(), core::BodyIndexImage::kNoBody);
  for (int v = 10; v <= 20; ++v) {
    for (int u = 30; u <= 40; ++u) bi.index[static_cast<std::size_t>(v) * W + u] = 2;
  }
  Layers layers;
  for (auto& L : layers) {
    L.resize(W, H);
    std::fill(L.rgba.begin(), L.rgba.end(), std::uint8_t{0});
  }
  layers[3].at(2, 15)[3] = 255;   // anatomy left of the user
  layers[1].at(50, 44)[3] = 10;   // faint, below and right: still anatomy for the box
  const PixelBox box = detail::work_box(layers, bi, 2, 5);
  EXPECT_EQ(box.u0, 0);  // 2 − 5, clipped
  EXPECT_EQ(box.v0, 5);
  EXPECT_EQ(box.u1, 55);
  EXPECT_EQ(box.v1, H - 1);  // 44 + 5, clipped
  // Nobody and nothing: an empty box; η before without a body index is NaN, pixels counted.
  std::fill(bi.index.begin(), bi.index.end(), core::BodyIndexImage::kNoBody);
  for (auto& L : layers) std::fill(L.rgba.begin(), L.rgba.end(), std::uint8_t{0});
  EXPECT_TRUE(detail::work_box(layers, bi, 2, 5).empty());
  layers[1].at(5, 5)[3] = 255;
  auto e = detail::eta_before(layers, nullptr, 2, W, H, CorrectionOptions{});
  ASSERT_TRUE(e);
  EXPECT_TRUE(std::isnan(e->eta.eta[1]));
  EXPECT_EQ(e->eta.anatomy_pixels[1], 1);
  core::BodyIndexImage small;
  small.resize(W / 2, H);
  auto bad = detail::eta_before(layers, &small, 2, W, H, CorrectionOptions{});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("body index is 32 x 48 px, the depth camera 64 x 48"), std::string::npos)
      << bad.error().message;
}

// ---- contours and labels ----

TEST(CorrectorStages, ContourPointsAndUserPixelsGoToTheNearestRegion) {
  const core::CameraModel camera = core::kinect_v2_depth();
  const int W = camera.width, H = camera.height;
  detail::Landmarks2d lm;
  core::JointPositions joints{};
  for (int j = 0; j < core::kJointCount; ++j) lm.anatomy[j] = Vec2(400, 50);
  const std::pair<JointId, Vec2> at[] = {
      {JointId::SpineBase, {200, 300}},    {JointId::SpineMid, {200, 200}},  {JointId::SpineShoulder, {200, 100}},
      {JointId::ShoulderLeft, {150, 100}}, {JointId::ElbowLeft, {100, 150}}, {JointId::WristLeft, {100, 250}},
      {JointId::HandLeft, {100, 270}},     {JointId::HandTipLeft, {100, 280}}};
  for (auto [j, p] : at) lm.anatomy[core::index(j)] = p;
  for (int j = 0; j < core::kJointCount; ++j) {
    lm.kinect[j] = lm.anatomy[j];
    lm.anatomy_ok[j] = true;
    joints[j] = camera.unproject(lm.anatomy[j], 2.5);
  }
  const std::array<double, anatomy::kRegionCount> radii{0.15, 0.05, 0.05, 0.07, 0.07};
  const auto links = detail::label_links(lm, joints, camera, radii);
  const int arm = static_cast<int>(anatomy::Region::LeftArm);
  EXPECT_EQ(detail::region_at(links, {103, 200}), arm);
  EXPECT_EQ(detail::region_at(links, {197, 180}), 0);
  EXPECT_EQ(detail::region_at({}, {197, 180}), -1);
  // The user: one block over the arm and the trunk, at one depth.
  core::BodyIndexImage bi;
  bi.resize(W, H);
  core::DepthImage16 depth;
  depth.resize(W, H);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const bool user = u >= 80 && u <= 230 && v >= 90 && v <= 300;
      bi.index[static_cast<std::size_t>(v) * W + u] = user ? 0 : core::BodyIndexImage::kNoBody;
      depth.mm[static_cast<std::size_t>(v) * W + u] = user ? 2500 : 0;
    }
  }
  const PixelBox box{60, 70, 250, 320};
  detail::UserLabels labels;
  labels.label(bi, 0, W, box, links);
  auto pixel = [W](int u, int v) { return static_cast<std::size_t>(v) * W + u; };
  // 4 px from the forearm (its radius ~7 px): the arm's alone; 30 px from the spine (1.4 of its
  // radius ~22 px) and 70 from the forearm: the trunk's, as the nearest in radii.
  EXPECT_TRUE(labels.owns(pixel(104, 200), arm));
  EXPECT_FALSE(labels.owns(pixel(104, 200), 0));
  EXPECT_TRUE(labels.owns(pixel(170, 200), 0));
  EXPECT_FALSE(labels.owns(pixel(170, 200), arm));
  EXPECT_FALSE(labels.owns(pixel(70, 200), arm));  // off the user
  // The block's outline: the left edge (20 px from the forearm, 120 from the spine) is the arm's.
  CorrectionInput in;
  in.body_index = &bi;
  in.depth = &depth;
  detail::DepthContours contours;
  std::array<std::vector<Eigen::Vector2i>, anatomy::kRegionCount> found;
  contours.find(in, W, H, box, 2500.0, links, CorrectionOptions{}, found);
  ASSERT_FALSE(found[arm].empty());
  ASSERT_FALSE(found[0].empty());
  long left_edge = 0;
  for (const Eigen::Vector2i& p : found[arm]) {
    EXPECT_LT(p.x(), 160) << p.transpose();
    left_edge += std::abs(p.x() - 80) <= 2 && p.y() > 160 && p.y() < 280;
    EXPECT_EQ(contours.edge_region()[pixel(p.x(), p.y())], arm + 1);
  }
  EXPECT_GT(left_edge, 50);
  for (const Eigen::Vector2i& p : found[0]) EXPECT_GT(p.x(), 120) << p.transpose();
}

// ---- the depth-feature filter ----

TEST(CorrectorStages, FeatureFilterFollowsItsClosedForm) {
  CorrectionOptions o;
  detail::FeatureFilter f(o.subdivisions);
  const std::size_t id = detail::FeatureFilter::ray_id(2, 1, o.subdivisions, 3, 1);
  f.next_frame();
  EXPECT_EQ(f.update(id, 10.0, o), 10.0);  // first sight: the measurement
  f.next_frame();
  // One frame later: p = r + q, k = p / (p + r), s = 10 + k (12 − 10).
  const double p = o.kalman_r_px2 + o.kalman_q_px2, k = p / (p + o.kalman_r_px2);
  EXPECT_DOUBLE_EQ(f.update(id, 12.0, o), 10.0 + k * 2.0);
  // An innovation past the gate restarts at the measurement.
  f.next_frame();
  EXPECT_EQ(f.update(id, 12.0 + o.kalman_gate_px + 1.0, o), 12.0 + o.kalman_gate_px + 1.0);
  // Unseen for more than kalman_max_gap_frames frames: restarts too.
  for (int i = 0; i <= o.kalman_max_gap_frames; ++i) f.next_frame();
  EXPECT_EQ(f.update(id, 20.0, o), 20.0);
  // Features are independent, and reset forgets them all.
  const std::size_t cap = detail::FeatureFilter::cap_id(4, 7, o.subdivisions);
  EXPECT_GT(cap, detail::FeatureFilter::ray_id(4, 7, o.subdivisions, o.subdivisions - 1, 1));
  EXPECT_EQ(f.update(cap, -3.0, o), -3.0);
  f.reset();
  f.next_frame();
  EXPECT_EQ(f.update(id, 5.0, o), 5.0);
}

// ---- the TPS ----

TEST(CorrectorStages, TooFewConstraintsAreNotFitted) {
  CorrectionOptions o;
  detail::RegionConstraints c;
  for (int i = 0; i < 3; ++i) {
    c.src.emplace_back(10.0 * i, 5.0 * i * i);
    c.dst.push_back(c.src.back() + Vec2(1, 0));
    c.weight.push_back(1.0);
  }
  c.feature_points = 3;
  detail::LimbPlacement limb;
  RegionCorrection rc;
  rc.skipped = SkipReason::None;
  EXPECT_FALSE(detail::fit_region_map(c, limb, o, rc));
  EXPECT_EQ(rc.skipped, SkipReason::TooFewFeatures);
  // The same three points with min_constraints 3: a map that moves them.
  o.min_constraints = 3;
  rc.skipped = SkipReason::None;
  const auto map = detail::fit_region_map(c, limb, o, rc);
  ASSERT_TRUE(map);
  EXPECT_EQ(rc.skipped, SkipReason::None);
  EXPECT_EQ(rc.features, 3);
  EXPECT_NEAR(((*map)(c.src[1]) - c.dst[1]).norm(), 0.0, 0.5);
  // Degenerate points (all the same) but a limb shift: the shift is the map.
  detail::RegionConstraints same;
  for (int i = 0; i < 4; ++i) {
    same.src.emplace_back(50, 50);
    same.dst.emplace_back(50, 50);
    same.weight.push_back(1.0);
  }
  same.feature_points = 4;
  limb.limb_shift = Vec2(3, -2);
  rc.skipped = SkipReason::None;
  const auto shift = detail::fit_region_map(same, limb, o, rc);
  ASSERT_TRUE(shift);
  EXPECT_NEAR(((*shift)(Vec2(7, 9)) - Vec2(10, 7)).norm(), 0.0, 1e-9);
  limb.limb_shift.setZero();
  EXPECT_FALSE(detail::fit_region_map(same, limb, o, rc));
  EXPECT_EQ(rc.skipped, SkipReason::FitFailed);
}

// ---- the updated skeleton ----

Tps2d translation(const Vec2& d) {
  Tps2d t;
  t.kind = Tps2d::Kind::Similarity;
  t.a0 = d;
  return t;
}

TEST(CorrectorStages, SharedLandmarksAreAveragedAndLargeShiftsDropped) {
  detail::JointPx anatomy;
  for (int j = 0; j < core::kJointCount; ++j) anatomy[j] = Vec2(10.0 * j, 100.0);
  std::array<RegionCorrection, anatomy::kRegionCount> regions;
  for (auto& rc : regions) rc.skipped = SkipReason::NoAnatomy;
  const int torso = static_cast<int>(anatomy::Region::HeadTorso), arm = static_cast<int>(anatomy::Region::LeftArm);
  detail::RegionMaps maps;
  maps[torso] = translation({2, 0});
  maps[arm] = translation({0, 4});
  regions[torso].skipped = regions[arm].skipped = SkipReason::None;
  detail::JointPx up = detail::average_landmarks(maps, regions, anatomy);
  const int shoulder = core::index(JointId::ShoulderLeft), elbow = core::index(JointId::ElbowLeft);
  const int knee = core::index(JointId::KneeLeft), head = core::index(JointId::Head);
  EXPECT_EQ(up[shoulder], anatomy[shoulder] + Vec2(1, 2));  // both regions hold it: averaged
  EXPECT_EQ(up[elbow], anatomy[elbow] + Vec2(0, 4));
  EXPECT_EQ(up[head], anatomy[head] + Vec2(2, 0));
  EXPECT_EQ(up[knee], anatomy[knee]);  // no region corrected holds it
  CorrectionOptions o;
  o.max_shift_px = 3.5;
  EXPECT_TRUE(detail::drop_large_shifts(maps, anatomy, up, o, regions));
  EXPECT_EQ(regions[arm].skipped, SkipReason::ShiftTooLarge);
  EXPECT_EQ(regions[torso].skipped, SkipReason::None);
  EXPECT_NEAR(regions[torso].max_shift_px, std::sqrt(5.0), 1e-12);  // the shoulder, averaged
  up = detail::average_landmarks(maps, regions, anatomy);
  EXPECT_EQ(up[shoulder], anatomy[shoulder] + Vec2(2, 0));
  EXPECT_EQ(up[elbow], anatomy[elbow]);
}

// ---- cages ----

TEST(CorrectorStages, CageLinksAreTurnedWithinLimitsAndShortOnesOnlyMoved) {
  const int arm = static_cast<int>(anatomy::Region::LeftArm);
  detail::JointPx anatomy, updated;
  for (int j = 0; j < core::kJointCount; ++j) anatomy[j] = updated[j] = Vec2(0, 0);
  // Upper arm 100 px down; updated: turned by 60° about its middle. Hand to hand tip 5 px:
  // under min_link_px, moved only.
  anatomy[core::index(JointId::ShoulderLeft)] = {100, 100};
  anatomy[core::index(JointId::ElbowLeft)] = {100, 200};
  anatomy[core::index(JointId::WristLeft)] = {100, 280};
  anatomy[core::index(JointId::HandLeft)] = {100, 300};
  anatomy[core::index(JointId::HandTipLeft)] = {100, 305};
  updated = anatomy;
  const double a = 60.0 * M_PI / 180.0;
  updated[core::index(JointId::ShoulderLeft)] = Vec2(100, 150) + 50.0 * Vec2(std::sin(a), -std::cos(a));
  updated[core::index(JointId::ElbowLeft)] = Vec2(100, 150) - 50.0 * Vec2(std::sin(a), -std::cos(a));
  updated[core::index(JointId::HandLeft)] = {110, 300};
  updated[core::index(JointId::HandTipLeft)] = {120, 305};
  detail::RegionConstraints c;
  RegionCorrection rc;
  CorrectionOptions o;
  detail::cage_links(arm, translation({0, 0}), c, anatomy, updated, o, rc);
  ASSERT_EQ(rc.to.size(), 4u);
  ASSERT_EQ(rc.source_link, (std::vector<int>{0, 1, 2, 3}));
  const Vec2 d0 = rc.from[0].b - rc.from[0].a, d1 = rc.to[0].b - rc.to[0].a;
  const double turned = std::atan2(d0.x() * d1.y() - d0.y() * d1.x(), d0.dot(d1));
  EXPECT_NEAR(std::abs(turned), o.max_turn_deg * M_PI / 180.0, 1e-12);  // clamped to max_turn_deg
  EXPECT_NEAR(d1.norm(), 100.0, 1e-9);
  // The short link: moved by the shift of its middle, not turned.
  EXPECT_NEAR((rc.to[3].b - rc.to[3].a - (rc.from[3].b - rc.from[3].a)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((0.5 * (rc.to[3].a + rc.to[3].b) - Vec2(115, 302.5)).norm(), 0.0, 1e-12);
  // No feature pairs: no lateral scale.
  for (double l : rc.lateral) EXPECT_EQ(l, 1.0);
}

// ---- a copied Corrector carries its filters ----

TEST(CorrectorStages, ACopiedCorrectorContinuesLikeTheOriginal) {
  const core::CameraModel camera = core::kinect_v2_depth();
  Layers layers;
  for (auto& L : layers) {
    L.resize(camera.width, camera.height);
    std::fill(L.rgba.begin(), L.rgba.end(), std::uint8_t{0});
  }
  core::DepthImage16 depth;
  depth.resize(camera.width, camera.height);
  core::BodyIndexImage bi;
  bi.resize(camera.width, camera.height);
  core::Body kinect;
  CorrectionInput in;
  // A vertical arm: the user 20 px wide at u = 200, the anatomy 14 px wide at u = 207.
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * camera.width + u;
      const bool user = v >= 100 && v < 310 && std::abs(u - 200) < 10;
      bi.index[i] = user ? 0 : core::BodyIndexImage::kNoBody;
      depth.mm[i] = user ? 2500 : 4000;
      if (v >= 105 && v < 300 && std::abs(u - 207) < 7) layers[1].at(u, v)[3] = 255;
    }
  }
  for (int j = 0; j < core::kJointCount; ++j) {
    in.anatomy_joints[j] = camera.unproject({260, 200}, 2.5);
    kinect.joints[j].p_D = in.anatomy_joints[j];
    kinect.joints[j].state = core::TrackingState::Tracked;
  }
  const std::pair<JointId, double> arm[] = {{JointId::ShoulderLeft, 100}, {JointId::ElbowLeft, 170},
                                            {JointId::WristLeft, 240}, {JointId::HandLeft, 270},
                                            {JointId::HandTipLeft, 300}};
  for (auto [j, v] : arm) {
    in.anatomy_joints[core::index(j)] = camera.unproject({207, v}, 2.5);
    kinect.joints[core::index(j)].p_D = camera.unproject({200, v}, 2.5);
  }
  in.layers = &layers;
  in.depth = &depth;
  in.body_index = &bi;
  in.kinect_body = &kinect;
  CorrectionOptions o;
  o.skip_eta = 2.0;
  Corrector a(camera, {0.15, 0.05, 0.05, 0.07, 0.07}, o);
  CorrectionResult ra, rb;
  Layers wa, wb;
  ASSERT_TRUE(a.correct(in, ra, wa));
  ASSERT_TRUE(ra.regions[1].warped()) << name(ra.regions[1].skipped);
  ASSERT_FALSE(ra.features.depth.empty());
  Corrector b(a);
  // The next frame's depth a little to the side: the filters' memory shows in the features.
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * camera.width + u;
      bi.index[i] = v >= 100 && v < 310 && std::abs(u - 201) < 10 ? 0 : core::BodyIndexImage::kNoBody;
    }
  }
  ASSERT_TRUE(a.correct(in, ra, wa));
  ASSERT_TRUE(b.correct(in, rb, wb));
  ASSERT_EQ(ra.features.depth.size(), rb.features.depth.size());
  for (std::size_t i = 0; i < ra.features.depth.size(); ++i) {
    if (std::isnan(ra.features.depth[i].x())) continue;
    EXPECT_EQ(ra.features.depth[i], rb.features.depth[i]) << i;
  }
  EXPECT_EQ(wa[1].rgba, wb[1].rgba);
  // A fresh corrector (no memory) sees the new depth unfiltered: a different feature somewhere.
  Corrector fresh(camera, {0.15, 0.05, 0.05, 0.07, 0.07}, o);
  CorrectionResult rf;
  Layers wf;
  ASSERT_TRUE(fresh.correct(in, rf, wf));
  ASSERT_EQ(rf.features.depth.size(), ra.features.depth.size());
  bool differs = false;
  for (std::size_t i = 0; i < rf.features.depth.size(); ++i) {
    if (!std::isnan(rf.features.depth[i].x())) differs |= rf.features.depth[i] != ra.features.depth[i];
  }
  EXPECT_TRUE(differs);
}

// ---- CorrectionOptions::validate: one test per documented error ----

void expect_rejected(const CorrectionOptions& o, const std::string& text) {
  const Status s = o.validate();
  ASSERT_FALSE(s) << "expected a failure mentioning '" << text << "'";
  EXPECT_NE(s.error().message.find(text), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find("Violated constraint"), std::string::npos) << s.error().message;
}

TEST(CorrectionOptions, DefaultsAreValid) { EXPECT_TRUE(CorrectionOptions{}.validate()); }

#define OPTION_TEST(Name, field, bad_value, text) \
  TEST(CorrectionOptions, Name) {                 \
    CorrectionOptions o;                          \
    o.field = bad_value;                          \
    expect_rejected(o, text);                     \
  }

OPTION_TEST(KalmanQMustBePositive, kalman_q_px2, 0.0, "kalman_q_px2 = 0")
OPTION_TEST(KalmanRMustBePositive, kalman_r_px2, -1.0, "kalman_r_px2 = -1")
OPTION_TEST(KalmanGateMustBePositive, kalman_gate_px, kNaN, "kalman_gate_px = nan")
OPTION_TEST(KalmanGapMustNotBeNegative, kalman_max_gap_frames, -1, "kalman_max_gap_frames = -1")
OPTION_TEST(LandmarkViewFactorAtLeastOne, landmark_view_factor, 0.5, "landmark_view_factor = 0.5")
OPTION_TEST(WorkBoxPadNotNegative, work_box_pad_px, -2, "work_box_pad_px = -2")
OPTION_TEST(DepthLevelMustBePositive, depth_level_mm, 0.0, "depth_level_mm = 0")
OPTION_TEST(MedianMustBeOdd, median_px, 4, "median_px = 4")
OPTION_TEST(MedianAtMostFifteen, median_px, 17, "median_px = 17")
OPTION_TEST(RayStepMustBePositive, ray_step_px, 0.0, "ray_step_px = 0")
OPTION_TEST(RayStepAtMostTheRay, ray_step_px, 41.0, "ray_step_px = 41")
OPTION_TEST(MinRayLinkNotNegative, min_ray_link_px, -1.0, "min_ray_link_px = -1")
OPTION_TEST(MinSilhouetteNotNegative, min_silhouette_px, kNaN, "min_silhouette_px = nan")
OPTION_TEST(CapGapFactorAtLeastOne, cap_gap_factor, 0.9, "cap_gap_factor = 0.9")
OPTION_TEST(AnchorWeightFactorPositive, anchor_weight_factor, 0.0, "anchor_weight_factor = 0")
OPTION_TEST(AnchorWeightFactorAtMostOne, anchor_weight_factor, 1.5, "anchor_weight_factor = 1.5")
OPTION_TEST(MinConstraintsAtLeastThree, min_constraints, 2, "min_constraints = 2")
OPTION_TEST(MinPairWidthPositive, min_pair_width_px, 0.0, "min_pair_width_px = 0")
OPTION_TEST(LimbSampleStrideAtLeastOne, limb_sample_stride, 0, "limb_sample_stride = 0")
OPTION_TEST(LimbSampleStrideAtMostEight, limb_sample_stride, 9, "limb_sample_stride = 9")
OPTION_TEST(LimbMinPixelsAtLeastOne, limb_min_pixels, 0, "limb_min_pixels = 0")
OPTION_TEST(LimbSearchStepPositive, limb_search_step_deg, 0.0, "limb_search_step_deg = 0")
OPTION_TEST(SearchMinGainBelowOne, search_min_gain, 1.0, "search_min_gain = 1")
OPTION_TEST(SearchMinGainNotNegative, search_min_gain, -0.1, "search_min_gain = -0.1")
OPTION_TEST(EndSearchMinLinkPositive, end_search_min_link_px, 0.0, "end_search_min_link_px = 0")
OPTION_TEST(EndSearchCoarseAtLeastOne, end_search_coarse_px, 0, "end_search_coarse_px = 0")

#undef OPTION_TEST

TEST(CorrectionOptions, TheCorrectorRefusesBadOptionsNamingTheField) {
  CorrectionOptions o;
  o.search_min_gain = 2.0;
  Corrector c(core::kinect_v2_depth(), {0.15, 0.05, 0.05, 0.07, 0.07}, o);
  Layers layers;
  CorrectionInput in;
  in.layers = &layers;
  CorrectionResult r;
  Layers warped;
  const Status s = c.correct(in, r, warped);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("search_min_gain = 2"), std::string::npos) << s.error().message;
}

}  // namespace
}  // namespace anatomirror::correct
