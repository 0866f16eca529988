// Inputs the libFuzzer targets (fuzz/anatomy_fuzz.cpp, docs/RELIABILITY.md) found to crash or
// reach undefined behaviour, each kept as a test of the fixed reader. Run them under
// `make test-asan` too: there the undefined behaviour itself fails the test.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "anatomirror/anatomy/import.hpp"
#include "anatomirror/anatomy/mesh_io.hpp"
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

}  // namespace
}  // namespace anatomirror::anatomy
