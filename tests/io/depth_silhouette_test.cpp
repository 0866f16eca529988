// The silhouette from depth (io/depth_silhouette.hpp): an analytic scene with a known answer (a
// box-shaped "person" standing on a floor in front of a wall, its skeleton through it), the
// floor found and removed, a lagging joint on the wall not seeding it, two bodies, flying
// pixels on the rim, holes, the source wrapper, the agreement measure, one test per error.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "anatomirror/core/camera.hpp"
#include "anatomirror/io/depth_silhouette.hpp"
#include "anatomirror/io/frame_source.hpp"

namespace anatomirror::io {
namespace {

using J = core::JointId;

// A scene on the Kinect v2 depth grid: wall at 4 m, floor 0.6 m below the sensor, and boxes
// (a "person": |x − cx| ≤ half_w, floor ≤ y ≤ 1.1 m, at depth z) in front.
struct Person {
  double x = 0.0, z = 2.5, half_w = 0.2;
};

core::DepthImage16 render(const core::CameraModel& cam, const std::vector<Person>& people, core::BodyIndexImage* truth) {
  core::DepthImage16 d;
  d.resize(cam.width, cam.height);
  if (truth != nullptr) {
    truth->resize(cam.width, cam.height);
    std::fill(truth->index.begin(), truth->index.end(), core::BodyIndexImage::kNoBody);
  }
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d ray = cam.unproject(Eigen::Vector2d(u, v), 1.0);
      double z = 4.0;  // wall
      if (ray.y() < 0) z = std::min(z, -0.6 / ray.y());  // floor y = −0.6
      int who = -1;
      for (std::size_t k = 0; k < people.size(); ++k) {
        const Person& p = people[k];
        const Eigen::Vector3d q = ray * p.z;
        if (p.z < z && std::abs(q.x() - p.x) <= p.half_w && q.y() >= -0.6 && q.y() <= 1.1) {
          z = p.z;
          who = static_cast<int>(k);
        }
      }
      d.mm[static_cast<std::size_t>(v) * cam.width + u] = static_cast<std::uint16_t>(std::lround(z * 1000));
      if (truth != nullptr && who >= 0) truth->index[static_cast<std::size_t>(v) * cam.width + u] = 0;
    }
  }
  return d;
}

// A skeleton standing in the box: feet on the floor, head at 1.0 m, 0.1 m behind its front.
core::Body skeleton(const Person& p, std::uint64_t id) {
  core::Body b;
  b.id = id;
  const double z = p.z + 0.1;
  auto set = [&](J j, double x, double y) {
    b[j].p_D = Eigen::Vector3d(p.x + x, y, z);
    b[j].state = core::TrackingState::Tracked;
  };
  set(J::SpineBase, 0, 0.0);
  set(J::SpineMid, 0, 0.3);
  set(J::SpineShoulder, 0, 0.7);
  set(J::Neck, 0, 0.8);
  set(J::Head, 0, 1.0);
  for (int s : {-1, 1}) {
    const bool left = s < 0;
    set(left ? J::ShoulderLeft : J::ShoulderRight, 0.15 * s, 0.7);
    set(left ? J::ElbowLeft : J::ElbowRight, 0.15 * s, 0.45);
    set(left ? J::WristLeft : J::WristRight, 0.15 * s, 0.2);
    set(left ? J::HandLeft : J::HandRight, 0.15 * s, 0.12);
    set(left ? J::HandTipLeft : J::HandTipRight, 0.15 * s, 0.05);
    set(left ? J::ThumbLeft : J::ThumbRight, 0.12 * s, 0.1);
    set(left ? J::HipLeft : J::HipRight, 0.1 * s, -0.05);
    set(left ? J::KneeLeft : J::KneeRight, 0.1 * s, -0.32);
    set(left ? J::AnkleLeft : J::AnkleRight, 0.1 * s, -0.52);
    set(left ? J::FootLeft : J::FootRight, 0.1 * s, -0.56);
  }
  return b;
}

core::BodyIndexImage segment(const core::DepthImage16& depth, const core::BodyFrame& bodies,
                             DepthSilhouetteStats* stats = nullptr, std::vector<std::uint8_t>* slots_out = nullptr) {
  auto seg = DepthSilhouette::create(core::kinect_v2_depth());
  EXPECT_TRUE(seg.ok());
  core::BodyIndexImage out;
  std::vector<std::uint8_t> slots;
  const Status s = seg->segment(depth, bodies, out, slots, stats);
  EXPECT_TRUE(s.ok()) << s.error().message;
  if (slots_out != nullptr) *slots_out = slots;
  return out;
}

TEST(DepthSilhouette, SegmentsAPersonOnTheFloorInFrontOfAWall) {
  const core::CameraModel cam = core::kinect_v2_depth();
  core::BodyIndexImage truth;
  const Person p;
  const core::DepthImage16 depth = render(cam, {p}, &truth);
  core::BodyFrame frame;
  frame.bodies = {skeleton(p, 7)};
  DepthSilhouetteStats stats;
  std::vector<std::uint8_t> slots;
  const core::BodyIndexImage out = segment(depth, frame, &stats, &slots);
  ASSERT_TRUE(stats.floor.has_value());
  EXPECT_NEAR(stats.floor->n.y(), 1.0, 1e-3);
  EXPECT_NEAR(stats.floor->d, 0.6, 5e-3);
  ASSERT_EQ(slots.size(), 1u);
  EXPECT_EQ(slots[0], 0);
  const auto a = compare_silhouettes(out, truth);
  ASSERT_TRUE(a.ok());
  // The floor under the feet is removed, the soles (within floor_margin_m) with it: a row or two.
  EXPECT_GT(a->iou, 0.98);
  EXPECT_LT(a->boundary_mean_px, 0.5);
  // Nothing of the wall or the floor beside the person.
  int outside = 0;
  for (std::size_t i = 0; i < out.index.size(); ++i) outside += out.index[i] == 0 && truth.index[i] != 0;
  EXPECT_LT(outside, 20);
}

TEST(DepthSilhouette, WithoutTheFloorStepTheFeetWouldTakeTheFloor) {
  // The same scene with floor removal made impossible (tilt 0 and no foot margin: no plane is
  // admissible): the growth runs onto the floor within the foot capsules. This is why the floor
  // is found at all.
  const core::CameraModel cam = core::kinect_v2_depth();
  core::BodyIndexImage truth;
  const Person p;
  const core::DepthImage16 depth = render(cam, {p}, &truth);
  core::BodyFrame frame;
  frame.bodies = {skeleton(p, 1)};
  DepthSilhouetteOptions o;
  o.floor_max_tilt_rad = 0.0;
  o.floor_foot_margin_m = 0.0;
  o.floor_iterations = 50;
  auto seg = DepthSilhouette::create(cam, o);
  ASSERT_TRUE(seg.ok());
  core::BodyIndexImage out;
  std::vector<std::uint8_t> slots;
  DepthSilhouetteStats stats;
  ASSERT_TRUE(seg->segment(depth, frame, out, slots, &stats).ok());
  const auto a = compare_silhouettes(out, truth);
  ASSERT_TRUE(a.ok());
  EXPECT_LT(a->iou, 0.97);
}

TEST(DepthSilhouette, TwoBodiesGetTwoSlotsAndALaggingJointDoesNotSeedTheWall) {
  const core::CameraModel cam = core::kinect_v2_depth();
  const Person a{-0.5, 2.5, 0.2}, b{0.5, 3.0, 0.2};
  const core::DepthImage16 depth = render(cam, {a, b}, nullptr);
  core::BodyFrame frame;
  frame.bodies = {skeleton(a, 1), skeleton(b, 2)};
  // A hand 0.6 m beside body a, on the wall's line of sight: its depth there is the wall's.
  frame.bodies[0][J::HandTipLeft].p_D.x() -= 0.6;
  std::vector<std::uint8_t> slots;
  DepthSilhouetteStats stats;
  const core::BodyIndexImage out = segment(depth, frame, &stats, &slots);
  ASSERT_EQ(slots.size(), 2u);
  ASSERT_EQ(stats.pixels.size(), 2u);
  EXPECT_GT(stats.pixels[0], 1000);
  EXPECT_GT(stats.pixels[1], 1000);
  // Body a is nearer, so larger on the image.
  EXPECT_GT(stats.pixels[0], stats.pixels[1]);
  // Each slot stays on its own side of the image (mirrored: +x is to the right in u).
  const auto u0 = cam.project(Eigen::Vector3d(a.x, 0.3, a.z));
  const auto u1 = cam.project(Eigen::Vector3d(b.x, 0.3, b.z));
  ASSERT_TRUE(u0 && u1);
  const auto at = [&](const Eigen::Vector2d& uv) { return out.at(static_cast<int>(uv.x()), static_cast<int>(uv.y())); };
  EXPECT_EQ(at(*u0), 0);
  EXPECT_EQ(at(*u1), 1);
  // The wall is nobody's.
  const auto wall = cam.project(Eigen::Vector3d(0.0, 1.5, 4.0));
  ASSERT_TRUE(wall);
  EXPECT_EQ(at(*wall), core::BodyIndexImage::kNoBody);
}

TEST(DepthSilhouette, FillsHolesAndFlyingPixelsOnTheRim) {
  const core::CameraModel cam = core::kinect_v2_depth();
  core::BodyIndexImage truth;
  const Person p;
  core::DepthImage16 depth = render(cam, {p}, &truth);
  // Holes inside the body, and every other body pixel on the left and right edges flying
  // (a depth 40 % of the way to the wall), as a ToF camera mixes them.
  int holes = 0, flying = 0;
  for (int v = 1; v + 1 < cam.height; ++v) {
    for (int u = 1; u + 1 < cam.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * cam.width + u;
      if (truth.index[i] != 0) continue;
      const bool edge = truth.index[i - 1] != 0 || truth.index[i + 1] != 0;
      if (edge && v % 2 == 0) {
        depth.mm[i] = static_cast<std::uint16_t>(depth.mm[i] + 0.4 * (4000 - depth.mm[i]));
        ++flying;
      } else if (!edge && (u * 7 + v * 13) % 97 == 0) {
        depth.mm[i] = 0;
        ++holes;
      }
    }
  }
  ASSERT_GT(flying, 100);
  ASSERT_GT(holes, 50);
  core::BodyFrame frame;
  frame.bodies = {skeleton(p, 1)};
  const core::BodyIndexImage out = segment(depth, frame);
  int missed_holes = 0, missed_rim = 0;
  for (int v = 1; v + 1 < cam.height; ++v) {
    for (int u = 1; u + 1 < cam.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * cam.width + u;
      if (truth.index[i] != 0 || out.index[i] == 0) continue;
      if (depth.mm[i] == 0) ++missed_holes;
      else if (truth.index[i - 1] != 0 || truth.index[i + 1] != 0) ++missed_rim;
    }
  }
  // A hole next to the removed soles or to another hole has fewer than 3 body sides.
  EXPECT_LE(missed_holes, holes / 20) << holes << " holes";
  EXPECT_LT(missed_rim, flying / 10) << flying << " flying pixels";
  const auto a = compare_silhouettes(out, truth);
  ASSERT_TRUE(a.ok());
  EXPECT_GT(a->iou, 0.98);
}

TEST(DepthSilhouette, NoBodiesGiveAnEmptyBodyIndex) {
  const core::CameraModel cam = core::kinect_v2_depth();
  const core::DepthImage16 depth = render(cam, {Person{}}, nullptr);
  std::vector<std::uint8_t> slots{3};
  const core::BodyIndexImage out = segment(depth, core::BodyFrame{}, nullptr, &slots);
  EXPECT_EQ(out.width, cam.width);
  EXPECT_EQ(std::count(out.index.begin(), out.index.end(), core::BodyIndexImage::kNoBody),
            static_cast<std::ptrdiff_t>(out.index.size()));
  EXPECT_TRUE(slots.empty());
}

TEST(DepthSilhouette, TheSourceWrapperEstimatesABodyIndexOnlyWhereThereIsNone) {
  const Person p;
  // A skeleton-only source has no depth: returned as it is.
  core::BodyStream stream;
  stream.frames.resize(1);
  stream.frames[0].bodies = {skeleton(p, 1)};
  auto plain = with_body_index_from_depth(body_stream_source(stream));
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE((*plain)->info().has_body_index);
  EXPECT_FALSE((*plain)->info().body_index_from_depth);
  // A null source is an error.
  auto none = with_body_index_from_depth(nullptr);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("no source"), std::string::npos);
}

TEST(SilhouetteAgreement, KnownOverlapsAndBoundaries) {
  core::BodyIndexImage a, b;
  a.resize(20, 20);
  b.resize(20, 20);
  std::fill(a.index.begin(), a.index.end(), core::BodyIndexImage::kNoBody);
  std::fill(b.index.begin(), b.index.end(), core::BodyIndexImage::kNoBody);
  for (int v = 5; v < 15; ++v) {
    for (int u = 5; u < 15; ++u) a.index[static_cast<std::size_t>(v) * 20 + u] = 0;  // 10 × 10
    for (int u = 6; u < 15; ++u) b.index[static_cast<std::size_t>(v) * 20 + u] = 2;  // 9 × 10, any slot is body
  }
  auto r = compare_silhouettes(a, b);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->iou, 90.0 / 100.0);
  EXPECT_EQ(r->estimated_pixels, 100);
  EXPECT_EQ(r->true_pixels, 90);
  EXPECT_GT(r->boundary_mean_px, 0.0);
  EXPECT_LE(r->boundary_p95_px, 1.0);
  auto same = compare_silhouettes(a, a);
  ASSERT_TRUE(same.ok());
  EXPECT_DOUBLE_EQ(same->iou, 1.0);
  EXPECT_DOUBLE_EQ(same->boundary_mean_px, 0.0);
}

// Errors, one per documented check.

TEST(DepthSilhouette, RejectsAnOptionOutOfRangeNamingIt) {
  DepthSilhouetteOptions o;
  o.edge_abs_m = -1;
  auto s = DepthSilhouette::create(core::kinect_v2_depth(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("edge_abs_m = -1"), std::string::npos) << s.error().message;
  o = {};
  o.rim_passes = 9;
  EXPECT_NE(o.validate().error().message.find("rim_passes"), std::string::npos);
}

TEST(DepthSilhouette, RejectsACameraWithoutASize) {
  core::CameraModel c = core::kinect_v2_depth();
  c.width = 0;
  auto s = DepthSilhouette::create(c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("0 x 424"), std::string::npos) << s.error().message;
  c = core::kinect_v2_depth();
  c.fx = 0;
  s = DepthSilhouette::create(c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("focal length"), std::string::npos) << s.error().message;
}

TEST(DepthSilhouette, RejectsADepthImageOfAnotherSize) {
  auto seg = DepthSilhouette::create(core::kinect_v2_depth());
  ASSERT_TRUE(seg.ok());
  core::DepthImage16 d;
  d.resize(640, 576);
  core::BodyIndexImage out;
  std::vector<std::uint8_t> slots;
  const Status s = seg->segment(d, core::BodyFrame{}, out, slots);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("640 x 576 (expected 512 x 424"), std::string::npos) << s.error().message;
}

TEST(SilhouetteAgreement, RejectsImagesOfDifferentSizes) {
  core::BodyIndexImage a, b;
  a.resize(4, 4);
  b.resize(4, 5);
  auto r = compare_silhouettes(a, b);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("4 x 4"), std::string::npos);
}

}  // namespace
}  // namespace anatomirror::io
