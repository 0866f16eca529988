/// \file
/// The skeleton: every bone of the adult skeleton (BodyParts3D's bone set, plus a single skull
/// and the coccyx), each an implicit shape meshed by Builder::add and riding one segment
/// rigidly (paper §2.3).
///
/// Everything is placed from the bind-pose joints and the ANSUR body dimensions, so the same
/// code fits a tracked user's skeleton. Sizes that are not tied to a joint distance are in mm
/// at the reference stature kRefStature and scale with stature (`mm(x)`). Sources for the
/// ratios: Gray's Anatomy (41st ed.) for shapes and the column lengths; Panjabi et al. 1991
/// (thoracic) and 1992 (lumbar) and Gilad & Nissan 1986 (cervical) for vertebral body sizes;
/// Bell et al. 1990 for the hip joint centre relative to the pelvis; Buryte/Garrett 1971 for
/// the hand's segment ratios; BodyParts3D 4.0 (a 1.71 m man, ../shared/data/bodyparts3d) as a
/// check on lengths and positions (quoted as "BP3D").
///
/// Frame A: x = subject's right, y = up, z = subject's back (anterior = −z), metres.

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "bones_decimate.hpp"
#include "bones_fma.hpp"
#include "bones_shapes.hpp"
#include "builder.hpp"

namespace anatomirror::anatomy::detail {

using core::JointId;
using namespace bones;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
/// Stature at which the nominal millimetre sizes below hold (ANSUR II male mean, 1.756 m).
constexpr double kRefStature = 1.75;

const Vec3 kUp(0, 1, 0);
const Vec3 kBack(0, 0, 1);
const Vec3 kRight(1, 0, 0);

/// Voxel sizes (m) by bone class at Standard detail: fine enough that thin parts (blades,
/// processes, phalanges ≥ ~2 voxels across) survive surface nets; the meshes are then
/// decimated to kKeep of their vertices (about 35k for the ~200 bones).
constexpr double kVoxelLong = 0.0048;
constexpr double kVoxelFlat = 0.0040;   // skull, hip bone, scapula, sacrum
constexpr double kVoxelVertebra = 0.0036;
constexpr double kVoxelRib = 0.0036;
constexpr double kVoxelSmall = 0.0028;  // carpals, tarsals, metapodials
constexpr double kVoxelPhalanx = 0.0026;

/// Share of the surface-nets vertices kept by decimation, and a floor for the smallest bones.
constexpr double kKeep = 0.25;
constexpr std::size_t kMinVertices = 40;

std::string sided_name(Side side, const std::string& rest) {
  return std::string(side == Side::Left ? "left " : "right ") + rest;
}

/// One vertebra's layout: body centre and axes (y along the body axis, z posterior).
struct Vertebra {
  Vec3 c = Vec3::Zero();
  Mat3 R = Mat3::Identity();
  double hh = 0, w = 0, d = 0;  ///< body half height, half width, half depth (m)
};

/// Nominal vertebral dimensions at kRefStature, mm: body height, body half width, body half
/// depth (Panjabi 1991/1992, Gilad & Nissan 1986), disc below (Gray's), canal half width and
/// half depth, spinous process length and downward slope (deg), transverse process reach
/// from the body centre (BP3D half widths; the thoracic slopes 15° steeper than the first
/// version's, whose thoracic vertebrae were 20–37 % lower in their sagittal profile than BP3D's:
/// docs/anatomy_comparison.md), and the body centre's depth behind the joint line
/// (the sagittal curves: cervical lordosis apex C4, thoracic kyphosis apex T6–T7, lumbar
/// lordosis apex L3; from BP3D centroids less the posterior elements, shifted so the lumbar
/// bodies lie just behind the SpineBase–SpineMid line). The spinous processes of T10–L1 are
/// 4–7 mm longer than the first version's, whose T10–L1 were 8–13 % short of BP3D's ~90 mm
/// front to back.
struct Nominal {
  const char* name;
  double h, w, d, disc, canal_w, canal_d, sp_len, sp_slope, tp, z;
};
constexpr std::array<Nominal, 24> kLevels = {{
    {"atlas", 10, 0, 0, 2, 14, 14, 0, 0, 40, 3},
    {"axis", 20, 9, 8, 5, 12, 9, 26, 20, 26, -1},
    {"third cervical vertebra", 14, 8, 7.5, 5, 11, 8, 21, 20, 28, -3},
    {"fourth cervical vertebra", 14, 8.5, 7.5, 5, 11.5, 8, 21, 20, 29, -4},
    {"fifth cervical vertebra", 13.5, 9, 7.8, 5, 12, 8, 23, 22, 30, -3},
    {"sixth cervical vertebra", 14, 10, 8, 5, 12, 8, 29, 25, 31, -1},  // sp 29 (was 25: 11 % short of BP3D 62 mm deep)
    {"seventh cervical vertebra", 15, 11, 8.5, 5, 11.5, 8, 34, 25, 33, 3},
    {"first thoracic vertebra", 16, 13, 9, 4.5, 10, 8, 36, 50, 36, 8},
    {"second thoracic vertebra", 17, 13.5, 10, 4.5, 9, 8, 38, 62, 35, 15},  // sp slope 62 (was 55: BP3D's T2 tilts 19° in side view, 13 % thicker)
    {"third thoracic vertebra", 17.5, 13.5, 11, 4.5, 8.5, 8.5, 40, 65, 34, 23},
    {"fourth thoracic vertebra", 18, 14, 12, 4.5, 8.5, 8.5, 42, 70, 33, 31},
    {"fifth thoracic vertebra", 19, 14.5, 13, 4.5, 8.5, 8.5, 43, 75, 33, 37},
    {"sixth thoracic vertebra", 19.5, 15, 13.5, 5, 8.5, 8.5, 44, 77, 33, 41},
    {"seventh thoracic vertebra", 20.5, 16, 14, 5, 8.5, 8.5, 46, 77, 32, 43},
    {"eighth thoracic vertebra", 21, 17, 14.5, 5, 8.5, 8.5, 46, 73, 32, 43},
    {"ninth thoracic vertebra", 22, 18, 15, 5, 8.5, 8.5, 43, 65, 31, 41},
    {"tenth thoracic vertebra", 23, 19, 15.5, 5, 9, 9, 43, 55, 30, 36},
    {"eleventh thoracic vertebra", 26, 20, 16, 4, 10, 9, 42, 40, 24, 30},  // body 26 (was 24; disc 4, was 6): BP3D T11 body front ~30 mm tall
    {"twelfth thoracic vertebra", 25, 21, 16.5, 6, 10.5, 9, 38, 30, 20, 23},
    {"first lumbar vertebra", 26, 21, 16, 9, 11, 9, 37, 5, 36, 16},
    {"second lumbar vertebra", 27, 22, 16.5, 10, 11, 9, 31, 3, 40, 11},
    {"third lumbar vertebra", 27, 23, 17, 10, 11.5, 9.5, 31, 0, 42, 9},
    {"fourth lumbar vertebra", 27, 24, 17.5, 11, 12, 10, 29, 0, 42, 11},
    {"fifth lumbar vertebra", 26, 25, 17.5, 10, 13, 10, 25, 0, 48, 17},
}};
constexpr int kC1 = 0, kC2 = 1, kC7 = 6, kT1 = 7, kT12 = 18, kL1 = 19, kL5 = 23;
/// Sacral body centre (S1) behind the joint line, mm: the promontory lies posterior to the
/// lumbar lordosis (BP3D sacrum centroid 5 cm behind the hip joints).
constexpr double kS1Depth = 30;

struct Skeleton {
  explicit Skeleton(Builder& builder) : b(builder) {}
  Builder& b;
  double H = 0, k = 0;
  std::array<Vertebra, 24> spine{};
  double y_s1_top = 0;  ///< upper end plate of S1
  // Sternum (midline points of its front surface) and the cage.
  Vec3 jugular = Vec3::Zero(), angle = Vec3::Zero(), xiphisternal = Vec3::Zero(), xiphoid_tip = Vec3::Zero();
  double sternum_front_z = 0;  ///< front of the lower sternum
  double cage_half_width = 0;  ///< widest rib (ribs 7–8), centreline
  std::array<Vec3, 7> sternal_notch{};  ///< costal notch of cartilages 1–7 (right side, x > 0)
  double r_humeral_head = 0, r_femoral_head = 0;

  double mm(double x) const { return x * 1e-3 * k; }
  Vec3 J(JointId j) const { return b.j(j); }
  bool add(const std::string& name, Side side, JointId seg, const Shape& shape, double voxel) const {
    // Builder::voxel() takes the structure's thinnest dimension and uses a sixth of it.
    // A bone thinner than ~2 voxels can mesh empty (Light detail doubles the voxel): retry finer.
    if (!b.add(name, System::Bone, side, seg, shape, 6.0 * voxel, true, fma_id(name)) &&
        !b.add(name, System::Bone, side, seg, shape, 3.0 * voxel, true, fma_id(name))) {
      return false;
    }
    Mesh& mesh = b.structures().back().mesh;
    decimate(mesh, std::max<std::size_t>(kMinVertices, static_cast<std::size_t>(kKeep * mesh.positions.size())));
    return true;
  }
};

// ---------------------------------------------------------------------------------------------
// Layout
// ---------------------------------------------------------------------------------------------

/// Stacks the vertebrae from the sacrum (S1 upper plate 0.019 H below the iliac crest: BP3D
/// 3.3 cm, the crest lying at the L4/L5 disc, Tuffier's line) to SpineShoulder (C7/T1 disc),
/// scaling the nominal heights to fit, then continues the cervical column up with the same
/// scale. Depth follows the nominal sagittal curve, the body axes its tangent.
void layout_spine(Skeleton& s) {
  const double H = s.H;
  s.y_s1_top = s.b.dims().iliocristale_height - 0.019 * H;
  const double y_top = s.J(JointId::SpineShoulder).y();
  double nominal = 0.5 * kLevels[kC7].disc;
  for (int i = kT1; i <= kL5; ++i) nominal += kLevels[i].h + kLevels[i].disc;
  const double fit = (y_top - s.y_s1_top) / (nominal * 1e-3);
  std::array<double, 24> yc{};
  double y = s.y_s1_top;
  for (int i = kL5; i >= kC1; --i) {
    y += kLevels[i].disc * 1e-3 * fit;
    yc[i] = y + 0.5 * kLevels[i].h * 1e-3 * fit;
    y += kLevels[i].h * 1e-3 * fit;
  }
  const double z0 = s.J(JointId::SpineBase).z();
  for (int i = 0; i < 24; ++i) {
    const Nominal& n = kLevels[i];
    Vertebra& v = s.spine[i];
    v.c = Vec3(0, yc[i], z0 + s.mm(n.z));
    const double z_above = i > 0 ? kLevels[i - 1].z : n.z;
    const double z_below = i < kL5 ? kLevels[i + 1].z : kS1Depth;
    const double y_above = i > 0 ? yc[i - 1] : yc[i] + 0.02;
    const double y_below = i < kL5 ? yc[i + 1] : s.y_s1_top - 0.015;
    const Vec3 tangent(0, y_above - y_below, s.mm(z_above - z_below));
    v.R = basis(tangent, kBack);
    v.hh = 0.5 * n.h * 1e-3 * fit;
    v.w = s.mm(n.w);
    v.d = s.mm(n.d);
  }
}

/// Sternum from the chest depth (its front 1.5 cm under the skin of the chest-depth level,
/// the manubrium inclined back by ~15°: BP3D jugular notch 3.5 cm behind the lower body),
/// its top at the T2/T3 disc (Gray's), lengths manubrium 0.032 H, body 0.064 H, xiphoid
/// 0.014 H (BP3D 57, 113, 22 mm at 1.71 m). Rib cage half width 0.92 × half chest breadth
/// (BP3D: 0.156 H bone vs ANSUR chest breadth 0.165 H).
void layout_thorax(Skeleton& s) {
  const double H = s.H;
  const auto& d = s.b.dims();
  const double z0 = s.J(JointId::SpineMid).z();
  s.sternum_front_z = z0 - 0.5 * d.chest_depth + s.mm(11);
  const double y_jug = 0.5 * (s.spine[kT1 + 1].c.y() + s.spine[kT1 + 2].c.y());
  const double l_man = 0.029 * H, l_body = 0.064 * H, l_xi = 0.014 * H;
  // The body leans back ~20° at the top, the manubrium ~30° (BP3D principal axes 19° and
  // 45° from vertical).
  const double tilt = 20 * kDeg, tilt_man = 30 * kDeg;
  const Vec3 down(0, -std::cos(tilt), -std::sin(tilt));
  const Vec3 down_man(0, -std::cos(tilt_man), -std::sin(tilt_man));
  s.xiphisternal = Vec3(0, 0, s.sternum_front_z);
  s.angle = s.xiphisternal - down * l_body;
  s.jugular = s.angle - down_man * l_man;
  const double lift = y_jug - s.jugular.y();  // put the notch at the T2/T3 disc
  for (Vec3* p : {&s.xiphisternal, &s.angle, &s.jugular}) p->y() += lift;
  s.xiphoid_tip = s.xiphisternal + down * l_xi + Vec3(0, 0, s.mm(6));  // xiphoid bends back
  s.cage_half_width = 0.92 * 0.5 * d.chest_breadth - s.mm(5);
  // Costal notches (Gray's): 1 on the manubrium below the clavicular notch, 2 at the sternal
  // angle, 3–6 spaced on the body, 7 at the xiphisternal junction; at the sternal margin.
  const double f_body[4] = {0.26, 0.48, 0.68, 0.85};
  s.sternal_notch[0] = s.jugular + down_man * (0.40 * l_man) + Vec3(s.mm(20), 0, s.mm(6));
  s.sternal_notch[1] = s.angle + Vec3(s.mm(15), 0, s.mm(5));
  for (int i = 0; i < 4; ++i) s.sternal_notch[2 + i] = s.angle + down * (f_body[i] * l_body) + Vec3(s.mm(15), 0, s.mm(5));
  s.sternal_notch[6] = s.xiphisternal + Vec3(s.mm(11), 0, s.mm(5));
  s.r_humeral_head = s.mm(23.5);  // head diameter 47 mm (BP3D, Gray's 45–50)
  s.r_femoral_head = s.mm(23.5);  // head diameter ~47 mm in men (Gray's)
}

// ---------------------------------------------------------------------------------------------
// Skull, mandible, hyoid
// ---------------------------------------------------------------------------------------------

/// Cranium with the face as one "skull": vault ellipsoid from the head dimensions (bone =
/// head length − 4 mm and breadth − 10 mm of scalp and temporalis; BP3D skull length equals
/// the ANSUR head length), vertex 6 mm under the skin top; orbits, nasal aperture, brow,
/// zygomatic arches, maxilla with the upper teeth, mastoids and the occipital protuberance at
/// facial proportions of Farkas 1994 scaled by head length.
void add_skull(const Skeleton& s) {
  const auto& d = s.b.dims();
  const double kh = d.head_length / (0.1137 * kRefStature);  // head-size scale
  auto m = [&](double x) { return x * 1e-3 * kh; };
  const double zc = s.J(JointId::Head).z();
  const double vy = s.H - m(6);                 // vertex of the skull
  const double bw = 0.5 * (d.head_breadth - 0.010), bl = 0.5 * (d.head_length - 0.004);
  const double g = zc - bl;                     // glabella depth (front of the vault)
  auto P = [&](double x, double below_vertex, double z_from_glabella) {
    return Vec3(x, vy - m(below_vertex), g + m(z_from_glabella));
  };
  std::vector<Shape> parts;
  parts.push_back(ellipsoid(Vec3(0, vy - m(66), zc + m(4)), Vec3(bw, m(66), bl - m(4))));    // vault (parietal)
  // Frontal bone: the forehead rises nearly vertically from the brow (minimum frontal breadth
  // ~0.7 of the skull breadth).
  parts.push_back(ellipsoid(Vec3(0, vy - m(82), g + m(40)), Vec3(0.74 * bw, m(46), m(40))));
  parts.push_back(ellipsoid(Vec3(0, vy - m(108), zc + m(10)), Vec3(bw - m(12), m(42), bl - m(18))));  // base
  parts.push_back(capsule(P(-m(34), 102, 6), P(m(34), 102, 6), m(7)));                     // brow ridges
  parts.push_back(sphere(Vec3(0, vy - m(112), zc + bl - m(8)), m(10)));                     // occipital protuberance
  // Upper face: frontal processes, maxillae and zygomatic bodies as one block.
  parts.push_back(ellipsoid(P(0, 146, 30), Vec3(m(50), m(40), m(30))));
  parts.push_back(rounded_box(P(0, 174, 30), Vec3(m(29), m(14), m(24)), Mat3::Identity(), m(11)));  // alveolar
  for (double sx : {-1.0, 1.0}) {
    parts.push_back(ellipsoid(P(sx * m(50), 140, 32), Vec3(m(14), m(18), m(16))));       // zygomatic bone
    parts.push_back(capsule(P(sx * m(52), 142, 38), Vec3(sx * m(67), vy - m(140), zc - m(2)), m(5)));  // arch
    parts.push_back(round_cone(Vec3(sx * m(50), vy - m(134), zc + m(18)), Vec3(sx * m(47), vy - m(158), zc + m(20)),
                               m(9), m(5)));                                                // mastoid
  }
  parts.push_back(capsule(P(0, 124, 4), P(0, 146, -4), m(5)));  // nasal bones
  // Upper teeth along the dental arch.
  parts.push_back(curved_tube({P(-m(26), 189, 48), P(-m(22), 189, 20), P(0, 190, 9), P(m(22), 189, 20), P(m(26), 189, 48)},
                              {m(5.5), m(5), m(4.5), m(5), m(5.5)}, 3));
  Shape skull = unite(parts, m(6));
  std::vector<Shape> holes;
  for (double sx : {-1.0, 1.0}) {
    holes.push_back(ellipsoid(P(sx * m(33), 126, 10), Vec3(m(20), m(18), m(30))));           // orbit
    holes.push_back(sphere(Vec3(sx * m(64), vy - m(134), zc + m(6)), m(5)));                 // acoustic meatus
  }
  holes.push_back(ellipsoid(P(0, 153, 2), Vec3(m(12), m(17), m(20))));                        // nasal aperture
  holes.push_back(capsule(Vec3(0, vy - m(150), zc + m(12)), Vec3(0, vy - m(130), zc + m(14)), m(16)));  // foramen magnum
  s.add("skull", Side::None, JointId::Neck, subtract(skull, unite(holes), m(2)), kVoxelFlat);

  // Mandible: body as an alveolar rim and a base joined by a plate, rami up to the condyles
  // (TMJ just in front of the ear) and the coronoid processes; bigonial ~98 mm, menton
  // 214 mm below the vertex (BP3D).
  std::vector<Shape> mand;
  for (double sx : {-1.0, 1.0}) {
    // The ramus leans back (gonial angle ~122°): condyle behind the gonion.
    const Vec3 gonion(sx * m(45), vy - m(198), zc - m(24));
    const Vec3 condyle(sx * m(47), vy - m(134), zc - m(14));
    // Coronoid tip 14 mm below the condyle's centre (was 6: BP3D's tip lies 12 mm below the
    // condyle's top, and the mandible was 16 % too thick up-and-forward across the ramus).
    const Vec3 coronoid(sx * m(44), vy - m(148), zc - m(42));
    const Vec3 notch(sx * m(48), vy - m(152), zc - m(27));
    const Vec3 ramus_front(sx * m(43), vy - m(192), zc - m(50));
    mand.push_back(plate(gonion, condyle, notch, m(3)));
    mand.push_back(plate(gonion, notch, coronoid, m(3)));
    mand.push_back(plate(gonion, coronoid, ramus_front, m(3)));
    mand.push_back(ellipsoid(condyle, Vec3(m(10), m(6), m(5))));
    mand.push_back(capsule(gonion, condyle, m(4)));  // posterior border
  }
  const std::vector<Vec3> base = {Vec3(-m(45), vy - m(201), zc - m(24)), P(-m(38), 206, 46), P(-m(18), 211, 12),
                                  P(0, 213, 4), P(m(18), 211, 12), P(m(38), 206, 46), Vec3(m(45), vy - m(201), zc - m(24))};
  const std::vector<Vec3> rim = {P(-m(28), 194, 50), P(-m(22), 194, 22), P(0, 195, 11), P(m(22), 194, 22),
                                 P(m(28), 194, 50)};
  mand.push_back(curved_tube(base, std::vector<double>(base.size(), m(5.5)), 3));
  mand.push_back(curved_tube(rim, std::vector<double>(rim.size(), m(5)), 3));  // lower teeth / alveolar
  const auto base_s = spline(base, 3), rim_s = spline(rim, 3);
  for (std::size_t i = 0; i + 1 < rim_s.size(); ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(rim_s.size() - 1);
    const auto j = static_cast<std::size_t>(std::lround(0.15 * (base_s.size() - 1) + t * 0.7 * (base_s.size() - 1)));
    const auto j2 = std::min(j + 1, base_s.size() - 1);
    mand.push_back(plate4(rim_s[i], rim_s[i + 1], base_s[j2], base_s[j], m(3.5)));
  }
  s.add("mandible", Side::None, JointId::Neck, unite(mand, m(3)), kVoxelFlat * 0.8);

  // Hyoid: U-shaped body and greater horns at C3, behind and below the chin (BP3D 38 mm wide;
  // the body 12 mm tall: at 8 mm the hyoid was 47 % thin on its smallest extent).
  // Greater horns' tips 35 mm apart and the body 14 mm tall, its front where it was (at 40 mm
  // and 12 mm the hyoid was 12 % wider and 22 % thinner than BP3D's).
  const std::vector<Vec3> hy = {Vec3(-m(17.5), vy - m(224), zc - m(26)), Vec3(-m(11), vy - m(230), zc - m(48)),
                                Vec3(0, vy - m(232), zc - m(53)), Vec3(m(11), vy - m(230), zc - m(48)),
                                Vec3(m(17.5), vy - m(224), zc - m(26))};
  s.add("hyoid bone", Side::None, JointId::Neck, curved_tube(hy, {m(3), m(5), m(7), m(5), m(3)}, 3),
        kVoxelPhalanx);
}

// ---------------------------------------------------------------------------------------------
// Vertebral column
// ---------------------------------------------------------------------------------------------

/// Posterior elements common to C2–L5: pedicles, laminae around the vertebral foramen,
/// articular processes, transverse and spinous processes, per the level's nominal shape.
void posterior_arch(const Skeleton& s, int level, const Vertebra& v, std::vector<Shape>& parts) {
  const Nominal& n = kLevels[level];
  const Vec3 ex = v.R.col(0), ey = v.R.col(1), ez = v.R.col(2);
  const Vec3& c = v.c;
  const bool cervical = level <= kC7, thoracic = level >= kT1 && level <= kT12, lumbar = level >= kL1;
  const double cw = s.mm(n.canal_w), cd = s.mm(n.canal_d);
  const double r_ped = s.mm(cervical ? 3.2 : (lumbar ? 4.8 : 3.8));
  const double r_lam = s.mm(cervical ? 3.0 : 3.6);
  auto at = [&](double x, double y, double z) { return Vec3(c + ex * x + ey * y + ez * z); };
  // Arch around the canal: pedicle roots at the back of the body, laminae meeting behind.
  const double zb = v.d * 0.8;
  std::vector<Vec3> arch = {at(-(cw + r_ped * 0.4), 0, zb), at(-(cw + r_ped * 0.6), 0, v.d + cd),
                            at(-0.6 * cw, 0, v.d + 1.8 * cd), at(0, 0, v.d + 2 * cd + r_lam * 0.5),
                            at(0.6 * cw, 0, v.d + 1.8 * cd), at(cw + r_ped * 0.6, 0, v.d + cd),
                            at(cw + r_ped * 0.4, 0, zb)};
  const auto arch_pts = spline(arch, 3);
  std::vector<double> arch_r(arch_pts.size(), r_lam);
  arch_r.front() = arch_r.back() = r_ped;
  parts.push_back(tube(arch_pts, arch_r));
  for (double sx : {-1.0, 1.0}) {
    const Vec3 root = at(sx * (cw + r_ped * 0.6), 0, v.d + cd);  // pedicle–lamina junction
    // Superior and inferior articular processes: short pillars up and down (facet joints).
    // Lumbar facets stand tall (BP3D L3 42 mm high); the thoracic superior processes rise
    // 12 mm above the body and the inferior ones hang 8 mm below it, each inferior behind the
    // superior of the vertebra below (the facets face back and forward: Gray's), for BP3D's
    // sagittal height of the thoracic vertebrae.
    // C7, the transition to the thoracic column, halfway (its sagittal extent was 23 % short).
    const double up = s.mm(lumbar ? 8 : (thoracic ? 12 : (level == kC7 ? 8 : 4)));
    const double down = s.mm(lumbar ? 8 : (thoracic ? 8 : (level == kC7 ? 5 : 4)));
    const double sup_z = s.mm(cervical ? 0 : (thoracic ? 3 : 2)), inf_z = s.mm(thoracic ? 7 : 3);
    parts.push_back(capsule(root + ey * v.hh * 0.3, root + ey * (v.hh + up) - ez * sup_z, s.mm(cervical ? 3.5 : 3.8)));
    parts.push_back(capsule(root - ey * v.hh * 0.3, root - ey * (v.hh + down) + ez * inf_z, s.mm(cervical ? 3.5 : 3.8)));
    // Transverse process: cervical ones lateral and forward from the body side (anterior
    // and posterior tubercles around the foramen transversarium); thoracic posterolateral
    // with a costal facet knob; lumbar long and thin, straight out.
    const double tp = s.mm(n.tp);
    if (cervical) {
      const Vec3 base = at(sx * v.w * 0.9, 0, v.d * 0.3);
      parts.push_back(round_cone(base, at(sx * tp, -s.mm(2), v.d * 0.6), s.mm(3.5), s.mm(2.8)));
      parts.push_back(capsule(root, at(sx * tp, -s.mm(2), v.d * 0.6), s.mm(2.8)));
    } else if (thoracic) {
      const Vec3 tip = at(sx * tp, s.mm(1), v.d + cd + s.mm(10));
      parts.push_back(round_cone(root, tip, s.mm(4.8), s.mm(4.2)));
      parts.push_back(sphere(tip, s.mm(5)));
    } else {
      const Vec3 tip = at(sx * tp, 0, v.d + cd * 0.6);
      parts.push_back(scaled(round_cone(root, tip, s.mm(5), s.mm(3.5)), c, Vec3(1, 0.9, 0.75), v.R));
    }
  }
  // Spinous process from the laminae's meeting point, sloping down by the nominal angle.
  const Vec3 sp0 = at(0, 0, v.d + 2 * cd);
  const double slope = n.sp_slope * kDeg, len = s.mm(n.sp_len);
  const Vec3 dir = ez * std::cos(slope) - ey * std::sin(slope);
  const Vec3 tip = sp0 + dir * len;
  if (lumbar) {  // hatchet-shaped: a tall flat plate, square in side view
    parts.push_back(rounded_box(sp0 + dir * (0.5 * len), Vec3(s.mm(3.2), s.mm(12), 0.5 * len), v.R, s.mm(2.5)));
  } else {
    const double r0 = s.mm(cervical ? 3.8 : 4.5), r1 = s.mm(cervical ? 3.0 : 3.6);
    parts.push_back(scaled(round_cone(sp0, tip, r0, r1), sp0, Vec3(0.8, 1, 1), v.R));
    if (cervical && level < kC7) {  // bifid tip of C2–C6
      for (double sx : {-1.0, 1.0}) parts.push_back(sphere(tip + ex * (sx * s.mm(3.5)), s.mm(3.2)));
    } else {
      parts.push_back(sphere(tip, s.mm(cervical ? 4.5 : 4.2)));  // tubercle (vertebra prominens)
    }
  }
}

/// How much deeper (mm) each thoracic body is at the front than its nominal depth (T1–T12):
/// BP3D's bodies measured along the midline are ~25 mm deep at T2, ~29 at T4, ~32 at T7 and
/// ~41 at T11 against the nominal 20, 24, 28 and 32, and with the nominal depths the smallest
/// PCA extent (the sagittal thickness across the body–spinous line) of T2, T4–T7 and T11 was
/// 11–17 % under BP3D's. T3, T8, T9 and T12, already within 10 % of BP3D, keep theirs.
constexpr double kBodyFront[12] = {4, 5, 0, 4, 4, 4, 4, 0, 0, 4, 7, 0};

/// One vertebra (level 0 = atlas … 23 = L5): body, arch, processes.
void add_vertebra(const Skeleton& s, int level) {
  const Vertebra& v = s.spine[level];
  const Vec3 ex = v.R.col(0), ey = v.R.col(1), ez = v.R.col(2);
  std::vector<Shape> parts;
  if (level == kC1) {
    // Atlas: a ring of anterior arch, lateral masses and posterior arch around the dens, with
    // the widest transverse processes of the neck (BP3D 82 mm across, 47 mm deep).
    auto at = [&](double x, double z) { return Vec3(v.c + ex * s.mm(x) + ez * s.mm(z)); };
    const std::vector<Vec3> ring = {at(-12, -4), at(-6, -9), at(0, -10), at(6, -9), at(12, -4)};
    parts.push_back(curved_tube(ring, std::vector<double>(ring.size(), s.mm(4)), 3));
    const std::vector<Vec3> back = {at(-17, 4), at(-15, 16), at(-8, 27), at(0, 31), at(8, 27), at(15, 16), at(17, 4)};
    parts.push_back(curved_tube(back, std::vector<double>(back.size(), s.mm(3.5)), 3));
    for (double sx : {-1.0, 1.0}) {
      // Lateral masses 19 rather than 21 mm tall and transverse processes 4 mm further out: the
      // first version's atlas was 11 % too tall and 7 % too narrow against BP3D's 19 x 84 mm.
      parts.push_back(ellipsoid(at(sx * 16, 2), Vec3(s.mm(7), s.mm(9.5), s.mm(10)), v.R));  // lateral mass
      parts.push_back(round_cone(at(sx * 20, 2), at(sx * 38, 4), s.mm(5), s.mm(4)));       // transverse process
    }
    s.add(kLevels[level].name, Side::None, JointId::Neck, unite(parts, s.mm(2)), kVoxelVertebra * 0.8);
    return;
  }
  // Thoracic bodies reach kBodyFront mm further forward than their nominal depth (back face,
  // pedicles and arch where they were).
  const double front = (level >= kT1 && level <= kT12) ? s.mm(kBodyFront[level - kT1]) : 0.0;
  parts.push_back(elliptic_cylinder(v.c - ez * (0.5 * front), v.R, v.w, v.d + 0.5 * front, v.hh, s.mm(2)));
  if (level == kC2) {  // dens (odontoid process) up into the atlas ring
    parts.push_back(round_cone(v.c + ey * v.hh, s.spine[kC1].c + ey * s.mm(7) - ez * s.mm(1), s.mm(5.5), s.mm(4.5)));
    for (double sx : {-1.0, 1.0}) {  // broad superior articular facets under the lateral masses
      parts.push_back(ellipsoid(v.c + ey * v.hh + ex * (sx * s.mm(13)) + ez * s.mm(2), Vec3(s.mm(7), s.mm(3.5), s.mm(8)), v.R));
    }
  }
  if (level >= kT1 && level <= kT12) {  // costal facets: the rib heads meet the body sides
    for (double sx : {-1.0, 1.0}) parts.push_back(sphere(v.c + ex * (sx * v.w * 0.85) + ez * (v.d * 0.5) + ey * v.hh * 0.6, s.mm(4)));
  }
  posterior_arch(s, level, v, parts);
  // C1–C4 ride the head-and-neck segment, C5–C7 the upper thorax; T1–T12 SpineMid; L SpineBase.
  const JointId seg = level <= 3 ? JointId::Neck
                      : level <= kC7 ? JointId::SpineShoulder
                      : level <= kT12 ? JointId::SpineMid
                                      : JointId::SpineBase;
  Shape shape = unite(parts, s.mm(1.5));
  // The vertebral foramen: keep the canal open.
  const Vec3 canal = v.c + ez * (v.d + s.mm(kLevels[level].canal_d));
  const Shape hole = scaled(capsule(canal - ey * (v.hh + s.mm(8)), canal + ey * (v.hh + s.mm(8)), s.mm(kLevels[level].canal_w)),
                            canal, Vec3(1, 1, kLevels[level].canal_d / kLevels[level].canal_w), v.R);
  s.add(kLevels[level].name, Side::None, seg, subtract(shape, hole, s.mm(1)), kVoxelVertebra);
}

/// Sacrum: five fused segments along the sacral curve (concave forward), S1 with the alae
/// (BP3D 118 mm wide, 145 mm tall, 89 mm deep), tapering to the apex; the sacral canal behind
/// the bodies, roofed by the dorsal wall with the median sacral crest.
/// Coccyx: four small segments curling forward.
///
/// The sagittal profile follows BP3D's midline (frame A, mm, S1 centre 30 mm behind SpineBase):
/// the promontory 4 mm in front of the joint line, under the front of L5 (the first version's
/// S1 body lay 18 mm further back), the S2 body front at ~37, S3–S5 thin (16 mm and less front
/// to back) at 57–80, the dorsal surface 60 at S1, 82 at S2–S3 and 68 at the apex (the first
/// version's lower sacrum ran 20–35 mm further back and was twice as thick; its smallest PCA
/// extent, the thickness across the curve, was 23 % under BP3D's 70 mm). The lateral parts and
/// alae keep the first version's depth, where the hip bones' auricular surfaces meet them.
void add_sacrum_coccyx(const Skeleton& s) {
  const double z0 = s.J(JointId::SpineBase).z();
  const double y1 = s.y_s1_top - s.mm(14), z1 = z0 + s.mm(kS1Depth);
  // Per segment, mm: below the S1 centre; body behind the S1 centre (negative: in front);
  // lateral part behind the S1 centre; body half width, half height, half depth; the median
  // crest's centreline behind the S1 centre.
  struct Seg { double dy, dz, pz, w, h, d, crest; };
  constexpr std::array<Seg, 5> sac = {{{0, -18, 0, 26, 15, 16, 26},
                                       {34, 17, 15, 21, 15, 10, 48},
                                       {62, 35, 30, 17, 14, 7, 46},
                                       {86, 38, 38, 13, 12, 5, 41},
                                       {108, 31, 34, 10, 10, 5, 35}}};
  std::vector<Shape> parts;
  std::vector<Vec3> crest, centres;
  std::vector<Mat3> frames;
  for (std::size_t i = 0; i < sac.size(); ++i) {
    const Vec3 c(0, y1 - s.mm(sac[i].dy), z1 + s.mm(sac[i].pz));
    const Seg& nxt = sac[std::min(i + 1, sac.size() - 1)];
    const Seg& prv = sac[i == 0 ? 0 : i - 1];
    const Vec3 tangent(0, s.mm(nxt.dy - prv.dy), -s.mm(nxt.pz - prv.pz));
    const Mat3 R = basis(i == 0 ? Vec3(0, 1, -0.7) : tangent, kBack);  // S1 plate tilted ~35°
    const Vec3 body(0, c.y(), z1 + s.mm(sac[i].dz));
    parts.push_back(ellipsoid(body, Vec3(s.mm(sac[i].w), s.mm(sac[i].h), s.mm(sac[i].d)), R));
    centres.push_back(c);
    frames.push_back(R);
    crest.push_back(Vec3(0, c.y(), z1 + s.mm(sac[i].crest)));
  }
  // Lateral parts (alae on S1, fused transverse processes below): plates between the levels
  // narrowing from the alae to the apex, thick at the top; the alae's plate 53 mm to each side,
  // 61 mm with its rounded edge (BP3D 60 mm; at 57 the sacrum was 9 % wider than BP3D's).
  constexpr double kHalfWidth[5] = {53, 47, 36, 24, 13}, kHalfThick[5] = {13, 9, 7, 5.5, 4.5};
  // The dorsal wall over the canal: from the median crest to the lateral parts, meeting them
  // kRoof mm from the midline (the intermediate crests).
  constexpr double kRoof[5] = {22, 19, 15, 11, 7};
  for (std::size_t i = 0; i + 1 < centres.size(); ++i) {
    const Vec3 ex0 = frames[i].col(0) * s.mm(kHalfWidth[i]), ex1 = frames[i + 1].col(0) * s.mm(kHalfWidth[i + 1]);
    const Vec3 bk0 = frames[i].col(2) * s.mm(4), bk1 = frames[i + 1].col(2) * s.mm(4);
    parts.push_back(plate4(centres[i] - ex0 + bk0, centres[i] + ex0 + bk0, centres[i + 1] + ex1 + bk1, centres[i + 1] - ex1 + bk1,
                           s.mm(kHalfThick[i + 1])));
    for (double sx : {-1.0, 1.0}) {
      const Vec3 r0 = centres[i] + frames[i].col(0) * s.mm(sx * kRoof[i]) + bk0;
      const Vec3 r1 = centres[i + 1] + frames[i + 1].col(0) * s.mm(sx * kRoof[i + 1]) + bk1;
      parts.push_back(plate4(crest[i], crest[i + 1], r1, r0, s.mm(3.5)));
    }
  }
  for (double sx : {-1.0, 1.0}) {  // alae: thick wings beside the S1 body
    parts.push_back(ellipsoid(centres[0] + frames[0] * Vec3(sx * s.mm(36), s.mm(2), s.mm(8)), Vec3(s.mm(20), s.mm(16), s.mm(18)), frames[0]));
  }
  parts.push_back(curved_tube(crest, std::vector<double>(crest.size(), s.mm(4)), 3));
  for (double sx : {-1.0, 1.0}) parts.push_back(sphere(Vec3(sx * s.mm(19), y1 + s.mm(14), z1 + s.mm(30)), s.mm(6)));  // sup. articular
  s.add("sacrum", Side::None, JointId::SpineBase, unite(parts, s.mm(5)), kVoxelFlat);

  // Coccyx below the apex, curling forward.
  std::vector<Shape> co;
  struct CoSeg { double dy, dz, w, d; };
  constexpr std::array<CoSeg, 4> coc = {{{123, 35, 11, 6}, {135, 35, 8, 5}, {145, 32, 6, 4}, {153, 28, 4.5, 3.5}}};
  for (const CoSeg& c : coc) co.push_back(ellipsoid(Vec3(0, y1 - s.mm(c.dy), z1 + s.mm(c.dz)), Vec3(s.mm(c.w), s.mm(5.5), s.mm(c.d))));
  s.add("coccyx", Side::None, JointId::SpineBase, unite(co, s.mm(3)), kVoxelPhalanx);
}

// ---------------------------------------------------------------------------------------------
// Thorax: ribs, costal cartilages, sternum
// ---------------------------------------------------------------------------------------------

/// Rib half widths relative to the widest (ribs 7–8), from BP3D's rib extents (the first rib
/// 0.41: at 0.47 its curve was 25 % too wide across; the sixth 1.0, as wide as the seventh:
/// BP3D's sixth ribs 122 mm across against the seventh's 126, and at 0.98 the left sixth
/// was 12 % narrow across its curve).
constexpr double kRibWidth[12] = {0.41, 0.72, 0.82, 0.88, 0.94, 1.0, 1.0, 1.0, 0.97, 0.93, 0.84, 0.66};

/// How far each rib's curve departs from a plane (its torsion; 1 = the shape the profile below
/// gives, 0 = flat in the plane through its head, tubercle and front end): the first rib is
/// flat, the second nearly so, the typical ribs twisted most at 6–8 and the floating ribs
/// nearly flat (Gray's). The figures make each rib's smallest extent BP3D's: the first
/// version's were 24–109 % too thick for ribs 1–4 and 11–12 and 11–19 % too thin for 6–8.
/// Rib 6 1.4 like rib 7 (at 1.25, with its width, 8 % narrow across its curve against BP3D's
/// 101 mm); rib 9 1.0 (at 1.15 the left ninth was 11 % thicker than BP3D's 25.5 mm).
/// How far the floating ribs' shafts (11, 12) are drawn from the cage's ellipse toward the
/// chord from tubercle to tip (0 = on the ellipse).
constexpr double kFloatingStraighten[2] = {0.2, 0.6};
constexpr double kRibTwist[12] = {0.0, 0.15, 0.55, 0.7, 1.0, 1.4, 1.4, 1.3, 1.0, 1.0, 0.5, 0.3};

/// The clavicle's forward bow (mm) at 35 % and 70 % of its length (medial two thirds convex
/// forward, the lateral third concave: the S was 18 % too shallow against BP3D at 14 and 4 mm),
/// and its vertical thickening: ×1.4 (was 0.85) because
/// BodyParts3D's clavicle was 40 % thicker than the first version's (docs/anatomy_comparison.md;
/// scaling its front–back depth too made it 15 % longer).
constexpr double kClavicleBow[2] = {20, 2};
constexpr double kClavicleThick = 1.4;

constexpr std::array<const char*, 12> kOrdinal = {"first", "second", "third", "fourth", "fifth", "sixth",
                                                  "seventh", "eighth", "ninth", "tenth", "eleventh", "twelfth"};

/// The anterior end of rib n (1..12), right side; ribs 1–7 at their costochondral junction
/// (the cartilages 1–3 run medially, 4–7 rise ever more to the sternum: Gray's), 8–10 on the
/// costal margin, rib 10's lowest point at the ANSUR tenth-rib height, 11–12 free.
Vec3 rib_front_end(const Skeleton& s, int n) {
  // Lateral offset (mm) of the costochondral junction and its drop below the costal notch
  // (ribs 2–5 reach further forward and down than in the first version, whose ribs 2–5 were
  // 10–18 % short and cartilages 2–4 28–55 % long against BP3D).
  // Ribs 3–4 end 2 and 6 mm nearer the sternum than that (their cartilages were 14 and 12 %
  // longer than BP3D's, the ribs 5 and 7 % shorter).
  // Rib 7 ends 6 mm further out and 16 mm lower (BP3D's seventh cartilage rises 80 mm from
  // the rib to the xiphisternal junction over 105 mm across; at 97 and 50 mm the cartilage
  // was 17–19 % short of BP3D's 136 mm), the costal margin of ribs 8–10 where it was. Rib 1
  // ends 3 mm further out (BP3D's first cartilage spans 33 mm across; at 40 mm the right
  // one was 11 % short of BP3D's 42 mm).
  constexpr double kX[7] = {43, 40, 41, 48, 70, 88, 103};
  constexpr double kDrop[7] = {-4, 12, 16, 22, 25, 34, 66};
  constexpr double kMarginTop = 50;  // the costal margin (ribs 8–10) starts 50 mm below notch 7
  if (n <= 7) {
    const Vec3& notch = s.sternal_notch[n - 1];
    return Vec3(s.mm(kX[n - 1]), notch.y() - s.mm(kDrop[n - 1]), 0);
  }
  // The landmark is the margin's lower edge: the rib's centreline lies ~12 mm above it.
  const double y10 = s.b.dims().tenth_rib_height + s.mm(12);
  const double y7 = s.sternal_notch[6].y() - s.mm(kMarginTop);
  if (n <= 10) {
    // On the costal margin, ever more lateral: 0.76 / 0.84 / 0.91 of the rib's half width.
    const double t = (n - 7) / 3.0;
    const double frac = 0.76 + 0.075 * (n - 7);
    return Vec3(frac * s.cage_half_width * kRibWidth[n - 1], y7 + t * (y10 - y7), 0);
  }
  const Vertebra& v = s.spine[kT1 + n - 1];
  return Vec3(0, v.c.y() - s.mm(n == 11 ? 95 : 72), 0);
}

/// How far behind the canal the rib's tubercle lies (mm): the upper ribs' necks run laterally
/// (T1–T2 transverse processes point out), the others back to the rib angle.
double rib_back_offset(int n) { return n == 1 ? 4.0 : (n == 2 ? 9.0 : 14.0); }

/// Rib n (1..12) on `side`: head at its vertebra's body, neck to the tubercle at the
/// transverse process, angle, then around the cage on an ellipse (half width from the chest
/// breadth, back at the rib angles, front at the sternum) down to its anterior end; a
/// flattened section (tall and thin; the first rib flat and broad).
void add_rib(const Skeleton& s, int n, Side side) {
  const double sx = Builder::sx(side);
  const Vertebra& v = s.spine[kT1 + n - 1];
  const Nominal& nv = kLevels[kT1 + n - 1];
  const double a = s.cage_half_width * kRibWidth[n - 1];
  const Vec3 head = v.c + Vec3(sx * v.w * 0.95, v.hh * 0.6, v.d * 0.5);
  const Vec3 tubercle = v.c + Vec3(sx * s.mm(nv.tp - 2), s.mm(1), v.d + s.mm(nv.canal_d + rib_back_offset(n)));
  const double z_back = tubercle.z() + s.mm(n <= 2 ? 4.0 * n : 16.0);
  Vec3 end = rib_front_end(s, n);
  // Cage front at this rib: the sternum line (interpolated by height), receding below it.
  const double t_st = std::clamp((s.jugular.y() - end.y()) / (s.jugular.y() - s.xiphisternal.y()), 0.0, 1.3);
  const double z_front = s.jugular.z() + t_st * (s.xiphisternal.z() - s.jugular.z()) + s.mm(8) + s.mm(std::max(0, n - 7) * 14);
  const double zc = 0.5 * (z_back + z_front), bz = 0.5 * (z_back - z_front);
  const double th_angle = std::asin(std::clamp((std::abs(tubercle.x()) + s.mm(18)) / a, 0.0, 0.95));
  double th_end;
  if (n <= 10) {
    th_end = std::numbers::pi - std::asin(std::clamp(end.x() / a, 0.0, 1.0));
  } else {
    th_end = n == 11 ? 2.1 : 1.35;  // floating ribs end in the flank
  }
  constexpr int kSteps = 9;
  std::vector<Vec3> pts = {head, tubercle};
  std::vector<double> radii = {s.mm(5), s.mm(5.5)};
  const double r_mid = s.mm(n == 1 ? 8 : (n >= 11 ? 5.5 : 6.8));
  for (int i = 0; i <= kSteps; ++i) {
    const double t = static_cast<double>(i) / kSteps;
    const double th = th_angle + t * (th_end - th_angle);
    const double fall = 0.5 * (t + t * t * (3 - 2 * t));  // descends mostly in its lateral part
    pts.emplace_back(sx * a * std::sin(th), tubercle.y() + fall * (end.y() - tubercle.y()), zc + bz * std::cos(th));
    radii.push_back(n >= 11 ? r_mid * (1.0 - 0.45 * t) : r_mid * (1.0 + 0.1 * t));
  }
  // The floating ribs are barely curved (Gray's: the 11th slightly, the 12th hardly at all):
  // their shafts drawn toward the tubercle–tip chord by kFloatingStraighten (on the cage's
  // ellipse their width across the curve was 14 and 25 % over BP3D's).
  if (n >= 11) {
    const double f = kFloatingStraighten[n - 11];
    const Vec3 T = pts[1], E = pts.back(), ch = (E - T).normalized();
    for (std::size_t i = 2; i + 1 < pts.size(); ++i) {
      const Vec3 on_chord = T + ch * ch.dot(pts[i] - T);
      pts[i] += f * (on_chord - pts[i]);
    }
  }
  // Torsion: blend each shaft point's height with the plane y = y_t + g_z (z − z_t) +
  // g_x (|x| − |x_t|) through the head, the tubercle and the front end.
  Vec3 normal = kUp;  // of that plane
  {
    const Vec3 &H = pts[0], &T = pts[1], &E = pts.back();
    const double a11 = E.z() - T.z(), a12 = std::abs(E.x()) - std::abs(T.x()), b1 = E.y() - T.y();
    const double a21 = H.z() - T.z(), a22 = std::abs(H.x()) - std::abs(T.x()), b2 = H.y() - T.y();
    const double det = a11 * a22 - a12 * a21;
    if (std::abs(det) > 1e-12) {
      const double gz = (b1 * a22 - a12 * b2) / det, gx = (a11 * b2 - b1 * a21) / det;
      const double twist = kRibTwist[n - 1];
      for (std::size_t i = 2; i < pts.size(); ++i) {
        const double y_plane = T.y() + gz * (pts[i].z() - T.z()) + gx * (std::abs(pts[i].x()) - std::abs(T.x()));
        pts[i].y() = y_plane + twist * (pts[i].y() - y_plane);
      }
      normal = Vec3(-gx * sx, 1.0, -gz).normalized();
    }
  }
  // Per-segment flattened cones: thin across the cage wall (radially), the first rib thin
  // across its own plane (its faces look up and forward, down and back).
  std::vector<Shape> segs;
  const auto sp = spline(pts, 2);
  const auto rr = spline_radii(radii, sp.size());
  for (std::size_t i = 0; i + 1 < sp.size(); ++i) {
    const Vec3 mid = 0.5 * (sp[i] + sp[i + 1]);
    Vec3 radial(mid.x(), 0, mid.z() - zc);
    radial = radial.norm() > 1e-6 ? Vec3(radial.normalized()) : kRight;
    const Vec3 thin = n == 1 ? normal : radial;
    Vec3 along = (sp[i + 1] - sp[i]);
    if (along.norm() < 1e-6) continue;
    along.normalize();
    const Mat3 R = basis(along, thin);  // z column = thin direction
    // The floating ribs' tapering ends stay 5 mm thick (at half their radius they thinned to 3 mm,
    // below what Light detail meshes whole).
    // The straighter 12th rib 0.8 thick (at 0.7 its smallest extent was 12–14 % under BP3D's).
    segs.push_back(scaled(round_cone(sp[i], sp[i + 1], rr[i], rr[i + 1]), mid, Vec3(1, 1, n == 12 ? 0.8 : (n == 11 ? 0.7 : 0.5)), R));
  }
  s.add(sided_name(side, std::string(kOrdinal[n - 1]) + " rib"), side, JointId::SpineMid, unite(segs, s.mm(1)), kVoxelRib);
}

/// The front end of rib n on `side` as placed by add_rib (for the cartilages).
Vec3 rib_end_point(const Skeleton& s, int n, Side side) {
  const double sx = Builder::sx(side);
  const Vertebra& v = s.spine[kT1 + n - 1];
  const Nominal& nv = kLevels[kT1 + n - 1];
  const double a = s.cage_half_width * kRibWidth[n - 1];
  const double z_back = v.c.z() + v.d + s.mm(nv.canal_d + rib_back_offset(n)) + s.mm(n <= 2 ? 4.0 * n : 16.0);
  const Vec3 end = rib_front_end(s, n);
  const double t_st = std::clamp((s.jugular.y() - end.y()) / (s.jugular.y() - s.xiphisternal.y()), 0.0, 1.3);
  const double z_front = s.jugular.z() + t_st * (s.xiphisternal.z() - s.jugular.z()) + s.mm(8) + s.mm(std::max(0, n - 7) * 14);
  const double zc = 0.5 * (z_back + z_front), bz = 0.5 * (z_back - z_front);
  const double th = std::numbers::pi - std::asin(std::clamp(end.x() / a, 0.0, 1.0));
  return Vec3(sx * a * std::sin(th), end.y(), zc + bz * std::cos(th));
}

/// Costal cartilages 1–10 on `side`: 1–7 to their sternal notches (6 and 7 bending up),
/// 8–10 to the lower border of the cartilage above (the costal margin).
void add_costal_cartilages(const Skeleton& s, Side side) {
  const double sx = Builder::sx(side);
  std::array<std::vector<Vec3>, 10> path;
  for (int n = 1; n <= 10; ++n) {
    const Vec3 e = rib_end_point(s, n, side);
    Vec3 m_end;
    if (n <= 7) {
      const Vec3& notch = s.sternal_notch[n - 1];
      m_end = Vec3(sx * notch.x(), notch.y(), notch.z());
    } else {
      const auto& above = path[n - 2];
      m_end = above[1] + Vec3(0, -s.mm(4), 0);  // joins the cartilage above near its bend
    }
    // Bend point: lateral cartilages first run medially and down, then up to the sternum.
    const double rise = n >= 5 ? s.mm(4.0 * (n - 4)) : 0.0;
    Vec3 mid = 0.5 * (e + m_end);
    mid.x() = e.x() + 0.45 * (m_end.x() - e.x());
    mid.y() = std::min(e.y(), m_end.y()) - rise * 0.5;
    // The 4th, the first to rise to the sternum, climbs from its rib end without dipping first
    // (level with the rib end at its bend it was 14–16 % wider than BP3D's across its curve).
    if (n == 4) mid.y() = e.y() + 0.2 * (m_end.y() - e.y());
    mid.z() -= s.mm(6);  // bowed forward
    path[n - 1] = {e, mid, m_end};
    const double r = 1.2 * s.mm(n <= 7 ? 5.5 : 4.5);  // 1.2: BodyParts3D's were 15–18 % wider and thicker
    const std::string name = sided_name(side, std::string(kOrdinal[n - 1]) + " costal cartilage");
    std::vector<Vec3> ctrl = path[n - 1];
    std::vector<double> radii = {r, r * 0.9, r * 0.85};
    if (n >= 5 && n <= 7) {
      // Cartilages 5–7 rise from their bend to the sternum over the chest's forward convexity,
      // so they do not lie in one plane: their ascending part bowed forward by 3, 5 and 10 mm
      // (in the plane of rib end, bend and notch they were 9–38 % thinner than BP3D's across it).
      constexpr double kAscentBow[3] = {3, 5, 10};
      const Vec3 q = mid + 0.55 * (m_end - mid) - Vec3(0, 0, s.mm(kAscentBow[n - 5]));
      ctrl = {e, mid, q, m_end};
      radii = {r, r * 0.9, r * 0.87, r * 0.85};
    }
    Shape cart = curved_tube(ctrl, radii, 5);
    if (n <= 3) {
      // The upper cartilages are flat, broad in the chest wall and thin across it, the first
      // broadest (Gray's); round, cartilages 1–3 were 18–43 % too thick across the wall and
      // the first 24 % too narrow against BP3D. Thin across the wall's normal (forward and up).
      const Vec3 along = (m_end - e).normalized();
      const double kWide[3] = {1.35, 1.0, 1.0}, kThin[3] = {0.7, 0.85, 0.8};
      cart = scaled(cart, 0.5 * (e + m_end), Vec3(kWide[n - 1], 1, kThin[n - 1]), basis(along, Vec3(0, 0.6, -0.8)));
    }
    // At Light detail (twice the voxel) meshed at the small bones' voxel: at the ribs' one the
    // short upper cartilages came out with left and right a voxel apart in length.
    s.add(name, side, JointId::SpineMid, cart, s.b.detail() == Detail::Light ? kVoxelSmall : kVoxelRib);
  }
}

/// The clavicle's centreline (sternoclavicular joint beside the jugular notch, then back and up
/// to the acromioclavicular joint above the shoulder), before its vertical thickening.
std::vector<Vec3> clavicle_centreline(const Skeleton& s, Side side) {
  const double sx = Builder::sx(side);
  const Vec3 sh = s.J(Builder::sided(JointId::ShoulderRight, side));
  const Vec3 sc = s.jugular + Vec3(sx * s.mm(24), s.mm(6), s.mm(10));  // sternoclavicular
  const Vec3 ac = sh + Vec3(-sx * s.mm(12), s.mm(30), s.mm(16));       // acromioclavicular
  const Vec3 d = ac - sc;
  return {sc, sc + 0.35 * d + Vec3(0, s.mm(3), -s.mm(kClavicleBow[0])), sc + 0.7 * d + Vec3(0, s.mm(2), -s.mm(kClavicleBow[1])),
          ac - Vec3(sx * s.mm(4), 0, -s.mm(2))};
}
/// The centre about which the clavicle is thickened (the middle of its lateral third).
Vec3 clavicle_lateral(const std::vector<Vec3>& pts) { return pts[2] + 0.5 * (pts[3] - pts[2]); }

/// The clavicle's sternal end as add_clavicle places it: the centre of its end cap, after the
/// clavicle's vertical thickening about its lateral third.
Vec3 clavicle_sternal_end(const Skeleton& s, Side side) {
  const auto pts = clavicle_centreline(s, side);
  const Vec3 lateral = clavicle_lateral(pts);
  return lateral + Vec3(pts[0].x() - lateral.x(), kClavicleThick * (pts[0].y() - lateral.y()), pts[0].z() - lateral.z());
}

/// Manubrium, body of sternum (widest at the 4th–5th cartilages) and xiphoid process: plates
/// in the inclined sternal plane, their fronts where the first version had them. Against BP3D
/// the first version's were 38–56 % too thin, so: manubrium 16 mm thick with a 26 mm thick
/// superior border, and clavicular notches that seat the clavicles' ends; body 15 mm thick and
/// bowed 5 mm back at its middle; the xiphoid a short thick tongue. The three are 2 mm apart
/// at the manubriosternal and xiphisternal joints (fibrocartilage), where the first version's
/// plates overlapped.
void add_sternum(const Skeleton& s) {
  auto w = [&](double mmx) { return Vec3(s.mm(mmx), 0, 0); };
  // Plate half thicknesses (mm); each plate's mid-plane lies 1 mm + its half thickness behind
  // the front surface.
  constexpr double kManubrium = 8, kBody = 7.5, kXiphoid = 7, kJoint = 1;
  auto back = [&](double r) { return Vec3(0, 0, s.mm(1 + r)); };
  {
    const Vec3 j = s.jugular + back(kManubrium);
    const Vec3 u = (s.angle - s.jugular).normalized();
    const Vec3 a = s.angle + back(kManubrium) - u * s.mm(kManubrium + kJoint);
    const Vec3 j_down = u * s.mm(8);
    const double r = kManubrium, dw = r - 5;  // narrower outlines keep the widths of 5 mm plates
    Shape man = unite({plate4(j - w(26 - dw) + j_down, j + w(26 - dw) + j_down, a + w(14 - dw), a - w(14 - dw), s.mm(r)),
                       plate(j - w(12), j + w(12), a, s.mm(r)),
                       capsule(j - w(16) + j_down + Vec3(0, 0, s.mm(3)), j + w(16) + j_down + Vec3(0, 0, s.mm(3)), s.mm(13))},
                      s.mm(3));
    for (Side side : {Side::Right, Side::Left}) {  // clavicular notches around the clavicle's end cap (9 mm × 1.4)
      man = subtract(man, ellipsoid(clavicle_sternal_end(s, side), Vec3(s.mm(10), s.mm(14), s.mm(10))), s.mm(1));
    }
    s.add("manubrium", Side::None, JointId::SpineMid, man, kVoxelSmall);
  }
  const Vec3 u = (s.xiphisternal - s.angle).normalized();
  const Vec3 a = s.angle + back(kBody) + u * s.mm(kBody + kJoint), x = s.xiphisternal + back(kBody) - u * s.mm(kBody + kJoint);
  const Vec3 mid = s.angle + back(kBody) + 0.6 * (s.xiphisternal - s.angle) + Vec3(0, 0, s.mm(5));
  const double dw = kBody - 5.5;
  Shape body = unite({plate4(a - w(14 - dw), a + w(14 - dw), mid + w(18 - dw), mid - w(18 - dw), s.mm(kBody)),
                      plate4(mid - w(18 - dw), mid + w(18 - dw), x + w(12 - dw), x - w(12 - dw), s.mm(kBody))},
                     s.mm(3));
  s.add("body of sternum", Side::None, JointId::SpineMid, body, kVoxelSmall);
  // Xiphoid: from 5 mm below the xiphisternal junction, 40 % of the nominal length (BP3D 22 mm long,
  // 15 mm thick).
  const Vec3 xb = s.xiphisternal + back(kXiphoid) + u * s.mm(5), t = xb + 0.4 * (s.xiphoid_tip - s.xiphisternal);
  s.add("xiphoid process", Side::None, JointId::SpineMid, plate(xb - w(4), xb + w(4), t, s.mm(kXiphoid)), kVoxelPhalanx);
}

// ---------------------------------------------------------------------------------------------
// Shoulder girdle
// ---------------------------------------------------------------------------------------------

/// Clavicle: S-shaped (medial two thirds convex forward, lateral third concave), from the
/// sternoclavicular joint beside the jugular notch back and up to the acromioclavicular joint
/// above the shoulder (BP3D 152 mm ≈ 0.089 H).
void add_clavicle(const Skeleton& s, Side side) {
  const auto pts = clavicle_centreline(s, side);
  Shape c = curved_tube(pts, {s.mm(9), s.mm(6.5), s.mm(6), s.mm(7)}, 5);
  s.add(sided_name(side, "clavicle"), side, JointId::SpineShoulder, scaled(c, clavicle_lateral(pts), Vec3(1, kClavicleThick, 1)),
        kVoxelSmall);
}

/// Scapula: triangular blade on the back of ribs 2–7 (medial border ~7 cm from the midline,
/// inferior angle 0.068 H below the glenohumeral joint: at 0.077 H, BP3D's 129 mm, the blade
/// came out 12 % longer than BP3D's along its main axis), thick lateral border, spine rising to
/// the acromion over the humeral head, coracoid hooking 40 mm forward (at 28 mm the scapula was
/// 33 % thin across its smallest extent), glenoid cup facing the humeral head.
void add_scapula(const Skeleton& s, Side side) {
  const double sx = Builder::sx(side);
  const Vec3 sh = s.J(Builder::sided(JointId::ShoulderRight, side));
  const double rh = s.r_humeral_head;
  auto back_at = [&](double y) {  // posterior surface of the cage at height y
    int best = kT1;
    for (int i = kT1; i <= kT12; ++i) {
      if (std::abs(s.spine[i].c.y() - y) < std::abs(s.spine[best].c.y() - y)) best = i;
    }
    const Vertebra& v = s.spine[best];
    return v.c.z() + v.d + s.mm(kLevels[best].canal_d + 14 + 16 + 9);
  };
  const Vec3 glenoid = sh + Vec3(-sx * (rh + s.mm(4)), 0, s.mm(6));
  const Vec3 neck = glenoid + Vec3(-sx * s.mm(12), 0, s.mm(10));
  const double y_sup = sh.y() + s.mm(22), y_root = sh.y() - s.mm(8), y_inf = sh.y() - 0.068 * s.H;
  const Vec3 sup(sx * s.mm(76), y_sup, back_at(y_sup) - s.mm(10));
  const Vec3 root(sx * s.mm(72), y_root, back_at(y_root) - s.mm(4));
  const Vec3 inf(sx * s.mm(92), y_inf, back_at(y_inf) - s.mm(6));
  const Vec3 lat_mid = neck + 0.35 * (inf - neck) + Vec3(sx * s.mm(6), 0, 0);
  const double blade = s.mm(3.4);  // the fossae are 2–4 mm thick; 7 mm keeps the plate whole at this voxel size
  std::vector<Shape> parts = {plate(sup, root, neck, blade), plate(root, inf, lat_mid, blade), plate(root, lat_mid, neck, blade),
                              curved_tube({neck, lat_mid, inf}, {s.mm(6), s.mm(5.5), s.mm(5)}, 4),  // lateral border
                              curved_tube({sup, root, inf}, {s.mm(3.2), s.mm(3.5), s.mm(4.5)}, 4),   // medial border
                              capsule(sup, neck + Vec3(0, s.mm(10), 0), s.mm(3))};                 // superior border
  // Spine of the scapula: a ridge from the root to the acromion, standing off the back.
  // The acromion over the back of the humeral head, its angle posterior (Gray's): 18 mm behind
  // the joint centre (at 12 mm, with the coracoid at 46 mm, the scapula was 13 % thin across
  // its blade against BP3D).
  const Vec3 acromion = sh + Vec3(-sx * s.mm(10), rh + s.mm(9), s.mm(18));
  const Vec3 spine_lat = acromion + Vec3(-sx * s.mm(22), -s.mm(6), s.mm(10));
  parts.push_back(curved_tube({root + Vec3(0, 0, s.mm(3)), 0.5 * (root + spine_lat) + Vec3(0, s.mm(4), s.mm(10)), spine_lat},
                              {s.mm(4), s.mm(6), s.mm(6.5)}, 4));
  parts.push_back(plate(root, spine_lat, neck, s.mm(3)));
  parts.push_back(ellipsoid(acromion, Vec3(s.mm(15), s.mm(5.5), s.mm(18)), basis(kUp, Vec3(sx * 0.5, 0, 1))));
  // Coracoid: up from the neck, then forward and lateral.
  const Vec3 cor0 = neck + Vec3(sx * s.mm(2), s.mm(18), -s.mm(2));
  // (Its tip 46 mm forward: at 40 mm the scapula was still 19 % thin across its smallest extent,
  // perpendicular to the blade, against BP3D.)
  parts.push_back(curved_tube({cor0, cor0 + Vec3(sx * s.mm(2), s.mm(6), -s.mm(25)), cor0 + Vec3(sx * s.mm(12), s.mm(2), -s.mm(46))},
                              {s.mm(6), s.mm(5.5), s.mm(4.5)}, 4));
  parts.push_back(ellipsoid(glenoid, Vec3(s.mm(9), s.mm(19), s.mm(13)), basis(kUp, Vec3(-sx * 0.4, 0, 1))));
  Shape scap = subtract(unite(parts, s.mm(3)), sphere(sh, rh + s.mm(1.5)), s.mm(1));
  s.add(sided_name(side, "scapula"), side, JointId::SpineShoulder, scap, kVoxelVertebra);
}

// ---------------------------------------------------------------------------------------------
// Upper limb
// ---------------------------------------------------------------------------------------------

/// A limb segment's frame: d = distal unit vector (parent → child joint), lat = the side's
/// lateral direction made orthogonal to it, fwd = anterior (−z) made orthogonal to both.
struct LimbFrame {
  Vec3 d, lat, fwd;
};
LimbFrame limb_frame(const Vec3& from, const Vec3& to, double sx) {
  const Mat3 R = basis(from - to, kBack);  // y up along the limb, z back
  LimbFrame f;
  f.d = -R.col(1);
  f.lat = R.col(0) * sx;
  f.fwd = -R.col(2);
  return f;
}

/// Humerus, radius and ulna on `side`. Humerus ≈ 1.1 × shoulder–elbow (head above the joint
/// centre, trochlea below the elbow centre); radius lateral (thumb side) from its head under
/// the capitulum to the styloid; ulna medial with the olecranon behind the elbow.
void add_arm_bones(const Skeleton& s, Side side) {
  const double sx = Builder::sx(side);
  const Vec3 sh = s.J(Builder::sided(JointId::ShoulderRight, side));
  const Vec3 el = s.J(Builder::sided(JointId::ElbowRight, side));
  const Vec3 wr = s.J(Builder::sided(JointId::WristRight, side));
  const LimbFrame u = limb_frame(sh, el, sx);
  const double L = (el - sh).norm();
  const double rh = s.r_humeral_head;
  {
    std::vector<Shape> p;
    p.push_back(sphere(sh, rh));
    p.push_back(ellipsoid(sh + u.lat * s.mm(19) + u.d * s.mm(4) + u.fwd * s.mm(3), Vec3(s.mm(13), s.mm(20), s.mm(15))));  // greater tubercle
    p.push_back(sphere(sh + u.fwd * s.mm(17) + u.lat * s.mm(6) + u.d * s.mm(10), s.mm(7)));  // lesser tubercle
    const Vec3 top = sh + u.d * (0.16 * L) + u.lat * s.mm(7);
    const Vec3 mid = sh + u.d * (0.55 * L) + u.lat * s.mm(3);
    const Vec3 low = el - u.d * (0.14 * L) + u.fwd * s.mm(1);
    p.push_back(tube({sh + u.d * s.mm(10) + u.lat * s.mm(6), top, mid, low}, {s.mm(17), s.mm(12), s.mm(11), s.mm(12)}));
    // Distal end: flattened supracondylar flare, epicondyles (63 mm across: the first version's
    // 70 mm was 12 % wider than BP3D's), trochlea (medial) and capitulum.
    const Vec3 med_epi = el - u.lat * s.mm(28) - u.d * s.mm(4) + u.fwd * s.mm(-3);
    const Vec3 lat_epi = el + u.lat * s.mm(23) - u.d * s.mm(6);
    p.push_back(plate(low, med_epi, lat_epi, s.mm(7)));
    p.push_back(sphere(med_epi, s.mm(8)));
    p.push_back(sphere(lat_epi, s.mm(6.5)));
    p.push_back(capsule(el - u.lat * s.mm(20), el - u.lat * s.mm(2), s.mm(11)));  // trochlea
    p.push_back(sphere(el + u.lat * s.mm(11) + u.fwd * s.mm(4), s.mm(10)));      // capitulum
    s.add(sided_name(side, "humerus"), side, Builder::sided(JointId::ShoulderRight, side), unite(p, s.mm(5)), kVoxelLong);
  }
  const LimbFrame f = limb_frame(el, wr, sx);
  const Vec3 back = -f.fwd;
  const double Lf = (wr - el).norm();
  {
    // Radius: head disc under the capitulum, neck, tuberosity, shaft bowed laterally,
    // broad distal end with the styloid on the thumb side.
    std::vector<Shape> p;
    const Vec3 head = el + f.lat * s.mm(11) + f.d * s.mm(17) + f.fwd * s.mm(3);
    p.push_back(elliptic_cylinder(head, basis(-f.d, back), s.mm(11), s.mm(11), s.mm(5), s.mm(2)));
    const Vec3 neck = head + f.d * s.mm(15);
    const Vec3 mid = el + f.d * (0.55 * Lf) + f.lat * s.mm(18);
    const Vec3 dist = wr - f.d * s.mm(14) + f.lat * s.mm(10);
    p.push_back(tube({head, neck, mid, dist}, {s.mm(8), s.mm(7), s.mm(7.5), s.mm(11)}));
    p.push_back(sphere(neck + f.d * s.mm(12) - f.lat * s.mm(4) + f.fwd * s.mm(2), s.mm(7)));  // radial tuberosity
    // Distal end 25 mm front to back (at 22 mm the radius was 10–13 % thin on its smallest extent
    // against BP3D).
    p.push_back(ellipsoid(wr - f.d * s.mm(9) + f.lat * s.mm(8), Vec3(s.mm(16), s.mm(11), s.mm(12.5)),
                          basis(-f.d, back)));
    p.push_back(round_cone(wr - f.d * s.mm(6) + f.lat * s.mm(18), wr + f.d * s.mm(2) + f.lat * s.mm(23), s.mm(6), s.mm(4)));  // styloid
    s.add(sided_name(side, "radius"), side, Builder::sided(JointId::ElbowRight, side), unite(p, s.mm(4)), kVoxelLong);
  }
  {
    // Ulna: olecranon behind and above the elbow centre, trochlear notch around the trochlea,
    // coronoid in front, shaft tapering to the head and styloid at the wrist (little finger side).
    // The olecranon's tip ~22 mm above the elbow centre and the ulnar styloid ending ~10 mm short
    // of the radial one (Gray's: the radial styloid reaches further distally): with the tip at
    // 31 mm and the styloid past the wrist joint the ulna was 10 % longer than BP3D's, 16 %
    // longer than our radius where BP3D's is 8 %.
    std::vector<Shape> p;
    const Vec3 olecranon = el - f.d * s.mm(11) + back * s.mm(14) - f.lat * s.mm(10);
    const Vec3 below = el + f.d * s.mm(28) + back * s.mm(5) - f.lat * s.mm(12);
    // The proximal ulna ~25 mm across (olecranon and coronoid with the radial notch): round at
    // 22 mm, the ulna was 11–17 % narrower than BP3D's across its smallest extent.
    p.push_back(scaled(round_cone(olecranon, below, s.mm(11), s.mm(10)), 0.5 * (olecranon + below), Vec3(1.2, 1, 1),
                       basis(-f.d, back)));
    p.push_back(sphere(el + f.d * s.mm(11) + f.fwd * s.mm(9) - f.lat * s.mm(11), s.mm(7)));  // coronoid
    const Vec3 head = wr - f.d * s.mm(16) - f.lat * s.mm(15) + back * s.mm(3);
    p.push_back(tube({below, el + f.d * (0.5 * Lf) - f.lat * s.mm(14) + back * s.mm(4), head}, {s.mm(10), s.mm(7), s.mm(6)}));
    p.push_back(sphere(head, s.mm(8.5)));
    p.push_back(round_cone(head, wr - f.d * s.mm(5) - f.lat * s.mm(19) + back * s.mm(5), s.mm(4.5), s.mm(3)));  // styloid
    Shape ulna = subtract(unite(p, s.mm(4)), capsule(el - f.lat * s.mm(24), el - f.lat * s.mm(0), s.mm(11.5)), s.mm(1));
    s.add(sided_name(side, "ulna"), side, Builder::sided(JointId::ElbowRight, side), ulna, kVoxelLong);
  }
}

/// A phalanx or metapodial: tapered shaft from base to head with a slightly flattened
/// section (palmar/plantar side flat) and knobbed ends. `section` scales (width, length, depth)
/// about the middle.
Shape small_long_bone(const Vec3& a, const Vec3& b, double r_base, double r_head, const Vec3& flat_dir,
                      const Vec3& section = Vec3(1, 1, 1)) {
  const Vec3 along = (b - a).normalized();
  const Mat3 R = basis(along, flat_dir);
  const Vec3 mid = 0.5 * (a + b);
  const double r_shaft = 0.62 * std::min(r_base, r_head);
  Shape sh = unite({round_cone(a, mid, r_base * 0.95, r_shaft), round_cone(mid, b, r_shaft, r_head * 0.9),
                    sphere(b - along * (0.6 * r_head), r_head)},
                   0.35 * r_shaft);
  return scaled(sh, mid, Vec3(section.x(), section.y(), 0.8 * section.z()), R);
}

/// Section scales (width, length, depth) per kind of small long bone, from the comparison with
/// BodyParts3D (docs/anatomy_comparison.md): the first version's phalanges were 25–45 % too
/// narrow and thin (mean over each kind, both sides), its distal phalanges 8–15 % too long with
/// the tuft, its metacarpals 8 % short. A second pass widened the distal phalanges of the
/// fingers (were 10–22 % narrow), the middle and distal phalanges of the toes (10–17 %) and the
/// metatarsals (10–19 %), and thickened the toes' distal phalanges (up to 24 % thin) and the
/// metacarpals (11–13 % thin, mean of II–V).
namespace section {
const Vec3 kFingerShaft(1.70, 0.97, 1.50);   // proximal and middle phalanges of the fingers
const Vec3 kFingerDistal(1.80, 0.88, 1.0);
const Vec3 kMetacarpal(1.62, 1.04, 1.95);
const Vec3 kToeProximal(1.33, 0.98, 1.40);
const Vec3 kToeMiddle(1.68, 0.92, 1.38);
const Vec3 kToeDistal(1.80, 0.94, 1.40);
const Vec3 kMetatarsal(1.60, 1.0, 1.55);
}  // namespace section

/// Hand on `side` in the anatomical position (palm forward, −z): eight carpals in two rows,
/// five metacarpals and fourteen phalanges fanned in the palm plane, the thumb ray aimed at the
/// Thumb joint. Segment ratios of hand length (wrist → middle fingertip; Buryte 1971 /
/// Garrett 1971 via Buchholz et al. 1992): carpus 0.18, metacarpal III 0.34, phalanges III
/// 0.23 / 0.145 / 0.105.
void add_hand(const Skeleton& s, Side side) {
  const double sx = Builder::sx(side);
  const JointId wrist_j = Builder::sided(JointId::WristRight, side);
  const JointId hand_j = Builder::sided(JointId::HandRight, side);
  const Vec3 wr = s.J(wrist_j);
  const Vec3 tip = s.J(Builder::sided(JointId::HandTipRight, side));
  const Vec3 thumb = s.J(Builder::sided(JointId::ThumbRight, side));
  const LimbFrame f = limb_frame(wr, tip, sx);
  const Vec3 back = -f.fwd;
  const double HL = (tip - wr).norm();
  const double kh = HL / (0.108 * kRefStature);  // hand-size scale
  auto m = [&](double x) { return x * 1e-3 * kh; };
  auto at = [&](double lat, double dist, double dorsal) { return Vec3(wr + f.lat * m(lat) + f.d * dist + back * m(dorsal)); };
  struct Carpal { const char* name; double lat, dist, dorsal, rl, rd, rdors, tilt; };
  // Positions: lateral offset (mm), distance below the wrist (fraction of HL), dorsal offset
  // (mm); semi-axes (mm) along the lateral, distal and dorsal axes turned by `tilt` (deg, in the
  // palm plane, lateral toward distal). The semi-axes are half of each carpal's three BP3D
  // extents plus the ~0.3 mm that meshing takes off (the first version's were 10–24 % short on
  // the long axis and up to 30 % too thick: docs/anatomy_comparison.md); the scaphoid,
  // triquetral and trapezium lie oblique in the carpus (Gray's). The trapezium's dorsal
  // semi-axis 6.9 mm (BP3D 14.2 / 12.8 mm thick, right / left: at 7.4 the left was 14 % thick).
  constexpr std::array<Carpal, 8> kCarpals = {{{"scaphoid", 14, 0.050, 1, 13.2, 7.5, 6.7, 20},
                                               {"lunate", 1, 0.045, 2, 9.1, 6.0, 8.8, 0},
                                               {"triquetral", -12, 0.062, 2, 8.9, 6.8, 5.0, -20},
                                               {"pisiform", -15, 0.065, -8, 5.5, 6.4, 4.4, 0},
                                               {"trapezium", 21, 0.140, -3, 11.7, 8.3, 6.9, 55},
                                               {"trapezoid", 9, 0.140, 0, 5.8, 7.2, 8.6, 0},
                                               {"capitate", -2, 0.125, 1, 7.0, 12.0, 8.8, 0},
                                               {"hamate", -15, 0.125, 0, 8.1, 11.8, 10.5, 0}}};
  for (const Carpal& c : kCarpals) {
    const Vec3 p = at(c.lat, c.dist * HL, c.dorsal);
    const double t = c.tilt * kDeg;
    Mat3 Rc;  // columns: long, distal and dorsal axes (mirrored on the left with f.lat)
    Rc.col(0) = (f.lat * std::cos(t) + f.d * std::sin(t)).normalized();
    Rc.col(1) = (f.d * std::cos(t) - f.lat * std::sin(t)).normalized();
    Rc.col(2) = back;
    Shape sh = ellipsoid(p, Vec3(m(c.rl), m(c.rd), m(c.rdors)), Rc);
    if (std::string(c.name) == "hamate") sh = unite(sh, sphere(p + f.fwd * m(8) + f.d * m(3), m(3.5)), m(2));  // hook
    s.add(sided_name(side, c.name), side, wrist_j, sh, kVoxelSmall * 0.8);
  }
  // Fingers II–V: base lateral offset (mm), fan angle toward the thumb side (deg), length
  // factors relative to ray III for metacarpal and the three phalanges (Buchholz 1992).
  struct Ray { const char* finger; double lat, fan, mc, p1, p2, p3; };
  // The index's proximal phalanx and the distal phalanges of III–V are shorter, as in BP3D
  // (proximal II 41 mm; distal III 18.8, IV 16.5, V 16.4 mm, mean of both sides: with Buchholz's
  // factors they were 7, 10, 17–26 and 10 % long).
  constexpr std::array<Ray, 4> kRays = {{{"index finger", 15, 4, 0.97, 0.89, 0.86, 0.94},
                                         {"middle finger", 2, 0, 1.0, 1.0, 1.0, 0.89},
                                         {"ring finger", -10, -4, 0.87, 0.95, 0.94, 0.75},
                                         {"little finger", -21, -9, 0.80, 0.76, 0.70, 0.78}}};
  // Per-ray fit of each bone's section (width, length, depth) on its kind's section::, for the
  // metacarpal and the three phalanges, toward BP3D's means of both sides (width / depth in mm,
  // docs/anatomy_comparison.md): metacarpals II 18.1 wide, III 18.2 / 15.9, IV 14.5 / 14.3,
  // V 13.3 / 12.9 (one section made III 12 % narrow and IV 12–19 % wide and thick); proximal
  // phalanges II 16.0 / 12.4, III 15.9 / 12.4, IV 13.7 wide, V 13.7 / 10.1; middle II 8.5 deep,
  // V 10.4 / 7.9; distal II 9.9 / 6.2, III 10.0 / 6.6, IV 8.7 / 5.0, V 8.7 / 4.8 (the depth fit
  // also scales the tuft).
  constexpr double kFit[4][4][3] = {{{1.04, 1.0, 1.0}, {1.06, 1.0, 1.08}, {1.0, 1.0, 0.95}, {1.06, 1.0, 1.08}},
                                    {{1.08, 1.0, 1.0}, {1.05, 1.0, 1.10}, {1.03, 1.0, 1.03}, {1.065, 1.0, 1.15}},
                                    {{0.89, 1.0, 0.88}, {0.92, 1.0, 1.04}, {1.0, 1.0, 1.0}, {0.89, 1.0, 0.86}},
                                    {{0.96, 1.0, 0.96}, {1.09, 1.0, 1.07}, {1.08, 1.0, 1.04}, {1.08, 1.0, 0.95}}};
  constexpr std::array<const char*, 5> kMcOrdinal = {"first", "second", "third", "fourth", "fifth"};
  const double gap = m(2.5);
  // Ray III fills wrist → fingertip less 5 mm of pulp: carpus 0.18, then the bones.
  const double avail = HL - 0.18 * HL - m(5) - 3 * gap;
  const double fit = avail / ((0.34 + 0.23 + 0.145 + 0.105) * HL);
  for (std::size_t i = 0; i < kRays.size(); ++i) {
    const Ray& r = kRays[i];
    const Vec3 dir = (f.d * std::cos(r.fan * kDeg) + f.lat * std::sin(r.fan * kDeg)).normalized();
    Vec3 p = at(r.lat, 0.18 * HL + (i >= 2 ? m(2) : 0.0), 2);
    const double len[4] = {0.34 * r.mc, 0.23 * r.p1, 0.145 * r.p2, 0.105 * r.p3};
    const double rad[4][2] = {{5.5, 5.5}, {5.2, 4.3}, {4.3, 3.6}, {3.6, 3.0}};
    const char* kinds[4] = {"", "proximal", "middle", "distal"};
    for (int k = 0; k < 4; ++k) {
      const Vec3 q = p + dir * (len[k] * HL * fit);
      const double scale_r = i == 3 ? 0.85 : 1.0;
      const Vec3 fit_k(kFit[i][k][0], kFit[i][k][1], kFit[i][k][2]);
      const Vec3 kind = k == 0 ? section::kMetacarpal : (k == 3 ? section::kFingerDistal : section::kFingerShaft);
      Shape bone = small_long_bone(p, q, m(rad[k][0] * scale_r), m(rad[k][1] * scale_r), back, kind.cwiseProduct(fit_k));
      if (k == 3) bone = unite(bone, sphere(q - dir * m(2), m(3.3 * scale_r * fit_k.z())), m(1));  // tuft
      if (k == 0) {
        s.add(sided_name(side, std::string(kMcOrdinal[i + 1]) + " metacarpal bone"), side, wrist_j, bone, kVoxelSmall);
      } else {
        s.add(std::string(kinds[k]) + " phalanx of " + sided_name(side, r.finger), side, hand_j, bone, kVoxelPhalanx);
      }
      p = q + dir * gap;
    }
  }
  // Thumb: metacarpal I from the trapezium toward the Thumb joint, proximal and distal
  // phalanges (0.23 : 0.155 : 0.135 of HL, scaled to reach the thumb tip less its pulp).
  const Vec3 base = at(24, 0.16 * HL, -4);
  const Vec3 tdir = (thumb - base).normalized();
  // The distal phalanx a larger share (BP3D thumb 48.1 : 31.8 : 25.5 mm, mean of both sides;
  // with 0.23 : 0.16 : 0.12 it was 18 % short, the metacarpal 10 %) and 3.5 mm of pulp.
  const double tlen[3] = {0.23, 0.155, 0.135};
  const double tfit = ((thumb - base).norm() - m(3.5) - 2 * gap) / ((tlen[0] + tlen[1] + tlen[2]) * HL);
  Vec3 p = base;
  // Section fits (width, length, depth) as for the fingers: the metacarpal BP3D 15.3 / 14.4 mm
  // wide / deep (was 8–15 % more) and longer along its knobs, the distal phalanx 7.7 mm deep.
  constexpr double kThumbFit[3][3] = {{0.91, 1.06, 0.90}, {1.0, 1.05, 1.0}, {1.0, 1.12, 1.13}};
  // Radii (mm) of base and head; the metacarpal's and the proximal phalanx's were 6.5/6.0 and
  // 6.0/5.0 in the first version, 20–25 % thicker than BP3D's.
  const double trad[3][2] = {{5.8, 5.3}, {5.0, 4.2}, {4.8, 3.6}};
  for (int k = 0; k < 3; ++k) {
    const Vec3 q = p + tdir * (tlen[k] * HL * tfit);
    const Vec3 kind = k == 0 ? section::kMetacarpal : (k == 2 ? section::kFingerDistal : section::kFingerShaft);
    Shape bone = small_long_bone(p, q, m(trad[k][0]), m(trad[k][1]), (back + f.lat).normalized(),
                                 kind.cwiseProduct(Vec3(kThumbFit[k][0], kThumbFit[k][1], kThumbFit[k][2])));
    if (k == 0) {
      s.add(sided_name(side, "first metacarpal bone"), side, wrist_j, bone, kVoxelSmall);
    } else {
      s.add(std::string(k == 1 ? "proximal" : "distal") + " phalanx of " + sided_name(side, "thumb"), side, hand_j, bone,
            kVoxelPhalanx);
    }
    p = q + tdir * gap;
  }
}

// ---------------------------------------------------------------------------------------------
// Pelvis and lower limb
// ---------------------------------------------------------------------------------------------

/// Hip bone on `side`: ilium wing as plates between the crest landmarks (crest top at the
/// ANSUR iliocristale height, widest at the bicristal breadth), ASIS and pubic symphysis in
/// the anterior pelvic plane, acetabular cup around the hip joint centre (ASIS placed from the
/// HJC by Bell et al. 1990: 30 % of the inter-ASIS distance above, 22 % in front, 14 %
/// lateral), pubic rami and ischium around the obturator foramen, ischial tuberosity 6 cm
/// below the HJC (BP3D 5.8 cm).
void add_hip_bone(const Skeleton& s, Side side) {
  const double sx = Builder::sx(side);
  const Vec3 hj = s.J(Builder::sided(JointId::HipRight, side));
  const auto& d = s.b.dims();
  const double xh = std::abs(hj.x());
  const double iad = 2 * xh / (1 - 2 * 0.14);  // HJC 14 % of IAD medial of each ASIS
  auto P = [&](double x_abs, double y, double z) { return Vec3(sx * x_abs, y, z); };
  const double yc = d.iliocristale_height - s.mm(6);  // crest rim centre below the skin landmark
  const double zh = hj.z();
  const Vec3 asis = P(0.5 * iad, hj.y() + 0.30 * iad, zh - 0.22 * iad);
  const Vec3 aiis = P(xh + s.mm(14), hj.y() + s.mm(36), zh - s.mm(38));
  const Vec3 tubercle = P(0.5 * d.bicristal_breadth - s.mm(6), yc - s.mm(14), zh - s.mm(24));
  const Vec3 crest_top = P(0.5 * d.bicristal_breadth - s.mm(16), yc, zh + s.mm(18));
  const Vec3 crest_back = P(s.mm(72), yc - s.mm(16), zh + s.mm(60));
  const Vec3 psis = P(s.mm(42), s.y_s1_top - s.mm(18), zh + s.mm(80));
  const Vec3 si = P(s.mm(45), s.y_s1_top - s.mm(45), zh + s.mm(58));  // auricular surface
  const Vec3 sciatic = P(s.mm(58), hj.y() + s.mm(18), zh + s.mm(50));
  const Vec3 spine_isch = P(s.mm(46), hj.y() - s.mm(22), zh + s.mm(44));
  const Vec3 ac_top = hj + Vec3(-sx * s.mm(4), s.mm(26), s.mm(4));
  const Vec3 ac_back = hj + Vec3(-sx * s.mm(6), 0, s.mm(24));
  const Vec3 tuber = P(xh - s.mm(22), hj.y() - s.mm(58), zh + s.mm(28));
  const Vec3 pub_tub = P(s.mm(24), hj.y() - s.mm(10), zh - s.mm(52));
  const Vec3 sym_top = P(s.mm(7), hj.y() - s.mm(14), zh - s.mm(52));
  const Vec3 sym_low = P(s.mm(8), hj.y() - s.mm(50), zh - s.mm(46));
  const Vec3 inf_ramus = P(s.mm(30), hj.y() - s.mm(66), zh - s.mm(14));
  std::vector<Shape> p;
  const double rp = s.mm(3.5);  // iliac fossa thickness ~7 mm
  p.push_back(plate(asis, tubercle, ac_top, rp));
  p.push_back(plate(asis, ac_top, aiis, rp));
  p.push_back(plate(tubercle, crest_top, ac_top, rp));
  p.push_back(plate(crest_top, crest_back, sciatic, rp));
  p.push_back(plate(crest_top, sciatic, ac_top, rp));
  p.push_back(plate(crest_back, psis, si, rp * 1.4));
  p.push_back(plate(crest_back, si, sciatic, rp * 1.4));
  p.push_back(curved_tube({asis, tubercle, crest_top, crest_back, psis}, {s.mm(5), s.mm(7), s.mm(6.5), s.mm(6.5), s.mm(7)}, 4));  // crest
  p.push_back(curved_tube({aiis, asis}, {s.mm(5), s.mm(5)}, 2));
  p.push_back(curved_tube({ac_top, sciatic, si}, {s.mm(9), s.mm(8), s.mm(9)}, 3));  // thick posterior column
  p.push_back(capsule(ac_back, spine_isch, s.mm(8)));
  // Acetabulum: a cup around the femoral head, open laterally, down and forward (inclination
  // ~45°, anteversion ~20°).
  const double rf = s.r_femoral_head;
  const Vec3 open = Vec3(sx * 0.70, -0.55, -0.35).normalized();
  Shape cup = subtract(sphere(hj, rf + s.mm(10)), sphere(hj + open * (rf + s.mm(14)), rf + s.mm(6)), s.mm(2));
  p.push_back(cup);
  // Pubis and ischium around the obturator foramen.
  p.push_back(curved_tube({hj + Vec3(-sx * s.mm(10), -s.mm(12), -s.mm(20)), pub_tub, sym_top}, {s.mm(9), s.mm(7), s.mm(7)}, 3));
  p.push_back(plate(pub_tub, sym_top, sym_low, s.mm(5.5)));
  p.push_back(curved_tube({sym_low, inf_ramus, tuber}, {s.mm(6), s.mm(6), s.mm(9)}, 3));
  p.push_back(curved_tube({hj + Vec3(-sx * s.mm(4), -s.mm(20), s.mm(18)), tuber}, {s.mm(12), s.mm(10)}, 2));  // ischium body
  p.push_back(ellipsoid(tuber, Vec3(s.mm(11), s.mm(15), s.mm(13))));
  Shape hip = subtract(unite(p, s.mm(3)), sphere(hj, rf + s.mm(1.5)), s.mm(1));
  s.add(sided_name(side, "hip bone"), side, JointId::SpineBase, hip, kVoxelFlat);
}

/// Femur, patella, tibia, fibula on `side`. Femur: head in the acetabulum (= hip joint),
/// greater trochanter 50 mm lateral of the head centre (the first version's 70 mm made the
/// proximal femur 24 % wider than BP3D's), neck at ~125° to the shaft with ~12° anteversion,
/// lesser trochanter, shaft from below the trochanter to the knee with a slight anterior bow,
/// condyles reaching 25 mm below
/// the knee centre (the tibial plateau; knee centre = epicondylar axis); length ≈ hip–knee +
/// 48 mm (BP3D 0.274 H). Tibia from the plateau to the medial malleolus (BP3D 0.223 H; here
/// the joints set it), fibula lateral and posterior from below the lateral condyle to the
/// lateral malleolus, which reaches lower than the medial one.
void add_leg_bones(const Skeleton& s, Side side) {
  const double sx = Builder::sx(side);
  const JointId hip_j = Builder::sided(JointId::HipRight, side);
  const JointId knee_j = Builder::sided(JointId::KneeRight, side);
  const Vec3 hj = s.J(hip_j), kn = s.J(knee_j);
  const Vec3 an = s.J(Builder::sided(JointId::AnkleRight, side));
  const Vec3 lat(sx, 0, 0), fwd(0, 0, -1);
  const double rf = s.r_femoral_head;
  {
    std::vector<Shape> p;
    p.push_back(sphere(hj, rf));
    const Vec3 neck_end = hj + lat * s.mm(34) + kUp * s.mm(-30) - fwd * s.mm(10);
    p.push_back(round_cone(hj, neck_end, s.mm(16), s.mm(19)));
    p.push_back(ellipsoid(hj + lat * s.mm(50) - kUp * s.mm(20) - fwd * s.mm(6), Vec3(s.mm(14), s.mm(28), s.mm(21))));  // greater trochanter
    p.push_back(sphere(hj + lat * s.mm(38) - kUp * s.mm(68) - fwd * s.mm(12), s.mm(9)));  // lesser trochanter
    const Vec3 top = hj + lat * s.mm(46) - kUp * s.mm(62);
    const Vec3 mid = 0.5 * (top + kn) + fwd * s.mm(8);  // anterior bow
    const Vec3 low = kn + kUp * s.mm(70);
    p.push_back(tube({neck_end, top, mid, low}, {s.mm(19), s.mm(15), s.mm(13.5), s.mm(16)}));
    p.push_back(ellipsoid(kn + kUp * s.mm(30) - fwd * s.mm(2), Vec3(s.mm(33), s.mm(30), s.mm(22))));  // metaphysis
    for (double m : {-1.0, 1.0}) {  // condyles (medial m = −1), reaching 25 mm below the knee
      p.push_back(ellipsoid(kn + lat * (m * s.mm(22)) + kUp * s.mm(2) - fwd * s.mm(6), Vec3(s.mm(15), s.mm(27), s.mm(28))));
      p.push_back(sphere(kn + lat * (m * s.mm(m < 0 ? 39 : 37)) + kUp * s.mm(12), s.mm(8)));  // epicondyles
    }
    p.push_back(ellipsoid(kn + kUp * s.mm(20) + fwd * s.mm(16), Vec3(s.mm(28), s.mm(22), s.mm(12))));  // patellar surface
    Shape femur = subtract(unite(p, s.mm(5)), capsule(kn - kUp * s.mm(28) - fwd * s.mm(20), kn - kUp * s.mm(10) - fwd * s.mm(26), s.mm(8)),
                           s.mm(2));  // intercondylar fossa
    s.add(sided_name(side, "femur"), side, hip_j, femur, kVoxelLong);
  }
  {
    // Patella in front of the femoral groove, apex down (BP3D 42 × 40 × 22 mm).
    const Vec3 c = kn + kUp * s.mm(4) + fwd * s.mm(40);
    Shape pat = unite(ellipsoid(c, Vec3(s.mm(21), s.mm(18), s.mm(10))), sphere(c - kUp * s.mm(13) - fwd * s.mm(1), s.mm(9)), s.mm(4));
    s.add(sided_name(side, "patella"), side, knee_j, pat, kVoxelSmall);
  }
  {
    std::vector<Shape> p;
    const double y_plateau = kn.y() - s.mm(25);
    for (double m : {-1.0, 1.0}) {  // condyles, medial the larger
      p.push_back(ellipsoid(Vec3(kn.x() + sx * m * s.mm(17), y_plateau - s.mm(13), kn.z() + s.mm(4)),
                            Vec3(s.mm(m < 0 ? 21 : 19), s.mm(13), s.mm(m < 0 ? 25 : 22))));
    }
    p.push_back(sphere(Vec3(kn.x(), y_plateau - s.mm(3), kn.z() + s.mm(2)), s.mm(5)));  // intercondylar eminence
    p.push_back(sphere(Vec3(kn.x() + sx * s.mm(4), y_plateau - s.mm(42), kn.z() - s.mm(25)), s.mm(9)));  // tuberosity
    const Vec3 meta = Vec3(kn.x(), y_plateau - s.mm(30), kn.z() + s.mm(2));
    const Vec3 shaft_top = Vec3(kn.x() - sx * s.mm(2), y_plateau - s.mm(95), kn.z() - s.mm(3));
    const Vec3 shaft_low = an + Vec3(-sx * s.mm(4), s.mm(60), 0);
    p.push_back(tube({meta, shaft_top, shaft_low}, {s.mm(27), s.mm(15), s.mm(13)}));
    p.push_back(ellipsoid(an + Vec3(-sx * s.mm(4), s.mm(22), s.mm(2)), Vec3(s.mm(21), s.mm(20), s.mm(19))));  // distal end
    p.push_back(round_cone(an + Vec3(-sx * s.mm(17), s.mm(16), s.mm(1)), an + Vec3(-sx * s.mm(19), -s.mm(6), s.mm(2)), s.mm(9),
                           s.mm(6.5)));  // medial malleolus
    Shape tib = subtract(unite(p, s.mm(5)), sphere(an + Vec3(0, -s.mm(12), 0), s.mm(18)), s.mm(2));  // talar dome seat
    s.add(sided_name(side, "tibia"), side, knee_j, tib, kVoxelLong);
  }
  {
    std::vector<Shape> p;
    const Vec3 head = kn + Vec3(sx * s.mm(34), -s.mm(52), s.mm(16));
    p.push_back(ellipsoid(head, Vec3(s.mm(11), s.mm(13), s.mm(11))));
    const Vec3 mall = an + Vec3(sx * s.mm(27), -s.mm(6), s.mm(12));
    p.push_back(tube({head, 0.5 * (head + mall) + Vec3(sx * s.mm(2), 0, s.mm(2)), mall + Vec3(0, s.mm(30), 0)},
                     {s.mm(7.5), s.mm(6.5), s.mm(7)}));
    p.push_back(ellipsoid(mall, Vec3(s.mm(8), s.mm(16), s.mm(10))));
    // Cross-section ×1.3 about the shaft's middle: the first version was 23–27 % too slender
    // on both minor extents against BodyParts3D.
    s.add(sided_name(side, "fibula"), side, knee_j, scaled(unite(p, s.mm(4)), 0.5 * (head + mall), Vec3(1.3, 1, 1.3)),
          kVoxelLong);
  }
}

/// Foot on `side`, along −z toward the Foot joint (ball), sole at y = 0: talus under the
/// ankle, calcaneus with its tuber 5 cm behind it (BP3D), navicular, cuboid, three
/// cuneiforms, five metatarsals with their heads on the ball line, fourteen phalanges.
/// Positions (mm) at the reference foot (ankle → ball 0.073 H), heights above the floor.
void add_foot(const Skeleton& s, Side side) {
  const double sx = Builder::sx(side);
  const JointId ankle_j = Builder::sided(JointId::AnkleRight, side);
  const Vec3 an = s.J(ankle_j);
  const Vec3 ball = s.J(Builder::sided(JointId::FootRight, side));
  Vec3 fwd = ball - an;
  fwd.y() = 0;
  const double reach = fwd.norm();
  fwd = reach > 1e-6 ? Vec3(fwd / reach) : Vec3(0, 0, -1);
  const double kf = reach / (0.48 * 0.152 * kRefStature);  // foot-size scale
  const double ky = an.y() / (0.039 * kRefStature);        // ankle-height scale
  const Vec3 lat = Vec3(sx, 0, 0);
  auto m = [&](double x) { return x * 1e-3 * kf; };
  auto P = [&](double x_lat, double y_abs_mm, double f_mm) -> Vec3 {
    return Vec3(an.x(), 0, an.z()) + lat * m(x_lat) + kUp * (y_abs_mm * 1e-3 * ky) + fwd * m(f_mm);
  };
  const double ya = an.y() / ky * 1e3;  // ankle height, mm at reference
  const Mat3 Rf = basis(kUp, -fwd);
  // Talus: body under the tibia, neck and head turned medially to the navicular. Calcaneus:
  // tuber behind, sustentaculum medial. Navicular, cuboid and cuneiforms: ellipsoids with
  // semi-axes from BP3D's extents (the first version's were 15–35 % small; the talus 21–23 %
  // narrow and low), each carved by its neighbours 0.5 mm off, as joint surfaces are, so that
  // they fill the midfoot without passing into one another (the navicular's back is the
  // talar head's socket).
  constexpr double kJoint = 0.5;  // mm
  auto carve = [&](Shape x, std::initializer_list<Shape> neighbours) {
    for (const Shape& n : neighbours) x = subtract(x, offset(n, m(kJoint)), m(1));
    return x;
  };
  const Vec3 talar_head = P(-13, ya - 25, 28);
  const Shape talus = unite({ellipsoid(P(0, ya - 12, 0), Vec3(m(20), m(17.5), m(16)), Rf),
                             round_cone(P(-2, ya - 16, 10), P(-12, ya - 24, 25), m(12.5), m(12.5)), sphere(talar_head, m(13))},
                            m(3));
  s.add(sided_name(side, "talus"), side, ankle_j, talus, kVoxelSmall);
  const Shape calc = unite({ellipsoid(P(2, 34, -38), Vec3(m(20), m(25), m(15)), Rf), round_cone(P(3, 30, -34), P(10, 30, 4), m(18), m(15)),
                            sphere(P(12, 28, 8), m(11)), sphere(P(-13, 40, -2), m(9))},
                           m(4));
  s.add(sided_name(side, "calcaneus"), side, ankle_j, carve(calc, {talus}), kVoxelSmall);
  // Metatarsals: base (x, y, f) → head (x, y, f), radii; toes: phalanx lengths (mm). The first
  // is the shortest and thickest (Gray's; it was 17 % long against BP3D, the big toe's phalanges
  // 16–22 %). The fourth's base lies 4 mm further forward, on the cuboid's front (it was 10 %
  // long against BP3D's 71 mm, both sides).
  struct Ray { const char* toe; double bx, by, bf, hx, hy, hf, rb, rh; double p1, p2, p3; };
  // The second and third metatarsals' heads 4 mm further forward (BP3D 79 and 72 mm long: they
  // were 7 and 6 % short), their bases 1 and 3 mm, less deep in the cuneiforms; the heads of
  // II–IV 1 mm smaller in radius than their bases (Gray's: the bases are the bulkier end; the
  // heads, scaled tall below, keep 7–9 mm of sole under them); phalanx lengths toward BP3D's
  // (mean of both sides): proximal I 34 mm, II 30, V 26.6; middle II 16.3, III 16.3, V 8.4;
  // distal III 11.5, IV 11.4, V 10.5 mm (the fifth toe's middle phalanx was 32–50 % long, its
  // proximal one 9–11 % short).
  constexpr std::array<Ray, 5> kRays = {{{"big toe", -17, 46, 84, -24, 18, 123, 10.5, 9, 22, 0, 20},
                                         {"second toe", -3, 42, 75, -4, 16, 135, 6.5, 5.5, 23, 12, 9},
                                         {"third toe", 9, 40, 77, 12, 15, 130, 6, 5, 21, 12, 7.2},
                                         {"fourth toe", 19, 34, 58, 26, 14, 118, 6, 5, 19, 9, 7.1},
                                         {"fifth toe", 29, 26, 48, 39, 13, 108, 6.5, 6, 18.7, 3.35, 6.3}}};
  // Per-ray fit (width, depth) on the kind's section:: of the metatarsal and the three
  // phalanges, toward BP3D's mean extents (mm): metatarsal I 25.8 wide / 22.1 deep (was 19–21 %
  // wide); II–IV taller than wide, as their bases are wedged side by side in the tarsometatarsal
  // row (Gray's), 20.1 / 17.4, 20.1 / 14.2 and 18.6 / 15.7 tall / wide (made wide by the one
  // section, their bases' half-widths overlapped by 7–8 mm, now by 4–5); proximal phalanx
  // IV 11.3 / 10.5 wide / deep, V 12.8 / 10.4; middle II 10.2 / 7.7, III 10.2 / 7.8, V 7.4 / 6.4
  // (was 32–42 % wide); distal II 9.7 / 7.1, III depth 5.5, IV 9.5 / 6.2, V 7.9 / 4.7 (was
  // 30–39 % deep).
  constexpr double kFit[5][4][2] = {{{0.84, 0.93}, {1.0, 1.045}, {1.0, 1.0}, {1.0, 1.0}},
                                    {{0.88, 1.31}, {1.0, 1.0}, {1.055, 1.12}, {1.12, 1.25}},
                                    {{0.82, 1.50}, {1.0, 1.0}, {1.07, 1.10}, {1.0, 0.93}},
                                    {{0.91, 1.38}, {0.88, 0.97}, {1.0, 1.0}, {1.05, 0.97}},
                                    {{1.0, 1.0}, {1.03, 0.92}, {0.72, 0.915}, {0.95, 0.72}}};
  std::array<Shape, 5> mts;
  for (std::size_t i = 0; i < kRays.size(); ++i) {
    const Ray& r = kRays[i];
    const Vec3 b0 = P(r.bx, r.by, r.bf);
    mts[i] = small_long_bone(b0, P(r.hx, r.hy, r.hf), m(r.rb), m(r.rh), -kUp,
                             section::kMetatarsal.cwiseProduct(Vec3(kFit[i][0][0], 1, kFit[i][0][1])));
    if (i == 4) mts[i] = unite(mts[i], sphere(b0 + lat * m(8) - kUp * m(4), m(6)), m(3));  // tuberosity of the fifth
  }
  // The navicular 21.6 mm front to back, its back 0.6 mm further into the talar head's socket
  // (BP3D 19.6 / 21.5 mm, right / left: at 20 mm the left was 13 % thin).
  const Shape nav = ellipsoid(P(-12, 44, 48.8), Vec3(m(20), m(13), m(10.8)), Rf);
  s.add("navicular bone of " + sided_name(side, "foot"), side, ankle_j, subtract(nav, sphere(talar_head, m(14)), m(1)),
        kVoxelSmall * 0.8);
  const Shape cub = ellipsoid(P(20, 26, 32), Vec3(m(15), m(12.3), m(17.5)), Rf);
  s.add(sided_name(side, "cuboid bone"), side, ankle_j, carve(cub, {calc, mts[3], mts[4]}), kVoxelSmall * 0.8);
  // The intermediate cuneiform 20 mm wide and 22.6 mm tall before its neighbours carve it, its
  // centre 0.5 mm higher, 24.8 mm front to back (BP3D 14.8 / 15.7 mm across, 21.2 / 22.2 mm tall
  // and 17.7 / 21.2 mm long, right / left: it was 11–18 % narrow); the lateral one 32 mm front
  // to back, not 34 (BP3D 28.5 / 28.3 mm: the left was 11 % long).
  struct Cun { const char* name; double x, y, f, rx, ry, rf; };
  constexpr std::array<Cun, 3> kCun = {{{"medial cuneiform bone", -17, 36, 66, 11, 19, 19},
                                        {"intermediate cuneiform bone", -3, 46.5, 64, 10, 11.3, 12.42},
                                        {"lateral cuneiform bone", 9, 42, 64.5, 8.4, 13.75, 16}}};
  std::array<Shape, 3> cun;
  for (std::size_t i = 0; i < 3; ++i) {
    const Cun& c = kCun[i];
    cun[i] = ellipsoid(P(c.x, c.y, c.f), Vec3(m(c.rx), m(c.ry), m(c.rf)), Rf);
  }
  const std::array<Shape, 3> cun_carved = {carve(cun[0], {nav, mts[0], mts[1]}), carve(cun[1], {nav, mts[1], cun[0], cun[2]}),
                                           carve(cun[2], {nav, mts[2], mts[1], cub})};
  // The intermediate, the smallest tarsal, on a finer grid (1.5 mm voxels, not 2.2): on the
  // coarse one its length front to back came out up to 0.6 mm apart between the sides.
  for (std::size_t i = 0; i < 3; ++i) {
    s.add(sided_name(side, kCun[i].name), side, ankle_j, cun_carved[i], kVoxelSmall * (i == 1 ? 0.55 : 0.8));
  }
  constexpr std::array<const char*, 5> kOrd = {"first", "second", "third", "fourth", "fifth"};
  for (std::size_t i = 0; i < kRays.size(); ++i) {
    const Ray& r = kRays[i];
    const Vec3 h0 = P(r.hx, r.hy, r.hf);
    s.add(sided_name(side, std::string(kOrd[i]) + " metatarsal bone"), side, ankle_j, mts[i], kVoxelSmall);
    // Toes run forward and slightly down to the floor.
    const Vec3 dir = (fwd - kUp * 0.12).normalized();
    Vec3 p = h0 + dir * m(r.rh * 0.9 + 2.5);
    const double lens[3] = {r.p1, r.p2, r.p3};
    const char* kinds[3] = {"proximal", "middle", "distal"};
    const double sc = i == 0 ? 1.0 : 0.8;
    // The big toe's proximal phalanx 8/6.3 mm and its distal one 6/4.8 mm at base/head (were
    // 7/5.5 for both: the proximal one 16 % thin, the distal one 16–27 % thick against BP3D).
    const double rads[3][2] = {{(i == 0 ? 8 : 7) * sc, (i == 0 ? 6.3 : 5.5) * sc},
                               {4.5 * sc, 4 * sc},
                               {(i == 0 ? 6 : 4) * sc, (i == 0 ? 4.8 : 3.5) * sc}};
    for (int k = 0; k < 3; ++k) {
      if (lens[k] <= 0) continue;  // the big toe has no middle phalanx
      const Vec3 q = p + dir * m(lens[k]);
      std::string toe = sided_name(side, r.toe);
      const Vec3 kind = k == 0 ? section::kToeProximal : (k == 1 ? section::kToeMiddle : section::kToeDistal);
      const Vec3 fit_k(kFit[i][k + 1][0], 1, kFit[i][k + 1][1]);
      s.add(std::string(kinds[k]) + " phalanx of " + toe, side, ankle_j,
            small_long_bone(p, q, m(rads[k][0]), m(rads[k][1]), -kUp, kind.cwiseProduct(fit_k)), kVoxelPhalanx);
      p = q + dir * m(2);
    }
  }
}

}  // namespace

void add_bones(Builder& b) {
  Skeleton s(b);
  s.H = b.stature();
  s.k = s.H / kRefStature;
  layout_spine(s);
  layout_thorax(s);
  add_skull(s);
  for (int level = 0; level < 24; ++level) add_vertebra(s, level);
  add_sacrum_coccyx(s);
  add_sternum(s);
  for (Side side : {Side::Right, Side::Left}) {
    for (int n = 1; n <= 12; ++n) add_rib(s, n, side);
    add_costal_cartilages(s, side);
    add_clavicle(s, side);
    add_scapula(s, side);
    add_arm_bones(s, side);
    add_hand(s, side);
    add_hip_bone(s, side);
    add_leg_bones(s, side);
    add_foot(s, side);
  }
}

}  // namespace anatomirror::anatomy::detail
