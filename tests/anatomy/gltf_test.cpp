// glTF export/import: exact round trip, the structure Blender needs, and errors on bad files.
#include "anatomirror/anatomy/gltf.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/mesh_io.hpp"
#include "anatomirror/core/rotation.hpp"
#include "support/data.hpp"

namespace anatomirror::anatomy {
namespace {

using core::JointId;
using json = nlohmann::json;

Mesh box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  }
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  m.compute_normals();
  return m;
}

// A small hand-made model: a posed skeleton (non-trivial bind rotations), one rigid bone, one
// blended muscle, one unrigged skin without normals.
AnatomyModel small_model() {
  AnatomyModel m;
  m.sex = Sex::Female;
  m.stature_m = 1.6312345678901234;
  m.source = "unit test";
  m.skeleton = skeleton_for(BodyParameters{Sex::Female, 1.63});
  m.skeleton.frames_used = 3;
  m.bind_pose.p_root = Eigen::Vector3d(0.01, 0.87, -0.02);
  m.bind_pose.q_local[core::index(JointId::ShoulderRight)] = Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()));
  m.bind_pose.q_local[core::index(JointId::ElbowLeft)] = Eigen::Quaterniond(Eigen::AngleAxisd(-0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  m.bind_pose.q_local[core::index(JointId::SpineBase)] = Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()));
  for (JointId j : core::topological_order()) {
    const auto p = core::parent(j);
    m.bind_pose.q_world[core::index(j)] =
        p ? m.bind_pose.q_world[core::index(*p)] * m.bind_pose.q_local[core::index(j)] : m.bind_pose.q_local[core::index(j)];
  }
  m.bind_pose.angles[5] = {1.5, -2.25, 3.125};
  m.bind_pose.violations = 1;
  m.joints_A = track::forward_kinematics(m.bind_pose, m.skeleton);

  Structure bone;
  bone.name = "right femur";
  bone.fma_id = "FMA24474";
  bone.system = System::Bone;
  bone.side = Side::Right;
  bone.region = Region::RightLeg;
  bone.segment = JointId::HipRight;
  bone.mesh = box({0.05f, 0.5f, -0.03f}, {0.12f, 0.9f, 0.03f});
  bone.weights.assign(bone.mesh.positions.size(), VertexWeights{{core::index(JointId::HipRight), 0, 0, 0}, {1, 0, 0, 0}});
  Structure muscle;
  muscle.name = "right rectus femoris";
  muscle.system = System::Muscle;
  muscle.side = Side::Right;
  muscle.region = Region::RightLeg;
  muscle.segment = JointId::HipRight;
  muscle.rigid = false;
  muscle.mesh = box({0.04f, 0.45f, -0.08f}, {0.13f, 0.85f, -0.02f});
  for (std::size_t i = 0; i < muscle.mesh.positions.size(); ++i) {
    const float a = 0.1f + 0.1f * static_cast<float>(i);
    muscle.weights.push_back(VertexWeights{{core::index(JointId::HipRight), core::index(JointId::KneeRight), 0, 0}, {1 - a, a, 0, 0}});
  }
  Structure skin;
  skin.name = "skin";
  skin.system = System::Skin;
  skin.segment = JointId::SpineMid;
  skin.rigid = false;
  skin.mesh = box({-0.2f, 0.0f, -0.15f}, {0.2f, 1.6f, 0.15f});
  skin.mesh.normals.clear();
  skin.vertex_region = {0, 1, 2, 3, 4, 0, 1, 2};
  m.structures = {bone, muscle, skin};
  return m;
}

void expect_same(const AnatomyModel& a, const AnatomyModel& b) {
  EXPECT_EQ(a.sex, b.sex);
  EXPECT_EQ(a.stature_m, b.stature_m);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.skeleton.frames_used, b.skeleton.frames_used);
  for (int j = 0; j < core::kJointCount; ++j) {
    EXPECT_EQ(a.skeleton.length_m[j], b.skeleton.length_m[j]) << j;
    EXPECT_EQ(a.skeleton.rest_dir[j], b.skeleton.rest_dir[j]) << j;
    EXPECT_EQ(a.bind_pose.q_local[j].coeffs(), b.bind_pose.q_local[j].coeffs()) << j;
    EXPECT_EQ(a.bind_pose.q_world[j].coeffs(), b.bind_pose.q_world[j].coeffs()) << j;
    EXPECT_EQ(a.bind_pose.angles[j].twist_deg, b.bind_pose.angles[j].twist_deg) << j;
    EXPECT_EQ(a.joints_A[j], b.joints_A[j]) << j;
  }
  EXPECT_EQ(a.bind_pose.p_root, b.bind_pose.p_root);
  EXPECT_EQ(a.bind_pose.violations, b.bind_pose.violations);
  ASSERT_EQ(a.structures.size(), b.structures.size());
  for (std::size_t i = 0; i < a.structures.size(); ++i) {
    const Structure& s = a.structures[i];
    const Structure& t = b.structures[i];
    SCOPED_TRACE(s.name);
    EXPECT_EQ(s.name, t.name);
    EXPECT_EQ(s.fma_id, t.fma_id);
    EXPECT_EQ(s.system, t.system);
    EXPECT_EQ(s.side, t.side);
    EXPECT_EQ(s.region, t.region);
    EXPECT_EQ(s.segment, t.segment);
    EXPECT_EQ(s.rigid, t.rigid);
    EXPECT_EQ(s.mesh.positions, t.mesh.positions);  // floats stored as floats: exact
    EXPECT_EQ(s.mesh.normals, t.mesh.normals);
    EXPECT_EQ(s.mesh.triangles, t.mesh.triangles);
    EXPECT_EQ(s.vertex_region, t.vertex_region);
    ASSERT_EQ(s.weights.size(), t.weights.size());
    for (std::size_t v = 0; v < s.weights.size(); ++v) {
      EXPECT_EQ(s.weights[v].joint, t.weights[v].joint);
      EXPECT_EQ(s.weights[v].weight, t.weights[v].weight);
    }
  }
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json glb_json(const std::string& path) {
  const std::string data = slurp(path);
  std::uint32_t len = 0;
  std::memcpy(&len, data.data() + 12, 4);
  return json::parse(data.substr(20, len));
}

TEST(Gltf, GlbRoundTripIsExact) {
  const AnatomyModel m = small_model();
  const std::string path = (test::scratch_dir("gltf") / "model.glb").string();
  ASSERT_TRUE(write_gltf(m, path).ok());
  auto back = read_gltf(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  expect_same(m, *back);
}

TEST(Gltf, EmbeddedGltfRoundTripIsExact) {
  const AnatomyModel m = small_model();
  const std::string path = (test::scratch_dir("gltf") / "model.gltf").string();
  ASSERT_TRUE(write_gltf(m, path).ok());
  auto back = read_gltf(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  expect_same(m, *back);
}

// What a glTF viewer (Blender's importer) relies on.
TEST(Gltf, FileFollowsTheSpec) {
  const AnatomyModel m = small_model();
  const std::string path = (test::scratch_dir("gltf") / "model.glb").string();
  ASSERT_TRUE(write_gltf(m, path).ok());
  const std::string data = slurp(path);
  ASSERT_GE(data.size(), 20u);
  EXPECT_EQ(data.substr(0, 4), "glTF");
  std::uint32_t total = 0, json_len = 0;
  std::memcpy(&total, data.data() + 8, 4);
  std::memcpy(&json_len, data.data() + 12, 4);
  EXPECT_EQ(total, data.size());
  EXPECT_EQ(json_len % 4, 0u);
  const json doc = glb_json(path);
  EXPECT_EQ(doc["asset"]["version"], "2.0");
  for (const auto& v : doc["bufferViews"]) EXPECT_EQ(v["byteOffset"].get<int>() % 4, 0);
  for (const auto& mesh : doc["meshes"]) {
    const auto& prim = mesh["primitives"][0];
    const auto& pos = doc["accessors"][prim["attributes"]["POSITION"].get<int>()];
    EXPECT_TRUE(pos.contains("min") && pos.contains("max")) << mesh["name"];
    EXPECT_EQ(doc["bufferViews"][pos["bufferView"].get<int>()]["target"], 34962);
    EXPECT_EQ(doc["bufferViews"][doc["accessors"][prim["indices"].get<int>()]["bufferView"].get<int>()]["target"], 34963);
    EXPECT_EQ(doc["accessors"][prim["attributes"]["JOINTS_0"].get<int>()]["componentType"], 5121);
    EXPECT_EQ(doc["accessors"][prim["attributes"]["WEIGHTS_0"].get<int>()]["componentType"], 5126);
  }
  const auto& skin = doc["skins"][0];
  ASSERT_EQ(skin["joints"].size(), 25u);
  EXPECT_FALSE(doc["bufferViews"][doc["accessors"][skin["inverseBindMatrices"].get<int>()]["bufferView"].get<int>()].contains("target"));
  EXPECT_EQ(doc["nodes"][0]["name"], "A_to_gltf");
  for (int j = 0; j < 25; ++j) {
    EXPECT_EQ(doc["nodes"][skin["joints"][j].get<int>()]["name"], std::string(core::joint_name(core::joint_at(j))));
  }
  // Joint world transforms times the inverse bind matrices give the root rotation (the bind pose
  // reproduces the mesh): check through the node hierarchy.
  std::vector<Eigen::Isometry3d> world(doc["nodes"].size(), Eigen::Isometry3d::Identity());
  std::function<void(int, const Eigen::Isometry3d&)> walk = [&](int n, const Eigen::Isometry3d& parent) {
    const auto& node = doc["nodes"][n];
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    if (node.contains("translation")) X.translation() = Eigen::Vector3d(node["translation"][0], node["translation"][1], node["translation"][2]);
    if (node.contains("rotation")) {
      X.linear() = Eigen::Quaterniond(node["rotation"][3], node["rotation"][0], node["rotation"][1], node["rotation"][2]).toRotationMatrix();
    }
    world[n] = parent * X;
    if (node.contains("children"))
      for (const auto& c : node["children"]) walk(c.get<int>(), world[n]);
  };
  walk(0, Eigen::Isometry3d::Identity());
  for (int j = 0; j < 25; ++j) {
    const Eigen::Isometry3d skinning = world[skin["joints"][j].get<int>()] * bind_frame(m, core::joint_at(j)).inverse();
    EXPECT_TRUE(skinning.matrix().isApprox(world[0].matrix(), 1e-9)) << core::joint_name(core::joint_at(j));
  }
  EXPECT_TRUE(world[0].linear().isApprox(Eigen::Vector3d(-1, 1, -1).asDiagonal().toDenseMatrix(), 1e-12));
}

TEST(Gltf, MeshReaderSeesTheGltfFrame) {
  const AnatomyModel m = small_model();
  const std::string path = (test::scratch_dir("gltf") / "model.glb").string();
  ASSERT_TRUE(write_gltf(m, path).ok());
  auto pieces = read_gltf_meshes(path);
  ASSERT_TRUE(pieces.ok()) << pieces.error().message;
  ASSERT_EQ(pieces->size(), 3u);
  EXPECT_EQ((*pieces)[0].name, "right femur");
  const Eigen::Vector3f p_A = m.structures[0].mesh.positions[7];
  const Eigen::Vector3f p_gltf = (*pieces)[0].mesh.positions[7];
  EXPECT_NEAR(p_gltf.x(), -p_A.x(), 1e-6);
  EXPECT_NEAR(p_gltf.y(), p_A.y(), 1e-6);
  EXPECT_NEAR(p_gltf.z(), -p_A.z(), 1e-6);
}

TEST(Gltf, BadFilesAreErrorsNotCrashes) {
  const auto dir = test::scratch_dir("gltf");
  const AnatomyModel m = small_model();
  const std::string good = (dir / "good.glb").string();
  ASSERT_TRUE(write_gltf(m, good).ok());
  const std::string data = slurp(good);

  auto write = [&](const std::string& name, const std::string& bytes) {
    const std::string p = (dir / name).string();
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  };
  for (std::size_t cut : {std::size_t{0}, std::size_t{10}, std::size_t{40}, data.size() / 2, data.size() - 4}) {
    auto r = read_gltf(write("truncated.glb", data.substr(0, cut)));
    EXPECT_FALSE(r.ok()) << "cut at " << cut;
    if (!r.ok()) {
      EXPECT_NE(r.error().message.find("truncated.glb"), std::string::npos) << r.error().message;
    }
  }
  std::string magic = data;
  magic[0] = 'x';
  auto r = read_gltf(write("magic.glb", magic));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("magic"), std::string::npos) << r.error().message;

  // A .gltf whose POSITION names an accessor that is not there.
  const std::string gltf = (dir / "model.gltf").string();
  ASSERT_TRUE(write_gltf(m, gltf).ok());
  json doc = json::parse(slurp(gltf));
  doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 999;
  r = read_gltf(write("missing_accessor.gltf", doc.dump()));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("accessor"), std::string::npos) << r.error().message;
  // An accessor running past its buffer.
  doc = json::parse(slurp(gltf));
  doc["accessors"][1]["count"] = 100000;
  r = read_gltf(write("overrun.gltf", doc.dump()));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("past the end"), std::string::npos) << r.error().message;
  // Bad metadata.
  doc = json::parse(slurp(gltf));
  doc["nodes"][26]["extras"]["system"] = "cartilage";
  r = read_gltf(write("bad_system.gltf", doc.dump()));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("cartilage"), std::string::npos) << r.error().message;

  EXPECT_FALSE(read_gltf((dir / "absent.glb").string()).ok());
  EXPECT_FALSE(read_gltf(write("empty.glb", "")).ok());
  EXPECT_FALSE(read_gltf(write("text.gltf", "{ not json")).ok());
  EXPECT_FALSE(write_gltf(m, (dir / "model.fbx").string()).ok());
  EXPECT_FALSE(write_gltf(m, (dir / "no_such_dir" / "x.glb").string()).ok());
}

TEST(Gltf, ForeignFileGivesStructuresInA) {
  // Strip our metadata: the reader must fall back to meshes, names and the frame change.
  const auto dir = test::scratch_dir("gltf");
  const AnatomyModel m = small_model();
  const std::string gltf = (dir / "model.gltf").string();
  ASSERT_TRUE(write_gltf(m, gltf).ok());
  json doc = json::parse(slurp(gltf));
  doc["asset"].erase("extras");
  for (auto& n : doc["nodes"]) n.erase("extras");
  const std::string foreign = (dir / "foreign.gltf").string();
  std::ofstream(foreign) << doc.dump();
  auto r = read_gltf(foreign);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->structures.size(), 3u);
  const Structure& femur = r->structures[0];
  EXPECT_EQ(femur.name, "right femur");
  EXPECT_EQ(femur.system, System::Bone);
  EXPECT_EQ(femur.side, Side::Right);
  EXPECT_EQ(femur.segment, JointId::HipRight);
  EXPECT_EQ(r->structures[2].system, System::Skin);
  for (std::size_t v = 0; v < femur.mesh.positions.size(); ++v) {
    EXPECT_TRUE(femur.mesh.positions[v].isApprox(m.structures[0].mesh.positions[v], 1e-6f));
  }
}

}  // namespace
}  // namespace anatomirror::anatomy
