// libFuzzer target for every file reader: the first byte picks the reader, the rest is the
// file. A reader must return a value or an error for any input, never crash, hang or leak.
// Build and run: `make fuzz` (clang, -fsanitize=fuzzer,address,undefined).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/io/recording.hpp"

namespace {

namespace fs = std::filesystem;

const fs::path& scratch() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("anatomirror_fuzz_" + std::to_string(getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

void write(const fs::path& p, const uint8_t* data, size_t size) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t which = data[0] % 4;
  ++data;
  --size;
  using namespace anatomirror;
  switch (which) {
    case 0: {
      const fs::path f = scratch() / "in.skeleton";
      write(f, data, size);
      (void)io::read_ntu_skeleton(f);
      break;
    }
    case 1: {
      const fs::path f = scratch() / "in.bvh";
      write(f, data, size);
      (void)io::read_bvh(f);
      break;
    }
    case 2: {
      const fs::path f = scratch() / "in.csv";
      write(f, data, size);
      (void)io::read_azure_kinect_csv(f);
      break;
    }
    default: {
      // A recording folder: the input up to the first NUL is manifest.json, the rest bodies.csv.
      const fs::path dir = scratch() / "rec";
      fs::create_directories(dir);
      size_t cut = 0;
      while (cut < size && data[cut] != 0) ++cut;
      write(dir / "manifest.json", data, cut);
      write(dir / "bodies.csv", data + std::min(size, cut + 1), size - std::min(size, cut + 1));
      (void)io::read_recording(dir);
      break;
    }
  }
  return 0;
}
