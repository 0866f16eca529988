#pragma once
/// \file
/// Mesh readers for imported anatomy: Wavefront OBJ (tinyobjloader), STL (ASCII and binary, own
/// parser) and the meshes of a glTF 2.0 file (tinygltf). Readers return meshes in the file's own
/// units and axes; `axes_to_A` and `transform_mesh` convert them to frame A (metres, x toward the
/// subject's right, y up, z toward the subject's back; anatomy/model.hpp) in one step, once.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::anatomy {

/// One named piece of a mesh file: an OBJ/STL file is one piece named after its file stem; a
/// glTF file gives one piece per mesh node, named after the node (else its mesh).
struct NamedMesh {
  std::string name;
  Mesh mesh;  ///< file units and axes; normals area-weighted from the triangles
};

/// Reads a triangle mesh from an OBJ file (polygons fan-triangulated, `l` polyline records and
/// texture coordinates ignored, normals recomputed). Fails on a missing or unreadable file, a
/// parse error (with tinyobjloader's line), a face index out of range, or no triangles.
Result<Mesh> read_obj(const std::string& path);

/// Reads a binary or ASCII STL file; identical corner positions are welded into one vertex.
/// A file is binary when its size is exactly 84 + 50 · (triangle count in its header); else it
/// must start with "solid". Errors name the file and the byte offset or line.
Result<Mesh> read_stl(const std::string& path);

/// The meshes of a glTF 2.0 file (.gltf or .glb): every node with a mesh in the default scene,
/// triangle primitives merged, positions transformed by the node's world transform (file units,
/// glTF axes: +y up, the asset facing +z). Skins are ignored (the bind-pose mesh is used).
Result<std::vector<NamedMesh>> read_gltf_meshes(const std::string& path);

/// Reads any supported file by extension (.obj, .stl, .gltf, .glb; case-insensitive).
Result<std::vector<NamedMesh>> read_mesh_file(const std::string& path);

/// The rotation R_AF taking file axes to frame A, from the file's up axis and the direction the
/// subject faces, each one of "x", "y", "z", "-x", "-y", "-z" (they must be perpendicular).
/// A: up = +y, front = −z, so `axes_to_A("y", "-z")` is the identity; a glTF asset
/// (`"y"`, `"z"`) is a half turn about y; BodyParts3D (`"z"`, `"-y"`) maps (x, y, z) to (−x, z, y).
Result<Eigen::Matrix3d> axes_to_A(const std::string& up, const std::string& front);

/// p ← X · p for every vertex (normals rotated by the linear part, renormalised).
void transform_mesh(Mesh& mesh, const Eigen::Affine3d& X);

}  // namespace anatomirror::anatomy
