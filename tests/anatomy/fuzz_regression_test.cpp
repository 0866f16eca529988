// Inputs the libFuzzer targets (fuzz/anatomy_fuzz.cpp, docs/RELIABILITY.md) found to crash or
// reach undefined behaviour, each kept as a test of the fixed reader. Run them under
// `make test-asan` too: there the undefined behaviour itself fails the test.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/anatomy/import.hpp"
#include "anatomirror/anatomy/mesh_io.hpp"
#include "anatomirror/track/pose.hpp"
#include "support/data.hpp"

namespace anatomirror::anatomy {
namespace {

std::string write_bytes(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
  return p.string();
}

// anatomy_fuzz found `vw` (tinyobjloader's vertex-weight extension) records whose joint id
// overflows int: tinyobjloader 2.0.0rc10 casts it unchecked (tiny_obj_loader.h:2669, UBSan:
// "6.66667e+26 is outside the range of representable values of type 'int'"). read_obj now
// blanks vw records (weights are not read), so the mesh around them reads as before.
TEST(FuzzRegression, ObjVertexWeightWithHugeJointIsIgnored) {
  const auto dir = test::scratch_dir("obj");
  // The fuzzer's record (8 KB of mutated seed cut down to it), among three vertices and a face.
  const std::string found = "v 0 0 0\nvw 1 0 0\nv 1 1 0\nvw 1 0666666666666666666666600001,0.15592025072585308,0.26405999999999996\n"
                            "v 1 0 1\nf 1 2 3\n";
  auto m = read_obj(write_bytes(dir / "found.obj", found));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->triangles.size(), 1u);
  EXPECT_EQ(m->positions.size(), 3u);

  // The same record after spaces or a tab, after CR or CRLF line ends, and with several pairs.
  for (const std::string eol : {"\n", "\r", "\r\n"}) {
    const std::string text = "v 0 0 0" + eol + "v 1 0 0" + eol + "  vw 0 1e30 0.5 -1e300 0.5" + eol + "v 0 1 0" + eol +
                             "\tvw\t2 3e38 1" + eol + "f 1 2 3" + eol + "vw 1 1e300 1";
    auto r = read_obj(write_bytes(dir / "eol.obj", text));
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->triangles.size(), 1u);
    EXPECT_EQ(r->positions.size(), 3u);
  }

  // Only whole `vw` keywords are blanked: a face or vertex record is never touched.
  auto v = read_obj(write_bytes(dir / "keep.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvwx 1\nf 1 2 3\n"));
  ASSERT_TRUE(v.ok()) << v.error().message;
  EXPECT_EQ(v->triangles.size(), 1u);
}

// anatomy_fuzz found an OBJ number whose exponent overflows int in tinyobjloader's parser
// (tiny_obj_loader.h:980, UBSan: "signed integer overflow: 2147483640 + 9"). Exponents beyond
// int are now refused as tinyobjloader refuses longer ones: the number reads as 0.
TEST(FuzzRegression, ObjExponentBeyondIntReadsAsZero) {
  const auto dir = test::scratch_dir("exponent");
  // The fuzzer's vertex (from a 100-byte input), then the other overflowing exponent, and
  // exponents that stay (1e-3, 2e+0000000000002 with leading zeros).
  auto m = read_obj(write_bytes(dir / "e.obj", "v 0 0 0\nv 1e-3 2e+0000000000002 0\nv 0e-2147483649 1 3E2147483648\nf 1 2 3\n"));
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->positions.size(), 3u);
  EXPECT_TRUE(m->positions[1].isApprox(Eigen::Vector3f(1e-3f, 200.0f, 0.0f))) << m->positions[1].transpose();
  EXPECT_EQ(m->positions[2], Eigen::Vector3f(0.0f, 1.0f, 0.0f));
}

// read_obj parses from memory since that fix: `mtllib` records are still accepted, and the
// files they name are not opened (materials are not used).
TEST(FuzzRegression, ObjMaterialLibraryIsIgnored) {
  const auto dir = test::scratch_dir("mtl");
  auto m = read_obj(write_bytes(dir / "m.obj", "mtllib missing.mtl ../\nusemtl x\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->triangles.size(), 1u);
}

// anatomy_fuzz found a mapping whose number overflows a double: nlohmann's parser throws
// out_of_range (406), not parse_error, and parse_mapping let it escape (std::terminate).
TEST(FuzzRegression, MappingNumberBeyondDoubleIsAnError) {
  const std::string found =
      "{ \"units_to_m\": 0.001, \"up\": \"z\", \"front\": \"-y\", \"offset_m\": [0,-1e3000   }\n// comments are alnowed\n";
  for (const std::string& text : {found, std::string(R"({"units_to_m": 1e999})"), std::string(R"({"offset_m": [0, 0, 2e308]})")}) {
    auto m = parse_mapping(text, "map.json");
    ASSERT_FALSE(m.ok()) << text;
    EXPECT_NE(m.error().message.find("map.json: not valid JSON"), std::string::npos) << m.error().message;
    EXPECT_NE(m.error().message.find("number overflow"), std::string::npos) << m.error().message;
  }
}

// One triangle from another tool (as fuzz_seeds' foreign_gltf), with `count` elements in the
// POSITION accessor and `nodes` extra nodes chained below the mesh node.
std::string foreign_gltf(const std::string& count, int nodes = 0) {
  std::string chain;
  for (int i = 0; i < nodes; ++i) chain += ",{\"children\":[" + std::to_string(i + 2) + "]}";
  if (nodes > 0) chain += ",{}";
  return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
  "nodes": [{"name": "left tibia", "mesh": 0)" + std::string(nodes > 0 ? ", \"children\": [1]" : "") + "}" + chain + R"(],
  "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
  "accessors": [{"bufferView": 0, "componentType": 5126, "count": )" + count + R"(, "type": "VEC3"},
                {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
  "buffers": [{"byteLength": 44, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAIAAAA="}]})";
}

// An accessor count near 2^64 / 3 wrapped the bounds check of read_accessor (gltf.cpp): the
// check passed, `out` was resized to count × 3 mod 2^64 = 2 values and the loop wrote past it
// (AddressSanitizer: heap-buffer-overflow WRITE of size 8). Found reviewing what anatomy_fuzz
// drives and reproduced through it; 2^64 / 12 gave std::length_error out of read_gltf instead.
TEST(FuzzRegression, GltfAccessorCountThatWrapsIsAnError) {
  const auto dir = test::scratch_dir("gltf_count");
  const std::string ok = write_bytes(dir / "ok.gltf", foreign_gltf("3"));
  ASSERT_TRUE(read_mesh_file(ok).ok()) << read_mesh_file(ok).error().message;
  for (const char* count : {"6148914691236517206", "1537228672809129302", "18446744073709551615", "4"}) {
    const std::string f = write_bytes(dir / "count.gltf", foreign_gltf(count));
    const auto meshes = read_mesh_file(f);
    ASSERT_FALSE(meshes.ok()) << count;
    EXPECT_NE(meshes.error().message.find("runs past the end of buffer view"), std::string::npos) << meshes.error().message;
    const auto model = read_gltf(f);
    ASSERT_FALSE(model.ok()) << count;
    EXPECT_NE(model.error().message.find("runs past the end of buffer view"), std::string::npos) << model.error().message;
  }
}

// A chain of nodes as deep as the file is long: read_gltf_meshes walked the node tree
// recursively and overflowed the stack (AddressSanitizer: stack-overflow at 3500 nodes, a
// 69 KB file); it now walks with an explicit stack. Reproduced through anatomy_fuzz.
TEST(FuzzRegression, GltfDeepNodeChainIsRead) {
  const auto dir = test::scratch_dir("gltf_deep");
  const std::string f = write_bytes(dir / "deep.gltf", foreign_gltf("3", 20000));
  auto r = read_mesh_file(f);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ(r->front().name, "left tibia");
  EXPECT_EQ(r->front().mesh.triangles.size(), 1u);
}

// Integers in asset.extras.anatomirror (format, skeleton.frames_used, bind_pose.violations)
// were cast from double unchecked (UBSan: "1e+300 is outside the range of representable values
// of type 'int'" at gltf.cpp:536). Reproduced through anatomy_fuzz on write_gltf's output.
TEST(FuzzRegression, GltfExtrasIntegerBeyondIntIsAnError) {
  const auto dir = test::scratch_dir("gltf_extras");
  AnatomyModel m;
  m.skeleton = skeleton_for(BodyParameters{Sex::Female, 1.63});
  m.joints_A = track::forward_kinematics(m.bind_pose, m.skeleton);
  Structure skin;
  skin.name = "skin";
  skin.system = System::Skin;
  skin.segment = core::JointId::SpineMid;
  skin.rigid = false;
  skin.mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  skin.mesh.triangles = {{0, 1, 2}};
  skin.mesh.compute_normals();
  m.structures = {skin};
  const std::string good = (dir / "good.gltf").string();
  ASSERT_TRUE(write_gltf(m, good).ok());
  ASSERT_TRUE(read_gltf(good).ok()) << read_gltf(good).error().message;
  std::ifstream in(good);
  const nlohmann::json doc = nlohmann::json::parse(in);
  for (const auto& [where, key] : {std::pair{"/asset/extras/anatomirror", "format"},
                                   std::pair{"/asset/extras/anatomirror/skeleton", "frames_used"},
                                   std::pair{"/asset/extras/anatomirror/bind_pose", "violations"}}) {
    for (double v : {1e300, -1e300, 2147483648.0}) {
      nlohmann::json bad = doc;
      bad[nlohmann::json::json_pointer(std::string(where) + "/" + key)] = v;
      const std::string f = write_bytes(dir / "bad.gltf", bad.dump());
      auto r = read_gltf(f);
      ASSERT_FALSE(r.ok()) << key << " = " << v;
      EXPECT_NE(r.error().message.find(std::string(key) + " = "), std::string::npos) << r.error().message;
    }
  }
}

// JSON nested ~20000 deep: parse_mapping quoted the bad value with nlohmann's dump() and
// tinygltf converts extras recursively, both once per level (AddressSanitizer: stack-overflow,
// in libtinygltf for the glTF). Found probing what anatomy_fuzz drives; the mapping and the
// glTF JSON (text, or a GLB's JSON chunk) are now checked before parsing.
TEST(FuzzRegression, DeeplyNestedJsonIsAnError) {
  const auto dir = test::scratch_dir("deep");
  const std::string deep = std::string(20000, '[') + std::string(20000, ']');
  auto m = parse_mapping("{\"units_to_m\": " + deep + "}", "map.json");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("map.json: JSON is nested too deeply (got 20001 levels"), std::string::npos)
      << m.error().message;

  std::string gltf = foreign_gltf("3");
  const std::string asset = "\"version\": \"2.0\"}";
  gltf.replace(gltf.find(asset), asset.size(), "\"version\": \"2.0\", \"extras\": " + deep + "}");
  const auto r = read_mesh_file(write_bytes(dir / "deep.gltf", gltf));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("JSON is nested too deeply"), std::string::npos) << r.error().message;
  // The same JSON as a GLB's JSON chunk (no BIN chunk: the buffer is a data URI).
  std::string json = gltf;
  while (json.size() % 4) json += ' ';
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string glb = "glTF" + u32(2) + u32(static_cast<std::uint32_t>(20 + json.size())) +
                          u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json;
  auto g = read_gltf(write_bytes(dir / "deep.glb", glb));
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().message.find("JSON is nested too deeply"), std::string::npos) << g.error().message;
}

}  // namespace
}  // namespace anatomirror::anatomy
