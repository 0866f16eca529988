#pragma once
/// \file
/// Skeleton streams over OSC (Open Sound Control 1.0 on UDP): the receiver `osc://HOST:PORT`,
/// a FrameSource like any recording, and the encoders `anatomirror send` plays inputs with.
///
/// Three schemas (docs/formats.md, "OSC skeleton streams"):
/// - **KinectV2-OSC** (microcosm/KinectV2-OSC): one datagram per joint,
///   `/bodies/{TrackingId}/joints/{JointType}` with f x, f y, f z (m, Kinect v2 camera space)
///   and s trackingState ("Tracked", "Inferred", "NotTracked"); `/bodies/{id}/hands/{Left|Right}`
///   (s handState, s confidence) is accepted and ignored.
/// - **OSCeleton** (Sensebloom/OSCeleton, OpenNI): `/joint` with s name, i user, f x, f y, f z in
///   OSCeleton's default normalisation, one bundle per user per frame; and the Kinect SDK 2
///   fork's `/osceleton2/joint` with s name, i sensor, i user, f x, f y, f z (cm, y inverted),
///   f confidence, d time (ms). `/new_user`, `/new_skel`, `/lost_user` are accepted and ignored.
/// - **anatomirror** (the project's own, compact): `/anatomirror/body`, one message per body per
///   frame with every joint, the states, the sender's frame number and timestamp;
///   `/anatomirror/frame` for a frame with nobody in view; `/anatomirror/camera` for a camera.
///
/// Frames from per-joint schemas are put together by body and by arrival (OscAssembler): a body's
/// frame closes when all the joints its schema has arrived, when one of its joints arrives a
/// second time, at the end of the bundle that carried it, or after `frame_gap_s` of silence
/// from it; a frame of several bodies closes once every body of the last frame has come again,
/// or after `frame_gap_s` of silence. Times are µs.
///
/// Security: the receiver binds to 127.0.0.1 unless the URL names another address. Oversized,
/// malformed, unknown-address, invalid, out-of-order and flooding datagrams are counted
/// (OscStats) and dropped; queues are bounded, so no sender can crash the receiver or stall the
/// caller of next() beyond its idle timeout.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/io/frame_source.hpp"

namespace anatomirror::io {

// ---------------------------------------------------------------------------------------
// Decoded OSC

/// One OSC argument. `type` is its OSC type tag: 'i' and 'h' in `i`, 'f' and 'd' in `f`,
/// 's' and 'S' in `s`, 'b' (blob) as its bytes in `s`; 'T', 'F', 'N', 'I' carry no value.
struct OscArg {
  char type = 'N';
  std::int64_t i = 0;
  double f = 0.0;
  std::string s;
};

/// One OSC message: address pattern, type tags (without the leading ','), arguments.
struct OscMessage {
  std::string address;
  std::string types;
  std::vector<OscArg> args;
  int bundle = 0;  ///< 1-based number of the top-level bundle of its packet that carried it; 0 if none
};

/// The messages of one UDP datagram: a message, or a bundle (nested up to 8 deep) of them, each
/// message validated by liblo (`lo_message_deserialise`). Fails on any malformed part, naming
/// its byte offset and what was wrong.
Result<std::vector<OscMessage>> decode_osc_packet(const std::uint8_t* data, std::size_t size);

/// The datagram of one message, encoded by liblo (`lo_message_serialise`). Arguments of types
/// i h f d s S T F N.
Result<std::vector<std::uint8_t>> encode_osc_message(const OscMessage& message);

// ---------------------------------------------------------------------------------------
// Schemas: the pure parser

enum class OscSchema { Auto, KinectV2, OSCeleton, Anatomirror };

/// "auto", "kinectv2", "osceleton", "anatomirror".
std::string_view osc_schema_name(OscSchema schema);
/// From its name; an error listing the names otherwise.
Result<OscSchema> osc_schema_from_name(std::string_view name);

/// One joint of one body (per-joint schemas).
struct OscJointEvent {
  OscSchema schema = OscSchema::KinectV2;
  std::uint64_t body_id = 0;
  core::JointId joint = core::JointId::SpineBase;
  Eigen::Vector3d p_D = Eigen::Vector3d::Zero();  ///< m, Kinect v2 camera space
  core::TrackingState state = core::TrackingState::Tracked;
};

/// A whole body of one frame (`/anatomirror/body`), or a frame with no body
/// (`/anatomirror/frame`: `body` empty, `bodies_in_frame` 0).
struct OscBodyEvent {
  std::int64_t frame_number = 0;   ///< the sender's frame number
  std::int64_t timestamp_us = 0;   ///< the sender's clock
  int bodies_in_frame = 0;         ///< bodies the sender sends for this frame (0..6)
  std::optional<core::Body> body;  ///< positions p_D (m), orientations q_DJ, states
};

/// A camera the frames were taken with (`/anatomirror/camera`).
struct OscCameraEvent {
  bool colour = false;  ///< false: the depth camera
  core::CameraModel camera;
};

/// A message of a known address that carries nothing for the stream (hands, user events).
struct OscIgnoredEvent {};

using OscEvent = std::variant<OscJointEvent, OscBodyEvent, OscCameraEvent, OscIgnoredEvent>;

/// Why a message was refused.
enum class OscRefusal { UnknownAddress, Invalid };

struct OscParseError {
  OscRefusal kind = OscRefusal::Invalid;
  std::string message;  ///< names the address, the value received and what was expected
};

/// What one message means under `schema` (Auto: the schema its address belongs to), or why it
/// was refused: an address of no schema allowed (UnknownAddress); a known address with the wrong
/// type tags, an unknown joint name, a body id that is not a number, a non-finite or out-of-range
/// (|coordinate| > 100 m) value (Invalid).
std::variant<OscEvent, OscParseError> parse_osc_message(const OscMessage& message, OscSchema schema);

/// Version of the compact schema this build writes and reads (`/anatomirror/body`'s first argument).
inline constexpr int kOscCompactVersion = 1;
/// KinectV2-OSC's default port, used when an osc:// URL names none.
inline constexpr int kOscDefaultPort = 12345;
/// Bodies a frame may hold (Kinect v2 tracks six).
inline constexpr int kOscMaxBodies = 6;

// ---------------------------------------------------------------------------------------
// Encoders (`anatomirror send`)

/// KinectV2-OSC datagrams of one frame: per body, 25 joint messages then the Left and Right
/// hand messages (state "Unknown", confidence "Low"), as KinectV2-OSC sends them.
std::vector<std::vector<std::uint8_t>> encode_kinectv2_frame(const core::BodyFrame& frame);

/// Compact-schema datagrams of one frame: one `/anatomirror/body` per body (with orientations),
/// or one `/anatomirror/frame` when it has none.
std::vector<std::vector<std::uint8_t>> encode_compact_frame(const core::BodyFrame& frame,
                                                            std::int64_t frame_number);

/// The `/anatomirror/camera` datagram of a camera.
std::vector<std::uint8_t> encode_compact_camera(const core::CameraModel& camera, bool colour);

// ---------------------------------------------------------------------------------------
// Frames from messages

/// What the receiver counted. "Dropped" datagrams or messages did not reach a frame.
struct OscStats {
  std::int64_t datagrams = 0;         ///< received
  std::int64_t messages = 0;          ///< decoded from them
  std::int64_t frames = 0;            ///< frames put together
  std::int64_t frames_delivered = 0;  ///< handed out by next()
  std::int64_t oversized = 0;         ///< datagrams longer than max_packet_bytes
  std::int64_t malformed = 0;         ///< datagrams that are not valid OSC
  std::int64_t unknown_address = 0;   ///< messages of no schema allowed
  std::int64_t invalid = 0;           ///< messages of a known address with bad arguments
  std::int64_t out_of_order = 0;      ///< compact messages older than a frame already given
  std::int64_t flood = 0;             ///< datagrams over the rate limit
  std::int64_t too_many_bodies = 0;   ///< messages of a seventh body at once
  std::int64_t queue_full = 0;        ///< frames dropped, oldest first, as the reader fell behind
  std::int64_t incomplete_bodies = 0; ///< body frames closed with joints missing (NotTracked)
  std::int64_t sender_restarts = 0;   ///< compact frame numbers that went far back: a new sender
  std::int64_t body_ids = 0;          ///< distinct body ids seen
  /// One line: "1203 datagrams, 45 frames; dropped: 3 malformed, ...".
  std::string summary() const;
};

/// Puts frames together from parsed events (the grouping rule of this file's header). Pure: the
/// caller gives arrival times (µs, monotonic); the receiver thread drives one.
class OscAssembler {
 public:
  explicit OscAssembler(double frame_gap_s = 0.012) : gap_us_(static_cast<std::int64_t>(frame_gap_s * 1e6)) {}
  /// One event that arrived at `now_us`, `in_bundle` when a bundle carried it. Counts
  /// out-of-order, too-many-bodies, incomplete bodies, restarts and body ids in `stats`.
  void add(const OscEvent& event, std::int64_t now_us, bool in_bundle, OscStats& stats);
  /// The end of the top-level bundle that carried the last events: closes the bodies it touched.
  void end_bundle(std::int64_t now_us, OscStats& stats);
  /// Closes what has been silent for frame_gap_s by `now_us`.
  void poll(std::int64_t now_us, OscStats& stats);
  /// Closes everything pending (the stream ended).
  void flush(OscStats& stats);
  /// When poll() next has something to close; nullopt when nothing is pending.
  std::optional<std::int64_t> next_deadline_us() const;
  /// Frames ready, oldest first; the caller takes them.
  std::vector<core::BodyFrame>& ready() { return ready_; }

 private:
  struct Pending {
    core::Body body;
    std::uint32_t have = 0;  // bit per joint
    int expected = core::kJointCount;
    std::int64_t first_us = 0, last_us = 0;
    bool in_bundle = false;
  };
  void close_body(std::size_t k, OscStats& stats);
  void add_to_frame(const core::Body& body, std::int64_t first_us, std::int64_t now_us, OscStats& stats);
  void close_frame(OscStats& stats);
  void add_compact(const OscBodyEvent& e, std::int64_t now_us, OscStats& stats);
  void note_id(std::uint64_t id, OscStats& stats);

  std::int64_t gap_us_;
  std::vector<std::pair<std::uint64_t, Pending>> pending_;  // at most kOscMaxBodies
  core::BodyFrame frame_;
  bool frame_open_ = false;
  std::int64_t last_activity_us_ = 0;
  std::optional<std::int64_t> last_out_us_;  // timestamp of the last frame closed
  std::vector<std::uint64_t> last_ids_;  // bodies of the last frame closed
  std::vector<std::uint64_t> seen_ids_;
  // Compact schema: the sender's frame in progress and the timeline.
  bool compact_open_ = false;               // frame_ is the sender's frame compact_frame_
  int compact_expected_ = 0;
  std::optional<std::int64_t> compact_frame_;  // the last sender frame number taken
  std::int64_t compact_raw_us_ = 0;            // its sender timestamp
  std::int64_t compact_arrival_us_ = 0;        // when it arrived
  std::int64_t time_offset_us_ = 0;            // sender clock → output timeline
  std::vector<core::BodyFrame> ready_;
};

// ---------------------------------------------------------------------------------------
// The receiver

struct OscSourceOptions {
  std::string host = "127.0.0.1";  ///< address to bind: loopback unless told otherwise
  int port = kOscDefaultPort;      ///< 0: any free port (OscSource::port() tells which)
  OscSchema schema = OscSchema::Auto;
  double idle_timeout_s = 10.0;    ///< the stream ends after this long without a frame; 0: never
  double frame_gap_s = 0.012;      ///< silence that closes a body or a frame (see above)
  std::size_t max_packet_bytes = 16384;  ///< larger datagrams are dropped (oversized)
  double max_packets_per_s = 20000;      ///< datagrams beyond this rate are dropped (flood)
  std::size_t queue_frames = 64;   ///< frames kept for a slow reader; the oldest go first
  double nominal_fps = 30.0;       ///< SourceInfo::nominal_fps
  /// Checks every value: a message naming the option, the value and the range.
  Status validate() const;
};

/// True for "osc://…".
bool is_osc_url(std::string_view input);

/// Options from `osc://[HOST][:PORT][?key=value&…]`, keys schema, idle_timeout (s),
/// frame_gap_ms, max_packet_bytes, max_rate (datagrams/s), queue, fps. An error names the
/// part of the URL that is wrong.
Result<OscSourceOptions> parse_osc_url(std::string_view url);

/// `url` with `key=value` set in its query (replacing an earlier value of that key).
std::string osc_url_with(std::string_view url, std::string_view key, std::string_view value);

/// A live OSC skeleton stream: frame_count -1, skeleton only. next() blocks until a frame is
/// complete; after idle_timeout_s without one it returns false (the stream ended: end_reason()
/// says why), or an error when no frame ever came. rewind() succeeds before the first frame and
/// after the end (a live stream cannot replay: next() then stays false); in between it fails.
class OscSource : public FrameSource {
 public:
  /// The UDP port it listens on (the one chosen when asked for port 0).
  virtual int port() const = 0;
  /// Counts so far (thread-safe).
  virtual OscStats stats() const = 0;
  /// Why the stream ended ("no frame for 2 s (idle timeout) after 300 frames"); empty while live.
  virtual std::string end_reason() const = 0;
};

/// Binds the socket and starts the receiver thread. Fails naming the address when it cannot
/// bind (in use, not an address of this machine) or the options are invalid.
Result<std::unique_ptr<OscSource>> open_osc_source(const OscSourceOptions& options);

/// The OscSource behind a FrameSource, or nullptr.
const OscSource* as_osc_source(const FrameSource& source);

// ---------------------------------------------------------------------------------------
// Sending

/// A UDP socket connected to one OSC receiver.
class OscSender {
 public:
  /// `host` a name or IPv4 address, `port` 1..65535.
  static Result<OscSender> open(const std::string& host, int port);
  OscSender(OscSender&& other) noexcept;
  OscSender& operator=(OscSender&& other) noexcept;
  ~OscSender();
  /// Sends one datagram. A receiver not listening (ICMP refused) is not an error on UDP.
  Status send(const std::vector<std::uint8_t>& datagram);
  std::int64_t sent() const { return sent_; }

 private:
  OscSender(int fd, std::string where) : fd_(fd), where_(std::move(where)) {}
  int fd_ = -1;
  std::string where_;
  std::int64_t sent_ = 0;
};

}  // namespace anatomirror::io
