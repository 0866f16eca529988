#pragma once
/// \file
/// Private implicit shapes for the soft tissues (skin, muscles, organs), on top of sdf.hpp:
///  - `loft`: a tube through elliptic sections (centre, semi-axes, orientation), the building
///    block of limbs, the trunk and fusiform muscles;
///  - `sheet`: a layer of varying thickness just under a wall surface (the skin), cut to a
///    polygon drawn in cylindrical coordinates (angle, height) around a vertical axis: the flat
///    trunk muscles (pectoralis, latissimus, trapezius, obliques) follow the body's curvature.
/// Both return bounds of the distance (negative inside, m), as sdf.hpp's primitives do.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "sdf.hpp"

namespace anatomirror::anatomy::detail::soft {

using Vec2 = Eigen::Vector2d;

inline constexpr double kDeg = std::numbers::pi / 180.0;

/// One cross-section of a loft: an ellipse centred at `c` with semi-axis `a` along `u`
/// (made perpendicular to the loft's axis) and `b` along axis × u, m.
struct Section {
  Vec3 c;
  double a;
  double b;
  Vec3 u = Vec3::UnitX();
};

/// Ellipsoid distance bound (Quilez): q in the ellipsoid's axes, radii r.
inline double ellipsoid_bound(const Vec3& q, const Vec3& r) {
  const double k0 = q.cwiseQuotient(r).norm();
  const double k1 = q.cwiseQuotient(r.cwiseProduct(r)).norm();
  if (k1 < 1e-12) return -r.minCoeff();
  return k0 * (k0 - 1.0) / k1;
}

inline double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

/// Lofted elliptic tube: each pair of consecutive sections is joined by a frustum whose section
/// is interpolated linearly; the ends are closed by half-ellipsoids of axial radius min(a, b).
/// Consecutive pieces are merged with a smooth minimum of width k.
class LoftField final : public Field {
 public:
  LoftField(const std::vector<Section>& s, double k) : k_(k) {
    for (std::size_t i = 0; i + 1 < s.size(); ++i) {
      Piece p;
      p.A = s[i].c;
      const Vec3 d = s[i + 1].c - s[i].c;
      p.L = std::max(d.norm(), 1e-9);
      p.d = d / p.L;
      p.a0 = s[i].a;
      p.b0 = s[i].b;
      p.a1 = s[i + 1].a;
      p.b1 = s[i + 1].b;
      p.u0 = s[i].u;
      p.u1 = s[i + 1].u;
      pieces_.push_back(p);
    }
    for (const auto& q : s) {
      const double r = std::max(q.a, q.b);
      box.extend(Box3(q.c - Vec3::Constant(r), q.c + Vec3::Constant(r)));
    }
  }
  double eval(const Vec3& p) const override {
    double best = 1e9;
    for (const Piece& piece : pieces_) {
      const Vec3 w0 = p - piece.A;
      const double t = std::clamp(w0.dot(piece.d) / piece.L, 0.0, 1.0);
      const double a = piece.a0 + t * (piece.a1 - piece.a0);
      const double b = piece.b0 + t * (piece.b1 - piece.b0);
      Vec3 u = piece.u0 + t * (piece.u1 - piece.u0);
      u -= u.dot(piece.d) * piece.d;
      const double un = u.norm();
      u = un > 1e-9 ? Vec3(u / un) : piece.d.unitOrthogonal();
      const Vec3 v = piece.d.cross(u);
      const Vec3 w = w0 - t * piece.L * piece.d;
      const double f = ellipsoid_bound(Vec3(w.dot(u), w.dot(v), w.dot(piece.d)), Vec3(a, b, std::min(a, b)));
      if (k_ <= 0 || best > 1e8) {
        best = std::min(best, f);
      } else {
        const double h = std::max(k_ - std::abs(best - f), 0.0) / k_;
        best = std::min(best, f) - h * h * k_ * 0.25;
      }
    }
    return best;
  }

 private:
  struct Piece {
    Vec3 A, d, u0, u1;
    double L, a0, b0, a1, b1;
  };
  std::vector<Piece> pieces_;
  double k_;
};

inline Shape loft(const std::vector<Section>& sections, double k = 0.0) {
  if (sections.size() == 1) {
    const Section& s = sections[0];
    return ellipsoid(s.c, Vec3(s.a, s.b, std::min(s.a, s.b)));
  }
  return std::make_shared<LoftField>(sections, k);
}

/// Smooth union (polynomial smooth minimum of width k, as sdf.hpp's unite) that is safe to
/// nest: sdf.cpp's UnionField keeps its culling bounds in one thread_local buffer shared by all
/// unions, so a union evaluated inside another one overwrites its parent's bounds (seen as
/// inside-out patches where limbs meet the trunk). This one culls with bounds recomputed on the
/// fly and keeps no state.
class NestableUnion final : public Field {
 public:
  NestableUnion(std::vector<Shape> parts, double k) : parts_(std::move(parts)), k_(k) {
    for (const auto& s : parts_) box.extend(s->box);
  }
  double eval(const Vec3& p) const override {
    auto lower_bound = [&p](const Box3& b) {
      return (b.min() - p).cwiseMax(p - b.max()).cwiseMax(0.0).norm();
    };
    std::size_t first = 0;
    double best_lb = 1e18;
    for (std::size_t i = 0; i < parts_.size(); ++i) {
      const double lb = lower_bound(parts_[i]->box);
      if (lb < best_lb) {
        best_lb = lb;
        first = i;
      }
    }
    double d = parts_[first]->eval(p);
    for (std::size_t i = 0; i < parts_.size(); ++i) {
      if (i == first || lower_bound(parts_[i]->box) > d + k_) continue;
      const double f = parts_[i]->eval(p);
      if (k_ <= 0) {
        d = std::min(d, f);
      } else {
        const double h = std::max(k_ - std::abs(d - f), 0.0) / k_;
        d = std::min(d, f) - h * h * k_ * 0.25;
      }
    }
    return d;
  }

 private:
  std::vector<Shape> parts_;
  double k_;
};

inline Shape merge(std::vector<Shape> parts, double k = 0.0) {
  if (parts.size() == 1) return parts[0];
  return std::make_shared<NestableUnion>(std::move(parts), k);
}

/// sdf.hpp's tube on the nestable union.
inline Shape pipe(const std::vector<Vec3>& points, const std::vector<double>& radii, double k = 0.0) {
  if (points.size() == 1) return sphere(points[0], radii.at(0));
  std::vector<Shape> parts;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    parts.push_back(round_cone(points[i], points[i + 1], radii.at(i), radii.at(i + 1)));
  }
  return merge(std::move(parts), k);
}

/// Signed distance to a simple polygon in the plane (Quilez, sdPolygon), negative inside.
inline double polygon_distance(const std::vector<Vec2>& v, const Vec2& p) {
  double d = (p - v[0]).squaredNorm();
  double s = 1.0;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i, ++i) {
    const Vec2 e = v[j] - v[i];
    const Vec2 w = p - v[i];
    const Vec2 b = w - e * std::clamp(w.dot(e) / e.dot(e), 0.0, 1.0);
    d = std::min(d, b.squaredNorm());
    const bool c1 = p.y() >= v[i].y(), c2 = p.y() < v[j].y(), c3 = e.x() * w.y() > e.y() * w.x();
    if ((c1 && c2 && c3) || (!c1 && !c2 && !c3)) s = -s;
  }
  return s * std::sqrt(d);
}

/// Cylindrical chart around the vertical axis x = 0, z = z_axis: angle φ from the front (−z),
/// positive toward the subject's right (+x), times `radius` so that the chart is in metres.
struct Chart {
  double z_axis = 0.0;
  double radius = 0.14;
  Vec2 map(const Vec3& p) const { return Vec2(std::atan2(p.x(), -(p.z() - z_axis)) * radius, p.y()); }
};

/// A muscle sheet under a wall surface: depth below the wall within [gap, gap + thickness],
/// thickness ramping from `edge` at the outline to `thick` `ramp` metres inside it; the outline
/// is a polygon of (angle°, height m) in `chart`.
class SheetField final : public Field {
 public:
  SheetField(Shape wall, const Chart& chart, const std::vector<Vec2>& outline_deg_y, double gap, double thick,
             double edge, double ramp)
      : wall_(std::move(wall)), chart_(chart), gap_(gap), thick_(thick), edge_(edge), ramp_(ramp) {
    double phi_lo = 1e9, phi_hi = -1e9, y_lo = 1e9, y_hi = -1e9;
    for (const Vec2& q : outline_deg_y) {
      outline_.emplace_back(q.x() * kDeg * chart.radius, q.y());
      phi_lo = std::min(phi_lo, q.x() * kDeg);
      phi_hi = std::max(phi_hi, q.x() * kDeg);
      y_lo = std::min(y_lo, q.y());
      y_hi = std::max(y_hi, q.y());
    }
    // Box: the wedge of the wall's box between the outline's angles and heights.
    const Box3& wb = wall_->box;
    const double R = std::max({std::abs(wb.min().x()), std::abs(wb.max().x()), std::abs(wb.min().z() - chart.z_axis),
                               std::abs(wb.max().z() - chart.z_axis)}) * 1.2;
    const double margin = 0.01;
    for (int i = 0; i <= 16; ++i) {
      const double phi = phi_lo + (phi_hi - phi_lo) * i / 16.0;
      for (double r : {0.0, R}) {
        const Vec3 q(r * std::sin(phi), 0, chart.z_axis - r * std::cos(phi));
        box.extend(Vec3(q.x(), y_lo - margin, q.z()));
        box.extend(Vec3(q.x(), y_hi + margin, q.z()));
      }
    }
    box = box.intersection(Box3(wb.min() - Vec3::Constant(margin), wb.max() + Vec3::Constant(margin)));
  }
  double eval(const Vec3& p) const override {
    const double fp = polygon_distance(outline_, chart_.map(p));
    if (fp > 0.02) return fp;  // far outside the outline: the wall is not needed for the sign
    const double depth = -wall_->eval(p);
    const double t = edge_ + (thick_ - edge_) * smoothstep(0.0, ramp_, -fp);
    return std::max({gap_ - depth, depth - (gap_ + t), fp});
  }

 private:
  Shape wall_;
  Chart chart_;
  std::vector<Vec2> outline_;
  double gap_, thick_, edge_, ramp_;
};

inline Shape sheet(Shape wall, const Chart& chart, const std::vector<Vec2>& outline_deg_y, double gap, double thick,
                   double edge, double ramp) {
  return std::make_shared<SheetField>(std::move(wall), chart, outline_deg_y, gap, thick, edge, ramp);
}

}  // namespace anatomirror::anatomy::detail::soft
