/// \file
/// Virtual-Kinect sessions: planning, writing and live playback (kinect/session.hpp).

#include "anatomirror/kinect/session.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/io/json_limits.hpp"
#include "anatomirror/io/mkv_writer.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "kinect/random.hpp"

namespace anatomirror::kinect {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using core::JointId;

/// Kinect v2 tracking ids are large 64-bit numbers; keep that look.
constexpr std::uint64_t kBodyIdBase = 72057594037927936ULL;

std::string frame_file(const char* dir, std::int64_t index, const char* ext) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s/%06lld.%s", dir, static_cast<long long>(index), ext);
  return buf;
}

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

/// Whole-session noise seeds, separated from the subject's.
std::uint64_t derived_seed(std::uint64_t seed, std::uint64_t stream) {
  return detail::splitmix64(seed ^ detail::splitmix64(stream));
}

}  // namespace

std::string bone_name(const core::Bone& bone) {
  return std::string(core::joint_name(bone.parent)) + "-" + std::string(core::joint_name(bone.child));
}

Status SessionOptions::validate() const {
  if (Status s = subject.validate(); !s) return s;
  if (!(std::isfinite(distance_m) && distance_m >= 1.0 && distance_m <= 4.0)) {
    return make_error("distance ", distance_m, " m: the virtual Kinect tracks between 1 and 4 m");
  }
  if (!(std::isfinite(speed) && speed >= 0.25 && speed <= 4.0)) {
    return make_error("speed ", speed, ": violated constraint 0.25 <= speed <= 4");
  }
  if (latency_frames < 0 || latency_frames > 30) {
    return make_error("latency_frames ", latency_frames, ": violated constraint 0 <= latency_frames <= 30");
  }
  if (Status s = skeleton_noise.validate(); !s) return s;
  return sensor.validate();
}

Result<Session> plan_session(const SessionOptions& options_in) {
  if (Status s = options_in.validate(); !s) return s.error();
  Session session;
  session.options = options_in;
  SessionOptions& o = session.options;
  if (o.motions.empty()) {
    auto m = synth::parse_motions(kDefaultMotions);
    if (!m) return m.error();
    o.motions = m.value();
  }
  o.subject.seed = o.seed;
  const std::uint64_t noise = o.noise_seed.value_or(o.seed);
  o.skeleton_noise.seed = derived_seed(noise, 0x5e1e);
  o.skeleton_noise.inferred_in_truth_are_hidden = true;
  o.sensor.seed = derived_seed(noise, 0xdee7);

  auto subject = make_subject(o.subject);
  if (!subject) return subject.error();
  session.subject = std::move(subject.value());
  const anatomy::AnatomyModel& A = session.subject.anatomy;

  synth::MotionOptions mo;
  mo.fps = 30.0;
  mo.distance_m = o.distance_m;
  mo.sensor_height_m = o.sensor.sensor_height_m;
  mo.root_height_m = A.joints_A[core::index(JointId::SpineBase)].y();
  mo.ankle_height_m =
      0.5 * (A.joints_A[core::index(JointId::AnkleLeft)].y() + A.joints_A[core::index(JointId::AnkleRight)].y());
  mo.speed = o.speed;
  auto poses = synth::make_session(o.motions, A.skeleton, mo);
  if (!poses) return poses.error();
  session.poses = std::move(poses.value());
  const std::size_t n = session.poses.poses.size();
  if (n == 0) return make_error("the motion list produced no frames");

  // Truth, and which joints the body hides (a depth-only render per frame).
  SensorOptions depth_only = o.sensor;
  depth_only.colour = false;
  auto sensor = VirtualKinect::create(session.subject, depth_only);
  if (!sensor) return sensor.error();
  FrameTruth truth;
  const std::uint64_t id = kBodyIdBase + o.seed % 100000;
  session.truth.source = "virtual Kinect, seed " + std::to_string(o.seed);
  session.truth.nominal_fps = mo.fps;
  session.truth.frames.resize(n);
  session.hidden.resize(n);
  core::BodyStream observed_truth;  // the truth with hidden joints Inferred: the noise's input
  observed_truth.nominal_fps = mo.fps;
  observed_truth.frames.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (Status s = sensor.value().truth_only(session.poses.poses[k], truth); !s) {
      return make_error("frame ", k, ": ", s.error().message);
    }
    core::BodyFrame& f = session.truth.frames[k];
    f.timestamp_us = std::llround(static_cast<double>(k) * 1e6 / mo.fps);
    core::Body b;
    b.id = id;
    for (int j = 0; j < core::kJointCount; ++j) {
      b.joints[j].p_D = truth.p_D[j];
      b.joints[j].q_DJ = session.poses.poses[k].q_world[j];
      b.joints[j].state = core::TrackingState::Tracked;
    }
    f.bodies = {b};
    session.hidden[k] = truth.hidden;
    for (int j = 0; j < core::kJointCount; ++j) {
      if (truth.hidden[j]) b.joints[j].state = core::TrackingState::Inferred;
    }
    observed_truth.frames[k].timestamp_us = f.timestamp_us;
    observed_truth.frames[k].bodies = {b};
  }
  const core::BodyStream noisy = synth::add_kinect_noise(observed_truth, o.skeleton_noise, &session.noise_log);
  // The SDK reports positions; its orientations are not simulated (identity, as NTU leaves).
  session.measured.source = session.truth.source + " (Kinect v2 SDK skeleton)";
  session.measured.nominal_fps = mo.fps;
  session.measured.frames.resize(n);
  const auto L = static_cast<std::size_t>(o.latency_frames);
  for (std::size_t k = 0; k < n; ++k) {
    core::BodyFrame& f = session.measured.frames[k];
    f.timestamp_us = session.truth.frames[k].timestamp_us;
    if (k < L) continue;  // the body is not reported yet
    f.bodies = noisy.frames[k - L].bodies;
    for (core::Body& b : f.bodies) {
      for (core::Joint& j : b.joints) j.q_DJ = Eigen::Quaterniond::Identity();
    }
  }
  return session;
}

namespace {
/// The ShoulderLeft–ShoulderRight and HipLeft–HipRight distances of the rest joints (m).
double joint_distance(const anatomy::AnatomyModel& A, JointId a, JointId b) {
  return (A.joints_A[core::index(a)] - A.joints_A[core::index(b)]).norm();
}
}  // namespace

std::string ground_truth_json(const Session& session, const std::vector<TrueAnatomyEta>* true_anatomy_eta) {
  const Subject& s = session.subject;
  const anatomy::AnatomyModel& A = s.anatomy;
  json j;
  j["format"] = "anatomirror-ground-truth";
  j["version"] = 1;
  j["seed"] = session.options.seed;
  if (session.options.noise_seed) j["noise_seed"] = *session.options.noise_seed;
  j["body_id"] = std::to_string(kBodyIdBase + session.options.seed % 100000);
  j["stature_m"] = A.stature_m;
  json lengths = json::object();
  for (const core::Bone& bone : core::bones()) lengths[bone_name(bone)] = A.skeleton.length_m[core::index(bone.child)];
  j["bone_lengths"] = lengths;
  j["shoulder_width_m"] = joint_distance(A, JointId::ShoulderLeft, JointId::ShoulderRight);
  j["hip_width_m"] = joint_distance(A, JointId::HipLeft, JointId::HipRight);
  json subject;
  subject["sex"] = std::string(anatomy::name(s.body.sex));
  subject["stature_m"] = A.stature_m;
  subject["mass_kg"] = s.mass_kg;
  subject["bmi"] = s.bmi;
  subject["clothing"] = std::string(name(s.clothing));
  subject["generator"] = {{"stature_m", s.body.stature_m}, {"shoulder_width", s.body.shoulder_width},
                          {"hip_width", s.body.hip_width}, {"girth", s.body.girth},
                          {"muscle_bulk", s.body.muscle_bulk}};
  json scale = json::object(), tissue = json::object();
  for (int k = 0; k < core::kJointCount; ++k) {
    const std::string nm(core::joint_name(core::joint_at(k)));
    if (k > 0) scale[nm] = s.bone_scale[k];
    tissue[nm] = s.tissue_offset_m[k];
  }
  subject["bone_scale_by_child_joint"] = scale;
  subject["tissue_offset_m_by_segment"] = tissue;
  json garments = json::array();
  for (const Garment& g : s.garments) {
    garments.push_back({{"name", g.name}, {"thickness_m", g.thickness_m},
                        {"colour", {g.colour[0], g.colour[1], g.colour[2]}}});
  }
  subject["garments"] = garments;
  j["subject"] = subject;
  json joints_A = json::object();
  for (int k = 0; k < core::kJointCount; ++k) joints_A[std::string(core::joint_name(core::joint_at(k)))] = vec(A.joints_A[k]);
  j["rest_joints_A"] = joints_A;
  json motions = json::array();
  for (const synth::MotionSpec& m : session.options.motions) {
    motions.push_back(m.kind == synth::MotionKind::Bvh ? "bvh:" + m.bvh.string() : synth::motion_name(m.kind));
  }
  j["motions"] = motions;
  const SessionOptions& o = session.options;
  j["sensor"] = {{"latency_frames", o.latency_frames},
                 {"depth_noise_scale", o.sensor.depth_noise_scale},
                 {"depth_sigma_mm", "0.8 + 0.25 * z_m^2"},
                 {"flying_pixel_rate", o.sensor.flying_pixel_rate},
                 {"hole_rate", o.sensor.hole_rate},
                 {"edge_jitter_rate", o.sensor.edge_jitter_rate},
                 {"wall_distance_m", o.sensor.wall_distance_m},
                 {"sensor_height_m", o.sensor.sensor_height_m},
                 {"colour_camera_t_KD_m", vec(o.sensor.colour_camera.t_KD)}};
  int injected_swaps = 0;
  const auto& sw = session.noise_log.swapped;
  for (std::size_t k = 0; k < sw.size(); ++k) injected_swaps += sw[k] && (k == 0 || !sw[k - 1]);
  j["skeleton_noise"] = {{"offset_scale", o.skeleton_noise.offset_scale},
                         {"jitter_scale", o.skeleton_noise.jitter_scale},
                         {"outlier_rate", o.skeleton_noise.outlier_rate},
                         {"inferred_burst_rate", o.skeleton_noise.inferred_burst_rate},
                         {"swap_rate", o.skeleton_noise.swap_rate},
                         {"outliers_injected", session.noise_log.outliers},
                         {"inferred_injected", session.noise_log.inferred},
                         {"swaps_injected", injected_swaps}};
  j["silhouettes"] = "truth/silhouette/%06d.png";
  j["anatomy"] = "truth/subject.glb";
  json frames = json::array();
  for (std::size_t k = 0; k < session.truth.frames.size(); ++k) {
    const core::Body& b = session.truth.frames[k].bodies.front();
    json joints = json::array(), hidden = json::array();
    for (int q = 0; q < core::kJointCount; ++q) {
      joints.push_back(vec(b.joints[q].p_D));
      if (session.hidden[k][q]) hidden.push_back(std::string(core::joint_name(core::joint_at(q))));
    }
    const bool swapped = k >= static_cast<std::size_t>(o.latency_frames) &&
                         session.noise_log.swapped[k - static_cast<std::size_t>(o.latency_frames)];
    json fr = {{"index", k},
               {"timestamp_us", session.truth.frames[k].timestamp_us},
               {"motion", session.poses.motion[k]},
               {"held", static_cast<bool>(session.poses.held[k])},
               {"joints_m", joints},
               {"hidden", hidden},
               {"skeleton_swapped", swapped}};
    if (true_anatomy_eta != nullptr && k < true_anatomy_eta->size() && (*true_anatomy_eta)[k].measured()) {
      const TrueAnatomyEta& e = (*true_anatomy_eta)[k];
      auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
      json regions = json::array();
      for (double v : e.region) regions.push_back(number(v));
      fr["true_anatomy_eta"] = {{"body_index", number(e.body_index)}, {"silhouette", number(e.silhouette)},
                                {"regions", regions}};
    }
    frames.push_back(std::move(fr));
  }
  j["frames"] = frames;
  return j.dump(1);
}

namespace {
// A JSON value for a message: scalars as written, arrays and objects by type (dump() recurses,
// and a hostile file can nest deeply).
std::string scalar_text(const json& v) { return v.is_structured() ? std::string(v.type_name()) : v.dump(); }
}  // namespace

Result<GroundTruth> read_ground_truth(const fs::path& file) {
  std::FILE* f = std::fopen(file.string().c_str(), "rb");
  if (!f) return make_error(file.string(), ": cannot open");
  std::string text;
  char buf[65536];
  for (std::size_t got; (got = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, got);
  std::fclose(f);
  if (Status s = io::check_json_depth(text, file.string()); !s) return s.error();
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    return make_error(file.string(), ": invalid JSON: ", e.what());
  }
  const std::string where = file.string() + ": ";
  try {
    if (j.value("format", std::string()) != "anatomirror-ground-truth") {
      return make_error(where, "format is not \"anatomirror-ground-truth\"");
    }
    // nlohmann's get<integer>() of a JSON float is a bare cast, undefined behaviour out of range
    // (e.g. "timestamp_us": 1e300, found by fuzz/ground_truth_fuzz): integers must be integers.
    const json& version = j.at("version");
    if (!version.is_number_integer() || version.get<std::int64_t>() != 1) {
      return make_error(where, "version ", scalar_text(version), " (expected 1)");
    }
    GroundTruth gt;
    const json& seed = j.at("seed");
    if (!seed.is_number_unsigned()) return make_error(where, "seed ", scalar_text(seed), " (expected an unsigned integer)");
    gt.seed = seed.get<std::uint64_t>();
    gt.stature_m = j.at("stature_m").get<double>();
    gt.shoulder_width_m = j.at("shoulder_width_m").get<double>();
    gt.hip_width_m = j.at("hip_width_m").get<double>();
    const json& bl = j.at("bone_lengths");
    for (const core::Bone& bone : core::bones()) {
      const std::string key = bone_name(bone);
      if (!bl.contains(key)) return make_error(where, "bone_lengths has no \"", key, "\"");
      const double v = bl.at(key).get<double>();
      if (!(std::isfinite(v) && v > 0)) return make_error(where, "bone_lengths.", key, " = ", v, " (expected > 0)");
      gt.bone_length_m[core::index(bone.child)] = v;
    }
    const std::string id_text = j.at("body_id").get<std::string>();
    std::uint64_t id = 0;
    const auto [p, ec] = std::from_chars(id_text.data(), id_text.data() + id_text.size(), id);
    if (ec != std::errc{} || p != id_text.data() + id_text.size()) return make_error(where, "body_id '", id_text, "'");
    gt.joints.source = file.string() + " (ground truth)";
    gt.joints.nominal_fps = 30.0;
    std::int64_t last_t = 0;
    for (const json& fr : j.at("frames")) {
      const std::size_t k = gt.joints.frames.size();
      core::BodyFrame frame;
      const json& t = fr.at("timestamp_us");
      if (!t.is_number_integer()) return make_error(where, "frame ", k, ": timestamp_us ", scalar_text(t), " (expected an integer, us)");
      frame.timestamp_us = t.get<std::int64_t>();
      if (k > 0 && frame.timestamp_us <= last_t) return make_error(where, "frame ", k, ": timestamp does not increase");
      last_t = frame.timestamp_us;
      const json& joints = fr.at("joints_m");
      if (!joints.is_array() || joints.size() != core::kJointCount) {
        return make_error(where, "frame ", k, ": joints_m must hold 25 positions");
      }
      core::Body b;
      b.id = id;
      for (int q = 0; q < core::kJointCount; ++q) {
        const json& p3 = joints[static_cast<std::size_t>(q)];
        if (!p3.is_array() || p3.size() != 3) return make_error(where, "frame ", k, ": joint ", q, " is not [x, y, z]");
        for (int c = 0; c < 3; ++c) {
          const double v = p3[static_cast<std::size_t>(c)].get<double>();
          if (!std::isfinite(v)) return make_error(where, "frame ", k, ": joint ", q, " is not finite");
          b.joints[q].p_D[c] = v;
        }
        b.joints[q].state = core::TrackingState::Tracked;
      }
      frame.bodies.push_back(b);
      gt.joints.frames.push_back(std::move(frame));
      gt.motion.push_back(fr.value("motion", std::string()));
      gt.held.push_back(fr.value("held", false));
      TrueAnatomyEta e;
      if (const auto it = fr.find("true_anatomy_eta"); it != fr.end()) {
        const json& te = *it;
        if (!te.is_object()) return make_error(where, "frame ", k, ": true_anatomy_eta is ", te.type_name(), " (expected an object)");
        // A fraction in [0, 1], or null where nothing was drawn.
        auto fraction = [&](const json& v, const std::string& key, double& out) -> Status {
          if (v.is_null()) return {};
          if (!v.is_number() || !(v.get<double>() >= 0.0 && v.get<double>() <= 1.0)) {
            return make_error(where, "frame ", k, ": true_anatomy_eta.", key, " = ", scalar_text(v), " (expected a fraction in [0, 1])");
          }
          out = v.get<double>();
          return {};
        };
        for (const auto& [key, value] : {std::pair{"body_index", &e.body_index}, std::pair{"silhouette", &e.silhouette}}) {
          if (!te.contains(key)) return make_error(where, "frame ", k, ": true_anatomy_eta has no \"", key, "\"");
          if (Status s = fraction(te.at(key), key, *value); !s) return s.error();
        }
        const json& regions = te.value("regions", json::array());
        if (!regions.is_array() || regions.size() != static_cast<std::size_t>(anatomy::kRegionCount)) {
          return make_error(where, "frame ", k, ": true_anatomy_eta.regions must hold ", anatomy::kRegionCount, " values");
        }
        for (int r = 0; r < anatomy::kRegionCount; ++r) {
          if (Status s = fraction(regions[static_cast<std::size_t>(r)], "regions[" + std::to_string(r) + "]", e.region[r]); !s) {
            return s.error();
          }
        }
      }
      gt.true_anatomy_eta.push_back(e);
    }
    return gt;
  } catch (const json::exception& e) {
    return make_error(where, e.what());
  }
}

namespace {

// Where write_session's frames go: a recording folder, or an Azure Kinect recording.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual Status write(const core::SensorFrame& frame) = 0;
  virtual const fs::path& partial_folder() const = 0;
  virtual Status finish() = 0;
  /// The true silhouette as it goes beside the recording (on the recording's depth grid).
  virtual const core::BodyIndexImage& silhouette(const core::BodyIndexImage& s) { return s; }
};

class NativeSink final : public FrameSink {
 public:
  explicit NativeSink(io::RecordingWriter writer) : writer_(std::move(writer)) {}
  Status write(const core::SensorFrame& frame) override { return writer_.write(frame); }
  const fs::path& partial_folder() const override { return writer_.partial_folder(); }
  Status finish() override { return writer_.finish(); }

 private:
  io::RecordingWriter writer_;
};

// DIR.partial/recording.mkv and body_tracking.json, renamed to DIR by finish().
class K4aSink final : public FrameSink {
 public:
  static Result<std::unique_ptr<K4aSink>> open(const fs::path& folder, const Session& session, int jpeg_quality) {
    const core::CameraModel& depth = session.options.sensor.depth_camera;
    const core::CameraModel& colour = session.options.sensor.colour_camera;
    const auto padding = io::k4a_depth_padding(depth.width, depth.height);
    if (!padding) {
      return make_error(folder.string(), ": the depth camera's ", depth.width, " x ", depth.height,
                        " px fit no Azure Kinect depth mode (at most 1024 x 1024)");
    }
    const auto resolution = io::k4a_colour_resolution_of(colour.width, colour.height);
    if (!resolution) {
      return make_error(folder.string(), ": the colour camera's ", colour.width, " x ", colour.height,
                        " px are no Azure Kinect colour resolution");
    }
    Result<std::string> calibration =
        io::k4a_calibration_json(io::padded_camera(depth, *padding), padding->mode, colour, *resolution);
    if (!calibration) return make_error(folder.string(), ": ", calibration.error().message);
    auto sink = std::unique_ptr<K4aSink>(new K4aSink());
    sink->folder_ = folder;
    sink->partial_ = folder.string() + ".partial";
    sink->padding_ = *padding;
    std::error_code ec;
    fs::remove_all(sink->partial_, ec);
    fs::create_directories(sink->partial_, ec);
    if (ec) return make_error(sink->partial_.string(), ": cannot create: ", ec.message());
    io::MkvWriterOptions mo;
    mo.depth_mode = padding->mode;
    mo.colour = *resolution;
    mo.jpeg_quality = jpeg_quality;
    mo.fps = session.truth.nominal_fps;
    mo.calibration_json = std::move(*calibration);
    Result<io::MkvWriter> mkv = io::MkvWriter::open(sink->partial_ / "recording.mkv", mo);
    if (!mkv) return mkv.error();
    sink->mkv_.emplace(std::move(*mkv));
    sink->bodies_.source = session.truth.source + " (Azure Kinect body tracking, written by anatomirror synth)";
    sink->bodies_.nominal_fps = session.truth.nominal_fps;
    return sink;
  }
  ~K4aSink() override {
    if (!finished_) {
      mkv_.reset();
      std::error_code ec;
      fs::remove_all(partial_, ec);
    }
  }

  Status write(const core::SensorFrame& frame) override {
    capture_.timestamp_us = frame.bodies.timestamp_us;
    pad(frame.depth, capture_.depth);
    // The virtual Kinect renders no IR: the track holds the active illumination's fall-off
    // with distance, 1000 / z² (z in m), 0 where depth has no reading.
    capture_.ir.resize(capture_.depth.width, capture_.depth.height);
    for (std::size_t i = 0; i < capture_.depth.mm.size(); ++i) {
      const double z = capture_.depth.mm[i] * 1e-3;
      capture_.ir.mm[i] = z > 0 ? static_cast<std::uint16_t>(std::min(65535.0, std::round(1000.0 / (z * z)))) : 0;
    }
    capture_.colour = frame.colour;
    if (Status s = mkv_->write(capture_); !s) return s;
    bodies_.frames.push_back(frame.bodies);
    return {};
  }
  const fs::path& partial_folder() const override { return partial_; }
  const core::BodyIndexImage& silhouette(const core::BodyIndexImage& s) override {
    core::CameraModel grid;
    grid.width = s.width;
    grid.height = s.height;
    const core::CameraModel padded = io::padded_camera(grid, padding_);
    const int w = padded.width, h = padded.height;
    padded_silhouette_.resize(w, h);
    std::fill(padded_silhouette_.index.begin(), padded_silhouette_.index.end(), core::BodyIndexImage::kNoBody);
    for (int v = 0; v < s.height; ++v) {
      std::copy_n(s.index.begin() + static_cast<std::ptrdiff_t>(v) * s.width, s.width,
                  padded_silhouette_.index.begin() + static_cast<std::ptrdiff_t>(v + padding_.top) * w + padding_.left);
    }
    return padded_silhouette_;
  }
  Status finish() override {
    if (Status s = mkv_->finish(); !s) return s;
    const fs::path json = partial_ / "body_tracking.json";
    std::FILE* f = std::fopen(json.string().c_str(), "wb");
    if (!f) return make_error(json.string(), ": cannot write");
    const std::string text = io::k4abt_json(bodies_);
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) return make_error(json.string(), ": write failed (disk full?)");
    std::error_code ec;
    fs::remove_all(folder_, ec);
    fs::rename(partial_, folder_, ec);
    if (ec) return make_error(folder_.string(), ": cannot rename ", partial_.string(), " into place: ", ec.message());
    finished_ = true;
    return {};
  }

 private:
  K4aSink() = default;
  void pad(const core::DepthImage16& in, core::DepthImage16& out) const {
    core::CameraModel grid;
    grid.width = in.width;
    grid.height = in.height;
    const core::CameraModel c = io::padded_camera(grid, padding_);
    out.resize(c.width, c.height);
    std::fill(out.mm.begin(), out.mm.end(), std::uint16_t{0});
    for (int v = 0; v < in.height; ++v) {
      std::copy_n(in.mm.begin() + static_cast<std::ptrdiff_t>(v) * in.width, in.width,
                  out.mm.begin() + static_cast<std::ptrdiff_t>(v + padding_.top) * c.width + padding_.left);
    }
  }
  fs::path folder_, partial_;
  io::K4aDepthPadding padding_;
  std::optional<io::MkvWriter> mkv_;
  io::MkvCapture capture_;
  core::BodyStream bodies_;
  core::BodyIndexImage padded_silhouette_;
  bool finished_ = false;
};

}  // namespace

Status write_session(const Session& session, const fs::path& folder, const WriteOptions& options,
                     const Progress& progress) {
  std::unique_ptr<FrameSink> sink;
  if (options.format == RecordingFormat::K4a) {
    if (options.skeleton_only) {
      return make_error(folder.string(), ": a skeleton-only session has no images for an Azure Kinect recording "
                                         "(expected the native format with skeleton_only)");
    }
    auto k4a = K4aSink::open(folder, session, options.recording.jpeg_quality);
    if (!k4a) return k4a.error();
    sink = std::move(*k4a);
  } else {
    io::RecordingWriterOptions ro = options.recording;
    ro.source = session.truth.source;
    ro.nominal_fps = session.truth.nominal_fps;
    ro.depth_camera = session.options.sensor.depth_camera;
    ro.colour_camera = session.options.sensor.colour_camera;
    auto writer = io::RecordingWriter::open(folder, ro);
    if (!writer) return writer.error();
    sink = std::make_unique<NativeSink>(std::move(*writer));
  }
  SensorOptions sensor_options = session.options.sensor;
  if (options.skeleton_only) sensor_options.depth = sensor_options.colour = false;
  auto sensor = VirtualKinect::create(session.subject, sensor_options);
  if (!sensor) return sensor.error();
  if (sensor_options.depth) {
    if (Status s = sensor.value().enable_true_anatomy_eta(session.subject.anatomy); !s) return s;
  }
  std::vector<TrueAnatomyEta> true_anatomy_eta(static_cast<std::size_t>(session.poses.poses.size()));
  const fs::path partial = sink->partial_folder();
  std::error_code ec;
  if (options.write_silhouettes) {
    fs::create_directories(partial / "truth" / "silhouette", ec);
    if (ec) return make_error(partial.string(), "/truth/silhouette: cannot create: ", ec.message());
  } else {
    fs::create_directories(partial / "truth", ec);
  }
  // Two frames in flight: this thread renders frame k+1 while a writer thread encodes frame k
  // (PNG, video), so the two cores are both busy. Slots are allocated once and reused.
  const std::int64_t n = static_cast<std::int64_t>(session.poses.poses.size());
  const std::vector<int> png{cv::IMWRITE_PNG_COMPRESSION, 1};
  struct Slot {
    core::SensorFrame frame;
    FrameTruth truth;
    bool full = false;
  };
  std::array<Slot, 2> slots;
  std::mutex mutex;
  std::condition_variable changed;
  Status write_status;   // the writer thread's first error (guarded by mutex)
  bool failed = false;   // guarded by mutex
  std::thread encoder([&] {
    for (std::int64_t k = 0; k < n; ++k) {
      Slot& slot = slots[static_cast<std::size_t>(k % 2)];
      {
        std::unique_lock lock(mutex);
        changed.wait(lock, [&] { return slot.full || failed; });
        if (failed) return;
      }
      Status st = sink->write(slot.frame);
      if (st && options.write_silhouettes) {
        const core::BodyIndexImage& sil = sink->silhouette(slot.truth.silhouette);
        const cv::Mat m(sil.height, sil.width, CV_8UC1, const_cast<std::uint8_t*>(sil.index.data()));
        const std::string file = (partial / frame_file("truth/silhouette", k, "png")).string();
        if (!cv::imwrite(file, m, png)) st = make_error(file, ": cannot write the true silhouette");
      }
      std::lock_guard lock(mutex);
      if (!st) {
        write_status = st;
        failed = true;
      }
      slot.full = false;
      changed.notify_all();
      if (failed) return;
    }
  });
  Status render_status;
  for (std::int64_t k = 0; k < n; ++k) {
    Slot& slot = slots[static_cast<std::size_t>(k % 2)];
    {
      std::unique_lock lock(mutex);
      changed.wait(lock, [&] { return !slot.full || failed; });
      if (failed) break;
    }
    if (Status st = sensor.value().capture(session.poses.poses[static_cast<std::size_t>(k)], k, slot.frame, &slot.truth); !st) {
      render_status = make_error("frame ", k, ": ", st.error().message);
      std::lock_guard lock(mutex);
      failed = true;
      changed.notify_all();
      break;
    }
    slot.frame.bodies = session.measured.frames[static_cast<std::size_t>(k)];
    slot.frame.body_slot.assign(slot.frame.bodies.bodies.size(), 0);
    true_anatomy_eta[static_cast<std::size_t>(k)] = slot.truth.true_anatomy_eta;
    {
      std::lock_guard lock(mutex);
      slot.full = true;
      changed.notify_all();
    }
    if (progress && !progress(k + 1, n)) {
      render_status = make_error(folder.string(), ": interrupted after ", k + 1, " of ", n, " frames; nothing written");
      std::lock_guard lock(mutex);
      failed = true;
      changed.notify_all();
      break;
    }
  }
  encoder.join();
  if (!render_status) return render_status;
  if (!write_status) return write_status;
  {
    const fs::path gt = partial / "ground_truth.json";
    std::FILE* f = std::fopen(gt.string().c_str(), "wb");
    if (!f) return make_error(gt.string(), ": cannot write");
    const std::string text = ground_truth_json(session, &true_anatomy_eta);
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) return make_error(gt.string(), ": write failed (disk full?)");
  }
  if (options.write_anatomy) {
    if (Status s = anatomy::write_gltf(session.subject.anatomy, (partial / "truth" / "subject.glb").string()); !s) {
      return s;
    }
  }
  return sink->finish();
}

namespace {

class SessionSource final : public io::FrameSource {
 public:
  SessionSource(Session session, VirtualKinect sensor, std::unique_ptr<render::GlContext> context)
      : session_(std::move(session)), sensor_(std::move(sensor)), context_(std::move(context)) {
    info_.source = session_.truth.source;
    info_.nominal_fps = session_.truth.nominal_fps;
    info_.frame_count = static_cast<std::int64_t>(session_.poses.poses.size());
    info_.has_depth = session_.options.sensor.depth;
    info_.has_body_index = session_.options.sensor.depth;
    info_.has_colour = session_.options.sensor.colour;
    info_.depth_camera = session_.options.sensor.depth_camera;
    info_.colour_camera = session_.options.sensor.colour_camera;
    info_.thread_bound = true;  // renders each frame with GL in its own context
  }
  ~SessionSource() override {
    // GL objects go before the context that owns them.
    if (context_) (void)context_->make_current();
    sensor_ = std::nullopt;
  }
  const io::SourceInfo& info() const override { return info_; }
  Result<bool> next(core::SensorFrame& frame) override {
    if (next_ >= info_.frame_count) return false;
    if (context_) {
      if (Status s = context_->make_current(); !s) return s.error();
    }
    const auto k = static_cast<std::size_t>(next_);
    if (Status s = sensor_->capture(session_.poses.poses[k], next_, frame, measure_truth_ ? &truth_ : nullptr); !s) {
      return make_error(info_.source, ": frame ", next_, ": ", s.error().message);
    }
    frame.bodies = session_.measured.frames[k];
    frame.body_slot.assign(frame.bodies.bodies.size(), 0);
    ++next_;
    return true;
  }
  Status rewind() override {
    next_ = 0;
    return {};
  }
  std::optional<core::BodyStream> body_stream() const override { return session_.measured; }
  Status enable_true_anatomy_eta() {
    if (context_) {
      if (Status s = context_->make_current(); !s) return s;
    }
    if (Status s = sensor_->enable_true_anatomy_eta(session_.subject.anatomy); !s) return s;
    measure_truth_ = true;
    return {};
  }
  const Session& session() const { return session_; }
  const TrueAnatomyEta* last_true_anatomy_eta() const {
    return measure_truth_ && next_ > 0 && truth_.true_anatomy_eta.measured() ? &truth_.true_anatomy_eta : nullptr;
  }

 private:
  Session session_;
  std::optional<VirtualKinect> sensor_;
  std::unique_ptr<render::GlContext> context_;
  io::SourceInfo info_;
  std::int64_t next_ = 0;
  bool measure_truth_ = false;
  FrameTruth truth_;  // the last frame's, when measured
};


}  // namespace

Result<std::unique_ptr<io::FrameSource>> open_session_source(const SessionOptions& options) {
  std::unique_ptr<render::GlContext> context;
  if (!render::has_current_context()) {
    auto c = render::GlContext::create_headless();
    if (!c) return make_error("virtual Kinect needs OpenGL: ", c.error().message);
    context = std::move(c.value());
  }
  auto session = plan_session(options);
  if (!session) return session.error();
  auto sensor = VirtualKinect::create(session.value().subject, session.value().options.sensor);
  if (!sensor) return sensor.error();
  return std::unique_ptr<io::FrameSource>(
      new SessionSource(std::move(session.value()), std::move(sensor.value()), std::move(context)));
}

std::optional<GroundTruth> live_ground_truth(const io::FrameSource& source) {
  const auto* live = dynamic_cast<const SessionSource*>(&source);
  if (live == nullptr) return std::nullopt;
  const Session& session = live->session();
  const anatomy::AnatomyModel& A = session.subject.anatomy;
  GroundTruth gt;
  gt.seed = session.options.seed;
  gt.stature_m = A.stature_m;
  gt.shoulder_width_m = joint_distance(A, JointId::ShoulderLeft, JointId::ShoulderRight);
  gt.hip_width_m = joint_distance(A, JointId::HipLeft, JointId::HipRight);
  for (const core::Bone& bone : core::bones()) {
    gt.bone_length_m[core::index(bone.child)] = A.skeleton.length_m[core::index(bone.child)];
  }
  gt.joints = session.truth;
  gt.motion = session.poses.motion;
  gt.held.assign(session.poses.held.begin(), session.poses.held.end());
  return gt;
}

const anatomy::AnatomyModel* live_true_anatomy(const io::FrameSource& source) {
  const auto* live = dynamic_cast<const SessionSource*>(&source);
  return live == nullptr ? nullptr : &live->session().subject.anatomy;
}

Result<bool> enable_true_anatomy_eta(io::FrameSource& source) {
  auto* live = dynamic_cast<SessionSource*>(&source);
  if (live == nullptr) return false;
  if (Status s = live->enable_true_anatomy_eta(); !s) return s.error();
  return true;
}

const TrueAnatomyEta* last_true_anatomy_eta(const io::FrameSource& source) {
  const auto* live = dynamic_cast<const SessionSource*>(&source);
  return live == nullptr ? nullptr : live->last_true_anatomy_eta();
}

Result<SessionOptions> parse_builtin(const std::string& spec) {
  SessionOptions o;
  if (spec == "builtin") return o;
  const std::string prefix = "builtin:";
  if (spec.rfind(prefix, 0) != 0) return make_error(spec, ": not a builtin input (expected builtin or builtin:key=value;...)");
  std::string rest = spec.substr(prefix.size());
  std::size_t start = 0;
  while (start <= rest.size()) {
    const std::size_t end = std::min(rest.find(';', start), rest.size());
    const std::string item = rest.substr(start, end - start);
    start = end + 1;
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) return make_error(spec, ": '", item, "' is not key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    auto number = [&](double& out) -> Status {
      const char* b = value.data();
      const auto [p, ec] = std::from_chars(b, b + value.size(), out);
      if (ec != std::errc{} || p != b + value.size() || !std::isfinite(out)) {
        return make_error(spec, ": ", key, " = '", value, "' is not a number");
      }
      return {};
    };
    if (key == "seed") {
      std::uint64_t seed = 0;
      const auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), seed);
      if (ec != std::errc{} || p != value.data() + value.size()) return make_error(spec, ": seed = '", value, "' is not an unsigned integer");
      o.seed = seed;
    } else if (key == "sex") {
      auto sex = anatomy::parse_sex(value);
      if (!sex) return make_error(spec, ": sex = '", value, "' (expected f or m)");
      o.subject.sex = *sex;
    } else if (key == "stature") {
      double v = 0;
      if (Status s = number(v); !s) return s.error();
      o.subject.stature_m = v;
    } else if (key == "clothing") {
      auto c = parse_clothing(value);
      if (!c) return make_error(spec, ": clothing = '", value, "' (expected tight, normal or loose)");
      o.subject.clothing = *c;
    } else if (key == "motion") {
      auto m = synth::parse_motions(value);
      if (!m) return make_error(spec, ": ", m.error().message);
      o.motions = m.value();
    } else if (key == "detail") {
      if (value == "light") o.subject.detail = anatomy::Detail::Light;
      else if (value == "standard") o.subject.detail = anatomy::Detail::Standard;
      else return make_error(spec, ": detail = '", value, "' (expected light or standard)");
    } else {
      return make_error(spec, ": unknown key '", key, "' (known: seed, sex, stature, clothing, motion, detail)");
    }
  }
  if (Status s = o.validate(); !s) return make_error(spec, ": ", s.error().message);
  return o;
}

Result<std::unique_ptr<io::FrameSource>> open_any_source(const std::string& input) {
  if (input == "builtin" || input.rfind("builtin:", 0) == 0) {
    auto o = parse_builtin(input);
    if (!o) return o.error();
    return open_session_source(o.value());
  }
  return io::open_source(input);
}

std::filesystem::path ground_truth_beside(const std::string& input) {
  std::error_code ec;
  const std::filesystem::path f = std::filesystem::path(input) / "ground_truth.json";
  return std::filesystem::is_directory(input, ec) && std::filesystem::is_regular_file(f, ec) ? f
                                                                                             : std::filesystem::path();
}

}  // namespace anatomirror::kinect
