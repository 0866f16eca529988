// The pinhole + extrinsics fit of io/camera_fit.hpp: a known synthetic camera recovered exactly,
// with pixel noise and with outliers; the constraint ladder on points at one distance; the
// intrinsics-only mode of the depth camera; each fallback and each documented error.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "anatomirror/io/camera_fit.hpp"

namespace anatomirror::io {
namespace {

// A Kinect-v2-like colour camera, unlike the fallback in every parameter.
core::CameraModel true_camera() {
  core::CameraModel c = core::kinect_v2_color();
  c.fx = 1062.5;
  c.fy = 1057.25;
  c.cx = 955.5;
  c.cy = 545.75;
  c.R_KD = Eigen::AngleAxisd(0.006, Eigen::Vector3d(0.3, -0.8, 0.5).normalized()).toRotationMatrix();
  c.t_KD = Eigen::Vector3d(0.0531, -0.0012, -0.0061);
  return c;
}

core::CameraModel fallback_camera() {
  core::CameraModel c = core::kinect_v2_color();
  c.t_KD = Eigen::Vector3d(0.052, 0.0, 0.0);
  return c;
}

// `n` points in a room-sized volume seen by `cam`, with their exact pixels (seeded).
std::vector<CameraPoint> scene(const core::CameraModel& cam, int n, unsigned seed, double z_min = 1.8,
                               double z_max = 4.5) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-0.45, 0.45), uy(-0.25, 0.25), uz(z_min, z_max);
  std::vector<CameraPoint> out;
  while (static_cast<int>(out.size()) < n) {
    const double z = uz(rng);
    const Eigen::Vector3d p(ux(rng) * z, uy(rng) * z, z);
    const auto uv = cam.project(p);
    if (uv && cam.contains(*uv)) out.push_back({p, *uv});
  }
  return out;
}

double rotation_error(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle();
}

TEST(CameraFit, DefaultOptionsAreValid) { EXPECT_TRUE(CameraFitOptions{}.validate()); }

TEST(CameraFit, RecoversAKnownCameraExactly) {
  const core::CameraModel truth = true_camera();
  const auto pts = scene(truth, 400, 1);
  const auto fit = fit_camera(pts, fallback_camera());
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_TRUE(fit->fitted) << fit->warning;
  EXPECT_EQ(fit->constraints, "");  // a deep volume determines all ten parameters
  EXPECT_EQ(fit->points, 400);
  EXPECT_EQ(fit->inliers, 400);
  const core::CameraModel& c = fit->camera;
  EXPECT_NEAR(c.fx, truth.fx, 1e-6);
  EXPECT_NEAR(c.fy, truth.fy, 1e-6);
  EXPECT_NEAR(c.cx, truth.cx, 1e-6);
  EXPECT_NEAR(c.cy, truth.cy, 1e-6);
  EXPECT_LT(rotation_error(c.R_KD, truth.R_KD), 1e-9);
  EXPECT_LT((c.t_KD - truth.t_KD).norm(), 1e-9);
  EXPECT_EQ(c.width, 1920);
  EXPECT_EQ(c.height, 1080);
  EXPECT_LT(fit->median_px, 1e-6);
  EXPECT_LT(fit->max_px, 1e-6);
  // The fallback on the same points misses by pixels.
  EXPECT_GT(fit->fallback_median_px, 3.0);
}

TEST(CameraFit, WithPixelNoiseThePredictionIsBetterThanTheNoise) {
  const core::CameraModel truth = true_camera();
  auto pts = scene(truth, 600, 2);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (auto& p : pts) p.uv += Eigen::Vector2d(noise(rng), noise(rng));
  const auto fit = fit_camera(pts, fallback_camera());
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_TRUE(fit->fitted) << fit->warning;
  // The residual is the noise (Rayleigh median 1.18 σ), the camera better than it: on fresh
  // noise-free points it predicts within a fraction of σ.
  EXPECT_NEAR(fit->median_px, 0.3 * 1.1774, 0.05);
  const auto fresh = scene(truth, 300, 3);
  const auto e = reprojection_errors(fit->camera, fresh);
  EXPECT_LT(quantile(e, 0.5), 0.06);
  EXPECT_LT(quantile(e, 1.0), 0.3);
}

TEST(CameraFit, OutliersAreLeftOut) {
  const core::CameraModel truth = true_camera();
  auto pts = scene(truth, 500, 4);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> shift(-120.0, 120.0);
  int moved = 0;
  for (std::size_t i = 0; i < pts.size(); i += 8) {
    Eigen::Vector2d d(shift(rng), shift(rng));
    if (d.norm() < 20) d = Eigen::Vector2d(25, -25);
    const Eigen::Vector2d uv = pts[i].uv + d;
    if (!truth.contains(uv)) continue;
    pts[i].uv = uv;
    ++moved;
  }
  ASSERT_GT(moved, 50);
  const auto fit = fit_camera(pts, fallback_camera());
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_TRUE(fit->fitted) << fit->warning;
  EXPECT_EQ(fit->inliers, 500 - moved);
  EXPECT_LT(fit->median_px, 1e-6);
  EXPECT_NEAR(fit->camera.fx, truth.fx, 1e-5);
  EXPECT_LT((fit->camera.t_KD - truth.t_KD).norm(), 1e-8);
}

TEST(CameraFit, UnusablePointsAreDropped) {
  const core::CameraModel truth = true_camera();
  auto pts = scene(truth, 100, 5);
  pts.push_back({Eigen::Vector3d(0.1, 0.2, 3.0), Eigen::Vector2d::Zero()});      // the SDK's "no pixel"
  pts.push_back({Eigen::Vector3d(0.1, 0.2, 3.0), Eigen::Vector2d(-5, 300)});     // off the image
  pts.push_back({Eigen::Vector3d(0.1, 0.2, 3.0), Eigen::Vector2d(700, 1080)});   // off the image
  pts.push_back({Eigen::Vector3d(0.1, NAN, 3.0), Eigen::Vector2d(700, 500)});    // not finite
  pts.push_back({Eigen::Vector3d(0.1, 0.2, 0.0), Eigen::Vector2d(700, 500)});    // not in front
  const auto fit = fit_camera(pts, fallback_camera());
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_TRUE(fit->fitted) << fit->warning;
  EXPECT_EQ(fit->points, 100);
  EXPECT_LT(fit->median_px, 1e-6);
}

// Points at one distance: t_x, t_y shift the image as cx, cy do and t_z scales it as fx, fy
// do, so the ladder holds t_KD, says so, and still maps that depth right.
TEST(CameraFit, PointsAtOneDistanceAreFittedWithConstraints) {
  const core::CameraModel truth = true_camera();
  const auto pts = scene(truth, 300, 6, 3.0, 3.0);
  const auto fit = fit_camera(pts, fallback_camera());
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_TRUE(fit->fitted) << fit->warning;
  EXPECT_EQ(fit->constraints, "t_KD fixed at the fallback's");
  EXPECT_EQ(fit->camera.t_KD, fallback_camera().t_KD);
  EXPECT_LT(fit->median_px, 0.05);
  const auto e = reprojection_errors(fit->camera, scene(truth, 200, 7, 3.0, 3.0));
  EXPECT_LT(quantile(e, 1.0), 0.1);
}

TEST(CameraFit, IntrinsicsOnlyKeepsTheExtrinsics) {
  core::CameraModel truth = core::kinect_v2_depth();
  truth.fx = 366.4;
  truth.fy = 366.9;
  truth.cx = 256.3;
  truth.cy = 208.5;
  const auto pts = scene(truth, 300, 8, 1.0, 4.5);
  CameraFitOptions o;
  o.fit_extrinsics = false;
  const auto fit = fit_camera(pts, core::kinect_v2_depth(), o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_TRUE(fit->fitted) << fit->warning;
  EXPECT_EQ(fit->constraints, "");
  EXPECT_NEAR(fit->camera.fx, truth.fx, 1e-8);
  EXPECT_NEAR(fit->camera.cy, truth.cy, 1e-8);
  EXPECT_EQ(fit->camera.R_KD, Eigen::Matrix3d::Identity());
  EXPECT_EQ(fit->camera.t_KD, Eigen::Vector3d::Zero());
  EXPECT_GT(fit->fallback_median_px, 1.0);
}

// ---- Fallbacks: data, not errors --------------------------------------------------------

TEST(CameraFitFallback, TooFewPoints) {
  const auto pts = scene(true_camera(), 29, 10);
  const auto fit = fit_camera(pts, fallback_camera());
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_FALSE(fit->fitted);
  EXPECT_EQ(fit->camera.fx, fallback_camera().fx);
  EXPECT_EQ(fit->camera.t_KD, fallback_camera().t_KD);
  EXPECT_NE(fit->warning.find("29 usable points, fewer than the 30"), std::string::npos) << fit->warning;
  EXPECT_EQ(fit->constraints, "");
  // The fallback's own miss is still reported.
  EXPECT_GT(fit->median_px, 1.0);
  EXPECT_EQ(fit->median_px, fit->fallback_median_px);
}

TEST(CameraFitFallback, NoPointsAtAll) {
  const auto fit = fit_camera({}, fallback_camera());
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_FALSE(fit->fitted);
  EXPECT_EQ(fit->points, 0);
  EXPECT_NE(fit->warning.find("0 usable points"), std::string::npos) << fit->warning;
}

TEST(CameraFitFallback, OnePointSeenManyTimesCannotBeFitted) {
  // One joint, never moving: with everything but fx, fy held it would "determine" them.
  const Eigen::Vector3d p(0.4, 0.3, 2.5);
  const std::vector<CameraPoint> pts(60, CameraPoint{p, *true_camera().project(p)});
  const auto fit = fit_camera(pts, fallback_camera());
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_FALSE(fit->fitted);
  EXPECT_NE(fit->warning.find("the points cover only 0 x 0 px, less than 5 % of the image's diagonal"),
            std::string::npos)
      << fit->warning;
  EXPECT_EQ(fit->camera.cx, fallback_camera().cx);
  EXPECT_EQ(fit->points, 60);
}

TEST(CameraFitFallback, NotAPinhole) {
  // Strong barrel distortion (about 40 px at the corners) no pinhole explains.
  const core::CameraModel truth = true_camera();
  auto pts = scene(truth, 300, 11);
  for (auto& p : pts) {
    const Eigen::Vector2d d = (p.uv - Eigen::Vector2d(truth.cx, truth.cy)) / 1000.0;
    p.uv += 40.0 * d * d.squaredNorm();
  }
  CameraFitOptions o;
  o.max_median_px = 0.5;
  const auto fit = fit_camera(pts, fallback_camera(), o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_FALSE(fit->fitted);
  EXPECT_NE(fit->warning.find("more than max_median_px 0.5"), std::string::npos) << fit->warning;
}

// ---- One test per documented error ------------------------------------------------------

void expect_option_error(CameraFitOptions o, const std::string& text) {
  const Status s = o.validate();
  ASSERT_FALSE(s.ok()) << text;
  EXPECT_NE(s.error().message.find(text), std::string::npos) << s.error().message;
  const auto fit = fit_camera(scene(true_camera(), 50, 12), fallback_camera(), o);
  ASSERT_FALSE(fit.ok());
  EXPECT_EQ(fit.error().message, s.error().message);
}

TEST(CameraFitErrors, MinPoints) {
  CameraFitOptions o;
  o.min_points = 7;
  expect_option_error(o, "CameraFitOptions::min_points = 7. Violated constraint: min_points >= 8");
}

TEST(CameraFitErrors, OutlierPx) {
  CameraFitOptions o;
  o.outlier_px = 0;
  expect_option_error(o, "CameraFitOptions::outlier_px = 0. Violated constraint: outlier_px > 0");
  o.outlier_px = NAN;
  expect_option_error(o, "CameraFitOptions::outlier_px = nan");
}

TEST(CameraFitErrors, MaxMedianPx) {
  CameraFitOptions o;
  o.max_median_px = -1;
  expect_option_error(o, "CameraFitOptions::max_median_px = -1. Violated constraint: max_median_px > 0");
}

TEST(CameraFitErrors, MaxCondition) {
  CameraFitOptions o;
  o.max_condition = 1;
  expect_option_error(o, "CameraFitOptions::max_condition = 1. Violated constraint: max_condition > 1");
}

TEST(CameraFitErrors, MaxIterations) {
  CameraFitOptions o;
  o.max_iterations = 0;
  expect_option_error(o, "CameraFitOptions::max_iterations = 0. Violated constraint: max_iterations >= 1");
}

TEST(CameraFitErrors, FallbackWithoutImageSize) {
  const auto fit = fit_camera(scene(true_camera(), 50, 13), core::CameraModel{});
  ASSERT_FALSE(fit.ok());
  EXPECT_NE(fit.error().message.find("fit_camera: the fallback camera has no image size or focal length (got 0 x 0"),
            std::string::npos)
      << fit.error().message;
}

TEST(CameraFit, QuantileAndReprojectionErrors) {
  EXPECT_EQ(quantile({}, 0.5), 0.0);
  EXPECT_EQ(quantile({3, 1, 2}, 0.5), 2.0);
  EXPECT_EQ(quantile({1, 2, 3, 4}, 0.5), 2.5);
  EXPECT_EQ(quantile({1, 2, 3, 4}, 1.0), 4.0);
  const core::CameraModel c = true_camera();
  const Eigen::Vector3d p(0.2, -0.1, 3.0);
  const auto e = reprojection_errors(c, std::vector<CameraPoint>{{p, *c.project(p) + Eigen::Vector2d(3, 4)},
                                                                 {Eigen::Vector3d(0, 0, -2), Eigen::Vector2d(5, 5)}});
  ASSERT_EQ(e.size(), 2u);
  EXPECT_NEAR(e[0], 5.0, 1e-9);
  EXPECT_TRUE(std::isinf(e[1]));
}

}  // namespace
}  // namespace anatomirror::io
