#include "sdf.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace anatomirror::anatomy::detail {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double exterior_distance(const Box3& b, const Vec3& p) {
  const Vec3 d = (b.min() - p).cwiseMax(p - b.max()).cwiseMax(0.0);
  return d.norm();
}

/// Polynomial smooth minimum (Quilez): equals min(a, b) where |a − b| ≥ k.
double smin(double a, double b, double k) {
  if (k <= 0) return std::min(a, b);
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}
double smax(double a, double b, double k) { return -smin(-a, -b, k); }

Box3 box_around(const Vec3& c, double r) { return Box3(c - Vec3::Constant(r), c + Vec3::Constant(r)); }

Box3 grown(Box3 b, double d) {
  b.min() -= Vec3::Constant(d);
  b.max() += Vec3::Constant(d);
  return b;
}

class SphereField : public Field {
 public:
  SphereField(const Vec3& c, double r) : c_(c), r_(r) { box = box_around(c, r); }
  double eval(const Vec3& p) const override { return (p - c_).norm() - r_; }

 private:
  Vec3 c_;
  double r_;
};

class EllipsoidField : public Field {
 public:
  EllipsoidField(const Vec3& c, const Vec3& r, const Mat3& R) : c_(c), r_(r), Rt_(R.transpose()) {
    Vec3 half = Vec3::Zero();
    for (int k = 0; k < 3; ++k) half += (R.col(k) * r[k]).cwiseAbs();
    box = Box3(c - half, c + half);
  }
  double eval(const Vec3& p) const override {
    const Vec3 q = Rt_ * (p - c_);
    const double k0 = q.cwiseQuotient(r_).norm();
    const double k1 = q.cwiseQuotient(r_.cwiseProduct(r_)).norm();
    if (k1 < 1e-12) return -r_.minCoeff();
    return k0 * (k0 - 1.0) / k1;
  }

 private:
  Vec3 c_, r_;
  Mat3 Rt_;
};

class RoundConeField : public Field {
 public:
  RoundConeField(const Vec3& a, const Vec3& b, double ra, double rb) : a_(a), b_(b), ra_(ra), rb_(rb) {
    box = box_around(a, ra).extend(box_around(b, rb));
  }
  double eval(const Vec3& p) const override {
    // Quilez, sdRoundCone(p, a, b, r1, r2).
    const Vec3 ba = b_ - a_;
    const double l2 = ba.squaredNorm();
    const double rr = ra_ - rb_;
    const double a2 = l2 - rr * rr;
    if (l2 < 1e-14 || a2 <= 1e-14) {  // one sphere swallows the other
      return std::min((p - a_).norm() - ra_, (p - b_).norm() - rb_);
    }
    const double il2 = 1.0 / l2;
    const Vec3 pa = p - a_;
    const double y = pa.dot(ba);
    const double z = y - l2;
    const double x2 = (pa * l2 - ba * y).squaredNorm();
    const double y2 = y * y * l2;
    const double z2 = z * z * l2;
    const double k = (rr > 0 ? 1.0 : (rr < 0 ? -1.0 : 0.0)) * rr * rr * x2;
    if ((z > 0 ? 1.0 : -1.0) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - rb_;
    if ((y > 0 ? 1.0 : -1.0) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - ra_;
    return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - ra_;
  }

 private:
  Vec3 a_, b_;
  double ra_, rb_;
};

class RoundedBoxField : public Field {
 public:
  RoundedBoxField(const Vec3& c, const Vec3& half, const Mat3& R, double r)
      : c_(c), half_(half), Rt_(R.transpose()), r_(std::min(r, half.minCoeff())) {
    Vec3 h = Vec3::Zero();
    for (int k = 0; k < 3; ++k) h += (R.col(k) * half[k]).cwiseAbs();
    box = Box3(c - h, c + h);
  }
  double eval(const Vec3& p) const override {
    const Vec3 q = (Rt_ * (p - c_)).cwiseAbs() - half_ + Vec3::Constant(r_);
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - r_;
  }

 private:
  Vec3 c_, half_;
  Mat3 Rt_;
  double r_;
};

class UnionField : public Field {
 public:
  UnionField(std::vector<Shape> parts, double k) : parts_(std::move(parts)), k_(k) {
    for (const auto& s : parts_) box.extend(s->box);
  }
  double eval(const Vec3& p) const override {
    // Culling by box distance: a part whose box is farther than the current value + k cannot
    // change the union near its surface (its field is at least that far, up to the bound).
    double best_lb = kInf;
    std::size_t first = 0;
    // Bounds on the stack, per call: a union nested in another (directly or through offset,
    // subtract, scaled) must not overwrite its caller's bounds.
    constexpr std::size_t kSmall = 64;
    double lb_small[kSmall];
    std::vector<double> lb_big;
    double* lb = lb_small;
    if (parts_.size() > kSmall) {
      lb_big.resize(parts_.size());
      lb = lb_big.data();
    }
    for (std::size_t i = 0; i < parts_.size(); ++i) {
      lb[i] = exterior_distance(parts_[i]->box, p);
      if (lb[i] < best_lb) {
        best_lb = lb[i];
        first = i;
      }
    }
    double d = parts_[first]->eval(p);
    for (std::size_t i = 0; i < parts_.size(); ++i) {
      if (i == first || lb[i] > d + k_) continue;
      d = smin(d, parts_[i]->eval(p), k_);
    }
    return d;
  }

 private:
  std::vector<Shape> parts_;
  double k_;
};

class SubtractField : public Field {
 public:
  SubtractField(Shape a, Shape b, double k) : a_(std::move(a)), b_(std::move(b)), k_(k) { box = a_->box; }
  double eval(const Vec3& p) const override {
    const double da = a_->eval(p);
    if (exterior_distance(b_->box, p) > std::abs(da) + k_) return da;
    return smax(da, -b_->eval(p), k_);
  }

 private:
  Shape a_, b_;
  double k_;
};

class IntersectField : public Field {
 public:
  IntersectField(Shape a, Shape b, double k) : a_(std::move(a)), b_(std::move(b)), k_(k) {
    box = a_->box.intersection(b_->box);
    if (box.isEmpty()) box = a_->box;
  }
  double eval(const Vec3& p) const override { return smax(a_->eval(p), b_->eval(p), k_); }

 private:
  Shape a_, b_;
  double k_;
};

class OffsetField : public Field {
 public:
  OffsetField(Shape a, double d, bool shell) : a_(std::move(a)), d_(d), shell_(shell) {
    box = grown(a_->box, std::max(d, 0.0));
  }
  double eval(const Vec3& p) const override {
    const double v = a_->eval(p);
    return shell_ ? std::abs(v) - d_ : v - d_;
  }

 private:
  Shape a_;
  double d_;
  bool shell_;
};

class ScaledField : public Field {
 public:
  ScaledField(Shape a, const Vec3& c, const Vec3& s, const Mat3& R)
      : a_(std::move(a)), c_(c), R_(R), s_(s), min_s_(s.minCoeff()) {
    const Box3& b = a_->box;
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 p = b.corner(static_cast<Box3::CornerType>(corner));
      box.extend(forward(p));
    }
  }
  double eval(const Vec3& p) const override {
    const Vec3 q = c_ + R_ * (R_.transpose() * (p - c_)).cwiseQuotient(s_);
    return a_->eval(q) * min_s_;
  }

 private:
  Vec3 forward(const Vec3& p) const { return c_ + R_ * (R_.transpose() * (p - c_)).cwiseProduct(s_); }
  Shape a_;
  Vec3 c_;
  Mat3 R_;
  Vec3 s_;
  double min_s_;
};

class DisplacedField : public Field {
 public:
  DisplacedField(Shape a, std::function<double(const Vec3&)> bump, double m)
      : a_(std::move(a)), bump_(std::move(bump)), m_(m) {
    box = grown(a_->box, m);
  }
  double eval(const Vec3& p) const override {
    const double v = a_->eval(p);
    if (std::abs(v) > 3 * m_) return v;  // far from the surface the bump cannot flip the sign
    return v + bump_(p);
  }

 private:
  Shape a_;
  std::function<double(const Vec3&)> bump_;
  double m_;
};

class MirrorField : public Field {
 public:
  explicit MirrorField(Shape a) : a_(std::move(a)) {
    const Box3& b = a_->box;
    box = Box3(Vec3(-b.max().x(), b.min().y(), b.min().z()), Vec3(-b.min().x(), b.max().y(), b.max().z()));
  }
  double eval(const Vec3& p) const override { return a_->eval(Vec3(-p.x(), p.y(), p.z())); }

 private:
  Shape a_;
};

}  // namespace

Shape sphere(const Vec3& c, double r) { return std::make_shared<SphereField>(c, r); }
Shape ellipsoid(const Vec3& c, const Vec3& radii, const Mat3& R) {
  return std::make_shared<EllipsoidField>(c, radii, R);
}
Shape round_cone(const Vec3& a, const Vec3& b, double ra, double rb) {
  return std::make_shared<RoundConeField>(a, b, ra, rb);
}
Shape rounded_box(const Vec3& c, const Vec3& half, const Mat3& R, double rounding) {
  return std::make_shared<RoundedBoxField>(c, half, R, rounding);
}

Shape tube(const std::vector<Vec3>& points, const std::vector<double>& radii, double k) {
  std::vector<Shape> parts;
  if (points.size() == 1) return sphere(points[0], radii.at(0));
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    parts.push_back(round_cone(points[i], points[i + 1], radii.at(i), radii.at(i + 1)));
  }
  return unite(std::move(parts), k);
}

Shape flat_tube(const std::vector<Vec3>& points, const std::vector<double>& radii, const Vec3& thin_dir,
                double flatten, double k) {
  Vec3 c = Vec3::Zero();
  for (const auto& p : points) c += p;
  c /= static_cast<double>(std::max<std::size_t>(points.size(), 1));
  const Vec3 n = thin_dir.normalized();
  // Stretch the centreline along n by 1/flatten, build a round tube, squash it back.
  std::vector<Vec3> stretched;
  for (const auto& p : points) stretched.push_back(p + (1.0 / flatten - 1.0) * (p - c).dot(n) * n);
  Mat3 R;
  Vec3 u = n.unitOrthogonal();
  R.col(0) = n;
  R.col(1) = u;
  R.col(2) = n.cross(u);
  return scaled(tube(stretched, radii, k), c, Vec3(flatten, 1.0, 1.0), R);
}

Shape unite(std::vector<Shape> parts, double k) {
  if (parts.size() == 1) return parts[0];
  return std::make_shared<UnionField>(std::move(parts), k);
}
Shape subtract(Shape a, Shape b, double k) { return std::make_shared<SubtractField>(std::move(a), std::move(b), k); }
Shape intersect(Shape a, Shape b, double k) {
  return std::make_shared<IntersectField>(std::move(a), std::move(b), k);
}
Shape offset(Shape a, double d) { return std::make_shared<OffsetField>(std::move(a), d, false); }
Shape shell(Shape a, double t) { return std::make_shared<OffsetField>(std::move(a), t, true); }
Shape scaled(Shape a, const Vec3& centre, const Vec3& s, const Mat3& R) {
  return std::make_shared<ScaledField>(std::move(a), centre, s, R);
}
Shape displaced(Shape a, std::function<double(const Vec3&)> bump, double max_abs_bump) {
  return std::make_shared<DisplacedField>(std::move(a), std::move(bump), max_abs_bump);
}
Shape mirror_x(Shape a) { return std::make_shared<MirrorField>(std::move(a)); }

Mesh mesh_shape(const Shape& shape, double h, int smooth) {
  Mesh mesh;
  if (!shape || shape->box.isEmpty() || !(h > 0)) return mesh;
  // Keep grids bounded: coarsen h rather than run out of memory on a huge box.
  const Vec3 extent = shape->box.sizes() + Vec3::Constant(4 * h);
  constexpr double kMaxPoints = 24e6;
  while ((extent / h).prod() > kMaxPoints) h *= 1.25;
  const Vec3 origin = shape->box.min() - Vec3::Constant(2 * h);
  const int nx = static_cast<int>(std::ceil(extent.x() / h)) + 1;
  const int ny = static_cast<int>(std::ceil(extent.y() / h)) + 1;
  const int nz = static_cast<int>(std::ceil(extent.z() / h)) + 1;
  auto gi = [&](int i, int j, int k) { return (static_cast<std::size_t>(k) * ny + j) * nx + i; };
  auto point = [&](int i, int j, int k) { return Vec3(origin + h * Vec3(i, j, k)); };

  std::vector<float> f(static_cast<std::size_t>(nx) * ny * nz);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) f[gi(i, j, k)] = static_cast<float>(shape->eval(point(i, j, k)));

  // One vertex per cell with a sign change: the mean of its edge crossings.
  std::vector<int> cell_vertex(f.size(), -1);
  static constexpr int kCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0},
                                        {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  static constexpr int kEdge[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                       {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  for (int k = 0; k + 1 < nz; ++k) {
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        float v[8];
        int inside = 0;
        for (int c = 0; c < 8; ++c) {
          v[c] = f[gi(i + kCorner[c][0], j + kCorner[c][1], k + kCorner[c][2])];
          inside += v[c] < 0 ? 1 : 0;
        }
        if (inside == 0 || inside == 8) continue;
        Vec3 sum = Vec3::Zero();
        int n = 0;
        for (const auto& e : kEdge) {
          const float a = v[e[0]], b = v[e[1]];
          if ((a < 0) == (b < 0)) continue;
          const double t = a / (a - b);
          const Vec3 pa(kCorner[e[0]][0], kCorner[e[0]][1], kCorner[e[0]][2]);
          const Vec3 pb(kCorner[e[1]][0], kCorner[e[1]][1], kCorner[e[1]][2]);
          sum += pa + t * (pb - pa);
          ++n;
        }
        cell_vertex[gi(i, j, k)] = static_cast<int>(mesh.positions.size());
        mesh.positions.push_back((point(i, j, k) + h * sum / n).cast<float>());
      }
    }
  }

  // One quad per grid edge with a sign change, joining the four cells around it, facing out.
  auto quad = [&](int c0, int c1, int c2, int c3, bool flip) {
    if (c0 < 0 || c1 < 0 || c2 < 0 || c3 < 0) return;
    if (flip) std::swap(c1, c3);
    const auto& p = mesh.positions;
    const bool diag02 = (p[c0] - p[c2]).squaredNorm() <= (p[c1] - p[c3]).squaredNorm();
    auto U = [](int x) { return static_cast<std::uint32_t>(x); };
    if (diag02) {
      mesh.triangles.push_back({U(c0), U(c1), U(c2)});
      mesh.triangles.push_back({U(c0), U(c2), U(c3)});
    } else {
      mesh.triangles.push_back({U(c0), U(c1), U(c3)});
      mesh.triangles.push_back({U(c1), U(c2), U(c3)});
    }
  };
  auto cv = [&](int i, int j, int k) { return cell_vertex[gi(i, j, k)]; };
  for (int k = 1; k + 1 < nz; ++k) {
    for (int j = 1; j + 1 < ny; ++j) {
      for (int i = 1; i + 1 < nx; ++i) {
        const bool in0 = f[gi(i, j, k)] < 0;
        if (in0 != (f[gi(i + 1, j, k)] < 0)) {  // x edge: cells around in the (y, z) plane
          quad(cv(i, j - 1, k - 1), cv(i, j, k - 1), cv(i, j, k), cv(i, j - 1, k), !in0);
        }
        if (in0 != (f[gi(i, j + 1, k)] < 0)) {  // y edge: (z, x) plane
          quad(cv(i - 1, j, k - 1), cv(i - 1, j, k), cv(i, j, k), cv(i, j, k - 1), !in0);
        }
        if (in0 != (f[gi(i, j, k + 1)] < 0)) {  // z edge: (x, y) plane
          quad(cv(i - 1, j - 1, k), cv(i, j - 1, k), cv(i, j, k), cv(i - 1, j, k), !in0);
        }
      }
    }
  }

  auto gradient = [&](const Vec3& p) {
    const double e = 0.5 * h;
    Vec3 g(shape->eval(p + Vec3(e, 0, 0)) - shape->eval(p - Vec3(e, 0, 0)),
           shape->eval(p + Vec3(0, e, 0)) - shape->eval(p - Vec3(0, e, 0)),
           shape->eval(p + Vec3(0, 0, e)) - shape->eval(p - Vec3(0, 0, e)));
    const double n = g.norm();
    return n > 0 ? Vec3(g / n) : Vec3(0, 1, 0);
  };

  // Laplacian smoothing, each pass pulled back onto the surface along the gradient.
  for (int pass = 0; pass < smooth; ++pass) {
    std::vector<Vec3> acc(mesh.positions.size(), Vec3::Zero());
    std::vector<int> cnt(mesh.positions.size(), 0);
    for (const auto& t : mesh.triangles) {
      for (int e = 0; e < 3; ++e) {
        const auto a = t[e], b = t[(e + 1) % 3];
        acc[a] += mesh.positions[b].cast<double>();
        acc[b] += mesh.positions[a].cast<double>();
        ++cnt[a];
        ++cnt[b];
      }
    }
    for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
      if (cnt[v] == 0) continue;
      Vec3 p = 0.5 * mesh.positions[v].cast<double>() + 0.5 * acc[v] / cnt[v];
      p -= shape->eval(p) * gradient(p);
      mesh.positions[v] = p.cast<float>();
    }
  }

  mesh.normals.resize(mesh.positions.size());
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    mesh.normals[v] = gradient(mesh.positions[v].cast<double>()).cast<float>();
  }
  // Drop vertices no quad used (cells at the grid border).
  std::vector<int> remap(mesh.positions.size(), -1);
  for (const auto& t : mesh.triangles)
    for (auto v : t) remap[v] = 0;
  Mesh out;
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    if (remap[v] < 0) continue;
    remap[v] = static_cast<int>(out.positions.size());
    out.positions.push_back(mesh.positions[v]);
    out.normals.push_back(mesh.normals[v]);
  }
  for (const auto& t : mesh.triangles) {
    out.triangles.push_back({static_cast<std::uint32_t>(remap[t[0]]), static_cast<std::uint32_t>(remap[t[1]]),
                             static_cast<std::uint32_t>(remap[t[2]])});
  }
  return out;
}

}  // namespace anatomirror::anatomy::detail
