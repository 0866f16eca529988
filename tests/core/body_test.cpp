#include "anatomirror/core/body.hpp"

#include <gtest/gtest.h>

#include <set>

namespace anatomirror::core {

TEST(Topology, SdkOrderAndNames) {
  EXPECT_EQ(index(JointId::SpineShoulder), 20);
  EXPECT_EQ(joint_name(JointId::ThumbRight), "ThumbRight");
  for (int i = 0; i < kJointCount; ++i) {
    auto j = joint_from_name(joint_name(joint_at(i)));
    ASSERT_TRUE(j.has_value());
    EXPECT_EQ(index(*j), i);
  }
  EXPECT_FALSE(joint_from_name("Tail").has_value());
}

TEST(Topology, TreeRootedAtSpineBase) {
  EXPECT_FALSE(parent(JointId::SpineBase).has_value());
  EXPECT_EQ(*parent(JointId::Neck), JointId::SpineShoulder);
  EXPECT_EQ(*parent(JointId::ThumbLeft), JointId::HandLeft);
  EXPECT_EQ(*parent(JointId::HipRight), JointId::SpineBase);
  // Topological order: every parent precedes its child; all joints appear once.
  std::set<int> seen;
  for (JointId j : topological_order()) {
    if (auto p = parent(j)) EXPECT_TRUE(seen.count(index(*p))) << joint_name(j);
    seen.insert(index(j));
  }
  EXPECT_EQ(seen.size(), static_cast<size_t>(kJointCount));
  EXPECT_EQ(bones().size(), 24u);
}

TEST(Topology, MirrorIsAnInvolutionThatSwapsSides) {
  for (int i = 0; i < kJointCount; ++i) {
    JointId j = joint_at(i);
    EXPECT_EQ(mirror(mirror(j)), j);
    std::string name(joint_name(j)), m(joint_name(mirror(j)));
    if (name.find("Left") != std::string::npos) {
      EXPECT_EQ(m, name.replace(name.find("Left"), 4, "Right"));
    }
  }
}

}  // namespace anatomirror::core
