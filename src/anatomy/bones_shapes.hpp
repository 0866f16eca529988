#pragma once
/// \file
/// Private helpers of generate_bones.cpp: a few shapes the SDF toolkit lacks (rounded
/// triangles for the flat bones, elliptic cylinders for vertebral bodies), a centripetal
/// Catmull-Rom spline for curved bones (ribs, clavicle, costal cartilages), and local frames.
/// Positions in frame A, metres.

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "sdf.hpp"

namespace anatomirror::anatomy::detail::bones {

/// Orthonormal frame whose y column is `y_axis` and whose z column is `z_hint` made
/// orthogonal to it; x = y × z (right-handed, so y up and z back give x right).
inline Mat3 basis(const Vec3& y_axis, const Vec3& z_hint) {
  const Vec3 y = y_axis.normalized();
  Vec3 z = z_hint - z_hint.dot(y) * y;
  z = z.norm() > 1e-9 ? Vec3(z.normalized()) : Vec3(y.unitOrthogonal());
  Mat3 R;
  R.col(0) = y.cross(z);
  R.col(1) = y;
  R.col(2) = z;
  return R;
}

/// Distance to a solid triangle minus r: a plate of thickness 2r with rounded edges
/// (closest point on a triangle: Ericson, "Real-Time Collision Detection" §5.1.5).
class TriangleField : public Field {
 public:
  TriangleField(const Vec3& a, const Vec3& b, const Vec3& c, double r) : a_(a), b_(b), c_(c), r_(r) {
    box = Box3(a);
    box.extend(b);
    box.extend(c);
    box.min() -= Vec3::Constant(r);
    box.max() += Vec3::Constant(r);
  }
  double eval(const Vec3& p) const override { return (p - closest(p)).norm() - r_; }

 private:
  Vec3 closest(const Vec3& p) const {
    const Vec3 ab = b_ - a_, ac = c_ - a_, ap = p - a_;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return a_;
    const Vec3 bp = p - b_;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return b_;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a_ + ab * (d1 / (d1 - d3));
    const Vec3 cp = p - c_;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return c_;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a_ + ac * (d2 / (d2 - d6));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b_ + (c_ - b_) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    const double denom = va + vb + vc;
    if (std::abs(denom) < 1e-18) return a_;  // degenerate triangle
    return a_ + ab * (vb / denom) + ac * (vc / denom);
  }
  Vec3 a_, b_, c_;
  double r_;
};

inline Shape plate(const Vec3& a, const Vec3& b, const Vec3& c, double r) {
  return std::make_shared<TriangleField>(a, b, c, r);
}
/// Quadrilateral plate a-b-c-d (two triangles).
inline Shape plate4(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, double r, double k = 0.0) {
  return unite(plate(a, b, c, r), plate(a, c, d, r), k);
}

/// Elliptic cylinder (a vertebral body): centre c, axis R.col(1), half height hh, semi-axes
/// w along R.col(0) and d along R.col(2); rim rounded by `round`.
inline Shape elliptic_cylinder(const Vec3& c, const Mat3& R, double w, double d, double hh, double round) {
  const Vec3 ax = R.col(1);
  const double reach = hh + w;  // capsule caps well outside the slab
  Shape column = scaled(capsule(c - ax * reach, c + ax * reach, w), c, Vec3(1.0, 1.0, d / w), R);
  Shape slab = rounded_box(c, Vec3(w * 1.5, hh, d * 1.5), R, 0.0);
  return intersect(column, slab, round);
}

/// Centripetal-ish Catmull-Rom through `p` (end tangents by reflection), `n` samples per span.
inline std::vector<Vec3> spline(const std::vector<Vec3>& p, int n) {
  if (p.size() < 3 || n < 2) return p;
  std::vector<Vec3> out;
  const std::size_t m = p.size();
  for (std::size_t i = 0; i + 1 < m; ++i) {
    const Vec3 p0 = i == 0 ? Vec3(2 * p[0] - p[1]) : p[i - 1];
    const Vec3 p1 = p[i], p2 = p[i + 1];
    const Vec3 p3 = i + 2 < m ? p[i + 2] : Vec3(2 * p[m - 1] - p[m - 2]);
    for (int s = 0; s < n; ++s) {
      const double t = static_cast<double>(s) / n, t2 = t * t, t3 = t2 * t;
      out.push_back(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 +
                           (-p0 + 3 * p1 - 3 * p2 + p3) * t3));
    }
  }
  out.push_back(p.back());
  return out;
}

/// Radii for a spline of `count` samples, linear from the control radii (one per control point).
inline std::vector<double> spline_radii(const std::vector<double>& r, std::size_t count) {
  std::vector<double> out(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double u = count > 1 ? static_cast<double>(i) / static_cast<double>(count - 1) * (r.size() - 1) : 0.0;
    const std::size_t k = std::min(static_cast<std::size_t>(u), r.size() - 2);
    const double t = u - static_cast<double>(k);
    out[i] = r[k] * (1 - t) + r[k + 1] * t;
  }
  return out;
}

/// A smooth tube through control points (spline), radii interpolated along it.
inline Shape curved_tube(const std::vector<Vec3>& ctrl, const std::vector<double>& radii, int n = 4, double k = 0.0) {
  const auto pts = spline(ctrl, n);
  return tube(pts, spline_radii(radii, pts.size()), k);
}
/// A flattened smooth tube (ribs, clavicle): sections squashed by `flatten` along `thin_dir`.
inline Shape curved_flat_tube(const std::vector<Vec3>& ctrl, const std::vector<double>& radii, const Vec3& thin_dir,
                              double flatten, int n = 4) {
  const auto pts = spline(ctrl, n);
  return flat_tube(pts, spline_radii(radii, pts.size()), thin_dir, flatten);
}

}  // namespace anatomirror::anatomy::detail::bones
