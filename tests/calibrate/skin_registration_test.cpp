// The skin registration (paper §2.2) on point clouds made here from generated skins with known
// shapes: a thinner skin grows onto a fatter one, a cloud of loose clothes does not make it fat.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/calibrate/body_size.hpp"
#include "anatomirror/calibrate/limb_girth.hpp"
#include "anatomirror/calibrate/skin_registration.hpp"
#include "anatomirror/track/joint_limits.hpp"
#include "anatomirror/track/pose.hpp"

namespace anatomirror::calibrate {
namespace {

using core::JointId;
using Eigen::AngleAxisd;
using Eigen::Quaterniond;
using Eigen::Vector3d;

anatomy::BodyParameters body_of(double girth) {
  anatomy::BodyParameters b;
  b.sex = anatomy::Sex::Female;
  b.stature_m = 1.68;
  b.girth = girth;
  return b;
}

/// The light model of a 1.68 m woman of this girth (skin only, or all systems).
const anatomy::AnatomyModel& model_of(double girth) {
  static std::map<double, anatomy::AnatomyModel> cache;
  auto it = cache.find(girth);
  if (it == cache.end()) {
    anatomy::GenerateOptions go;
    go.detail = anatomy::Detail::Light;
    go.systems = {true, false, false, false};
    const anatomy::BodyParameters b = body_of(1.0);
    auto m = anatomy::generate_anatomy(body_of(girth), go, anatomy::skeleton_for(b));
    EXPECT_TRUE(m) << m.error().message;
    it = cache.emplace(girth, std::move(*m)).first;
  }
  return it->second;
}

/// The Kinect skeleton of a T-pose of `skeleton`, 2.5 m in front of the sensor, facing it.
core::Body tpose_body(const track::SkeletonModel& skeleton) {
  track::Pose pose;
  pose.q_local[core::index(JointId::ShoulderRight)] = Quaterniond(AngleAxisd(M_PI / 2, Vector3d::UnitZ()));
  pose.q_local[core::index(JointId::ShoulderLeft)] = Quaterniond(AngleAxisd(-M_PI / 2, Vector3d::UnitZ()));
  for (JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    pose.q_world[core::index(j)] =
        par ? pose.q_world[core::index(*par)] * pose.q_local[core::index(j)] : pose.q_local[core::index(j)];
  }
  pose.p_root = Vector3d(0, 0.1, 2.5);
  const core::JointPositions p = track::forward_kinematics(pose, skeleton);
  core::Body body;
  body.id = 1;
  for (int j = 0; j < core::kJointCount; ++j) {
    body.joints[j].p_D = p[j];
    body.joints[j].state = core::TrackingState::Tracked;
  }
  return body;
}

/// Whether a vertex riding on `segment` is under the shirt or the trousers (as the registration
/// assumes: trunk, upper arms, pelvis and legs; the head, forearms, hands and feet bare).
bool clothed(int segment) {
  switch (static_cast<JointId>(segment)) {
    case JointId::SpineBase: case JointId::SpineMid: case JointId::SpineShoulder: case JointId::ShoulderLeft:
    case JointId::ShoulderRight: case JointId::HipLeft: case JointId::HipRight: case JointId::KneeLeft:
    case JointId::KneeRight:
      return true;
    default:
      return false;
  }
}

int main_segment(const anatomy::VertexWeights& w) {
  return w.joint[std::max_element(w.weight.begin(), w.weight.end()) - w.weight.begin()];
}

/// What a depth camera at the origin sees of `m`'s skin posed by `body`: the centres of the
/// triangles facing it, those under clothes moved out along their normals by `clothes_m` (a
/// garment that far off).
SkinTarget cloud_of(const anatomy::AnatomyModel& m, const core::Body& body, double clothes_m) {
  const track::Pose pose = track::solve_pose(core::positions_of(body), m.skeleton, track::default_joint_limits());
  const auto X = anatomy::skinning_transforms(m, pose);
  SkinTarget t;
  t.body = body;
  for (const auto& st : m.structures) {
    if (st.system != anatomy::System::Skin) continue;
    const auto p = anatomy::skin_structure(st, X, anatomy::Skinning::Linear);
    for (const auto& tri : st.mesh.triangles) {
      const Vector3d a = p[tri[0]].cast<double>(), b = p[tri[1]].cast<double>(), c = p[tri[2]].cast<double>();
      const Vector3d centre = (a + b + c) / 3.0;
      Vector3d n = (b - a).cross(c - a);
      if (n.norm() < 1e-12) continue;
      n.normalize();
      if (n.dot(centre.normalized()) > -0.2) continue;
      const double off = clothed(main_segment(st.weights[tri[0]])) ? clothes_m : 0.0;
      t.cloud_D.push_back(centre + off * n);
      t.normal_D.push_back(n);
    }
  }
  // The silhouette's key points: in a slice across each link, the skin's two farthest points
  // sideways in the image (what the scans of silhouette.cpp find on the edge), plus the clothes.
  // Posed skin vertices, their regions and edges.
  std::vector<Vector3d> x;
  std::vector<anatomy::Region> region;
  std::vector<std::pair<std::size_t, std::size_t>> edges;
  for (const auto& st : m.structures) {
    if (st.system != anatomy::System::Skin) continue;
    const std::size_t first = x.size();
    for (const auto& q : anatomy::skin_structure(st, X, anatomy::Skinning::Linear)) x.push_back(q.cast<double>());
    for (std::size_t i = 0; i < st.mesh.positions.size(); ++i) region.push_back(static_cast<anatomy::Region>(st.vertex_region.at(i)));
    for (const auto& tri : st.mesh.triangles) {
      for (int c = 0; c < 3; ++c) edges.emplace_back(first + tri[c], first + tri[(c + 1) % 3]);
    }
  }
  const std::vector<std::tuple<JointId, JointId, double>> links{
      {JointId::SpineBase, JointId::SpineShoulder, 0.45}, {JointId::ShoulderLeft, JointId::ElbowLeft, 0.5},
      {JointId::ShoulderRight, JointId::ElbowRight, 0.5}, {JointId::ElbowLeft, JointId::WristLeft, 0.5},
      {JointId::ElbowRight, JointId::WristRight, 0.5},    {JointId::HipLeft, JointId::KneeLeft, 0.5},
      {JointId::HipRight, JointId::KneeRight, 0.5},       {JointId::KneeLeft, JointId::AnkleLeft, 0.5},
      {JointId::KneeRight, JointId::AnkleRight, 0.5}};
  const core::JointPositions J = track::forward_kinematics(pose, m.skeleton);
  for (const auto& [ja, jb, f] : links) {
    const Vector3d a = J[core::index(ja)], b = J[core::index(jb)];
    const Vector3d d = (b - a).normalized(), across = d.cross(Vector3d::UnitZ()).normalized();
    const Vector3d mid = a + f * (b - a);
    const anatomy::Region own = ja == JointId::SpineBase ? anatomy::Region::HeadTorso : anatomy::region_of(ja);
    double lo = 0, hi = 0;
    Vector3d p_lo = mid, p_hi = mid;
    // Where the slice through `mid` crosses the limb's skin: the two farthest crossings sideways.
    for (const auto& [i, j] : edges) {
      if (region[i] != own || region[j] != own) continue;
      const double di = (x[i] - mid).dot(d), dj = (x[j] - mid).dot(d);
      if (di * dj > 0 || di == dj) continue;
      const Vector3d q = x[i] + di / (di - dj) * (x[j] - x[i]);
      if ((q - mid).norm() > 0.4) continue;
      const double s = (q - mid).dot(across);
      if (s < lo) lo = s, p_lo = q;
      if (s > hi) hi = s, p_hi = q;
    }
    KeyPoint k;
    k.link = std::string(core::joint_name(ja)) + "-" + std::string(core::joint_name(jb));
    const double off = clothed(core::index(ja)) ? clothes_m : 0.0;
    k.p_a_D = p_hi + off * across;
    k.p_b_D = p_lo - off * across;
    k.width_m = (k.p_a_D - k.p_b_D).norm();
    t.key_points.push_back(k);
  }
  return t;
}

double rel(double a, double b) { return std::abs(a - b) / b; }

/// The trunk skin's breadth (x extent, bind pose) at fraction t from the spine base to the spine
/// shoulder: where the skin's edges cross that level.
double breadth_at(const anatomy::AnatomyModel& m, double t) {
  const double y0 = m.joints_A[core::index(JointId::SpineBase)].y(), y1 = m.joints_A[core::index(JointId::SpineShoulder)].y();
  const double y = y0 + t * (y1 - y0);
  double lo = 1e9, hi = -1e9;
  for (const auto& st : m.structures) {
    if (st.system != anatomy::System::Skin) continue;
    for (const auto& tri : st.mesh.triangles) {
      bool trunk = true;
      for (int k = 0; k < 3; ++k) trunk = trunk && st.vertex_region.at(tri[k]) == static_cast<std::uint8_t>(anatomy::Region::HeadTorso);
      if (!trunk) continue;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3f p = st.mesh.positions[tri[k]], q = st.mesh.positions[tri[(k + 1) % 3]];
        if ((p.y() - y) * (q.y() - y) > 0 || p.y() == q.y()) continue;
        const double x = p.x() + (y - p.y()) / (q.y() - p.y()) * (q.x() - p.x());
        lo = std::min(lo, x), hi = std::max(hi, x);
      }
    }
  }
  return hi - lo;
}

TEST(SkinRegistration, ASkinOnItsOwnCloudStaysWhereItIs) {
  const auto& m = model_of(1.0);
  SkinRegistrationOptions o;
  o.shirt_allowance_m = o.trousers_allowance_m = 0;
  auto r = register_skin(m, cloud_of(m, tpose_body(m.skeleton), 0.0), o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_LT(r->mean_displacement_mm, 2.0);
  ASSERT_EQ(r->stages.size(), 4u);
  EXPECT_LT(r->stages.back().cloud_mm, 2.0);
  EXPECT_GT(r->stages.back().cloud_pairs, 1000);
}

TEST(SkinRegistration, AThinSkinGrowsOntoAFatterBodysCloud) {
  const auto& thin = model_of(1.0);
  const auto& fat = model_of(1.12);
  // At the key point's level (0.45 of the trunk) the two differ by 8 %.
  const double before = breadth_at(thin, 0.45), target = breadth_at(fat, 0.45);
  ASSERT_GT(rel(target, before), 0.05) << "the two bodies must differ to test anything";
  SkinRegistrationOptions o;
  o.shirt_allowance_m = o.trousers_allowance_m = 0;
  o.fit_limbs = true;  // the fatter body's limbs are fatter too
  auto r = register_skin(thin, cloud_of(fat, tpose_body(thin.skeleton), 0.0), o);
  ASSERT_TRUE(r) << r.error().message;
  anatomy::AnatomyModel registered = thin;
  ASSERT_TRUE(apply_skin(registered, r->skin_A));
  ASSERT_TRUE(registered.validate());
  const double after = breadth_at(registered, 0.45);
  // 25 scalable frames at the joints cannot take every shape the generator's fat gives, so the
  // fit meets the cloud and the key points half-way: measured, 37 % of the way at the waist.
  EXPECT_LT(std::abs(after - target), 0.75 * std::abs(before - target)) << before << " -> " << after << ", target " << target;
  const double hips_before = breadth_at(thin, 0.0), hips_target = breadth_at(fat, 0.0);
  EXPECT_LT(std::abs(breadth_at(registered, 0.0) - hips_target), 0.75 * std::abs(hips_before - hips_target));
  EXPECT_LT(r->stages.back().cloud_mm, 0.5 * r->stages.front().cloud_mm);
}

TEST(SkinRegistration, TheLimbsAreHeldUnlessAsked) {
  const auto& thin = model_of(1.0);
  const SkinTarget fat = cloud_of(model_of(1.12), tpose_body(thin.skeleton), 0.0);
  SkinRegistrationOptions o;
  o.shirt_allowance_m = o.trousers_allowance_m = 0;
  auto held = register_skin(thin, fat, o);
  o.fit_limbs = true;
  auto fitted = register_skin(thin, fat, o);
  ASSERT_TRUE(held && fitted);
  anatomy::AnatomyModel a = thin, b = thin;
  ASSERT_TRUE(apply_skin(a, held->skin_A));
  ASSERT_TRUE(apply_skin(b, fitted->skin_A));
  const double r0 = limb_radius(thin, Limb::Thigh);
  EXPECT_LT(rel(limb_radius(a, Limb::Thigh), r0), 0.01);
  // The fatter thigh is wider in the image; its depth keeps the model's proportions (one view
  // does not see it), so the radius, taken all round, grows by about half: measured 1.7 %.
  EXPECT_GT(limb_radius(b, Limb::Thigh), r0 * 1.01);
}

TEST(SkinRegistration, LooseClothesDoNotMakeTheUserFat) {
  const auto& m = model_of(1.0);
  const core::Body body = tpose_body(m.skeleton);
  const SkinTarget loose = cloud_of(m, body, 0.03);  // the garment 3 cm off the skin all round
  const TorsoBreadths before = torso_breadths(m);
  SkinRegistrationOptions told;  // the user said what they wear: the allowance covers it
  told.shirt_allowance_m = told.trousers_allowance_m = 0.03;
  auto r = register_skin(m, loose, told);
  ASSERT_TRUE(r) << r.error().message;
  anatomy::AnatomyModel a = m;
  ASSERT_TRUE(apply_skin(a, r->skin_A));
  EXPECT_LT(rel(torso_breadths(a).waist_m, before.waist_m), 0.015);
  EXPECT_LT(rel(torso_breadths(a).hips_m, before.hips_m), 0.015);
  // Without the allowance the same cloud does widen the skin: the test can tell.
  SkinRegistrationOptions untold;
  untold.shirt_allowance_m = untold.trousers_allowance_m = 0;
  auto fat = register_skin(m, loose, untold);
  ASSERT_TRUE(fat);
  anatomy::AnatomyModel b = m;
  ASSERT_TRUE(apply_skin(b, fat->skin_A));
  EXPECT_GT(torso_breadths(b).waist_m, before.waist_m * 1.03);
}

TEST(SkinRegistration, BadTargetsFailWithTheirReason) {
  const auto& m = model_of(1.0);
  const core::Body body = tpose_body(m.skeleton);
  SkinTarget empty;
  empty.body = body;
  auto r = register_skin(m, empty);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("no point cloud"), std::string::npos) << r.error().message;
  SkinTarget nan = cloud_of(m, body, 0.0);
  nan.cloud_D[10].x() = std::nan("");
  r = register_skin(m, nan);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("point 10"), std::string::npos) << r.error().message;
  SkinTarget marks = cloud_of(m, body, 0.0);
  marks.edge.assign(3, 0);
  r = register_skin(m, marks);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("3 edge marks"), std::string::npos) << r.error().message;
  anatomy::AnatomyModel no_skin = m;
  no_skin.structures.clear();
  r = register_skin(no_skin, cloud_of(m, body, 0.0));
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("no skin"), std::string::npos) << r.error().message;
  EXPECT_FALSE(apply_skin(no_skin, {Eigen::Vector3f::Zero()}));
  // Images of the wrong size for the camera.
  core::DepthImage16 depth;
  depth.width = 320, depth.height = 240;
  depth.mm.assign(320 * 240, 2000);
  core::BodyIndexImage bi;
  bi.width = 320, bi.height = 240;
  bi.index.assign(320 * 240, 0);
  auto t = skin_target(depth, bi, 0, core::kinect_v2_depth(), body, {});
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("512x424"), std::string::npos) << t.error().message;
}

TEST(SkinRegistration, TheTargetIsTheUsersPixelsWithNormalsTowardTheCamera) {
  const core::CameraModel cam = core::kinect_v2_depth();
  core::DepthImage16 depth;
  depth.width = cam.width, depth.height = cam.height;
  depth.mm.assign(static_cast<std::size_t>(cam.width) * cam.height, 0);
  core::BodyIndexImage bi;
  bi.width = cam.width, bi.height = cam.height;
  bi.index.assign(depth.mm.size(), 255);
  // A flat board 2 m away, 60 × 60 px, as user slot 3; a wall behind it that is not the user.
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * cam.width + u;
      depth.mm[i] = 4000;
      if (u >= 200 && u < 260 && v >= 150 && v < 210) depth.mm[i] = 2000, bi.index[i] = 3;
    }
  }
  auto t = skin_target(depth, bi, 3, cam, core::Body{}, {});
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->cloud_D.size(), 3600u);
  for (std::size_t i = 0; i < t->cloud_D.size(); ++i) {
    EXPECT_NEAR(t->cloud_D[i].z(), 2.0, 1e-9);
    EXPECT_NEAR(t->normal_D[i].z(), -1.0, 1e-6);
  }
  bi.index.assign(depth.mm.size(), 255);
  auto none = skin_target(depth, bi, 3, cam, core::Body{}, {});
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("500"), std::string::npos) << none.error().message;
}

}  // namespace
}  // namespace anatomirror::calibrate
