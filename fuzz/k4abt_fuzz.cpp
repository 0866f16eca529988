// libFuzzer target for the Azure Kinect Body Tracking offline processor's JSON
// (io/mkv.hpp, parse_k4abt_json): any input is a body stream or an error, never a crash, hang
// or leak. Build and run: `make fuzz FUZZ_TARGETS=k4abt_fuzz`.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "anatomirror/io/mkv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  (void)anatomirror::io::parse_k4abt_json(text, "fuzz.json");
  return 0;
}
