// Internal anatomy transfer (calibrate/anatomy_transfer.hpp): paper §2.3 after Ali-Hamadi et
// al. 2013. Everything here is in the model's frame A at the bind pose, metres.
#include "anatomirror/calibrate/anatomy_transfer.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

namespace anatomirror::calibrate {

using anatomy::System;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::Vector3f;
using Triangle = std::array<std::uint32_t, 3>;

namespace {

constexpr int kMarginVoxels = 2;                // empty voxels around the skin's box
constexpr double kSkinSampleSpacing = 0.5;      // voxels between the skin's samples
constexpr std::size_t kMaxVoxels = 10'000'000;  // ~110 bytes each
// Weights of the bone frames' translation solve, relative to following the field (1): a joint
// point held in place, and two touching bones held together.
constexpr double kPinStiffness = 1e4, kContactStiffness = 1e2;
constexpr double kHeadShare = 0.15;   // share of a bone's length whose vertices make a head frame
constexpr double kFitSpread = 0.002;  // m: the frame fits lean to the identity below this spread
constexpr double kMinScale = 0.5, kMaxScale = 2.0;
constexpr double kJointSearch = 0.05;  // m: the farthest a joint's bones are looked for (as check_bones)
// m: bones of adjacent segments that touch nearer than this to their joint are held there; farther
// (the scapula on the ribs) they only stay together.
constexpr double kPinRadius = 0.06;
constexpr double kPatch = 0.002;  // m: how much farther than the nearest a contact patch reaches

std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return ec == std::errc{} ? std::string(buf.data(), end) : std::string("?");
}

/// The mirror about the sagittal plane x = 0 of A.
const Matrix3d kMirror = Eigen::Vector3d(-1, 1, 1).asDiagonal();

// ---------------------------------------------------------------------------------------------
// Point in a closed surface: crossings of rays along +z, bucketed over (x, y).

/// Twice the signed area of (a, b, q) in the xy plane, with the edge's ends in a canonical order
/// so that the two triangles sharing an edge agree on which side q lies (bit for bit).
double edge_side(const Vector2d& a, const Vector2d& b, const Vector2d& q) {
  const bool swap = b.x() < a.x() || (b.x() == a.x() && b.y() < a.y());
  const Vector2d& u = swap ? b : a;
  const Vector2d& v = swap ? a : b;
  const double s = (v.x() - u.x()) * (q.y() - u.y()) - (v.y() - u.y()) * (q.x() - u.x());
  return swap ? -s : s;
}

/// A closed surface's crossings with vertical rays (along z), its triangles bucketed by their
/// (x, y) boxes: point-in-surface by parity.
class ZRaster {
 public:
  /// `p`: vertex positions, m, A; `tris`: a closed surface (or several disjoint ones).
  ZRaster(const std::vector<Vector3d>& p, const std::vector<Triangle>& tris, double cell) : p_(p), tris_(tris), cell_(cell) {
    lo_ = Vector2d::Constant(std::numeric_limits<double>::max());
    Vector2d hi = Vector2d::Constant(std::numeric_limits<double>::lowest());
    for (const auto& q : p_) {
      lo_ = lo_.cwiseMin(q.head<2>());
      hi = hi.cwiseMax(q.head<2>());
    }
    if (p_.empty()) return;
    nx_ = static_cast<int>((hi.x() - lo_.x()) / cell_) + 1;
    ny_ = static_cast<int>((hi.y() - lo_.y()) / cell_) + 1;
    // Buckets in compressed rows: count, then fill.
    start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
    auto for_cells = [&](const Triangle& t, auto&& f) {
      Vector2d a = p_[t[0]].head<2>(), b = a;
      for (int k = 1; k < 3; ++k) {
        a = a.cwiseMin(p_[t[k]].head<2>());
        b = b.cwiseMax(p_[t[k]].head<2>());
      }
      const int i0 = cell_index(a.x(), lo_.x(), nx_), i1 = cell_index(b.x(), lo_.x(), nx_);
      const int j0 = cell_index(a.y(), lo_.y(), ny_), j1 = cell_index(b.y(), lo_.y(), ny_);
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) f(static_cast<std::size_t>(j) * nx_ + i);
      }
    };
    for (const auto& t : tris_) for_cells(t, [&](std::size_t c) { ++start_[c + 1]; });
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.resize(start_.back());
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (std::uint32_t t = 0; t < tris_.size(); ++t) for_cells(tris_[t], [&](std::size_t c) { items_[fill[c]++] = t; });
  }

  /// Heights z of the surface above and below (x, y), unsorted, appended to `z`.
  void crossings(double x, double y, std::vector<double>& z) const {
    if (nx_ == 0) return;
    const Vector2d q(x, y);
    if (q.x() < lo_.x() || q.y() < lo_.y()) return;
    const int i = static_cast<int>((q.x() - lo_.x()) / cell_), j = static_cast<int>((q.y() - lo_.y()) / cell_);
    if (i >= nx_ || j >= ny_) return;
    const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
    for (std::uint32_t k = start_[c]; k < start_[c + 1]; ++k) {
      const Triangle& t = tris_[items_[k]];
      const Vector3d &a = p_[t[0]], &b = p_[t[1]], &d = p_[t[2]];
      const Vector2d a2 = a.head<2>(), b2 = b.head<2>(), d2 = d.head<2>();
      // Inside when q is strictly on the third vertex's side of each edge; on an edge, the
      // triangle whose third vertex is on the edge's positive side takes it (so q counts once).
      bool in = true;
      const std::array<std::array<const Vector2d*, 3>, 3> edges = {{{&a2, &b2, &d2}, {&b2, &d2, &a2}, {&d2, &a2, &b2}}};
      for (const auto& e : edges) {
        const double sq = edge_side(*e[0], *e[1], q), sw = edge_side(*e[0], *e[1], *e[2]);
        if (sw == 0 || !(sq * sw > 0 || (sq == 0 && sw > 0))) {
          in = false;
          break;
        }
      }
      if (!in) continue;
      const Vector2d e1 = b2 - a2, e2 = d2 - a2, r = q - a2;
      const double det = e1.x() * e2.y() - e1.y() * e2.x();
      const double l1 = (r.x() * e2.y() - r.y() * e2.x()) / det, l2 = (e1.x() * r.y() - e1.y() * r.x()) / det;
      z.push_back(a.z() + l1 * (b.z() - a.z()) + l2 * (d.z() - a.z()));
    }
  }

  /// Whether q is inside: an odd number of crossings above it.
  bool inside(const Vector3d& q) const {
    thread_local std::vector<double> z;
    z.clear();
    crossings(q.x(), q.y(), z);
    return std::count_if(z.begin(), z.end(), [&](double h) { return h > q.z(); }) % 2 == 1;
  }

 private:
  int cell_index(double v, double lo, int n) const { return std::clamp(static_cast<int>((v - lo) / cell_), 0, n - 1); }

  std::vector<Vector3d> p_;
  std::vector<Triangle> tris_;
  double cell_;
  Vector2d lo_;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> start_, items_;
};

// ---------------------------------------------------------------------------------------------
// The voxel grid and its harmonic fields.

/// Voxel centres at origin + h·(i, j, k), x fastest.
struct Grid {
  Vector3d origin = Vector3d::Zero();
  double h = 0.01;
  int nx = 0, ny = 0, nz = 0;
  std::size_t size() const { return static_cast<std::size_t>(nx) * ny * nz; }
  std::size_t at(int i, int j, int k) const { return (static_cast<std::size_t>(k) * ny + j) * nx + i; }
  std::size_t nearest(const Vector3d& p) const {
    const Vector3d f = (p - origin) / h;
    return at(std::clamp(static_cast<int>(std::lround(f.x())), 0, nx - 1),
              std::clamp(static_cast<int>(std::lround(f.y())), 0, ny - 1),
              std::clamp(static_cast<int>(std::lround(f.z())), 0, nz - 1));
  }
  /// Trilinear interpolation of a per-voxel field at p (clamped to the grid).
  Vector3d sample(const std::vector<Vector3d>& u, const Vector3d& p) const {
    const Vector3d f = (p - origin) / h;
    const std::array<int, 3> n{nx, ny, nz};
    std::array<int, 3> i0{};
    Vector3d t;
    for (int a = 0; a < 3; ++a) {
      i0[a] = std::clamp(static_cast<int>(std::floor(f[a])), 0, n[a] - 2);
      t[a] = std::clamp(f[a] - i0[a], 0.0, 1.0);
    }
    Vector3d out = Vector3d::Zero();
    for (int c = 0; c < 8; ++c) {
      const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
      const double w = (dx ? t.x() : 1 - t.x()) * (dy ? t.y() : 1 - t.y()) * (dz ? t.z() : 1 - t.z());
      out += w * u[at(i0[0] + dx, i0[1] + dy, i0[2] + dz)];
    }
    return out;
  }
};

/// Which voxel centres lie inside the surface: parity along each z column.
std::vector<std::uint8_t> inside_mask(const Grid& g, const ZRaster& surface) {
  std::vector<std::uint8_t> in(g.size(), 0);
  std::vector<double> z;
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      z.clear();
      surface.crossings(g.origin.x() + g.h * i, g.origin.y() + g.h * j, z);
      if (z.empty()) continue;
      std::sort(z.begin(), z.end());
      std::size_t below = 0;
      for (int k = 0; k < g.nz; ++k) {
        const double zk = g.origin.z() + g.h * k;
        while (below < z.size() && z[below] <= zk) ++below;
        in[g.at(i, j, k)] = static_cast<std::uint8_t>((z.size() - below) % 2);
      }
    }
  }
  return in;
}

/// Displacements splatted to voxels: each sample adds to its nearest voxel.
struct Splat {
  std::vector<Vector3d> sum;
  std::vector<int> count;
  explicit Splat(std::size_t n) : sum(n, Vector3d::Zero()), count(n, 0) {}
  void add(const Grid& g, const Vector3d& p, const Vector3d& u) {
    const std::size_t v = g.nearest(p);
    sum[v] += u;
    ++count[v];
  }
};

/// The skin's displacement sampled on its triangles every half voxel (vertices included), so
/// that the voxels it touches close up around the inside voxels (6-connected).
void splat_surface(const Grid& g, const std::vector<Vector3d>& p, const std::vector<Vector3d>& u,
                   const std::vector<Triangle>& tris, Splat& s) {
  for (const auto& t : tris) {
    const Vector3d &a = p[t[0]], &b = p[t[1]], &c = p[t[2]];
    const double edge = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int n = std::max(1, static_cast<int>(std::ceil(edge / (kSkinSampleSpacing * g.h))));
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; i + j <= n; ++j) {
        const double l1 = static_cast<double>(i) / n, l2 = static_cast<double>(j) / n, l0 = 1 - l1 - l2;
        s.add(g, l0 * a + l1 * b + l2 * c, l0 * u[t[0]] + l1 * u[t[1]] + l2 * u[t[2]]);
      }
    }
  }
}

struct Field {
  std::vector<Vector3d> u;  ///< per voxel, m
  int unknowns = 0, iterations = 0;
};

/// The harmonic field: voxels with samples hold their mean (Dirichlet); the other inside
/// voxels solve ΔU = 0 (7-point stencil); the rest of the grid takes the mean of its nearer
/// neighbours, layer by layer outward, for trilinear sampling near the surface. `guess`: a
/// field to start the solve from (else that same layered extension).
Field harmonic_field(const Grid& g, const std::vector<std::uint8_t>& inside, const Splat& s,
                     const TransferOptions& o, const std::vector<Vector3d>* guess) {
  const std::size_t n = g.size();
  Field f;
  f.u.assign(n, Vector3d::Zero());
  std::vector<std::uint8_t> known(n, 0);
  std::vector<std::size_t> frontier;
  for (std::size_t v = 0; v < n; ++v) {
    if (s.count[v] == 0) continue;
    known[v] = 1;
    f.u[v] = s.sum[v] / s.count[v];
    frontier.push_back(v);
  }
  const std::array<std::ptrdiff_t, 6> step = {1, -1, g.nx, -g.nx, static_cast<std::ptrdiff_t>(g.nx) * g.ny,
                                              -static_cast<std::ptrdiff_t>(g.nx) * g.ny};
  auto neighbours = [&](std::size_t v, auto&& visit) {
    const int i = static_cast<int>(v % g.nx), j = static_cast<int>((v / g.nx) % g.ny), k = static_cast<int>(v / (static_cast<std::size_t>(g.nx) * g.ny));
    const std::array<bool, 6> ok = {i + 1 < g.nx, i > 0, j + 1 < g.ny, j > 0, k + 1 < g.nz, k > 0};
    for (int d = 0; d < 6; ++d) {
      if (ok[d]) visit(static_cast<std::size_t>(static_cast<std::ptrdiff_t>(v) + step[d]));
    }
  };
  // Layered extension from the samples over the whole grid.
  std::vector<std::uint8_t> has = known, queued = known;
  std::vector<std::size_t> next;
  while (!frontier.empty()) {
    next.clear();
    for (std::size_t v : frontier) {
      neighbours(v, [&](std::size_t w) {
        if (!queued[w]) {
          queued[w] = 1;
          next.push_back(w);
        }
      });
    }
    for (std::size_t w : next) {
      Vector3d sum = Vector3d::Zero();
      int c = 0;
      neighbours(w, [&](std::size_t x) {
        if (has[x]) {
          sum += f.u[x];
          ++c;
        }
      });
      f.u[w] = sum / std::max(c, 1);
    }
    for (std::size_t w : next) has[w] = 1;
    frontier.swap(next);
  }

  // The unknowns: inside voxels without samples.
  std::vector<int> id(n, -1);
  std::vector<std::size_t> voxel;
  for (std::size_t v = 0; v < n; ++v) {
    if (inside[v] && !known[v]) {
      id[v] = static_cast<int>(voxel.size());
      voxel.push_back(v);
    }
  }
  f.unknowns = static_cast<int>(voxel.size());
  if (voxel.empty()) return f;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(voxel.size() * 7);
  Eigen::MatrixX3d b = Eigen::MatrixX3d::Zero(static_cast<Eigen::Index>(voxel.size()), 3);
  Eigen::MatrixX3d x(static_cast<Eigen::Index>(voxel.size()), 3);
  for (std::size_t r = 0; r < voxel.size(); ++r) {
    const auto row = static_cast<int>(r);
    int degree = 0;
    neighbours(voxel[r], [&](std::size_t w) {
      ++degree;
      if (id[w] >= 0) {
        entries.emplace_back(row, id[w], -1.0);
      } else {
        b.row(row) += f.u[w].transpose();
      }
    });
    entries.emplace_back(row, row, static_cast<double>(degree));
    x.row(row) = (guess ? (*guess)[voxel[r]] : f.u[voxel[r]]).transpose();
  }
  Eigen::SparseMatrix<double> A(static_cast<Eigen::Index>(voxel.size()), static_cast<Eigen::Index>(voxel.size()));
  A.setFromTriplets(entries.begin(), entries.end());
  // Plain (Jacobi) conjugate gradients from the layered extension: ~100 iterations at 1 cm,
  // faster here than an incomplete Cholesky factorisation, which costs more than it saves.
  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
  cg.setTolerance(o.tolerance);
  cg.setMaxIterations(o.max_iterations);
  cg.compute(A);
  for (int c = 0; c < 3; ++c) {
    const Eigen::VectorXd xc = cg.solveWithGuess(b.col(c), x.col(c));
    x.col(c) = xc;
    f.iterations = std::max(f.iterations, static_cast<int>(cg.iterations()));
  }
  for (std::size_t r = 0; r < voxel.size(); ++r) f.u[voxel[r]] = x.row(static_cast<Eigen::Index>(r)).transpose();
  return f;
}

// ---------------------------------------------------------------------------------------------
// The elastic bone model.

/// Bone types of paper §2.3, by the control frames they get.
enum class BoneKind : std::uint8_t { Short, Long, Flat, Vertebra };

BoneKind bone_kind(std::string_view name) {
  auto has = [&](std::string_view w) { return name.find(w) != std::string_view::npos; };
  if (has("vertebra") || name == "atlas" || name == "axis") return BoneKind::Vertebra;
  for (std::string_view w : {"humerus", "radius", "ulna", "femur", "tibia", "fibula", "clavicle", "metacarpal", "metatarsal"}) {
    if (has(w)) return BoneKind::Long;
  }
  for (std::string_view w : {"rib", "costal cartilage", "sternum", "manubrium", "xiphoid", "scapula", "hip bone", "skull",
                             "sacrum", "mandible"}) {
    if (has(w)) return BoneKind::Flat;
  }
  return BoneKind::Short;  // carpals, tarsals, patella, phalanges, hyoid, coccyx, sesamoids, …
}

int frame_count(BoneKind k) {
  switch (k) {
    case BoneKind::Short: return 1;
    case BoneKind::Long: return 2;
    case BoneKind::Flat: case BoneKind::Vertebra: return 3;
  }
  return 1;
}

/// One control frame: a scalable rigid T(x) = c + t + M (x − c), M = R · E diag(s) Eᵀ (E: its
/// bone's principal axes), all in A.
struct Frame {
  Vector3d c = Vector3d::Zero();  ///< rest position, m
  Matrix3d R = Matrix3d::Identity();
  Vector3d s = Vector3d::Ones();  ///< scales along the bone's axes E
  Vector3d u = Vector3d::Zero();  ///< the field's displacement of c (the frame's target), m
  Matrix3d M = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();  ///< translation, m
  Vector3d apply(const Vector3d& x) const { return c + t + M * (x - c); }
};

struct Bone {
  int structure = 0;
  BoneKind kind = BoneKind::Short;
  int partner = -1;                   ///< the mirrored bone (left ↔ right), or -1
  Vector3d centre = Vector3d::Zero(); ///< vertex centroid, m
  Matrix3d E = Matrix3d::Identity();  ///< principal axes (columns), the main axis first
  std::vector<double> along;          ///< frames' positions along E.col(0) from centre, ascending, m
  int first = 0, count = 1;           ///< its frames
  double mu = 1;                      ///< a long bone's stretch of the line between its heads
};

/// Shape functions of a bone at x: linear along the main axis between neighbouring frames
/// (1-D Voronoi cells with linear fall-off, Faure et al. 2011), constant beyond the end frames.
/// Returns up to two (frame index, weight) pairs.
int shape_weights(const Bone& b, const Vector3d& x, std::array<std::pair<int, double>, 2>& w) {
  if (b.count == 1) {
    w[0] = {b.first, 1.0};
    return 1;
  }
  const double t = (x - b.centre).dot(b.E.col(0));
  if (t <= b.along.front()) {
    w[0] = {b.first, 1.0};
    return 1;
  }
  for (int f = 0; f + 1 < b.count; ++f) {
    if (t <= b.along[f + 1]) {
      const double a = (t - b.along[f]) / (b.along[f + 1] - b.along[f]);
      w[0] = {b.first + f, 1 - a};
      w[1] = {b.first + f + 1, a};
      return 2;
    }
  }
  w[0] = {b.first + b.count - 1, 1.0};
  return 1;
}

Vector3d blend(const Bone& b, const std::vector<Frame>& frames, const Vector3d& x) {
  std::array<std::pair<int, double>, 2> w;
  const int n = shape_weights(b, x, w);
  Vector3d out = Vector3d::Zero();
  for (int k = 0; k < n; ++k) out += w[k].second * frames[w[k].first].apply(x);
  return out;
}

Matrix3d principal_axes(const std::vector<Vector3d>& x, const Vector3d& centre) {
  Matrix3d C = Matrix3d::Zero();
  for (const auto& p : x) C += (p - centre) * (p - centre).transpose();
  const Eigen::SelfAdjointEigenSolver<Matrix3d> eig(C);
  Matrix3d E;
  for (int k = 0; k < 3; ++k) E.col(k) = eig.eigenvectors().col(2 - k);  // largest spread first
  return E;
}

/// Places the frames of bone b (vertices x) along its axes b.E: one at the centroid; or at the
/// centroids of its two end slabs (the heads); or those and the middle slab.
void place_frames(Bone& b, const std::vector<Vector3d>& x, std::vector<Frame>& frames) {
  b.first = static_cast<int>(frames.size());
  b.count = frame_count(b.kind);
  if (b.count == 1) {
    frames.push_back(Frame{});
    frames.back().c = b.centre;
    b.along = {0.0};
    return;
  }
  std::vector<double> t(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) t[i] = (x[i] - b.centre).dot(b.E.col(0));
  const auto [lo, hi] = std::minmax_element(t.begin(), t.end());
  const double t0 = *lo, t1 = *hi, slab = kHeadShare * (t1 - t0);
  auto centroid = [&](double from, double to, double fallback) {
    Vector3d sum = Vector3d::Zero();
    int n = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (t[i] >= from && t[i] <= to) {
        sum += x[i];
        ++n;
      }
    }
    if (n > 0) return Vector3d(sum / n);
    return Vector3d(b.centre + fallback * b.E.col(0));
  };
  std::vector<Vector3d> c = {centroid(t0, t0 + slab, t0)};
  if (b.count == 3) c.push_back(centroid(0.5 * (t0 + t1) - 0.5 * slab, 0.5 * (t0 + t1) + 0.5 * slab, 0.5 * (t0 + t1)));
  c.push_back(centroid(t1 - slab, t1, t1));
  if (b.kind == BoneKind::Long && (c.back() - c.front()).norm() > 1e-6) {
    // The main axis is the line between the heads (R01 keeps it straight); the others follow.
    const Vector3d d = (c.back() - c.front()).normalized();
    Vector3d e1 = b.E.col(1) - b.E.col(1).dot(d) * d;
    if (e1.norm() < 1e-6) e1 = b.E.col(2) - b.E.col(2).dot(d) * d;
    e1.normalize();
    b.E.col(0) = d;
    b.E.col(1) = e1;
    b.E.col(2) = d.cross(e1);
  }
  b.along.clear();
  for (const auto& p : c) b.along.push_back((p - b.centre).dot(b.E.col(0)));
  for (int f = 1; f < b.count; ++f) {
    if (!(b.along[f] > b.along[f - 1] + 1e-6)) {  // degenerate layout: evenly spaced nodes
      for (int k = 0; k < b.count; ++k) b.along[k] = t0 + (t1 - t0) * (k + 0.5) / b.count;
      break;
    }
  }
  for (const auto& p : c) {
    frames.push_back(Frame{});
    frames.back().c = p;
  }
}

/// Weighted least-squares affine map x → y (leaning to the identity below kFitSpread), split by
/// polar decomposition into a rotation and a stretch; the stretch is kept only along the axes E
/// (no shear, R03). Writes R, s and the displacement u of the frame's centre.
void fit_frame(const std::vector<Vector3d>& x, const std::vector<Vector3d>& y, const std::vector<double>& w,
               const Matrix3d& E, Frame& f) {
  double W = 0;
  Vector3d xm = Vector3d::Zero(), ym = Vector3d::Zero();
  for (std::size_t i = 0; i < x.size(); ++i) {
    W += w[i];
    xm += w[i] * x[i];
    ym += w[i] * y[i];
  }
  if (W <= 0) return;
  xm /= W;
  ym /= W;
  const double lambda = W * kFitSpread * kFitSpread;
  Matrix3d Cxx = lambda * Matrix3d::Identity(), Cyx = lambda * Matrix3d::Identity();
  for (std::size_t i = 0; i < x.size(); ++i) {
    Cxx += w[i] * (x[i] - xm) * (x[i] - xm).transpose();
    Cyx += w[i] * (y[i] - ym) * (x[i] - xm).transpose();
  }
  const Matrix3d A = Cxx.ldlt().solve(Cyx.transpose()).transpose();
  Eigen::JacobiSVD<Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Matrix3d U = svd.matrixU();
  Vector3d sigma = svd.singularValues();
  const Matrix3d V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) {
    U.col(2) = -U.col(2);
    sigma(2) = -sigma(2);
  }
  f.R = U * V.transpose();
  const Matrix3d S = V * sigma.asDiagonal() * V.transpose();
  for (int k = 0; k < 3; ++k) f.s(k) = std::clamp(E.col(k).dot(S * E.col(k)), kMinScale, kMaxScale);
  f.u = A * (f.c - xm) + ym - f.c;
}

double scale_diff_pct(const Vector3d& a, const Vector3d& b) {
  return 100.0 * (2.0 * (a - b).cwiseAbs().array() / (a + b).array()).maxCoeff();
}

/// A linear map mirrored about the sagittal plane: P R P.
Matrix3d mirrored(const Matrix3d& R) { return kMirror * R * kMirror; }

/// The mean of two rotations (quaternions on the same hemisphere).
Matrix3d mean_rotation(const Matrix3d& a, const Matrix3d& b) {
  Eigen::Quaterniond qa(a), qb(b);
  if (qa.dot(qb) < 0) qb.coeffs() = -qb.coeffs();
  return Eigen::Quaterniond(qa.coeffs() + qb.coeffs()).normalized().toRotationMatrix();
}

/// A bone point: held in place (`other` = -1), or at the same place as the same point of
/// bone `other` (a contact).
struct Link {
  int bone = 0, other = -1;
  Vector3d p = Vector3d::Zero();
};

/// Translations of the frames: t_f = z[base..base+2] + g·z[mu] + h, z the unknowns. A long
/// bone's second head is t₁ = t₀ + μ M Δc − Δc: its heads move apart only along M Δc (R01).
struct Dof {
  int base = 0, mu = -1;
  Vector3d g = Vector3d::Zero(), h = Vector3d::Zero();
};

/// Least squares over the frames' translations: each frame follows the field (weight 1), each
/// pin and contact holds (weights kPinStiffness, kContactStiffness, times the frames' shape
/// functions at the point).
void solve_translations(std::vector<Bone>& bones, std::vector<Frame>& frames, const std::vector<Link>& links,
                        bool align_long_bones) {
  std::vector<Dof> dof(frames.size());
  int n = 0;
  for (const auto& b : bones) {
    if (align_long_bones && b.kind == BoneKind::Long) {
      const Frame& f0 = frames[b.first];
      const Vector3d dc = frames[b.first + 1].c - f0.c;
      dof[b.first].base = n;
      dof[b.first + 1] = Dof{n, n + 3, f0.M * dc, -dc};
      n += 4;
      continue;
    }
    for (int k = 0; k < b.count; ++k) {
      dof[b.first + k].base = n;
      n += 3;
    }
  }
  if (n == 0) return;
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  // One 3-vector residual Σ a_i t_{f_i} − target, weighted.
  auto add_term = [&](const std::vector<std::pair<int, double>>& terms, const Vector3d& target, double weight) {
    for (int k = 0; k < 3; ++k) {
      std::vector<std::pair<int, double>> row;
      double r = target(k);
      for (const auto& [f, a] : terms) {
        row.emplace_back(dof[f].base + k, a);
        if (dof[f].mu >= 0) row.emplace_back(dof[f].mu, a * dof[f].g(k));
        r -= a * dof[f].h(k);
      }
      for (const auto& [i, ai] : row) {
        rhs(i) += weight * ai * r;
        for (const auto& [j, aj] : row) entries.emplace_back(i, j, weight * ai * aj);
      }
    }
  };
  for (std::size_t f = 0; f < frames.size(); ++f) add_term({{static_cast<int>(f), 1.0}}, frames[f].u, 1.0);
  // Links act frame by frame (each frame near the point maps it where the link wants), which
  // keeps the solve well conditioned where a frame has little weight at the point.
  std::array<std::pair<int, double>, 2> wa, wb;
  for (const auto& l : links) {
    const int ma = shape_weights(bones[l.bone], l.p, wa);
    for (int i = 0; i < ma; ++i) {
      const Frame& f = frames[wa[i].first];
      const Vector3d image_f = f.c + f.M * (l.p - f.c);  // T_f(p) − t_f
      if (l.other < 0) {
        add_term({{wa[i].first, 1.0}}, l.p - image_f, kPinStiffness * wa[i].second);
        continue;
      }
      const int mb = shape_weights(bones[l.other], l.p, wb);
      for (int k = 0; k < mb; ++k) {
        const Frame& g = frames[wb[k].first];
        const Vector3d image_g = g.c + g.M * (l.p - g.c);
        add_term({{wa[i].first, 1.0}, {wb[k].first, -1.0}}, image_g - image_f, kContactStiffness * wa[i].second * wb[k].second);
      }
    }
  }
  Eigen::SparseMatrix<double> N(n, n);
  N.setFromTriplets(entries.begin(), entries.end());
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(N);
  const Eigen::VectorXd z = ldlt.solve(rhs);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const Dof& d = dof[f];
    frames[f].t = z.segment<3>(d.base) + (d.mu >= 0 ? Vector3d(d.g * z(d.mu)) : Vector3d::Zero()) + d.h;
  }
  for (auto& b : bones) {
    if (align_long_bones && b.kind == BoneKind::Long) b.mu = z(dof[b.first + 1].mu);
  }
}

/// Where two bones meet: their nearest distance, m, and the centroids of each one's vertices
/// within kPatch of it (its contact patch, steadier than the nearest vertex on a broad contact
/// such as an acetabulum or an end plate), m, A.
struct Contact {
  double d = std::numeric_limits<double>::infinity();
  Vector3d patch_a = Vector3d::Zero(), patch_b = Vector3d::Zero();
  int na = 0, nb = 0;
};

/// The contacts between bones nearer than `reach`, keyed a · bones + b (a < b); `x` holds all
/// bones' vertices, `owner` their bone.
std::unordered_map<std::uint64_t, Contact> bone_contacts(const std::vector<Vector3d>& x, const std::vector<int>& owner,
                                                         int bones, double reach) {
  std::unordered_map<std::uint64_t, Contact> out;
  if (x.empty() || reach <= 0) return out;
  Vector3d lo = x[0];
  for (const auto& p : x) lo = lo.cwiseMin(p);
  auto cell = [&](const Vector3d& p) {
    const Vector3d f = (p - lo) / reach;
    return std::array<std::int64_t, 3>{static_cast<std::int64_t>(f.x()), static_cast<std::int64_t>(f.y()),
                                       static_cast<std::int64_t>(f.z())};
  };
  constexpr std::int64_t kSpan = 1 << 20;
  auto key = [&](const std::array<std::int64_t, 3>& c) { return (c[0] * kSpan + c[1]) * kSpan + c[2]; };
  std::vector<std::pair<std::int64_t, std::size_t>> sorted(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) sorted[i] = {key(cell(x[i])), i};
  std::sort(sorted.begin(), sorted.end());
  // Visits the vertices of other bones nearer than reach to vertex i.
  auto near = [&](std::size_t i, auto&& visit) {
    const auto c = cell(x[i]);
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const std::int64_t k = key({c[0] + dx, c[1] + dy, c[2] + dz});
          for (auto it = std::lower_bound(sorted.begin(), sorted.end(), std::make_pair(k, std::size_t{0}));
               it != sorted.end() && it->first == k; ++it) {
            const std::size_t j = it->second;
            const double d = (x[i] - x[j]).norm();
            if (owner[j] != owner[i] && d < reach) visit(j, d);
          }
        }
      }
    }
  };
  auto pair_key = [&](int a, int b) { return static_cast<std::uint64_t>(std::min(a, b)) * bones + std::max(a, b); };
  for (std::size_t i = 0; i < x.size(); ++i) {
    near(i, [&](std::size_t j, double d) {
      if (owner[j] < owner[i]) return;
      Contact& c = out[pair_key(owner[i], owner[j])];
      c.d = std::min(c.d, d);
    });
  }
  std::vector<int> with;
  for (std::size_t i = 0; i < x.size(); ++i) {
    with.clear();
    near(i, [&](std::size_t j, double d) {
      if (d < out[pair_key(owner[i], owner[j])].d + kPatch) with.push_back(owner[j]);
    });
    std::sort(with.begin(), with.end());
    with.erase(std::unique(with.begin(), with.end()), with.end());
    for (int o : with) {
      Contact& c = out[pair_key(owner[i], o)];
      if (owner[i] < o) {
        c.patch_a += x[i];
        ++c.na;
      } else {
        c.patch_b += x[i];
        ++c.nb;
      }
    }
  }
  for (auto& [k, c] : out) {
    c.patch_a /= std::max(c.na, 1);
    c.patch_b /= std::max(c.nb, 1);
  }
  return out;
}

}  // namespace

Status TransferOptions::validate() const {
  auto check = [](const char* name, double v, double lo, double hi) -> Status {
    if (std::isfinite(v) && v >= lo && v <= hi) return {};
    return make_error("TransferOptions::", name, " = ", shortest(v), ". Violated constraint: ", shortest(lo), " <= ", name,
                      " <= ", shortest(hi));
  };
  for (Status s : {check("voxel_m", voxel_m, 0.002, 0.1), check("tolerance", tolerance, 1e-12, 0.1),
                   check("max_iterations", max_iterations, 1, 1e6), check("contact_reach_m", contact_reach_m, 0.0, 0.05)}) {
    if (!s) return s;
  }
  return {};
}

Result<TransferReport> transfer_anatomy(anatomy::AnatomyModel& model, const std::vector<Vector3f>& new_skin_A,
                                        const TransferOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (Status s = options.validate(); !s) return s.error();

  // The skin, old and new, as one surface.
  std::vector<Vector3d> skin_old, skin_new;
  std::vector<Triangle> skin_tris;
  std::vector<int> skin_structures;
  for (std::size_t i = 0; i < model.structures.size(); ++i) {
    const auto& s = model.structures[i];
    if (s.system != System::Skin) continue;
    skin_structures.push_back(static_cast<int>(i));
    const auto offset = static_cast<std::uint32_t>(skin_old.size());
    for (const auto& p : s.mesh.positions) skin_old.push_back(p.cast<double>());
    for (const auto& t : s.mesh.triangles) skin_tris.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  }
  if (skin_tris.empty()) return make_error("transfer_anatomy: the model has no skin (no System::Skin structure with triangles)");
  if (new_skin_A.size() != skin_old.size()) {
    return make_error("transfer_anatomy: new_skin_A has ", new_skin_A.size(), " positions; the model's skin has ",
                      skin_old.size(), " vertices");
  }
  for (std::size_t i = 0; i < new_skin_A.size(); ++i) {
    if (!new_skin_A[i].allFinite()) {
      return make_error("transfer_anatomy: new_skin_A[", i, "] = (", shortest(new_skin_A[i].x()), ", ",
                        shortest(new_skin_A[i].y()), ", ", shortest(new_skin_A[i].z()), ") is not finite");
    }
  }
  std::vector<Vector3d> skin_u(skin_old.size());
  for (std::size_t i = 0; i < skin_old.size(); ++i) {
    skin_new.push_back(new_skin_A[i].cast<double>());
    skin_u[i] = skin_new[i] - skin_old[i];
  }

  // The grid over the old skin's box.
  Grid g;
  g.h = options.voxel_m;
  Vector3d lo = skin_old[0], hi = skin_old[0];
  for (const auto& p : skin_old) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  g.origin = lo - Vector3d::Constant(kMarginVoxels * g.h);
  const Vector3d extent = (hi - lo) / g.h;
  g.nx = static_cast<int>(std::ceil(extent.x())) + 2 * kMarginVoxels + 1;
  g.ny = static_cast<int>(std::ceil(extent.y())) + 2 * kMarginVoxels + 1;
  g.nz = static_cast<int>(std::ceil(extent.z())) + 2 * kMarginVoxels + 1;
  if (static_cast<double>(g.nx) * g.ny * g.nz > static_cast<double>(kMaxVoxels)) {
    return make_error("transfer_anatomy: TransferOptions::voxel_m = ", shortest(g.h), " makes a grid of ", g.nx, " x ", g.ny,
                      " x ", g.nz, " voxels over the skin. Violated constraint: at most ", kMaxVoxels, " voxels");
  }
  TransferReport report;
  report.grid_size = {g.nx, g.ny, g.nz};

  const ZRaster old_surface(skin_old, skin_tris, g.h);
  const std::vector<std::uint8_t> inside = inside_mask(g, old_surface);

  // 1. The skin's harmonic field.
  Splat skin_splat(g.size());
  splat_surface(g, skin_old, skin_u, skin_tris, skin_splat);
  const Field skin_field = harmonic_field(g, inside, skin_splat, options, nullptr);
  report.grid_unknowns = skin_field.unknowns;
  report.solver_iterations_skin = skin_field.iterations;

  // 2. The bones.
  std::vector<Bone> bones;
  std::vector<std::vector<Vector3d>> bone_x;  // rest vertices, m
  std::unordered_map<std::string, int> by_name;
  for (std::size_t i = 0; i < model.structures.size(); ++i) {
    const auto& s = model.structures[i];
    if (s.system != System::Bone || s.mesh.positions.empty()) continue;
    Bone b;
    b.structure = static_cast<int>(i);
    b.kind = bone_kind(s.name);
    std::vector<Vector3d> x;
    for (const auto& p : s.mesh.positions) x.push_back(p.cast<double>());
    for (const auto& p : x) b.centre += p;
    b.centre /= static_cast<double>(x.size());
    by_name[s.name] = static_cast<int>(bones.size());
    bones.push_back(b);
    bone_x.push_back(std::move(x));
  }
  // Left bones pair with the right bone of the same name (R04) and take the mirror image of its
  // frames (positions, axes, shape functions), so that their frames correspond one to one.
  for (auto& b : bones) {
    const auto& s = model.structures[b.structure];
    if (s.side != anatomy::Side::Left) continue;
    std::string name = s.name;
    const auto at = name.find("left");
    if (at == std::string::npos) continue;
    name.replace(at, 4, "right");
    const auto it = by_name.find(name);
    if (it == by_name.end() || bones[it->second].kind != b.kind ||
        model.structures[bones[it->second].structure].side != anatomy::Side::Right) {
      continue;
    }
    b.partner = it->second;
    bones[it->second].partner = static_cast<int>(&b - bones.data());
  }
  std::vector<Frame> frames;
  for (std::size_t i = 0; i < bones.size(); ++i) {
    auto& b = bones[i];
    if (model.structures[b.structure].side == anatomy::Side::Left && b.partner >= 0) continue;
    b.E = principal_axes(bone_x[i], b.centre);
    place_frames(b, bone_x[i], frames);
  }
  for (std::size_t i = 0; i < bones.size(); ++i) {
    auto& b = bones[i];
    if (model.structures[b.structure].side != anatomy::Side::Left || b.partner < 0) continue;
    const Bone& r = bones[b.partner];
    b.centre = kMirror * r.centre;
    b.E = kMirror * r.E;
    b.along = r.along;
    b.count = r.count;
    b.first = static_cast<int>(frames.size());
    for (int k = 0; k < r.count; ++k) {
      frames.push_back(Frame{});
      frames.back().c = kMirror * frames[r.first + k].c;
    }
  }
  report.bone_frames = static_cast<int>(frames.size());

  // Each frame fitted to the field at its bone's vertices, weighted by its shape function.
  std::array<std::pair<int, double>, 2> sw;
  auto fit_bone = [&](const Bone& b, const std::vector<Vector3d>& x, const std::vector<Vector3d>& y, std::vector<Frame>& out) {
    std::vector<std::vector<double>> w(b.count, std::vector<double>(x.size(), 0.0));
    for (std::size_t i = 0; i < x.size(); ++i) {
      const int m = shape_weights(b, x[i], sw);
      for (int k = 0; k < m; ++k) w[sw[k].first - b.first][i] = sw[k].second;
    }
    for (int k = 0; k < b.count; ++k) fit_frame(x, y, w[k], b.E, out[b.first + k]);
  };
  for (std::size_t i = 0; i < bones.size(); ++i) {
    std::vector<Vector3d> y(bone_x[i].size());
    for (std::size_t v = 0; v < y.size(); ++v) y[v] = bone_x[i][v] + g.sample(skin_field.u, bone_x[i][v]);
    fit_bone(bones[i], bone_x[i], y, frames);
  }
  // R04: paired frames get the mean scales, and mirrored rotations and displacements.
  auto for_pairs = [&](auto&& f) {
    for (const auto& b : bones) {
      if (b.partner < 0 || model.structures[b.structure].side != anatomy::Side::Right) continue;
      const Bone& l = bones[b.partner];
      if (l.count != b.count) continue;
      for (int k = 0; k < b.count; ++k) f(b, frames[b.first + k], frames[l.first + k]);
    }
  };
  for_pairs([&](const Bone&, Frame& r, Frame& l) {
    report.max_symmetry_diff_pct_fit = std::max(report.max_symmetry_diff_pct_fit, scale_diff_pct(r.s, l.s));
    r.s = l.s = 0.5 * (r.s + l.s);
    r.R = mean_rotation(r.R, mirrored(l.R));
    l.R = mirrored(r.R);
    r.u = 0.5 * (r.u + kMirror * l.u);
    l.u = kMirror * r.u;
  });
  auto compose = [&]() {
    for (const auto& b : bones) {
      for (int k = 0; k < b.count; ++k) {
        Frame& f = frames[b.first + k];
        f.M = f.R * b.E * f.s.asDiagonal() * b.E.transpose();
      }
    }
  };
  compose();

  // Pins where the bones of adjacent skeleton segments meet (the joints stay), contacts where
  // other bones touch.
  std::vector<Vector3d> all_x;
  std::vector<int> owner;
  for (std::size_t i = 0; i < bones.size(); ++i) {
    all_x.insert(all_x.end(), bone_x[i].begin(), bone_x[i].end());
    owner.insert(owner.end(), bone_x[i].size(), static_cast<int>(i));
  }
  auto segment = [&](int b) { return model.structures[bones[b].structure].segment; };
  auto adjacent = [&](int a, int b) {
    const auto pa = core::parent(segment(a)), pb = core::parent(segment(b));
    return (pa && *pa == segment(b)) || (pb && *pb == segment(a));
  };
  std::vector<Link> links;
  std::vector<std::uint8_t> joint_pinned(core::kJointCount, 0);
  const auto near = bone_contacts(all_x, owner, static_cast<int>(bones.size()), options.contact_reach_m);
  std::vector<std::pair<std::uint64_t, Contact>> pairs(near.begin(), near.end());
  std::sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  auto add_pair = [&](int a, int b, const Contact& c, bool at_joint) {
    const auto pa = core::parent(segment(a));
    const core::JointId joint = pa && *pa == segment(b) ? segment(a) : segment(b);
    const Vector3d mid = 0.5 * (c.patch_a + c.patch_b);
    if (at_joint || (adjacent(a, b) && (mid - model.joints_A[core::index(joint)]).norm() < kPinRadius)) {
      links.push_back({a, -1, c.patch_a});
      links.push_back({b, -1, c.patch_b});
      report.joint_pins += 2;
      joint_pinned[core::index(joint)] = 1;
    } else {
      links.push_back({a, b, mid});
      ++report.bone_contacts;
    }
  };
  for (const auto& [key, c] : pairs) {
    add_pair(static_cast<int>(key / bones.size()), static_cast<int>(key % bones.size()), c, false);
  }
  // A joint whose bones are farther apart than the reach still keeps its nearest pair in place,
  // and a bone touching none stays with its nearest (within kJointSearch).
  std::vector<Eigen::AlignedBox3d> box(bones.size());
  for (std::size_t i = 0; i < bones.size(); ++i) {
    for (const auto& p : bone_x[i]) box[i].extend(p);
  }
  auto nearest_pair = [&](std::size_t a, std::size_t b, Contact& best) {
    if (a == b || box[a].exteriorDistance(box[b]) > std::min(best.d, kJointSearch)) return false;
    bool found = false;
    for (std::size_t va = 0; va < bone_x[a].size(); ++va) {
      if (box[b].exteriorDistance(bone_x[a][va]) > std::min(best.d, kJointSearch)) continue;
      for (std::size_t vb = 0; vb < bone_x[b].size(); ++vb) {
        const double d = (bone_x[a][va] - bone_x[b][vb]).norm();
        if (d < best.d && d < kJointSearch) {
          best = {d, bone_x[a][va], bone_x[b][vb], 1, 1};
          found = true;
        }
      }
    }
    return found;
  };
  for (core::JointId j : core::topological_order()) {
    const auto par = core::parent(j);
    if (!par || joint_pinned[core::index(j)]) continue;
    Contact best;
    int best_a = -1, best_b = -1;
    for (std::size_t a = 0; a < bones.size(); ++a) {
      if (segment(static_cast<int>(a)) != *par) continue;
      for (std::size_t b = 0; b < bones.size(); ++b) {
        if (segment(static_cast<int>(b)) == j && nearest_pair(a, b, best)) {
          best_a = static_cast<int>(a);
          best_b = static_cast<int>(b);
        }
      }
    }
    if (best_a >= 0) add_pair(best_a, best_b, best, true);
  }
  std::vector<std::uint8_t> linked(bones.size(), 0);
  for (const auto& l : links) {
    linked[l.bone] = 1;
    if (l.other >= 0) linked[l.other] = 1;
  }
  for (std::size_t a = 0; a < bones.size(); ++a) {
    if (linked[a]) continue;
    Contact best;
    int best_b = -1;
    for (std::size_t b = 0; b < bones.size(); ++b) {
      if (nearest_pair(a, b, best)) best_b = static_cast<int>(b);
    }
    if (best_b >= 0) add_pair(static_cast<int>(a), best_b, best, false);
  }

  // R04: the constraints act alike on both sides: each also acts mirrored on the mirrored bones.
  const std::size_t own_links = links.size();
  auto mirror_bone = [&](int b) {
    if (bones[b].partner >= 0) return bones[b].partner;
    return model.structures[bones[b].structure].side == anatomy::Side::None ? b : -1;
  };
  for (std::size_t k = 0; k < own_links; ++k) {
    Link& l = links[k];
    const int a = mirror_bone(l.bone), b = l.other < 0 ? -1 : mirror_bone(l.other);
    if (a < 0 || (l.other >= 0 && b < 0)) continue;
    if ((a == l.bone && b == l.other) || (a == l.other && b == l.bone)) {
      l.p.x() = 0;  // its own mirror (a link on the mid-line): on the sagittal plane
    } else {
      links.push_back({a, b, kMirror * l.p});
    }
  }

  // Translations: first with free heads, which set each long bone's direction; then with the
  // heads aligned on it (R01) and one rotation and scale set per long bone.
  solve_translations(bones, frames, links, false);
  for (const auto& b : bones) {
    if (b.kind != BoneKind::Long) continue;
    Frame& f0 = frames[b.first];
    Frame& f1 = frames[b.first + 1];
    const Vector3d d = f1.c - f0.c, d_new = (f1.c + f1.t) - (f0.c + f0.t);
    f0.R = f1.R = Eigen::Quaterniond::FromTwoVectors(d, d_new).toRotationMatrix();  // swing only, no twist
    f0.s = f1.s = 0.5 * (f0.s + f1.s);
  }
  for_pairs([&](const Bone& b, Frame& r, Frame& l) {
    if (b.kind != BoneKind::Long) return;
    r.R = mean_rotation(r.R, mirrored(l.R));
    l.R = mirrored(r.R);
    r.s = l.s = 0.5 * (r.s + l.s);
  });
  compose();
  solve_translations(bones, frames, links, true);
  // R04: paired frames get mirrored translations (a long bone: its first head's and its stretch).
  for (auto& b : bones) {
    if (b.partner < 0 || model.structures[b.structure].side != anatomy::Side::Right) continue;
    Bone& l = bones[b.partner];
    if (l.count != b.count) continue;
    if (b.kind != BoneKind::Long) {
      for (int k = 0; k < b.count; ++k) {
        Frame &r = frames[b.first + k], &m = frames[l.first + k];
        r.t = 0.5 * (r.t + kMirror * m.t);
        m.t = kMirror * r.t;
      }
      continue;
    }
    const Vector3d t0 = 0.5 * (frames[b.first].t + kMirror * frames[l.first].t);
    b.mu = l.mu = 0.5 * (b.mu + l.mu);
    for (const Bone* side : {&b, &l}) {
      Frame &f0 = frames[side->first], &f1 = frames[side->first + 1];
      f0.t = side == &b ? t0 : Vector3d(kMirror * t0);
      const Vector3d dc = f1.c - f0.c;
      f1.t = f0.t + side->mu * (f0.M * dc) - dc;
    }
  }
  for (std::size_t k = 0; k < own_links; ++k) {
    const Link& l = links[k];
    if (l.other >= 0) continue;
    report.max_pin_drift_mm = std::max(report.max_pin_drift_mm, 1000.0 * (blend(bones[l.bone], frames, l.p) - l.p).norm());
  }

  // Bone vertices blend their frames.
  std::vector<std::vector<Vector3d>> bone_y(bones.size());
  for (std::size_t i = 0; i < bones.size(); ++i) {
    bone_y[i].resize(bone_x[i].size());
    for (std::size_t v = 0; v < bone_x[i].size(); ++v) bone_y[i][v] = blend(bones[i], frames, bone_x[i][v]);
  }

  // R01 measured: a long bone's shaft (between its heads) against the best affine image of
  // its rest shaft, at the centroids of 8 slabs along it.
  for (std::size_t i = 0; i < bones.size(); ++i) {
    const Bone& b = bones[i];
    if (b.kind != BoneKind::Long) continue;
    std::vector<std::size_t> shaft;
    for (std::size_t v = 0; v < bone_x[i].size(); ++v) {
      const double t = (bone_x[i][v] - b.centre).dot(b.E.col(0));
      if (t >= b.along[0] && t <= b.along[1]) shaft.push_back(v);
    }
    if (shaft.size() < 8) continue;
    Eigen::MatrixXd X(static_cast<Eigen::Index>(shaft.size()), 4), Y(static_cast<Eigen::Index>(shaft.size()), 3);
    for (std::size_t r = 0; r < shaft.size(); ++r) {
      X.row(static_cast<Eigen::Index>(r)) << (bone_x[i][shaft[r]] - b.centre).transpose(), 1.0;
      Y.row(static_cast<Eigen::Index>(r)) = (bone_y[i][shaft[r]] - b.centre).transpose();
    }
    const Eigen::MatrixXd B = X.completeOrthogonalDecomposition().solve(Y);
    constexpr int kSlabs = 8;
    std::array<Eigen::RowVector4d, kSlabs> xs;
    std::array<Eigen::RowVector3d, kSlabs> ys;
    std::array<int, kSlabs> n{};
    xs.fill(Eigen::RowVector4d::Zero());
    ys.fill(Eigen::RowVector3d::Zero());
    for (std::size_t r = 0; r < shaft.size(); ++r) {
      const double t = ((bone_x[i][shaft[r]] - b.centre).dot(b.E.col(0)) - b.along[0]) / (b.along[1] - b.along[0]);
      const int k = std::clamp(static_cast<int>(t * kSlabs), 0, kSlabs - 1);
      xs[k] += X.row(static_cast<Eigen::Index>(r));
      ys[k] += Y.row(static_cast<Eigen::Index>(r));
      ++n[k];
    }
    for (int k = 0; k < kSlabs; ++k) {
      if (n[k] == 0) continue;
      const double bend = ((xs[k] * B - ys[k]) / n[k]).norm();
      report.max_bone_bend_mm = std::max(report.max_bone_bend_mm, 1000.0 * bend);
    }
  }
  // R04 measured: each pair's frames refitted to the transferred bones, sampled at the right
  // bone's rest vertices and at their mirror images (so the meshes' own asymmetry is left out).
  {
    std::vector<Frame> refit = frames;
    for (const auto& b : bones) {
      if (b.partner < 0 || model.structures[b.structure].side != anatomy::Side::Right) continue;
      const Bone& l = bones[b.partner];
      const auto& x = bone_x[static_cast<std::size_t>(&b - bones.data())];
      std::vector<Vector3d> y(x.size()), x_l(x.size()), y_l(x.size());
      for (std::size_t v = 0; v < x.size(); ++v) {
        y[v] = blend(b, frames, x[v]);
        x_l[v] = kMirror * x[v];
        y_l[v] = blend(l, frames, x_l[v]);
      }
      fit_bone(b, x, y, refit);
      fit_bone(l, x_l, y_l, refit);
      for (int k = 0; k < std::min(b.count, l.count); ++k) {
        report.max_symmetry_diff_pct =
            std::max(report.max_symmetry_diff_pct, scale_diff_pct(refit[b.first + k].s, refit[l.first + k].s));
      }
    }
  }

  // 3. Soft tissue: the field between the new skin and the transferred bones.
  Splat tissue_splat = skin_splat;
  for (std::size_t i = 0; i < bones.size(); ++i) {
    for (std::size_t v = 0; v < bone_x[i].size(); ++v) tissue_splat.add(g, bone_x[i][v], bone_y[i][v] - bone_x[i][v]);
  }
  const Field tissue_field = harmonic_field(g, inside, tissue_splat, options, &skin_field.u);
  report.solver_iterations_tissue = tissue_field.iterations;

  // Inside the skin, before and after.
  const ZRaster new_surface(skin_new, skin_tris, g.h);
  std::vector<OutsideCount> outside(model.structures.size());
  for (std::size_t i = 0; i < model.structures.size(); ++i) {
    const auto& s = model.structures[i];
    if (s.system == System::Skin) continue;
    outside[i].structure = s.name;
    for (const auto& p : s.mesh.positions) outside[i].before += !old_surface.inside(p.cast<double>());
    report.inner_vertices_outside_skin_before += outside[i].before;
  }

  // Write back.
  {
    std::size_t k = 0;
    for (int i : skin_structures) {
      auto& m = model.structures[i].mesh;
      for (auto& p : m.positions) p = new_skin_A[k++];
      m.compute_normals();
    }
  }
  for (std::size_t i = 0; i < bones.size(); ++i) {
    auto& m = model.structures[bones[i].structure].mesh;
    for (std::size_t v = 0; v < m.positions.size(); ++v) m.positions[v] = bone_y[i][v].cast<float>();
    m.compute_normals();
  }
  for (auto& s : model.structures) {
    if (s.system != System::Muscle && s.system != System::Organ) continue;
    for (auto& p : s.mesh.positions) {
      const Vector3d x = p.cast<double>();
      p = (x + g.sample(tissue_field.u, x)).cast<float>();
    }
    s.mesh.compute_normals();
  }
  for (std::size_t i = 0; i < model.structures.size(); ++i) {
    const auto& s = model.structures[i];
    if (s.system == System::Skin) continue;
    for (const auto& p : s.mesh.positions) outside[i].after += !new_surface.inside(p.cast<double>());
    report.inner_vertices_outside_skin += outside[i].after;
  }
  std::sort(outside.begin(), outside.end(), [](const OutsideCount& a, const OutsideCount& b) {
    return a.after - std::min(a.after, a.before) > b.after - std::min(b.after, b.before);
  });
  for (std::size_t i = 0; i < outside.size() && i < 5 && outside[i].after > outside[i].before; ++i) {
    report.most_pushed_out.push_back(outside[i]);
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace anatomirror::calibrate
