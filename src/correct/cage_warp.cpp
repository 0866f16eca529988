/// \file
/// Cage-based image warp of one anatomy region (correct/cage_warp.hpp; paper §5.2.3).
///
/// Skinning (Kavan, Collins, Žára, O'Sullivan 2008, with the scale handled as in their §5:
/// the non-rigid part is blended linearly and applied first, the rigid part by DQ blending):
///   p_s  = Σ_l w_l (a_l + S_l (p − a_l))        S_l: axial × lateral scale in link l's frame
///   p'   = DLB({X_l}, {w_l}) · p_s              X_l: x ↦ R(θ_l)(x − a_l) + a'_l
/// The blended dual quaternion is applied to the *blended* scaled point, not each link's scaled
/// point to its own rigid motion: for one link (or where one weight dominates) this is exactly
/// a'_l + R_l S_l (p − a_l), the link's own similarity, so a → a' and b → b' exactly; between
/// links it keeps DQS's volume-preserving blend of the rotations. Weights use the distance to
/// the `from` segment (the rest pose), as skinning weights are bound in the rest pose.
///
/// The cage: cell (i, j) of the lattice covers pixel centres u ∈ [i·c, (i+1)·c), v likewise;
/// its corners sit half a pixel outside them, at (i·c − ½, j·c − ½), so every pixel centre of a
/// cell lies strictly inside it. Cells are clipped to the image's lattice (grown cells beyond the
/// image border would only sample zeros).
///
/// Rasterisation: vertices are snapped to 1/256 px (8 sub-pixel bits, as GPUs do) and the edge
/// functions are evaluated exactly in 64-bit integers, so the top-left rule is exact: a pixel
/// centre on an edge shared by two triangles belongs to exactly one of them. Each row's span is
/// solved for directly from the three edge functions (no per-pixel inside test), and the source
/// point is the triangle's affine map, incremented along the row.
///
/// Sampling: bilinear on premultiplied RGBA8 with 8-bit fractional weights and round-to-nearest.
/// A source point outside the image's area [−½, W − ½) × [−½, H − ½) samples 0 (transparent);
/// inside it, taps beyond the outermost pixel centres are clamped to the border pixels.

#include "anatomirror/correct/cage_warp.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>

#include <Eigen/Geometry>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "anatomirror/core/dual_quaternion.hpp"

namespace anatomirror::correct {
namespace detail {
// For the white-box test of the fill rule (declared there): how many triangles of `cage.dst`
// cover each pixel centre of a width × height image, by the rasteriser warp_rgba uses.
void rasterise_coverage(const Cage& cage, int width, int height, std::vector<std::uint16_t>& count);
}  // namespace detail

namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(8);
  s << v;
  return s.str();
}

std::string point(const Eigen::Vector2d& p) {
  std::ostringstream s;
  s.precision(8);
  s << '(' << p.x() << ", " << p.y() << ')';
  return s.str();
}

// One link's deformation, precomputed once per cage.
struct LinkXf {
  Eigen::Vector2d a = Eigen::Vector2d::Zero();   // from.a, px
  Eigen::Vector2d ab = Eigen::Vector2d::UnitX();  // from.b − from.a, px
  double inv_len2 = 1.0;                          // 1 / |ab|²
  Eigen::Vector2d u = Eigen::Vector2d::UnitX();   // unit direction of ab
  Eigen::Vector2d n = Eigen::Vector2d::UnitY();   // unit normal (u rotated by +90°)
  double axial = 1.0;
  double lateral = 1.0;
};

struct PreparedLinks {
  std::vector<LinkXf> xf;
  std::vector<core::DualQuaternion> dq;  // the rigid part of each link, planar (rotation about z)
  std::vector<double> w;                 // scratch: one weight per link
};

void prepare_links(const CageLinks& links, PreparedLinks& out) {
  const std::size_t n = std::min(links.from.size(), links.to.size());
  out.xf.resize(n);
  out.dq.resize(n);
  out.w.resize(n);
  for (std::size_t l = 0; l < n; ++l) {
    const Link2d& f = links.from[l];
    const Link2d& t = links.to[l];
    LinkXf& x = out.xf[l];
    x.a = f.a;
    x.ab = f.b - f.a;
    const double len = x.ab.norm();
    // build_cage rejects links under 1 px; skin_point on such input stays finite.
    if (len > 1e-12) {
      x.u = x.ab / len;
      x.inv_len2 = 1.0 / (len * len);
    } else {
      x.u = Eigen::Vector2d::UnitX();
      x.inv_len2 = 0.0;
    }
    x.n = Eigen::Vector2d(-x.u.y(), x.u.x());
    const Eigen::Vector2d ab_to = t.b - t.a;
    const double len_to = ab_to.norm();
    x.axial = len > 1e-12 ? len_to / len : 1.0;
    x.lateral = l < links.lateral.size() ? links.lateral[l] : 1.0;
    // A target link of zero length has no direction: keep the source's (θ = 0).
    double theta = 0.0;
    if (len_to > 1e-12) {
      const Eigen::Vector2d u_to = ab_to / len_to;
      theta = std::atan2(x.u.x() * u_to.y() - x.u.y() * u_to.x(), x.u.dot(u_to));
    }
    const Eigen::Quaterniond R(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
    const Eigen::Vector3d a3(f.a.x(), f.a.y(), 0.0);
    const Eigen::Vector3d a3_to(t.a.x(), t.a.y(), 0.0);
    out.dq[l] = core::DualQuaternion::from_rotation_translation(R, a3_to - R * a3);
  }
}

Eigen::Vector2d skin(const Eigen::Vector2d& p, PreparedLinks& links, double falloff_px) {
  const std::size_t n = links.xf.size();
  if (n == 0) return p;
  double sum = 0.0;
  for (std::size_t l = 0; l < n; ++l) {
    const LinkXf& x = links.xf[l];
    const Eigen::Vector2d ap = p - x.a;
    const double t = std::clamp(ap.dot(x.ab) * x.inv_len2, 0.0, 1.0);
    const double s = (ap - t * x.ab).norm() / falloff_px;
    const double k = 1.0 + s * s;
    links.w[l] = 1.0 / (k * k);
    sum += links.w[l];
  }
  // Far from every link the weights underflow: fall back to equal weights.
  if (!(sum > 0.0) || !std::isfinite(sum)) {
    std::fill(links.w.begin(), links.w.end(), 1.0);
    sum = static_cast<double>(n);
  }
  Eigen::Vector2d ps = Eigen::Vector2d::Zero();
  for (std::size_t l = 0; l < n; ++l) {
    links.w[l] /= sum;
    const LinkXf& x = links.xf[l];
    const Eigen::Vector2d ap = p - x.a;
    ps += links.w[l] * (x.a + x.axial * ap.dot(x.u) * x.u + x.lateral * ap.dot(x.n) * x.n);
  }
  const core::DualQuaternion X = core::blend(links.dq, links.w);
  const Eigen::Vector3d out = X.transform_point(Eigen::Vector3d(ps.x(), ps.y(), 0.0));
  return out.head<2>();
}

Status validate_links(const CageLinks& links) {
  if (links.from.empty()) return make_error("build_cage: no links. Violated constraint: at least one link");
  if (links.to.size() != links.from.size()) {
    return make_error("build_cage: ", links.from.size(), " links in `from` but ", links.to.size(),
                      " in `to`. Violated constraint: equal sizes");
  }
  if (!links.lateral.empty() && links.lateral.size() != links.from.size()) {
    return make_error("build_cage: ", links.lateral.size(), " lateral scales for ", links.from.size(),
                      " links. Violated constraint: one per link, or none");
  }
  for (std::size_t l = 0; l < links.from.size(); ++l) {
    const Link2d& f = links.from[l];
    const Link2d& t = links.to[l];
    if (!f.a.allFinite() || !f.b.allFinite()) {
      return make_error("build_cage: link ", l, " of `from` (", point(f.a), " -> ", point(f.b), ") is not finite");
    }
    if (!t.a.allFinite() || !t.b.allFinite()) {
      return make_error("build_cage: link ", l, " of `to` (", point(t.a), " -> ", point(t.b), ") is not finite");
    }
    const double len = (f.b - f.a).norm();
    if (!(len >= 1.0)) {
      return make_error("build_cage: link ", l, " of `from` is ", num(len), " px long. Violated constraint: >= 1 px");
    }
    if (!links.lateral.empty() && !(std::isfinite(links.lateral[l]) && links.lateral[l] > 0.0)) {
      return make_error("build_cage: lateral[", l, "] = ", num(links.lateral[l]),
                        ". Violated constraint: lateral > 0 and finite");
    }
  }
  return {};
}

// ---- rasterisation -------------------------------------------------------------------------

constexpr int kSubBits = 8;
constexpr std::int64_t kSub = std::int64_t{1} << kSubBits;  // sub-pixel steps per px
// Beyond this (px) a vertex is dropped with its triangles: keeps the exact 64-bit edge
// functions far from overflow (|coordinate| < 2^28 sub-pixel units, products < 2^59).
constexpr double kMaxCoordPx = 1 << 20;

// Round half away from zero, as std::llround, without the libm call; |x| < 2^62.
inline std::int64_t round_i64(double x) { return static_cast<std::int64_t>(x < 0.0 ? x - 0.5 : x + 0.5); }

inline std::int64_t floor_div(std::int64_t a, std::int64_t b) {  // b > 0
  const std::int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}
inline std::int64_t ceil_div(std::int64_t a, std::int64_t b) { return -floor_div(-a, b); }  // b > 0

// For an edge function E(u) = base + step·u along a row, with q a guess at its root: the first
// u in [lo, hi + 1] with E(u) ≥ 0 when step > 0, or the last u in [lo − 1, hi] with E(u) ≥ 0
// when step < 0. The guess only saves work; the exact integer test settles the answer, so the
// fill rule stays exact (a guess off by a few px costs a few iterations, never a wrong pixel).
inline std::int64_t first_inside(std::int64_t base, std::int64_t step, double q, std::int64_t lo, std::int64_t hi) {
  std::int64_t u = !(q > static_cast<double>(lo)) ? lo : q >= static_cast<double>(hi + 1) ? hi + 1 : static_cast<std::int64_t>(q);
  while (u > lo && base + step * (u - 1) >= 0) --u;
  while (u <= hi && base + step * u < 0) ++u;
  return u;
}
inline std::int64_t last_inside(std::int64_t base, std::int64_t step, double q, std::int64_t lo, std::int64_t hi) {
  std::int64_t u = !(q >= static_cast<double>(lo)) ? lo - 1 : q >= static_cast<double>(hi) ? hi : static_cast<std::int64_t>(q);
  while (u < hi && base + step * (u + 1) >= 0) ++u;
  while (u >= lo && base + step * u < 0) --u;
  return u;
}

// Calls span(v, u_first, u_last, s, ds) for each row span of each triangle of cage.dst inside a
// width × height image: pixel centres (u, v), u ∈ [u_first, u_last], whose source point is
// s + (u − u_first)·ds (px in the source image).
template <typename Span>
void for_each_span(const Cage& cage, int width, int height, Span&& span) {
  const std::size_t nv = std::min(cage.src.size(), cage.dst.size());
  for (const auto& tri : cage.triangles) {
    if (tri[0] >= nv || tri[1] >= nv || tri[2] >= nv) continue;
    std::int64_t X[3], Y[3];
    Eigen::Vector2d S[3];
    bool good = true;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2f& p = cage.dst[tri[k]];
      const Eigen::Vector2f& s = cage.src[tri[k]];
      if (!(std::abs(p.x()) < kMaxCoordPx && std::abs(p.y()) < kMaxCoordPx) || !s.allFinite()) {
        good = false;
        break;
      }
      X[k] = round_i64(static_cast<double>(p.x()) * kSub);
      Y[k] = round_i64(static_cast<double>(p.y()) * kSub);
      S[k] = s.cast<double>();
    }
    if (!good) continue;
    std::int64_t area2 = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0]);
    if (area2 == 0) continue;  // degenerate after snapping: nothing to draw
    if (area2 < 0) {           // folded over (or wound the other way): draw it all the same
      std::swap(X[1], X[2]);
      std::swap(Y[1], Y[2]);
      std::swap(S[1], S[2]);
      area2 = -area2;
    }
    const std::int64_t x_lo = std::min({X[0], X[1], X[2]}), x_hi = std::max({X[0], X[1], X[2]});
    const std::int64_t y_lo = std::min({Y[0], Y[1], Y[2]}), y_hi = std::max({Y[0], Y[1], Y[2]});
    const std::int64_t u_min = std::max<std::int64_t>(0, ceil_div(x_lo, kSub));
    const std::int64_t u_max = std::min<std::int64_t>(width - 1, floor_div(x_hi, kSub));
    const std::int64_t v_min = std::max<std::int64_t>(0, ceil_div(y_lo, kSub));
    const std::int64_t v_max = std::min<std::int64_t>(height - 1, floor_div(y_hi, kSub));
    if (u_min > u_max || v_min > v_max) continue;

    // Edge k runs from vertex k to k+1; E_k(P) = dx·(P.y − Y_k) − dy·(P.x − X_k) > 0 inside.
    // Top-left rule (y down): an edge is "left" if the inside is at larger x (dy < 0) and "top"
    // if horizontal with the inside below (dy = 0, dx > 0); a centre exactly on such an edge is
    // inside (E ≥ 0), on any other edge outside (E > 0, i.e. E − 1 ≥ 0 in integers).
    //
    // Along a row E_k(u) = base_k(v) + step_k·u, base_k linear in v (updated by an add per row);
    // where it crosses 0, u = q_k(v) = α_k·v + β_k, is the floating-point guess first_inside /
    // last_inside start from (a multiply-add per edge and row, no division).
    std::int64_t base[3], row_step[3], step[3];
    double alpha[3], beta[3];
    for (int k = 0; k < 3; ++k) {
      const int j = (k + 1) % 3;
      const std::int64_t dx = X[j] - X[k], dy = Y[j] - Y[k];
      const std::int64_t bias = (dy < 0 || (dy == 0 && dx > 0)) ? 0 : -1;
      step[k] = -dy * kSub;
      row_step[k] = dx * kSub;
      base[k] = dx * (v_min * kSub - Y[k]) + dy * X[k] + bias;  // at (0, v_min)
      const double c = static_cast<double>(dy * X[k] - dx * Y[k] + bias);
      alpha[k] = step[k] != 0 ? -static_cast<double>(row_step[k]) / static_cast<double>(step[k]) : 0.0;
      beta[k] = step[k] != 0 ? -c / static_cast<double>(step[k]) : 0.0;
    }

    // Affine map from the (snapped) target triangle to the source triangle.
    const Eigen::Vector2d P0(static_cast<double>(X[0]) / kSub, static_cast<double>(Y[0]) / kSub);
    Eigen::Matrix2d D, Sm;
    D << static_cast<double>(X[1] - X[0]) / kSub, static_cast<double>(X[2] - X[0]) / kSub,
        static_cast<double>(Y[1] - Y[0]) / kSub, static_cast<double>(Y[2] - Y[0]) / kSub;
    Sm.col(0) = S[1] - S[0];
    Sm.col(1) = S[2] - S[0];
    const Eigen::Matrix2d M = Sm * D.inverse();  // det D = area2 / kSub² ≠ 0
    const Eigen::Vector2d ds = M.col(0);

    for (std::int64_t v = v_min; v <= v_max; ++v) {
      std::int64_t lo = u_min, hi = u_max;
      const double vd = static_cast<double>(v);
      for (int k = 0; k < 3; ++k) {
        if (step[k] > 0) {
          lo = first_inside(base[k], step[k], alpha[k] * vd + beta[k], lo, hi);
        } else if (step[k] < 0) {
          hi = last_inside(base[k], step[k], alpha[k] * vd + beta[k], lo, hi);
        } else if (base[k] < 0) {
          hi = lo - 1;
        }
        base[k] += row_step[k];
      }
      if (lo > hi) continue;
      const Eigen::Vector2d s = S[0] + M * (Eigen::Vector2d(static_cast<double>(lo), static_cast<double>(v)) - P0);
      span(static_cast<int>(v), static_cast<int>(lo), static_cast<int>(hi), s, ds);
    }
  }
}

inline std::uint32_t load_rgba(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

#if !defined(__SSE2__)
// Two channels of a packed RGBA8 pixel in the two 32-bit lanes of a uint64 (bytes 0 and 2, or
// 1 and 3), so one 64-bit multiply weighs two channels: lane values stay below 2^24.
inline std::uint64_t lanes_even(std::uint32_t p) {
  return (p & 0xFFu) | (static_cast<std::uint64_t>(p & 0xFF0000u) << 16);
}
inline std::uint64_t lanes_odd(std::uint32_t p) {
  return ((p >> 8) & 0xFFu) | (static_cast<std::uint64_t>(p >> 24) << 32);
}
#endif

// The bilinear blend of four taps with sub-pixel weights wx, wy ∈ [0, 256): exactly
//   (Σ p_i·w_i + 2^15) >> 16,  w00 = (256 − wx)(256 − wy), w10 = wx(256 − wy), …  (Σ w_i = 2^16)
// per channel, i.e. one rounding to nearest. Two implementations with identical results: SSE2
// (baseline on x86-64) and a portable one with two channels per 64-bit multiply.
inline std::uint32_t blend_taps(std::uint32_t p00, std::uint32_t p10, std::uint32_t p01, std::uint32_t p11,
                                std::uint32_t wx, std::uint32_t wy) {
  if ((p00 | p10 | p01 | p11) == 0) return 0;  // transparent surroundings: common at a region's margin
  constexpr std::uint32_t kOne = 1u << kSubBits;
#if defined(__SSE2__)
  // Horizontal: pmaddwd of (p0c, p1c) pairs with (256 − wx, wx) gives top_c, bottom_c ≤ 65280.
  // Vertical: they are biased by −2^15 to fit int16 for a second pmaddwd with (256 − wy, wy);
  // the bias comes back as the constant 2^15·256, since the weights sum to 256.
  const __m128i zero = _mm_setzero_si128();
  const __m128i top_pairs = _mm_unpacklo_epi8(_mm_cvtsi32_si128(static_cast<int>(p00)), _mm_cvtsi32_si128(static_cast<int>(p10)));
  const __m128i bottom_pairs = _mm_unpacklo_epi8(_mm_cvtsi32_si128(static_cast<int>(p01)), _mm_cvtsi32_si128(static_cast<int>(p11)));
  const __m128i pairs = _mm_unpacklo_epi64(top_pairs, bottom_pairs);
  const __m128i wh = _mm_set1_epi32(static_cast<int>((kOne - wx) | (wx << 16)));
  const __m128i bias = _mm_set1_epi32(1 << 15);
  const __m128i top = _mm_sub_epi32(_mm_madd_epi16(_mm_unpacklo_epi8(pairs, zero), wh), bias);
  const __m128i bottom = _mm_sub_epi32(_mm_madd_epi16(_mm_unpackhi_epi8(pairs, zero), wh), bias);
  const __m128i packed = _mm_packs_epi32(top, bottom);  // t0 t1 t2 t3 b0 b1 b2 b3, no saturation
  const __m128i tb = _mm_unpacklo_epi16(packed, _mm_srli_si128(packed, 8));
  const __m128i wv = _mm_set1_epi32(static_cast<int>((kOne - wy) | (wy << 16)));
  const __m128i sum = _mm_add_epi32(_mm_madd_epi16(tb, wv), _mm_set1_epi32((1 << 23) + (1 << 15)));
  const __m128i c = _mm_srli_epi32(sum, 16);  // 0 … 255 per 32-bit lane
  const __m128i c16 = _mm_packs_epi32(c, c);
  return static_cast<std::uint32_t>(_mm_cvtsi128_si32(_mm_packus_epi16(c16, c16)));
#else
  const std::uint64_t w11 = wx * wy, w10 = wx * (kOne - wy), w01 = (kOne - wx) * wy;
  const std::uint64_t w00 = (std::uint64_t{1} << (2 * kSubBits)) - w11 - w10 - w01;
  constexpr std::uint64_t kHalf = (std::uint64_t{1} << 15) | (std::uint64_t{1} << 47);
  const std::uint64_t even =
      w00 * lanes_even(p00) + w10 * lanes_even(p10) + w01 * lanes_even(p01) + w11 * lanes_even(p11) + kHalf;
  const std::uint64_t odd = w00 * lanes_odd(p00) + w10 * lanes_odd(p10) + w01 * lanes_odd(p01) + w11 * lanes_odd(p11) + kHalf;
  return static_cast<std::uint32_t>((even >> 16) & 0xFFu) | static_cast<std::uint32_t>(((odd >> 16) & 0xFFu) << 8) |
         static_cast<std::uint32_t>(((even >> 48) & 0xFFu) << 16) | static_cast<std::uint32_t>(((odd >> 48) & 0xFFu) << 24);
#endif
}

// Source positions on the fast path: 32.32 fixed point, px.
constexpr double kFix = 4294967296.0;
// Rounded to 1/256 px (what the weights resolve), then the integer pixel at or left of it.
inline std::int64_t fix_round(std::int64_t X) { return (X + (std::int64_t{1} << (31 - kSubBits))) >> (32 - kSubBits); }
inline std::int64_t fix_cell(std::int64_t X) { return fix_round(X) >> kSubBits; }

// Bilinear sample of premultiplied RGBA8 at (x, y) px; see the file comment for the border.
// The position is rounded to 1/256 px.
inline void sample_bilinear(const std::uint8_t* img, int width, int height, double x, double y, std::uint8_t* out) {
  if (!(x >= -0.5 && x < width - 0.5 && y >= -0.5 && y < height - 0.5)) {  // NaN lands here too
    std::memset(out, 0, 4);
    return;
  }
  // x + 1 > 0, so truncation is floor (no libm call); sub-pixel position in the low 8 bits.
  constexpr std::uint32_t kOne = 1u << kSubBits;
  const int xi = static_cast<int>((x + 1.0) * kOne + 0.5);
  const int yi = static_cast<int>((y + 1.0) * kOne + 0.5);
  int x0 = (xi >> kSubBits) - 1, y0 = (yi >> kSubBits) - 1;  // ∈ [−1, width − 1], [−1, height − 1]
  const std::uint32_t wx = static_cast<std::uint32_t>(xi) & (kOne - 1);
  const std::uint32_t wy = static_cast<std::uint32_t>(yi) & (kOne - 1);
  // Taps beyond the outermost pixel centres: clamped to the border pixel (step 0).
  std::size_t step_x = 4, step_y = static_cast<std::size_t>(width) * 4;
  if (x0 < 0) {
    x0 = 0;
    step_x = 0;
  } else if (x0 >= width - 1) {
    x0 = width - 1;
    step_x = 0;
  }
  if (y0 < 0) {
    y0 = 0;
    step_y = 0;
  } else if (y0 >= height - 1) {
    y0 = height - 1;
    step_y = 0;
  }
  const std::uint8_t* t00 = img + (static_cast<std::size_t>(y0) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x0)) * 4;
  const std::uint32_t p00 = load_rgba(t00), p10 = load_rgba(t00 + step_x);
  const std::uint32_t p01 = load_rgba(t00 + step_y), p11 = load_rgba(t00 + step_y + step_x);
  const std::uint32_t result = blend_taps(p00, p10, p01, p11, wx, wy);
  std::memcpy(out, &result, 4);
}

}  // namespace

Status CageOptions::validate() const {
  if (cell_px < 2) return make_error("CageOptions::cell_px = ", cell_px, ". Violated constraint: cell_px >= 2");
  if (grow_cells < 0) return make_error("CageOptions::grow_cells = ", grow_cells, ". Violated constraint: grow_cells >= 0");
  if (!(std::isfinite(falloff_px) && falloff_px > 0.0)) {
    return make_error("CageOptions::falloff_px = ", num(falloff_px), ". Violated constraint: falloff_px > 0 and finite");
  }
  return {};
}

Eigen::Vector2d skin_point(const Eigen::Vector2d& p, const CageLinks& links, const CageOptions& options) {
  PreparedLinks prepared;
  prepare_links(links, prepared);
  return skin(p, prepared, options.falloff_px > 0.0 ? options.falloff_px : 1.0);
}

Status build_cage(std::span<const std::uint8_t> mask, int width, int height, const CageLinks& links,
                  const CageOptions& options, Cage& cage) {
  cage.src.clear();
  cage.dst.clear();
  cage.triangles.clear();
  if (Status s = options.validate(); !s) return s;
  if (width < 0 || height < 0) {
    return make_error("build_cage: mask size ", width, " x ", height, " px. Violated constraint: width, height >= 0");
  }
  const std::size_t expected = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (mask.size() != expected) {
    return make_error("build_cage: mask has ", mask.size(), " pixels, expected ", width, " x ", height, " = ", expected);
  }
  if (Status s = validate_links(links); !s) return s;

  // Occupied cells, then grown (a separable square dilation).
  const int c = options.cell_px;
  const int nx = (width + c - 1) / c, ny = (height + c - 1) / c;
  if (nx == 0 || ny == 0) return {};
  std::vector<std::uint8_t> cells(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), 0);
  bool any = false;
  // OR each band of c rows into one row (a contiguous, vectorisable loop over the whole mask),
  // then reduce that row per cell.
  std::vector<std::uint8_t> band(static_cast<std::size_t>(width));
  for (int j = 0; j < ny; ++j) {
    std::fill(band.begin(), band.end(), std::uint8_t{0});
    for (int v = j * c; v < std::min(height, (j + 1) * c); ++v) {
      const std::uint8_t* row = mask.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(width);
      for (int u = 0; u < width; ++u) band[static_cast<std::size_t>(u)] |= row[u];
    }
    for (int i = 0; i < nx; ++i) {
      std::uint8_t acc = 0;
      for (int u = i * c; u < std::min(width, (i + 1) * c); ++u) acc |= band[static_cast<std::size_t>(u)];
      if (acc != 0) {
        cells[static_cast<std::size_t>(j) * nx + i] = 1;
        any = true;
      }
    }
  }
  if (!any) return {};
  const int g = options.grow_cells;
  if (g > 0) {
    std::vector<std::uint8_t> tmp(cells.size(), 0);
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        if (!cells[static_cast<std::size_t>(j) * nx + i]) continue;
        for (int k = std::max(0, i - g); k <= std::min(nx - 1, i + g); ++k) tmp[static_cast<std::size_t>(j) * nx + k] = 1;
      }
    }
    std::fill(cells.begin(), cells.end(), 0);
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        if (!tmp[static_cast<std::size_t>(j) * nx + i]) continue;
        for (int k = std::max(0, j - g); k <= std::min(ny - 1, j + g); ++k) cells[static_cast<std::size_t>(k) * nx + i] = 1;
      }
    }
  }

  // Vertices shared between neighbouring cells through a (nx+1) × (ny+1) index map.
  std::vector<std::uint32_t> vertex(static_cast<std::size_t>(nx + 1) * static_cast<std::size_t>(ny + 1), UINT32_MAX);
  auto vertex_at = [&](int i, int j) {
    std::uint32_t& id = vertex[static_cast<std::size_t>(j) * (nx + 1) + i];
    if (id == UINT32_MAX) {
      id = static_cast<std::uint32_t>(cage.src.size());
      cage.src.emplace_back(static_cast<float>(i * c) - 0.5f, static_cast<float>(j * c) - 0.5f);
    }
    return id;
  };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (!cells[static_cast<std::size_t>(j) * nx + i]) continue;
      const std::uint32_t v00 = vertex_at(i, j), v10 = vertex_at(i + 1, j);
      const std::uint32_t v01 = vertex_at(i, j + 1), v11 = vertex_at(i + 1, j + 1);
      cage.triangles.push_back({v00, v10, v11});
      cage.triangles.push_back({v00, v11, v01});
    }
  }

  PreparedLinks prepared;
  prepare_links(links, prepared);
  cage.dst.resize(cage.src.size());
  for (std::size_t k = 0; k < cage.src.size(); ++k) {
    cage.dst[k] = skin(cage.src[k].cast<double>(), prepared, options.falloff_px).cast<float>();
  }
  return {};
}

void warp_rgba(const Cage& cage, const render::ImageRGBA8& src_in, render::ImageRGBA8& dst) {
  // Aliased src and dst (a caller's mistake) would be cleared before being read: copy first.
  render::ImageRGBA8 copy;
  const render::ImageRGBA8* src = &src_in;
  if (&src_in == &dst) {
    copy = src_in;
    src = &copy;
  }
  const int W = std::max(0, src->width), H = std::max(0, src->height);
  dst.resize(W, H);
  std::fill(dst.rgba.begin(), dst.rgba.end(), std::uint8_t{0});
  if (W == 0 || H == 0 || src->rgba.size() != static_cast<std::size_t>(W) * static_cast<std::size_t>(H) * 4) return;
  const std::uint8_t* in = src->rgba.data();
  std::uint8_t* out = dst.rgba.data();
  const std::size_t stride = static_cast<std::size_t>(W) * 4;
  for_each_span(cage, W, H, [&](int v, int u0, int u1, const Eigen::Vector2d& s, const Eigen::Vector2d& ds) {
    std::uint8_t* px = out + (static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u0)) * 4;
    const int n = u1 - u0 + 1;
    // Fast path: the source point moves linearly along the span, so if both ends sample the
    // image's interior (all four taps inside) so does every pixel between: no border checks,
    // and the position advances in 32.32 fixed point.
    const Eigen::Vector2d e = s + static_cast<double>(n - 1) * ds;
    if (s.x() >= 0.0 && e.x() >= 0.0 && s.y() >= 0.0 && e.y() >= 0.0 && s.x() <= W - 1 && e.x() <= W - 1 &&
        s.y() <= H - 1 && e.y() <= H - 1) {
      // ds is bounded by the ends only on a span of two or more pixels.
      const std::int64_t X0 = round_i64(s.x() * kFix), dX = n > 1 ? round_i64(ds.x() * kFix) : 0;
      const std::int64_t Y0 = round_i64(s.y() * kFix), dY = n > 1 ? round_i64(ds.y() * kFix) : 0;
      const std::int64_t X1 = X0 + (n - 1) * dX, Y1 = Y0 + (n - 1) * dY;
      if (std::min(X0, X1) >= 0 && std::min(Y0, Y1) >= 0 && std::max(fix_cell(X0), fix_cell(X1)) <= W - 2 &&
          std::max(fix_cell(Y0), fix_cell(Y1)) <= H - 2) {
        std::int64_t X = X0, Y = Y0;
        for (int k = 0; k < n; ++k, px += 4, X += dX, Y += dY) {
          const std::int64_t xr = fix_round(X), yr = fix_round(Y);
          const std::uint8_t* t = in + static_cast<std::size_t>(yr >> kSubBits) * stride +
                                  static_cast<std::size_t>(xr >> kSubBits) * 4;
          const std::uint32_t p = blend_taps(load_rgba(t), load_rgba(t + 4), load_rgba(t + stride), load_rgba(t + stride + 4),
                                             static_cast<std::uint32_t>(xr & (kSub - 1)), static_cast<std::uint32_t>(yr & (kSub - 1)));
          std::memcpy(px, &p, 4);
        }
        return;
      }
    }
    for (int k = 0; k < n; ++k, px += 4) sample_bilinear(in, W, H, s.x() + k * ds.x(), s.y() + k * ds.y(), px);
  });
}

namespace detail {
void rasterise_coverage(const Cage& cage, int width, int height, std::vector<std::uint16_t>& count) {
  count.assign(static_cast<std::size_t>(std::max(0, width)) * static_cast<std::size_t>(std::max(0, height)), 0);
  if (width <= 0 || height <= 0) return;
  for_each_span(cage, width, height, [&](int v, int u0, int u1, const Eigen::Vector2d&, const Eigen::Vector2d&) {
    for (int u = u0; u <= u1; ++u) ++count[static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + u];
  });
}
}  // namespace detail

}  // namespace anatomirror::correct
