#include "anatomirror/track/skeleton_model.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "anatomirror/core/rotation.hpp"

namespace anatomirror::track {
namespace {

using core::JointId;
using Eigen::Vector3d;

Vector3d mirror_x(const Vector3d& v) { return Vector3d(-v.x(), v.y(), v.z()); }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + mid));
  return m;
}

// Rest angles between the shank and the foot link, and between the hand-tip and thumb links
// (rad), when the stream does not give them [E].
constexpr double kDefaultFootAngle = 70.0 * M_PI / 180;
constexpr double kDefaultThumbAngle = 40.0 * M_PI / 180;

// The foot points forward, `foot` rad from the shank's downward axis; the thumb points to
// the side (palm forward, anatomical position), `thumb` rad from the hand tip.
void set_foot_and_thumb(SkeletonModel& m, double foot, double thumb) {
  const Vector3d f(0, -std::cos(foot), -std::sin(foot));
  m.rest_dir[core::index(JointId::FootLeft)] = f;
  m.rest_dir[core::index(JointId::FootRight)] = f;
  const Vector3d t(std::sin(thumb), -std::cos(thumb), 0);
  m.rest_dir[core::index(JointId::ThumbRight)] = t;
  m.rest_dir[core::index(JointId::ThumbLeft)] = mirror_x(t);
}

double angle_between(const Vector3d& a, const Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Anatomical rest directions of the limb and spine bones (segment frames, see header).
void set_anatomical_directions(SkeletonModel& m) {
  const Vector3d up(0, 1, 0), down(0, -1, 0);
  auto set = [&m](JointId j, const Vector3d& d) { m.rest_dir[core::index(j)] = d.normalized(); };
  set(JointId::SpineBase, up);  // unused (root)
  set(JointId::SpineMid, up);
  set(JointId::SpineShoulder, up);
  set(JointId::Head, up);
  set_foot_and_thumb(m, kDefaultFootAngle, kDefaultThumbAngle);
  for (JointId l : {JointId::ElbowLeft, JointId::WristLeft, JointId::HandLeft, JointId::HandTipLeft,
                    JointId::KneeLeft, JointId::AnkleLeft}) {
    set(l, down);
    set(core::mirror(l), down);
  }
}

// Offsets of the pelvis and thorax children in a typical Kinect v2 layout (directions only).
void set_default_offsets(SkeletonModel& m) {
  auto set = [&m](JointId right, const Vector3d& d) {
    m.rest_dir[core::index(right)] = d.normalized();
    if (core::mirror(right) != right) m.rest_dir[core::index(core::mirror(right))] = mirror_x(d).normalized();
  };
  set(JointId::HipRight, Vector3d(1, -0.1, 0));
  set(JointId::ShoulderRight, Vector3d(1, -0.25, 0));
  set(JointId::Neck, Vector3d(0, 1, 0));
}

bool usable(const core::Joint& j, bool allow_inferred) {
  if (!j.p_D.allFinite()) return false;
  return j.state == core::TrackingState::Tracked ||
         (allow_inferred && j.state == core::TrackingState::Inferred);
}

}  // namespace

Status SkeletonModel::validate() const {
  for (JointId j : core::topological_order()) {
    const int i = core::index(j);
    if (!core::parent(j)) continue;
    if (!(std::isfinite(length_m[i]) && length_m[i] > 0 && length_m[i] < 2.0)) {
      return make_error("SkeletonModel.length_m[", std::string(core::joint_name(j)), "] = ", length_m[i],
                        ". Violated constraint: 0 < length < 2 m");
    }
    if (!(std::abs(rest_dir[i].norm() - 1.0) < 1e-6)) {
      return make_error("SkeletonModel.rest_dir[", std::string(core::joint_name(j)),
                        "] is not a unit vector (norm ", rest_dir[i].norm(), ")");
    }
  }
  return {};
}

SkeletonModel model_from_lengths(const std::array<double, core::kJointCount>& length_m) {
  SkeletonModel m;
  m.length_m = length_m;
  m.length_m[core::index(JointId::SpineBase)] = 0.0;
  set_anatomical_directions(m);
  set_default_offsets(m);
  return m;
}

Result<SkeletonModel> estimate_skeleton_model(const core::BodyStream& stream, std::uint64_t body_id,
                                              int min_frames) {
  std::array<std::vector<double>, core::kJointCount> lengths;
  std::array<std::array<std::vector<double>, 3>, core::kJointCount> offsets;  // pelvis/thorax children
  std::vector<double> foot_angles, thumb_angles;
  int frames = 0;
  const Vector3d up(0, 1, 0), x(1, 0, 0);
  Eigen::Matrix3d F_pelvis_rest, F_thorax_rest;
  core::frame_from_two(up, x, &F_pelvis_rest);
  core::frame_from_two(x, up, &F_thorax_rest);

  for (bool allow_inferred : {false, true}) {
    for (auto& l : lengths) l.clear();
    for (auto& o : offsets)
      for (auto& c : o) c.clear();
    foot_angles.clear();
    thumb_angles.clear();
    frames = 0;
    for (const core::BodyFrame& f : stream.frames) {
      for (const core::Body& b : f.bodies) {
        if (b.id != body_id) continue;
        ++frames;
        for (const core::Bone& bone : core::bones()) {
          if (usable(b[bone.parent], allow_inferred) && usable(b[bone.child], allow_inferred)) {
            lengths[core::index(bone.child)].push_back((b[bone.child].p_D - b[bone.parent].p_D).norm());
          }
        }
        auto collect = [&](JointId origin, const Eigen::Matrix3d& R, std::initializer_list<JointId> children) {
          for (JointId c : children) {
            if (!usable(b[c], allow_inferred)) continue;
            const Vector3d o = R.transpose() * (b[c].p_D - b[origin].p_D);
            for (int k = 0; k < 3; ++k) offsets[core::index(c)][k].push_back(o[k]);
          }
        };
        for (JointId side : {JointId::AnkleLeft, JointId::AnkleRight}) {
          const JointId knee = *core::parent(side);
          const JointId foot = side == JointId::AnkleLeft ? JointId::FootLeft : JointId::FootRight;
          if (usable(b[knee], allow_inferred) && usable(b[side], allow_inferred) && usable(b[foot], allow_inferred)) {
            foot_angles.push_back(angle_between(b[side].p_D - b[knee].p_D, b[foot].p_D - b[side].p_D));
          }
        }
        for (JointId hand : {JointId::HandLeft, JointId::HandRight}) {
          const bool left = hand == JointId::HandLeft;
          const JointId tip = left ? JointId::HandTipLeft : JointId::HandTipRight;
          const JointId thumb = left ? JointId::ThumbLeft : JointId::ThumbRight;
          if (usable(b[hand], allow_inferred) && usable(b[tip], allow_inferred) && usable(b[thumb], allow_inferred)) {
            thumb_angles.push_back(angle_between(b[tip].p_D - b[hand].p_D, b[thumb].p_D - b[hand].p_D));
          }
        }
        Eigen::Matrix3d F;
        const auto& P = b.joints;
        if (usable(b[JointId::SpineBase], allow_inferred) && usable(b[JointId::SpineMid], allow_inferred) &&
            core::frame_from_two(P[1].p_D - P[0].p_D, b[JointId::HipRight].p_D - b[JointId::HipLeft].p_D, &F)) {
          collect(JointId::SpineBase, F * F_pelvis_rest.transpose(), {JointId::HipLeft, JointId::HipRight});
        }
        if (usable(b[JointId::SpineShoulder], allow_inferred) && usable(b[JointId::SpineMid], allow_inferred) &&
            core::frame_from_two(b[JointId::ShoulderRight].p_D - b[JointId::ShoulderLeft].p_D,
                                 b[JointId::SpineShoulder].p_D - b[JointId::SpineMid].p_D, &F)) {
          collect(JointId::SpineShoulder, F * F_thorax_rest.transpose(),
                  {JointId::ShoulderLeft, JointId::ShoulderRight, JointId::Neck});
        }
      }
    }
    bool enough = true;
    for (const core::Bone& bone : core::bones()) {
      if (static_cast<int>(lengths[core::index(bone.child)].size()) < min_frames) enough = false;
    }
    for (JointId j : {JointId::HipRight, JointId::ShoulderRight, JointId::Neck}) {
      if (static_cast<int>(offsets[core::index(j)][0].size()) < min_frames &&
          static_cast<int>(offsets[core::index(core::mirror(j))][0].size()) < min_frames) {
        enough = false;
      }
    }
    if (enough) break;
    if (allow_inferred) {
      return make_error(stream.source, ": body ", std::to_string(body_id), " has ", frames,
                        " frames, too few with both ends of every bone tracked to estimate bone lengths (need ",
                        min_frames, ")");
    }
  }

  SkeletonModel m;
  m.frames_used = frames;
  set_anatomical_directions(m);
  // Foot and thumb rest directions: the median angle of the stream, within plausible bounds.
  const double foot = foot_angles.size() >= static_cast<size_t>(min_frames)
                          ? std::clamp(median(foot_angles), 40.0 * M_PI / 180, 110.0 * M_PI / 180)
                          : kDefaultFootAngle;
  const double thumb = thumb_angles.size() >= static_cast<size_t>(min_frames)
                           ? std::clamp(median(thumb_angles), 10.0 * M_PI / 180, 90.0 * M_PI / 180)
                           : kDefaultThumbAngle;
  set_foot_and_thumb(m, foot, thumb);
  // Lengths: per bone median, left and right averaged (paper §2.1).
  for (const core::Bone& bone : core::bones()) {
    m.length_m[core::index(bone.child)] = median(lengths[core::index(bone.child)]);
  }
  for (JointId l : core::topological_order()) {
    const JointId r = core::mirror(l);
    if (core::index(r) <= core::index(l)) continue;
    const double avg = 0.5 * (m.length_m[core::index(l)] + m.length_m[core::index(r)]);
    m.length_m[core::index(l)] = m.length_m[core::index(r)] = avg;
  }
  // Pelvis and thorax children (hips, shoulders, neck): each side's own median offset. They
  // are trunk shape, not limb bones; averaging them left/right like the limbs (§2.1) would
  // move a joint whose sensor bias is not mirror-symmetric, and the whole limb after it
  // (measured in docs/BENCHMARKS.md's noise model: ±25 mm at the hips).
  auto offset_of = [&](JointId j) {
    Vector3d v = Vector3d::Zero();
    for (int k = 0; k < 3; ++k) v[k] = median(offsets[core::index(j)][k]);
    return v;
  };
  auto has = [&](JointId j) { return !offsets[core::index(j)][0].empty(); };
  for (JointId right : {JointId::HipRight, JointId::ShoulderRight}) {
    const JointId left = core::mirror(right);
    const Vector3d o_r = has(right) ? offset_of(right) : mirror_x(offset_of(left));
    const Vector3d o_l = has(left) ? offset_of(left) : mirror_x(offset_of(right));
    m.length_m[core::index(right)] = o_r.norm();
    m.length_m[core::index(left)] = o_l.norm();
    m.rest_dir[core::index(right)] = o_r.normalized();
    m.rest_dir[core::index(left)] = o_l.normalized();
  }
  const Vector3d neck = offset_of(JointId::Neck);
  m.length_m[core::index(JointId::Neck)] = neck.norm();
  m.rest_dir[core::index(JointId::Neck)] = neck.normalized();
  if (Status s = m.validate(); !s.ok()) {
    return make_error(stream.source, ": body ", std::to_string(body_id), ": bone estimate invalid: ", s.error().message);
  }
  return m;
}

}  // namespace anatomirror::track
