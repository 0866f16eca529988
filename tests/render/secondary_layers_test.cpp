// Secondary layers (the depth camera's grid drawn from the colour render's skinning) and
// reuse_skinning give the same pixels as a renderer of that size of its own; misuse fails
// with a message.
#include <gtest/gtest.h>

#include <memory>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/gl_context.hpp"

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

TEST(SecondaryLayers, MatchARendererOfThatSize) {
  if (!context()) GTEST_SKIP() << "no headless GL";
  anatomy::GenerateOptions go;
  go.detail = anatomy::Detail::Light;
  auto model = anatomy::generate_anatomy(anatomy::BodyParameters{}, go);
  ASSERT_TRUE(model) << model.error().message;
  track::Pose pose = model->bind_pose;
  pose.p_root = Eigen::Vector3d(0.0, -0.2, 2.5);
  const auto X = anatomy::skinning_transforms(*model, pose);
  const core::CameraModel depth_cam = core::kinect_v2_depth();
  const core::CameraModel colour_cam = scale_camera(core::kinect_v2_color(), 480, 270);

  auto big = AnatomyRenderer::create(*model, colour_cam.width, colour_cam.height);
  ASSERT_TRUE(big) << big.error().message;
  RenderSettings primary;
  primary.camera = colour_cam;
  primary.draw_combined = false;
  RenderSettings secondary = primary;
  secondary.camera = depth_cam;
  // Before create_secondary_layers, and before any render: clear errors.
  EXPECT_FALSE(big->render_secondary_layers(secondary));
  ASSERT_TRUE(big->create_secondary_layers(depth_cam.width, depth_cam.height));
  EXPECT_FALSE(big->create_secondary_layers(0, 10));
  ASSERT_TRUE(big->create_secondary_layers(depth_cam.width, depth_cam.height));
  big->set_pose(X);
  EXPECT_FALSE(big->render_secondary_layers(secondary)) << "no render() for this pose yet";
  ASSERT_TRUE(big->render(primary));
  RenderSettings wrong = secondary;
  wrong.camera = colour_cam;
  EXPECT_FALSE(big->render_secondary_layers(wrong)) << "camera of the wrong size";
  ASSERT_TRUE(big->render_secondary_layers(secondary));

  auto small = AnatomyRenderer::create(*model, depth_cam.width, depth_cam.height);
  ASSERT_TRUE(small) << small.error().message;
  small->set_pose(X);
  ASSERT_TRUE(small->render(secondary));
  long anatomy_px = 0;
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    ImageRGBA8 a, b;
    DepthImage da, db;
    ASSERT_TRUE(big->read_secondary_layer(static_cast<anatomy::Region>(r), a, &da));
    ASSERT_TRUE(small->read_layer(static_cast<anatomy::Region>(r), b, &db));
    ASSERT_EQ(a.width, depth_cam.width);
    EXPECT_EQ(a.rgba, b.rgba) << "region " << r;
    for (std::size_t i = 0; i < da.depth_m.size(); ++i) {
      if (std::isfinite(db.depth_m[i])) {
        ASSERT_NEAR(da.depth_m[i], db.depth_m[i], 1e-4) << "region " << r << " pixel " << i;
      }
    }
    for (std::size_t i = 3; i < a.rgba.size(); i += 4) anatomy_px += a.rgba[i] != 0;
  }
  EXPECT_GT(anatomy_px, 5000);

  // The primary layers are still the colour camera's, and a second render() of the same pose
  // with reuse_skinning draws the same image.
  ImageRGBA8 first, again;
  ASSERT_TRUE(big->read_layer(anatomy::Region::HeadTorso, first));
  RenderSettings reuse = primary;
  reuse.reuse_skinning = true;
  ASSERT_TRUE(big->render(reuse));
  ASSERT_TRUE(big->read_layer(anatomy::Region::HeadTorso, again));
  EXPECT_EQ(first.width, colour_cam.width);
  EXPECT_EQ(first.rgba, again.rgba);
  // A new pose invalidates the secondary layers until drawn again.
  big->set_pose(X);
  ImageRGBA8 stale;
  ASSERT_TRUE(big->render(primary));
  EXPECT_FALSE(big->read_secondary_layer(anatomy::Region::HeadTorso, stale));
}

}  // namespace
}  // namespace anatomirror::render
