#pragma once
// What an osc:// input's receiver counted, for a command's report and log (io/osc.hpp).
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "anatomirror/io/osc.hpp"

namespace anatomirror::apps {

/// The receiver's counts as the report's "osc" object (docs/formats.md, "OSC skeleton streams").
inline nlohmann::json osc_stats_json(const io::OscSource& osc) {
  const io::OscStats s = osc.stats();
  return {{"port", osc.port()},
          {"end", osc.end_reason()},
          {"datagrams", s.datagrams},
          {"messages", s.messages},
          {"frames", s.frames},
          {"frames_delivered", s.frames_delivered},
          {"dropped",
           {{"oversized", s.oversized},
            {"malformed", s.malformed},
            {"unknown_address", s.unknown_address},
            {"invalid", s.invalid},
            {"out_of_order", s.out_of_order},
            {"flood", s.flood},
            {"too_many_bodies", s.too_many_bodies},
            {"queue_full", s.queue_full}}},
          {"incomplete_bodies", s.incomplete_bodies},
          {"sender_restarts", s.sender_restarts},
          {"body_ids", s.body_ids}};
}

/// "anatomirror CMD: osc://…: stream ended: no frame for 2 s … (counts)" on stderr, when
/// `source` is an OSC stream; nothing otherwise.
inline void log_osc_end(const char* command, const io::FrameSource& source) {
  if (const auto* osc = io::as_osc_source(source)) {
    std::cerr << "anatomirror " << command << ": " << source.info().source << ": stream ended: " << osc->end_reason()
              << " (" << osc->stats().summary() << ")\n";
  }
}

}  // namespace anatomirror::apps
