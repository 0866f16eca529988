// Stream faults in the per-frame pipeline (docs/RELIABILITY.md, "Stream faults"): a faulty
// body stream goes through track::Tracker frame by frame, offline (prepare on the whole take,
// then update) and live (update only), and every frame comes out, with TrackedFrame saying
// what happened (TrackStatus per body, SkippedBody for the bodies left out). Never a crash, a
// NaN in the output or a stop.
//
// The input side of the same issue, a recording whose depth frame changes size mid-stream,
// is tests/io/frame_source_test.cpp, RecordingV2Errors.WrongImageType (the error names the
// file and the frame) and RecordingWriter.RefusesWhatTheReaderWould (the writer refuses it).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "anatomirror/synth/kinect_noise.hpp"
#include "anatomirror/synth/scripted_motion.hpp"
#include "anatomirror/track/tracker.hpp"

namespace anatomirror::track {
namespace {

using core::JointId;
using core::TrackingState;
using Continuity = TrackStatus::Continuity;
using Reason = SkippedBody::Reason;

constexpr std::uint64_t kUser = 1;  // scripted_motion's body id

// The scripted motion (body 1, 8 s at 30 Hz: 240 frames) as truth, and with the Kinect v2
// noise model (offsets, jitter, outliers, inferred bursts, swaps).
struct Take {
  core::BodyStream truth, measured;
  std::int64_t period_us = 33333;
};

Take make_take(std::uint64_t noise_seed = 1, double shift_x_m = 0.0, std::uint64_t id = kUser) {
  Take t;
  auto s = synth::scripted_motion();
  EXPECT_TRUE(s.ok());
  t.truth = std::move(*s);
  for (auto& f : t.truth.frames)
    for (auto& b : f.bodies) {
      b.id = id;
      for (auto& j : b.joints) j.p_D.x() += shift_x_m;
    }
  synth::NoiseOptions no;
  no.seed = noise_seed;
  t.measured = synth::add_kinect_noise(t.truth, no);
  t.period_us = t.truth.frames[1].timestamp_us - t.truth.frames[0].timestamp_us;
  return t;
}

struct TrackRun {
  std::unique_ptr<Tracker> tracker;
  std::vector<TrackedFrame> frames;
  std::vector<std::optional<std::uint64_t>> main_after;  // main_body() after each frame
};

// Tracks `in` frame by frame; offline first prepares on the whole take. `model`: given for
// body 1 instead of an estimate (offline), to compare runs on different streams exactly.
TrackRun track_all(const core::BodyStream& in, bool online, const SkeletonModel* model = nullptr) {
  TrackRun r;
  r.tracker = std::make_unique<Tracker>(TrackerOptions{});
  if (model) r.tracker->set_model(kUser, *model);
  if (!online) {
    const Status s = r.tracker->prepare(in);
    EXPECT_TRUE(s.ok()) << s.error().message;
  }
  for (const auto& f : in.frames) {
    r.frames.push_back(r.tracker->update(f));
    r.main_after.push_back(r.tracker->main_body());
  }
  return r;
}

const TrackedBody* body_of(const TrackedFrame& f, std::uint64_t id) {
  for (const auto& b : f.bodies)
    if (b.body.id == id) return &b;
  return nullptr;
}

const SkippedBody* skipped_of(const TrackedFrame& f, std::uint64_t id) {
  for (const auto& b : f.skipped)
    if (b.id == id) return &b;
  return nullptr;
}

bool finite(const TrackedBody& b) {
  for (const auto& j : b.body.joints) {
    if (!j.p_D.allFinite() || !j.q_DJ.coeffs().allFinite()) return false;
  }
  if (!b.pose.p_root.allFinite()) return false;
  for (int i = 0; i < core::kJointCount; ++i) {
    if (!b.pose.q_local[i].coeffs().allFinite() || !b.pose.q_world[i].coeffs().allFinite()) return false;
  }
  return true;
}

// The invariants of every frame of every fault: one output per input frame, with its
// timestamp; every input body either tracked or skipped with a reason; nothing non-finite.
void expect_every_frame_accounted(const core::BodyStream& in, const TrackRun& r) {
  ASSERT_EQ(r.frames.size(), in.frames.size());
  for (std::size_t i = 0; i < in.frames.size(); ++i) {
    const TrackedFrame& tf = r.frames[i];
    SCOPED_TRACE("frame " + std::to_string(i));
    EXPECT_EQ(tf.timestamp_us, in.frames[i].timestamp_us);
    EXPECT_EQ(tf.bodies.size() + tf.skipped.size(), in.frames[i].bodies.size());
    for (const auto& b : tf.bodies) EXPECT_TRUE(finite(b)) << "body " << b.body.id;
  }
}

// Every bone of the output at its model length (the fixed-length skeleton survives the fault).
void expect_fixed_bones(const TrackedBody& b, const SkeletonModel& m) {
  for (const core::Bone& bone : core::bones()) {
    const double L = (b.body[bone.child].p_D - b.body[bone.parent].p_D).norm();
    EXPECT_NEAR(L, m.length_m[core::index(bone.child)], 1e-9) << core::joint_name(bone.child);
  }
}

// Mean joint position error (mm) of body `id` against the truth over frames [from, to).
double error_mm(const TrackRun& r, const Take& t, std::size_t from, std::size_t to, std::uint64_t id = kUser) {
  double sum = 0;
  int n = 0;
  for (std::size_t i = from; i < to; ++i) {
    const TrackedBody* b = body_of(r.frames[i], id);
    if (!b) continue;
    const core::Body& truth = t.truth.frames[i].bodies[0];
    for (int k = 0; k < core::kJointCount; ++k) sum += (b->body.joints[k].p_D - truth.joints[k].p_D).norm();
    n += core::kJointCount;
  }
  return n ? 1e3 * sum / n : 1e9;
}

// Online, a body is output once its warm-up is complete (TrackerOptions::online_warmup_frames).
constexpr std::size_t kWarmup = 30;

// The error of the clean take (frames 30 on): what a fault's error is compared with.
double clean_error_mm(const Take& t, bool online, std::uint64_t id = kUser) {
  return error_mm(track_all(t.measured, online), t, 30, 240, id);
}

class StreamFaults : public ::testing::TestWithParam<bool> {
 protected:
  bool online() const { return GetParam(); }
  std::size_t first_output() const { return online() ? kWarmup - 1 : 0; }
};

INSTANTIATE_TEST_SUITE_P(Modes, StreamFaults, ::testing::Values(false, true),
                         [](const auto& info) { return std::string(info.param ? "Online" : "Offline"); });

// The reference: a clean take is tracked in every frame, its status "continued" after the
// first; live, the warm-up frames are skipped with their reason.
TEST_P(StreamFaults, CleanTakeEveryFrameContinued) {
  const Take t = make_take();
  const TrackRun r = track_all(t.measured, online());
  expect_every_frame_accounted(t.measured, r);
  for (std::size_t i = 0; i < r.frames.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    if (i < first_output()) {
      ASSERT_NE(skipped_of(r.frames[i], kUser), nullptr);
      EXPECT_EQ(skipped_of(r.frames[i], kUser)->reason, Reason::WarmingUp);
      continue;
    }
    const TrackedBody* b = body_of(r.frames[i], kUser);
    ASSERT_NE(b, nullptr);
    EXPECT_EQ(b->status.continuity, i == 0 ? Continuity::Started : Continuity::Continued);
    EXPECT_EQ(b->status.non_finite, 0);
  }
  EXPECT_LT(error_mm(r, t, 30, 240), 70.0);  // mostly the noise model's systematic offsets
}

// Nobody in view for 90 frames (3 s), then the user is back under the same id: frames with
// nobody come out empty (no body, nothing skipped); the return restarts the filter
// ("after_gap", dt 91 periods) and keeps the skeleton model, so the bone lengths are the
// same as before; the error is back to that of a clean take within a few frames.
TEST_P(StreamFaults, NobodyForNinetyFramesThenTheUserReturns) {
  const Take t = make_take();
  core::BodyStream in = t.measured;
  for (std::size_t i = 90; i < 180; ++i) in.frames[i].bodies.clear();

  TrackRun r;
  r.tracker = std::make_unique<Tracker>(TrackerOptions{});
  if (!online()) {
    ASSERT_TRUE(r.tracker->prepare(in).ok());
  }
  SkeletonModel before;
  for (std::size_t i = 0; i < in.frames.size(); ++i) {
    r.frames.push_back(r.tracker->update(in.frames[i]));
    if (i == 89) before = r.tracker->bodies().at(kUser).model();
  }
  expect_every_frame_accounted(in, r);
  for (std::size_t i = 90; i < 180; ++i) {
    EXPECT_TRUE(r.frames[i].bodies.empty() && r.frames[i].skipped.empty()) << "frame " << i;
  }
  const TrackedBody* back = body_of(r.frames[180], kUser);
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->status.continuity, Continuity::AfterGap);
  EXPECT_EQ(back->status.dt_us, in.frames[180].timestamp_us - in.frames[89].timestamp_us);
  EXPECT_TRUE(back->status.restarted());
  EXPECT_EQ(body_of(r.frames[181], kUser)->status.continuity, Continuity::Continued);

  const SkeletonModel& after = r.tracker->bodies().at(kUser).model();
  EXPECT_EQ(after.length_m, before.length_m);
  for (std::size_t i = 180; i < 240; ++i) expect_fixed_bones(*body_of(r.frames[i], kUser), before);
  EXPECT_EQ(r.tracker->main_body(), kUser);
  const TrackRun reference = track_all(t.measured, online());
  EXPECT_LT(error_mm(r, t, 190, 240), error_mm(reference, t, 190, 240) + 15.0);
}

// The same return under a new tracking id (what a real Kinect does after losing a person):
// a new body with its own skeleton model (live: after its own warm-up); the main body stays
// the one seen in most frames, here the first id, though it is no longer in view. The rule
// is documented on Tracker::main_body; re-identifying the user is not attempted.
TEST_P(StreamFaults, UserReturningUnderANewIdIsANewBody) {
  const Take t = make_take();
  core::BodyStream in = t.measured;
  for (std::size_t i = 90; i < 180; ++i) in.frames[i].bodies.clear();
  for (std::size_t i = 180; i < 240; ++i) in.frames[i].bodies[0].id = 2;
  const TrackRun r = track_all(in, online());
  expect_every_frame_accounted(in, r);
  EXPECT_EQ(r.tracker->bodies().size(), 2u);
  const TrackedBody* back = body_of(r.frames[online() ? 180 + kWarmup - 1 : 180], 2);
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->status.continuity, online() ? Continuity::Continued : Continuity::Started);
  const auto& m1 = r.tracker->bodies().at(kUser).model().length_m;
  const auto& m2 = r.tracker->bodies().at(2).model().length_m;
  for (const core::Bone& bone : core::bones()) {
    EXPECT_NEAR(m1[core::index(bone.child)], m2[core::index(bone.child)], 0.03) << core::joint_name(bone.child);
  }
  EXPECT_EQ(r.tracker->main_body(), kUser);
}

// A second person enters (frame 60), stays 90 frames and leaves. Rule (Tracker::main_body):
// the main body is the one seen in most frames so far, ties to the lower id; the user, in
// view from frame 0, stays the main body in every frame. Bodies are tracked independently:
// the user's output is exactly what it is without the visitor.
TEST_P(StreamFaults, SecondPersonEntersAndLeaves) {
  const Take user = make_take(1);
  const Take visitor = make_take(2, 0.9, 2);
  core::BodyStream in = user.measured;
  for (std::size_t i = 60; i < 150; ++i) in.frames[i].bodies.push_back(visitor.measured.frames[i].bodies[0]);
  const TrackRun r = track_all(in, online());
  const TrackRun alone = track_all(user.measured, online());
  expect_every_frame_accounted(in, r);
  for (std::size_t i = first_output(); i < in.frames.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    EXPECT_EQ(r.main_after[i], kUser);
    const TrackedBody* b = body_of(r.frames[i], kUser);
    const TrackedBody* a = body_of(alone.frames[i], kUser);
    ASSERT_TRUE(b && a);
    for (int k = 0; k < core::kJointCount; ++k) EXPECT_EQ(b->body.joints[k].p_D, a->body.joints[k].p_D);
    const bool visitor_out = i >= (online() ? 60 + kWarmup - 1 : 60) && i < 150;
    EXPECT_EQ(body_of(r.frames[i], 2) != nullptr, visitor_out);
  }
  EXPECT_LT(error_mm(r, visitor, online() ? 100 : 70, 150, 2), clean_error_mm(visitor, online(), 2) + 15.0);
}

// The rule's other side: someone seen in more frames than the user becomes the main body
// (here the user leaves at frame 100, the other stays from frame 20 to the end), and two
// bodies seen equally often resolve to the lower id.
TEST_P(StreamFaults, MainBodyIsTheOneSeenInMostFrames) {
  const Take user = make_take(1);
  const Take other = make_take(2, 0.9, 5);
  core::BodyStream in = user.measured;
  for (std::size_t i = 0; i < in.frames.size(); ++i) {
    if (i >= 100) in.frames[i].bodies.clear();
    if (i >= 20) in.frames[i].bodies.push_back(other.measured.frames[i].bodies[0]);
  }
  const TrackRun r = track_all(in, online());
  expect_every_frame_accounted(in, r);
  EXPECT_EQ(r.main_after[99], kUser);
  EXPECT_EQ(r.main_after[239], 5u);
  const int n1 = r.tracker->frames_seen().at(kUser), n5 = r.tracker->frames_seen().at(5);
  EXPECT_EQ(n1, 100);
  EXPECT_EQ(n5, 220);

  core::BodyStream tie = user.measured;
  for (std::size_t i = 0; i < tie.frames.size(); ++i) {
    core::Body b = other.measured.frames[i].bodies[0];
    b.id = 0;  // lower id, listed second
    tie.frames[i].bodies.push_back(b);
  }
  EXPECT_EQ(track_all(tie, online()).tracker->main_body(), 0u);
}

// Dropped frames: 5 in a row (a 200 ms step, under max_gap_s) and a single one are bridged:
// the track continues, dt_us shows the gap. 20 in a row (0.7 s) is over max_gap_s: the
// filter restarts ("after_gap"), the skeleton model stays.
TEST_P(StreamFaults, DroppedFrames) {
  const Take t = make_take();
  Take cut = t;
  auto drop = [&](std::size_t from, std::size_t n) {
    for (core::BodyStream* s : {&cut.truth, &cut.measured}) {
      s->frames.erase(s->frames.begin() + static_cast<std::ptrdiff_t>(from),
                      s->frames.begin() + static_cast<std::ptrdiff_t>(from + n));
    }
  };
  drop(200, 20);  // later indices first, so the earlier ones stay put
  drop(150, 1);
  drop(100, 5);
  const TrackRun r = track_all(cut.measured, online());
  expect_every_frame_accounted(cut.measured, r);
  const TrackedBody* after5 = body_of(r.frames[100], kUser);
  ASSERT_NE(after5, nullptr);
  EXPECT_EQ(after5->status.continuity, Continuity::Continued);
  EXPECT_EQ(after5->status.dt_us, cut.measured.frames[100].timestamp_us - cut.measured.frames[99].timestamp_us);
  EXPECT_NEAR(static_cast<double>(after5->status.dt_us), 6.0 * t.period_us, 10.0);
  EXPECT_EQ(body_of(r.frames[145], kUser)->status.continuity, Continuity::Continued);
  EXPECT_NEAR(static_cast<double>(body_of(r.frames[145], kUser)->status.dt_us), 2.0 * t.period_us, 10.0);
  const TrackedBody* after20 = body_of(r.frames[194], kUser);
  EXPECT_EQ(after20->status.continuity, Continuity::AfterGap);
  EXPECT_NEAR(static_cast<double>(after20->status.dt_us), 21.0 * t.period_us, 10.0);
  for (std::size_t i = first_output(); i < r.frames.size(); ++i) {
    expect_fixed_bones(*body_of(r.frames[i], kUser), r.tracker->bodies().at(kUser).model());
  }
  const double clean = clean_error_mm(t, online());
  EXPECT_LT(error_mm(r, cut, 100, 140), clean + 15.0);
  EXPECT_LT(error_mm(r, cut, 200, r.frames.size()), clean + 15.0);
}

// Duplicated frames (the same timestamp and joints twice): the duplicate's output is the
// previous one again ("repeated"), and the filter is not updated twice, so every other
// frame's output is exactly what it is without the duplicates. The same timestamp with
// other joints is a clock fault: the filter restarts ("time_backwards").
TEST_P(StreamFaults, DuplicatedFrames) {
  const Take t = make_take();
  // Offline both runs take the same model: a duplicate would move the median estimate a hair.
  const TrackRun reference0 = track_all(t.measured, false);
  const SkeletonModel model = reference0.tracker->bodies().at(kUser).model();
  const TrackRun reference = track_all(t.measured, online(), online() ? nullptr : &model);

  core::BodyStream in = t.measured;
  for (std::size_t at : {181u, 120u, 40u}) {
    const core::BodyFrame copy = in.frames[at - 1];
    in.frames.insert(in.frames.begin() + static_cast<std::ptrdiff_t>(at), copy);
  }
  const TrackRun r = track_all(in, online(), online() ? nullptr : &model);
  expect_every_frame_accounted(in, r);
  std::size_t k = 0;  // index in the reference
  for (std::size_t i = 0; i < in.frames.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const bool dup = i == 40 || i == 121 || i == 183;
    if (!dup) ++k;
    if (i < first_output()) continue;
    const TrackedBody* b = body_of(r.frames[i], kUser);
    const TrackedBody* ref = body_of(reference.frames[k - 1], kUser);
    ASSERT_TRUE(b && ref);
    EXPECT_EQ(b->status.continuity == Continuity::Repeated, dup);
    if (dup) {
      EXPECT_EQ(b->status.dt_us, 0);
    }
    for (int j = 0; j < core::kJointCount; ++j) EXPECT_EQ(b->body.joints[j].p_D, ref->body.joints[j].p_D);
  }
  EXPECT_EQ(k, reference.frames.size());

  core::BodyStream same_time = t.measured;
  same_time.frames[150].timestamp_us = same_time.frames[149].timestamp_us;
  const TrackRun s = track_all(same_time, online());
  expect_every_frame_accounted(same_time, s);
  EXPECT_EQ(body_of(s.frames[150], kUser)->status.continuity, Continuity::TimeBackwards);
  EXPECT_EQ(body_of(s.frames[151], kUser)->status.continuity, Continuity::Continued);
}

// Timestamps going backwards: a clock reset (from frame 150 on, 3 s earlier) restarts the
// filter once ("time_backwards") and the track goes on from the new clock; a single frame
// out of order restarts it at that frame, the next continues.
TEST_P(StreamFaults, TimestampsGoingBackwards) {
  const Take t = make_take();
  core::BodyStream in = t.measured;
  for (std::size_t i = 150; i < in.frames.size(); ++i) in.frames[i].timestamp_us -= 3'000'000;
  std::swap(in.frames[100].timestamp_us, in.frames[101].timestamp_us);
  const TrackRun r = track_all(in, online());
  expect_every_frame_accounted(in, r);
  EXPECT_EQ(body_of(r.frames[100], kUser)->status.continuity, Continuity::Continued);
  EXPECT_EQ(body_of(r.frames[101], kUser)->status.continuity, Continuity::TimeBackwards);
  EXPECT_LT(body_of(r.frames[101], kUser)->status.dt_us, 0);
  EXPECT_EQ(body_of(r.frames[102], kUser)->status.continuity, Continuity::Continued);
  EXPECT_EQ(body_of(r.frames[150], kUser)->status.continuity, Continuity::TimeBackwards);
  for (std::size_t i = 151; i < in.frames.size(); ++i) {
    EXPECT_EQ(body_of(r.frames[i], kUser)->status.continuity, Continuity::Continued) << "frame " << i;
  }
  EXPECT_LT(error_mm(r, t, 160, 240), clean_error_mm(t, online()) + 15.0);
}

// NaN and infinite joint positions (claimed Tracked): taken as NotTracked and counted in
// status.non_finite; a body with every joint NaN has nothing to track and is skipped
// ("no_joints"); a NaN orientation is dropped. The skeleton estimate (offline: prepare,
// live: the warm-up) never sees them.
TEST_P(StreamFaults, NonFiniteJointPositions) {
  const Take t = make_take();
  core::BodyStream in = t.measured;
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  auto at = [&](std::size_t f, JointId j) -> core::Joint& { return in.frames[f].bodies[0][j]; };
  at(0, JointId::WristRight).p_D.x() = nan;   // on the first frame: nothing to predict it from
  at(10, JointId::ElbowRight).p_D.y() = nan;  // in the live warm-up
  for (std::size_t f = 50; f < 60; ++f) at(f, JointId::WristLeft).p_D = Eigen::Vector3d::Constant(nan);
  for (std::size_t f = 60; f < 65; ++f) {
    at(f, JointId::HandRight).p_D.z() = inf;
    at(f, JointId::KneeLeft).p_D.x() = -inf;
  }
  for (auto& j : in.frames[70].bodies[0].joints) j.p_D.setConstant(nan);
  at(80, JointId::SpineBase).p_D.x() = nan;  // the root
  at(90, JointId::ElbowLeft).q_DJ.coeffs().setConstant(nan);

  const TrackRun r = track_all(in, online());
  expect_every_frame_accounted(in, r);
  const TrackRun reference = track_all(t.measured, online());
  auto status = [&](std::size_t f) { return body_of(r.frames[f], kUser)->status; };
  if (!online()) {
    EXPECT_EQ(status(0).non_finite, 1);
    EXPECT_EQ(status(0).continuity, Continuity::Started);
    EXPECT_EQ(status(10).non_finite, 1);
  }
  EXPECT_EQ(status(55).non_finite, 1);
  EXPECT_EQ(status(62).non_finite, 2);
  EXPECT_GE(status(62).not_tracked, 2);
  EXPECT_EQ(status(62).continuity, Continuity::Continued);
  ASSERT_NE(skipped_of(r.frames[70], kUser), nullptr);
  EXPECT_EQ(skipped_of(r.frames[70], kUser)->reason, Reason::NoJoints);
  EXPECT_EQ(status(71).continuity, Continuity::Continued);  // a 2-period step
  EXPECT_EQ(status(80).non_finite, 1);
  EXPECT_EQ(status(90).non_finite, 0);
  const SkeletonModel& m = r.tracker->bodies().at(kUser).model();
  const SkeletonModel& m_ref = reference.tracker->bodies().at(kUser).model();
  for (const core::Bone& bone : core::bones()) {
    EXPECT_NEAR(m.length_m[core::index(bone.child)], m_ref.length_m[core::index(bone.child)], 0.005);
  }
  for (std::size_t f = 50; f < 91; ++f) {
    if (f != 70) {
      expect_fixed_bones(*body_of(r.frames[f], kUser), m);
    }
  }
  EXPECT_LT(error_mm(r, t, 50, 100), error_mm(reference, t, 50, 100) + 10.0);
}

// Every joint Inferred for 2 s: still tracked and continued, status.inferred = 25, the bones
// fixed, the error of the same order as with the states as measured.
TEST_P(StreamFaults, AllJointsInferredForAWhile) {
  const Take t = make_take();
  core::BodyStream in = t.measured;
  for (std::size_t f = 100; f < 160; ++f)
    for (auto& j : in.frames[f].bodies[0].joints) j.state = TrackingState::Inferred;
  const TrackRun r = track_all(in, online());
  expect_every_frame_accounted(in, r);
  const TrackRun reference = track_all(t.measured, online());
  for (std::size_t f = 100; f < 160; ++f) {
    const TrackedBody* b = body_of(r.frames[f], kUser);
    ASSERT_NE(b, nullptr);
    EXPECT_EQ(b->status.inferred, core::kJointCount);
    EXPECT_EQ(b->status.continuity, Continuity::Continued);
    expect_fixed_bones(*b, r.tracker->bodies().at(kUser).model());
  }
  EXPECT_LT(error_mm(r, t, 100, 160), 1.5 * error_mm(reference, t, 100, 160) + 10.0);
}

// A body with every joint NotTracked (how the SDK reports a lost body): skipped in those
// frames ("no_joints"), not counted as seen; the user's 1 s of it restarts the filter on
// return. A ghost body NotTracked in every frame never becomes a tracked body, nor the main
// one; a take of nothing but the ghost fails prepare with a message, and live every frame
// comes out with the ghost skipped.
TEST_P(StreamFaults, BodyWithAllJointsNotTracked) {
  const Take t = make_take();
  core::BodyStream in = t.measured;
  for (std::size_t f = 100; f < 130; ++f)
    for (auto& j : in.frames[f].bodies[0].joints) {
      j.state = TrackingState::NotTracked;
      j.p_D.setZero();
    }
  core::Body ghost;
  ghost.id = 9;
  for (auto& f : in.frames) f.bodies.insert(f.bodies.begin(), ghost);
  const TrackRun r = track_all(in, online());
  expect_every_frame_accounted(in, r);
  for (std::size_t f = 0; f < in.frames.size(); ++f) {
    ASSERT_NE(skipped_of(r.frames[f], 9), nullptr);
    EXPECT_EQ(skipped_of(r.frames[f], 9)->reason, Reason::NoJoints);
    if (f >= 100 && f < 130) {
      ASSERT_NE(skipped_of(r.frames[f], kUser), nullptr);
      EXPECT_EQ(skipped_of(r.frames[f], kUser)->reason, Reason::NoJoints);
    }
  }
  EXPECT_EQ(body_of(r.frames[130], kUser)->status.continuity, Continuity::AfterGap);
  EXPECT_EQ(r.tracker->bodies().count(9), 0u);
  EXPECT_EQ(r.tracker->frames_seen().count(9), 0u);
  EXPECT_EQ(r.tracker->frames_seen().at(kUser), 210);
  EXPECT_EQ(r.tracker->main_body(), kUser);
  EXPECT_LT(error_mm(r, t, 140, 240), clean_error_mm(t, online()) + 15.0);

  core::BodyStream only_ghost;
  only_ghost.source = "ghost";
  for (const auto& f : in.frames) {
    core::BodyFrame g;
    g.timestamp_us = f.timestamp_us;
    g.bodies.push_back(ghost);
    only_ghost.frames.push_back(g);
  }
  Tracker tracker{TrackerOptions{}};
  if (!online()) {
    const Status s = tracker.prepare(only_ghost);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.error().message.find("ghost: body 9"), std::string::npos) << s.error().message;
  }
  for (const auto& f : only_ghost.frames) {
    const TrackedFrame tf = tracker.update(f);
    EXPECT_TRUE(tf.bodies.empty());
    ASSERT_EQ(tf.skipped.size(), 1u);
    EXPECT_EQ(tf.skipped[0].reason, Reason::NoJoints);
  }
  EXPECT_FALSE(tracker.main_body().has_value());
}

// Two bodies with the same id in one frame: the second is skipped ("duplicate_id"), the
// first tracked as usual.
TEST_P(StreamFaults, DuplicateIdInOneFrame) {
  const Take t = make_take();
  core::BodyStream in = t.measured;
  for (std::size_t f = 60; f < 70; ++f) in.frames[f].bodies.push_back(in.frames[f + 50].bodies[0]);
  const TrackRun r = track_all(in, online());
  const TrackRun reference = track_all(t.measured, online());
  expect_every_frame_accounted(in, r);
  for (std::size_t f = 60; f < 70; ++f) {
    ASSERT_EQ(r.frames[f].skipped.size(), 1u);
    EXPECT_EQ(r.frames[f].skipped[0].reason, Reason::DuplicateId);
    EXPECT_EQ(body_of(r.frames[f], kUser)->body.joints[3].p_D, body_of(reference.frames[f], kUser)->body.joints[3].p_D);
  }
}

// Live, a body whose warm-up frames are too poor for a skeleton (every joint Inferred and
// half of them NotTracked) keeps being skipped as "warming_up" until good frames come, then
// is tracked; never a stop.
TEST(StreamFaultsOnline, PoorWarmupWaitsForGoodFrames) {
  const Take t = make_take();
  core::BodyStream in = t.measured;
  for (std::size_t f = 0; f < 60; ++f)
    for (int k = 0; k < core::kJointCount; ++k) in.frames[f].bodies[0].joints[k].state =
        k % 2 ? TrackingState::NotTracked : TrackingState::Inferred;
  const TrackRun r = track_all(in, true);
  expect_every_frame_accounted(in, r);
  for (std::size_t f = 0; f < 60; ++f) {
    ASSERT_NE(skipped_of(r.frames[f], kUser), nullptr) << f;
    EXPECT_EQ(skipped_of(r.frames[f], kUser)->reason, Reason::WarmingUp);
  }
  EXPECT_NE(body_of(r.frames.back(), kUser), nullptr);
  TrackerOptions no_warmup;
  no_warmup.online_warmup_frames = 0;
  Tracker off(no_warmup);
  const TrackedFrame tf = off.update(t.measured.frames[0]);
  ASSERT_EQ(tf.skipped.size(), 1u);
  EXPECT_EQ(tf.skipped[0].reason, Reason::NoModel);
}

// BodyTracker on its own (the per-body pipeline): a measurement without a single usable
// joint repeats the previous output ("no_measurement"), and on a fresh track gives a finite
// body; the clock is not advanced by it, so a long absence still restarts the filter.
TEST(BodyTrackerFaults, NoMeasurementRepeatsThePreviousOutput) {
  const Take t = make_take();
  auto model = estimate_skeleton_model(t.measured, kUser);
  ASSERT_TRUE(model.ok());
  BodyTracker bt(TrackerOptions{}, *model);
  core::Body lost;
  lost.id = kUser;
  for (auto& j : lost.joints) j.p_D.setConstant(std::nan(""));
  TrackedBody fresh = bt.update(lost, 0);
  EXPECT_EQ(fresh.status.continuity, Continuity::NoMeasurement);
  EXPECT_EQ(fresh.status.non_finite, core::kJointCount);
  EXPECT_TRUE(finite(fresh));
  TrackedBody last;
  for (std::size_t f = 0; f < 30; ++f) last = bt.update(t.measured.frames[f].bodies[0], t.measured.frames[f].timestamp_us);
  const TrackedBody held = bt.update(lost, t.measured.frames[30].timestamp_us);
  EXPECT_EQ(held.status.continuity, Continuity::NoMeasurement);
  EXPECT_EQ(held.body.joints[5].p_D, last.body.joints[5].p_D);
  const TrackedBody back = bt.update(t.measured.frames[60].bodies[0], t.measured.frames[60].timestamp_us);
  EXPECT_EQ(back.status.continuity, Continuity::AfterGap);
  EXPECT_EQ(continuity_name(back.status.continuity), "after_gap");
  EXPECT_EQ(skip_reason_name(Reason::NoJoints), "no_joints");
}

}  // namespace
}  // namespace anatomirror::track
