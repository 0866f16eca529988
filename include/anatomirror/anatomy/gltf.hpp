#pragma once
/// \file
/// glTF 2.0 export and import of a rigged AnatomyModel (Khronos glTF 2.0 specification, §3.7
/// skins), so the anatomy can be opened in glTF viewers such as Blender and comes back unchanged.
///
/// Layout written: a root node "A_to_gltf" (a half turn about +y: frame A faces −z, glTF wants
/// the asset facing +z; both have +y up and metres) holding
///  * 25 joint nodes named by the Kinect SDK (core::joint_name), parented as the SDK hierarchy,
///    each at its bind frame relative to its parent (anatomy::bind_frame), and
///  * one node and mesh per structure (both named after it), skinned by one skin over the 25
///    joints, inverseBindMatrices = bind_frame(j)⁻¹ (so world = A_to_gltf · p_A at bind pose).
/// Primitives carry POSITION (with min/max), NORMAL, JOINTS_0 (UNSIGNED_BYTE) and WEIGHTS_0
/// (FLOAT), UNSIGNED_INT indices, and one material per system (base colour).
/// Structure metadata lives in node `extras` {system, side, region, segment, rigid, fma_id,
/// rigged}; model metadata (sex, stature, source, skeleton lengths and rest directions, bind
/// pose, joints_A) in `asset.extras.anatomirror`, all numbers written to round-trip exactly.

#include <string>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::anatomy {

/// Writes `model` to `path`: binary .glb, or .gltf with the buffer embedded as a data URI
/// (chosen by extension). Fails on another extension, an invalid mesh or an unwritable file.
Status write_gltf(const AnatomyModel& model, const std::string& path);

/// Reads a file written by write_gltf back into the same model (names, metadata, weights exact;
/// positions and normals to float precision). A foreign glTF (no `asset.extras.anatomirror`)
/// gives one structure per mesh node, positions in A (node world transforms applied, then the
/// half turn about y undone), named after the node, classified by name (classify_structure in
/// anatomy/import.hpp), without skeleton or weights (rig it against a reference before use).
Result<AnatomyModel> read_gltf(const std::string& path);

}  // namespace anatomirror::anatomy
