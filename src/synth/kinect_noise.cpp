/// \file
/// Kinect-v2-like tracking noise: the proposed synthetic model of anchors.md §2 [E], built
/// from Otte et al. 2016 (noise largest at feet and ankles), Wang et al. 2015 (Gaussian +
/// uniform-outlier offsets vs mocap) and the SDK's description of inferred joints.
///
/// Components and the values used (all at options' scales of 1):
///
/// | component            | model                                                                 |
/// |----------------------|-----------------------------------------------------------------------|
/// | systematic offset    | per body and joint, constant over the stream: uniform random direction, |
/// |                      | magnitude U(20, 60) mm, hips (HipLeft/Right) U(40, 80) mm; × offset_scale |
/// | jitter               | N(0, σ²) per axis (AR(1) with jitter_correlation ρ when > 0), σ at ≤ 3 m by joint group (below); beyond 3 m       |
/// |                      | σ·(z / 3 m)² ("grows ∝ z² beyond 3 m"); × jitter_scale                 |
/// | outliers             | each joint-frame with probability outlier_rate: truth + offset + a     |
/// |                      | displacement in a uniform random direction, ‖d‖ ~ U(0.1, 0.3) m; the    |
/// |                      | joint stays Tracked (that is what makes it an outlier)                 |
/// | inferred bursts      | per limb and frame, probability inferred_burst_rate that a burst of    |
/// |                      | U{2..10} frames starts; the limb's distal joints (wrist, hand, hand    |
/// |                      | tip, thumb; or ankle, foot) are Inferred, pulled 30% of the way toward |
/// |                      | their parent joint (truth positions) and jitter with σ × 4             |
/// | hidden joints        | with inferred_in_truth_are_hidden, joints Inferred in the truth (the    |
/// |                      | virtual Kinect's hidden ones) are treated like a burst                   |
/// | left/right swaps     | per frame, probability swap_rate that a swap of U{1..7} frames starts; |
/// |                      | every Left/Right pair (core::mirror) exchanges position, orientation   |
/// |                      | and state, after all other noise                                       |
///
/// Jitter σ per axis (mm), the middle of the anchors' ranges:
/// spine, neck, head, shoulders, hips 3; elbows, knees 6; wrists, ankles 9; hands, hand tips,
/// thumbs, feet 15.
///
/// Determinism: each body has its own std::mt19937_64 seeded from (options.seed, body id)
/// through SplitMix64, created when the body first appears; uniform and normal variates are
/// derived here (53-bit uniforms, Box–Muller) rather than by <random> distributions, whose
/// algorithms differ between standard libraries. A body's noise therefore does not depend on
/// the other bodies in the stream. Joints that are NotTracked in the truth are left as they are.

#include "anatomirror/synth/kinect_noise.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <string>

namespace anatomirror::synth {
namespace {

using core::JointId;
using Eigen::Vector3d;

constexpr double kMm = 1e-3;
constexpr double kJitterFlatUntil_m = 3.0;
constexpr double kInferredSigmaFactor = 4.0;
constexpr double kOutlierMin_m = 0.1, kOutlierMax_m = 0.3;
constexpr int kBurstMin = 2, kBurstMax = 10;
constexpr int kSwapMin = 1, kSwapMax = 7;

/// Jitter σ per axis at ≤ 3 m, m, by joint (anchors.md §2).
double base_sigma_m(JointId j) {
  switch (j) {
    case JointId::ElbowLeft: case JointId::ElbowRight:
    case JointId::KneeLeft: case JointId::KneeRight:
      return 6 * kMm;
    case JointId::WristLeft: case JointId::WristRight:
    case JointId::AnkleLeft: case JointId::AnkleRight:
      return 9 * kMm;
    case JointId::HandLeft: case JointId::HandRight:
    case JointId::HandTipLeft: case JointId::HandTipRight:
    case JointId::ThumbLeft: case JointId::ThumbRight:
    case JointId::FootLeft: case JointId::FootRight:
      return 15 * kMm;
    default:  // spine, neck, head, shoulders, hips
      return 3 * kMm;
  }
}

/// Shortest text that reads back to `v` ("1.5", "nan", "-inf").
std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return ec == std::errc{} ? std::string(buf.data(), end) : std::string("?");
}

bool is_hip(JointId j) { return j == JointId::HipLeft || j == JointId::HipRight; }

/// The four limbs whose distal joints go Inferred together (legs use the first two slots).
struct Limb {
  std::array<JointId, 4> distal;
  int count;
};
constexpr std::array<Limb, 4> kLimbs = {{
    {{JointId::WristLeft, JointId::HandLeft, JointId::HandTipLeft, JointId::ThumbLeft}, 4},
    {{JointId::WristRight, JointId::HandRight, JointId::HandTipRight, JointId::ThumbRight}, 4},
    {{JointId::AnkleLeft, JointId::FootLeft, JointId::AnkleLeft, JointId::AnkleLeft}, 2},
    {{JointId::AnkleRight, JointId::FootRight, JointId::AnkleRight, JointId::AnkleRight}, 2},
}};

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Portable variates on top of mt19937_64 (whose output sequence the standard fixes).
class Rng {
 public:
  Rng(std::uint64_t seed, std::uint64_t body_id) : engine_(splitmix64(seed ^ splitmix64(body_id))) {}

  /// U[0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  bool chance(double p) { return uniform() < p; }
  /// Integer in [lo, hi].
  int integer(int lo, int hi) {
    return lo + static_cast<int>(uniform() * static_cast<double>(hi - lo + 1));
  }
  /// N(0, 1) by Box–Muller (the second variate is kept for the next call).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2 * std::numbers::pi * u2);
    has_spare_ = true;
    return r * std::cos(2 * std::numbers::pi * u2);
  }
  Vector3d normal3() {
    const double x = normal(), y = normal(), z = normal();
    return {x, y, z};
  }
  /// Uniform on the unit sphere.
  Vector3d direction() {
    for (;;) {
      const Vector3d v = normal3();
      const double n = v.norm();
      if (n > 1e-12) return v / n;
    }
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

/// What persists per body over the stream.
struct BodyNoise {
  explicit BodyNoise(const NoiseOptions& o, std::uint64_t id) : rng(o.seed, id) {
    jitter_state.fill(Vector3d::Zero());
    for (int j = 0; j < core::kJointCount; ++j) {
      const JointId joint = core::joint_at(j);
      const double mm = is_hip(joint) ? rng.uniform(40, 80) : rng.uniform(20, 60);
      offset[j] = o.offset_scale * mm * kMm * rng.direction();
    }
  }
  Rng rng;
  std::array<Vector3d, core::kJointCount> offset;
  std::array<int, kLimbs.size()> burst_left{};  ///< frames of the running burst still to come
  std::array<Vector3d, core::kJointCount> jitter_state;  ///< AR(1) state, unit variance
  bool jitter_started = false;  ///< the first frame takes the stationary draw itself
  int swap_left = 0;
};

/// Options with out-of-range values clamped, so a caller that skipped validate() still gets
/// bounded noise rather than undefined behaviour.
NoiseOptions sanitized(NoiseOptions o) {
  auto rate = [](double r) { return std::isfinite(r) ? std::clamp(r, 0.0, 1.0) : 0.0; };
  auto scale = [](double s) { return std::isfinite(s) ? std::max(s, 0.0) : 0.0; };
  o.outlier_rate = rate(o.outlier_rate);
  o.inferred_burst_rate = rate(o.inferred_burst_rate);
  o.swap_rate = rate(o.swap_rate);
  o.inferred_pull = rate(o.inferred_pull);
  o.offset_scale = scale(o.offset_scale);
  o.jitter_scale = scale(o.jitter_scale);
  o.jitter_correlation = std::isfinite(o.jitter_correlation) ? std::clamp(o.jitter_correlation, 0.0, 0.99) : 0.0;
  return o;
}

/// Adds noise to one body of one frame; returns whether it was swapped.
bool noisy_body(core::Body& body, const core::Body& truth, BodyNoise& state, const NoiseOptions& o,
                NoiseLog* log) {
  Rng& rng = state.rng;

  // Draws happen in a fixed order per frame so a stream is reproducible.
  std::array<bool, core::kJointCount> inferred{};
  for (std::size_t l = 0; l < kLimbs.size(); ++l) {
    if (state.burst_left[l] == 0 && rng.chance(o.inferred_burst_rate)) {
      state.burst_left[l] = rng.integer(kBurstMin, kBurstMax);
    }
    if (state.burst_left[l] > 0) {
      for (int k = 0; k < kLimbs[l].count; ++k) inferred[index(kLimbs[l].distal[k])] = true;
      --state.burst_left[l];
    }
  }
  bool swap = false;
  if (state.swap_left == 0 && rng.chance(o.swap_rate)) state.swap_left = rng.integer(kSwapMin, kSwapMax);
  if (state.swap_left > 0) {
    swap = true;
    --state.swap_left;
  }

  for (int j = 0; j < core::kJointCount; ++j) {
    const JointId joint = core::joint_at(j);
    const core::Joint& t = truth.joints[j];
    // Draw for every joint, tracked or not, so the sequence does not depend on states.
    Vector3d jitter = rng.normal3();
    if (o.jitter_correlation > 0.0 && state.jitter_started) {  // AR(1): unit variance kept
      const double rho = o.jitter_correlation;
      jitter = rho * state.jitter_state[j] + std::sqrt(1.0 - rho * rho) * jitter;
    }
    state.jitter_state[j] = jitter;
    const bool outlier = rng.chance(o.outlier_rate);
    const Vector3d outlier_d = rng.uniform(kOutlierMin_m, kOutlierMax_m) * rng.direction();
    if (t.state == core::TrackingState::NotTracked) continue;

    core::Joint& out = body.joints[j];
    Vector3d p = t.p_D;
    double sigma = o.jitter_scale * base_sigma_m(joint);
    const double z = t.p_D.z();
    if (z > kJitterFlatUntil_m) sigma *= (z / kJitterFlatUntil_m) * (z / kJitterFlatUntil_m);
    if (inferred[j] || (o.inferred_in_truth_are_hidden && t.state == core::TrackingState::Inferred)) {
      const std::optional<JointId> parent = core::parent(joint);
      if (parent) p += o.inferred_pull * (truth[*parent].p_D - p);
      sigma *= kInferredSigmaFactor;
      out.state = core::TrackingState::Inferred;
      if (log) ++log->inferred;
    }
    p += state.offset[j];
    if (outlier) {
      p += outlier_d;
      if (log) ++log->outliers;
    } else {
      p += sigma * jitter;
    }
    out.p_D = p;
  }

  state.jitter_started = true;
  if (swap) {
    const core::Body unswapped = body;
    for (int j = 0; j < core::kJointCount; ++j) body.joints[j] = unswapped[core::mirror(core::joint_at(j))];
  }
  return swap;
}

}  // namespace

Status NoiseOptions::validate() const {
  auto violated = [](const char* name, double value, const std::string& constraint) {
    return make_error("NoiseOptions::", name, " = ", shortest(value), ". Violated constraint: ", constraint);
  };
  const std::array<std::pair<const char*, double>, 3> rates = {{
      {"outlier_rate", outlier_rate}, {"inferred_burst_rate", inferred_burst_rate}, {"swap_rate", swap_rate}}};
  for (const auto& [name, v] : rates) {
    if (!(v >= 0.0 && v <= 1.0)) return violated(name, v, std::string("0 <= ") + name + " <= 1");
  }
  if (!(inferred_pull >= 0.0 && inferred_pull <= 1.0)) {
    return violated("inferred_pull", inferred_pull, "0 <= inferred_pull <= 1");
  }
  if (!(jitter_correlation >= 0.0 && jitter_correlation < 1.0)) {
    return violated("jitter_correlation", jitter_correlation, "0 <= jitter_correlation < 1");
  }
  const std::array<std::pair<const char*, double>, 2> scales = {{
      {"offset_scale", offset_scale}, {"jitter_scale", jitter_scale}}};
  for (const auto& [name, v] : scales) {
    if (!(v >= 0.0) || !std::isfinite(v)) return violated(name, v, std::string(name) + " >= 0 and finite");
  }
  return {};
}

core::BodyStream add_kinect_noise(const core::BodyStream& truth, const NoiseOptions& options,
                                  NoiseLog* log) {
  const NoiseOptions o = sanitized(options);
  if (log) *log = NoiseLog{std::vector<bool>(truth.frames.size(), false), 0, 0};
  core::BodyStream out = truth;
  std::map<std::uint64_t, BodyNoise> bodies;
  for (std::size_t f = 0; f < truth.frames.size(); ++f) {
    const core::BodyFrame& in = truth.frames[f];
    for (std::size_t b = 0; b < in.bodies.size(); ++b) {
      const std::uint64_t id = in.bodies[b].id;
      auto it = bodies.find(id);
      if (it == bodies.end()) it = bodies.emplace(id, BodyNoise(o, id)).first;
      const bool swapped = noisy_body(out.frames[f].bodies[b], in.bodies[b], it->second, o, log);
      if (log && b == 0) log->swapped[f] = swapped;
    }
  }
  return out;
}

}  // namespace anatomirror::synth
