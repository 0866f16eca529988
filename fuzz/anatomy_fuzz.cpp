// libFuzzer target for the anatomy file readers: the first byte picks the reader, the rest is
// the file.
//   0 OBJ (read_mesh_file → tinyobjloader)      1 STL, ASCII or binary (own parser)
//   2 glTF text .gltf                            3 binary glTF .glb
//        (both: read_mesh_file → read_gltf_meshes, and read_gltf, the anatomy model reader)
//   4 JSON import mapping (parse_mapping)
// A reader must return a value or an error for any input, never crash, hang or leak.
#include <cstddef>
#include <cstdint>
#include <string>

#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/anatomy/import.hpp"
#include "anatomirror/anatomy/mesh_io.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t which = data[0] % 5;
  ++data;
  --size;
  using namespace anatomirror;
  const std::filesystem::path& dir = fuzz::scratch();
  switch (which) {
    case 0:
    case 1: {
      const std::string f = (dir / (which == 0 ? "piece.obj" : "piece.stl")).string();
      fuzz::write_file(f, data, size);
      (void)anatomy::read_mesh_file(f);
      break;
    }
    case 2:
    case 3: {
      const std::string f = (dir / (which == 2 ? "model.gltf" : "model.glb")).string();
      fuzz::write_file(f, data, size);
      (void)anatomy::read_mesh_file(f);
      (void)anatomy::read_gltf(f);
      break;
    }
    default: {
      const std::string text(reinterpret_cast<const char*>(data), size);
      (void)anatomy::parse_mapping(text, "mapping.json");
      break;
    }
  }
  return 0;
}
