#include <gtest/gtest.h>
#include <cstdlib>
#include <iostream>
#include "anatomirror/io/readers.hpp"
#include "anatomirror/metrics/stream_metrics.hpp"
#include "anatomirror/track/tracker.hpp"
#include "support/data.hpp"
using namespace anatomirror;
TEST(Experiment, Jitter) {
  if (!std::getenv("EXPERIMENT")) GTEST_SKIP();
  double as = std::atof(std::getenv("EXPERIMENT"));
  for (const auto& e : std::filesystem::directory_iterator(test::shared_data() / "ntu_skeleton")) {
    if (e.path().extension() != ".skeleton") continue;
    auto in = io::read_ntu_skeleton(e.path());
    for (int cfg = 0; cfg < 3; ++cfg) {
      track::TrackerOptions o;
      o.filter.kalman.accel_scale = as;
      if (std::getenv("GATE")) o.filter.kalman.gate_chi2 = std::atof(std::getenv("GATE"));
      if (std::getenv("MAXREJ")) o.filter.kalman.max_rejected = std::atoi(std::getenv("MAXREJ"));
      if (std::getenv("NOSWAP")) o.swaps.enabled = false;
      o.fixed_lengths = cfg >= 1;
      o.joint_limits = cfg >= 2;
      o.pre_constrain = !std::getenv("NOPRE");
      track::Tracker t(o);
      (void)t.prepare(*in);
      core::BodyStream out;
      for (auto& f : in->frames) { core::BodyFrame of; for (auto& b : t.update(f).bodies) of.bodies.push_back(b.body); out.frames.push_back(of); }
      auto id = *t.main_body();
      auto raw = metrics::measure_quality(metrics::series_of(*in, id), t.bodies().at(id).model());
      auto q = metrics::measure_quality(metrics::series_of(out, id), t.bodies().at(id).model());
      std::cout << e.path().filename().string().substr(0, 20) << " cfg" << cfg << " raw " << raw.jitter_mm_median << " out " << q.jitter_mm_median << " ratio " << raw.jitter_mm_median / q.jitter_mm_median << " viol " << raw.limit_violations << "->" << q.limit_violations << " rej " << t.bodies().at(id).rejected_measurements() << "\n";
    }
  }
}
TEST(Experiment, PerJoint) {
  if (!std::getenv("FILE")) GTEST_SKIP();
  auto in = io::read_ntu_skeleton(test::shared_data() / "ntu_skeleton" / std::getenv("FILE"));
  for (int cfg = 0; cfg < 3; ++cfg) {
    track::TrackerOptions o;
    o.filter.kalman.accel_scale = std::atof(std::getenv("EXPERIMENT"));
    o.filter.kalman.gate_chi2 = 1e9;
    o.fixed_lengths = cfg >= 1;
    o.joint_limits = cfg >= 2;
    track::Tracker t(o);
    (void)t.prepare(*in);
    core::BodyStream out;
    for (auto& f : in->frames) { core::BodyFrame of; for (auto& b : t.update(f).bodies) of.bodies.push_back(b.body); out.frames.push_back(of); }
    auto id = *t.main_body();
    auto s = metrics::series_of(out, id);
    std::cout << "cfg" << cfg;
    for (int i = 0; i < 25; ++i) {
      double a2 = 0; int n = 0;
      for (size_t k = 2; k < s.size(); ++k) if (s[k] && s[k-1] && s[k-2]) { a2 += (s[k]->joints[i].p_D - 2*s[k-1]->joints[i].p_D + s[k-2]->joints[i].p_D).squaredNorm(); ++n; }
      std::cout << " " << core::joint_name(core::joint_at(i)).substr(0, 6) << "=" << int(std::sqrt(a2 / n) * 1000);
    }
    std::cout << "\n";
  }
}
TEST(Experiment, Angles) {
  if (!std::getenv("ANGLES")) GTEST_SKIP();
  auto in = io::read_ntu_skeleton(test::shared_data() / "ntu_skeleton" / std::getenv("ANGLES"));
  track::TrackerOptions o;
  o.filter.kalman.accel_scale = 0.1;
  o.filter.kalman.gate_chi2 = 1e9;
  track::Tracker t(o);
  (void)t.prepare(*in);
  int k = 0;
  for (auto& f : in->frames) {
    auto tf = t.update(f);
    auto& b = tf.bodies[0];
    auto J = [&](core::JointId j) { auto& a = b.pose.angles[core::index(j)]; return std::to_string(int(a.s1_deg)) + "," + std::to_string(int(a.s2_deg)) + "," + std::to_string(int(a.twist_deg)); };
    std::cout << k++ << " hipL " << J(core::JointId::HipLeft) << " kneeL " << J(core::JointId::KneeLeft) << " ankL " << J(core::JointId::AnkleLeft) << " viol " << b.violations_in << " ankle " << b.body[core::JointId::AnkleLeft].p_D.transpose() << "\n";
  }
}
