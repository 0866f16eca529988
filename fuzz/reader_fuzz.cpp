// libFuzzer target for the body-stream and table readers of io: the first byte picks the
// reader, the rest is the file. A reader must return a value or an error for any input, never
// crash, hang or leak. Build and run: `make fuzz` (clang, -fsanitize=fuzzer,address,undefined).
//   0 NTU RGB+D .skeleton   1 BVH   2 Azure Kinect CSV
//   3 recording folder, version 1 (manifest.json up to the first NUL, then bodies.csv)
//   4 ANSUR II CSV
// The version-2 recording with its images is recording_fuzz; anatomy files anatomy_fuzz;
// ground_truth.json ground_truth_fuzz.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "anatomirror/io/ansur.hpp"
#include "anatomirror/io/readers.hpp"
#include "anatomirror/io/recording.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t which = data[0] % 5;
  ++data;
  --size;
  using namespace anatomirror;
  namespace fs = std::filesystem;
  const fs::path& dir = fuzz::scratch();
  switch (which) {
    case 0: {
      const fs::path f = dir / "in.skeleton";
      fuzz::write_file(f, data, size);
      (void)io::read_ntu_skeleton(f);
      break;
    }
    case 1: {
      const fs::path f = dir / "in.bvh";
      fuzz::write_file(f, data, size);
      (void)io::read_bvh(f);
      break;
    }
    case 2: {
      const fs::path f = dir / "in.csv";
      fuzz::write_file(f, data, size);
      (void)io::read_azure_kinect_csv(f);
      break;
    }
    case 3: {
      const fs::path rec = dir / "rec";
      fs::create_directories(rec);
      size_t cut = 0;
      while (cut < size && data[cut] != 0) ++cut;
      fuzz::write_file(rec / "manifest.json", data, cut);
      const size_t rest = std::min(size, cut + 1);
      fuzz::write_file(rec / "bodies.csv", data + rest, size - rest);
      (void)io::read_recording(rec);
      break;
    }
    default: {
      const fs::path f = dir / "ansur.csv";
      fuzz::write_file(f, data, size);
      (void)io::read_ansur_csv(f);
      break;
    }
  }
  return 0;
}
