#pragma once
/// \file
/// The body's outer form (the skin's shape), shared by generate_skin.cpp, which meshes it, and
/// generate_muscles.cpp, which lays the muscles just under it. Built from the bind-pose joints
/// and the ANSUR II surface dimensions of Builder::dims(): every breadth, depth and
/// circumference of BodyDimensions is the semi-axes of one elliptic section here (ellipse
/// perimeter by Ramanujan's approximation), so the mesh measures as the survey does.
///
/// Heights that ANSUR does not give as a dimension are fractions of stature H from the same
/// survey's height means (waist/omphalion ≈ 0.600 H, nipple ≈ 0.720 H, axilla ≈ 0.770 H,
/// acromion ≈ 0.818 H, cervicale ≈ 0.835 H, menton ≈ 0.870 H; Gordon et al. 2014, ANSUR II
/// summary statistics), and the shapes between them are rounded by eye from anatomy atlases.

#include <cmath>
#include <numbers>
#include <vector>

#include "builder.hpp"
#include "soft_shapes.hpp"

namespace anatomirror::anatomy::detail::soft {

/// Semi-axes (a, b) of an ellipse with perimeter `c` and aspect b / a = `aspect` (Ramanujan).
inline std::pair<double, double> ellipse_for_circumference(double c, double aspect) {
  const double unit = std::numbers::pi * (3 * (1 + aspect) - std::sqrt((3 + aspect) * (1 + 3 * aspect)));
  const double a = c / unit;
  return {a, a * aspect};
}

/// A limb: an axis through joint centres (parameter s = joint index + fraction along the next
/// bone) and elliptic skin sections along it, semi-axis `a` lateral, `b` anterior-posterior,
/// centres offset from the axis by `lat` (lateral +) and `ant` (anterior +).
struct Limb {
  struct Station {
    double s, a, b, lat = 0.0, ant = 0.0;
  };
  Side side = Side::Right;
  std::vector<Vec3> joints;
  std::vector<Station> stations;

  /// Point on the axis (extrapolated straight beyond the first and last joints).
  Vec3 axis(double s) const {
    const int n = static_cast<int>(joints.size()) - 1;
    const int i = std::clamp(static_cast<int>(std::floor(s)), 0, n - 1);
    return joints[i] + (s - i) * (joints[i + 1] - joints[i]);
  }
  Vec3 direction(double s) const {
    const int n = static_cast<int>(joints.size()) - 1;
    const int i = std::clamp(static_cast<int>(std::floor(s)), 0, n - 1);
    return (joints[i + 1] - joints[i]).normalized();
  }
  /// Lateral (away from the midline) and anterior (−z) unit vectors perpendicular to the axis.
  void frame(double s, Vec3& lateral, Vec3& anterior) const {
    const Vec3 d = direction(s);
    lateral = Vec3(Builder::sx(side), 0, 0);
    lateral = (lateral - lateral.dot(d) * d).normalized();
    anterior = Vec3(0, 0, -1);
    anterior = (anterior - anterior.dot(d) * d - anterior.dot(lateral) * lateral).normalized();
  }
  Station at(double s) const {
    if (s <= stations.front().s) return stations.front();
    for (std::size_t i = 0; i + 1 < stations.size(); ++i) {
      const Station& p = stations[i];
      const Station& q = stations[i + 1];
      if (s <= q.s) {
        const double t = (s - p.s) / (q.s - p.s);
        auto mix = [t](double x, double y) { return x + t * (y - x); };
        return {s, mix(p.a, q.a), mix(p.b, q.b), mix(p.lat, q.lat), mix(p.ant, q.ant)};
      }
    }
    return stations.back();
  }
  /// Centre of the skin section at s.
  Vec3 centre(double s) const {
    Vec3 L, A;
    frame(s, L, A);
    const Station st = at(s);
    return axis(s) + st.lat * L + st.ant * A;
  }
  /// Unit radial direction at angle θ (0 lateral, +90° anterior, −90° posterior, 180° medial).
  Vec3 radial(double s, double theta_deg) const {
    Vec3 L, A;
    frame(s, L, A);
    return std::cos(theta_deg * kDeg) * L + std::sin(theta_deg * kDeg) * A;
  }
  /// Distance from the section centre to the skin along radial(θ).
  double skin_radius(double s, double theta_deg) const {
    const Station st = at(s);
    const double c = std::cos(theta_deg * kDeg) / st.a, n = std::sin(theta_deg * kDeg) / st.b;
    return 1.0 / std::sqrt(c * c + n * n);
  }
  /// The point `depth` m under the skin at (s, θ).
  Vec3 under_skin(double s, double theta_deg, double depth) const {
    return centre(s) + (skin_radius(s, theta_deg) - depth) * radial(s, theta_deg);
  }
  /// The skin of the limb as a loft through its stations.
  Shape skin(double k) const {
    std::vector<Section> sections;
    for (const Station& st : stations) {
      Vec3 L, A;
      frame(st.s, L, A);
      sections.push_back({centre(st.s), st.a, st.b, L});
    }
    return loft(sections, k);
  }
};

/// The outer form: trunk, neck, head, limbs, as shapes in frame A.
struct BodyForm {
  double H = 1.75;
  double trunk_z = 0.0;  ///< the trunk's axis (centre of its sections), m
  Shape trunk, neck, head, face;
  std::vector<Shape> extras;  ///< of the head and trunk: nose, breasts
  Shape hand[2], foot[2];     ///< hand with thumb, foot; [0] right, [1] left
  Shape shoulder[2], buttock[2], deltoid[2];  ///< trapezius ridge, gluteal mass, deltoid bulge; [0] right
  Limb arm[2], leg[2];        ///< [0] right, [1] left
  Vec3 neck_base, neck_top;
  double neck_radius = 0.06;
  double vertex_y = 1.75, menton_y = 1.52;

  /// Trunk ∪ neck ∪ shoulders ∪ buttocks ∪ thighs: the wall the flat muscles of the trunk and
  /// hip lie under.
  Shape trunk_wall() const {
    return merge({trunk, neck, shoulder[0], shoulder[1], buttock[0], buttock[1], leg[0].skin(0.0), leg[1].skin(0.0)},
                 0.012 * H);
  }
};

inline Limb arm_form(const Builder& b, Side side) {
  using core::JointId;
  const BodyDimensions& D = b.dims();
  Limb arm;
  arm.side = side;
  arm.joints = {b.j(Builder::sided(JointId::ShoulderRight, side)), b.j(Builder::sided(JointId::ElbowRight, side)),
                b.j(Builder::sided(JointId::WristRight, side))};
  // Biceps circumference at mid upper arm (flexed-relaxed), slightly deeper than wide; forearm
  // circumference at its maximum just below the elbow, wider than deep with the palm forward;
  // wrist just above the styloid processes.
  const auto [ba, bb] = ellipse_for_circumference(D.biceps_circumference, 1.30);
  const auto [fa, fb] = ellipse_for_circumference(D.forearm_circumference, 0.92);
  const auto [wa, wb] = ellipse_for_circumference(D.wrist_circumference, 0.68);
  const double elbow_r = 0.5 * (bb + fb) * 0.85;
  // Centres a little lateral of the joint line so the arm hangs clear of the trunk (the
  // carrying angle the bind skeleton lacks).
  const double clear = 0.005 * D.stature;
  arm.stations = {{0.0, ba * 0.95, bb * 0.9},
                  {0.45, ba, bb, clear, 0.004},
                  {0.85, ba * 0.85, bb * 0.78, clear},
                  {1.0, elbow_r * 1.05, elbow_r, clear},
                  {1.2, fa, fb, clear, 0.002},
                  {1.62, 0.5 * (fa + wa) * 1.02, 0.5 * (fb + wb), 0.6 * clear},
                  {1.97, wa, wb, 0.2 * clear}};
  return arm;
}

inline Limb leg_form(const Builder& b, Side side) {
  using core::JointId;
  const BodyDimensions& D = b.dims();
  Limb leg;
  leg.side = side;
  leg.joints = {b.j(Builder::sided(JointId::HipRight, side)), b.j(Builder::sided(JointId::KneeRight, side)),
                b.j(Builder::sided(JointId::AnkleRight, side))};
  const Vec3 hip = leg.joints[0], knee = leg.joints[1], ankle = leg.joints[2];
  const double thigh = (hip - knee).norm(), shank = (knee - ankle).norm();
  // ANSUR: thigh circumference at the gluteal furrow (just below the crotch), lower thigh just
  // above the patella, calf at its maximum (≈ 30% down the shank), ankle at its minimum.
  const double s_furrow = (hip.y() - (D.crotch_height - 0.01 * D.stature)) / thigh;
  const auto [ta, tb] = ellipse_for_circumference(D.thigh_circumference, 1.18);
  const auto [la, lb] = ellipse_for_circumference(D.lower_thigh_circumference, 1.06);
  const auto [ca, cb] = ellipse_for_circumference(D.calf_circumference, 1.12);
  const auto [aa, ab] = ellipse_for_circumference(D.ankle_circumference, 1.12);
  const double knee_r = 0.92 * la;
  const double above_patella = 1.0 - 0.045 * D.stature / thigh;
  const double s_calf = 1.0 + 0.28;
  const double s_ankle_min = 2.0 - 0.045 * D.stature / shank;
  leg.stations = {{0.0, ta * 0.92, tb * 0.98, 0.0, 0.0},
                  {s_furrow, ta, tb, 0.004, 0.002},
                  {0.5, 0.55 * ta + 0.45 * la, 0.55 * tb + 0.45 * lb, 0.0, 0.004},
                  {above_patella, la, lb, 0.0, 0.004},
                  {1.0, knee_r, knee_r, 0.0, 0.002},
                  {1.1, 0.5 * (knee_r + ca), 0.5 * (knee_r + cb), 0.0, -0.008},
                  {s_calf, ca, cb, 0.0, -0.014},
                  {1.65, 0.5 * (ca + aa) * 0.96, 0.5 * (cb + ab) * 0.92, 0.0, -0.008},
                  {s_ankle_min, aa, ab, 0.0, -0.004},
                  {2.0, aa * 1.12, ab * 1.05, 0.0, -0.002}};
  return leg;
}

/// The diaphragm's two domes (right higher, over the liver; tops at the 5th rib), the floor of
/// the thorax, for a reference man of 1.75 m scaled by s = H / 1.75 (Gray's Anatomy).
inline Shape diaphragm_domes(double s, double z_axis) {
  auto P = [&](double x, double y, double z) { return Vec3(x * s, y * s, z_axis + z * s); };
  return merge({ellipsoid(P(0.050, 1.130, 0.005), Vec3(0.105, 0.140, 0.100) * s),
                ellipsoid(P(-0.050, 1.115, 0.005), Vec3(0.100, 0.140, 0.100) * s)},
               0.03 * s);
}

/// The whole outer form.
inline BodyForm body_form(const Builder& b) {
  using core::JointId;
  const BodyDimensions& D = b.dims();
  const double H = D.stature;
  const bool f = b.female();
  BodyForm body;
  body.H = H;
  body.arm[0] = arm_form(b, Side::Right);
  body.arm[1] = arm_form(b, Side::Left);
  body.leg[0] = leg_form(b, Side::Right);
  body.leg[1] = leg_form(b, Side::Left);

  // Trunk: sections from the perineum to the base of the neck, centred on z = trunk_z.
  const double zc = body.trunk_z;
  const double hip_y = b.j(JointId::SpineBase).y();
  const double waist_y = 0.600 * H, rib_y = D.tenth_rib_height, nipple_y = 0.720 * H, axilla_y = 0.770 * H;
  const double shoulder_y = b.j(JointId::ShoulderRight).y(), cervicale_y = 0.835 * H;
  // Women: breasts carry part of the chest depth measured at the nipples.
  // The trunk's chest sections then lose that depth in front only (centre moved back by half).
  const double breast_depth = f ? 0.030 * H : 0.0;
  const double chest_b = 0.5 * (D.chest_depth - breast_depth);
  const double chest_z = 0.5 * breast_depth;
  const double perineum_y = D.crotch_height + 0.018 * H;
  std::vector<Section> trunk = {
      {Vec3(0, perineum_y, zc + 0.005 * H), 0.025 * H, 0.018 * H},
      {Vec3(0, hip_y, zc + 0.004 * H), 0.5 * D.hip_breadth, 0.5 * D.buttock_depth},
      {Vec3(0, 0.5 * (hip_y + waist_y), zc), 0.5 * D.waist_breadth * 1.01, 0.5 * D.waist_depth * 1.02},
      {Vec3(0, waist_y, zc - 0.002 * H), 0.5 * D.waist_breadth, 0.5 * D.waist_depth},
      {Vec3(0, rib_y, zc - 0.002 * H), 0.5 * (0.45 * D.waist_breadth + 0.55 * D.chest_breadth),
       0.5 * (D.waist_depth + 2 * chest_b) * 0.5},
      {Vec3(0, nipple_y, zc + chest_z - 0.003 * H), 0.5 * D.chest_breadth, chest_b},
      {Vec3(0, axilla_y, zc + chest_z + 0.001 * H), 0.5 * D.chest_breadth * 1.02, chest_b * 0.94},
      {Vec3(0, shoulder_y, zc + 0.006 * H), 0.5 * D.chest_breadth * 0.95, chest_b * 0.72},
      {Vec3(0, cervicale_y, zc + 0.010 * H), 0.045 * H, 0.036 * H}};
  body.trunk = loft(trunk, 0.0);

  // Neck and head. Head: vertex at H, cranium from ANSUR head breadth and length; menton
  // 0.130 H below the vertex (ANSUR menton height ≈ 0.870 H).
  body.vertex_y = H;
  body.menton_y = 0.870 * H;
  body.neck_radius = D.neck_circumference / (2 * std::numbers::pi);
  body.neck_base = Vec3(0, cervicale_y - 0.01 * H, zc + 0.008 * H);
  body.neck_top = Vec3(0, body.menton_y + 0.02 * H, zc + 0.004 * H);
  body.neck = capsule(body.neck_base, body.neck_top, body.neck_radius);
  const double cranium_ry = 0.056 * H;
  body.head = ellipsoid(Vec3(0, H - cranium_ry, zc + 0.006 * H),
                        Vec3(0.5 * D.head_breadth, cranium_ry, 0.5 * D.head_length));
  const double face_ry = 0.042 * H;
  body.face = ellipsoid(Vec3(0, body.menton_y + face_ry, zc - 0.022 * H),
                        Vec3(0.5 * D.head_breadth * 0.80, face_ry, 0.040 * H));
  const Vec3 nose_root(0, H - 0.066 * H, zc - 0.053 * H), nose_tip(0, H - 0.086 * H, zc - 0.066 * H);
  body.extras.push_back(round_cone(nose_root, nose_tip, 0.005 * H, 0.008 * H));

  for (Side side : {Side::Right, Side::Left}) {
    const double s = Builder::sx(side);
    const Vec3 shoulder = b.j(Builder::sided(JointId::ShoulderRight, side));
    // Shoulder slope (trapezius) from the neck to the acromion, and the deltoid cap whose
    // lateral bulge gives the bideltoid breadth.
    const int k = side == Side::Right ? 0 : 1;
    body.shoulder[k] = (round_cone(Vec3(s * 0.03 * H, cervicale_y - 0.022 * H, zc + 0.012 * H),
                                     Vec3(shoulder.x() + s * 0.004 * H, shoulder.y() + 0.008 * H, zc + 0.004 * H),
                                     0.028 * H, 0.026 * H));
    const double deltoid_half = 0.5 * D.bideltoid_breadth - std::abs(shoulder.x()) - 0.006 * H;
    body.deltoid[k] = (ellipsoid(shoulder + Vec3(s * 0.006 * H, -0.022 * H, 0.002 * H),
                                    Vec3(deltoid_half, 0.052 * H, 0.032 * H)));
    if (f) {
      const double nipple_x = 0.052 * H;
      body.extras.push_back(ellipsoid(Vec3(s * nipple_x, nipple_y + 0.006 * H, zc - 0.5 * D.chest_depth + 0.034 * H),
                                      Vec3(0.032 * H, 0.034 * H, 0.034 * H)));
    }
    // Buttocks: the gluteal mass behind the hip joints, its fold at the gluteal furrow.
    body.buttock[k] = (ellipsoid(Vec3(s * 0.040 * H, hip_y - 0.012 * H, zc + 0.5 * D.buttock_depth - 0.040 * H),
                                    Vec3(0.048 * H, 0.058 * H, 0.040 * H)));

    // Hand, palm forward: palm plate from the wrist to the knuckles, fingers fused (a mitten at
    // this voxel size), thumb toward lateral.
    const Vec3 wrist = b.j(Builder::sided(JointId::WristRight, side));
    const Vec3 tip = b.j(Builder::sided(JointId::HandTipRight, side));
    const Vec3 thumb = b.j(Builder::sided(JointId::ThumbRight, side));
    const Vec3 d = (tip - wrist).normalized();
    const double hand_len = (tip - wrist).norm();
    const Vec3 lat = Vec3(s, 0, 0);
    const double hb = 0.5 * D.hand_breadth;
    auto at = [&](double t) { return Vec3(wrist + t * hand_len * d); };
    const Shape palm = (loft({{at(0.0), 0.75 * hb, 0.55 * hb, lat},
                                {at(0.25), 0.92 * hb, 0.42 * hb, lat},
                                {at(0.52), hb, 0.33 * hb, lat},
                                {at(0.80), 0.88 * hb, 0.27 * hb, lat},
                                {at(0.93), 0.62 * hb, 0.24 * hb, lat}},
                               0.0));
    const Shape thumb_shape = round_cone(at(0.12) + 0.55 * hb * lat + Vec3(0, 0, -0.006 * H),
                                         thumb - 0.1 * hand_len * (thumb - at(0.2)).normalized(), 0.30 * hb, 0.22 * hb);
    body.hand[k] = merge({palm, thumb_shape}, 0.01 * H);

    // Foot along −z: heel under and behind the ankle, sole on the floor, ball at the Foot joint.
    const Vec3 ankle = b.j(Builder::sided(JointId::AnkleRight, side));
    const Vec3 ball = b.j(Builder::sided(JointId::FootRight, side));
    const double fb = 0.5 * D.foot_breadth;
    const Vec3 X(1, 0, 0);
    const double heel_r = 0.018 * H, ball_r = 0.012 * H, toe_r = 0.0095 * H;
    body.foot[k] = (loft({{Vec3(ankle.x(), heel_r, ankle.z() + 0.024 * H), 0.62 * fb, heel_r, X},
                                {Vec3(ankle.x(), 0.026 * H, ankle.z()), 0.72 * fb, 0.026 * H, X},
                                {Vec3(ankle.x() + s * 0.002 * H, 0.022 * H, 0.5 * (ankle.z() + ball.z())), 0.86 * fb,
                                 0.022 * H, X},
                                {Vec3(ball.x() + s * 0.004 * H, ball_r, ball.z()), fb, ball_r, X},
                                {Vec3(ball.x() + s * 0.002 * H, toe_r, ball.z() - 0.030 * H), 0.86 * fb, toe_r, X}},
                               0.0));
  }
  return body;
}

}  // namespace anatomirror::anatomy::detail::soft
