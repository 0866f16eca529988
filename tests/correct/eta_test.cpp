// η (paper §5) on hand-made layers and body indices: its definition, the coverage that keeps a
// shrinking anatomy from looking good, and bad sizes.
#include <gtest/gtest.h>

#include <cmath>

#include "anatomirror/correct/eta.hpp"

namespace anatomirror::correct {
namespace {

using Layers = std::array<render::ImageRGBA8, anatomy::kRegionCount>;

Layers empty_layers(int w, int h) {
  Layers l;
  for (auto& img : l) {
    img.resize(w, h);
    std::fill(img.rgba.begin(), img.rgba.end(), 0);
  }
  return l;
}

void fill(render::ImageRGBA8& img, int u0, int v0, int u1, int v1) {
  for (int v = v0; v < v1; ++v) {
    for (int u = u0; u < u1; ++u) img.at(u, v)[3] = 255;
  }
}

core::BodyIndexImage user_box(int w, int h, int u0, int v0, int u1, int v1) {
  core::BodyIndexImage b;
  b.resize(w, h);
  std::fill(b.index.begin(), b.index.end(), core::BodyIndexImage::kNoBody);
  for (int v = v0; v < v1; ++v) {
    for (int u = u0; u < u1; ++u) b.index[static_cast<std::size_t>(v) * w + u] = 0;
  }
  return b;
}

TEST(Eta, IsTheShareOfAnatomyPixelsOnTheUser) {
  Layers l = empty_layers(40, 30);
  fill(l[0], 10, 10, 20, 20);  // 100 px, all on the user
  fill(l[1], 25, 10, 35, 20);  // 100 px, half on the user (u < 30)
  const auto b = user_box(40, 30, 5, 5, 30, 25);
  auto e = measure_eta(l, b, 0);
  ASSERT_TRUE(e);
  EXPECT_DOUBLE_EQ(e->eta[0], 1.0);
  EXPECT_DOUBLE_EQ(e->eta[1], 0.5);
  EXPECT_TRUE(std::isnan(e->eta[2]));
  EXPECT_DOUBLE_EQ(e->eta_all, 150.0 / 200.0);
  EXPECT_EQ(e->user_pixels, 25 * 20);
  EXPECT_DOUBLE_EQ(e->coverage, 150.0 / 500.0);
}

TEST(Eta, ShrinkingRaisesEtaButNotCoverage) {
  const auto b = user_box(40, 30, 5, 5, 30, 25);
  Layers big = empty_layers(40, 30), small = empty_layers(40, 30);
  fill(big[0], 3, 3, 32, 27);
  fill(small[0], 15, 12, 20, 17);
  auto eb = measure_eta(big, b, 0), es = measure_eta(small, b, 0);
  ASSERT_TRUE(eb && es);
  EXPECT_GT(es->eta_all, eb->eta_all);
  EXPECT_LT(es->coverage, eb->coverage);
}

TEST(Eta, OtherSlotsAreNotTheUserAndSizesMustMatch) {
  Layers l = empty_layers(8, 8);
  fill(l[0], 0, 0, 8, 8);
  auto b = user_box(8, 8, 0, 0, 8, 8);
  auto e = measure_eta(l, b, 1);
  ASSERT_TRUE(e);
  EXPECT_DOUBLE_EQ(e->eta[0], 0.0);
  EXPECT_TRUE(std::isnan(e->coverage));
  Layers wrong = empty_layers(8, 7);
  auto bad = measure_eta(wrong, b, 0);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("8 x 7"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace anatomirror::correct
