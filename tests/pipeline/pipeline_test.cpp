// The mirror's per-frame loop in the library (pipeline/mirror_pipeline.hpp) and how frames
// reach it (pipeline/feed.hpp): causal (cutting the input's end changes no earlier frame), the
// user stays the user while a second person walks through and is picked up again after
// walking out, real time drops frames instead of queueing them, and a source that fails
// mid-take keeps the frames before.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/pipeline/feed.hpp"
#include "anatomirror/pipeline/mirror_pipeline.hpp"
#include "anatomirror/synth/scripted_motion.hpp"
#include "support/data.hpp"

namespace anatomirror::pipeline {
namespace {

using namespace std::chrono_literals;

/// Tracking only: no GL.
PipelineOptions tracking_only() {
  PipelineOptions o;
  o.render = false;
  return o;
}

/// Every frame's tracked joints of the user through the pipeline (tracking only).
std::vector<std::optional<core::JointPositions>> user_joints(const core::BodyStream& stream, std::size_t frames) {
  auto source = io::body_stream_source(stream);
  auto p = MirrorPipeline::create(tracking_only(), source->info());
  EXPECT_TRUE(p.ok());
  std::vector<std::optional<core::JointPositions>> out;
  core::SensorFrame f;
  for (std::size_t i = 0; i < frames; ++i) {
    auto got = source->next(f);
    EXPECT_TRUE(got.ok() && *got);
    auto r = (*p)->process(f);
    EXPECT_TRUE(r.ok());
    if ((*r)->user_body) out.push_back(core::positions_of((*r)->user_body->body));
    else out.push_back(std::nullopt);
  }
  return out;
}

core::BodyStream scripted() {
  auto s = synth::scripted_motion();
  EXPECT_TRUE(s.ok());
  return *s;
}

TEST(MirrorPipeline, CuttingTheInputsEndChangesNoEarlierFrame) {
  const core::BodyStream s = scripted();
  ASSERT_GT(s.frames.size(), 120u);
  const auto whole = user_joints(s, s.frames.size());
  core::BodyStream cut = s;
  cut.frames.resize(90);
  const auto part = user_joints(cut, cut.frames.size());
  int drawn = 0;
  for (std::size_t i = 0; i < part.size(); ++i) {
    ASSERT_EQ(whole[i].has_value(), part[i].has_value()) << "frame " << i;
    if (!part[i]) continue;
    ++drawn;
    for (int j = 0; j < core::kJointCount; ++j) EXPECT_EQ((*whole[i])[j], (*part[i])[j]) << "frame " << i << " joint " << j;
  }
  EXPECT_GT(drawn, 50);  // after the skeleton's warm-up, every frame has the user
}

TEST(MirrorPipeline, CuttingARealNtuStreamChangesNoEarlierFrame) {
  const auto file = test::shared_data() / "ntu_skeleton" / "S001C001P001R001A001.skeleton";
  ANATOMIRROR_REQUIRE_DATA(file);
  auto s = io::read_ntu_skeleton(file);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const auto whole = user_joints(*s, s->frames.size());
  core::BodyStream cut = *s;
  cut.frames.resize(s->frames.size() / 2);
  const auto part = user_joints(cut, cut.frames.size());
  int drawn = 0;
  for (std::size_t i = 0; i < part.size(); ++i) {
    ASSERT_EQ(whole[i].has_value(), part[i].has_value()) << "frame " << i;
    if (!part[i]) continue;
    ++drawn;
    for (int j = 0; j < core::kJointCount; ++j) EXPECT_EQ((*whole[i])[j], (*part[i])[j]) << "frame " << i;
  }
  EXPECT_GT(drawn, 0);
}

TEST(MirrorPipeline, WarmUpFramesSayWhyThereIsNoAnatomy) {
  const core::BodyStream s = scripted();
  auto source = io::body_stream_source(s);
  PipelineOptions o = tracking_only();
  auto p = MirrorPipeline::create(o, source->info());
  ASSERT_TRUE(p.ok());
  core::SensorFrame f;
  ASSERT_TRUE(*source->next(f));
  auto r = (*p)->process(f);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ((*r)->user_body, nullptr);
  EXPECT_EQ((*r)->why, NoAnatomy::WarmingUp);
  EXPECT_EQ(describe(NoAnatomy::WarmingUp), "warming up");
  // A frame with nobody in view.
  f.bodies.bodies.clear();
  f.bodies.timestamp_us += 33333;
  r = (*p)->process(f);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ((*r)->why, NoAnatomy::NoBody);
}

TEST(MirrorPipeline, BadOptionsAreRefused) {
  io::SourceInfo info;
  PipelineOptions o = tracking_only();
  o.opacity = 1.5;
  auto p = MirrorPipeline::create(o, info);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().message.find("opacity"), std::string::npos);
  o = tracking_only();
  o.scale = 0.01;
  p = MirrorPipeline::create(o, info);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().message.find("scale"), std::string::npos);
  anatomy::AnatomyModel empty;
  p = MirrorPipeline::create(tracking_only(), info, empty);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().message.find("no structures"), std::string::npos);
}

// ---- the user ----

/// A stream of `frames` frames at 30 Hz in which body `id` is the scripted motion's body
/// (shifted sideways by `dx_m`) during [from, to).
struct Appearance {
  std::uint64_t id;
  int from, to;
  double dx_m;
};
core::BodyStream scene(const std::vector<Appearance>& who, int frames) {
  const core::BodyStream s = scripted();
  core::BodyStream out;
  out.source = "scene";
  for (int i = 0; i < frames; ++i) {
    core::BodyFrame f;
    f.timestamp_us = static_cast<std::int64_t>(i) * 33333;
    for (const Appearance& a : who) {
      if (i < a.from || i >= a.to) continue;
      core::Body b = s.frames[static_cast<std::size_t>(i) % s.frames.size()].bodies.at(0);
      b.id = a.id;
      for (auto& j : b.joints) j.p_D.x() += a.dx_m;
      f.bodies.push_back(b);
    }
    out.frames.push_back(f);
  }
  return out;
}

std::vector<std::optional<std::uint64_t>> users_shown(const core::BodyStream& s) {
  auto source = io::body_stream_source(s);
  auto p = MirrorPipeline::create(tracking_only(), source->info());
  EXPECT_TRUE(p.ok());
  std::vector<std::optional<std::uint64_t>> out;
  core::SensorFrame f;
  while (*source->next(f)) {
    auto r = (*p)->process(f);
    EXPECT_TRUE(r.ok());
    out.push_back((*r)->user_body ? std::optional<std::uint64_t>((*r)->user_body->body.id) : std::nullopt);
  }
  return out;
}

TEST(MirrorPipeline, ASecondPersonWalkingThroughDoesNotTakeOver) {
  // The user (1) throughout; a second person (2) from frame 60 to 150, in front of the camera
  // longer than the user had been when they came.
  const auto shown = users_shown(scene({{1, 0, 240, 0.0}, {2, 60, 150, 0.8}}, 240));
  for (int i = 40; i < 240; ++i) {
    ASSERT_TRUE(shown[i].has_value()) << "frame " << i;
    EXPECT_EQ(*shown[i], 1u) << "frame " << i;
  }
}

TEST(MirrorPipeline, TheUserWhoWalksOutAndBackIsPickedUpAgain) {
  // The user (1) until frame 100; nobody for a second; the same person back under a new id (7).
  const auto shown = users_shown(scene({{1, 0, 100, 0.0}, {7, 130, 260, 0.0}}, 260));
  EXPECT_EQ(shown[90], std::optional<std::uint64_t>(1));
  for (int i = 100; i < 130; ++i) EXPECT_FALSE(shown[i].has_value()) << "frame " << i;
  // Back after the new id's skeleton warm-up (TrackerOptions::online_warmup_frames).
  const int back = 130 + track::TrackerOptions{}.online_warmup_frames + 5;
  for (int i = back; i < 260; ++i) {
    ASSERT_TRUE(shown[i].has_value()) << "frame " << i;
    EXPECT_EQ(*shown[i], 7u) << "frame " << i;
  }
}

TEST(UserSelector, KeepsATrackedUserAndOtherwiseTakesTheMostSeen) {
  track::Tracker tracker(track::TrackerOptions{});
  const core::BodyStream s = scene({{1, 0, 80, 0.0}, {2, 0, 80, 0.8}}, 80);
  UserSelector users;
  for (const auto& f : s.frames) users.update(tracker.update(f), tracker);
  ASSERT_TRUE(users.user().has_value());
  EXPECT_EQ(*users.user(), 1u);  // equal counts: the lower id
  // Body 1 lost: body 2 takes over; body 1 back: 2 stays (it is tracked).
  track::TrackedFrame only2;
  only2.bodies.push_back(track::TrackedBody{});
  only2.bodies.back().body.id = 2;
  EXPECT_EQ(users.update(only2, tracker), std::optional<std::uint64_t>(2));
  track::TrackedFrame both = only2;
  both.bodies.push_back(track::TrackedBody{});
  both.bodies.back().body.id = 1;
  EXPECT_EQ(users.update(both, tracker), std::optional<std::uint64_t>(2));
  // Nobody tracked: the user is kept (out of view).
  EXPECT_EQ(users.update(track::TrackedFrame{}, tracker), std::optional<std::uint64_t>(2));
}

// ---- the feed ----

/// A skeleton-only source that counts the threads it is read on and can fail at a frame.
class CountingSource : public io::FrameSource {
 public:
  CountingSource(core::BodyStream s, bool thread_bound, std::int64_t fail_at = -1)
      : inner_(io::body_stream_source(std::move(s))), fail_at_(fail_at) {
    info_ = inner_->info();
    info_.thread_bound = thread_bound;
  }
  const io::SourceInfo& info() const override { return info_; }
  Result<bool> next(core::SensorFrame& f) override {
    if (std::this_thread::get_id() != opener_) off_thread_ = true;
    if (read_ == fail_at_) return make_error("counting source: frame ", read_, ": broken");
    ++read_;
    return inner_->next(f);
  }
  Status rewind() override { return inner_->rewind(); }
  bool off_thread() const { return off_thread_; }

 private:
  std::unique_ptr<io::FrameSource> inner_;
  io::SourceInfo info_;
  std::int64_t fail_at_ = -1, read_ = 0;
  std::thread::id opener_ = std::this_thread::get_id();
  bool off_thread_ = false;
};

core::BodyStream steady(int frames) { return scene({{1, 0, frames, 0.0}}, frames); }

TEST(Feed, OfflineGivesEveryFrameInOrder) {
  CountingSource source(steady(40), false);
  auto feed = Feed::create(source, FeedOptions{});
  ASSERT_TRUE(feed.ok());
  core::SensorFrame f;
  std::int64_t expect = 0;
  while (true) {
    auto got = (*feed)->next(f);
    ASSERT_TRUE(got.ok());
    if (!*got) break;
    EXPECT_EQ(f.index, expect++);
    (*feed)->done();
  }
  EXPECT_EQ(expect, 40);
  EXPECT_EQ((*feed)->frames_dropped(), 0);
  EXPECT_EQ(summarise_latency((*feed)->latencies_ms()).frames, 40);
  EXPECT_FALSE(source.off_thread());
}

void slow_consumer_drops(bool thread_bound) {
  // 60 frames at 30 Hz played 4x fast (one every 8.3 ms), a pipeline taking 25 ms a frame:
  // about two of every three frames are dropped, those given out are the newest, in order.
  CountingSource source(steady(60), thread_bound);
  FeedOptions o;
  o.realtime = true;
  o.speed = 4;
  auto feed = Feed::create(source, o);
  ASSERT_TRUE(feed.ok());
  core::SensorFrame f;
  std::int64_t last = -1, given = 0;
  while (true) {
    auto got = (*feed)->next(f);
    ASSERT_TRUE(got.ok());
    if (!*got) break;
    EXPECT_GT(f.index, last);
    last = f.index;
    ++given;
    std::this_thread::sleep_for(25ms);
    (*feed)->done();
  }
  EXPECT_EQ((*feed)->frames_read(), 60);
  EXPECT_EQ((*feed)->frames_dropped() + given, 60);
  EXPECT_GT((*feed)->frames_dropped(), 25);
  EXPECT_LT(given, 35);
  // Never queued: each frame given is at most one frame period plus the pipeline's time old.
  const LatencySummary l = summarise_latency((*feed)->latencies_ms());
  EXPECT_LT(l.p50_ms, 25 + 8.4 + 15);
  EXPECT_EQ(source.off_thread(), !thread_bound);
}

TEST(Feed, RealTimeDropsWhatASlowPipelineCannotTake) { slow_consumer_drops(false); }
TEST(Feed, RealTimeOnTheOpeningThreadDropsToo) { slow_consumer_drops(true); }

TEST(Feed, ASourceThatFailsMidTakeKeepsTheFramesBefore) {
  for (bool realtime : {false, true}) {
    CountingSource source(steady(30), false, 12);
    FeedOptions o;
    o.realtime = realtime;
    o.speed = 16;
    auto feed = Feed::create(source, o);
    ASSERT_TRUE(feed.ok());
    core::SensorFrame f;
    int good = 0;
    Result<bool> got = true;
    while ((got = (*feed)->next(f)).ok() && *got) ++good;
    ASSERT_FALSE(got.ok()) << "realtime " << realtime;
    EXPECT_NE(got.error().message.find("frame 12: broken"), std::string::npos);
    if (!realtime) EXPECT_EQ(good, 12);
    EXPECT_GT(good, 0);
  }
}

TEST(Feed, MaxFramesAndBadOptions) {
  CountingSource source(steady(30), false);
  FeedOptions o;
  o.max_frames = 7;
  auto feed = Feed::create(source, o);
  ASSERT_TRUE(feed.ok());
  core::SensorFrame f;
  int n = 0;
  while (*(*feed)->next(f)) ++n;
  EXPECT_EQ(n, 7);
  o.speed = 0;
  EXPECT_FALSE(Feed::create(source, o).ok());
  o.speed = 1;
  o.max_frames = -1;
  EXPECT_FALSE(Feed::create(source, o).ok());
}

TEST(Feed, LatencyPercentilesAreNearestRank) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  const LatencySummary s = summarise_latency(v);
  EXPECT_EQ(s.frames, 100);
  EXPECT_DOUBLE_EQ(s.p50_ms, 50);
  EXPECT_DOUBLE_EQ(s.p95_ms, 95);
  EXPECT_DOUBLE_EQ(s.max_ms, 100);
  EXPECT_EQ(summarise_latency({}).frames, 0);
}

}  // namespace
}  // namespace anatomirror::pipeline
