// Mapping files, generic mesh import, and BodyParts3D onto a generated skeleton.
#include "anatomirror/anatomy/import.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <chrono>
#include <fstream>

#include "anatomirror/anatomy/compare.hpp"
#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "support/data.hpp"

namespace anatomirror::anatomy {
namespace {

using core::JointId;

// A skeleton-only reference: skeleton_for(body) in the rest pose, feet on the floor.
AnatomyModel reference(double stature = 1.75) {
  AnatomyModel m;
  m.stature_m = stature;
  m.skeleton = skeleton_for(BodyParameters{Sex::Male, stature});
  m.joints_A = track::forward_kinematics(m.bind_pose, m.skeleton);
  const double foot = std::min(m.joints_A[core::index(JointId::FootLeft)].y(), m.joints_A[core::index(JointId::FootRight)].y());
  m.bind_pose.p_root.y() = 0.014 * stature - foot;
  m.joints_A = track::forward_kinematics(m.bind_pose, m.skeleton);
  return m;
}

std::string write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

// A closed box as an ASCII STL, in millimetres.
std::string box_stl(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Eigen::Vector3f c[8];
  for (int i = 0; i < 8; ++i) c[i] = {i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z()};
  const int t[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  std::string s = "solid box\n";
  for (const auto& f : t) {
    s += "facet normal 0 0 0\nouter loop\n";
    for (int k : f) s += "vertex " + std::to_string(c[k].x()) + " " + std::to_string(c[k].y()) + " " + std::to_string(c[k].z()) + "\n";
    s += "endloop\nendfacet\n";
  }
  return s + "endsolid box\n";
}

TEST(Mapping, ParsesTheDocumentedFormat) {
  auto m = parse_mapping(R"({ "units_to_m": 0.001, "up": "z", "front": "-y", "offset_m": [0, 0.1, 0],
    "structures": [ {"match": "FJ3365", "name": "right femur", "system": "bone", "side": "right",
                     "region": "right_leg", "segment": "HipRight", "fma_id": "FMA24474"},
                    {"match": "*muscle*", "system": "muscle", "rigid": false}, {"match": "junk*", "skip": true} ] })");
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->units_to_m, 0.001);
  ASSERT_EQ(m->structures.size(), 3u);
  EXPECT_EQ(m->structures[0].segment, JointId::HipRight);
  EXPECT_EQ(m->structures[0].region, Region::RightLeg);
  EXPECT_EQ(m->structures[1].rigid, false);
  EXPECT_TRUE(m->structures[2].skip);
}

TEST(Mapping, ErrorsNameTheEntryAndValue) {
  struct Case {
    const char* json;
    std::vector<const char*> expect;
  };
  for (const Case& c : std::vector<Case>{
           {R"({"structures": [{"match": "a", "system": "cartilage"}]})", {"structures[0]", "match 'a'", "cartilage"}},
           {R"({"structures": [{"match": "a"}, {"match": "b", "region": "tail"}]})", {"structures[1]", "tail"}},
           {R"({"structures": [{"match": "a", "segment": "Elbow"}]})", {"structures[0]", "Elbow", "segment"}},
           {R"({"structures": [{"match": "a", "side": "up"}]})", {"side", "up"}},
           {R"({"structures": [{"name": "a"}]})", {"structures[0]", "match"}},
           {R"({"structures": [{"match": "a", "colour": "red"}]})", {"colour"}},
           {R"({"units_to_m": -1})", {"units_to_m", "-1"}},
           {R"({"up": "z", "front": "z"})", {"perpendicular"}},
           {R"({"unmatched": "maybe"})", {"maybe"}},
           {R"({"structures": [ )", {"not valid JSON"}},
       }) {
    auto r = parse_mapping(c.json, "map.json");
    ASSERT_FALSE(r.ok()) << c.json;
    EXPECT_NE(r.error().message.find("map.json"), std::string::npos) << r.error().message;
    for (const char* e : c.expect) EXPECT_NE(r.error().message.find(e), std::string::npos) << r.error().message;
  }
  EXPECT_FALSE(read_mapping("/no/such/map.json").ok());
}

TEST(Glob, Wildcards) {
  EXPECT_TRUE(glob_match("*femur*", "Right_FEMUR_v2"));
  EXPECT_TRUE(glob_match("FJ33??", "fj3365"));
  EXPECT_FALSE(glob_match("FJ33??", "FJ336"));
  EXPECT_TRUE(glob_match("*", ""));
  EXPECT_FALSE(glob_match("a*b", "acbd"));
}

TEST(Classify, BonesMusclesOrgansByName) {
  auto seg = [](const char* n) { return classify_structure(n).segment; };
  EXPECT_EQ(seg("right femur"), JointId::HipRight);
  EXPECT_EQ(seg("left patella"), JointId::KneeLeft);
  EXPECT_EQ(seg("right tibialis anterior"), JointId::KneeRight);
  EXPECT_EQ(seg("distal phalanx of left thumb"), JointId::HandLeft);
  EXPECT_EQ(seg("distal phalanx of left big toe"), JointId::AnkleLeft);
  EXPECT_EQ(seg("right capitate"), JointId::WristRight);
  EXPECT_EQ(seg("long head of left biceps femoris"), JointId::HipLeft);
  EXPECT_EQ(seg("long head of left biceps brachii"), JointId::ShoulderLeft);
  EXPECT_EQ(seg("fifth cervical vertebra"), JointId::Neck);
  EXPECT_EQ(seg("ninth thoracic vertebra"), JointId::SpineMid);
  EXPECT_EQ(seg("second lumbar vertebra"), JointId::SpineBase);
  EXPECT_EQ(seg("left seventh rib"), JointId::SpineMid);
  EXPECT_EQ(seg("right scapula"), JointId::SpineShoulder);
  EXPECT_EQ(seg("mandible"), JointId::Neck);
  EXPECT_EQ(seg("cerebellum"), JointId::Neck);
  EXPECT_EQ(classify_structure("stomach").system, System::Organ);
  EXPECT_FALSE(seg("stomach").has_value());
  EXPECT_EQ(classify_structure("skin").system, System::Skin);
  EXPECT_EQ(classify_structure("acromial part of right deltoid").side, Side::Right);
  EXPECT_FALSE(classify_structure("thing42").system.has_value());
}

TEST(ImportMeshes, UnitsAxesRulesAndErrors) {
  const auto dir = test::scratch_dir("meshes");
  // Millimetres, z up, facing −y (BodyParts3D-like): a "bone" at the subject's right thigh.
  const std::string a = write_text(dir / "part_a.stl", box_stl({-150, -100, 400}, {-50, -40, 800}));
  const std::string b = write_text(dir / "organ_b.stl", box_stl({-50, -150, 1000}, {50, -50, 1100}));
  const std::string junk = write_text(dir / "junk.stl", box_stl({0, 0, 0}, {1, 1, 1}));
  const std::string map = write_text(dir / "map.json", R"({ "units_to_m": 0.001, "up": "z", "front": "-y",
      "structures": [ {"match": "part_a", "name": "right femur"},
                      {"match": "organ_*", "name": "stomach", "system": "organ", "segment": "SpineMid", "rigid": false},
                      {"match": "junk", "skip": true} ] })");
  auto mapping = read_mapping(map);
  ASSERT_TRUE(mapping.ok()) << mapping.error().message;
  const AnatomyModel ref = reference();
  auto m = import_meshes({dir.string()}, *mapping, ref);
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->structures.size(), 2u);
  const Structure& femur = m->structures[m->find("right femur")];
  EXPECT_EQ(femur.system, System::Bone);
  EXPECT_EQ(femur.segment, JointId::HipRight);
  EXPECT_EQ(femur.region, Region::RightLeg);
  EXPECT_TRUE(femur.rigid);
  const Eigen::AlignedBox3f box = femur.mesh.bounds();
  EXPECT_NEAR(box.min().x(), 0.05f, 1e-5f);  // x_A = −x: the right side is +x in A
  EXPECT_NEAR(box.max().y(), 0.80f, 1e-5f);  // y_A = z
  EXPECT_NEAR(box.min().z(), -0.10f, 1e-5f); // z_A = y
  const Structure& stomach = m->structures[m->find("stomach")];
  EXPECT_EQ(stomach.segment, JointId::SpineMid);
  EXPECT_FALSE(stomach.rigid);
  EXPECT_TRUE(m->validate().ok()) << m->validate().error().message;

  // A rule that matches nothing names itself.
  ImportMapping extra = *mapping;
  StructureRule humerus;
  humerus.match = "*humerus*";
  extra.structures.push_back(humerus);
  auto r = import_meshes({dir.string()}, extra, ref);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("*humerus*"), std::string::npos) << r.error().message;
  // Unmatched pieces are an error when asked.
  ImportMapping strict = *mapping;
  strict.structures.pop_back();
  strict.unmatched = Unmatched::Error;
  r = import_meshes({a, b, junk}, strict, ref);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("junk"), std::string::npos) << r.error().message;
  // A piece whose name says nothing and no rule gives a system.
  const std::string odd = write_text(dir / "thing42.stl", box_stl({0, 0, 0}, {10, 10, 10}));
  r = import_meshes({odd}, ImportMapping{}, ref);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("thing42"), std::string::npos) << r.error().message;
  EXPECT_FALSE(import_meshes({(dir / "absent.obj").string()}, *mapping, ref).ok());
}

class BodyParts3D : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto dir = test::shared_data() / "bodyparts3d";
    if (!std::filesystem::exists(dir / "parts.csv")) return;
    ref_ = new AnatomyModel(reference(1.75));
    report_ = new Bp3dImportReport;
    const auto t0 = std::chrono::steady_clock::now();
    auto m = import_bodyparts3d(dir.string(), *ref_, {}, report_);
    seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (m.ok()) model_ = new AnatomyModel(std::move(*m));
    else error_ = m.error().message;
  }
  static void TearDownTestSuite() {
    delete model_;
    delete ref_;
    delete report_;
    model_ = ref_ = nullptr;
    report_ = nullptr;
  }
  void SetUp() override {
    ANATOMIRROR_REQUIRE_DATA(test::shared_data() / "bodyparts3d" / "parts.csv");
    ASSERT_NE(model_, nullptr) << error_;
  }
  static inline AnatomyModel* model_ = nullptr;
  static inline AnatomyModel* ref_ = nullptr;
  static inline Bp3dImportReport* report_ = nullptr;
  static inline std::string error_;
  static inline double seconds_ = 0;
};

TEST_F(BodyParts3D, ReadsEveryPartInPlausibleUnits) {
  EXPECT_EQ(report_->parts_read, 427);
  EXPECT_GT(report_->structures, 300);
  EXPECT_NEAR(report_->stature_m, 1.71, 0.05);  // its own height before scaling (README bounds)
  EXPECT_NEAR(report_->scale, 1.75 / report_->stature_m, 0.08);
  const int femur = model_->find("right femur");
  ASSERT_GE(femur, 0);
  const ShapeStats s = shape_stats(model_->structures[femur].mesh);
  EXPECT_GT(s.length_m, 0.40);
  EXPECT_LT(s.length_m, 0.50);
  EXPECT_LT(seconds_, 20.0);
  std::printf("BodyParts3D import: %.1f s, scale %.4f, fit rms %.3f m, femur %.3f m\n", seconds_, report_->scale,
              report_->fit_rms_m, s.length_m);
}

TEST_F(BodyParts3D, RightIsPlusXAndUpIsPlusY) {
  for (const char* name : {"right femur", "right humerus", "right kidney", "right calcaneus"}) {
    const int i = model_->find(name);
    ASSERT_GE(i, 0) << name;
    EXPECT_GT(shape_stats(model_->structures[i].mesh).centroid_A.x(), 0.03) << name;
    EXPECT_EQ(model_->structures[i].side, Side::Right);
  }
  EXPECT_LT(shape_stats(model_->structures[model_->find("left femur")].mesh).centroid_A.x(), -0.03);
  // Skull above the sacrum, the face (nasal bones) in front (−z) of the occipital.
  EXPECT_GT(shape_stats(model_->structures[model_->find("frontal bone")].mesh).centroid_A.y(),
            shape_stats(model_->structures[model_->find("sacrum")].mesh).centroid_A.y() + 0.5);
  EXPECT_LT(shape_stats(model_->structures[model_->find("right nasal bone")].mesh).centroid_A.z(),
            shape_stats(model_->structures[model_->find("occipital bone")].mesh).centroid_A.z() - 0.1);
  // The rotation of the fit stays near the identity: the axes were right before it.
  EXPECT_GT(Eigen::AngleAxisd(report_->R).angle(), -1.0);
  EXPECT_LT(Eigen::AngleAxisd(report_->R).angle(), 0.1);
}

TEST_F(BodyParts3D, JointCentresLandOnTheSkeleton) {
  for (JointId j : report_->fit_joints) {
    const double d = (report_->joint_centres_A[core::index(j)] - ref_->joints_A[core::index(j)]).norm();
    EXPECT_LT(d, 0.05) << core::joint_name(j);
    std::printf("  %-14s %.3f m\n", std::string(core::joint_name(j)).c_str(), d);
  }
  EXPECT_EQ(report_->fit_joints.size(), 8u);
  EXPECT_LT(report_->fit_rms_m, 0.04);
  // Not in the fit: BodyParts3D's arms hang where the generated bind pose abducts them. Each arm
  // is turned into that pose (upper arm about the shoulder, forearm about the elbow), so its
  // elbow and wrist land on the generated ones as near as the shoulder does, each along its
  // bone, and the forearm's bones about the joint they are rigged to.
  EXPECT_EQ(report_->arms_reposed.size(), 2u);
  for (JointId j : {JointId::ElbowLeft, JointId::ElbowRight, JointId::WristLeft, JointId::WristRight}) {
    ASSERT_TRUE(report_->estimated[core::index(j)]);
    const double d = (report_->joint_centres_A[core::index(j)] - ref_->joints_A[core::index(j)]).norm();
    EXPECT_LT(d, 0.06) << core::joint_name(j);
    std::printf("  %-14s %.3f m (turned into the bind pose)\n", std::string(core::joint_name(j)).c_str(), d);
  }
  const std::pair<const char*, std::pair<JointId, JointId>> forearm[] = {
      {"right radius", {JointId::ElbowRight, JointId::WristRight}}, {"left ulna", {JointId::ElbowLeft, JointId::WristLeft}}};
  for (const auto& [name, link] : forearm) {
    const int i = model_->find(name);
    ASSERT_GE(i, 0) << name;
    const Eigen::Vector3d c = shape_stats(model_->structures[i].mesh).centroid_A;
    const Eigen::Vector3d a = ref_->joints_A[core::index(link.first)], b = ref_->joints_A[core::index(link.second)];
    const double t = std::clamp((c - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    EXPECT_LT((a + t * (b - a) - c).norm(), 0.03) << name << ": its centroid off the generated forearm";
  }
}

TEST_F(BodyParts3D, SegmentsRegionsAndRigging) {
  auto seg = [this](const char* n) { return model_->structures[model_->find(n)].segment; };
  EXPECT_EQ(seg("right tibia"), JointId::KneeRight);
  EXPECT_EQ(seg("left humerus"), JointId::ShoulderLeft);
  EXPECT_EQ(seg("sacrum"), JointId::SpineBase);
  EXPECT_EQ(model_->structures[model_->find("right femur")].region, Region::RightLeg);
  const Structure& liver = model_->structures[model_->find("hepatovenous segment ii")];
  EXPECT_EQ(liver.region, Region::HeadTorso);
  EXPECT_TRUE(model_->validate().ok()) << model_->validate().error().message;
}

TEST_F(BodyParts3D, ComparesAgainstItself) {
  // The comparison runs on real meshes; a model against itself differs by nothing.
  const Comparison c = compare_models(*model_, *model_);
  EXPECT_EQ(c.summary.structures, report_->structures);
  EXPECT_EQ(c.summary.bones_length_within_10, c.summary.bones);
  EXPECT_FALSE(c.rows.empty());
}

TEST_F(BodyParts3D, MissingFolderIsAnError) {
  auto r = import_bodyparts3d("/no/such/bp3d", *ref_);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("parts.csv"), std::string::npos);
}

}  // namespace
}  // namespace anatomirror::anatomy
