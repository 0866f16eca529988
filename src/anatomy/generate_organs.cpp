// The organs of the head and trunk (paper Table 2: the "organs" layer), placed in the cavities
// the bones and the skin leave: brain in the cranial vault, lungs and heart in the thorax,
// digestive and urinary organs in the abdomen and pelvis.
//
// Positions and sizes are those of a reference man of stature 1.75 m, in metres, in frame A
// (x right, y up from the floor, z back; the trunk's axis at z = 0), scaled by s = H / 1.75.
// Organ dimensions: Standring (ed.), Gray's Anatomy, 41st ed., 2016 (heart 12 × 8.5 × 6 cm;
// liver 21 cm transverse, 15 cm vertical, 12 cm anteroposterior; spleen 12 × 7 × 3 cm; kidney
// 11 × 6 × 3 cm; pancreas 15 cm long; brain 16.5 × 14 × 10 cm; lungs ≈ 24 cm apex to base);
// vertebral levels from the same source (diaphragm domes at the 5th rib, kidneys T12–L3, the
// right lower by ≈ 1.5 cm; pancreas across L1; aortic bifurcation at L4).
#include <cmath>

#include "builder.hpp"
#include "soft_body.hpp"
#include "soft_decimate.hpp"
#include "soft_shapes.hpp"

namespace anatomirror::anatomy::detail {

namespace {

using core::JointId;
using soft::Section;

/// Reference stature of the coordinates below, m.
constexpr double kReferenceStature = 1.75;

/// Maps reference-man coordinates (m) into this body.
struct Place {
  double s = 1.0;        ///< H / 1.75
  double z_axis = 0.0;   ///< the trunk's axis
  Vec3 operator()(double x, double y, double z) const { return Vec3(x * s, y * s, z_axis + z * s); }
  double operator()(double r) const { return r * s; }
};

/// Vertex budget of each organ at Standard detail (≈ 11k in all): enough for its shape's detail.
std::size_t vertex_budget(const std::string& organ_name) {
  static const std::pair<const char*, std::size_t> kBudget[] = {
      {"brain", 2400}, {"lung", 1000}, {"heart", 800}, {"liver", 800}, {"stomach", 500}, {"small intestine", 1800},
      {"large intestine", 1000}, {"kidney", 250}, {"pancreas", 250}, {"spleen", 200}, {"aorta", 300},
      {"trachea", 220}, {"oesophagus", 150}, {"gallbladder", 100}, {"bladder", 200}};
  for (const auto& [key, n] : kBudget) {
    if (organ_name.find(key) != std::string::npos) return n;
  }
  return 400;
}

/// Meshes an organ at a voxel a sixth of `thickness` (Builder::voxel's rule) and simplifies it to
/// its budget.
void organ(Builder& b, const std::string& organ_name, Side side, JointId segment, const Shape& shape, double thickness,
           const char* fma_id) {
  soft::add_simplified(b, organ_name, System::Organ, side, segment, shape, thickness / 6.0, vertex_budget(organ_name),
                       fma_id, Region::HeadTorso);
}

Mat3 frame_along(const Vec3& axis, const Vec3& up_hint) {
  Mat3 R;
  R.col(0) = axis.normalized();
  R.col(2) = R.col(0).cross(up_hint).normalized();
  R.col(1) = R.col(2).cross(R.col(0));
  return R;
}

void add_brain(Builder& b, const Place& P) {
  // Cerebrum: two hemispheres (ellipsoids) with the longitudinal fissure between them and gyri
  // as a sum of sines on the surface; its base at eye level (orbital roofs), filling the
  // vault 1.1–1.3 cm inside the scalp (scalp ≈ 5 mm, skull ≈ 7 mm). Frontal poles narrower
  // than the occipital-parietal part.
  const double vertex = b.stature();
  const double half_width = 0.5 * 0.80 * b.dims().head_breadth;  // ≈ 12.5 cm across the hemispheres
  const double half_length = 0.5 * 0.78 * b.dims().head_length;  // ≈ 15.5 cm front to back
  const Vec3 c(0, vertex - P(0.068), P.z_axis + P(0.010));
  std::vector<Shape> hemispheres;
  for (double s : {1.0, -1.0}) {
    const Vec3 hc = c + Vec3(s * 0.45 * half_width, 0, 0);
    const Shape main = ellipsoid(hc, Vec3(0.56 * half_width, P(0.049), half_length));
    // Temporal lobe: below the lateral sulcus, forward and down.
    const Shape temporal = ellipsoid(hc + Vec3(s * 0.12 * half_width, -P(0.032), -P(0.018)),
                                     Vec3(0.36 * half_width, P(0.022), 0.55 * half_length));
    hemispheres.push_back(soft::merge({main, temporal}, P(0.012)));
  }
  Shape cerebrum = soft::merge(hemispheres, P(0.004));
  // Longitudinal fissure: a thin slab in the mid-sagittal plane over the top.
  cerebrum = subtract(cerebrum, rounded_box(c + Vec3(0, P(0.03), 0), Vec3(P(0.0025), P(0.05), half_length * 1.1)),
                      P(0.002));
  const double g = P(0.0025);  // gyral relief, ± m
  cerebrum = displaced(
      cerebrum,
      [g, k = 2 * std::numbers::pi / P(0.028)](const Vec3& p) {
        return g * (std::sin(k * p.x() + 1.3 * std::sin(k * 0.6 * p.z())) * std::sin(k * p.y() + 0.7) +
                    std::sin(k * 0.8 * p.z() + 2.0 * std::sin(k * 0.5 * p.y()))) * 0.5;
      },
      g);
  // Cerebellum under the occipital lobes; brainstem (midbrain, pons, medulla) down to the
  // foramen magnum.
  const Shape cerebellum =
      ellipsoid(c + Vec3(0, -P(0.046), 0.62 * half_length), Vec3(0.70 * half_width, P(0.024), P(0.032)));
  const Shape brainstem = soft::pipe({c + Vec3(0, -P(0.020), P(0.012)), c + Vec3(0, -P(0.058), P(0.026)),
                                c + Vec3(0, -P(0.092), P(0.030))},
                               {P(0.014), P(0.013), P(0.009)});
  const Shape brain = soft::merge({cerebrum, cerebellum, brainstem}, P(0.004));
  organ(b, "brain", Side::None, JointId::Neck, brain, P(0.018), "FMA50801");
}

Shape diaphragm_domes(const Place& P) { return soft::diaphragm_domes(P.s, P.z_axis); }

/// The heart: ventricles along the long axis from base (right, back, up) to apex (left,
/// forward, down, at the 5th intercostal space on the midclavicular line), atria behind.
Shape heart_shape(const Place& P) {
  const Vec3 base = P(0.008, 1.318, -0.008), apex = P(-0.062, 1.232, -0.066);
  const Vec3 d = apex - base;
  const Vec3 u = Vec3(0, 1, 0).cross(d).normalized();  // across the heart, roughly left-right in its plane
  auto at = [&](double t) { return Vec3(base + t * d); };
  const Shape ventricles = soft::loft({{at(0.05), P(0.034), P(0.026), u},
                                       {at(0.35), P(0.044), P(0.031), u},
                                       {at(0.70), P(0.033), P(0.025), u},
                                       {at(0.92), P(0.014), P(0.012), u}},
                                      P(0.01));
  const Shape atria = ellipsoid(P(0.014, 1.318, 0.012), Vec3(P(0.044), P(0.026), P(0.026)));
  const Shape pulmonary_trunk = round_cone(at(0.15) + Vec3(0, P(0.01), -P(0.012)), P(-0.015, 1.372, -0.010), P(0.013),
                                           P(0.012));
  const Shape svc = capsule(P(0.028, 1.33, 0.000), P(0.030, 1.40, 0.000), P(0.009));
  // The great vessels are not part of the organ "heart" (FMA7088; BodyParts3D's heart is the
  // walls of the chambers): with them its long axis measured 68% too long. Kept as stubs in
  // the aorta's structure would be better; left out for now.
  (void)pulmonary_trunk;
  (void)svc;
  return soft::merge({ventricles, atria}, P(0.008));
}

void add_thorax(Builder& b, const Place& P) {
  const Shape heart = heart_shape(P);
  organ(b, "heart", Side::None, JointId::SpineMid, heart, P(0.03), "FMA7088");

  // Great vessels and airway.
  const Shape aorta = soft::pipe({P(0.006, 1.320, -0.016), P(0.012, 1.385, -0.026), P(-0.004, 1.418, -0.002),
                            P(-0.020, 1.400, 0.030), P(-0.022, 1.330, 0.036), P(-0.016, 1.210, 0.028),
                            P(-0.012, 1.100, 0.010), P(-0.010, 1.030, 0.004)},
                           {P(0.0135), P(0.0135), P(0.012), P(0.011), P(0.011), P(0.010), P(0.009), P(0.0085)}, P(0.004));
  organ(b, "aorta", Side::None, JointId::SpineMid, aorta, P(0.017), "FMA3734");
  const Shape trachea = soft::merge({capsule(P(0, 1.490, -0.036), P(0, 1.372, -0.006), P(0.009)),
                               capsule(P(0, 1.372, -0.006), P(0.038, 1.342, 0.002), P(0.0072)),
                               capsule(P(0, 1.372, -0.006), P(-0.046, 1.336, 0.006), P(0.0068))},
                              P(0.004));
  organ(b, "trachea", Side::None, JointId::SpineShoulder, trachea, P(0.014), "FMA7394");
  const Shape oesophagus = soft::pipe({P(0, 1.490, -0.020), P(0.002, 1.380, 0.016), P(-0.004, 1.280, 0.022),
                                 P(-0.020, 1.215, 0.012), P(-0.032, 1.200, 0.004)},
                                {P(0.0075), P(0.0075), P(0.008), P(0.009), P(0.011)}, P(0.003));
  organ(b, "oesophagus", Side::None, JointId::SpineMid, oesophagus, P(0.014), "FMA7131");

  // Lungs: cones from the apex (2–3 cm above the medial clavicle) to the base on the diaphragm,
  // wrapped around the mediastinum (heart, great vessels, airway) and the vertebral column,
  // deepest posteriorly (costodiaphragmatic recess down to T12).
  const Shape mediastinum = soft::merge({offset(heart, P(0.006)), offset(aorta, P(0.004)), offset(trachea, P(0.003)),
                                   capsule(P(0, 1.20, 0.040), P(0, 1.47, 0.045), P(0.030)),
                                   capsule(P(0, 1.22, -0.01), P(0, 1.45, 0.0), P(0.014))},
                                  P(0.01));
  const Shape floor = offset(diaphragm_domes(P), P(0.006));
  for (Side side : {Side::Right, Side::Left}) {
    const double sx = Builder::sx(side);
    const double w = side == Side::Right ? 1.0 : 0.93;  // the left lung is the smaller
    const Vec3 X(1, 0, 0);
    const Shape cone = soft::loft({{P(sx * 0.070, 1.180, 0.012), P(0.050 * w), P(0.086), X},
                                   {P(sx * 0.068, 1.280, 0.006), P(0.054 * w), P(0.090), X},
                                   {P(sx * 0.062, 1.360, 0.012), P(0.046 * w), P(0.074), X},
                                   {P(sx * 0.052, 1.420, 0.018), P(0.032), P(0.046), X},
                                   {P(sx * 0.044, 1.452, 0.020), P(0.016), P(0.018), X}},
                                  P(0.02));
    const Shape lung = subtract(subtract(cone, mediastinum, P(0.01)), floor, P(0.01));
    organ(b, std::string(name(side)) + " lung", side, JointId::SpineMid, lung, P(0.05), side == Side::Right ? "FMA7333" : "FMA7370");
  }
}

void add_upper_abdomen(Builder& b, const Place& P) {
  const Shape under_diaphragm = offset(diaphragm_domes(P), P(0.004));
  // Liver: a wedge under the right dome, thick right lobe, the left lobe thinning across the
  // midline over the stomach; the inferior border along the right costal margin.
  const Shape right_lobe = ellipsoid(P(0.055, 1.170, 0.008), Vec3(P(0.095), P(0.085), P(0.088)));
  const Shape left_lobe =
      ellipsoid(P(-0.035, 1.205, -0.030), Vec3(P(0.075), P(0.038), P(0.050)), frame_along(Vec3(1, 0.25, 0), Vec3(0, 1, 0)));
  Shape liver = soft::merge({right_lobe, left_lobe}, P(0.03));
  liver = intersect(liver, under_diaphragm, P(0.006));
  // Inferior border: cut by an oblique plane rising to the left (a box rotated about z).
  const Mat3 tilt = Eigen::AngleAxisd(-22 * soft::kDeg, Vec3::UnitZ()).toRotationMatrix();
  liver = subtract(liver, rounded_box(P(0.0, 1.030, 0.0), Vec3(P(0.25), P(0.095), P(0.2)), tilt), P(0.01));
  organ(b, "liver", Side::None, JointId::SpineMid, liver, P(0.05), "FMA7197");
  const Shape gallbladder = round_cone(P(0.060, 1.105, -0.058), P(0.040, 1.140, -0.030), P(0.014), P(0.008));
  organ(b, "gallbladder", Side::None, JointId::SpineBase, gallbladder, P(0.02), "FMA7202");

  // Stomach: J from the cardia (left of T11) up into the fundus under the left dome, the body
  // down along the greater curvature, the antrum across to the pylorus right of L1.
  const Shape stomach = soft::pipe({P(-0.032, 1.200, 0.006), P(-0.060, 1.215, 0.002), P(-0.078, 1.175, -0.020),
                              P(-0.074, 1.120, -0.040), P(-0.048, 1.080, -0.056), P(-0.005, 1.085, -0.058),
                              P(0.028, 1.105, -0.040), P(0.040, 1.112, -0.025)},
                             {P(0.014), P(0.034), P(0.038), P(0.037), P(0.032), P(0.024), P(0.016), P(0.011)}, P(0.02));
  organ(b, "stomach", Side::None, JointId::SpineMid, intersect(stomach, under_diaphragm, P(0.004)),
        P(0.04), "FMA7148");

  // Spleen: along the 10th rib, left and posterior, behind the stomach.
  const Mat3 spleen_R = frame_along(Vec3(0.35, -0.8, -0.45), Vec3(1, 0, 0));
  const Shape spleen = ellipsoid(P(-0.095, 1.160, 0.050), Vec3(P(0.060), P(0.034), P(0.016)), spleen_R);
  organ(b, "spleen", Side::None, JointId::SpineMid, spleen, P(0.03), "FMA7196");

  // Pancreas: head in the duodenal curve right of L2, neck over the vessels, body and tail
  // rising to the splenic hilum.
  const Shape pancreas = soft::pipe({P(0.035, 1.075, -0.010), P(0.010, 1.095, -0.018), P(-0.030, 1.110, -0.006),
                               P(-0.070, 1.130, 0.022)},
                              {P(0.020), P(0.014), P(0.013), P(0.010)}, P(0.01));
  organ(b, "pancreas", Side::None, JointId::SpineBase, pancreas, P(0.025), "FMA7198");

  // Kidneys: bean-shaped, upper poles tilted medially and backwards, hilum medial; beside
  // T12–L3, the right lower than the left.
  for (Side side : {Side::Right, Side::Left}) {
    const double sx = Builder::sx(side);
    const double y = side == Side::Right ? 1.100 : 1.115;
    const Vec3 c = P(sx * 0.062, y, 0.050);
    const Mat3 R = frame_along(Vec3(-sx * 0.25, 1.0, 0.15), Vec3(sx * 1.0, 0, 0));  // long axis first
    const Shape bean = subtract(ellipsoid(c, Vec3(P(0.055), P(0.028), P(0.017)), R),
                                sphere(c + Vec3(-sx * P(0.030), 0, -P(0.006)), P(0.013)), P(0.006));
    organ(b, std::string(name(side)) + " kidney", side, JointId::SpineBase, bean, P(0.025), side == Side::Right ? "FMA7204" : "FMA7205");
  }
}

void add_lower_abdomen(Builder& b, const Place& P) {
  // Small intestine: jejunum and ileum as a serpentine tube (radius ≈ 1.3 cm) in rows across the
  // mid-abdomen, two layers deep, from the duodenojejunal flexure (left of L2) to the ileocaecal
  // junction (right iliac fossa); ≈ 1.4 m of the real ≈ 6 m, folded at this scale.
  std::vector<Vec3> path;
  const double rows_y[] = {1.060, 1.030, 1.000, 0.970, 0.945};
  const double layer_z[] = {-0.060, -0.030};
  bool left_to_right = true;
  int n = 0;
  for (double z : layer_z) {
    for (double y : rows_y) {
      const double x0 = left_to_right ? -0.072 : 0.072;
      for (int i = 0; i <= 6; ++i, ++n) {
        // Coils wander up and down and in and out of the row (irregular phases, ±1.2 cm).
        const double x = x0 + (left_to_right ? 1 : -1) * 0.024 * i;
        path.push_back(P(x, y + 0.012 * std::sin(n * 2.1), z + 0.011 * std::cos(n * 1.7 + 0.5 * z / 0.03)));
      }
      left_to_right = !left_to_right;
    }
  }
  path.push_back(P(0.062, 0.955, -0.020));
  const std::vector<double> radii(path.size(), P(0.0125));
  organ(b, "small intestine", Side::None, JointId::SpineBase, soft::pipe(path, radii, P(0.004)), P(0.035),
        "FMA7200");

  // Large intestine: caecum, ascending colon up the right flank, hepatic flexure, transverse
  // colon sagging in front, splenic flexure (higher, left), descending colon, sigmoid loop,
  // rectum down the sacral curve. Haustra as a beaded radius.
  const std::vector<Vec3> colon_path = {
      P(0.070, 0.950, -0.030), P(0.088, 1.000, -0.004), P(0.094, 1.060, 0.010), P(0.090, 1.100, 0.000),
      P(0.055, 1.090, -0.060), P(0.000, 1.070, -0.075), P(-0.055, 1.095, -0.060), P(-0.092, 1.140, 0.010),
      P(-0.096, 1.080, 0.030), P(-0.094, 1.000, 0.025), P(-0.080, 0.950, 0.000), P(-0.040, 0.930, -0.030),
      P(-0.005, 0.945, -0.010), P(0.000, 0.925, 0.025), P(0.000, 0.885, 0.035), P(0.000, 0.858, 0.025)};
  std::vector<Vec3> beaded;
  std::vector<double> beaded_r;
  for (std::size_t i = 0; i + 1 < colon_path.size(); ++i) {
    const bool colon = i < 12;  // haustra stop at the rectum
    const double r = i == 0 ? 0.030 : (i < 9 ? 0.024 : 0.019);
    for (int k = 0; k < 3; ++k) {
      beaded.push_back(colon_path[i] + (colon_path[i + 1] - colon_path[i]) * (k / 3.0));
      beaded_r.push_back(P(r * (colon && k == 1 ? 0.82 : 1.0)));
    }
  }
  beaded.push_back(colon_path.back());
  beaded_r.push_back(P(0.018));
  organ(b, "large intestine", Side::None, JointId::SpineBase, soft::pipe(beaded, beaded_r, P(0.006)), P(0.04),
        "FMA7201");

  // Urinary bladder (moderately filled) behind the pubic symphysis, on the pelvic floor.
  const Shape bladder = ellipsoid(P(0, 0.905, -0.040), Vec3(P(0.040), P(0.032), P(0.034)));
  organ(b, "urinary bladder", Side::None, JointId::SpineBase, bladder, P(0.04), "FMA15900");
}

}  // namespace

void add_organs(Builder& b) {
  Place P;
  P.s = b.stature() / kReferenceStature;
  P.z_axis = soft::body_form(b).trunk_z;
  add_brain(b, P);
  add_thorax(b, P);
  add_upper_abdomen(b, P);
  add_lower_abdomen(b, P);
}

}  // namespace anatomirror::anatomy::detail
