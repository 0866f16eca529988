// libFuzzer target for the virtual Kinect's ground-truth reader: the input is
// ground_truth.json (docs/formats.md), read with kinect::read_ground_truth. It links
// anatomirror_kinect (and so render's GL libraries), but read_ground_truth never touches GL.
#include <cstddef>
#include <cstdint>

#include "anatomirror/kinect/session.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path f = anatomirror::fuzz::scratch() / "ground_truth.json";
  anatomirror::fuzz::write_file(f, data, size);
  (void)anatomirror::kinect::read_ground_truth(f);
  return 0;
}
