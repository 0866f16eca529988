#include "anatomirror/calibrate/user_calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include "anatomirror/calibrate/limb_girth.hpp"

namespace anatomirror::calibrate {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

Result<UserCalibration> calibrate_user(io::FrameSource& source, const core::BodyStream& stream, std::uint64_t body_id,
                                       const UserCalibrationOptions& o, const StageProgress& progress) {
  auto report = [&](const std::string& stage, double f) {
    if (progress) progress(stage, f);
  };
  UserCalibration u;
  // ── §2.1: poses, bones, silhouette, body size ─────────────────────────────────────────
  auto cal = calibrate_body(source, stream, body_id, o.calibration, progress);
  if (!cal) return cal.error();
  u.calibration = std::move(*cal);
  Calibration& c = u.calibration;
  const BodySize& size = c.size;

  // ── the user's anatomy: the generic model around the calibrated skeleton and widths ────
  auto t0 = std::chrono::steady_clock::now();
  report("anatomy", 0);
  auto model = anatomy::generate_anatomy(size.body, o.generate, size.skeleton);
  if (!model) return make_error("building the user's anatomy: ", model.error().message);
  u.anatomy = std::move(*model);
  c.stage_s.emplace_back("anatomy", seconds_since(t0));
  // The limbs' thickness from the key points.
  for (int l = 0; l < kLimbCount; ++l) u.radius_before[l] = limb_radius(u.anatomy, static_cast<Limb>(l));
  u.limbs = fit_limbs(u.anatomy, size, o.calibration);
  for (int l = 0; l < kLimbCount; ++l) u.radius_after[l] = limb_radius(u.anatomy, static_cast<Limb>(l));
  u.radius_registered = u.radius_after;
  u.breadths_before = torso_breadths(u.anatomy);

  // ── §2.2: the skin registered to the key frame's point cloud and key points ────────────
  if (o.skin_registration) {
    t0 = std::chrono::steady_clock::now();
    report("skin registration", 0);
    const std::string where = source.info().source + ", frame " + std::to_string(c.key_frame) + ": ";
    auto target = skin_target(c.key_depth, c.key_body_index, c.key_slot, source.info().depth_camera, c.key_body,
                              c.key_sample.key_points);
    if (!target) return make_error(where, target.error().message);
    SkinRegistrationOptions ro;
    ro.shirt_allowance_m = o.calibration.shirt_allowance_m;
    ro.trousers_allowance_m = o.calibration.trousers_allowance_m;
    auto reg = register_skin(u.anatomy, *target, ro);
    if (!reg) return make_error(where, reg.error().message);
    u.registration = std::move(*reg);
    c.stage_s.emplace_back("skin_registration", seconds_since(t0));
    // ── §2.3: the inner anatomy follows the skin (a model of skin alone just takes it) ───
    t0 = std::chrono::steady_clock::now();
    const bool inner = std::any_of(u.anatomy.structures.begin(), u.anatomy.structures.end(),
                                   [](const anatomy::Structure& st) { return st.system != anatomy::System::Skin; });
    if (inner) {
      report("anatomy transfer", 0);
      auto tr = transfer_anatomy(u.anatomy, u.registration->skin_A);
      if (!tr) return make_error("the anatomy transfer: ", tr.error().message);
      u.transfer = *tr;
    } else if (Status st = apply_skin(u.anatomy, u.registration->skin_A); !st) {
      return st.error();
    }
    c.stage_s.emplace_back("anatomy_transfer", seconds_since(t0));
    for (int l = 0; l < kLimbCount; ++l) u.radius_registered[l] = limb_radius(u.anatomy, static_cast<Limb>(l));
  }
  u.breadths_after = torso_breadths(u.anatomy);

  // ── rules R04–R05 of §2.3 on the result: bone heads connected, no bone through another ─
  t0 = std::chrono::steady_clock::now();
  u.check = check_bones(u.anatomy);
  c.stage_s.emplace_back("bone_check", seconds_since(t0));
  return u;
}

// ── the session ─────────────────────────────────────────────────────────────────────────

namespace {

/// The images of one frame the calibration may read (depth and body index).
struct FrameImages {
  core::DepthImage16 depth;
  core::BodyIndexImage body_index;
  std::uint8_t slot = core::BodyIndexImage::kNoBody;
};

/// The frames collected, played back as a source: the user's body in every frame, the images
/// where they were kept (empty elsewhere: calibrate_body reads them only in the T-pose).
class CollectedSource : public io::FrameSource {
 public:
  CollectedSource(const io::SourceInfo& info, const core::BodyStream& stream,
                  const std::map<std::size_t, FrameImages>& images)
      : info_(info), stream_(stream), images_(images) {
    info_.frame_count = static_cast<std::int64_t>(stream.frames.size());
    info_.has_colour = false;
    info_.live = false;
    info_.thread_bound = false;
  }
  const io::SourceInfo& info() const override { return info_; }
  Result<bool> next(core::SensorFrame& f) override {
    if (next_ >= stream_.frames.size()) return false;
    f.index = static_cast<std::int64_t>(next_);
    f.bodies = stream_.frames[next_];
    f.colour = core::ColourImage{};
    f.body_slot.clear();
    const auto it = images_.find(next_);
    if (it != images_.end()) {
      f.depth = it->second.depth;
      f.body_index = it->second.body_index;
      f.body_slot.assign(f.bodies.bodies.size(), it->second.slot);
    } else {
      f.depth = core::DepthImage16{};
      f.body_index = core::BodyIndexImage{};
    }
    ++next_;
    return true;
  }
  Status rewind() override {
    next_ = 0;
    return {};
  }
  std::optional<core::BodyStream> body_stream() const override { return stream_; }

 private:
  io::SourceInfo info_;
  const core::BodyStream& stream_;
  const std::map<std::size_t, FrameImages>& images_;
  std::size_t next_ = 0;
};

/// Frames whose pose is not final yet: the stillness test looks at a few neighbours, and a
/// frame counts as held only once its hold has lasted PoseOptions::min_hold_s. Their images
/// are kept until they are older than the hold plus the neighbours (at 30 Hz, generously).
std::size_t unsettled_frames(const PoseOptions& o) { return static_cast<std::size_t>(std::ceil(o.min_hold_s * 30.0 * 1.5)) + 8; }

}  // namespace

struct SessionCalibrator::Impl {
  UserCalibrationOptions options;
  std::optional<std::uint64_t> user;
  core::BodyStream stream;  // the user's body only, every frame it was in
  std::map<std::size_t, FrameImages> images;
  PoseGuide guide;

  void reset(std::uint64_t id) {
    user = id;
    stream = core::BodyStream{};
    stream.source = "the live session";
    images.clear();
    guide = PoseGuide{};
  }

  void update_guide() {
    const PoseDetection d = detect_poses(stream, *user, options.calibration.poses);
    guide.needed_s = d.min_hold_s;
    guide.next.reset();
    guide.held_s = 0;
    for (int p = 0; p < kCalibrationPoseCount; ++p) {
      guide.done[p] = d.found(static_cast<CalibrationPose>(p));
      if (!guide.done[p] && !guide.next) {
        guide.next = static_cast<CalibrationPose>(p);
        guide.held_s = d.longest_s[p];
      }
    }
    guide.missing = d.problems();
    guide.frames = static_cast<std::int64_t>(stream.frames.size());
    // Only the T-pose's images are read (the silhouette and the key frame): the rest go once
    // their pose is settled.
    const std::size_t n = stream.frames.size();
    for (auto it = images.begin(); it != images.end();) {
      const bool settled = it->first + unsettled_frames(options.calibration.poses) < n;
      const bool tpose = it->first < d.pose_of_frame.size() &&
                         d.pose_of_frame[it->first] == static_cast<int>(CalibrationPose::TPose);
      it = settled && !tpose ? images.erase(it) : std::next(it);
    }
  }
};

SessionCalibrator::SessionCalibrator(const UserCalibrationOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
}
SessionCalibrator::~SessionCalibrator() = default;

const PoseGuide& SessionCalibrator::add(const core::SensorFrame& frame, std::optional<std::uint64_t> user) {
  Impl& m = *impl_;
  if (!user) return m.guide;
  const core::Body* body = nullptr;
  std::uint8_t slot = core::BodyIndexImage::kNoBody;
  for (std::size_t b = 0; b < frame.bodies.bodies.size(); ++b) {
    if (frame.bodies.bodies[b].id != *user) continue;
    body = &frame.bodies.bodies[b];
    if (b < frame.body_slot.size()) slot = frame.body_slot[b];
  }
  if (body == nullptr) return m.guide;
  if (m.user != user) m.reset(*user);
  core::BodyFrame bf;
  bf.timestamp_us = frame.bodies.timestamp_us;
  bf.bodies.push_back(*body);
  const std::size_t i = m.stream.frames.size();
  m.stream.frames.push_back(std::move(bf));
  if (!frame.depth.empty() && !frame.body_index.empty()) m.images[i] = FrameImages{frame.depth, frame.body_index, slot};
  m.update_guide();
  return m.guide;
}

const PoseGuide& SessionCalibrator::guide() const { return impl_->guide; }
std::size_t SessionCalibrator::frames_with_images() const { return impl_->images.size(); }

Result<UserCalibration> SessionCalibrator::calibrate(const io::SourceInfo& info, const StageProgress& progress) const {
  const Impl& m = *impl_;
  if (!m.user || m.stream.frames.empty()) return make_error(info.source, ": no user seen yet to calibrate");
  CollectedSource source(info, m.stream, m.images);
  return calibrate_user(source, m.stream, *m.user, m.options, progress);
}

}  // namespace anatomirror::calibrate
