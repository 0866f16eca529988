#include "anatomirror/track/filters.hpp"

#include <cmath>

namespace anatomirror::track {
namespace {

using core::JointId;
using core::TrackingState;
using Eigen::Vector3d;

enum class Group { Trunk, Mid, Distal, Extremity };

Group group_of(JointId j) {
  switch (j) {
    case JointId::SpineBase: case JointId::SpineMid: case JointId::SpineShoulder: case JointId::Neck:
    case JointId::Head: case JointId::ShoulderLeft: case JointId::ShoulderRight: case JointId::HipLeft:
    case JointId::HipRight:
      return Group::Trunk;
    case JointId::ElbowLeft: case JointId::ElbowRight: case JointId::KneeLeft: case JointId::KneeRight:
      return Group::Mid;
    case JointId::WristLeft: case JointId::WristRight: case JointId::AnkleLeft: case JointId::AnkleRight:
      return Group::Distal;
    default:
      return Group::Extremity;
  }
}

// anchors.md §2 white jitter σ at 2 m (mid-points of the quoted ranges), m.
double sigma_2m(JointId j) {
  switch (group_of(j)) {
    case Group::Trunk: return 0.003;
    case Group::Mid: return 0.006;
    case Group::Distal: return 0.009;
    case Group::Extremity: return 0.015;
  }
  return 0.01;
}

// White acceleration σ, m/s²: how hard each joint group is driven [E]; tuned on the BVH
// benchmark (docs/BENCHMARKS.md).
double accel_sigma(JointId j) {
  switch (group_of(j)) {
    case Group::Trunk: return 1.0;
    case Group::Mid: return 3.0;
    case Group::Distal: return 5.0;
    case Group::Extremity: return 6.0;
  }
  return 3.0;
}

Status check(bool ok, const char* what, double value, const char* constraint) {
  if (ok) return {};
  return make_error(what, " = ", value, ". Violated constraint: ", constraint);
}

class NoFilter final : public PositionFilter {
 public:
  core::Body update(const core::Body& m, double) override {
    last_ = core::positions_of(m);
    return m;
  }
  core::JointPositions predict(double) const override { return last_; }
  void reset() override {}

 private:
  core::JointPositions last_{};
};

class KalmanFilter final : public PositionFilter {
 public:
  explicit KalmanFilter(const KalmanOptions& o) : o_(o) { reset(); }

  void reset() override {
    for (auto& s : s_) s = JointState{};
    rejected_ = 0;
  }

  core::Body update(const core::Body& m, double dt) override {
    core::Body out = m;
    for (int i = 0; i < core::kJointCount; ++i) {
      const JointId j = core::joint_at(i);
      JointState& s = s_[i];
      const core::Joint& meas = m.joints[i];
      const bool has = meas.state != TrackingState::NotTracked && meas.p_D.allFinite();
      if (!s.init) {
        if (has) init(s, meas.p_D, j);
        out.joints[i].p_D = s.init ? s.x : meas.p_D;
        continue;
      }
      // Predict: constant velocity, discrete white acceleration (Bar-Shalom).
      const double qa = std::pow(o_.accel_scale * accel_sigma(j), 2);
      s.x += dt * s.v;
      const double p00 = s.p00 + 2 * dt * s.p01 + dt * dt * s.p11 + qa * dt * dt * dt * dt / 4;
      const double p01 = s.p01 + dt * s.p11 + qa * dt * dt * dt / 2;
      const double p11 = s.p11 + qa * dt * dt;
      s.p00 = p00, s.p01 = p01, s.p11 = p11;
      if (has) {
        double sigma = o_.noise_scale * kinect_joint_sigma_m(j, meas.p_D.z());
        const Vector3d nu = meas.p_D - s.x;
        // Adaptive measurement noise (innovation-based, Mehra 1970): the model σ is a floor;
        // a stream noisier than the model (clothing, pose, distance) raises it, so the filter
        // smooths what the sensor actually delivers.
        // Innovations beyond the gate are outliers and do not teach it.
        if (o_.adapt_rate > 0) {
          const double r_now = std::max(sigma * sigma, s.r_hat);
          if (nu.squaredNorm() / (s.p00 + r_now) <= o_.gate_chi2) {
            const double sample = std::max(nu.squaredNorm() / 3.0 - s.p00, 0.0);
            s.r_hat += o_.adapt_rate * (sample - s.r_hat);
          }
          sigma = std::max(sigma, std::sqrt(s.r_hat));
        }
        if (meas.state == TrackingState::Inferred) sigma *= o_.inferred_noise_factor;
        const double r = sigma * sigma;
        double S = s.p00 + r;
        const double d2 = nu.squaredNorm() / S;
        double r_eff = r;
        // A large innovation in the same direction as the last one is a manoeuvre (a kick, a
        // punch) and is taken as it is. A large one out of the blue is an outlier: it counts as
        // if it were at the gate (bounded influence), so it barely moves the estimate.
        const bool large = d2 > o_.gate_chi2;
        const bool same_way = s.last_large && nu.dot(s.last_nu) > 0.5 * nu.norm() * s.last_nu.norm();
        if (large && !same_way) {
          ++rejected_;
          r_eff = nu.squaredNorm() / o_.gate_chi2 - s.p00;
        }
        s.last_large = large;
        s.last_nu = nu;
        S = s.p00 + r_eff;
        const double k0 = s.p00 / S, k1 = s.p01 / S;
        s.x += k0 * nu;
        s.v += k1 * nu;
        const double n00 = (1 - k0) * s.p00, n01 = (1 - k0) * s.p01, n11 = s.p11 - k1 * s.p01;
        s.p00 = n00, s.p01 = n01, s.p11 = n11;
      }
      // Latency compensation: report the state `lead_s` ahead (like the SDK filter's
      // prediction term), trading a little jitter for lag.
      out.joints[i].p_D = s.x + o_.lead_s * s.v;
      if (!has) out.joints[i].state = TrackingState::Inferred;
    }
    return out;
  }

  core::JointPositions predict(double dt) const override {
    core::JointPositions p;
    for (int i = 0; i < core::kJointCount; ++i) p[i] = s_[i].x + dt * s_[i].v;
    return p;
  }
  int rejected() const override { return rejected_; }

 private:
  struct JointState {
    bool init = false;
    Vector3d x = Vector3d::Zero(), v = Vector3d::Zero();
    double p00 = 0, p01 = 0, p11 = 0;  // shared by the three axes (isotropic model)
    double r_hat = 0;                  // measured innovation variance beyond the prediction, m²
    bool last_large = false;
    Vector3d last_nu = Vector3d::Zero();
  };
  void init(JointState& s, const Vector3d& p, JointId j) {
    const double sigma = o_.noise_scale * kinect_joint_sigma_m(j, p.z());
    s.init = true;
    s.x = p;
    s.v.setZero();
    s.p00 = sigma * sigma;
    s.p01 = 0;
    s.p11 = 1.0;  // (1 m/s)²: unknown velocity
    s.r_hat = sigma * sigma;
    s.last_large = false;
    s.last_nu.setZero();
  }
  KalmanOptions o_;
  std::array<JointState, core::kJointCount> s_;
  int rejected_ = 0;
};

// The Kinect SDK sample's double-exponential filter ("KinectJointFilter"), per joint.
class HoltFilter final : public PositionFilter {
 public:
  explicit HoltFilter(const HoltOptions& o) : o_(o) { reset(); }
  void reset() override {
    for (auto& s : s_) s = JointState{};
  }
  core::Body update(const core::Body& m, double) override {
    core::Body out = m;
    for (int i = 0; i < core::kJointCount; ++i) {
      const core::Joint& meas = m.joints[i];
      JointState& s = s_[i];
      const bool has = meas.state != TrackingState::NotTracked && meas.p_D.allFinite();
      if (!has) {  // the SDK sample resets on untracked joints and outputs the raw value
        if (s.frames > 0) out.joints[i].p_D = s.predicted;
        s.frames = 0;
        continue;
      }
      double jitter = o_.jitter_radius_m, max_dev = o_.max_deviation_radius_m;
      if (meas.state == TrackingState::Inferred) {
        jitter *= 2.0;
        max_dev *= 2.0;
      }
      const Vector3d raw = meas.p_D;
      Vector3d filtered, trend;
      if (s.frames == 0) {
        filtered = raw;
        trend.setZero();
      } else if (s.frames == 1) {
        filtered = 0.5 * (raw + s.filtered);
        trend = o_.correction * (filtered - s.filtered) + (1 - o_.correction) * s.trend;
      } else {
        Vector3d r = raw;
        const double len = (raw - s.filtered).norm();
        if (len <= jitter && jitter > 0) r = raw * (len / jitter) + s.filtered * (1 - len / jitter);
        filtered = r * (1 - o_.smoothing) + (s.filtered + s.trend) * o_.smoothing;
        trend = o_.correction * (filtered - s.filtered) + (1 - o_.correction) * s.trend;
      }
      Vector3d predicted = filtered + o_.prediction * trend;
      const double dev = (predicted - raw).norm();
      if (dev > max_dev && dev > 0) predicted = predicted * (max_dev / dev) + raw * (1 - max_dev / dev);
      s.filtered = filtered;
      s.trend = trend;
      s.predicted = predicted;
      ++s.frames;
      out.joints[i].p_D = predicted;
    }
    return out;
  }
  core::JointPositions predict(double) const override {
    core::JointPositions p;
    for (int i = 0; i < core::kJointCount; ++i) p[i] = s_[i].predicted;
    return p;
  }

 private:
  struct JointState {
    Vector3d filtered = Vector3d::Zero(), trend = Vector3d::Zero(), predicted = Vector3d::Zero();
    int frames = 0;
  };
  HoltOptions o_;
  std::array<JointState, core::kJointCount> s_;
};

class OneEuroFilter final : public PositionFilter {
 public:
  explicit OneEuroFilter(const OneEuroOptions& o) : o_(o) { reset(); }
  void reset() override {
    for (auto& s : s_) s = JointState{};
  }
  core::Body update(const core::Body& m, double dt) override {
    core::Body out = m;
    for (int i = 0; i < core::kJointCount; ++i) {
      const core::Joint& meas = m.joints[i];
      JointState& s = s_[i];
      const bool has = meas.state != TrackingState::NotTracked && meas.p_D.allFinite();
      if (!has) {
        if (s.init) {
          out.joints[i].p_D = s.x;
          out.joints[i].state = TrackingState::Inferred;
        }
        continue;
      }
      if (!s.init || !(dt > 0)) {
        s.init = true;
        s.x = meas.p_D;
        s.dx.setZero();
        out.joints[i].p_D = s.x;
        continue;
      }
      const Vector3d dx = (meas.p_D - s.x) / dt;
      s.dx += alpha(o_.d_cutoff_hz, dt) * (dx - s.dx);
      const double cutoff = o_.min_cutoff_hz + o_.beta * s.dx.norm();
      s.x += alpha(cutoff, dt) * (meas.p_D - s.x);
      out.joints[i].p_D = s.x;
    }
    return out;
  }
  core::JointPositions predict(double dt) const override {
    core::JointPositions p;
    for (int i = 0; i < core::kJointCount; ++i) p[i] = s_[i].x + dt * s_[i].dx;
    return p;
  }

 private:
  static double alpha(double cutoff_hz, double dt) {
    const double tau = 1.0 / (2 * M_PI * cutoff_hz);
    return 1.0 / (1.0 + tau / dt);
  }
  struct JointState {
    bool init = false;
    Vector3d x = Vector3d::Zero(), dx = Vector3d::Zero();
  };
  OneEuroOptions o_;
  std::array<JointState, core::kJointCount> s_;
};

}  // namespace

double kinect_joint_sigma_m(JointId j, double z_m) {
  const double z = std::isfinite(z_m) ? z_m : 2.0;
  const double grow = z > 3.0 ? (z / 3.0) * (z / 3.0) : 1.0;
  return sigma_2m(j) * grow;
}

Status KalmanOptions::validate() const {
  if (auto s = check(std::isfinite(accel_scale) && accel_scale > 0, "KalmanOptions::accel_scale", accel_scale, "accel_scale > 0"); !s) return s;
  if (auto s = check(std::isfinite(noise_scale) && noise_scale > 0, "KalmanOptions::noise_scale", noise_scale, "noise_scale > 0"); !s) return s;
  if (auto s = check(std::isfinite(inferred_noise_factor) && inferred_noise_factor >= 1, "KalmanOptions::inferred_noise_factor", inferred_noise_factor, "inferred_noise_factor >= 1"); !s) return s;
  if (auto s = check(std::isfinite(gate_chi2) && gate_chi2 > 0, "KalmanOptions::gate_chi2", gate_chi2, "gate_chi2 > 0"); !s) return s;
  if (auto s = check(std::isfinite(adapt_rate) && adapt_rate >= 0 && adapt_rate <= 1, "KalmanOptions::adapt_rate", adapt_rate, "0 <= adapt_rate <= 1"); !s) return s;
  return check(std::isfinite(lead_s) && lead_s >= 0 && lead_s <= 0.2, "KalmanOptions::lead_s", lead_s, "0 <= lead_s <= 0.2");
}

Result<HoltOptions> HoltOptions::preset(std::string_view name) {
  // anchors.md §3 (Kinect SDK TransformSmoothParameters).
  if (name == "default") return HoltOptions{0.5, 0.5, 0.5, 0.05, 0.04};
  if (name == "smoothed") return HoltOptions{0.5, 0.1, 0.5, 0.1, 0.1};
  if (name == "very-smooth") return HoltOptions{0.7, 0.3, 1.0, 1.0, 1.0};
  if (name == "v2-port") return HoltOptions{0.25, 0.25, 0.25, 0.03, 0.05};
  return make_error("unknown Holt preset '", std::string(name),
                    "' (expected default, smoothed, very-smooth or v2-port)");
}

Status HoltOptions::validate() const {
  if (auto s = check(smoothing >= 0 && smoothing < 1, "HoltOptions::smoothing", smoothing, "0 <= smoothing < 1"); !s) return s;
  if (auto s = check(correction >= 0 && correction <= 1, "HoltOptions::correction", correction, "0 <= correction <= 1"); !s) return s;
  if (auto s = check(prediction >= 0 && std::isfinite(prediction), "HoltOptions::prediction", prediction, "prediction >= 0"); !s) return s;
  if (auto s = check(jitter_radius_m >= 0 && std::isfinite(jitter_radius_m), "HoltOptions::jitter_radius_m", jitter_radius_m, "jitter_radius_m >= 0"); !s) return s;
  return check(max_deviation_radius_m >= 0 && std::isfinite(max_deviation_radius_m),
               "HoltOptions::max_deviation_radius_m", max_deviation_radius_m, "max_deviation_radius_m >= 0");
}

Status OneEuroOptions::validate() const {
  if (auto s = check(std::isfinite(min_cutoff_hz) && min_cutoff_hz > 0, "OneEuroOptions::min_cutoff_hz", min_cutoff_hz, "min_cutoff_hz > 0"); !s) return s;
  if (auto s = check(std::isfinite(beta) && beta >= 0, "OneEuroOptions::beta", beta, "beta >= 0"); !s) return s;
  return check(std::isfinite(d_cutoff_hz) && d_cutoff_hz > 0, "OneEuroOptions::d_cutoff_hz", d_cutoff_hz, "d_cutoff_hz > 0");
}

Status FilterOptions::validate() const {
  switch (kind) {
    case FilterKind::None: return {};
    case FilterKind::Kalman: return kalman.validate();
    case FilterKind::Holt: return holt.validate();
    case FilterKind::OneEuro: return one_euro.validate();
  }
  return {};
}

std::string_view filter_name(FilterKind kind) {
  switch (kind) {
    case FilterKind::None: return "none";
    case FilterKind::Kalman: return "kalman";
    case FilterKind::Holt: return "holt";
    case FilterKind::OneEuro: return "oneeuro";
  }
  return "?";
}

Result<FilterKind> filter_from_name(std::string_view name) {
  for (FilterKind k : {FilterKind::None, FilterKind::Kalman, FilterKind::Holt, FilterKind::OneEuro}) {
    if (filter_name(k) == name) return k;
  }
  return make_error("unknown filter '", std::string(name), "' (expected kalman, holt, oneeuro or none)");
}

std::unique_ptr<PositionFilter> make_filter(const FilterOptions& o) {
  switch (o.kind) {
    case FilterKind::None: return std::make_unique<NoFilter>();
    case FilterKind::Kalman: return std::make_unique<KalmanFilter>(o.kalman);
    case FilterKind::Holt: return std::make_unique<HoltFilter>(o.holt);
    case FilterKind::OneEuro: return std::make_unique<OneEuroFilter>(o.one_euro);
  }
  return std::make_unique<NoFilter>();
}

}  // namespace anatomirror::track
