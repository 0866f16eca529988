// The generic anatomy: contents, names and metadata, proportions, determinism, rigging
// (weights sum to one and are smooth; bones move exactly with their joint frames; no
// candy-wrapper collapse with dual-quaternion skinning), bad parameters.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/rig.hpp"
#include "anatomy/builder.hpp"
#include "support/data.hpp"

namespace anatomirror::anatomy {
namespace {

using core::JointId;

/// Generated once per process (a few seconds), shared by the tests below.
const AnatomyModel& light_male() {
  static const AnatomyModel m = [] {
    GenerateOptions o;
    o.detail = Detail::Light;
    auto r = generate_anatomy(BodyParameters{}, o);
    EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
    return r.ok() ? r.value() : AnatomyModel{};
  }();
  return m;
}

const Structure* find(const AnatomyModel& m, const std::string& name) {
  const int i = m.find(name);
  return i >= 0 ? &m.structures[i] : nullptr;
}

TEST(Generate, ContainsTheNamedStructuresOfEverySystem) {
  const AnatomyModel& m = light_male();
  ASSERT_FALSE(m.structures.empty());
  ASSERT_TRUE(m.validate().ok()) << m.validate().error().message;
  std::map<System, int> per_system;
  for (const auto& s : m.structures) ++per_system[s.system];
  EXPECT_EQ(per_system[System::Skin], 1);
  EXPECT_GE(per_system[System::Bone], 150);    // skull … phalanges, both sides
  EXPECT_GE(per_system[System::Muscle], 41);   // at least 20 per side plus the diaphragm
  EXPECT_GE(per_system[System::Organ], 12);
  for (const char* name : {"skin", "body of sternum", "sacrum", "mandible", "brain", "heart", "liver", "stomach", "spleen",
                           "pancreas", "right lung", "left lung", "right kidney", "left kidney", "urinary bladder",
                           "right femur", "left femur", "right humerus", "left tibia", "right fibula", "left patella",
                           "right clavicle", "left scapula", "right radius", "left ulna", "right hip bone",
                           "right deltoid", "left biceps brachii", "right triceps brachii", "left pectoralis major",
                           "right latissimus dorsi", "left rectus abdominis", "right gluteus maximus",
                           "left gluteus medius", "right rectus femoris", "left gastrocnemius", "right soleus",
                           "left tibialis anterior"}) {
    EXPECT_NE(find(m, name), nullptr) << name;
  }
  // Vertebrae and ribs by level.
  int vertebrae = 0, ribs = 0;
  for (const auto& s : m.structures) {
    if (s.system != System::Bone) continue;
    if (s.name.find("vertebra") != std::string::npos || s.name == "atlas" || s.name == "axis") ++vertebrae;
    if (s.name.find(" rib") != std::string::npos && s.name.find("cartilage") == std::string::npos) ++ribs;
  }
  EXPECT_EQ(vertebrae, 24);
  EXPECT_EQ(ribs, 24);
}

TEST(Generate, MetadataIsConsistent) {
  for (const auto& s : light_male().structures) {
    const std::string padded = " " + s.name + " ";
    const bool right = padded.find(" right ") != std::string::npos, left = padded.find(" left ") != std::string::npos;
    if (right) {
      EXPECT_EQ(s.side, Side::Right) << s.name;
    }
    if (left) {
      EXPECT_EQ(s.side, Side::Left) << s.name;
    }
    if (!right && !left) {
      EXPECT_EQ(s.side, Side::None) << s.name;
    }
    // A structure's region is its side's (or the head and torso).
    if (s.side == Side::Right) {
      EXPECT_TRUE(s.region == Region::RightArm || s.region == Region::RightLeg || s.region == Region::HeadTorso) << s.name;
    }
    if (s.side == Side::Left) {
      EXPECT_TRUE(s.region == Region::LeftArm || s.region == Region::LeftLeg || s.region == Region::HeadTorso) << s.name;
    }
    EXPECT_EQ(s.rigid, s.system == System::Bone) << s.name;
    // Paired structures lie on their side of the mid-sagittal plane (x > 0 is the right).
    const Eigen::Vector3f c = s.mesh.bounds().center();
    if (s.side == Side::Right) {
      EXPECT_GT(c.x(), 0.0f) << s.name;
    }
    if (s.side == Side::Left) {
      EXPECT_LT(c.x(), 0.0f) << s.name;
    }
  }
}

TEST(Generate, StatureAndSexAreHonoured) {
  GenerateOptions o;
  o.detail = Detail::Light;
  o.systems = {true, false, false, false};
  BodyParameters f;
  f.sex = Sex::Female;
  f.stature_m = 1.62;
  auto m = generate_anatomy(f, o);
  ASSERT_TRUE(m.ok()) << m.error().message;
  const auto box = m->structures.at(0).mesh.bounds();
  EXPECT_NEAR(box.max().y(), 1.62, 0.03);
  EXPECT_NEAR(box.min().y(), 0.0, 0.02);
  EXPECT_EQ(m->sex, Sex::Female);
  // Thigh, hip–knee, 0.245 × stature (Drillis & Contini).
  EXPECT_NEAR(m->skeleton.length_m[core::index(JointId::KneeRight)], 0.245 * 1.62, 1e-6);
}

TEST(Generate, IsDeterministic) {
  GenerateOptions o;
  o.detail = Detail::Light;
  o.systems = {false, false, false, true};
  auto a = generate_anatomy(BodyParameters{}, o);
  auto b = generate_anatomy(BodyParameters{}, o);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->structures.size(), b->structures.size());
  for (std::size_t i = 0; i < a->structures.size(); ++i) {
    EXPECT_EQ(a->structures[i].mesh.positions, b->structures[i].mesh.positions) << a->structures[i].name;
  }
}

TEST(Generate, FitsAGivenSkeleton) {
  BodyParameters body;
  track::SkeletonModel tall = skeleton_for(BodyParameters{.stature_m = 1.95});
  GenerateOptions o;
  o.detail = Detail::Light;
  o.systems = {false, true, false, false};
  auto m = generate_anatomy(body, o, tall);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_NEAR(m->stature_m, 1.95, 0.02);
  EXPECT_EQ(m->skeleton.length_m, tall.length_m);
  // The femur spans the hip–knee link of the given skeleton.
  const Structure* femur = find(*m, "right femur");
  ASSERT_NE(femur, nullptr);
  const auto box = femur->mesh.bounds();
  EXPECT_GT(box.sizes().y(), 0.95 * tall.length_m[core::index(JointId::KneeRight)]);
}

TEST(Generate, RejectsBadParameters) {
  BodyParameters b;
  b.stature_m = 3.0;
  auto m = generate_anatomy(b);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("stature_m = 3"), std::string::npos) << m.error().message;
  b.stature_m = std::nan("");
  EXPECT_FALSE(generate_anatomy(b).ok());
  b = {};
  b.girth = 0.1;
  EXPECT_NE(generate_anatomy(b).error().message.find("girth"), std::string::npos);
  GenerateOptions none;
  none.systems = {false, false, false, false};
  EXPECT_FALSE(generate_anatomy(BodyParameters{}, none).ok());
}

// ---- rigging ------------------------------------------------------------------------------

TEST(Rig, WeightsSumToOneAndAreSmooth) {
  const AnatomyModel& m = light_male();
  double worst_rate = 0, worst_skin = 0;
  std::string worst;
  for (const auto& s : m.structures) {
    ASSERT_EQ(s.weights.size(), s.mesh.positions.size()) << s.name;
    for (const auto& w : s.weights) {
      float sum = 0;
      for (float x : w.weight) {
        EXPECT_GE(x, 0.0f);
        sum += x;
      }
      EXPECT_NEAR(sum, 1.0f, 1e-5f) << s.name;
    }
    if (s.rigid) continue;
    // Smoothness: along every mesh edge, the change of the weight vector (L1 over the 25
    // segments) per metre of edge stays bounded: no seams where a vertex jumps between frames.
    for (const auto& t : s.mesh.triangles) {
      for (int e = 0; e < 3; ++e) {
        const auto a = t[e], b = t[(e + 1) % 3];
        std::array<float, core::kJointCount> wa{}, wb{};
        for (int k = 0; k < kMaxInfluences; ++k) {
          wa[s.weights[a].joint[k]] += s.weights[a].weight[k];
          wb[s.weights[b].joint[k]] += s.weights[b].weight[k];
        }
        double l1 = 0;
        for (int j = 0; j < core::kJointCount; ++j) l1 += std::abs(wa[j] - wb[j]);
        // Edges shorter than the skin's voxel (~5 mm; simplification leaves some slivers) count
        // as 5 mm: the rate is of weight per resolvable distance.
        const double len = std::max(0.005, static_cast<double>((s.mesh.positions[a] - s.mesh.positions[b]).norm()));
        if (len > 1e-4 && s.system == System::Skin) worst_skin = std::max(worst_skin, l1 / len);
        if (len > 1e-4 && l1 / len > worst_rate) {
          worst_rate = l1 / len;
          const auto& q = s.mesh.positions[a];
          worst = s.name + " edge " + std::to_string(len) + " m, L1 " + std::to_string(l1) + " at (" + std::to_string(q.x()) + ", " + std::to_string(q.y()) + ", " + std::to_string(q.z()) + ")";
        }
      }
    }
  }
  // A full hand-over (L1 = 2) takes at least 1 cm of surface on the small muscles, 2 cm on the skin.
  EXPECT_LT(worst_rate, 200.0) << "steepest weight change in " << worst;
  EXPECT_LT(worst_skin, 100.0) << "steepest weight change on the skin";
  std::cout << "steepest weight change: " << worst_rate << " per m (" << worst << "); skin " << worst_skin << " per m\n";
}

TEST(Rig, TheSideOfTheTrunkDoesNotFollowTheArm) {
  const AnatomyModel& m = light_male();
  const Structure* skin = find(m, "skin");
  ASSERT_NE(skin, nullptr);
  const double elbow_y = m.joints_A[core::index(JointId::ElbowRight)].y();
  const double shoulder_x = m.joints_A[core::index(JointId::ShoulderRight)].x();
  int checked = 0;
  for (std::size_t v = 0; v < skin->mesh.positions.size(); ++v) {
    const auto& p = skin->mesh.positions[v];
    // The flank: at elbow height, between the mid-line and the arm, on the trunk.
    if (std::abs(p.y() - elbow_y) > 0.08 || p.x() < 0.3 * shoulder_x || p.x() > 0.75 * shoulder_x) continue;
    ++checked;
    for (int k = 0; k < kMaxInfluences; ++k) {
      const Region r = region_of(core::joint_at(skin->weights[v].joint[k]));
      const bool arm = r == Region::RightArm || r == Region::LeftArm;
      if (arm) {
        EXPECT_LT(skin->weights[v].weight[k], 0.02f) << "vertex " << v << " at " << p.transpose();
      }
    }
  }
  EXPECT_GT(checked, 5);
}

track::Pose random_pose(const AnatomyModel& m, std::uint32_t seed) {
  track::Pose pose = m.bind_pose;
  std::uint32_t x = seed;
  auto rnd = [&x] {
    x = x * 1664525u + 1013904223u;
    return (x >> 8) / double(1 << 24) - 0.5;
  };
  for (JointId j : core::topological_order()) {
    pose.q_local[core::index(j)] =
        Eigen::Quaterniond(Eigen::AngleAxisd(1.2 * rnd(), Eigen::Vector3d(rnd(), rnd(), rnd()).normalized())) *
        pose.q_local[core::index(j)];
    const auto par = core::parent(j);
    pose.q_world[core::index(j)] = par ? pose.q_world[core::index(*par)] * pose.q_local[core::index(j)]
                                       : pose.q_local[core::index(j)];
  }
  pose.p_root = Eigen::Vector3d(0.1, 0.2, 2.5);
  return pose;
}

TEST(Rig, APosedBoneMovesExactlyWithItsJointFrame) {
  const AnatomyModel& m = light_male();
  const track::Pose pose = random_pose(m, 7);
  const auto X = skinning_transforms(m, pose);
  const auto p_D = track::forward_kinematics(pose, m.skeleton);
  for (const char* name : {"right femur", "left humerus", "right radius", "sacrum", "left tibia"}) {
    const Structure* s = find(m, name);
    ASSERT_NE(s, nullptr) << name;
    const int j = core::index(s->segment);
    // The joint frame in D and in the bind pose: p_D = X_DJ · X_AJ⁻¹ · p_A, by construction.
    Eigen::Isometry3d X_DJ = Eigen::Isometry3d::Identity();
    X_DJ.linear() = pose.q_world[j].toRotationMatrix();
    X_DJ.translation() = p_D[j];
    const Eigen::Isometry3d X_AJ = bind_frame(m, s->segment);
    for (Skinning method : {Skinning::Linear, Skinning::DualQuaternion}) {
      const auto posed = skin_structure(*s, X, method);
      for (std::size_t v = 0; v < posed.size(); v += 7) {
        const Eigen::Vector3d expect = X_DJ * (X_AJ.inverse() * s->mesh.positions[v].cast<double>());
        EXPECT_LT((posed[v].cast<double>() - expect).norm(), 2e-6) << name;
      }
    }
    // Rigid: distances within the bone are kept.
    const auto posed = skin_structure(*s, X, Skinning::DualQuaternion);
    const std::size_t n = posed.size();
    EXPECT_NEAR((posed[0] - posed[n / 2]).norm(), (s->mesh.positions[0] - s->mesh.positions[n / 2]).norm(), 1e-5);
  }
}

TEST(Rig, DualQuaternionSkinningKeepsTheForearmAtATwist) {
  const AnatomyModel& m = light_male();
  const Structure* skin = find(m, "skin");
  ASSERT_NE(skin, nullptr);
  // Twist the right forearm segment 100° about its own axis (pronation beyond its range: the
  // candy-wrapper case of Kavan 2008) and measure how far the skin around the elbow stays from
  // the limb axis.
  track::Pose pose = m.bind_pose;
  const int e = core::index(JointId::ElbowRight);
  const Eigen::Vector3d axis = (m.joints_A[core::index(JointId::WristRight)] - m.joints_A[e]).normalized();
  const Eigen::Quaterniond twist(Eigen::AngleAxisd(100.0 * std::numbers::pi / 180.0, axis));
  pose.q_world[e] = twist * pose.q_world[e];
  for (JointId j : {JointId::WristRight, JointId::HandRight, JointId::HandTipRight, JointId::ThumbRight}) {
    pose.q_world[core::index(j)] = twist * pose.q_world[core::index(j)];
  }
  pose.p_root = m.bind_pose.p_root;
  const auto X = skinning_transforms(m, pose);
  const Eigen::Vector3d a = m.joints_A[e], w = m.joints_A[core::index(JointId::WristRight)];
  auto radius = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector3d q = p.cast<double>() - a;
    return (q - q.dot(axis) * axis).norm();
  };
  std::map<Skinning, double> kept;
  for (Skinning method : {Skinning::Linear, Skinning::DualQuaternion}) {
    const auto posed = skin_structure(*skin, X, method);
    double before = 0, after = 0;
    for (std::size_t v = 0; v < posed.size(); ++v) {
      const Eigen::Vector3d q = skin->mesh.positions[v].cast<double>() - a;
      const double t = q.dot(axis);
      if (t < 0.05 * (w - a).norm() || t > 0.6 * (w - a).norm() || radius(skin->mesh.positions[v]) > 0.08) continue;
      before += radius(skin->mesh.positions[v]);
      after += radius(posed[v]);
    }
    ASSERT_GT(before, 0);
    kept[method] = after / before;
  }
  std::cout << "forearm radius kept at a 100 deg twist: LBS " << kept[Skinning::Linear] << ", DQS "
            << kept[Skinning::DualQuaternion] << "\n";
  EXPECT_GT(kept[Skinning::DualQuaternion], 0.97);
  EXPECT_GT(kept[Skinning::DualQuaternion], kept[Skinning::Linear]);
}

TEST(Rig, RejectsBadOptions) {
  AnatomyModel m = light_male();
  RigOptions o;
  o.blend_fraction = 0;
  EXPECT_FALSE(rig_model(m, o).ok());
  o = {};
  o.min_blend_m = -1;
  EXPECT_NE(rig_model(m, o).error().message.find("min_blend_m"), std::string::npos);
}

// ---- anthropometry constants --------------------------------------------------------------

TEST(Generate, BodyDimensionRatiosMatchAnsur) {
  const std::string dir = (test::shared_data() / "ansur2").string();
  ANATOMIRROR_REQUIRE_DATA(dir + "/ANSUR_II_MALE_Public.csv");
  // Mean chest breadth / stature of the men, the first of the constants in builder.hpp.
  std::ifstream in(dir + "/ANSUR_II_MALE_Public.csv");
  std::string header, line;
  std::getline(in, header);
  std::vector<std::string> cols;
  {
    std::stringstream ss(header);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
  }
  const auto col = [&](const std::string& name) {
    return static_cast<int>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  const int chest = col("chestbreadth"), stature = col("stature"), hip = col("hipbreadth");
  double sum_chest = 0, sum_hip = 0;
  int n = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) f.push_back(c);
    if (static_cast<int>(f.size()) <= std::max({chest, stature, hip})) continue;
    sum_chest += std::stod(f[chest]) / std::stod(f[stature]);
    sum_hip += std::stod(f[hip]) / std::stod(f[stature]);
    ++n;
  }
  ASSERT_GT(n, 4000);
  const detail::BodyDimensions d = detail::body_dimensions(BodyParameters{.stature_m = 1.0});
  EXPECT_NEAR(d.chest_breadth, sum_chest / n, 5e-4);
  EXPECT_NEAR(d.hip_breadth, sum_hip / n, 5e-4);
}

}  // namespace
}  // namespace anatomirror::anatomy
