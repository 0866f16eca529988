#pragma once
// Deterministic random variates for the virtual Kinect: the same seed gives the same subject,
// motion noise and images on every standard library (uniforms from the raw 64-bit engine,
// normals by Box–Muller, never <random>'s distributions, whose algorithms differ).

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace anatomirror::kinect::detail {

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

class Random {
 public:
  /// `stream` separates independent uses of one seed (subject, depth noise, …).
  Random(std::uint64_t seed, std::uint64_t stream) : engine_(splitmix64(seed ^ splitmix64(stream))) {}
  /// Uniform in [0, 1), 53 bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Standard normal.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0.0;
    do u = uniform(); while (u <= 0.0);
    const double v = uniform();
    const double r = std::sqrt(-2.0 * std::log(u));
    spare_ = r * std::sin(2.0 * std::numbers::pi * v);
    has_spare_ = true;
    return r * std::cos(2.0 * std::numbers::pi * v);
  }
  double normal(double mean, double sd) { return mean + sd * normal(); }
  /// Normal, clamped to mean ± k·sd.
  double clamped_normal(double mean, double sd, double k) {
    const double x = normal();
    return mean + sd * (x < -k ? -k : (x > k ? k : x));
  }
  std::uint64_t bits() { return engine_(); }
  /// Integer in [0, n).
  int below(int n) { return static_cast<int>(uniform() * n) % (n > 0 ? n : 1); }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace anatomirror::kinect::detail
