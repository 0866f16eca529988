// Secondary layers (the depth camera's grid drawn from the colour render's skinning) and
// reuse_skinning give the same pixels as a renderer of that size of its own; misuse fails
// with a message.
#include <gtest/gtest.h>

#include <memory>
#include <optional>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/gl_context.hpp"

namespace anatomirror::render {
namespace {

using core::JointId;

GlContext* context() {
  static std::unique_ptr<GlContext> c = [] {
    auto r = GlContext::create_headless();
    return r ? std::move(*r) : std::unique_ptr<GlContext>();
  }();
  if (c) (void)c->make_current();
  return c.get();
}

/// The generated light model, built once for the file's tests (null when it cannot be).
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

TEST(SecondaryLayers, MatchARendererOfThatSize) {
  if (!context()) GTEST_SKIP() << "no headless GL";
  const anatomy::AnatomyModel* model = light_model();
  ASSERT_TRUE(model);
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

// The layers are cleared only where their region drew last and can draw now: after the body
// has moved across the image, and turned, each layer equals a fresh renderer's of the new pose
// alone (nothing left behind), mirrored or not, primary and secondary.
TEST(RegionLayers, NothingIsLeftWhereTheBodyWas) {
  if (!context()) GTEST_SKIP() << "no headless GL";
  const anatomy::AnatomyModel* model = light_model();
  ASSERT_TRUE(model);
  const core::CameraModel cam = scale_camera(core::kinect_v2_color(), 480, 270);
  const core::CameraModel depth_cam = core::kinect_v2_depth();
  track::Pose left = model->bind_pose, right = model->bind_pose;
  left.p_root = Eigen::Vector3d(-0.9, -0.2, 2.5);
  right.p_root = Eigen::Vector3d(0.7, -0.1, 2.2);
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitY()));
  right.q_local[0] = turn * right.q_local[0];
  right.q_world[0] = turn * right.q_world[0];
  for (JointId j : core::topological_order()) {
    if (const auto par = core::parent(j)) {
      right.q_world[core::index(j)] = right.q_world[core::index(*par)] * right.q_local[core::index(j)];
    }
  }
  for (bool mirror : {true, false}) {
    RenderSettings s;
    s.camera = cam;
    s.mirror = mirror;
    s.draw_combined = false;
    RenderSettings sd = s;
    sd.camera = depth_cam;
    auto moved = AnatomyRenderer::create(*model, cam.width, cam.height);
    auto fresh = AnatomyRenderer::create(*model, cam.width, cam.height);
    ASSERT_TRUE(moved && fresh);
    ASSERT_TRUE(moved->create_secondary_layers(depth_cam.width, depth_cam.height));
    ASSERT_TRUE(fresh->create_secondary_layers(depth_cam.width, depth_cam.height));
    moved->set_pose(anatomy::skinning_transforms(*model, left));
    ASSERT_TRUE(moved->render(s));
    ASSERT_TRUE(moved->render_secondary_layers(sd));
    moved->set_pose(anatomy::skinning_transforms(*model, right));
    ASSERT_TRUE(moved->render(s));
    ASSERT_TRUE(moved->render_secondary_layers(sd));
    fresh->set_pose(anatomy::skinning_transforms(*model, right));
    ASSERT_TRUE(fresh->render(s));
    ASSERT_TRUE(fresh->render_secondary_layers(sd));
    long drawn = 0;
    for (int r = 0; r < anatomy::kRegionCount; ++r) {
      const auto region = static_cast<anatomy::Region>(r);
      ImageRGBA8 a, b;
      ASSERT_TRUE(moved->read_layer(region, a));
      ASSERT_TRUE(fresh->read_layer(region, b));
      EXPECT_EQ(a.rgba, b.rgba) << "region " << r << (mirror ? " mirrored" : "");
      for (std::size_t i = 3; i < b.rgba.size(); i += 4) drawn += b.rgba[i] != 0;
      ASSERT_TRUE(moved->read_secondary_layer(region, a));
      ASSERT_TRUE(fresh->read_secondary_layer(region, b));
      EXPECT_EQ(a.rgba, b.rgba) << "secondary region " << r << (mirror ? " mirrored" : "");
    }
    EXPECT_GT(drawn, 2000) << "the body must be in view to test anything";
  }
}

}  // namespace
}  // namespace anatomirror::render
