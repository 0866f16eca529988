#include "anatomirror/anatomy/model.hpp"

#include <algorithm>
#include <cmath>

#include "anatomirror/core/dual_quaternion.hpp"

namespace anatomirror::anatomy {

using core::JointId;

std::string_view name(System s) {
  switch (s) {
    case System::Skin: return "skin";
    case System::Bone: return "bone";
    case System::Muscle: return "muscle";
    case System::Organ: return "organ";
  }
  return "?";
}

std::string_view name(Side s) {
  switch (s) {
    case Side::None: return "none";
    case Side::Left: return "left";
    case Side::Right: return "right";
  }
  return "?";
}

std::string_view name(Region r) {
  switch (r) {
    case Region::HeadTorso: return "head_torso";
    case Region::LeftArm: return "left_arm";
    case Region::RightArm: return "right_arm";
    case Region::LeftLeg: return "left_leg";
    case Region::RightLeg: return "right_leg";
  }
  return "?";
}

std::string_view name(Sex s) { return s == Sex::Female ? "f" : "m"; }

std::optional<Sex> parse_sex(std::string_view s) {
  if (s == "f" || s == "F" || s == "female") return Sex::Female;
  if (s == "m" || s == "M" || s == "male") return Sex::Male;
  return std::nullopt;
}

std::optional<System> parse_system(std::string_view s) {
  if (s == "skin") return System::Skin;
  if (s == "bone" || s == "bones" || s == "skeleton") return System::Bone;
  if (s == "muscle" || s == "muscles") return System::Muscle;
  if (s == "organ" || s == "organs") return System::Organ;
  return std::nullopt;
}

std::optional<Side> parse_side(std::string_view s) {
  if (s == "none" || s == "" || s == "-") return Side::None;
  if (s == "left" || s == "L" || s == "l") return Side::Left;
  if (s == "right" || s == "R" || s == "r") return Side::Right;
  return std::nullopt;
}

std::optional<Region> parse_region(std::string_view s) {
  for (int r = 0; r < kRegionCount; ++r) {
    if (s == name(static_cast<Region>(r))) return static_cast<Region>(r);
  }
  return std::nullopt;
}

Region region_of(JointId j) {
  switch (j) {
    case JointId::ShoulderLeft: case JointId::ElbowLeft: case JointId::WristLeft: case JointId::HandLeft:
    case JointId::HandTipLeft: case JointId::ThumbLeft:
      return Region::LeftArm;
    case JointId::ShoulderRight: case JointId::ElbowRight: case JointId::WristRight: case JointId::HandRight:
    case JointId::HandTipRight: case JointId::ThumbRight:
      return Region::RightArm;
    case JointId::HipLeft: case JointId::KneeLeft: case JointId::AnkleLeft: case JointId::FootLeft:
      return Region::LeftLeg;
    case JointId::HipRight: case JointId::KneeRight: case JointId::AnkleRight: case JointId::FootRight:
      return Region::RightLeg;
    default:
      return Region::HeadTorso;
  }
}

Result<std::array<bool, kSystemCount>> parse_system_list(std::string_view list) {
  std::array<bool, kSystemCount> mask{};
  if (list == "all") {
    mask.fill(true);
    return mask;
  }
  std::size_t start = 0;
  while (start <= list.size()) {
    std::size_t end = list.find(',', start);
    if (end == std::string_view::npos) end = list.size();
    std::string_view item = list.substr(start, end - start);
    if (!item.empty()) {
      auto s = parse_system(item);
      if (!s) {
        return make_error("unknown system '", std::string(item),
                          "' (expected a comma-separated list of skin, bone, muscle, organ, or all)");
      }
      mask[static_cast<int>(*s)] = true;
    }
    start = end + 1;
  }
  if (std::none_of(mask.begin(), mask.end(), [](bool b) { return b; })) {
    return make_error("empty system list (expected e.g. bone,muscle,organ)");
  }
  return mask;
}

void Mesh::compute_normals() {
  normals.assign(positions.size(), Eigen::Vector3f::Zero());
  for (const auto& t : triangles) {
    const Eigen::Vector3f& a = positions[t[0]];
    const Eigen::Vector3f& b = positions[t[1]];
    const Eigen::Vector3f& c = positions[t[2]];
    Eigen::Vector3f n = (b - a).cross(c - a);  // length = 2 × area: area weighting
    for (auto i : t) normals[i] += n;
  }
  for (auto& n : normals) {
    float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f(0, 1, 0);
  }
}

void Mesh::append(const Mesh& other) {
  auto offset = static_cast<std::uint32_t>(positions.size());
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  for (auto t : other.triangles) triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
}

Status Mesh::validate() const {
  if (!normals.empty() && normals.size() != positions.size()) {
    return make_error(normals.size(), " normals for ", positions.size(), " vertices");
  }
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!positions[i].allFinite()) return make_error("vertex ", i, " is not finite");
  }
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    for (auto v : triangles[i]) {
      if (v >= positions.size()) {
        return make_error("triangle ", i, " refers to vertex ", v, " of ", positions.size());
      }
    }
  }
  return {};
}

Eigen::AlignedBox3f Mesh::bounds() const {
  Eigen::AlignedBox3f box;
  for (const auto& p : positions) box.extend(p);
  return box;
}

std::size_t AnatomyModel::vertex_count() const {
  std::size_t n = 0;
  for (const auto& s : structures) n += s.mesh.positions.size();
  return n;
}

std::size_t AnatomyModel::triangle_count() const {
  std::size_t n = 0;
  for (const auto& s : structures) n += s.mesh.triangles.size();
  return n;
}

int AnatomyModel::find(std::string_view structure_name) const {
  for (std::size_t i = 0; i < structures.size(); ++i) {
    if (structures[i].name == structure_name) return static_cast<int>(i);
  }
  return -1;
}

Status AnatomyModel::validate() const {
  if (Status s = skeleton.validate(); !s) return s;
  for (const auto& st : structures) {
    if (Status s = st.mesh.validate(); !s) return make_error("structure '", st.name, "': ", s.error().message);
    if (st.weights.size() != st.mesh.positions.size()) {
      return make_error("structure '", st.name, "': ", st.weights.size(), " weight sets for ",
                        st.mesh.positions.size(), " vertices");
    }
    for (std::size_t v = 0; v < st.weights.size(); ++v) {
      const auto& w = st.weights[v];
      float sum = 0;
      for (int k = 0; k < kMaxInfluences; ++k) {
        if (!(w.weight[k] >= 0.0f) || w.joint[k] >= core::kJointCount) {
          return make_error("structure '", st.name, "': vertex ", v, " has a bad influence");
        }
        sum += w.weight[k];
      }
      if (std::abs(sum - 1.0f) > 1e-3f) {
        return make_error("structure '", st.name, "': vertex ", v, " weights sum to ", sum, ", expected 1");
      }
    }
  }
  return {};
}

Eigen::Isometry3d bind_frame(const AnatomyModel& model, JointId j) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = model.bind_pose.q_world[core::index(j)].toRotationMatrix();
  X.translation() = model.joints_A[core::index(j)];
  return X;
}

std::array<Eigen::Isometry3d, core::kJointCount> skinning_transforms(const AnatomyModel& model,
                                                                     const track::Pose& pose) {
  const core::JointPositions p_D = track::forward_kinematics(pose, model.skeleton);
  std::array<Eigen::Isometry3d, core::kJointCount> X;
  for (int j = 0; j < core::kJointCount; ++j) {
    Eigen::Isometry3d X_DJ = Eigen::Isometry3d::Identity();
    X_DJ.linear() = pose.q_world[j].toRotationMatrix();
    X_DJ.translation() = p_D[j];
    X[j] = X_DJ * bind_frame(model, core::joint_at(j)).inverse();
  }
  return X;
}

std::vector<Eigen::Vector3f> skin_structure(const Structure& s,
                                            const std::array<Eigen::Isometry3d, core::kJointCount>& X_DA,
                                            Skinning method) {
  std::vector<Eigen::Vector3f> out(s.mesh.positions.size());
  std::array<core::DualQuaternion, core::kJointCount> dq;
  if (method == Skinning::DualQuaternion) {
    for (int j = 0; j < core::kJointCount; ++j) dq[j] = core::DualQuaternion::from_isometry(X_DA[j]);
  }
  for (std::size_t v = 0; v < out.size(); ++v) {
    const Eigen::Vector3d p = s.mesh.positions[v].cast<double>();
    const VertexWeights w = v < s.weights.size() ? s.weights[v] : VertexWeights{};
    if (method == Skinning::Linear) {
      Eigen::Vector3d q = Eigen::Vector3d::Zero();
      for (int k = 0; k < kMaxInfluences; ++k) q += double(w.weight[k]) * (X_DA[w.joint[k]] * p);
      out[v] = q.cast<float>();
    } else {
      std::array<core::DualQuaternion, kMaxInfluences> t;
      std::array<double, kMaxInfluences> wt{};
      for (int k = 0; k < kMaxInfluences; ++k) {
        t[k] = dq[w.joint[k]];
        wt[k] = w.weight[k];
      }
      out[v] = core::blend(t, wt).transform_point(p).cast<float>();
    }
  }
  return out;
}

}  // namespace anatomirror::anatomy
