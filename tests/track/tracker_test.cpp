#include "anatomirror/track/tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/metrics/stream_metrics.hpp"
#include "support/data.hpp"

namespace anatomirror::track {
namespace {

using core::JointId;

struct Run {
  core::BodyStream out;
  Tracker tracker;
  explicit Run(const TrackerOptions& o) : tracker(o) {}
};

std::unique_ptr<Run> track_stream(const core::BodyStream& in, const TrackerOptions& o = {}) {
  auto run = std::make_unique<Run>(o);
  EXPECT_TRUE(run->tracker.prepare(in).ok());
  for (const auto& f : in.frames) {
    core::BodyFrame of;
    of.timestamp_us = f.timestamp_us;
    for (const auto& b : run->tracker.update(f).bodies) of.bodies.push_back(b.body);
    run->out.frames.push_back(of);
  }
  return run;
}

}  // namespace

// Acceptance of the tracking issue on every real NTU RGB+D file: bone lengths fixed and no
// joint outside its limits, for every body. Jitter: lower for every body, and at least 3×
// lower than raw for the median body; docs/BENCHMARKS.md lists the files that fall short
// of 3× and why.
TEST(TrackerOnNtu, FixedBonesNoViolationsLessJitter) {
  const auto dir = test::shared_data() / "ntu_skeleton";
  ANATOMIRROR_REQUIRE_DATA(dir);
  int files = 0;
  std::vector<double> ratios;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".skeleton") continue;
    ++files;
    auto in = io::read_ntu_skeleton(e.path());
    ASSERT_TRUE(in.ok()) << in.error().message;
    auto run = track_stream(*in);
    // Jitter is the smooth preset's figure: the default (balanced) is chosen by joint error
    // against the truth (issue 23, scripts/tracker_table.py), not by jitter.
    TrackerOptions smooth;
    smooth.filter.kalman.accel_scale = 0.3;
    smooth.pre_constrain = true;
    auto steady = track_stream(*in, smooth);
    for (const auto& [id, bt] : run->tracker.bodies()) {
      const auto raw = metrics::measure_quality(metrics::series_of(*in, id), bt.model());
      const auto out = metrics::measure_quality(metrics::series_of(run->out, id), bt.model());
      const auto out_smooth = metrics::measure_quality(metrics::series_of(steady->out, id), bt.model());
      SCOPED_TRACE(e.path().filename().string() + " body " + std::to_string(id));
      EXPECT_GT(raw.bone_length_cv_max, 0.02);
      EXPECT_LE(out.bone_length_cv_max, 1e-6);
      EXPECT_EQ(out.limit_violations, 0);
      EXPECT_LE(out_smooth.bone_length_cv_max, 1e-6);
      EXPECT_EQ(out_smooth.limit_violations, 0);
      EXPECT_GT(raw.jitter_mm_median, 1.2 * out_smooth.jitter_mm_median);
      ratios.push_back(raw.jitter_mm_median / out_smooth.jitter_mm_median);
    }
  }
  EXPECT_GE(files, 8);
  std::sort(ratios.begin(), ratios.end());
  ASSERT_FALSE(ratios.empty());
  EXPECT_GE(ratios[ratios.size() / 2], 3.0);
}

TEST(TrackerOnNtu, TwoBodiesAreTrackedSeparately) {
  const auto file = test::shared_data() / "ntu_skeleton" / "S001C001P001R001A050.skeleton";
  ANATOMIRROR_REQUIRE_DATA(file);
  auto in = io::read_ntu_skeleton(file);
  ASSERT_TRUE(in.ok());
  auto run = track_stream(*in);
  EXPECT_EQ(run->tracker.bodies().size(), 2u);
  ASSERT_TRUE(run->tracker.main_body().has_value());
  for (const auto& f : run->out.frames) EXPECT_EQ(f.bodies.size(), 2u);
}

class TrackerSynthetic : public ::testing::Test {
 protected:
  // A person standing with bent arms, swaying; 25 joints from a known pose.
  core::BodyStream standing(int frames) {
    core::BodyStream s;
    s.source = "synthetic";
    std::array<double, core::kJointCount> L{};
    for (const core::Bone& b : core::bones()) L[core::index(b.child)] = 0.2;
    model = model_from_lengths(L);
    for (int i = 0; i < frames; ++i) {
      Pose pose;
      pose.p_root = Eigen::Vector3d(0.05 * std::sin(i * 0.05), 0, 2.5);
      pose.q_local[core::index(JointId::ElbowLeft)] = Eigen::Quaterniond(Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitX()));
      pose.q_local[core::index(JointId::ElbowRight)] = Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitX()));
      for (core::JointId j : core::topological_order()) {
        auto p = core::parent(j);
        pose.q_world[core::index(j)] = p ? pose.q_world[core::index(*p)] * pose.q_local[core::index(j)] : pose.q_local[core::index(j)];
      }
      const auto P = forward_kinematics(pose, model);
      core::BodyFrame f;
      f.timestamp_us = i * 33333;
      core::Body b;
      b.id = 7;
      for (int k = 0; k < core::kJointCount; ++k) {
        b.joints[k].p_D = P[k];
        b.joints[k].state = core::TrackingState::Tracked;
      }
      f.bodies.push_back(b);
      s.frames.push_back(f);
    }
    return s;
  }
  SkeletonModel model;
};

TEST_F(TrackerSynthetic, LeftRightSwapIsRepairedAndCounted) {
  core::BodyStream s = standing(60);
  core::BodyStream truth = s;
  for (int i = 30; i < 33; ++i) {  // a 3-frame arm swap
    core::Body& b = s.frames[i].bodies[0];
    for (JointId l : {JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft, JointId::HandLeft,
                      JointId::HandTipLeft, JointId::ThumbLeft}) {
      std::swap(b[l], b[core::mirror(l)]);
    }
  }
  TrackerOptions o;
  o.filter.kind = FilterKind::None;  // so that an unrepaired swap shows in full
  auto run = track_stream(s, o);
  const BodyTracker& bt = run->tracker.bodies().at(7);
  EXPECT_EQ(bt.swap_events(), 1);
  EXPECT_EQ(bt.swapped_frames(), 3);
  const Eigen::Vector3d got = run->out.frames[31].bodies[0][JointId::HandLeft].p_D;
  const Eigen::Vector3d want = truth.frames[31].bodies[0][JointId::HandLeft].p_D;
  EXPECT_LT((got - want).norm(), 0.02);
  o.swaps.enabled = false;
  auto off = track_stream(s, o);
  EXPECT_GT((off->out.frames[31].bodies[0][JointId::HandLeft].p_D - want).norm(), 0.1);
}

TEST_F(TrackerSynthetic, LostTrackingAndGapsDoNotBreakTheTrack) {
  core::BodyStream s = standing(90);
  for (int i = 20; i < 25; ++i) s.frames[i].bodies.clear();  // nobody in view
  for (int i = 40; i < 45; ++i) {                             // a hand not tracked
    s.frames[i].bodies[0][JointId::HandRight].state = core::TrackingState::NotTracked;
    s.frames[i].bodies[0][JointId::HandRight].p_D = Eigen::Vector3d(0, 0, 0);
  }
  // A NaN that slipped through as Tracked is treated as missing.
  s.frames[50].bodies[0][JointId::KneeLeft].p_D.x() = std::nan("");
  for (auto& f : s.frames) f.timestamp_us += 0;
  s.frames[70].timestamp_us = s.frames[69].timestamp_us + 2'000'000;  // 2 s gap: restart
  for (int i = 71; i < 90; ++i) s.frames[i].timestamp_us = s.frames[70].timestamp_us + (i - 70) * 33333;
  auto run = track_stream(s);
  for (size_t i = 0; i < run->out.frames.size(); ++i) {
    for (const auto& b : run->out.frames[i].bodies) {
      for (const auto& j : b.joints) ASSERT_TRUE(j.p_D.allFinite()) << "frame " << i;
    }
  }
  EXPECT_TRUE(run->out.frames[22].bodies.empty());
  EXPECT_EQ(run->out.frames[42].bodies[0][JointId::HandRight].state, core::TrackingState::Inferred);
  EXPECT_GT(run->out.frames[42].bodies[0][JointId::HandRight].p_D.z(), 2.0);
}

TEST(TrackerOptionsTest, ValidateRejectsLimitsWithoutTheSkeleton) {
  TrackerOptions o;
  o.fixed_lengths = false;
  auto s = o.validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("joint_limits"), std::string::npos);
}

TEST(TrackerOptionsTest, PrepareFailsOnAStreamWithNoBody) {
  core::BodyStream s;
  s.source = "empty.skeleton";
  s.frames.resize(3);
  Tracker t({});
  auto st = t.prepare(s);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("empty.skeleton: no body"), std::string::npos) << st.error().message;
}

}  // namespace anatomirror::track

namespace anatomirror::track {

TEST_F(TrackerSynthetic, BackFacingBodyIsDetectedAndTrackedWithLabelsExchanged) {
  const core::BodyStream truth = standing(60);
  core::BodyStream flipped = truth;
  for (auto& f : flipped.frames)
    for (auto& b : f.bodies) b = mirrored_labels(b);
  Tracker t({});
  ASSERT_TRUE(t.prepare(flipped).ok());
  EXPECT_TRUE(t.back_facing(7));
  const TrackedFrame out = t.update(flipped.frames[30]);
  ASSERT_EQ(out.bodies.size(), 1u);
  // Tracked with the labels of the truth: the left hand is where the true left hand is.
  EXPECT_LT((out.bodies[0].body[JointId::HandLeft].p_D - truth.frames[30].bodies[0][JointId::HandLeft].p_D).norm(), 0.03);
  // And a front-facing body is left alone.
  Tracker t2({});
  ASSERT_TRUE(t2.prepare(truth).ok());
  EXPECT_FALSE(t2.back_facing(7));
}

}  // namespace anatomirror::track

namespace anatomirror::track {

// Live use: no prepare(); each body's skeleton comes from its first second.
TEST(TrackerOnline, WarmsUpThenTracksLikeOffline) {
  const auto file = test::shared_data() / "ntu_skeleton" / "S001C001P001R001A001.skeleton";
  ANATOMIRROR_REQUIRE_DATA(file);
  auto in = io::read_ntu_skeleton(file);
  ASSERT_TRUE(in.ok());
  TrackerOptions o;
  Tracker live(o);
  core::BodyStream out;
  for (const auto& f : in->frames) {
    core::BodyFrame of;
    for (const auto& b : live.update(f).bodies) of.bodies.push_back(b.body);
    out.frames.push_back(of);
  }
  const int warmup = o.online_warmup_frames;
  for (int i = 0; i < static_cast<int>(out.frames.size()); ++i) {
    EXPECT_EQ(out.frames[i].bodies.size(), i + 1 < warmup ? 0u : 1u) << "frame " << i;
  }
  const auto id = in->frames[0].bodies[0].id;
  const auto& bt = live.bodies().at(id);
  const auto q = metrics::measure_quality(metrics::series_of(out, id), bt.model());
  EXPECT_LE(q.bone_length_cv_max, 1e-6);
  EXPECT_EQ(q.limit_violations, 0);
  // Close to the offline result after the warm-up.
  auto offline = track_stream(*in);
  double sum = 0;
  int n = 0;
  for (size_t i = warmup; i < out.frames.size(); ++i) {
    for (int j = 0; j < core::kJointCount; ++j) {
      sum += (out.frames[i].bodies[0].joints[j].p_D - offline->out.frames[i].bodies[0].joints[j].p_D).norm();
      ++n;
    }
  }
  EXPECT_LT(sum / n, 0.03) << "mean distance to the offline track, m";
}

}  // namespace anatomirror::track
