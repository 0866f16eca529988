#include "anatomirror/anatomy/generate.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>

#include "anatomirror/anatomy/rig.hpp"
#include "builder.hpp"
#include "muscle_attach.hpp"

namespace anatomirror::anatomy {

using core::JointId;
using detail::Mat3;
using detail::Vec3;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
/// Shoulder abduction of the bind pose: the arms hang clear of the hips (anatomical position).
/// At 6° the forearm skin came within 1 cm of the hip and the smooth union fused them, so
/// the skin's arm and trunk were one surface there; 10° left a 4 cm gap at girth 1 but fused
/// them for the heaviest subjects (girth ≥ 1.2), whose T-pose then pulled a web of skin from the
/// arm down to the hip (seen in the calibration's silhouettes); 25° keeps them apart.
constexpr double kBindAbduction = 25 * kDeg;

std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return ec == std::errc{} ? std::string(buf.data(), end) : std::string("?");
}

/// Joint centres in the rest pose (arms straight down, palms forward), frame A. Ratios to
/// stature as in synth/scripted_motion.cpp (Drillis & Contini, Winter, de Leva; male) except
/// the upper arm, with
/// the women's forearm, shoulder and hip breadth from the ANSUR II ratios of anchors.md §5.
core::JointPositions rest_joints(const BodyParameters& body) {
  const double H = body.stature_m;
  const bool f = body.sex == Sex::Female;
  const double forearm = 0.146 * H * (f ? 0.148 / 0.153 : 1.0);
  const double shoulder_half = 0.5 * (0.259 - 2 * 0.030) * H * (f ? 0.224 / 0.237 : 1.0) * body.shoulder_width;
  const double hip_half = 0.5 * 0.52 * 0.191 * H * (f ? 0.217 / 0.197 : 1.0) * body.hip_width;
  const double hip_height = 0.530 * H, thigh = 0.245 * H, shank = 0.246 * H;
  // Upper arm between joint centres, de Leva 1996 (0.162, anchors.md §5 [R]): the Drillis &
  // Contini 0.186 of the scripted motion runs from the acromion and made the humerus, which spans
  // the joint centres, 14% longer than BodyParts3D's.
  const double upper_arm = 0.162 * H, hand = 0.108 * H;
  core::JointPositions p{};
  auto at = [&p](JointId j) -> Vec3& { return p[core::index(j)]; };
  at(JointId::SpineBase) = Vec3(0, hip_height, 0);
  at(JointId::SpineMid) = Vec3(0, 0.720 * H, 0);
  at(JointId::SpineShoulder) = Vec3(0, (0.530 + 0.3055) * H, 0);
  at(JointId::Neck) = Vec3(0, 0.870 * H, 0);
  at(JointId::Head) = Vec3(0, 0.936 * H, 0);
  for (Side side : {Side::Left, Side::Right}) {
    const double s = detail::Builder::sx(side);
    auto J = [&](JointId right) -> Vec3& { return at(detail::Builder::sided(right, side)); };
    J(JointId::ShoulderRight) = Vec3(s * shoulder_half, 0.818 * H, 0);
    J(JointId::ElbowRight) = J(JointId::ShoulderRight) + Vec3(0, -upper_arm, 0);
    J(JointId::WristRight) = J(JointId::ElbowRight) + Vec3(0, -forearm, 0);
    J(JointId::HandRight) = J(JointId::WristRight) + Vec3(0, -0.4 * hand, 0);
    J(JointId::HandTipRight) = J(JointId::WristRight) + Vec3(0, -hand, 0);
    J(JointId::ThumbRight) = J(JointId::WristRight) + Vec3(s * 0.3 * hand, -0.55 * hand, 0);
    J(JointId::HipRight) = Vec3(s * hip_half, hip_height, 0);
    J(JointId::KneeRight) = J(JointId::HipRight) + Vec3(0, -thigh, 0);
    J(JointId::AnkleRight) = J(JointId::KneeRight) + Vec3(0, -shank, 0);
    J(JointId::FootRight) = J(JointId::AnkleRight) + Vec3(0, -0.025 * H, -0.48 * 0.152 * H);
  }
  return p;
}

/// The bind pose of `skeleton`: every segment at rest except the upper arms, abducted
/// kBindAbduction; the feet on the floor (y = 0 at the sole).
track::Pose bind_pose_for(const track::SkeletonModel& skeleton, double* stature_m) {
  track::Pose pose;
  const Eigen::Quaterniond abduct_right(Eigen::AngleAxisd(kBindAbduction, Vec3::UnitZ()));
  const Eigen::Quaterniond abduct_left(Eigen::AngleAxisd(-kBindAbduction, Vec3::UnitZ()));
  pose.q_local[core::index(JointId::ShoulderRight)] = abduct_right;
  pose.q_local[core::index(JointId::ShoulderLeft)] = abduct_left;
  for (JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    pose.q_world[core::index(j)] =
        par ? Eigen::Quaterniond(pose.q_world[core::index(*par)] * pose.q_local[core::index(j)])
            : pose.q_local[core::index(j)];
  }
  // Leaves carry no bone; they keep their parent's frame.
  for (JointId leaf : {JointId::Head, JointId::HandTipLeft, JointId::HandTipRight, JointId::ThumbLeft,
                       JointId::ThumbRight, JointId::FootLeft, JointId::FootRight}) {
    pose.q_world[core::index(leaf)] = pose.q_world[core::index(*core::parent(leaf))];
  }
  pose.p_root = Vec3::Zero();
  const core::JointPositions p = track::forward_kinematics(pose, skeleton);
  const double foot_y = std::min(p[core::index(JointId::FootLeft)].y(), p[core::index(JointId::FootRight)].y());
  // Foot joint (ball) 0.014 H above the floor, Head joint 0.064 H below the vertex (rest_joints).
  const double H = (p[core::index(JointId::Head)].y() - foot_y) / (0.936 - 0.014);
  pose.p_root = Vec3(0, -foot_y + 0.014 * H, 0);
  if (stature_m) *stature_m = H;
  return pose;
}

}  // namespace

Status BodyParameters::validate() const {
  auto check = [](const char* name, double v, double lo, double hi) -> Status {
    if (std::isfinite(v) && v >= lo && v <= hi) return {};
    return make_error("BodyParameters::", name, " = ", shortest(v), ". Violated constraint: ", shortest(lo),
                      " <= ", name, " <= ", shortest(hi));
  };
  for (Status s : {check("stature_m", stature_m, 1.2, 2.3), check("shoulder_width", shoulder_width, 0.7, 1.4),
                   check("hip_width", hip_width, 0.7, 1.4), check("girth", girth, 0.6, 1.8),
                   check("muscle_bulk", muscle_bulk, 0.5, 1.8)}) {
    if (!s) return s;
  }
  return {};
}

double stature_of(const track::SkeletonModel& skeleton) {
  track::Pose rest;
  rest.p_root = Vec3::Zero();
  const core::JointPositions p = track::forward_kinematics(rest, skeleton);
  const double foot_y = std::min(p[core::index(JointId::FootLeft)].y(), p[core::index(JointId::FootRight)].y());
  return (p[core::index(JointId::Head)].y() - foot_y) / (0.936 - 0.014);
}

track::SkeletonModel skeleton_for(const BodyParameters& body) {
  core::BodyStream stream;
  core::BodyFrame frame;
  core::Body b;
  b.id = 1;
  const core::JointPositions p = rest_joints(body);
  for (int j = 0; j < core::kJointCount; ++j) {
    b.joints[j].p_D = p[j];
    b.joints[j].state = core::TrackingState::Tracked;
  }
  frame.bodies.push_back(b);
  stream.frames.push_back(frame);
  auto model = track::estimate_skeleton_model(stream, 1, 1);
  return model.ok() ? model.value() : track::SkeletonModel{};
}

namespace detail {

BodyDimensions body_dimensions(const BodyParameters& body) {
  const double H = body.stature_m;
  const bool f = body.sex == Sex::Female;
  const double g = body.girth;
  auto r = [&](double male, double female) { return (f ? female : male) * H; };
  BodyDimensions d{};
  d.stature = H;
  d.chest_breadth = r(0.1649, 0.1655) * g * body.shoulder_width;
  d.chest_depth = r(0.1446, 0.1520) * g;
  d.waist_breadth = r(0.1860, 0.1842) * g;
  d.waist_depth = r(0.1355, 0.1309) * g;
  d.hip_breadth = r(0.1970, 0.2174) * g * body.hip_width;
  d.buttock_depth = r(0.1401, 0.1431) * g;
  d.bideltoid_breadth = r(0.2909, 0.2767) * g * body.shoulder_width;
  d.neck_circumference = r(0.2267, 0.2027) * g;
  d.head_breadth = r(0.0880, 0.0909);
  d.head_length = r(0.1137, 0.1167);
  d.biceps_circumference = r(0.2041, 0.1878) * g;
  d.forearm_circumference = r(0.1767, 0.1623) * g;
  d.wrist_circumference = r(0.1002, 0.0951);
  d.thigh_circumference = r(0.3562, 0.3785) * g;
  d.lower_thigh_circumference = r(0.2332, 0.2462) * g;
  d.calf_circumference = r(0.2235, 0.2293) * g;
  d.ankle_circumference = r(0.1307, 0.1326);
  d.hand_breadth = r(0.0503, 0.0480);
  d.foot_breadth = r(0.0580, 0.0570);
  d.bicristal_breadth = r(0.1569, 0.1679) * body.hip_width;
  d.tenth_rib_height = r(0.6380, 0.6485);
  d.iliocristale_height = r(0.6044, 0.6113);
  d.crotch_height = r(0.4815, 0.4802);
  return d;
}

Builder::Builder(const BodyParameters& body, const GenerateOptions& options, const core::JointPositions& joints_A,
                 const std::array<Eigen::Quaterniond, core::kJointCount>& q_bind)
    : body_(body), options_(options), dims_(body_dimensions(body)), joints_(joints_A), q_bind_(q_bind) {}

JointId Builder::sided(JointId right_joint, Side side) {
  return side == Side::Left ? core::mirror(right_joint) : right_joint;
}

double Builder::voxel(double thickness) const {
  double h = std::clamp(thickness / 6.0, 0.0015, 0.009);
  if (options_.detail == Detail::Light) h *= 2.0;
  return h;
}

bool Builder::add(const std::string& name, System system, Side side, JointId segment, const Shape& shape,
                  double thickness, bool rigid, const std::string& fma_id, std::optional<Region> region) {
  if (!wants(system) || !shape) return false;
  Structure s;
  s.name = name;
  s.fma_id = fma_id;
  s.system = system;
  s.side = side;
  s.segment = segment;
  s.region = region.value_or(region_of(segment));
  s.rigid = rigid;
  s.mesh = mesh_shape(shape, voxel(thickness), 1);
  if (s.mesh.triangles.empty()) return false;
  structures_.push_back(std::move(s));
  return true;
}

bool Builder::add_regions(const std::string& name, System system, JointId segment,
                          const std::vector<std::pair<Shape, Region>>& parts, double k, double thickness) {
  if (!wants(system) || parts.empty()) return false;
  std::vector<Shape> shapes;
  for (const auto& [shape, region] : parts) shapes.push_back(shape);
  if (!add(name, system, Side::None, segment, unite(shapes, k), thickness, /*rigid=*/false)) return false;
  label_regions(structures_.back(), parts);
  return true;
}

void Builder::label_regions(Structure& s, const std::vector<std::pair<Shape, Region>>& parts) {
  s.vertex_region.resize(s.mesh.positions.size());
  for (std::size_t v = 0; v < s.mesh.positions.size(); ++v) {
    const Vec3 p = s.mesh.positions[v].cast<double>();
    double best = std::numeric_limits<double>::infinity();
    for (const auto& [shape, region] : parts) {
      const double d = shape->eval(p);
      if (d < best) {
        best = d;
        s.vertex_region[v] = static_cast<std::uint8_t>(region);
      }
    }
  }
}

}  // namespace detail

Result<AnatomyModel> generate_anatomy(const BodyParameters& body, const GenerateOptions& options,
                                      const std::optional<track::SkeletonModel>& skeleton) {
  if (Status s = body.validate(); !s) return s.error();
  AnatomyModel model;
  model.sex = body.sex;
  model.skeleton = skeleton ? *skeleton : skeleton_for(body);
  if (Status s = model.skeleton.validate(); !s) return make_error("skeleton: ", s.error().message);
  double stature = body.stature_m;
  model.bind_pose = bind_pose_for(model.skeleton, &stature);
  model.joints_A = track::forward_kinematics(model.bind_pose, model.skeleton);
  BodyParameters fitted = body;
  if (skeleton) fitted.stature_m = stature;  // a given skeleton sets the size
  model.stature_m = fitted.stature_m;

  detail::Builder b(fitted, options, model.joints_A, model.bind_pose.q_world);
  if (b.wants(System::Bone)) detail::add_bones(b);
  if (b.wants(System::Muscle)) {
    if (b.wants(System::Bone)) {
      detail::add_muscles(b);
    } else {
      // The muscles attach to the bones: build them aside when the bones are not wanted.
      GenerateOptions bones_only = options;
      bones_only.systems.fill(false);
      bones_only.systems[static_cast<int>(System::Bone)] = true;
      detail::Builder bones(fitted, bones_only, model.joints_A, model.bind_pose.q_world);
      detail::add_bones(bones);
      detail::add_muscles(b, bones.structures());
    }
  }
  if (b.wants(System::Organ)) detail::add_organs(b);
  if (b.wants(System::Skin)) detail::add_skin(b);
  model.structures = std::move(b.structures());
  if (model.structures.empty()) return make_error("no structure was generated (systems selected: none?)");
  if (options.rig) {
    if (Status s = rig_model(model); !s) return s.error();
  }
  return model;
}

}  // namespace anatomirror::anatomy
