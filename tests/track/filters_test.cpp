#include "anatomirror/track/filters.hpp"

#include <gtest/gtest.h>

#include <random>

namespace anatomirror::track {
namespace {

using core::JointId;
using core::TrackingState;

core::Body body_at(const Eigen::Vector3d& p, TrackingState s = TrackingState::Tracked) {
  core::Body b;
  b.id = 1;
  for (auto& j : b.joints) {
    j.p_D = p;
    j.state = s;
  }
  return b;
}

// RMS distance of a joint from `truth` over a noisy static sequence.
double static_rms(PositionFilter& f, double sigma, int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, sigma);
  const Eigen::Vector3d truth(0.1, 0.2, 2.5);
  double sum = 0;
  int count = 0;
  for (int i = 0; i < n; ++i) {
    const core::Body out = f.update(body_at(truth + Eigen::Vector3d(g(rng), g(rng), g(rng))), 1.0 / 30);
    if (i >= 30) {
      sum += (out[JointId::SpineMid].p_D - truth).squaredNorm();
      ++count;
    }
  }
  return std::sqrt(sum / count);
}

}  // namespace

TEST(Filters, NamesRoundTripAndUnknownIsAnError) {
  for (FilterKind k : {FilterKind::None, FilterKind::Kalman, FilterKind::Holt, FilterKind::OneEuro}) {
    auto back = filter_from_name(filter_name(k));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, k);
  }
  auto bad = filter_from_name("median");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("unknown filter 'median'"), std::string::npos);
}

TEST(Filters, HoltPresetsAreTheSdkValues) {
  auto d = HoltOptions::preset("default");
  ASSERT_TRUE(d.ok());
  EXPECT_DOUBLE_EQ(d->smoothing, 0.5);
  EXPECT_DOUBLE_EQ(d->jitter_radius_m, 0.05);
  EXPECT_DOUBLE_EQ(d->max_deviation_radius_m, 0.04);
  auto vs = HoltOptions::preset("very-smooth");
  ASSERT_TRUE(vs.ok());
  EXPECT_DOUBLE_EQ(vs->smoothing, 0.7);
  EXPECT_DOUBLE_EQ(vs->prediction, 1.0);
  EXPECT_FALSE(HoltOptions::preset("fast").ok());
}

TEST(Filters, ValidateNamesTheBadOption) {
  KalmanOptions k;
  k.gate_chi2 = -1;
  auto s = k.validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("KalmanOptions::gate_chi2 = -1"), std::string::npos) << s.error().message;
  OneEuroOptions o;
  o.min_cutoff_hz = 0;
  EXPECT_FALSE(o.validate().ok());
  HoltOptions h;
  h.smoothing = 1.0;
  EXPECT_FALSE(h.validate().ok());
}

TEST(Filters, EveryFilterReducesStaticJitter) {
  const double sigma = 0.005;
  FilterOptions none;
  none.kind = FilterKind::None;
  auto raw = make_filter(none);
  const double raw_rms = static_rms(*raw, sigma, 600, 1);
  for (FilterKind k : {FilterKind::Kalman, FilterKind::Holt, FilterKind::OneEuro}) {
    FilterOptions o;
    o.kind = k;
    auto f = make_filter(o);
    const double rms = static_rms(*f, sigma, 600, 1);
    EXPECT_LT(rms, 0.8 * raw_rms) << filter_name(k) << " rms " << rms << " raw " << raw_rms;
  }
}

TEST(Filters, KalmanRejectsASingleOutlier) {
  FilterOptions o;
  auto f = make_filter(o);
  const Eigen::Vector3d p(0, 0, 2.5);
  for (int i = 0; i < 30; ++i) f->update(body_at(p), 1.0 / 30);
  const core::Body out = f->update(body_at(p + Eigen::Vector3d(0.25, 0, 0)), 1.0 / 30);
  EXPECT_LT((out[JointId::SpineBase].p_D - p).norm(), 0.005);
  EXPECT_EQ(f->rejected(), core::kJointCount);
  // A jump that persists is a manoeuvre and is followed.
  core::Body last;
  for (int i = 0; i < 15; ++i) last = f->update(body_at(p + Eigen::Vector3d(0.25, 0, 0)), 1.0 / 30);
  EXPECT_LT((last[JointId::SpineBase].p_D - p - Eigen::Vector3d(0.25, 0, 0)).norm(), 0.01);
}

TEST(Filters, KalmanTrustsInferredJointsLessAndPredictsUntrackedOnes) {
  FilterOptions o;
  auto tracked = make_filter(o), inferred = make_filter(o);
  const Eigen::Vector3d p(0, 0, 2.5), step(0, 0.02, 0);
  for (int i = 0; i < 30; ++i) {
    tracked->update(body_at(p), 1.0 / 30);
    inferred->update(body_at(p), 1.0 / 30);
  }
  const double moved_t = (tracked->update(body_at(p + step), 1.0 / 30)[JointId::HandLeft].p_D - p).norm();
  const double moved_i =
      (inferred->update(body_at(p + step, TrackingState::Inferred), 1.0 / 30)[JointId::HandLeft].p_D - p).norm();
  EXPECT_LT(moved_i, moved_t);
  // NotTracked: the filter predicts and marks the joint Inferred.
  const core::Body out = tracked->update(body_at(Eigen::Vector3d(9, 9, 9), TrackingState::NotTracked), 1.0 / 30);
  EXPECT_LT((out[JointId::HandLeft].p_D - p).norm(), 0.05);
  EXPECT_EQ(out[JointId::HandLeft].state, TrackingState::Inferred);
}

TEST(Filters, OneEuroWithZeroBetaIsAFirstOrderLowPass) {
  // Step response of the first sample: α = 1 / (1 + τ/T), τ = 1/(2π f_c) (Casiez et al. 2012).
  FilterOptions o;
  o.kind = FilterKind::OneEuro;
  o.one_euro = {1.0, 0.0, 1.0};
  auto f = make_filter(o);
  f->update(body_at(Eigen::Vector3d(0, 0, 2)), 1.0 / 30);
  const core::Body out = f->update(body_at(Eigen::Vector3d(1, 0, 2)), 1.0 / 30);
  const double tau = 1.0 / (2 * M_PI * 1.0), alpha = 1.0 / (1.0 + tau * 30);
  EXPECT_NEAR(out[JointId::SpineBase].p_D.x(), alpha, 1e-12);
}

TEST(Filters, KalmanFollowsConstantVelocityWithoutLag) {
  FilterOptions o;
  auto f = make_filter(o);
  const Eigen::Vector3d v(0.5, 0, 0);  // m/s
  core::Body out;
  for (int i = 0; i < 90; ++i) out = f->update(body_at(Eigen::Vector3d(0, 0, 2.5) + v * (i / 30.0)), 1.0 / 30);
  EXPECT_LT((out[JointId::SpineBase].p_D - (Eigen::Vector3d(0, 0, 2.5) + v * (89 / 30.0))).norm(), 1e-3);
}

}  // namespace anatomirror::track
