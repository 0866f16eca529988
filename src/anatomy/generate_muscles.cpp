// The superficial skeletal muscles (paper Table 2: the "muscles" layer), both sides, and the
// diaphragm. Each lies just under the skin of soft_body.hpp (the subcutaneous fat and fascia
// between, 2–10 mm), between its anatomical origin and insertion:
//  - limb muscles are fusiform lofts placed around the limb's axis, at an angle θ (0° lateral,
//    +90° anterior, −90° posterior, 180° medial) and a depth under the skin, with thin tendons
//    at the ends and the belly in the middle;
//  - the flat muscles of the trunk and hip are sheets cut from a layer under the skin, outlined
//    in a cylindrical chart (angle from the front, height).
// Attachments and outlines follow Standring (ed.), Gray's Anatomy, 41st ed., 2016, and the
// BodyParts3D models (Mitsuhashi et al. 2009); heights are those of a reference man of 1.75 m
// scaled by stature; cross-sections scale with sqrt(BodyParameters::muscle_bulk).
// The other muscles (forearm one by one, hand, hip rotators, leg, foot, neck, deep back,
// mastication) are built from their origin and insertion on the generated bones:
// muscle_table.cpp lists them, muscle_attach.* places and shapes them.
#include <cmath>
#include <string>

#include "builder.hpp"
#include "muscle_attach.hpp"
#include "soft_body.hpp"
#include "soft_decimate.hpp"
#include "soft_shapes.hpp"

namespace anatomirror::anatomy::detail {

namespace {

using core::JointId;
using soft::Limb;
using soft::Section;
using soft::Vec2;

/// One station of a limb muscle: limb parameter s (joint index + fraction), angle θ (°),
/// half width (around the limb) and half thickness (radial), depth of its outer surface under
/// the skin, m (reference man).
struct Station {
  double s, theta, half_width, half_thick, gap;
};

struct Context {
  Builder& b;
  soft::BodyForm body;
  double scale = 1.0;  ///< H / 1.75
  double bulk = 1.0;   ///< sqrt(muscle_bulk): linear factor of cross-sections
};

/// Vertex budgets at Standard detail (≈ 16k for the whole musculature): a fusiform limb muscle,
/// a flat sheet of the trunk, the diaphragm.
constexpr std::size_t kLimbVertices = 230, kSheetVertices = 360, kDiaphragmVertices = 600;
/// Vertex budgets of the muscles built from their attachments, by belly half thickness
/// (< 4.5 mm, < 7.5 mm, larger): the small muscles of hand, foot, neck and face need few.
constexpr std::size_t kSmallVertices = 40, kMidVertices = 60, kAttachedVertices = 90;
/// Finest voxel for a muscle, m (reference man): the surface is simplified afterwards anyway.
constexpr double kMaxVoxel = 0.006;

std::string sided_name(Side side, const char* name) { return std::string(anatomy::name(side)) + " " + name; }

/// Widening of the limb muscles' listed half widths, so that neighbours meet edge to edge
/// around the limb as they do under the deep fascia.
constexpr double kWidthFill = 1.25;

/// A fusiform muscle along `limb` through `stations`.
Shape limb_muscle(const Context& c, const Limb& limb, const std::vector<Station>& stations) {
  std::vector<Section> sections;
  for (const Station& st : stations) {
    const double w = kWidthFill * st.half_width * c.scale * c.bulk, t = st.half_thick * c.scale * c.bulk;
    Vec3 L, A;
    limb.frame(st.s, L, A);
    const Vec3 tangent = -std::sin(st.theta * soft::kDeg) * L + std::cos(st.theta * soft::kDeg) * A;
    sections.push_back({limb.under_skin(st.s, st.theta, st.gap * c.scale + t), w, t, tangent});
  }
  return soft::loft(sections, 0.004 * c.scale);
}

/// Adds a limb muscle on both sides (the left built on the left limb, not mirrored, so the
/// two follow their own joints).
void add_limb_muscle(Context& c, const char* name, bool arm, JointId segment_right, const std::vector<Station>& st) {
  for (Side side : {Side::Right, Side::Left}) {
    const int k = side == Side::Right ? 0 : 1;
    const Limb& limb = arm ? c.body.arm[k] : c.body.leg[k];
    double belly = 0;
    for (const Station& s : st) belly = std::max(belly, 2 * s.half_thick);
    // Voxels: a quarter of the belly's thickness (the tendons may thin out below it).
    const double h = std::min(0.25 * belly, kMaxVoxel) * c.scale * c.bulk;
    soft::add_simplified(c.b, sided_name(side, name), System::Muscle, side, Builder::sided(segment_right, side),
                         limb_muscle(c, limb, st), h, kLimbVertices);
  }
}

// ---- arm ------------------------------------------------------------------------------------

void add_arm_muscles(Context& c) {
  // s: 0 shoulder (glenohumeral), 1 elbow, 2 wrist. Palms forward: flexors anterior.
  add_limb_muscle(c, "biceps brachii", true, JointId::ShoulderRight,
                  {{0.08, 90, 0.010, 0.007, 0.028}, {0.30, 90, 0.020, 0.015, 0.006}, {0.55, 90, 0.023, 0.018, 0.004},
                   {0.80, 90, 0.017, 0.012, 0.005}, {0.97, 95, 0.008, 0.006, 0.012}, {1.10, 100, 0.005, 0.004, 0.022}});
  add_limb_muscle(c, "brachialis", true, JointId::ShoulderRight,
                  {{0.45, 75, 0.013, 0.007, 0.022}, {0.75, 80, 0.026, 0.011, 0.017}, {0.95, 88, 0.018, 0.008, 0.020},
                   {1.08, 95, 0.008, 0.004, 0.026}});
  add_limb_muscle(c, "triceps brachii", true, JointId::ShoulderRight,
                  {{0.05, -95, 0.014, 0.010, 0.022}, {0.30, -90, 0.029, 0.017, 0.006}, {0.60, -92, 0.030, 0.016, 0.004},
                   {0.88, -90, 0.018, 0.008, 0.005}, {1.00, -90, 0.008, 0.004, 0.008}});
  add_limb_muscle(c, "brachioradialis", true, JointId::ElbowRight,
                  {{0.68, 15, 0.007, 0.005, 0.008}, {0.92, 25, 0.015, 0.011, 0.005}, {1.20, 40, 0.017, 0.012, 0.004},
                   {1.50, 30, 0.010, 0.006, 0.004}, {1.93, 10, 0.005, 0.003, 0.006}});
  // The forearm's flexors and extensors, one by one from their attachments: muscle_table.cpp.
}

/// Deltoid: a thick cap over the shoulder from the lateral clavicle, acromion and scapular spine
/// converging to the deltoid tuberosity (mid-lateral humerus): a layer under the shoulder's skin
/// cut to the cap's extent.
void add_deltoids(Context& c) {
  for (Side side : {Side::Right, Side::Left}) {
    const int k = side == Side::Right ? 0 : 1;
    const double sx = Builder::sx(side), S = c.scale;
    const Vec3 shoulder = c.b.j(Builder::sided(JointId::ShoulderRight, side));
    const Shape wall = soft::merge({c.body.deltoid[k], c.body.arm[k].skin(0.0)}, 0.01 * S);  // deltoid bulge ∪ arm
    const double gap = 0.004 * S, thick = 0.018 * S * c.bulk;
    const Shape layer = subtract(offset(wall, -gap), offset(wall, -(gap + thick)));
    const Vec3 tuberosity = c.body.arm[k].axis(0.45);
    // Cap: a cone from the tuberosity up to an ellipse around the acromion, medial of which the
    // clavicle and the scapular spine bound it.
    const Shape cap = round_cone(tuberosity + Vec3(sx * 0.02 * S, 0.01 * S, 0), shoulder + Vec3(sx * 0.005 * S, 0.01 * S, 0),
                                 0.012 * S, 0.065 * S);
    const Shape lateral = rounded_box(shoulder + Vec3(sx * 0.15 * S, -0.1 * S, 0), Vec3(0.17 * S, 0.25 * S, 0.25 * S));
    const Shape deltoid = intersect(intersect(layer, cap, 0.004 * S), lateral);
    soft::add_simplified(c.b, sided_name(side, "deltoid"), System::Muscle, side,
                         Builder::sided(JointId::ShoulderRight, side), deltoid, thick / 3.5, kSheetVertices);
  }
}

// ---- leg ------------------------------------------------------------------------------------

void add_leg_muscles(Context& c) {
  // s: 0 hip joint, 1 knee, 2 ankle.
  add_limb_muscle(c, "rectus femoris", false, JointId::HipRight,
                  {{-0.02, 75, 0.010, 0.009, 0.032}, {0.20, 88, 0.025, 0.019, 0.010}, {0.45, 90, 0.029, 0.021, 0.006},
                   {0.75, 90, 0.021, 0.013, 0.006}, {0.93, 90, 0.015, 0.006, 0.006}});
  add_limb_muscle(c, "vastus lateralis", false, JointId::HipRight,
                  {{0.10, 8, 0.018, 0.014, 0.012}, {0.35, 15, 0.038, 0.024, 0.006}, {0.65, 25, 0.034, 0.019, 0.006},
                   {0.90, 48, 0.017, 0.008, 0.006}});
  add_limb_muscle(c, "vastus medialis", false, JointId::HipRight,
                  {{0.35, 152, 0.011, 0.009, 0.016}, {0.65, 142, 0.024, 0.019, 0.006}, {0.85, 132, 0.027, 0.021, 0.005},
                   {0.97, 115, 0.013, 0.007, 0.006}});
  add_limb_muscle(c, "sartorius", false, JointId::HipRight,
                  {{-0.08, 45, 0.007, 0.005, 0.012}, {0.05, 75, 0.011, 0.0055, 0.005}, {0.30, 115, 0.011, 0.0055, 0.004},
                   {0.60, 150, 0.011, 0.0055, 0.004}, {0.90, 182, 0.010, 0.0055, 0.004}, {1.10, 200, 0.007, 0.004, 0.005}});
  add_limb_muscle(c, "adductor longus", false, JointId::HipRight,
                  {{0.04, 150, 0.009, 0.008, 0.010}, {0.20, 160, 0.024, 0.012, 0.007}, {0.50, 192, 0.012, 0.006, 0.030}});
  add_limb_muscle(c, "adductor magnus", false, JointId::HipRight,
                  {{0.12, 205, 0.020, 0.012, 0.016}, {0.45, 188, 0.034, 0.019, 0.012}, {0.78, 175, 0.018, 0.010, 0.012},
                   {0.95, 160, 0.006, 0.004, 0.015}});
  add_limb_muscle(c, "gracilis", false, JointId::HipRight,
                  {{0.08, 172, 0.014, 0.006, 0.006}, {0.50, 180, 0.013, 0.0065, 0.004}, {0.90, 195, 0.008, 0.005, 0.005},
                   {1.10, 150, 0.005, 0.003, 0.008}});
  add_limb_muscle(c, "biceps femoris", false, JointId::HipRight,
                  {{0.12, -110, 0.014, 0.011, 0.010}, {0.45, -80, 0.024, 0.017, 0.006}, {0.75, -50, 0.021, 0.013, 0.006},
                   {1.03, -20, 0.008, 0.005, 0.008}});
  add_limb_muscle(c, "semitendinosus", false, JointId::HipRight,
                  {{0.12, -115, 0.014, 0.011, 0.010}, {0.45, -115, 0.021, 0.015, 0.005}, {0.75, -132, 0.012, 0.008, 0.006},
                   {1.08, -170, 0.005, 0.003, 0.008}});
  add_limb_muscle(c, "semimembranosus", false, JointId::HipRight,
                  {{0.15, -125, 0.010, 0.008, 0.020}, {0.50, -135, 0.021, 0.015, 0.013}, {0.80, -145, 0.024, 0.017, 0.007},
                   {1.00, -155, 0.010, 0.006, 0.010}});
  // Calf: gastrocnemius' two heads from the femoral condyles join the calcaneal tendon; soleus
  // deeper and lower, its margins showing on both sides of the gastrocnemius.
  add_limb_muscle(c, "gastrocnemius", false, JointId::KneeRight,
                  {{0.93, -110, 0.011, 0.009, 0.012}, {1.20, -108, 0.026, 0.019, 0.005}, {1.42, -95, 0.030, 0.012, 0.005},
                   {1.62, -90, 0.010, 0.004, 0.005}});  // ends where the calcaneal tendon begins
                                                             // (the tendon is not the muscle)
  add_limb_muscle(c, "soleus", false, JointId::KneeRight,
                  {{1.10, -90, 0.020, 0.010, 0.022}, {1.40, -90, 0.036, 0.013, 0.013}, {1.65, -90, 0.026, 0.008, 0.008},
                   {1.80, -90, 0.010, 0.004, 0.008}});
  add_limb_muscle(c, "tibialis anterior", false, JointId::KneeRight,
                  {{1.08, 58, 0.013, 0.011, 0.008}, {1.35, 60, 0.017, 0.013, 0.005}, {1.70, 75, 0.010, 0.006, 0.005},
                   {1.98, 110, 0.006, 0.004, 0.006}});
  add_limb_muscle(c, "fibularis longus", false, JointId::KneeRight,
                  {{1.05, 0, 0.012, 0.010, 0.008}, {1.30, -5, 0.015, 0.011, 0.005}, {1.65, -22, 0.010, 0.006, 0.005},
                   {1.97, -40, 0.006, 0.004, 0.006}});
}

// ---- trunk and hip: sheets ------------------------------------------------------------------

struct SheetSpec {
  const char* name;
  JointId segment;
  std::optional<Region> region;  ///< default: head and torso
  std::vector<Vec2> outline;     ///< (angle from the front °, height m of the reference man), right side
  double gap, thick, edge, ramp;  ///< m, reference man
};

/// Meshes a right-side trunk muscle and adds it with its mirror image as the left one.
/// `segment_right`: a right-side joint (HipRight) is mirrored for the left, a midline one kept.
void add_mirrored_pair(Context& c, const char* name, JointId segment_right, const Shape& right, double h,
                       std::size_t max_vertices, std::optional<Region> region = std::nullopt) {
  const JointId left_segment = Builder::sided(segment_right, Side::Left);
  const bool lateral_segment = left_segment != segment_right;
  if (!soft::add_simplified(c.b, sided_name(Side::Right, name), System::Muscle, Side::Right, segment_right, right, h,
                            max_vertices, "", region.value_or(region_of(segment_right)))) {
    return;
  }
  const Structure& r = c.b.structures().back();
  c.b.structures().push_back(soft::mirrored_left(r, sided_name(Side::Left, name), left_segment,
                                                 lateral_segment ? region_of(left_segment) : r.region));
}

/// A sheet on the right side under the trunk wall, with `extra` (tendons) merged in.
Shape sheet_shape(const Context& c, const Shape& wall, const SheetSpec& spec) {
  const double S = c.scale;
  std::vector<Vec2> outline;
  for (const Vec2& q : spec.outline) outline.emplace_back(q.x(), q.y() * S);
  soft::Chart chart;
  chart.z_axis = c.body.trunk_z;
  chart.radius = 0.14 * S;
  return soft::sheet(wall, chart, outline, spec.gap * S, spec.thick * S * c.bulk, spec.edge * S * c.bulk,
                     spec.ramp * S);
}

/// A point on the trunk wall at (angle°, height) of the chart, `depth` under the skin (found by
/// marching in from outside along the chart's radius).
Vec3 on_trunk(const Context& c, const Shape& wall, double phi_deg, double y_ref, double depth) {
  const double S = c.scale, phi = phi_deg * soft::kDeg;
  const Vec3 dir(std::sin(phi), 0, -std::cos(phi));
  const Vec3 axis(0, y_ref * S, c.body.trunk_z);
  double r = 0.35 * S;
  while (r > 0 && wall->eval(axis + r * dir) > -depth) r -= 0.002 * S;
  return axis + r * dir;
}

void add_sheet(Context& c, const Shape& wall, const SheetSpec& spec, const Shape& tendon_right = nullptr) {
  Shape right = sheet_shape(c, wall, spec);
  if (tendon_right) right = soft::merge({right, tendon_right}, 0.01 * c.scale);
  // 2.6 voxels across the sheet's thickest part; its thin margins may fray a little.
  const double h = spec.thick * c.scale * c.bulk / 2.6;
  add_mirrored_pair(c, spec.name, spec.segment, right, h, kSheetVertices, spec.region);
}

void add_trunk_muscles(Context& c) {
  const Shape wall = c.body.trunk_wall();
  const double S = c.scale;
  const Limb& arm = c.body.arm[0];

  // Pectoralis major: clavicular head (medial half of the clavicle), sternocostal head (sternum,
  // costal cartilages 1–6), converging on the crest of the greater tubercle of the humerus.
  const Shape pec_tendon = flat_tube({on_trunk(c, wall, 62, 1.36, 0.012 * S), arm.under_skin(0.16, 95, 0.026 * S)},
                                     {0.022 * S, 0.013 * S}, Vec3(0, 0, 1), 0.45);
  add_sheet(c, wall,
            {"pectoralis major", JointId::SpineShoulder, std::nullopt,
             {{3, 1.425}, {38, 1.43}, {62, 1.395}, {70, 1.35}, {62, 1.31}, {45, 1.25}, {22, 1.215}, {3, 1.225}},
             0.004, 0.014, 0.004, 0.03},
            pec_tendon);
  // Latissimus dorsi: spines T7–L5, thoracolumbar fascia, iliac crest, lower ribs; twisting
  // into the axilla to the floor of the intertubercular groove.
  const Shape lat_tendon = flat_tube({on_trunk(c, wall, 98, 1.33, 0.012 * S), arm.under_skin(0.14, 170, 0.03 * S)},
                                     {0.022 * S, 0.012 * S}, Vec3(1, 0, 0), 0.45);
  add_sheet(c, wall,
            {"latissimus dorsi", JointId::SpineMid, std::nullopt,
             {{178, 1.27}, {178, 1.00}, {150, 1.02}, {118, 1.05}, {100, 1.12}, {94, 1.24}, {96, 1.35}, {118, 1.31},
              {150, 1.285}},
             0.004, 0.011, 0.004, 0.03},
            lat_tendon);
  // Trapezius: occiput and nuchal ligament, spines C7–T12; to the lateral clavicle, acromion and
  // scapular spine.
  add_sheet(c, wall,
            {"trapezius", JointId::SpineShoulder, std::nullopt,
             {{178, 1.60}, {178, 1.15}, {165, 1.20}, {140, 1.33}, {122, 1.40}, {98, 1.435}, {84, 1.45}, {100, 1.47},
              {128, 1.52}, {152, 1.58}},
             0.003, 0.011, 0.004, 0.03});
  // Serratus anterior: digitations from ribs 1–8/9 along the lateral chest wall, to the medial
  // border of the scapula (under it, not modelled).
  add_sheet(c, wall,
            {"serratus anterior", JointId::SpineMid, std::nullopt,
             {{104, 1.34}, {72, 1.32}, {62, 1.295}, {68, 1.275}, {58, 1.25}, {65, 1.225}, {56, 1.20}, {62, 1.175},
              {75, 1.155}, {104, 1.17}},
             0.006, 0.010, 0.004, 0.02});
  // Rectus abdominis: pubic crest to the xiphoid and costal cartilages 5–7; three tendinous
  // intersections cut below as grooves.
  const Shape rectus_sheet = sheet_shape(
      c, wall,
      {"", JointId::SpineBase, std::nullopt, {{3, 0.925}, {10, 0.925}, {20, 1.05}, {24, 1.245}, {3, 1.245}},
       0.005, 0.012, 0.006, 0.015});
  std::vector<Shape> grooves;
  for (double y : {1.065, 1.135, 1.195}) {
    grooves.push_back(rounded_box(Vec3(0, y * S, c.body.trunk_z), Vec3(0.2 * S, 0.0035 * S, 0.3 * S)));
  }
  const Shape rectus = subtract(rectus_sheet, soft::merge(grooves), 0.002 * S);
  add_mirrored_pair(c, "rectus abdominis", JointId::SpineBase, rectus, 0.004 * S * c.bulk, kSheetVertices);
  // External oblique: ribs 5–12 to the iliac crest and, anteriorly, the aponeurosis (not
  // modelled) toward the linea alba.
  add_sheet(c, wall,
            {"external oblique", JointId::SpineBase, std::nullopt,
             {{28, 0.99}, {75, 0.985}, {112, 1.03}, {116, 1.12}, {96, 1.2}, {66, 1.24}, {40, 1.245}, {30, 1.18}},
             0.004, 0.010, 0.004, 0.02});
  // Infraspinatus and teres major: the infraspinous fossa and the inferior angle of the scapula
  // to the greater and lesser tubercles (under the deltoid laterally).
  add_sheet(c, wall,
            {"infraspinatus", JointId::SpineShoulder, std::nullopt,
             {{150, 1.395}, {118, 1.415}, {106, 1.395}, {112, 1.345}, {135, 1.315}, {152, 1.33}},
             0.005, 0.014, 0.006, 0.02});
  add_sheet(c, wall,
            {"teres major", JointId::SpineShoulder, std::nullopt,
             {{142, 1.318}, {112, 1.36}, {102, 1.345}, {108, 1.325}, {138, 1.298}},
             0.005, 0.014, 0.006, 0.012});
  // Erector spinae: the paravertebral column from the sacrum to the neck, under the thoracolumbar
  // fascia (and the trapezius and latissimus).
  add_sheet(c, wall,
            {"erector spinae", JointId::SpineMid, std::nullopt,
             {{178, 0.97}, {160, 1.0}, {150, 1.12}, {152, 1.30}, {165, 1.45}, {178, 1.46}},
             0.012, 0.03, 0.01, 0.02});
  // Sternocleidomastoid: manubrium and medial clavicle up and back across the neck to the mastoid.
  {
    const soft::BodyForm& f = c.body;
    const Vec3 axis_d = (f.neck_top - f.neck_base).normalized();
    auto on_neck = [&](double t, double phi_deg, double depth) {
      const double phi = phi_deg * soft::kDeg;
      const Vec3 dir(std::sin(phi), 0, -std::cos(phi));
      return Vec3(f.neck_base + t * (f.neck_top - f.neck_base) + (f.neck_radius - depth) * dir);
    };
    (void)axis_d;
    const double w = 0.011 * S * c.bulk, t = 0.007 * S * c.bulk, gap = 0.003 * S;
    const Shape scm = soft::loft({{on_neck(-0.05, 16, gap + t), 0.6 * w, 0.8 * t, Vec3(1, 0, 0)},
                                  {on_neck(0.25, 35, gap + t), w, t, Vec3(1, 0, 0)},
                                  {on_neck(0.6, 70, gap + t), w, t, Vec3(0, 0, 1)},
                                  {on_neck(0.95, 100, gap + t), 0.8 * w, 0.8 * t, Vec3(0, 0, 1)}},
                                 0.004 * S);
    add_mirrored_pair(c, "sternocleidomastoid", JointId::Neck, scm, 0.5 * t, kLimbVertices);
  }
}

void add_gluteal_muscles(Context& c) {
  const Shape wall = c.body.trunk_wall();
  // Gluteus maximus: posterior ilium, sacrum and coccyx, down and lateral to the iliotibial
  // tract and the gluteal tuberosity. Leg region, on the hip segment.
  add_sheet(c, wall,
            {"gluteus maximus", JointId::HipRight, std::nullopt,
             {{148, 1.045}, {176, 0.99}, {177, 0.90}, {160, 0.848}, {120, 0.838}, {100, 0.87}, {104, 0.95}, {125, 1.02}},
             0.006, 0.03, 0.01, 0.03});
  // Gluteus medius: outer ilium below the crest to the greater trochanter, its front part not
  // covered by the gluteus maximus.
  add_sheet(c, wall,
            {"gluteus medius", JointId::HipRight, std::nullopt,
             {{85, 0.92}, {110, 0.93}, {135, 1.0}, {130, 1.05}, {100, 1.07}, {80, 1.045}, {77, 0.97}},
             0.009, 0.02, 0.008, 0.02});
}

/// Diaphragm (BodyParts3D files it with the muscles): the two domes as a sheet, from the costal
/// margin and the lumbar vertebrae up to the central tendon.
void add_diaphragm(Context& c) {
  const double S = c.scale;
  const Shape domes = soft::diaphragm_domes(S, c.body.trunk_z);
  const double half = 0.006 * S;
  const Shape sheet = shell(domes, half);
  const Shape above_margin = rounded_box(Vec3(0, 1.30 * S, c.body.trunk_z), Vec3(0.2 * S, 0.165 * S, 0.2 * S));
  const Shape inside_trunk = offset(c.body.trunk, -0.018 * S);
  soft::add_simplified(c.b, "diaphragm", System::Muscle, Side::None, JointId::SpineMid,
                       intersect(intersect(sheet, above_margin), inside_trunk), 0.75 * half, kDiaphragmVertices, "FMA13295",
                       Region::HeadTorso);
}

/// The muscles of muscle_table.cpp, each from its attachments on the bones of `bones`, both sides
/// (each side on its own bones, so the two follow their own joints).
void add_attached_muscles(Context& c, const muscles::BoneIndex& bones) {
  if (bones.empty()) return;
  for (const muscles::MuscleSpec& m : muscles::attachment_table()) {
    for (Side side : {Side::Right, Side::Left}) {
      Shape shape;
      double half = 0;
      std::string error;
      // A bone the table names is missing only if the bone generator changed: an internal
      // invariant (tests/anatomy/muscle_test.cpp builds every muscle), so the muscle is skipped.
      if (!muscles::muscle_shape(m, side, bones, c.scale, c.bulk, shape, half, error)) continue;
      // Voxels: half the belly's half thickness, and fine enough for the tendons (two voxels
      // across their thickness).
      const double h = std::min({0.5 * half, muscles::tendon_half_thickness(half, c.scale), kMaxVoxel * c.scale});
      const std::size_t budget = half < 0.0045 * c.scale ? kSmallVertices : half < 0.0075 * c.scale ? kMidVertices
                                                                                                   : kAttachedVertices;
      if (soft::add_simplified(c.b, sided_name(side, m.name), System::Muscle, side,
                               Builder::sided(m.segment_right, side), shape, h, budget,
                               side == Side::Left ? m.fma_left : m.fma_right)) {
        muscles::keep_largest_piece(c.b.structures().back().mesh);
      }
    }
  }
}

}  // namespace

void add_muscles(Builder& b, const std::vector<Structure>& bone_source) {
  Context c{b, soft::body_form(b)};
  c.scale = b.stature() / 1.75;
  c.bulk = std::sqrt(b.body().muscle_bulk);
  const muscles::BoneIndex bones(bone_source);  // copied first: b's structure list grows below
  const std::size_t first = b.structures().size();
  add_deltoids(c);
  add_arm_muscles(c);
  add_trunk_muscles(c);
  add_gluteal_muscles(c);
  add_leg_muscles(c);
  add_diaphragm(c);
  add_attached_muscles(c, bones);
  for (std::size_t i = first; i < b.structures().size(); ++i) {
    Structure& s = b.structures()[i];
    if (s.system == System::Muscle && s.fma_id.empty()) s.fma_id = muscles::fma_id(s.name);
  }
}

void add_muscles(Builder& b) { add_muscles(b, b.structures()); }

}  // namespace anatomirror::anatomy::detail
