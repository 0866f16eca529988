#include "anatomirror/core/camera.hpp"

#include <gtest/gtest.h>

namespace anatomirror::core {

TEST(Camera, ProjectsPrincipalPointAndMirrorsX) {
  const CameraModel depth = kinect_v2_depth();
  auto uv = depth.project({0, 0, 2});
  ASSERT_TRUE(uv);
  EXPECT_NEAR(uv->x(), 257.7, 1e-9);
  EXPECT_NEAR(uv->y(), 208.7, 1e-9);
  // +x (a facing person's right side) goes to larger u: the SDK image is mirrored.
  EXPECT_GT(depth.project({0.5, 0, 2})->x(), uv->x());
  EXPECT_LT(depth.project({0, 0.5, 2})->y(), uv->y());
  EXPECT_FALSE(depth.project({0, 0, -1}));
}

TEST(Camera, UnprojectInvertsProject) {
  for (const CameraModel& cam : {kinect_v2_depth(), kinect_v2_color()}) {
    const Eigen::Vector3d p(0.3, -0.4, 2.7);
    auto uv = cam.project(p);
    ASSERT_TRUE(uv);
    EXPECT_TRUE(cam.contains(*uv));
    EXPECT_LT((cam.unproject(*uv, 2.7) - p).norm(), 1e-12);
  }
}

TEST(Camera, DepthToColorMapsTheSamePoint) {
  const CameraModel d = kinect_v2_depth(), c = kinect_v2_color();
  const Eigen::Vector3d p(-0.2, 0.1, 3.0);
  auto uv_c = depth_to_color(d, c, *d.project(p), 3.0);
  ASSERT_TRUE(uv_c);
  EXPECT_LT((*uv_c - *c.project(p)).norm(), 1e-9);
}

}  // namespace anatomirror::core
