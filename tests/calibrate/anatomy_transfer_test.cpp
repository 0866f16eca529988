// The internal anatomy transfer of paper §2.3 on the generated Light model: the identity, a
// trunk widened by 10 %, a uniform scale (with and without bones), a bowed thigh, a skewed
// forefoot, bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/calibrate/anatomy_transfer.hpp"
#include "anatomirror/calibrate/bone_check.hpp"

namespace anatomirror::calibrate {
namespace {

using anatomy::AnatomyModel;
using anatomy::System;
using core::JointId;
using Eigen::Vector3d;
using Eigen::Vector3f;

const AnatomyModel& light_model() {
  static const AnatomyModel model = [] {
    anatomy::GenerateOptions o;
    o.detail = anatomy::Detail::Light;
    auto m = anatomy::generate_anatomy({}, o);
    return m.ok() ? std::move(*m) : AnatomyModel{};
  }();
  return model;
}

std::vector<Vector3f> skin_of(const AnatomyModel& m) {
  std::vector<Vector3f> out;
  for (const auto& s : m.structures) {
    if (s.system == System::Skin) out.insert(out.end(), s.mesh.positions.begin(), s.mesh.positions.end());
  }
  return out;
}

const anatomy::Structure& skin_structure(const AnatomyModel& m) { return m.structures[m.find("skin")]; }

Vector3d centroid(const anatomy::Mesh& m) {
  Vector3d c = Vector3d::Zero();
  for (const auto& p : m.positions) c += p.cast<double>();
  return c / static_cast<double>(m.positions.size());
}

double joint_y(const AnatomyModel& m, JointId j) { return m.joints_A[core::index(j)].y(); }

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

/// x and z of the vertical axis through the lumbar and thoracic vertebral bodies, m, A.
Eigen::Vector2d spine_axis(const AnatomyModel& m) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int n = 0;
  for (const auto& s : m.structures) {
    if (s.name.find("thoracic vertebra") == std::string::npos && s.name.find("lumbar vertebra") == std::string::npos) continue;
    const Vector3d c = centroid(s.mesh);
    sum += Eigen::Vector2d(c.x(), c.z());
    ++n;
  }
  return sum / std::max(n, 1);
}

/// The model's skin with its trunk widened: head-and-torso vertices between the hips and the
/// shoulders move away from the spine's vertical axis by `gain` of their distance, tapered to
/// nothing over the fifth of that height next to the hips and the shoulders.
std::vector<Vector3f> widened_trunk(const AnatomyModel& m, double gain) {
  std::vector<Vector3f> p = skin_of(m);
  const auto& regions = skin_structure(m).vertex_region;
  const double y0 = joint_y(m, JointId::HipRight), y1 = joint_y(m, JointId::ShoulderRight);
  const Eigen::Vector2d axis = spine_axis(m);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (regions[i] != static_cast<std::uint8_t>(anatomy::Region::HeadTorso)) continue;
    const double t = (p[i].y() - y0) / (y1 - y0);
    if (t <= 0 || t >= 1) continue;
    const double k = gain * smoothstep(t / 0.2) * smoothstep((1 - t) / 0.2);
    p[i].x() = static_cast<float>(axis.x() + (1 + k) * (p[i].x() - axis.x()));
    p[i].z() = static_cast<float>(axis.y() + (1 + k) * (p[i].z() - axis.y()));
  }
  return p;
}

/// Distance of p from the spine's vertical axis, m.
double radial(const Vector3d& p, const Eigen::Vector2d& axis) { return std::hypot(p.x() - axis.x(), p.z() - axis.y()); }

/// How a bone's shaft (the vertices of its middle 60 % along its main axis) was deformed: the
/// largest residual of the best affine map from its rest vertices to its transferred ones, m
/// (zero when it is only moved, turned and scaled: not bent or twisted), and the shear of that
/// map, rad: the angle between the image of the axis and the normal of the image of a
/// cross-section (zero when the cross-sections stay square to the axis).
struct Shaft {
  double bend_m = 0, shear_rad = 0;
};
Shaft shaft_deformation(const anatomy::Mesh& before, const anatomy::Mesh& after) {
  const Vector3d c = centroid(before);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : before.positions) C += (p.cast<double>() - c) * (p.cast<double>() - c).transpose();
  const Vector3d axis = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvectors().col(2);
  double lo = std::numeric_limits<double>::max(), hi = std::numeric_limits<double>::lowest();
  for (const auto& p : before.positions) {
    lo = std::min(lo, (p.cast<double>() - c).dot(axis));
    hi = std::max(hi, (p.cast<double>() - c).dot(axis));
  }
  std::vector<std::size_t> shaft;
  for (std::size_t v = 0; v < before.positions.size(); ++v) {
    const double t = ((before.positions[v].cast<double>() - c).dot(axis) - lo) / (hi - lo);
    if (t > 0.2 && t < 0.8) shaft.push_back(v);
  }
  Eigen::MatrixXd X(static_cast<Eigen::Index>(shaft.size()), 4), Y(static_cast<Eigen::Index>(shaft.size()), 3);
  for (std::size_t r = 0; r < shaft.size(); ++r) {
    X.row(static_cast<Eigen::Index>(r)) << (before.positions[shaft[r]].cast<double>() - c).transpose(), 1.0;
    Y.row(static_cast<Eigen::Index>(r)) = (after.positions[shaft[r]].cast<double>() - c).transpose();
  }
  const Eigen::MatrixXd B = X.colPivHouseholderQr().solve(Y);
  const Eigen::Matrix3d A = B.topRows<3>().transpose();  // y = A x + b
  const Vector3d along = A * axis, normal = A.inverse().transpose() * axis;
  return {(X * B - Y).rowwise().norm().maxCoeff(), std::acos(std::min(1.0, along.normalized().dot(normal.normalized())))};
}

double max_displacement(const AnatomyModel& a, const AnatomyModel& b, System system) {
  double d = 0;
  for (std::size_t i = 0; i < a.structures.size(); ++i) {
    if (a.structures[i].system != system) continue;
    for (std::size_t v = 0; v < a.structures[i].mesh.positions.size(); ++v) {
      d = std::max(d, static_cast<double>((a.structures[i].mesh.positions[v] - b.structures[i].mesh.positions[v]).norm()));
    }
  }
  return d;
}

TEST(AnatomyTransfer, TheIdentityMovesNothing) {
  const AnatomyModel& before = light_model();
  ASSERT_FALSE(before.structures.empty());
  AnatomyModel m = before;
  const auto r = transfer_anatomy(m, skin_of(m));
  ASSERT_TRUE(r.ok()) << r.error().message;
  for (System s : {System::Skin, System::Bone, System::Muscle, System::Organ}) {
    EXPECT_LT(max_displacement(before, m, s), 1e-4) << name(s);
  }
  EXPECT_GT(r->grid_unknowns, 10000);
  EXPECT_EQ(r->inner_vertices_outside_skin, r->inner_vertices_outside_skin_before);
  EXPECT_LT(r->max_pin_drift_mm, 0.01);
  EXPECT_TRUE(m.validate().ok());
}

TEST(AnatomyTransfer, EachBoneHasTheFramesOfItsType) {
  // Paper §2.3: short bones 1 frame, long bones 2 (the heads), flat bones and vertebrae 3.
  const AnatomyModel& model = light_model();
  auto has = [](const std::string& name, std::initializer_list<const char*> words) {
    return std::any_of(words.begin(), words.end(), [&](const char* w) { return name.find(w) != std::string::npos; });
  };
  int expected = 0;
  for (const auto& s : model.structures) {
    if (s.system != System::Bone) continue;
    if (has(s.name, {"vertebra", "rib", "costal cartilage", "manubrium", "sternum", "xiphoid", "scapula", "hip bone", "skull",
                     "sacrum", "mandible"}) ||
        s.name == "atlas" || s.name == "axis") {
      expected += 3;
    } else if (has(s.name, {"humerus", "radius", "ulna", "femur", "tibia", "fibula", "clavicle", "metacarpal", "metatarsal"})) {
      expected += 2;
    } else {
      expected += 1;
    }
  }
  AnatomyModel m = model;
  const auto r = transfer_anatomy(m, skin_of(m), {.voxel_m = 0.04});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->bone_frames, expected);
}

/// The widened trunk, transferred once for the tests below.
struct Widened {
  AnatomyModel model;
  Result<TransferReport> report = Error{"not run"};
};
const Widened& widened() {
  static const Widened w = [] {
    Widened out;
    out.model = light_model();
    out.report = transfer_anatomy(out.model, widened_trunk(light_model(), 0.10));
    return out;
  }();
  return w;
}

TEST(AnatomyTransfer, AWiderTrunkMovesTheOrgansAndMusclesOutwardByAFraction) {
  const AnatomyModel& before = light_model();
  const auto& [after, r] = widened();
  ASSERT_TRUE(r.ok()) << r.error().message;
  const Eigen::Vector2d axis = spine_axis(before);
  const double y0 = joint_y(before, JointId::HipRight), y1 = joint_y(before, JointId::ShoulderRight);
  int organs = 0, muscles = 0;
  double muscle_ratio = 0;
  for (std::size_t i = 0; i < before.structures.size(); ++i) {
    const auto& s = before.structures[i];
    if (s.system != System::Organ && s.system != System::Muscle) continue;
    // The trunk's muscles: the arms' (forearm and hand muscles hang beside the trunk in the
    // bind pose) are not in the widened trunk.
    if (s.region != anatomy::Region::HeadTorso) continue;
    const Vector3d c0 = centroid(s.mesh), c1 = centroid(after.structures[i].mesh);
    const double t = (c0.y() - y0) / (y1 - y0);
    if (t < 0.3 || t > 0.7 || radial(c0, axis) < 0.03) continue;  // well inside the widened band
    const double ratio = radial(c1, axis) / radial(c0, axis);
    if (s.system == System::Organ) {
      // Outward, by a share of the skin's 10 %, never beyond it.
      EXPECT_GT(ratio, 1.02) << s.name;
      EXPECT_LT(ratio, 1.105) << s.name;
      ++organs;
    } else {
      muscle_ratio += ratio;
      ++muscles;
    }
  }
  EXPECT_GE(organs, 5);
  ASSERT_GE(muscles, 5);
  EXPECT_GT(muscle_ratio / muscles, 1.04);
  EXPECT_LT(muscle_ratio / muscles, 1.105);
  // Nothing left the skin that was inside it.
  EXPECT_LE(r->inner_vertices_outside_skin, r->inner_vertices_outside_skin_before);
}

TEST(AnatomyTransfer, AWiderTrunkKeepsEveryStructureAndTheJoints) {
  const AnatomyModel& before = light_model();
  const auto& [after, r] = widened();
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_TRUE(after.validate().ok());
  // R02: every structure, vertex, triangle and weight is still there.
  ASSERT_EQ(after.structures.size(), before.structures.size());
  for (std::size_t i = 0; i < before.structures.size(); ++i) {
    const auto &a = before.structures[i], &b = after.structures[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.mesh.positions.size(), b.mesh.positions.size()) << a.name;
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles) << a.name;
    ASSERT_EQ(a.weights.size(), b.weights.size()) << a.name;
    for (std::size_t v = 0; v < a.weights.size(); ++v) ASSERT_EQ(a.weights[v].weight, b.weights[v].weight) << a.name;
  }
  EXPECT_EQ(after.joints_A, before.joints_A);
  // The bones did move (the ribs with the chest), yet R05: no joint opens by a millimetre, and
  // no more bone is inside bone.
  EXPECT_GT(max_displacement(before, after, System::Bone), 0.008);
  const BoneCheck c0 = check_bones(before), c1 = check_bones(after);
  ASSERT_EQ(c0.joints.size(), c1.joints.size());
  EXPECT_LT(c1.max_gap_mm, c0.max_gap_mm + 1.0);
  for (std::size_t j = 0; j < c0.joints.size(); ++j) {
    EXPECT_LT(c1.joints[j].gap_mm, c0.joints[j].gap_mm + 1.0) << core::joint_name(c0.joints[j].joint);
  }
  EXPECT_LE(c1.vertices_inside, c0.vertices_inside + c0.vertices_inside / 50);
  EXPECT_LT(c1.max_depth_mm, c0.max_depth_mm + 1.0);
  EXPECT_LT(r->max_pin_drift_mm, 1.0);
}

TEST(AnatomyTransfer, AWiderTrunkKeepsTheBonesStraightAndSymmetric) {
  const AnatomyModel& before = light_model();
  const auto& [after, r] = widened();
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_LT(r->max_bone_bend_mm, 0.5);
  // R04: the field alone is not quite symmetric (the meshes are not), the frames are.
  EXPECT_GT(r->max_symmetry_diff_pct_fit, r->max_symmetry_diff_pct);
  EXPECT_LT(r->max_symmetry_diff_pct, 1.0);
  // Paired bones move as mirror images, up to their meshes' own differences: their centroids'
  // displacements agree within 1 % of the bone's size.
  const Eigen::Matrix3d mirror = Vector3d(-1, 1, 1).asDiagonal();
  int pairs = 0;
  for (std::size_t i = 0; i < before.structures.size(); ++i) {
    const auto& s = before.structures[i];
    if (s.system != System::Bone || s.side != anatomy::Side::Right) continue;
    std::string left = s.name;
    left.replace(left.find("right"), 5, "left");
    const int j = before.find(left);
    ASSERT_GE(j, 0) << left;
    const Vector3d d_right = centroid(after.structures[i].mesh) - centroid(s.mesh);
    const Vector3d d_left = centroid(after.structures[j].mesh) - centroid(before.structures[j].mesh);
    const double size = s.mesh.bounds().sizes().maxCoeff();
    EXPECT_LT((d_right - mirror * d_left).norm(), 0.01 * size) << s.name;
    ++pairs;
  }
  EXPECT_GT(pairs, 50);
}

TEST(AnatomyTransfer, AUniformScaleScalesTheOrgansOfABodyWithoutBones) {
  // Without bones the field is harmonic with a linear boundary value: it is that linear map,
  // so every organ's centroid goes 5 % further from the spine base.
  AnatomyModel m = light_model();
  std::erase_if(m.structures, [](const anatomy::Structure& s) { return s.system == System::Bone; });
  const AnatomyModel before = m;
  const Vector3f base = m.joints_A[core::index(JointId::SpineBase)].cast<float>();
  std::vector<Vector3f> skin = skin_of(m);
  for (auto& p : skin) p = base + 1.05f * (p - base);
  const auto r = transfer_anatomy(m, skin);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->bone_frames, 0);
  int organs = 0;
  for (std::size_t i = 0; i < m.structures.size(); ++i) {
    if (m.structures[i].system != System::Organ) continue;
    const double d0 = (centroid(before.structures[i].mesh) - base.cast<double>()).norm();
    const double d1 = (centroid(m.structures[i].mesh) - base.cast<double>()).norm();
    EXPECT_NEAR(d1 / d0, 1.05, 0.015) << m.structures[i].name;
    ++organs;
  }
  EXPECT_GT(organs, 10);
  EXPECT_LE(r->inner_vertices_outside_skin, r->inner_vertices_outside_skin_before);
}

TEST(AnatomyTransfer, AUniformScaleAroundAHeldSkeletonScalesTheOrgansLess) {
  // With the bones, the skeleton's joints stay (R05): the thoracic spine keeps its length, the
  // rib cage its height, and the organs inside it move less than the skin. None moves inward or
  // beyond the skin's 5 %, no joint opens by a millimetre, and the limbs' bones stay put.
  const AnatomyModel& before = light_model();
  AnatomyModel m = before;
  const Vector3f base = m.joints_A[core::index(JointId::SpineBase)].cast<float>();
  std::vector<Vector3f> skin = skin_of(m);
  for (auto& p : skin) p = base + 1.05f * (p - base);
  const auto r = transfer_anatomy(m, skin);
  ASSERT_TRUE(r.ok()) << r.error().message;
  for (std::size_t i = 0; i < m.structures.size(); ++i) {
    if (m.structures[i].system != System::Organ) continue;
    const double d0 = (centroid(before.structures[i].mesh) - base.cast<double>()).norm();
    const double d1 = (centroid(m.structures[i].mesh) - base.cast<double>()).norm();
    EXPECT_GT(d1 / d0, 1.0) << m.structures[i].name;
    EXPECT_LT(d1 / d0, 1.055) << m.structures[i].name;
  }
  const BoneCheck c0 = check_bones(before), c1 = check_bones(m);
  EXPECT_LT(c1.max_gap_mm, c0.max_gap_mm + 1.0);
  // The limbs' bones stay at their joints, which the skin around them left by centimetres.
  for (const auto& [bone, joint] : {std::pair{"right femur", JointId::KneeRight}, {"right tibia", JointId::KneeRight},
                                     {"right humerus", JointId::ElbowRight}, {"right ulna", JointId::ElbowRight},
                                     {"right radius", JointId::WristRight}}) {
    const int b = m.find(bone);
    ASSERT_GE(b, 0) << bone;
    const Vector3f j = m.joints_A[core::index(joint)].cast<float>();
    const auto& p = before.structures[b].mesh.positions;
    const auto nearest = std::min_element(p.begin(), p.end(), [&](const Vector3f& a, const Vector3f& c) {
      return (a - j).squaredNorm() < (c - j).squaredNorm();
    });
    const auto v = static_cast<std::size_t>(nearest - p.begin());
    EXPECT_LT((m.structures[b].mesh.positions[v] - p[v]).norm(), 0.002) << bone;
    EXPECT_GT(0.05 * (j - base).norm(), 0.015) << bone;  // what the skin there did
  }
}

TEST(AnatomyTransfer, ABowedThighLeavesTheFemurStraight) {
  // The right thigh's skin bowed forward by up to 3 cm: the muscles follow the bow, the femur
  // (a long bone, held at the hip and the knee) stays straight (R01).
  const AnatomyModel& before = light_model();
  AnatomyModel m = before;
  std::vector<Vector3f> skin = skin_of(m);
  const auto& regions = skin_structure(m).vertex_region;
  const double y0 = joint_y(m, JointId::HipRight), y1 = joint_y(m, JointId::KneeRight);
  for (std::size_t i = 0; i < skin.size(); ++i) {
    const double t = (y0 - skin[i].y()) / (y0 - y1);
    if (regions[i] != static_cast<std::uint8_t>(anatomy::Region::RightLeg) || t <= 0 || t >= 1) continue;
    skin[i].z() -= static_cast<float>(0.03 * std::sin(std::numbers::pi * t));
  }
  const auto r = transfer_anatomy(m, skin);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const int femur = m.find("right femur"), vastus = m.find("right vastus lateralis");
  ASSERT_GE(femur, 0);
  ASSERT_GE(vastus, 0);
  const Shaft bone = shaft_deformation(before.structures[femur].mesh, m.structures[femur].mesh);
  const Shaft muscle = shaft_deformation(before.structures[vastus].mesh, m.structures[vastus].mesh);
  EXPECT_LT(1000 * bone.bend_m, 0.5);
  EXPECT_LT(bone.shear_rad, 0.5 * std::numbers::pi / 180);
  EXPECT_GT(1000 * muscle.bend_m, 2.0);  // the field bends
  EXPECT_LT(r->max_bone_bend_mm, 0.5);
}

TEST(AnatomyTransfer, ASkewedForefootTurnsTheMetatarsalsWithoutShearingThem) {
  // The right forefoot's skin skewed outward, 0.15 m per m forward of the ankle: the field
  // shears the metatarsals (long bones joined only to other foot bones); the bone model turns
  // them instead, their heads moving apart only along their axis (R01).
  const AnatomyModel& before = light_model();
  AnatomyModel m = before;
  std::vector<Vector3f> skin = skin_of(m);
  const auto& regions = skin_structure(m).vertex_region;
  const Vector3d ankle = m.joints_A[core::index(JointId::AnkleRight)];
  for (std::size_t i = 0; i < skin.size(); ++i) {
    const double forward = ankle.z() - skin[i].z();
    if (regions[i] != static_cast<std::uint8_t>(anatomy::Region::RightLeg) || skin[i].y() > ankle.y() || forward <= 0) continue;
    skin[i].x() += static_cast<float>(0.15 * forward);
  }
  const auto r = transfer_anatomy(m, skin);
  ASSERT_TRUE(r.ok()) << r.error().message;
  int bones = 0;
  for (const char* n : {"first", "second", "third", "fourth", "fifth"}) {
    const int b = m.find(std::string("right ") + n + " metatarsal bone");
    ASSERT_GE(b, 0) << n;
    const Shaft s = shaft_deformation(before.structures[b].mesh, m.structures[b].mesh);
    const Vector3d moved = centroid(m.structures[b].mesh) - centroid(before.structures[b].mesh);
    EXPECT_GT(moved.x(), 0.002) << n;  // it followed the skew
    EXPECT_LT(1000 * s.bend_m, 0.5) << n;
    EXPECT_LT(s.shear_rad, 0.5 * std::numbers::pi / 180) << n;
    ++bones;
  }
  EXPECT_EQ(bones, 5);
}

TEST(AnatomyTransfer, BadInputIsNamed) {
  AnatomyModel m = light_model();
  std::vector<Vector3f> skin = skin_of(m);
  skin.pop_back();
  auto r = transfer_anatomy(m, skin);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("new_skin_A has " + std::to_string(skin.size()) + " positions"), std::string::npos)
      << r.error().message;

  skin = skin_of(m);
  skin[7].y() = std::numeric_limits<float>::quiet_NaN();
  r = transfer_anatomy(m, skin);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("new_skin_A[7]"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("not finite"), std::string::npos) << r.error().message;
  EXPECT_EQ(m.structures[m.find("skin")].mesh.positions, light_model().structures[m.find("skin")].mesh.positions);

  r = transfer_anatomy(m, skin_of(m), {.voxel_m = 0});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("TransferOptions::voxel_m = 0"), std::string::npos) << r.error().message;

  std::erase_if(m.structures, [](const anatomy::Structure& s) { return s.system == System::Skin; });
  r = transfer_anatomy(m, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("no skin"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace anatomirror::calibrate
