// Frames from OSC events: the grouping rule of include/anatomirror/io/osc.hpp. Pure (no clock,
// no socket): arrival times come from the caller, so tests drive it message by message.

#include <algorithm>
#include <bit>
#include <string>

#include "anatomirror/io/osc.hpp"

namespace anatomirror::io {
namespace {

// OSCeleton-KinectSDK2 sends 20 joints a body; OpenNI's OSCeleton 15 in a bundle (closed at its end).
constexpr int kOsceletonJoints = 20;
// A compact frame number this far behind the last one, or a timestamp 1 s behind, is a new sender.
constexpr std::int64_t kRestartFrames = 30;
constexpr std::int64_t kRestartUs = 1'000'000;
constexpr std::size_t kMaxIdsRemembered = 4096;

bool has_id(const core::BodyFrame& f, std::uint64_t id) {
  return std::any_of(f.bodies.begin(), f.bodies.end(), [id](const core::Body& b) { return b.id == id; });
}

}  // namespace

std::string OscStats::summary() const {
  std::string s = std::to_string(datagrams) + " datagrams, " + std::to_string(messages) + " messages, " +
                  std::to_string(frames) + " frames";
  std::string dropped;
  auto add = [&](std::int64_t n, const char* what) {
    if (n == 0) return;
    dropped += (dropped.empty() ? "" : ", ") + std::to_string(n) + " " + what;
  };
  add(oversized, "oversized");
  add(malformed, "malformed");
  add(unknown_address, "unknown address");
  add(invalid, "invalid");
  add(out_of_order, "out of order");
  add(flood, "over the rate limit");
  add(too_many_bodies, "of a seventh body");
  add(queue_full, "frames behind a slow reader");
  s += dropped.empty() ? "; none dropped" : "; dropped: " + dropped;
  if (incomplete_bodies) s += "; " + std::to_string(incomplete_bodies) + " body frames with joints missing";
  if (sender_restarts) s += "; " + std::to_string(sender_restarts) + " sender restarts";
  s += "; " + std::to_string(body_ids) + " body ids";
  return s;
}

void OscAssembler::note_id(std::uint64_t id, OscStats& stats) {
  if (std::find(seen_ids_.begin(), seen_ids_.end(), id) != seen_ids_.end()) return;
  ++stats.body_ids;
  if (seen_ids_.size() < kMaxIdsRemembered) seen_ids_.push_back(id);
}

void OscAssembler::add(const OscEvent& event, std::int64_t now_us, bool in_bundle, OscStats& stats) {
  if (const auto* body = std::get_if<OscBodyEvent>(&event)) {
    add_compact(*body, now_us, stats);
    return;
  }
  const auto* e = std::get_if<OscJointEvent>(&event);
  if (e == nullptr) return;  // cameras are the receiver's; ignored events carry nothing
  last_activity_us_ = now_us;
  auto it = std::find_if(pending_.begin(), pending_.end(), [&](const auto& p) { return p.first == e->body_id; });
  const std::uint32_t bit = 1u << core::index(e->joint);
  if (it != pending_.end() && (it->second.have & bit) != 0) {
    // The joint again: the body's next frame has begun.
    close_body(static_cast<std::size_t>(it - pending_.begin()), stats);
    it = pending_.end();
  }
  if (it == pending_.end()) {
    if (pending_.size() >= static_cast<std::size_t>(kOscMaxBodies)) {
      ++stats.too_many_bodies;
      return;
    }
    Pending p;
    p.body.id = e->body_id;
    p.expected = e->schema == OscSchema::OSCeleton ? kOsceletonJoints : core::kJointCount;
    p.first_us = now_us;
    pending_.emplace_back(e->body_id, p);
    it = pending_.end() - 1;
    note_id(e->body_id, stats);
  }
  Pending& p = it->second;
  core::Joint& j = p.body[e->joint];
  j.p_D = e->p_D;
  j.state = e->state;
  p.have |= bit;
  p.last_us = now_us;
  p.in_bundle = p.in_bundle || in_bundle;
  if (std::popcount(p.have) >= p.expected) close_body(static_cast<std::size_t>(it - pending_.begin()), stats);
}

void OscAssembler::close_body(std::size_t k, OscStats& stats) {
  Pending p = std::move(pending_[k].second);
  pending_.erase(pending_.begin() + static_cast<std::ptrdiff_t>(k));
  if (p.expected == core::kJointCount && std::popcount(p.have) < core::kJointCount) ++stats.incomplete_bodies;
  add_to_frame(p.body, p.first_us, p.last_us, stats);
}

void OscAssembler::add_to_frame(const core::Body& body, std::int64_t first_us, std::int64_t now_us, OscStats& stats) {
  // A body already in the frame, or one that began a gap after it: the next frame.
  if (frame_open_ && (compact_open_ || has_id(frame_, body.id) || first_us - frame_.timestamp_us > gap_us_)) {
    close_frame(stats);
  }
  if (!frame_open_) {
    frame_open_ = true;
    frame_.bodies.clear();
    frame_.timestamp_us = first_us;
  }
  frame_.timestamp_us = std::min(frame_.timestamp_us, first_us);
  frame_.bodies.push_back(body);
  last_activity_us_ = std::max(last_activity_us_, now_us);
  // Every body of the last frame has come again: nothing more is due for this one. (Before any
  // frame nothing is known: the gap closes the first.)
  const bool all_back = !last_ids_.empty() && std::all_of(last_ids_.begin(), last_ids_.end(),
                                                          [&](std::uint64_t id) { return has_id(frame_, id); });
  if (all_back || frame_.bodies.size() >= static_cast<std::size_t>(kOscMaxBodies)) close_frame(stats);
}

void OscAssembler::close_frame(OscStats& stats) {
  if (!frame_open_) return;
  frame_open_ = false;
  compact_open_ = false;
  // A frame's time never goes back, whatever the senders' clocks did.
  if (last_out_us_ && frame_.timestamp_us <= *last_out_us_) frame_.timestamp_us = *last_out_us_ + 1;
  last_out_us_ = frame_.timestamp_us;
  last_ids_.clear();
  for (const core::Body& b : frame_.bodies) last_ids_.push_back(b.id);
  ready_.push_back(std::move(frame_));
  frame_ = {};
  ++stats.frames;
}

void OscAssembler::add_compact(const OscBodyEvent& e, std::int64_t now_us, OscStats& stats) {
  if (compact_frame_) {
    const std::int64_t back = *compact_frame_ - e.frame_number;
    const std::int64_t back_us = compact_raw_us_ - e.timestamp_us;
    const bool restart = back > kRestartFrames || back_us > kRestartUs;
    if (restart) {
      ++stats.sender_restarts;
      close_frame(stats);
      // The new sender's clock continues the timeline from the last frame, by the arrival gap.
      const std::int64_t last = last_out_us_.value_or(0);
      time_offset_us_ = last + std::max<std::int64_t>(now_us - compact_arrival_us_, 1) - e.timestamp_us;
    } else if (back > 0 || (back == 0 && (!compact_open_ || (e.body && has_id(frame_, e.body->id))))) {
      ++stats.out_of_order;  // older than, or a repeat of, what was already taken
      return;
    }
  }
  if (compact_open_ && compact_frame_ && e.frame_number != *compact_frame_) close_frame(stats);
  if (frame_open_ && !compact_open_) close_frame(stats);  // a per-joint frame in progress
  if (e.body) note_id(e.body->id, stats);
  compact_frame_ = e.frame_number;
  compact_raw_us_ = e.timestamp_us;
  compact_arrival_us_ = now_us;
  last_activity_us_ = now_us;
  if (!frame_open_) {
    frame_open_ = true;
    compact_open_ = true;
    compact_expected_ = e.bodies_in_frame;
    frame_.bodies.clear();
    frame_.timestamp_us = e.timestamp_us + time_offset_us_;
  }
  if (e.body) {
    if (frame_.bodies.size() >= static_cast<std::size_t>(kOscMaxBodies)) {
      ++stats.too_many_bodies;
      return;
    }
    frame_.bodies.push_back(*e.body);
  }
  if (static_cast<int>(frame_.bodies.size()) >= compact_expected_) close_frame(stats);
}

void OscAssembler::end_bundle(std::int64_t /*now_us*/, OscStats& stats) {
  for (std::size_t k = pending_.size(); k-- > 0;) {
    if (pending_[k].second.in_bundle) close_body(k, stats);
  }
}

void OscAssembler::poll(std::int64_t now_us, OscStats& stats) {
  for (std::size_t k = pending_.size(); k-- > 0;) {
    if (now_us - pending_[k].second.last_us >= gap_us_) close_body(k, stats);
  }
  if (frame_open_ && pending_.empty() && now_us - last_activity_us_ >= gap_us_) close_frame(stats);
}

void OscAssembler::flush(OscStats& stats) {
  while (!pending_.empty()) close_body(pending_.size() - 1, stats);
  close_frame(stats);
}

std::optional<std::int64_t> OscAssembler::next_deadline_us() const {
  std::optional<std::int64_t> d;
  for (const auto& [id, p] : pending_) d = std::min(d.value_or(p.last_us + gap_us_), p.last_us + gap_us_);
  if (frame_open_) d = std::min(d.value_or(last_activity_us_ + gap_us_), last_activity_us_ + gap_us_);
  return d;
}

}  // namespace anatomirror::io
