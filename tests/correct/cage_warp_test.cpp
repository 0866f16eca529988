// The cage warp of paper §5.2.3: analytic motions (identity, translation, a 90° turn, axial
// and lateral scale), the skinning against the per-link similarity it must reduce to, the cage
// covering its mask, an elbow bent without holes, the exact top-left fill rule, degenerate
// triangles, and one bad-input test per documented error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <vector>

#include "anatomirror/correct/cage_warp.hpp"

namespace anatomirror::correct {
namespace detail {
// White-box: the rasteriser's per-pixel coverage count (defined in src/correct/cage_warp.cpp).
void rasterise_coverage(const Cage& cage, int width, int height, std::vector<std::uint16_t>& count);
}  // namespace detail

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Region {
  int w = 0, h = 0;
  std::vector<std::uint8_t> mask;
  render::ImageRGBA8 img;  // textured, opaque where the mask is set, 0 elsewhere
};

template <typename Inside>
Region make_region(int w, int h, Inside inside) {
  Region r;
  r.w = w;
  r.h = h;
  r.mask.assign(static_cast<std::size_t>(w) * h, 0);
  r.img.resize(w, h);
  std::fill(r.img.rgba.begin(), r.img.rgba.end(), 0);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (!inside(u, v)) continue;
      r.mask[static_cast<std::size_t>(v) * w + u] = 1;
      std::uint8_t* p = r.img.at(u, v);
      p[0] = static_cast<std::uint8_t>((u * 7 + v * 3) % 256);
      p[1] = static_cast<std::uint8_t>((v * 11) % 256);
      p[2] = static_cast<std::uint8_t>((u * 5 + v * 13) % 256);
      p[3] = 255;
    }
  }
  return r;
}

struct Extent {
  int u0 = 1 << 30, u1 = -1, v0 = 1 << 30, v1 = -1;
  long count = 0;
};

Extent alpha_extent(const render::ImageRGBA8& img) {
  Extent e;
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      if (img.at(u, v)[3] == 0) continue;
      e.u0 = std::min(e.u0, u);
      e.u1 = std::max(e.u1, u);
      e.v0 = std::min(e.v0, v);
      e.v1 = std::max(e.v1, v);
      ++e.count;
    }
  }
  return e;
}

// alpha = 0 pixels not 4-connected to the image border through alpha = 0 pixels.
long holes(const render::ImageRGBA8& img) {
  const int W = img.width, H = img.height;
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(W) * H, 0);
  std::vector<int> stack;
  auto push = [&](int u, int v) {
    if (u < 0 || v < 0 || u >= W || v >= H) return;
    const std::size_t i = static_cast<std::size_t>(v) * W + u;
    if (seen[i] || img.at(u, v)[3] != 0) return;
    seen[i] = 1;
    stack.push_back(static_cast<int>(i));
  };
  for (int u = 0; u < W; ++u) push(u, 0), push(u, H - 1);
  for (int v = 0; v < H; ++v) push(0, v), push(W - 1, v);
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const int u = i % W, v = i / W;
    push(u + 1, v), push(u - 1, v), push(u, v + 1), push(u, v - 1);
  }
  long n = 0;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) n += img.at(u, v)[3] == 0 && !seen[static_cast<std::size_t>(v) * W + u];
  }
  return n;
}

bool eroded(const Region& r, int u, int v, int by) {
  for (int dv = -by; dv <= by; ++dv) {
    for (int du = -by; du <= by; ++du) {
      const int x = u + du, y = v + dv;
      if (x < 0 || y < 0 || x >= r.w || y >= r.h || !r.mask[static_cast<std::size_t>(y) * r.w + x]) return false;
    }
  }
  return true;
}

int max_channel_diff(const std::uint8_t* a, const std::uint8_t* b) {
  int d = 0;
  for (int c = 0; c < 4; ++c) d = std::max(d, std::abs(int{a[c]} - int{b[c]}));
  return d;
}

CageLinks links_of(const std::vector<Link2d>& from, const std::vector<Link2d>& to,
                   const std::vector<double>& lateral = {}) {
  return CageLinks{from, to, lateral};
}

Cage build(const Region& r, const CageLinks& links, const CageOptions& o = {}) {
  Cage cage;
  const Status s = build_cage(r.mask, r.w, r.h, links, o, cage);
  EXPECT_TRUE(s) << s.error().message;
  return cage;
}

// ---- motions with a known answer ------------------------------------------------------------

TEST(CageWarp, DefaultOptionsAreValid) { EXPECT_TRUE(CageOptions{}.validate()); }

TEST(CageWarp, IdentityLeavesTheImageUnchanged) {
  const Region r = make_region(160, 120, [](int u, int v) {
    const double du = (u - 70) / 45.0, dv = (v - 60) / 30.0;
    return du * du + dv * dv < 1.0 || (u >= 100 && u < 140 && v >= 20 && v < 40);
  });
  const std::vector<Link2d> links = {{{30, 60}, {90, 60}}, {{90, 60}, {130, 30}}};
  const Cage cage = build(r, links_of(links, links));
  ASSERT_FALSE(cage.empty());
  render::ImageRGBA8 out;
  warp_rgba(cage, r.img, out);
  ASSERT_EQ(out.width, r.w);
  ASSERT_EQ(out.height, r.h);
  int worst = 0;
  for (int v = 0; v < r.h; ++v) {
    for (int u = 0; u < r.w; ++u) worst = std::max(worst, max_channel_diff(out.at(u, v), r.img.at(u, v)));
  }
  EXPECT_EQ(worst, 0);
}

TEST(CageWarp, TranslationOfAllLinksMovesTheImage) {
  const Region r = make_region(160, 120, [](int u, int v) { return u >= 30 && u < 120 && v >= 25 && v < 95 && (u + v) % 50 < 40; });
  const std::vector<Link2d> from = {{{40, 60}, {80, 60}}, {{80, 60}, {110, 40}}};
  std::vector<Link2d> to = from;
  const Eigen::Vector2d t(7, -3);
  for (auto& l : to) l.a += t, l.b += t;
  const Cage cage = build(r, links_of(from, to));
  render::ImageRGBA8 out;
  warp_rgba(cage, r.img, out);
  long checked = 0;
  int worst = 0;
  for (int v = 0; v < r.h; ++v) {
    for (int u = 0; u < r.w; ++u) {
      if (!eroded(r, u, v, 1)) continue;
      worst = std::max(worst, max_channel_diff(out.at(u + 7, v - 3), r.img.at(u, v)));
      ++checked;
    }
  }
  EXPECT_GT(checked, 3000);
  EXPECT_EQ(worst, 0);
  EXPECT_EQ(alpha_extent(out).count, alpha_extent(r.img).count);
}

TEST(CageWarp, TurningOneLinkBy90DegreesRotatesTheImage) {
  const Region r = make_region(160, 160, [](int u, int v) { return u >= 70 && u < 130 && v >= 70 && v < 92; });
  const std::vector<Link2d> from = {{{80, 80}, {120, 80}}};
  const std::vector<Link2d> to = {{{80, 80}, {80, 120}}};  // +90° in the image (y down)
  const Cage cage = build(r, links_of(from, to));
  render::ImageRGBA8 out;
  warp_rgba(cage, r.img, out);
  long checked = 0;
  int worst = 0;
  for (int v = 0; v < r.h; ++v) {
    for (int u = 0; u < r.w; ++u) {
      if (!eroded(r, u, v, 1)) continue;
      const int du = u - 80, dv = v - 80;  // R(+90°): (du, dv) ↦ (−dv, du)
      worst = std::max(worst, max_channel_diff(out.at(80 - dv, 80 + du), r.img.at(u, v)));
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_EQ(worst, 0);
  const Extent e = alpha_extent(out);
  EXPECT_NEAR(e.u1 - e.u0 + 1, 22, 1);
  EXPECT_NEAR(e.v1 - e.v0 + 1, 60, 1);
}

TEST(CageWarp, AxialStretchLengthensTheRegionAlongItsLink) {
  const Region r = make_region(240, 200, [](int u, int v) { return u >= 40 && u < 140 && v >= 90 && v < 110; });
  const std::vector<Link2d> from = {{{40, 100}, {140, 100}}};
  const std::vector<Link2d> to = {{{40, 100}, {190, 100}}};
  const Cage cage = build(r, links_of(from, to));
  render::ImageRGBA8 out;
  warp_rgba(cage, r.img, out);
  const Extent e0 = alpha_extent(r.img), e1 = alpha_extent(out);
  const double along0 = e0.u1 - e0.u0 + 1, along1 = e1.u1 - e1.u0 + 1;
  EXPECT_NEAR(along1 / along0, 1.5, 0.03);
  EXPECT_NEAR(e1.v1 - e1.v0, e0.v1 - e0.v0, 1);
  EXPECT_NEAR(e1.u0, e0.u0, 1);  // a: fixed (the bilinear edge reaches one pixel further)
}

TEST(CageWarp, LateralScaleNarrowsTheRegionAcrossItsLink) {
  // A diagonal link: the scale acts in the link's frame, not the image's.
  const Eigen::Vector2d a(60, 60), b(160, 160);
  const Eigen::Vector2d dir = (b - a).normalized(), nrm(-dir.y(), dir.x());
  const Region r = make_region(240, 240, [&](int u, int v) {
    const Eigen::Vector2d p = Eigen::Vector2d(u, v) - a;
    const double s = p.dot(dir), t = p.dot(nrm);
    return s >= 0 && s < (b - a).norm() && std::abs(t) < 20.0;
  });
  const std::vector<Link2d> links = {{a, b}};
  const std::vector<double> lateral = {0.8};
  const Cage cage = build(r, links_of(links, links, lateral));
  render::ImageRGBA8 out;
  warp_rgba(cage, r.img, out);
  auto widths = [&](const render::ImageRGBA8& img) {
    double lo = 1e9, hi = -1e9, along_lo = 1e9, along_hi = -1e9;
    for (int v = 0; v < img.height; ++v) {
      for (int u = 0; u < img.width; ++u) {
        if (img.at(u, v)[3] == 0) continue;
        const Eigen::Vector2d p = Eigen::Vector2d(u, v) - a;
        lo = std::min(lo, p.dot(nrm));
        hi = std::max(hi, p.dot(nrm));
        along_lo = std::min(along_lo, p.dot(dir));
        along_hi = std::max(along_hi, p.dot(dir));
      }
    }
    return std::pair{hi - lo, along_hi - along_lo};
  };
  const auto [w0, l0] = widths(r.img);
  const auto [w1, l1] = widths(out);
  EXPECT_NEAR(w1, 0.8 * w0, 2.0);  // ±2 px: the bilinear edge
  EXPECT_NEAR(l1, l0, 1.5);
}

TEST(CageWarp, SkinningOfOneLinkIsItsSimilarity) {
  // Oracle: a' + R(θ)·S·(p − a), S = axial along the link and lateral across it.
  const Link2d from{{50, 40}, {110, 70}}, to{{65, 30}, {60, 120}};
  const std::vector<Link2d> f = {from}, t = {to};
  const std::vector<double> lateral = {0.7};
  const CageLinks links{f, t, lateral};
  const Eigen::Vector2d u = (from.b - from.a).normalized(), n(-u.y(), u.x());
  const Eigen::Vector2d u_to = (to.b - to.a).normalized();
  const double axial = (to.b - to.a).norm() / (from.b - from.a).norm();
  const double th = std::atan2(u.x() * u_to.y() - u.y() * u_to.x(), u.dot(u_to));
  Eigen::Matrix2d R;
  R << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> d(-50, 200);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector2d p(d(rng), d(rng));
    const Eigen::Vector2d q = p - from.a;
    const Eigen::Vector2d expect = to.a + R * (axial * q.dot(u) * u + 0.7 * q.dot(n) * n);
    EXPECT_LT((skin_point(p, links, {}) - expect).norm(), 1e-9);
  }
  EXPECT_LT((skin_point(from.b, links, {}) - to.b).norm(), 1e-9);
}

TEST(CageWarp, SkinningNearOneLinkFollowsItAndTheWeightsFallOff) {
  // Two links far apart, each moved differently: points on a link follow it closely.
  const std::vector<Link2d> from = {{{0, 0}, {40, 0}}, {{0, 300}, {40, 300}}};
  std::vector<Link2d> to = from;
  to[0].a += Eigen::Vector2d(5, 0), to[0].b += Eigen::Vector2d(5, 0);
  to[1].a += Eigen::Vector2d(0, -9), to[1].b += Eigen::Vector2d(0, -9);
  const CageLinks links{from, to, {}};
  EXPECT_LT((skin_point({20, 0}, links, {}) - Eigen::Vector2d(25, 0)).norm(), 0.01);
  EXPECT_LT((skin_point({20, 300}, links, {}) - Eigen::Vector2d(20, 291)).norm(), 0.01);
  // Half way between, an equal blend.
  EXPECT_LT((skin_point({20, 150}, links, {}) - Eigen::Vector2d(22.5, 145.5)).norm(), 1e-9);
}

// ---- the cage --------------------------------------------------------------------------------

bool inside_triangle(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  auto cross = [](const Eigen::Vector2d& x, const Eigen::Vector2d& y) { return x.x() * y.y() - x.y() * y.x(); };
  const double d1 = cross(b - a, p - a), d2 = cross(c - b, p - b), d3 = cross(a - c, p - c);
  return (d1 >= 0 && d2 >= 0 && d3 >= 0) || (d1 <= 0 && d2 <= 0 && d3 <= 0);
}

TEST(CageWarp, EveryMaskPixelLiesInsideSomeSourceTriangle) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> cu(0, 130), cv(0, 100), rad(3, 14);
  std::vector<Eigen::Vector3d> discs;
  for (int i = 0; i < 9; ++i) discs.emplace_back(cu(rng), cv(rng), rad(rng));
  discs.emplace_back(0, 0, 4);  // touching the image corner
  const Region r = make_region(131, 101, [&](int u, int v) {
    for (const auto& d : discs) {
      if ((Eigen::Vector2d(u, v) - d.head<2>()).norm() < d.z()) return true;
    }
    return u == 130 && v == 100;  // a lone pixel in the far corner
  });
  const std::vector<Link2d> links = {{{10, 10}, {120, 90}}};
  struct Case {
    int cell, grow;
  };
  for (const Case c : {Case{8, 0}, Case{5, 1}, Case{2, 0}, Case{13, 2}}) {
    CageOptions o;
    o.cell_px = c.cell;
    o.grow_cells = c.grow;
    const Cage cage = build(r, links_of(links, links), o);
    ASSERT_EQ(cage.src.size(), cage.dst.size());
    long missing = 0;
    for (int v = 0; v < r.h; ++v) {
      for (int u = 0; u < r.w; ++u) {
        if (!r.mask[static_cast<std::size_t>(v) * r.w + u]) continue;
        bool found = false;
        for (const auto& t : cage.triangles) {
          if (inside_triangle(Eigen::Vector2d(u, v), cage.src[t[0]].cast<double>(), cage.src[t[1]].cast<double>(),
                              cage.src[t[2]].cast<double>())) {
            found = true;
            break;
          }
        }
        missing += !found;
      }
    }
    EXPECT_EQ(missing, 0) << "cell " << c.cell << " grow " << c.grow;
    // The rasteriser, on the undeformed cage, covers each of them exactly once.
    std::vector<std::uint16_t> count;
    Cage flat = cage;
    flat.dst = flat.src;
    detail::rasterise_coverage(flat, r.w, r.h, count);
    long bad = 0;
    for (std::size_t i = 0; i < count.size(); ++i) bad += count[i] > 1 || (r.mask[i] && count[i] != 1);
    EXPECT_EQ(bad, 0) << "cell " << c.cell << " grow " << c.grow;
  }
}

TEST(CageWarp, VerticesAreSharedAndCellsGrow) {
  // One 8 × 8 cell of anatomy: grown by 1, a 3 × 3 block: 16 shared vertices, 18 triangles.
  const Region r = make_region(64, 64, [](int u, int v) { return u >= 24 && u < 32 && v >= 24 && v < 32; });
  const std::vector<Link2d> links = {{{20, 28}, {40, 28}}};
  Cage cage = build(r, links_of(links, links));
  EXPECT_EQ(cage.src.size(), 16u);
  EXPECT_EQ(cage.triangles.size(), 18u);
  CageOptions tight;
  tight.grow_cells = 0;
  cage = build(r, links_of(links, links), tight);
  EXPECT_EQ(cage.src.size(), 4u);
  EXPECT_EQ(cage.triangles.size(), 2u);
}

TEST(CageWarp, ElbowBentBy60DegreesLeavesNoHoles) {
  const Eigen::Vector2d shoulder(40, 100), elbow(100, 100), wrist(160, 100);
  auto dist_to = [](const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    return (p - a - t * (b - a)).norm();
  };
  const Region r = make_region(220, 220, [&](int u, int v) {
    const Eigen::Vector2d p(u, v);
    return std::min(dist_to(p, shoulder, elbow), dist_to(p, elbow, wrist)) < 12.0;
  });
  const std::vector<Link2d> from = {{shoulder, elbow}, {elbow, wrist}};
  const double th = 60.0 * kPi / 180.0;
  const std::vector<Link2d> to = {{shoulder, elbow}, {elbow, elbow + 60.0 * Eigen::Vector2d(std::cos(th), std::sin(th))}};
  const Cage cage = build(r, links_of(from, to));
  render::ImageRGBA8 out;
  warp_rgba(cage, r.img, out);
  const double a0 = static_cast<double>(alpha_extent(r.img).count), a1 = static_cast<double>(alpha_extent(out).count);
  EXPECT_NEAR(a1 / a0, 1.0, 0.10);
  EXPECT_EQ(holes(out), 0);
  // The hand end went where the link went.
  const Eigen::Vector2d tip = to[1].b - 4.0 * Eigen::Vector2d(std::cos(th), std::sin(th));
  EXPECT_GT(out.at(static_cast<int>(std::lround(tip.x())), static_cast<int>(std::lround(tip.y())))[3], 0);
}

// ---- rasterisation ---------------------------------------------------------------------------

TEST(CageWarp, TopLeftRuleCoversEachPixelOfATilingOnce) {
  // A hand-made tiling of [0, 64]² with jittered interior vertices (on pixel centres and off
  // them), both diagonals and both windings: each pixel centre in [0, 64)² is covered once
  // (left and top borders in, right and bottom out).
  for (const double step : {1.0, 0.25}) {
    std::mt19937 rng(5);
    std::uniform_int_distribution<int> jitter(-3, 3);
    Cage cage;
    const int n = 8;
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i) {
        Eigen::Vector2f p(static_cast<float>(8 * i), static_cast<float>(8 * j));
        if (i > 0 && i < n && j > 0 && j < n) {
          p += Eigen::Vector2f(static_cast<float>(jitter(rng) * step), static_cast<float>(jitter(rng) * step));
        }
        cage.src.push_back(p);
      }
    }
    auto id = [&](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const std::uint32_t a = id(i, j), b = id(i + 1, j), c = id(i, j + 1), d = id(i + 1, j + 1);
        if ((i + j) % 2 == 0) {
          cage.triangles.push_back({a, b, d});
          cage.triangles.push_back({a, c, d});  // the other winding
        } else {
          cage.triangles.push_back({a, b, c});
          cage.triangles.push_back({b, d, c});
        }
      }
    }
    cage.dst = cage.src;
    std::vector<std::uint16_t> count;
    detail::rasterise_coverage(cage, 72, 72, count);
    long wrong = 0;
    for (int v = 0; v < 72; ++v) {
      for (int u = 0; u < 72; ++u) wrong += count[static_cast<std::size_t>(v) * 72 + u] != ((u < 64 && v < 64) ? 1 : 0);
    }
    EXPECT_EQ(wrong, 0) << "jitter step " << step;
  }
}

TEST(CageWarp, ConstantImageWarpsToTheConstantWithEachPixelWrittenOnce) {
  const int W = 160, H = 140;
  render::ImageRGBA8 src;
  src.resize(W, H);
  for (std::size_t i = 0; i < src.rgba.size(); i += 4) {
    src.rgba[i] = 100, src.rgba[i + 1] = 50, src.rgba[i + 2] = 20, src.rgba[i + 3] = 200;
  }
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(W) * H, 0);
  for (int v = 40; v < 100; ++v) {
    for (int u = 30; u < 130; ++u) mask[static_cast<std::size_t>(v) * W + u] = 1;
  }
  const std::vector<Link2d> from = {{{40, 70}, {80, 70}}, {{80, 70}, {120, 70}}};
  const double th = 25.0 * kPi / 180.0;
  const std::vector<Link2d> to = {{{42, 68}, {80, 72}}, {{80, 72}, Eigen::Vector2d(80, 72) + 44.0 * Eigen::Vector2d(std::cos(th), -std::sin(th))}};
  const std::vector<double> lateral = {1.1, 0.9};
  Cage cage;
  ASSERT_TRUE(build_cage(mask, W, H, CageLinks{from, to, lateral}, {}, cage));
  render::ImageRGBA8 out;
  warp_rgba(cage, src, out);
  long drawn = 0, other = 0;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::uint8_t* p = out.at(u, v);
      if (p[3] == 0) continue;
      ++drawn;
      other += !(p[0] == 100 && p[1] == 50 && p[2] == 20 && p[3] == 200);
    }
  }
  EXPECT_GT(drawn, 6000);
  EXPECT_EQ(other, 0);
  EXPECT_EQ(holes(out), 0);
  std::vector<std::uint16_t> count;
  detail::rasterise_coverage(cage, W, H, count);
  long twice = 0, covered = 0;
  for (const auto c : count) twice += c > 1, covered += c > 0;
  EXPECT_EQ(twice, 0);
  EXPECT_EQ(covered, drawn);
}

TEST(CageWarp, DegenerateTrianglesAreSkipped) {
  render::ImageRGBA8 src;
  src.resize(32, 32);
  std::fill(src.rgba.begin(), src.rgba.end(), std::uint8_t{255});
  Cage cage;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cage.src = {{0, 0}, {10, 0}, {20, 0}, {0, 10}, {5, 5}, {nan, 1}, {1e30f, 0}};
  cage.dst = cage.src;
  cage.triangles = {{0, 1, 2},   // collinear
                    {0, 0, 3},   // repeated vertex
                    {0, 1, 99},  // index out of range
                    {0, 5, 3},   // NaN vertex
                    {0, 6, 3},   // far out of range
                    {4, 4, 4}};
  render::ImageRGBA8 out;
  warp_rgba(cage, src, out);
  ASSERT_EQ(out.width, 32);
  EXPECT_EQ(alpha_extent(out).count, 0);
  // A tiny sliver that snaps to zero area, then a valid triangle: only the latter draws.
  cage.src = {{0, 0}, {10, 0}, {20, 1e-4f}, {0, 10}};
  cage.dst = cage.src;
  cage.triangles = {{0, 1, 2}, {0, 1, 3}};
  warp_rgba(cage, src, out);
  EXPECT_GT(alpha_extent(out).count, 40);
  // Storage reused, output cleared first.
  cage.triangles.clear();
  warp_rgba(cage, src, out);
  EXPECT_EQ(alpha_extent(out).count, 0);
}

TEST(CageWarp, SamplesOutsideTheSourceAreTransparent) {
  // Pull the image in from beyond its left border: what came from outside is 0.
  render::ImageRGBA8 src;
  src.resize(40, 20);
  std::fill(src.rgba.begin(), src.rgba.end(), std::uint8_t{255});
  Cage cage;
  cage.src = {{-20.5f, -0.5f}, {19.5f, -0.5f}, {19.5f, 19.5f}, {-20.5f, 19.5f}};
  cage.dst = {{-0.5f, -0.5f}, {39.5f, -0.5f}, {39.5f, 19.5f}, {-0.5f, 19.5f}};
  cage.triangles = {{0, 1, 2}, {0, 2, 3}};
  render::ImageRGBA8 out;
  warp_rgba(cage, src, out);
  for (int v = 0; v < 20; ++v) {
    EXPECT_EQ(out.at(10, v)[3], 0);
    EXPECT_EQ(out.at(19, v)[3], 0);   // source x = −1
    EXPECT_EQ(out.at(20, v)[3], 255); // source x = 0
    EXPECT_EQ(out.at(39, v)[3], 255);
  }
}

// ---- empty and bad input --------------------------------------------------------------------

TEST(CageWarp, EmptyMaskGivesAnEmptyCage) {
  const Region full = make_region(40, 30, [](int u, int v) { return u > 5 && v > 5 && u < 20 && v < 20; });
  const Region none = make_region(40, 30, [](int, int) { return false; });
  const std::vector<Link2d> links = {{{5, 5}, {20, 20}}};
  Cage cage;
  ASSERT_TRUE(build_cage(full.mask, 40, 30, links_of(links, links), {}, cage));
  EXPECT_FALSE(cage.empty());
  const Status s = build_cage(none.mask, 40, 30, links_of(links, links), {}, cage);
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_TRUE(cage.empty());
  EXPECT_TRUE(cage.src.empty());
  render::ImageRGBA8 out;
  warp_rgba(cage, full.img, out);
  EXPECT_EQ(out.width, 40);
  EXPECT_EQ(out.height, 30);
  EXPECT_EQ(alpha_extent(out).count, 0);
  // A zero-sized mask too.
  ASSERT_TRUE(build_cage({}, 0, 0, links_of(links, links), {}, cage));
  EXPECT_TRUE(cage.empty());
}

void expect_failure(const Status& s, const std::string& text) {
  ASSERT_FALSE(s) << "expected failure mentioning '" << text << "'";
  EXPECT_NE(s.error().message.find(text), std::string::npos) << s.error().message;
}

TEST(CageWarp, FailsOnBadOptionsNamingTheField) {
  const Region r = make_region(20, 20, [](int u, int) { return u > 3; });
  const std::vector<Link2d> links = {{{2, 10}, {18, 10}}};
  Cage cage;
  CageOptions o;
  o.cell_px = 1;
  expect_failure(build_cage(r.mask, 20, 20, links_of(links, links), o, cage), "CageOptions::cell_px = 1");
  o = {};
  o.grow_cells = -1;
  expect_failure(build_cage(r.mask, 20, 20, links_of(links, links), o, cage), "CageOptions::grow_cells = -1");
  o = {};
  o.falloff_px = 0.0;
  expect_failure(build_cage(r.mask, 20, 20, links_of(links, links), o, cage), "CageOptions::falloff_px = 0");
  o.falloff_px = std::numeric_limits<double>::quiet_NaN();
  expect_failure(o.validate(), "CageOptions::falloff_px");
}

TEST(CageWarp, FailsOnSizeMismatches) {
  const Region r = make_region(20, 20, [](int u, int) { return u > 3; });
  const std::vector<Link2d> links = {{{2, 10}, {18, 10}}};
  const std::vector<Link2d> two = {{{2, 10}, {18, 10}}, {{2, 12}, {18, 12}}};
  Cage cage;
  expect_failure(build_cage(r.mask, 20, 19, links_of(links, links), {}, cage), "mask has 400 pixels, expected 20 x 19");
  expect_failure(build_cage(r.mask, -20, -20, links_of(links, links), {}, cage), "-20 x -20");
  expect_failure(build_cage(r.mask, 20, 20, links_of(links, two), {}, cage), "1 links in `from` but 2 in `to`");
  expect_failure(build_cage(r.mask, 20, 20, links_of(links, links, {1.0, 1.0}), {}, cage), "2 lateral scales for 1 links");
}

TEST(CageWarp, FailsOnBadLinks) {
  const Region r = make_region(20, 20, [](int u, int) { return u > 3; });
  const std::vector<Link2d> good = {{{2, 10}, {18, 10}}};
  Cage cage;
  expect_failure(build_cage(r.mask, 20, 20, CageLinks{}, {}, cage), "no links");
  std::vector<Link2d> bad = good;
  bad[0].b.y() = std::numeric_limits<double>::quiet_NaN();
  expect_failure(build_cage(r.mask, 20, 20, links_of(bad, good), {}, cage), "link 0 of `from`");
  expect_failure(build_cage(r.mask, 20, 20, links_of(good, bad), {}, cage), "link 0 of `to`");
  bad = {{{2, 10}, {2.5, 10}}};
  expect_failure(build_cage(r.mask, 20, 20, links_of(bad, bad), {}, cage), "0.5 px long");
  expect_failure(build_cage(r.mask, 20, 20, links_of(good, good, {0.0}), {}, cage), "lateral[0] = 0");
  expect_failure(build_cage(r.mask, 20, 20, links_of(good, good, {std::numeric_limits<double>::infinity()}), {}, cage),
                 "lateral[0] = inf");
  // Bad input is reported even for an empty mask, and leaves no stale cage behind.
  ASSERT_TRUE(build_cage(r.mask, 20, 20, links_of(good, good), {}, cage));
  const std::vector<std::uint8_t> empty(400, 0);
  expect_failure(build_cage(empty, 20, 20, CageLinks{}, {}, cage), "no links");
  EXPECT_TRUE(cage.empty());
}

}  // namespace
}  // namespace anatomirror::correct
