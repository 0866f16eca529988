#include "anatomirror/track/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace anatomirror::track {
namespace {

using core::JointId;
using core::TrackingState;

constexpr JointId kArmLeft[] = {JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft,
                                JointId::HandLeft, JointId::HandTipLeft, JointId::ThumbLeft};
constexpr JointId kLegLeft[] = {JointId::HipLeft, JointId::KneeLeft, JointId::AnkleLeft, JointId::FootLeft};

template <size_t N>
bool repair_group(core::Body& b, const core::JointPositions& pred, const JointId (&left)[N],
                  const SwapRepairOptions& o) {
  double keep = 0, swap = 0;
  int n = 0;
  for (JointId l : left) {
    const JointId r = core::mirror(l);
    const core::Joint &ml = b[l], &mr = b[r];
    if (ml.state == TrackingState::NotTracked || mr.state == TrackingState::NotTracked) continue;
    const Eigen::Vector3d &pl = pred[core::index(l)], &pr = pred[core::index(r)];
    keep += (ml.p_D - pl).squaredNorm() + (mr.p_D - pr).squaredNorm();
    swap += (ml.p_D - pr).squaredNorm() + (mr.p_D - pl).squaredNorm();
    n += 2;
  }
  if (n == 0 || !std::isfinite(keep) || !std::isfinite(swap)) return false;
  const bool swapped = swap < o.max_cost_ratio * keep && keep / n > o.min_error_m * o.min_error_m;
  if (swapped) {
    for (JointId l : left) std::swap(b[l], b[core::mirror(l)]);
  }
  return swapped;
}

// A measurement the pipeline can trust to be finite: a joint whose position is NaN or infinite
// becomes NotTracked at the origin (counted in *non_finite), a non-finite orientation the identity.
core::Body sanitized(const core::Body& in, int* non_finite) {
  core::Body b = in;
  for (core::Joint& j : b.joints) {
    if (!j.p_D.allFinite()) {
      if (non_finite) ++*non_finite;
      j.p_D.setZero();
      j.state = TrackingState::NotTracked;
    }
    if (!j.q_DJ.coeffs().allFinite()) j.q_DJ = Eigen::Quaterniond::Identity();
  }
  return b;
}

bool has_usable_joint(const core::Body& b) {
  for (const core::Joint& j : b.joints) {
    if (j.state != TrackingState::NotTracked && j.p_D.allFinite()) return true;
  }
  return false;
}

bool same_joints(const core::Body& a, const core::Body& b) {
  for (int i = 0; i < core::kJointCount; ++i) {
    const core::Joint &x = a.joints[i], &y = b.joints[i];
    if (x.state != y.state || x.p_D != y.p_D || x.q_DJ.coeffs() != y.q_DJ.coeffs()) return false;
  }
  return true;
}

Eigen::Quaterniond orientation_output(const Eigen::Quaterniond& q) {
  Eigen::Quaterniond out = q.normalized();
  if (out.w() < 0) out.coeffs() = -out.coeffs();  // canonical sign for files
  return out;
}

}  // namespace

std::string_view continuity_name(TrackStatus::Continuity c) {
  switch (c) {
    case TrackStatus::Continuity::Continued: return "continued";
    case TrackStatus::Continuity::Started: return "started";
    case TrackStatus::Continuity::AfterGap: return "after_gap";
    case TrackStatus::Continuity::TimeBackwards: return "time_backwards";
    case TrackStatus::Continuity::Repeated: return "repeated";
    case TrackStatus::Continuity::NoMeasurement: return "no_measurement";
  }
  return "unknown";
}

std::string_view skip_reason_name(SkippedBody::Reason r) {
  switch (r) {
    case SkippedBody::Reason::NoJoints: return "no_joints";
    case SkippedBody::Reason::WarmingUp: return "warming_up";
    case SkippedBody::Reason::NoModel: return "no_model";
    case SkippedBody::Reason::DuplicateId: return "duplicate_id";
  }
  return "unknown";
}

Status SwapRepairOptions::validate() const {
  if (!(max_cost_ratio > 0 && max_cost_ratio <= 1)) {
    return make_error("SwapRepairOptions::max_cost_ratio = ", max_cost_ratio,
                      ". Violated constraint: 0 < max_cost_ratio <= 1");
  }
  if (!(min_error_m >= 0 && std::isfinite(min_error_m))) {
    return make_error("SwapRepairOptions::min_error_m = ", min_error_m, ". Violated constraint: min_error_m >= 0");
  }
  return {};
}

SwapRepair repair_swaps(core::Body& measured, const core::JointPositions& predicted, const SwapRepairOptions& o) {
  SwapRepair r;
  if (!o.enabled) return r;
  r.arms = repair_group(measured, predicted, kArmLeft, o);
  r.legs = repair_group(measured, predicted, kLegLeft, o);
  return r;
}

Status TrackerOptions::validate() const {
  if (auto s = filter.validate(); !s) return s;
  if (auto s = swaps.validate(); !s) return s;
  if (joint_limits && !fixed_lengths) {
    return make_error("TrackerOptions::joint_limits = true with fixed_lengths = false. Violated constraint: "
                      "joint limits act on the hierarchical skeleton");
  }
  if (online_warmup_frames < 0) {
    return make_error("TrackerOptions::online_warmup_frames = ", online_warmup_frames,
                      ". Violated constraint: online_warmup_frames >= 0");
  }
  if (!(max_gap_s > 0 && std::isfinite(max_gap_s))) {
    return make_error("TrackerOptions::max_gap_s = ", max_gap_s, ". Violated constraint: max_gap_s > 0");
  }
  return {};
}

int BodyTracker::demote_bone_outliers(core::Body& b) const {
  auto off = [&](JointId parent, JointId child) {
    const core::Joint &p = b[parent], &c = b[child];
    if (p.state == TrackingState::NotTracked || c.state == TrackingState::NotTracked) return false;
    const double L = model_.length_m[core::index(child)];
    const double tol = std::max(options_.outlier_bone_tolerance_m, options_.outlier_bone_fraction * L);
    return std::abs((c.p_D - p.p_D).norm() - L) > tol;
  };
  std::array<bool, core::kJointCount> demote{};
  int n = 0;
  for (JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    if (!par || b[j].state == TrackingState::NotTracked) continue;
    if (!off(*par, j)) continue;
    bool all_children_off = true;
    for (const core::Bone& bone : core::bones()) {
      if (bone.parent == j && !off(j, bone.child)) all_children_off = false;
    }
    demote[core::index(j)] = all_children_off;
  }
  for (int i = 0; i < core::kJointCount; ++i) {
    if (demote[i] && b.joints[i].state == TrackingState::Tracked) {
      b.joints[i].state = TrackingState::Inferred;
      ++n;
    }
  }
  return n;
}

BodyTracker::BodyTracker(const TrackerOptions& options, const SkeletonModel& model, const JointLimits& limits)
    : options_(options), model_(model), limits_(limits), filter_(make_filter(options.filter)) {}

void BodyTracker::reset() {
  rejected_before_reset_ += filter_->rejected();
  filter_ = make_filter(options_.filter);
  last_us_.reset();
  was_swapped_ = false;
  has_twists_ = false;
  has_pre_twists_ = false;
  filter_primed_ = false;
  last_out_.reset();
}

TrackedBody BodyTracker::update(const core::Body& measured_in, std::int64_t t_us) {
  using Continuity = TrackStatus::Continuity;
  TrackStatus status;
  core::Body measured = sanitized(measured_in, &status.non_finite);
  for (const core::Joint& j : measured.joints) {
    status.not_tracked += j.state == TrackingState::NotTracked;
    status.inferred += j.state == TrackingState::Inferred;
  }
  if (last_us_) status.dt_us = t_us - *last_us_;
  // Nothing to measure: the previous output again (filter and clock untouched, so a long
  // absence restarts the filter when the body is measured again). A fresh track has no
  // previous output: the measurement as it is (all NotTracked, finite).
  if (status.not_tracked == core::kJointCount) {
    TrackedBody held;
    if (last_out_) {
      held = *last_out_;
    } else {
      held.body = measured;
    }
    status.continuity = Continuity::NoMeasurement;
    held.status = status;
    return held;
  }
  // The same frame twice (a duplicate): measuring it again would count it twice.
  if (last_us_ && status.dt_us == 0 && last_out_ && same_joints(measured, last_measured_)) {
    TrackedBody again = *last_out_;
    status.continuity = Continuity::Repeated;
    again.status = status;
    return again;
  }
  double dt = 1.0 / 30.0;
  if (last_us_) {
    dt = status.dt_us * 1e-6;
    status.continuity = Continuity::Continued;
    if (!(dt > 0) || dt > options_.max_gap_s) {
      status.continuity = dt > 0 ? Continuity::AfterGap : Continuity::TimeBackwards;
      reset();
      dt = 1.0 / 30.0;
    }
  }
  last_measured_ = measured;
  TrackedBody out = track(std::move(measured), dt);
  last_us_ = t_us;
  out.status = status;
  last_out_ = out;
  return out;
}

TrackedBody BodyTracker::track(core::Body measured, double dt) {
  TrackedBody out;
  const core::JointPositions predicted = filter_->predict(dt);
  // Swaps are judged against the prediction, so never on a fresh track.
  if (last_us_) {
    out.swap = repair_swaps(measured, predicted, options_.swaps);
    const bool swapped = out.swap.arms || out.swap.legs;
    if (swapped) ++swapped_frames_;
    if (swapped && !was_swapped_) {
      ++swap_events_;
      if (out.swap.flip()) ++flip_events_;
    }
    was_swapped_ = swapped;
  }

  // Beyond the paper: a joint whose links to its parent and to all its children are off their
  // fixed lengths has jumped (an outlier, anchors §2), while a real fast move keeps the bones;
  // such a joint is demoted to Inferred so the filter trusts it less.
  if (options_.outlier_bone_tolerance_m > 0) {
    out.outliers = demote_bone_outliers(measured);
    demoted_ += out.outliers;
  }

  // Beyond the paper: the measurement is put on the skeleton and into the joint limits before
  // the filter too, so the filter smooths the steps the hard limits make instead of passing
  // them on (docs/BENCHMARKS.md measures both orders). Missing joints take the prediction.
  if (options_.pre_constrain && options_.joint_limits) {
    core::JointPositions p_in = core::positions_of(measured);
    const bool fresh = !filter_primed_;
    for (int i = 0; i < core::kJointCount; ++i) {
      const core::Joint& j = measured.joints[i];
      if ((j.state == core::TrackingState::NotTracked || !j.p_D.allFinite()) && !fresh) p_in[i] = predicted[i];
    }
    PoseSolveOptions po = options_.pose;
    if (has_pre_twists_) po.twist_hint = &pre_twists_;
    core::JointPositions p_valid;
    const Pose pre = constrain_pose(p_in, model_, limits_, po, &p_valid);
    for (int i = 0; i < core::kJointCount; ++i) {
      pre_twists_[i] = pre.angles[i].twist_deg;
      if (p_valid[i].allFinite()) measured.joints[i].p_D = p_valid[i];
    }
    has_pre_twists_ = true;
  }
  core::Body filtered = filter_->update(measured, dt);
  filter_primed_ = true;
  out.body = filtered;
  if (!options_.fixed_lengths) return out;

  // §3.1 + §3.2: orientations from the filtered positions, constrained, then positions from
  // the fixed bone lengths (exact by construction).
  PoseSolveOptions po = options_.pose;
  if (has_twists_) po.twist_hint = &last_twists_;
  core::JointPositions p;
  Pose pose;
  if (options_.joint_limits) {
    pose = constrain_pose(core::positions_of(filtered), model_, limits_, po, &p);
  } else {
    po.constrain = false;
    pose = solve_pose(core::positions_of(filtered), model_, limits_, po);
    p = forward_kinematics(pose, model_);
  }
  out.violations_in = pose.violations;
  for (int i = 0; i < core::kJointCount; ++i) last_twists_[i] = pose.angles[i].twist_deg;
  has_twists_ = true;
  for (int i = 0; i < core::kJointCount; ++i) {
    out.body.joints[i].p_D = p[i];
    out.body.joints[i].q_DJ = orientation_output(pose.q_world[i]);
  }
  out.pose = pose;
  return out;
}

Tracker::Tracker(const TrackerOptions& options, const JointLimits& limits) : options_(options), limits_(limits) {}

void Tracker::set_model(std::uint64_t id, const SkeletonModel& model) { models_[id] = model; }

void Tracker::replace_model(std::uint64_t id, const SkeletonModel& model) {
  models_[id] = model;
  models_as_given_.erase(id);
  trackers_.erase(id);  // the next update starts a BodyTracker with the new model
  warmup_.erase(id);
}

core::Body mirrored_labels(const core::Body& b) {
  core::Body m = b;
  for (int i = 0; i < core::kJointCount; ++i) m.joints[core::index(core::mirror(core::joint_at(i)))] = b.joints[i];
  return m;
}

namespace {

// Knee and elbow hinge violations of body `id` over the stream, measured on `model`.
int hinge_violations(const core::BodyStream& s, std::uint64_t id, const SkeletonModel& model,
                     const JointLimits& limits, bool mirror_labels, int* frames) {
  PoseSolveOptions po;
  po.constrain = false;
  int bad = 0;
  *frames = 0;
  for (const auto& f : s.frames) {
    for (const auto& b : f.bodies) {
      if (b.id != id) continue;
      ++*frames;
      const core::Body body = mirror_labels ? mirrored_labels(b) : b;
      const Pose pose = solve_pose(core::positions_of(body), model, limits, po);
      for (JointId j : {JointId::KneeLeft, JointId::KneeRight, JointId::ElbowLeft, JointId::ElbowRight}) {
        bad += violates(limits[j], pose.angles[core::index(j)], po.tolerance_deg);
      }
    }
  }
  return bad;
}

core::BodyStream with_mirrored_labels(const core::BodyStream& s, std::uint64_t id) {
  core::BodyStream out = s;
  for (auto& f : out.frames)
    for (auto& b : f.bodies)
      if (b.id == id) b = mirrored_labels(b);
  return out;
}

}  // namespace

Status Tracker::prepare_body(const core::BodyStream& stream, std::uint64_t id) {
  auto m = estimate_skeleton_model(stream, id);
  if (!m) return m.error();
  models_[id] = *m;
  models_as_given_[id] = *m;
  // A person with their back to the sensor is labelled as if facing it: left and right are
  // exchanged for the whole take and knees and elbows seem to bend the wrong way (a
  // whole-body flip, anchors §6). If exchanging the labels explains the hinges far better,
  // the body is tracked with its labels exchanged.
  if (!options_.swaps.enabled) return {};
  int frames = 0, frames_m = 0;
  const int as_is = hinge_violations(stream, id, *m, limits_, false, &frames);
  if (as_is < 0.25 * 4 * frames) return {};
  auto m2 = estimate_skeleton_model(with_mirrored_labels(stream, id), id);
  if (!m2) return {};
  const int exchanged = hinge_violations(stream, id, *m2, limits_, true, &frames_m);
  if (exchanged < 0.5 * as_is) {
    models_[id] = *m2;
    back_facing_.insert(id);
  }
  return {};
}

Status Tracker::prepare(const core::BodyStream& stream_in) {
  std::set<std::uint64_t> ids;
  bool clean_already = true;  // no non-finite joint, no id twice in a frame
  for (const auto& f : stream_in.frames) {
    for (std::size_t k = 0; k < f.bodies.size(); ++k) {
      const core::Body& b = f.bodies[k];
      ids.insert(b.id);
      for (const core::Joint& j : b.joints) clean_already = clean_already && j.p_D.allFinite();
      for (std::size_t e = 0; e < k; ++e) clean_already = clean_already && f.bodies[e].id != b.id;
    }
  }
  if (ids.empty()) return make_error(stream_in.source, ": no body in any of its ", stream_in.frames.size(), " frames");
  // The stream as update() sees it: NaN or infinite joints NotTracked, a second body with the
  // same id in a frame left out, so neither reaches the model estimate. Copied only if needed.
  std::optional<core::BodyStream> clean;
  if (!clean_already) {
    clean = stream_in;
    for (auto& f : clean->frames) {
      std::vector<core::Body> kept;
      for (const core::Body& b : f.bodies) {
        const bool seen = std::any_of(kept.begin(), kept.end(), [&](const core::Body& o) { return o.id == b.id; });
        if (!seen) kept.push_back(sanitized(b, nullptr));
      }
      f.bodies = std::move(kept);
    }
  }
  const core::BodyStream& stream = clean ? *clean : stream_in;
  std::string last_error;
  for (std::uint64_t id : ids) {
    if (models_.count(id)) continue;
    if (Status s = prepare_body(stream, id); !s) last_error = s.error().message;
  }
  if (models_.empty()) return Error{last_error};
  return {};
}

TrackedFrame Tracker::update(const core::BodyFrame& frame) {
  TrackedFrame out;
  out.timestamp_us = frame.timestamp_us;
  std::vector<std::uint64_t> ids;  // of this frame, for DuplicateId
  auto skip = [&](std::uint64_t id, SkippedBody::Reason r) { out.skipped.push_back({id, r}); };
  for (const core::Body& b_in : frame.bodies) {
    if (std::find(ids.begin(), ids.end(), b_in.id) != ids.end()) {
      skip(b_in.id, SkippedBody::Reason::DuplicateId);
      continue;
    }
    ids.push_back(b_in.id);
    // A body without a single usable joint (the SDK reports lost bodies so) gives nothing
    // to track or to learn a skeleton from: skipped, not counted as seen.
    if (!has_usable_joint(b_in)) {
      skip(b_in.id, SkippedBody::Reason::NoJoints);
      continue;
    }
    const core::Body b = sanitized(b_in, nullptr);
    if (!models_.count(b.id)) {
      // Live use: no model yet. Collect the body's first frames, then estimate its skeleton
      // from them and replay them through its tracker, so the filter starts warm.
      if (options_.online_warmup_frames <= 0) {
        skip(b.id, SkippedBody::Reason::NoModel);
        continue;
      }
      core::BodyStream& buf = warmup_[b.id];
      core::BodyFrame one;
      one.timestamp_us = frame.timestamp_us;
      one.bodies.push_back(b);
      buf.frames.push_back(std::move(one));
      buf.source = "live body " + std::to_string(b.id);
      if (static_cast<int>(buf.frames.size()) < options_.online_warmup_frames) {
        skip(b.id, SkippedBody::Reason::WarmingUp);
        continue;
      }
      if (!prepare_body(buf, b.id).ok()) {
        // Not enough well-tracked frames yet: keep the latest window and try again later.
        if (static_cast<int>(buf.frames.size()) >= 4 * options_.online_warmup_frames) buf.frames.erase(buf.frames.begin());
        skip(b.id, SkippedBody::Reason::WarmingUp);
        continue;
      }
      BodyTracker& bt = trackers_.emplace(b.id, BodyTracker(options_, models_.at(b.id), limits_)).first->second;
      for (size_t i = 0; i + 1 < buf.frames.size(); ++i) {
        const core::Body& past = buf.frames[i].bodies[0];
        bt.update(back_facing_.count(b.id) ? mirrored_labels(past) : past, buf.frames[i].timestamp_us);
      }
      frames_seen_[b.id] += static_cast<int>(buf.frames.size()) - 1;
      warmup_.erase(b.id);
    }
    const SkeletonModel& m = models_.at(b.id);
    auto it = trackers_.find(b.id);
    if (it == trackers_.end()) it = trackers_.emplace(b.id, BodyTracker(options_, m, limits_)).first;
    ++frames_seen_[b.id];
    // The measurement as given: BodyTracker sanitises it again and counts what it fixed.
    out.bodies.push_back(it->second.update(back_facing_.count(b.id) ? mirrored_labels(b_in) : b_in, frame.timestamp_us));
  }
  return out;
}

std::optional<std::uint64_t> Tracker::main_body() const {
  std::optional<std::uint64_t> best;
  int best_n = -1;
  for (const auto& [id, n] : frames_seen_) {
    if (n > best_n) {
      best = id;
      best_n = n;
    }
  }
  return best;
}

}  // namespace anatomirror::track
