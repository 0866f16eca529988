// libFuzzer target for Azure Kinect recordings (io/mkv.hpp): the first byte picks the reader,
// the rest is the file. A reader must return a value or an error for any input, never crash,
// hang or leak. Build and run: `make fuzz FUZZ_TARGETS=mkv_fuzz`.
//   0 the Matroska recording, every capture decoded (MkvReader::open_bytes)
//   1 its calibration.json (parse_k4a_calibration), then the cameras of every mode
// The body-tracking JSON is k4abt_fuzz.
#include <cstddef>
#include <cstdint>
#include <string>

#include "anatomirror/io/mkv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t which = data[0] % 2;
  std::string bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  using namespace anatomirror;
  if (which == 0) {
    auto reader = io::MkvReader::open_bytes(std::move(bytes), "fuzz.mkv");
    if (!reader) return 0;
    io::MkvCapture capture;
    for (int k = 0; k < 64; ++k) {  // a corrupt file cannot make this loop forever
      auto more = reader->next(capture);
      if (!more || !*more) break;
    }
    (void)reader->rewind();
    return 0;
  }
  auto cal = io::parse_k4a_calibration(bytes, "fuzz.json");
  if (!cal) return 0;
  for (auto mode : {io::K4aDepthMode::NfovUnbinned, io::K4aDepthMode::Nfov2x2Binned, io::K4aDepthMode::WfovUnbinned,
                    io::K4aDepthMode::Wfov2x2Binned, io::K4aDepthMode::PassiveIr}) {
    auto d = io::k4a_depth_camera(*cal, mode);
    if (d) (void)d->project(Eigen::Vector3d(0.1, 0.2, 1.0)), (void)d->try_unproject(Eigen::Vector2d(10, 20), 1.0);
  }
  auto c = io::k4a_colour_camera(*cal, io::K4aColourResolution::R1080p);
  if (c) (void)c->project(Eigen::Vector3d(0.1, 0.2, 1.0));
  return 0;
}
