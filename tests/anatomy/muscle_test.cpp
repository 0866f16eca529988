// The muscles built from their attachments (issue 24): the table, the landmarks on the bones,
// the count and FMA ids of the generated musculature, the comparison with BodyParts3D on the
// real data, and how the bellies deform when the elbow and knee flex (part 2).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "anatomirror/anatomy/compare.hpp"
#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/import.hpp"
#include "anatomy/muscle_attach.hpp"
#include "support/data.hpp"

namespace anatomirror::anatomy {
namespace {

using core::JointId;
using detail::Shape;
using detail::Vec3;
using detail::muscles::BoneIndex;
using detail::muscles::Landmark;
using detail::muscles::MuscleSpec;

/// Bones and muscles of the standard 1.75 m man, rigged (shared by the tests: generating it
/// takes a few seconds).
const AnatomyModel& standard_muscles() {
  static const AnatomyModel m = [] {
    GenerateOptions o;
    o.systems = {false, true, true, false};
    auto r = generate_anatomy(BodyParameters{}, o);
    EXPECT_TRUE(static_cast<bool>(r));
    return r ? *r : AnatomyModel{};
  }();
  return m;
}

std::vector<const Structure*> muscles_of(const AnatomyModel& m) {
  std::vector<const Structure*> out;
  for (const Structure& s : m.structures) {
    if (s.system == System::Muscle) out.push_back(&s);
  }
  return out;
}

Structure box_bone(const std::string& name, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Structure s;
  s.name = name;
  s.system = System::Bone;
  for (int i = 0; i < 8; ++i) {
    s.mesh.positions.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  }
  return s;
}

// ---- the table ------------------------------------------------------------------------------

TEST(MuscleTable, EveryEntryIsComplete) {
  std::set<std::string> names;
  for (const MuscleSpec& m : detail::muscles::attachment_table()) {
    SCOPED_TRACE(m.name);
    EXPECT_TRUE(names.insert(m.name).second) << "listed twice";
    EXPECT_EQ(std::string(m.fma_right).rfind("FMA", 0), 0u);
    EXPECT_EQ(std::string(m.fma_left).rfind("FMA", 0), 0u);
    EXPECT_FALSE(m.origins.empty());
    EXPECT_GT(std::string(m.origin_text).size(), 5u);
    EXPECT_GT(std::string(m.insertion_text).size(), 5u);
    EXPECT_GT(m.half_thickness, 0.001);
    EXPECT_LT(m.half_thickness, 0.03);
    EXPECT_GE(m.width_ratio, 1.0);
    EXPECT_GE(m.tendon_origin, 0.0);
    EXPECT_GE(m.tendon_insertion, 0.0);
    EXPECT_LT(m.tendon_origin + m.tendon_insertion, 0.9) << "no belly left";
    auto in_box = [](const Landmark& l) {
      return l.lateral >= 0 && l.lateral <= 1 && l.up >= 0 && l.up <= 1 && l.front >= 0 && l.front <= 1;
    };
    for (const Landmark& l : m.origins) EXPECT_TRUE(in_box(l)) << l.bone;
    for (const Landmark& l : m.via) EXPECT_TRUE(in_box(l)) << l.bone;
    EXPECT_TRUE(in_box(m.insertion)) << m.insertion.bone;
  }
}

TEST(MuscleTable, EveryLandmarkIsOnAGeneratedBoneOnBothSides) {
  const BoneIndex bones(standard_muscles().structures);
  for (const MuscleSpec& m : detail::muscles::attachment_table()) {
    std::vector<Landmark> all = m.origins;
    all.insert(all.end(), m.via.begin(), m.via.end());
    all.push_back(m.insertion);
    for (Side side : {Side::Right, Side::Left}) {
      for (const Landmark& l : all) {
        Vec3 p;
        std::string error;
        EXPECT_TRUE(bones.locate(l, side, p, error)) << m.name << ": " << error;
      }
    }
  }
}

// ---- landmarks ------------------------------------------------------------------------------

TEST(BoneLandmark, SnapsToTheBoxCornerOnEachSide) {
  // A right and a left "humerus" as boxes; lateral 1, up 1, front 1 is the lateral, superior,
  // anterior corner: +x on the right, −x on the left, −z in front.
  const std::vector<Structure> s = {box_bone("right humerus", {0.10f, 1.0f, -0.02f}, {0.14f, 1.3f, 0.02f}),
                                    box_bone("left humerus", {-0.14f, 1.0f, -0.02f}, {-0.10f, 1.3f, 0.02f})};
  const BoneIndex bones(s);
  Vec3 p;
  std::string error;
  ASSERT_TRUE(bones.locate({"humerus", 1.0, 1.0, 1.0}, Side::Right, p, error));
  EXPECT_TRUE(p.isApprox(Vec3(0.14, 1.3, -0.02), 1e-6)) << p.transpose();
  ASSERT_TRUE(bones.locate({"humerus", 1.0, 1.0, 1.0}, Side::Left, p, error));
  EXPECT_TRUE(p.isApprox(Vec3(-0.14, 1.3, -0.02), 1e-6)) << p.transpose();
  ASSERT_TRUE(bones.locate({"humerus", 0.0, 0.0, 0.0}, Side::Right, p, error));
  EXPECT_TRUE(p.isApprox(Vec3(0.10, 1.0, 0.02), 1e-6)) << p.transpose();
}

TEST(BoneLandmark, AMidlineBoneServesBothSides) {
  const std::vector<Structure> s = {box_bone("sacrum", {-0.05f, 0.9f, 0.0f}, {0.05f, 1.0f, 0.06f})};
  const BoneIndex bones(s);
  Vec3 r, l;
  std::string error;
  ASSERT_TRUE(bones.locate({"sacrum", 1.0, 0.0, 1.0}, Side::Right, r, error));
  ASSERT_TRUE(bones.locate({"sacrum", 1.0, 0.0, 1.0}, Side::Left, l, error));
  EXPECT_TRUE(r.isApprox(Vec3(0.05, 0.9, 0.0), 1e-6)) << r.transpose();
  EXPECT_TRUE(l.isApprox(Vec3(-0.05, 0.9, 0.0), 1e-6)) << l.transpose();
}

TEST(BoneLandmark, AMissingBoneNamesTheBoneAndSide) {
  const BoneIndex bones(std::vector<Structure>{box_bone("right humerus", {0, 0, 0}, {1, 1, 1})});
  Vec3 p;
  std::string error;
  EXPECT_FALSE(bones.locate({"femur", 0.5, 0.5, 0.5}, Side::Left, p, error));
  EXPECT_NE(error.find("\"femur\""), std::string::npos) << error;
  EXPECT_NE(error.find("left"), std::string::npos) << error;
}

TEST(MuscleShape, AMissingBoneNamesTheMuscleAndTheAttachment) {
  const BoneIndex bones(std::vector<Structure>{box_bone("right humerus", {0, 0, 0}, {0.04f, 0.3f, 0.04f})});
  const MuscleSpec spec{"test muscle", "FMA1", "FMA2", detail::muscles::Architecture::Fusiform, JointId::ElbowRight,
                        {{"humerus", 0.5, 1.0, 0.5}}, {}, {"radius", 0.5, 0.0, 0.5}, 0.008, 1.2, 0.1, 0.1, "o", "i"};
  Shape shape;
  double half = 0;
  std::string error;
  EXPECT_FALSE(detail::muscles::muscle_shape(spec, Side::Right, bones, 1.0, 1.0, shape, half, error));
  EXPECT_NE(error.find("test muscle insertion"), std::string::npos) << error;
  EXPECT_NE(error.find("\"radius\""), std::string::npos) << error;
}

/// A bone as points on the faces of a box, 5 mm apart (the landmarks and the clearance work on
/// mesh vertices).
Structure dense_box_bone(const std::string& name, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Structure s;
  s.name = name;
  s.system = System::Bone;
  const float step = 0.005f;
  for (float x = lo.x(); x <= hi.x() + 1e-6f; x += step) {
    for (float y = lo.y(); y <= hi.y() + 1e-6f; y += step) {
      for (float z = lo.z(); z <= hi.z() + 1e-6f; z += step) {
        const bool face = std::abs(x - lo.x()) < 1e-6f || std::abs(x - hi.x()) < 1e-6f || std::abs(y - lo.y()) < 1e-6f ||
                          std::abs(y - hi.y()) < 1e-6f || std::abs(z - lo.z()) < 1e-6f || std::abs(z - hi.z()) < 1e-6f;
        if (face) s.mesh.positions.emplace_back(x, y, z);
      }
    }
  }
  return s;
}

TEST(MuscleShape, ABellyRunsFromOriginToInsertionOnTheBonesNotThroughThem) {
  // Two bones 2 cm apart along y; the muscle runs down their front faces (z = 0, anterior −z)
  // from the top of the upper one to the bottom of the lower one.
  const std::vector<Structure> s = {dense_box_bone("right humerus", {0.0f, 0.3f, 0.0f}, {0.03f, 0.6f, 0.03f}),
                                    dense_box_bone("right radius", {0.0f, 0.0f, 0.0f}, {0.03f, 0.28f, 0.03f})};
  const BoneIndex bones(s);
  const MuscleSpec spec{"test muscle", "FMA1", "FMA2", detail::muscles::Architecture::Fusiform, JointId::ElbowRight,
                        {{"humerus", 0.5, 1.0, 1.0}}, {}, {"radius", 0.5, 0.0, 1.0}, 0.01, 1.0, 0.1, 0.1, "o", "i"};
  Shape shape;
  double half = 0;
  std::string error;
  ASSERT_TRUE(detail::muscles::muscle_shape(spec, Side::Right, bones, 1.0, 1.0, shape, half, error)) << error;
  EXPECT_NEAR(half, 0.01, 1e-12);
  EXPECT_GT(shape->box.sizes().y(), 0.55) << "origin to insertion";
  // The fullest section, midway (y = 0.3), lies in front of the bones, 1 cm thick from z ≈ 0.
  EXPECT_LT(shape->eval(Vec3(0.015, 0.3, -0.011)), 0.0) << "the belly's middle";
  EXPECT_LT(shape->eval(Vec3(0.015, 0.3, -0.002)), 0.0) << "the belly's deep side, on the bone";
  EXPECT_GT(shape->eval(Vec3(0.015, 0.3, -0.03)), 0.0) << "no thicker than its table value";
  // Not inside the bones.
  EXPECT_GT(shape->eval(Vec3(0.015, 0.45, 0.015)), 0.0);
  EXPECT_GT(shape->eval(Vec3(0.015, 0.15, 0.015)), 0.0);
  // The tendons are thinner than the belly.
  EXPECT_GT(shape->eval(Vec3(0.015, 0.58, -0.011)), 0.0) << "tendon at the origin";
}

// ---- the generated musculature ----------------------------------------------------------------

TEST(GeneratedMuscles, AtLeast150NamedMusclesWithFmaIds) {
  const auto muscles = muscles_of(standard_muscles());
  EXPECT_GE(muscles.size(), 150u);
  std::set<std::string> names;
  std::set<std::pair<Side, std::string>> ids;
  for (const Structure* s : muscles) {
    EXPECT_TRUE(names.insert(s->name).second) << s->name << " twice";
    EXPECT_EQ(s->fma_id.rfind("FMA", 0), 0u) << s->name << ": \"" << s->fma_id << "\"";
    // One FMA concept per muscle and side (the unsided concept serves both sides where the
    // BodyParts3D table has no sided one).
    EXPECT_TRUE(ids.insert({s->side, s->fma_id}).second) << s->name << ": " << s->fma_id << " used twice";
    EXPECT_FALSE(s->mesh.triangles.empty()) << s->name;
  }
  // Each region the issue names has muscles.
  for (const char* name : {"right flexor carpi radialis", "left abductor pollicis brevis", "right abductor hallucis",
                           "left scalenus anterior", "right masseter", "left splenius capitis", "right piriformis"}) {
    EXPECT_TRUE(names.count(name)) << name;
  }
}

TEST(GeneratedMuscles, BuiltFromTheirBonesWhenTheBonesAreNotSelected) {
  GenerateOptions o;
  o.detail = Detail::Light;
  o.systems = {false, false, true, false};
  o.rig = false;
  auto only = generate_anatomy(BodyParameters{}, o);
  ASSERT_TRUE(static_cast<bool>(only)) << only.error().message;
  for (const Structure& s : only->structures) EXPECT_EQ(s.system, System::Muscle) << s.name;
  EXPECT_GE(only->find("right flexor carpi radialis"), 0);
  EXPECT_GE(only->find("left temporalis"), 0);
}

TEST(GeneratedMuscles, EachEndSitsOnItsBone) {
  // The insertion end of a few long muscles lies within a couple of centimetres of its bone.
  const AnatomyModel& m = standard_muscles();
  const BoneIndex bones(m.structures);
  for (const MuscleSpec& spec : detail::muscles::attachment_table()) {
    const int i = m.find(std::string("right ") + spec.name);
    ASSERT_GE(i, 0) << spec.name;
    Vec3 ins;
    std::string error;
    ASSERT_TRUE(bones.locate(spec.insertion, Side::Right, ins, error));
    double nearest = 1e9;
    for (const auto& p : m.structures[i].mesh.positions) nearest = std::min(nearest, (p.cast<double>() - ins).norm());
    EXPECT_LT(nearest, 0.02) << spec.name << ": nearest vertex to the insertion";
  }
}

}  // namespace
}  // namespace anatomirror::anatomy

namespace anatomirror::anatomy {
namespace {

/// The muscle rows of the comparison with BodyParts3D: matched, in place (centroid ≤ 2 cm,
/// length and all three extents within 15 %), median centroid offset and |length diff|.
struct MuscleFigures {
  int matched = 0, in_place = 0;
  double median_offset_m = 0, median_length_pct = 0;
};

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

MuscleFigures muscle_figures(const Comparison& c) {
  MuscleFigures f;
  std::vector<double> offsets, lengths;
  for (const StructureComparison& r : c.rows) {
    if (r.system != System::Muscle) continue;
    ++f.matched;
    offsets.push_back(r.centroid_offset_m);
    lengths.push_back(std::abs(r.length_diff_pct));
    const bool in_place = r.centroid_offset_m <= 0.02 && std::abs(r.length_diff_pct) <= 15.0 &&
                          r.extents_diff_pct.cwiseAbs().maxCoeff() <= 15.0;
    if (in_place) ++f.in_place;
    std::printf("  %-40s offset %.3f m  length %+6.1f %%  extents %+4.0f %+4.0f %+4.0f %s\n", r.name.c_str(),
                r.centroid_offset_m, r.length_diff_pct, r.extents_diff_pct[0], r.extents_diff_pct[1],
                r.extents_diff_pct[2], in_place ? "in place" : "");
  }
  f.median_offset_m = median_of(offsets);
  f.median_length_pct = median_of(lengths);
  return f;
}

TEST(GeneratedMusclesOnRealData, AgainstBodyParts3D) {
  const auto dir = test::shared_data() / "bodyparts3d";
  ANATOMIRROR_REQUIRE_DATA(dir / "parts.csv");
  GenerateOptions o;
  o.systems = {false, true, true, false};
  o.rig = false;
  auto gen = generate_anatomy(BodyParameters{}, o);
  ASSERT_TRUE(static_cast<bool>(gen)) << gen.error().message;
  Bp3dImportOptions io;
  io.fill_missing = false;
  io.rig = false;
  auto ref = import_bodyparts3d(dir.string(), *gen, io);
  ASSERT_TRUE(static_cast<bool>(ref)) << ref.error().message;
  const MuscleFigures f = muscle_figures(compare_models(*gen, *ref));
  std::printf("muscles matched %d, in place %d, median centroid offset %.4f m, median |length diff| %.2f %%\n",
              f.matched, f.in_place, f.median_offset_m, f.median_length_pct);
  // Measured before the attachment table (issue 24): 43 matched, none in place, median offset
  // 4.05 cm, median length difference 14.0 %. The figures may not get worse.
  EXPECT_GE(f.matched, 43);
  EXPECT_GE(f.in_place, 0);
  EXPECT_LE(f.median_offset_m, 0.0406);
  EXPECT_LE(f.median_length_pct, 14.1);
}

}  // namespace
}  // namespace anatomirror::anatomy
