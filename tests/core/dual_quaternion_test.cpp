#include "anatomirror/core/dual_quaternion.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace anatomirror::core {
namespace {

Eigen::Quaterniond random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
}

}  // namespace

TEST(DualQuaternion, DefaultIsTheIdentity) {
  const DualQuaternion d;
  const Eigen::Vector3d p(0.3, -1.2, 2.0);
  EXPECT_LT((d.transform_point(p) - p).norm(), 1e-15);
  EXPECT_TRUE(d.to_isometry().isApprox(Eigen::Isometry3d::Identity()));
}

TEST(DualQuaternion, RoundTripsARigidTransformAndComposes) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Quaterniond q = random_rotation(rng);
    const Eigen::Vector3d t(u(rng), u(rng), u(rng)), p(u(rng), u(rng), u(rng));
    const DualQuaternion d = DualQuaternion::from_rotation_translation(q, t);
    EXPECT_LT((d.transform_point(p) - (q * p + t)).norm(), 1e-12);
    EXPECT_LT((d.translation() - t).norm(), 1e-12);
    const DualQuaternion e = DualQuaternion::from_rotation_translation(random_rotation(rng), Eigen::Vector3d(u(rng), 0, 1));
    EXPECT_LT(((d * e).transform_point(p) - d.transform_point(e.transform_point(p))).norm(), 1e-12);
  }
}

TEST(DualQuaternion, BlendOfOneIsThatTransformAndMatchesLinearBlendForEqualTransforms) {
  std::mt19937 rng(5);
  const Eigen::Quaterniond q = random_rotation(rng);
  const Eigen::Vector3d t(0.1, 0.2, -0.3), p(0.5, 0.5, 0.5);
  const DualQuaternion d = DualQuaternion::from_rotation_translation(q, t);
  const std::vector<DualQuaternion> two{d, d};
  const std::vector<double> w{0.3, 0.7};
  EXPECT_LT((blend(two, w).transform_point(p) - d.transform_point(p)).norm(), 1e-12);
  const std::vector<Eigen::Isometry3d> X{d.to_isometry(), d.to_isometry()};
  EXPECT_LT((blend_linear(X, w, p) - d.transform_point(p)).norm(), 1e-12);
  EXPECT_TRUE(blend({}, {}).to_isometry().isApprox(Eigen::Isometry3d::Identity()));
}

TEST(DualQuaternion, HemisphereCheckMakesQAndMinusQBlendTheSame) {
  // The same rotation given as q and −q must blend like two copies of q (libigl lacked this
  // check until 2024, PR 2390).
  const Eigen::Quaterniond q(Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitZ()));
  Eigen::Quaterniond neg = q;
  neg.coeffs() = -neg.coeffs();
  const DualQuaternion a = DualQuaternion::from_rotation_translation(q, Eigen::Vector3d(1, 0, 0));
  DualQuaternion b = DualQuaternion::from_rotation_translation(neg, Eigen::Vector3d(1, 0, 0));
  const std::vector<DualQuaternion> mixed{a, b};
  const std::vector<double> w{0.5, 0.5};
  const Eigen::Vector3d p(0.2, 0.3, 0.4);
  EXPECT_LT((blend(mixed, w).transform_point(p) - a.transform_point(p)).norm(), 1e-12);
}

TEST(DualQuaternion, NoCandyWrapperUnderATwist) {
  // A point on a 5 cm-radius limb, halfway between a joint at rest and one twisted by 180°
  // about the limb axis: linear blending collapses it onto the axis, DQS keeps the radius.
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitY(), p(0.05, 0.0, 0.0);
  const Eigen::Quaterniond twist(Eigen::AngleAxisd(M_PI * 0.999, axis));
  const std::vector<DualQuaternion> dq{DualQuaternion{}, DualQuaternion::from_rotation_translation(twist, Eigen::Vector3d::Zero())};
  const std::vector<Eigen::Isometry3d> X{Eigen::Isometry3d::Identity(), dq[1].to_isometry()};
  const std::vector<double> w{0.5, 0.5};
  const Eigen::Vector3d lbs = blend_linear(X, w, p), dqs = blend(dq, w).transform_point(p);
  EXPECT_LT(lbs.norm(), 0.001);            // collapsed
  EXPECT_NEAR(dqs.norm(), 0.05, 1e-9);     // radius kept
}

}  // namespace anatomirror::core
