// libFuzzer target for the OSC receiver's parsing (io/osc.hpp): the input is a sequence of
// datagrams, each prefixed by a 2-byte big-endian length. Each is decoded (liblo), parsed under
// every schema and fed to the frame assembler with advancing arrival times, as the receiver
// thread does. Any input must give frames or counted drops, never a crash, hang or leak.
#include <cstddef>
#include <cstdint>

#include "anatomirror/io/osc.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anatomirror::io;
  OscAssembler assembler(0.012);
  OscStats stats;
  std::int64_t now = 0;
  std::size_t at = 0;
  while (at + 2 <= size) {
    const std::size_t n = std::min<std::size_t>((std::size_t{data[at]} << 8) | data[at + 1], size - at - 2);
    at += 2;
    auto messages = decode_osc_packet(data + at, n);
    at += n;
    now += 1000;
    if (!messages) {
      ++stats.malformed;
      continue;
    }
    for (const OscMessage& m : *messages) {
      for (OscSchema s : {OscSchema::KinectV2, OscSchema::OSCeleton, OscSchema::Anatomirror}) {
        (void)parse_osc_message(m, s);
      }
      auto parsed = parse_osc_message(m, OscSchema::Auto);
      if (const auto* e = std::get_if<OscEvent>(&parsed)) assembler.add(*e, now, m.bundle != 0, stats);
      now += 10;
    }
    assembler.end_bundle(now, stats);
    assembler.poll(now, stats);
    if (assembler.ready().size() > 64) assembler.ready().clear();
  }
  assembler.flush(stats);
  return 0;
}
