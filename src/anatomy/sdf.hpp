#pragma once
/// \file
/// Implicit shapes for the anatomy generator: signed distance fields (negative inside, metres,
/// frame A) built from primitives and smooth CSG, meshed by surface nets (Gibson 1998,
/// "Constrained elastic surface nets"). Primitive distances and the polynomial smooth
/// minimum follow Inigo Quilez's published formulas (iquilezles.org/articles/distfunctions).
///
/// Fields are exact distances for spheres, capsules, round cones and boxes, and bounds
/// (|f| ≤ true distance) for ellipsoids and CSG: only the sign and the values within a few
/// voxels of the surface matter to the mesher.

#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "anatomirror/anatomy/model.hpp"

namespace anatomirror::anatomy::detail {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Box3 = Eigen::AlignedBox3d;

class Field {
 public:
  virtual ~Field() = default;
  /// Signed distance (bound) at p, m; negative inside.
  virtual double eval(const Vec3& p) const = 0;
  /// A box that contains the whole zero set (the shape).
  Box3 box;
};
using Shape = std::shared_ptr<const Field>;

// ---- primitives (all positions in A, m) -------------------------------------------------------
Shape sphere(const Vec3& c, double r);
/// Ellipsoid with semi-axes `radii` along the columns of R (R orthonormal).
Shape ellipsoid(const Vec3& c, const Vec3& radii, const Mat3& R = Mat3::Identity());
/// Cone from a (radius ra) to b (radius rb) with spherical caps: a tapered capsule.
Shape round_cone(const Vec3& a, const Vec3& b, double ra, double rb);
inline Shape capsule(const Vec3& a, const Vec3& b, double r) { return round_cone(a, b, r, r); }
/// Box with half extents `half` along R's columns, edges rounded by `rounding` (inside half).
Shape rounded_box(const Vec3& c, const Vec3& half, const Mat3& R = Mat3::Identity(), double rounding = 0.0);
/// A tube through points with per-point radii: round cones joined with smoothing k (m).
Shape tube(const std::vector<Vec3>& points, const std::vector<double>& radii, double k = 0.0);
/// A flattened tube: like `tube` but each section is an ellipse, `flatten` < 1 squashing it along
/// `thin_dir` (unit, roughly perpendicular to the tube).
Shape flat_tube(const std::vector<Vec3>& points, const std::vector<double>& radii, const Vec3& thin_dir,
                double flatten, double k = 0.0);

// ---- combinations -----------------------------------------------------------------------------
/// Union with polynomial smooth minimum of width k (m); k = 0 is the sharp union.
Shape unite(std::vector<Shape> parts, double k = 0.0);
inline Shape unite(Shape a, Shape b, double k = 0.0) { return unite(std::vector<Shape>{std::move(a), std::move(b)}, k); }
/// a minus b, smoothed by k.
Shape subtract(Shape a, Shape b, double k = 0.0);
/// a ∩ b, smoothed by k.
Shape intersect(Shape a, Shape b, double k = 0.0);
/// Grows (d > 0) or shrinks the shape by d metres.
Shape offset(Shape a, double d);
/// Shell of thickness t around a's surface (for walls: the heart's chambers, the skull vault).
Shape shell(Shape a, double t);
/// a scaled non-uniformly about `centre` along the columns of R (scales s; the field is
/// rescaled by the smallest factor, so it stays a bound).
Shape scaled(Shape a, const Vec3& centre, const Vec3& s, const Mat3& R = Mat3::Identity());
/// a with the field displaced by `bump(p)` (m; |bump| small compared with the shape), e.g.
/// the gyri of the brain.
Shape displaced(Shape a, std::function<double(const Vec3&)> bump, double max_abs_bump);
/// Mirror image through the mid-sagittal plane x = 0 (left from right).
Shape mirror_x(Shape a);

// ---- meshing ----------------------------------------------------------------------------------
/// Surface-nets mesh of the zero set with voxel size h (m), normals from the field gradient,
/// `smooth` passes of Laplacian smoothing (each vertex moved toward its neighbours' mean and
/// back onto the surface along the normal). Empty when the shape has no interior at this h.
Mesh mesh_shape(const Shape& shape, double h, int smooth = 1);

}  // namespace anatomirror::anatomy::detail
