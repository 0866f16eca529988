// Renderer tests on a headless context (Mesa llvmpipe here); they skip when none can be made.
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/gl_context.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "anatomirror/core/dual_quaternion.hpp"
#include "support/data.hpp"

namespace anatomirror::render {
namespace {

using anatomy::Region;
using anatomy::System;
using core::JointId;

// ---------------------------------------------------------------------------------------------
// Context and procedural models

GlContext* shared_context(std::string* why) {
  static std::string reason;
  static std::unique_ptr<GlContext> context = [] {
    auto c = GlContext::create_headless();
    if (!c) {
      reason = c.error().message;
      return std::unique_ptr<GlContext>();
    }
    return std::move(*c);
  }();
  if (why != nullptr) *why = reason;
  if (context) (void)context->make_current();
  return context.get();
}

#define REQUIRE_GL()                                                             \
  do {                                                                           \
    std::string why_;                                                            \
    if (shared_context(&why_) == nullptr) GTEST_SKIP() << "no headless GL: " << why_; \
  } while (0)

/// Flips triangles whose normal points toward `centre` (for star-shaped test solids).
void orient_outward(anatomy::Mesh& m, const Eigen::Vector3f& centre) {
  for (auto& t : m.triangles) {
    const Eigen::Vector3f a = m.positions[t[0]], b = m.positions[t[1]], c = m.positions[t[2]];
    if ((b - a).cross(c - a).dot((a + b + c) / 3.0f - centre) < 0) std::swap(t[1], t[2]);
  }
}

anatomy::Mesh box(const Eigen::Vector3f& centre, const Eigen::Vector3f& half) {
  anatomy::Mesh m;
  for (int axis = 0; axis < 3; ++axis) {
    for (const float sign : {-1.0f, 1.0f}) {
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = sign;
      const Eigen::Vector3f u = Eigen::Vector3f::Unit((axis + 1) % 3);
      const Eigen::Vector3f v = Eigen::Vector3f::Unit((axis + 2) % 3);
      const auto base = static_cast<std::uint32_t>(m.positions.size());
      for (const auto& [a, b] : {std::pair(-1.f, -1.f), std::pair(1.f, -1.f), std::pair(1.f, 1.f), std::pair(-1.f, 1.f)}) {
        m.positions.push_back(centre + (n + a * u + b * v).cwiseProduct(half));
        m.normals.push_back(n);
      }
      m.triangles.push_back({base, base + 1, base + 2});
      m.triangles.push_back({base, base + 2, base + 3});
    }
  }
  orient_outward(m, centre);
  return m;
}

anatomy::Mesh sphere(const Eigen::Vector3f& centre, float radius, int rings = 12, int segments = 16) {
  anatomy::Mesh m;
  for (int i = 0; i <= rings; ++i) {
    const float phi = float(M_PI) * i / rings;
    for (int k = 0; k < segments; ++k) {
      const float th = 2.0f * float(M_PI) * k / segments;
      const Eigen::Vector3f n(std::sin(phi) * std::cos(th), std::cos(phi), std::sin(phi) * std::sin(th));
      m.positions.push_back(centre + radius * n);
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int k = 0; k < segments; ++k) {
      const auto a = static_cast<std::uint32_t>(i * segments + k);
      const auto b = static_cast<std::uint32_t>(i * segments + (k + 1) % segments);
      const auto c = b + segments;
      const auto d = a + segments;
      m.triangles.push_back({a, b, c});
      m.triangles.push_back({a, c, d});
    }
  }
  orient_outward(m, centre);
  m.compute_normals();
  return m;
}

/// A capped cylinder from `a` to `b`, `rings` + 1 rings along it.
anatomy::Mesh cylinder(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float radius, int rings = 8,
                       int segments = 16) {
  anatomy::Mesh m;
  const Eigen::Vector3f d = (b - a).normalized();
  const Eigen::Vector3f e1 = d.unitOrthogonal();
  const Eigen::Vector3f e2 = d.cross(e1);
  for (int i = 0; i <= rings; ++i) {
    const Eigen::Vector3f c = a + (b - a) * (float(i) / rings);
    for (int k = 0; k < segments; ++k) {
      const float th = 2.0f * float(M_PI) * k / segments;
      m.positions.push_back(c + radius * (std::cos(th) * e1 + std::sin(th) * e2));
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int k = 0; k < segments; ++k) {
      const auto p = static_cast<std::uint32_t>(i * segments + k);
      const auto q = static_cast<std::uint32_t>(i * segments + (k + 1) % segments);
      m.triangles.push_back({p, q, q + segments});
      m.triangles.push_back({p, q + segments, p + segments});
    }
  }
  const Eigen::Vector3f mid = (a + b) / 2;
  for (int end = 0; end < 2; ++end) {
    const auto centre = static_cast<std::uint32_t>(m.positions.size());
    m.positions.push_back(end == 0 ? a : b);
    const std::uint32_t ring = end == 0 ? 0 : rings * segments;
    for (int k = 0; k < segments; ++k) {
      m.triangles.push_back({centre, ring + k, ring + (k + 1) % segments});
    }
  }
  // Outward relative to the nearest axis point, so long cylinders orient correctly.
  for (auto& t : m.triangles) {
    const Eigen::Vector3f p0 = m.positions[t[0]], p1 = m.positions[t[1]], p2 = m.positions[t[2]];
    const Eigen::Vector3f c = (p0 + p1 + p2) / 3.0f;
    const float s = std::clamp((c - a).dot(d), 0.0f, (b - a).norm());
    Eigen::Vector3f out = c - (a + s * d);
    if (out.norm() < 1e-4f) out = (c - mid);
    if ((p1 - p0).cross(p2 - p0).dot(out) < 0) std::swap(t[1], t[2]);
  }
  m.compute_normals();
  return m;
}

anatomy::Structure rigid(std::string name, System system, Region region, JointId segment, anatomy::Mesh mesh) {
  anatomy::Structure s;
  s.name = std::move(name);
  s.system = system;
  s.region = region;
  s.segment = segment;
  s.mesh = std::move(mesh);
  anatomy::VertexWeights w;
  w.joint = {static_cast<std::uint8_t>(core::index(segment)), 0, 0, 0};
  s.weights.assign(s.mesh.positions.size(), w);
  return s;
}

std::array<Eigen::Isometry3d, core::kJointCount> identity_pose() {
  std::array<Eigen::Isometry3d, core::kJointCount> X;
  X.fill(Eigen::Isometry3d::Identity());
  return X;
}

/// A small body at 2.5 m in front of the camera, built directly in D (identity skinning).
/// Structure order: 0 torso bone, 1 heart organ, 2 left arm muscle, 3 right arm bone,
/// 4 left leg muscle, 5 right leg bone, 6 torso skin.
anatomy::AnatomyModel test_body() {
  anatomy::AnatomyModel m;
  const float z = 2.5f;
  m.structures.push_back(rigid("torso", System::Bone, Region::HeadTorso, JointId::SpineMid,
                               box({0.0f, 0.1f, z}, {0.15f, 0.25f, 0.08f})));
  m.structures.push_back(rigid("heart", System::Organ, Region::HeadTorso, JointId::SpineShoulder,
                               sphere({-0.05f, 0.2f, z - 0.12f}, 0.06f)));
  // The Kinect image is mirrored: the subject's left (−x in D) appears on the image's left.
  m.structures.push_back(rigid("left arm", System::Muscle, Region::LeftArm, JointId::ElbowLeft,
                               cylinder({-0.12f, 0.3f, z - 0.1f}, {-0.45f, 0.0f, z - 0.15f}, 0.05f)));
  m.structures.push_back(rigid("right arm", System::Bone, Region::RightArm, JointId::ElbowRight,
                               cylinder({0.2f, 0.3f, z}, {0.45f, 0.0f, z}, 0.03f)));
  m.structures.push_back(rigid("left leg", System::Muscle, Region::LeftLeg, JointId::KneeLeft,
                               cylinder({-0.08f, -0.2f, z}, {-0.1f, -0.7f, z}, 0.06f)));
  m.structures.push_back(rigid("right leg", System::Bone, Region::RightLeg, JointId::KneeRight,
                               box({0.09f, -0.45f, z}, {0.04f, 0.25f, 0.04f})));
  m.structures.push_back(rigid("torso skin", System::Skin, Region::HeadTorso, JointId::SpineMid,
                               box({0.0f, 0.1f, z}, {0.19f, 0.3f, 0.12f})));
  return m;
}

/// The pixel of point p_D (rounded), for settings' camera.
Eigen::Vector2i pixel_of(const core::CameraModel& c, const Eigen::Vector3d& p_D) {
  const auto uv = c.project(p_D);
  return {static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y()))};
}

int covered(const ImageRGBA8& im) {
  int n = 0;
  for (std::size_t i = 3; i < im.rgba.size(); i += 4) n += im.rgba[i] > 0;
  return n;
}

// ---------------------------------------------------------------------------------------------
// Bad input

TEST(AnatomyRenderer, BadSizeFails) {
  REQUIRE_GL();
  const anatomy::AnatomyModel model = test_body();
  for (const auto& [w, h] : {std::pair(0, 120), std::pair(160, -1), std::pair(-5, -5)}) {
    auto r = AnatomyRenderer::create(model, w, h);
    ASSERT_FALSE(r) << w << " x " << h;
    EXPECT_NE(r.error().message.find("size"), std::string::npos) << r.error().message;
  }
}

TEST(AnatomyRenderer, BadJointIndexFails) {
  REQUIRE_GL();
  anatomy::AnatomyModel model = test_body();
  model.structures[2].weights[5].joint[1] = 25;
  model.structures[2].weights[5].weight = {0.5f, 0.5f, 0.0f, 0.0f};
  auto r = AnatomyRenderer::create(model, 160, 120);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("left arm"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("joint 25"), std::string::npos) << r.error().message;
}

TEST(AnatomyRenderer, MissingWeightsFail) {
  REQUIRE_GL();
  anatomy::AnatomyModel model = test_body();
  model.structures[1].weights.clear();
  auto r = AnatomyRenderer::create(model, 160, 120);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("heart"), std::string::npos) << r.error().message;
}

TEST(AnatomyRenderer, CameraSizeMismatchAndBadSettingsFail) {
  REQUIRE_GL();
  auto r = AnatomyRenderer::create(test_body(), 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  RenderSettings s;  // 1920 x 1080 camera
  Status st = r->render(s);
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("scale_camera"), std::string::npos) << st.error().message;
  s.camera = scale_camera(s.camera, 160, 120);
  s.near_m = -1;
  st = r->render(s);
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("near_m = -1"), std::string::npos) << st.error().message;
  s.near_m = 0.1;
  s.colours[2][0] = 2.0f;
  EXPECT_FALSE(r->render(s));
  EXPECT_FALSE(r->draw_skeleton(core::JointPositions{}));  // no successful render yet
}

// ---------------------------------------------------------------------------------------------
// (a) Projection: pixels land where CameraModel::project says

void expect_box_where_projected(const core::CameraModel& cam, bool mirror, const Eigen::Vector3f& centre,
                                float half, const ImageRGBA8& im) {
  double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p = (centre + half * Eigen::Vector3f(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1)).cast<double>();
    Eigen::Vector2d uv = *cam.project(p);
    if (!mirror) uv.x() = cam.width - 1 - uv.x();
    umin = std::min(umin, uv.x());
    umax = std::max(umax, uv.x());
    vmin = std::min(vmin, uv.y());
    vmax = std::max(vmax, uv.y());
  }
  int pu0 = 1 << 30, pu1 = -1, pv0 = 1 << 30, pv1 = -1;
  for (int v = std::max(0, int(vmin) - 5); v < std::min(im.height, int(vmax) + 6); ++v) {
    for (int u = std::max(0, int(umin) - 5); u < std::min(im.width, int(umax) + 6); ++u) {
      if (im.at(u, v)[3] == 0) continue;
      pu0 = std::min(pu0, u);
      pu1 = std::max(pu1, u);
      pv0 = std::min(pv0, v);
      pv1 = std::max(pv1, v);
    }
  }
  ASSERT_GE(pu1, 0) << "box at " << centre.transpose() << " not drawn";
  EXPECT_NEAR(pu0, umin, 1.0) << "mirror " << mirror;
  EXPECT_NEAR(pu1, umax, 1.0) << "mirror " << mirror;
  EXPECT_NEAR(pv0, vmin, 1.0) << "mirror " << mirror;
  EXPECT_NEAR(pv1, vmax, 1.0) << "mirror " << mirror;
  EXPECT_EQ(covered(im) > 0, true);
}

TEST(AnatomyRenderer, ProjectionMatchesCameraModelAt1080p) {
  REQUIRE_GL();
  const std::array<Eigen::Vector3f, 3> centres{Eigen::Vector3f(0.3f, -0.2f, 2.0f), Eigen::Vector3f(-0.8f, 0.45f, 1.8f),
                                               Eigen::Vector3f(0.05f, 0.5f, 3.1f)};
  const float half = 0.01f;
  anatomy::AnatomyModel model;
  for (std::size_t i = 0; i < centres.size(); ++i) {
    model.structures.push_back(rigid("cube" + std::to_string(i), System::Bone, Region::HeadTorso, JointId::SpineBase,
                                     box(centres[i], Eigen::Vector3f::Constant(half))));
  }
  auto r = AnatomyRenderer::create(model, 1920, 1080);
  ASSERT_TRUE(r) << r.error().message;
  r->set_pose(identity_pose());
  ImageRGBA8 im;
  DepthImage depth;
  for (const bool mirror : {true, false}) {
    RenderSettings s;
    s.mirror = mirror;
    ASSERT_TRUE(r->render(s));
    ASSERT_TRUE(r->read_combined(im, &depth));
    for (const auto& c : centres) expect_box_where_projected(s.camera, mirror, c, half, im);
    // Depth of the front face at the projected centre: z − half.
    Eigen::Vector2i px = pixel_of(s.camera, centres[0].cast<double>());
    if (!mirror) px.x() = 1919 - px.x();
    EXPECT_NEAR(depth.at(px.x(), px.y()), centres[0].z() - half, 1e-4);
    EXPECT_TRUE(std::isinf(depth.at(0, 0)));
  }
}

TEST(AnatomyRenderer, ScaledCameraKeepsPixelCentres) {
  const core::CameraModel full = core::kinect_v2_color();
  const core::CameraModel half = scale_camera(full, 960, 540);
  const Eigen::Vector3d p(0.3, -0.2, 2.0);
  const Eigen::Vector2d a = *full.project(p);
  const Eigen::Vector2d b = *half.project(p);
  EXPECT_NEAR(b.x() + 0.5, (a.x() + 0.5) / 2, 1e-9);
  EXPECT_NEAR(b.y() + 0.5, (a.y() + 0.5) / 2, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// (b) GPU skinning against the CPU reference (transform feedback)

TEST(AnatomyRenderer, GpuSkinningMatchesCpuReference) {
  REQUIRE_GL();
  anatomy::AnatomyModel model;
  anatomy::Structure arm = rigid("twisted arm", System::Muscle, Region::LeftArm, JointId::ShoulderLeft,
                                 cylinder({0.2f, 1.4f, 0.0f}, {0.75f, 1.4f, 0.0f}, 0.05f, 24, 24));
  arm.rigid = false;
  const std::array<std::uint8_t, 4> joints{4, 5, 6, 20};
  for (std::size_t v = 0; v < arm.mesh.positions.size(); ++v) {
    const Eigen::Vector3f& p = arm.mesh.positions[v];
    const float t = std::clamp((p.x() - 0.2f) / 0.55f, 0.0f, 1.0f);
    const float th = std::atan2(p.z(), p.y() - 1.4f);
    std::array<float, 4> w{1.0f - t, t, 0.3f * std::sin(th) * std::sin(th), 0.1f + 0.1f * t};
    const float sum = w[0] + w[1] + w[2] + w[3];
    anatomy::VertexWeights vw;
    vw.joint = joints;
    for (int k = 0; k < 4; ++k) vw.weight[k] = w[k] / sum;
    arm.weights[v] = vw;
  }
  model.structures.push_back(rigid("rib", System::Bone, Region::HeadTorso, JointId::SpineMid,
                                   box({0.0f, 1.2f, 0.0f}, {0.1f, 0.02f, 0.05f})));
  model.structures.push_back(arm);

  // A twisted pose: large rotations about the arm axis, some past 180° apart.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  auto X = identity_pose();
  for (int j = 0; j < core::kJointCount; ++j) {
    const Eigen::Vector3d axis = Eigen::Vector3d(uni(rng), uni(rng), uni(rng)).normalized();
    X[j] = Eigen::Translation3d(0.1 * uni(rng), 0.1 * uni(rng), 2.0 + 0.1 * uni(rng)) *
           Eigen::AngleAxisd(0.6 * uni(rng), axis);
  }
  X[5] = X[4] * Eigen::AngleAxisd(150.0 * M_PI / 180.0, Eigen::Vector3d::UnitX());
  X[6] = X[4] * Eigen::AngleAxisd(-170.0 * M_PI / 180.0, Eigen::Vector3d::UnitX());
  // The hemisphere check must matter for this pose: some influence is antipodal to the first.
  {
    const auto q4 = core::DualQuaternion::from_isometry(X[4]).real;
    bool antipodal = false;
    for (int j : {5, 6, 20}) antipodal |= core::DualQuaternion::from_isometry(X[j]).real.coeffs().dot(q4.coeffs()) < 0;
    ASSERT_TRUE(antipodal) << "test pose does not exercise the antipodality check";
  }

  auto r = AnatomyRenderer::create(model, 64, 48);
  ASSERT_TRUE(r) << r.error().message;
  r->set_pose(X);
  std::vector<Eigen::Vector3f> gpu;
  double max_diff_between_methods = 0;
  std::vector<Eigen::Vector3f> lbs_gpu;
  for (const auto method : {anatomy::Skinning::Linear, anatomy::Skinning::DualQuaternion}) {
    const Status st = r->skinned_positions(method, gpu);
    ASSERT_TRUE(st) << st.error().message;
    ASSERT_EQ(gpu.size(), model.vertex_count());
    double max_err = 0;
    for (int s = 0; s < 2; ++s) {
      const auto cpu = anatomy::skin_structure(model.structures[s], X, method);
      for (std::size_t v = 0; v < cpu.size(); ++v) {
        max_err = std::max<double>(max_err, (gpu[r->vertex_offset(s) + v] - cpu[v]).norm());
      }
    }
    EXPECT_LT(max_err, 1e-4) << (method == anatomy::Skinning::Linear ? "LBS" : "DQS");
    std::printf("%s: max |GPU - CPU| = %.3g m over %zu vertices\n",
                method == anatomy::Skinning::Linear ? "LBS" : "DQS", max_err, gpu.size());
    if (method == anatomy::Skinning::Linear) {
      lbs_gpu = gpu;
    } else {
      for (std::size_t v = 0; v < gpu.size(); ++v) {
        max_diff_between_methods = std::max<double>(max_diff_between_methods, (gpu[v] - lbs_gpu[v]).norm());
      }
    }
  }
  EXPECT_GT(max_diff_between_methods, 0.005) << "LBS and DQS should differ under a twist";
}

// ---------------------------------------------------------------------------------------------
// (c) Golden image

bool read_pnm(const std::filesystem::path& path, int channels, int& w, int& h, std::vector<std::uint8_t>& data) {
  std::ifstream f(path, std::ios::binary);
  std::string magic;
  int maxval = 0;
  if (!(f >> magic >> w >> h >> maxval) || magic != (channels == 3 ? "P6" : "P5") || maxval != 255) return false;
  f.get();
  data.resize(static_cast<std::size_t>(w) * h * channels);
  return static_cast<bool>(f.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(data.size())));
}

void write_pnm(const std::filesystem::path& path, int channels, int w, int h, const std::vector<std::uint8_t>& data) {
  std::ofstream f(path, std::ios::binary);
  f << (channels == 3 ? "P6" : "P5") << "\n" << w << " " << h << "\n255\n";
  f.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size()));
}

/// Premultiplied RGB (the image over black) and alpha, as P6 and P5.
void split(const ImageRGBA8& im, std::vector<std::uint8_t>& rgb, std::vector<std::uint8_t>& alpha) {
  const std::size_t n = static_cast<std::size_t>(im.width) * im.height;
  rgb.resize(n * 3);
  alpha.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) rgb[3 * i + c] = im.rgba[4 * i + c];
    alpha[i] = im.rgba[4 * i + 3];
  }
}

RenderSettings small_settings(int w = 160, int h = 120) {
  RenderSettings s;
  s.camera = scale_camera(core::kinect_v2_color(), w, h);
  s.systems = {true, true, true, true};
  return s;
}

TEST(AnatomyRenderer, GoldenImage160x120) {
  REQUIRE_GL();
  auto r = AnatomyRenderer::create(test_body(), 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  auto X = identity_pose();
  // Bend the left arm a little about its shoulder end so the golden covers posing too.
  const Eigen::Vector3d shoulder(-0.12, 0.3, 2.4);
  X[core::index(JointId::ElbowLeft)] =
      Eigen::Translation3d(shoulder) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(-shoulder);
  r->set_pose(X);
  ASSERT_TRUE(r->render(small_settings()));
  ImageRGBA8 im;
  ASSERT_TRUE(r->read_combined(im));
  std::vector<std::uint8_t> rgb, alpha;
  split(im, rgb, alpha);

  const std::filesystem::path dir = std::filesystem::path(__FILE__).parent_path() / "golden";
  const auto rgb_path = dir / "body_160x120.ppm";
  const auto alpha_path = dir / "body_160x120_alpha.pgm";
  const char* update = std::getenv("ANATOMIRROR_UPDATE_GOLDEN");
  if ((update != nullptr && std::string(update) == "1") || !std::filesystem::exists(rgb_path) ||
      !std::filesystem::exists(alpha_path)) {
    std::filesystem::create_directories(dir);
    write_pnm(rgb_path, 3, 160, 120, rgb);
    write_pnm(alpha_path, 1, 160, 120, alpha);
    std::printf("wrote golden images %s and %s\n", rgb_path.c_str(), alpha_path.c_str());
    return;
  }
  int w = 0, h = 0;
  std::vector<std::uint8_t> g_rgb, g_alpha;
  ASSERT_TRUE(read_pnm(rgb_path, 3, w, h, g_rgb)) << rgb_path;
  ASSERT_EQ(w, 160);
  ASSERT_EQ(h, 120);
  ASSERT_TRUE(read_pnm(alpha_path, 1, w, h, g_alpha)) << alpha_path;
  // Per-pixel tolerance: differences above 12 levels (rasteriser edge rules, shading precision
  // across Mesa versions) on at most 0.5 % of the pixels, none above 12 in the mean.
  int bad = 0;
  double sum = 0;
  for (std::size_t i = 0; i < g_alpha.size(); ++i) {
    int d = std::abs(int(alpha[i]) - int(g_alpha[i]));
    for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(rgb[3 * i + c]) - int(g_rgb[3 * i + c])));
    bad += d > 12;
    sum += d;
  }
  const auto out = test::scratch_dir("golden");
  if (bad > 96) {
    write_pnm(out / "actual.ppm", 3, 160, 120, rgb);
    write_pnm(out / "actual_alpha.pgm", 1, 160, 120, alpha);
  }
  EXPECT_LE(bad, 96) << "pixels off by more than 12 levels; actual written to " << out
                     << " (ANATOMIRROR_UPDATE_GOLDEN=1 regenerates)";
  EXPECT_LT(sum / g_alpha.size(), 1.0);
}

// ---------------------------------------------------------------------------------------------
// (d) Region layers

TEST(AnatomyRenderer, LeftArmAppearsOnlyInItsLayer) {
  REQUIRE_GL();
  anatomy::AnatomyModel model = test_body();
  model.structures.pop_back();  // no skin: the arm is the nearest surface where it is
  auto r = AnatomyRenderer::create(model, 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  r->set_pose(identity_pose());
  RenderSettings s = small_settings();
  ASSERT_TRUE(r->render(s));

  anatomy::AnatomyModel arm_only;
  arm_only.structures.push_back(model.structures[2]);
  auto ra = AnatomyRenderer::create(arm_only, 160, 120);
  ASSERT_TRUE(ra) << ra.error().message;
  ra->set_pose(identity_pose());
  ASSERT_TRUE(ra->render(s));
  ImageRGBA8 arm_alone, arm_layer, layer, combined;
  DepthImage arm_depth, torso_depth;
  ASSERT_TRUE(ra->read_combined(arm_alone));
  ASSERT_TRUE(r->read_layer(Region::LeftArm, arm_layer, &arm_depth));
  ASSERT_TRUE(r->read_combined(combined));
  ASSERT_GT(covered(arm_layer), 50);
  // Same coverage (colours differ: the per-structure variation hashes the structure index).
  int differ = 0;
  for (std::size_t i = 3; i < arm_layer.rgba.size(); i += 4) differ += arm_layer.rgba[i] != arm_alone.rgba[i];
  EXPECT_EQ(differ, 0) << "the left-arm layer holds exactly the arm";

  // The torso layer holds the torso also behind the arm (occluded in the combined image).
  ASSERT_TRUE(r->read_layer(Region::HeadTorso, layer, &torso_depth));
  const Eigen::Vector2i px = pixel_of(s.camera, Eigen::Vector3d(-0.135, 0.2865, 2.4));
  ASSERT_GT(arm_layer.at(px.x(), px.y())[3], 0);
  EXPECT_GT(layer.at(px.x(), px.y())[3], 0);
  EXPECT_LT(arm_depth.at(px.x(), px.y()), torso_depth.at(px.x(), px.y()));
  for (int c = 0; c < 4; ++c) EXPECT_EQ(combined.at(px.x(), px.y())[c], arm_layer.at(px.x(), px.y())[c]);

  // Each other structure is in its own region's layer only; no layer holds another's pixels.
  for (const Region other : {Region::RightArm, Region::LeftLeg, Region::RightLeg}) {
    ASSERT_TRUE(r->read_layer(other, layer));
    for (std::size_t i = 3; i < layer.rgba.size(); i += 4) {
      if (arm_alone.rgba[i] > 0) {
        ASSERT_EQ(layer.rgba[i], 0) << anatomy::name(other);
      }
    }
    EXPECT_GT(covered(layer), 10) << anatomy::name(other);
  }
}

// ---------------------------------------------------------------------------------------------
// (e) Systems toggle, (f) picking

TEST(AnatomyRenderer, SystemsToggleHidesMuscles) {
  REQUIRE_GL();
  anatomy::AnatomyModel model = test_body();
  auto r = AnatomyRenderer::create(model, 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  r->set_pose(identity_pose());
  RenderSettings s = small_settings();
  s.systems[int(System::Skin)] = false;
  ASSERT_TRUE(r->render(s));
  ImageRGBA8 arm, leg, combined_on, combined_off;
  ASSERT_TRUE(r->read_layer(Region::LeftArm, arm));
  ASSERT_TRUE(r->read_layer(Region::LeftLeg, leg));
  ASSERT_TRUE(r->read_combined(combined_on));
  EXPECT_GT(covered(arm), 50);
  EXPECT_GT(covered(leg), 50);
  const Eigen::Vector2i leg_px = pixel_of(s.camera, Eigen::Vector3d(-0.09, -0.45, 2.44));
  EXPECT_EQ(r->pick(leg_px.x(), leg_px.y()), 4);

  s.systems[int(System::Muscle)] = false;
  ASSERT_TRUE(r->render(s));
  ASSERT_TRUE(r->read_layer(Region::LeftArm, arm));
  ASSERT_TRUE(r->read_layer(Region::LeftLeg, leg));
  ASSERT_TRUE(r->read_combined(combined_off));
  EXPECT_EQ(covered(arm), 0) << "muscles off: the left arm (a muscle) must vanish";
  EXPECT_EQ(covered(leg), 0);
  EXPECT_LT(covered(combined_off), covered(combined_on));
  EXPECT_EQ(r->pick(leg_px.x(), leg_px.y()), -1);
}

TEST(AnatomyRenderer, PickReturnsStructureIndex) {
  REQUIRE_GL();
  anatomy::AnatomyModel model = test_body();
  auto r = AnatomyRenderer::create(model, 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->pick(80, 60), -1) << "before any render";
  r->set_pose(identity_pose());
  for (const bool mirror : {true, false}) {
    RenderSettings s = small_settings();
    s.systems[int(System::Skin)] = false;
    s.mirror = mirror;
    ASSERT_TRUE(r->render(s));
    const std::array<std::pair<int, Eigen::Vector3d>, 6> probes{{
        {0, {0.1, 0.0, 2.4}},       // torso, away from the heart
        {1, {-0.05, 0.2, 2.3}},     // heart, in front of the torso
        {2, {-0.35, 0.09, 2.3}},    // left arm
        {3, {0.35, 0.12, 2.45}},    // right arm
        {4, {-0.09, -0.5, 2.44}},   // left leg
        {5, {0.09, -0.55, 2.44}},   // right leg
    }};
    for (const auto& [index, p] : probes) {
      Eigen::Vector2i px = pixel_of(s.camera, p);
      if (!mirror) px.x() = 159 - px.x();
      EXPECT_EQ(r->pick(px.x(), px.y()), index) << model.structures[index].name << " mirror " << mirror;
    }
    EXPECT_EQ(r->pick(2, 2), -1);
    EXPECT_EQ(r->pick(-1, 5), -1);
    EXPECT_EQ(r->pick(160, 5), -1);
  }
  // With the skin on, the skin is the nearest surface over the torso.
  RenderSettings s = small_settings();
  ASSERT_TRUE(r->render(s));
  const Eigen::Vector2i px = pixel_of(s.camera, {0.1, 0.0, 2.4});
  EXPECT_EQ(r->pick(px.x(), px.y()), 6);
}

// ---------------------------------------------------------------------------------------------
// Translucent skin, skeleton overlay, buffer reuse

TEST(AnatomyRenderer, TranslucentSkinBlendsOverTorso) {
  REQUIRE_GL();
  auto r = AnatomyRenderer::create(test_body(), 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  r->set_pose(identity_pose());
  RenderSettings s = small_settings();
  ImageRGBA8 with_skin, without;
  ASSERT_TRUE(r->render(s));
  ASSERT_TRUE(r->read_combined(with_skin));
  s.systems[int(System::Skin)] = false;
  ASSERT_TRUE(r->render(s));
  ASSERT_TRUE(r->read_combined(without));
  const Eigen::Vector2i torso = pixel_of(s.camera, {0.1, 0.0, 2.4});
  EXPECT_EQ(without.at(torso.x(), torso.y())[3], 255);
  EXPECT_EQ(with_skin.at(torso.x(), torso.y())[3], 255);
  EXPECT_NE(with_skin.at(torso.x(), torso.y())[2], without.at(torso.x(), torso.y())[2]) << "skin tints the torso";
  // Skin beyond the torso's edge is translucent over the background: alpha = skin alpha.
  const Eigen::Vector2i edge = pixel_of(s.camera, {0.17, -0.15, 2.38});
  EXPECT_EQ(without.at(edge.x(), edge.y())[3], 0);
  EXPECT_NEAR(with_skin.at(edge.x(), edge.y())[3], 0.35 * 255, 2);
}

TEST(AnatomyRenderer, DrawSkeletonMarksJoints) {
  REQUIRE_GL();
  auto r = AnatomyRenderer::create(anatomy::AnatomyModel{}, 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  RenderSettings s = small_settings();
  ASSERT_TRUE(r->render(s));
  core::JointPositions p;
  for (int j = 0; j < core::kJointCount; ++j) p[j] = Eigen::Vector3d(-0.5 + 0.04 * j, 0.3 * std::sin(j), 2.5);
  SkeletonStyle style;
  ASSERT_TRUE(r->draw_skeleton(p, style));
  ImageRGBA8 im;
  ASSERT_TRUE(r->read_combined(im));
  for (int j : {0, 7, 24}) {
    const Eigen::Vector2i px = pixel_of(s.camera, p[j]);
    EXPECT_EQ(im.at(px.x(), px.y())[3], 255) << "joint " << j;
    EXPECT_NEAR(im.at(px.x(), px.y())[1], 0.9 * 255, 2) << "joint " << j;
  }
  style.joint_px = 0;
  EXPECT_FALSE(r->draw_skeleton(p, style));
}

TEST(AnatomyRenderer, ReadbackReusesBuffers) {
  REQUIRE_GL();
  auto r = AnatomyRenderer::create(test_body(), 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  r->set_pose(identity_pose());
  ASSERT_TRUE(r->render(small_settings()));
  ImageRGBA8 im;
  DepthImage d;
  ASSERT_TRUE(r->read_combined(im, &d));
  const auto* pc = im.rgba.data();
  const auto* pd = d.depth_m.data();
  ASSERT_TRUE(r->read_layer(Region::RightLeg, im, &d));
  EXPECT_EQ(im.rgba.data(), pc);
  EXPECT_EQ(d.depth_m.data(), pd);
  EXPECT_EQ(im.width, 160);
  EXPECT_EQ(d.height, 120);
  EXPECT_FALSE(r->read_layer(static_cast<Region>(7), im));
}

TEST(GlContext, HeadlessReportsRenderer) {
  REQUIRE_GL();
  GlContext* c = shared_context(nullptr);
  EXPECT_FALSE(c->renderer_name().empty());
  EXPECT_EQ(c->window(), nullptr);
  std::printf("GL_RENDERER: %s, GL_VERSION: %s\n", c->renderer_name().c_str(), c->version().c_str());
}

TEST(GlContext, WindowWithoutDisplayFailsCleanly) {
  if (std::getenv("DISPLAY") != nullptr || std::getenv("WAYLAND_DISPLAY") != nullptr) {
    GTEST_SKIP() << "a display is available";
  }
  auto w = GlContext::create_window(64, 48, "test");
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().message.find("create_window"), std::string::npos) << w.error().message;
  EXPECT_FALSE(GlContext::create_window(0, 48, "test"));
}

}  // namespace
}  // namespace anatomirror::render

namespace anatomirror::render {
namespace {

TEST(AnatomyRenderer, SkippedTargetsCannotBeRead) {
  REQUIRE_GL();
  auto r = AnatomyRenderer::create(test_body(), 160, 120);
  ASSERT_TRUE(r) << r.error().message;
  ImageRGBA8 im;
  EXPECT_FALSE(r->read_combined(im)) << "before any render";
  RenderSettings s = small_settings();
  s.draw_layers = false;
  ASSERT_TRUE(r->render(s));
  EXPECT_TRUE(r->read_combined(im));
  EXPECT_FALSE(r->read_layer(Region::LeftArm, im));
  s.draw_layers = true;
  s.draw_combined = false;
  ASSERT_TRUE(r->render(s));
  EXPECT_TRUE(r->read_layer(Region::LeftArm, im));
  EXPECT_FALSE(r->read_combined(im));
  EXPECT_FALSE(r->draw_skeleton(core::JointPositions{}));
}

}  // namespace
}  // namespace anatomirror::render

namespace anatomirror::render {
namespace {

// Runs where a display exists (e.g. under xvfb-run); skips otherwise.
TEST(GlContext, WindowRendersAndBlits) {
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no $DISPLAY (run under xvfb-run to test windows)";
  auto w = GlContext::create_window(320, 240, "anatomirror render test");
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_NE((*w)->window(), nullptr);
  {
    auto r = AnatomyRenderer::create(test_body(), 160, 120);
    ASSERT_TRUE(r) << r.error().message;
    r->set_pose(identity_pose());
    ASSERT_TRUE(r->render(small_settings()));
    ImageRGBA8 im;
    ASSERT_TRUE(r->read_combined(im));
    EXPECT_GT(covered(im), 100);
    EXPECT_TRUE(r->blit_to_window(320, 240));
  }
  if (shared_context(nullptr) != nullptr) (void)shared_context(nullptr)->make_current();
}

}  // namespace
}  // namespace anatomirror::render

namespace anatomirror::render {
namespace {

TEST(GlContext, SecondHeadlessContextLeavesTheFirstWorking) {
  REQUIRE_GL();
  {
    auto second = GlContext::create_headless();
    ASSERT_TRUE(second) << second.error().message;
    EXPECT_FALSE((*second)->renderer_name().empty());
  }
  GlContext* first = shared_context(nullptr);
  ASSERT_TRUE(first->make_current());
  auto r = AnatomyRenderer::create(test_body(), 32, 24);
  ASSERT_TRUE(r) << r.error().message;
  RenderSettings s = small_settings(32, 24);
  EXPECT_TRUE(r->render(s));
}

}  // namespace
}  // namespace anatomirror::render
