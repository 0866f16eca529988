// The thin-plate spline of paper §5.2.2 (Bookstein 1989): analytic cases (affine maps are
// reproduced for any λ, interpolation at λ = 0), what λ and the weights trade, scale
// invariance of the normalisation, degenerate sets (duplicates, collinear, too few points) and
// one bad-input test per documented error.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "anatomirror/correct/tps.hpp"

namespace anatomirror::correct {
namespace {

using Points = std::vector<Eigen::Vector2d>;

Points random_points(int n, unsigned seed, double w = 512.0, double h = 424.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, w), v(0.0, h);
  Points p;
  for (int i = 0; i < n; ++i) p.emplace_back(u(rng), v(rng));
  return p;
}

// A smooth, clearly non-affine displacement, px.
Eigen::Vector2d bend(const Eigen::Vector2d& p) {
  return p + Eigen::Vector2d(12.0 * std::sin(p.y() / 60.0), 9.0 * std::cos(p.x() / 45.0));
}

Points map(const Points& p, Eigen::Vector2d (*f)(const Eigen::Vector2d&)) {
  Points out;
  for (const auto& x : p) out.push_back(f(x));
  return out;
}

// Bending energy Σ_c w_cᵀ K w_c of the spline's non-affine part, normalised units.
double bending(const Tps2d& t) {
  double e = 0.0;
  for (std::size_t i = 0; i < t.centres.size(); ++i) {
    for (std::size_t j = 0; j < t.centres.size(); ++j) {
      const double r = (t.centres[i] - t.centres[j]).norm();
      const double u = r > 0 ? r * r * std::log(r) : 0.0;
      e += u * t.w[i].dot(t.w[j]);
    }
  }
  return e;
}

// |T(p) − affine part of T at p|, px: how far the map bends away from its affine part.
double deviation_from_affine(const Tps2d& t, const Eigen::Vector2d& p) {
  const Eigen::Vector2d q = (p - t.centre) / t.scale;
  const Eigen::Vector2d affine = t.centre + t.scale * (t.a0 + t.A * q);
  return (t(p) - affine).norm();
}

TEST(Tps, DefaultOptionsAreValid) { EXPECT_TRUE(TpsOptions{}.validate()); }

TEST(Tps, ReproducesAnAffineMapExactlyForAnyLambda) {
  const Points src = random_points(15, 1);
  Eigen::Matrix2d A;
  A << 1.1, -0.3, 0.25, 0.9;
  const Eigen::Vector2d t(-14.0, 31.5);
  Points dst;
  for (const auto& p : src) dst.push_back(A * p + t);
  const Points probe = random_points(20, 2);
  for (double lambda : {0.0, 0.01, 1.0, 100.0}) {
    TpsOptions o;
    o.lambda = lambda;
    auto r = fit_tps(src, dst, {}, o);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(r->kind, Tps2d::Kind::Spline);
    EXPECT_LT(tps_residual_px(*r, src, dst), 1e-8) << "lambda " << lambda;
    for (const auto& p : probe) EXPECT_LT(((*r)(p) - (A * p + t)).norm(), 1e-8) << "lambda " << lambda;
    EXPECT_LT(bending(*r), 1e-18);
  }
}

TEST(Tps, InterpolatesAtLambdaZero) {
  const Points src = random_points(30, 3);
  const Points dst = map(src, bend);
  TpsOptions o;
  o.lambda = 0.0;
  auto r = fit_tps(src, dst, {}, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->kind, Tps2d::Kind::Spline);
  EXPECT_EQ(r->merged, 0);
  EXPECT_EQ(r->centres.size(), src.size());
  EXPECT_LT(tps_residual_px(*r, src, dst), 1e-6);
  // Between the points it follows the smooth displacement it samples.
  EXPECT_LT(((*r)(Eigen::Vector2d(250, 210)) - bend(Eigen::Vector2d(250, 210))).norm(), 3.0);
}

TEST(Tps, LambdaTradesResidualForSmoothness) {
  const Points src = random_points(25, 4);
  const Points dst = map(src, bend);
  TpsOptions exact, smooth;
  exact.lambda = 0.0;
  smooth.lambda = 0.01;
  auto r0 = fit_tps(src, dst, {}, exact);
  auto r1 = fit_tps(src, dst, {}, smooth);
  ASSERT_TRUE(r0 && r1);
  EXPECT_GT(tps_residual_px(*r1, src, dst), 1e-3);
  EXPECT_LT(bending(*r1), bending(*r0));
  // Midpoints of neighbouring pairs: the smoothed map stays closer to its affine part.
  double dev0 = 0.0, dev1 = 0.0;
  for (std::size_t i = 0; i + 1 < src.size(); ++i) {
    const Eigen::Vector2d m = 0.5 * (src[i] + src[i + 1]);
    dev0 += deviation_from_affine(*r0, m);
    dev1 += deviation_from_affine(*r1, m);
  }
  EXPECT_LT(dev1, dev0);
  // Much more smoothing tends to the least-squares affine map.
  TpsOptions stiff;
  stiff.lambda = 1e6;
  auto r2 = fit_tps(src, dst, {}, stiff);
  ASSERT_TRUE(r2);
  EXPECT_LT(bending(*r2), 1e-6 * bending(*r1));
}

TEST(Tps, IsScaleInvariant) {
  const Points src = random_points(20, 5, 128.0, 106.0);
  Points dst;
  for (const auto& p : src) dst.push_back(p + Eigen::Vector2d(3.0 * std::sin(p.y() / 15.0), 2.0 * std::cos(p.x() / 11.0)));
  Points src4, dst4;
  for (std::size_t i = 0; i < src.size(); ++i) {
    src4.push_back(4.0 * src[i]);
    dst4.push_back(4.0 * dst[i]);
  }
  auto t1 = fit_tps(src, dst, {}, {});
  auto t4 = fit_tps(src4, dst4, {}, {});
  ASSERT_TRUE(t1 && t4);
  ASSERT_EQ(t1->merged, 0);  // merge_px is in px, not scale-free: keep the set well separated
  ASSERT_EQ(t4->merged, 0);
  EXPECT_GT(tps_residual_px(*t1, src, dst), 1e-4);  // λ = 0.01 smooths: not a trivial interpolation
  for (const auto& p : random_points(30, 6, 128.0, 106.0)) {
    EXPECT_LT(((*t4)(4.0 * p) - 4.0 * (*t1)(p)).norm(), 1e-8);
  }
  EXPECT_NEAR(tps_residual_px(*t4, src4, dst4), 4.0 * tps_residual_px(*t1, src, dst), 1e-9);
}

TEST(Tps, MergesDuplicatesAndCountsThem) {
  Points src = random_points(10, 7);
  Points dst = map(src, bend);
  src.push_back(src[2]);                                  // exact duplicate
  dst.push_back(dst[2] + Eigen::Vector2d(4.0, 0.0));      // … with another target
  src.push_back(src[5] + Eigen::Vector2d(0.2, -0.1));     // closer than merge_px = 0.5
  dst.push_back(dst[5] + Eigen::Vector2d(0.0, -2.0));
  TpsOptions o;
  o.lambda = 0.0;
  auto r = fit_tps(src, dst, {}, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->merged, 2);
  EXPECT_EQ(r->centres.size(), 10u);
  // Interpolation of the merged (averaged) targets.
  EXPECT_LT(((*r)(src[2]) - (dst[2] + Eigen::Vector2d(2.0, 0.0))).norm(), 1e-6);
  const Eigen::Vector2d s5 = src[5] + Eigen::Vector2d(0.1, -0.05);
  EXPECT_LT(((*r)(s5) - (dst[5] + Eigen::Vector2d(0.0, -1.0))).norm(), 1e-6);
}

TEST(Tps, CollinearFallsBackToASimilarity) {
  Points src;
  for (int i = 0; i < 6; ++i) src.emplace_back(50.0 + 30.0 * i, 80.0 + 12.0 * i);
  const double th = 0.5, s = 1.3;
  Eigen::Matrix2d R;
  R << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
  const Eigen::Vector2d t(20.0, -7.0);
  Points dst;
  for (const auto& p : src) dst.push_back(s * R * p + t);
  auto r = fit_tps(src, dst, {}, {});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->kind, Tps2d::Kind::Similarity);
  EXPECT_TRUE(r->centres.empty());
  EXPECT_LT(tps_residual_px(*r, src, dst), 1e-9);
  // A similarity is determined by a line's points, off the line too.
  for (const auto& p : random_points(10, 8)) EXPECT_LT(((*r)(p) - (s * R * p + t)).norm(), 1e-8);
  // Nearly collinear (σ₂/σ₁ well under 0.02) also falls back.
  src[3].y() += 0.3;
  auto r2 = fit_tps(src, dst, {}, {});
  ASSERT_TRUE(r2);
  EXPECT_EQ(r2->kind, Tps2d::Kind::Similarity);
}

TEST(Tps, HigherWeightIsMatchedCloser) {
  const Points src = random_points(12, 9);
  Points dst = map(src, bend);
  dst[4] += Eigen::Vector2d(15.0, -10.0);  // an outlier-ish target the smoothing fights
  TpsOptions o;
  o.lambda = 0.5;
  auto error_at_4 = [&](double kappa) {
    std::vector<double> w(src.size(), 1.0);
    w[4] = kappa;
    auto r = fit_tps(src, dst, w, o);
    EXPECT_TRUE(r) << r.error().message;
    return ((*r)(src[4]) - dst[4]).norm();
  };
  const double low = error_at_4(0.01), mid = error_at_4(1.0), high = error_at_4(100.0);
  EXPECT_LT(high, mid);
  EXPECT_LT(mid, low);
  EXPECT_LT(high, 0.1 * low) << "low " << low << " mid " << mid << " high " << high;
  // Within one fit: the heavy point is matched closer than an equally displaced light one.
  Points d2 = map(src, bend);
  d2[4] += Eigen::Vector2d(10.0, 0.0);
  d2[7] += Eigen::Vector2d(10.0, 0.0);
  std::vector<double> w(src.size(), 1.0);
  w[4] = 50.0;
  w[7] = 0.02;
  auto r = fit_tps(src, d2, w, o);
  ASSERT_TRUE(r);
  EXPECT_LT(((*r)(src[4]) - d2[4]).norm(), ((*r)(src[7]) - d2[7]).norm());
}

TEST(Tps, EvaluationAtTheCentresIsFiniteAndResidualOfNothingIsZero) {
  const Points src = random_points(5, 10);
  auto r = fit_tps(src, map(src, bend), {}, {});
  ASSERT_TRUE(r);
  for (const auto& p : src) EXPECT_TRUE((*r)(p).allFinite());
  EXPECT_EQ(tps_residual_px(*r, {}, {}), 0.0);
}

// ---- bad input: expected to fail, with the reason -------------------------------------------

void expect_failure(const Result<Tps2d>& r, const std::string& text) {
  ASSERT_FALSE(r) << "expected failure mentioning '" << text << "'";
  EXPECT_NE(r.error().message.find(text), std::string::npos) << r.error().message;
}

TEST(Tps, FailsWithFewerThanThreeDistinctPoints) {
  const Points two = {{10, 10}, {50, 20}};
  expect_failure(fit_tps(two, two, {}, {}), "at least 3 distinct points");
  const Points merged = {{10, 10}, {10.1, 10}, {50, 20}, {50, 20.2}};
  auto r = fit_tps(merged, merged, {}, {});
  expect_failure(r, "2 distinct");
  expect_failure(fit_tps({}, {}, {}, {}), "0 distinct");
}

TEST(Tps, FailsOnNonFiniteInput) {
  Points src = random_points(6, 11), dst = src;
  src[1].x() = std::numeric_limits<double>::quiet_NaN();
  expect_failure(fit_tps(src, dst, {}, {}), "source point 1");
  src = dst;
  dst[3].y() = std::numeric_limits<double>::infinity();
  expect_failure(fit_tps(src, dst, {}, {}), "target 3");
}

TEST(Tps, FailsOnBadWeights) {
  const Points src = random_points(6, 12);
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    std::vector<double> w(6, 1.0);
    w[2] = bad;
    expect_failure(fit_tps(src, src, w, {}), "weight 2");
  }
  const std::vector<double> short_w(5, 1.0);
  expect_failure(fit_tps(src, src, short_w, {}), "5 weights for 6 points");
}

TEST(Tps, FailsOnSizeMismatch) {
  const Points src = random_points(6, 13), dst = random_points(5, 14);
  expect_failure(fit_tps(src, dst, {}, {}), "6 source points but 5 targets");
}

TEST(Tps, FailsOnBadOptionsNamingTheField) {
  const Points src = random_points(6, 15);
  TpsOptions o;
  o.lambda = -0.1;
  expect_failure(fit_tps(src, src, {}, o), "TpsOptions::lambda = -0.1");
  o = {};
  o.lambda = std::numeric_limits<double>::quiet_NaN();
  expect_failure(fit_tps(src, src, {}, o), "TpsOptions::lambda");
  o = {};
  o.merge_px = 0.0;
  expect_failure(fit_tps(src, src, {}, o), "TpsOptions::merge_px = 0");
  o = {};
  o.collinear_ratio = 1.0;
  expect_failure(fit_tps(src, src, {}, o), "TpsOptions::collinear_ratio = 1");
  o.collinear_ratio = 0.0;
  EXPECT_FALSE(o.validate());
}

}  // namespace
}  // namespace anatomirror::correct
