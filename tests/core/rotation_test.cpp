#include "anatomirror/core/rotation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace anatomirror::core {
namespace {

Eigen::Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

}  // namespace

TEST(Rotation, MinimalRotationMapsAToBWithNoTwist) {
  std::mt19937 rng(7);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d a = random_unit(rng), b = random_unit(rng);
    const Eigen::Quaterniond q = minimal_rotation(2.0 * a, 0.5 * b);
    EXPECT_LT((q * a - b).norm(), 1e-12);
    // Smallest: the angle equals the angle between a and b, the axis is ⟂ both.
    EXPECT_NEAR(angular_distance(q, Eigen::Quaterniond::Identity()), std::acos(std::clamp(a.dot(b), -1.0, 1.0)), 1e-9);
    EXPECT_NEAR(swing_twist(q, a).twist_rad, 0.0, 1e-9);
  }
  // Opposite and degenerate inputs.
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  EXPECT_LT((minimal_rotation(x, -x) * x + x).norm(), 1e-12);
  EXPECT_TRUE(minimal_rotation(Eigen::Vector3d::Zero(), x).isApprox(Eigen::Quaterniond::Identity()));
}

TEST(Rotation, SwingTwistRecomposesAndTwistIsAboutTheAxis) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ang(-3.1, 3.1);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d u = random_unit(rng);
    const Eigen::Quaterniond q = axis_angle(random_unit(rng), ang(rng));
    const SwingTwist st = swing_twist(q, u);
    const Eigen::Quaterniond back = st.swing * axis_angle(u, st.twist_rad);
    EXPECT_LT(angular_distance(back, q), 1e-9);
    // The swing's axis is ⟂ u.
    EXPECT_NEAR(rotation_vector(st.swing).dot(u), 0.0, 1e-9);
  }
  // A known case: pure twist.
  const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
  EXPECT_NEAR(swing_twist(axis_angle(y, 0.7), y).twist_rad, 0.7, 1e-12);
  EXPECT_NEAR(swing_twist(axis_angle(y, 0.7), -y).twist_rad, -0.7, 1e-12);
}

TEST(Rotation, RotationVectorRoundTripIsSignAware) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ang(0.0, 3.14);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d v = random_unit(rng) * ang(rng);
    const Eigen::Quaterniond q = from_rotation_vector(v);
    EXPECT_LT((rotation_vector(q) - v).norm(), 1e-9);
    Eigen::Quaterniond neg = q;
    neg.coeffs() = -neg.coeffs();  // same rotation
    EXPECT_LT((rotation_vector(neg) - v).norm(), 1e-9);
    EXPECT_NEAR(angular_distance(q, neg), 0.0, 1e-7);
  }
}

TEST(Rotation, FrameFromTwoIsOrthonormalAndRejectsDegenerateInput) {
  Eigen::Matrix3d F;
  ASSERT_TRUE(frame_from_two(Eigen::Vector3d(0, 2, 0), Eigen::Vector3d(1, 1, 0), &F));
  EXPECT_TRUE((F.transpose() * F).isIdentity(1e-12));
  EXPECT_NEAR(F.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(F.col(0).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(F.col(1).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_FALSE(frame_from_two(Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 3, 0), &F));
  EXPECT_FALSE(frame_from_two(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0), &F));
}

TEST(Rotation, WrapPi) {
  EXPECT_NEAR(wrap_pi(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrap_pi(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrap_pi(0.5), 0.5, 1e-15);
  EXPECT_NEAR(wrap_pi(-2 * M_PI + 0.1), 0.1, 1e-12);
}

}  // namespace anatomirror::core
