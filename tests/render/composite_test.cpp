#include "anatomirror/render/composite.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace anatomirror::render {
namespace {

ImageRGB8 solid_rgb(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  ImageRGB8 im;
  im.resize(w, h);
  for (std::size_t i = 0; i < im.rgb.size(); i += 3) {
    im.rgb[i] = r;
    im.rgb[i + 1] = g;
    im.rgb[i + 2] = b;
  }
  return im;
}

ImageRGBA8 solid_rgba(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b, std::uint8_t a) {
  ImageRGBA8 im;
  im.resize(w, h);
  for (std::size_t i = 0; i < im.rgba.size(); i += 4) {
    im.rgba[i] = r;
    im.rgba[i + 1] = g;
    im.rgba[i + 2] = b;
    im.rgba[i + 3] = a;
  }
  return im;
}

TEST(Composite, AnalyticPremultipliedOver) {
  const ImageRGB8 frame = solid_rgb(7, 3, 100, 50, 200);
  const ImageRGBA8 overlay = solid_rgba(7, 3, 128, 0, 64, 128);  // premultiplied
  for (const float opacity : {0.0f, 0.25f, 0.5f, 1.0f}) {
    ImageRGB8 out;
    ASSERT_TRUE(composite_over(frame, overlay, opacity, out));
    ASSERT_EQ(out.width, 7);
    ASSERT_EQ(out.height, 3);
    const double a = opacity * 128.0 / 255.0;
    const double expect[3] = {100 * (1 - a) + opacity * 128.0, 50 * (1 - a) + 0.0, 200 * (1 - a) + opacity * 64.0};
    for (int v = 0; v < 3; ++v) {
      for (int u = 0; u < 7; ++u) {
        for (int c = 0; c < 3; ++c) {
          EXPECT_NEAR(out.at(u, v)[c], expect[c], 0.51) << "opacity " << opacity << " channel " << c;
        }
      }
    }
  }
}

TEST(Composite, OpaqueOverlayReplacesAndTransparentKeeps) {
  const ImageRGB8 frame = solid_rgb(4, 4, 10, 20, 30);
  ImageRGBA8 overlay = solid_rgba(4, 4, 0, 0, 0, 0);
  overlay.at(1, 2)[0] = 250;
  overlay.at(1, 2)[1] = 251;
  overlay.at(1, 2)[2] = 252;
  overlay.at(1, 2)[3] = 255;
  ImageRGB8 out;
  ASSERT_TRUE(composite_over(frame, overlay, 1.0f, out));
  EXPECT_EQ(out.at(1, 2)[0], 250);
  EXPECT_EQ(out.at(1, 2)[1], 251);
  EXPECT_EQ(out.at(1, 2)[2], 252);
  EXPECT_EQ(out.at(0, 0)[0], 10);
  EXPECT_EQ(out.at(3, 3)[2], 30);
}

TEST(Composite, InPlaceAndReusesStorage) {
  ImageRGB8 frame = solid_rgb(16, 8, 200, 200, 200);
  const ImageRGBA8 overlay = solid_rgba(16, 8, 255, 0, 0, 255);
  const std::uint8_t* before = frame.rgb.data();
  ASSERT_TRUE(composite_over(frame, overlay, 0.5f, frame));
  EXPECT_EQ(frame.rgb.data(), before);
  EXPECT_NEAR(frame.at(3, 3)[0], 200 * 0.5 + 127.5, 0.51);
  EXPECT_NEAR(frame.at(3, 3)[1], 100, 0.51);
}

TEST(Composite, SeededMatchesFormulaWithEmptyRuns) {
  // Odd width, runs of empty pixels and covered ones, so the run-skipping path and the tail
  // both run; checked against the formula in double precision.
  std::mt19937 rng(11);
  ImageRGB8 frame = solid_rgb(37, 9, 0, 0, 0);
  for (auto& b : frame.rgb) b = static_cast<std::uint8_t>(rng());
  ImageRGBA8 overlay = solid_rgba(37, 9, 0, 0, 0, 0);
  for (int i = 0; i < 37 * 9; ++i) {
    if ((i / 11) % 2 == 0) continue;
    const auto a = static_cast<std::uint8_t>(rng());
    for (int c = 0; c < 3; ++c) overlay.rgba[4 * i + c] = static_cast<std::uint8_t>(rng() % (a + 1));
    overlay.rgba[4 * i + 3] = a;
  }
  for (const float opacity : {0.0f, 0.3f, 0.8f, 1.0f}) {
    ImageRGB8 out;
    ASSERT_TRUE(composite_over(frame, overlay, opacity, out));
    const double o = std::lround(opacity * 256.0) / 256.0;  // the documented 1/256 steps
    for (int i = 0; i < 37 * 9; ++i) {
      const double a = overlay.rgba[4 * i + 3] / 255.0;
      for (int c = 0; c < 3; ++c) {
        const double expect = frame.rgb[3 * i + c] * (1 - o * a) + o * overlay.rgba[4 * i + c];
        ASSERT_NEAR(out.rgb[3 * i + c], expect, 0.51) << "pixel " << i << " opacity " << opacity;
      }
    }
  }
}

TEST(Composite, SizeMismatchFails) {
  const ImageRGB8 frame = solid_rgb(4, 4, 0, 0, 0);
  const ImageRGBA8 overlay = solid_rgba(5, 4, 0, 0, 0, 0);
  ImageRGB8 out;
  const Status s = composite_over(frame, overlay, 1.0f, out);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("4 x 4"), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find("5 x 4"), std::string::npos) << s.error().message;
}

TEST(Composite, OpacityOutOfRangeFails) {
  const ImageRGB8 frame = solid_rgb(2, 2, 0, 0, 0);
  const ImageRGBA8 overlay = solid_rgba(2, 2, 0, 0, 0, 0);
  ImageRGB8 out;
  const Status s = composite_over(frame, overlay, 1.5f, out);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("opacity"), std::string::npos) << s.error().message;
  EXPECT_FALSE(composite_over(frame, overlay, std::nanf(""), out));
  EXPECT_FALSE(composite_over(ImageRGB8{}, ImageRGBA8{}, 0.5f, out));
}

TEST(Composite, FlipHorizontal) {
  ImageRGB8 rgb;
  rgb.resize(3, 2);
  for (int i = 0; i < 18; ++i) rgb.rgb[i] = static_cast<std::uint8_t>(i);
  flip_horizontal(rgb);
  EXPECT_EQ(rgb.at(0, 0)[0], 6);
  EXPECT_EQ(rgb.at(2, 0)[2], 2);
  EXPECT_EQ(rgb.at(1, 1)[1], 13);
  ImageRGBA8 rgba;
  rgba.resize(4, 1);
  for (int i = 0; i < 16; ++i) rgba.rgba[i] = static_cast<std::uint8_t>(i);
  flip_horizontal(rgba);
  EXPECT_EQ(rgba.at(0, 0)[0], 12);
  EXPECT_EQ(rgba.at(0, 0)[3], 15);
  EXPECT_EQ(rgba.at(3, 0)[1], 1);
  flip_horizontal(rgba);
  EXPECT_EQ(rgba.rgba[5], 5);
}

}  // namespace
}  // namespace anatomirror::render
