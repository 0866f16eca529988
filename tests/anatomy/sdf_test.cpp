// The implicit-shape kit and the surface-nets mesher the generator is built on.
#include <cmath>
#include <map>
#include <numbers>

#include <gtest/gtest.h>

#include "anatomy/sdf.hpp"

namespace anatomirror::anatomy::detail {
namespace {

double volume(const Mesh& m) {  // divergence theorem; positive for outward-facing triangles
  double v = 0;
  for (const auto& t : m.triangles) {
    v += m.positions[t[0]].cast<double>().dot(m.positions[t[1]].cast<double>().cross(m.positions[t[2]].cast<double>()));
  }
  return v / 6.0;
}

TEST(Sdf, PrimitiveDistancesAreExact) {
  EXPECT_NEAR(sphere(Vec3(1, 0, 0), 0.5)->eval(Vec3(3, 0, 0)), 1.5, 1e-12);
  EXPECT_NEAR(capsule(Vec3(0, 0, 0), Vec3(0, 1, 0), 0.1)->eval(Vec3(0.5, 0.5, 0)), 0.4, 1e-12);
  EXPECT_NEAR(round_cone(Vec3(0, 0, 0), Vec3(0, 1, 0), 0.2, 0.1)->eval(Vec3(0, -1, 0)), 0.8, 1e-12);
  EXPECT_NEAR(round_cone(Vec3(0, 0, 0), Vec3(0, 1, 0), 0.2, 0.1)->eval(Vec3(0, 2, 0)), 0.9, 1e-12);
  EXPECT_NEAR(rounded_box(Vec3::Zero(), Vec3(1, 2, 3))->eval(Vec3(0, 0, 5)), 2.0, 1e-12);
  EXPECT_LT(ellipsoid(Vec3::Zero(), Vec3(0.3, 0.2, 0.1))->eval(Vec3(0.29, 0, 0)), 0.0);
  EXPECT_GT(ellipsoid(Vec3::Zero(), Vec3(0.3, 0.2, 0.1))->eval(Vec3(0, 0.21, 0)), 0.0);
}

TEST(Sdf, CsgSignsAndBoxes) {
  Shape a = sphere(Vec3::Zero(), 1.0);
  Shape b = sphere(Vec3(1.5, 0, 0), 1.0);
  EXPECT_LT(unite(a, b)->eval(Vec3(2, 0, 0)), 0);
  EXPECT_GT(subtract(a, b)->eval(Vec3(0.8, 0, 0)), 0);
  EXPECT_LT(subtract(a, b)->eval(Vec3(-0.8, 0, 0)), 0);
  EXPECT_LT(intersect(a, b)->eval(Vec3(0.75, 0, 0)), 0);
  EXPECT_GT(intersect(a, b)->eval(Vec3(-0.5, 0, 0)), 0);
  EXPECT_LT(mirror_x(b)->eval(Vec3(-1.5, 0, 0)), 0);
  // A smooth union is never above the sharp one and fills the crease.
  EXPECT_LE(unite(a, b, 0.3)->eval(Vec3(0.75, 0.9, 0)), unite(a, b)->eval(Vec3(0.75, 0.9, 0)));
  Box3 box = unite(a, b)->box;
  EXPECT_NEAR(box.min().x(), -1.0, 1e-12);
  EXPECT_NEAR(box.max().x(), 2.5, 1e-12);
  // Culled union agrees with the plain minimum away from the seam.
  std::vector<Shape> many;
  for (int i = 0; i < 20; ++i) many.push_back(sphere(Vec3(0.3 * i, 0, 0), 0.1));
  Shape u = unite(many);
  for (double x : {-1.0, 0.05, 1.2, 2.95, 7.0}) {
    double expect = 1e9;
    for (const auto& s : many) expect = std::min(expect, s->eval(Vec3(x, 0.05, 0)));
    EXPECT_NEAR(u->eval(Vec3(x, 0.05, 0)), expect, 1e-12) << x;
  }
}

TEST(SurfaceNets, SphereIsClosedOutwardAndAccurate) {
  const double r = 0.05, h = 0.004;
  Mesh m = mesh_shape(sphere(Vec3(0.1, 0.2, 0.3), r), h, 1);
  ASSERT_GT(m.triangles.size(), 100u);
  ASSERT_TRUE(m.validate().ok());
  // Every vertex near the surface, normals radial.
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    const Vec3 d = m.positions[v].cast<double>() - Vec3(0.1, 0.2, 0.3);
    EXPECT_NEAR(d.norm(), r, 0.15 * h);
    EXPECT_GT(m.normals[v].cast<double>().dot(d.normalized()), 0.98);
  }
  // Closed 2-manifold: every directed edge appears once and its reverse once.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (const auto& t : m.triangles)
    for (int e = 0; e < 3; ++e) ++edges[{t[e], t[(e + 1) % 3]}];
  for (const auto& [e, n] : edges) {
    EXPECT_EQ(n, 1);
    EXPECT_EQ(edges.count({e.second, e.first}), 1u);
  }
  EXPECT_NEAR(volume(m), 4.0 / 3.0 * std::numbers::pi * r * r * r, 0.03 * 4.0 / 3.0 * std::numbers::pi * r * r * r);
}

TEST(SurfaceNets, EmptyAndDegenerateInputs) {
  EXPECT_TRUE(mesh_shape(nullptr, 0.01).triangles.empty());
  EXPECT_TRUE(mesh_shape(sphere(Vec3::Zero(), 0.1), 0.0).triangles.empty());
  EXPECT_TRUE(mesh_shape(sphere(Vec3::Zero(), 0.1), -1.0).triangles.empty());
  // Thinner than a voxel: may vanish, must not crash.
  (void)mesh_shape(capsule(Vec3::Zero(), Vec3(0, 0.1, 0), 0.0001), 0.01);
}

}  // namespace
}  // namespace anatomirror::anatomy::detail

namespace anatomirror::anatomy::detail {
namespace {

// Regression: unions evaluated inside other unions kept their culling bounds in one shared
// buffer, so the inner union overwrote the outer one's and turned patches inside out.
TEST(Sdf, NestedUnionsKeepTheirOwnBounds) {
  std::vector<Shape> inner_parts, outer_parts;
  for (int i = 0; i < 5; ++i) inner_parts.push_back(sphere(Vec3(0.1 * i, 1.0, 0), 0.04));
  Shape inner = offset(unite(inner_parts), 0.0);
  for (int i = 0; i < 8; ++i) outer_parts.push_back(sphere(Vec3(0.0, 0.1 * i, 0), 0.03));
  outer_parts.insert(outer_parts.begin() + 3, inner);
  Shape outer = unite(outer_parts);
  for (double y = -0.2; y < 1.2; y += 0.013) {
    for (double x = -0.1; x < 0.5; x += 0.017) {
      const Vec3 p(x, y, 0.01);
      double expect = 1e9;
      for (const auto& s : inner_parts) expect = std::min(expect, s->eval(p));
      for (std::size_t k = 0; k < outer_parts.size(); ++k) {
        if (k != 3) expect = std::min(expect, outer_parts[k]->eval(p));
      }
      ASSERT_EQ(outer->eval(p) < 0, expect < 0) << p.transpose();
    }
  }
}

}  // namespace
}  // namespace anatomirror::anatomy::detail
