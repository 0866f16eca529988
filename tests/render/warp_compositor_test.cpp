// WarpCompositor clears, draws and reads back only the box its warp triangles can reach
// (drawn_box): the box itself on known vertex sets, and composites that must equal the
// full-image draw (an identity cage around the body against the regions' full-screen quads,
// and a compositor reused after a larger box against a fresh one).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/render/warp_compositor.hpp"

namespace anatomirror::render {
namespace {

GlContext* context() {
  static std::unique_ptr<GlContext> c = [] {
    auto r = GlContext::create_headless();
    return r ? std::move(*r) : std::unique_ptr<GlContext>();
  }();
  if (c) (void)c->make_current();
  return c.get();
}

const anatomy::AnatomyModel* light_model() {
  static const std::optional<anatomy::AnatomyModel> m = []() -> std::optional<anatomy::AnatomyModel> {
    anatomy::GenerateOptions go;
    go.detail = anatomy::Detail::Light;
    auto r = anatomy::generate_anatomy(anatomy::BodyParameters{}, go);
    if (!r) return std::nullopt;
    return std::move(*r);
  }();
  return m ? &*m : nullptr;
}

/// (dst.x, dst.y, src.x, src.y) per vertex, as the compositor packs them.
std::vector<float> packed(std::initializer_list<std::array<float, 2>> dst) {
  std::vector<float> v;
  for (const auto& d : dst) v.insert(v.end(), {d[0], d[1], d[0], d[1]});
  return v;
}

TEST(DrawnBox, BoundsGrownByAPixelAndClipped) {
  // Centres 10.2 … 20.7 in x, 5 … 8 in y: pixels 10 … 21 and 5 … 8 can be covered, one more
  // either side; x1 and y1 exclusive.
  DrawnBox b = drawn_box(packed({{10.2f, 5.0f}, {20.7f, 8.0f}, {15.0f, 6.0f}}), 100, 50);
  EXPECT_EQ(b.x0, 9);
  EXPECT_EQ(b.y0, 4);
  EXPECT_EQ(b.x1, 23);
  EXPECT_EQ(b.y1, 10);
  EXPECT_FALSE(b.empty());
  // Past the image: clipped to it.
  b = drawn_box(packed({{-30.0f, -2.0f}, {500.0f, 49.4f}}), 100, 50);
  EXPECT_EQ(b.x0, 0);
  EXPECT_EQ(b.y0, 0);
  EXPECT_EQ(b.x1, 100);
  EXPECT_EQ(b.y1, 50);
  // Wholly outside: empty.
  EXPECT_TRUE(drawn_box(packed({{-40.0f, 10.0f}, {-20.0f, 20.0f}}), 100, 50).empty());
  EXPECT_TRUE(drawn_box(packed({{10.0f, 60.0f}, {20.0f, 70.0f}}), 100, 50).empty());
  // No vertices: empty; a vertex that is not finite: the whole image (nothing is assumed).
  EXPECT_TRUE(drawn_box({}, 100, 50).empty());
  b = drawn_box(packed({{10.0f, 10.0f}, {std::numeric_limits<float>::quiet_NaN(), 3.0f}}), 100, 50);
  EXPECT_EQ(b.x0, 0);
  EXPECT_EQ(b.x1, 100);
  EXPECT_EQ(b.y1, 50);
}

struct Scene {
  std::optional<AnatomyRenderer> renderer;
  core::CameraModel camera;
};

/// The light model rendered into 480 × 270 region layers, `dx` m to the side.
void render_scene(Scene& s, double dx) {
  const anatomy::AnatomyModel* model = light_model();
  ASSERT_TRUE(model);
  s.camera = scale_camera(core::kinect_v2_color(), 480, 270);
  if (!s.renderer) {
    auto r = AnatomyRenderer::create(*model, s.camera.width, s.camera.height);
    ASSERT_TRUE(r) << r.error().message;
    s.renderer.emplace(std::move(*r));
  }
  track::Pose pose = model->bind_pose;
  pose.p_root = Eigen::Vector3d(dx, -0.2, 2.5);
  s.renderer->set_pose(anatomy::skinning_transforms(*model, pose));
  RenderSettings settings;
  settings.camera = s.camera;
  settings.draw_combined = false;
  ASSERT_TRUE(s.renderer->render(settings));
}

/// Every region as rendered: warp = false (the full-screen quad), or an identity cage of the
/// rectangle [x0, x1] × [y0, y1] px.
std::array<RegionWarp, anatomy::kRegionCount> identity(std::optional<std::array<float, 4>> rect) {
  std::array<RegionWarp, anatomy::kRegionCount> w;
  for (RegionWarp& g : w) {
    if (!rect) continue;
    const auto [x0, y0, x1, y1] = *rect;
    g.warp = true;
    g.src = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
    g.dst = g.src;
    g.triangles = {{0, 1, 2}, {0, 2, 3}};
  }
  return w;
}

long opaque_pixels(const ImageRGBA8& im) {
  long n = 0;
  for (std::size_t i = 3; i < im.rgba.size(); i += 4) n += im.rgba[i] != 0;
  return n;
}

TEST(WarpCompositor, TheBoxGivesTheFullImagesPixels) {
  if (!context()) GTEST_SKIP() << "no headless GL";
  Scene s;
  render_scene(s, 0.0);
  auto full = WarpCompositor::create(480, 270);
  auto boxed = WarpCompositor::create(480, 270);
  ASSERT_TRUE(full && boxed);
  ImageRGBA8 a, b;
  ASSERT_TRUE(full->compose(*s.renderer, identity(std::nullopt), static_cast<float>(s.camera.fx), a));
  EXPECT_EQ(full->last_box().x1 - full->last_box().x0, 480) << "full-screen quads reach the whole image";
  ASSERT_GT(opaque_pixels(a), 1000);
  // A cage of the body's bounding rectangle (the opaque pixels of the full draw, a pixel more).
  int u0 = 480, u1 = -1, v0 = 270, v1 = -1;
  for (int v = 0; v < 270; ++v) {
    for (int u = 0; u < 480; ++u) {
      if (a.at(u, v)[3] != 0) u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
  }
  const std::array<float, 4> rect{u0 - 1.5f, v0 - 1.5f, u1 + 1.5f, v1 + 1.5f};
  ASSERT_TRUE(boxed->compose(*s.renderer, identity(rect), static_cast<float>(s.camera.fx), b));
  const DrawnBox box = boxed->last_box();
  EXPECT_LT((box.x1 - box.x0) * (box.y1 - box.y0), 480 * 270 / 2) << "the body covers a fraction of the image";
  EXPECT_EQ(a.rgba, b.rgba);
}

TEST(WarpCompositor, NothingIsLeftOutsideASmallerBox) {
  if (!context()) GTEST_SKIP() << "no headless GL";
  Scene s;
  auto reused = WarpCompositor::create(480, 270);
  auto fresh = WarpCompositor::create(480, 270);
  ASSERT_TRUE(reused && fresh);
  ImageRGBA8 a, b;
  // Frame 1: the body on the left, composited whole (and `a` filled with junk afterwards, as a
  // caller may).
  render_scene(s, -0.5);
  ASSERT_TRUE(reused->compose(*s.renderer, identity(std::nullopt), static_cast<float>(s.camera.fx), a));
  std::fill(a.rgba.begin(), a.rgba.end(), std::uint8_t{77});
  // Frame 2: the body on the right, through a cage of the right half only.
  render_scene(s, 0.5);
  const std::array<float, 4> right{239.5f, -0.5f, 479.5f, 269.5f};
  ASSERT_TRUE(reused->compose(*s.renderer, identity(right), static_cast<float>(s.camera.fx), a));
  ASSERT_TRUE(fresh->compose(*s.renderer, identity(right), static_cast<float>(s.camera.fx), b));
  ASSERT_GT(opaque_pixels(b), 1000);
  EXPECT_EQ(a.rgba, b.rgba);
  for (int v = 0; v < 270; v += 7) EXPECT_EQ(a.at(100, v)[3], 0) << "row " << v;
  // No triangles at all: an empty box and an empty image.
  std::array<RegionWarp, anatomy::kRegionCount> none;
  for (RegionWarp& g : none) g.warp = true;
  ASSERT_TRUE(reused->compose(*s.renderer, none, static_cast<float>(s.camera.fx), a));
  EXPECT_TRUE(reused->last_box().empty());
  EXPECT_EQ(opaque_pixels(a), 0);
}

}  // namespace
}  // namespace anatomirror::render
