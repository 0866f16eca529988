#pragma once
// Bounds-checked access to tinygltf models, shared by the glTF mesh reader and read_gltf.
#include <cstdint>
#include <string>
#include <vector>

#include <tiny_gltf.h>

#include "anatomirror/core/result.hpp"

namespace anatomirror::anatomy::detail {

/// Loads a .gltf or .glb (by extension) with images skipped and the original JSON of extras kept.
Status load_gltf(const std::string& path, tinygltf::Model* model);

/// Reads accessor `index` as `components` numbers per element (converted to double; normalized
/// integers are scaled to [0, 1]). Fails, naming `path` and the accessor, when the accessor,
/// its buffer view or buffer is missing, the type is not `components` wide, or the data run
/// past the end of the buffer.
Status read_accessor(const tinygltf::Model& model, int index, int components, const std::string& path,
                     std::vector<double>* out);

/// Reads accessor `index` as integer indices (SCALAR of UNSIGNED_BYTE, SHORT or INT).
Status read_indices(const tinygltf::Model& model, int index, const std::string& path,
                    std::vector<std::uint32_t>* out);

}  // namespace anatomirror::anatomy::detail
