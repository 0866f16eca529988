// Shape statistics and the structure-by-structure comparison on known shapes.
#include "anatomirror/anatomy/compare.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "anatomirror/anatomy/generate.hpp"

namespace anatomirror::anatomy {
namespace {

using core::JointId;

Mesh box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.positions.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

AnatomyModel two_bones(float femur_scale) {
  AnatomyModel m;
  m.skeleton = skeleton_for(BodyParameters{});
  m.joints_A = track::forward_kinematics(m.bind_pose, m.skeleton);
  Structure f;
  f.name = "right femur";
  f.segment = JointId::HipRight;
  f.mesh = box({0.06f, -0.45f * femur_scale, -0.02f}, {0.10f, 0.0f, 0.03f});
  Structure h;
  h.name = "Left_Humerus";
  h.segment = JointId::ShoulderLeft;
  h.mesh = box({-0.2f, 0.2f, -0.02f}, {-0.16f, 0.5f, 0.02f});
  Structure o;
  o.name = "stomach";
  o.system = System::Organ;
  o.mesh = box({0, 0.1f, -0.1f}, {0.1f, 0.2f, 0});
  m.structures = {f, h, o};
  return m;
}

TEST(ShapeStats, BoxExtentsAlongPcaAxes) {
  const ShapeStats s = shape_stats(box({0, 0, 0}, {0.1f, 0.4f, 0.2f}));
  EXPECT_NEAR(s.length_m, 0.4, 1e-6);
  EXPECT_NEAR(s.extents_m[1], 0.2, 1e-6);
  EXPECT_NEAR(s.extents_m[2], 0.1, 1e-6);
  EXPECT_NEAR(std::abs(s.axes.col(0).y()), 1.0, 1e-9);
  EXPECT_TRUE(s.centroid_A.isApprox(Eigen::Vector3d(0.05, 0.2, 0.1), 1e-6));
}

TEST(Compare, SelfIsZeroAndScaledBoneShows) {
  const AnatomyModel a = two_bones(1.0f);
  Comparison self = compare_models(a, a);
  ASSERT_EQ(self.rows.size(), 3u);
  for (const auto& r : self.rows) {
    EXPECT_NEAR(r.length_diff_pct, 0.0, 1e-9);
    EXPECT_NEAR(r.centroid_offset_m, 0.0, 1e-9);
  }
  EXPECT_EQ(self.summary.bones, 2);
  EXPECT_EQ(self.summary.bones_length_within_10, 2);

  AnatomyModel ref = two_bones(1.0f / 1.2f);  // the reference femur is shorter
  ref.structures[1].name = "left humerus";     // names match ignoring case and '_'
  ref.structures.pop_back();
  Structure extra;
  extra.name = "spleen";
  extra.mesh = box({0, 0, 0}, {0.1f, 0.1f, 0.1f});
  ref.structures.push_back(extra);
  const Comparison c = compare_models(a, ref);
  ASSERT_EQ(c.rows.size(), 2u);
  EXPECT_NEAR(c.rows[0].length_diff_pct, 20.0, 1e-3);
  EXPECT_EQ(c.summary.bones_length_within_10, 1);
  EXPECT_GT(c.rows[0].centroid_offset_m, 0.03);
  EXPECT_EQ(c.summary.only_generated, std::vector<std::string>{"stomach"});
  EXPECT_EQ(c.summary.only_reference, std::vector<std::string>{"spleen"});

  // A whole against its parts: the reference's two heads are merged into one row.
  AnatomyModel whole = two_bones(1.0f);
  whole.structures[2].name = "right gastrocnemius";
  whole.structures[2].system = System::Muscle;
  AnatomyModel heads = two_bones(1.0f);
  heads.structures[2].name = "lateral head of right gastrocnemius";
  Structure medial = heads.structures[2];
  medial.name = "medial head of right gastrocnemius";
  heads.structures.push_back(medial);
  const Comparison w = compare_models(whole, heads);
  ASSERT_EQ(w.rows.size(), 3u);
  EXPECT_EQ(w.rows[2].reference_parts, 2);
  EXPECT_NEAR(w.rows[2].length_diff_pct, 0.0, 1e-6);
  EXPECT_TRUE(w.summary.only_reference.empty());

  const std::string md = comparison_markdown(c);
  EXPECT_NE(md.find("| structure |"), std::string::npos);
  EXPECT_NE(md.find("| right femur | bone | HipRight |"), std::string::npos) << md;
  const auto j = nlohmann::json::parse(comparison_json(c));
  EXPECT_EQ(j["summary"]["bones"], 2);
  EXPECT_EQ(j["rows"].size(), 2u);
}

// A bone whose reference is near-square across (two principal spreads within 3 %): its PCA
// axes in that plane are arbitrary, here the diagonals, along which a square is 41 % wider.
// The reference is then measured along the generated bone's axes, and the row says so.
TEST(Compare, DegenerateReferenceAxesAreTheGeneratedOnes) {
  AnatomyModel gen = two_bones(1.0f), ref = two_bones(1.0f);
  Structure v;
  v.name = "fourth thoracic vertebra";
  v.segment = JointId::SpineMid;
  v.mesh = box({-0.0375f, 0.28f, -0.035f}, {0.0375f, 0.31f, 0.035f});  // 75 × 30 × 70 mm
  gen.structures.push_back(v);
  // 70 × 30 × 70 mm, stretched 1 % along the diagonal of x and z: PCA picks the diagonals.
  Structure w = v;
  w.mesh = box({-0.035f, 0.28f, -0.035f}, {0.035f, 0.31f, 0.035f});
  const Eigen::Vector3f d = Eigen::Vector3f(1, 0, 1).normalized();
  const Eigen::Matrix3f S = Eigen::Matrix3f::Identity() + 0.01f * d * d.transpose();
  for (auto& p : w.mesh.positions) p = S * p;
  ref.structures.push_back(w);
  const ShapeStats own = shape_stats(w.mesh);
  ASSERT_GT(own.spread_m[1], kDegenerateSpread * own.spread_m[0]);
  EXPECT_NEAR(own.extents_m[0], 0.070 * std::sqrt(2.0) * 1.01, 0.002) << "the diagonal";
  const Comparison c = compare_models(gen, ref);
  ASSERT_EQ(c.rows.size(), 4u);
  const StructureComparison& r = c.rows[3];
  EXPECT_TRUE(r.shared_axes);
  EXPECT_FALSE(c.rows[0].shared_axes) << "a femur's axes are well defined";
  EXPECT_NEAR(r.reference.extents_m[0], 0.0704, 0.001);
  EXPECT_NEAR(r.extents_diff_pct[0], 6.5, 1.0);
  EXPECT_NEAR(r.extents_diff_pct[1], -0.6, 1.0);
  EXPECT_NEAR(r.extents_diff_pct[2], 0.0, 0.5);
  EXPECT_NE(comparison_markdown(c).find("| fourth thoracic vertebra ‡ |"), std::string::npos);
  EXPECT_TRUE(nlohmann::json::parse(comparison_json(c))["rows"][3]["shared_axes"].get<bool>());
}

}  // namespace
}  // namespace anatomirror::anatomy
