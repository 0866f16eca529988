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

}  // namespace
}  // namespace anatomirror::anatomy
