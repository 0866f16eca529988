// The observer beside the pipeline (metrics/truth_observer.hpp): joint error against the
// truth, projected, per region and over all, and the true anatomy's η; only where the
// correction ran, only for the user, only when comparable.
#include <gtest/gtest.h>

#include "anatomirror/metrics/truth_observer.hpp"

namespace anatomirror::metrics {
namespace {

/// A body whose joints all project to depth pixel (u, v) + offset of each joint index.
core::BodyFrame truth_at(const core::CameraModel& cam, std::uint64_t id, double z) {
  core::BodyFrame f;
  core::Body b;
  b.id = id;
  for (int j = 0; j < core::kJointCount; ++j) {
    const double u = 200 + j, v = 150 + j;
    b.joints[j].p_D = Eigen::Vector3d((u - cam.cx) / cam.fx * z, -(v - cam.cy) / cam.fy * z, z);
    b.joints[j].state = core::TrackingState::Tracked;
  }
  f.bodies.push_back(b);
  return f;
}

TEST(TruthObserver, MeasuresTheRegionsJointsBeforeAndAfter) {
  const core::CameraModel cam = core::kinect_v2_depth();
  const core::BodyFrame truth = truth_at(cam, 5, 2.5);
  correct::CorrectionResult r;
  for (int j = 0; j < core::kJointCount; ++j) {
    const auto uv = cam.project(truth.bodies[0].joints[j].p_D);
    ASSERT_TRUE(uv.has_value());
    r.anatomy_2d[j] = *uv + Eigen::Vector2d(3, 4);  // 5 px off
    r.updated_2d[j] = *uv + Eigen::Vector2d(0, 1);  // 1 px off
  }
  TruthObserver obs(cam, true);
  const FrameTruthError e = obs.observe(r, true, 5, &truth, nullptr);
  ASSERT_TRUE(e.joints_before_px.has_value());
  EXPECT_NEAR(*e.joints_before_px, 5.0, 1e-6);
  EXPECT_NEAR(*e.joints_after_px, 1.0, 1e-6);
  EXPECT_NEAR(obs.all_before.mean(), 5.0, 1e-6);
  for (int g = 0; g < anatomy::kRegionCount; ++g) EXPECT_NEAR(obs.region_after[g].mean(), 1.0, 1e-6) << g;
  EXPECT_FALSE(e.true_eta.has_value());
}

TEST(TruthObserver, OnlyTheUserOnlyWhereCorrectedOnlyWhenComparable) {
  const core::CameraModel cam = core::kinect_v2_depth();
  const core::BodyFrame truth = truth_at(cam, 5, 2.5);
  correct::CorrectionResult r;
  TrueEta te;
  te.body_index = 0.99;
  te.silhouette = 0.995;
  te.region.fill(0.98);
  TruthObserver obs(cam, true);
  EXPECT_FALSE(obs.observe(r, true, 6, &truth, &te).joints_before_px.has_value());  // another body's truth
  EXPECT_FALSE(obs.observe(r, false, 5, &truth, &te).joints_before_px.has_value());  // not corrected
  EXPECT_FALSE(obs.observe(r, true, 5, nullptr, &te).joints_before_px.has_value());  // no truth
  EXPECT_EQ(obs.all_before.n, 0);
  EXPECT_EQ(obs.true_eta.n, 3);
  EXPECT_NEAR(obs.true_eta.mean(), 0.99, 1e-12);
  EXPECT_NEAR(obs.true_eta_silhouette.mean(), 0.995, 1e-12);
  TruthObserver other_systems(cam, false);
  EXPECT_FALSE(other_systems.observe(r, true, 5, &truth, &te).true_eta.has_value());
  EXPECT_EQ(other_systems.true_eta.n, 0);
  TrueEta unmeasured;
  EXPECT_FALSE(obs.observe(r, true, 5, nullptr, &unmeasured).true_eta.has_value());
}

TEST(MeanSd, IgnoresNonFiniteValues) {
  MeanSd m;
  EXPECT_TRUE(std::isnan(m.mean()));
  m.add(1);
  m.add(3);
  m.add(std::numeric_limits<double>::quiet_NaN());
  m.add(std::numeric_limits<double>::infinity());
  EXPECT_EQ(m.n, 2);
  EXPECT_DOUBLE_EQ(m.mean(), 2.0);
  EXPECT_DOUBLE_EQ(m.sd(), 1.0);
}

}  // namespace
}  // namespace anatomirror::metrics
