// OBJ, STL and axis conversion: small files written here, known answers.
#include "anatomirror/anatomy/mesh_io.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "support/data.hpp"

namespace anatomirror::anatomy {
namespace {

std::string write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

const char* kTetraAscii =
    "solid tetra\n"
    " facet normal 0 0 -1\n  outer loop\n   vertex 0 0 0\n   vertex 0 1 0\n   vertex 1 0 0\n  endloop\n endfacet\n"
    " facet normal 0 -1 0\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 0 1\n  endloop\n endfacet\n"
    " facet normal -1 0 0\n  outer loop\n   vertex 0 0 0\n   vertex 0 0 1\n   vertex 0 1 0\n  endloop\n endfacet\n"
    " facet normal 1 1 1\n  outer loop\n   vertex 1 0 0\n   vertex 0 1 0\n   vertex 0 0 1\n  endloop\n endfacet\n"
    "endsolid tetra\n";

std::string tetra_binary() {
  const float tris[4][9] = {{0, 0, 0, 0, 1, 0, 1, 0, 0}, {0, 0, 0, 1, 0, 0, 0, 0, 1}, {0, 0, 0, 0, 0, 1, 0, 1, 0}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
  std::string s(80, ' ');
  s.replace(0, 5, "solid");  // a binary header may start with "solid": size decides
  const std::uint32_t n = 4;
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : tris) {
    const float normal[3] = {0, 0, 0};
    s.append(reinterpret_cast<const char*>(normal), 12);
    s.append(reinterpret_cast<const char*>(t), 36);
    s.append(2, '\0');
  }
  return s;
}

TEST(Stl, AsciiTetrahedronIsWelded) {
  const auto dir = test::scratch_dir("stl");
  auto m = read_stl(write_text(dir / "t.stl", kTetraAscii));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->positions.size(), 4u);
  EXPECT_EQ(m->triangles.size(), 4u);
  EXPECT_EQ(m->normals.size(), 4u);
  EXPECT_TRUE(m->validate().ok());
}

TEST(Stl, BinaryTetrahedronIsWelded) {
  const auto dir = test::scratch_dir("stl");
  auto m = read_stl(write_text(dir / "t.stl", tetra_binary()));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->positions.size(), 4u);
  EXPECT_EQ(m->triangles.size(), 4u);
  EXPECT_EQ(m->bounds().max(), Eigen::Vector3f(1, 1, 1));
}

TEST(Stl, MalformedFilesNameTheProblem) {
  const auto dir = test::scratch_dir("stl");
  auto r = read_stl(write_text(dir / "cut.stl", tetra_binary().substr(0, 84 + 50 * 3 + 7)));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("cut.stl"), std::string::npos);
  EXPECT_NE(r.error().message.find("bytes"), std::string::npos) << r.error().message;

  std::string bad = kTetraAscii;
  bad.replace(bad.find("vertex 0 1 0"), 12, "vertex 0 x 0");
  r = read_stl(write_text(dir / "bad.stl", bad));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("bad.stl:5"), std::string::npos) << r.error().message;

  r = read_stl(write_text(dir / "open.stl", std::string(kTetraAscii).substr(0, 120)));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("open.stl"), std::string::npos) << r.error().message;

  r = read_stl(write_text(dir / "empty.stl", ""));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("empty"), std::string::npos);
  r = read_stl(write_text(dir / "none.stl", "solid x\nendsolid x\n"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("no triangles"), std::string::npos);
  EXPECT_FALSE(read_stl((dir / "absent.stl").string()).ok());
  EXPECT_FALSE(read_stl(write_text(dir / "short.stl", "hello")).ok());
}

TEST(Obj, QuadsAreTriangulatedAndLinesSkipped) {
  const auto dir = test::scratch_dir("obj");
  auto m = read_obj(write_text(dir / "quad.obj",
                               "# a unit square and a stray edge\no quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\n"
                               "vn 0 0 1\ns off\nf 1//1 2//1 3//1 4//1\nl 4 5\n"));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->triangles.size(), 2u);
  EXPECT_EQ(m->positions.size(), 4u);  // the vertex only a line uses is dropped
  EXPECT_NEAR(m->normals[0].z(), 1.0f, 1e-6f);
}

TEST(Obj, ErrorsNameTheFile) {
  const auto dir = test::scratch_dir("obj");
  auto r = read_obj((dir / "absent.obj").string());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("absent.obj: no such file"), std::string::npos) << r.error().message;
  r = read_obj(write_text(dir / "empty.obj", ""));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("no triangles"), std::string::npos) << r.error().message;
  r = read_obj(write_text(dir / "points.obj", "v 0 0 0\nv 1 0 0\n"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("points.obj"), std::string::npos);
  r = read_obj(write_text(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"));
  EXPECT_FALSE(r.ok());
  if (!r.ok()) {
    EXPECT_NE(r.error().message.find("range.obj"), std::string::npos) << r.error().message;
  }
  EXPECT_FALSE(read_obj(dir.string()).ok());
}

TEST(MeshFile, DispatchesByExtension) {
  const auto dir = test::scratch_dir("mesh");
  auto r = read_mesh_file(write_text(dir / "Tetra.STL", kTetraAscii));
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ((*r)[0].name, "Tetra");
  auto bad = read_mesh_file(write_text(dir / "x.ply", "ply\n"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find(".ply"), std::string::npos);
}

TEST(Axes, KnownConversions) {
  auto I = axes_to_A("y", "-z");
  ASSERT_TRUE(I.ok());
  EXPECT_TRUE(I->isIdentity());
  auto bp3d = axes_to_A("z", "-y");  // LPS: +x left, +y posterior, +z up
  ASSERT_TRUE(bp3d.ok());
  EXPECT_TRUE((*bp3d * Eigen::Vector3d(1, 2, 3)).isApprox(Eigen::Vector3d(-1, 3, 2)));
  EXPECT_NEAR(bp3d->determinant(), 1.0, 1e-12);
  auto gltf = axes_to_A("y", "z");
  ASSERT_TRUE(gltf.ok());
  EXPECT_TRUE((*gltf * Eigen::Vector3d(1, 2, 3)).isApprox(Eigen::Vector3d(-1, 2, -3)));
  EXPECT_FALSE(axes_to_A("y", "y").ok());
  EXPECT_FALSE(axes_to_A("w", "z").ok());
  EXPECT_FALSE(axes_to_A("z", "-z").ok());
}

TEST(Axes, TransformKeepsOutwardWinding) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}};
  m.compute_normals();
  Eigen::Affine3d mirror = Eigen::Affine3d::Identity();
  mirror.linear() = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  transform_mesh(m, mirror);
  Mesh copy = m;
  copy.compute_normals();
  EXPECT_TRUE(copy.normals[0].isApprox(m.normals[0]));  // winding flipped with the mirror
}

}  // namespace
}  // namespace anatomirror::anatomy
