/// \file
/// Synthetic subjects (kinect/subject.hpp).
///
/// Population statistics, ANSUR II (../shared/data/ansur2; men n 4082, women n 1986; measured
/// with scripts/ansur_body_ratios.py and `anatomirror anthropometry`; tests/kinect check them
/// against the data when it is present):
///
/// | quantity | men | women |
/// |---|---|---|
/// | stature, m | 1.756 ± 0.069 | 1.628 ± 0.064 |
/// | BMI, kg/m² | 27.7 ± 4.0 | 25.5 ± 3.5 |
/// | upper arm / stature | 0.191 ± 0.006 | 0.191 ± 0.006 |
/// | forearm | 0.153 ± 0.006 | 0.148 ± 0.007 |
/// | hand | 0.110 ± 0.004 | 0.111 ± 0.005 |
/// | thigh | 0.233 ± 0.012 | 0.233 ± 0.011 |
/// | shank | 0.225 ± 0.008 | 0.230 ± 0.009 |
/// | foot | 0.154 ± 0.005 | 0.151 ± 0.005 |
/// | trunk | 0.306 ± 0.015 | 0.297 ± 0.013 |
/// | biacromial breadth | 0.237 ± 0.010 | 0.224 ± 0.010 |
/// | hip breadth | 0.197 ± 0.013 | 0.217 ± 0.015 |
///
/// A subject: stature and BMI drawn per sex (±2.5 SD, stature clamped to 1.50–1.95 m); each
/// segment's length factor drawn with the coefficient of variation of its ratio (±2 SD) and
/// shared by both sides, plus a left/right asymmetry of N(0, 3 mm) per limb bone (clamped to
/// ±6 mm); the whole skeleton is then rescaled so that its stature is the drawn one. Widths
/// (shoulder, hip) from the breadth CVs, girth from the BMI (+2.5 % per BMI unit over the mean),
/// muscle bulk N(1, 0.08).
///
/// Beyond the generator's parameters, on the skin: per segment a soft-tissue offset N(0, 4 mm)
/// (clamped to −2 … +10 mm; −2 mm at most inward so the muscles stay inside) plus ±2 mm per side;
/// fat deposits growing with BMI over 22 (android: belly; gynoid: hips, buttocks, thighs; the
/// mix drawn, women more gynoid), up to 35 mm.
///
/// Clothes: the skin offset along its normals by each garment's thickness, blended by the
/// skinning weights so hems taper instead of cracking, with low-frequency wrinkles (±25 % tight,
/// ±45 % loose). Thickness (m): tight shirt 0.003, trousers 0.004; normal 0.010, 0.014; loose
/// 0.035, 0.038; shoes 0.012; hair 0.012; each ×U(0.8, 1.2). Short sleeves; trousers to the ankle.

#include "anatomirror/kinect/subject.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "kinect/random.hpp"
#include "anatomirror/track/pose.hpp"

namespace anatomirror::kinect {
namespace {

using core::JointId;
using Eigen::Vector3d;
using Eigen::Vector3f;

constexpr Population kMen{1.756, 0.069, 27.7, 4.0, 0.006 / 0.191, 0.006 / 0.153, 0.004 / 0.110, 0.012 / 0.233,
                          0.008 / 0.225, 0.005 / 0.154, 0.015 / 0.306, 0.010 / 0.237, 0.013 / 0.197};
constexpr Population kWomen{1.628, 0.064, 25.5, 3.5, 0.006 / 0.191, 0.007 / 0.148, 0.005 / 0.111, 0.011 / 0.233,
                            0.009 / 0.230, 0.005 / 0.151, 0.013 / 0.297, 0.010 / 0.224, 0.015 / 0.217};

enum GarmentId : int { kSkin = 0, kHair = 1, kShirt = 2, kTrousers = 3, kShoes = 4, kGarmentCount = 5 };

constexpr std::array<const char*, kGarmentCount> kGarmentNames{"skin", "hair", "shirt", "trousers", "shoes"};

/// Which garment covers each segment (the skin at the vertex's dominant influence).
GarmentId garment_of_segment(JointId j) {
  switch (j) {
    case JointId::SpineMid:
    case JointId::SpineShoulder:
    case JointId::ShoulderLeft:
    case JointId::ShoulderRight:
      return kShirt;
    case JointId::SpineBase:
    case JointId::HipLeft:
    case JointId::HipRight:
    case JointId::KneeLeft:
    case JointId::KneeRight:
      return kTrousers;
    case JointId::AnkleLeft:
    case JointId::AnkleRight:
    case JointId::FootLeft:
    case JointId::FootRight:
      return kShoes;
    default:
      return kSkin;
  }
}

bool left_side(JointId j) {
  const std::string_view n = core::joint_name(j);
  return n.size() > 4 && n.substr(n.size() - 4) == "Left";
}


/// Low-frequency wrinkle field in [−1, 1] (a sum of three plane waves, random per subject).
struct Wrinkles {
  std::array<Vector3d, 3> k;
  std::array<double, 3> phase{};
  explicit Wrinkles(detail::Random& rng) {
    for (int i = 0; i < 3; ++i) {
      Vector3d d(rng.normal(), rng.normal(), rng.normal());
      d.normalize();
      k[i] = d * rng.uniform(9.0, 22.0);  // rad/m: wavelengths 0.3–0.7 m
      phase[i] = rng.uniform(0.0, 6.283185307179586);
    }
  }
  double operator()(const Vector3d& p) const {
    double s = 0;
    for (int i = 0; i < 3; ++i) s += std::sin(k[i].dot(p) + phase[i]);
    return s / 3.0;
  }
};

render::Rgba rgb(double r, double g, double b) {
  return {static_cast<float>(r), static_cast<float>(g), static_cast<float>(b), 1.0f};
}

}  // namespace

const Population& population(anatomy::Sex sex) { return sex == anatomy::Sex::Male ? kMen : kWomen; }

std::string_view name(Clothing c) {
  switch (c) {
    case Clothing::Tight: return "tight";
    case Clothing::Normal: return "normal";
    case Clothing::Loose: return "loose";
  }
  return "?";
}

std::optional<Clothing> parse_clothing(std::string_view s) {
  for (Clothing c : {Clothing::Tight, Clothing::Normal, Clothing::Loose}) {
    if (s == name(c)) return c;
  }
  return std::nullopt;
}

Status SubjectOptions::validate() const {
  if (stature_m && !(std::isfinite(*stature_m) && *stature_m >= kMinStature_m && *stature_m <= kMaxStature_m)) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", *stature_m);
    return make_error("stature ", text, " m is outside the virtual Kinect's range: 1.5 <= stature <= 1.95 m");
  }
  return {};
}

std::vector<render::Rgba> garment_colours(const Subject& subject) {
  std::vector<render::Rgba> c;
  c.reserve(subject.garments.size());
  for (const Garment& g : subject.garments) c.push_back(g.colour);
  return c;
}

Result<Subject> make_subject(const SubjectOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  detail::Random rng(options.seed, 0x5ab1ec7);
  Subject subject;
  subject.seed = options.seed;

  // ── Who: sex, stature, mass, widths ─────────────────────────────────────────────────────
  const double sex_draw = rng.uniform();
  const anatomy::Sex sex = options.sex.value_or(sex_draw < 0.5 ? anatomy::Sex::Female : anatomy::Sex::Male);
  const Population& pop = sex == anatomy::Sex::Male ? kMen : kWomen;
  const double stature_draw = std::clamp(rng.clamped_normal(pop.stature_mean, pop.stature_sd, 2.5), kMinStature_m,
                                         kMaxStature_m);
  const double stature = options.stature_m.value_or(stature_draw);
  subject.bmi = std::clamp(rng.clamped_normal(pop.bmi_mean, pop.bmi_sd, 2.5), 18.0, 40.0);
  subject.mass_kg = subject.bmi * stature * stature;
  anatomy::BodyParameters& body = subject.body;
  body.sex = sex;
  body.stature_m = stature;
  body.shoulder_width = rng.clamped_normal(1.0, pop.shoulder_cv, 2.0);
  body.hip_width = rng.clamped_normal(1.0, pop.hip_cv, 2.0);
  body.girth = std::clamp(1.0 + 0.025 * (subject.bmi - pop.bmi_mean), 0.8, 1.4);
  body.muscle_bulk = rng.clamped_normal(1.0, 0.08, 2.0);
  const int clothing_draw = rng.below(3);
  subject.clothing = options.clothing.value_or(static_cast<Clothing>(clothing_draw));
  if (Status s = body.validate(); !s) return s.error();

  // ── The skeleton: ANSUR proportions, per-segment variation, asymmetry, rescaled ─────────
  track::SkeletonModel skeleton = anatomy::skeleton_for(body);
  subject.bone_scale.fill(1.0);
  auto factor = [&](double cv) { return rng.clamped_normal(1.0, cv, 2.0); };
  const double upper_arm = factor(pop.upper_arm_cv), forearm = factor(pop.forearm_cv), hand = factor(pop.hand_cv);
  const double thigh = factor(pop.thigh_cv), shank = factor(pop.shank_cv), foot = factor(pop.foot_cv);
  const double trunk = factor(pop.trunk_cv);
  auto set = [&](JointId j, double f) { subject.bone_scale[core::index(j)] = f; };
  for (JointId j : {JointId::SpineMid, JointId::SpineShoulder}) set(j, trunk);
  for (int side = 0; side < 2; ++side) {
    const bool l = side == 0;
    set(l ? JointId::ElbowLeft : JointId::ElbowRight, upper_arm);
    set(l ? JointId::WristLeft : JointId::WristRight, forearm);
    for (JointId j : l ? std::array{JointId::HandLeft, JointId::HandTipLeft, JointId::ThumbLeft}
                       : std::array{JointId::HandRight, JointId::HandTipRight, JointId::ThumbRight}) {
      set(j, hand);
    }
    set(l ? JointId::KneeLeft : JointId::KneeRight, thigh);
    set(l ? JointId::AnkleLeft : JointId::AnkleRight, shank);
    set(l ? JointId::FootLeft : JointId::FootRight, foot);
  }
  // Asymmetry: a few millimetres per limb bone, opposite on the two sides.
  for (auto [left, right] : {std::pair{JointId::ElbowLeft, JointId::ElbowRight},
                             std::pair{JointId::WristLeft, JointId::WristRight},
                             std::pair{JointId::KneeLeft, JointId::KneeRight},
                             std::pair{JointId::AnkleLeft, JointId::AnkleRight}}) {
    const double d_m = rng.clamped_normal(0.0, 0.003, 2.0);
    const double L = skeleton.length_m[core::index(left)];
    subject.bone_scale[core::index(left)] += 0.5 * d_m / L;
    subject.bone_scale[core::index(right)] -= 0.5 * d_m / L;
  }
  for (int j = 1; j < core::kJointCount; ++j) skeleton.length_m[j] *= subject.bone_scale[j];
  const double rescale = stature / anatomy::stature_of(skeleton);
  for (int j = 1; j < core::kJointCount; ++j) {
    skeleton.length_m[j] *= rescale;
    subject.bone_scale[j] *= rescale;
  }

  // ── The true anatomy around it ──────────────────────────────────────────────────────────
  anatomy::GenerateOptions gen;
  gen.detail = options.detail;
  Result<anatomy::AnatomyModel> model = anatomy::generate_anatomy(body, gen, skeleton);
  if (!model) return make_error("subject ", options.seed, ": ", model.error().message);
  subject.anatomy = std::move(model.value());
  anatomy::AnatomyModel& A = subject.anatomy;
  int skin_index = -1;
  for (std::size_t i = 0; i < A.structures.size(); ++i) {
    if (A.structures[i].system == anatomy::System::Skin) skin_index = static_cast<int>(i);
  }
  if (skin_index < 0) return make_error("subject ", options.seed, ": the generated anatomy has no skin");
  anatomy::Structure& skin = A.structures[static_cast<std::size_t>(skin_index)];

  // ── Local shape: per-segment soft tissue, per-side asymmetry, fat deposits ──────────────
  for (int j = 0; j < core::kJointCount; ++j) {
    subject.tissue_offset_m[j] = std::clamp(rng.normal(0.0, 0.004) * body.girth, -0.002, 0.010);
  }
  const double side_offset = rng.clamped_normal(0.0, 0.002, 1.0);  // + : the right side fuller
  for (int j = 0; j < core::kJointCount; ++j) {
    const JointId id = core::joint_at(j);
    if (core::mirror(id) == id) continue;
    subject.tissue_offset_m[j] = std::max(-0.002, subject.tissue_offset_m[j] + (left_side(id) ? -side_offset : side_offset));
  }
  const double fat = std::clamp(0.0045 * (subject.bmi - 22.0), 0.0, 0.035);
  const double gynoid = std::clamp(rng.uniform(0.0, 0.6) + (sex == anatomy::Sex::Female ? 0.4 : 0.0), 0.0, 1.0);
  const double H = A.stature_m;
  auto bump = [](double x, double centre, double half_width) {
    const double t = (x - centre) / half_width;
    return std::exp(-0.5 * t * t);
  };
  const double hip_y = A.joints_A[core::index(JointId::SpineBase)].y();
  for (std::size_t v = 0; v < skin.mesh.positions.size(); ++v) {
    const Vector3d p = skin.mesh.positions[v].cast<double>();
    const Vector3d n = skin.mesh.normals[v].cast<double>();
    double d = 0.0;
    const anatomy::VertexWeights& w = skin.weights[v];
    for (int k = 0; k < anatomy::kMaxInfluences; ++k) d += w.weight[k] * subject.tissue_offset_m[w.joint[k]];
    const double front = std::max(0.0, -n.z()), back = std::max(0.0, n.z()), lateral = std::abs(n.x());
    const double trunk_x = bump(p.x(), 0.0, 0.12 * H);
    const double belly = bump(p.y(), hip_y + 0.09 * H, 0.07 * H) * front * trunk_x;
    const double buttocks = bump(p.y(), hip_y - 0.02 * H, 0.05 * H) * back * trunk_x;
    const double hips = bump(p.y(), hip_y - 0.03 * H, 0.06 * H) * lateral;
    d += fat * ((1.0 - gynoid) * belly + gynoid * (0.6 * buttocks + 0.5 * hips + 0.2 * belly));
    skin.mesh.positions[v] = (p + d * n).cast<float>();
  }
  skin.mesh.compute_normals();

  // ── What the sensor sees: the skin dressed, as garment pieces ───────────────────────────
  const double thickness_scale[3][kGarmentCount] = {
      {0.0, 0.012, 0.003, 0.004, 0.012}, {0.0, 0.012, 0.010, 0.014, 0.012}, {0.0, 0.012, 0.035, 0.038, 0.012}};
  const double wrinkle_amplitude = subject.clothing == Clothing::Loose ? 0.45 : 0.25;
  std::array<double, kGarmentCount> thickness{};
  for (int g = 0; g < kGarmentCount; ++g) {
    thickness[g] = thickness_scale[static_cast<int>(subject.clothing)][g] * rng.uniform(0.8, 1.2);
  }
  const std::array<render::Rgba, 6> skin_tones{rgb(0.96, 0.80, 0.69), rgb(0.90, 0.72, 0.58), rgb(0.80, 0.60, 0.45),
                                               rgb(0.65, 0.46, 0.33), rgb(0.48, 0.33, 0.23), rgb(0.36, 0.24, 0.17)};
  const std::array<render::Rgba, 6> hair{rgb(0.10, 0.07, 0.05), rgb(0.25, 0.16, 0.09), rgb(0.45, 0.32, 0.18),
                                         rgb(0.70, 0.58, 0.36), rgb(0.50, 0.50, 0.50), rgb(0.35, 0.13, 0.06)};
  const std::array<render::Rgba, 8> shirts{rgb(0.15, 0.30, 0.60), rgb(0.70, 0.12, 0.12), rgb(0.90, 0.90, 0.88),
                                           rgb(0.20, 0.45, 0.25), rgb(0.95, 0.65, 0.15), rgb(0.35, 0.35, 0.38),
                                           rgb(0.55, 0.25, 0.55), rgb(0.20, 0.60, 0.65)};
  const std::array<render::Rgba, 5> trousers{rgb(0.16, 0.22, 0.38), rgb(0.10, 0.10, 0.11), rgb(0.60, 0.52, 0.38),
                                             rgb(0.40, 0.40, 0.42), rgb(0.25, 0.20, 0.15)};
  const std::array<render::Rgba, kGarmentCount> colours{
      skin_tones[static_cast<std::size_t>(rng.below(6))], hair[static_cast<std::size_t>(rng.below(6))],
      shirts[static_cast<std::size_t>(rng.below(8))], trousers[static_cast<std::size_t>(rng.below(5))],
      rgb(0.12, 0.11, 0.10)};
  const Wrinkles wrinkles(rng);

  const std::size_t nv = skin.mesh.positions.size();
  const double head_y = A.joints_A[core::index(JointId::Head)].y();
  std::vector<std::array<double, kGarmentCount>> membership(nv);
  std::vector<Vector3f> dressed(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    std::array<double, kGarmentCount>& m = membership[v];
    m.fill(0.0);
    const anatomy::VertexWeights& w = skin.weights[v];
    for (int k = 0; k < anatomy::kMaxInfluences; ++k) {
      m[garment_of_segment(core::joint_at(w.joint[k]))] += w.weight[k];
    }
    const Vector3d p = skin.mesh.positions[v].cast<double>();
    const Vector3d n = skin.mesh.normals[v].cast<double>();
    // Hair: the head's skin above the eyes and at the back of the head.
    if (m[kSkin] > 0.5 && p.y() > head_y - 0.02 * H && (p.y() > head_y + 0.035 * H || n.z() > 0.25) &&
        w.joint[0] == core::index(JointId::Head)) {
      m[kHair] = m[kSkin];
      m[kSkin] = 0.0;
    }
    double t = 0.0;
    for (int g = 0; g < kGarmentCount; ++g) {
      const double wrinkle = (g == kShirt || g == kTrousers) ? 1.0 + wrinkle_amplitude * wrinkles(p) : 1.0;
      t += m[g] * thickness[g] * wrinkle;
    }
    dressed[v] = (p + t * n).cast<float>();
  }
  anatomy::Mesh dressed_mesh;
  dressed_mesh.positions = dressed;
  dressed_mesh.triangles = skin.mesh.triangles;
  dressed_mesh.compute_normals();

  anatomy::AnatomyModel& O = subject.observed;
  O.sex = A.sex;
  O.stature_m = A.stature_m;
  O.source = "virtual Kinect subject, seed " + std::to_string(options.seed);
  O.skeleton = A.skeleton;
  O.bind_pose = A.bind_pose;
  O.joints_A = A.joints_A;
  std::array<std::vector<std::array<std::uint32_t, 3>>, kGarmentCount> tris;
  for (const auto& t : skin.mesh.triangles) {
    std::array<double, kGarmentCount> sum{};
    for (std::uint32_t v : t) {
      for (int g = 0; g < kGarmentCount; ++g) sum[g] += membership[v][g];
    }
    const auto g = static_cast<std::size_t>(std::max_element(sum.begin(), sum.end()) - sum.begin());
    tris[g].push_back(t);
  }
  for (int g = 0; g < kGarmentCount; ++g) {
    if (tris[g].empty()) continue;
    anatomy::Structure s;
    s.name = kGarmentNames[g];
    s.system = anatomy::System::Skin;
    s.region = anatomy::Region::HeadTorso;
    s.segment = JointId::SpineMid;
    s.rigid = false;
    std::vector<std::int64_t> remap(nv, -1);
    for (auto t : tris[g]) {
      for (std::uint32_t& v : t) {
        if (remap[v] < 0) {
          remap[v] = static_cast<std::int64_t>(s.mesh.positions.size());
          s.mesh.positions.push_back(dressed_mesh.positions[v]);
          s.mesh.normals.push_back(dressed_mesh.normals[v]);
          s.weights.push_back(skin.weights[v]);
          if (!skin.vertex_region.empty()) s.vertex_region.push_back(skin.vertex_region[v]);
        }
        v = static_cast<std::uint32_t>(remap[v]);
      }
      s.mesh.triangles.push_back(t);
    }
    O.structures.push_back(std::move(s));
    subject.garments.push_back({kGarmentNames[g], colours[g], thickness[g]});
  }
  if (Status s = O.validate(); !s) return make_error("subject ", options.seed, ": observed surface: ", s.error().message);
  return subject;
}

}  // namespace anatomirror::kinect
